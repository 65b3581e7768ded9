"""The warm start from the heuristic and starting routes (``options.initial``)."""

import time
from pathlib import Path

import pytest
from cpsat_checks import check

from beamroute import Status, generate, solve
from beamroute.formats import read_instance
from beamroute.solvers import SolveError, Termination
from beamroute.solvers.api import heuristic_warm_start
from beamroute.solvers.cpsat.params import CPSATParams

DATA = Path(__file__).parents[2] / "data"


def _hard_weighted():
    """n = 22, K = 6, waiting, weighted objective: CP-SAT alone found no plan in 20 s here."""
    return generate(
        "B", 22, 6, seed=101, conflicts="main_lobe", window_s=(0, 1080), depot_window_s=(0, 1080), allow_wait=True
    )


@pytest.mark.slow
def test_warm_start_gives_an_incumbent():
    inst = _hard_weighted()
    weighted = dict(objective="weighted", weights=(1.0, 0.5))
    # short limits (fast), but 4 s: the warm start's share must find a plan beside two other workers
    r = solve(inst, "ca", "cpsat", time_limit=4, params={"warm_min_left": 1.0}, **weighted)
    assert r.stats.warm_start_objective is not None  # the heuristic ran and found a plan
    assert r.stats.warm_start_s is not None
    assert r.status in (Status.FEASIBLE, Status.OPTIMAL) and r.plan is not None
    check(inst, r, "ca")
    assert r.objective <= r.stats.warm_start_objective + 1e-9
    assert r.bound is not None and r.bound <= r.objective
    off = solve(inst, "ca", "cpsat", time_limit=2, params={"warm_start": False}, **weighted)
    assert off.stats.warm_start_objective is None
    small = solve(generate("A", 8, 3, seed=2), "ca", "cpsat", time_limit=2, objective="makespan")
    assert small.stats.warm_start_s is None  # below warm_min_n: no warm start
    short = solve(inst, "ca", "cpsat", time_limit=2, **weighted)
    assert short.stats.warm_start_s is None  # less than warm_min_left (5 s) left: no warm start


@pytest.mark.slow
def test_initial_plan_is_the_first_incumbent():
    inst = _hard_weighted()
    weighted = dict(objective="weighted", weights=(1.0, 0.5))
    h = solve(inst, "ca", "heuristic", params={"iterations": 200}, seed=1, **weighted)
    r = solve(inst, "ca", "cpsat", time_limit=1, initial=h.plan.routes, params={"warm_start": False}, **weighted)
    assert r.plan is not None and r.objective <= h.objective + 1e-9
    check(inst, r, "ca")
    with pytest.raises(SolveError, match="initial"):
        solve(inst, "ca", "cpsat", initial=[[1, 2]])


@pytest.mark.slow
def test_warm_start_when_the_horizon_binds():
    """Horizon-cut rounds with no plan yet also get the warm start: this instance (from a CLI
    fuzz: n = 36, K = 4, explicit BSs, waiting, a 246 s route cap) ended a 10 s limit with no
    plan while the heuristic finds one in milliseconds."""
    inst = read_instance(DATA / "horizon_binds_n36.json")
    # a half of what is left for the warm start: on a loaded machine (CI's workers) a quarter
    # second was seen to end before the heuristic's first plan
    r = solve(inst, "ca", "cpsat", time_limit=6, params={"warm_min_left": 1.0, "warm_frac": 0.5})
    assert r.stats.set_cuts and r.stats.warm_start_objective is not None
    assert r.plan is not None and r.status in (Status.FEASIBLE, Status.OPTIMAL)
    check(inst, r, "ca")


def test_ctrl_c_during_the_cpsat_warm_start_stops_cpsat():
    """The warm start's heuristic catches a Ctrl-C itself and returns its plan; the engine must
    then stop too (with that plan), not go on with its rounds."""
    calls = []

    def interrupted(instance, scheme, options, iterations):
        calls.append(iterations)
        r = heuristic_warm_start(instance, scheme, options, 20)
        return r.with_(termination=Termination.INTERRUPTED)  # what the heuristic reports after a Ctrl-C

    inst = _hard_weighted()
    t0 = time.perf_counter()
    r = solve(
        inst,
        "ca",
        "cpsat",
        time_limit=60,
        objective="weighted",
        weights=(1.0, 0.5),
        params={"warm_min_left": 0.0},
        warm_start=interrupted,
    )  # the caller's warm start, not the default
    assert time.perf_counter() - t0 < 20  # not the 60 s limit
    assert calls == [CPSATParams().warm_iterations]
    assert r.stats.interrupted and "interrupted" in r.message
    assert r.status is Status.FEASIBLE and r.plan is not None
    check(inst, r, "ca")
