"""Cheap, valid lower bounds on the objective of any plan, for the engines that prove nothing.

:func:`quick_lower_bound` bounds the total travel time, the makespan or their weighted sum of
*every* plan that passes :func:`beamroute.verify.plan_checks.validate` — under MP-CUA and MP-CA (MP-CA only
adds the collision constraints col1–col4, so a bound of MP-CUA holds for MP-CA), with and
without waiting (SPEC §4). It is what the heuristic reports as ``bound`` (the gap then
measures the heuristic against a proof, not against another heuristic). All values in seconds.

* ``travel_time`` (paper objective ``Σ T_ij x_ij``): the **assignment relaxation** of p1–p4.
  Rows are K depot *departures* and the n visit nodes, columns the n visit nodes and K depot
  *returns*; every row is matched to one column (a successor) and every column to one row (a
  predecessor). A plan — K routes, every visit node once (p3–p4), every robot serving at least
  one node (p1; SPEC §3: the arc ``0 → n+1`` is not allowed, so departure → return cells are
  forbidden) — is such a matching with the same cost; the matching may also close subtours,
  which is all it relaxes (and the times). Solved exactly by
  :func:`~beamroute.solvers.assignment.assignment` (compiled; the algorithm of
  :func:`scipy.optimize.linear_sum_assignment`), O((n + K)³) worst case, ~90 ms at n = 1000.
  Arcs that no valid plan can use because of the windows are forbidden as well
  (:func:`usable_arcs`): only provably unusable arcs, with the validator's tolerances.
  Forbidden cells get a finite cost above any matching of allowed ones; a matching that
  still uses one proves that no plan exists (``math.inf``).
* ``makespan`` (:meth:`Plan.makespan`: the latest *absolute* return time): the larger of
  (a) ``max_j earliest_j + w_j + T_j,n+1`` with ``earliest_j = max(e_j, e_0 + T_0j)`` — the
  robot that serves j cannot start it before it can reach it (tw_arriv1–2, tw4) nor come back
  sooner — here ``T_0j`` and ``T_j,n+1`` are the *shortest* times over any chain of legs
  (:meth:`~beamroute.instance.Instance.shortest_travel`: the travel itself when it satisfies
  the triangle inequality — euclidean, lane graph, a closed matrix — its Floyd–Warshall
  closure for a matrix with ``closure="none"``, where a detour through other nodes can be
  faster than the direct leg) — and (b)
  ``e_0 + (LB_travel + Σ w_i) / K``: every robot leaves at ``e_0`` and its return minus
  ``e_0`` is at least its travel plus its service (waiting only adds), the longest of the K
  routes is at least their mean, and the K routes together travel at least ``LB_travel``.
* ``weighted`` (``a·travel + b·makespan``, ``a, b ≥ 0``): ``a·LB_travel + b·LB_makespan`` —
  each part bounds its own term of every plan.

Mixed fleets (``docs/fleet.md``): every ``T_ij`` above is the least time any robot that may
serve both ends takes on the arc (row 0: from that robot's start; no robot: the arc is
forbidden), and the no-wait "arrives too early" tests use the most time any such robot takes
(:func:`beamroute.feasibility.travel_range`): each plan's arcs then cost at least what the
relaxation charges, and only arcs no robot can use are removed. Robot k's start-to-j time is
a lower bound on its arrival at j, so ``earliest_j`` stays valid.

Tolerances: :func:`validate` accepts every time to within ``TIME_TOL`` (1 µs) of its exact
value, and under no-wait the errors can add up along a route; every time comparison here
therefore gives away ``(n + 3)·TIME_TOL`` (at most a few ms), so the bound holds for every
plan the validator accepts, not only for exactly timed ones.

Optional tasks (``Instance.penalty``; a plan may drop them): the relaxation above assumes every
node served, so it bounds nothing there. :func:`quick` then bounds the travel of every plan by the
assignment relaxation of the *mandatory* nodes with one robot and no window pruning, on metric
travel (the triangle inequality) and a homogeneous fleet: drop the optional nodes from a plan's
routes (shortcuts never lengthen a route) and join the K routes through the depot into one (each
join ``last → depot → first`` is at least ``last → first``); that one route is a matching of the
relaxation. The makespan part is the makespan bound above over the mandatory nodes with all K
robots (an optional node may be dropped, so it bounds nothing; that travel bound serves the
mean). Otherwise the bound is 0 (and ``e_0`` for the makespan): valid, and honest about knowing
nothing.

Above :data:`MAX_BOUND_NODES` visit nodes the dense (n + K)² matrix and its assignment get
heavy (n = 3000: 72 MB and ~0.3 s; n = 10 000 would need 0.8 GB): :func:`quick_lower_bound`
returns ``None`` there.

:func:`beamroute.solvers.lns.bound.heuristic_bound` is what the heuristic reports after its
search: this quick bound and, with ``bound_time > 0``, also CP-SAT's routing relaxation
(:func:`beamroute.solvers.cpsat.relaxation.lower_bound`), whichever is larger.
"""

from __future__ import annotations

import math

import numpy as np

from ..feasibility import subinstance, travel_range
from ..instance import Instance
from ..objective import Objective
from ..plan import TIME_TOL
from .assignment import assignment
from .result import LowerBound

__all__ = [
    "CLAMP_FROM",
    "MAX_BOUND_NODES",
    "clamp_windows",
    "reachable_horizon",
    "time_magnitude",
    "latest_starts",
    "combine",
    "makespan_lower_bound",
    "quick",
    "quick_lower_bound",
    "travel_lower_bound",
    "usable_arcs",
]

#: Above this many visit nodes :func:`quick_lower_bound` returns ``None`` (dense O(n²) memory).
MAX_BOUND_NODES = 3000


def reachable_horizon(instance: Instance) -> float:
    """A service start no plan needs to exceed, seconds: ``max(e_0, max_j e_j) + Σ_j w_j +
    (n + 1)·max T`` (the latest opening, all the service and the longest possible travel chain).

    Why it is safe, for every scheme, with and without waiting: take any valid plan and fix its
    routes and, for every conflict pair, which node it serves first. The earliest times that
    respect those orders and the window openings are no later than the plan's (so they keep
    every window, the return and the collision order) and do not raise the travel time, the
    makespan or their weighted sum (without waiting the times are fixed by the routes); each is a
    longest chain of openings, services and travels in which a node appears at most once, so it
    is at most this horizon. Windows closing later can therefore be closed here
    (:func:`clamp_windows`) without losing any optimal plan.
    """
    n = instance.n
    e0 = float(instance.depot_window[0])
    latest_open = max(e0, float(instance.windows[:, 0].max())) if n else e0
    return latest_open + float(instance.service.sum()) + (n + 1) * float(instance.travel.max())


#: windows closing no later than this (seconds, ~11.6 days) are left as they are by
#: :func:`clamp_windows`: they hold no numerical danger, and leaving them keeps every engine's
#: model — and so which of several optimal plans it returns — what it was.
CLAMP_FROM = 1e6


#: objectives that starting every service no later never makes worse (the argument of
#: :func:`reachable_horizon`); others (``rate_aware``: an earlier start can add an overlap)
#: keep their windows when waiting is allowed.
_EARLIER_NEVER_WORSE = frozenset({"travel_time", "makespan", "weighted"})


def clamp_windows(instance: Instance, objective: str = "travel_time") -> Instance:
    """``instance`` with every window that closes later than both :func:`reachable_horizon`
    and :data:`CLAMP_FROM` closed at the horizon, and such a depot window closed one service
    and one travel after it; the same object when there is none. Huge or unbounded-like
    windows (``[0, 1e15]``, a depot window to 1e300 s) become numbers the engines' integer
    scaling and big-M rows hold; the optimum is unchanged (:func:`reachable_horizon`). With
    waiting and an ``objective`` kind outside travel time, makespan and weighted, that argument
    does not hold and the instance is returned as it is."""
    if instance.allow_wait and objective not in _EARLIER_NEVER_WORSE:
        return instance
    H = reachable_horizon(instance) + 1.0  # + 1 s: no rounding of the sum can matter
    back = H + float(instance.all_service.max()) + float(instance.travel.max())
    e0, l0 = (float(v) for v in instance.depot_window)
    windows = np.asarray(instance.windows, dtype=float)
    late = windows[:, 1] > max(H, CLAMP_FROM)
    depot_late = l0 > max(back, CLAMP_FROM)
    if not late.any() and not depot_late:
        return instance
    clamped = windows.copy()
    clamped[late, 1] = H
    return instance.replace(windows=clamped, depot_window=[e0, back if depot_late else l0])


def time_magnitude(instance: Instance) -> float:
    """The largest time an engine handles on ``instance``, seconds: the largest window end or
    depot window end (absolute) and the longest possible travel sum ``(n + K)·max T``. A soft
    window's close counts as its finite ``l_i`` (where lateness starts): its service
    still starts before the depot closes."""
    win = np.abs(np.vstack([np.asarray(instance.depot_window, dtype=float)[None], instance.windows]))
    return max(float(win.max()), (instance.n + instance.robots) * float(instance.travel.max()))


def latest_starts(instance: Instance) -> np.ndarray:
    """``[n]`` seconds: no valid plan starts visit node i later than this — its window close
    and, for every node, the depot close ``l_0`` minus its service and the shortest way back
    (:func:`beamroute.feasibility.travel_range`; a mixed fleet: the fastest robot). For a soft
    window (``Instance.late_weight > 0``: close ``inf`` in ``all_windows``) it is the
    reachable end the exact engines' big-M rows and integer domains use."""
    return _time_bounds(instance)[1][1:]


def _margin(instance: Instance) -> float:
    """Seconds every time comparison gives away: the validator's tolerance, summed over a route."""
    return (instance.n + 3) * TIME_TOL


def _time_bounds(instance: Instance) -> tuple[np.ndarray, np.ndarray]:
    """``[n + 1]`` earliest and latest possible service start of every visit node (index 0 unused),
    exact seconds (without the tolerance margin)."""
    n, w = instance.n, instance.all_service
    Ts = travel_range(instance, shortest=True)[0]  # no way to j is shorter than Ts_0j, none back than Ts_j,n+1
    e0, l0 = (float(v) for v in instance.depot_window)
    win = instance.all_windows
    lo = np.maximum(win[: n + 1, 0], e0 + Ts[0, : n + 1])
    hi = np.minimum(win[: n + 1, 1], l0 - w[: n + 1] - Ts[: n + 1, n + 1])  # must still get back
    lo[0], hi[0] = e0, e0
    return lo, hi


def usable_arcs(instance: Instance) -> np.ndarray | None:
    """``[n + 1, n + 2]`` bool: arc i → j (0 the start depot, n + 1 the end depot) can be on
    some valid plan, as far as the windows alone tell; ``None`` if some node has no possible
    service start at all (then no plan exists).

    Forbidden (besides i → i and 0 → n + 1), each with the margin of the module docstring:
    ``lo_i + w_i + T_ij > hi_j`` (j cannot be served in time after i; both timing rules),
    and without waiting also ``hi_i + w_i + T_ij < e_j`` (the robot would arrive before j's
    window opens, and may not wait) and, for a first node, ``e_0 + T_0j < e_j``. Here
    ``lo_i = max(e_i, e_0 + T*_0i)`` and ``hi_i = min(l_i, l_0 − w_i − T*_i,n+1)`` with ``T*``
    the shortest travel (module docstring); the arcs themselves use their own ``T_ij``.
    """
    n, w = instance.n, instance.all_service
    T, T_hi = travel_range(instance)  # a mixed fleet: the least / most time any robot takes (one matrix if not)
    m = _margin(instance)
    lo, hi = _time_bounds(instance)
    if np.any(lo[1:] > hi[1:] + 2 * m):
        return None
    e = instance.all_windows[:, 0]
    l0 = float(instance.depot_window[1])
    hi_all = np.r_[hi, l0]  # columns: 0 (unused), visit nodes 1..n, end depot n + 1
    arrive_lo = lo[:, None] + w[: n + 1, None] + T[: n + 1, :]
    ok = arrive_lo <= hi_all[None, :] + 2 * m
    if not instance.allow_wait:
        arrive_hi = hi[:, None] + w[: n + 1, None] + T_hi[: n + 1, :]
        arrive_hi[0, :] = lo[0] + T_hi[0, :]  # a first node is served at exactly e_0 + T_0j
        ok[:, 1 : n + 1] &= arrive_hi[:, 1 : n + 1] >= e[None, 1 : n + 1] - 2 * m
    return ok & _structural_arcs(n)


def _structural_arcs(n: int) -> np.ndarray:
    """``[n + 1, n + 2]`` bool: the arcs any plan may use at all — none into the start depot,
    no ``0 → n + 1`` (every robot serves a node, p1), no ``i → i``."""
    ok = np.ones((n + 1, n + 2), dtype=bool)
    ok[:, 0] = False
    ok[0, n + 1] = False
    idx = np.arange(1, n + 1)
    ok[idx, idx] = False
    return ok


def travel_lower_bound(instance: Instance, prune: bool = True) -> float | None:
    """Assignment-relaxation lower bound on the total travel time ``Σ T_ij`` (seconds) of every
    valid plan (module docstring); ``math.inf`` if the windows leave no plan at all, ``None``
    above :data:`MAX_BOUND_NODES` nodes. ``prune=False``: without the window-based arc removal."""
    n, K = instance.n, instance.robots
    if n > MAX_BOUND_NODES:
        return None
    T = travel_range(instance)[0]
    if prune:
        ok = usable_arcs(instance)
        if ok is None:
            return math.inf
    else:
        ok = _structural_arcs(n)
    # rows: K departures (all like row 0), then nodes 1..n; columns: nodes 1..n, then K returns
    rows = np.r_[np.zeros(K, dtype=np.int64), np.arange(1, n + 1)]
    cols = np.r_[np.arange(1, n + 1), np.full(K, n + 1, dtype=np.int64)]
    cost = T[np.ix_(rows, cols)]
    allowed = ok[np.ix_(rows, cols)] & np.isfinite(cost)  # inf: no robot of a mixed fleet may use the arc
    big = (n + K + 1) * (float(T[np.isfinite(T)].max()) + 1.0)  # more than any matching of allowed cells costs
    cost = np.where(allowed, cost, big)
    c = assignment(cost)  # every cell finite (big, not inf): a perfect matching exists
    assert c is not None
    r = np.arange(len(cost))
    if not np.all(allowed[r, c]):
        # no matching of usable arcs: with pruning, no plan can exist (without, n >= K always has one)
        return math.inf if prune else None
    return float(cost[r, c].sum())


def makespan_lower_bound(instance: Instance, travel_bound: float | None = None) -> float:
    """Lower bound on :meth:`Plan.makespan` (the latest absolute return time, seconds) of every
    valid plan: the max of (a) the earliest return via the hardest node and (b) ``e_0`` plus the
    mean route duration ``(travel_bound + Σ w_i) / K`` (module docstring). Without a
    ``travel_bound`` (b) uses 0 travel."""
    n, K, w = instance.n, instance.robots, instance.all_service
    Ts = travel_range(instance, shortest=True)[0]  # the fastest way back from j, also past other nodes
    e0 = float(instance.depot_window[0])
    m = _margin(instance)
    lo, _ = _time_bounds(instance)
    via = float(np.max(lo[1:] + w[1 : n + 1] + Ts[1 : n + 1, n + 1]))
    tb = travel_bound if travel_bound is not None and math.isfinite(travel_bound) else 0.0
    mean = e0 + (tb + float(np.sum(instance.service))) / K
    return max(via, mean, e0) - m


def quick_lower_bound(instance: Instance, objective: str | Objective = "travel_time") -> LowerBound | None:
    """A lower bound (seconds) on the objective of every plan that passes ``validate``, under
    both schemes and both timing rules; cheap (~40 ms at n = 1000).

    Args:
        objective: an :class:`~beamroute.objective.Objective` or a kind name: ``travel_time``
            (assignment relaxation), ``makespan`` (latest return time) or ``weighted``
            (``a·travel + b·makespan``).

    Returns:
        The bound (``bound = math.inf`` when the windows prove that no plan exists; ``kind``
        ``assignment``); ``None`` above :data:`MAX_BOUND_NODES` visit nodes. See the module
        docstring for why it is valid.
    """
    obj = objective if isinstance(objective, Objective) else Objective(objective)
    value = quick(instance, *obj.coefficients)[0]
    return None if value is None else LowerBound(value, True, "assignment")


def quick(instance: Instance, a: float, b: float) -> tuple[float | None, float | None]:
    """(bound on ``a·travel + b·makespan``, bound on the travel) — see :func:`quick_lower_bound`."""
    if instance.n > MAX_BOUND_NODES or not (math.isfinite(a) and math.isfinite(b) and a >= 0 and b >= 0):
        return None, None
    if instance.penalty is not None:  # optional tasks (module docstring)
        mb = _mandatory_travel_bound(instance)
        return a * mb + (b * _mandatory_makespan_bound(instance, mb) if b else 0.0), mb
    tb = travel_lower_bound(instance)
    if tb is None or math.isinf(tb):
        return tb, tb
    return combine(instance, tb, a, b), tb


def _mandatory_makespan_bound(instance: Instance, travel_bound: float) -> float:
    """A lower bound (seconds) on the makespan of every plan of an instance with optional tasks:
    :func:`makespan_lower_bound` of its mandatory nodes with all K robots (every mandatory node is
    served and the K routes' travel is at least ``travel_bound``); ``e_0`` when the fleet is
    mixed or every node optional."""
    must = [v for v in range(1, instance.n + 1) if not instance.optional[v]]
    e0 = float(instance.depot_window[0])
    if not must or not instance.is_homogeneous:
        return e0
    sub = subinstance(instance, must).replace(robots=instance.robots, robots_may_idle=True, fleet=None)
    return max(e0, makespan_lower_bound(sub, travel_bound))


def _mandatory_travel_bound(instance: Instance) -> float:
    """A lower bound (seconds) on the travel of every plan of an instance with optional tasks:
    the one-robot, unpruned assignment relaxation of its mandatory nodes (module docstring);
    0 when travel is not metric, the fleet mixed, or every node optional."""
    must = [v for v in range(1, instance.n + 1) if not instance.optional[v]]
    if not must or not instance.metric or not instance.is_homogeneous:
        return 0.0
    sub = subinstance(instance, must).replace(robots=1, robots_may_idle=False, fleet=None)
    tb = travel_lower_bound(sub, prune=False)
    return 0.0 if tb is None or not math.isfinite(tb) else max(tb, 0.0)


def combine(instance: Instance, tb: float, a: float, b: float) -> float:
    """The bound on ``a·travel + b·makespan`` from a bound ``tb`` on the travel (seconds)."""
    out = 0.0
    if a:
        out += a * tb
    if b:
        out += b * makespan_lower_bound(instance, tb)
    return out
