"""Charging stops as tasks the engine plans (``docs/design/charging.md``).

An engine knows windows, collisions, resources and pairs exactly but not energy. A charge is
a stay at a charger's place for a time, so once it is known *which robot* charges *where*,
*for how long* and *about when*, it is a visit node like any other: a :class:`ChargeTask`
becomes a node at the charger (:func:`charge_instance`) that only its robot may serve, with a
service of the charge's length, a window around the time it is wanted, the charger's conflicts
(a charge takes part in the interference rule like a service) and the charger's capacity as a
resource over the charge nodes at it. The engine then plans the routes *with* the charges —
moving tasks to other robots where a charge takes the time a window needed — and
:func:`from_charge_plan` reads the charge nodes back as :class:`~beamroute.battery.Charge`\\ s.

Which charges a plan needs comes from the plan without batteries (:func:`wanted_tasks`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..battery import Charge
from ..charging import charger_conflicts, extended_places, route_timeline
from ..fleet import Robot
from ..instance import Instance
from ..plan import Plan
from ..shift_rules import Resource
from .charge_stops import place_charges

__all__ = [
    "ChargeTask",
    "wanted_tasks",
    "upfront_tasks",
    "LENGTH_MARGIN",
    "HEADROOM",
    "FULL_SHARE",
    "WINDOW_SHARE",
    "charge_instance",
    "from_charge_plan",
    "with_charge_nodes",
]


#: a charge task lasts this share longer than the charge it comes from: the route it joins may
#: change (a stay longer than needed is cut afterwards, :func:`~.charge_stops.trim_charges`)
LENGTH_MARGIN = 0.25
#: a robot that needs no charge but would end with less than this share of its usable energy
#: gets a charge task of this share of a full charge anyway: the next run may move tasks to it
#: (one it does not need is removed afterwards, :func:`~.charge_stops.trim_charges`)
HEADROOM = 0.25
#: a charge task lasts at least this share of a full charge (reserve to capacity) at the
#: fastest charger: the route it joins may need more than the plan it came from
FULL_SHARE = 0.5
#: a charge task may start this share of the depot window before or after the time it is wanted
WINDOW_SHARE = 0.15


@dataclass(frozen=True)
class ChargeTask:
    """Robot ``robot`` (0-based) charges at charger ``charger`` for ``length`` seconds, starting
    within ``window`` (seconds), at best about ``at``."""

    robot: int
    charger: int
    length: float
    window: tuple[float, float]
    at: float


def wanted_tasks(instance: Instance, plan: Plan, scheme: str) -> list[ChargeTask]:
    """The charges ``plan`` (of ``instance``, with or without charges) wants, as tasks, robot by
    robot in time order (the numbering of :func:`with_charge_nodes`).

    A route the energy-only stops of :func:`~.charge_stops.place_charges` can keep above its
    reserve gives its stops (:data:`LENGTH_MARGIN` longer). One they cannot — no charger is in
    reach before the battery runs low — gets full charges spread evenly over its time away, as
    many as the energy it lacks needs: the engine then plans the route around them."""
    e0, l0 = (float(v) for v in instance.depot_window)
    W = WINDOW_SHARE * (l0 - e0)
    out: list[ChargeTask] = []
    if not instance.chargers:
        return out

    def task(k: int, c: int, length: float, at: float) -> ChargeTask:
        lo, hi = max(e0, at - W), min(l0, at + W)
        return ChargeTask(k, c, length, (lo, max(lo, hi)), min(max(at, e0), l0))

    for k in range(instance.robots):
        bat = instance.batteries[k] if instance.batteries is not None else None
        if bat is None:
            continue
        usable = bat.capacity_wh - bat.reserve_wh
        best = max(range(len(instance.chargers)), key=lambda c: instance.chargers[c].rate_w)
        full = usable * 3600.0 / instance.chargers[best].rate_w
        tl = route_timeline(instance, k, plan.routes[k], plan.start[k], plan.route_charges(k))
        span = tl.back - e0
        done, _ = place_charges(instance, plan, scheme, check=False, robots=(k,))
        if done is not None:
            mine = done.route_charges(k)
            out += [
                task(k, c.charger, max(c.duration * (1.0 + LENGTH_MARGIN), FULL_SHARE * full), c.start) for c in mine
            ]
            if not mine and tl.low is not None and tl.low[0] - bat.reserve_wh < HEADROOM * usable and plan.routes[k]:
                out.append(task(k, best, HEADROOM * full, e0 + span / 2))  # room for tasks moved here
            continue
        lack = bat.reserve_wh - tl.back_energy  # Wh the route as it stands ends short
        m = max(1, math.ceil(lack / usable))
        out += [task(k, best, full, e0 + span * (j + 1) / (m + 1)) for j in range(m)]
    return out


def upfront_tasks(instance: Instance) -> list[ChargeTask]:
    """One full charge (reserve to capacity at its charger) per robot with a battery, as a task
    for the engine's first run when the fleet surely must charge: robot k at charger k mod C (the
    chargers shared out), its window :data:`WINDOW_SHARE` of the shift around its middle. The
    stops not needed are removed afterwards (:func:`~.charge_stops.trim_charges`)."""
    if not instance.chargers or instance.batteries is None:
        return []
    e0, l0 = (float(v) for v in instance.depot_window)
    W, mid = WINDOW_SHARE * (l0 - e0), 0.5 * (e0 + l0)
    out = []
    for k, bat in enumerate(instance.batteries):
        if bat is None:
            continue
        c = k % len(instance.chargers)
        full = (bat.capacity_wh - bat.reserve_wh) * 3600.0 / instance.chargers[c].rate_w
        out.append(ChargeTask(k, c, full, (max(e0, mid - W), min(l0, mid + W)), mid))
    return out


def charge_instance(instance: Instance, tasks: Sequence[ChargeTask]) -> Instance:
    """``instance`` without batteries and with one visit node per charge task (node n + 1 + a for
    the a-th), served only by its robot (module docstring)."""
    n, m = instance.n, len(tasks)
    xy, model = extended_places(instance, [t.charger for t in tasks])
    node_c, char_c = charger_conflicts(instance)
    pairs = [tuple(map(int, p)) for p in np.asarray(instance.conflicts).reshape(-1, 2)]
    for a, t in enumerate(tasks):
        pairs += [(int(v), n + 1 + a) for v in node_c[t.charger]]
        for b in range(a + 1, m):
            u = tasks[b]
            if u.robot != t.robot and u.charger in char_c[t.charger]:
                pairs.append((n + 1 + a, n + 1 + b))
    resources = list(instance.resources)
    for c, ch in enumerate(instance.chargers):
        members = tuple(n + 1 + a for a, t in enumerate(tasks) if t.charger == c)
        if len({tasks[a - n - 1].robot for a in members}) > ch.capacity:
            resources.append(Resource(f"charger {ch.name}", ch.capacity, members))
    own = [[n + 1 + a for a, t in enumerate(tasks) if t.robot == k] for k in range(instance.robots)]
    base = instance.fleet or tuple(Robot() for _ in range(instance.robots))
    fleet = tuple(
        Robot(rob.speed, rob.start_xy, (*(rob.tasks or range(1, n + 1)), *own[k]), rob.name)
        for k, rob in enumerate(base)
    )
    names = instance.task_names or ("",) * n
    return instance.replace(
        xy=xy,
        service=np.r_[instance.service, [t.length for t in tasks]],
        windows=np.vstack([instance.windows, np.array([t.window for t in tasks], dtype=float).reshape(m, 2)]),
        travel_model=model,
        network=None,
        conflict_spec={},
        conflicts=np.unique(np.array(sorted(pairs), dtype=np.int64).reshape(-1, 2), axis=0),
        fleet=fleet,
        late_weight=None if instance.late_weight is None else np.r_[instance.late_weight, np.zeros(m)],
        task_names=(*names, *(f"charge at {instance.chargers[t.charger].name}" for t in tasks)),
        resources=tuple(resources),
        penalty=None if instance.penalty is None else np.r_[instance.penalty, np.full(m, np.inf)],
        batteries=None,
        chargers=(),
    )


def with_charge_nodes(plan: Plan, tasks: Sequence[ChargeTask], n: int) -> tuple[tuple[int, ...], ...]:
    """``plan``'s visit-node routes with the node of each charge task (n + 1 + a for the a-th)
    put in its robot's route before the first node served after the task's time: the warm
    start of the engine on :func:`charge_instance`."""
    out = []
    for k, (r, s) in enumerate(zip(plan.routes, plan.start)):
        route = list(r)
        for at, a in sorted(((t.at, a) for a, t in enumerate(tasks) if t.robot == k), reverse=True):
            route.insert(sum(1 for x in s if x < at), n + 1 + a)
        out.append(tuple(route))
    return tuple(out)


def from_charge_plan(instance: Instance, tasks: Sequence[ChargeTask], plan: Plan) -> Plan:
    """A plan of :func:`charge_instance` as a plan of ``instance``: its charge nodes as
    charges, every time and energy recomputed (:func:`~beamroute.charging.route_timeline`)."""
    n = instance.n
    routes, starts, backs, charges = [], [], [], []
    for k, (r, s) in enumerate(zip(plan.routes, plan.start)):
        real: list[int] = []
        st: list[float] = []
        cs: list[Charge] = []
        for v, t in zip(r, s):
            if v <= n:
                real.append(v)
                st.append(t)
            else:
                task = tasks[v - n - 1]
                cs.append(Charge(task.charger, len(real), float(t), float(t) + task.length, 0.0))
        tl = route_timeline(instance, k, real, st, cs)
        routes.append(tuple(real))
        starts.append(tl.starts)
        backs.append(tl.back)
        charges.append(tl.charges)
    return Plan(tuple(routes), tuple(starts), tuple(backs), tuple(charges))
