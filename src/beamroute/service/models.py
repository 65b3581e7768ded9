"""The API's pydantic models (``docs/service.md``): the request envelopes, and the instance,
events and solution documents as the file formats define them (``docs/formats.md``).

The document models check the shape a client sends (types, required fields, the ``format``
tag) so that ``/openapi.json`` describes the formats; they allow the formats' extra fields.
The library then reads the document itself (:func:`~beamroute.formats.instance_json.instance_from_dict`,
:func:`~beamroute.operations.events_from_dict`, …) with every rule of the format — the
service never re-implements them. ``tests/service/test_models.py`` checks the models against
the example and golden files.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "InstanceDoc",
    "NodeDoc",
    "EventsDoc",
    "EventDoc",
    "SolutionDoc",
    "RouteDoc",
    "PlanRequest",
    "RobotRef",
    "PlanAccepted",
    "PlanOut",
    "RevisionOut",
    "RevisionsOut",
    "OrdersOut",
    "ValidateOut",
    "ExplainRequest",
    "ExplainOut",
    "ObjectiveSpec",
    "ErrorOut",
    "TaskRow",
    "TasksRequest",
]

Number = float
Pair = list[Number]


class _Doc(BaseModel):
    model_config = ConfigDict(extra="allow", strict=True)  # no coercion ("3" is no number)


class NodeDoc(_Doc):
    """``nodes[k]`` of ``beamroute.instance/1``."""

    xy_m: list[Number] | None = Field(None, min_length=2, max_length=2)
    service_s: Number
    window_s: list[Number] = Field(min_length=2, max_length=2)
    name: str | None = None
    vertex: str | int | None = None
    late_weight: Number | None = None


class InstanceDoc(_Doc):
    """An instance document, ``beamroute.instance/1`` (``docs/formats.md``)."""

    format: Literal["beamroute.instance/1"]
    name: str | None = None
    network: dict[str, Any] | None
    depot_xy_m: list[Number] | None = Field(None, min_length=2, max_length=2)
    robots: int | None = None
    speed_mps: Number
    depot_window_s: list[Number] = Field(min_length=2, max_length=2)
    nodes: list[NodeDoc] = Field(min_length=1)
    conflicts: dict[str, Any] | None = None
    allow_wait: bool | None = None
    travel: dict[str, Any] | None = None
    fleet: list[dict[str, Any]] | None = None
    robots_may_idle: bool | None = None


class EventDoc(_Doc):
    """One event of ``beamroute.events/1``; ``robot`` may be a serial and ``node`` a task name."""

    at_s: Number
    type: Literal["new_task", "cancel_task", "delay", "robot_down", "robot_up", "window"]
    robot: int | str | None = None
    node: int | str | None = None
    xy_m: list[Number] | None = None
    vertex: str | int | None = None
    at_node: int | str | None = None
    service_s: Number | None = None
    window_s: list[Number] | None = None
    delay_s: Number | None = None
    conflicts_with: list[int | str] | None = None
    name: str | None = None
    late_weight: Number | None = None


class EventsDoc(_Doc):
    """An events document, ``beamroute.events/1``."""

    format: Literal["beamroute.events/1"]
    events: list[EventDoc]


class RouteDoc(_Doc):
    robot: int | None = None
    nodes: list[int]
    arrival_s: list[Number]
    return_s: Number


class SolutionDoc(_Doc):
    """A solution document, ``beamroute.solution/1`` (a re-plan adds ``replan``)."""

    format: Literal["beamroute.solution/1"]
    scheme: Literal["ca", "cua"] | None = None
    solver: str | None = None
    status: Literal["optimal", "feasible", "infeasible", "time_limit_no_solution", "error"] | None = None
    objective_name: str | None = None
    objective_s: Number | None = None
    bound_s: Number | None = None
    gap: Number | None = None
    routes: list[RouteDoc] | None = None
    instance: dict[str, Any]


class ObjectiveSpec(BaseModel):
    """An objective: its kind, with ``weights`` (weighted) or ``rate_weight_s_per_mbit`` and
    ``interference`` (rate_aware). Radio maps are files on the server and not taken."""

    model_config = ConfigDict(extra="forbid", strict=True)
    kind: Literal["travel_time", "makespan", "weighted", "rate_aware"]
    weights: list[Number] | None = Field(None, min_length=2, max_length=2)
    rate_weight_s_per_mbit: Number | None = None
    interference: Literal["all", "paired_only"] | None = None


class RobotRef(BaseModel):
    """A robot of the plan, in robot order: its serial number (orders, events)."""

    model_config = ConfigDict(extra="forbid", strict=True)
    serial: str | None = Field(None, max_length=100)


class LiveFleet(BaseModel):
    """A plan's vehicles on the broker of ``beamroute serve --mqtt`` (``docs/fleet_link.md``): the
    plan is then live — its orders go to these vehicles, their state re-plans it."""

    model_config = ConfigDict(extra="forbid", strict=True)
    interface: str | None = Field(None, max_length=200, description="The topics' interface (default --interface).")
    manufacturer: str = Field(min_length=1, max_length=200)
    serials: list[str] = Field(min_length=1, description="The vehicles' serial numbers, in robot order.")


class TaskRow(BaseModel):
    """One task of a task list (``POST /v1/tasks``): a name, where it is (a floor ``station``
    — a vertex name —, ``xy_m`` or ``vertex``), its window, service and optional late penalty."""

    model_config = ConfigDict(extra="forbid", strict=True)
    name: str = Field(min_length=1, max_length=200)
    station: str | None = None
    xy_m: list[Number] | None = Field(None, min_length=2, max_length=2)
    vertex: str | int | None = None
    window_s: list[Number] = Field(min_length=2, max_length=2)
    service_s: Number = Field(gt=0)
    penalty_s: Number | None = Field(None, ge=0)


class PlanRequest(BaseModel):
    """``POST /v1/plans``: what to plan."""

    model_config = ConfigDict(extra="forbid", strict=True)
    instance: InstanceDoc
    scheme: Literal["ca", "cua"]
    solver: Literal["auto", "cpsat", "milp", "heuristic", "brute"] = "auto"
    time_limit_s: Number | None = Field(None, gt=0)
    objective: Literal["travel_time", "makespan", "weighted", "rate_aware"] | ObjectiveSpec | None = None
    name: str | None = Field(None, max_length=200)
    fleet: list[RobotRef] | LiveFleet | None = None
    seed: int = Field(0, ge=0, le=2**31 - 1)
    tasks: list[TaskRow] | None = Field(
        None,
        min_length=1,
        description="A task list replacing the instance's nodes (named tasks at floor stations, points or vertices).",
    )
    tasks_csv: str | None = Field(None, description="The same task list as CSV (docs/service.md, 'Task lists').")


class PlanAccepted(BaseModel):
    id: str
    state: str


class PlanOut(BaseModel):
    """A plan: its solve's state, its latest revision (0 the first plan, +1 per re-plan) and that
    revision's solution document (while running: the best plan so far)."""

    id: str
    name: str
    state: Literal["queued", "running", "done", "stopped", "failed"]
    revision: int | None
    message: str = ""
    progress: dict[str, Any] | None = None
    serials: list[str] = []
    tasks: list[str | None] = []
    fleet_state: Literal["dispatched", "running", "finished"] | None = None
    fleet: dict[str, Any] | None = None
    solution: SolutionDoc | None


class RevisionOut(BaseModel):
    id: str
    revision: int
    solution: SolutionDoc


class RevisionsOut(BaseModel):
    id: str
    revisions: list[dict[str, Any]]


class OrdersOut(BaseModel):
    id: str
    revision: int
    orders: list[dict[str, Any]]


class ValidateOut(BaseModel):
    valid: bool
    violations: list[dict[str, str]]
    message: str | None = None


class ExplainRequest(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    instance: InstanceDoc
    scheme: Literal["ca", "cua"] = "ca"
    solver: Literal["auto", "cpsat", "milp", "brute"] = "auto"
    time_limit_s: Number | None = Field(None, gt=0)


class ExplainOut(BaseModel):
    feasible: bool
    undecided: bool
    lines: list[str]
    solves: int
    causes: list[str]
    nodes: list[int]
    pairs: list[list[int]]
    windows: list[int]


class ErrorOut(BaseModel):
    """Every error: one line (``message``) and, for bad input, the field (``detail[].loc``)."""

    message: str
    detail: list[dict[str, Any]] = []


class TasksRequest(BaseModel):
    """``POST /v1/tasks``: a task list (JSON rows or CSV) onto an instance, e.g. a floor's."""

    model_config = ConfigDict(extra="forbid", strict=True)
    instance: InstanceDoc
    tasks: list[TaskRow] | None = Field(None, min_length=1)
    tasks_csv: str | None = None
