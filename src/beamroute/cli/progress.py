"""Live progress on stderr while a command runs: a status line for ``solve`` (elapsed time, the
engine's phase, best objective, bound, gap, iterations), one bar over countable steps
(:class:`TaskBar`: ``reproduce``'s tasks through the runner's ``progress=``, ``animate``'s frames)
and a spinner for ``reproduce``'s figures.

They draw only when stderr is a terminal and ``-q/--quiet`` is not given, on stderr (the status
line, the frames' bar and the spinner are transient: they disappear when the command finishes);
off a terminal only a sweep's bar prints, a plain line every 30 s. stdout, a piped output and
the ``--json`` file never see them. Nothing here changes what a command computes.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import TracebackType
from typing import TYPE_CHECKING

from rich.console import Console
from rich.live import Live
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.spinner import Spinner
from rich.text import Text

from ..solvers.options import ProgressEvent

if TYPE_CHECKING:
    from ..experiments.runner import SweepProgress

__all__ = ["SolveProgress", "TaskBar", "frame_bar", "spinner", "live_enabled", "status_line", "REFRESH_PER_S"]

#: redraws of the live line per second (the engines report at most every 0.2 s)
REFRESH_PER_S = 4


def live_enabled(quiet: bool) -> bool:
    """Draw live progress: stderr is a terminal and ``--quiet`` was not given."""
    try:
        return not quiet and sys.stderr.isatty()
    except (AttributeError, ValueError):  # a closed or replaced stderr
        return False


def _seconds(v: float | None) -> str:
    return "—" if v is None else f"{v + 0.0:.3f}"  # + 0.0: no "-0.000"


def status_line(elapsed: float, event: ProgressEvent | None) -> str:
    """The progress line: ``12.3 s | cpsat round 2 (time) | best 61.466 | bound 60.100 | gap
    2.22 % | it 1450`` (objective and bound in seconds); before the first event only the
    elapsed time."""
    if event is None:
        return f"{elapsed:5.1f} s | starting (loading the engine)"
    gap = event.gap
    parts = [
        f"{elapsed:5.1f} s",
        event.phase,
        f"best {_seconds(event.objective)}",
        f"bound {_seconds(event.bound)}",
        "gap —" if gap is None else f"gap {100 * gap:.2f} %",
    ]
    if event.iterations is not None:
        parts.append(f"it {event.iterations}")
    return " | ".join(parts)


class SolveProgress:
    """The ``solve`` status line: a context manager whose instance is the ``progress`` callback
    of :class:`~beamroute.solvers.SolveOptions` (``None`` via :attr:`callback` when disabled).

    The engines may call it from a solver thread; it only stores the event, and rich's refresh
    thread redraws the line :data:`REFRESH_PER_S` times a second (the elapsed time ticks even
    between events).
    """

    def __init__(self, enabled: bool, console: Console | None = None):
        self.enabled = enabled
        self._console = console or Console(stderr=True, highlight=False)
        self._event: ProgressEvent | None = None
        self._lock = threading.Lock()
        self._t0 = time.perf_counter()
        self._live: Live | None = None
        self.events = 0

    @property
    def callback(self) -> Callable[[ProgressEvent], None] | None:
        """The callback to pass to ``solve`` (``None`` when nothing is drawn)."""
        return self if self.enabled else None

    def __call__(self, event: ProgressEvent) -> None:
        with self._lock:
            self._event = event
            self.events += 1

    def __rich__(self) -> Text:
        with self._lock:
            event = self._event
        return Text(status_line(time.perf_counter() - self._t0, event), style="cyan", no_wrap=True, overflow="ellipsis")

    def __enter__(self) -> SolveProgress:
        self._t0 = time.perf_counter()
        if self.enabled:
            self._live = Live(
                self,
                console=self._console,
                refresh_per_second=REFRESH_PER_S,
                transient=True,
                redirect_stdout=False,
                redirect_stderr=False,
            )
            self._live.start()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None


class TaskBar:
    """One progress bar on stderr over countable steps (a sweep's tasks, a video's frames).

    On a terminal a rich bar (done / total, rate, time left, elapsed, failures); elsewhere, with
    ``plain_every`` set, a plain line every ``plain_every`` seconds and at the end (a log keeps
    a sweep's progress); nothing when disabled. A context manager whose value is the
    ``advance(done, failed)`` callback; :meth:`for_sweep` is the factory ``run_sweep`` takes
    (:class:`~beamroute.experiments.runner.SweepProgress`).
    """

    def __init__(
        self,
        label: str,
        total: int,
        done: int = 0,
        *,
        enabled: bool = True,
        unit: str = "tasks",
        transient: bool = False,
        plain_every: float | None = 30.0,
        console: Console | None = None,
    ):
        self.label, self.total, self.done, self.start_done = label, total, done, done
        self.unit, self.transient, self.plain_every = unit, transient, plain_every
        self.failed = 0
        self.enabled = enabled
        self._console = console or Console(stderr=True)
        self._bar: Progress | None = None
        self._t0 = self._last = time.perf_counter()
        self._printed: int | None = None

    @classmethod
    def for_sweep(cls, enabled: bool) -> SweepProgress | None:
        """The ``progress=`` of :func:`~beamroute.experiments.runner.run_sweep` (``None``: quiet)."""

        def open_bar(label: str, total: int, done: int) -> TaskBar:
            return cls(label, total, done)

        return open_bar if enabled else None

    def _rate(self) -> float:
        dt = time.perf_counter() - self._t0
        return (self.done - self.start_done) / dt if dt > 0 else 0.0

    def __enter__(self) -> Callable[[int, int], None]:
        self._t0 = self._last = time.perf_counter()
        if not self.enabled:
            return self.advance
        if self._console.is_terminal:
            self._bar = Progress(
                TextColumn("{task.description}", markup=False),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[rate]}"),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                TextColumn("elapsed"),
                TimeElapsedColumn(),
                TextColumn("{task.fields[failed]}"),
                console=self._console,
                transient=self.transient,
            )
            self._bar.start()
            self._id = self._bar.add_task(self.label, total=self.total, completed=self.done, rate="", failed="")
        elif self.plain_every is not None:
            self._line(force=True)
        return self.advance

    def advance(self, done: int, failed: int = 0, total: int | None = None) -> None:
        """``done`` of the steps finished (``failed`` of them failed; ``total`` a new total)."""
        self.done, self.failed = done, failed
        if total is not None:
            self.total = total
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(
                self._id,
                completed=self.done,
                total=self.total,
                rate=f"{self._rate():.2f} {self.unit}/s",
                failed=f"failed {self.failed}" if self.failed else "",
            )
        elif self.plain_every is not None:
            self._line()

    def _line(self, force: bool = False) -> None:
        now = time.perf_counter()
        assert self.plain_every is not None
        if not force and now - self._last < self.plain_every and self.done < self.total:
            return
        self._last, self._printed = now, self.done
        rate = self._rate()
        eta = (self.total - self.done) / rate if rate > 0 else math.inf
        eta_s = "?" if not math.isfinite(eta) else time.strftime("%H:%M:%S", time.gmtime(eta))
        print(
            f"{self.label}: {self.done}/{self.total} {self.unit}, {rate:.2f} {self.unit}/s, ETA {eta_s}, "
            f"elapsed {now - self._t0:.0f} s, failed {self.failed}",
            file=sys.stderr,
            flush=True,
        )

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
        elif self.enabled and self.plain_every is not None and self._printed != self.done:
            self._line(force=True)


@contextmanager
def frame_bar(total: int, description: str, enabled: bool) -> Iterator[Callable[[int, int], None]]:
    """A transient :class:`TaskBar` of frames on stderr (a terminal only); yields
    ``advance(done, total)`` (a no-op when disabled)."""
    bar = TaskBar(description, total, enabled=enabled, unit="frames", transient=True, plain_every=None)
    with bar:
        yield lambda done, of: bar.advance(done, total=of)


@contextmanager
def spinner(text: str, enabled: bool) -> Iterator[None]:
    """A transient spinner with ``text`` and the elapsed time on stderr while a step without
    countable parts runs (``reproduce`` writing its figures); nothing when disabled."""
    if not enabled:
        yield
        return
    t0 = time.perf_counter()

    class _Line:
        def __rich__(self) -> Text:
            return Text(f"{text} ({time.perf_counter() - t0:.0f} s)", style="cyan")

    with Live(
        Spinner("dots", text=_Line()), console=Console(stderr=True), refresh_per_second=REFRESH_PER_S, transient=True
    ):
        yield
