"""Files of operations (``docs/formats.md``, "Events" and "Re-planned solutions"): the events
file ``beamroute.events/1`` and the solution file of a re-plan.

A re-planned solution is a solution file (``beamroute.solution/1``) whose ``instance`` is every
task so far and whose extra ``replan`` object says how it came about: the time, the events,
the ``previous`` solution (the whole document, itself possibly a re-plan), and — for people —
the frozen prefixes, resume points, cancelled tasks, robots down, the changes and the residual
solve. :func:`schedule_from_dict` rebuilds the :class:`~beamroute.operations.Schedule` from the
previous solution and the events alone (what a reader trusts), :func:`check_solution_dict`
validates the whole chain.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

from .._version import __version__
from ..instance import InstanceError
from ..objective import Objective, lateness
from ..operations import Schedule, changes, events_from_dict, events_to_dict, from_plan
from ..operations.events import Event, EventError, apply_to_instance, group_by_time
from ..operations.replan import check_replan, residual_plan, shift_status, solved_instance, stitch
from ..operations.served import evaluate_served
from ..plan import Plan, Violation, collisions
from ..solvers.result import Result, Status, Termination, relative_gap
from .atomic import atomic_write_text
from .instance_json import instance_from_dict, instance_to_dict, parse_json, read_text_file
from .json_numbers import MAX_REPLAN_CHAIN
from .solution_json import (
    SOLUTION_FORMAT,
    Solution,
    _finite,
    claim_tol,
    objective_claims,
    objective_from_dict,
    plan_from_routes_json,
    rate_claims,
    routes_to_json,
    solution_from_dict,
    solution_to_dict,
    solution_violations,
)

__all__ = ["read_events", "schedule_to_dict", "write_schedule", "schedule_from_dict", "check_solution_dict",
           "chain_room", "replan_claim_violations", "file_violations"]


def read_events(path: str | Path) -> tuple[Event, ...]:
    """Read an events file (``beamroute.events/1``), in time order.

    Raises:
        EventError: a malformed file (the field named).
    """
    try:
        data = parse_json(read_text_file(path, "events file (beamroute.events/1)"))
    except InstanceError as exc:
        raise EventError("file", str(exc).split(": ", 1)[-1]) from None
    return events_from_dict(data)


def _r(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), 9)


def schedule_to_dict(schedule: Schedule, known: dict[int, dict[str, Any]] | None = None) -> dict[str, Any]:
    """The solution document of ``schedule``; a re-planned one embeds its previous solution.
    ``known`` maps ``id(s)`` of schedules read from files to their documents, embedded as read."""
    known = known or {}
    if id(schedule) in known:
        return known[id(schedule)]
    step = schedule.step
    if step is None:
        if schedule.result is not None:
            return solution_to_dict(schedule.instance, schedule.result)
        res = Result(status=Status.FEASIBLE, termination=Termination.ITERATION_LIMIT, scheme=schedule.scheme, solver="",
                     plan=schedule.plan, objective=schedule.objective_value, objective_spec=schedule.objective)
        return solution_to_dict(schedule.instance, res)
    prev = schedule_to_dict(step.previous, known)
    inst, plan = schedule.instance, schedule.plan
    ev = evaluate_served(inst, plan)
    r = step.result
    status, bound = shift_status(schedule)  # the shift's claims: optimal only with a shift bound that shows it
    obj = schedule.objective_value
    gap = relative_gap(obj, bound)
    out: dict[str, Any] = {
        "format": SOLUTION_FORMAT, "scheme": schedule.scheme, "solver": r.solver, "solver_version": r.solver_version,
        "beamroute_version": __version__,
        "status": status.value, "objective_name": schedule.objective.kind,
        "objective_s": _r(obj), "bound_s": _r(bound), "gap": None if gap is None else round(gap, 9),
        "runtime_s": round(step.runtime, 6), "build_time_s": round(r.build_time, 6),
        "message": f"re-plan at {step.at:g} s: {r.message}".strip(),
        "routes": routes_to_json(plan), "travel_time_s": _r(schedule.travel_time), "makespan_s": _r(schedule.makespan),
        "collisions": [{"nodes": list(c.nodes), "robots": list(c.robots), "overlap_s": round(c.overlap, 9)}
                       for c in ev.collisions],
    }
    if ev.rate_bps is not None and ev.overall_mbps is not None:
        out["rate"] = {"overall_mbps": round(ev.overall_mbps, 6), "per_node_mbps": [
            None if not math.isfinite(v) else round(float(v) / 1e6, 6) for v in ev.rate_bps],
            "interference": ev.interference}
    if inst.late_weight is not None:  # soft windows (issue 16): seconds late per late node
        late = lateness(inst, plan)
        out["lateness"] = [{"node": int(v) + 1, "late_s": _r(late[v])} for v in range(inst.n) if late[v] > 1e-9]
    if schedule.objective.kind == "weighted":  # as solution_to_dict: the weights objective_s is checked with
        out["objective_weights"] = list(schedule.objective.weights)
    if schedule.objective.kind == "rate_aware":  # issue 17: λ and the weights' mode, checked by the validator
        out["objective_spec"] = schedule.objective.to_dict()
    out["replan"] = _replan_block(schedule, prev)
    out["instance"] = instance_to_dict(inst)
    return out


def _replan_block(schedule: Schedule, prev: dict[str, Any]) -> dict[str, Any]:
    step = schedule.step
    assert step is not None
    res = step.residual
    resumes = []
    for rs in res.resumes:
        d: dict[str, Any] = {"robot": rs.robot + 1, "frozen": list(rs.frozen), "xy_m": [_r(v) for v in rs.stop.xy],
                             "at_s": _r(rs.stop.arrive), "ready_s": _r(rs.stop.leave)}
        if rs.stop.vertex is not None:
            d["vertex"] = rs.stop.vertex
        if rs.stop.place is not None:  # travel matrix: the node it resumes at (0: the depot)
            d["at_node"] = rs.stop.place
        if rs.robot in res.down:
            d["down"] = True
        resumes.append(d)
    return {
        "at_s": step.at,
        "events": events_to_dict(step.events)["events"],
        "weights": list(schedule.objective.weights),
        "robots": resumes,
        "cancelled": sorted(schedule.cancelled),
        "down": sorted(k + 1 for k in schedule.down),
        "changes": [{k: v for k, v in c.__dict__.items() if v is not None} for c in changes(schedule)],
        "residual": {"nodes": res.instance.n, "robots": res.instance.robots, "status": step.result.status.value,
                     "objective_s": _r(step.result.objective), "bound_s": _r(step.result.bound),
                     "runtime_s": round(step.result.runtime, 6)},
        "previous": prev,
    }


def write_schedule(path: str | Path, schedule: Schedule, known: dict[int, dict[str, Any]] | None = None) -> Path:
    """Write ``schedule``'s solution file atomically (``known``: as in :func:`schedule_to_dict`)."""
    return atomic_write_text(path, json.dumps(schedule_to_dict(schedule, known), indent=1) + "\n")


def _objective(data: dict[str, Any], where: str = "") -> Objective:
    """The document's objective: ``objective_spec`` when it has one (``rate_aware``, issue 17),
    else ``objective_name`` with the weights of ``objective_weights`` or ``replan.weights``."""
    kind = data.get("objective_name", "travel_time")
    if "objective_spec" in data:
        try:
            spec = objective_from_dict(data["objective_spec"])
        except InstanceError as exc:
            raise InstanceError(f"{where}objective_spec", str(exc).split(": ", 1)[-1]) from None
        if spec.kind != kind:
            raise InstanceError(f"{where}objective_spec", f"kind {spec.kind!r} does not match objective_name {kind!r}")
        return spec
    weights = data.get("objective_weights") or (data.get("replan") or {}).get("weights", (1.0, 0.0))
    try:
        return Objective(kind, tuple(weights))
    except (TypeError, ValueError) as exc:
        raise InstanceError(f"{where}objective_name", str(exc)) from None


def _plan_of(data: dict[str, Any], where: str) -> Plan:
    if not data.get("routes"):
        raise InstanceError(f"{where}routes", "a solution to re-plan needs routes (a plan)")
    try:
        return plan_from_routes_json(data["routes"])
    except ValueError as exc:
        raise InstanceError(f"{where}routes", str(exc).split(": ", 1)[-1]) from None


def _events_of(block: dict[str, Any], where: str) -> tuple[Event, ...]:
    try:
        return events_from_dict({"format": "beamroute.events/1", "events": block.get("events")})
    except EventError as exc:
        raise InstanceError(f"{where}replan.{exc.field}", str(exc).split(": ", 1)[-1]) from None


#: schedules rebuilt from documents while one check runs (:func:`_one_check`), by ``id`` of the
#: document (kept with it, so an ``id`` is never mistaken for a later object's): checking a chain
#: of k re-plans rebuilds each level once, not once per level above it (k² residual problems).
#: It is emptied when the outermost check ends, so a document changed afterwards is rebuilt.
_SCHEDULES: dict[int, tuple[dict[str, Any], Schedule]] = {}
_CHECKS = [0]  # checks running (nested calls share one cache)


@contextmanager
def _one_check() -> Iterator[None]:
    """The scope of one check: schedules rebuilt inside it are reused until it ends."""
    _CHECKS[0] += 1
    try:
        yield
    finally:
        _CHECKS[0] -= 1
        if _CHECKS[0] == 0:
            _SCHEDULES.clear()


def chain_room(schedule: Schedule, events: Sequence[Event]) -> str | None:
    """Why re-planning ``schedule`` after ``events`` would write a file ``validate`` cannot read
    (a chain of more than :data:`~beamroute.formats.json_numbers.MAX_REPLAN_CHAIN` re-plans), or
    ``None``."""
    depth, s = 0, schedule
    while s.step is not None:
        depth, s = depth + 1, s.step.previous
    more = len(group_by_time(events))
    if depth + more <= MAX_REPLAN_CHAIN:
        return None
    return (f"the re-planned file would chain {depth + more} re-plans ({depth} already); a re-planned file holds at "
            f"most {MAX_REPLAN_CHAIN} (each embeds the one before, docs/formats.md)")


def schedule_from_dict(data: Any, where: str = "") -> Schedule:
    """The :class:`Schedule` of a solution document. A re-plan is rebuilt from its previous
    solution and its events (the resume points and frozen prefixes are re-derived, not read);
    its routes are taken as written (:func:`check_solution_dict` validates them).

    Raises:
        InstanceError: a malformed document (the field named, ``replan.previous.…`` inside).
    """
    hit = _SCHEDULES.get(id(data))
    if hit is not None and hit[0] is data:
        return hit[1]
    with _one_check():
        schedule = _schedule_from_dict(data, where)
        if _CHECKS[0] > 1:  # inside a check: the document does not change until it ends
            _SCHEDULES[id(data)] = (data, schedule)
    return schedule


def _schedule_from_dict(data: Any, where: str) -> Schedule:
    if not isinstance(data, dict) or data.get("format") != SOLUTION_FORMAT:
        raise InstanceError(f"{where}format", f"expected a solution file ({SOLUTION_FORMAT!r})")
    plan = _plan_of(data, where)
    scheme = data.get("scheme", "ca")
    if scheme not in ("ca", "cua"):
        raise InstanceError(f"{where}scheme", f"unknown scheme {scheme!r}; use 'ca' or 'cua'")
    block = data.get("replan")
    if block is None:
        if "instance" not in data:
            raise InstanceError(f"{where}instance", "a solution file must embed its instance under 'instance'")
        return from_plan(instance_from_dict(data["instance"]), plan, scheme, _objective(data, where))
    if not isinstance(block, dict) or "previous" not in block or "at_s" not in block:
        raise InstanceError(f"{where}replan", "needs 'at_s', 'events' and 'previous'")
    prev = schedule_from_dict(block["previous"], f"{where}replan.previous.")
    events = _events_of(block, where)
    at = _at_of(block, where)
    try:
        res, sub = residual_plan(prev, at, events, plan)
    except (EventError, ValueError) as exc:
        raise InstanceError(f"{where}replan", str(exc)) from None
    result = Result(status=Status.FEASIBLE, termination=Termination.ITERATION_LIMIT, scheme=scheme,
                    solver=str(data.get("solver", "")), plan=sub)
    return stitch(prev, res, events, result, float(data.get("runtime_s", 0.0)))


def _at_of(block: dict[str, Any], where: str) -> float:
    """The block's ``at_s``: a finite JSON number of seconds."""
    at = block.get("at_s")
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at):
        raise InstanceError(f"{where}replan.at_s", f"expected the re-plan time in seconds, got {at!r:.40}")
    return float(at)


def _chain_violations(data: dict[str, Any], prev_data: dict[str, Any], prev: Schedule, at: float,
                      events: tuple[Event, ...]) -> list[Violation]:
    """What makes a re-plan step inconsistent with its chain (kind ``events``): an event at
    another time than the block's ``at_s`` (a re-plan applies the events at its time), a re-plan
    before the previous one (the past is frozen, as ``beamroute replan`` refuses), and a scheme
    other than the previous plan's (a re-plan keeps it: a CA plan re-planned as CUA would have
    its collisions unchecked)."""
    out = [Violation("events", f"replan.events[{k}] is at {e.at:g} s but the re-plan is at {at:g} s; every event "
                               "of a re-plan is at its at_s") for k, e in enumerate(events) if e.at != at]
    if prev.step is not None and at < prev.step.at:
        out.append(Violation("events", f"the re-plan at {at:g} s is before the previous re-plan at {prev.step.at:g} s;"
                                       " events cannot change the past"))
    scheme, prev_scheme = data.get("scheme", "ca"), prev_data.get("scheme", "ca")
    if scheme != prev_scheme:
        out.append(Violation("events", f"the file states scheme {scheme!r} but the plan it re-plans is "
                                       f"{prev_scheme!r}; a re-plan keeps the plan's scheme"))
    return out


def check_solution_dict(data: dict[str, Any], scheme: str | None = None) -> list[Violation]:
    """Every violation of a solution document: a plan from scratch by
    :func:`~beamroute.formats.solution_json.solution_violations` (the validator and the claims); a
    re-plan by :func:`~beamroute.operations.check_replan` against its previous solution (checked
    the same way, down the chain) and its ``instance`` must be the previous one with the events'
    tasks and windows (its stated numbers: :func:`replan_claim_violations`)."""
    with _one_check():  # one cache of rebuilt schedules for the whole chain
        block = data.get("replan")
        plan = _plan_of(data, "")
        as_scheme = scheme or data.get("scheme", "ca")
        if block is None:  # a plan from scratch: the validator and its stated numbers (claims)
            return solution_violations(solution_from_dict(data), as_scheme)
        if not isinstance(block, dict) or not isinstance(block.get("previous"), dict):
            raise InstanceError("replan", "needs 'at_s', 'events' and 'previous' (the solution re-planned)")
        out = [Violation(v.kind, f"previous plan: {v.message}") for v in _document_violations(block["previous"])]
        if out:  # the chain below is broken: this re-plan cannot be re-derived from it
            return out
        prev = schedule_from_dict(block["previous"], "replan.previous.")
        events = _events_of(block, "")
        at = _at_of(block, "")
        out += _chain_violations(data, block["previous"], prev, at, events)
        if out:
            return out
        try:
            out += check_replan(prev, at, events, plan, as_scheme)
            full = apply_to_instance(prev.instance, events)
        except (EventError, ValueError) as exc:
            return out + [Violation("events", str(exc))]
        if instance_to_dict(full) != data.get("instance"):
            out.append(Violation("instance", "the embedded instance is not the previous one with the events applied"))
        return out



def _document_violations(data: Any) -> list[Violation]:
    """Everything wrong with a solution document (:func:`file_violations` of it): a previous
    solution down a chain is judged like a file of its own — plan and stated numbers."""
    return file_violations(solution_from_dict(data))


def replan_claim_violations(data: dict[str, Any], schedule: Schedule | None = None,
                            sol: Solution | None = None) -> list[Violation]:
    """Every stated number of a re-planned solution document its shift does not bear out (kind
    ``claim``), judged as a plan from scratch is
    (:func:`~beamroute.formats.solution_json.objective_claims`, ``rate_claims``) but against the
    whole shift: ``objective_s`` is its objective (:attr:`Schedule.objective_value`:
    :meth:`Objective.value` of the stitched plan with the distance really driven, so every kind,
    ``rate_aware``'s interference and soft windows' lateness included); ``bound_s`` not above
    it, ``gap`` the one of that objective and bound, ``optimal`` only with a gap of at most
    ``OPTIMAL_GAP``, a status with a plan; ``travel_time_s`` and ``makespan_s`` the shift's,
    ``collisions`` the stitched plan's pairs, ``lateness`` its late nodes, ``rate`` one rate per
    served node with their mean; each within :func:`~beamroute.formats.solution_json.claim_tol`.
    ``schedule``: the document's :func:`schedule_from_dict`, ``sol`` its
    :func:`~beamroute.formats.solution_json.solution_from_dict`, if already built."""
    s = schedule if schedule is not None else schedule_from_dict(data)
    sol = sol if sol is not None else solution_from_dict(data)
    out: list[Violation] = []
    stated_obj = _objective(data)  # what the file says it is judged by
    if stated_obj != s.objective:
        out.append(Violation("claim", f"the file states objective {stated_obj} but the plan it re-plans was made for "
                                      f"{s.objective}; a re-plan keeps the plan's objective"))
    real_obj = stated_obj.value(s.instance, s.plan, travel_time=s.travel_time, makespan=s.makespan)
    out += objective_claims(sol.status, sol.objective, sol.bound, sol.gap, real_obj, f"the shift's {stated_obj}")
    for key, stated, real, what in (("travel_time_s", sol.travel_time, s.travel_time, "the shift's travel time"),
                                    ("makespan_s", sol.makespan, s.makespan, "the shift's last return")):
        if stated is not None and abs(stated - real) > claim_tol(real):
            out.append(Violation("claim", f"{key} is {stated:.9g} but {what} is {real:.9g}"))
    if sol.collision_pairs is not None:
        got = sorted(c.nodes for c in collisions(s.instance, s.plan))
        if list(sol.collision_pairs) != got:
            out.append(Violation("claim", f"collisions lists {len(sol.collision_pairs)} collision(s) but the plan has "
                                          f"{len(got)}"))
    out += _lateness_claims(data, s)
    return out + _block_claims(data, s) + _residual_claims(data, s, sol, [v.message for v in out]) + rate_claims(sol)


def _residual_claims(data: dict[str, Any], s: Schedule, sol: Solution, said: list[str]) -> list[Violation]:
    """``replan.residual``'s status, objective and bound (the residual solve's), judged as a
    plan's (:func:`~beamroute.formats.solution_json.objective_claims`) against the residual part of
    the file's plan on the re-derived residual problem; and the shift's ``status`` and
    ``bound_s`` must be what :func:`~beamroute.operations.replan.shift_status` makes of them
    (``optimal`` only when the residual solve is, the shift bound from the residual one) —
    unless ``said`` (the messages so far) already faults the status or the bound."""
    res, step = data["replan"].get("residual"), s.step
    if not isinstance(res, dict) or step is None or step.result.plan is None:
        return []
    where = "replan.residual."
    try:
        status = Status(res.get("status", "feasible"))
    except (TypeError, ValueError):
        raise InstanceError(f"{where}status", f"unknown status {str(res.get('status'))[:40]!r}") from None
    obj, bound = (None if res.get(k) is None else _finite(res[k], f"{where}{k}") for k in ("objective_s", "bound_s"))
    real = s.objective.value(solved_instance(step.residual, s.objective), step.result.plan)
    out = [Violation("claim", f"{where}{v.message}")
           for v in objective_claims(status, obj, bound, None, real, "the residual plan's objective")]
    shift = replace(s, step=replace(step, result=replace(step.result, status=status, bound=bound)))
    real_status, real_bound = shift_status(shift)
    if sol.status is Status.OPTIMAL and real_status is not Status.OPTIMAL and not any("'optimal'" in m for m in said):
        out.append(Violation("claim", f"status 'optimal' but the residual solve is {status.value!r} with bound "
                                      f"{bound}: the shift's status is {real_status.value!r}"))
    if sol.bound is not None and not any(m.startswith("bound_s") for m in said) and (
            real_bound is None or sol.bound > real_bound + claim_tol(real_bound)):
        out.append(Violation("claim", f"bound_s {sol.bound:.9g} is above the shift bound {real_bound} made of the "
                                      f"residual solve's bound {bound}"))
    return out


#: The fields of a ``replan`` block re-derived from ``previous`` and ``events`` (and the plan);
#: ``residual``'s status, objective, bound and runtime are the solve's and are not re-derived.
DERIVED = ("weights", "robots", "cancelled", "down", "changes")


def _block_claims(data: dict[str, Any], s: Schedule) -> list[Violation]:
    """The ``replan`` block's fields for people — resume points (``robots``: frozen nodes,
    ``xy_m`` / ``vertex`` / ``at_node``, ``at_s``, ``ready_s``, ``down``), ``cancelled``,
    ``down``, ``changes``, ``residual.nodes`` / ``robots`` — must be what the shift re-derives
    (kind ``claim``; numbers within :func:`claim_tol`); a field left out is not checked."""
    block = data["replan"]
    real = _replan_block(s, {})
    stated = {k: block[k] for k in DERIVED if k in block}
    res = block.get("residual")
    if isinstance(res, dict):
        stated.update({f"residual.{k}": res[k] for k in ("nodes", "robots") if k in res})
    out = []
    for key, value in stated.items():
        want = real["residual"][key.split(".")[1]] if key.startswith("residual.") else real[key]
        if not _same(value, want):
            out.append(Violation("claim", f"replan.{key} is {json.dumps(value)[:80]} but the re-plan re-derived "
                                          f"from previous and events has {json.dumps(want)[:80]}"))
    return out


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


def _lateness_claims(data: dict[str, Any], s: Schedule) -> list[Violation]:
    """The ``lateness`` list of a re-planned file with soft windows: exactly the shift's late nodes."""
    if s.instance.late_weight is None or not isinstance(data.get("lateness"), list):
        return []
    late = lateness(s.instance, s.plan)
    real_late = {v + 1: float(late[v]) for v in range(s.instance.n) if late[v] > 1e-9}
    try:
        stated_late = {int(d["node"]): float(d["late_s"]) for d in data["lateness"]}
    except (TypeError, KeyError, ValueError):
        stated_late = {}
    if set(stated_late) != set(real_late) or any(abs(stated_late[v] - x) > claim_tol(x) for v, x in real_late.items()):
        shown = ", ".join(f"node {v} {x:.3f} s" for v, x in real_late.items())
        return [Violation("claim", f"lateness lists {len(stated_late)} late task(s) but the plan has "
                                   f"{len(real_late)} ({shown})")]
    return []


def file_violations(sol: Solution, scheme: str | None = None) -> list[Violation]:
    """Everything wrong with a solution file: a re-planned one (it has ``replan``) by
    :func:`check_solution_dict` and :func:`replan_claim_violations`, any other by
    :func:`~beamroute.formats.solution_json.solution_violations`.

    Raises:
        InstanceError: a malformed re-plan chain (the field named).
    """
    with _one_check():  # one cache of rebuilt schedules for the whole chain
        if sol.data.get("replan") is None:
            return solution_violations(sol, scheme)
        out = check_solution_dict(sol.data, scheme or sol.scheme)
        if out:
            return out
        return replan_claim_violations(sol.data, sol=sol)
