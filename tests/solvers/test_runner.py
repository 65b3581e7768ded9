"""The exact engines' one interruptible runner: a finished call, its error, the deadline's stop
hook and the grace, a Ctrl-C while the call runs."""

from __future__ import annotations

import threading
import time

import pytest

from beamroute.solvers.runner import GRACE_SHARE, STOP_GRACE_S, run_interruptible, stop_grace


def test_a_call_that_returns_in_time_gives_its_value_and_no_stop():
    stops: list[float] = []
    out = run_interruptible(lambda: 42, lambda: stops.append(time.perf_counter()), deadline=None)
    assert (out.value, out.interrupted, out.finished) == (42, False, True) and stops == []


def test_an_error_of_the_call_is_raised_in_the_caller():
    def boom() -> None:
        raise RuntimeError("solver broke")

    with pytest.raises(RuntimeError, match="solver broke"):
        run_interruptible(boom, lambda: None)


def test_the_deadline_calls_the_stop_hook_and_a_stopped_call_returns_its_value():
    release = threading.Event()
    out = run_interruptible(lambda: release.wait(10) and "stopped", release.set, deadline=time.perf_counter())
    assert (out.value, out.interrupted, out.finished) == ("stopped", False, True)


def test_a_call_that_ignores_its_stop_is_given_up_after_the_grace():
    release = threading.Event()
    stops = []
    t0 = time.perf_counter()
    try:
        out = run_interruptible(lambda: release.wait(10), lambda: stops.append(1), deadline=t0, grace=0.2)
    finally:
        release.set()
    waited = time.perf_counter() - t0
    assert (out.value, out.finished) == (None, False) and len(stops) >= 2  # the hook again on every poll
    assert 0.2 <= waited < 5.0


def test_ctrl_c_while_waiting_stops_the_call_and_says_interrupted(sigint_handled):
    import _thread

    release = threading.Event()
    timer = threading.Timer(0.2, _thread.interrupt_main)
    timer.start()
    try:
        out = run_interruptible(lambda: release.wait(10) and "kept", release.set, deadline=None)
    finally:
        timer.cancel()
        release.set()
    assert (out.value, out.interrupted, out.finished) == ("kept", True, True)


def test_one_grace_rule_for_every_engine():
    assert stop_grace(None) == STOP_GRACE_S
    assert stop_grace(1.0) == pytest.approx(GRACE_SHARE)
    assert stop_grace(1e6) == STOP_GRACE_S
