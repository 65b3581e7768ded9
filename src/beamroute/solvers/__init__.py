"""The engines behind one :func:`solve`: ``cpsat/`` (exact, CP-SAT), ``milp.py`` (the paper's
MILP on HiGHS), ``lns/`` (the ruin-and-recreate heuristic), ``brute.py`` (enumeration);
``bounds.py`` (cheap lower bounds), ``result.py`` (the result every engine returns),
``options.py`` (typed options), ``registry.py`` (engines and their capabilities)."""

from __future__ import annotations

from .api import check_result, solve, with_max_route_duration
from .options import EngineParams, ProgressEvent, SolveError, SolveOptions
from .registry import AUTO_ORDER, ENGINES, SCHEMES, Capabilities, Engine, available_engines, resolve_engine
from .result import LowerBound, Result, Status, Termination

__all__ = [
    "solve",
    "check_result",
    "with_max_route_duration",
    "SolveOptions",
    "EngineParams",
    "SolveError",
    "ProgressEvent",
    "ENGINES",
    "AUTO_ORDER",
    "SCHEMES",
    "Capabilities",
    "Engine",
    "available_engines",
    "resolve_engine",
    "Result",
    "Status",
    "Termination",
    "LowerBound",
]
