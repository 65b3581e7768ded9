"""The paper's MILP on HiGHS against hand-checked optima and exhaustive enumeration."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from beamroute import Instance, Status, collisions, generate, solve, validate
from beamroute.solvers.milp import HIGHS_STATUS, build_milp
from conftest import examples, line_instance, small_instances


def test_hand_checked_cua_and_ca():
    # nodes on a line at 3, 3.5, 10 m; speed 1 m/s, service 1 s, node 2 must start by 5 s.
    # MP-CUA: robot A serves {1}, robot B {2, 3} (2 first, forced by its window): 6 + 20 = 26 s,
    # but 1 [3, 4) and 2 [3.5, 4.5) collide. MP-CA: {3} and {1, 2} on one robot: 20 + 7 = 27 s.
    inst = line_instance([3.0, 3.5, 10.0], robots=2, service=1.0, pairs=[(1, 2)])
    w = inst.windows.copy()
    w[1] = [0.0, 5.0]
    inst = inst.replace(windows=w)
    cua = solve(inst, "cua", "milp")
    ca = solve(inst, "ca", "milp")
    assert cua.status is Status.OPTIMAL and cua.objective == pytest.approx(26.0)
    assert len(collisions(inst, cua.plan)) == 1
    assert ca.status is Status.OPTIMAL and ca.objective == pytest.approx(27.0)
    assert collisions(inst, ca.plan) == []
    assert sorted(map(sorted, ca.plan.routes)) == [[1, 2], [3]]
    assert ca.bound == pytest.approx(27.0) and ca.gap == pytest.approx(0.0, abs=1e-9)


def test_one_node_per_robot():
    inst = line_instance([2.0, 4.0, 7.0], robots=3)
    r = solve(inst, "cua", "milp")
    assert r.objective == pytest.approx(2 * (2 + 4 + 7))
    assert sorted(len(x) for x in r.plan.routes) == [1, 1, 1]


def test_infeasible_window():
    inst = line_instance([3.0, 5.0], robots=1, window=(0.0, 100.0))
    w = inst.windows.copy()
    w[0] = [0.0, 1.0]  # cannot reach x = 3 m by t = 1 s at 1 m/s
    bad = inst.replace(windows=w)
    r = solve(bad, "cua", "milp", check=False)  # the MILP itself proves it
    assert r.status is Status.INFEASIBLE and r.plan is None and r.objective is None
    assert r.solver == "milp-highs"
    pre = solve(bad, "cua", "milp")  # the precheck names the cause without solving
    assert pre.status is Status.INFEASIBLE and "node 1 cannot be reached" in pre.message


def test_allow_wait():
    inst = line_instance([3.0], robots=1, window=(10.0, 20.0))
    assert solve(inst, "cua", "milp").status is Status.INFEASIBLE  # arrives at 3 s, may not wait
    assert solve(inst, "cua", "milp", check=False).status is Status.INFEASIBLE
    r = solve(inst.replace(allow_wait=True), "cua", "milp")
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(6.0)
    assert r.plan.start == ((10.0,),)


def test_makespan_objective():
    inst = line_instance([3.0, 5.0, 10.0], robots=2)
    r = solve(inst, "cua", "milp", objective="makespan")
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(21.0)
    assert r.plan.makespan() == pytest.approx(21.0)
    tt = solve(inst, "cua", "milp")
    assert tt.objective == pytest.approx(26.0) and tt.plan.makespan() == pytest.approx(22.0)


def test_max_route_duration():
    inst = line_instance([3.0, 5.0, 10.0], robots=2)
    r = solve(inst, "cua", "milp", max_route_duration=21.5)
    # 26 s plan needs a 22 s route; with routes ≤ 21.5 s the best is {1,2},{3}: 30 s
    assert r.objective == pytest.approx(30.0)
    assert solve(inst, "cua", "milp", max_route_duration=5.0).status is Status.INFEASIBLE


def test_bigm_rows_are_tight():
    inst = generate("A", 6, 2, seed=3)
    m = build_milp(inst, "ca")
    fam = dict(m.row_names)
    n, K, P = 6, 2, len(inst.conflicts)
    assert fam["p1"] == K and fam["p2"] == K and fam["p3"] == n and fam["p4"] == n * K
    assert fam["tw2"] == n * (n - 1) * K and fam["tw_arriv2"] == n * (n - 1)
    if P:
        assert fam["col2"] == P and fam["col3"] == 2 * P
    # no coefficient is larger than the horizon plus the longest leg: the big-Ms are per row
    assert np.abs(m.A.data).max() <= inst.horizon + inst.service.max() + inst.travel.max() + 1e-9


def test_status_table_covers_highs():
    import highspy

    names = {s for s in dir(highspy.HighsModelStatus) if s.startswith("k")}
    # every status a MIP solve can end in is mapped
    for s in ("kOptimal", "kInfeasible", "kTimeLimit", "kInterrupt", "kUnboundedOrInfeasible"):
        assert s in names and s in HIGHS_STATUS


def test_time_limit_is_honest():
    inst = generate("A", 18, 3, seed=2)
    r = solve(inst, "ca", "milp", time_limit=0.3)
    assert r.runtime < 0.3 * 1.1 + 0.2
    if r.status is Status.FEASIBLE:
        assert r.plan is not None and validate(inst, r.plan, "ca") == []
        assert r.bound is not None and r.bound <= r.objective + 1e-9 and r.gap is not None
    else:
        assert r.status in (Status.TIME_LIMIT_NO_SOLUTION, Status.OPTIMAL)


@pytest.mark.slow
@settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=small_instances(seed_max=10_000, lo_max=20, span_min=5))
def test_milp_matches_enumeration(inst: Instance):
    for scheme in ("cua", "ca"):
        m = solve(inst, scheme, "milp")
        b = solve(inst, scheme, "brute")
        assert m.status == b.status
        if b.status is Status.OPTIMAL:
            assert m.objective == pytest.approx(b.objective, rel=1e-7, abs=1e-7)
            assert validate(inst, m.plan, scheme) == []
    cua, ca = solve(inst, "cua", "milp"), solve(inst, "ca", "milp")
    if ca.status is Status.OPTIMAL:
        assert ca.objective >= cua.objective - 1e-7


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 3])
def test_n12_optimum_matches_independent_engine(seed):
    """The baseline's check: at n = 12, K = 3 the MILP reaches the optimum an independent exact engine proves."""
    from beamroute.solvers import available_engines

    if "cpsat" not in available_engines():
        pytest.skip("cpsat not installed")
    inst = generate("A", 12, 3, seed=seed)
    for scheme in ("cua", "ca"):
        m, c = solve(inst, scheme, "milp"), solve(inst, scheme, "cpsat")
        assert m.status is Status.OPTIMAL and c.status is Status.OPTIMAL
        assert m.objective == pytest.approx(c.objective, rel=1e-6)
        assert validate(inst, m.plan, scheme) == []
        if scheme == "ca":
            assert collisions(inst, m.plan) == []
            assert m.objective >= solve(inst, "cua", "cpsat").objective - 1e-6
