"""Batteries and chargers of the instance file (``docs/formats.md``, "Batteries and charging"):
``robot_defaults.battery``, ``fleet[k].battery`` and ``chargers``, read into and written from
the :class:`~beamroute.instance.Instance` fields ``batteries`` and ``chargers`` of
:mod:`beamroute.battery`.

* A robot's battery is its ``fleet[k].battery`` when the key is there (``null``: no energy limit),
  else ``robot_defaults.battery`` (absent: none); without ``fleet`` the default is every robot's.
* A charger stands at exactly one of ``at_node`` (a visit node number 1..n or a unique node
  ``name``), ``xy_m`` (a point; euclidean travel — on a lane graph the point of a vertex) or
  ``vertex`` (a lane-graph vertex, named as the nodes' ``vertex``).

The writer gives ``robot_defaults.battery`` when every robot has the same battery, else each
robot's ``battery`` in ``fleet``; chargers with every key spelled out (``at_node`` as a number,
``vertex`` as a name). A file without these fields keeps its meaning and is written back without
them. Errors are :class:`~beamroute.instance.InstanceError` naming the field as the file spells
it (``fleet[2].battery.wh_per_m``, ``chargers[0].at_node``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..battery import Battery, Charger, battery_from_dict, battery_to_dict
from ..checks import positive, short_repr, whole
from ..fleet import FleetError, start_vertex
from ..instance import MAX_ROBOTS, Instance, InstanceError, finite_array
from ..lanes import LaneError
from ..travel import GraphTravel, MatrixTravel, TravelModel
from .shift_rules_json import _names, _node_ref

__all__ = ["battery_fields_from_dict", "battery_fields_to_dict", "CHARGER_FIELDS"]

#: the keys of a ``chargers[c]`` object (one of the three places, ``rate_w``; the rest optional)
CHARGER_FIELDS = ("name", "at_node", "xy_m", "vertex", "rate_w", "capacity", "conflicts_with", "queue")
_PLACES = ("at_node", "xy_m", "vertex")
_DEFAULTS_FIELDS = ("battery",)


# ------------------------------------------------------------------ reading
def battery_fields_from_dict(data: Mapping, robots: Any, xy: np.ndarray, travel: TravelModel | None) -> dict[str, Any]:
    """The :class:`~beamroute.instance.Instance` keyword arguments ``batteries`` and ``chargers``
    of the file ``data`` (each only when the file has it; ``{}`` for a file without them).
    ``robots``: the number of robots (the ``fleet`` list's length, else the file's ``robots``;
    an invalid one is left to the instance to refuse); ``xy``: the visit nodes' positions
    (filled in from their vertices under graph travel); ``travel``: the file's travel model."""
    out: dict[str, Any] = {}
    batteries = _batteries(data, robots)
    if batteries is not None:
        out["batteries"] = batteries
    if "chargers" in data:
        nodes = data.get("nodes")
        names = _names(nodes) if isinstance(nodes, list) else {}
        out["chargers"] = _chargers(data["chargers"], names, xy, travel)
    return out


def _batteries(data: Mapping, robots: Any) -> tuple[Battery | None, ...] | None:
    """One battery (or ``None``) per robot, or ``None`` when the file gives no battery."""
    default = _robot_defaults(data.get("robot_defaults")) if "robot_defaults" in data else None
    fleet = data.get("fleet")
    if isinstance(fleet, list):
        own = [
            isinstance(rob, Mapping) and "battery" in rob for rob in fleet
        ]  # entries that are no object were refused by the fleet's reader
        if default is None and not any(own):
            return None
        return tuple(
            (battery_from_dict(rob["battery"], f"fleet[{k}].battery") if rob["battery"] is not None else None)
            if own[k]
            else default
            for k, rob in enumerate(fleet)
        )
    if default is None:
        return None
    try:
        count = whole(robots, "robots", lo=1, hi=MAX_ROBOTS, error=InstanceError)
    except InstanceError:
        return None  # refused by the instance with its own message
    return (default,) * count


def _robot_defaults(data: Any) -> Battery | None:
    if not isinstance(data, Mapping):
        raise InstanceError("robot_defaults", f'expected an object like {{"battery": {{…}}}}, got {short_repr(data)}')
    extra = sorted(set(data) - set(_DEFAULTS_FIELDS))
    if extra:
        raise InstanceError(
            f"robot_defaults.{extra[0]}",
            "unknown field of robot_defaults; it holds battery only (a robot's own keys go in fleet[k])",
        )
    value = data.get("battery")
    return None if value is None else battery_from_dict(value, "robot_defaults.battery")


def _chargers(
    data: Any, names: Mapping[str, list[int]], xy: np.ndarray, travel: TravelModel | None
) -> tuple[Charger, ...]:
    if not isinstance(data, list):
        raise InstanceError(
            "chargers",
            f"expected a list of charger objects {{at_node | xy_m | vertex, rate_w}}, got {short_repr(data)}",
        )
    return tuple(_charger(ch, c, names, xy, travel) for c, ch in enumerate(data))


def _charger(data: Any, c: int, names: Mapping[str, list[int]], xy: np.ndarray, travel: TravelModel | None) -> Charger:
    at = f"chargers[{c}]"
    if not isinstance(data, Mapping):
        raise InstanceError(at, f"expected an object with at_node, xy_m or vertex and rate_w, got {short_repr(data)}")
    extra = sorted(set(data) - set(CHARGER_FIELDS))
    if extra:
        raise InstanceError(
            f"{at}.{extra[0]}", f"unknown field of a charger; the fields are {', '.join(CHARGER_FIELDS)}"
        )
    places = [key for key in _PLACES if key in data]
    if not places:
        raise InstanceError(
            at,
            "missing its place; give exactly one of at_node (a visit node number or name), "
            "xy_m ([x, y] metres) or vertex (a lane-graph vertex)",
        )
    if len(places) > 1:
        raise InstanceError(
            f"{at}.{places[1]}", f"give exactly one of at_node, xy_m and vertex, not {' and '.join(places)}"
        )
    n = len(xy)
    node, vertex, point = _place(data, places[0], at, names, xy, travel)
    if "rate_w" not in data:
        raise InstanceError(f"{at}.rate_w", "missing; a charger needs rate_w, its charging power in watts")
    name = data.get("name", f"charger {c + 1}")
    if not isinstance(name, str) or not name:
        raise InstanceError(f"{at}.name", f"expected a non-empty text, got {short_repr(name)}")
    conflicts = data.get("conflicts_with")
    if conflicts is not None:
        if not isinstance(conflicts, list):
            raise InstanceError(
                f"{at}.conflicts_with", f"expected a list of visit node numbers or names, got {short_repr(conflicts)}"
            )
        conflicts = tuple(_node_number(v, names, n, f"{at}.conflicts_with[{j}]") for j, v in enumerate(conflicts))
    queue = data.get("queue", True)
    if not isinstance(queue, bool):
        raise InstanceError(
            f"{at}.queue",
            f"expected true (robots may wait for the charger, the default) or false, got {short_repr(queue)}",
        )
    return Charger(
        name=name,
        xy=(float(point[0]), float(point[1])),
        rate_w=positive(data["rate_w"], f"{at}.rate_w", "power in watts", error=InstanceError),
        capacity=whole(
            data.get("capacity", 1), f"{at}.capacity", lo=1, of="robots", integral_floats=True, error=InstanceError
        ),
        node=node,
        vertex=vertex,
        conflicts=conflicts,
        queue=queue,
    )


def _place(
    data: Mapping, key: str, at: str, names: Mapping[str, list[int]], xy: np.ndarray, travel: TravelModel | None
) -> tuple[int | None, int | None, np.ndarray]:
    """A charger's ``(node, vertex, xy)`` from its place ``key`` (``at_node``, ``xy_m`` or
    ``vertex``): a point on a lane graph must be a vertex's, which is then its vertex."""
    node: int | None = None
    vertex: int | None = None
    if key == "at_node":
        node = _node_number(data["at_node"], names, len(xy), f"{at}.at_node")
        point = xy[node - 1]
    elif key == "xy_m":
        point = finite_array(data["xy_m"], (2,), f"{at}.xy_m")
        if isinstance(travel, MatrixTravel):
            raise InstanceError(
                f"{at}.xy_m", "a travel matrix has no times to a point; place the charger at_node (a visit node)"
            )
        if isinstance(travel, GraphTravel):
            try:
                vertex = start_vertex(travel, point, f"{at}.xy_m")
            except FleetError:
                raise InstanceError(
                    f"{at}.xy_m",
                    f"{point.tolist()} is not the position of a vertex of the lane graph; "
                    "give the charger's vertex (or at_node)",
                ) from None
            point = travel.graph.xy[vertex]
    else:
        if not isinstance(travel, GraphTravel):
            instead = "at_node" if isinstance(travel, MatrixTravel) else "at_node or at xy_m"
            raise InstanceError(f"{at}.vertex", f"only under graph travel (a lane graph); place the charger {instead}")
        vertex = _vertex(travel, data["vertex"], f"{at}.vertex")
        point = travel.graph.xy[vertex]
    return node, vertex, point


def _node_number(value: Any, names: Mapping[str, list[int]], n: int, at: str) -> int:
    """A visit node given by its number 1..n or its unique ``name``."""
    value = _node_ref(value, names, at)
    try:
        return whole(value, at, lo=1, hi=n, integral_floats=True, error=InstanceError)
    except InstanceError:
        raise InstanceError(
            at, f"expected a visit node number 1..{n} or a node's name, got {short_repr(value)}"
        ) from None


def _vertex(travel: GraphTravel, value: Any, at: str) -> int:
    """A vertex given as the nodes' ``vertex`` is: a name, or a 0-based index."""
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise InstanceError(at, f"expected a vertex name or a 0-based vertex index, got {short_repr(value)}")
    try:
        return travel.graph.vertex(value)
    except LaneError as exc:
        raise InstanceError(at, exc.reason) from None


# ------------------------------------------------------------------ writing
def battery_fields_to_dict(instance: Instance, fleet: list[dict] | None) -> tuple[dict[str, Any], list[dict] | None]:
    """The top-level fields ``robot_defaults`` and ``chargers`` of ``instance``'s file (``{}``
    when it has neither) and the ``fleet`` list (as :func:`~beamroute.formats.instance_json.
    fleet_to_list` gives it, or ``None``) with each robot's ``battery`` added where robots
    differ — a list of ``{}`` per robot is made when the instance has no fleet."""
    out: dict[str, Any] = {}
    batteries = instance.batteries
    if batteries is not None:
        if batteries[0] is not None and all(b == batteries[0] for b in batteries):
            out["robot_defaults"] = {"battery": battery_to_dict(batteries[0])}
        else:
            fleet = [dict(rob) for rob in fleet] if fleet is not None else [{} for _ in batteries]
            for rob, b in zip(fleet, batteries):
                if b is not None:
                    rob["battery"] = battery_to_dict(b)
    if instance.chargers:
        out["chargers"] = [_charger_to_dict(instance, ch) for ch in instance.chargers]
    return out, fleet


def _charger_to_dict(instance: Instance, ch: Charger) -> dict[str, Any]:
    d: dict[str, Any] = {"name": ch.name}
    model = instance.travel_model
    if ch.node is not None:
        d["at_node"] = ch.node
    elif ch.vertex is not None and isinstance(model, GraphTravel):
        d["vertex"] = model.graph.names[ch.vertex]
    else:
        d["xy_m"] = [float(ch.xy[0]), float(ch.xy[1])]
    d["rate_w"] = ch.rate_w
    d["capacity"] = ch.capacity
    if ch.conflicts is not None:
        d["conflicts_with"] = [int(v) for v in ch.conflicts]
    if not ch.queue:
        d["queue"] = False
    return d
