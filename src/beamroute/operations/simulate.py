"""A seeded discrete-event simulation of a shift (``docs/operations.md``, "Simulating a shift").

SimPy drives the clock: tasks arrive (a Poisson process, or given arrivals), robots fail and
recover (exponential times between failures and repairs); on every such event the planner
re-plans (:func:`~beamroute.operations.replan.replan_once`, any engine, a time budget per
re-plan) from what *actually* happened. Between events each robot executes its queue with
random travel and service times: every leg takes its planned time × a gamma factor of mean 1
and coefficient of variation ``travel_cv`` (``service_cv`` for services), drawn per task up
front, so two schemes run on the same seed see the same arrivals, failures and factors
(common random numbers). A robot whose window has closed is late, not stopped; with soft
windows (``SimParams.late_weight``) the planner plans it late rather than rejecting the task.

On a travel-matrix instance every stop names its matrix node (:attr:`~beamroute.operations.state.Stop.place`):
a leg takes the matrix's seconds from the node the robot is at × the factor, an arrival stands
``at_node`` (a random one at a uniformly random visit node of the instance), and a re-plan
takes a robot mid-leg up at the node it drives to, when it gets there (the residual code's
rule, :func:`~beamroute.operations.state.position_on_leg`).

Many shifts (seeds × schemes) run as :class:`SimJob` through :func:`run_job`, a module-level
function the executors of ``beamroute reproduce`` (process pool, Dask, serial) call in their
workers: the SimPy clock and the engines run there, the result comes back as plain data.

The outcome (:class:`Outcome`) is what happened: each robot's stops, each service interval,
the realised collisions and each service's rate under the channel model
(:func:`~beamroute.operations.served.evaluate_served` on the realised intervals).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import simpy

from ..channel_models import parse_channel
from ..instance import MAX_NODES, Instance
from ..objective import Objective
from ..plan import Plan
from ..solvers import SolveError, solve
from .events import Event, EventError, apply_to_instance
from .outcome import Outcome, realise, summary
from .replan import Schedule, replan_once
from .replan_error import EmptyBatteryError
from .residual import ReplanError
from .sim_params import LEG_ENERGY, REPLAN_ITERATIONS, REPLAN_TIME_S, SAFETY_CAP_S, Arrival, SimParams
from .state import Stop, Track, charger_place, node_place, robot_speed, track_charges, track_energy, tracks_from_plan

__all__ = [
    "LEG_ENERGY",
    "REPLAN_ITERATIONS",
    "REPLAN_TIME_S",
    "SAFETY_CAP_S",
    "SimParams",
    "Arrival",
    "Outcome",
    "SimJob",
    "simulate",
    "summary",
    "run_job",
    "objective_of",
    "soft_windows",
    "check_arrivals",
]


def _gamma(rng: np.random.Generator, cv: float, size: int) -> np.ndarray:
    """Factors of mean 1 and coefficient of variation ``cv`` (all 1 for cv = 0)."""
    if cv <= 0:
        return np.ones(size)
    k = 1.0 / cv**2
    return rng.gamma(k, 1.0 / k, size)


class _Shift:
    """The simulation state: the full instance so far, each robot's actual track, the noise."""

    def __init__(self, instance: Instance, params: SimParams, seed: int) -> None:
        self.p = params
        self.seed = seed
        rng = np.random.default_rng(seed)
        streams = rng.spawn(4)
        self.shift = float(params.shift_s if params.shift_s is not None else instance.depot_window[1])
        self.arrivals = params.arrivals if params.arrivals is not None else self._poisson(instance, streams[0])
        n_max = instance.n + len(self.arrivals) + 1
        self.f_travel = _gamma(streams[1], params.travel_cv, n_max + instance.robots * 64)
        self.f_service = _gamma(streams[2], params.service_cv, n_max)
        self.fail_rng = streams[3]
        self.home = 0

    def _poisson(self, instance: Instance, rng: np.random.Generator) -> tuple[Arrival, ...]:
        rate = self.p.arrival_rate_per_h / 3600.0
        out: list[Arrival] = []
        t = 0.0
        graph = getattr(instance.travel_model, "graph", None)
        while rate > 0:
            t += float(rng.exponential(1.0 / rate))
            if t >= self.shift:
                break
            if instance.n + len(out) >= MAX_NODES:
                raise ReplanError(
                    f"arrival_rate_per_h: {self.p.arrival_rate_per_h:g} per hour brings more than "
                    f"{MAX_NODES} tasks (an instance's limit) into the shift; lower the rate or "
                    "shorten the shift",
                    bad_input=True,
                )
            if instance.travel_kind == "matrix":  # no positions: at a visit node (the depot if there is none)
                at = int(rng.integers(1, instance.n + 1)) if instance.n else 0
                out.append(Arrival(t, at_node=at, service=self.p.task_service_s))
            elif graph is not None:
                out.append(Arrival(t, vertex=int(rng.integers(graph.n_vertices)), service=self.p.task_service_s))
            elif instance.network is not None:
                net = instance.network
                xy = (net.sample_collision_area if self.p.arrival_area == "collision" else net.sample_cells)(rng, 1)[0]
                out.append(Arrival(t, xy=(float(xy[0]), float(xy[1])), service=self.p.task_service_s))
            else:
                lo, hi = instance.xy.min(axis=0), instance.xy.max(axis=0)
                xy = rng.uniform(lo, hi)
                out.append(Arrival(t, xy=(float(xy[0]), float(xy[1])), service=self.p.task_service_s))
        return tuple(out)

    # ------------------------------------------------------------ execution
    def leg(self, inst: Instance, k: int, a: Stop, v: int, xy: tuple[float, float], vertex: int | None) -> float:
        """Planned seconds for robot k from stop ``a`` to node v (``n + 1``: the depot) at ``xy``
        (``vertex``): on a travel matrix the matrix's seconds from the node ``a`` is at."""
        if inst.travel_kind == "matrix":
            assert a.place is not None, "a stop on a travel-matrix instance names its node"
            return float(inst.robot_travel(k)[a.place, v])
        graph = getattr(inst.travel_model, "graph", None)
        speed = robot_speed(inst, k)
        if graph is None or a.vertex is None or vertex is None:
            return float(math.hypot(xy[0] - a.xy[0], xy[1] - a.xy[1]) / speed)
        return float(graph.times_from([a.vertex], speed)[0][vertex])

    def execute(self, inst: Instance, k: int, head: list[Stop], queue: Sequence[Stop]) -> Track:
        """Robot k's actual track: ``head`` (what happened, ending where it is free), then its
        queue (planned ``task`` and ``charge`` stops) with random travel and service times, then
        home. A charge starts on arrival and stays as long as planned; it gains what the battery
        takes then (:func:`~.state.track_energy`; what a slower leg costs:
        :attr:`SimParams.leg_energy`)."""
        stops = list(head)
        w, win = inst.service, inst.windows
        for q in queue:
            a = stops[-1]
            if q.kind == "charge":
                assert q.charger is not None
                xy, vert, place = charger_place(inst, q.charger)
                vert = None if a.vertex is None else vert
                self.home += 1
                planned = self.leg(inst, k, a, place or 0, xy, vert)
                arrive = a.leave + planned * self.f_travel[self.home_factor()]
                end = arrive + (q.leave - q.begin)
                stay = Stop("charge", xy, vert, None, arrive, arrive, end, place, q.charger, 0.0, self._cost(planned))
                stops.append(dataclasses.replace(stay, wh=_gain(inst, k, Track(k, (*stops, stay)), q)))
                continue
            assert q.node is not None
            v = q.node
            xy, vert, place = node_place(inst, v)
            vert = None if a.vertex is None else vert
            planned = self.leg(inst, k, a, v, xy, vert)
            arrive = a.leave + planned * self.f_travel[v]
            begin = max(arrive, float(win[v - 1, 0])) if inst.allow_wait else arrive
            end = begin + float(w[v - 1]) * self.f_service[v]
            stops.append(Stop("task", xy, vert, v, arrive, begin, end, place, drive_s=self._cost(planned)))
        a = stops[-1]
        dxy, dv, home = node_place(inst, inst.end)
        dv = None if a.vertex is None else dv
        self.home += 1
        planned = self.leg(inst, k, a, inst.end, dxy, dv)
        back = a.leave + planned * self.f_travel[self.home_factor()]
        stops.append(Stop("end", dxy, dv, None, back, back, math.inf, home, drive_s=self._cost(planned)))
        return Track(k, tuple(stops))

    def _cost(self, planned: float) -> float | None:
        """A realised leg's :attr:`~.state.Stop.drive_s`: its ``planned`` seconds when a leg's
        energy is what was planned (``leg_energy="planned"``), else ``None`` (as driven)."""
        return planned if self.p.leg_energy == "planned" else None

    def home_factor(self) -> int:
        """The index in ``f_travel`` of the factor of the return or charger leg just counted
        (``self.home``): the legs that end at no visit node."""
        return -1 - (self.home % (len(self.f_travel) // 2))


def _gain(inst: Instance, k: int, track: Track, planned: Stop) -> float:
    """Wh robot k gains at the charge that ends ``track`` (reached at its ``arrive``) for the
    stay of the ``planned`` one: the charger's power for the stay, at most what the battery
    takes."""
    battery = inst.batteries[k] if inst.batteries is not None else None
    stay = track.stops[-1]
    if battery is None or stay.charger is None:
        return 0.0
    E = track_energy(inst, track, len(track.stops) - 1, stay.arrive)
    rate = inst.chargers[stay.charger].rate_w
    return max(0.0, min(rate * (planned.leave - planned.begin) / 3600.0, battery.capacity_wh - E))


def _queue(track: Track, after: int) -> list[Stop]:
    """The planned ``task`` and ``charge`` stops of ``track`` from stop ``after`` on (the start,
    a resume point and the return left out)."""
    return [s for s in track.stops[after:] if s.kind in ("task", "charge")]


def _knobs(p: SimParams) -> dict:
    """The engine knobs of a re-plan (``solve(params=…)``), when there are any."""
    knobs = p.engine_params()
    return {} if knobs is None else {"params": knobs}


def _schedule(
    inst: Instance,
    tracks: Sequence[Track],
    scheme: str,
    cancelled: frozenset[int],
    down: frozenset[int],
    objective: Objective,
) -> Schedule:
    """A schedule whose tracks are what actually happens (its plan lists each robot's tasks)."""
    routes = tuple(tuple(s.node for s in tr.tasks if s.node is not None) for tr in tracks)
    starts = tuple(tuple(s.begin for s in tr.tasks) for tr in tracks)
    returns = tuple(tr.stops[-1].arrive for tr in tracks)
    charges = tuple(track_charges(tr.stops) for tr in tracks)
    plan = Plan(routes, starts, returns, charges)
    return Schedule(inst, plan, tuple(tracks), scheme, objective, cancelled, down)


def objective_of(p: SimParams) -> Objective:
    """What every plan and re-plan of the shift minimises (``p.options.objective``)."""
    return p.options.objective


def soft_windows(instance: Instance, late_weight: float) -> Instance:
    """``instance`` with every task's window soft at ``late_weight`` per second late (``0``: as it is)."""
    if late_weight <= 0:
        return instance
    return instance.replace(late_weight=np.full(instance.n, float(late_weight)))


def simulate(instance: Instance, params: SimParams | None = None, seed: int = 0) -> Outcome:
    """Simulate one shift on ``instance`` (its tasks known at the start) with ``params``.

    Raises:
        ReplanError: bad input (``bad_input``): a given arrival ``at_node`` that is not a node
            of ``instance``, or one by ``xy`` / ``vertex`` on a travel-matrix instance (no
            coordinates to time legs from), an arrival the floor refuses (outside every cell);
            no plan for the tasks known at the start.
    """
    p = params or SimParams()
    if p.arrivals is not None:
        check_arrivals(instance, p.arrivals)
    instance = soft_windows(instance, p.late_weight)
    sh = _Shift(instance, p, seed)
    knobs = _knobs(p)
    obj = objective_of(p)
    first = dataclasses.replace(p.options, time_limit=max(p.replan_time(), 1.0), seed=seed)
    res0 = solve(instance, p.scheme, p.solver, first, **knobs)
    if res0.plan is None:
        raise ReplanError(f"no plan for the tasks known at the start ({res0.status.value}): {res0.message}")
    planned = tracks_from_plan(instance, res0.plan)
    tracks = [sh.execute(instance, k, [tr.stops[0]], _queue(tr, 1)) for k, tr in enumerate(planned)]
    out = Outcome(instance, tuple(tracks), p.scheme, shift_s=sh.shift)
    state: dict[str, Any] = {"sched": _schedule(instance, tracks, p.scheme, frozenset(), frozenset(), obj)}
    env = simpy.Environment()

    def replan(events: list[Event]) -> None:
        sched: Schedule = state["sched"]
        t = float(env.now)
        clock = time.perf_counter()
        new: Schedule | None
        try:
            new = _replan_stranding(sched, t, events, p, seed, out)
        except ReplanError:
            out.failed_replans += 1
            new = _fallback(sched, t, events, p, seed, out)
        if new is None:
            return
        if new.step is sched.step:  # the arrivals rejected without a re-plan: robots keep their queues
            state["sched"] = new
            return
        out.latency_s.append(time.perf_counter() - clock)
        out.replans += 1
        state["sched"] = _executed(sh, sched, new)

    react = _keeping_event_errors(replan, state)

    def arrivals():
        for a in sh.arrivals:
            yield env.timeout(max(a.at - env.now, 0.0))
            win = a.window or (a.at, min(a.at + p.task_window_s, sh.shift))
            react(
                [
                    Event(
                        at=a.at,
                        type="new_task",
                        xy=a.xy,
                        vertex=a.vertex,
                        at_node=a.at_node,
                        service=a.service,
                        window=win,
                        late_weight=p.late_weight if p.late_weight > 0 else None,
                    )
                ]
            )

    def failures(k: int):
        rate = p.failures_per_h / 3600.0
        while rate > 0:
            yield env.timeout(float(sh.fail_rng.exponential(1.0 / rate)))
            if env.now >= sh.shift:
                return
            react([Event(at=float(env.now), type="robot_down", robot=k + 1)])
            yield env.timeout(float(sh.fail_rng.exponential(p.repair_s)))
            if env.now >= sh.shift:
                return
            if k in state["sched"].down and all(x["robot"] != k + 1 for x in out.stranded):
                react([Event(at=float(env.now), type="robot_up", robot=k + 1)])

    env.process(arrivals())
    for k in range(instance.robots):
        env.process(failures(k))
    env.run(until=sh.shift)
    _raise_kept(state)
    final: Schedule = state["sched"]
    out.instance, out.tracks = final.instance, final.tracks
    out.rejected = sorted(final.cancelled)
    realise(out, None if p.channel.strip().lower() == "paper" else parse_channel(p.channel), seed, p.realisations)
    return out


def _executed(sh: _Shift, sched: Schedule, new: Schedule) -> Schedule:
    """The re-planned schedule ``new`` as it is carried out: each robot's track so far (up to
    where it was free), then its new queue with the shift's random travel and service times."""
    step = new.step
    assert step is not None
    res = step.residual
    tracks = []
    for k in range(new.instance.robots):
        rs = res.resumes[k]
        head = list(sched.tracks[k].stops[: rs.cut]) + [rs.stop]
        if k in res.down:
            tracks.append(Track(k, tuple(head)))
        else:
            tracks.append(sh.execute(new.instance, k, head, _queue(new.tracks[k], rs.cut + 1)))
    return _schedule(new.instance, tracks, new.scheme, new.cancelled, new.down, new.objective)


def _keeping_event_errors(
    replan: Callable[[list[Event]], None], state: dict[str, Any]
) -> Callable[[list[Event]], None]:
    """``replan`` that keeps an :class:`EventError` in ``state["error"]`` (and does nothing after
    one): SimPy re-creates an exception leaving a process as ``type(exc)(*exc.args)``, which an
    EventError (two arguments) does not survive; :func:`_raise_kept` raises it after the run."""

    def react(events: list[Event]) -> None:
        if "error" in state:
            return
        try:
            replan(events)
        except EventError as exc:
            state["error"] = exc

    return react


def _raise_kept(state: dict[str, Any]) -> None:
    """The kept :class:`EventError` (an arrival the floor refuses, e.g. outside every cell) as a
    :class:`ReplanError` (bad input)."""
    if "error" in state:
        raise ReplanError(f"an arrival does not fit the instance: {state['error']}", bad_input=True)


def check_arrivals(instance: Instance, arrivals: Sequence[Arrival]) -> None:
    """Given arrivals fit ``instance``: each ``at_node`` is 0 (the depot) or a visit node 1..n of
    it, every time ``at`` is finite and >= 0, at most ``MAX_NODES`` tasks in all, and on a travel
    matrix every arrival is ``at_node``
    (a matrix has no travel times from a position or vertex). A :class:`ReplanError` (bad
    input) naming the first that does not."""
    matrix = instance.travel_kind == "matrix"
    if instance.n + len(arrivals) > MAX_NODES:
        raise ReplanError(
            f"arrivals: {len(arrivals)} arrivals and the instance's {instance.n} tasks are more than "
            f"{MAX_NODES} tasks (an instance's limit); split the shift",
            bad_input=True,
        )
    for i, a in enumerate(arrivals):
        if not (math.isfinite(a.at) and a.at >= 0):
            raise ReplanError(
                f"arrivals[{i}].at: {a.at!r} is not a time of the shift; give seconds >= 0", bad_input=True
            )
        if a.at_node is not None:
            j = a.at_node
            if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j <= instance.n:
                raise ReplanError(
                    f"arrivals[{i}].at_node: {a.at_node!r} is not a node of the instance; give 0 (the "
                    f"depot) or a visit node 1..{instance.n}",
                    bad_input=True,
                )
        elif matrix:
            field = "vertex" if a.vertex is not None else "xy"
            raise ReplanError(
                f"arrivals[{i}].{field}: a travel-matrix instance has no travel times from a position "
                "or vertex; give at_node (the task stands where that node is, 0 = the depot)",
                bad_input=True,
            )


def _replan_stranding(
    sched: Schedule, t: float, events: list[Event], p: SimParams, seed: int, out: Outcome
) -> Schedule:
    """:func:`~.replan.replan_once` of ``events`` at ``t``; a robot whose realised battery is empty
    where it resumes is **stranded**: it goes down for good (listed in ``out.stranded``, its
    repair never brings it back) and the re-plan is made again without it."""
    events = list(events)
    while True:
        try:
            return replan_once(sched, t, events, p.solver, p.replan_time(), seed, **_knobs(p))
        except EmptyBatteryError as exc:
            robot = exc.robot + 1
            if any(e.robot == robot and e.type == "robot_down" for e in events) and exc.robot not in sched.down:
                raise  # going down already: the error is not its battery's
            events = [e for e in events if not (e.robot == robot and e.type in ("robot_up", "delay"))]
            if exc.robot not in sched.down:
                events.append(Event(at=t, type="robot_down", robot=robot, index=len(events)))
            if all(s["robot"] != robot for s in out.stranded):
                out.stranded.append({"robot": robot, "at_s": t, "energy_wh": exc.energy_wh})
            if not events:
                return sched


def _fallback(sched: Schedule, t: float, events: list[Event], p: SimParams, seed: int, out: Outcome) -> Schedule | None:
    """No plan after ``events``: a new task is rejected (cancelled at once) and the rest
    re-planned; if even that finds no plan (realised delays broke a hard window), the new tasks
    are recorded as rejected and the robots keep their queues (the schedule's ``step`` is then
    the old one). ``None``: nothing arrived, nothing changes."""
    news = [e for e in events if e.type == "new_task"]
    if not news:
        return None
    rest = [e for e in events if e.type != "new_task"]
    n0 = sched.instance.n
    cancel = [Event(at=t, type="cancel_task", node=n0 + i + 1, index=len(events) + i) for i in range(len(news))]
    try:
        return _replan_stranding(sched, t, [*news, *rest, *cancel], p, seed, out)
    except ReplanError:
        rejected = frozenset(range(n0 + 1, n0 + len(news) + 1))
        return dataclasses.replace(
            sched, instance=apply_to_instance(sched.instance, news), cancelled=sched.cancelled | rejected
        )


@dataclass(frozen=True)
class SimJob:
    """One shift of a batch (a seed and a scheme): :func:`simulate` of ``instance`` under
    ``params`` on ``seed``; ``keep``: :func:`run_job` returns the whole :class:`Outcome` (for the
    CSVs and figures), not only its :func:`summary`."""

    instance: Instance
    params: SimParams
    seed: int
    keep: bool = False

    def key(self) -> str:
        """A name unique to the job's inputs (the Dask executor names its futures with it)."""
        inst = self.instance
        h = hashlib.sha256(repr((self.params, self.seed, self.keep, inst.robots, inst.allow_wait)).encode())
        for a in (inst.xy, inst.service, inst.windows, inst.depot_xy, inst.depot_window, inst.conflicts):
            h.update(np.ascontiguousarray(a, dtype=float).tobytes())
        if inst.has_shift_rules:  # two shifts that differ only in their rules are two jobs
            h.update(repr((inst.resources, inst.pickup_delivery)).encode())
            if inst.penalty is not None:
                h.update(np.ascontiguousarray(inst.penalty, dtype=float).tobytes())
        if inst.has_batteries or inst.chargers:  # so are the batteries and chargers
            h.update(repr((inst.batteries, inst.chargers)).encode())
        if inst.travel_kind == "matrix":  # the seconds are the instance, not its (display) positions
            h.update(np.ascontiguousarray(inst.travel, dtype=float).tobytes())
        return f"simulate-{self.params.scheme}-{self.seed}-{h.hexdigest()[:16]}"


def run_job(job: SimJob) -> dict[str, Any]:
    """Run one shift of a batch, in whichever process the executor chose.

    Returns plain data: ``seed``, ``scheme`` and either ``summary`` (:func:`summary`),
    ``latency_s`` (each re-plan's wall seconds) and ``outcome`` (``None`` unless ``job.keep``),
    or ``error`` (the message) with ``bad_input`` (an engine that cannot take the request, a
    re-plan refused as bad input) — an exception's extra fields do not survive pickling, so the
    cause travels as text. Any other exception propagates (the executor reports it)."""
    head = {"seed": job.seed, "scheme": job.params.scheme}
    try:
        out = simulate(job.instance, job.params, job.seed)
    except SolveError as exc:
        return {**head, "error": str(exc), "bad_input": True}
    except ReplanError as exc:
        return {**head, "error": str(exc), "bad_input": bool(exc.bad_input)}
    return {**head, "summary": summary(out), "latency_s": list(out.latency_s), "outcome": out if job.keep else None}
