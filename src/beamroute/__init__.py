"""beamroute: interference-aware path planning for mobile robots in mmWave multi-cell networks.

The public API, re-exported explicitly. See the README for an example.

The names load on first use (PEP 562): ``import beamroute`` costs nothing beyond the version, so
the command line (``beamroute --help``, ``beamroute --version``) and any tool that only needs
one part of the package do not import numpy, the engines or plotting; ``from beamroute import
solve`` imports what ``solve`` needs, as before.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ._version import __version__

if TYPE_CHECKING:
    from .channel import ChannelParams, main_lobe_gain
    from .conflicts import CONFLICT_MODELS, conflict_pairs, count_pairs
    from .fleet import Robot
    from .formats import read_instance, write_instance
    from .instance import DEFAULTS, Instance, InstanceError, InstanceWarning, generate
    from .network import Network, NetworkError, from_positions, hex_grid, three_cell
    from .operations import Schedule, replan
    from .plan import Collision, Plan, collisions
    from .solvers import SolveError, solve
    from .solvers.result import Result, Status
    from .verify.plan_checks import Violation, validate

#: each public name → the module (under ``beamroute``) that defines it
_WHERE: dict[str, str] = {
    **dict.fromkeys(["ChannelParams", "main_lobe_gain"], "channel"),
    **dict.fromkeys(["CONFLICT_MODELS", "conflict_pairs", "count_pairs"], "conflicts"),
    "Robot": "fleet",
    **dict.fromkeys(["DEFAULTS", "Instance", "InstanceError", "InstanceWarning", "generate"], "instance"),
    **dict.fromkeys(["read_instance", "write_instance"], "formats"),
    **dict.fromkeys(["Network", "NetworkError", "from_positions", "hex_grid", "three_cell"], "network"),
    **dict.fromkeys(["Schedule", "replan"], "operations"),
    **dict.fromkeys(["Collision", "Plan", "collisions"], "plan"),
    **dict.fromkeys(["Violation", "validate"], "verify.plan_checks"),
    **dict.fromkeys(["SolveError", "solve"], "solvers"),
    **dict.fromkeys(["Result", "Status"], "solvers.result"),
}

__all__ = [
    "ChannelParams",
    "main_lobe_gain",
    "CONFLICT_MODELS",
    "conflict_pairs",
    "count_pairs",
    "DEFAULTS",
    "Instance",
    "InstanceError",
    "Robot",
    "InstanceWarning",
    "generate",
    "read_instance",
    "write_instance",
    "Network",
    "NetworkError",
    "from_positions",
    "hex_grid",
    "three_cell",
    "Collision",
    "Plan",
    "Violation",
    "collisions",
    "validate",
    "SolveError",
    "solve",
    "replan",
    "Schedule",
    "Result",
    "Status",
    "__version__",
]


def __getattr__(name: str) -> Any:
    """Import a public name's module on first use (PEP 562) and keep the name here."""
    if name not in _WHERE:
        raise AttributeError(f"module 'beamroute' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)  # lazy: the public API
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
