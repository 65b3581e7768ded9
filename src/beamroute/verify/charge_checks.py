"""The validator's checks of batteries and charging stops (:mod:`beamroute.battery`).

Called by :func:`beamroute.verify.plan_checks.validate` on the plan as stated and as recomputed
(:func:`~beamroute.plan.recomputed_plan`): every charge names a charger and a place on its
route and lasts a positive time; its stated start is its recomputed one and its stated energy
the energy it really gains; the energy of every robot with a battery never falls below its
reserve (on arrival anywhere, after every service, on return); no charger holds more robots
than its capacity at once; under MP-CA no charge overlaps a conflicting service or charge.
"""

from __future__ import annotations

import math

from ..charging import ENERGY_TOL, charger_conflicts, route_timeline
from ..instance import Instance
from ..plan import Plan
from ..shift_rules import peak_load
from ..timing import overlap
from .violation import Violation

__all__ = ["charge_violations"]


def charge_violations(instance: Instance, plan: Plan, real: Plan, scheme: str, tol: float) -> list[Violation]:
    """Every violation of the battery and charging rules (module docstring). ``real``: the
    plan with recomputed times and charges."""
    out: list[Violation] = []
    C = len(instance.chargers)
    timed: list[int] = []
    for k, (r, cs) in enumerate(zip(plan.routes, plan.charges or [()] * plan.n_robots)):
        bad = False
        for c in cs:
            if not 0 <= c.charger < C:
                out.append(Violation("charge", f"robot {k + 1} charges at charger {c.charger}, not one of the {C}"))
                bad = True
            elif not 0 <= c.after <= len(r):
                out.append(Violation("charge", f"robot {k + 1} charges after position {c.after}, outside 0..{len(r)}"))
                bad = True
            elif not (math.isfinite(c.start) and math.isfinite(c.end) and c.end - c.start > 0):
                out.append(
                    Violation("charge", f"robot {k + 1} charges from {c.start!r} to {c.end!r} s: not a positive stay")
                )
                bad = True
        if bad or k >= instance.robots or not all(1 <= v <= instance.n for v in r):
            continue
        timed.append(k)
        tl = route_timeline(instance, k, r, plan.start[k], cs)
        order = sorted(cs, key=lambda c: (c.after, c.start))
        for c, cr in zip(order, tl.charges):
            name = instance.chargers[c.charger].name
            if abs(c.start - cr.start) > tol:
                out.append(
                    Violation(
                        "timing",
                        f"robot {k + 1} starts charging at {name!r} at {c.start:.9f} s but the route is there "
                        f"at {cr.start:.9f} s (off by {abs(c.start - cr.start):.3g} s, tolerance {tol:g} s)",
                    )
                )
            if not abs(c.wh - cr.wh) <= ENERGY_TOL + 1e-9 * abs(cr.wh):
                out.append(
                    Violation(
                        "charge",
                        f"robot {k + 1} states {c.wh!r} Wh charged at {name!r} but gains {cr.wh:.6f} Wh "
                        "(rate × time, up to the battery's capacity)",
                    )
                )
        bat = instance.batteries[k] if instance.batteries is not None else None
        if bat is not None and tl.low is not None and tl.low[0] < bat.reserve_wh - ENERGY_TOL:
            out.append(
                Violation(
                    "energy",
                    f"robot {k + 1}'s battery falls to {tl.low[0]:.6f} Wh at {tl.low[1]}, below its reserve "
                    f"{bat.reserve_wh:g} Wh: it needs a charge before",
                )
            )
    out += _charger_load(instance, real, timed, tol)
    if scheme == "ca":
        out += _charge_collisions(instance, real, timed, tol)
    return out


def _charger_load(instance: Instance, real: Plan, timed: list[int], tol: float) -> list[Violation]:
    """No charger holds more robots at once than its capacity."""
    out: list[Violation] = []
    for c, ch in enumerate(instance.chargers):
        spans = [(x.start, x.end) for k in timed for x in real.route_charges(k) if x.charger == c]
        if len(spans) <= ch.capacity:
            continue
        load, at = peak_load(spans, tol)
        if load > ch.capacity:
            out.append(
                Violation(
                    "charge",
                    f"charger {ch.name!r} (capacity {ch.capacity}) holds {load} robots at once at {at:.6f} s",
                )
            )
    return out


def _charge_collisions(instance: Instance, real: Plan, timed: list[int], tol: float) -> list[Violation]:
    """MP-CA: no charge overlaps a service of a conflicting node or a charge at a conflicting
    charger (another robot's: a robot's own stays never overlap)."""
    out: list[Violation] = []
    node_c, char_c = charger_conflicts(instance)
    start = real.service_start(instance.n)
    rob = real.robot_of(instance.n)
    w = instance.service
    stays = [(k, x) for k in timed for x in real.route_charges(k)]
    for k, x in stays:
        name = instance.chargers[x.charger].name
        for v in node_c[x.charger]:
            if rob[v] and rob[v] != k + 1 and not math.isnan(start[v]):
                ov = overlap(x.start, x.duration, float(start[v]), float(w[v - 1]))
                if ov > tol:
                    out.append(
                        Violation(
                            "collision",
                            f"robot {k + 1} charges at {name!r} while robot {rob[v]} is served at node {v}, "
                            f"a conflicting node ({ov:.6f} s at once)",
                        )
                    )
    for a, (k, x) in enumerate(stays):
        for q, y in stays[a + 1 :]:
            if q != k and y.charger in char_c[x.charger]:
                ov = overlap(x.start, x.duration, y.start, y.duration)
                if ov > tol:
                    out.append(
                        Violation(
                            "collision",
                            f"robots {k + 1} and {q + 1} charge at conflicting chargers "
                            f"{instance.chargers[x.charger].name!r} and {instance.chargers[y.charger].name!r} "
                            f"({ov:.6f} s at once)",
                        )
                    )
    return out
