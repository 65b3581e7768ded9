"""Every engine returns within its time limit (+10 %, build time reported separately) with an
honest status, its best incumbent, bound and gap."""

import time

import pytest

from beamroute import Status, generate, solve, validate
from beamroute.solvers import available_engines
from beamroute.solvers.result import OPTIMAL_GAP

ENGINES = [e for e in ("milp", "cpsat", "heuristic") if e in available_engines()]


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
def test_returns_within_limit_with_best_incumbent(engine):
    inst = generate("A", 30, 3, seed=4)
    solve(generate("A", 5, 2, seed=0), "ca", engine, time_limit=5.0)  # warm up (numba compiles once)
    limit = 1.0
    t0 = time.perf_counter()
    r = solve(inst, "ca", engine, time_limit=limit)
    wall = time.perf_counter() - t0
    assert r.runtime <= limit * 1.1 + 0.05, r
    assert wall <= limit * 1.1 + r.build_time + 1.0  # plus model build and validation
    assert r.status in (Status.OPTIMAL, Status.FEASIBLE, Status.TIME_LIMIT_NO_SOLUTION), r
    if r.status is Status.FEASIBLE:
        assert validate(inst, r.plan, "ca") == []
        if r.bound is not None:
            assert r.bound <= r.objective + 1e-9 and r.gap == pytest.approx((r.objective - r.bound) / r.objective)
    if r.status is Status.TIME_LIMIT_NO_SOLUTION:
        assert r.plan is None and r.objective is None
    if r.status is Status.OPTIMAL:
        assert r.gap <= OPTIMAL_GAP
