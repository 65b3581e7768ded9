"""The one interruptible runner of the exact engines' blocking solve calls (HiGHS's ``run()``,
CP-SAT's ``Solve()``): a deadline, Ctrl-C and one grace rule (``docs/engines.md``, "Stopping").

The call runs in a worker thread while the calling thread waits in short polls. When the stop
becomes due — the ``deadline`` (a ``time.perf_counter()`` value) passes, or a Ctrl-C
(``KeyboardInterrupt``) reaches the waiting thread — the engine's ``stop`` hook is called (on
every poll from then on: a stop that lands before the solver has started is a no-op in CP-SAT),
and the wait ends at the latest :func:`stop_grace` seconds later. A solver still running then is
left to finish on its own (``finished = False``; the solver must not be read), and the
interpreter's exit waits for its thread (CP-SAT aborts a process that exits under a running
solve; the CLI leaves with ``os._exit``).

The thread is ours, not a library's own background solve (highspy's ``startSolve`` guards every
``Highs`` with one class-wide lock, so a solve left running would block every later one).
"""

from __future__ import annotations

import atexit
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ["STOP_GRACE_S", "GRACE_SHARE", "POLL_S", "Outcome", "stop_grace", "run_interruptible"]

T = TypeVar("T")

#: the most seconds the runner waits for a solve to return once its stop is due (deadline or
#: Ctrl-C); :func:`stop_grace` lowers it for short time limits.
STOP_GRACE_S = 0.5
#: the share of the time limit the grace may take at most (the limit is honoured within 10 %).
GRACE_SHARE = 0.02
#: seconds between two looks of the waiting thread at the running solve (how soon a Ctrl-C or
#: the deadline reaches the engine's stop hook).
POLL_S = 0.05


def stop_grace(time_limit: float | None) -> float:
    """The grace rule, the same for a deadline and a Ctrl-C: :data:`STOP_GRACE_S`, at most
    :data:`GRACE_SHARE` of ``time_limit`` (seconds; ``None``: no time limit)."""
    return STOP_GRACE_S if time_limit is None else min(STOP_GRACE_S, GRACE_SHARE * float(time_limit))


@dataclass(frozen=True)
class Outcome(Generic[T]):
    """How a run ended: ``value`` (what the call returned; ``None`` when it did not finish),
    ``interrupted`` (a Ctrl-C came while it ran) and ``finished`` (it returned in time)."""

    value: T | None
    interrupted: bool
    finished: bool


def run_interruptible(
    work: Callable[[], T],
    stop: Callable[[], None],
    deadline: float | None = None,
    grace: float = STOP_GRACE_S,
    name: str = "beamroute-solve",
) -> Outcome[T]:
    """Run ``work()`` in a worker thread named ``name``; call ``stop()`` once the ``deadline``
    passes or a Ctrl-C comes, and give up waiting ``grace`` seconds later.

    An exception raised by ``work`` is raised here. A Ctrl-C is not re-raised: the caller reads
    :attr:`Outcome.interrupted` and decides (an engine returns its best plan so far).
    """
    box: dict = {}
    done = threading.Event()  # not Thread.join: a KeyboardInterrupt inside join() can leave
    # is_alive() False while the thread still runs (CPython 3.11)

    def run() -> None:
        try:
            box["value"] = work()
        except BaseException as exc:  # pragma: no cover - re-raised below
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=run, daemon=True, name=name).start()
    interrupted = False
    give_up = math.inf
    while not done.is_set():
        try:
            done.wait(POLL_S)
        except KeyboardInterrupt:
            interrupted = True
        try:
            now = time.perf_counter()
            if interrupted or (deadline is not None and now >= deadline):
                stop()
                give_up = min(give_up, now + grace)
                if now >= give_up and not done.is_set():
                    atexit.register(done.wait)
                    return Outcome(None, interrupted, False)
        except KeyboardInterrupt:  # a second Ctrl-C while stopping: the next poll stops again
            interrupted = True
    if "error" in box:
        raise box["error"]
    return Outcome(box["value"], interrupted, True)
