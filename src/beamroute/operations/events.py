"""What an event does to an instance (``docs/operations.md``); the events file itself,
``beamroute.events/1``, is :mod:`beamroute.formats.events` (its names are re-exported here)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..formats.events import (
    EVENT_TYPES,
    EVENTS_FORMAT,
    Event,
    EventError,
    events_from_dict,
    events_to_dict,
    group_by_time,
)
from ..instance import DEFAULTS, Instance, InstanceError
from ..instance_conflicts import model_pairs
from ..lanes import LaneError
from ..travel import GraphTravel, MatrixTravel

__all__ = [
    "EVENTS_FORMAT",
    "EVENT_TYPES",
    "Event",
    "EventError",
    "events_from_dict",
    "events_to_dict",
    "group_by_time",
    "apply_to_instance",
]


def apply_to_instance(instance: Instance, events: Sequence[Event]) -> Instance:
    """``instance`` with the events' new tasks appended (visit nodes n + 1, … in event order)
    and windows changed; cancellations, delays and robots are the re-plan's business. Conflict
    pairs of a new task: the instance's conflict model when it has one and it gave the old
    pairs, else the task's ``conflicts_with``.

    Raises:
        EventError: an unknown node, a ``vertex`` without a lane graph, ``xy_m`` or ``vertex``
            on a travel matrix (``at_node`` is needed), a new task outside every cell (the field
            of the event is named).
    """
    xy = [np.asarray(row, dtype=float) for row in instance.xy]
    service = [float(w) for w in instance.service]
    windows = [tuple(float(v) for v in row) for row in instance.windows]
    extra_pairs: list[tuple[int, int]] = []
    places: list[int] = []  # per new task: its lane-graph vertex or matrix row
    late = [] if instance.late_weight is None else [float(x) for x in instance.late_weight]
    late += [0.0] * (instance.n - len(late))
    names = list(instance.task_names or [""] * instance.n)
    graph = getattr(instance.travel_model, "graph", None)
    l0 = float(instance.depot_window[1])
    for e in events:
        if e.type == "window":
            assert e.node is not None and e.window is not None
            if e.node > len(xy):
                raise EventError(f"{e.where}.node", f"node {e.node} is not a visit node (1..{len(xy)})")
            windows[e.node - 1] = e.window
        if e.type != "new_task":
            continue
        pt = _new_place(instance, graph, e, xy, places)
        xy.append(pt)
        service.append(float(e.service if e.service is not None else DEFAULTS.service_s))
        late.append(float(e.late_weight or 0.0))
        names.append(e.name)
        windows.append(e.window if e.window is not None else (e.at, max(e.at, l0)))
        new = len(xy)
        for j in e.conflicts_with or ():
            if not 1 <= j < new:
                raise EventError(
                    f"{e.where}.conflicts_with", f"node {j} is not a visit node before this task (1..{new - 1})"
                )
            extra_pairs.append((j, new))
    if len(xy) == instance.n and not any(e.type == "window" for e in events):
        return instance
    return _rebuilt(
        instance, np.vstack(xy), np.array(service), np.array(windows), extra_pairs, places, np.array(late), names
    )


def _new_place(instance: Instance, graph: Any, e: Event, xy: list[np.ndarray], places: list[int]) -> np.ndarray:
    """Where new task ``e`` stands (metres, to append to ``xy``, the nodes so far). On a lane graph
    its vertex, on a travel matrix the matrix row (and column) it takes, is appended to ``places``
    (one per new task). ``at_node`` j: node j's position, vertex or matrix row (0: the depot)."""
    matrix = instance.travel_kind == "matrix"
    n_old = instance.n
    if e.at_node is not None:
        j = e.at_node
        if j > len(xy):
            raise EventError(
                f"{e.where}.at_node", f"node {j} does not exist; give 0 (the depot) or a visit node 1..{len(xy)}"
            )
        if graph is not None:
            places.append(_vertex_of(instance, j, places))
        elif matrix:
            places.append(j if j <= n_old else places[j - n_old - 1])
        return np.asarray(instance.depot_xy if j == 0 else xy[j - 1], dtype=float)
    if matrix:
        field = "vertex" if e.vertex is not None else "xy_m"
        raise EventError(
            f"{e.where}.{field}",
            f"a travel-matrix instance has no travel times from a new {field} "
            "(no coordinates to measure from); give at_node: j instead (the task stands where node j "
            "is, with its row and column of the matrix; 0 = the depot)",
        )
    if graph is None:
        if e.vertex is not None:
            raise EventError(
                f"{e.where}.vertex", "a vertex needs a lane-graph instance (travel model graph); give xy_m or at_node"
            )
        assert e.xy is not None
        return np.asarray(e.xy, dtype=float)
    if e.vertex is None:
        raise EventError(
            f"{e.where}.xy_m",
            "on a lane-graph instance a new task stands on a vertex; give vertex (a name or 0-based index) or at_node",
        )
    try:
        v = graph.vertex(e.vertex)
    except LaneError as exc:
        raise EventError(f"{e.where}.vertex", exc.reason) from None
    places.append(v)
    return np.asarray(graph.xy[v], dtype=float)


def _vertex_of(instance: Instance, j: int, places: list[int]) -> int:
    """The lane-graph vertex of node j (0: the depot) of ``instance`` grown by new tasks at ``places``."""
    model = instance.travel_model
    assert isinstance(model, GraphTravel)
    if j == 0:
        return int(model.depot_vertex)
    return int(model.node_vertex[j - 1]) if j <= instance.n else places[j - instance.n - 1]


def _rebuilt(
    instance: Instance,
    xy: np.ndarray,
    service: np.ndarray,
    windows: np.ndarray,
    extra_pairs: list[tuple[int, int]],
    places: list[int],
    late: np.ndarray,
    names: list[str],
) -> Instance:
    """The instance on the grown node list (fleet task lists keep their nodes; new tasks are
    open to every robot that serves every node). A travel matrix grows by a copy of the row and
    column of the node each new task stands at (0 s between the two: the same place; the
    closure of the grown matrix is the grown closure)."""
    n_old = instance.n
    model = instance.travel_model
    if isinstance(model, GraphTravel):
        nv = np.r_[np.asarray(model.node_vertex), np.asarray(places, dtype=np.int64)]
        model = GraphTravel(model.graph, nv, model.depot_vertex)
    elif isinstance(model, MatrixTravel) and places:
        idx = np.r_[np.arange(n_old + 1), np.asarray(places, dtype=np.int64)]
        model = MatrixTravel(np.asarray(model.matrix)[np.ix_(idx, idx)], model.closure)
    pairs = np.asarray(instance.conflicts).reshape(-1, 2)
    spec = dict(instance.conflict_spec)
    try:
        if spec.get("model") not in (None, "none") and len(xy) > n_old:
            from_model = model_pairs(spec, instance.network, instance.xy)
            if np.array_equal(from_model.reshape(-1, 2), pairs):
                pairs = model_pairs(spec, instance.network, xy)
            else:
                spec = {}
        if extra_pairs:
            pairs = np.unique(np.vstack([pairs, np.asarray(extra_pairs)]), axis=0)
        return instance.replace(
            xy=xy,
            service=service,
            windows=windows,
            conflicts=pairs,
            conflict_spec=spec,
            travel_model=model,
            late_weight=late,
            task_names=tuple(names),
            # a new task is mandatory
            penalty=None if instance.penalty is None else np.r_[instance.penalty, np.full(len(xy) - n_old, np.inf)],
        )
    except InstanceError as exc:
        field = exc.field
        m = field.split("]", 1)
        if field.startswith("nodes[") and int(m[0][6:]) >= n_old:
            raise EventError(f"new_task node {int(m[0][6:]) + 1}", exc.reason) from None
        raise EventError("events", str(exc)) from None
