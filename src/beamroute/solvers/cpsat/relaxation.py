"""A proven lower bound on the MP-CUA / MP-CA travel time from CP-SAT's routing relaxation,
for instances too large to solve exactly (``docs/design/cpsat.md``)."""

from __future__ import annotations

import math
import time

import numpy as np

from ...instance import Instance
from ...objective import Objective
from ...plan import TIME_TOL
from ...timing import pair_overlaps
from ..bounds import clamp_windows
from ..result import LowerBound
from ..runner import stop_grace
from .model import _build
from .rounds import _routes, _run, _solver
from .rules import rules_for
from .scaling import _bound_true, _prepare, check_range

__all__ = ["lower_bound"]


def lower_bound(
    instance: Instance,
    scheme: str = "ca",
    *,
    time_limit: float | None = 60.0,
    seed: int = 0,
    threads: int = 1,
) -> LowerBound:
    """A proven lower bound (seconds) on the MP-CUA / MP-CA total travel time (paper objective).

    For instances too large to solve exactly (n = 200 and up), to measure a heuristic against.
    The relaxation keeps the routing (K depot circuits, every node once, the arcs
    :func:`_prepare` proves usable) and drops the times — except, for MP-CA without waiting,
    at the first nodes: every robot leaves at ``e_0`` and serves its first node ``j`` at
    exactly ``e_0 + T_0j`` (SPEC §3–4), so two conflicting nodes whose first-service intervals
    would overlap (by more than the validator's tolerance) cannot both be first nodes
    (``x_0i + x_0j ≤ 1``). On dense ``sinr`` floors, where every robot starts near the depot at
    the same moment, this is most of what separates MP-CA from MP-CUA.

    Returns a :class:`~beamroute.solvers.result.LowerBound` (kind ``cpsat``): ``bound`` is
    CP-SAT's best objective bound of the relaxation after ``time_limit`` seconds, minus the
    integer rounding of the costs (so it is valid in true seconds); ``proven`` whether the
    relaxation was solved to optimality; ``routes`` its best solution's routes (a plan that may
    still collide after the first nodes — a warm start for ``solve(..., "heuristic",
    initial=routes)``; ``None`` if none was found). Like the engine's proofs it holds for the
    problem whose time constraints are tightened by the integer scaling error
    (``2E/TIME_SCALE``, tens of µs; ``docs/design/cpsat.md``) — that only prunes arcs. With
    waiting allowed, or for MP-CUA, it is the plain routing bound.

    With shift rules (:mod:`beamroute.shift_rules`) the relaxation keeps what needs no times:
    optional tasks may be dropped at their penalty (the bound is then one on the travel time
    plus the drop penalties, the ``travel_time`` objective's value) and every pickup–delivery
    pair is served on one route, pickup first, or dropped whole (:mod:`.rules`); resources and
    ride limits are times and are dropped with them.
    """
    if scheme not in ("ca", "cua"):
        raise ValueError(f"lower_bound: unknown scheme {scheme!r}; use 'ca' or 'cua'")
    t0 = time.perf_counter()
    instance = clamp_windows(instance)  # the same bound, numbers the integer scaling holds
    check_range(instance)
    d = _prepare(instance, scheme)
    if np.any((d.lo[1:] > d.hi[1:]) & ~instance.optional[1:]):
        return LowerBound(math.inf, True, "cpsat")  # no plan at all
    rules = rules_for(instance, d, Objective())
    mm = _build(d, False, Objective(), rules=rules)
    if scheme == "ca" and not d.wait and len(d.pairs):
        T, w = instance.travel, instance.all_service
        first = float(instance.depot_window[0]) + T[0]
        i, j = d.pairs[:, 0], d.pairs[:, 1]
        overlap, _ = pair_overlaps(first, w, i, j)
        for a, b in d.pairs[overlap > 2 * TIME_TOL]:
            if (0, int(a)) in mm.x and (0, int(b)) in mm.x:
                mm.model.add_bool_or([mm.x[0, int(a)].Not(), mm.x[0, int(b)].Not()])
    solver = _solver(threads, seed, 2)
    if time_limit is not None:
        solver.parameters.max_time_in_seconds = float(time_limit)
    deadline = None if time_limit is None else t0 + float(time_limit)
    st, interrupted, finished = _run(solver, mm.model, deadline, stop_grace(time_limit))
    if not finished:  # the solve did not return in time: no bound to read
        return LowerBound(-math.inf, False, "cpsat", seconds=time.perf_counter() - t0)
    name = solver.StatusName(st)
    if name == "INFEASIBLE":
        return LowerBound(math.inf, True, "cpsat", seconds=time.perf_counter() - t0)
    routes = _routes(solver, mm, d.n) if name in ("OPTIMAL", "FEASIBLE") else None
    snapped = 0.0 if rules is None else rules.err  # the penalties' snapping (module .rules)
    return LowerBound(
        _bound_true(solver.BestObjectiveBound() - snapped, d, Objective()),
        name == "OPTIMAL",
        "cpsat",
        time.perf_counter() - t0,
        routes,
    )
