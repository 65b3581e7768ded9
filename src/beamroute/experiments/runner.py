"""Run the tasks of a sweep in parallel, checkpoint every finished task, resume.

Checkpoints: every finished task is written at once, atomically, to
``OUT/tasks/<key>.json`` where ``key`` (:meth:`~beamroute.experiments.config.Task.key`)
hashes the task's inputs. Running the same sweep again loads the finished tasks and runs
only the others, so a sweep killed at any point (SIGKILL included: a task file is either
complete or absent) resumes and ends with the same results as an uninterrupted run. Failed
tasks are recorded too (``state: failed`` with the error) and are retried on the next run.

Executors share one interface, :class:`Executor` (``run(fn, tasks)`` yields
``(task, record or exception)`` as tasks finish):

* :class:`LocalExecutor` — a process pool (spawn start method, one solver thread per worker);
* :class:`DaskExecutor` — a Dask distributed cluster (``scheduler`` address, or a
  ``LocalCluster`` of ``workers`` single-threaded worker processes);
* :class:`SerialExecutor` — in this process (debugging, tiny sweeps).

``results.csv`` holds one row per (scenario, n, run, scheme); it is rebuilt from the task
files in a fixed order, so it does not depend on the order in which tasks finished. Columns
that measure time (``runtime_s``, ``task_wall_s``) are the only ones that differ between two
runs of the same sweep.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import time
from collections.abc import Callable, Generator, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from ..formats.atomic import atomic_write_text
from .config import SweepConfig, Task
from .results_csv import CSV_COLUMNS, TIMING_COLUMNS, read_csv, records_to_rows, write_csv
from .worker import _THREAD_VARS, limit_threads, run_task

__all__ = [
    "Executor",
    "LocalExecutor",
    "DaskExecutor",
    "SerialExecutor",
    "make_executor",
    "run_sweep",
    "SweepProgress",
    "SweepOutcome",
    "load_records",
    "records_to_rows",
    "write_csv",
    "read_csv",
    "CSV_COLUMNS",
    "TIMING_COLUMNS",
]

Record = dict[str, Any]


class Executor(Protocol):
    """Runs ``fn(task)`` for every task; yields ``(task, result or exception)`` as they finish."""

    def run(self, fn: Callable[[Task], Record], tasks: list[Task]) -> Iterator[tuple[Task, Record | BaseException]]: ...

    def close(self) -> None: ...


class SerialExecutor:
    """In this process, one task after the other."""

    workers = 1

    def run(self, fn: Callable[[Task], Record], tasks: list[Task]) -> Iterator[tuple[Task, Record | BaseException]]:
        for t in tasks:
            try:
                yield t, fn(t)
            except Exception as exc:  # noqa: BLE001
                yield t, exc

    def close(self) -> None:
        pass


class LocalExecutor:
    """A process pool with the spawn start method; each worker limited to one thread.

    If a worker process dies (the pool breaks), the pool is rebuilt and the tasks that were
    in flight are resubmitted, each at most ``max_attempts`` times in all; a task still
    unfinished after that is reported with the error.

    A task that runs longer than ``task_timeout`` seconds is taken to hang: it is reported
    failed (``TimeoutError``), the pool's processes are killed, and every other unfinished
    task is resubmitted to a fresh pool — a hang costs one task, never the sweep.
    """

    def __init__(self, workers: int | None = None, max_attempts: int = 2, task_timeout: float | None = None) -> None:
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self.max_attempts = max_attempts
        self.task_timeout = task_timeout
        self._pool: ProcessPoolExecutor | None = None

    def _new_pool(self) -> ProcessPoolExecutor:
        # one thread per worker: set for the spawned children (restored here after the sweep),
        # and again by the initializer before any task imports a solver
        self._saved_env = {k: os.environ.get(k) for k in _THREAD_VARS}
        for k in _THREAD_VARS:
            os.environ[k] = "1"
        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"), initializer=limit_threads
        )

    def run(self, fn: Callable[[Task], Record], tasks: list[Task]) -> Iterator[tuple[Task, Record | BaseException]]:
        attempts = {id(t): 0 for t in tasks}
        queue = list(tasks)
        while queue:
            self._pool = self._new_pool()
            futures: dict[Future[Record], Task] = {}
            for t in queue:
                attempts[id(t)] += 1
                futures[self._pool.submit(fn, t)] = t
            queue = []
            pending = set(futures)
            broken = False
            running_since: dict[Future[Record], float] = {}
            while pending:
                done, pending = wait(
                    pending, timeout=None if self.task_timeout is None else 0.5, return_when=FIRST_COMPLETED
                )
                if self.task_timeout is not None and not done:
                    now = time.monotonic()
                    for f in pending:
                        if f.running():
                            running_since.setdefault(f, now)
                    hung = [f for f in pending if now - running_since.get(f, now) > self.task_timeout]
                    if hung:
                        for f in hung:
                            yield (
                                futures[f],
                                TimeoutError(
                                    f"task ran longer than {self.task_timeout:g} s (hung?); its worker was killed"
                                ),
                            )
                        queue = [futures[f] for f in pending if f not in hung]
                        for t in queue:
                            attempts[id(t)] -= 1  # not their fault
                        self._kill_pool()
                        broken, pending = True, set()
                        break
                if (yield from self._finished(done, futures, attempts, queue)):
                    broken = True
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
            self._restore_env()
            if not broken:
                break

    def _finished(
        self,
        done: set[Future[Record]],
        futures: dict[Future[Record], Task],
        attempts: dict[int, int],
        queue: list[Task],
    ) -> Generator[tuple[Task, Record | BaseException], None, bool]:
        """Yield ``(task, record or exception)`` for the futures in ``done``; a task whose worker
        died goes back on ``queue`` (unless it has had ``max_attempts``). Returns whether the
        pool broke."""
        broken = False
        for f in done:
            t = futures[f]
            try:
                yield t, f.result()
            except BrokenProcessPool as exc:
                broken = True
                if attempts[id(t)] < self.max_attempts:
                    queue.append(t)
                else:
                    yield t, RuntimeError(f"worker process died ({exc})")
            except Exception as exc:  # noqa: BLE001
                yield t, exc
        return broken

    def _kill_pool(self) -> None:
        """Kill the pool's worker processes (a task hangs) and drop the pool."""
        pool = self._pool
        if pool is None:
            return
        for proc in list(getattr(pool, "_processes", {}).values()):
            try:
                proc.kill()
            except (OSError, AttributeError):
                pass
        pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None

    def _restore_env(self) -> None:
        for k, v in getattr(self, "_saved_env", {}).items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        self._saved_env = {}

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
        self._restore_env()


class DaskExecutor:
    """Tasks on a Dask distributed cluster: ``scheduler`` address, or a fresh ``LocalCluster``.

    A ``LocalCluster`` gets ``workers`` worker processes (``processes=False``: threads) of one
    thread each. Needs the optional extra ``beamroute[dask]``.
    """

    def __init__(self, scheduler: str | None = None, workers: int | None = None, processes: bool = True) -> None:
        try:
            from distributed import Client, LocalCluster  # lazy: Dask is an optional extra (beamroute[dask])
        except ImportError as exc:  # pragma: no cover - depends on the extra
            raise RuntimeError("the dask executor needs the optional extra: pip install 'beamroute[dask]'") from exc
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self._cluster = None
        if scheduler:
            self.client = Client(scheduler)
        else:
            self._cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=processes,
                dashboard_address=None,
                silence_logs=40,
            )
            self.client = Client(self._cluster)

    def run(self, fn: Callable[[Task], Record], tasks: list[Task]) -> Iterator[tuple[Task, Record | BaseException]]:
        from distributed import as_completed  # lazy: Dask is an optional extra (beamroute[dask])

        if not tasks:
            return
        futures = self.client.map(fn, tasks, key=[f"beamroute-task-{t.key()}" for t in tasks], pure=False)
        owner = {f.key: t for f, t in zip(futures, tasks)}
        for f in as_completed(futures):
            t = owner[f.key]
            try:
                yield t, f.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost connection, ...
                yield t, exc
            f.release()

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(
    kind: str = "local", workers: int | None = None, scheduler: str | None = None, task_timeout: float | None = None
) -> Executor:
    """An executor by name: ``local`` (process pool), ``dask`` or ``serial``.

    ``task_timeout`` (local pool only): seconds after which a running task counts as hung.
    """
    if kind == "local":
        return LocalExecutor(workers, task_timeout=task_timeout)
    if kind == "dask":
        return DaskExecutor(scheduler, workers)
    if kind == "serial":
        return SerialExecutor()
    raise ValueError(f"unknown executor {kind!r}; use local, dask or serial")


# ------------------------------------------------------------------ checkpoints
def task_path(out: Path, task: Task) -> Path:
    return Path(out) / "tasks" / f"{task.key()}.json"


def _load(path: Path, task: Task) -> Record | None:
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if rec.get("key") != task.key() or rec.get("inputs") != task.inputs():
        return None
    return rec


def load_records(config: SweepConfig, out: str | Path) -> dict[str, Record]:
    """The task records of a sweep found under ``out/tasks`` (key → record)."""
    config = config.resolved()
    found = {}
    for t in config.tasks():
        rec = _load(task_path(Path(out), t), t)
        if rec is not None:
            found[t.key()] = rec
    return found


def _failed(task: Task, exc: BaseException) -> Record:
    return {
        "format": task.config.result_params()["format"],
        "key": task.key(),
        "inputs": task.inputs(),
        "state": "failed",
        "error": f"{type(exc).__name__}: {exc}",
    }


# ------------------------------------------------------------------ progress
class SweepProgress(Protocol):
    """What :func:`run_sweep` reports progress to: ``progress(label, total, done)`` opens a
    report of ``total`` tasks of which ``done`` are already finished (resumed); it is a context
    manager whose value is called ``advance(done, failed)`` after every task. The command
    line's bar (:class:`beamroute.cli.progress.TaskBar`) is one; the library draws nothing."""

    def __call__(self, label: str, total: int, done: int) -> AbstractContextManager[Callable[[int, int], None]]: ...


# ------------------------------------------------------------------ the sweep
@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did."""

    config: SweepConfig
    records: list[Record]
    skipped: int
    ran: int
    failed: int
    wall_s: float
    csv_path: Path | None = None
    per_task_s: list[float] = field(default_factory=list)


def run_sweep(
    config: SweepConfig,
    out: str | Path,
    *,
    executor: str | Executor = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: SweepProgress | None = None,
    csv_name: str = "results.csv",
    label: str = "reproduce",
    task_timeout: float | None = None,
) -> SweepOutcome:
    """Run (or resume) a sweep into ``out``; write ``out/tasks/*.json`` and ``out/<csv_name>``.

    ``progress``: where to report each finished task (:class:`SweepProgress`; ``None`` or
    ``False``: nowhere), under ``label``.

    ``task_timeout``: seconds after which a running task counts as hung and is recorded failed
    (local pool); default ``6 × time_limit + 300`` with a solver time limit, else no watchdog
    (an exact solve without a limit may legitimately take hours).
    """
    out = Path(out)
    config = config.resolved()
    (out / "tasks").mkdir(parents=True, exist_ok=True)
    tasks = config.tasks()
    records: dict[str, Record] = {}
    todo: list[Task] = []
    for t in tasks:
        rec = _load(task_path(out, t), t)
        if rec is not None and rec.get("state") == "done":
            records[t.key()] = rec
        else:
            todo.append(t)
    skipped = len(records)
    t0 = time.perf_counter()
    failed = 0
    if task_timeout is None:
        task_timeout = 6 * config.time_limit + 300 if config.time_limit else None
    ex = make_executor(executor, workers, scheduler, task_timeout) if isinstance(executor, str) else executor
    report = progress(label, len(tasks), skipped) if progress else nullcontext(lambda done, failed: None)
    try:
        with report as advance:
            for t, res in ex.run(run_task, todo):
                rec = res if isinstance(res, dict) else _failed(t, res)
                atomic_write_text(task_path(out, t), json.dumps(rec, indent=1, sort_keys=True) + "\n")
                records[t.key()] = rec
                failed += int(rec.get("state") != "done")
                advance(len(records), failed)
    finally:
        if isinstance(executor, str):
            ex.close()
    wall = time.perf_counter() - t0
    ordered = [records[t.key()] for t in tasks if t.key() in records]
    path = out / csv_name
    write_csv(path, records_to_rows(ordered))
    return SweepOutcome(config, ordered, skipped, len(todo), failed, wall, path)
