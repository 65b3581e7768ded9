"""The service's workers (``docs/service.md``, "Concurrency"): a process pool of ``--workers``
solve processes and one more process for re-plans, validation and orders — so an event is
answered in its re-plan time while long solves run — and the bookkeeping around them: the
bounded queue (:class:`QueueFull`: 429), stopping a job, progress and best plans written to the
store, the subscribers of ``/stream``, and the numbers of ``/metrics``.

Nothing here solves: the pools run :mod:`.jobs`, and the event loop only awaits their futures.
"""

from __future__ import annotations

import asyncio
import json
import multiprocessing
import os
import queue as queue_mod
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import jobs
from .config import ServiceConfig
from .store import TERMINAL, Store

__all__ = ["Manager", "QueueFull", "Histogram"]


class QueueFull(Exception):
    """The queue of solves is full: answer 429 with ``Retry-After`` (:attr:`retry_after` seconds)."""

    def __init__(self, retry_after: int):
        self.retry_after = retry_after
        super().__init__(f"the server is solving its limit of plans; retry in {retry_after} s")


@dataclass
class Histogram:
    """A Prometheus histogram (seconds): cumulative buckets, sum and count."""

    buckets: tuple[float, ...]
    counts: list[int] = field(default_factory=list)
    total: float = 0.0
    n: int = 0

    def __post_init__(self) -> None:
        self.counts = [0] * len(self.buckets)

    def observe(self, seconds: float) -> None:
        self.n += 1
        self.total += seconds
        for k, b in enumerate(self.buckets):
            if seconds <= b:
                self.counts[k] += 1

    def lines(self, name: str, help_text: str) -> list[str]:
        out = [f"# HELP {name} {help_text}", f"# TYPE {name} histogram"]
        out += [f'{name}_bucket{{le="{b:g}"}} {c}' for b, c in zip(self.buckets, self.counts)]
        out += [f'{name}_bucket{{le="+Inf"}} {self.n}', f"{name}_sum {self.total:.6f}", f"{name}_count {self.n}"]
        return out


class Manager:
    """The pools and the jobs in them; create it, :meth:`start` it inside the event loop."""

    def __init__(self, config: ServiceConfig, store: Store):
        self.config, self.store = config, store
        self.loop: asyncio.AbstractEventLoop | None = None
        self._ctx = multiprocessing.get_context("spawn")  # no fork of a threaded server
        self._queue: Any = None
        self._stop_dir = ""
        self._solve: ProcessPoolExecutor | None = None
        self._client: Any = None  # a distributed.Client with --executor dask
        self._light: ProcessPoolExecutor | None = None
        self._futures: dict[str, Future] = {}  # plan id → its solve
        self._pids: dict[str, int] = {}  # plan id → the worker solving it
        self._best: dict[str, float] = {}  # plan id → the objective of its best plan so far
        self._subscribers: dict[str, set[asyncio.Queue]] = {}
        self._replan_locks: dict[str, asyncio.Lock] = {}
        self._listener: threading.Thread | None = None
        self._lock = threading.Lock()
        self._closing = False
        self.solve_seconds = Histogram((0.5, 1, 2, 5, 10, 30, 60, 120, 300, 600))
        self.replan_seconds = Histogram((0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1, 2, 5, 10))
        self.rejected = 0  # 429s
        #: called as ``listener(plan_id, kind)`` on every notification (any thread): the fleet link
        self.listeners: list[Callable[[str, str], None]] = []

    # ------------------------------------------------------------------ life cycle
    async def start(self) -> None:
        self.loop = asyncio.get_running_loop()
        self._queue = self._ctx.Queue()
        self._stop_dir = tempfile.mkdtemp(prefix="beamroute-stop-")
        self._light = self._pool(1)
        if self.config.executor == "dask":
            self._client = await asyncio.to_thread(_dask_client, str(self.config.scheduler))
        else:
            self._solve = self._pool(self.config.workers)
        self._listener = threading.Thread(target=self._listen, name="beamroute-service-progress", daemon=True)
        self._listener.start()
        # start every worker now (the pool spawns lazily) and load the engines there
        warm = [self._light.submit(jobs.warm)]
        if self._solve is not None:
            warm += [self._solve.submit(jobs.warm) for _ in range(self.config.workers)]
        for fut in warm:
            fut.add_done_callback(lambda f: f.exception())

    def _pool(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            workers,
            mp_context=self._ctx,
            initializer=jobs.init_worker,
            initargs=(self._queue, self._stop_dir, str(self.store.path)),
        )

    async def close(self) -> None:
        """Stop the running solves (their best plans are kept) and the pools."""
        self._closing = True
        running = [pid for pid in list(self._futures)]
        for plan_id in running:
            self.stop(plan_id)
        deadline = time.monotonic() + 10
        while any(not f.done() for f in list(self._futures.values())) and time.monotonic() < deadline:
            await asyncio.sleep(0.1)
        for pool in (self._solve, self._light):
            if pool is not None:
                pool.shutdown(wait=False, cancel_futures=True)
        if self._client is not None:
            await asyncio.to_thread(self._client.close)
        if self._queue is not None:
            self._queue.put(None)
        shutil.rmtree(self._stop_dir, ignore_errors=True)
        self.store.recover()  # anything not finished: stopped, best plan kept

    # ------------------------------------------------------------------ solves
    def active(self) -> int:
        """Solves queued or running."""
        with self._lock:
            return sum(not f.done() for f in self._futures.values())

    def check_room(self) -> None:
        """Raise :class:`QueueFull` when ``--max-jobs`` solves are queued or running."""
        if self.active() >= self.config.max_jobs:
            self.rejected += 1
            raise QueueFull(max(1, min(60, int(self.config.default_time_limit_s))))

    def submit_plan(self, plan_id: str, request: dict[str, Any]) -> None:
        """Queue the solve of a stored plan (its row exists, state ``queued``)."""
        self.check_room()
        fut = self._submit_solve(jobs.solve_job, plan_id, request)
        with self._lock:
            self._futures[plan_id] = fut
        fut.add_done_callback(lambda f: self._solved(plan_id, f))
        self._notify(plan_id, "state")  # queued (the fleet link subscribes to a live plan's vehicles now)

    def _submit_solve(self, fn: Callable[..., Any], *args: Any) -> Any:
        """A solve (or explain) job: to the Dask cluster, or the solve pool. Both futures have
        ``done``, ``cancel``, ``cancelled``, ``exception``, ``result``, ``add_done_callback``."""
        if self._client is not None:
            return self._client.submit(fn, *args, pure=False)
        assert self._solve is not None
        return self._submit(self._solve, fn, *args)

    def _submit(self, pool: ProcessPoolExecutor, fn: Callable[..., Any], *args: Any) -> Future:
        try:
            return pool.submit(fn, *args)
        except BrokenProcessPool:  # a worker died (killed, out of memory): a new pool
            new = self._pool(self.config.workers if pool is self._solve else 1)
            if pool is self._solve:
                self._solve = new
            else:
                self._light = new
            return new.submit(fn, *args)

    def _solved(self, plan_id: str, fut: Future) -> None:
        """A solve ended (a pool thread): its final plan, state and time into the store."""
        with self._lock:
            self._pids.pop(plan_id, None)
            self._best.pop(plan_id, None)
        try:
            os.unlink(os.path.join(self._stop_dir, plan_id))
        except OSError:
            pass
        if fut.cancelled():
            self.store.set_state(
                plan_id,
                "stopped",
                "stopped before it started"
                if self._client is None
                else "stopped (on a Dask cluster a stopped solve is abandoned, its plan not kept)",
                only_from=("queued", "running"),
            )
        else:
            exc = fut.exception()
            if exc is not None and self._closing:  # the server is stopping (its workers signalled with it)
                self.store.set_state(
                    plan_id,
                    "stopped",
                    "the server stopped while this plan was solved"
                    + ("; its best plan so far is kept" if self.store.latest_status(plan_id) else ""),
                    only_from=("queued", "running"),
                )
            elif exc is not None:
                why = (
                    "a worker process died (killed or out of memory)"
                    if isinstance(exc, BrokenProcessPool)
                    else f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())[:300]}"
                )
                self.store.set_state(plan_id, "failed", why, only_from=("queued", "running"))
            else:
                self._finish(plan_id, fut.result())
        with self._lock:  # the future holds the solution text: let it go
            self._futures.pop(plan_id, None)
        self._notify(plan_id, "state")

    def _finish(self, plan_id: str, out: dict[str, Any]) -> None:
        if "failure" in out:
            self.store.set_state(plan_id, "failed", out["failure"].message)
            return
        solve_s = float(out.get("solve_s", 0.0))
        self.solve_seconds.observe(solve_s)
        if out.get("solution") is not None and out.get("has_plan", True):
            self.store.put_first(plan_id, out["solution"], out["status"], out.get("objective_s"), solve_s)
            self._notify(plan_id, "plan")
        elif out.get("solution") is not None and self.store.latest(plan_id) is None:
            self.store.put_first(plan_id, out["solution"], out["status"], None, solve_s)
        if out.get("stopped"):
            self.store.set_state(
                plan_id,
                "stopped",
                "stopped; the best plan so far is kept"
                if self.store.latest(plan_id) is not None
                else "stopped before a plan was found",
                solve_s=solve_s,
            )
        elif out.get("has_plan", True) and out.get("solution") is not None:
            self.store.set_state(plan_id, "done", out.get("message", ""), solve_s=solve_s)
        else:
            msg = out.get("message") or "no plan was found"
            self.store.set_state(plan_id, "failed", f"no plan: {msg}", solve_s=solve_s)

    def stop(self, plan_id: str) -> bool:
        """Stop a plan's solve: a queued one never starts, a running one ends its search and
        keeps its best plan. Returns whether there was a solve to stop."""
        with self._lock:
            fut = self._futures.get(plan_id)
        if fut is None or fut.done():
            return False
        if self._client is not None:  # Dask: no signal reaches a task; the future is dropped
            fut.cancel()
            return True
        Path(self._stop_dir, plan_id).touch()
        if fut.cancel():
            return True
        if self.loop is not None:
            self.loop.call_soon_threadsafe(lambda: asyncio.ensure_future(self._interrupt(plan_id, fut)))
        return True

    async def _interrupt(self, plan_id: str, fut: Future) -> None:
        """SIGINT to the worker until the job ends (the handler acts once, for this job only)."""
        deadline = time.monotonic() + 60
        while not fut.done() and time.monotonic() < deadline:
            pid = self._pids.get(plan_id)
            if pid is not None:
                try:
                    os.kill(pid, signal.SIGINT)
                except OSError:
                    pass
            await asyncio.sleep(0.2)

    def _listen(self) -> None:
        """Messages from the workers: a job started (its process), progress, a best plan so far."""
        while True:
            try:
                msg = self._queue.get()
            except (EOFError, OSError, ValueError):
                return
            except queue_mod.Empty:  # pragma: no cover
                continue
            if msg is None:
                return
            try:
                self._message(msg)
            except Exception:  # noqa: BLE001 — one bad message must not end the listener
                continue

    def _message(self, msg: tuple[Any, ...]) -> None:
        kind, plan_id = msg[0], msg[1]
        with self._lock:
            fut = self._futures.get(plan_id)
        if fut is None or fut.done():  # a late message of a finished job: its final plan stands
            return
        if kind == "started":
            with self._lock:
                self._pids[plan_id] = int(msg[2])
            if self.store.set_state(plan_id, "running", "", only_from=("queued",)):
                self._notify(plan_id, "state")
        elif kind == "progress":
            self.store.set_progress(plan_id, msg[2])
            self._notify(plan_id, "progress", msg[2])
        elif kind == "best":
            text, status, objective = msg[2], msg[3], msg[4]
            with self._lock:
                better = objective is not None and objective < self._best.get(plan_id, float("inf"))
                if better:
                    self._best[plan_id] = objective
            if better and self.store.put_first(plan_id, text, status, objective, None):
                self._notify(plan_id, "plan")

    # ------------------------------------------------------------------ light jobs
    async def light(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run a re-plan, validation or orders job in the light process and await it."""
        assert self._light is not None
        fut = self._submit(self._light, fn, *args)
        try:
            return await asyncio.wrap_future(fut)
        except BrokenProcessPool:  # the process died (killed, out of memory): a new one for the next call
            if self._light is not None and not self._closing:
                self._light = self._pool(1)
            raise

    async def solve_pool(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run a job (``explain``) where solves run, counted against ``--max-jobs``."""
        self.check_room()
        fut = self._submit_solve(fn, *args)
        key = f"_job-{id(fut)}"
        with self._lock:
            self._futures[key] = fut
        try:
            if self._client is not None:
                return await asyncio.to_thread(fut.result)
            return await asyncio.wrap_future(fut)
        finally:
            with self._lock:
                self._futures.pop(key, None)

    def replan_lock(self, plan_id: str) -> asyncio.Lock:
        """One re-plan at a time per plan (each starts from the latest revision)."""
        return self._replan_locks.setdefault(plan_id, asyncio.Lock())

    def running(self, plan_id: str) -> bool:
        """The plan's solve is queued or running, or has ended and its plan is not stored yet
        (its entry goes when :meth:`_solved` has stored everything)."""
        with self._lock:
            return plan_id in self._futures

    # ------------------------------------------------------------------ stream
    def subscribe(self, plan_id: str) -> asyncio.Queue:
        q: asyncio.Queue = asyncio.Queue(maxsize=256)
        self._subscribers.setdefault(plan_id, set()).add(q)
        return q

    def unsubscribe(self, plan_id: str, q: asyncio.Queue) -> None:
        subs = self._subscribers.get(plan_id)
        if subs is not None:
            subs.discard(q)
            if not subs:
                self._subscribers.pop(plan_id, None)

    def _notify(self, plan_id: str, kind: str, data: Any = None) -> None:
        """Tell the plan's ``/stream`` subscribers and the listeners (from any thread)."""
        for listener in list(self.listeners):
            try:
                listener(plan_id, kind)
            except Exception:  # noqa: BLE001 — a listener's bug must not break the service
                pass
        if self.loop is None or plan_id not in self._subscribers:
            return

        def put() -> None:
            for q in list(self._subscribers.get(plan_id, ())):
                try:
                    q.put_nowait((kind, data))
                except asyncio.QueueFull:  # a client that does not read: it gets the latest on its next read
                    pass

        try:
            self.loop.call_soon_threadsafe(put)
        except RuntimeError:  # the loop is closed
            pass

    def notify_revision(self, plan_id: str, revision: int) -> None:
        self._notify(plan_id, "revision", revision)

    # ------------------------------------------------------------------ metrics
    def metrics(self) -> str:
        """The Prometheus text exposition of the service's numbers."""
        counts = self.store.counts_by_state()
        lines = ["# HELP beamroute_plans Plans stored, by the state of their solve.", "# TYPE beamroute_plans gauge"]
        lines += [f'beamroute_plans{{state="{s}"}} {n}' for s, n in counts.items()]
        lines += [
            "# HELP beamroute_jobs_active Solves queued or running.",
            "# TYPE beamroute_jobs_active gauge",
            f"beamroute_jobs_active {self.active()}",
            "# HELP beamroute_jobs_rejected_total Requests refused with 429 (queue full).",
            "# TYPE beamroute_jobs_rejected_total counter",
            f"beamroute_jobs_rejected_total {self.rejected}",
            "# HELP beamroute_workers Processes of the solve pool.",
            "# TYPE beamroute_workers gauge",
            f"beamroute_workers {self.config.workers}",
        ]
        lines += self.solve_seconds.lines("beamroute_solve_seconds", "Wall time of each plan's solve.")
        lines += self.replan_seconds.lines(
            "beamroute_replan_seconds", "Latency of each event from request to stored revision."
        )
        return "\n".join(lines) + "\n"


def _dask_client(address: str) -> Any:
    """A client of the Dask cluster at ``address`` (its workers need beamroute installed)."""
    import distributed  # lazy: the dask extra, only with --executor dask

    return distributed.Client(address, timeout=30)


def is_terminal(state: str) -> bool:
    return state in TERMINAL


def dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"))
