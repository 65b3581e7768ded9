"""Plans and their collisions (SPEC §4–§6).

A :class:`Plan` holds each robot's visit-node sequence and the start of service at every
node. :func:`collisions` lists the communication collisions of a plan (SPEC §6): conflict pairs
served at overlapping times by two robots. :func:`recomputed_times` and :func:`recomputed_plan`
give the times a plan's routes really have, which the one independent validator
(:func:`beamroute.verify.plan_checks.validate`) judges a plan on.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .battery import Charge
from .charging import route_timeline, stays, stop_travel
from .errors import BeamrouteError
from .instance import Instance
from .timing import next_start, pair_overlaps, route_times

__all__ = [
    "Plan",
    "Collision",
    "collisions",
    "TIME_TOL",
    "PlanError",
    "recomputed_times",
    "recomputed_plan",
    "robot_travel",
]

#: Absolute tolerance on times (seconds) for timing checks and overlaps: each stated time may
#: differ from the recomputed one by this much, whatever the length of the route.
TIME_TOL = 1e-6


class PlanError(BeamrouteError, ValueError):
    """A plan that cannot be read or does not fit its instance's shape."""


def robot_travel(instance: Instance, k: int) -> np.ndarray:
    """Route k's travel matrix: robot k's (:meth:`Instance.robot_travel`); a route beyond the
    fleet (a plan with too many routes, reported by :func:`validate`) is timed with the shared
    :attr:`Instance.travel`."""
    return instance.robot_travel(k) if k < instance.robots else instance.travel


@dataclass(frozen=True)
class Collision:
    """A communication collision: conflict pair ``nodes`` served at overlapping times.

    Attributes:
        nodes: ``(i, j)`` visit nodes, ``i < j``.
        robots: ``(r_i, r_j)`` 1-based robots serving them.
        overlap: length of the overlap of the two service intervals, seconds.
        start: when the overlap begins, seconds.
    """

    nodes: tuple[int, int]
    robots: tuple[int, int]
    overlap: float
    start: float


@dataclass(frozen=True, eq=False)
class Plan:
    """Routes and service start times.

    Attributes:
        routes: per robot, its visit nodes (1-based) in visiting order, depot omitted.
        start: per robot, the start of service at each of its nodes, seconds (the paper's
            ``t_i``; under no-wait this is also the arrival time).
        returns: per robot, the arrival time back at the depot, seconds.
        charges: per robot, its charging stops (:class:`~beamroute.battery.Charge`, ordered
            along the route), or ``()``: no robot charges.
    """

    routes: tuple[tuple[int, ...], ...]
    start: tuple[tuple[float, ...], ...]
    returns: tuple[float, ...]
    charges: tuple[tuple[Charge, ...], ...] = ()

    def __post_init__(self) -> None:
        routes = tuple(tuple(_node_number(v) for v in r) for r in self.routes)
        start = tuple(tuple(_time(t) for t in s) for s in self.start)
        returns = tuple(_time(t) for t in self.returns)
        if not (len(routes) == len(start) == len(returns)):
            raise PlanError("plan: routes, start times and return times must have one entry per robot")
        for k, (r, s) in enumerate(zip(routes, start)):
            if len(r) != len(s):
                raise PlanError(f"plan: route of robot {k + 1} has {len(r)} nodes but {len(s)} start times")
        object.__setattr__(self, "routes", routes)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "returns", returns)
        charges = tuple(tuple(c) for c in self.charges)
        if charges and len(charges) != len(routes):
            raise PlanError("plan: charges must have one list per robot")
        for k, cs in enumerate(charges):
            for c in cs:
                if not isinstance(c, Charge):
                    raise PlanError(f"plan: a charge of robot {k + 1} is not a Charge")
        object.__setattr__(self, "charges", charges if any(charges) else ())

    def route_charges(self, k: int) -> tuple[Charge, ...]:
        """Robot ``k``'s charging stops (0-based ``k``; ``()``: none)."""
        return self.charges[k] if self.charges else ()

    def with_charges(self, charges: Sequence[Sequence[Charge]]) -> Plan:
        """The same routes and times with these charges (one sequence per robot)."""
        return Plan(self.routes, self.start, self.returns, tuple(tuple(c) for c in charges))

    @classmethod
    def from_routes(cls, instance: Instance, routes: Iterable[Sequence[int]]) -> Plan:
        """The plan that follows ``routes`` with the earliest feasible times.

        No-wait (paper, tw_arriv1–2): ``t = e_0 + T_0i`` at the first node and
        ``t_j = t_i + w_i + T_ij`` after it. With ``allow_wait``: service starts at
        ``max(arrival, e_j)``. Windows are not checked here (see :func:`validate`).
        """
        w, e = instance.all_service, instance.all_windows[:, 0]
        e0 = float(instance.depot_window[0])
        out_routes, out_start, out_ret = [], [], []
        for k, route in enumerate(routes):
            T = robot_travel(instance, k)
            route = [int(v) for v in route]
            for v in route:
                if not 1 <= v <= instance.n:
                    raise PlanError(f"plan: node {v} is not a visit node of this instance (1..{instance.n})")
            times, back = route_times(T, w, e, e0, instance.end, route, instance.allow_wait)
            out_routes.append(tuple(route))
            out_start.append(tuple(times))
            out_ret.append(back)
        return cls(tuple(out_routes), tuple(out_start), tuple(out_ret))

    # ------------------------------------------------------------ derived
    @property
    def n_robots(self) -> int:
        return len(self.routes)

    def travel_time(self, instance: Instance) -> float:
        """Total travel time ``Σ T_ij`` over used arcs, service excluded (the paper's objective);
        route k at robot k's travel times (:meth:`Instance.robot_travel`)."""
        total = 0.0
        for k, r in enumerate(self.routes):
            cs = self.route_charges(k)
            if cs and k < instance.robots:
                T = stop_travel(instance, k)
                seq = [0, *(v for v, _ in stays(instance, r, cs)), instance.end]
                total += float(T[seq[:-1], seq[1:]].sum())
            elif r:
                T = robot_travel(instance, k)
                seq = [0, *r, instance.end]
                total += float(T[seq[:-1], seq[1:]].sum())
        return total

    def makespan(self) -> float:
        """Latest return to the depot, seconds."""
        return max(self.returns) if self.returns else 0.0

    def service_start(self, n: int) -> np.ndarray:
        """``[n + 1]`` seconds: start of service at visit node i at index i (NaN if unvisited)."""
        t = np.full(n + 1, np.nan)
        for r, s in zip(self.routes, self.start):
            for v, tv in zip(r, s):
                if 1 <= v <= n:
                    t[v] = tv
        return t

    def dropped(self, instance: Instance) -> tuple[int, ...]:
        """The optional visit nodes (``Instance.penalty``) no route serves, ascending."""
        if instance.penalty is None:
            return ()
        seen = {v for r in self.routes for v in r}
        return tuple(int(v) for v in np.flatnonzero(instance.optional) if v not in seen)

    def robot_of(self, n: int) -> np.ndarray:
        """``[n + 1]`` int: the 1-based robot serving visit node i at index i (0 if none)."""
        rob = np.zeros(n + 1, dtype=int)
        for k, r in enumerate(self.routes):
            for v in r:
                if 1 <= v <= n:
                    rob[v] = k + 1
        return rob

    def __repr__(self) -> str:
        sizes = "+".join(str(len(r)) for r in self.routes)
        return (
            f"Plan(robots={self.n_robots}, nodes={sum(map(len, self.routes))} ({sizes}), "
            f"makespan={self.makespan():.3f} s)"
        )

    def summary(self, instance: Instance | None = None) -> str:
        """Readable lines: one per robot with its nodes and start times (``node@start``).

        With the instance, a first line gives the travel time, makespan and collisions.
        """
        lines = []
        if instance is not None:
            coll = collisions(instance, self)
            text = ", ".join(f"{c.nodes[0]}–{c.nodes[1]} ({c.overlap:.2f} s)" for c in coll)
            lines.append(
                f"travel time {self.travel_time(instance):.3f} s, makespan {self.makespan():.3f} s, "
                f"{len(coll)} collision{'' if len(coll) == 1 else 's'}" + (f": {text}" if coll else "")
            )
        for k, (r, s, ret) in enumerate(zip(self.routes, self.start, self.returns)):
            stops = [f"{v}@{t:.2f}" for v, t in zip(r, s)]
            for c in sorted(self.route_charges(k), key=lambda c: (c.after, c.start), reverse=True):
                stops.insert(c.after, f"charge[{c.charger}]@{c.start:.2f}–{c.end:.2f}")
            lines.append(f"robot {k + 1}: 0 → {' → '.join(stops)} → 0@{ret:.2f}")
        return "\n".join(lines)


def _node_number(v: object) -> int:
    """A node number of a route: an integer (or an integral float), never a bool or a string."""
    if isinstance(v, numbers.Integral) and not isinstance(v, bool):
        return int(v)
    if isinstance(v, numbers.Real) and not isinstance(v, bool) and float(v).is_integer():
        return int(float(v))
    raise PlanError(f"plan: node numbers must be whole numbers, got {v!r}")


def _time(t: object) -> float:
    """A time of a plan, seconds: a real number (NaN and infinity are kept for :func:`validate`
    to report), never a bool or a string."""
    if isinstance(t, numbers.Real) and not isinstance(t, bool):
        return float(t)
    raise PlanError(f"plan: times must be numbers of seconds, got {t!r}")


def collisions(instance: Instance, plan: Plan, tol: float = TIME_TOL) -> list[Collision]:
    """Communication collisions of a plan (SPEC §6).

    A collision is a conflict pair ``(i, j)`` whose service intervals ``[t_i, t_i + w_i)`` and
    ``[t_j, t_j + w_j)`` overlap by more than ``tol`` seconds. Nodes the plan does not visit
    are ignored.
    """
    pairs = instance.conflicts
    if len(pairs) == 0:
        return []
    t = plan.service_start(instance.n)
    rob = plan.robot_of(instance.n)
    i, j = pairs[:, 0], pairs[:, 1]
    ov, lo = pair_overlaps(t, instance.all_service, i, j)
    with np.errstate(invalid="ignore"):
        hit = np.flatnonzero(ov > tol)
    return [
        Collision((int(i[k]), int(j[k])), (int(rob[i[k]]), int(rob[j[k]])), float(ov[k]), float(lo[k])) for k in hit
    ]


def recomputed_times(
    instance: Instance, k: int, route: Sequence[int], stated: Sequence[float]
) -> tuple[list[float], float]:
    """The times robot ``k``'s ``route`` really has, from the route alone (SPEC §4).

    No waiting: the forward pass of :func:`~beamroute.timing.route_times` (the stated times are
    not read). With ``allow_wait`` a stated start is a decision to wait: ``t*_v = max(t_v,
    t*_prev + w_prev + T_prev,v)`` — never earlier than the robot can be there, computed from
    the recomputed previous start so that a drift within tolerance cannot build up; a stated
    start that is not a finite number counts as no wait.

    A route with charges is timed by :func:`~beamroute.charging.route_timeline`
    (:func:`recomputed_plan` does).

    Returns:
        ``(starts, return)``, seconds; ``route`` must hold visit nodes only.
    """
    T, w = robot_travel(instance, k), instance.all_service
    e0 = float(instance.depot_window[0])
    if not instance.allow_wait:
        return route_times(T, w, instance.all_windows[:, 0], e0, instance.end, route, False)
    out: list[float] = []
    prev, ready = 0, e0
    for v, tv in zip(route, stated):
        arrive = next_start(ready, w[prev], T[prev, v], 0.0, False)
        ready = max(float(tv), arrive) if math.isfinite(tv) else arrive
        out.append(ready)
        prev = v
    return out, (next_start(ready, w[prev], T[prev, instance.end], 0.0, False) if route else e0)


def recomputed_plan(instance: Instance, plan: Plan) -> Plan:
    """``plan`` with the times :func:`recomputed_times` gives its routes: the times the plan
    really has, which :func:`validate` judges (a route with a node outside ``1..n`` keeps its
    stated times: it cannot be timed)."""
    starts, backs, charges = [], [], []
    for k, (r, s, ret) in enumerate(zip(plan.routes, plan.start, plan.returns)):
        cs = plan.route_charges(k)
        if all(1 <= v <= instance.n for v in r) and (not cs or _charges_fit(instance, k, r, cs)):
            if cs:
                tl = route_timeline(instance, k, r, s, cs)
                t_star, back, cs = list(tl.starts), tl.back, tl.charges
            else:
                t_star, back = recomputed_times(instance, k, r, s)
            starts.append(tuple(t_star))
            backs.append(back)
        else:
            starts.append(s)
            backs.append(ret)
        charges.append(cs)
    return Plan(plan.routes, tuple(starts), tuple(backs), tuple(charges))


def _charges_fit(instance: Instance, k: int, route: Sequence[int], charges: Sequence[Charge]) -> bool:
    """Every charge names a charger of the instance and a position on the route, and the
    route is a robot's (else the validator reports it and the route is not timed)."""
    return k < instance.robots and all(
        0 <= c.charger < len(instance.chargers) and 0 <= c.after <= len(route) and math.isfinite(c.end - c.start)
        for c in charges
    )
