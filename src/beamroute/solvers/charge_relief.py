"""Room for a charge: one task moved off a route (``docs/design/charging.md``).

When no charging stop fits a route (:func:`~.charge_stops.place_charges`) — the detour and the
charge push a later task past its window, the chargers are busy — the route has too much to
do. :func:`relieve` takes one of its tasks (not one of a pickup–delivery pair) to the cheapest
place on another robot's route that keeps the whole plan valid and that robot above its
reserve, or drops it if it is optional; the stops are then tried again.
"""

from __future__ import annotations

import time

from ..battery import Charge
from ..charging import Timeline, route_timeline, stop_travel
from ..instance import Instance
from ..plan import TIME_TOL, Plan
from ..verify.plan_checks import validate

__all__ = ["relieve", "first_late", "route_misses", "with_route", "MAX_MOVES", "MAX_PLACES"]

#: tasks of the route tried, the cheapest to take off first
MAX_MOVES = 20
#: places on other routes tried per task (by added travel), each validated
MAX_PLACES = 24


def with_route(plan: Plan, k: int, route: tuple[int, ...], starts, back: float, charges) -> Plan:
    """``plan`` with robot ``k``'s route, starts, return and charges replaced."""
    K = plan.n_robots
    return Plan(
        tuple(route if q == k else plan.routes[q] for q in range(K)),
        tuple(tuple(starts) if q == k else plan.start[q] for q in range(K)),
        tuple(back if q == k else plan.returns[q] for q in range(K)),
        tuple(tuple(charges) if q == k else plan.route_charges(q) for q in range(K)),
    )


def _shifted(charges, at: int, by: int) -> list[Charge]:
    """``charges`` with every ``after`` beyond ``at`` moved by ``by`` (a node taken off or put
    in at position ``at``)."""
    return [Charge(c.charger, c.after + by if c.after > at else c.after, c.start, c.end, c.wh) for c in charges]


def route_misses(instance: Instance, route, tl: Timeline) -> str:
    """Why a route timed as ``tl`` misses a window or the depot's close (``""``: it does not): a
    check of one route, before the validator judges the whole plan."""
    win = instance.all_windows
    for v, t in zip(route, tl.starts):
        if t > win[v, 1] + TIME_TOL:
            return f"window: node {v} served at {t:.6f} s after its window closes at {win[v, 1]:g} s"
    if route and tl.back > float(instance.depot_window[1]) + TIME_TOL:
        return f"return: back at {tl.back:.6f} s, after l_0 = {float(instance.depot_window[1]):g} s"
    return ""


def _ok(instance: Instance, plan: Plan, scheme: str) -> bool:
    return not [v for v in validate(instance, plan, scheme) if v.kind != "energy"]


def first_late(instance: Instance, route, tl: Timeline) -> int | None:
    """The position on ``route`` of the first node ``tl`` serves after its window closes."""
    win = instance.all_windows
    return next((i for i, (v, t) in enumerate(zip(route, tl.starts)) if t > win[v, 1] + TIME_TOL), None)


def relieve(
    instance: Instance, plan: Plan, k: int, scheme: str, deadline: float | None = None, late: int | None = None
) -> Plan | None:
    """``plan`` with one task of robot ``k`` moved to another robot or dropped (module
    docstring), or ``None`` when no move keeps the plan valid. ``late``: the position of the
    node the cheapest stop made late; the tasks up to it, whose removal brings it earlier, are
    tried first."""
    route, starts = plan.routes[k], plan.start[k]
    paired = {v for pd in instance.pickup_delivery for v in (pd.pickup, pd.delivery)}
    T = stop_travel(instance, k)
    n = instance.n
    w = instance.all_service

    def saving(i: int) -> float:
        prev = route[i - 1] if i else 0
        nxt = route[i + 1] if i + 1 < len(route) else n + 1
        v = route[i]
        return float(T[prev, v] + w[v] + T[v, nxt] - T[prev, nxt])

    order = sorted(
        (i for i, v in enumerate(route) if v not in paired),
        key=lambda i: (late is not None and i > late, -saving(i)),
    )
    for i in order[:MAX_MOVES]:
        if deadline is not None and time.perf_counter() > deadline:
            return None
        v = route[i]
        short = route[:i] + route[i + 1 :]
        cs = _shifted(plan.route_charges(k), i, -1)
        tl = route_timeline(instance, k, short, starts[:i] + starts[i + 1 :], cs)
        base = with_route(plan, k, short, tl.starts, tl.back, tl.charges)
        if instance.optional[v] and _ok(instance, base, scheme):
            return base
        places = []
        for q in range(plan.n_robots):
            if q == k or q >= instance.robots or not instance.may_serve(q, v):
                continue
            Tq, r = stop_travel(instance, q), plan.routes[q]
            for pos in range(len(r) + 1):
                prev = r[pos - 1] if pos else 0
                nxt = r[pos] if pos < len(r) else n + 1
                places.append((float(Tq[prev, v] + Tq[v, nxt] - Tq[prev, nxt]), q, pos))
        places.sort()
        e_v = float(instance.all_windows[v, 0])
        for _, q, pos in places[:MAX_PLACES]:
            r, s = plan.routes[q], plan.start[q]
            longer = (*r[:pos], v, *r[pos:])
            tq = route_timeline(instance, q, longer, (*s[:pos], e_v, *s[pos:]), _shifted(plan.route_charges(q), pos, 1))
            if route_misses(instance, longer, tq):
                continue
            bat = instance.batteries[q] if instance.batteries is not None else None
            if bat is not None and tq.low is not None and tq.low[0] < bat.reserve_wh:
                continue  # never make room on one robot by leaving another short
            cand = with_route(base, q, longer, tq.starts, tq.back, tq.charges)
            if _ok(instance, cand, scheme):
                return cand
    return None
