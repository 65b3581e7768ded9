"""Exhaustive enumeration: the exact reference for tiny instances (n ≤ 7).

Enumerates every assignment of visit nodes to K non-empty ordered routes (robots are
identical, so one representative per unordered set of routes), times each route with the
earliest feasible times (no-wait: fixed; with ``allow_wait``: earliest start, which is not
complete for MP-CA with waiting, so that combination is refused), and keeps the best plan that
passes :func:`~beamroute.plan.validate`. It shares no code with the other engines beyond the
instance and the validator, which makes it the independent cross-check of the tests.
"""

from __future__ import annotations

import itertools
import time

from ..instance import Instance
from ..plan import Plan, validate
from .result import Result, map_status

__all__ = ["solve_brute", "MAX_BRUTE_NODES"]

MAX_BRUTE_NODES = 7  # n = 7, K = 3: 5040 orders × 15 cuts; n = 8 is already ~850k plans


def _split(seq: tuple[int, ...], k: int):
    """All ways to cut ``seq`` into ``k`` non-empty consecutive parts."""
    n = len(seq)
    for cuts in itertools.combinations(range(1, n), k - 1):
        bounds = (0, *cuts, n)
        yield [seq[bounds[q]:bounds[q + 1]] for q in range(k)]


def solve_brute(instance: Instance, *, scheme: str = "ca", time_limit: float | None = None, **_: object) -> Result:
    """Optimal plan by enumeration (travel-time objective only)."""
    if instance.n > MAX_BRUTE_NODES:
        raise ValueError(f"solver 'brute': at most {MAX_BRUTE_NODES} visit nodes, got {instance.n}; use 'milp'")
    if instance.allow_wait and scheme == "ca":
        raise ValueError("solver 'brute': MP-CA with allow_wait needs waiting decisions; use 'milp'")
    t0 = time.perf_counter()
    best, best_cost = None, float("inf")
    nodes = tuple(range(1, instance.n + 1))
    seen: set[frozenset] = set()
    for perm in itertools.permutations(nodes):
        for parts in _split(perm, instance.robots):
            key = frozenset(parts)
            if key in seen:
                continue
            seen.add(key)
            plan = Plan.from_routes(instance, sorted(parts, key=lambda r: r[0]))
            cost = plan.travel_time(instance)
            if cost < best_cost - 1e-12 and not validate(instance, plan, scheme):
                best, best_cost = plan, cost
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            status = map_status("brute", "time_limit", best is not None)
            return Result(status, scheme, "brute", "", best_cost if best else None, None, None,
                          time.perf_counter() - t0, 0.0, best, "enumeration stopped at the time limit")
    runtime = time.perf_counter() - t0
    if best is None:
        return Result(map_status("brute", "enumerated", False), scheme, "brute", "", None, None, None, runtime, 0.0, None,
                      "no assignment of nodes to routes is feasible")
    return Result(map_status("brute", "enumerated", True), scheme, "brute", "", best_cost, best_cost, 0.0, runtime, 0.0, best,
                  "enumerated every plan")
