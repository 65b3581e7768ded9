"""The FastAPI application of ``beamroute serve`` (``docs/service.md``).

Routes: ``/health``, ``/metrics``, and under ``/v1`` (bearer token when the server has a token
file) plans, their events and revisions, the stream of new plans, VDA 5050 orders, validation
and explanation. Bad input is 400 / 413 / 422 with one line (``message``) and the field
(``detail[].loc``), never a traceback, and nothing is stored; an internal error is one line, 500.
"""

from __future__ import annotations

import asyncio
import json
import uuid
from collections.abc import AsyncIterator, Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractAsyncContextManager, AsyncExitStack, asynccontextmanager
from typing import Any

import anyio
from fastapi import APIRouter, Depends, FastAPI, Path, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import PlainTextResponse, Response, StreamingResponse
from fastapi.security import HTTPBearer
from starlette.exceptions import HTTPException as StarletteHTTPException

from .._version import __version__
from ..instance import InstanceError
from . import jobs
from .answers import (
    ApiError,
    _api_error,
    _broken,
    _cfg,
    _check_instance,
    _failure,
    _http,
    _internal,
    _invalid,
    _loc,
    _mgr,
    _one_line,
    _plan_text,
    _raw,
    _raw_body,
    _sse,
    _store,
    _with_tasks,
    head_or_404,
)
from .config import ServiceConfig
from .guard import Guard
from .manager import Manager, QueueFull
from .models import (
    ErrorOut,
    EventsDoc,
    ExplainOut,
    ExplainRequest,
    LiveFleet,
    ObjectiveSpec,
    OrdersOut,
    PlanAccepted,
    PlanOut,
    PlanRequest,
    RevisionOut,
    RevisionsOut,
    SolutionDoc,
    TasksRequest,
    ValidateOut,
)
from .names import (
    NameError_,
    needs_names,
    resolve_events,
    serials_for,
    task_list,
    task_names,
    tasks_after,
    tasks_table,
    tasks_to_csv,
)
from .store import Store

__all__ = ["create_app", "app_from_env", "ApiError", "apply_events", "revision_orders", "Extension"]

_HAS_PLAN = ("optimal", "feasible")


# ------------------------------------------------------------------ the app
#: an extension of the app (the fleet link): entered once the store and the pools are open
Extension = Callable[[FastAPI], AbstractAsyncContextManager[None]]


def create_app(config: ServiceConfig | None = None, extensions: Sequence[Extension] = ()) -> FastAPI:
    """The application for ``config`` (checked: tokens read); the store and the pools open in
    its lifespan, then each of ``extensions`` (closed first on the way out)."""
    config = (config or ServiceConfig()).checked()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(config.db)
        store.recover()
        manager = Manager(config, store)
        await manager.start()
        app.state.store, app.state.manager = store, manager
        try:
            async with AsyncExitStack() as stack:
                for ext in extensions:
                    await stack.enter_async_context(ext(app))
                yield
        finally:
            await manager.close()
            store.close()

    app = FastAPI(
        title="beamroute",
        version=__version__,
        lifespan=lifespan,
        description="Interference-aware route planning for mobile robots as a service: plans as async "
        "jobs, re-plans by events, VDA 5050 orders (docs/service.md).",
    )

    app.state.config = config
    app.state.plan_extra = None  # plan id → more fields of GET /v1/plans/{id} (the fleet link's)
    app.add_exception_handler(ApiError, _api_error)  # type: ignore[arg-type]
    app.add_exception_handler(RequestValidationError, _invalid)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, _http)  # type: ignore[arg-type]
    app.add_exception_handler(BrokenProcessPool, _broken)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _internal)
    app.include_router(service)
    app.include_router(v1)
    app.add_middleware(Guard, config=config)
    return app


# ------------------------------------------------------------------ routes
service = APIRouter()


@service.get("/health", tags=["service"])
async def health(request: Request) -> dict[str, Any]:
    """The server answers (200)."""
    return {"status": "ok", "version": __version__, "workers": _cfg(request).workers}


@service.get("/metrics", tags=["service"], response_class=PlainTextResponse)
async def metrics(request: Request) -> PlainTextResponse:
    """Prometheus text format: plans by state, solve seconds, re-plan latency."""
    text = await anyio.to_thread.run_sync(_mgr(request).metrics)
    return PlainTextResponse(text, media_type="text/plain; version=0.0.4; charset=utf-8")


v1 = APIRouter(prefix="/v1", dependencies=[Depends(HTTPBearer(auto_error=False))])
errors: dict[int | str, dict[str, Any]] = {401: {"model": ErrorOut}, 404: {"model": ErrorOut}, 422: {"model": ErrorOut}}


# ------------------------------------------------------------------ plans
@v1.post(
    "/plans",
    status_code=202,
    response_model=PlanAccepted,
    responses={**errors, 429: {"model": ErrorOut}},
    tags=["plans"],
)
async def post_plan(request: Request, body: PlanRequest) -> PlanAccepted:
    """Queue a plan: 202 with its id; poll ``GET /v1/plans/{id}``."""
    instance = _with_tasks((await _raw_body(request))["instance"], body.tasks, body.tasks_csv)
    if len(instance["nodes"]) > _cfg(request).max_nodes:
        raise ApiError(
            422,
            f"instance.nodes: {len(instance['nodes'])} tasks; the server takes at most "
            f"{_cfg(request).max_nodes} (--max-nodes)",
            ["body", "instance", "nodes"],
        )
    limit = body.time_limit_s if body.time_limit_s is not None else _cfg(request).default_time_limit_s
    if limit > _cfg(request).max_time_limit_s:
        raise ApiError(
            422,
            f"time_limit_s: {limit:g} s is above the server's limit of "
            f"{_cfg(request).max_time_limit_s:g} s (--max-time-limit)",
            ["body", "time_limit_s"],
        )
    objective = body.objective
    obj = objective.model_dump(exclude_none=True) if isinstance(objective, ObjectiveSpec) else objective
    try:
        jobs.objective_of(obj)
    except ValueError as exc:
        raise ApiError(422, _one_line(str(exc)), ["body", "objective"]) from None
    try:
        await anyio.to_thread.run_sync(_check_instance, instance)
        fleet = body.fleet
        live = fleet if isinstance(fleet, LiveFleet) else None
        refs: list[dict[str, Any]] | None = None
        if isinstance(fleet, LiveFleet):
            refs = [{"serial": s} for s in fleet.serials]
        elif fleet is not None:
            refs = [r.model_dump() for r in fleet]
        serials = serials_for(instance, refs)
    except NameError_ as exc:
        raise ApiError(422, _one_line(str(exc)), _loc(exc.field, ["body"])) from None
    except InstanceError as exc:
        raise ApiError(422, _one_line(str(exc)), _loc(exc.field, ["body", "instance"])) from None
    if _store(request).count_plans() >= _cfg(request).max_plans:
        raise ApiError(
            429,
            f"the server stores its limit of {_cfg(request).max_plans} plans (--max-plans)",
            kind="full",
            headers={"Retry-After": "3600"},
        )
    mgr = _mgr(request)
    try:
        mgr.check_room()
    except QueueFull as exc:
        raise ApiError(429, str(exc), kind="busy", headers={"Retry-After": str(exc.retry_after)}) from None
    plan_id = uuid.uuid4().hex
    name = body.name if body.name is not None else str(instance.get("name") or "")
    job = {
        "instance": instance,
        "scheme": body.scheme,
        "solver": body.solver,
        "time_limit_s": limit,
        "objective": obj,
        "seed": body.seed,
    }
    if live is not None:
        if _cfg(request).mqtt is None:
            raise ApiError(
                422,
                "fleet: a live fleet (interface, manufacturer, serials) needs a server started with --mqtt",
                ["body", "fleet"],
            )
        job["fleet_link"] = {
            "interface": live.interface or _cfg(request).mqtt_interface,
            "manufacturer": live.manufacturer,
            "serials": serials,
        }
    _store(request).add_plan(plan_id, name, job, serials, task_list(instance))
    mgr.submit_plan(plan_id, job)
    return PlanAccepted(id=plan_id, state="queued")


@v1.get("/plans", tags=["plans"])
async def list_plans(
    request: Request, limit: int = Query(100, ge=1, le=1000), offset: int = Query(0, ge=0, le=2**31)
) -> dict[str, Any]:
    """Stored plans, newest first: id, name, state."""
    return {"plans": [{"id": i, "name": n, "state": s} for i, n, s in _store(request).plans(limit, offset)]}


@v1.get("/plans/{plan_id}", response_model=PlanOut, responses=errors, tags=["plans"])
async def get_plan(request: Request, plan_id: str) -> Response:
    """The plan's state, latest revision and its solution (while running: the best so far)."""
    head = head_or_404(request, plan_id)
    latest = _store(request).latest(plan_id)
    extra = request.app.state.plan_extra
    return _raw(_plan_text(head, latest, None if extra is None else extra(plan_id)))


@v1.delete("/plans/{plan_id}", response_model=PlanAccepted, responses=errors, tags=["plans"])
async def delete_plan(request: Request, plan_id: str) -> PlanAccepted:
    """Stop a queued or running solve; its best plan so far is kept (``state: stopped``)."""
    head_or_404(request, plan_id)
    await _stop_and_wait(_mgr(request), plan_id)
    head = head_or_404(request, plan_id)
    return PlanAccepted(id=plan_id, state=head.state)


# ------------------------------------------------------------------ events and revisions
@v1.post(
    "/plans/{plan_id}/events",
    status_code=201,
    response_model=RevisionOut,
    responses={**errors, 409: {"model": ErrorOut}},
    tags=["revisions"],
)
async def post_events(
    request: Request,
    plan_id: str,
    body: EventsDoc,
    solver: str = Query("heuristic", pattern="^(auto|cpsat|milp|heuristic|brute)$"),
    time_limit_s: float | None = Query(None, gt=0),
    seed: int = Query(0, ge=0, le=2**31 - 1),
) -> Response:
    """Re-plan the latest revision after these events (as ``beamroute replan``): 201 with the
    new revision."""
    head = head_or_404(request, plan_id)
    mgr = _mgr(request)
    if head.state in ("queued", "running"):
        # events mean the plan is in operation: its solve stops, and the best plan so far is the
        # one re-planned (a plan still without one cannot take events)
        if _store(request).latest_status(plan_id) is None:
            raise ApiError(
                409,
                "the plan has no solution yet; wait for its first plan (or stop it with DELETE)",
                ["path", "plan_id"],
                "busy",
            )
        await _stop_and_wait(mgr, plan_id)
        if mgr.running(plan_id):
            raise ApiError(
                409,
                "the plan's solve is still stopping; retry in a moment",
                ["path", "plan_id"],
                "busy",
                headers={"Retry-After": "1"},
            )
    limit = time_limit_s if time_limit_s is not None else _cfg(request).replan_time_limit_s
    if limit > _cfg(request).max_time_limit_s:
        raise ApiError(
            422,
            f"time_limit_s: {limit:g} s is above --max-time-limit {_cfg(request).max_time_limit_s:g} s",
            ["query", "time_limit_s"],
        )
    received = await _raw_body(request)
    revision, solution = await apply_events(request.app, plan_id, received, solver, limit, seed)
    return _raw(f'{{"id":{json.dumps(plan_id)},"revision":{revision},"solution":{solution}}}', 201)


async def apply_events(
    app: FastAPI, plan_id: str, received: Any, solver: str = "heuristic", limit: float | None = None, seed: int = 0
) -> tuple[int, str]:
    """Re-plan the latest revision of a plan after an events document (names resolved) and store
    the new revision: ``(revision, solution text)``; an :class:`ApiError` when it cannot be.
    The one path of ``POST …/events`` and the fleet link."""
    store, mgr, cfg = app.state.store, app.state.manager, app.state.config
    limit = cfg.replan_time_limit_s if limit is None else limit
    clock = asyncio.get_running_loop().time()
    async with mgr.replan_lock(plan_id):
        latest = store.latest_status(plan_id)
        if latest is None or latest[1] not in _HAS_PLAN:
            raise ApiError(409, "the plan has no solution to re-plan", ["path", "plan_id"], "no_plan")
        head = store.plan_head(plan_id)  # the task names of the latest revision
        doc = received
        if needs_names(received):
            try:
                doc = resolve_events(received, head.serials, task_names(head.tasks), len(head.tasks))
            except NameError_ as exc:
                raise ApiError(422, _one_line(str(exc)), _loc(exc.field, ["body"])) from None
        out = await mgr.light(jobs.replan_job, plan_id, latest[0], doc, solver, limit, seed, True, cfg.max_nodes)
        if "failure" in out:
            raise _failure(out["failure"], ["body"])
        revision = latest[0] + 1
        store.add_revision(
            plan_id,
            revision,
            out["solution"],
            out["status"],
            out["objective_s"],
            out["runtime_s"],
            json.dumps(doc),
            json.dumps(received),
            tasks_after(head.tasks, doc),
        )
    mgr.replan_seconds.observe(asyncio.get_running_loop().time() - clock)
    mgr.notify_revision(plan_id, revision)
    return revision, out["solution"]


@v1.get("/plans/{plan_id}/revisions", response_model=RevisionsOut, responses=errors, tags=["revisions"])
async def get_revisions(request: Request, plan_id: str) -> RevisionsOut:
    """Every revision: number, status, objective, runtime, time, and the events that made it."""
    head_or_404(request, plan_id)
    return RevisionsOut(id=plan_id, revisions=_store(request).revisions(plan_id))


@v1.get("/plans/{plan_id}/revisions/{revision}", response_model=RevisionOut, responses=errors, tags=["revisions"])
async def get_revision(request: Request, plan_id: str, revision: int = Path(ge=0, le=2**31)) -> Response:
    """One revision's solution document."""
    head_or_404(request, plan_id)
    row = _store(request).revision(plan_id, revision)
    if row is None:
        raise ApiError(404, f"plan {plan_id!r} has no revision {revision}", ["path", "revision"], "not_found")
    return _raw(f'{{"id":{json.dumps(plan_id)},"revision":{revision},"solution":{row.solution}}}')


@v1.get("/plans/{plan_id}/stream", responses=errors, tags=["revisions"], response_class=StreamingResponse)
async def stream(
    request: Request, plan_id: str, max_events: int | None = Query(None, ge=1, le=10_000)
) -> StreamingResponse:
    """Server-sent events: ``plan`` (the plan now, then every new best plan), ``progress``,
    ``state``, ``revision`` (every re-plan); a comment every 15 s keeps the line open.
    ``max_events``: end the stream after that many events."""
    head_or_404(request, plan_id)
    mgr = _mgr(request)
    q = mgr.subscribe(plan_id)

    async def events() -> AsyncIterator[str]:
        sent = 0
        try:
            latest = _store(request).latest(plan_id)
            yield _sse("plan", _plan_text(head_or_404(request, plan_id), latest))
            sent += 1
            while max_events is None or sent < max_events:
                try:
                    kind, data = await asyncio.wait_for(q.get(), 15)
                except TimeoutError:
                    yield ": keep-alive\n\n"
                    continue
                if kind == "revision":
                    row = _store(request).revision(plan_id, int(data))
                    if row is None:
                        continue
                    yield _sse(
                        "revision",
                        f'{{"id":{json.dumps(plan_id)},"revision":{row.revision},"solution":{row.solution}}}',
                    )
                elif kind == "progress":
                    yield _sse("progress", json.dumps({"id": plan_id, **data}))
                else:  # plan, state
                    yield _sse(kind, _plan_text(head_or_404(request, plan_id), _store(request).latest(plan_id)))
                sent += 1
        finally:
            mgr.unsubscribe(plan_id, q)

    return StreamingResponse(
        events(), media_type="text/event-stream", headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    )


# ------------------------------------------------------------------ orders
@v1.get(
    "/plans/{plan_id}/orders", response_model=OrdersOut, responses={**errors, 409: {"model": ErrorOut}}, tags=["orders"]
)
async def get_orders(
    request: Request,
    plan_id: str,
    format: str = Query("vda5050", pattern="^vda5050$"),  # noqa: A002
    serials: str | None = Query(None, max_length=20_000),
    revision: int | None = Query(None, ge=0, le=2**31),
) -> Response:
    """VDA 5050 2.1.0 orders of the latest revision (or ``revision``), one per robot; every
    revision keeps a robot's ``orderId`` and raises ``orderUpdateId``."""
    head = head_or_404(request, plan_id)
    row = _store(request).latest(plan_id) if revision is None else _store(request).revision(plan_id, revision)
    if row is None:
        raise ApiError(
            404 if revision is not None else 409,
            "no such revision" if revision is not None else "the plan has no solution yet",
            ["query", "revision"],
            "no_plan",
        )
    if row.status not in _HAS_PLAN:
        raise ApiError(409, "the plan has no routes to send as orders", ["path", "plan_id"], "no_plan")
    names = head.serials if serials is None else [s.strip() for s in serials.split(",")]
    cached = await revision_orders(request.app, plan_id, row, names, head.tasks)
    return _raw(f'{{"id":{json.dumps(plan_id)},"revision":{row.revision},"orders":{cached}}}')


async def revision_orders(app: FastAPI, plan_id: str, row: Any, names: list[str], tasks: list[str | None]) -> str:
    """The VDA 5050 orders (JSON text) of a stored revision ``row`` for serials ``names``: from the
    store, else made by ``orders_job`` and stored. The one path of ``GET …/orders`` and the fleet link."""
    store = app.state.store
    cached = store.orders(plan_id, row.revision, names)
    if cached is None:
        out = await app.state.manager.light(jobs.orders_job, row.solution, names, plan_id, row.revision, tasks)
        if "failure" in out:
            raise _failure(out["failure"], ["query"])
        cached = json.dumps(out["orders"])
        store.put_orders(plan_id, row.revision, names, cached)
    return str(cached)


# ------------------------------------------------------------------ task lists
@v1.post("/tasks", responses=errors, tags=["tasks"])
async def post_tasks(request: Request, body: TasksRequest) -> dict[str, Any]:
    """A task list (JSON rows or CSV: name, station | xy_m | vertex, window, service_s, penalty_s)
    onto an instance (a floor's): the instance to post as a plan, checked by the library."""
    instance = _with_tasks((await _raw_body(request))["instance"], body.tasks, body.tasks_csv)
    if body.tasks is None and body.tasks_csv is None:
        raise ApiError(422, "tasks: give the task list as tasks (JSON rows) or tasks_csv", ["body", "tasks"])
    if len(instance["nodes"]) > _cfg(request).max_nodes:
        raise ApiError(422, f"tasks: more than {_cfg(request).max_nodes} tasks (--max-nodes)", ["body", "tasks"])
    try:
        await anyio.to_thread.run_sync(_check_instance, instance)
    except InstanceError as exc:
        raise ApiError(422, _one_line(str(exc)), _loc(exc.field, ["body", "instance"])) from None
    return {"instance": instance, "tasks": task_list(instance)}


@v1.get("/plans/{plan_id}/tasks", responses=errors, tags=["tasks"])
async def get_tasks(
    request: Request,
    plan_id: str,
    format: str = Query("json", pattern="^(json|csv)$"),  # noqa: A002
    revision: int | None = Query(None, ge=0, le=2**31),
) -> Response:
    """The plan's task list (latest revision, or ``revision``): per task its name, place,
    window, service, penalty, and the robot (serial) and start the plan gives it."""
    head = head_or_404(request, plan_id)
    row = _store(request).latest(plan_id) if revision is None else _store(request).revision(plan_id, revision)
    if row is None:
        raise ApiError(
            404,
            "no such revision" if revision is not None else "the plan has no solution yet",
            ["query", "revision"],
            "not_found",
        )
    table = await anyio.to_thread.run_sync(lambda: tasks_table(json.loads(row.solution), head.tasks, head.serials))
    if format == "csv":
        return Response(tasks_to_csv(table), media_type="text/csv")
    return _raw(json.dumps({"id": plan_id, "revision": row.revision, "tasks": table}))


# ------------------------------------------------------------------ validate, explain
@v1.post("/validate", response_model=ValidateOut, responses=errors, tags=["tools"])
async def validate(request: Request, body: SolutionDoc) -> ValidateOut:
    """``beamroute validate`` of a solution document (a re-plan checked down its chain)."""
    out = await _mgr(request).light(jobs.validate_job, await _raw_body(request))
    if "failure" in out:
        raise _failure(out["failure"], ["body"])
    return ValidateOut(**out)


@v1.post("/explain", response_model=ExplainOut, responses={**errors, 429: {"model": ErrorOut}}, tags=["tools"])
async def explain(request: Request, body: ExplainRequest) -> ExplainOut:
    """``beamroute explain``: why an instance has no plan."""
    instance = (await _raw_body(request))["instance"]
    if len(instance["nodes"]) > _cfg(request).max_nodes:
        raise ApiError(
            422,
            f"instance.nodes: more than {_cfg(request).max_nodes} tasks (--max-nodes)",
            ["body", "instance", "nodes"],
        )
    limit = min(body.time_limit_s or 10.0, _cfg(request).max_time_limit_s)
    try:
        out = await _mgr(request).solve_pool(jobs.explain_job, instance, body.scheme, body.solver, limit)
    except QueueFull as exc:
        raise ApiError(429, str(exc), kind="busy", headers={"Retry-After": str(exc.retry_after)}) from None
    if "failure" in out:
        raise _failure(out["failure"], ["body", "instance"])
    return ExplainOut(**out)


async def _stop_and_wait(mgr: Manager, plan_id: str, seconds: float = 10.0) -> None:
    """Stop a plan's solve and wait (up to ``seconds``) until it has ended and stored its plan."""
    if mgr.stop(plan_id):
        deadline = asyncio.get_running_loop().time() + seconds
        while mgr.running(plan_id) and asyncio.get_running_loop().time() < deadline:
            await asyncio.sleep(0.05)  # a running engine ends its search within a few tenths of a second


def app_from_env() -> FastAPI:
    """The uvicorn factory of ``beamroute serve``: the configuration from the environment."""
    return create_app(ServiceConfig.from_env())
