"""The solution file (SPEC §8): a result, its evaluation and its instance in one JSON document.

A solution file stands alone: it embeds its instance under ``"instance"``, so that
``beamroute animate plan.json``, re-evaluation and validation need nothing else.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .evaluate import Evaluation
from .instance import Instance, InstanceError, _read_text
from .plan import Plan, PlanError
from .solvers.result import Result, Status

__all__ = ["SOLUTION_FORMAT", "Solution", "solution_to_dict", "write_solution", "read_solution", "atomic_write_text"]

SOLUTION_FORMAT = "beamroute.solution/1"


@dataclass(frozen=True)
class Solution:
    """What a solution file holds."""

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


def solution_to_dict(instance: Instance, result: Result, evaluation: Evaluation | None = None) -> dict:
    """The SPEC §8 solution document of a result (and its evaluation, if given)."""
    rnd = lambda v: None if v is None else round(float(v), 9)  # noqa: E731
    out: dict[str, Any] = {
        "format": SOLUTION_FORMAT,
        "scheme": result.scheme,
        "solver": result.solver,
        "solver_version": result.solver_version,
        "status": result.status.value,
        "objective_name": result.objective_name,
        "objective_s": rnd(result.objective),
        "bound_s": rnd(result.bound),
        "gap": rnd(result.gap),
        "runtime_s": round(result.runtime, 6),
        "build_time_s": round(result.build_time, 6),
        "message": result.message,
        "routes": [] if result.plan is None else result.plan.to_routes_json(),
    }
    if result.plan is not None:
        out["travel_time_s"] = rnd(result.plan.travel_time(instance))
        out["makespan_s"] = rnd(result.plan.makespan())
    if evaluation is not None:
        out.update(evaluation.to_dict())
    out["instance"] = instance.to_dict()
    return out


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write a file atomically: a temporary file in the same folder, then ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_solution(path: str | Path, instance: Instance, result: Result, evaluation: Evaluation | None = None) -> None:
    """Write the solution file of a result (atomically)."""
    atomic_write_text(path, json.dumps(solution_to_dict(instance, result, evaluation), indent=1) + "\n")


def read_solution(source: str | Path) -> Solution:
    """Read a solution file: its instance, plan and reported numbers."""
    text = _read_text(source, "solution file (beamroute solve --json)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InstanceError("<file>", f"not valid JSON ({exc.msg} at line {exc.lineno}); fix the syntax") from None
    if not isinstance(data, dict) or data.get("format") != SOLUTION_FORMAT:
        got = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise InstanceError("format", f"expected a solution file ({SOLUTION_FORMAT!r}), got {got!r}")
    if "instance" not in data:
        raise InstanceError("instance", "a solution file must embed its instance under 'instance'")
    instance = Instance.from_dict(data["instance"])
    try:
        plan = Plan.from_routes_json(data.get("routes", [])) if data.get("routes") else None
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
