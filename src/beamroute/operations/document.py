"""A :class:`~beamroute.operations.replan.Schedule` as a solution document and back
(``docs/formats.md``, "Re-planned solutions").

:func:`schedule_to_dict` writes a re-planned schedule in the flat form of
:mod:`beamroute.formats.history` (``beamroute.solution/2``: the plan from scratch once under
``original``, one ``history`` entry per re-plan); :func:`schedule_from_dict` rebuilds the
schedule from the original plan and the events alone (the resume points and frozen prefixes
are re-derived, not read; the routes are taken as written — :mod:`beamroute.verify.replan`
judges them), one residual problem per re-plan.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .._version import __version__
from ..formats.atomic import atomic_write_text
from ..formats.history import SOLUTION_FORMAT_2, HistoryEntry, history_of, is_replanned, original_of
from ..formats.instance_json import instance_from_dict, instance_to_dict, parse_json, read_text_file
from ..formats.nested import flat_document
from ..formats.solution_json import collision_to_dict, objective_from_dict, route_names, solution_to_dict
from ..formats.solution_routes import routes_from_json, routes_to_json
from ..instance import InstanceError
from ..objective import Objective, lateness
from ..solvers.result import Result, Status, Termination, relative_gap
from .events import Event, EventError, events_from_dict, events_to_dict
from .replan import Schedule, changes, from_plan, residual_plan, shift_status, stitch
from .residual import Residual
from .served import evaluate_served

__all__ = [
    "read_events",
    "schedule_to_dict",
    "write_schedule",
    "schedule_from_dict",
    "replan_block",
    "entry_events",
    "objective_of",
    "replay",
]


def read_events(path: str | Path) -> tuple[Event, ...]:
    """Read an events file (``beamroute.events/1``), in time order.

    Raises:
        InstanceError: a file that cannot be read or is not JSON (the reader's words).
        EventError: a malformed events document (the field named).
    """
    return events_from_dict(parse_json(read_text_file(path, "events file (beamroute.events/1)")))


def _r(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), 9)


def _chain(schedule: Schedule) -> list[Schedule]:
    """The schedules from the plan made from scratch to ``schedule``, in order."""
    out = [schedule]
    while (step := out[-1].step) is not None:
        out.append(step.previous)
    return out[::-1]


def schedule_to_dict(schedule: Schedule, base: dict[str, Any] | None = None) -> dict[str, Any]:
    """The solution document of ``schedule``: a plan from scratch as a plain solution file, a
    re-planned one as ``beamroute.solution/2`` (the shift at the top, ``original``, ``history``).

    ``base`` is the document ``schedule``'s chain was read from (a plain or re-planned solution
    document), when ``schedule`` re-plans it further: its original plan and its history entries
    are kept as written, and only the re-plans after them are added.
    """
    chain = _chain(schedule)
    if base is not None:
        base = flat_document(base)
    known = [] if base is None or not is_replanned(base) else list(base["history"])
    if base is not None and len(known) > len(chain) - 1:
        raise ValueError("schedule_to_dict: the base document has more re-plans than the schedule")
    if schedule.step is None:
        return base if base is not None and not known else _plain(schedule)
    original = _plain(chain[0]) if base is None else original_of(base) if known else base
    history = known + [_entry(s) for s in chain[len(known) + 1 :]]
    out = _shift(schedule)
    out.update(original=original, history=history, instance=instance_to_dict(schedule.instance))
    return out


def _plain(schedule: Schedule) -> dict[str, Any]:
    """The solution document of a plan made from scratch."""
    if schedule.result is not None:
        return solution_to_dict(schedule.instance, schedule.result)
    res = Result(
        status=Status.FEASIBLE,
        termination=Termination.ITERATION_LIMIT,
        scheme=schedule.scheme,
        solver="",
        plan=schedule.plan,
        objective=schedule.objective_value,
        objective_spec=schedule.objective,
    )
    return solution_to_dict(schedule.instance, res)


def _claims(schedule: Schedule) -> dict[str, Any]:
    """The numbers a re-planned schedule states (its shift's): engine, status, objective, bound,
    gap, runtimes, message, routes, travel time and makespan."""
    step = schedule.step
    assert step is not None
    r = step.result
    status, bound = shift_status(schedule)  # optimal only with a shift bound that shows it
    obj = schedule.objective_value
    gap = relative_gap(obj, bound)
    return {
        "solver": r.solver,
        "solver_version": r.solver_version,
        "status": status.value,
        "objective_s": _r(obj),
        "bound_s": _r(bound),
        "gap": None if gap is None else round(gap, 9),
        "runtime_s": round(step.runtime, 6),
        "build_time_s": round(r.build_time, 6),
        "message": f"re-plan at {step.at:g} s: {r.message}".strip(),
        "routes": routes_to_json(schedule.plan),
        "travel_time_s": _r(schedule.travel_time),
        "makespan_s": _r(schedule.makespan),
    }


def _entry(schedule: Schedule) -> dict[str, Any]:
    """The ``history`` entry of the re-plan that made ``schedule``."""
    step = schedule.step
    assert step is not None
    return {
        "at_s": step.at,
        "events": events_to_dict(step.events)["events"],
        **_claims(schedule),
        **replan_block(schedule),
    }


def _shift(schedule: Schedule) -> dict[str, Any]:
    """The top level of a re-planned document: the shift as it stands."""
    inst, plan = schedule.instance, schedule.plan
    ev = evaluate_served(inst, plan)
    out: dict[str, Any] = {
        "format": SOLUTION_FORMAT_2,
        "scheme": schedule.scheme,
        "beamroute_version": __version__,
        "objective_name": schedule.objective.kind,
        **_claims(schedule),
        **route_names(inst, plan),
        "collisions": [collision_to_dict(c) for c in ev.collisions],
    }
    if ev.rate_bps is not None and ev.overall_mbps is not None:
        out["rate"] = {
            "overall_mbps": round(ev.overall_mbps, 6),
            "per_node_mbps": [None if not math.isfinite(v) else round(float(v) / 1e6, 6) for v in ev.rate_bps],
            "interference": ev.interference,
        }
    if inst.penalty is not None:  # optional tasks: those the shift leaves out
        out["dropped"] = list(schedule.dropped)
    if inst.late_weight is not None:  # soft windows: seconds late per late node
        late = lateness(inst, plan)
        out["lateness"] = [{"node": int(v) + 1, "late_s": _r(late[v])} for v in range(inst.n) if late[v] > 1e-9]
    if schedule.objective.kind == "weighted":  # as solution_to_dict: the weights objective_s is checked with
        out["objective_weights"] = list(schedule.objective.weights)
    if schedule.objective.kind == "rate_aware":  # λ and the weights' mode, checked by the validator
        out["objective_spec"] = schedule.objective.to_dict()
    return out


def replan_block(schedule: Schedule) -> dict[str, Any]:
    """The fields of a ``history`` entry for people, re-derived from the schedule: the weights,
    each robot's resume point (``robots``), ``cancelled``, ``down``, ``changes`` and the
    ``residual`` solve."""
    step = schedule.step
    assert step is not None
    res = step.residual
    return {
        "weights": list(schedule.objective.weights),
        "robots": _resumes(res),
        "cancelled": sorted(schedule.cancelled),
        "down": sorted(k + 1 for k in schedule.down),
        "changes": [{k: v for k, v in c.__dict__.items() if v is not None} for c in changes(schedule)],
        "residual": {
            "nodes": res.instance.n,
            "robots": res.instance.robots,
            "status": step.result.status.value,
            "objective_s": _r(step.result.objective),
            "bound_s": _r(step.result.bound),
            "runtime_s": round(step.result.runtime, 6),
        },
    }


def _resumes(res: Residual) -> list[dict[str, Any]]:
    out = []
    for rs in res.resumes:
        d: dict[str, Any] = {
            "robot": rs.robot + 1,
            "frozen": list(rs.frozen),
            "xy_m": [_r(v) for v in rs.stop.xy],
            "at_s": _r(rs.stop.arrive),
            "ready_s": _r(rs.stop.leave),
        }
        if rs.stop.vertex is not None:
            d["vertex"] = rs.stop.vertex
        if rs.stop.place is not None:  # travel matrix: the node it resumes at (0: the depot)
            d["at_node"] = rs.stop.place
        if math.isfinite(rs.energy_wh):  # batteries: its energy when ready
            d["energy_wh"] = _r(rs.energy_wh)
        if rs.carries_charge is not None:  # charging at the re-plan: the charge is kept
            d["charging"] = res.full.chargers[rs.carries_charge].name
        if rs.robot in res.down:
            d["down"] = True
        out.append(d)
    return out


def write_schedule(path: str | Path, schedule: Schedule, base: dict[str, Any] | None = None) -> Path:
    """Write ``schedule``'s solution file atomically (``base``: as in :func:`schedule_to_dict`)."""
    return atomic_write_text(path, json.dumps(schedule_to_dict(schedule, base), indent=1) + "\n")


def objective_of(data: dict[str, Any], where: str = "") -> Objective:
    """The objective a solution document states: ``objective_spec`` when it has one
    (``rate_aware``), else ``objective_name`` with the weights of ``objective_weights`` (or, in
    a history entry, ``weights``).

    Raises:
        InstanceError: a spec or weights that are not an objective (the field named).
    """
    kind = data.get("objective_name", "travel_time")
    if "objective_spec" in data:
        spec = objective_from_dict(data["objective_spec"])
        if spec.kind != kind:
            raise InstanceError(f"{where}objective_spec", f"kind {spec.kind!r} does not match objective_name {kind!r}")
        return spec
    weights: Any = data.get("objective_weights") or data.get("weights") or (1.0, 0.0)
    try:
        return Objective(kind, tuple(weights))
    except (TypeError, ValueError) as exc:
        raise InstanceError(f"{where}objective_name", str(exc)) from None


def entry_events(entry: HistoryEntry) -> tuple[Event, ...]:
    """The events of a history entry.

    Raises:
        InstanceError: a malformed event (the field named under the entry: ``history[1].events[0].robot``).
    """
    try:
        return events_from_dict({"format": "beamroute.events/1", "events": entry.events})
    except EventError as exc:
        raise InstanceError(f"{entry.where}{exc.field}", f"malformed event ({exc})") from None


#: what :func:`replay` calls after each re-plan is rebuilt: the entry, the schedule before, the
#: residual problem, and the schedule after
OnStep = Callable[[HistoryEntry, Schedule, Residual, Schedule], None]


def replay(data: dict[str, Any], on_step: OnStep | None = None) -> Schedule:
    """The :class:`Schedule` of a flat solution document, rebuilt entry by entry: the original
    plan, then each re-plan's residual problem from the schedule before and its events, and its
    routes stitched in as written. One residual problem per re-plan.

    Raises:
        InstanceError: a malformed document (the field named: ``original.routes``,
            ``history[2].at_s``).
            An entry that is not a re-plan of the schedule before is refused with its first
            problem (:mod:`beamroute.verify.replan` lists every one).
    """
    scheme = data.get("scheme", "ca")
    if scheme not in ("ca", "cua"):
        raise InstanceError("scheme", f"unknown scheme {scheme!r}; use 'ca' or 'cua'")
    if not is_replanned(data):
        if not data.get("routes"):
            raise InstanceError("routes", "a solution to re-plan needs routes (a plan)")
        if "instance" not in data:
            raise InstanceError("instance", "a solution file must embed its instance under 'instance'")
        inst = instance_from_dict(data["instance"])
        plan = routes_from_json(data["routes"], chargers=inst.chargers)  # charges name their chargers
        return from_plan(inst, plan, scheme, objective_of(data))
    orig = original_of(data)
    if not orig.get("routes"):
        raise InstanceError("original.routes", "the original plan needs routes (a plan)")
    if "instance" not in orig:
        raise InstanceError("original.instance", "the original plan must embed its instance under 'instance'")
    first = instance_from_dict(orig["instance"])
    plan = routes_from_json(orig["routes"], root="original.routes", chargers=first.chargers)
    s = from_plan(first, plan, scheme, objective_of(data))
    for entry in history_of(data):
        events = entry_events(entry)
        try:
            res, sub = residual_plan(s, entry.at, events, entry.plan)
        except (EventError, ValueError) as exc:
            raise InstanceError(entry.where.rstrip("."), str(exc)) from None
        result = Result(
            status=Status.FEASIBLE,
            termination=Termination.ITERATION_LIMIT,
            scheme=scheme,
            solver=str(entry.data.get("solver", "")),
            plan=sub,
        )
        runtime = entry.data.get("runtime_s", 0.0)
        new = stitch(s, res, events, result, float(runtime) if isinstance(runtime, (int, float)) else 0.0)
        if on_step is not None:
            on_step(entry, s, res, new)
        s = new
    return s


def schedule_from_dict(data: Any) -> Schedule:
    """The :class:`Schedule` of a solution document (plain, flat or nested): :func:`replay` of
    its flat form.

    Raises:
        InstanceError: not a solution document, or a malformed one (the field named).
    """
    data = flat_document(data)
    if not isinstance(data, dict) or not str(data.get("format", "")).startswith("beamroute.solution/"):
        raise InstanceError("format", "expected a solution file ('beamroute.solution/1' or '/2')")
    return replay(data)
