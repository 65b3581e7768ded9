"""The CP-SAT engine against the paper's MILP and exhaustive enumeration."""

import math
import time

import pytest
from cpsat_checks import INSTANCES, SETTINGS, check, instance, same
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import Status, collisions, generate, solve, validate
from beamroute.solvers.cpsat.engine import CPSATStats
from beamroute.solvers.cpsat.scaling import OPTIMAL_REL_GAP
from conftest import line_instance


@pytest.mark.slow
@settings(**SETTINGS)
@given(INSTANCES, st.sampled_from(["ca", "cua"]))
def test_agrees_with_milp_and_brute(spec, scheme):
    scenario, n, k, seed, horizon = spec
    inst = instance(scenario, n, min(k, n), seed, horizon)
    cp = solve(inst, scheme, "cpsat")
    check(inst, cp, scheme)
    same(cp, solve(inst, scheme, "milp"))
    same(cp, solve(inst, scheme, "brute"))


@pytest.mark.slow
@settings(**SETTINGS)
@given(INSTANCES, st.sampled_from(["ca", "cua"]))
def test_allow_wait_agrees_with_milp(spec, scheme):
    scenario, n, k, seed, horizon = spec
    inst = instance(scenario, n, min(k, n), seed, horizon, allow_wait=True)
    # a window that opens late makes waiting matter
    w = inst.windows.copy()
    w[0] = [20.0, 60.0]
    inst = inst.replace(windows=w)
    cp = solve(inst, scheme, "cpsat")
    check(inst, cp, scheme)
    same(cp, solve(inst, scheme, "milp"))


@pytest.mark.slow
@settings(**{**SETTINGS, "max_examples": 12})
@given(INSTANCES, st.sampled_from(["ca", "cua"]), st.sampled_from(["makespan", "weighted"]))
def test_other_objectives_agree_with_milp(spec, scheme, objective):
    scenario, n, k, seed, horizon = spec
    inst = instance(scenario, min(n, 5), min(k, n), seed, horizon)
    opts = {"weights": (1.0, 0.5)} if objective == "weighted" else {}
    cp = solve(inst, scheme, "cpsat", objective=objective, **opts)
    check(inst, cp, scheme)
    same(cp, solve(inst, scheme, "milp", objective=objective, **opts))
    if cp.plan is not None and objective == "makespan":
        assert cp.objective == pytest.approx(cp.plan.makespan(), abs=1e-9)


@pytest.mark.slow
def test_generated_n12_agrees_with_milp(inst12):
    for scheme in ("ca", "cua"):
        cp = solve(inst12, scheme, "cpsat")
        check(inst12, cp, scheme)
        assert cp.status is Status.OPTIMAL
        same(cp, solve(inst12, scheme, "milp"))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [pytest.param(2, marks=pytest.mark.slow), 3])
def test_cut_loop_agrees_with_milp(seed):
    # n = 10 instances whose MP-CUA optimum collides: the lazy loop needs several rounds
    inst = generate("A", 10, 3, seed=seed)
    cp = solve(inst, "ca", "cpsat", params={"repair": False})
    check(inst, cp, "ca")
    assert isinstance(cp.stats, CPSATStats)
    assert cp.status is Status.OPTIMAL and cp.stats.rounds >= 2
    same(cp, solve(inst, "ca", "milp"))


def test_hand_checked_touching_intervals():
    # the MILP test's instance: integer times, so MP-CA's optimum serves 1 in [3, 4) and 2 in
    # [4.5, 5.5) on one robot; exact-scaling must not cut plans whose intervals just touch.
    inst = line_instance([3.0, 3.5, 10.0], robots=2, service=1.0, pairs=[(1, 2)])
    w = inst.windows.copy()
    w[1] = [0.0, 5.0]
    inst = inst.replace(windows=w)
    cua, ca = solve(inst, "cua", "cpsat"), solve(inst, "ca", "cpsat")
    assert cua.status is Status.OPTIMAL and cua.objective == pytest.approx(26.0)
    assert ca.status is Status.OPTIMAL and ca.objective == pytest.approx(27.0)
    assert collisions(inst, ca.plan) == []
    # touching: 1 served [3, 4) by one robot, 2 starts at exactly 4 s by the other
    touch = line_instance([3.0, 4.0], robots=2, service=1.0, pairs=[(1, 2)])
    w = touch.windows.copy()
    w[1] = [4.0, 4.0]  # node 2 starts at exactly 4 s; node 1 is served [3, 4): they touch
    touch = touch.replace(windows=w)
    for eng in ("cpsat", "milp"):
        r = solve(touch, "ca", eng)
        assert r.status is Status.OPTIMAL and r.objective == pytest.approx(14.0), eng


def test_nearly_coincident_conflict_pair():
    # 1e-7 m apart: durations are not whole µs (so the conservative margin is on) and the
    # margin is larger than the travel between them; serving them back to back is still fine
    # (MP-CA optimum: 1 and 2 back to back on one robot, 26 s; without that, 32 s)
    inst = line_instance([3.0, 3.0 + 1e-7, -10.0], robots=2, service=1.0, pairs=[(1, 2)])
    mi = solve(inst, "ca", "milp")
    for params in ({}, {"routing_first": False}):  # the second has the pair in the time model
        cp = solve(inst, "ca", "cpsat", params=params)
        assert cp.stats.E_units > 0
        check(inst, cp, "ca")
        same(cp, mi)
        assert cp.objective == pytest.approx(26.0)


def test_infeasible_window_is_infeasible():
    inst = generate("A", 8, 2, seed=3)
    w = inst.windows.copy()
    w[2] = [0.0, 0.01]  # nobody reaches node 3 within 0.01 s
    inst = inst.replace(windows=w)
    for scheme in ("ca", "cua"):
        r = solve(inst, scheme, "cpsat")
        assert r.status is Status.INFEASIBLE and r.plan is None
        assert solve(inst, scheme, "milp").status is Status.INFEASIBLE
    # infeasible only through the horizon: 8 nodes, 5 s service each, back within 30 s
    tight = generate("A", 8, 1, seed=3).replace(depot_window=[0.0, 30.0])
    assert solve(tight, "cua", "cpsat").status is Status.INFEASIBLE


@pytest.mark.slow
def test_ca_never_below_cua():
    for seed in range(4):
        inst = generate("A", 14, 3, seed=seed)
        ca, cua = solve(inst, "ca", "cpsat"), solve(inst, "cua", "cpsat")
        assert ca.status is Status.OPTIMAL and cua.status is Status.OPTIMAL
        assert ca.objective >= cua.objective - 1e-9
        assert collisions(inst, ca.plan) == []


def test_time_limit_is_honest():
    inst = generate("A", 50, 3, seed=1)
    t0 = time.perf_counter()
    r = solve(inst, "ca", "cpsat", time_limit=1.0)
    wall = time.perf_counter() - t0
    assert wall <= 1.0 * 1.1 + 0.3  # + model building and validation outside the limit
    assert r.status in (Status.OPTIMAL, Status.FEASIBLE, Status.TIME_LIMIT_NO_SOLUTION)
    if r.status is Status.FEASIBLE:
        assert r.plan is not None and validate(inst, r.plan, "ca") == []
        assert r.bound is None or r.bound <= r.objective
    if r.status is Status.OPTIMAL:
        assert r.gap <= OPTIMAL_REL_GAP
    if r.status is Status.TIME_LIMIT_NO_SOLUTION:
        assert r.plan is None


def test_deterministic_with_one_worker():
    inst = generate("A", 20, 3, seed=5)
    a = solve(inst, "ca", "cpsat", seed=7)
    b = solve(inst, "ca", "cpsat", seed=7)
    assert a.plan.routes == b.plan.routes and a.objective == b.objective


@pytest.mark.slow
@pytest.mark.parametrize("params", [{"lazy": False}, {"routing_first": False}, {"repair": False, "reversal": False}])
def test_variants_reach_the_same_optimum(params):
    inst = generate("A", 12, 3, seed=2)
    base = solve(inst, "ca", "cpsat")
    other = solve(inst, "ca", "cpsat", params=params)
    check(inst, other, "ca")
    same(base, other)


def test_auto_picks_cpsat(inst12):
    r = solve(inst12, "ca")
    assert r.solver == "auto(cpsat)" and r.status is Status.OPTIMAL
    assert math.isfinite(r.runtime)
