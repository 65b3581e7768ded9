"""The stated status, objective, bound and gap of a re-planned solution file are judged as those
of a plan from scratch (``claim_violations``, ``OPTIMAL_GAP``), against the whole shift."""

from __future__ import annotations

import copy
import json

import pytest

from beamroute.cli import main
from beamroute.formats.solution_json import solution_from_dict
from beamroute.objective import Objective
from beamroute.operations import events_from_dict, from_plan, replan
from beamroute.operations.document import schedule_to_dict
from beamroute.operations.replan import shift_bound
from beamroute.plan import Plan
from beamroute.solvers.result import OPTIMAL_GAP
from beamroute.verify.files import file_violations

from .helpers import small
from .test_replan_matrix import plan_by_hand


def ev(*events):
    return events_from_dict({"format": "beamroute.events/1", "events": list(events)})


def claims(doc):
    return [v.message for v in file_violations(solution_from_dict(json.loads(json.dumps(doc))))]


@pytest.fixture(scope="module", params=["euclidean", "matrix"])
def doc(request):
    if request.param == "matrix":
        s = plan_by_hand()
        events = ev({"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0})
    else:
        inst = small(pairs=())
        s = from_plan(inst, Plan.from_routes(inst, [[1, 2], [3]]))
        events = ev({"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 7.0})
    new = replan(s, events, "cpsat", 10)
    return schedule_to_dict(new)


def test_an_exact_replan_states_optimal_with_the_shift_bound(doc):
    assert doc["status"] == "optimal" and doc["history"][-1]["residual"]["status"] == "optimal"
    # travel_time: the shift's bound is the frozen driving plus the residual bound, here the optimum
    assert doc["bound_s"] == pytest.approx(doc["objective_s"], rel=1e-6) and doc["gap"] <= OPTIMAL_GAP
    assert claims(doc) == []


@pytest.mark.parametrize(
    "corrupt, needle",
    [
        (lambda d: d.update(objective_s=d["objective_s"] + 1.0), "objective_s is"),
        (lambda d: d.update(bound_s=d["objective_s"] + 5.0, gap=None, status="feasible"), "is above the shift's"),
        (lambda d: d.update(gap=0.25), "gap is 0.25 but"),
        (lambda d: d.update(bound_s=0.9 * d["objective_s"], gap=0.1), "status 'optimal' needs a gap of at most"),
        (
            lambda d: d.update(bound_s=None, gap=None),
            "status 'optimal' needs a gap of at most 1e-06, but the file has no",
        ),
        (lambda d: d.update(bound_s=None), "is stated without a bound_s"),
        (lambda d: d.update(status="infeasible"), "says there is no plan"),
        (lambda d: d.update(travel_time_s=d["travel_time_s"] + 2.0), "travel_time_s is"),
        (lambda d: d.update(makespan_s=d["makespan_s"] - 2.0), "makespan_s is"),
    ],
)
def test_every_corrupted_claim_fails(doc, corrupt, needle):
    bad = copy.deepcopy(doc)
    corrupt(bad)
    got = claims(bad)
    assert got and all(needle in m or "needs a gap" in m for m in got), got
    assert any(needle in m for m in got), got


def test_a_corrupted_claim_down_the_chain_fails():
    s = plan_by_hand()
    new = replan(
        s,
        ev(
            {"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0},
            {"at_s": 25.0, "type": "cancel_task", "node": 4},
        ),
        "cpsat",
        10,
    )
    doc = schedule_to_dict(new)
    assert claims(doc) == [] and doc["history"][-2]["status"] == "optimal"
    doc["history"][-2]["gap"] = 0.5
    got = claims(doc)
    assert got and got[0].startswith("re-plan 1 of 2 (at 18 s): history[0].gap is 0.5"), got


def test_validate_exit_1_on_a_forged_status(doc, tmp_path, capsys):
    bad = copy.deepcopy(doc)
    bad.update(bound_s=0.5 * bad["objective_s"], gap=0.5)
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    capsys.readouterr()
    assert main(["validate", str(tmp_path / "bad.json")]) == 1
    assert "status 'optimal' needs a gap" in capsys.readouterr().out


def test_the_heuristic_claims_what_its_bound_shows():
    new = replan(
        plan_by_hand(),
        ev({"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0}),
        "heuristic",
        0.3,
        params={"iterations": 30},
    )
    doc = schedule_to_dict(new)
    assert claims(doc) == []
    if doc["status"] == "optimal":  # its lower bound met the residual plan
        assert doc["gap"] <= OPTIMAL_GAP
    else:
        assert doc["status"] == "feasible"


def test_makespan_bound_counts_the_down_robot():
    """makespan: the shift ends no earlier than a down robot's stop, nor than the residual bound."""
    s = plan_by_hand()
    s = from_plan(s.instance, s.plan, "ca", Objective("makespan"))
    new = replan(s, ev({"at_s": 18.0, "type": "robot_down", "robot": 1}), "cpsat", 10)
    # robot 1 stops at node 2 at 23; robot 2 serves 4 then 2 and is back at 75 (the optimum)
    assert new.plan.returns[1] == pytest.approx(75.0)
    assert shift_bound(new) == pytest.approx(75.0)
    doc = schedule_to_dict(new)
    assert doc["status"] == "optimal" and claims(doc) == []


def test_weighted_residual_optimum_is_not_claimed_as_the_shifts():
    """weighted (1·travel + 1·makespan): the shift's bound adds only the frozen driving, so when
    a down robot's stop does not set the makespan the residual optimum stays optimal; the gap
    written is the one of the shift's own objective and bound, whatever it is."""
    s = plan_by_hand()
    s = from_plan(s.instance, s.plan, "ca", Objective("weighted", (1.0, 1.0)))
    new = replan(s, ev({"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0}), "cpsat", 10)
    doc = schedule_to_dict(new)
    assert claims(doc) == []
    assert doc["bound_s"] <= doc["objective_s"] + 1e-9
    assert (doc["status"] == "optimal") == (doc["gap"] <= OPTIMAL_GAP)
