"""How the routes of :mod:`beamroute.service.app` read a request and answer.

Error answers: :class:`ApiError` (status, one line, the field as a path of the request) and the
app's exception handlers — bad input is one line (``message``) and the field (``detail[].loc``),
a dead worker 503, an internal error one line, 500; never a traceback. The helpers every route
shares: the app's store, manager and configuration, a plan's head or 404, the request's JSON as
sent (with a posted task list applied, the instance checked by the library), and the JSON text
answered (a plan, raw JSON, a server-sent event).
"""

from __future__ import annotations

import json
import re
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException

from ..formats.instance_json import instance_from_dict
from . import jobs
from .config import ServiceConfig
from .guard import error_body
from .manager import Manager
from .models import TaskRow
from .names import TaskListError, apply_tasks, parse_tasks_csv
from .store import Store

__all__ = ["ApiError", "head_or_404"]


class ApiError(Exception):
    """An error answer: status, one line, and the field (a path of the request) if any."""

    def __init__(
        self,
        status: int,
        message: str,
        loc: list[Any] | None = None,
        kind: str = "bad_input",
        headers: dict[str, str] | None = None,
    ):
        self.status, self.message, self.loc, self.kind, self.headers = status, message, loc, kind, headers
        super().__init__(message)


def _one_line(text: str, limit: int = 600) -> str:
    return " ".join(str(text).split())[:limit]


def _loc(field: str | None, prefix: list[Any]) -> list[Any]:
    """``nodes[3].window_s`` → ``[*prefix, "nodes", 3, "window_s"]``."""
    out = list(prefix)
    for part in re.findall(r"[^.\[\]]+|\[\d+\]", field or ""):
        out.append(int(part[1:-1]) if part.startswith("[") else part)
    return out


def _failure(f: jobs.JobFailure, prefix: list[Any]) -> ApiError:
    return ApiError(422, _one_line(f.message), _loc(f.field, prefix) if f.field else prefix, f.kind)


# ------------------------------------------------------------------ errors
async def _api_error(request: Request, exc: ApiError) -> JSONResponse:
    detail = [] if exc.loc is None else [{"loc": exc.loc, "msg": exc.message, "type": exc.kind}]
    return JSONResponse(error_body(exc.message, detail), status_code=exc.status, headers=exc.headers)


async def _invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
    detail = [
        {"loc": list(e.get("loc", ())), "msg": _one_line(e.get("msg", "")), "type": e.get("type", "")}
        for e in exc.errors()
    ]
    first = detail[0] if detail else {"loc": [], "msg": "invalid request"}
    where = ".".join(str(p) for p in first["loc"][1:] if p != "body") or "body"
    more = f" (and {len(detail) - 1} more)" if len(detail) > 1 else ""
    return JSONResponse(error_body(f"{where}: {first['msg']}{more}", detail), status_code=422)


async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    return JSONResponse(
        error_body(_one_line(str(exc.detail))), status_code=exc.status_code, headers=getattr(exc, "headers", None)
    )


async def _broken(request: Request, exc: BrokenProcessPool) -> JSONResponse:
    return JSONResponse(
        error_body("a worker process died (killed or out of memory); a new one is starting, retry"),
        status_code=503,
        headers={"Retry-After": "5"},
    )


async def _internal(request: Request, exc: Exception) -> JSONResponse:
    return JSONResponse(
        error_body(f"internal error: {type(exc).__name__}: {_one_line(str(exc), 300)}"), status_code=500
    )


# ------------------------------------------------------------------ the routes' state, bodies, answers
def _store(request: Request) -> Store:
    return request.app.state.store


def _mgr(request: Request) -> Manager:
    return request.app.state.manager


def _cfg(request: Request) -> ServiceConfig:
    return request.app.state.config


def head_or_404(request: Request, plan_id: str) -> Any:
    head = _store(request).plan_head(plan_id)
    if head is None:
        raise ApiError(404, f"no plan {plan_id[:80]!r}", ["path", "plan_id"], "not_found")
    return head


async def _raw_body(request: Request) -> Any:
    """The request's JSON as sent (the pydantic model has checked its shape): the library reads
    the documents themselves, with no coercion on the way."""
    return await request.json()


def _with_tasks(instance: dict[str, Any], rows: list[TaskRow] | None, text: str | None) -> dict[str, Any]:
    """The instance with a posted task list (JSON rows or CSV) as its nodes, if one is given."""
    if rows is not None and text is not None:
        raise ApiError(422, "tasks: give tasks or tasks_csv, not both", ["body", "tasks_csv"])
    try:
        if text is not None:
            return apply_tasks(instance, parse_tasks_csv(text))
        if rows is not None:
            return apply_tasks(instance, [r.model_dump(exclude_none=True) for r in rows])
    except TaskListError as exc:
        raise ApiError(422, _one_line(str(exc)), _loc(exc.field, ["body"])) from None
    return instance


def _check_instance(instance: dict[str, Any]) -> None:
    """The library reads the instance (every rule of the format); bad input raises InstanceError."""
    instance_from_dict(instance)


def _plan_text(head: Any, latest: Any, extra: dict[str, Any] | None = None) -> str:
    """The JSON of ``GET /v1/plans/{id}``, the stored document spliced in as written."""
    top = {
        "id": head.id,
        "name": head.name,
        "state": head.state,
        "revision": None if latest is None else latest.revision,
        "message": head.message,
        "progress": head.progress,
        "serials": head.serials,
        "tasks": head.tasks,
        **(extra or {}),
    }
    return json.dumps(top)[:-1] + f',"solution":{"null" if latest is None else latest.solution}}}'


def _raw(text: str, status: int = 200) -> Response:
    return Response(text, status_code=status, media_type="application/json")


def _sse(event: str, data: str) -> str:
    return f"event: {event}\ndata: {data.replace(chr(10), '')}\n\n"
