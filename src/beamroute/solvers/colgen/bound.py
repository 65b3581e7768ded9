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
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...instance import Instance, generate
from ...objective import Objective
from ..bounds import combine
from ..jit import CompileNotice, compiling
from ..result import LowerBound
from .master import Master, assignment_duals
from .network import Network, network
from .pricing import Pricing, ng_neighbourhoods, price

__all__ = ["ColgenStats", "MAX_COLGEN_NODES", "colgen_lower_bound", "colgen_travel_bound", "default_ng_size", "warm_up"]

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


#: labels one exact pricing may create at most (~100 bytes each)
MAX_LABELS = 3_000_000
#: Wentges smoothing: the pricing's duals are this share of the best Lagrangian bound's plus
#: the rest of the master's (0: no stabilization)
SMOOTHING = 0.7
#: the most visit nodes the column generation runs on (its pricing is exponential in the worst case)
MAX_COLGEN_NODES = 400
#: up to this many visit nodes the ng-neighbourhoods hold 8 nodes, beyond 4 (:func:`default_ng_size`)
NG_SMALL_N = 50
#: the most columns one round adds
ROUTES_CAP = 200
#: routes taken from a pricing per column added (most are then filtered out at the master's duals)
CANDIDATES = 3
_DEBUG = bool(os.environ.get("BEAMROUTE_COLGEN_DEBUG"))


def colgen_travel_bound(
    instance: Instance,
    time_limit: float,
    *,
    ng_size: int | None = None,
    routes_per_round: int = 200,
    target: float | None = None,
    routes: Sequence[Sequence[int]] = (),
    max_rounds: int | None = None,
) -> tuple[LowerBound | None, ColgenStats]:
    """Column-generation lower bound on the total travel time of every valid plan, seconds.

    Args:
        time_limit: seconds for the whole loop (a pricing stops at its end: the compiled
            search looks at the clock every fraction of a second, :data:`.pricing.CHUNK_WORK`).
        ng_size: the ng-neighbourhood size (1: no memory, weaker and faster; larger: closer to
            elementary routes, stronger and slower; at most 64); ``None``:
            :func:`default_ng_size`.
        routes_per_round: columns added per round at most.
        target: stop once the bound reaches it (e.g. a plan's travel: nothing more to prove).
        routes: first columns (visit-node routes, e.g. a plan's), the single-node round trips
            are added as well; routes the network cannot serve are left out.
        max_rounds: stop after this many master solves (an early stop: the best Lagrangian
            bound so far is returned, not proven).

    Returns:
        ``(bound, stats)``: ``bound`` is ``None`` when no exact pricing finished in time (or
        above :data:`MAX_COLGEN_NODES` nodes), ``math.inf`` when the windows leave no plan;
        ``proven`` means the LP relaxation was solved to the end.
    """
    stats = ColgenStats()
    n, K = instance.n, instance.robots
    if n == 0 or n > MAX_COLGEN_NODES:
        return None, stats
    warm_up()  # the kernel, once per process: not out of time_limit
    t0 = time.perf_counter()
    net = network(instance)
    if net is None:
        return LowerBound(math.inf, True, KIND, time.perf_counter() - t0), stats
    start = assignment_duals(net.travel, net.arc_ok, K)
    if start is None:  # no assignment of usable arcs: no plan (as travel_lower_bound finds)
        return LowerBound(math.inf, True, KIND, time.perf_counter() - t0), stats
    loop = _Loop(net, K, default_ng_size(n) if ng_size is None else ng_size, t0 + max(0.0, time_limit), stats)
    for r in [*((i,) for i in range(1, n + 1)), *(tuple(int(v) for v in r) for r in routes)]:
        if r and net.serves(r):
            loop.master.add(r, net.route_travel(r))
    if loop.price_at(start[0]) is not None:  # the centre: the assignment relaxation's duals
        while not loop.round(min(routes_per_round, ROUTES_CAP)):
            if target is not None and loop.best is not None and loop.best >= target:
                break
            if max_rounds is not None and stats.rounds >= max_rounds:
                break
    if loop.best is None:
        return None, stats
    return LowerBound(loop.best, stats.converged, KIND, time.perf_counter() - t0), stats


#: About how long a cold compile of the pricing kernel takes on the reference machine (3.6 s idle)
COLD_COMPILE_S = 4
_WARM = False


def warm_up() -> float:
    """Compile the pricing kernel once per process (from numba's on-disk cache when there is
    one) on a tiny instance, said on stderr when it really compiles and safe from a Ctrl-C
    (:func:`~beamroute.solvers.jit.compiling`). Returns the seconds spent compiling."""
    global _WARM
    if _WARM:
        return 0.0
    _WARM = True
    with compiling(CompileNotice("the column generation's pricing kernel", COLD_COMPILE_S)) as notice:
        colgen_travel_bound(generate("A", 4, 2, seed=0), 5.0)
    return notice.done()


def default_ng_size(n: int) -> int:
    """The ng-neighbourhood size for ``n`` visit nodes: 8 up to :data:`NG_SMALL_N` nodes, else 4
    (at n = 100 the pricing with 8 takes ~1.5 s a round and the bound stalls 15 % below the
    plan in 60 s; with 4 the LP converges to within 0.1 % of its value; benchmarks/README.md)."""
    return 8 if n <= NG_SMALL_N else 4


class _Loop:
    """The column generation's state: the master, the best Lagrangian bound and its duals
    (the stability centre of Wentges' smoothing), the measured pricing speed."""

    def __init__(self, net: Network, robots: int, ng_size: int, deadline: float, stats: ColgenStats) -> None:
        self.net, self.robots, self.deadline, self.stats = net, robots, deadline, stats
        self.master = Master(net.n, robots, _artificial_cost(net))
        self.ng = ng_neighbourhoods(net, ng_size)
        self.best: float | None = None
        self.center: np.ndarray | None = None

    def price_at(self, duals: np.ndarray) -> Pricing | None:
        """One exact pricing at ``duals`` (its Lagrangian bound kept if it is the best);
        ``None`` when the deadline stopped it."""
        if self.deadline - time.perf_counter() <= 0:
            return None
        found = price(
            self.net, duals, self.ng, max_routes=CANDIDATES * ROUTES_CAP, max_labels=MAX_LABELS, deadline=self.deadline
        )
        self.stats.labels += found.labels
        if not found.exact:
            return None
        self.stats.exact_rounds += 1
        lag = _lagrangian(duals, self.robots, found.min_cost)
        if self.best is None or lag > self.best:
            self.best, self.center = lag, duals
        return found

    def round(self, per_round: int) -> bool:
        """Solve the master, price at the smoothed duals (again at the master's own if that
        finds no column), add the columns; ``True`` when done (converged or out of time)."""
        z, pi, mu = self.master.solve()
        self.stats.rounds += 1
        self.stats.lp_value = z
        tol = 1e-9 * max(1.0, abs(z))
        for a in (SMOOTHING, 0.0):
            sep = pi if a == 0.0 or self.center is None else a * self.center + (1.0 - a) * pi
            found = self.price_at(sep)
            if found is None:
                return True
            new = [r for r in found.routes if self.net.route_travel(r) - float(pi[list(r)].sum()) - mu < -tol]
            added = sum(self.master.add(r, self.net.route_travel(r)) for r in new[:per_round])
            self.stats.columns += added
            if _DEBUG:
                print(
                    f"  r{self.stats.rounds} z={z:.3f} a={a:.2f} lab={found.labels} min={found.min_cost:.3f} "
                    f"mu={mu:.3f} add={added} best={self.best:.3f}"
                )
            if added:
                return False
            if sep is pi:
                break
        if not self.master.partitioning:  # the covering LP is solved: on to the partitioning LP
            self.master.partition()
            return False
        self.stats.converged = True
        return True


def colgen_lower_bound(
    instance: Instance,
    objective: str | Objective = "travel_time",
    *,
    time_limit: float = 10.0,
    ng_size: int | None = None,
    target: float | None = None,
    routes: Sequence[Sequence[int]] = (),
) -> LowerBound | None:
    """The column-generation bound on ``objective`` for every valid plan (module docstring):
    ``travel_time``, ``rate_aware`` and ``weighted`` with a travel weight ``a > 0``; ``None``
    for the others and when no pricing round finished in ``time_limit`` seconds.
    ``target``: a value of the objective at which to stop (a plan's); ``routes``: a plan's
    routes as first columns (:func:`colgen_travel_bound`)."""
    obj = objective if isinstance(objective, Objective) else Objective(objective)
    a, b = obj.coefficients
    if not (a > 0 and math.isfinite(a) and math.isfinite(b) and b >= 0):
        return None
    travel_target = None if target is None else target / a  # b·makespan ≥ 0: the travel needs no more
    lb, _ = colgen_travel_bound(instance, time_limit, ng_size=ng_size, target=travel_target, routes=routes)
    if lb is None or math.isinf(lb.bound):
        return lb
    value = combine(instance, lb.bound, a, b)
    return LowerBound(value, lb.proven, KIND, lb.seconds)


def _lagrangian(pi: np.ndarray, robots: int, min_cost: float) -> float:
    """``Σ π + K·min reduced cost``, less a rounding margin (the sums are of floats);
    ``inf`` when no route exists at all (then no plan does)."""
    if math.isinf(min_cost):
        return math.inf
    raw = float(np.sum(pi)) + robots * float(min_cost)
    scale = float(np.sum(np.abs(pi))) + robots * abs(min_cost)
    return float(raw - 1e-9 * max(1.0, scale))


def _artificial_cost(net: Network) -> float:
    """A cost no cover of real routes reaches: every node's own round trip is at most twice the
    longest arc, and the artificial column pays more than all of them together."""
    return 2.0 * (net.n + 1) * (float(net.travel.max()) + 1.0)
