"""Exhaustive enumeration: the exact reference for tiny instances (n ≤ 7).

Enumerates every assignment of visit nodes to K non-empty ordered routes (identical robots:
one representative per unordered set of routes; a mixed fleet, ``docs/fleet.md``: route k is
robot k's, every ordered assignment that gives each robot only nodes it may serve; at most 7
nodes — n = 7, K = 3 is 5040 orders × 15 cuts, n = 8 already ~850k plans:
``Capabilities.max_nodes``), times each route with the
earliest feasible times (no-wait: fixed; with ``allow_wait``: earliest start, which is not
complete for MP-CA with waiting, so that combination is refused), and keeps the best plan that
passes :func:`~beamroute.verify.plan_checks.validate`. It shares no code with the other engines beyond the
instance and the validator, which makes it the independent cross-check of the tests.

The shift rules (:mod:`beamroute.shift_rules`) are the validator's: every subset of the optional
tasks is tried as the dropped one (its penalties in :meth:`~beamroute.objective.Objective.value`),
and a plan that splits a pickup–delivery pair or overloads a resource fails validation.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

from ..instance import Instance
from ..plan import Plan
from ..verify.plan_checks import validate
from .options import SolveOptions
from .params import BruteParams
from .result import EngineStats, Result, Status, Termination, map_status

__all__ = ["solve_brute", "BruteStats"]


def _split(seq: tuple[int, ...], k: int):
    """All ways to cut ``seq`` into ``k`` non-empty consecutive parts."""
    n = len(seq)
    for cuts in itertools.combinations(range(1, n), k - 1):
        bounds = (0, *cuts, n)
        yield [seq[bounds[q] : bounds[q + 1]] for q in range(k)]


@dataclass
class BruteStats(EngineStats):
    """How many distinct plans were timed and checked."""

    plans: int = 0


def solve_brute(instance: Instance, scheme: str, options: SolveOptions, params: BruteParams) -> Result:
    """Optimal plan by enumeration, for any objective (``options.objective``) on n ≤ 7.

    Earliest-start timing is optimal for every objective here: the travel time does not depend
    on the times, and starting no later than needed minimises every return (MP-CA with waiting,
    where a later start can avoid a collision, is refused by the capabilities)."""
    objective = options.objective
    time_limit = options.time_limit
    t0 = time.perf_counter()
    best, best_cost = None, float("inf")
    seen: set[frozenset] = set()
    stats = BruteStats()
    base = Result(
        status=Status.ERROR,
        termination=Termination.ERROR,
        scheme=scheme,
        solver="brute",
        objective_spec=objective,
        stats=stats,
    )
    same = instance.is_homogeneous
    plans = 0  # ordered assignments tried (robots differ); identical robots count in `seen`
    try:  # Ctrl-C (KeyboardInterrupt): the best plan so far, as at the time limit
        for perm in (p for nodes in _served_sets(instance) for p in itertools.permutations(nodes)):
            for parts in _split(perm, instance.robots):
                if same:
                    key = frozenset(parts)
                    if key in seen:
                        continue
                    seen.add(key)
                    routes = sorted(parts, key=lambda r: r[0])
                else:  # robots differ: every ordered assignment (each comes once), the allowed ones only
                    plans += 1
                    if not all(instance.may_serve(k, v) for k, r in enumerate(parts) for v in r):
                        continue
                    routes = parts
                plan = Plan.from_routes(instance, routes)
                cost = objective.value(instance, plan)
                if cost < best_cost - 1e-12 and not validate(instance, plan, scheme):
                    best, best_cost = plan, cost
            if time_limit is not None and time.perf_counter() - t0 > time_limit:
                return _stopped(base, stats, len(seen) + plans, best, best_cost, t0, Termination.TIME_LIMIT)
    except KeyboardInterrupt:
        return _stopped(base, stats, len(seen) + plans, best, best_cost, t0, Termination.INTERRUPTED)
    stats.plans = len(seen) + plans
    runtime = time.perf_counter() - t0
    if best is None:
        return base.with_(
            status=map_status("brute", "enumerated", False),
            termination=Termination.INFEASIBLE,
            runtime=runtime,
            message="no assignment of nodes to routes is feasible",
        )
    return base.with_(
        status=map_status("brute", "enumerated", True),
        termination=Termination.OPTIMAL,
        objective=best_cost,
        bound=best_cost,
        gap=0.0,
        runtime=runtime,
        plan=best,
        message="enumerated every plan",
    )


def _served_sets(instance: Instance):
    """Every set of visit nodes a plan may serve: all mandatory nodes and any subset of the
    optional ones (the rest dropped), fewest drops first; at least one node per robot (p1)."""
    optional = [v for v in range(1, instance.n + 1) if instance.optional[v]]
    mandatory = [v for v in range(1, instance.n + 1) if not instance.optional[v]]
    for dropped in range(len(optional) + 1):
        for out in itertools.combinations(optional, dropped):
            served = tuple(sorted(set(mandatory) | (set(optional) - set(out))))
            if len(served) >= instance.robots:
                yield served


def _stopped(
    base: Result, stats: BruteStats, plans: int, best: Plan | None, best_cost: float, t0: float, term: Termination
) -> Result:
    """The result of an enumeration stopped by the time limit or a Ctrl-C after ``plans`` plans:
    the best plan so far."""
    stats.plans = plans
    why = "the time limit" if term is Termination.TIME_LIMIT else "Ctrl-C (interrupted)"
    return base.with_(
        status=map_status("brute", "time_limit", best is not None),
        termination=term,
        objective=best_cost if best else None,
        runtime=time.perf_counter() - t0,
        plan=best,
        message=f"enumeration stopped at {why}",
    )
