"""The stated numbers of a solution file against its plan (kind ``claim``, ``docs/formats.md``).

:func:`claim_violations` judges a plan from scratch; :func:`objective_claims`,
:func:`lateness_claims` and :func:`rate_claims` are shared with the re-plan history's checks
(:mod:`beamroute.verify.replan`). :func:`solution_violations` is everything wrong with a plain
solution file: the plan's feasibility (:func:`~beamroute.verify.plan_checks.validate`) and its
claims.
"""

from __future__ import annotations

import math
from typing import Any

from ..charging import ENERGY_TOL, route_timeline
from ..formats.solution_json import ROUNDING_S, Solution
from ..instance import Instance
from ..objective import lateness
from ..plan import TIME_TOL, Plan, collisions, recomputed_plan
from ..solvers.result import OPTIMAL_GAP, Status, relative_gap
from .plan_checks import Violation, validate

__all__ = [
    "GAP_TOL",
    "claim_tol",
    "claim_violations",
    "objective_claims",
    "lateness_claims",
    "rate_claims",
    "energy_claims",
    "solution_violations",
]

#: A stated gap may differ from the one recomputed from the plan's objective and the stated bound
#: by this much (the gap is a ratio; the file rounds it to 1e-9).
GAP_TOL = 1e-6


def claim_tol(value: float) -> float:
    """How far a stated objective, bound, travel time or makespan may be from the recomputed
    ``value``: :data:`~beamroute.plan.TIME_TOL` seconds, relative above 1 s
    (``1e-6 · max(1, |value|)``)."""
    return TIME_TOL * max(1.0, abs(value))


def claim_violations(sol: Solution) -> list[Violation]:
    """Every stated claim of a solution file that its plan does not bear out (kind ``claim``).

    On the plan's recomputed times (:func:`~beamroute.plan.recomputed_plan`): ``objective_s``
    is :meth:`Objective.value` within :func:`claim_tol`; ``bound_s`` is not above it; ``gap`` is
    :func:`~beamroute.solvers.result.relative_gap` of that objective and the bound within
    :data:`GAP_TOL`; ``optimal`` needs that gap ≤ :data:`~beamroute.solvers.result.OPTIMAL_GAP`
    (the bound given :data:`ROUNDING_S` of slack); a status with a plan needs routes and one
    without needs none; ``travel_time_s``, ``makespan_s`` and the ``collisions`` pairs match;
    every route's ``energy_wh`` and ``return_energy_wh`` are its energies (:func:`energy_claims`).
    Claims the file leaves out (or ``null``) are not checked.
    """
    out: list[Violation] = []

    def claim(text: str) -> None:
        out.append(Violation("claim", text))

    if sol.plan is None:
        if sol.status.has_plan:
            claim(f"status {sol.status.value!r} says there is a plan, but the file has no routes")
        if sol.objective is not None:
            claim(f"objective_s {sol.objective:g} is stated, but the file has no routes")
        return out
    inst, real = sol.instance, recomputed_plan(sol.instance, sol.plan)
    out += objective_claims(
        sol.status,
        sol.objective,
        sol.bound,
        sol.gap,
        sol.objective_spec.value(inst, real),
        f"the plan's {sol.objective_spec}",
    )
    out += _measure_claims(sol, real)
    return out


def objective_claims(
    status: Status, objective: float | None, bound: float | None, gap: float | None, real: float, what: str
) -> list[Violation]:
    """The claims of a file with routes about its objective (kind ``claim``), judged against the
    ``real`` objective (``what`` names it in the messages, e.g. ``the plan's travel_time``): the
    status says there is a plan; ``objective_s`` is ``real`` within :func:`claim_tol`;
    ``bound_s`` is not above it; ``gap`` is :func:`~beamroute.solvers.result.relative_gap` of
    ``real`` and the bound within :data:`GAP_TOL`; ``optimal`` needs that gap ≤
    :data:`~beamroute.solvers.result.OPTIMAL_GAP` (the bound given :data:`ROUNDING_S` of slack).
    ``None``: not stated, not checked. Plans from scratch (:func:`claim_violations`) and
    re-planned shifts (:func:`beamroute.verify.replan.history_violations`) share it."""
    out: list[Violation] = []

    def claim(text: str) -> None:
        out.append(Violation("claim", text))

    if not status.has_plan:
        claim(f"status {status.value!r} says there is no plan, but the file has routes")
    if objective is not None and abs(objective - real) > claim_tol(real):
        claim(f"objective_s is {objective:.9g} but {what} is {real:.9g}")
    if bound is not None and bound > real + claim_tol(real):
        claim(f"bound_s {bound:.9g} is above {what} {real:.9g}; a lower bound cannot be")
    real_gap = relative_gap(real, bound)
    if gap is not None:
        if real_gap is None:
            claim(f"gap {gap:g} is stated without a bound_s to have it from")
        elif abs(gap - real_gap) > GAP_TOL:
            claim(f"gap is {gap:.9g} but (objective − bound)/objective is {real_gap:.9g}")
    if status is Status.OPTIMAL:
        slack = None if bound is None else relative_gap(real, min(real, bound + ROUNDING_S))
        if slack is None or slack > OPTIMAL_GAP:
            why = "no bound_s" if bound is None else f"the gap {real_gap:.3g}"
            claim(f"status 'optimal' needs a gap of at most {OPTIMAL_GAP:g}, but the file has {why}")
    return out


def _measure_claims(sol: Solution, real: Plan) -> list[Violation]:
    """:func:`claim_violations` of ``travel_time_s``, ``makespan_s`` and ``collisions``."""
    out = []
    travel, makespan = real.travel_time(sol.instance), real.makespan()
    if sol.travel_time is not None and abs(sol.travel_time - travel) > claim_tol(travel):
        out.append(Violation("claim", f"travel_time_s is {sol.travel_time:.9g} but the plan travels {travel:.9g} s"))
    if sol.makespan is not None and abs(sol.makespan - makespan) > claim_tol(makespan):
        out.append(
            Violation("claim", f"makespan_s is {sol.makespan:.9g} but the plan's last return is {makespan:.9g} s")
        )
    if sol.collision_pairs is not None:
        got = tuple(sorted(c.nodes for c in collisions(sol.instance, real)))
        if got != sol.collision_pairs:
            out.append(
                Violation(
                    "claim",
                    f"collisions lists {len(sol.collision_pairs)} collision(s)"
                    f"{_pairs_text(sol.collision_pairs)} but the plan has {len(got)}"
                    f"{_pairs_text(got)}",
                )
            )
    out += lateness_claims(sol.data.get("lateness"), sol.instance, real)
    out += dropped_claims(sol.data.get("dropped"), real.dropped(sol.instance))
    out += rate_claims(sol)
    out += energy_claims(sol, real)
    return out


def energy_claims(sol: Solution, real: Plan) -> list[Violation]:
    """Every route's stated ``energy_wh`` (on arrival at each node) and ``return_energy_wh``
    against :func:`~beamroute.charging.route_timeline` of the plan as recomputed (``real``),
    within :data:`~beamroute.charging.ENERGY_TOL` Wh (+ 1e-9 relative); one violation per route
    at most. A route the validator cannot time (a node or charge off the instance) is not
    judged here: :func:`~beamroute.verify.plan_checks.validate` reports it."""
    if sol.energy_wh is None:
        return []
    inst, out = sol.instance, []
    for k, (stated, back) in enumerate(sol.energy_wh):
        if k >= real.n_robots or (stated is None and back is None):
            continue
        bat = inst.batteries[k] if inst.batteries is not None and k < len(inst.batteries) else None
        if bat is None:
            out.append(Violation("claim", f"robot {k + 1}'s route states energy_wh, but the robot has no battery"))
            continue
        route = real.routes[k]
        if not all(1 <= v <= inst.n for v in route):
            continue
        try:
            tl = route_timeline(inst, k, route, real.start[k], real.route_charges(k))
        except ValueError:
            continue

        bad = [(v, e, r) for v, e, r in zip(route, stated or (), tl.energy) if _energy_off(e, r)]
        if bad:
            v, e, r = bad[0]
            out.append(
                Violation(
                    "claim",
                    f"energy_wh of robot {k + 1} at node {v} is {e:.9g} Wh but the robot arrives with {r:.9g} Wh"
                    + (f" ({len(bad)} nodes off)" if len(bad) > 1 else ""),
                )
            )
        elif back is not None and _energy_off(back, tl.back_energy):
            out.append(
                Violation(
                    "claim",
                    f"return_energy_wh of robot {k + 1} is {back:.9g} Wh but the robot returns with "
                    f"{tl.back_energy:.9g} Wh",
                )
            )
    return out


def dropped_claims(stated: Any, got: tuple[int, ...]) -> list[Violation]:
    """The ``dropped`` claim (optional tasks; ``None``: not stated): exactly ``got``, the
    optional nodes the plan leaves out (:meth:`~beamroute.plan.Plan.dropped`)."""
    if stated is None:
        return []
    if not isinstance(stated, list) or any(isinstance(v, bool) or not isinstance(v, int) for v in stated):
        return [Violation("claim", "dropped must list the node numbers of the dropped optional tasks")]
    if tuple(sorted(stated)) != got:
        return [Violation("claim", f"dropped lists {sorted(stated)[:10]} but the plan drops {list(got)[:10]}")]
    return []


def lateness_claims(stated: Any, instance: Instance, real: Plan) -> list[Violation]:
    """The ``lateness`` claim (``[{"node", "late_s"}]``, soft windows; ``None``: not stated):
    exactly the plan's late nodes, each within :func:`claim_tol` of its seconds late."""
    if stated is None:
        return []
    late = lateness(instance, real)
    real_late = {v + 1: float(late[v]) for v in range(instance.n) if late[v] > 1e-9}
    try:
        given = {int(d["node"]): float(d["late_s"]) for d in stated}
    except (TypeError, KeyError, ValueError):
        return [Violation("claim", 'lateness must list {"node", "late_s"} objects (the late tasks)')]
    if set(given) != set(real_late) or any(abs(given[v] - x) > claim_tol(x) for v, x in real_late.items()):
        shown = ", ".join(f"node {v} {x:.6g} s" for v, x in real_late.items()) or "none"
        return [
            Violation("claim", f"lateness lists {len(given)} late task(s) but the plan has {len(real_late)} ({shown})")
        ]
    return []


def rate_claims(sol: Solution) -> list[Violation]:
    """The ``rate`` claim, as far as the file allows (its channel seed is not recorded, so the
    rates themselves are not recomputed): one non-negative rate per visit node (``null`` for one
    the plan does not serve), and the overall rate their mean (within 2e-6 Mbps: the file rounds each to 1e-6 Mbps)."""
    if sol.rate_mbps is None:
        return []
    overall, per = sol.rate_mbps
    n = sol.instance.n
    if len(per) != n:
        return [Violation("claim", f"rate.per_node_mbps has {len(per)} rates but the instance has {n} visit nodes")]
    out = []
    served = set() if sol.plan is None else {v for r in sol.plan.routes for v in r}
    blank = [v for v in range(1, n + 1) if math.isnan(per[v - 1]) and v in served]
    if blank:
        return [Violation("claim", f"rate.per_node_mbps is null for node(s) {blank[:5]} the plan serves")]
    got = [r for r in per if not math.isnan(r)]
    if not got:
        return [Violation("claim", "rate.per_node_mbps has no rate (every entry null)")]
    if min(got) < 0 or overall < 0:
        out.append(Violation("claim", "rate: a rate is negative"))
    mean = sum(got) / len(got)
    if abs(overall - mean) > 2e-6 + 1e-12 * abs(mean):
        out.append(
            Violation("claim", f"rate.overall_mbps is {overall:.6f} but the mean of per_node_mbps is {mean:.6f}")
        )
    return out


def _energy_off(given: float, real: float) -> bool:
    """A stated energy further from the real one than :data:`~beamroute.charging.ENERGY_TOL` Wh
    (+ 1e-9 relative)."""
    return not abs(given - real) <= ENERGY_TOL + 1e-9 * abs(real)


def _pairs_text(pairs: tuple[tuple[int, int], ...]) -> str:
    shown = ", ".join(f"{i}–{j}" for i, j in pairs[:5])
    return f" ({shown}{', …' if len(pairs) > 5 else ''})" if pairs else ""


def solution_violations(sol: Solution, scheme: str | None = None) -> list[Violation]:
    """Everything wrong with a solution file: :func:`~beamroute.verify.plan_checks.validate` of its plan (as
    ``scheme``, default the file's) and :func:`claim_violations` of its stated numbers."""
    out = [] if sol.plan is None else validate(sol.instance, sol.plan, scheme or sol.scheme)
    return out + claim_violations(sol)
