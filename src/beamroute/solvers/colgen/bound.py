"""The column-generation lower bound on the total travel time, and the loop that computes it.

Set-partitioning form of the relaxation (:mod:`.network`): choose K routes (every robot
serves at least one node, SPEC p1) covering every visit node exactly once, at least cost. Its
LP relaxation is solved by column generation: the restricted master (:mod:`.master`) gives
duals ``π`` of the cover rows and ``μ`` of the K row, the pricing (:mod:`.pricing`) finds
routes of reduced cost ``Σ T − Σ π − μ < 0``, until there is none.

**Lagrangian bound** (valid at any round, not only at the end): for *any* ``π``, every plan is K
routes covering each node once, so its travel is ``Σ_r (c_r − π·a_r) + Σ_i π_i ≥ Σ_i π_i +
K·min_r (c_r − π·a_r)``. The pricing's exact minimum over ng-routes (a superset of the
elementary routes) is that ``min``, so each round whose pricing finishes gives a valid bound;
the best of them is reported. When no route prices out, the minimum is ``≥ μ`` and the bound
reaches the LP value ``Σ π + K·μ``. A round whose pricing is stopped by the deadline gives
no bound; with none at all, there is none (``None``).

The bound is one of the relaxation without interference constraints, so it holds for MP-CUA and
MP-CA alike; it bounds the travel time, hence the ``travel_time`` and ``rate_aware`` objectives
(their other terms are never negative) and ``weighted`` through
:func:`~beamroute.solvers.bounds.combine`; for ``makespan`` it returns ``None``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ...instance import Instance
from ...objective import Objective
from ..bounds import MAX_BOUND_NODES, combine
from ..result import LowerBound
from .master import Master
from .network import Network, network
from .pricing import ng_neighbourhoods, price

__all__ = ["ColgenStats", "colgen_lower_bound", "colgen_travel_bound"]

#: name of the bound (``LowerBound.kind``)
KIND = "colgen"


@dataclass
class ColgenStats:
    """What one column generation did.

    Attributes:
        rounds: master solves; ``columns``: routes added; ``labels``: pricing labels created.
        lp_value: the last restricted master's objective (seconds; an upper bound on the LP
            relaxation until it converged); ``converged``: no route priced out (the bound is the
            LP relaxation's value).
        exact_rounds: rounds whose pricing finished (each gives a Lagrangian bound).
    """

    rounds: int = 0
    columns: int = 0
    labels: int = 0
    lp_value: float | None = None
    converged: bool = False
    exact_rounds: int = 0


def colgen_travel_bound(instance: Instance, time_limit: float, *, ng_size: int = 8, routes_per_round: int = 30,
                        target: float | None = None) -> tuple[LowerBound | None, ColgenStats]:
    """Column-generation lower bound on the total travel time of every valid plan, seconds.

    Args:
        time_limit: seconds for the whole loop (the pricing stops at it).
        ng_size: the ng-neighbourhood size (1: elementary only on direct returns, weaker and
            faster; larger: closer to elementary routes, stronger and slower).
        routes_per_round: columns added per round at most.
        target: stop once the bound reaches it (e.g. a plan's travel: nothing more to prove).

    Returns:
        ``(bound, stats)``: ``bound`` is ``None`` when no pricing round finished in time (or
        above :data:`~beamroute.solvers.bounds.MAX_BOUND_NODES` nodes), ``math.inf`` when the
        windows leave no plan; ``proven`` means the LP relaxation was solved to the end.
    """
    t0 = time.perf_counter()
    stats = ColgenStats()
    n, K = instance.n, instance.robots
    if n == 0 or n > MAX_BOUND_NODES:
        return None, stats
    net = network(instance)
    if net is None:
        return LowerBound(math.inf, True, KIND, time.perf_counter() - t0), stats
    deadline = t0 + max(0.0, time_limit)
    master = Master(n, K, _artificial_cost(net))
    for i in range(1, n + 1):
        if net.n + 1 in net.succ[i] and i in net.succ[0]:
            master.add((i,), net.route_travel((i,)))
    ng = ng_neighbourhoods(net, ng_size)
    best: float | None = None
    while True:
        z, pi, mu = master.solve()
        stats.rounds += 1
        stats.lp_value = z
        tol = 1e-9 * max(1.0, abs(z))
        found = price(net, pi, ng, threshold=mu - tol, max_routes=routes_per_round, deadline=deadline)
        stats.labels += found.labels
        if found.exact:
            stats.exact_rounds += 1
            lag = _lagrangian(pi, K, found.min_cost)
            best = lag if best is None else max(best, lag)
        added = sum(master.add(r, net.route_travel(r)) for r in found.routes)
        stats.columns += added
        if found.exact and not added:
            stats.converged = True
            break
        if not found.exact or time.perf_counter() > deadline:
            break
        if target is not None and best is not None and best >= target:
            break
    seconds = time.perf_counter() - t0
    if best is None:
        return None, stats
    return LowerBound(best, stats.converged, KIND, seconds), stats


def colgen_lower_bound(instance: Instance, objective: str | Objective = "travel_time", *,
                       time_limit: float = 10.0, ng_size: int = 8, target: float | None = None) -> LowerBound | None:
    """The column-generation bound on ``objective`` for every valid plan (module docstring):
    ``travel_time``, ``rate_aware`` and ``weighted`` with a travel weight ``a > 0``; ``None``
    for the others and when no pricing round finished in ``time_limit`` seconds.
    ``target``: a value of the objective at which to stop (a plan's)."""
    obj = objective if isinstance(objective, Objective) else Objective(objective)
    a, b = obj.coefficients
    if not (a > 0 and math.isfinite(a) and math.isfinite(b) and b >= 0):
        return None
    travel_target = None if target is None else target / a  # b·makespan ≥ 0: the travel needs no more
    lb, _ = colgen_travel_bound(instance, time_limit, ng_size=ng_size, target=travel_target)
    if lb is None or math.isinf(lb.bound):
        return lb
    value = combine(instance, lb.bound, a, b)
    return LowerBound(value, lb.proven, KIND, lb.seconds)


def _lagrangian(pi: np.ndarray, robots: int, min_cost: float) -> float:
    """``Σ π + K·min reduced cost``, less a rounding margin (the sums are of floats)."""
    raw = float(np.sum(pi)) + robots * float(min_cost)
    scale = float(np.sum(np.abs(pi))) + robots * abs(min_cost)
    return float(raw - 1e-9 * max(1.0, scale))


def _artificial_cost(net: Network) -> float:
    """A cost no cover of real routes reaches: every node's own round trip is at most twice the
    longest arc, and the artificial column pays more than all of them together."""
    return 2.0 * (net.n + 1) * (float(net.travel.max()) + 1.0)
