"""Lower bounds for the heuristic (solvers/bounds.py): valid against proven optima, right by hand,
wired into the heuristic's result and the CLI's --bound-time."""

import json
import math

import numpy as np
import pytest
from conftest import line_instance, small_instances
from hypothesis import HealthCheck, given, settings

from beamroute import Status, generate, solve
from beamroute.cli import main
from beamroute.solvers import bounds
from beamroute.solvers.bounds import quick_lower_bound, travel_lower_bound, usable_arcs
from beamroute.solvers.result import OPTIMAL_GAP

OBJECTIVES = [("travel_time", (1.0, 0.0)), ("makespan", (1.0, 0.0)), ("weighted", (1.0, 0.5))]


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=small_instances(seed_max=100_000, lo_max=15, span_min=4, draw_wait=True))
def test_quick_bound_never_exceeds_the_proven_optimum(inst):
    for scheme in ("cua", "ca"):
        for objective, weights in OBJECTIVES:
            lb = quick_lower_bound(inst, objective, weights)
            r = solve(inst, scheme, "cpsat", objective=objective, weights=weights, time_limit=20, seed=0)
            assert lb is not None
            if r.status is Status.OPTIMAL:
                assert lb <= r.objective + 1e-9, (scheme, objective, lb, r)
            elif r.status is Status.INFEASIBLE:
                continue  # any bound is valid; inf when the windows alone prove it
            else:
                assert r.plan is not None and lb <= r.objective + 1e-9, (scheme, objective, lb, r)


def test_assignment_bound_by_hand_on_a_line():
    # nodes at x = 1, 2, 3 (speed 1): one robot may close the subtour 2 ↔ 3 in the relaxation:
    # depot → 1 → return (1 + 1) plus 2 → 3 → 2 (1 + 1) = 4 (the optimum is 6)
    one = line_instance([1, 2, 3], robots=1)
    assert travel_lower_bound(one) == pytest.approx(4.0)
    assert solve(one, "cua", "cpsat").objective == pytest.approx(6.0)
    # three robots, one node each (p1): the relaxation is exact, 2 + 4 + 6
    three = line_instance([1, 2, 3], robots=3)
    assert quick_lower_bound(three) == pytest.approx(12.0)
    # makespan: the robot of node 3 is back at 3 + 1 (service) + 3 at the earliest
    assert quick_lower_bound(three, "makespan") == pytest.approx(7.0, abs=1e-4)
    assert quick_lower_bound(three, "makespan") <= 7.0
    assert quick_lower_bound(three, "weighted", (1.0, 2.0)) == pytest.approx(12.0 + 14.0, abs=1e-4)
    # one robot: (a) 7, (b) e_0 + (4 + 3 s of service) / 1 = 7; the optimum is 6 + 3 = 9
    assert quick_lower_bound(one, "makespan") == pytest.approx(7.0, abs=1e-4)


def test_window_pruning_by_hand():
    # node 3 must be first (window [0, 3]: reached at 3 directly, at 4 or later via 1 or 2),
    # so 1 → 3 and 2 → 3 are unusable and the subtour 2 ↔ 3 is gone: bound 6 = optimum
    w = np.array([[0, 1000.0], [0, 1000.0], [0, 3.0]])
    inst = line_instance([1, 2, 3], robots=1).replace(windows=w)
    ok = usable_arcs(inst)
    assert not ok[1, 3] and not ok[2, 3] and ok[0, 3] and ok[3, 2]
    assert travel_lower_bound(inst, prune=False) == pytest.approx(4.0)
    assert travel_lower_bound(inst) == pytest.approx(6.0)
    assert solve(inst, "cua", "cpsat").objective == pytest.approx(6.0)


def test_no_wait_pruning_only_without_waiting():
    # node 1 opens at 5: without waiting it cannot be a first node (reached at 1), with waiting it can
    w = np.array([[5.0, 1000.0], [0, 1000.0], [0, 1000.0]])
    nowait = line_instance([1, 2, 3], robots=1).replace(windows=w)
    wait = nowait.replace(allow_wait=True)
    assert not usable_arcs(nowait)[0, 1] and usable_arcs(wait)[0, 1]
    assert travel_lower_bound(nowait) == pytest.approx(6.0)  # depot → 3 → 2 → 1 → depot (or 2, 3, 1)
    assert travel_lower_bound(wait) == pytest.approx(4.0)
    for inst in (nowait, wait):
        assert solve(inst, "cua", "cpsat").objective == pytest.approx(6.0)


def test_windows_that_leave_no_plan_give_inf_and_large_instances_none(monkeypatch):
    inst = line_instance([1, 2, 3], robots=1, window=(0.0, 0.5))  # nothing reachable by 0.5 s
    assert usable_arcs(inst) is None and math.isinf(quick_lower_bound(inst))
    assert quick_lower_bound(line_instance([1, 2, 3]), "weighted", (-1.0, 1.0)) is None
    monkeypatch.setattr(bounds, "MAX_BOUND_NODES", 2)
    assert quick_lower_bound(line_instance([1, 2, 3])) is None
    with pytest.raises(ValueError, match="objective"):
        quick_lower_bound(inst, "distance")


@pytest.mark.parametrize("objective,weights", OBJECTIVES)
def test_heuristic_reports_bound_and_gap(objective, weights):
    inst = generate("A", 10, 3, seed=5)
    r = solve(inst, "ca", "heuristic", objective=objective, weights=weights, iterations=100, seed=0)
    assert r.status is Status.FEASIBLE  # the assignment bound is far below the plan: no proof
    assert r.bound is not None and math.isfinite(r.bound) and r.bound <= r.objective
    assert 0.0 <= r.gap <= 1.0 and r.gap == pytest.approx((r.objective - r.bound) / r.objective)
    assert r.stats["bound_kind"] == "assignment" and r.stats["bound_s"] >= 0
    assert r.bound == pytest.approx(quick_lower_bound(inst, objective, weights))


def test_heuristic_bound_time_adds_the_cpsat_bound():
    inst = generate("A", 8, 3, seed=1)
    quick = solve(inst, "ca", "heuristic", iterations=200, seed=0)
    strong = solve(inst, "ca", "heuristic", iterations=200, seed=0, bound_time=5.0)
    assert strong.objective == pytest.approx(quick.objective)  # same search, same plan
    assert "bound_cpsat" in strong.stats and strong.stats["bound_kind"] in ("cpsat", "assignment")
    assert quick.bound <= strong.bound <= strong.objective
    assert strong.runtime >= strong.stats["bound_s"]
    # here CP-SAT's bound meets the plan: the heuristic's plan is then proven optimal
    exact = solve(inst, "ca", "cpsat")
    assert strong.objective == pytest.approx(exact.objective, rel=1e-6)
    assert strong.gap <= OPTIMAL_GAP and strong.status is Status.OPTIMAL
    assert quick.status is Status.FEASIBLE and quick.gap > OPTIMAL_GAP
    with pytest.raises(ValueError, match="bound_time"):
        solve(inst, "ca", "heuristic", iterations=10, bound_time=-1.0)


def test_cli_bound_time(tmp_path, capsys):
    sol_f = tmp_path / "sol.json"
    base = ["solve", "--scenario", "A", "--nodes", "6", "--seed", "3", "--solver", "heuristic", "--time-limit", "0.3"]
    assert main([*base, "--bound-time", "2", "--json", str(sol_f)]) == 0
    out = capsys.readouterr().out
    assert "bound" in out and "bound —" not in out
    data = json.loads(sol_f.read_text())
    assert data["bound_s"] is not None  # optimal exactly when CP-SAT's bound meets the plan
    assert data["status"] == ("optimal" if data["gap"] <= OPTIMAL_GAP else "feasible")
    assert data["bound_s"] <= data["objective_s"] and 0.0 <= data["gap"] <= 1.0
    assert main(base) == 0  # without --bound-time: the assignment bound
    assert "bound —" not in capsys.readouterr().out
    for bad in ("-1", "abc", "inf"):
        assert main([*base, "--bound-time", bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and "--bound-time" in err and err.count("\n") == 1 and "Traceback" not in err
    assert main(["solve", "--scenario", "A", "--nodes", "6", "--solver", "cpsat", "--bound-time", "1"]) == 2
    err = capsys.readouterr().err
    assert "only for --solver heuristic" in err and err.count("\n") == 1
