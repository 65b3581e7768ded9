"""The column-generation lower bound (solvers/colgen): valid against proven optima, at least the
assignment bound, valid at an early stop (its Lagrangian bound), right by hand."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from beamroute import Status, generate, solve
from beamroute.objective import Objective
from beamroute.solvers import colgen
from beamroute.solvers.bounds import quick_lower_bound, travel_lower_bound
from beamroute.solvers.colgen import colgen_lower_bound, colgen_travel_bound
from beamroute.solvers.colgen.network import network
from conftest import examples, line_instance, small_instances


def tol(value):
    """Rounding allowed between two engines' values of the same plan (CP-SAT scales to integers)."""
    return 1e-6 * max(1.0, abs(value)) + 1e-5


@settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=small_instances(seed_max=100_000, lo_max=15, span_min=4, draw_wait=True))
def test_colgen_bound_lies_between_the_assignment_bound_and_the_optimum(inst):
    lb, stats = colgen_travel_bound(inst, 30.0)
    quick = travel_lower_bound(inst)
    r = solve(inst, "cua", "cpsat", time_limit=20, seed=0)  # MP-CUA: the smaller optimum of the two schemes
    if r.status is Status.INFEASIBLE:
        assert lb is None or lb.bound <= math.inf  # any bound is valid
        return
    assert lb is not None and stats.converged and lb.proven and lb.kind == "colgen"
    assert quick is not None and lb.bound >= quick - tol(quick)
    assert r.objective is not None and lb.bound <= r.objective + tol(r.objective), (lb, r.objective)
    assert stats.lp_value is not None and lb.bound <= stats.lp_value + tol(stats.lp_value)  # Lagrangian ≤ LP


@settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=small_instances(seed_max=100_000, lo_max=15, span_min=4, draw_wait=True))
def test_an_early_stop_gives_a_lagrangian_bound_below_the_lp(inst):
    full, _ = colgen_travel_bound(inst, 30.0)
    early, stats = colgen_travel_bound(inst, 30.0, max_rounds=1)
    if full is None or math.isinf(full.bound):
        return
    assert early is not None and stats.rounds == 1 and stats.exact_rounds >= 1
    assert early.bound <= full.bound + tol(full.bound)
    quick = travel_lower_bound(inst)
    assert quick is not None and early.bound >= quick - tol(quick)  # the centre: the assignment duals


@pytest.mark.slow
def test_colgen_bound_at_n10_against_the_milp():
    for seed in (1, 2):
        inst = generate("A", 10, 3, seed=seed)
        lb, stats = colgen_travel_bound(inst, 60.0)
        cua, ca = (solve(inst, scheme, "milp", time_limit=60) for scheme in ("cua", "ca"))
        assert cua.status is Status.OPTIMAL and ca.status is Status.OPTIMAL and lb is not None and stats.converged
        assert travel_lower_bound(inst) <= lb.bound <= cua.objective + tol(cua.objective)
        assert cua.objective <= ca.objective + tol(ca.objective)  # the collisions only add constraints
        assert lb.bound >= 0.97 * cua.objective  # the set-partitioning LP is close here (not a rule)


def test_colgen_bound_by_hand_on_a_line():
    # nodes at x = 1, 2, 3 (speed 1), one robot: the assignment closes the subtour 2 ↔ 3 (4),
    # every route is a path from the depot: the LP's value is the optimum, 6
    one = line_instance([1, 2, 3], robots=1)
    lb, stats = colgen_travel_bound(one, 10.0)
    assert travel_lower_bound(one) == pytest.approx(4.0)
    assert lb is not None and lb.bound == pytest.approx(6.0) and stats.converged
    # three robots, one node each: 2 + 4 + 6
    lb3, _ = colgen_travel_bound(line_instance([1, 2, 3], robots=3), 10.0)
    assert lb3 is not None and lb3.bound == pytest.approx(12.0)


def test_without_waiting_the_network_waits_and_the_bound_stays_valid():
    # node 1 opens at 5: without waiting no route may reach it before 5 (it must come last:
    # 0 → 3 → 2 → 1 → 0, 6); the network lets robots wait, a relaxation: still 6 here
    w = np.array([[5.0, 1000.0], [0, 1000.0], [0, 1000.0]])
    nowait = line_instance([1, 2, 3], robots=1).replace(windows=w)
    net = network(nowait)
    assert net is not None and net.serves((3, 2, 1)) and not net.serves((1, 2, 3))  # arc 0 → 1 pruned
    lb, _ = colgen_travel_bound(nowait, 10.0)
    assert lb is not None and lb.bound <= solve(nowait, "cua", "cpsat").objective + 1e-6


def test_no_plan_gives_inf_and_beyond_reach_none(monkeypatch):
    late = line_instance([1, 2, 3], robots=1, window=(0.0, 0.5))  # no node reachable by 0.5 s
    lb, _ = colgen_travel_bound(late, 5.0)
    assert lb is not None and math.isinf(lb.bound)
    monkeypatch.setattr(colgen.bound, "MAX_COLGEN_NODES", 2)
    assert colgen_travel_bound(line_instance([1, 2, 3]), 5.0)[0] is None


@pytest.mark.slow
def test_objectives_travel_weighted_and_not_makespan():
    inst = generate("A", 8, 2, seed=4)
    travel = colgen_lower_bound(inst, "travel_time", time_limit=30)
    weighted = colgen_lower_bound(inst, Objective("weighted", (2.0, 0.5)), time_limit=30)
    assert travel is not None and weighted is not None
    assert colgen_lower_bound(inst, "makespan", time_limit=30) is None
    assert weighted.bound >= 2.0 * travel.bound - 1e-6
    assert weighted.bound >= quick_lower_bound(inst, Objective("weighted", (2.0, 0.5))).bound - 1e-6
    r = solve(inst, "ca", "cpsat", objective="weighted", weights=(2.0, 0.5), time_limit=20)
    assert r.status is Status.OPTIMAL and weighted.bound <= r.objective + tol(r.objective)


def test_a_plans_routes_start_the_master_and_a_target_stops_it():
    inst = generate("A", 12, 3, seed=2)
    h = solve(inst, "ca", "heuristic", params={"iterations": 300}, seed=0)
    lb, stats = colgen_travel_bound(inst, 30.0, routes=h.plan.routes, target=0.0)
    assert lb is not None and stats.rounds == 1  # the first bound already meets the target
    assert lb.bound <= h.objective + tol(h.objective)
