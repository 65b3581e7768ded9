"""Where every robot is, and what it is doing, at any moment (no matplotlib here).

Motion model (the issue's brief; SPEC §4): robot ``k`` leaves its start (the depot, or its
``fleet`` start) at ``e_0`` and drives in straight lines at its speed — on a lane-graph instance
along its shortest lane paths (:mod:`beamroute.formats.legs`), through each lane vertex at the time
its lanes take. It reaches node ``v`` at ``departure + T_uv``, waits there until the service
start ``t_v`` (only with ``allow_wait``), is served during ``[t_v, t_v + w_v)``, then leaves.
A charging stop is a stay like a service: the robot drives to the charger (:func:`~beamroute.charging.stays`)
and stands there from the charge's ``start`` to its ``end``. After its last stop it drives back
to the depot and stays. Positions between knots are linear interpolation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..battery import Charge
from ..charging import stays, stop_travel
from ..formats.legs import Leg, route_legs
from ..instance import Instance
from ..plan import Plan, robot_travel

__all__ = ["Track", "tracks", "positions", "serving", "served_by", "charging", "drawable_charges"]


@dataclass(frozen=True)
class Track:
    """One robot's piecewise-linear trajectory.

    Attributes:
        t: ``[P]``, seconds — knot times (non-decreasing).
        xy: ``[P, 2]``, metres — positions at the knots.
    """

    t: np.ndarray
    xy: np.ndarray

    def at(self, time: float | np.ndarray) -> np.ndarray:
        """``[2]`` (or ``[N, 2]`` for an array of times), metres: the position at ``time``."""
        x = np.interp(time, self.t, self.xy[:, 0])
        y = np.interp(time, self.t, self.xy[:, 1])
        return np.stack([x, y], axis=-1)


def _drive(ts: list[float], xs: list, lg: Leg, depart: float, arrive: float) -> None:
    """Append the knots of leg ``lg`` driven from ``depart`` to ``arrive`` (its lane path's
    points at their times; squeezed when a bad file's start is before the arrival)."""
    if len(lg.t) > 2:
        total = float(lg.t[-1])
        scale = (arrive - depart) / total if total > 0 else 0.0
        for tk, xk in zip(lg.t[1:-1], lg.xy[1:-1]):
            ts.append(max(depart + scale * float(tk), ts[-1]))
            xs.append(xk)
    ts.append(max(arrive, ts[-1]))
    xs.append(lg.xy[-1])


def tracks(instance: Instance, plan: Plan) -> list[Track]:
    """One :class:`Track` per robot of ``plan`` (along its lane paths on a lane-graph instance)."""
    pts = np.vstack([instance.depot_xy, instance.xy])  # node v at row v, the depot at row 0
    w = instance.all_service
    e0 = float(instance.depot_window[0])
    out = []
    for k, (route, start) in enumerate(zip(plan.routes, plan.start)):
        cs = drawable_charges(instance, plan, k)
        # a mixed fleet: robot k's speed, from its start
        T = stop_travel(instance, k) if cs else robot_travel(instance, k)
        ts, xs = [e0], [instance.robot_start(k) if k < instance.robots else pts[0]]
        depart = e0
        legs = route_legs(instance, route, robot=k, charges=cs)
        starts = iter(start)
        for lg, (_, ch) in zip(legs, stays(instance, route, cs)):
            if ch is None:
                s = next(starts)
                begin, end, at = s, s + float(w[lg.b]), pts[lg.b]
            else:
                begin, end, at = ch.start, ch.end, lg.xy[-1]
            arrive = min(depart + float(T[lg.a, lg.b]), begin)  # a start before arrival (bad file): jump
            _drive(ts, xs, lg, depart, arrive)
            ts.append(max(end, ts[-1]))
            xs.append(at)
            depart = ts[-1]
        if legs:
            _drive(ts, xs, legs[-1], depart, depart + float(T[legs[-1].a, instance.end]))
        out.append(Track(np.array(ts), np.array(xs)))
    return out


def positions(track_list: list[Track], time: float) -> np.ndarray:
    """``[K, 2]``, metres: every robot's position at ``time``."""
    return np.array([tr.at(time) for tr in track_list]).reshape(-1, 2)


def serving(instance: Instance, plan: Plan, time: float) -> np.ndarray:
    """``[K]`` int: the node each robot is being served at, at ``time`` (0: none)."""
    w = instance.all_service
    out = np.zeros(plan.n_robots, dtype=int)
    for k, (route, start) in enumerate(zip(plan.routes, plan.start)):
        for v, s in zip(route, start):
            if s <= time < s + w[v]:
                out[k] = v
                break
    return out


def served_by(instance: Instance, plan: Plan, time: float) -> np.ndarray:
    """``[n]`` bool: visit node i (index i − 1) has finished its service by ``time``."""
    done = np.zeros(instance.n, dtype=bool)
    w = instance.all_service
    for route, start in zip(plan.routes, plan.start):
        for v, s in zip(route, start):
            if s + w[v] <= time:
                done[v - 1] = True
    return done


def drawable_charges(instance: Instance, plan: Plan, k: int) -> tuple[Charge, ...]:
    """Robot ``k``'s charges when they can be drawn (a robot of the fleet, chargers of the
    instance, positions on its route, finite times); ``()`` otherwise (the validator reports
    such a plan; it is drawn without them)."""
    cs = plan.route_charges(k)
    n_route, C = len(plan.routes[k]), len(instance.chargers)
    if k >= instance.robots or not all(
        0 <= c.charger < C and 0 <= c.after <= n_route and np.isfinite(c.start) and np.isfinite(c.end) for c in cs
    ):
        return ()
    return cs


def charging(instance: Instance, plan: Plan, time: float) -> list[int | None]:
    """Per robot, the charger (0-based) it charges at at ``time``, or ``None``."""
    out: list[int | None] = [None] * plan.n_robots
    for k in range(plan.n_robots):
        for c in drawable_charges(instance, plan, k):
            if c.start <= time < c.end:
                out[k] = c.charger
                break
    return out
