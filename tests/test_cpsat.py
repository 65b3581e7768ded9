"""The CP-SAT engine (issue 4) against the paper's MILP and exhaustive enumeration."""

import math
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Status, collisions, generate, solve, validate
from beamroute.solvers.cpsat import CPSAT_STATUS, OPTIMAL_REL_GAP, solve_cpsat

from conftest import line_instance

REL = 1e-6  # "the same optimum": relative agreement of two exact engines

SETTINGS = dict(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _instance(scenario, n, robots, seed, horizon, allow_wait=False):
    inst = generate(scenario, n, robots, seed=seed, allow_wait=allow_wait)
    return inst.replace(depot_window=[0.0, horizon])


def _same(a, b):
    """Two results of exact engines agree: same status, same optimum."""
    assert a.status == b.status, (a, b)
    if a.status is Status.OPTIMAL:
        assert a.objective == pytest.approx(b.objective, rel=REL, abs=1e-6), (a, b)


def _check(inst, r, scheme):
    assert r.status is not Status.ERROR, r.message
    if r.plan is not None:
        assert validate(inst, r.plan, scheme) == []
        assert r.bound is None or r.bound <= r.objective + 1e-9
    if r.status is Status.OPTIMAL:
        assert r.gap is not None and r.gap <= OPTIMAL_REL_GAP


instances = st.tuples(
    st.sampled_from(["A", "B"]),
    st.integers(3, 6),  # n
    st.integers(1, 3),  # robots
    st.integers(0, 10_000),  # seed
    st.sampled_from([300.0, 45.0, 30.0]),  # l_0: 30 s and 45 s often make the horizon bind
)


@settings(**SETTINGS)
@given(instances, st.sampled_from(["ca", "cua"]))
def test_agrees_with_milp_and_brute(spec, scheme):
    scenario, n, k, seed, horizon = spec
    inst = _instance(scenario, n, min(k, n), seed, horizon)
    cp = solve(inst, scheme, "cpsat")
    _check(inst, cp, scheme)
    _same(cp, solve(inst, scheme, "milp"))
    _same(cp, solve(inst, scheme, "brute"))


@settings(**SETTINGS)
@given(instances, st.sampled_from(["ca", "cua"]))
def test_allow_wait_agrees_with_milp(spec, scheme):
    scenario, n, k, seed, horizon = spec
    inst = _instance(scenario, n, min(k, n), seed, horizon, allow_wait=True)
    # a window that opens late makes waiting matter
    w = inst.windows.copy()
    w[0] = [20.0, 60.0]
    inst = inst.replace(windows=w)
    cp = solve(inst, scheme, "cpsat")
    _check(inst, cp, scheme)
    _same(cp, solve(inst, scheme, "milp"))


@settings(**{**SETTINGS, "max_examples": 12})
@given(instances, st.sampled_from(["ca", "cua"]), st.sampled_from(["makespan", "weighted"]))
def test_other_objectives_agree_with_milp(spec, scheme, objective):
    scenario, n, k, seed, horizon = spec
    inst = _instance(scenario, min(n, 5), min(k, n), seed, horizon)
    opts = {"weights": (1.0, 0.5)} if objective == "weighted" else {}
    cp = solve(inst, scheme, "cpsat", objective=objective, **opts)
    _check(inst, cp, scheme)
    _same(cp, solve(inst, scheme, "milp", objective=objective, **opts))
    if cp.plan is not None and objective == "makespan":
        assert cp.objective == pytest.approx(cp.plan.makespan(), abs=1e-9)


def test_generated_n12_agrees_with_milp(inst12):
    for scheme in ("ca", "cua"):
        cp = solve(inst12, scheme, "cpsat")
        _check(inst12, cp, scheme)
        assert cp.status is Status.OPTIMAL
        _same(cp, solve(inst12, scheme, "milp"))


@pytest.mark.parametrize("seed", [2, 3])
def test_cut_loop_agrees_with_milp(seed):
    # n = 10 instances whose MP-CUA optimum collides: the lazy loop needs several rounds
    inst = generate("A", 10, 3, seed=seed)
    cp = solve(inst, "ca", "cpsat", repair=False)
    _check(inst, cp, "ca")
    assert cp.status is Status.OPTIMAL and cp.stats["rounds"] >= 2
    _same(cp, solve(inst, "ca", "milp"))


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
    for opts in ({}, {"routing_first": False}):  # the second has the pair in the time model
        cp = solve(inst, "ca", "cpsat", **opts)
        assert cp.stats["E_units"] > 0
        _check(inst, cp, "ca")
        _same(cp, mi)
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


@pytest.mark.parametrize("opts", [{"lazy": False}, {"routing_first": False}, {"repair": False, "reversal": False}])
def test_variants_reach_the_same_optimum(opts):
    inst = generate("A", 12, 3, seed=2)
    base = solve(inst, "ca", "cpsat")
    other = solve(inst, "ca", "cpsat", **opts)
    _check(inst, other, "ca")
    _same(base, other)


def test_status_table_covers_every_cpsat_status():
    from ortools.sat.python import cp_model

    names = {cp_model.CpSolver().status_name(s) for s in
             (cp_model.OPTIMAL, cp_model.FEASIBLE, cp_model.INFEASIBLE, cp_model.MODEL_INVALID, cp_model.UNKNOWN)}
    assert names == set(CPSAT_STATUS)
    for with_sol, without in CPSAT_STATUS.values():
        assert isinstance(with_sol, Status) and isinstance(without, Status)
    assert CPSAT_STATUS["INFEASIBLE"][1] is Status.INFEASIBLE
    assert CPSAT_STATUS["UNKNOWN"] == (Status.FEASIBLE, Status.TIME_LIMIT_NO_SOLUTION)


def test_bad_arguments():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(ValueError, match="scheme"):
        solve_cpsat(inst, scheme="xx")
    with pytest.raises(ValueError, match="weights"):
        solve_cpsat(inst, objective="weighted", weights=(0.0, 0.0))


def test_auto_picks_cpsat(inst12):
    r = solve(inst12, "ca")
    assert r.solver == "cpsat" and r.status is Status.OPTIMAL
    assert math.isfinite(r.runtime)


# ------------------------------------------------------------ horizon cuts (issue 4, n = 50)
@settings(**SETTINGS)
@given(st.sampled_from(["A", "B"]), st.integers(0, 10_000), st.integers(2, 6), st.floats(10.0, 80.0))
def test_horizon_cut_proofs_are_sound(scenario, seed, size, horizon):
    """``_one_route_too_long`` says "no route can serve S" only when no order of S returns in
    time (enumeration), and it does say so whenever every order is late by a clear margin."""
    import itertools

    from beamroute.plan import TIME_TOL, Plan
    from beamroute.solvers.cpsat import _one_route_too_long, _prepare

    inst = generate(scenario, 6, 1, seed=seed).replace(depot_window=[0.0, horizon])
    S = frozenset(range(1, size + 1))
    best = min(Plan.from_routes(inst, [list(p)]).returns[0] for p in itertools.permutations(sorted(S)))
    proven = _one_route_too_long(inst, _prepare(inst, "cua"), S, 5.0)
    if proven:
        assert best > horizon + TIME_TOL
    if best > horizon + 1e-3:
        assert proven


@pytest.mark.parametrize("seed", [0, 3, 5])
@pytest.mark.parametrize("scheme", ["ca", "cua"])
def test_horizon_cuts_agree_with_milp(seed, scheme):
    """A horizon that the routing optimum breaks (one long route): the cut rounds run and the
    optimum is the MILP's and the engine's without cuts."""
    inst = generate("A", 10, 2, seed=seed).replace(depot_window=[0.0, 60.0])
    cut = solve(inst, scheme, "cpsat")
    assert cut.stats["set_cuts"] > 0
    _check(inst, cut, scheme)
    _same(cut, solve(inst, scheme, "cpsat", horizon_cuts=False))
    _same(cut, solve(inst, scheme, "milp"))


def test_horizon_cuts_on_an_infeasible_horizon_end_infeasible():
    """No plan fits: the cut rounds stop after MAX_SET_CUT_ROUNDS and the time model proves it."""
    from beamroute.solvers.cpsat import MAX_SET_CUT_ROUNDS

    inst = generate("A", 10, 2, seed=0).replace(depot_window=[0.0, 45.0])
    r = solve(inst, "ca", "cpsat")
    assert r.status is Status.INFEASIBLE and r.plan is None
    assert r.stats["round_kind"].count("routing") <= MAX_SET_CUT_ROUNDS + 1


@settings(**SETTINGS)
@given(instances, st.sampled_from(["ca", "cua"]))
def test_lower_bound_is_below_the_optimum(spec, scheme):
    """The relaxation bound for large instances never exceeds the proven optimum."""
    from beamroute.solvers.cpsat import lower_bound

    scenario, n, k, seed, horizon = spec
    inst = _instance(scenario, n, min(k, n), seed, horizon)
    exact = solve(inst, scheme, "cpsat")
    lb, proven, routes = lower_bound(inst, scheme, time_limit=10)
    assert proven
    assert exact.status in (Status.OPTIMAL, Status.INFEASIBLE)
    if exact.status is Status.OPTIMAL:
        assert lb <= exact.objective + 1e-9


def test_lower_bound_first_nodes_bind():
    """Node 1 at x = 10 conflicts with nodes 2 and 3 at x = −10, −11 (service 2 s): the
    MP-CUA optimum {1}, {2, 3} (42 s) starts both robots on conflicting nodes at t ≈ 10 s in
    either order, so MP-CA must pair 1 with one of them (62 s). The first-node bound sees
    exactly that; the MP-CUA bound is the routing optimum."""
    from beamroute.solvers.cpsat import lower_bound

    inst = line_instance([10.0, -10.0, -11.0], robots=2, service=2.0, pairs=[(1, 2), (1, 3)])
    cua = lower_bound(inst, "cua").bound
    ca, proven, routes = lower_bound(inst, "ca")
    assert proven
    assert sorted(map(sorted, routes)) == [[1, 3], [2]] or sorted(map(sorted, routes)) == [[1, 2], [3]]
    assert cua == pytest.approx(42.0, abs=1e-5)
    assert ca == pytest.approx(62.0, abs=1e-5)
    assert solve(inst, "ca", "cpsat").objective == pytest.approx(62.0, abs=1e-9)
    assert solve(inst, "cua", "cpsat").objective == pytest.approx(42.0, abs=1e-9)


def _hard_weighted():
    """n = 22, K = 6, waiting, weighted objective: CP-SAT alone found no plan in 20 s here."""
    return generate("B", 22, 6, seed=101, conflicts="main_lobe", window_s=(0, 1080), depot_window_s=(0, 1080),
                    allow_wait=True)


def test_warm_start_gives_an_incumbent(monkeypatch):
    from beamroute.solvers import cpsat

    monkeypatch.setattr(cpsat, "WARM_MIN_LEFT", 1.0)  # short limits keep the test fast
    inst = _hard_weighted()
    r = solve(inst, "ca", "cpsat", time_limit=2, objective="weighted", weights=(1.0, 0.5))
    assert r.stats.get("warm_start_objective") is not None  # the heuristic ran and found a plan
    assert r.status in (Status.FEASIBLE, Status.OPTIMAL) and r.plan is not None
    _check(inst, r, "ca")
    assert r.objective <= r.stats["warm_start_objective"] + 1e-9
    assert r.bound is not None and r.bound <= r.objective
    off = solve(inst, "ca", "cpsat", time_limit=2, objective="weighted", weights=(1.0, 0.5), warm_start=False)
    assert "warm_start_objective" not in off.stats
    small = solve(generate("A", 8, 3, seed=2), "ca", "cpsat", time_limit=2, objective="makespan")
    assert "warm_start_s" not in small.stats  # below WARM_MIN_N: no warm start


def test_initial_plan_is_the_first_incumbent():
    inst = _hard_weighted()
    h = solve(inst, "ca", "heuristic", iterations=200, seed=1, objective="weighted", weights=(1.0, 0.5))
    r = solve(inst, "ca", "cpsat", time_limit=1, objective="weighted", weights=(1.0, 0.5),
              initial=h.plan.routes, warm_start=False)
    assert r.plan is not None and r.objective <= h.objective + 1e-9
    _check(inst, r, "ca")
    with pytest.raises(ValueError, match="initial"):
        solve_cpsat(inst, initial=[[1, 2]])


def test_warm_start_when_the_horizon_binds(monkeypatch):
    """Horizon-cut rounds with no plan yet also get the warm start: this instance (from a CLI
    fuzz: n = 36, K = 4, explicit BSs, waiting, a 246 s route cap) ended a 10 s limit with no
    plan while the heuristic finds one in milliseconds."""
    from pathlib import Path

    from beamroute import Instance
    from beamroute.solvers import cpsat

    monkeypatch.setattr(cpsat, "WARM_MIN_LEFT", 1.0)
    inst = Instance.from_json(Path(__file__).parent / "data" / "horizon_binds_n36.json")
    r = solve(inst, "ca", "cpsat", time_limit=3)
    assert r.stats.get("set_cuts") and r.stats.get("warm_start_objective") is not None
    assert r.plan is not None and r.status in (Status.FEASIBLE, Status.OPTIMAL)
    _check(inst, r, "ca")
