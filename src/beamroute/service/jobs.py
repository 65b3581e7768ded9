"""What the service's worker processes run (``docs/service.md``): each job calls the library
functions the command line calls, and returns JSON text or plain data (picklable).

* :func:`solve_job` — ``beamroute solve``: :func:`~beamroute.solvers.solve` and the solution
  file of :func:`~beamroute.formats.solution_json.solution_to_json` with the channel evaluation.
  While it runs the best plan so far goes to the server: a first plan from the heuristic
  (a short run), then the requested engine warm-started from it where the engine takes
  initial routes; every progress event (objective, bound, gap) too.
* :func:`replan_job` — ``beamroute replan``: the plan checked and its schedule rebuilt
  (:func:`~beamroute.verify.files.document_violations`), :func:`~beamroute.operations.replan`,
  and the document of :func:`~beamroute.operations.document.schedule_to_dict` (the history
  stored, plus the new re-plans).
* :func:`validate_job`, :func:`explain_job`, :func:`orders_job` — ``validate``, ``explain``
  and ``export --format vda5050``.

Stopping: the server creates the file ``<stop_dir>/<job key>`` and sends the worker SIGINT;
the handler raises ``KeyboardInterrupt`` only while that job solves and its stop file exists
(a late signal meant for another job is ignored), and the engines end their search on it and
return their best plan, as on Ctrl-C at the command line.
"""

from __future__ import annotations

import json
import math
import os
import signal
import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ..evaluate import evaluate
from ..explain import explain
from ..formats.events import EventError
from ..formats.export.vda5050 import vda5050_orders
from ..formats.instance_json import instance_from_dict, parse_json
from ..formats.solution_json import objective_from_dict, solution_from_dict, solution_to_json
from ..instance import Instance, InstanceError
from ..objective import Objective
from ..operations import ReplanError, Schedule, events_from_dict, replan
from ..operations.document import schedule_to_dict
from ..solvers import SolveError, solve
from ..solvers.options import ProgressEvent
from ..solvers.registry import engine, offers, resolve_engine
from ..solvers.result import Result
from ..verify.files import document_violations, file_violations
from .store import read_solution_text

__all__ = [
    "init_worker",
    "warm",
    "solve_job",
    "replan_job",
    "validate_job",
    "explain_job",
    "orders_job",
    "JobFailure",
    "FIRST_PLAN_S",
    "objective_of",
]

#: seconds of heuristic search for the first plan shown while a longer solve runs
FIRST_PLAN_S = 0.5
#: progress messages per second at most (each is a database write on the server)
PROGRESS_HZ = 4.0

_STATE: dict[str, Any] = {"queue": None, "stop_dir": None, "db": None, "current": None}
#: schedules this process made or checked, by (plan id, revision): the next event on a plan
#: re-plans from it without rebuilding and re-checking the chain
_SCHEDULES: OrderedDict[tuple[str, int], tuple[Schedule, dict[str, Any]]] = OrderedDict()
_CACHE_SIZE = 16


@dataclass(frozen=True)
class JobFailure:
    """A job that could not run: ``kind`` ``bad_input`` (422: the one-line message, the field)
    or ``no_plan`` (the instance or the events leave no plan)."""

    kind: str
    message: str
    field: str | None = None


def init_worker(queue: Any, stop_dir: str, db: str) -> None:
    """Pool initializer: where progress goes, where stop files are, the database (read-only
    here); SIGINT ignored outside a stoppable solve (the server's own Ctrl-C reaches the whole
    process group)."""
    _STATE["queue"], _STATE["stop_dir"], _STATE["db"] = queue, stop_dir, db
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    threading.Thread(target=_orphan_watch, args=(parent,), name="beamroute-orphan-watch", daemon=True).start()
    warnings.simplefilter("ignore")  # InstanceWarning etc.: a request's extra fields are not an error


def _orphan_watch(parent: int) -> None:
    """End this worker when the server is gone (``kill -9`` leaves no one to stop it): a solve
    of an orphan would run to its time limit for no one."""
    while True:
        time.sleep(1.0)
        if os.getppid() != parent:
            os._exit(0)


def warm(engines: tuple[str, ...] = ("heuristic",)) -> int:
    """Load the engines (imports, the heuristic's compiled kernels) so the first job does not
    pay for it; returns the process id."""
    for name in engines:
        try:
            engine(resolve_engine(name)).prepare()
        except (SolveError, ImportError):
            pass
    return os.getpid()


def _post(*message: Any) -> None:
    q = _STATE["queue"]
    if q is not None:
        q.put(message)


def _stopped(key: str) -> bool:
    return _STATE["stop_dir"] is not None and os.path.exists(os.path.join(_STATE["stop_dir"], key))


def _on_sigint(signum: int, frame: Any) -> None:
    key = _STATE["current"]
    if key is not None and _stopped(key):
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # one interrupt per job
        raise KeyboardInterrupt


@contextmanager
def _stoppable(key: str) -> Iterator[None]:
    """While inside, SIGINT with ``key``'s stop file interrupts (KeyboardInterrupt). Only in a
    pool process's main thread (a Dask worker runs tasks in threads, which take no signals)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _STATE["current"] = key
    signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        _STATE["current"] = None


def _field(exc: Exception) -> str | None:
    return getattr(exc, "field", None)


def objective_of(spec: Any) -> Objective:
    """The objective of a request: a kind (``"makespan"``) or an ``objective_spec`` object (an
    instance's own ``objective`` has that form); ``None``: travel time."""
    if spec is None:
        return Objective()
    return objective_from_dict({"kind": spec} if isinstance(spec, str) else spec)


# ------------------------------------------------------------------ solve
def solve_job(key: str, request: dict[str, Any]) -> dict[str, Any]:
    """Solve a plan request (the server checked its envelope); returns ``{solution, status,
    objective_s, solve_s, stopped}`` or ``{failure}``. The best plan so far is posted as
    ``("best", key, text, status, objective)``, progress as ``("progress", key, dict)``."""
    clock = time.perf_counter()
    _post("started", key, os.getpid())
    if _stopped(key):
        return {"stopped": True, "solution": None, "solve_s": 0.0}
    try:
        inst = instance_from_dict(request["instance"])
        # no objective in the request: the instance's own (a floor's balancing default), else travel time
        spec = request.get("objective")
        objective = objective_of(spec if spec is not None else inst.objective)
    except (InstanceError, ValueError) as exc:
        return {"failure": JobFailure("bad_input", str(exc), _field(exc))}
    scheme, solver = request.get("scheme", "ca"), request.get("solver", "auto")
    limit = float(request["time_limit_s"])
    seed = int(request.get("seed", 0))
    best: list[Result] = []
    last = [0.0]

    def progress(ev: ProgressEvent) -> None:
        now = time.perf_counter()
        if now - last[0] >= 1.0 / PROGRESS_HZ:
            last[0] = now
            _post(
                "progress",
                key,
                {
                    "elapsed_s": round(ev.elapsed, 3),
                    "phase": ev.phase,
                    "objective_s": ev.objective,
                    "bound_s": ev.bound,
                    "gap": ev.gap,
                    "iterations": ev.iterations,
                },
            )

    stopped = False
    try:
        with _stoppable(key):
            try:
                if limit >= 2 * FIRST_PLAN_S and inst.n > 7 and not offers(solver, lambda c: c.max_nodes is not None):
                    first = solve(inst, scheme, "heuristic", time_limit=FIRST_PLAN_S, seed=seed, objective=objective)
                    if first.plan is not None:
                        best.append(first)
                        _post("best", key, solution_to_json(inst, first), first.status.value, first.objective)
                    stopped = _stopped(key)
                if not stopped:
                    left = max(limit - (time.perf_counter() - clock), 0.1)
                    warm_start = best[0].plan.routes if best and best[0].plan is not None else None
                    kw: dict[str, Any] = {}
                    if (
                        warm_start is not None
                        and engine(resolve_engine(solver) if solver != "auto" else "heuristic").capabilities.initial
                    ):
                        kw["initial"] = warm_start
                    result = solve(
                        inst, scheme, solver, time_limit=left, seed=seed, objective=objective, progress=progress, **kw
                    )
                    if result.plan is not None and (
                        not best
                        or best[0].objective is None
                        or (result.objective is not None and result.objective <= best[0].objective + 1e-9)
                    ):
                        best.insert(0, result)
                    elif not best:
                        best.append(result)
            except KeyboardInterrupt:  # stopped outside an engine's search: the best plan so far stands
                stopped = True
    except (InstanceError, SolveError, ValueError) as exc:
        return {"failure": JobFailure("bad_input", str(exc), _field(exc))}
    stopped = stopped or _stopped(key)
    if not best:
        return {"stopped": stopped, "solution": None, "solve_s": time.perf_counter() - clock}
    result = best[0]
    ev = None if result.plan is None else evaluate(inst, result.plan, seed=0, objective=result.objective_spec)
    return {
        "solution": solution_to_json(inst, result, ev),
        "status": result.status.value,
        "objective_s": result.objective,
        "has_plan": result.plan is not None,
        "message": result.message,
        "stopped": stopped,
        "solve_s": time.perf_counter() - clock,
    }


# ------------------------------------------------------------------ re-plan
def _schedule(plan_id: str, revision: int) -> tuple[Schedule, dict[str, Any]]:
    """The schedule of a stored revision, checked as ``beamroute replan`` checks its input
    (:func:`document_violations`); from this process's cache when it made or checked it, else
    read from the database."""
    hit = _SCHEDULES.get((plan_id, revision))
    if hit is not None:
        _SCHEDULES.move_to_end((plan_id, revision))
        return hit
    text = read_solution_text(_STATE["db"], plan_id, revision)
    if text is None:
        raise ReplanError(f"plan {plan_id} has no revision {revision}", bad_input=True)
    data = parse_json(text)
    _sol, problems, schedule = document_violations(data)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ReplanError(f"the stored plan to re-plan is not valid: {problems[0]}{more}", bad_input=True)
    if schedule is None:
        raise InstanceError("routes", "a solution to re-plan needs routes (a plan)")
    return _remember((plan_id, revision), schedule, data)


def _remember(key: tuple[str, int], schedule: Schedule, data: dict[str, Any]) -> tuple[Schedule, dict[str, Any]]:
    _SCHEDULES[key] = (schedule, data)
    while len(_SCHEDULES) > _CACHE_SIZE:
        _SCHEDULES.popitem(last=False)
    return schedule, data


def replan_job(
    plan_id: str,
    revision: int,
    events: dict[str, Any],
    solver: str,
    time_limit: float,
    seed: int = 0,
    warm_start: bool = True,
    max_nodes: int | None = None,
) -> dict[str, Any]:
    """Re-plan revision ``revision`` of a stored plan after an events document: returns
    ``{solution, status, objective_s, runtime_s, replan_s}`` for revision + 1, or ``{failure}``."""
    clock = time.perf_counter()
    try:
        evs = events_from_dict(events)
        if not evs:
            raise EventError("events", "the events document lists no events; nothing to re-plan")
        schedule, data = _schedule(plan_id, revision)
        if max_nodes is not None:
            new_tasks = sum(e.type == "new_task" for e in evs)
            if schedule.instance.n + new_tasks > max_nodes:
                raise EventError(
                    "events",
                    f"{schedule.instance.n + new_tasks} tasks after these events; the server "
                    f"takes at most {max_nodes} (--max-nodes)",
                )
        engine(resolve_engine(solver)).prepare()
        new = replan(schedule, evs, solver, time_limit, seed, warm_start)
    except (EventError, InstanceError, SolveError) as exc:
        return {"failure": JobFailure("bad_input", str(exc), _field(exc))}
    except ReplanError as exc:
        return {"failure": JobFailure("bad_input" if exc.bad_input else "no_plan", str(exc))}
    doc = schedule_to_dict(new, data)
    # compact: the C encoder (json.dumps with indent runs in Python)
    text_out = json.dumps(doc, separators=(",", ":")) + "\n"
    _remember((plan_id, revision + 1), new, doc)
    return {
        "solution": text_out,
        "status": doc["status"],
        "objective_s": doc["objective_s"],
        "runtime_s": doc["runtime_s"],
        "replan_s": time.perf_counter() - clock,
    }


# ------------------------------------------------------------------ validate, explain, orders
def validate_job(data: Any) -> dict[str, Any]:
    """``beamroute validate`` of a solution document: ``{valid, violations: [{kind, message}]}``."""
    try:
        sol = solution_from_dict(data)
        problems = file_violations(sol)
    except (InstanceError, ValueError) as exc:
        return {"failure": JobFailure("bad_input", str(exc), _field(exc))}
    out: dict[str, Any] = {
        "valid": not problems and sol.plan is not None,
        "violations": [{"kind": v.kind, "message": v.message} for v in problems],
    }
    if sol.plan is None and not problems:
        out["message"] = "the solution file has no routes to validate"
    return out


def explain_job(instance: dict[str, Any], scheme: str, solver: str, time_limit: float) -> dict[str, Any]:
    """``beamroute explain``: why an instance has no plan."""
    try:
        inst: Instance = instance_from_dict(instance)
        ex = explain(inst, scheme, solver, time_limit)
    except (InstanceError, SolveError, ValueError) as exc:
        return {"failure": JobFailure("bad_input", str(exc), _field(exc))}
    return {
        "feasible": ex.feasible,
        "undecided": ex.undecided,
        "lines": ex.lines(),
        "solves": ex.solves,
        "causes": [str(c) for c in ex.causes],
        "nodes": list(ex.nodes),
        "pairs": [list(p) for p in ex.pairs],
        "windows": list(ex.windows),
    }


def orders_job(
    text: str, serials: list[str], order_prefix: str, revision: int, tasks: list[str | None] | None = None
) -> dict[str, Any]:
    """``beamroute export --format vda5050`` of a stored revision: one order per robot. Every
    revision of a plan keeps each robot's ``orderId`` and raises ``orderUpdateId`` (and
    ``headerId``) to the revision number; a named task's serve action also carries its name
    (action parameter ``task``)."""
    sol = solution_from_dict(parse_json(text))
    if sol.plan is None:
        return {"failure": JobFailure("no_plan", "the plan has no routes to send as orders")}
    try:
        orders = vda5050_orders(sol.instance, sol.plan, serials=serials, order_prefix=order_prefix, header_id=revision)
    except ValueError as exc:
        return {"failure": JobFailure("bad_input", str(exc), "serials")}
    for order in orders:
        order["orderUpdateId"] = revision
        for node in order["nodes"]:
            for action in node["actions"]:
                params = {p["key"]: p["value"] for p in action.get("actionParameters", [])}
                v = params.get("node")
                if tasks and isinstance(v, int) and 0 < v <= len(tasks) and tasks[v - 1]:
                    action["actionParameters"].append({"key": "task", "value": tasks[v - 1]})
    return {"orders": orders}


def finite_or_none(x: Any) -> float | None:
    return float(x) if isinstance(x, (int, float)) and math.isfinite(x) else None
