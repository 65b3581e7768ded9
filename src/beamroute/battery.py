"""Batteries, chargers and charging stops (``docs/formats.md``, "Batteries and charging").

* A :class:`Battery` per robot: ``capacity_wh``, the energy at the start of the shift
  ``initial_wh`` and the ``reserve_wh`` the robot never drops below; it spends ``wh_per_m`` per
  metre driven and ``wh_per_service_s`` per second of service. *Metres driven* on an arc are the
  robot's travel seconds times its speed (exactly the distance for euclidean travel; on a lane
  graph a lane slower than the robot counts as longer, a conservative estimate; for a matrix of
  seconds the only distance there is).
* A :class:`Charger` stands at a visit node's place (``node``), at a point (``xy``, euclidean
  travel) or at a lane-graph vertex (``vertex``). It charges at ``rate_w`` watts, at most
  ``capacity`` robots at once (a charger is a resource). A charge is a long stay in one cell:
  its interval ``[start, end)`` takes part in the interference rule like a service — it
  conflicts with the services of the nodes in ``conflicts`` and with the charges at chargers in
  ``charger_conflicts`` (both derived from the instance's conflict model, or given).
* A :class:`Charge` on a route: robot drives to charger ``charger`` after its ``after``-th
  visit node (0: straight from the start), stays from ``start`` to ``end`` and gains
  ``min(rate_w · (end − start) / 3600, capacity_wh − energy on arrival)`` Wh, then drives on.

Energies are watt-hours, times seconds, node numbers 1-based visit nodes, chargers 0-based
indices into ``Instance.chargers``. The checks raise
:class:`~beamroute.instance_fields.InstanceError` naming the field as the instance file spells it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .checks import short_repr
from .instance_fields import InstanceError
from .network import Network

__all__ = [
    "Battery",
    "Charger",
    "Charge",
    "BATTERY_FIELDS",
    "battery_from_dict",
    "battery_to_dict",
    "check_batteries",
    "check_chargers",
    "check_charger_places",
]

#: the keys of a ``battery`` object (all required but ``wh_per_service_s``, 0 by default, and
#: ``initial_wh``, the capacity by default, and ``reserve_wh``, 0 by default).
BATTERY_FIELDS = ("capacity_wh", "initial_wh", "reserve_wh", "wh_per_m", "wh_per_service_s")


@dataclass(frozen=True)
class Battery:
    """One robot's battery (watt-hours) and consumption: ``wh_per_m`` per metre driven,
    ``wh_per_service_s`` per second of service."""

    capacity_wh: float
    initial_wh: float
    reserve_wh: float = 0.0
    wh_per_m: float = 0.0
    wh_per_service_s: float = 0.0


@dataclass(frozen=True)
class Charger:
    """A charging place.

    Attributes:
        name: its label in files, messages and orders.
        xy: position, metres.
        rate_w: charging power, watts (> 0).
        capacity: robots charging at once (≥ 1).
        node: the visit node (1-based) it stands at, or ``None``.
        vertex: its lane-graph vertex index (graph travel), or ``None``.
        conflicts: visit nodes whose services must not overlap a charge here (MP-CA).
        charger_conflicts: other chargers (0-based) whose charges must not overlap one here.
        queue: a robot may wait here before its charge (the charger busy), also where the
            instance has no waiting (``allow_wait`` false: services start on arrival); ``False``:
            a charge starts on arrival as a service does then.
    """

    name: str
    xy: tuple[float, float]
    rate_w: float
    capacity: int = 1
    node: int | None = None
    vertex: int | None = None
    conflicts: tuple[int, ...] | None = None
    charger_conflicts: tuple[int, ...] | None = None
    queue: bool = True


@dataclass(frozen=True)
class Charge:
    """A charging stop of a route: at charger ``charger`` (0-based) after the route's
    ``after``-th visit node (0: before the first), from ``start`` to ``end`` seconds, gaining
    ``wh`` watt-hours."""

    charger: int
    after: int
    start: float
    end: float
    wh: float

    @property
    def duration(self) -> float:
        """Seconds at the charger."""
        return self.end - self.start


def _number(value: Any, name: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise InstanceError(name, f"expected a finite number, got {short_repr(value)}")
    v = float(value)
    if v < 0 or (positive and v == 0):
        raise InstanceError(name, f"must be {'positive' if positive else 'zero or more'}, got {v:g}")
    return v


def battery_from_dict(data: Any, name: str) -> Battery:
    """A ``battery`` object of an instance file (field ``name``) as a checked :class:`Battery`."""
    if not isinstance(data, Mapping):
        raise InstanceError(name, f"expected an object with {', '.join(BATTERY_FIELDS)}, got {short_repr(data)}")
    extra = sorted(set(data) - set(BATTERY_FIELDS))
    if extra:
        raise InstanceError(f"{name}.{extra[0]}", f"unknown battery field; the fields are {', '.join(BATTERY_FIELDS)}")
    for key in ("capacity_wh", "wh_per_m"):
        if key not in data:
            raise InstanceError(f"{name}.{key}", "missing; a battery needs capacity_wh and wh_per_m")
    cap = _number(data["capacity_wh"], f"{name}.capacity_wh", positive=True)
    init = _number(data.get("initial_wh", cap), f"{name}.initial_wh")
    reserve = _number(data.get("reserve_wh", 0.0), f"{name}.reserve_wh")
    if init > cap:
        raise InstanceError(f"{name}.initial_wh", f"{init:g} Wh is more than capacity_wh = {cap:g} Wh")
    if reserve >= cap:
        raise InstanceError(f"{name}.reserve_wh", f"{reserve:g} Wh leaves nothing of capacity_wh = {cap:g} Wh")
    if init < reserve:
        raise InstanceError(
            f"{name}.initial_wh", f"{init:g} Wh starts the shift below reserve_wh = {reserve:g} Wh; charge it first"
        )
    return Battery(
        capacity_wh=cap,
        initial_wh=init,
        reserve_wh=reserve,
        wh_per_m=_number(data["wh_per_m"], f"{name}.wh_per_m"),
        wh_per_service_s=_number(data.get("wh_per_service_s", 0.0), f"{name}.wh_per_service_s"),
    )


def battery_to_dict(b: Battery) -> dict:
    """The ``battery`` object of the instance file."""
    return {
        "capacity_wh": b.capacity_wh,
        "initial_wh": b.initial_wh,
        "reserve_wh": b.reserve_wh,
        "wh_per_m": b.wh_per_m,
        "wh_per_service_s": b.wh_per_service_s,
    }


def check_batteries(batteries: Any, robots: int) -> tuple[Battery | None, ...] | None:
    """``None`` (no robot has a battery model) or one :class:`Battery` (or ``None``: unlimited)
    per robot."""
    if batteries is None:
        return None
    out = tuple(batteries)
    if len(out) != robots:
        raise InstanceError("fleet[].battery", f"expected one battery per robot ({robots}), got {len(out)}")
    for k, b in enumerate(out):
        if b is not None and not isinstance(b, Battery):
            raise InstanceError(f"fleet[{k}].battery", f"expected a Battery, got {type(b).__name__}")
    return out if any(b is not None for b in out) else None


def check_chargers(chargers: Sequence[Any], n: int) -> tuple[Charger, ...]:
    """The chargers checked: positive rates, capacities ≥ 1, node numbers 1..n, distinct
    names; conflicts sorted."""
    out: list[Charger] = []
    names: set[str] = set()
    for c, ch in enumerate(chargers):
        if not isinstance(ch, Charger):
            raise InstanceError(f"chargers[{c}]", f"expected a Charger, got {type(ch).__name__}")
        if not (math.isfinite(ch.rate_w) and ch.rate_w > 0):
            raise InstanceError(f"chargers[{c}].rate_w", f"must be a positive power in watts, got {ch.rate_w!r}")
        if isinstance(ch.capacity, bool) or not isinstance(ch.capacity, int) or ch.capacity < 1:
            raise InstanceError(f"chargers[{c}].capacity", f"must be a whole number ≥ 1, got {ch.capacity!r}")
        if ch.node is not None and not 1 <= ch.node <= n:
            raise InstanceError(f"chargers[{c}].at_node", f"node {ch.node} is outside 1..{n}")
        if ch.name in names:
            raise InstanceError(f"chargers[{c}].name", f"{ch.name!r} names two chargers; give each its own name")
        names.add(ch.name)
        conf = None if ch.conflicts is None else tuple(sorted({int(v) for v in ch.conflicts}))
        if conf is not None and any(not 1 <= v <= n for v in conf):
            raise InstanceError(f"chargers[{c}].conflicts_with", f"node numbers must lie in 1..{n}")
        cc = None if ch.charger_conflicts is None else tuple(sorted({int(v) for v in ch.charger_conflicts} - {c}))
        if cc is not None and any(not 0 <= v < len(chargers) for v in cc):
            raise InstanceError(
                f"chargers[{c}].charger_conflicts", f"charger indices must lie in 0..{len(chargers) - 1}"
            )
        out.append(
            Charger(
                ch.name,
                (float(ch.xy[0]), float(ch.xy[1])),
                float(ch.rate_w),
                ch.capacity,
                ch.node,
                ch.vertex,
                conf,
                cc,
                bool(ch.queue),
            )
        )
    return tuple(out)


def check_charger_places(chargers: Sequence[Charger], travel: str, network: Network | None) -> None:
    """Every charger off the node positions has a place its instance's travel model reaches
    (``travel``: ``euclidean``, ``matrix`` — nodes only — or ``graph`` — a vertex) and, with a
    network, lies in a cell (a charge is a stay in a cell: it takes part in the interference
    rule)."""
    for c, ch in enumerate(chargers):
        if ch.node is None and travel == "matrix":
            raise InstanceError(f"chargers[{c}]", "a travel matrix has no times to a point; place the charger at_node")
        if ch.node is None and ch.vertex is None and travel == "graph":
            raise InstanceError(f"chargers[{c}]", "on a lane graph a charger needs a vertex (or at_node)")
        if network is not None and not bool(network.in_cells(np.asarray([ch.xy], dtype=float))[0]):
            raise InstanceError(
                f"chargers[{c}].xy_m",
                f"point {list(ch.xy)} lies outside every cell of the network; a charge is a stay in a "
                "cell (it takes part in the interference rule): move the charger inside a cell",
            )
