"""Compiling numba kernels: said on stderr when it happens, and safe from a Ctrl-C meanwhile.

Two engines compile kernels with numba (``cache=True``): the heuristic
(:func:`~beamroute.solvers.lns.search.warm_up`) and the column-generation bound's pricing
(:mod:`~beamroute.solvers.colgen.pricing`). A cold compile happens once per checkout or install
(then numba's on-disk cache loads the kernels); :func:`compiling` wraps the first call of each.
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from numba.core import event as numba_event

__all__ = ["CompileNotice", "compiling", "say", "sigint_held"]


@contextmanager
def sigint_held() -> Iterator[None]:
    """Hold a Ctrl-C that comes while numba compiles until the compilation is over, then raise it.

    An interrupt inside LLVM leaves numba's compiler state broken: the process crashed
    (SIGSEGV) or the next kernel call failed with "no compiled object yet".
    Only the main thread can set signal handlers; elsewhere nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def hold(signum: int, frame: Any) -> None:
        caught.append(signum)

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
    if caught:
        raise KeyboardInterrupt


def say(line: str) -> None:
    """One line on stderr, flushed (a pipe or a log file sees it at once)."""
    try:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):  # stderr closed: nothing to say it on
        pass


class CompileNotice(numba_event.Listener):
    """Says once on stderr that numba compiles ``what`` (about ``about_s`` seconds): numba's
    ``numba:compile`` event fires only for a real compilation, not for a kernel loaded from its
    on-disk cache. ``on_compile`` is called then too (the live progress line)."""

    def __init__(self, what: str, about_s: float, on_compile: Callable[[], None] | None = None) -> None:
        self.what = what
        self.about_s = about_s
        self.on_compile = on_compile
        self.started: float | None = None

    def on_start(self, event: numba_event.Event) -> None:
        if self.started is not None:
            return
        self.started = time.perf_counter()
        cache = getattr(getattr((event.data or {}).get("dispatcher"), "_cache", None), "_cache_path", None)
        where = f" (cached in {cache})" if cache else ""
        say(f"compiling {self.what}, first run only, about {self.about_s:g} s{where}")
        if self.on_compile is not None:
            self.on_compile()

    def on_end(self, event: numba_event.Event) -> None:
        pass

    def done(self) -> float:
        """The seconds spent compiling (0.0: none), said on stderr when there were any."""
        if self.started is None:
            return 0.0
        seconds = time.perf_counter() - self.started
        say(f"compiled {self.what} in {seconds:.1f} s; later runs load them from the cache")
        return seconds


@contextmanager
def compiling(notice: CompileNotice) -> Iterator[CompileNotice]:
    """Run the body with ``notice`` listening for numba compilations and a Ctrl-C held
    (:func:`sigint_held`); ``notice.done()`` afterwards says how long it took."""
    with numba_event.install_listener("numba:compile", notice), sigint_held():
        yield notice
