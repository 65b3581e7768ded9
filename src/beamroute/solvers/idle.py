"""Robots that may idle (``Instance.robots_may_idle``) on every engine, by one exact reduction.

Every engine plans the paper's rule p1: each of the K robots serves at least one node. An
instance whose robots may idle is solved as the instance with **K − 1 idle slots**: visit
nodes at the depot (the depot's vertex on a lane graph, its row of a travel matrix), open only at
the depot's opening ``[e_0, e_0 + slot_window(instance)]``, with no conflict pairs, no lateness cost and a
service of :data:`IDLE_SERVICE_S` (the format needs a positive service). So a slot can only be
served first on a route, before the robot leaves: a robot that serves only slots stays at the
depot, and a robot that serves nodes takes any slot it is given at no cost (0 s of travel from
and to the depot) — a slot in the middle of a route would be a detour through the depot, which
would let a no-wait robot wait and would be lost when the slot is stripped. So every plan of the original
instance is a plan of the slotted one with the same objective (to :data:`IDLE_SERVICE_S` per
slot) and the other way round: the optima — and every engine's bound — are the same, and the
slots are stripped from the plan afterwards (:func:`without_idle_slots`).

K − 1 slots suffice: at least one robot serves the n ≥ 1 real nodes. A fleet whose robots start
away from the depot (``Robot.start_xy``) is refused: an idle robot there would have to drive
home, which is a different rule.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..instance import Instance
from ..plan import Plan, recomputed_plan
from .options import SolveError
from .result import Result

__all__ = ["IDLE_SERVICE_S", "slot_window", "with_idle_slots", "without_idle_slots", "slotted_routes"]

#: seconds of service of an idle slot: positive as the format requires, far below the
#: validator's time tolerance (1 µs) even summed over every slot of a route
IDLE_SERVICE_S = 1e-9


def slot_window(instance: Instance) -> float:
    """Seconds an idle slot stays open after ``e_0``: half the shortest round trip to a visit
    node (its service included), at most 1 ms — room for every slot on one route, back to back,
    and for the integer scaling of CP-SAT, but no robot can serve a node and be back in time for
    a slot."""
    n = instance.n
    T = instance.travel
    trip = T[0, 1 : n + 1] + np.asarray(instance.service, dtype=float) + T[1 : n + 1, n + 1]
    return float(min(1e-3, 0.5 * trip.min()))


def with_idle_slots(instance: Instance) -> Instance:
    """The p1 instance equivalent to ``instance`` with robots that may idle (module docstring):
    nodes ``n + 1 … n + K − 1`` are idle slots; ``instance`` itself when K = 1.

    Raises:
        SolveError: a robot of the fleet starts away from the depot, or the depot lies outside
            every cell of the network (a slot is a node and must be in a cell).
    """
    n, slots = instance.n, instance.robots - 1
    if slots == 0:
        return instance.replace(robots_may_idle=False)
    if instance.fleet is not None and any(rob.start_xy is not None for rob in instance.fleet):
        raise SolveError(
            "robots_may_idle: a robot of the fleet starts away from the depot (fleet start_xy_m); "
            "robots that may idle are planned only for robots that start at the depot",
            field="robots_may_idle",
        )
    depot = np.asarray(instance.depot_xy, dtype=float)
    if instance.network is not None and not instance.network.in_cells(depot.reshape(1, 2))[0]:
        raise SolveError(
            "robots_may_idle: the depot lies outside every cell, so an idle robot cannot be "
            "planned as a stay at the depot",
            field="robots_may_idle",
        )
    keep = np.r_[np.arange(1, n + 1), np.zeros(slots, dtype=np.int64)]  # 0: a node at the depot
    late = None if instance.late_weight is None else np.r_[instance.late_weight, np.zeros(slots)]
    fleet = None
    if instance.fleet is not None:
        extra = tuple(range(n + 1, n + slots + 1))
        fleet = tuple(
            dataclasses.replace(rob, tasks=None if rob.tasks is None else (*rob.tasks, *extra))
            for rob in instance.fleet
        )
    return instance.replace(
        xy=np.vstack([instance.xy, np.tile(depot, (slots, 1))]),
        service=np.r_[instance.service, np.full(slots, IDLE_SERVICE_S)],
        windows=np.vstack(
            [
                instance.windows,
                np.tile(
                    [float(instance.depot_window[0]), float(instance.depot_window[0]) + slot_window(instance)],
                    (slots, 1),
                ),
            ]
        ),
        travel_model=None if instance.travel_model is None else instance.travel_model.restrict(keep),
        late_weight=late,
        penalty=None if instance.penalty is None else np.r_[instance.penalty, np.full(slots, np.inf)],
        fleet=fleet,
        robots_may_idle=False,
        task_names=None if instance.task_names is None else (*instance.task_names, *[""] * slots),
    )


def slotted_routes(routes: tuple[tuple[int, ...], ...], n: int) -> tuple[tuple[int, ...], ...]:
    """Routes of the original instance (some may be empty: idle robots) as routes of the
    slotted one: a slot first on every empty route, the slots left over first on route 1."""
    free = list(range(n + 1, n + len(routes)))
    out = []
    for r in routes:
        out.append(tuple(r) if r else (free.pop(),))
    if free:
        out[0] = (*free, *out[0])
    return tuple(out)


def without_idle_slots(result: Result, instance: Instance) -> Result:
    """``result`` of the slotted instance of :func:`with_idle_slots` as a result of
    ``instance``: the slots left out of every route, the times recomputed from the routes that
    remain (a slot first or last on a route moves nothing by more than :data:`IDLE_SERVICE_S`;
    an empty route returns at ``e_0``)."""
    plan = result.plan
    if plan is None or instance.robots == 1:
        return result
    n, e0 = instance.n, float(instance.depot_window[0])
    routes, starts, returns = [], [], []
    for r, s, back in zip(plan.routes, plan.start, plan.returns):
        kept = [(v, t) for v, t in zip(r, s) if v <= n]
        routes.append(tuple(v for v, _ in kept))
        starts.append(tuple(t for _, t in kept))
        returns.append(back if kept else e0)
    stripped = recomputed_plan(instance, Plan(tuple(routes), tuple(starts), tuple(returns)))
    return dataclasses.replace(result, plan=stripped)
