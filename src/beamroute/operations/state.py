"""Where every robot is at time t, from a plan (``docs/operations.md``, "State at time t").

A robot's **track** is its timeline as a list of :class:`Stop`: where it starts (its fleet start,
leaving at ``e_0``), each visit node (arrival, start of service ``t_i``, end ``t_i + w_i``), a
*resume* point where a re-plan took it over mid-floor, and the depot at its return — or a *down*
point where it broke down. Between two stops it drives at its own speed: on a straight line
(euclidean travel) or along the lanes of the shortest path (lane graph); on a travel matrix it
takes the matrix's seconds and has no position between the two nodes (every stop then names the
matrix node it stands at, :attr:`Stop.place`). Under ``allow_wait`` a robot that arrives early
waits at the node until its service starts.

:func:`state_at` reads the tracks at time t: per robot what is done (services started before or
at t, finished or not), what it is doing (``in_service``, ``charging``, ``travelling`` with the
leg's fraction driven, ``waiting``, ``idle`` before it leaves, ``returned``, ``down``), where it is, when it is
free again and what is left.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..battery import Charge
from ..charging import route_timeline, stays, stop_travel
from ..instance import Instance
from ..plan import Plan, robot_travel

__all__ = [
    "Stop",
    "Track",
    "RobotState",
    "tracks_from_plan",
    "state_at",
    "position_on_leg",
    "robot_speed",
    "start_vertex",
    "node_place",
    "matrix_place",
    "charger_place",
    "track_charges",
    "track_energy",
]


@dataclass(frozen=True)
class Stop:
    """One stop of a robot's track.

    Attributes:
        kind: ``start``, ``task``, ``charge``, ``resume``, ``down`` or ``end`` (the depot).
        xy: where, metres.
        vertex: the lane-graph vertex (``None`` without a lane graph).
        node: the visit node of a ``task`` stop (1-based), else ``None``.
        arrive: when the robot gets there, seconds.
        begin: start of service (``task``) or of the charge (``charge``), else ``arrive``.
        leave: when it drives on (``task``: ``begin + w``; ``charge``: its end; ``down``,
            ``end``: ``inf``).
        place: on a travel-matrix instance, the node whose matrix row and column the stop is at
            (0: the depot, else a visit node; a ``resume`` or ``down`` stop is at the node the
            robot drove to or served); ``None`` under the other travel models.
        charger: the charger (0-based) of a ``charge`` stop, else ``None``.
        wh: the energy a ``charge`` stop gains, Wh (0 for the other kinds).
        drive_s: the seconds the leg into this stop costs energy for, when they are not the
            seconds it took (the shift simulator's ``leg_energy="planned"``: its planned
            seconds, however long it took); ``None``: the seconds it took.
    """

    kind: str
    xy: tuple[float, float]
    vertex: int | None
    node: int | None
    arrive: float
    begin: float
    leave: float
    place: int | None = None
    charger: int | None = None
    wh: float = 0.0
    drive_s: float | None = None


@dataclass(frozen=True)
class Track:
    """Robot ``robot``'s (0-based) timeline: its stops in order."""

    robot: int
    stops: tuple[Stop, ...]

    @property
    def tasks(self) -> tuple[Stop, ...]:
        return tuple(s for s in self.stops if s.kind == "task")


@dataclass(frozen=True)
class RobotState:
    """Robot ``robot`` (1-based) at time ``at``.

    Attributes:
        done: visit nodes whose service started at or before ``at`` (in order; the last may be
            in service).
        doing: ``idle`` (not left yet), ``in_service``, ``charging``, ``travelling``, ``waiting``
            (at a node before its service, at a charger before its charge), ``returned``,
            ``down``.
        node: the node in service, or the node it drives to / waits at (``None``: to the depot
            or a charger, or at one).
        fraction: of the current leg driven, 0…1 (``travelling``), else 0 or 1.
        xy: its position, metres (on a travel matrix, mid-leg: a point on the straight line
            between the two nodes' ``xy_m``, for display only — the matrix has no positions).
        vertex: on a lane graph, the vertex it is at or reaches next (``None`` otherwise).
        free_at: when it can take a new leg at ``vertex`` / ``xy`` of the next vertex (on a lane
            graph, when it reaches that vertex; on a travel matrix, when it reaches the node it
            drives to; in service, when the service ends), seconds.
        free_xy: where it is free (the next vertex on a lane graph, the node driven to on a
            travel matrix; else ``xy``).
        left: visit nodes still to serve in the plan, in order.
        place: on a travel matrix, the node it is at or drives to (0: the depot), where it is
            free; ``None`` under the other travel models.
    """

    robot: int
    at: float
    done: tuple[int, ...]
    doing: str
    node: int | None
    fraction: float
    xy: tuple[float, float]
    vertex: int | None
    free_at: float
    free_xy: tuple[float, float]
    left: tuple[int, ...]
    place: int | None = None


def robot_speed(instance: Instance, k: int) -> float:
    """Robot k's speed, m/s (:meth:`Instance.robot_speed <beamroute.instance.Instance.robot_speed>`)."""
    return float(instance.robot_speed(k))


def start_vertex(instance: Instance, k: int) -> int | None:
    """The lane-graph vertex robot k starts on (``None`` without a lane graph)."""
    model = instance.travel_model
    graph = getattr(model, "graph", None)
    if graph is None:
        return None
    xy = instance.robot_start(k)
    hit = np.flatnonzero(np.all(np.abs(graph.xy - xy) <= 1e-6 * (1.0 + np.abs(graph.xy)), axis=1))
    return int(hit[0]) if len(hit) else int(model.depot_vertex)  # type: ignore[union-attr]


def matrix_place(instance: Instance, v: int) -> int | None:
    """The matrix node of node v (0 or n + 1: the depot, 0) on a travel-matrix instance, else ``None``."""
    if instance.travel_kind != "matrix":
        return None
    return v if 1 <= v <= instance.n else 0


def node_place(instance: Instance, v: int) -> tuple[tuple[float, float], int | None, int | None]:
    """Position, lane-graph vertex and matrix place (:attr:`Stop.place`) of node v (0 or n + 1:
    the depot)."""
    model = instance.travel_model
    graph = getattr(model, "graph", None)
    if 1 <= v <= instance.n:
        xy = instance.xy[v - 1]
        vert = None if graph is None else int(model.node_vertex[v - 1])  # type: ignore[union-attr]
    else:
        xy = instance.depot_xy
        vert = None if graph is None else int(model.depot_vertex)  # type: ignore[union-attr]
    return (float(xy[0]), float(xy[1])), vert, matrix_place(instance, v)


def charger_place(instance: Instance, c: int) -> tuple[tuple[float, float], int | None, int | None]:
    """Position, lane-graph vertex and matrix place (:attr:`Stop.place`) of charger ``c``
    (0-based): those of its node when it stands at one."""
    ch = instance.chargers[c]
    if ch.node is not None:
        return node_place(instance, ch.node)
    return (float(ch.xy[0]), float(ch.xy[1])), ch.vertex, None


def tracks_from_plan(instance: Instance, plan: Plan) -> tuple[Track, ...]:
    """Every robot's track under ``plan`` (route k = robot k, from its fleet start at ``e_0``),
    with its charges (timed as :func:`~beamroute.charging.route_timeline` times them)."""
    w = instance.all_service
    e0 = float(instance.depot_window[0])
    out = []
    for k, (route, starts, ret) in enumerate(zip(plan.routes, plan.start, plan.returns)):
        charges = plan.route_charges(k)
        if charges:  # recomputed: the times and the energy each charge really gains
            tl = route_timeline(instance, k, route, starts, charges)
            starts, charges = tl.starts, tl.charges
        T = stop_travel(instance, k) if charges else robot_travel(instance, k)
        start_of = dict(zip(route, starts))
        sxy = instance.robot_start(k)
        home = matrix_place(instance, 0)  # a matrix robot starts at the depot (no start of its own)
        stops = [Stop("start", (float(sxy[0]), float(sxy[1])), start_vertex(instance, k), None, e0, e0, e0, home)]
        prev, leave = 0, e0
        for i, ch in stays(instance, route, charges):  # i: a visit node, or n + 2 + charger
            arrive = leave + float(T[prev, i])
            if ch is not None:
                xy, vert, place = charger_place(instance, ch.charger)
                stops.append(Stop("charge", xy, vert, None, arrive, ch.start, ch.end, place, ch.charger, ch.wh))
                prev, leave = i, ch.end
                continue
            t = start_of[i]
            xy, vert, place = node_place(instance, i)
            stops.append(Stop("task", xy, vert, i, min(arrive, t), t, t + float(w[i]), place))
            prev, leave = i, t + float(w[i])
        xy, vert, place = node_place(instance, instance.end)
        back = float(ret) if route or charges else e0
        stops.append(Stop("end", xy, vert, None, back, back, math.inf, place))
        out.append(Track(k, tuple(stops)))
    return tuple(out)


def track_charges(stops: Sequence[Stop]) -> tuple[Charge, ...]:
    """The charges of the ``charge`` stops among ``stops`` (a track, or its first part), each
    ``after`` the number of visit nodes before it."""
    out, after = [], 0
    for s in stops:
        after += s.kind == "task"
        if s.kind == "charge" and s.charger is not None:
            out.append(Charge(s.charger, after, s.begin, s.leave, s.wh))
    return tuple(out)


def track_energy(instance: Instance, track: Track, upto: int, arrive: float) -> float:
    """Robot ``track.robot``'s energy (Wh) on reaching, at ``arrive`` seconds, a point on the
    leg after stop ``upto - 1`` (``arrive`` = that stop's ``leave``: where it stands): its
    battery's ``initial_wh`` less ``wh_per_m`` per metre driven (seconds driven × its speed, as
    :func:`~beamroute.charging.route_timeline` counts) and ``wh_per_service_s`` per second of
    service, plus what each charge gained (a leg whose :attr:`Stop.drive_s` is set costs those
    seconds). Waiting, a resume point and a delay spend nothing.
    ``nan`` for a robot without a battery."""
    k = track.robot
    battery = instance.batteries[k] if instance.batteries is not None else None
    if battery is None:
        return math.nan
    per_s = robot_speed(instance, k) * battery.wh_per_m
    stops = track.stops[:upto]
    E = battery.initial_wh
    for a, b in zip(stops, stops[1:]):
        E -= per_s * _drive(a, b, b.arrive)
        if b.kind == "task":
            E -= battery.wh_per_service_s * (b.leave - b.begin)
        E += b.wh
    if upto < len(track.stops):  # part of the leg into the next stop
        return E - per_s * _drive(stops[-1], track.stops[upto], arrive)
    return E - per_s * max(arrive - stops[-1].leave, 0.0)


def _drive(a: Stop, b: Stop, until: float) -> float:
    """The seconds of driving from ``a`` towards ``b`` up to ``until`` that cost energy: as
    driven, or that share of ``b.drive_s`` (:attr:`Stop.drive_s`)."""
    took = max(min(until, b.arrive) - a.leave, 0.0)
    if b.drive_s is None:
        return took
    whole = b.arrive - a.leave
    return b.drive_s if whole <= 0 else b.drive_s * took / whole


def position_on_leg(
    instance: Instance, k: int, a: Stop, b: Stop, t: float
) -> tuple[tuple[float, float], int | None, float, tuple[float, float], float]:
    """Robot k on the leg from stop ``a`` (left at ``a.leave``) to ``b`` at time ``t``:
    ``(xy, next vertex, fraction driven, where it is next free, when)``. Euclidean: on the
    straight line, free where it is; lane graph: between two vertices of the shortest path at
    the robot's speed, free at the next vertex (it cannot turn mid-lane); travel matrix: free at
    ``b`` when it gets there (``b.arrive``: there is no place between two nodes to turn at; the
    ``xy`` on the straight line is for display only)."""
    drive = max(b.arrive - a.leave, 0.0)
    frac = 1.0 if drive <= 0 else min(max((t - a.leave) / drive, 0.0), 1.0)
    graph = getattr(instance.travel_model, "graph", None)
    pa, pb = np.asarray(a.xy), np.asarray(b.xy)
    if instance.travel_kind == "matrix":
        xy = pa + frac * (pb - pa)
        return (float(xy[0]), float(xy[1])), None, frac, b.xy, max(t, b.arrive)
    if graph is None or a.vertex is None or b.vertex is None:
        xy = pa + frac * (pb - pa)
        p = (float(xy[0]), float(xy[1]))
        return p, None, frac, p, t
    speed = robot_speed(instance, k)
    path = graph.path(a.vertex, b.vertex, speed)
    lane_t = graph.lane_times(speed)
    clock = a.leave
    for u, v in zip(path, path[1:]):
        dt = float(lane_t[graph.lane_index(u, v)])
        if clock + dt >= t:
            f = 1.0 if dt <= 0 else (t - clock) / dt
            xy = graph.xy[u] + f * (graph.xy[v] - graph.xy[u])
            nxt = (float(graph.xy[v][0]), float(graph.xy[v][1]))
            return (float(xy[0]), float(xy[1])), int(v), frac, nxt, clock + dt
        clock += dt
    return b.xy, b.vertex, 1.0, b.xy, max(t, b.arrive)


def state_at(instance: Instance, tracks: Sequence[Track], t: float) -> list[RobotState]:
    """Every robot's :class:`RobotState` at time ``t`` (seconds) on ``tracks``."""
    return [_robot_state(instance, tr, t) for tr in tracks]


def _robot_state(instance: Instance, tr: Track, t: float) -> RobotState:
    stops = tr.stops
    done = tuple(s.node for s in stops if s.kind == "task" and s.begin <= t and s.node is not None)
    left = tuple(s.node for s in stops if s.kind == "task" and s.begin > t and s.node is not None)

    def make(
        doing: str,
        s: Stop,
        node: int | None,
        frac: float,
        free: float,
        xy: tuple[float, float] | None = None,
        vertex: int | None = None,
        free_xy: tuple[float, float] | None = None,
    ) -> RobotState:
        here = s.xy if xy is None else xy
        return RobotState(
            tr.robot + 1,
            t,
            done,
            doing,
            node,
            frac,
            here,
            s.vertex if xy is None else vertex,
            free,
            here if free_xy is None else free_xy,
            left,
            s.place,
        )

    first = stops[0]
    if t < first.leave:
        return make("idle", first, None, 0.0, first.leave)
    for a, b in zip(stops, stops[1:]):
        if a.leave <= t < b.arrive:
            xy, vert, frac, fxy, free = position_on_leg(instance, tr.robot, a, b, t)
            return make("travelling", b, b.node, frac, free, xy, vert, fxy)
        if b.arrive <= t < b.leave or b.kind in ("down", "end"):
            if b.kind == "down":
                return make("down", b, None, 1.0, math.inf)
            if b.kind == "end":
                return make("returned", b, None, 1.0, t)
            if b.kind == "resume":
                return make("waiting", b, None, 1.0, max(t, b.leave))
            if b.kind == "charge":
                return make("waiting" if t < b.begin else "charging", b, None, 1.0, b.leave if t >= b.begin else t)
            if t < b.begin:
                return make("waiting", b, b.node, 1.0, t)
            return make("in_service", b, b.node, 1.0, b.leave)
    last = stops[-1]
    return make("returned", last, None, 1.0, t)
