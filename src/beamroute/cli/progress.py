"""Live progress on stderr while a command runs: a status line for ``solve`` (elapsed time, the
engine's phase, best objective, bound, gap, iterations), a bar for ``animate`` and a spinner for
``reproduce``'s figures (its tasks have the runner's own bar).

Both draw only when stderr is a terminal and ``--quiet`` is not given, on stderr and transient
(the line disappears when the command finishes): stdout, a piped output and the ``--json``
file never see them. Nothing here changes what a command computes.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import TracebackType

from rich.console import Console
from rich.live import Live
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.spinner import Spinner
from rich.text import Text

from ..solvers.options import ProgressEvent

__all__ = ["SolveProgress", "frame_bar", "spinner", "live_enabled", "status_line", "REFRESH_PER_S"]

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
    parts = [f"{elapsed:5.1f} s", event.phase, f"best {_seconds(event.objective)}", f"bound {_seconds(event.bound)}",
             "gap —" if gap is None else f"gap {100 * gap:.2f} %"]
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
        return Text(status_line(time.perf_counter() - self._t0, event), style="cyan", no_wrap=True,
                    overflow="ellipsis")

    def __enter__(self) -> SolveProgress:
        self._t0 = time.perf_counter()
        if self.enabled:
            self._live = Live(self, console=self._console, refresh_per_second=REFRESH_PER_S, transient=True,
                              redirect_stdout=False, redirect_stderr=False)
            self._live.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None


@contextmanager
def frame_bar(total: int, description: str, enabled: bool) -> Iterator[Callable[[int, int], None]]:
    """A transient progress bar on stderr over ``total`` steps; yields ``advance(done, total)``
    (a no-op when disabled)."""
    if not enabled:
        yield lambda done, total: None
        return
    columns = (TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)

        def advance(done: int, of: int) -> None:
            bar.update(task, completed=done, total=of)
        yield advance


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

    with Live(Spinner("dots", text=_Line()), console=Console(stderr=True), refresh_per_second=REFRESH_PER_S,
              transient=True):
        yield
