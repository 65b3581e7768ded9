"""Verification: the one validator and everything that judges a plan or a file.

* :mod:`.plan_checks` — the plan's feasibility: :func:`validate` and :class:`Violation` (low in
  the layers: every engine's plan passes through it inside :func:`beamroute.solvers.solve`);
* :mod:`.claims` — the stated numbers of a solution file against its plan;
* :mod:`.replan` — a re-plan against the plan it re-plans (frozen prefixes, the residual
  problem) and a whole re-plan history, its stated numbers included;
* :mod:`.files` — a solution document of either kind, as ``beamroute validate`` judges it.

``docs/design/architecture.md``: ``verify.plan_checks`` sits at layer 7, the rest above the
operations. The names load on first use (PEP 562), so that importing the low module does not
load the high ones (the solvers import ``verify.plan_checks``; ``verify.replan`` imports the
solvers through the operations).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .claims import claim_violations, solution_violations
    from .files import document_violations, file_violations
    from .plan_checks import Violation, validate
    from .replan import check_replan

__all__ = [
    "Violation",
    "validate",
    "claim_violations",
    "solution_violations",
    "check_replan",
    "file_violations",
    "document_violations",
]

#: each public name → its module
_WHERE = {
    **dict.fromkeys(["Violation", "validate"], "plan_checks"),
    **dict.fromkeys(["claim_violations", "solution_violations"], "claims"),
    "check_replan": "replan",
    **dict.fromkeys(["file_violations", "document_violations"], "files"),
}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)  # lazy: see the docstring
