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
from pathlib import Path
from typing import Any

from ..instance import InstanceError
from ..objective import Objective
from ..operations import Schedule, changes, events_from_dict, events_to_dict, from_plan
from ..operations.events import Event, EventError, apply_to_instance
from ..operations.replan import check_replan, residual_plan, stitch
from ..operations.served import evaluate_served
from ..plan import Plan, Violation, validate
from ..solvers.result import Result, Status, Termination
from .atomic import atomic_write_text
from .instance_json import instance_from_dict, instance_to_dict, parse_json, read_text_file
from .solution_json import SOLUTION_FORMAT, plan_from_routes_json, routes_to_json, solution_to_dict

__all__ = ["read_events", "schedule_to_dict", "write_schedule", "schedule_from_dict", "check_solution_dict"]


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
    out: dict[str, Any] = {
        "format": SOLUTION_FORMAT, "scheme": schedule.scheme, "solver": r.solver, "solver_version": r.solver_version,
        "status": r.status.value, "objective_name": schedule.objective.kind,
        "objective_s": _r(schedule.objective_value), "bound_s": None, "gap": None,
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


def _objective(data: dict[str, Any]) -> Objective:
    kind = data.get("objective_name", "travel_time")
    weights = (data.get("replan") or {}).get("weights", (1.0, 0.0))
    try:
        return Objective(kind, tuple(weights))
    except ValueError as exc:
        raise InstanceError("objective_name", str(exc)) from None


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


def schedule_from_dict(data: Any, where: str = "") -> Schedule:
    """The :class:`Schedule` of a solution document. A re-plan is rebuilt from its previous
    solution and its events (the resume points and frozen prefixes are re-derived, not read);
    its routes are taken as written (:func:`check_solution_dict` validates them).

    Raises:
        InstanceError: a malformed document (the field named, ``replan.previous.…`` inside).
    """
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
        return from_plan(instance_from_dict(data["instance"]), plan, scheme, _objective(data))
    if not isinstance(block, dict) or "previous" not in block or "at_s" not in block:
        raise InstanceError(f"{where}replan", "needs 'at_s', 'events' and 'previous'")
    prev = schedule_from_dict(block["previous"], f"{where}replan.previous.")
    events = _events_of(block, where)
    at = block["at_s"]
    if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at):
        raise InstanceError(f"{where}replan.at_s", "expected the re-plan time in seconds")
    try:
        res, sub = residual_plan(prev, float(at), events, plan)
    except (EventError, ValueError) as exc:
        raise InstanceError(f"{where}replan", str(exc)) from None
    result = Result(status=Status.FEASIBLE, termination=Termination.ITERATION_LIMIT, scheme=scheme,
                    solver=str(data.get("solver", "")), plan=sub)
    return stitch(prev, res, events, result, float(data.get("runtime_s", 0.0)))


def check_solution_dict(data: dict[str, Any], scheme: str | None = None) -> list[Violation]:
    """Every violation of a solution document: a plan from scratch by
    :func:`~beamroute.plan.validate`; a re-plan by :func:`~beamroute.operations.check_replan`
    against its previous solution (checked the same way, down the chain) and its ``instance``
    must be the previous one with the events' tasks and windows."""
    block = data.get("replan")
    plan = _plan_of(data, "")
    as_scheme = scheme or data.get("scheme", "ca")
    if block is None:
        return validate(instance_from_dict(data["instance"]), plan, as_scheme)
    if not isinstance(block, dict) or not isinstance(block.get("previous"), dict):
        raise InstanceError("replan", "needs 'at_s', 'events' and 'previous' (the solution re-planned)")
    out = [Violation(v.kind, f"previous plan: {v.message}") for v in check_solution_dict(block["previous"])]
    if out:  # the chain below is broken: this re-plan cannot be re-derived from it
        return out
    prev = schedule_from_dict(block["previous"], "replan.previous.")
    events = _events_of(block, "")
    try:
        out += check_replan(prev, float(block["at_s"]), events, plan, as_scheme)
        full = apply_to_instance(prev.instance, events)
    except (EventError, ValueError) as exc:
        return out + [Violation("events", str(exc))]
    if instance_to_dict(full) != data.get("instance"):
        out.append(Violation("instance", "the embedded instance is not the previous one with the events applied"))
    return out

