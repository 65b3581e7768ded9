"""Charging stops for every engine (``docs/design/charging.md``): plan the routes, then charge.

:func:`beamroute.solvers.solve` runs the requested engine on the instance without its
batteries (:func:`without_batteries`: every rule but the energy) and then
:func:`place_charges` places charging stops along each route whose battery would fall below
its reserve:

* the first place where the energy would fall below the reserve bounds where the charge can
  go; every earlier gap of the route (after the robot's last charge) and every charger is a
  candidate, the cheapest detour first;
* a robot charges *just enough*: the energy the rest of its route needs above the reserve, up
  to the battery's capacity (a route that needs more charges again further on);
* the rest of the route moves later by the detour and the charge (with waiting allowed, a
  planned wait absorbs it), and a candidate is kept only if the whole plan then passes the one
  validator — windows, returns, collisions (a charge is a stay in a cell), resources, pairs,
  chargers' capacities — but for the energy still to be charged; if no candidate passes, the
  robot stays longer at the charger (it waits there), by the growing steps of
  :data:`STAY_STEPS_S`.

This is a repair, not a proof: the result is ``feasible`` at best. Its bound is the engine's
bound on the instance without batteries when robots may wait (a plan with charges, minus its
charges and waiting instead, is a plan of that instance with no more travel and no later
return), and ``None`` under the paper's no-wait rule (removing a charge moves the later
services earlier, which that instance may forbid).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

from ..battery import Charge
from ..charging import ENERGY_TOL, Timeline, route_timeline, stop_travel
from ..instance import Instance
from ..plan import Plan
from ..verify.plan_checks import validate
from .charge_relief import first_late, relieve, route_misses, with_route

__all__ = [
    "FIRST_SHARE",
    "place_charges",
    "trim_charges",
    "without_batteries",
    "CHARGE_SHARE",
    "STAY_STEPS_S",
    "MAX_CANDIDATES",
]

#: share of the time limit left to placing and trimming the charging stops
CHARGE_SHARE = 0.15
#: share of the time limit of the first engine run (without batteries); the run with the
#: charges as tasks (:mod:`.charge_tasks`) gets what is left before :data:`CHARGE_SHARE`
FIRST_SHARE = 0.4
#: rounds of (place the stops; where they do not fit, plan again with them as tasks)
CHARGE_ROUNDS = 6
#: extra seconds a robot may stay at a charger (waiting there) when a just-enough charge
#: collides or misses a window, tried in this order
STAY_STEPS_S = (0.0, 5.0, 15.0, 45.0, 120.0, 300.0)
#: passes over the robots: a task moved to make room may leave a robot already done short
PASSES = 3
#: candidates (gap, charger) tried per charge and stay, cheapest detour first
MAX_CANDIDATES = 24
#: Wh charged beyond the exact need, so that rounding never leaves a route 1e-12 Wh short
MARGIN_WH = 1e-6


def without_batteries(instance: Instance) -> Instance:
    """The instance the engine plans: the same without batteries (chargers stay, unused)."""
    return instance.replace(batteries=None)


def place_charges(
    instance: Instance,
    plan: Plan,
    scheme: str,
    deadline: float | None = None,
    *,
    check: bool = True,
    robots: Sequence[int] | None = None,
) -> tuple[Plan | None, str]:
    """``plan`` with charging stops wherever a battery would fall below its reserve (module
    docstring); ``(None, why)`` when no stop found keeps the plan valid, or ``deadline``
    (``time.perf_counter()`` seconds) passed. With ``check`` false the stops only keep the
    energy above the reserve (the other rules unchecked): the charges a plan *wants*, for
    :mod:`.charge_tasks`; ``robots``: only these routes (0-based; default all)."""
    cur = plan
    placed = moved = 0
    for _ in range(PASSES):  # a task moved to a robot already done may leave it short
        short = False
        for k in range(instance.robots) if robots is None else robots:
            bat = instance.batteries[k] if instance.batteries is not None else None
            if bat is None:
                continue
            for _ in range(2 * len(plan.routes[k]) + 2):
                tl = _timeline(instance, cur, k)
                if tl.low is None or tl.low[0] >= bat.reserve_wh - ENERGY_TOL:
                    break
                short = True
                if not instance.chargers:
                    return None, (
                        f"robot {k + 1}'s battery falls to {tl.low[0]:.3f} Wh at {tl.low[1]}, below its reserve "
                        f"{bat.reserve_wh:g} Wh, and the instance has no charger"
                    )
                nxt, why, late = _one_charge(instance, cur, k, tl, scheme, deadline, check)
                if nxt is None and check:  # no stop fits: take a task off the route, try again
                    nxt = relieve(instance, cur, k, scheme, deadline, late)
                    if nxt is not None:
                        cur, moved = nxt, moved + 1
                        continue
                if nxt is None:
                    return None, why
                cur, placed = nxt, placed + 1
            else:
                return None, f"robot {k + 1} still falls below its reserve after {placed} charges"
        if not short or not moved:
            break
    final = validate(instance, cur, scheme) if check else []
    if final:
        return None, f"the plan with charging stops fails validation: {final[0]}"
    note = f", {moved} task{'' if moved == 1 else 's'} moved or dropped to make room" if moved else ""
    return cur, f"{placed} charging stop{'' if placed == 1 else 's'} placed after the search{note}"


def _timeline(instance: Instance, plan: Plan, k: int) -> Timeline:
    return route_timeline(instance, k, plan.routes[k], plan.start[k], plan.route_charges(k))


def _events(tl: Timeline, n_route: int) -> list[tuple[str, int, float]]:
    """The route's energy points in order: ``("charge", j, wh on arrival)`` for its j-th charge,
    ``("node", i, lowest wh around its service)`` for its i-th visit node, ``("back", n_route,
    wh on return)``."""
    out: list[tuple[str, int, float]] = []
    j = 0
    for gap in range(n_route + 1):
        while j < len(tl.charges) and tl.charges[j].after == gap:
            out.append(("charge", j, tl.charge_energy[j]))
            j += 1
        if gap < n_route:
            out.append(("node", gap, min(tl.energy[gap], tl.served_energy[gap])))
    out.append(("back", n_route, tl.back_energy))
    return out


@dataclass(frozen=True)
class _Option:
    """A charge that fixes (``covers``) or eases robot ``k``'s first deficit: ``charges`` its
    charges with the new or longer one (stated start on arrival, the length just enough)."""

    covers: bool
    score: float  # the detour (s) for one that covers, minus the gain for one that does not
    charges: tuple[Charge, ...]


def _segment_need(events: list[tuple[str, int, float]], start: int, reserve: float) -> float:
    """Wh missing above ``reserve`` from event ``start`` up to the next charge's arrival (or the
    return), that one included."""
    low = math.inf
    for kind, _, e in events[start:]:
        low = min(low, e)
        if kind in ("charge", "back"):
            break
    return reserve - low + MARGIN_WH


def _options(instance: Instance, plan: Plan, k: int, tl: Timeline) -> list[_Option]:
    """The charges that fix robot ``k``'s first deficit or ease it most (module docstring): the
    last charge before it made longer, or a new charge at any charger in a gap between that
    charge and the deficit; those that cover the whole need first, by detour, then by gain."""
    bat = instance.batteries[k]  # type: ignore[index]
    assert bat is not None
    route = plan.routes[k]
    have = list(tl.charges)  # in route order, times recomputed
    events = _events(tl, len(route))
    d = next(i for i, (_, _, e) in enumerate(events) if e < bat.reserve_wh - ENERGY_TOL)
    before = [i for i in range(d) if events[i][0] == "charge"]
    out: list[_Option] = []
    if before:  # make the last charge before the deficit longer
        j = events[before[-1]][1]
        c = have[j]
        need = _segment_need(events, before[-1] + 1, bat.reserve_wh)
        gain = min(need, bat.capacity_wh - (tl.charge_energy[j] + c.wh))
        if gain > MARGIN_WH:
            longer = Charge(c.charger, c.after, c.start, c.end + gain * 3600.0 / instance.chargers[c.charger].rate_w, 0)
            out.append(
                _Option(
                    gain >= need - 1e-12, 0.0 if gain >= need - 1e-12 else -gain, (*have[:j], longer, *have[j + 1 :])
                )
            )
    lo = have[events[before[-1]][1]].after + 1 if before else 0
    kind, idx, _ = events[d]
    hi = idx if kind in ("node", "back") else have[idx].after
    T = stop_travel(instance, k)
    n = instance.n
    w = instance.all_service
    per_s = instance.robot_speed(k) * bat.wh_per_m  # Wh per second driven
    e0 = float(instance.depot_window[0])
    for a in range(lo, hi + 1):
        # the base timeline tells everything a new charge first in gap a changes: the energies after
        # it fall by its detour's (its gain aside), the ones before it stay (no probe timing needed)
        prev = route[a - 1] if a > 0 else 0
        e_prev = tl.served_energy[a - 1] if a > 0 else bat.initial_wh
        leave = tl.starts[a - 1] + float(w[prev]) if a > 0 else e0
        idx = sum(1 for c in have if c.after < a)
        nxt_charge = have[idx] if idx < len(have) and have[idx].after == a else None
        after_stop = n + 2 + nxt_charge.charger if nxt_charge else (route[a] if a < len(route) else n + 1)
        first = next(
            i
            for i, (kd, j, _) in enumerate(events)
            if (kd == "charge" and have[j].after >= a) or (kd == "node" and j >= a) or kd == "back"
        )
        for ch in range(len(instance.chargers)):
            s_ = n + 2 + ch
            arrive_e = e_prev - per_s * float(T[prev, s_])
            if arrive_e < bat.reserve_wh - ENERGY_TOL:
                continue
            detour = float(T[prev, s_] + T[s_, after_stop] - T[prev, after_stop])
            need = _segment_need(events, first, bat.reserve_wh) + per_s * detour
            gain = min(need, bat.capacity_wh - arrive_e)
            if need <= 2 * MARGIN_WH or gain <= MARGIN_WH:
                continue
            covers = gain >= need - 1e-12
            begin = leave + float(T[prev, s_])
            new = Charge(ch, a, begin, begin + gain * 3600.0 / instance.chargers[ch].rate_w, 0.0)
            out.append(_Option(covers, detour if covers else -gain, (*have[:idx], new, *have[idx:])))
    out.sort(key=lambda o: (not o.covers, o.score))
    return out[:MAX_CANDIDATES]


def _one_charge(
    instance: Instance, plan: Plan, k: int, tl: Timeline, scheme: str, deadline: float | None, check: bool = True
) -> tuple[Plan | None, str, int | None]:
    """``plan`` with robot ``k``'s first deficit fixed or eased by one charge (new or longer),
    the whole plan valid but for energy still missing; or why none fits (and the position of the
    node the cheapest stop made late, if it did)."""
    route, starts = plan.routes[k], plan.start[k]
    options = _options(instance, plan, k, tl)
    if not options:
        return None, f"robot {k + 1} can reach no charger above its reserve before its battery runs low", None
    seen_reason = ""
    late_at: int | None = None
    for stay in STAY_STEPS_S:
        for o in options:
            if deadline is not None and time.perf_counter() > deadline:
                return None, "the time limit passed while placing charging stops", late_at
            for st, cs in _variants(instance, route, starts, _waits(instance, o.charges, tl.charges, stay)):
                real = route_timeline(instance, k, route, st, cs)
                if not check:
                    return _with_route(plan, k, real), "", None
                late = route_misses(instance, route, real)
                if late:  # the route's own windows: no need to build and validate the whole plan
                    if not seen_reason:
                        seen_reason, late_at = late, first_late(instance, route, real)
                    continue
                cand = _with_route(plan, k, real)
                problems = [v for v in validate(instance, cand, scheme) if v.kind != "energy"]
                if not problems:
                    return cand, "", None
                seen_reason = seen_reason or str(problems[0])  # the cheapest stop's reason
    return None, f"no charging stop keeps robot {k + 1}'s plan valid ({seen_reason})", late_at


def _variants(
    instance: Instance, route: Sequence[int], starts: Sequence[float], charge_sets: list[list[Charge]]
) -> list[tuple[Sequence[float], list[Charge]]]:
    """Each set of charges with the route's planned starts, and with waiting allowed also with
    every stay of the route as early as it can be (the waits planned before the charge used up
    by it)."""
    out: list[tuple[Sequence[float], list[Charge]]] = [(starts, cs) for cs in charge_sets]
    if instance.allow_wait:
        win = instance.all_windows
        soon = [float(win[v, 0]) for v in route]
        early = float(instance.depot_window[0]) - 1.0
        out += [(soon, [Charge(c.charger, c.after, early, early + c.duration, 0.0) for c in cs]) for cs in charge_sets]
    return out


def _waits(
    instance: Instance, charges: tuple[Charge, ...], before: tuple[Charge, ...], wait_s: float
) -> list[list[Charge]]:
    """``charges`` with the robot waiting ``wait_s`` seconds at the charger whose charge is new
    or longer (``before``: the route's charges so far): after charging, and where it may wait
    for the charger (``allow_wait`` or the charger's ``queue``) also before (a charger busy
    until then)."""
    cs = list(charges)
    if not wait_s:
        return [cs]
    j = next(i for i, c in enumerate(cs) if c not in before)
    c = cs[j]
    out = [[*cs[:j], Charge(c.charger, c.after, c.start, c.end + wait_s, 0.0), *cs[j + 1 :]]]
    if instance.allow_wait or instance.chargers[c.charger].queue:
        out.insert(0, [*cs[:j], Charge(c.charger, c.after, c.start + wait_s, c.end + wait_s, 0.0), *cs[j + 1 :]])
    return out


def trim_charges(instance: Instance, plan: Plan, scheme: str, deadline: float | None = None) -> Plan:
    """``plan`` (valid) with every charge it can do without removed and every other cut to
    the energy its route needs, where the plan stays valid: the stays a plan from
    :mod:`.charge_tasks` made for a route that later changed."""
    cur = plan
    for k in range(plan.n_robots):
        bat = instance.batteries[k] if instance.batteries is not None and k < instance.robots else None
        for idx in range(len(cur.route_charges(k)) - 1, -1, -1):
            if deadline is not None and time.perf_counter() > deadline:
                return cur
            have = sorted(cur.route_charges(k), key=lambda c: (c.after, c.start))
            c = have[idx]
            options = [have[:idx] + have[idx + 1 :]]
            if bat is not None:
                tl = _timeline(instance, cur, k)
                spare = (tl.low[0] - bat.reserve_wh - MARGIN_WH) if tl.low is not None else 0.0
                cut = min(c.duration, max(0.0, spare) * 3600.0 / instance.chargers[c.charger].rate_w)
                if 0 < cut < c.duration:
                    options.append(
                        [*have[:idx], Charge(c.charger, c.after, c.start, c.end - cut, c.wh), *have[idx + 1 :]]
                    )
            for cs in options:
                tl = route_timeline(instance, k, cur.routes[k], cur.start[k], cs)
                cand = _with_route(cur, k, tl)
                if not validate(instance, cand, scheme):  # less charging: never a worse objective
                    cur = cand
                    break
    return cur


def _with_route(plan: Plan, k: int, tl: Timeline) -> Plan:
    """``plan`` with robot ``k``'s times, return and charges from ``tl``."""
    return with_route(plan, k, plan.routes[k], tl.starts, tl.back, tl.charges)
