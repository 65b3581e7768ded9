"""The instance file's ``travel`` object (SPEC §8 extension, ``docs/formats.md`` "Travel"):
JSON ⇄ :mod:`beamroute.travel` models.

* absent, or ``{"model": "euclidean"}``: straight lines at ``speed_mps`` (today's meaning);
* ``{"model": "matrix", "matrix_s": [[…]], "closure": "shortest_path" | "none"}``;
* ``{"model": "graph", "vertices": [{"name", "xy_m", "charger", "parking"}…],
  "lanes": [{"from", "to", "speed_limit_mps"}…], "depot_vertex": name | index}`` with every
  node naming its vertex (``nodes[k].vertex``).

Errors are :class:`~beamroute.instance.InstanceError` naming the field (``travel.matrix_s[3][5]``,
``travel.lanes[2].to``, ``nodes[4].vertex``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..checks import positive
from ..instance import Instance, InstanceError, InstanceWarning, finite_array, short_repr
from ..lanes import LaneError, LaneGraph
from ..travel import CLOSURES, GraphTravel, MatrixTravel, TravelError, TravelModel

__all__ = ["travel_from_dict", "travel_to_dict", "is_graph_travel", "graph_positions"]

_MODELS = ("euclidean", "matrix", "graph")
_FIELDS = {
    "euclidean": {"model"},
    "matrix": {"model", "matrix_s", "closure"},
    "graph": {"model", "vertices", "lanes", "depot_vertex"},
}
_VERTEX_FIELDS = {"name", "xy_m", "charger", "parking"}
_LANE_FIELDS = {"from", "to", "speed_limit_mps"}


def _warn_extra(data: Mapping, known: set[str], where: str) -> None:
    extra = sorted(set(data) - known)
    if extra:
        warnings.warn(f"{where}: ignoring unknown field(s) {extra}", InstanceWarning, stacklevel=4)


def _model_name(data: Any) -> str:
    if not isinstance(data, Mapping):
        raise InstanceError("travel", f'expected an object like {{"model": "matrix", …}}, got {short_repr(data)}')
    model = data.get("model")
    if model is None:
        raise InstanceError("travel.model", f"missing; use one of {_MODELS}")
    if model not in _MODELS:
        raise InstanceError("travel.model", f"unknown travel model {short_repr(model)}; use one of {_MODELS}")
    _warn_extra(data, _FIELDS[model], "travel")
    return str(model)


def is_graph_travel(data: Any) -> bool:
    """Does the file's ``travel`` value name the graph model (node positions then optional)?"""
    return isinstance(data, Mapping) and data.get("model") == "graph"


def travel_from_dict(data: Any, nodes: list) -> TravelModel | None:
    """The travel model of the file's ``travel`` value (``None``: euclidean); ``nodes`` is the
    file's node list (each names its vertex under the graph model)."""
    if data is None:
        return None
    model = _model_name(data)
    if model == "euclidean":
        return None
    try:
        if model == "matrix":
            if "matrix_s" not in data:
                raise InstanceError(
                    "travel.matrix_s", "missing; give the (n + 1) × (n + 1) travel seconds, depot first"
                )
            closure = data.get("closure", CLOSURES[0])
            if closure not in CLOSURES:
                raise InstanceError("travel.closure", f"unknown closure {short_repr(closure)}; use one of {CLOSURES}")
            return MatrixTravel(data["matrix_s"], closure)
        return _graph_from_dict(data, nodes)
    except TravelError as exc:
        raise InstanceError(f"travel.{exc.field}", exc.reason) from None


def _graph_from_dict(data: Mapping, nodes: list) -> GraphTravel:
    graph = _lane_graph(data)
    if "depot_vertex" not in data:
        raise InstanceError("travel.depot_vertex", "missing; name the depot's vertex (a name or a 0-based index)")
    depot = _ref(graph, data["depot_vertex"], "travel.depot_vertex")
    refs = []
    for k, node in enumerate(nodes):
        if not isinstance(node, Mapping) or "vertex" not in node:
            raise InstanceError(
                f"nodes[{k}].vertex",
                "missing; under the graph travel model every node names its vertex (a name or a 0-based index)",
            )
        refs.append(_ref(graph, node["vertex"], f"nodes[{k}].vertex"))
    return GraphTravel(graph, np.array(refs, dtype=np.int64), depot)


def _ref(graph: LaneGraph, value: Any, field_name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise InstanceError(field_name, f"expected a vertex name or a 0-based vertex index, got {short_repr(value)}")
    try:
        return graph.vertex(value)
    except LaneError as exc:
        raise InstanceError(field_name, exc.reason) from None


def _lane_graph(data: Mapping) -> LaneGraph:
    vertices = data.get("vertices")
    if not isinstance(vertices, list) or not vertices:
        raise InstanceError(
            "travel.vertices", f"expected a non-empty list of vertex objects, got {short_repr(vertices)}"
        )
    xy: list[np.ndarray] = []
    names: list[str] = []
    charger: list[bool] = []
    parking: list[bool] = []
    for k, v in enumerate(vertices):
        where = f"travel.vertices[{k}]"
        if not isinstance(v, Mapping):
            raise InstanceError(
                where, f"expected an object with xy_m (and name, charger, parking), got {short_repr(v)}"
            )
        _warn_extra(v, _VERTEX_FIELDS, where)
        if "xy_m" not in v:
            raise InstanceError(f"{where}.xy_m", "missing; every vertex needs its position [x, y] in metres")
        xy.append(finite_array(v["xy_m"], (2,), f"{where}.xy_m"))
        name = v.get("name", "")
        if not isinstance(name, str):
            raise InstanceError(f"{where}.name", f"expected text, got {short_repr(name)}")
        names.append(name)
        for key, out in (("charger", charger), ("parking", parking)):
            flag = v.get(key, False)
            if not isinstance(flag, bool):
                raise InstanceError(f"{where}.{key}", f"must be true or false, got {short_repr(flag)}")
            out.append(flag)
    try:
        bare = LaneGraph(np.array(xy), np.zeros((0, 2), dtype=np.int64), np.zeros(0), tuple(names))
    except LaneError as exc:
        raise InstanceError(_vertex_field(exc.field), exc.reason) from None
    lanes, limits = _lanes(data.get("lanes"), bare)
    return LaneGraph(
        bare.xy,
        lanes,
        limits,
        bare.names,
        {"charger": np.array(charger, dtype=bool), "parking": np.array(parking, dtype=bool)},
    )


def _vertex_field(field_name: str) -> str:
    """A :class:`LaneError` field (``names[3]``, ``xy[2]``) as the file's field."""
    if field_name.startswith("names["):
        return "travel.vertices[" + field_name[6:].split("]")[0] + "].name"
    if field_name.startswith("xy["):
        return "travel.vertices[" + field_name[3:].split("]")[0] + "].xy_m"
    return "travel.vertices"


def _lanes(value: Any, graph: LaneGraph) -> tuple[np.ndarray, np.ndarray]:
    if value is None:
        raise InstanceError("travel.lanes", 'missing; give the directed lanes [{"from": …, "to": …}, …]')
    if not isinstance(value, list):
        raise InstanceError("travel.lanes", f"expected a list of lane objects, got {short_repr(value)}")
    ends, limits = [], []
    for k, lane in enumerate(value):
        where = f"travel.lanes[{k}]"
        if not isinstance(lane, Mapping):
            raise InstanceError(
                where, f"expected an object with from, to (and speed_limit_mps), got {short_repr(lane)}"
            )
        _warn_extra(lane, _LANE_FIELDS, where)
        for key in ("from", "to"):
            if key not in lane:
                raise InstanceError(f"{where}.{key}", "missing; a lane goes from one vertex to another")
        ends.append((_ref(graph, lane["from"], f"{where}.from"), _ref(graph, lane["to"], f"{where}.to")))
        s = lane.get("speed_limit_mps")
        limits.append(
            math.inf
            if s is None
            else positive(s, f"{where}.speed_limit_mps", "speed in m/s", " (omit it for no limit)", error=InstanceError)
        )
    return np.array(ends, dtype=np.int64).reshape(-1, 2), np.array(limits, dtype=float)


def graph_positions(model: TravelModel | None, nodes: list, xy: np.ndarray, depot_xy: Any) -> tuple[np.ndarray, Any]:
    """Under the graph model, node positions not given (NaN rows of ``xy``) and a missing depot
    position (``None``) filled in from their vertices; given ones are kept (the instance
    checks that they match)."""
    if not isinstance(model, GraphTravel):
        return xy, depot_xy
    xy = np.array(xy, dtype=float)
    missing = np.isnan(xy).any(axis=1)
    xy[missing] = model.graph.xy[model.node_vertex[missing]]
    return xy, (model.graph.xy[model.depot_vertex].copy() if depot_xy is None else depot_xy)


def travel_to_dict(instance: Instance) -> dict | None:
    """The ``travel`` object of the file (``None``: euclidean, the field is left out)."""
    model = instance.travel_model
    if model is None:
        return None
    if isinstance(model, MatrixTravel):
        return {"model": "matrix", "matrix_s": model.matrix.tolist(), "closure": model.closure}
    g = model.graph
    vertices = []
    for v in range(g.n_vertices):
        item: dict[str, Any] = {"name": g.names[v], "xy_m": g.xy[v].tolist()}
        for key in ("charger", "parking"):
            if key in g.flags and bool(g.flags[key][v]):
                item[key] = True
        vertices.append(item)
    lanes = []
    for (u, v), s in zip(g.lanes.tolist(), g.speed_limit.tolist()):
        lanes.append({"from": g.names[u], "to": g.names[v], **({"speed_limit_mps": s} if math.isfinite(s) else {})})
    return {"model": "graph", "vertices": vertices, "lanes": lanes, "depot_vertex": g.names[model.depot_vertex]}


def node_vertex_name(instance: Instance, k: int) -> str | None:
    """The vertex name of visit node ``k + 1`` under the graph model (``None`` otherwise)."""
    model = instance.travel_model
    return model.graph.names[int(model.node_vertex[k])] if isinstance(model, GraphTravel) else None
