"""The heuristic's lower bound (lns/bound.py, BoundStats): reported with its gap, the column
generation's bound and CP-SAT's routing relaxation with --bound-time."""

from __future__ import annotations

import json
import math

import pytest

from beamroute import Status, generate, solve
from beamroute.cli import main
from beamroute.objective import Objective
from beamroute.solvers import SolveError
from beamroute.solvers.bounds import quick_lower_bound
from beamroute.solvers.lns.bound import BoundStats
from beamroute.solvers.result import OPTIMAL_GAP, Termination
from conftest import line_instance

OBJECTIVES = [("travel_time", (1.0, 0.0)), ("makespan", (1.0, 0.0)), ("weighted", (1.0, 0.5))]


@pytest.mark.parametrize("objective,weights", OBJECTIVES)
def test_heuristic_reports_bound_and_gap(objective, weights):
    inst = generate("A", 10, 3, seed=5)
    r = solve(inst, "ca", "heuristic", objective=objective, weights=weights, params={"iterations": 100}, seed=0)
    assert r.status is Status.FEASIBLE  # the assignment bound is far below the plan: no proof
    assert r.bound is not None and math.isfinite(r.bound) and r.bound <= r.objective
    assert 0.0 <= r.gap <= 1.0 and r.gap == pytest.approx((r.objective - r.bound) / r.objective)
    assert isinstance(r.stats.bound, BoundStats)
    assert r.stats.bound.kind == "assignment" and r.stats.bound.seconds >= 0
    assert r.bound == pytest.approx(quick_lower_bound(inst, Objective(objective, weights)).bound)


def test_heuristic_bound_time_adds_the_colgen_bound():
    inst = generate("A", 8, 3, seed=1)
    quick = solve(inst, "ca", "heuristic", params={"iterations": 200}, seed=0)
    strong = solve(inst, "ca", "heuristic", params={"iterations": 200, "bound_time": 5.0}, seed=0)
    assert strong.objective == pytest.approx(quick.objective)  # same search, same plan
    assert quick.stats.bound.colgen is None and quick.stats.bound.kind == "assignment"
    assert strong.stats.bound.colgen is not None and strong.stats.bound.kind == "colgen"
    assert quick.bound <= strong.bound <= strong.objective
    assert strong.runtime >= strong.stats.bound.seconds >= strong.stats.bound.colgen_seconds
    # here the column generation's bound meets the plan: the heuristic's plan is then proven
    # optimal, and CP-SAT's relaxation is not run
    exact = solve(inst, "ca", "cpsat")
    assert strong.objective == pytest.approx(exact.objective, rel=1e-6)
    assert strong.gap <= OPTIMAL_GAP and strong.status is Status.OPTIMAL and strong.stats.bound.cpsat is None
    assert quick.status is Status.FEASIBLE and quick.gap > OPTIMAL_GAP
    with pytest.raises(SolveError, match="bound_time"):
        solve(inst, "ca", "heuristic", params={"iterations": 10, "bound_time": -1.0})


def test_heuristic_bound_time_gives_cpsat_what_colgen_leaves():
    # makespan has no travel part: no column generation, CP-SAT's relaxation gets the time
    inst = generate("A", 8, 3, seed=1)
    r = solve(inst, "ca", "heuristic", objective="makespan", params={"iterations": 200, "bound_time": 3.0}, seed=0)
    assert r.stats.bound.colgen is None and r.stats.bound.cpsat is not None
    assert r.stats.bound.kind in ("cpsat", "assignment") and r.bound <= r.objective
    # the weighted objective: the travel bound of the column generation lifts both parts
    w = solve(
        inst,
        "ca",
        "heuristic",
        objective="weighted",
        weights=(1.0, 0.5),
        params={"iterations": 200, "bound_time": 3.0},
        seed=0,
    )
    assert w.stats.bound.colgen is not None and w.stats.bound.colgen >= w.stats.bound.assignment - 1e-9
    assert w.bound <= w.objective


@pytest.mark.slow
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


def test_without_a_plan_the_search_keeps_the_bounds_seconds():
    # one robot cannot be 20 m apart in both 10-11 s windows: no plan (the precheck sees each node alone)
    inst = line_instance([10.0, -10.0], robots=1, window=(10.0, 11.0), allow_wait=True)
    # no_improvement 0: on a fast machine 10,000 idle iterations of two nodes end before 1 s
    r = solve(inst, "cua", "heuristic", time_limit=1.0, seed=0, params={"bound_time": 0.5, "no_improvement": 0})
    assert r.plan is None and r.termination is Termination.TIME_LIMIT
    assert r.runtime >= 0.99  # searched to the time limit, not to 0.5 s (the bound's seconds)
