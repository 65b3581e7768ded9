"""The one status table: every code each engine can return is mapped, and honestly."""

import highspy
import pytest
from ortools.sat.python import cp_model

from beamroute import Status, generate, solve
from beamroute.solvers.result import STATUS_TABLE, engine_statuses, map_status


def test_every_highs_model_status_is_mapped():
    codes = {name for name in dir(highspy.HighsModelStatus) if name.startswith("k")}
    assert codes <= set(engine_statuses("highs"))
    # only a proof gives optimal or infeasible
    for code, (with_plan, without) in engine_statuses("highs").items():
        assert (with_plan is Status.OPTIMAL) == (code == "kOptimal")
        if without is Status.INFEASIBLE:
            assert code in ("kInfeasible", "kUnboundedOrInfeasible")


def test_every_cpsat_status_is_mapped():
    codes = {
        cp_model.CpSolver().status_name(v)
        for v in (cp_model.OPTIMAL, cp_model.FEASIBLE, cp_model.INFEASIBLE, cp_model.MODEL_INVALID, cp_model.UNKNOWN)
    }
    assert codes == set(engine_statuses("cpsat"))
    assert map_status("cpsat", "UNKNOWN", True) is Status.FEASIBLE
    assert map_status("cpsat", "UNKNOWN", False) is Status.TIME_LIMIT_NO_SOLUTION


def test_heuristic_and_brute_never_claim_what_they_cannot():
    for code, (with_plan, without) in engine_statuses("heuristic").items():
        # optimal only through its own lower bound meeting the plan
        assert with_plan in (Status.FEASIBLE, Status.ERROR) or (code, with_plan) == ("closed_gap", Status.OPTIMAL)
        assert without is not Status.INFEASIBLE
    assert map_status("brute", "enumerated", False) is Status.INFEASIBLE
    assert map_status("nobody", "whatever", True) is Status.ERROR
    assert all(isinstance(v[0], Status) and isinstance(v[1], Status) for v in STATUS_TABLE.values())


@pytest.mark.parametrize("engine", ["milp", "cpsat", "heuristic", "brute"])
def test_statuses_engines_return(engine):
    feasible = generate("A", 6, 2, seed=3)
    r = solve(feasible, "ca", engine, seed=0, params={"iterations": 200} if engine == "heuristic" else None)
    assert r.status is (Status.FEASIBLE if engine == "heuristic" else Status.OPTIMAL)
    w = feasible.windows.copy()
    w[0] = [0.0, 0.1]  # unreachable: the precheck names it for every engine
    r = solve(feasible.replace(windows=w), "ca", engine)
    assert r.status is Status.INFEASIBLE and "cannot be reached" in r.message
