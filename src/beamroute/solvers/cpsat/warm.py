"""The warm start: when the cut loop is about to solve a hard round without any plan, a short
run of the heuristic gives it an incumbent and a hint (``docs/design/cpsat.md``, "Warm start").

The heuristic comes in through ``SolveOptions.warm_start`` (:func:`~beamroute.solvers.solve`
gives it to the engines with ``Capabilities.warm_start``), so ``cpsat/`` neither imports
``lns/`` nor loads it (``docs/design/architecture.md``); without one there is no warm start.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ...instance import Instance
from ...plan import Plan
from ..options import SolveOptions, WarmStart
from ..result import Termination
from .params import CPSATParams


@dataclass(frozen=True)
class _Warm:
    """What the warm start's heuristic run gave: its plan and objective (``None``: no plan),
    its search seconds, its kernel-loading seconds (build time, not search) and whether a
    Ctrl-C ended it."""

    plan: Plan | None
    objective: float | None
    seconds: float
    jit_s: float
    interrupted: bool


def _warm_start(
    warm: WarmStart, instance: Instance, scheme: str, options: SolveOptions, params: CPSATParams, left: float | None
) -> _Warm:
    """Run the heuristic ``warm`` for at most ``params.warm_iterations`` iterations and the smaller of
    ``params.warm_max_s`` and ``params.warm_frac`` of the ``left`` seconds (all of
    ``warm_max_s`` without a time limit), with the engine's seed and objective."""
    t0 = time.perf_counter()
    budget = params.warm_max_s if left is None else min(params.warm_max_s, params.warm_frac * left)
    h = warm(
        instance,
        scheme,
        SolveOptions(time_limit=budget, seed=options.seed, objective=options.objective),
        params.warm_iterations,
    )
    jit = float(getattr(h.stats, "jit_s", 0.0) or 0.0)  # kernel loading: build time, not search
    objective = None if h.plan is None else options.objective.value(instance, h.plan)  # with the lateness cost
    return _Warm(
        h.plan, objective, round(time.perf_counter() - t0 - jit, 3), jit, h.termination is Termination.INTERRUPTED
    )
