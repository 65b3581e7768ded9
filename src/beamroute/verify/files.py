"""A solution file judged as ``beamroute validate`` judges it (``docs/formats.md``).

A plan from scratch: its plan's feasibility and its stated numbers
(:func:`~beamroute.verify.claims.solution_violations`). A re-planned one (a history, flat or
nested): :func:`~beamroute.verify.replan.history_violations`. ``validate``, ``replan``,
``export``, ``report`` and the service all judge a file here, so a file one of them accepts
they all accept.
"""

from __future__ import annotations

from typing import Any

from ..formats.history import is_replanned
from ..formats.solution_json import Solution, solution_from_dict
from ..operations.document import replay
from ..operations.replan import Schedule
from .claims import solution_violations
from .plan_checks import Violation
from .replan import history_violations

__all__ = ["file_violations", "document_violations", "check_solution_dict"]


def file_violations(sol: Solution, scheme: str | None = None) -> list[Violation]:
    """Everything wrong with a solution file (empty: valid), its plan judged as ``scheme``
    (default the file's).

    Raises:
        InstanceError: a malformed re-plan history (the field named).
    """
    if not is_replanned(sol.data):
        return solution_violations(sol, scheme)
    return history_violations(sol, scheme)[0]


def document_violations(data: Any) -> tuple[Solution, list[Violation], Schedule | None]:
    """A solution document read (:func:`~beamroute.formats.solution_json.solution_from_dict`)
    and judged (:func:`file_violations`), with the schedule it describes when it is valid and
    has a plan (``None`` otherwise): what ``beamroute replan`` and the service re-plan from, so
    that the history is rebuilt once.

    Raises:
        InstanceError: not a solution document, or a malformed one (the field named).
    """
    sol = solution_from_dict(data)
    if is_replanned(sol.data):
        problems, schedule = history_violations(sol)
        return sol, problems, schedule
    problems = solution_violations(sol)
    if problems or sol.plan is None:
        return sol, problems, None
    return sol, problems, replay(sol.data)


def check_solution_dict(data: Any, scheme: str | None = None) -> list[Violation]:
    """:func:`file_violations` of a parsed solution document (plain, flat or nested).

    Raises:
        InstanceError: not a solution document, or a malformed one (the field named).
    """
    return file_violations(solution_from_dict(data), scheme)
