"""Stopping is honoured everywhere, tested without timing: the HiGHS callbacks and
the deadline logic, the waits that give up on a solve that does not return, the heuristic's
no-improvement stop and its CP-SAT bound inside the limit."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from beamroute import Status, generate, solve, validate
from beamroute.solvers import Termination
from beamroute.solvers.lns.params import DEFAULT_ITERATIONS, DEFAULT_NO_IMPROVEMENT, LNSParams
from beamroute.solvers.lns.search import _search_limit
from beamroute.solvers.options import SolveError
from beamroute.solvers.result import map_status


class _Event:
    """A stand-in for highspy's callback event: ``interrupt()`` and ``data_out``."""

    def __init__(self, data_out=None):
        self.interrupted = False
        self.data_out = data_out

    def interrupt(self, value: bool = True) -> None:
        self.interrupted = value


def test_watch_interrupts_only_when_due():
    from beamroute.solvers.milp import _Watch

    w = _Watch(deadline=None)
    e = _Event()
    w.on_check(e)
    assert not e.interrupted and w.checks == 1
    w.stop = True  # a Ctrl-C
    w.on_check(e)
    assert e.interrupted and w.checks == 2
    late = _Watch(deadline=time.perf_counter() - 1.0)
    e2 = _Event()
    late.on_check(e2)
    assert e2.interrupted and late.due()
    assert not _Watch(deadline=time.perf_counter() + 3600.0).due()


def test_watch_keeps_a_copy_of_the_improving_solution():
    from beamroute.solvers.milp import _Watch

    class Out:
        mip_solution = [0.0, 1.0, 1.0]
        objective_function_value = 12.5
        mip_dual_bound = 10.0

    w = _Watch(deadline=None)
    w.on_solution(_Event(Out()))
    Out.mip_solution[1] = 7.0  # HiGHS reuses its buffer: the watch must hold a copy
    assert w.x.tolist() == [0.0, 1.0, 1.0] and w.objective == 12.5 and w.bound == 10.0


class _StuckHighs:
    """A HiGHS whose ``run()`` ignores every stop until released (as its presolve does)."""

    class _Hook(list):
        def __iadd__(self, fn):
            self.append(fn)
            return self

    def __init__(self):
        self.release = threading.Event()
        self.cbSimplexInterrupt, self.cbIpmInterrupt = self._Hook(), self._Hook()
        self.cbMipInterrupt, self.cbMipImprovingSolution = self._Hook(), self._Hook()

    def run(self):
        self.release.wait(60)
        return "kOk"


def test_run_interruptible_gives_up_on_a_solve_that_ignores_the_deadline():
    from beamroute.solvers.milp import _run_interruptible, _Watch

    h = _StuckHighs()
    watch = _Watch(deadline=time.perf_counter())  # due at once
    try:
        finished, interrupted = _run_interruptible(h, watch, grace=0.0)
    finally:
        h.release.set()
    assert (finished, interrupted) == (False, False)
    # the deadline and Ctrl-C checks and the incumbent are wired into HiGHS's callbacks
    assert h.cbSimplexInterrupt == [watch.on_check] and h.cbIpmInterrupt == [watch.on_check]
    assert h.cbMipInterrupt == [watch.on_check] and h.cbMipImprovingSolution == [watch.on_solution]


@pytest.mark.slow
def test_milp_callbacks_are_called_and_the_callback_incumbent_is_the_plan():
    from beamroute.solvers.milp import (
        STOP_GRACE_S,
        _abandoned_result,
        _highs_for,
        _run_interruptible,
        _Watch,
        build_milp,
    )
    from beamroute.solvers.options import SolveOptions
    from beamroute.solvers.params import MILPParams
    from beamroute.solvers.result import Result

    inst = generate("A", 6, 2, seed=3)
    r = solve(inst, "ca", "milp")
    assert r.status is Status.OPTIMAL and r.stats.callback_checks > 0 and not r.stats.abandoned
    model = build_milp(inst, "ca")
    h = _highs_for(model, SolveOptions(), MILPParams())
    watch = _Watch(deadline=None)
    assert _run_interruptible(h, watch) == (True, False)
    assert watch.x is not None and watch.x.shape == model.c.shape  # columns of the original model
    base = Result(status=Status.ERROR, termination=Termination.ERROR, scheme="ca", solver="milp-highs")
    kept = _abandoned_result(inst, model, watch, base, interrupted=True)
    assert kept.status is Status.FEASIBLE and kept.termination is Termination.INTERRUPTED
    assert validate(inst, kept.plan, "ca") == [] and kept.objective == pytest.approx(r.objective)
    assert str(STOP_GRACE_S) in kept.message or f"{STOP_GRACE_S:g}" in kept.message


def test_milp_past_its_deadline_is_an_honest_time_limit():
    r = solve(generate("A", 14, 3, seed=2), "ca", "milp", time_limit=1e-6)
    assert r.termination is Termination.TIME_LIMIT
    assert r.status in (Status.FEASIBLE, Status.TIME_LIMIT_NO_SOLUTION)
    assert (r.plan is None) == (r.status is Status.TIME_LIMIT_NO_SOLUTION)


class _StuckSolver:
    """A CP-SAT solver whose ``Solve`` ignores ``StopSearch`` until released."""

    class _P:
        catch_sigint_signal = True

    def __init__(self):
        self.parameters = self._P()
        self.release = threading.Event()
        self.stops = 0

    def Solve(self, model, callback=None):  # noqa: N802 - CP-SAT's name
        self.release.wait(60)
        return 4

    def StopSearch(self):  # noqa: N802
        self.stops += 1


def test_cpsat_run_stops_at_the_deadline_and_gives_up_after_the_grace():
    from ortools.sat.python import cp_model

    from beamroute.solvers.cpsat.rounds import _run
    from beamroute.solvers.runner import stop_grace

    s = _StuckSolver()
    try:
        status, interrupted, finished = _run(s, None, time.perf_counter(), grace=0.0)
    finally:
        s.release.set()
    assert (status, interrupted, finished) == (cp_model.UNKNOWN, False, False)
    assert s.stops >= 1 and s.parameters.catch_sigint_signal is False
    assert stop_grace(None) == 0.5 and stop_grace(5.0) == pytest.approx(0.1) and stop_grace(100.0) == 0.5


# ------------------------------------------------------------------ the heuristic
def test_no_improvement_stop_ends_a_huge_time_limit():
    inst = generate("A", 8, 2, seed=1)
    r = solve(inst, "ca", "heuristic", time_limit=1e20, params={"no_improvement": 300})
    assert r.termination is Termination.NO_IMPROVEMENT and r.status is Status.FEASIBLE
    assert r.stats.iterations >= 300 and "no new best in the last 300" in r.message
    assert validate(inst, r.plan, "ca") == []


def test_no_improvement_default_never_cuts_an_iteration_budget_short():
    assert DEFAULT_NO_IMPROVEMENT > DEFAULT_ITERATIONS and DEFAULT_NO_IMPROVEMENT > 300  # the golden corpus' budgets
    inst = generate("A", 10, 3, seed=0)
    runs = [
        solve(inst, "ca", "heuristic", params={"iterations": 300, "no_improvement": k})
        for k in (DEFAULT_NO_IMPROVEMENT, 0)
    ]
    assert runs[0].termination is Termination.ITERATION_LIMIT and runs[0].stats.iterations == 300
    assert runs[0].plan.routes == runs[1].plan.routes and runs[0].plan.start == runs[1].plan.start
    assert runs[0].objective == runs[1].objective
    short = solve(inst, "ca", "heuristic", params={"iterations": 300, "no_improvement": 1})
    assert short.termination is Termination.NO_IMPROVEMENT and short.stats.iterations < 300


def test_no_improvement_knob_is_checked():
    assert LNSParams().budget.no_improvement == DEFAULT_NO_IMPROVEMENT
    with pytest.raises(SolveError, match=r"no_improvement \(--no-improvement\)"):
        LNSParams(no_improvement=-1)
    with pytest.raises(SolveError, match="whole number"):
        LNSParams(no_improvement=2.5)


def test_no_improvement_is_a_cli_flag(tmp_path, capsys):
    from beamroute.cli import main
    from beamroute.formats import write_instance

    f = tmp_path / "i.json"
    write_instance(f, generate("A", 6, 2, seed=1))
    assert main(["solve", str(f), "--solver", "heuristic", "--time-limit", "1e20", "--no-improvement", "200"]) == 0
    assert "no new best in the last 200" in capsys.readouterr().out
    assert main(["solve", str(f), "--solver", "heuristic", "--no-improvement", "-3"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--no-improvement" in err


def test_heuristic_cpsat_bound_is_inside_the_time_limit():
    assert _search_limit(None, 5.0) is None
    assert _search_limit(10.0, 0.0) == 10.0
    assert _search_limit(10.0, 2.0) == 8.0  # the bound's seconds are reserved
    assert _search_limit(10.0, 30.0) == 5.0  # at most half of the limit
    assert map_status("heuristic", "done", True) is Status.FEASIBLE


def test_heuristic_honours_both_budgets_deterministically():
    inst = generate("A", 6, 2, seed=2)
    r = solve(inst, "ca", "heuristic", params={"iterations": 40, "bound_time": 0.5})
    assert r.termination in (Termination.ITERATION_LIMIT, Termination.OPTIMAL) and r.stats.iterations == 40
    assert r.stats.bound is not None and np.isfinite(r.bound)


def test_run_interruptible_ctrl_c_stops_waiting_for_a_stuck_solve(sigint_handled):
    import _thread

    from beamroute.solvers.milp import _run_interruptible, _Watch

    h = _StuckHighs()
    watch = _Watch(deadline=None)
    timer = threading.Timer(0.2, _thread.interrupt_main)  # a Ctrl-C while HiGHS ignores every stop
    timer.start()
    try:
        finished, interrupted = _run_interruptible(h, watch, grace=0.0)
    finally:
        timer.cancel()
        h.release.set()
    assert (finished, interrupted) == (False, True) and watch.stop and watch.due()


def test_brute_keeps_its_best_plan_on_ctrl_c(monkeypatch):
    import beamroute.solvers.brute as brute

    inst = generate("A", 6, 2, seed=3)
    calls = {"n": 0}
    real_split = brute._split

    def split_then_interrupt(seq, k):
        calls["n"] += 1  # one call per permutation of the nodes
        if calls["n"] > 200:
            raise KeyboardInterrupt
        return real_split(seq, k)

    monkeypatch.setattr(brute, "_split", split_then_interrupt)
    r = solve(inst, "ca", "brute")
    assert r.termination is Termination.INTERRUPTED and "Ctrl-C" in r.message
    assert r.status is Status.FEASIBLE and validate(inst, r.plan, "ca") == [] and r.stats.plans > 0
