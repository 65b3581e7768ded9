"""The solution file (SPEC §8, ``docs/formats.md``): a result, its evaluation and its instance
in one JSON document.

A solution file stands alone: it embeds its instance under ``"instance"`` (the instance
format of :mod:`beamroute.io.instance_json`), so that ``beamroute animate plan.json``,
re-evaluation and validation need nothing else.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..evaluate import Evaluation
from ..instance import Instance, InstanceError
from ..objective import lateness
from ..plan import Collision, Plan, PlanError
from ..solvers.result import Result, Status
from .atomic import atomic_write_text
from .instance_json import instance_from_dict, instance_to_dict, parse_json, read_text_file

__all__ = ["SOLUTION_FORMAT", "Solution", "solution_to_dict", "write_solution", "read_solution", "routes_to_json",
           "plan_from_routes_json", "collision_to_dict", "evaluation_to_dict"]

SOLUTION_FORMAT = "beamroute.solution/1"


@dataclass(frozen=True)
class Solution:
    """What a solution file holds: its instance, plan (``None`` without routes), the reported
    numbers, and the whole document as ``data``."""

    instance: Instance
    plan: Plan | None
    scheme: str
    solver: str
    status: Status
    objective: float | None
    bound: float | None
    gap: float | None
    runtime: float
    data: dict[str, Any]


def _round(value: float | None) -> float | None:
    return None if value is None else round(float(value), 9)


def routes_to_json(plan: Plan) -> list[dict]:
    """The ``routes`` list of the solution file: per robot its nodes, service starts, return."""
    return [
        {"robot": k + 1, "nodes": list(r), "arrival_s": [round(t, 9) for t in s], "return_s": round(ret, 9)}
        for k, (r, s, ret) in enumerate(zip(plan.routes, plan.start, plan.returns))
    ]


def plan_from_routes_json(routes: Any) -> Plan:
    """The plan of a solution file's ``routes`` list.

    Raises:
        PlanError: ``routes`` is not a list of objects with ``nodes``, ``arrival_s``, ``return_s``.
    """
    if not isinstance(routes, list):
        raise PlanError("solution field 'routes': expected a list of route objects")
    rs, ss, rets = [], [], []
    for k, r in enumerate(routes):
        try:
            rs.append([int(v) for v in r["nodes"]])
            ss.append([float(t) for t in r["arrival_s"]])
            rets.append(float(r["return_s"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanError(f"solution field 'routes[{k}]': needs 'nodes', 'arrival_s' and 'return_s' "
                            f"({exc})") from None
    return Plan(tuple(map(tuple, rs)), tuple(map(tuple, ss)), tuple(rets))


def collision_to_dict(collision: Collision) -> dict:
    """One entry of the solution file's ``collisions`` list."""
    return {"nodes": list(collision.nodes), "robots": list(collision.robots), "overlap_s": round(collision.overlap, 9)}


def evaluation_to_dict(evaluation: Evaluation) -> dict:
    """The ``collisions`` and ``rate`` parts of the solution file (``rate`` only with a network)."""
    out: dict[str, Any] = {"collisions": [collision_to_dict(c) for c in evaluation.collisions]}
    rates, overall = evaluation.rate_bps, evaluation.overall_mbps  # both None without a network
    if rates is not None and overall is not None:
        out["rate"] = {
            "overall_mbps": round(overall, 6),
            "per_node_mbps": [round(float(r) / 1e6, 6) for r in rates],
            "interference": evaluation.interference,
        }
    return out


def solution_to_dict(instance: Instance, result: Result, evaluation: Evaluation | None = None) -> dict:
    """The SPEC §8 solution document of a result (and its evaluation, if given)."""
    out: dict[str, Any] = {
        "format": SOLUTION_FORMAT,
        "scheme": result.scheme,
        "solver": result.solver,
        "solver_version": result.solver_version,
        "status": result.status.value,
        "objective_name": result.objective_name,
        "objective_s": _round(result.objective),
        "bound_s": _round(result.bound),
        "gap": _round(result.gap),
        "runtime_s": round(result.runtime, 6),
        "build_time_s": round(result.build_time, 6),
        "message": result.message,
        "routes": [] if result.plan is None else routes_to_json(result.plan),
    }
    if result.plan is not None:
        out["travel_time_s"] = _round(result.plan.travel_time(instance))
        out["makespan_s"] = _round(result.plan.makespan())
        if instance.late_weight is not None:  # soft windows (issue 16): seconds late per late node
            late = lateness(instance, result.plan)
            out["lateness"] = [{"node": int(v) + 1, "late_s": _round(late[v])} for v in np.flatnonzero(late > 1e-9)]
    if evaluation is not None:
        out.update(evaluation_to_dict(evaluation))
    out["instance"] = instance_to_dict(instance)
    return out


def write_solution(path: str | Path, instance: Instance, result: Result,
                   evaluation: Evaluation | None = None) -> Path:
    """Write the solution file of a result (atomically; the folder is created); returns the path."""
    return atomic_write_text(path, json.dumps(solution_to_dict(instance, result, evaluation), indent=1) + "\n")


def read_solution(path: str | Path) -> Solution:
    """Read a solution file: its instance, plan and reported numbers.

    Raises:
        InstanceError: not a solution file, no embedded instance, malformed routes, an unknown
            scheme or status, or an invalid embedded instance (the field is named).
    """
    data = parse_json(read_text_file(path, "solution file (beamroute solve --json)"))
    if not isinstance(data, dict) or data.get("format") != SOLUTION_FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InstanceError("format", f"expected a solution file ({SOLUTION_FORMAT!r}), got {got!r}")
    if "instance" not in data:
        raise InstanceError("instance", "a solution file must embed its instance under 'instance'")
    instance = instance_from_dict(data["instance"])
    try:
        plan = plan_from_routes_json(data["routes"]) if data.get("routes") else None
    except PlanError as exc:
        raise InstanceError("routes", str(exc).split(": ", 1)[-1]) from None
    scheme = data.get("scheme", "ca")
    if scheme not in ("ca", "cua"):
        raise InstanceError("scheme", f"unknown scheme {scheme!r}; use 'ca' or 'cua'")
    try:
        status = Status(data.get("status", "feasible"))
    except ValueError:
        raise InstanceError("status", f"unknown status {data.get('status')!r}") from None
    return Solution(instance, plan, scheme, str(data.get("solver", "")), status, data.get("objective_s"),
                    data.get("bound_s"), data.get("gap"), float(data.get("runtime_s", 0.0)), data)
