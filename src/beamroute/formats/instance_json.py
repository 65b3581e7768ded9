"""The instance file (SPEC §8, ``docs/formats.md``): JSON ⇄ :class:`~beamroute.instance.Instance`.

Reading checks every field and raises :class:`~beamroute.instance.InstanceError` naming the
field (``nodes[3].window_s``, ``conflicts.model``, …) and the fix; unknown fields are ignored
with an :class:`~beamroute.instance.InstanceWarning`. Writing gives the same document back:
``instance_to_dict(instance_from_dict(d)) == d`` for every file beamroute writes.

**Conflicts** (the rule of ``docs/formats.md``): the file's ``pairs``, when it has them, are
the instance's conflict pairs, and its ``model`` (with parameters) is kept as metadata; the
model computes the pairs only when the file gives none. The writer gives the model alone
when the model reproduces the instance's pairs exactly, the model and the pairs when it does
not, and the pairs alone when the instance has no model.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import number, positive, whole
from ..instance import (
    DEFAULTS,
    MAX_NODES,
    Instance,
    InstanceError,
    InstanceWarning,
    Robot,
    finite_array,
    pairs_match_model,
    short_repr,
)
from ..instance_conflicts import CONFLICT_PARAMS, check_conflict_spec, model_pairs
from ..network import MAX_BEAMS, MAX_RINGS, Network, NetworkError, from_positions, hex_grid, three_cell
from .atomic import atomic_write_text
from .battery_json import battery_fields_from_dict, battery_fields_to_dict
from .inputs import MAX_INPUT_BYTES, read_text_file
from .json_numbers import MAX_JSON_DEPTH, check_json_numbers, unique_keys
from .shift_rules_json import shift_rules_from_dict, shift_rules_to_dict
from .travel_json import graph_positions, is_graph_travel, node_vertex_name, travel_from_dict, travel_to_dict

__all__ = [
    "INSTANCE_FORMAT",
    "instance_to_dict",
    "instance_from_dict",
    "instance_to_json",
    "read_instance",
    "write_instance",
    "network_to_dict",
    "network_from_dict",
    "fleet_to_list",
    "fleet_from_list",
    "read_text_file",
    "MAX_INPUT_BYTES",
    "parse_json",
]

INSTANCE_FORMAT = "beamroute.instance/1"

_TOP_FIELDS = {
    "format",
    "name",
    "network",
    "depot_xy_m",
    "robots",
    "speed_mps",
    "depot_window_s",
    "nodes",
    "conflicts",
    "allow_wait",
    "travel",
    "fleet",
    "robots_may_idle",
    "resources",
    "pickup_delivery",
    "priority_unit_s",
    "objective",
    "robot_defaults",
    "chargers",
}
_NETWORK_FIELDS = {"layout", "rings", "cell_side_m", "beams", "base_stations_xy_m", "depot_xy_m"}
_NODE_FIELDS = {"xy_m", "service_s", "window_s", "name", "vertex", "late_weight", "penalty_s", "priority"}
_ROBOT_FIELDS = {"speed_mps", "start_xy_m", "tasks", "name", "battery"}


# ------------------------------------------------------------------ text
# read_text_file, MAX_INPUT_BYTES: the one guarded entry of every input file (``inputs``), kept here
# under their old names


def parse_json(text: str) -> Any:
    """``json.loads(text)``, or an :class:`InstanceError` naming the line of the syntax error, or
    the field holding a non-finite number, an integer too large for a float, nesting too deep or
    a key given twice (:func:`~beamroute.formats.json_numbers.check_json_numbers`)."""
    try:
        data = json.loads(text, object_pairs_hook=unique_keys)
    except json.JSONDecodeError as exc:
        raise InstanceError("<file>", f"not valid JSON ({exc.msg} at line {exc.lineno}); fix the syntax") from None
    except RecursionError:
        raise InstanceError(
            "<file>", f"JSON nested too deep; a beamroute file has at most {MAX_JSON_DEPTH} levels"
        ) from None
    except ValueError:  # an integer longer than sys.get_int_max_str_digits() (4300 digits)
        raise InstanceError(
            "<file>", "an integer in the file has thousands of digits, too large for a float (at most ±1.8e308)"
        ) from None
    check_json_numbers(data)
    return data


# ------------------------------------------------------------------ network
def network_to_dict(network: Network | None) -> dict | None:
    """The ``network`` object of the instance file (``None`` for a plain routing instance)."""
    if network is None:
        return None
    if network.layout == "three_cell":
        return {"layout": "three_cell", "cell_side_m": network.cell_side, "beams": network.beams}
    if network.layout == "hex_grid":
        return {"layout": "hex_grid", "rings": network.rings, "cell_side_m": network.cell_side, "beams": network.beams}
    return {"base_stations_xy_m": network.bs_xy.tolist(), "cell_side_m": network.cell_side, "beams": network.beams}


def network_from_dict(data: Any) -> Network | None:
    """Build the network of an instance file's ``network`` object (SPEC §8)."""
    if data is None:
        return None
    if not isinstance(data, Mapping):
        raise InstanceError("network", f"expected an object, got {short_repr(data)}")
    _warn_extra(data, _NETWORK_FIELDS, "network")
    side = data.get("cell_side_m", DEFAULTS.cell_side_m)
    beams = data.get("beams", DEFAULTS.beams)
    side = positive(side, "network.cell_side_m", "number of metres", error=InstanceError)
    beams = whole(beams, "network.beams", lo=1, hi=MAX_BEAMS, of="beams", error=InstanceError)
    try:
        if "base_stations_xy_m" in data:
            return _explicit_network(data, side, beams)
        return _named_network(data, side, beams)
    except NetworkError as exc:
        raise InstanceError(f"network.{exc.field}" if exc.field else "network", exc.reason) from None


def _explicit_network(data: Mapping, side: float, beams: int) -> Network:
    if "layout" in data and data["layout"] not in (None, "explicit"):
        raise InstanceError("network", "give either a named 'layout' or explicit 'base_stations_xy_m', not both")
    bs = finite_array(data["base_stations_xy_m"], (None, 2), "network.base_stations_xy_m")
    if len(bs) == 0 or len(bs) > 5000:
        raise InstanceError("network.base_stations_xy_m", "give between 1 and 5000 base stations")
    return from_positions(bs, side, beams)


def _named_network(data: Mapping, side: float, beams: int) -> Network:
    layout = data.get("layout")
    if layout == "three_cell":
        return three_cell(side, beams)
    if layout == "hex_grid":
        rings = data.get("rings")
        if rings is None:
            raise InstanceError("network.rings", "layout 'hex_grid' needs 'rings' (1 gives 7 cells, 2 gives 19)")
        return hex_grid(whole(rings, "network.rings", lo=0, hi=MAX_RINGS, error=InstanceError), side, beams)
    if layout is None:
        raise InstanceError(
            "network.layout", "missing; give 'three_cell', 'hex_grid' (with 'rings') or 'base_stations_xy_m'"
        )
    raise InstanceError(
        "network.layout",
        f"unknown layout {short_repr(layout)}; use 'three_cell' or 'hex_grid', or give 'base_stations_xy_m'",
    )


# ------------------------------------------------------------------ instance
def instance_to_dict(instance: Instance) -> dict:
    """The instance as the SPEC §8 document (see ``docs/formats.md``); ``travel`` only for a
    matrix or graph model (euclidean files stay as they were)."""
    travel = travel_to_dict(instance)
    energy, fleet = battery_fields_to_dict(instance, fleet_to_list(instance) if instance.fleet is not None else None)
    out = {
        "format": INSTANCE_FORMAT,
        **({"name": instance.name} if instance.name else {}),
        "network": network_to_dict(instance.network),
        "depot_xy_m": instance.depot_xy.tolist(),
        "robots": instance.robots,
        "speed_mps": instance.speed,
        "depot_window_s": instance.depot_window.tolist(),
        "nodes": [_node_to_dict(instance, k) for k in range(instance.n)],
        "conflicts": _conflicts_to_dict(instance),
        "allow_wait": instance.allow_wait,
        **({"fleet": fleet} if fleet is not None else {}),
        **({"robots_may_idle": True} if instance.robots_may_idle else {}),
        **shift_rules_to_dict(instance),
        **energy,
    }
    if travel is not None:
        out["travel"] = travel
    return out


def _node_to_dict(instance: Instance, k: int) -> dict:
    node = {
        "xy_m": instance.xy[k].tolist(),
        "service_s": float(instance.service[k]),
        "window_s": instance.windows[k].tolist(),
    }
    if instance.task_names is not None and instance.task_names[k]:
        node["name"] = instance.task_names[k]
    vertex = node_vertex_name(instance, k)
    if vertex is not None:
        node["vertex"] = vertex
    if instance.late_weight is not None and instance.late_weight[k] > 0:  # a soft window
        node["late_weight"] = float(instance.late_weight[k])
    if instance.penalty is not None and not np.isinf(instance.penalty[k]):  # an optional task
        node["penalty_s"] = float(instance.penalty[k])
    return node


def fleet_to_list(instance: Instance) -> list[dict]:
    """The ``fleet`` list of the instance file: per robot only the keys it sets."""
    out = []
    for rob in instance.fleet or ():
        d: dict[str, Any] = {}
        if rob.name:
            d["name"] = rob.name
        if rob.speed is not None:
            d["speed_mps"] = rob.speed
        if rob.start_xy is not None:
            d["start_xy_m"] = list(rob.start_xy)
        if rob.tasks is not None:
            d["tasks"] = list(rob.tasks)
        out.append(d)
    return out


def fleet_from_list(data: Any) -> tuple[Robot, ...] | None:
    """The ``fleet`` list of an instance file as :class:`~beamroute.instance.Robot`\\ s (``None``
    when absent); each entry's fields are type-checked here, the rest by the instance."""
    if data is None:
        return None
    if not isinstance(data, list) or not data:
        raise InstanceError("fleet", f"expected a list of robot objects (one per robot), got {short_repr(data)}")
    out = []
    for k, rob in enumerate(data):
        if not isinstance(rob, Mapping):
            raise InstanceError(
                f"fleet[{k}]",
                f"expected an object with optional speed_mps, start_xy_m, tasks, name, battery; got {short_repr(rob)}",
            )
        _warn_extra(rob, _ROBOT_FIELDS, f"fleet[{k}]")
        speed = rob.get("speed_mps")
        if speed is not None and (isinstance(speed, bool) or not isinstance(speed, (int, float))):
            raise InstanceError(
                f"fleet[{k}].speed_mps", f"must be a positive finite speed in m/s, got {short_repr(speed)}"
            )  # a type guard: the value is judged by the fleet
        start = rob.get("start_xy_m")
        if start is not None:
            xy = finite_array(start, (2,), f"fleet[{k}].start_xy_m")
            start = (float(xy[0]), float(xy[1]))
        tasks = rob.get("tasks")
        if tasks is not None:
            if not isinstance(tasks, list):
                raise InstanceError(
                    f"fleet[{k}].tasks", f"expected a list of visit node numbers, got {short_repr(tasks)}"
                )
            tasks = [int(v) if isinstance(v, float) and v.is_integer() else v for v in tasks]
        name = rob.get("name", "")
        if not isinstance(name, str):
            raise InstanceError(f"fleet[{k}].name", f"expected a string, got {short_repr(name)}")
        out.append(Robot(speed=speed, start_xy=start, tasks=tasks, name=name))  # type: ignore[arg-type]
    return tuple(out)


def _conflicts_to_dict(instance: Instance) -> dict:
    """The model alone when it gives exactly the pairs, else the model (if any) and the pairs."""
    spec = dict(instance.conflict_spec)
    if "model" in spec and pairs_match_model(instance):
        return spec
    return {**spec, "pairs": instance.conflicts.tolist()}


def instance_to_json(instance: Instance) -> str:
    """The instance file's text (indented JSON, no trailing newline)."""
    return json.dumps(instance_to_dict(instance), indent=1)


def write_instance(path: str | Path, instance: Instance) -> Path:
    """Write the instance file (atomically; the folder is created); returns the path."""
    return atomic_write_text(path, instance_to_json(instance) + "\n")


def read_instance(path: str | Path) -> Instance:
    """Read and validate an instance file."""
    return instance_from_dict(parse_json(read_text_file(path)))


def instance_from_dict(data: Any) -> Instance:
    """Build and validate an instance from the SPEC §8 document."""
    if not isinstance(data, Mapping):
        raise InstanceError("<file>", f"expected a JSON object at the top level, got {type(data).__name__}")
    _check_format(data)
    _warn_extra(data, _TOP_FIELDS, "instance")
    network = network_from_dict(_require(data, "network"))
    graph_model = is_graph_travel(data.get("travel"))
    xy, service, windows = _nodes(_require(data, "nodes"), xy_optional=graph_model)
    travel = travel_from_dict(data.get("travel"), data["nodes"])
    fleet = fleet_from_list(data.get("fleet"))
    robots = len(fleet) if fleet is not None and "robots" not in data else _require(data, "robots")
    if isinstance(robots, float) and robots.is_integer():
        robots = int(robots)
    speed = _require(data, "speed_mps")
    if isinstance(speed, bool) or not isinstance(speed, (int, float)):  # a type guard: judged by the instance
        raise InstanceError("speed_mps", f"must be a positive finite speed in m/s, got {short_repr(speed)}")
    depot_window = _require(data, "depot_window_s")
    depot_xy = data.get("depot_xy_m") if graph_model else _require(data, "depot_xy_m")
    xy, depot_xy = graph_positions(travel, data["nodes"], xy, depot_xy)
    spec, pairs = _conflicts_from_dict(data.get("conflicts", {"model": DEFAULTS.conflicts}), network)
    if len(xy) == 0:
        raise InstanceError("nodes", "an instance needs at least one visit node")
    name = data.get("name", "")
    if not isinstance(name, str):
        raise InstanceError("name", f"expected a string, got {short_repr(name)}")
    if pairs is None:
        pairs = model_pairs(spec, network, xy)
    return Instance(
        xy=xy,
        service=service,
        windows=windows,
        depot_xy=depot_xy,
        depot_window=depot_window,
        robots=robots,
        speed=speed,
        network=network,
        conflict_spec=spec,
        conflicts=pairs,
        allow_wait=data.get("allow_wait", False),
        name=name,
        travel_model=travel,
        fleet=fleet,
        late_weight=_late_weights(data["nodes"]),
        task_names=_task_names(data["nodes"]),
        robots_may_idle=data.get("robots_may_idle", False),
        **shift_rules_from_dict(data, depot_window),
        **battery_fields_from_dict(data, robots, xy, travel),
    )


def _task_names(nodes: list) -> tuple[Any, ...] | None:
    """``nodes[k].name`` (absent: ``""``, unnamed), or ``None`` when no node has one; checked
    by :class:`Instance`."""
    if not any(isinstance(node, Mapping) and "name" in node for node in nodes):
        return None
    return tuple(node.get("name", "") if isinstance(node, Mapping) else "" for node in nodes)


def _late_weights(nodes: list) -> np.ndarray | None:
    """``nodes[k].late_weight`` (soft windows; absent: 0, a hard window), or ``None``
    when no node has one; checked by :class:`Instance`."""
    if not any(isinstance(node, Mapping) and "late_weight" in node for node in nodes):
        return None
    out = []
    for k, node in enumerate(nodes):
        w = node.get("late_weight", 0.0)
        out.append(number(w, f"nodes[{k}].late_weight", "a number >= 0 per second late", error=InstanceError))
    return np.array(out)


def _check_format(data: Mapping) -> None:
    fmt = data.get("format")
    if fmt is None:
        raise InstanceError("format", f'missing; an instance file starts with "format": "{INSTANCE_FORMAT}"')
    if fmt != INSTANCE_FORMAT:
        hint = (
            " (this is a solution file; its instance is under 'instance')"
            if str(fmt).startswith("beamroute.solution")
            else ""
        )
        raise InstanceError("format", f"expected {INSTANCE_FORMAT!r}, got {short_repr(fmt)}{hint}")


def _nodes(nodes: Any, xy_optional: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``nodes`` list as ``(xy [n, 2], service [n], windows [n, 2])``; with ``xy_optional``
    (graph travel: a node stands on its vertex) a missing ``xy_m`` is a NaN row, filled in later."""
    if not isinstance(nodes, list):
        raise InstanceError("nodes", f"expected a list of node objects, got {short_repr(nodes)}")
    if len(nodes) > MAX_NODES:
        raise InstanceError("nodes", f"{len(nodes)} visit nodes is more than the {MAX_NODES} beamroute accepts")
    xy, service, windows = [], [], []
    for k, node in enumerate(nodes):
        if not isinstance(node, Mapping):
            raise InstanceError(
                f"nodes[{k}]", f"expected an object with xy_m, service_s, window_s; got {short_repr(node)}"
            )
        _warn_extra(node, _NODE_FIELDS if xy_optional else _NODE_FIELDS - {"vertex"}, f"nodes[{k}]")
        if xy_optional and "xy_m" not in node:
            xy.append(np.full(2, np.nan))
        else:
            xy.append(finite_array(_require_node(node, k, "xy_m"), (2,), f"nodes[{k}].xy_m"))
        service.append(_number(_require_node(node, k, "service_s"), f"nodes[{k}].service_s"))
        windows.append(finite_array(_require_node(node, k, "window_s"), (2,), f"nodes[{k}].window_s"))
    return (
        np.array(xy, dtype=float).reshape(-1, 2),
        np.array(service, dtype=float),
        np.array(windows, dtype=float).reshape(-1, 2),
    )


def _conflicts_from_dict(data: Any, network: Network | None) -> tuple[dict, Any]:
    """The ``conflicts`` object as ``(conflict_spec, pairs or None)``: the file's pairs when it
    gives them (checked by :class:`Instance`), else ``None`` (the model computes them)."""
    if not isinstance(data, Mapping):
        raise InstanceError("conflicts", f'expected an object like {{"model": "beam_pairs"}}, got {short_repr(data)}')
    if "pairs" not in data:
        if "model" not in data:
            raise InstanceError("conflicts.model", f"missing; use one of {tuple(CONFLICT_PARAMS)} or give 'pairs'")
        return check_conflict_spec(data, network), None
    pairs = data["pairs"]
    if not isinstance(pairs, list):
        raise InstanceError("conflicts.pairs", f"expected a list of [i, j] node pairs, got {short_repr(pairs)}")
    if "model" not in data:
        _warn_extra(data, {"pairs"}, "conflicts")
        return {}, pairs
    return check_conflict_spec({k: v for k, v in data.items() if k != "pairs"}, network), pairs


def _warn_extra(data: Mapping, known: set[str], where: str) -> None:
    """Warn about fields the format does not know."""
    extra = sorted(set(data) - known)
    if extra:
        warnings.warn(f"{where}: ignoring unknown field(s) {extra}", InstanceWarning, stacklevel=3)


def _require(data: Mapping, key: str) -> Any:
    if key not in data:
        raise InstanceError(key, f'missing required field; add "{key}" (see the instance format, SPEC §8)')
    return data[key]


def _require_node(node: Mapping, k: int, key: str) -> Any:
    if key not in node:
        raise InstanceError(f"nodes[{k}].{key}", f'missing required field; every node needs "{key}"')
    return node[key]


def _number(value: Any, name: str) -> float:
    return number(value, name, error=InstanceError)
