"""Routes with charging stops: travel to the chargers, the timeline and the energy of a route
(``docs/formats.md``, "Batteries and charging"; the model in :mod:`beamroute.battery`).

A route with charges is a sequence of *stays*: its visit nodes in order, and each
:class:`~beamroute.battery.Charge` between the ``after``-th and the next. :func:`route_timeline`
times it exactly as :func:`beamroute.plan.recomputed_times` times a route without charges — a
service starts on arrival (no-wait) or at its stated start if that is later (``allow_wait``);
a charge starts at its stated start if that is later than the arrival where robots may wait
for the charger (``allow_wait``, or the charger's ``queue``, the default: a robot waits for a
busy charger also where services start on arrival), else on arrival, and lasts its stated
duration — and follows the battery: ``wh_per_m`` times the metres of every arc (the robot's
travel seconds times its speed), ``wh_per_service_s`` times every service, and the charge
gained ``min(rate_w · duration / 3600, capacity_wh − energy on arrival)``.

Travel to a charger comes from the instance's own travel model extended by the chargers'
places (:func:`stop_travel`): every robot's speed, start and lane limits apply as for a node.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .battery import Charge
from .instance import Instance
from .instance_conflicts import model_pairs
from .instance_fields import InstanceError
from .travel import GraphTravel, MatrixTravel, TravelModel

__all__ = ["Timeline", "extended_places", "stays", "stop_travel", "charger_conflicts", "route_timeline", "ENERGY_TOL"]

#: Absolute tolerance on energies (Wh) in the checks.
ENERGY_TOL = 1e-6


def extended_places(instance: Instance, chargers: Sequence[int]) -> tuple[np.ndarray, TravelModel | None]:
    """Positions ``[n + m, 2]`` and the travel model of ``instance`` with one more visit node at
    the place of each charger of ``chargers`` (0-based, repeats allowed), node n + 1 + a for the
    a-th: every robot's speed, start and lane limits apply to them as to a node."""
    chs = [instance.chargers[c] for c in chargers]
    xy = np.vstack([instance.xy, np.array([ch.xy for ch in chs], dtype=float).reshape(len(chs), 2)])
    model = instance.travel_model
    if isinstance(model, MatrixTravel):
        model = model.restrict([*range(1, instance.n + 1), *(int(ch.node) for ch in chs if ch.node is not None)])
    elif isinstance(model, GraphTravel):
        verts = [int(model.node_vertex[ch.node - 1]) if ch.node is not None else ch.vertex for ch in chs]
        model = GraphTravel(
            model.graph, np.r_[model.node_vertex, np.asarray(verts, dtype=np.int64)], model.depot_vertex
        )
    return xy, model


def _extended(instance: Instance) -> Instance:
    """``instance`` with one more visit node at every charger's place (node n + 1 + c for
    charger c), for travel times only: no rules, no network."""
    C = len(instance.chargers)
    xy, model = extended_places(instance, range(C))
    dw = np.asarray(instance.depot_window, dtype=float)
    return Instance(
        xy=xy,
        service=np.r_[instance.service, np.ones(C)],
        windows=np.vstack([instance.windows, np.tile(dw, (C, 1))]),
        depot_xy=instance.depot_xy,
        depot_window=dw,
        robots=instance.robots,
        speed=instance.speed,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=np.int64),
        allow_wait=instance.allow_wait,
        travel_model=model,
        fleet=instance.fleet,
        robots_may_idle=True,
    )


def stop_travel(instance: Instance, k: int) -> np.ndarray:
    """``[n + 2 + C, n + 2 + C]`` seconds: robot ``k``'s travel among its start (0), the visit
    nodes (1..n), the depot it returns to (n + 1) and the chargers (n + 2 + c). Computed once
    per instance."""
    cache = instance._derived.setdefault("stop_travel", {})
    if k not in cache:
        n, C = instance.n, len(instance.chargers)
        if C == 0:
            cache[k] = instance.robot_travel(k)
        else:
            if "extended" not in instance._derived:
                instance._derived["extended"] = _extended(instance)
            T = instance._derived["extended"].robot_travel(k)  # start, 1..n, chargers, end
            order = np.r_[0 : n + 1, n + C + 1, n + 1 : n + C + 1]
            M = np.array(T[np.ix_(order, order)])
            M.setflags(write=False)
            cache[k] = M
    return np.asarray(cache[k])


def charger_conflicts(instance: Instance) -> tuple[tuple[tuple[int, ...], ...], tuple[tuple[int, ...], ...]]:
    """Per charger, the visit nodes whose services conflict with a charge there, and the other
    chargers whose charges do (MP-CA).

    A charger's own ``conflicts`` / ``charger_conflicts`` are used as given. Otherwise, with a
    conflict model, the model's pairs over the nodes and the chargers' places (a charge is a long
    stay at that place, served like a service); without one, a charger at a node has that node's
    conflict partners and no charger conflicts, one at a point none."""
    if "charger_conflicts" in instance._derived:
        return instance._derived["charger_conflicts"]
    n, chargers = instance.n, instance.chargers
    node_c: list[set[int]] = [set() for _ in chargers]
    char_c: list[set[int]] = [set() for _ in chargers]
    spec = instance.conflict_spec
    if chargers and spec.get("model") not in (None, "none") and instance.network is not None:
        xy = np.vstack([instance.xy, np.array([ch.xy for ch in chargers], dtype=float)])
        try:
            pairs = model_pairs(spec, instance.network, xy)
        except InstanceError as exc:
            raise InstanceError("chargers", f"the conflict model cannot place a charger: {exc.reason}") from None
        for i, j in np.asarray(pairs).reshape(-1, 2):
            i, j = int(i), int(j)
            if i > n and j > n:
                char_c[i - n - 1].add(j - n - 1)
                char_c[j - n - 1].add(i - n - 1)
            elif j > n:
                node_c[j - n - 1].add(i)
            elif i > n:
                node_c[i - n - 1].add(j)
    elif chargers:
        partners: dict[int, set[int]] = {}
        for i, j in np.asarray(instance.conflicts).reshape(-1, 2):
            partners.setdefault(int(i), set()).add(int(j))
            partners.setdefault(int(j), set()).add(int(i))
        for c, ch in enumerate(chargers):
            if ch.node is not None:
                node_c[c] = set(partners.get(ch.node, ()))
    out_nodes = tuple(
        ch.conflicts if ch.conflicts is not None else tuple(sorted(node_c[c])) for c, ch in enumerate(chargers)
    )
    out_chargers = tuple(
        ch.charger_conflicts if ch.charger_conflicts is not None else tuple(sorted(char_c[c]))
        for c, ch in enumerate(chargers)
    )
    instance._derived["charger_conflicts"] = (out_nodes, out_chargers)
    return out_nodes, out_chargers


def stays(instance: Instance, route: Sequence[int], charges: Sequence[Charge] = ()) -> list[tuple[int, Charge | None]]:
    """The stops of a route in driving order, start and return left out: ``(v, None)`` for
    visit node ``v``, ``(n + 2 + c, charge)`` for a charge at charger ``c`` — after the route's
    ``after``-th node, those at one place by their ``start`` (the order
    :func:`route_timeline` times them in)."""
    n = instance.n
    by_pos: dict[int, list[Charge]] = {}
    for c in charges:
        by_pos.setdefault(c.after, []).append(c)
    out: list[tuple[int, Charge | None]] = []
    for pos in range(len(route) + 1):
        if pos:
            out.append((int(route[pos - 1]), None))
        out += [(n + 2 + c.charger, c) for c in sorted(by_pos.get(pos, ()), key=lambda c: c.start)]
    return out


@dataclass(frozen=True)
class Timeline:
    """A route's recomputed times and energy.

    Attributes:
        starts: the start of service at each visit node, seconds.
        charges: the route's charges with recomputed ``start``, ``end`` (start + the stated
            duration) and ``wh`` (the energy really gained).
        back: the return to the depot, seconds.
        energy: the energy on arrival at each visit node, Wh (``nan`` without a battery).
        served_energy: the energy at the end of each visit node's service, Wh.
        charge_energy: the energy on arrival at each charge (in :attr:`charges`' order), Wh.
        back_energy: the energy on return, Wh.
        low: the lowest energy of the route and where (``(wh, label)``), or ``None`` without a
            battery: below the reserve this is a violation.
    """

    starts: tuple[float, ...]
    charges: tuple[Charge, ...]
    back: float
    energy: tuple[float, ...]
    served_energy: tuple[float, ...]
    charge_energy: tuple[float, ...]
    back_energy: float
    low: tuple[float, str] | None


def route_timeline(
    instance: Instance, k: int, route: Sequence[int], stated: Sequence[float], charges: Sequence[Charge] = ()
) -> Timeline:
    """Robot ``k``'s ``route`` (visit nodes) with its ``charges`` timed and its energy followed
    (module docstring). ``stated``: the plan's starts (read with ``allow_wait`` only). Charges
    are taken in the order of :func:`stays` (their ``after``, then their stated ``start``); one with
    ``after`` outside ``0..len(route)`` or an unknown charger raises :class:`ValueError`."""
    n, wait = instance.n, instance.allow_wait
    T = stop_travel(instance, k)
    w = instance.all_service
    e0 = float(instance.depot_window[0])
    battery = instance.batteries[k] if instance.batteries is not None and k < len(instance.batteries) else None
    speed = instance.robot_speed(k) if k < instance.robots else instance.speed
    per_s = speed * battery.wh_per_m if battery is not None else 0.0  # Wh per second driven
    for c in charges:
        if not 0 <= c.after <= len(route):
            raise ValueError(f"charge after position {c.after}, outside 0..{len(route)}")
        if not 0 <= c.charger < len(instance.chargers):
            raise ValueError(f"charger {c.charger} is not one of the instance's {len(instance.chargers)}")
    E = battery.initial_wh if battery is not None else math.nan
    low: tuple[float, str] | None = (E, "the start") if battery is not None else None
    prev, ready = 0, e0  # ready: when the robot leaves its last stay
    starts: list[float] = []
    energy: list[float] = []
    served: list[float] = []
    at_charge: list[float] = []
    out_charges: list[Charge] = []

    def drive(to: int, label: str) -> float:
        nonlocal E, low
        arrive = ready + float(T[prev, to])
        if battery is not None:
            E -= per_s * float(T[prev, to])
            if low is not None and E < low[0]:
                low = (E, label)
        return arrive

    timed = list(route)[: len(stated)]  # a route is timed as far as it has stated starts
    for stop, ch in stays(instance, timed, [x for x in charges if x.after <= len(timed)]):
        if ch is not None:  # a charge at charger ch.charger (stop n + 2 + charger)
            arrive = drive(stop, f"charger {instance.chargers[ch.charger].name!r}")
            at_charge.append(E)
            queue = wait or instance.chargers[ch.charger].queue
            begin = max(float(ch.start), arrive) if queue and math.isfinite(ch.start) else arrive
            dur = float(ch.end) - float(ch.start)
            gain = 0.0
            if battery is not None and dur > 0:
                gain = max(min(instance.chargers[ch.charger].rate_w * dur / 3600.0, battery.capacity_wh - E), 0.0)
                E += gain
            out_charges.append(Charge(ch.charger, ch.after, begin, begin + dur, gain))
            prev, ready = stop, begin + dur
            continue
        v, tv = stop, stated[len(starts)]
        arrive = drive(v, f"node {v}")
        energy.append(E)
        t = max(float(tv), arrive) if wait and math.isfinite(tv) else arrive
        starts.append(t)
        if battery is not None:
            E -= battery.wh_per_service_s * float(w[v])
            if low is not None and E < low[0]:
                low = (E, f"the end of the service at node {v}")
        served.append(E)
        prev, ready = v, t + float(w[v])
    if route or charges:
        back = drive(n + 1, "the return to the depot")
    else:
        back = e0
    return Timeline(tuple(starts), tuple(out_charges), back, tuple(energy), tuple(served), tuple(at_charge), E, low)
