"""The residual problem of a re-plan at time t (``docs/operations.md``, "How a re-plan works").

What was served or started by t is frozen. Each robot still in service becomes a robot of a
mixed fleet (``docs/fleet.md``) that *starts where it is free* (:class:`Resume`: its position at t
on a straight-line leg, the next vertex of its lane path, the node it drives to on a travel
matrix, the node whose service it is in, the depot if it is back) and serves the remaining
tasks; on a travel matrix the residual matrix takes each anchor's row and column from the node
it resumes at (:func:`matrix_residual`). Its ready time enters as an **anchor**
node: residual node r (1 ≤ r ≤ L, one per live robot) stands at its start, only robot r may serve
it, its window is ``[t − LEAD, t − LEAD + slack]`` (the residual depot opens at ``t − LEAD``,
:func:`lead_s`, less in the first seconds;
the slack is half the shortest service, so only a first stop starts in time) and its
service lasts until the robot is ready — so every robot serves its anchor first, every engine
honours the ready time, and every robot serves a node (paper p1) even if it takes no task. A robot
in service at t carries that node's conflict pairs on its anchor: the frozen service interval
stays in the collision check of every engine (MP-CA across the frozen and the new part).

Batteries (``docs/operations.md``, "Batteries in a re-plan"): each live robot starts the
residual problem with the energy it has where it is free (:func:`~.state.track_energy`); a
charge begun by t is frozen, one running at t is carried on the anchor as a running service is
(its charger takes no other robot until it ends, and its interference stays in the check);
the residual chargers are the instance's, their conflicts in residual numbering.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..battery import Charge
from ..fleet import Robot
from ..instance import Instance
from ..plan import Plan
from ..travel import GraphTravel, MatrixTravel
from .events import Event, EventError
from .replan_error import ReplanError
from .residual_energy import held_charge_pairs, residual_batteries, residual_chargers
from .residual_rules import check_pair_cancels, residual_rules
from .state import RobotState, Stop, Track, robot_speed, state_at, track_charges, track_energy

__all__ = [
    "LEAD",
    "MIN_LEAD",
    "lead_s",
    "Resume",
    "Residual",
    "ReplanError",
    "build_residual",
    "matrix_residual",
]

#: seconds between the residual depot's opening and the re-plan time: every anchor's service
#: (until its robot is ready) is then at least this long, so it is positive.
LEAD = 1.0
#: the least lead (:func:`lead_s`) of a re-plan in the first ``2 · LEAD`` seconds.
MIN_LEAD = 0.05


def lead_s(t: float) -> float:
    """The lead of a re-plan at ``t`` seconds: :data:`LEAD`, or ``t / 2`` when that is less (but
    at least :data:`MIN_LEAD`), so that a re-plan early in the shift does not open the residual
    depot before time 0 (the paper's MILP has ``t ≥ 0``)."""
    half = 0.5 * t
    return half if MIN_LEAD <= half < LEAD else LEAD


@dataclass(frozen=True)
class Resume:
    """Where and when robot ``robot`` (0-based) takes up the new plan.

    Attributes:
        stop: a ``resume`` (live robot) or ``down`` :class:`Stop` (position, vertex, arrive, leave).
        frozen: its frozen visit nodes (served or started by t), in order, with their starts.
        carries: the node whose service is still running at t (its conflicts go on the anchor).
        cut: the index in the old track of the stop the resume replaces (the old one is cut
            there).
        frozen_charges: its charges begun by t (``after`` counts its frozen nodes).
        carries_charge: the charger (0-based) of the charge still running at t, or ``None``.
        energy_wh: its energy when it is ready (``stop.leave``), Wh; ``nan`` without a battery.
    """

    robot: int
    stop: Stop
    frozen: tuple[int, ...]
    frozen_starts: tuple[float, ...]
    carries: int | None
    cut: int
    frozen_charges: tuple[Charge, ...] = ()
    carries_charge: int | None = None
    energy_wh: float = math.nan


@dataclass(frozen=True)
class Residual:
    """The residual problem at time ``at``.

    Attributes:
        instance: the residual instance (anchors 1..L, then the remaining tasks).
        full: the whole instance after the events (new tasks appended).
        node_of: ``[m + 1]`` int: residual node → full visit node (0 for anchors and index 0).
        robot_of: residual robot r → full robot (0-based).
        resumes: per full robot, its :class:`Resume`.
        remaining: full visit nodes still to serve, ascending.
        cancelled, down: full nodes cancelled, full robots (0-based) down after the events.
        warm: warm-start routes in residual numbering (the old order kept).
    """

    at: float
    instance: Instance
    full: Instance
    node_of: np.ndarray
    robot_of: tuple[int, ...]
    resumes: tuple[Resume, ...]
    remaining: tuple[int, ...]
    cancelled: frozenset[int]
    down: frozenset[int]
    warm: tuple[tuple[int, ...], ...]

    @property
    def open_s(self) -> float:
        """The residual depot's opening ``t − lead`` (every anchor's start), seconds."""
        return self.at - lead_s(self.at)

    def residual_index(self) -> dict[int, int]:
        """Full visit node → residual node, for the remaining tasks."""
        return {int(v): i for i, v in enumerate(self.node_of) if v > 0}


def _check_events(
    prev: Instance,
    full: Instance,
    states: Sequence[RobotState],
    events: Sequence[Event],
    cancelled: set[int],
    down: set[int],
) -> dict[int, float]:
    """Apply cancellations and robot events to ``cancelled`` / ``down``; the delays per robot.
    An event naming a robot or node that does not exist, or a started task, is an
    :class:`EventError` naming it."""
    started = {v: s.robot for s in states for v in s.done}
    delays: dict[int, float] = {}
    for e in events:
        if e.robot is not None and e.robot > prev.robots:
            raise EventError(f"{e.where}.robot", f"robot {e.robot} does not exist (1..{prev.robots})")
        k = None if e.robot is None else e.robot - 1
        if e.type in ("cancel_task", "window"):
            assert e.node is not None
            if e.node > full.n:
                raise EventError(f"{e.where}.node", f"node {e.node} is not a visit node (1..{full.n})")
            what = "cancelled" if e.type == "cancel_task" else "given a new window"
            if e.node in started:
                raise EventError(
                    f"{e.where}.node",
                    f"node {e.node} was started by robot {started[e.node]} before "
                    f"{e.at:g} s; a started task cannot be {what}",
                )
            if e.node in cancelled:
                raise EventError(f"{e.where}.node", f"node {e.node} is cancelled already")
            if e.type == "cancel_task":
                cancelled.add(e.node)
        elif e.type == "robot_down":
            assert k is not None
            if k in down:
                raise EventError(f"{e.where}.robot", f"robot {e.robot} is down already")
            down.add(k)
        elif e.type == "robot_up":
            assert k is not None
            if k not in down:
                raise EventError(f"{e.where}.robot", f"robot {e.robot} is not down")
            down.discard(k)
        elif e.type == "delay":
            assert k is not None and e.delay is not None
            delays[k] = delays.get(k, 0.0) + e.delay
    for k in delays:
        if k in down:
            raise EventError("events", f"robot {k + 1} is down at the re-plan; a delay does not apply to it")
    return delays


def _resume(instance: Instance, track: Track, st: RobotState, delay: float, t: float, down: bool) -> Resume:
    """Robot ``track.robot``'s resume (or down) point from its state at t: the old track is kept
    up to ``cut`` (the leg it is on, or the stop it stands at, is replaced). A robot held at an
    earlier resume point (a delay not yet over) stays held until then."""
    stops = track.stops
    frozen = tuple(s for s in stops if s.kind == "task" and s.begin <= t)
    carries = carries_charge = None
    if st.doing == "idle":
        cut, arrive = 1, stops[0].leave
        hold = arrive
    else:
        c = max(i for i, s in enumerate(stops) if s.arrive <= t)
        if st.doing in ("in_service", "charging"):
            cut, arrive = c + 1, stops[c].leave
            carries, carries_charge = stops[c].node, stops[c].charger
            hold = arrive
        elif st.doing == "travelling":
            cut, arrive = c + 1, st.free_at
            nxt = stops[c + 1]  # a leg ending at an earlier resume point: held there until it was ready
            hold = nxt.leave if nxt.kind == "resume" and arrive >= nxt.arrive - 1e-9 else arrive
        else:  # waiting at a task or a charge not started or at a resume point, returned, down
            cut, arrive = c, stops[c].arrive
            hold = stops[c].leave if stops[c].kind == "resume" else arrive
    ready = math.inf if down else max(hold, t) + delay
    stop = Stop("down" if down else "resume", st.free_xy, st.vertex, None, arrive, arrive, ready, st.place)
    return Resume(
        track.robot,
        stop,
        tuple(s.node for s in frozen if s.node is not None),
        tuple(s.begin for s in frozen),
        carries,
        cut,
        track_charges(stops[:cut]),
        carries_charge,
        math.nan if down else track_energy(instance, track, cut, arrive),
    )


def build_residual(
    prev: Instance,
    tracks: Sequence[Track],
    full: Instance,
    t: float,
    events: Sequence[Event],
    cancelled: frozenset[int],
    down: frozenset[int],
    old_plan: Plan,
) -> Residual:
    """The residual problem at ``t`` of the schedule ``tracks`` on ``prev`` after ``events``
    (``full``: ``prev`` with the events' new tasks; ``cancelled`` / ``down`` before the events).

    Raises:
        EventError: an event that does not fit the plan (named).
        ReplanError: a re-plan after the depot closes, or no robot left for the remaining tasks.
    """
    if t - lead_s(t) >= float(full.depot_window[1]):
        raise ReplanError(
            f"the re-plan at {t:g} s is after the depot closes (l_0 = {float(full.depot_window[1]):g} s)",
            bad_input=True,
        )
    states = state_at(prev, tracks, t)
    canc, dn = set(cancelled), set(down)
    delays = _check_events(prev, full, states, events, canc, dn)
    resumes = tuple(
        _resume(prev, tr, st, delays.get(tr.robot, 0.0), t, tr.robot in dn) for tr, st in zip(tracks, states)
    )
    done = {v: (r.robot, s) for r in resumes for v, s in zip(r.frozen, r.frozen_starts)}
    check_pair_cancels(full, events, canc, done)
    remaining = tuple(v for v in range(1, full.n + 1) if v not in done and v not in canc)
    live = tuple(k for k in range(full.robots) if k not in dn)
    if not live:
        if remaining:
            raise ReplanError(f"every robot is down: nobody can serve the {len(remaining)} remaining task(s)")
        raise ReplanError("every robot is down")
    inst = _residual_instance(full, t, live, resumes, remaining, done)
    node_of = np.r_[np.zeros(len(live) + 1, dtype=np.int64), np.asarray(remaining, dtype=np.int64)]
    res = Residual(t, inst, full, node_of, live, resumes, remaining, frozenset(canc), frozenset(dn), ())
    return dataclasses.replace(res, warm=_warm(res, old_plan))


def _residual_instance(
    full: Instance,
    t: float,
    live: tuple[int, ...],
    resumes: Sequence[Resume],
    remaining: tuple[int, ...],
    done: dict[int, tuple[int, float]],
) -> Instance:
    """Anchors 1..L (one per live robot), then ``remaining``; robots start at their resume points
    (``done``: served or started node → its robot and start, for the shift rules)."""
    lead = lead_s(t)
    e0 = t - lead
    L = len(live)
    rem = np.asarray(remaining, dtype=np.int64)
    anchors = [resumes[k].stop for k in live]
    xy = np.vstack([np.array([s.xy for s in anchors], dtype=float).reshape(-1, 2), full.xy[rem - 1]])
    service = np.r_[[s.leave - e0 for s in anchors], full.service[rem - 1]]
    # an anchor's window is [e0, e0 + slack]: only first on its route can it start in time (a node
    # before it ends its service after e0 + slack); a zero-width window trips CP-SAT's scaling
    slack = 0.5 * min([lead, *full.service[rem - 1]])
    index = {int(v): L + 1 + i for i, v in enumerate(remaining)}
    carried = {int(c): r + 1 for r, k in enumerate(live) if (c := resumes[k].carries) is not None}
    held = {r + 1: c for r, k in enumerate(live) if (c := resumes[k].carries_charge) is not None}
    batteries = residual_batteries(full, live, anchors, [resumes[k].energy_wh for k in live], e0)
    chargers = residual_chargers(full, held, index, carried)
    pairs = held_charge_pairs(full, held, index, carried)
    rules = residual_rules(full, live, remaining, index, carried, done)
    closes = np.array([rules.closes.get(int(v), np.inf) for v in remaining])
    tasks_w = np.column_stack([full.windows[rem - 1, 0], np.minimum(full.windows[rem - 1, 1], closes)])
    windows = np.vstack([np.tile([e0, e0 + slack], (L, 1)), tasks_w])
    for v, r in carried.items():
        index.setdefault(-v, r)  # negative: the anchor of a running service
    for i, j in np.asarray(full.conflicts).reshape(-1, 2):
        a = index.get(int(i), index.get(-int(i)))
        b = index.get(int(j), index.get(-int(j)))
        if a is not None and b is not None:
            pairs.append((min(a, b), max(a, b)))
    matrix = isinstance(full.travel_model, MatrixTravel)
    fleet = []
    for r, k in enumerate(live):
        # own anchor, allowed tasks (a delivery only on the robot with its load)
        tasks = (r + 1, *(index[v] for v in remaining if full.may_serve(k, v) and rules.owner.get(v, k) == k))
        rob = full.fleet[k] if full.fleet is not None else Robot()
        if matrix:  # seconds given: no speed or start of its own; it reaches its anchor at once (matrix_residual)
            fleet.append(Robot(tasks=tasks, name=rob.name))
        else:
            fleet.append(Robot(speed=robot_speed(full, k), start_xy=anchors[r].xy, tasks=tasks, name=rob.name))
    model = full.travel_model
    if isinstance(model, GraphTravel):
        verts = np.r_[np.array([s.vertex for s in anchors], dtype=np.int64), np.asarray(model.node_vertex)[rem - 1]]
        model = GraphTravel(model.graph, verts, model.depot_vertex)
    elif isinstance(model, MatrixTravel):
        model = matrix_residual(full, [s.place for s in anchors], rem)
    return Instance(
        xy=xy,
        service=service,
        windows=windows,
        depot_xy=full.depot_xy,
        depot_window=np.array([e0, float(full.depot_window[1])]),
        robots=L,
        speed=full.speed,
        network=None,
        conflict_spec={},
        conflicts=np.array(sorted(set(pairs)), dtype=np.int64).reshape(-1, 2),
        allow_wait=full.allow_wait,
        name=f"{full.name or 'plan'}@{t:g}s",
        travel_model=model,
        fleet=tuple(fleet),
        # a delivery's max-ride close is hard (before its soft close: it cannot be late)
        late_weight=None
        if full.late_weight is None
        else np.r_[np.zeros(L), np.where(closes < np.inf, 0.0, full.late_weight[rem - 1])],
        task_names=None if full.task_names is None else (*([""] * L), *(full.task_names[v - 1] for v in rem)),
        resources=rules.resources,
        pickup_delivery=rules.pickup_delivery,
        penalty=rules.penalty,
        batteries=batteries,
        chargers=chargers,
    )


def matrix_residual(full: Instance, places: Sequence[int | None], remaining: np.ndarray) -> MatrixTravel:
    """The residual travel matrix of a travel-matrix instance: depot first, then one anchor per
    live robot at the node it resumes at (``places``: 0 the depot, else a visit node), then the
    ``remaining`` visit nodes — every row and column that of its node in ``full``'s travel
    (after the closure: the seconds the robots really drive). The residual robots start at the
    depot at ``t − lead`` (a matrix gives no robot a start of its own), so the depot row is 0
    to every anchor: each robot is at its anchor at once, then drives the matrix's seconds from
    its resume node. ``closure="none"``: the closure of that row (a free hop from the depot
    to any anchor) is no road; the engines' bounds use it as the valid, weaker lower bound it is."""
    assert all(p is not None for p in places), "a resume point on a travel-matrix instance names its node"
    if any(full.robot_travel(k) is not full.travel for k in range(full.robots)):  # fleet.robot_travel_matrix
        raise ReplanError(
            "a travel matrix with travel of a robot's own cannot be re-planned; the residual matrix "
            "is built from the instance's one",
            bad_input=True,
        )
    idx = np.r_[0, np.asarray(places, dtype=np.int64), np.asarray(remaining, dtype=np.int64)]
    M = np.array(np.asarray(full.travel)[np.ix_(idx, idx)], dtype=float)
    M[0, 1 : len(places) + 1] = 0.0
    return MatrixTravel(M, "none")


def _warm(res: Residual, old: Plan) -> tuple[tuple[int, ...], ...]:
    """Warm-start routes in residual numbering: each live robot its anchor and its old remaining
    order; tasks without a robot (new, or a down robot's) go to the shortest allowed route."""
    idx = res.residual_index()
    routes: list[list[int]] = []
    placed: set[int] = set()
    for r, k in enumerate(res.robot_of):
        own = [idx[v] for v in (old.routes[k] if k < len(old.routes) else ()) if v in idx and idx[v] not in placed]
        placed.update(own)
        routes.append([r + 1, *own])
    for i in range(len(res.robot_of) + 1, res.instance.n + 1):
        if i in placed:
            continue
        ok = [r for r in range(len(routes)) if res.instance.may_serve(r, i)] or list(range(len(routes)))
        best = min(ok, key=lambda r: len(routes[r]))
        routes[best].append(i)
    return tuple(tuple(r) for r in routes)
