"""The lower bound a heuristic result reports (its gap then measures the plan against a proof)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ...instance import Instance
from ...objective import Objective
from ..bounds import combine, quick
from ..colgen import MAX_COLGEN_NODES, colgen_travel_bound
from ..registry import routing_relaxation
from ..result import OPTIMAL_GAP

__all__ = ["BoundStats", "heuristic_bound", "opened"]


@dataclass
class BoundStats:
    """Where a heuristic's bound came from.

    Attributes:
        kind: where the reported bound came from: ``assignment``, ``colgen``, ``cpsat`` or
            ``None`` (no valid bound).
        seconds: time spent on the bounds.
        assignment: the assignment-relaxation bound (:func:`~beamroute.solvers.bounds.quick_lower_bound`).
        colgen, colgen_proven, colgen_seconds: the column-generation bound
            (:func:`~beamroute.solvers.colgen.colgen_travel_bound`, on the objective), whether
            its LP was solved to the end (else a Lagrangian bound at the deadline) and its time.
        cpsat, cpsat_proven: CP-SAT's routing-relaxation bound and whether it was proven optimal.
        cpsat_interrupted: Ctrl-C stopped the CP-SAT bound.
        rejected: bounds above the plan's objective (beyond rounding), not reported.
    """

    kind: str | None = None
    seconds: float = 0.0
    assignment: float | None = None
    colgen: float | None = None
    colgen_proven: bool | None = None
    colgen_seconds: float = 0.0
    cpsat: float | None = None
    cpsat_proven: bool | None = None
    cpsat_interrupted: bool = False
    rejected: dict[str, float] = field(default_factory=dict)


def opened(instance: Instance) -> Instance:
    """``instance`` with every soft window (``late_weight > 0``) hard but closing no
    earlier than a second after the depot closes, and no ``late_weight``: the same plans pass
    the validator (a service must start before the robot's return, which is hard), so a lower
    bound on its objective bounds the soft instance's objective without its lateness cost
    (≥ 0) — a valid bound, from finite numbers (the relaxations need no ``inf`` close). Without
    soft windows ``instance`` itself."""
    if instance.late_weight is None:
        return instance
    win = np.array(instance.windows, dtype=float)
    soft = instance.late_weight > 0
    win[soft, 1] = np.maximum(win[soft, 1], float(instance.depot_window[1]) + 1.0)
    return instance.replace(windows=win, late_weight=None)


def heuristic_bound(
    instance: Instance,
    scheme: str,
    objective: Objective,
    objective_value: float,
    *,
    bound_time: float = 0.0,
    seed: int = 0,
    threads: int = 1,
    routes: Sequence[Sequence[int]] = (),
) -> tuple[float | None, BoundStats]:
    """The lower bound a heuristic result reports, and where it came from.

    The quick bound (:func:`~beamroute.solvers.bounds.quick_lower_bound`) and, when
    ``bound_time > 0``: first the column-generation bound on the travel
    (:func:`~beamroute.solvers.colgen.colgen_travel_bound`, started from the plan's ``routes``,
    stopped once it proves the plan; objectives with a travel part, n ≤
    :data:`~beamroute.solvers.colgen.MAX_COLGEN_NODES`), then with the seconds it left CP-SAT's
    routing relaxation (:func:`~beamroute.solvers.cpsat.relaxation.lower_bound`) for the
    travel part; the best travel bound also lifts the makespan part; the largest valid one
    wins (``BoundStats.kind``). A bound above ``objective_value`` (beyond rounding) would
    contradict the plan just found: it is not reported (``rejected``) rather than turned into
    a gap of 0. (CP-SAT's bound is proven for the problem tightened by its integer scaling, tens
    of µs — ``docs/design/cpsat.md``.) With soft windows all bound the objective without the
    lateness cost, on :func:`opened`.

    With optional tasks (``instance.penalty``) only the quick bound, which then relaxes the
    mandatory nodes alone (:func:`~beamroute.solvers.bounds.quick`); the column-generation bound
    covers every node, and CP-SAT's relaxation bounds the travel plus the drop penalties, which
    the travel-to-objective step here (``combine``) would misread. Pickup–delivery pairs only
    restrict the plans, so every bound stays valid with them.
    """
    t0 = time.perf_counter()
    if instance.penalty is not None:
        bound_time = 0.0
    instance = opened(instance)
    stats = BoundStats()
    a, b = objective.coefficients
    cands: dict[str, float] = {}
    q, tb = quick(instance, a, b)
    stats.assignment = q
    if q is not None:
        cands["assignment"] = q
    tol = 1e-9 * max(1.0, abs(objective_value))
    left = bound_time
    if bound_time > 0 and a > 0 and instance.n <= MAX_COLGEN_NODES:
        target = objective_value * (1.0 - OPTIMAL_GAP) / a  # a·travel ≥ it proves the plan (b·makespan ≥ 0)
        cg, _ = colgen_travel_bound(instance, bound_time, target=target, routes=routes)
        stats.colgen_seconds = time.perf_counter() - t0
        left = bound_time - stats.colgen_seconds
        if cg is not None and math.isfinite(cg.bound):
            tb = cg.bound if tb is None or math.isinf(tb) else max(cg.bound, tb)
            stats.colgen, stats.colgen_proven = combine(instance, tb, a, b), cg.proven
            cands["colgen"] = stats.colgen
    proved = any(v >= objective_value * (1.0 - OPTIMAL_GAP) for v in cands.values())
    if left > 0 and not proved and instance.is_homogeneous:  # the routing relaxation assumes identical robots
        try:
            lb = routing_relaxation()(instance, scheme, time_limit=left, seed=seed, threads=threads)
        except KeyboardInterrupt:  # Ctrl-C while the model is built: keep the plan and the quick bound
            stats.cpsat_interrupted = True
        else:
            stats.cpsat, stats.cpsat_proven = float(lb.bound), bool(lb.proven)
            if math.isfinite(lb.bound):
                best_tb = lb.bound if tb is None or math.isinf(tb) else max(lb.bound, tb)
                cands["cpsat"] = combine(instance, best_tb, a, b)
    stats.rejected = {k: v for k, v in cands.items() if not v <= objective_value + tol}
    valid = {k: v for k, v in cands.items() if k not in stats.rejected}
    bound = None
    if valid:
        order = {"assignment": 2, "colgen": 1, "cpsat": 0}  # a tie: the cheaper proof
        kind = max(valid, key=lambda k: (valid[k], order[k]))
        bound, stats.kind = valid[kind], kind
    stats.seconds = time.perf_counter() - t0
    return bound, stats
