"""The way a robot drives between two stops: along the lanes, or straight.

A *leg* is the drive from node ``a`` to node ``b`` (0 and n + 1: the depot). On an instance
with the ``graph`` travel model it follows a shortest lane path
(:meth:`beamroute.lanes.LaneGraph.path` at ``min(robot speed, lane limit)``); on a euclidean
instance it is the straight segment; a ``matrix`` instance has no positions, so a leg is just
its two ends. The VDA 5050 export and the plots and animations use the same legs, so what a
robot is told to drive is what is drawn.

A route with charging stops (:class:`~beamroute.battery.Charge`) also drives to each charger
(:func:`~beamroute.charging.stays`): a charger is stop ``n + 2 + c`` (the numbering of
:func:`beamroute.charging.stop_travel`), at its ``xy`` or lane-graph vertex.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..battery import Charge
from ..charging import stays, stop_travel
from ..fleet import start_vertex
from ..instance import Instance
from ..travel import GraphTravel

__all__ = ["Leg", "leg", "route_legs", "node_vertex", "charger_vertex"]


@dataclass(frozen=True)
class Leg:
    """One drive between two stops.

    Attributes:
        a, b: the nodes (0 and n + 1: the depot; n + 2 + c: charger c).
        vertices: lane-graph vertices passed, ``[a's, …, b's]`` (``None`` without a graph).
        xy: ``[P, 2]``, metres — the polyline driven (the stops' positions without a graph).
        t: ``[P]``, seconds from the leg's start — when each point is reached; ``t[-1]`` is the
            instance's travel time ``T_ab``.
    """

    a: int
    b: int
    vertices: tuple[int, ...] | None
    xy: np.ndarray
    t: np.ndarray


def node_vertex(instance: Instance, v: int) -> int | None:
    """The lane-graph vertex of node ``v`` (0 and n + 1: the depot), or ``None`` without a graph."""
    model = instance.travel_model
    if not isinstance(model, GraphTravel):
        return None
    return int(model.vertices[v])


def charger_vertex(instance: Instance, c: int) -> int | None:
    """The lane-graph vertex of charger ``c`` (0-based; its node's vertex when it stands at a
    node), or ``None`` without a graph."""
    model = instance.travel_model
    if not isinstance(model, GraphTravel):
        return None
    ch = instance.chargers[c]
    return int(model.node_vertex[ch.node - 1]) if ch.node is not None else int(ch.vertex or 0)


def leg(instance: Instance, a: int, b: int, speed: float | None = None, robot: int | None = None) -> Leg:
    """The leg from node ``a`` to node ``b`` at ``speed`` (default the robot's speed); a stop
    beyond ``n + 1`` is a charger (``n + 2 + c``, timed by :func:`~beamroute.charging.stop_travel`).

    ``robot`` (0-based) drives it: its own travel times and speed, and node 0 is its start
    (a mixed fleet's ``fleet[k].start_xy_m``, ``docs/fleet.md``); ``None`` (or a route beyond the
    fleet) is the instance's shared robot starting at the depot."""
    own = robot is not None and 0 <= robot < instance.robots
    chargers = max(a, b) > instance.n + 1
    if chargers:  # robot 0's times for the shared robot: the chargers are timed per robot
        T = stop_travel(instance, robot if own else 0)  # type: ignore[arg-type]
    else:
        T = instance.robot_travel(robot) if own else instance.travel  # type: ignore[arg-type]
    total = float(T[a, b])
    places = [instance.depot_xy, instance.xy, instance.depot_xy]
    if chargers:
        places.append(np.array([ch.xy for ch in instance.chargers], dtype=float).reshape(-1, 2))
    pts = np.vstack(places)
    start = instance.robot_start(robot) if own else instance.depot_xy  # type: ignore[arg-type]
    pts[0] = start
    model = instance.travel_model
    if not isinstance(model, GraphTravel):
        return Leg(a, b, None, pts[[a, b]], np.array([0.0, total]))
    g = model.graph
    v = float(
        (instance.robot_speed(robot) if own else instance.speed)  # type: ignore[arg-type]
        if speed is None
        else speed
    )
    verts = [int(x) for x in model.vertices]
    if chargers:
        verts += [int(charger_vertex(instance, c) or 0) for c in range(len(instance.chargers))]
    if start is not instance.depot_xy:
        verts[0] = start_vertex(model, start)
    path = g.path(verts[a], verts[b], v)
    xy = g.xy[path]
    if len(path) == 1:
        return Leg(a, b, tuple(path), np.vstack([xy, xy]), np.array([0.0, total]))
    lanes = [g.lane_index(u, w) for u, w in zip(path[:-1], path[1:])]
    times = g.lane_times(v)[lanes]
    t = np.r_[0.0, np.cumsum(times)]
    return Leg(a, b, tuple(int(x) for x in path), xy, t)


def route_legs(
    instance: Instance,
    route: tuple[int, ...] | list[int],
    speed: float | None = None,
    robot: int | None = None,
    charges: Sequence[Charge] = (),
) -> list[Leg]:
    """The legs of a route ``start → route[0] → … → depot`` (none for an empty route without
    charges), driven by ``robot`` (see :func:`leg`), through the chargers of its ``charges``
    (:func:`~beamroute.charging.stays`: one leg into every stay, and the return)."""
    if not route and not charges:
        return []
    seq = [0, *(s for s, _ in stays(instance, route, charges)), instance.end]
    return [leg(instance, a, b, speed, robot) for a, b in zip(seq[:-1], seq[1:])]
