"""Re-plans judged (``docs/operations.md``, ``docs/formats.md`` "Re-planned solutions").

:func:`check_replan` judges one re-planned plan against the schedule it re-plans: the frozen
prefixes kept, a down robot serving nothing more, and the rest — re-derived as the residual
problem — through the one validator (:func:`~beamroute.verify.plan_checks.validate`).

:func:`history_violations` judges a whole re-planned solution document (the flat form of
:mod:`beamroute.formats.history`): its original plan as a plan from scratch, then every re-plan
in order against the schedule before it (the events at the entry's time, never before the
re-plan before; the routes by :func:`check_replan`; the entry's stated numbers against the
shift it makes), the top-level instance (the original one with every event applied) and the
shift's stated numbers. One residual problem and one validator run per re-plan: linear in the
length of the history. It returns the rebuilt schedule too, so that ``replan`` re-plans a
checked file without rebuilding it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from ..formats.events import Event, EventError
from ..formats.history import HistoryEntry, history_of, original_of
from ..formats.instance_json import instance_to_dict
from ..formats.solution_json import Solution, solution_from_dict
from ..formats.solution_routes import _finite
from ..instance import InstanceError
from ..operations.document import entry_events, objective_of, replan_block
from ..operations.replan import Schedule, from_plan, full_names, shift_status, solved_instance, split_replan, stitch
from ..plan import TIME_TOL, Plan, collisions
from ..solvers.result import Result, Status, Termination
from .claims import claim_tol, dropped_claims, lateness_claims, objective_claims, rate_claims, solution_violations
from .plan_checks import Violation, validate

__all__ = ["check_replan", "history_violations", "DERIVED"]

#: The fields of a ``history`` entry re-derived from the schedule before and the events (and the
#: plan); ``residual``'s status, objective, bound and runtime are the solve's and are not re-derived.
DERIVED = ("weights", "robots", "cancelled", "down", "changes")


def check_replan(
    previous: Schedule, at: float, events: Sequence[Event], plan: Plan, scheme: str, tol: float = TIME_TOL
) -> list[Violation]:
    """Every violation of ``plan`` as the re-plan of ``previous`` at ``at`` after ``events``:
    the frozen prefixes (robot, order, start time) must be kept exactly, a down robot serves
    nothing more, and the rest — re-derived as the residual problem from ``previous`` — must
    pass :func:`~beamroute.verify.plan_checks.validate` (timing from each robot's resume point,
    windows, return, every live task once, collisions with the running services under MP-CA)."""
    return _checked(previous, at, events, plan, scheme, tol)[1]


def _checked(
    previous: Schedule, at: float, events: Sequence[Event], plan: Plan, scheme: str, tol: float = TIME_TOL
) -> tuple[Any, list[Violation]]:
    """``(residual, violations)`` of :func:`check_replan`; the residual problem is ``None``
    with violations that keep ``plan`` from being a re-plan of ``previous`` at all."""
    res, sub, out = split_replan(previous, at, events, plan, tol)
    if sub is None:
        return None, out
    found = [Violation(v.kind, full_names(v.message, res)) for v in validate(res.instance, sub, scheme, tol)]
    return (res, sub), found


def history_violations(sol: Solution, scheme: str | None = None) -> tuple[list[Violation], Schedule | None]:
    """Everything wrong with a re-planned solution file (``sol.data`` in the flat form), and
    the schedule it describes (``None`` when it has violations).

    Raises:
        InstanceError: a malformed document (the field named: ``original.routes``,
            ``history[2].at_s``).
    """
    data = sol.data
    as_scheme = scheme or sol.scheme
    orig = solution_from_dict(original_of(data))
    if orig.plan is None:
        raise InstanceError("original.routes", "the original plan needs routes (a plan) to be re-planned")
    out = [Violation(v.kind, f"original plan: {v.message}") for v in solution_violations(orig)]
    if out:  # the history cannot be re-derived from a plan that is not one
        return out, None
    if orig.scheme != sol.scheme:
        return [
            Violation(
                "events",
                f"the file states scheme {sol.scheme!r} but the plan it re-plans is "
                f"{orig.scheme!r}; a re-plan keeps the plan's scheme",
            )
        ], None
    s = from_plan(orig.instance, orig.plan, orig.scheme, objective_of(original_of(data), "original."))
    stated = objective_of(data)
    if stated != s.objective:
        out.append(
            Violation(
                "claim",
                f"the file states objective {stated} but the plan it re-plans was made for "
                f"{s.objective}; a re-plan keeps the plan's objective",
            )
        )
    entries = history_of(data)
    for k, entry in enumerate(entries):
        said = "" if k == len(entries) - 1 else f"re-plan {k + 1} of {len(entries)} (at {entry.at:g} s): "
        found, new = _step(s, entry, as_scheme)
        if new is None:
            return out + [Violation(v.kind, f"{said}{v.message}") for v in found], None
        out += [Violation(v.kind, f"{said}{v.message}") for v in found + _entry_claims(entry, new)]
        s = new
    if instance_to_dict(s.instance) != data.get("instance"):
        out.append(
            Violation("instance", "the embedded instance is not the original one with every re-plan's events applied")
        )
    last = entries[-1].plan
    if sol.plan is None or (sol.plan.routes, sol.plan.start, sol.plan.returns) != (
        last.routes,
        last.start,
        last.returns,
    ):
        out.append(Violation("claim", "routes are not the last re-plan's (history[-1].routes)"))
    out += _shift_claims(sol, s)
    return out, (s if not out else None)


def _step(s: Schedule, entry: HistoryEntry, scheme: str) -> tuple[list[Violation], Schedule | None]:
    """One re-plan of a history judged against the schedule ``s`` before it: its violations and
    the schedule after it (``None`` when it is no re-plan of ``s``)."""
    events = entry_events(entry)
    out = [
        Violation(
            "events",
            f"{entry.where}events[{k}] is at {e.at:g} s but the re-plan is at {entry.at:g} s; "
            "every event of a re-plan is at its at_s",
        )
        for k, e in enumerate(events)
        if e.at != entry.at
    ]
    if s.step is not None and entry.at < s.step.at:
        out.append(
            Violation(
                "events",
                f"the re-plan at {entry.at:g} s is before the previous re-plan at "
                f"{s.step.at:g} s; events cannot change the past",
            )
        )
    if out:
        return out, None
    try:
        split, found = _checked(s, entry.at, events, entry.plan, scheme)
    except (EventError, ValueError) as exc:
        return [Violation("events", str(exc))], None
    if split is None or found:
        return found, None
    res, sub = split
    status, bound = _residual_solve(entry)
    result = Result(
        status=status,
        termination=Termination.ITERATION_LIMIT,
        scheme=s.scheme,
        solver=str(entry.data.get("solver", "")),
        plan=sub,
        bound=bound,
    )
    runtime = entry.data.get("runtime_s", 0.0)
    return [], stitch(s, res, events, result, float(runtime) if isinstance(runtime, (int, float)) else 0.0)


def _residual_solve(entry: HistoryEntry) -> tuple[Status, float | None]:
    """The residual solve's stated status and bound (``replan.residual``), or ``feasible`` and
    no bound when the entry states none."""
    res = entry.data.get("residual")
    if not isinstance(res, dict):
        return Status.FEASIBLE, None
    where = f"{entry.where}residual."
    try:
        status = Status(res.get("status", "feasible"))
    except (TypeError, ValueError):
        raise InstanceError(f"{where}status", f"unknown status {str(res.get('status'))[:40]!r}") from None
    bound = None if res.get("bound_s") is None else _finite(res["bound_s"], f"{where}bound_s")
    return status, bound


def _stated(data: dict[str, Any], where: str) -> tuple[Status, float | None, float | None, float | None]:
    """An entry's stated status, objective, bound and gap."""
    try:
        status = Status(data.get("status", "feasible"))
    except (TypeError, ValueError):
        raise InstanceError(f"{where}status", f"unknown status {str(data.get('status'))[:40]!r}") from None
    obj, bound, gap = (
        None if data.get(k) is None else _finite(data[k], f"{where}{k}") for k in ("objective_s", "bound_s", "gap")
    )
    return status, obj, bound, gap


def _entry_claims(entry: HistoryEntry, s: Schedule) -> list[Violation]:
    """A history entry's stated numbers against the shift ``s`` it makes (kind ``claim``): its
    status, objective, bound and gap as a plan's (:func:`~beamroute.verify.claims.objective_claims`,
    against the shift's objective), travel time and makespan, the fields for people and the
    residual solve's numbers."""
    data, where = entry.data, entry.where
    status, obj, bound, gap = _stated(data, where)
    found = objective_claims(status, obj, bound, gap, s.objective_value, f"the shift's {s.objective}")
    out = [Violation(v.kind, f"{where}{v.message}") for v in found]
    for key, real, what in (
        ("travel_time_s", s.travel_time, "the shift's travel time"),
        ("makespan_s", s.makespan, "the shift's last return"),
    ):
        if data.get(key) is not None:
            stated = _finite(data[key], f"{where}{key}")
            if abs(stated - real) > claim_tol(real):
                out.append(Violation("claim", f"{where}{key} is {stated:.9g} but {what} is {real:.9g}"))
    said = [v.message for v in out]
    return out + _block_claims(entry, s) + _residual_claims(entry, s, status, bound, said)


def _shift_claims(sol: Solution, s: Schedule) -> list[Violation]:
    """The top level's stated numbers against the shift (kind ``claim``), judged as a plan from
    scratch is but against the whole shift: ``objective_s`` is its objective
    (:attr:`Schedule.objective_value`: :meth:`Objective.value` of the stitched plan with the
    distance really driven), ``bound_s`` not above it, ``gap`` the one of that objective and
    bound, ``optimal`` only with a gap of at most ``OPTIMAL_GAP``; ``travel_time_s`` and
    ``makespan_s`` the shift's, ``collisions`` the stitched plan's pairs, ``lateness`` its late
    nodes, ``rate`` one rate per served node with their mean; each within
    :func:`~beamroute.verify.claims.claim_tol`. The top level's status and bound may not claim
    more than the last re-plan's residual solve shows (when the entry states it)."""
    out = objective_claims(
        sol.status, sol.objective, sol.bound, sol.gap, s.objective_value, f"the shift's {s.objective}"
    )
    for key, stated, real, what in (
        ("travel_time_s", sol.travel_time, s.travel_time, "the shift's travel time"),
        ("makespan_s", sol.makespan, s.makespan, "the shift's last return"),
    ):
        if stated is not None and abs(stated - real) > claim_tol(real):
            out.append(Violation("claim", f"{key} is {stated:.9g} but {what} is {real:.9g}"))
    if sol.collision_pairs is not None:
        got = sorted(c.nodes for c in collisions(s.instance, s.plan))
        if list(sol.collision_pairs) != got:
            out.append(
                Violation(
                    "claim", f"collisions lists {len(sol.collision_pairs)} collision(s) but the plan has {len(got)}"
                )
            )
    if s.instance.late_weight is not None:
        out += lateness_claims(sol.data.get("lateness"), s.instance, s.plan)
    out += dropped_claims(sol.data.get("dropped"), s.dropped)
    step = s.step
    assert step is not None
    if not isinstance(sol.data["history"][-1].get("residual"), dict):  # the residual solve not stated: not judged
        return out + rate_claims(sol)
    said = [v.message for v in out]
    real_status, real_bound = shift_status(s)
    if sol.status is Status.OPTIMAL and real_status is not Status.OPTIMAL and not any("'optimal'" in m for m in said):
        out.append(
            Violation(
                "claim",
                f"status 'optimal' but the residual solve is {step.result.status.value!r} with "
                f"bound {step.result.bound}: the shift's status is {real_status.value!r}",
            )
        )
    if (
        sol.bound is not None
        and not any(m.startswith("bound_s") for m in said)
        and (real_bound is None or sol.bound > real_bound + claim_tol(real_bound))
    ):
        out.append(
            Violation(
                "claim",
                f"bound_s {sol.bound:.9g} is above the shift bound {real_bound} made of the "
                f"residual solve's bound {step.result.bound}",
            )
        )
    return out + rate_claims(sol)


def _residual_claims(
    entry: HistoryEntry, s: Schedule, status: Status, bound: float | None, said: list[str]
) -> list[Violation]:
    """``residual``'s status, objective and bound (the residual solve's), judged as a plan's
    (:func:`~beamroute.verify.claims.objective_claims`) against the residual part of the entry's
    plan on the re-derived residual problem; and the entry's ``status`` and ``bound_s`` must be
    what :func:`~beamroute.operations.replan.shift_status` makes of them (``optimal`` only when
    the residual solve is, the shift bound from the residual one) — unless ``said`` (the
    messages so far) already faults the status or the bound."""
    res, step = entry.data.get("residual"), s.step
    if not isinstance(res, dict) or step is None or step.result.plan is None:
        return []
    where = f"{entry.where}residual."
    r_status, r_bound = _residual_solve(entry)
    obj = None if res.get("objective_s") is None else _finite(res["objective_s"], f"{where}objective_s")
    real = s.objective.value(solved_instance(step.residual, s.objective), step.result.plan)
    out = [
        Violation("claim", f"{where}{v.message}")
        for v in objective_claims(r_status, obj, r_bound, None, real, "the residual plan's objective")
    ]
    shift = replace(s, step=replace(step, result=replace(step.result, status=r_status, bound=r_bound)))
    real_status, real_bound = shift_status(shift)
    if status is Status.OPTIMAL and real_status is not Status.OPTIMAL and not any("'optimal'" in m for m in said):
        out.append(
            Violation(
                "claim",
                f"{entry.where}status 'optimal' but the residual solve is {r_status.value!r} "
                f"with bound {r_bound}: the shift's status is {real_status.value!r}",
            )
        )
    if (
        bound is not None
        and not any("bound_s" in m for m in said)
        and (real_bound is None or bound > real_bound + claim_tol(real_bound))
    ):
        out.append(
            Violation(
                "claim",
                f"{entry.where}bound_s {bound:.9g} is above the shift bound {real_bound} made "
                f"of the residual solve's bound {r_bound}",
            )
        )
    return out


def _block_claims(entry: HistoryEntry, s: Schedule) -> list[Violation]:
    """The entry's fields for people — resume points (``robots``: frozen nodes, ``xy_m`` /
    ``vertex`` / ``at_node``, ``at_s``, ``ready_s``, ``down``), ``cancelled``, ``down``,
    ``changes``, ``residual.nodes`` / ``robots`` — must be what the shift re-derives (kind
    ``claim``; numbers within :func:`~beamroute.verify.claims.claim_tol`); a field left out is
    not checked."""
    block = entry.data
    real = replan_block(s)
    stated = {k: block[k] for k in DERIVED if k in block}
    res = block.get("residual")
    if isinstance(res, dict):
        stated.update({f"residual.{k}": res[k] for k in ("nodes", "robots") if k in res})
    out = []
    for key, value in stated.items():
        want = real["residual"][key.split(".")[1]] if key.startswith("residual.") else real[key]
        if not _same(value, want):
            where, value, want = _first_difference(key, value, want)
            said = "is missing" if value is _ABSENT else f"is {json.dumps(value)[:80]}"
            has = "has none" if want is _ABSENT else f"has {json.dumps(want)[:80]}"
            out.append(
                Violation(
                    "claim",
                    f"{entry.where}{where} {said} but the re-plan re-derived from the plan before and the events {has}",
                )
            )
    return out


def _first_difference(where: str, a: Any, b: Any) -> tuple[str, Any, Any]:
    """The path (``robots[0].energy_wh``) and the two values of the first place where ``a`` and
    ``b`` differ (:func:`_same`), descending through lists of the same length and objects
    (a field only one of them has: :data:`_ABSENT` on the other side)."""
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            if not _same(x, y):
                return _first_difference(f"{where}[{i}]", x, y)
    if isinstance(a, dict) and isinstance(b, dict):
        for k in [*b, *(k for k in a if k not in b)]:
            x, y = a.get(k, _ABSENT), b.get(k, _ABSENT)
            if x is _ABSENT or y is _ABSENT or not _same(x, y):
                return _first_difference(f"{where}.{k}", x, y)
    return where, a, b


#: a field one side of :func:`_first_difference` does not have
_ABSENT = object()


def _same(a: Any, b: Any) -> bool:
    """``a`` and ``b`` are the same JSON value, numbers within :func:`claim_tol`."""
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None or isinstance(a, str):
        return type(a) is type(b) and a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isfinite(a) and abs(a - b) <= claim_tol(b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return False
