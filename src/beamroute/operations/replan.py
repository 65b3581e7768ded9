"""Re-planning a running plan at the time of events (``docs/operations.md``).

:func:`replan` takes a :class:`Schedule` (a plan with its instance and each robot's track) and
events; for every time the events happen at, in order, it builds the residual problem
(:func:`~beamroute.operations.residual.build_residual`), solves it with any engine under the
plan's scheme and objective, warm-started from the old order, and stitches the frozen prefixes
back: everything served or started before the events keeps its robot, order and start time.
:func:`split_replan` re-derives the residual problem of a re-planned plan from the schedule
before it; :func:`beamroute.verify.replan.check_replan` validates the new part with the
independent validator.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..battery import Charge
from ..charging import stays, stop_travel
from ..instance import Instance
from ..objective import Objective, lateness_cost
from ..plan import TIME_TOL, Plan
from ..solvers import registry, solve
from ..solvers.result import OPTIMAL_GAP, Result, Status, relative_gap
from ..verify.plan_checks import Violation
from .events import Event, EventError, apply_to_instance, events_from_dict, group_by_time
from .residual import MIN_LEAD, ReplanError, Residual, build_residual
from .state import Stop, Track, charger_place, node_place, tracks_from_plan

__all__ = [
    "Schedule",
    "ReplanStep",
    "Change",
    "from_plan",
    "replan",
    "replan_once",
    "stitch",
    "residual_plan",
    "split_replan",
    "full_names",
    "changes",
    "shift_bound",
    "shift_status",
]


@dataclass(frozen=True)
class Change:
    """What a re-plan did to one visit node: ``kind`` is ``moved`` (another robot), ``retimed``
    (same robot, new start), ``new`` (a new task, now served), ``cancelled``, ``dropped`` (an
    optional task left out now), ``served`` (one left out before); robots 1-based."""

    node: int
    kind: str
    old_robot: int | None = None
    new_robot: int | None = None
    old_start_s: float | None = None
    new_start_s: float | None = None


@dataclass(frozen=True)
class ReplanStep:
    """How a :class:`Schedule` came about: the events at ``at``, the schedule before, the
    residual problem and the engine's result on it, the wall time of the whole re-plan."""

    at: float
    events: tuple[Event, ...]
    previous: Schedule
    residual: Residual
    result: Result
    runtime: float


@dataclass(frozen=True)
class Schedule:
    """A plan in operation.

    Attributes:
        instance: every task so far (new tasks appended; cancelled ones stay, unserved).
        plan: route k = robot k's services (a down robot's end with its last frozen service);
            ``returns[k]`` of a down robot is when it went down.
        tracks: each robot's :class:`~beamroute.operations.state.Track`.
        scheme, objective: what the plan was optimised for.
        cancelled: cancelled visit nodes; down: robots (0-based) out of service.
        step: how it came about (``None``: planned from scratch).
        result: the engine's result (of the residual problem after a re-plan).
    """

    instance: Instance
    plan: Plan
    tracks: tuple[Track, ...]
    scheme: str = "ca"
    objective: Objective = field(default_factory=Objective)
    cancelled: frozenset[int] = frozenset()
    down: frozenset[int] = frozenset()
    step: ReplanStep | None = None
    result: Result | None = None

    @property
    def travel_time(self) -> float:
        """Seconds driven by every robot over its whole track (service and waiting excluded)."""
        total = 0.0
        for tr in self.tracks:
            for a, b in zip(tr.stops, tr.stops[1:]):
                total += max(b.arrive - a.leave, 0.0)  # a task stop's arrival precedes any wait
        return total

    @property
    def makespan(self) -> float:
        """The latest return to the depot (or breakdown), seconds."""
        return max((tr.stops[-1].arrive for tr in self.tracks), default=0.0)

    @property
    def dropped(self) -> tuple[int, ...]:
        """The optional visit nodes the shift leaves out (not served, not cancelled), ascending."""
        return tuple(v for v in self.plan.dropped(self.instance) if v not in self.cancelled)

    @property
    def objective_value(self) -> float:
        """The plan's objective over the whole shift so far: :meth:`Objective.value` of the
        stitched plan with the seconds really driven (:attr:`travel_time`, which a detour from
        mid-leg or a delay makes differ from the routes' arcs) and :attr:`makespan`; so
        ``rate_aware``'s interference over frozen and new services, the lateness cost of soft
        windows and the penalties of the :attr:`dropped` tasks (a cancelled one costs nothing)
        are in it."""
        value = self.objective.value(self.instance, self.plan, travel_time=self.travel_time, makespan=self.makespan)
        if self.instance.penalty is None:
            return value
        cancelled = set(self.plan.dropped(self.instance)) - set(self.dropped)
        return value - float(sum(self.instance.penalty[v - 1] for v in cancelled))

    @property
    def root(self) -> Schedule:
        """The schedule planned from scratch that this one descends from."""
        s = self
        while s.step is not None:
            s = s.step.previous
        return s


def from_plan(
    instance: Instance, plan: Plan, scheme: str = "ca", objective: Objective | None = None, result: Result | None = None
) -> Schedule:
    """The schedule of a plan made from scratch."""
    return Schedule(instance, plan, tracks_from_plan(instance, plan), scheme, objective or Objective(), result=result)


def replan(
    schedule: Schedule | Instance,
    events: Sequence[Event] | Mapping[str, Any],
    solver: str = "heuristic",
    time_limit: float = 1.0,
    seed: int = 0,
    warm: bool = True,
    *,
    plan: Plan | None = None,
    scheme: str = "ca",
    **options: object,
) -> Schedule:
    """Re-plan ``schedule`` at the time of each group of ``events`` (in time order): the result
    of each re-plan is the schedule the next one starts from. See :func:`replan_once`.

    ``schedule`` may also be an instance with its ``plan=`` (and ``scheme=``, objective
    ``travel_time``); ``events`` an events document (``beamroute.events/1``) or
    :class:`~beamroute.operations.events.Event` objects.
    """
    if isinstance(schedule, Instance):
        if plan is None:
            raise ReplanError("replan: give the plan to re-plan (plan=...) with its instance", bad_input=True)
        schedule = from_plan(schedule, plan, scheme)
    if isinstance(events, Mapping):
        events = events_from_dict(events)
    out = schedule
    for t, group in group_by_time(events):
        out = replan_once(out, t, group, solver, time_limit, seed, warm, **options)
    return out


def replan_once(
    schedule: Schedule,
    t: float,
    events: Sequence[Event],
    solver: str = "heuristic",
    time_limit: float = 1.0,
    seed: int = 0,
    warm: bool = True,
    **options: object,
) -> Schedule:
    """Re-plan ``schedule`` at time ``t`` after ``events`` (all at ``t``).

    Everything served or started by ``t`` is frozen; the remaining and new tasks are assigned
    to the robots in service, from where each is free, with ``solver`` (``time_limit``
    seconds, its warm start the old order when the engine takes initial routes) under the
    schedule's scheme and objective.

    Raises:
        EventError: an event that does not fit the plan (the field is named).
        ReplanError: the re-plan cannot be made (:func:`build_residual`); the engine found no
            plan (its status and message in the text).
    """
    clock = time.perf_counter()
    last = schedule.step.at if schedule.step is not None else -math.inf
    if t < last:
        where = events[0].where if events else "events"
        raise EventError(
            f"{where}.at_s", f"{t:g} s is before the last re-plan at {last:g} s; events cannot change the past"
        )
    full = apply_to_instance(schedule.instance, events)
    res = build_residual(
        schedule.instance, schedule.tracks, full, t, events, schedule.cancelled, schedule.down, schedule.plan
    )
    name = registry.resolve_engine(solver)
    opens = float(res.instance.depot_window[0])
    if opens < 0 and not registry.engine(name).capabilities.negative_times:  # e.g. the paper's MILP: t >= 0
        raise ReplanError(
            f"the {name} engine cannot re-plan at {t:g} s: its times start at 0, but the residual "
            f"problem opens at {opens:g} s (a re-plan before {2 * MIN_LEAD:g} s opens before 0); "
            f"use an engine whose times may start before 0: "
            f"{registry.engines_with(lambda c: c.negative_times, ran=name)}",
            bad_input=True,
        )
    kw: dict[str, object] = {"time_limit": time_limit, "seed": seed, "objective": schedule.objective, **options}
    if warm and registry.engine(name).capabilities.initial:
        kw["initial"] = res.warm
    result = solve(solved_instance(res, schedule.objective), schedule.scheme, name, **kw)  # type: ignore[arg-type]
    if result.plan is None:
        raise ReplanError(
            f"the re-plan at {t:g} s found no plan ({result.status.value}): {full_names(result.message, res)}"
        )
    return stitch(schedule, res, events, result, time.perf_counter() - clock)


def solved_instance(res: Residual, objective: Objective) -> Instance:
    """The residual instance the engine solves: for ``rate_aware`` with the floor's network, so
    its interference weights exist. Anchors then count as services at their resume
    points for ``[opening, ready]`` — exact for a running service (its anchor is at its node),
    an over-count for a robot that is only finishing a leg; the whole shift's objective
    (:attr:`Schedule.objective_value`) is computed on the stitched plan, without anchors."""
    if objective.kind == "rate_aware" and res.full.network is not None and res.instance.network is None:
        return res.instance.replace(network=res.full.network)
    return res.instance


def stitch(prev: Schedule, res: Residual, events: Sequence[Event], result: Result, runtime: float) -> Schedule:
    """The whole schedule: each robot's frozen prefix (its charges begun by then included), its
    resume point and its residual route with its charges."""
    assert result.plan is not None
    full, rp = res.full, result.plan
    w = full.all_service
    routes, starts, returns, tracks, charges = [], [], [], [], []
    for k in range(full.robots):
        rs = res.resumes[k]
        old = prev.tracks[k]
        kept = list(old.stops[: rs.cut]) + [rs.stop]
        nodes, times, cs = list(rs.frozen), list(rs.frozen_starts), list(rs.frozen_charges)
        if k in res.down:
            ret = rs.stop.arrive if prev.tracks[k].stops[-1].kind != "down" else prev.plan.returns[k]
        else:
            r = res.robot_of.index(k)
            r_charges = rp.route_charges(r)
            assert all(c.after >= 1 for c in r_charges), "a residual charge before the anchor"
            T = stop_travel(res.instance, r) if r_charges else res.instance.robot_travel(r)
            prev_i, leave = r + 1, rs.stop.leave
            at = dict(zip(rp.routes[r], rp.start[r]))
            for i, ch in stays(res.instance, rp.routes[r], r_charges)[1:]:  # the anchor first: it is the resume
                arrive = leave + float(T[prev_i, i])
                if ch is not None:
                    xy, vert, place = charger_place(full, ch.charger)
                    kept.append(Stop("charge", xy, vert, None, arrive, ch.start, ch.end, place, ch.charger, ch.wh))
                    cs.append(Charge(ch.charger, len(rs.frozen) + ch.after - 1, ch.start, ch.end, ch.wh))
                    prev_i, leave = i, ch.end
                    continue
                v, s = int(res.node_of[i]), at[i]
                xy, vert, place = node_place(full, v)
                kept.append(Stop("task", xy, vert, v, min(arrive, s), s, s + float(w[v]), place))
                nodes.append(v)
                times.append(s)
                prev_i, leave = i, s + float(w[v])
            ret = rp.returns[r]
            dxy, dv, dp = node_place(full, full.end)
            kept.append(Stop("end", dxy, dv, None, ret, ret, math.inf, dp))
        routes.append(tuple(nodes))
        starts.append(tuple(times))
        returns.append(float(ret))
        tracks.append(Track(k, tuple(kept)))
        charges.append(tuple(cs))
    plan = Plan(tuple(routes), tuple(starts), tuple(returns), tuple(charges))
    step = ReplanStep(res.at, tuple(events), prev, res, result, runtime)
    return Schedule(full, plan, tuple(tracks), prev.scheme, prev.objective, res.cancelled, res.down, step, result)


def shift_bound(schedule: Schedule) -> float | None:
    """A lower bound on the whole shift's objective (:attr:`Schedule.objective_value`) given
    what is frozen — from the residual solve's bound ``B`` (``None`` without one, and for
    ``rate_aware``, whose residual objective counts the anchors' interference). With the
    objective's coefficients ``(a, b)`` (``a·travel + b·makespan``): the shift drives ``F``
    frozen seconds (to every resume point) on top of the residual routes, its frozen services
    cost ``L`` lateness, and its makespan is at least the residual one and every down robot's
    stop ``D``; so the shift's objective is at least ``a·F + L + B`` and, for ``a = 0``,
    ``L + max(B, b·D)``. A plan from scratch: its engine's bound."""
    step = schedule.step
    if step is None:
        return None if schedule.result is None else schedule.result.bound
    r, res = step.result, step.residual
    bound = r.bound
    if r.plan is None or bound is None or not math.isfinite(bound) or schedule.objective.kind == "rate_aware":
        return None
    a, b = schedule.objective.coefficients
    frozen_travel = schedule.travel_time - r.plan.travel_time(res.instance)
    frozen_late = lateness_cost(schedule.instance, schedule.plan) - lateness_cost(res.instance, r.plan)
    out = a * frozen_travel + frozen_late + bound
    if a == 0:
        downs = [schedule.tracks[k].stops[-1].arrive for k in res.down]
        out = frozen_late + max([bound, *(b * d for d in downs)])
    return min(out, schedule.objective_value)  # never above the plan (float noise)


def shift_status(schedule: Schedule) -> tuple[Status, float | None]:
    """The status and bound a re-planned shift may claim (:func:`shift_bound`): the residual
    solve's status, but ``optimal`` only when the shift's gap is at most ``OPTIMAL_GAP``
    (else ``feasible``: the residual optimum is not the shift's)."""
    step = schedule.step
    status = (
        step.result.status if step is not None else (schedule.result.status if schedule.result else Status.FEASIBLE)
    )
    bound = shift_bound(schedule)
    gap = relative_gap(schedule.objective_value, bound)
    if status is Status.OPTIMAL and (gap is None or gap > OPTIMAL_GAP):
        status = Status.FEASIBLE
    return status, bound


def changes(schedule: Schedule) -> list[Change]:
    """What the last re-plan changed, node by node (``[]`` for a plan made from scratch): an
    optional task served before and left out now is ``dropped``, one left out before and served
    now ``served``."""
    step = schedule.step
    if step is None:
        return []
    old, new = step.previous, schedule
    n_old = old.instance.n
    old_rob, new_rob = old.plan.robot_of(new.instance.n), new.plan.robot_of(new.instance.n)
    old_t, new_t = old.plan.service_start(new.instance.n), new.plan.service_start(new.instance.n)
    out = []
    for v in range(1, new.instance.n + 1):
        if v in new.cancelled and v not in old.cancelled:
            out.append(Change(v, "cancelled", int(old_rob[v]) or None, None, _f(old_t[v]), None))
        elif v > n_old and new_rob[v]:
            out.append(Change(v, "new", None, int(new_rob[v]), None, _f(new_t[v])))
        elif old_rob[v] and not new_rob[v] and v not in new.cancelled:
            out.append(Change(v, "dropped", int(old_rob[v]), None, _f(old_t[v]), None))
        elif new_rob[v] and not old_rob[v] and v not in old.cancelled:
            out.append(Change(v, "served", None, int(new_rob[v]), None, _f(new_t[v])))
        elif new_rob[v] and old_rob[v] and new_rob[v] != old_rob[v]:
            out.append(Change(v, "moved", int(old_rob[v]), int(new_rob[v]), _f(old_t[v]), _f(new_t[v])))
        elif new_rob[v] and abs(new_t[v] - old_t[v]) > TIME_TOL:
            out.append(Change(v, "retimed", int(old_rob[v]), int(new_rob[v]), _f(old_t[v]), _f(new_t[v])))
    return out


def _f(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def residual_plan(
    previous: Schedule, at: float, events: Sequence[Event], plan: Plan, tol: float = TIME_TOL
) -> tuple[Residual, Plan]:
    """The residual problem of re-planning ``previous`` at ``at`` after ``events``, and ``plan``'s
    part in it (each live robot's anchor at the residual opening, then its services after the
    frozen prefix).

    Raises:
        ReplanError: ``plan`` does not keep the frozen prefixes, a down robot serves on, or a
            route serves a frozen, cancelled or unknown node (the robot named).
    """
    res, sub, problems = split_replan(previous, at, events, plan, tol)
    if problems:
        raise ReplanError(str(problems[0]), bad_input=True)
    assert sub is not None
    return res, sub


def split_replan(
    previous: Schedule, at: float, events: Sequence[Event], plan: Plan, tol: float = TIME_TOL
) -> tuple[Residual, Plan | None, list[Violation]]:
    """The residual problem of re-planning ``previous`` at ``at`` after ``events``, ``plan``'s
    part in it (``None`` when it has none) and what keeps it from being one: a frozen prefix not
    kept (kind ``frozen``), a down robot serving on (``down``), a route serving a frozen,
    cancelled or unknown node (``coverage``), the wrong number of routes (``robots``)."""
    full = apply_to_instance(previous.instance, events)
    res = build_residual(
        previous.instance, previous.tracks, full, at, events, previous.cancelled, previous.down, previous.plan
    )
    if plan.n_robots != full.robots:
        return (
            res,
            None,
            [Violation("robots", f"plan has {plan.n_robots} routes but the instance has {full.robots} robots")],
        )
    out: list[Violation] = []
    idx = res.residual_index()
    r_routes: list[tuple[int, ...]] = []
    r_starts: list[tuple[float, ...]] = []
    r_returns: list[float] = []
    r_charges: list[tuple[Charge, ...]] = []
    for k in range(full.robots):
        rs, route, st = res.resumes[k], plan.routes[k], plan.start[k]
        m = len(rs.frozen)
        if route[:m] != rs.frozen or any(abs(a - b) > tol for a, b in zip(st[:m], rs.frozen_starts)):
            out.append(
                Violation(
                    "frozen",
                    f"robot {k + 1} must keep its frozen prefix {list(rs.frozen)} at "
                    f"{[round(x, 6) for x in rs.frozen_starts]} s, has {list(route[:m])} at "
                    f"{[round(x, 6) for x in st[:m]]} s",
                )
            )
            continue
        cs = plan.route_charges(k)
        fc = rs.frozen_charges
        if not _same_charges(cs[: len(fc)], fc, tol) or any(c.after < m for c in cs[len(fc) :]):
            out.append(
                Violation(
                    "frozen",
                    f"robot {k + 1} must keep its charges begun by {at:g} s "
                    f"{[(c.charger, c.after, round(c.start, 6)) for c in fc]} (charger, after_position, "
                    f"start_s) and charge later only after its frozen prefix",
                )
            )
            continue
        if k in res.down:
            if len(route) > m or len(cs) > len(fc):
                out.append(Violation("down", f"robot {k + 1} is down from {at:g} s but serves {list(route[m:])}"))
            continue
        bad = [v for v in route[m:] if v not in idx]
        if bad:
            out.append(Violation("coverage", f"robot {k + 1} serves {bad}, which are frozen, cancelled or unknown"))
            continue
        r = len(r_routes)
        r_routes.append((r + 1, *(idx[v] for v in route[m:])))
        r_starts.append((res.open_s, *st[m:]))
        r_returns.append(plan.returns[k])
        r_charges.append(tuple(Charge(c.charger, c.after - m + 1, c.start, c.end, c.wh) for c in cs[len(fc) :]))
    if out:
        return res, None, out
    return res, Plan(tuple(r_routes), tuple(r_starts), tuple(r_returns), tuple(r_charges)), []


def _same_charges(a: Sequence[Charge], b: Sequence[Charge], tol: float) -> bool:
    """The same charges: charger, position, start and end (within ``tol`` seconds)."""
    return len(a) == len(b) and all(
        x.charger == y.charger and x.after == y.after and abs(x.start - y.start) <= tol and abs(x.end - y.end) <= tol
        for x, y in zip(a, b)
    )


def full_names(message: str, res: Residual) -> str:
    """A residual validator message in the full numbering (``node 7`` → full node; anchors named)."""
    L = len(res.robot_of)

    def node(m: re.Match[str]) -> str:
        i = int(m.group(1))
        if 1 <= i <= L:
            return f"node (robot {res.robot_of[i - 1] + 1}'s resume point)"
        if i < len(res.node_of):
            return f"node {int(res.node_of[i])}"
        return m.group(0)

    def robot(m: re.Match[str]) -> str:
        r = int(m.group(1))
        return f"robot {res.robot_of[r - 1] + 1}" if 1 <= r <= L else m.group(0)

    return re.sub(r"robot (\d+)", robot, re.sub(r"node (\d+)", node, message))
