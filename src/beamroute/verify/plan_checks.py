"""The plan's feasibility: the one independent validator (SPEC §4–§6).

:func:`validate` checks a plan against an instance without knowing which solver made it, and
returns *every* :class:`Violation` it finds. It trusts nothing a plan states: it recomputes every
time from the routes (:func:`~beamroute.plan.recomputed_times`) and compares each stated time
with its recomputed one under the one absolute tolerance :data:`~beamroute.plan.TIME_TOL`
seconds (never accumulated along a route); windows, returns and collisions are judged on the
recomputed times.

The lowest module of :mod:`beamroute.verify` (layer 7, ``docs/design/architecture.md``): every
engine's plan passes through it inside :func:`beamroute.solvers.solve` (``check_result``), so it
imports nothing above the plan; the rest of the package (claims, re-plan chains, files) builds on
it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..instance import Instance
from ..plan import TIME_TOL, Plan, collisions, recomputed_plan
from ..shift_rules import peak_load
from .charge_checks import charge_violations
from .violation import Violation

__all__ = ["Violation", "validate"]


def validate(instance: Instance, plan: Plan, scheme: str = "ca", tol: float = TIME_TOL) -> list[Violation]:
    """Check a plan against an instance; return every violation found (empty: valid).

    The times are recomputed from the routes alone (:func:`recomputed_times`) and every stated
    start and return is compared with its recomputed one under the one absolute tolerance
    ``tol`` (seconds; not accumulated along a route). Windows, returns and collisions are judged
    on the recomputed times. Checks (paper constraints in brackets):

    * every robot has exactly one route and serves at least one node [p1, p2] (an empty route
      when ``robots_may_idle``: the robot stays at the depot); route k is robot
      k's: only nodes it may serve (mixed fleets, ``docs/fleet.md``), timed at its own speed
      from its own start;
    * each visit node is served exactly once [p3];
    * every stated time is a finite number and within ``tol`` of the recomputed one: no-wait
      ``t = e_0 + T_0i``, ``t_j = t_i + w_i + T_ij`` [tw1, tw2, tw_arriv1–2]; with ``allow_wait``
      no start before the robot can be there; the return ``t_last + w_last + T_last,0``;
    * every start lies in its window [tw4]; every robot is back by ``l_0`` [tw3];
    * for ``scheme="ca"``: no communication collision [col1–col4];
    * the shift rules (:mod:`beamroute.shift_rules`, both schemes): an unvisited node is an
      optional one (dropped); a pickup–delivery pair is served by one robot, pickup first,
      within its ``max_ride_s``, or dropped whole; no resource has more than ``capacity`` of
      its members' services at once (intervals shrunk by ``tol`` at both ends);
    * batteries and charging stops (:mod:`~beamroute.verify.charge_checks`): each charge's
      start and energy as recomputed, the energy never below the reserve, chargers within their
      capacity, and under MP-CA no charge overlapping a conflicting service or charge.
    """
    if scheme not in ("ca", "cua"):
        raise ValueError(f"validate: unknown scheme {scheme!r}; use 'ca' or 'cua'")
    out = _robot_and_coverage_violations(instance, plan)
    real = recomputed_plan(instance, plan)
    for k, (r, s, ret, t_star, back) in enumerate(zip(plan.routes, plan.start, plan.returns, real.start, real.returns)):
        if all(1 <= v <= instance.n for v in r):  # else reported already, and not timed
            out += _route_violations(instance, k, r, s, ret, t_star, back, tol)
    if scheme == "ca":
        for c in collisions(instance, real, tol):
            out.append(
                Violation(
                    "collision",
                    f"nodes {c.nodes[0]} and {c.nodes[1]} (robots {c.robots[0]}, {c.robots[1]}) are served "
                    f"{c.overlap:.6f} s at once",
                )
            )
    if instance.has_shift_rules:
        out += _pair_violations(instance, real, tol) + _resource_violations(instance, real, tol)
    if plan.charges or instance.has_batteries:
        out += charge_violations(instance, plan, real, scheme, tol)
    return out


def _pair_violations(instance: Instance, plan: Plan, tol: float) -> list[Violation]:
    """Each pickup–delivery pair on one robot, the pickup first, the ride within
    ``max_ride_s``; or both dropped (``plan``: recomputed times)."""
    out: list[Violation] = []
    n = instance.n
    rob, start = plan.robot_of(n), plan.service_start(n)
    for pd in instance.pickup_delivery:
        p, d = pd.pickup, pd.delivery
        if rob[p] == 0 and rob[d] == 0:
            continue  # dropped as a whole (coverage judges whether it may be)
        if rob[p] == 0 or rob[d] == 0:
            served, lost = (p, d) if rob[p] else (d, p)
            out.append(Violation("pair", f"pair ({p}, {d}): node {served} is served but its partner {lost} is not"))
            continue
        if rob[p] != rob[d]:
            out.append(Violation("pair", f"pair ({p}, {d}): served by robots {rob[p]} and {rob[d]}, not by one robot"))
            continue
        route = plan.routes[rob[p] - 1]
        if route.index(p) > route.index(d):
            out.append(Violation("pair", f"pair ({p}, {d}): robot {rob[p]} delivers {d} before it picks up {p}"))
        elif pd.max_ride_s is not None:
            ride = start[d] - (start[p] + float(instance.service[p - 1]))
            if ride > pd.max_ride_s + tol:
                out.append(
                    Violation(
                        "pair",
                        f"pair ({p}, {d}): the load rides {ride:.6f} s, more than max_ride_s = {pd.max_ride_s:g} s",
                    )
                )
    return out


def _resource_violations(instance: Instance, plan: Plan, tol: float) -> list[Violation]:
    """No resource serves more than its capacity at once (``plan``: recomputed times)."""
    out: list[Violation] = []
    n = instance.n
    start = plan.service_start(n)
    for res in instance.resources:
        served = [v for v in res.nodes if not math.isnan(start[v])]
        if len(served) <= res.capacity:
            continue
        spans = [(float(start[v]), float(start[v] + instance.service[v - 1])) for v in served]
        load, at = peak_load(spans, tol)
        if load > res.capacity:
            busy = [v for v, (a, b) in zip(served, spans) if a + tol <= at < b - tol]
            out.append(
                Violation(
                    "resource",
                    f"resource {res.name!r} (capacity {res.capacity}) serves {load} nodes at once at "
                    f"{at:.6f} s: nodes {busy}",
                )
            )
    return out


def _robot_and_coverage_violations(instance: Instance, plan: Plan) -> list[Violation]:
    """:func:`validate`'s route count, empty routes and unknown nodes [p1, p2], and every visit
    node served exactly once [p3]."""
    out: list[Violation] = []
    n, K = instance.n, instance.robots
    if plan.n_robots != K:
        out.append(Violation("robots", f"plan has {plan.n_robots} routes but the instance has {K} robots"))
    seen = np.zeros(n + 1, dtype=int)
    for k, r in enumerate(plan.routes):
        if len(r) == 0 and not instance.robots_may_idle:
            out.append(Violation("robots", f"robot {k + 1} serves no node (every robot must serve one, p1)"))
        for v in r:
            if 1 <= v <= n:
                seen[v] += 1
                if k < K and not instance.may_serve(k, v):
                    out.append(
                        Violation(
                            "fleet", f"robot {k + 1} serves node {v}, which it may not serve (not in its fleet tasks)"
                        )
                    )
            else:
                out.append(Violation("unknown_node", f"robot {k + 1} visits {v}, not a visit node (1..{n})"))
    optional = instance.optional
    for u in np.flatnonzero(seen[1:] == 0) + 1:
        if not optional[u]:  # an optional task left out is dropped, at its penalty
            out.append(Violation("coverage", f"node {u} is not visited"))
    for u in np.flatnonzero(seen[1:] > 1) + 1:
        out.append(Violation("coverage", f"node {u} is visited {seen[u]} times"))
    return out


def _route_violations(
    instance: Instance,
    k: int,
    r: tuple[int, ...],
    s: tuple[float, ...],
    ret: float,
    t_star: Sequence[float],
    back: float,
    tol: float,
) -> list[Violation]:
    """:func:`validate`'s checks of robot ``k``'s route ``r``, stated starts ``s`` and return
    ``ret`` against the recomputed ``t_star`` and ``back``: times [tw1, tw2, tw_arriv1–2],
    windows [tw4] and the return [tw3], these two on the recomputed times."""
    out: list[Violation] = []
    win, l0 = instance.all_windows, float(instance.depot_window[1])
    for v, tv, tr in zip(r, s, t_star):
        if not math.isfinite(tv):
            out.append(Violation("timing", f"robot {k + 1} starts node {v} at {tv!r}, not a finite time"))
        elif not abs(tv - tr) <= tol:
            how = (
                f"before it can be there ({tr:.9f} s)"
                if instance.allow_wait
                else f"but the route reaches it at {tr:.9f} s (no waiting allowed)"
            )
            out.append(
                Violation(
                    "timing",
                    f"robot {k + 1} starts node {v} at {tv:.9f} s {how}: off by "
                    f"{abs(tv - tr):.3g} s, tolerance {tol:g} s",
                )
            )
        if tr < win[v, 0] - tol or tr > win[v, 1] + tol:
            out.append(
                Violation(
                    "window", f"node {v} served at {tr:.6f} s outside its window [{win[v, 0]:g}, {win[v, 1]:g}] s"
                )
            )
    if not r:
        return out
    if not math.isfinite(ret):
        out.append(Violation("timing", f"robot {k + 1} returns at {ret!r}, not a finite time"))
    elif not abs(ret - back) <= tol:
        out.append(
            Violation(
                "timing",
                f"robot {k + 1} returns at {ret:.9f} s but the route is back at "
                f"{back:.9f} s (off by {abs(ret - back):.3g} s, tolerance {tol:g} s)",
            )
        )
    if back > l0 + tol:
        out.append(Violation("return", f"robot {k + 1} is back at {back:.6f} s, after l_0 = {l0:g} s"))
    return out
