"""Charging stops in solution files (``docs/formats.md``, "Solution file"): a route's
``charges`` (the charger by name), ``energy_wh`` and ``return_energy_wh`` written and read back,
the energies judged as claims, and malformed charges refused naming the field.

Fixture: :mod:`charged_plan` (two robots with batteries, each charging once).
"""

from __future__ import annotations

import copy
import json

import pytest

from beamroute.charging import route_timeline
from beamroute.formats import read_solution, write_solution
from beamroute.formats.solution_json import (
    plan_from_routes_json,
    routes_from_json,
    routes_to_json,
    solution_from_dict,
    solution_to_dict,
)
from beamroute.instance import InstanceError, generate
from beamroute.plan import Plan, PlanError
from beamroute.solvers.result import Result, Status, Termination
from beamroute.verify.claims import solution_violations
from beamroute.verify.plan_checks import validate
from charged_plan import charged_instance, charged_plan


@pytest.fixture(scope="module")
def inst():
    return charged_instance()


@pytest.fixture(scope="module")
def plan(inst):
    return charged_plan(inst)


def _result(inst, plan: Plan) -> Result:
    obj = plan.travel_time(inst)
    return Result(
        status=Status.FEASIBLE,
        termination=Termination.TIME_LIMIT,
        scheme="ca",
        solver="fixed",
        objective=obj,
        plan=plan,
    )


@pytest.fixture(scope="module")
def doc(inst, plan):
    return json.loads(json.dumps(solution_to_dict(inst, _result(inst, plan))))


def _cli(*args: str) -> int:
    from beamroute.cli import main

    return main(list(args))


def test_fixture_is_a_valid_plan_that_needs_its_charges(inst, plan):
    assert validate(inst, plan) == []
    assert [c.charger for cs in plan.charges for c in cs] == [0, 1]
    bare = Plan(plan.routes, plan.start, plan.returns)  # the same routes without charging
    assert "energy" in {v.kind for v in validate(inst, Plan.from_routes(inst, bare.routes))}


def test_routes_written_with_charges_and_energy(inst, plan, doc):
    route = doc["routes"][0]
    assert set(route) == {"robot", "nodes", "arrival_s", "return_s", "charges", "energy_wh", "return_energy_wh"}
    (c,) = plan.charges[0]
    assert route["charges"] == [
        {
            "charger": "c1",
            "after_position": 1,
            "start_s": round(c.start, 9),
            "end_s": round(c.end, 9),
            "wh": round(c.wh, 9),
        }
    ]
    tl = route_timeline(inst, 0, plan.routes[0], plan.start[0], plan.charges[0])
    assert route["energy_wh"] == [round(e, 9) for e in tl.energy]
    assert route["return_energy_wh"] == round(tl.back_energy, 9)
    assert doc["routes"][1]["charges"][0]["charger"] == "c2"
    # without the instance: the charger by index, no energies (they need the batteries)
    bare = routes_to_json(plan)[0]
    assert bare["charges"][0]["charger"] == 0 and "energy_wh" not in bare


def test_round_trip_through_a_file(tmp_path, inst, plan):
    path = write_solution(tmp_path / "plan.json", inst, _result(inst, plan))
    sol = read_solution(path)
    assert sol.plan is not None and sol.plan.routes == plan.routes
    for got, want in zip(sol.plan.charges, plan.charges):
        assert [(c.charger, c.after) for c in got] == [(c.charger, c.after) for c in want]
        for a, b in zip(got, want):
            assert (a.start, a.end, a.wh) == pytest.approx((b.start, b.end, b.wh), abs=1e-9)
    assert sol.energy_wh is not None and len(sol.energy_wh) == 2
    assert solution_violations(sol) == []
    assert _cli("validate", str(path)) == 0
    # written again, the same document
    again = solution_to_dict(sol.instance, _result(sol.instance, sol.plan))
    assert again["routes"] == json.loads(path.read_text())["routes"]


def test_charger_by_index(inst, plan, doc):
    data = copy.deepcopy(doc)
    data["routes"][1]["charges"][0]["charger"] = 1
    sol = solution_from_dict(data)
    assert sol.plan is not None and sol.plan.charges[1][0].charger == 1
    assert solution_violations(sol) == []
    got = plan_from_routes_json(data["routes"], 6, 2, chargers=inst.chargers)
    assert got.charges[0][0].charger == 0


def test_tampered_energy_is_a_claim(doc):
    data = copy.deepcopy(doc)
    data["routes"][0]["energy_wh"][1] += 0.5
    problems = solution_violations(solution_from_dict(data))
    assert [p.kind for p in problems] == ["claim"]
    assert "energy_wh of robot 1 at node 2" in problems[0].message
    data = copy.deepcopy(doc)
    data["routes"][1]["return_energy_wh"] -= 1e-3
    (p,) = solution_violations(solution_from_dict(data))
    assert p.kind == "claim" and "return_energy_wh of robot 2" in p.message
    # within the tolerance (1e-6 Wh): not a claim
    data = copy.deepcopy(doc)
    data["routes"][0]["energy_wh"][0] += 5e-7
    assert solution_violations(solution_from_dict(data)) == []
    # a stated wh of a charge that the charger cannot give is the validator's (kind charge)
    data = copy.deepcopy(doc)
    data["routes"][0]["charges"][0]["wh"] += 5.0
    assert [p.kind for p in solution_violations(solution_from_dict(data))] == ["charge"]


def test_energy_without_a_battery_is_a_claim():
    inst = generate("A", 4, 2, seed=0)
    plan = Plan.from_routes(inst, [[1, 2], [3, 4]])
    data = json.loads(json.dumps(solution_to_dict(inst, _result(inst, plan))))
    data["routes"][1]["energy_wh"] = [50.0, 40.0]
    (p,) = solution_violations(solution_from_dict(data))
    assert p.kind == "claim" and "robot 2" in p.message and "has no battery" in p.message


def test_unknown_charger_name(tmp_path, capsys, doc):
    data = copy.deepcopy(doc)
    data["routes"][1]["charges"][0]["charger"] = "c9"
    with pytest.raises(InstanceError) as err:
        solution_from_dict(data)
    assert err.value.field == "routes[1].charges[0].charger"
    assert "'c9'" in str(err.value) and "'c1', 'c2'" in str(err.value)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    capsys.readouterr()
    assert _cli("validate", str(path)) == 2
    out = capsys.readouterr().err
    assert out.startswith("error: ") and out.count("\n") == 1 and "routes[1].charges[0].charger" in out


def test_a_name_needs_the_instance(doc):
    with pytest.raises(PlanError, match=r"routes\[0\]\.charges\[0\]\.charger"):
        plan_from_routes_json(doc["routes"])
    with pytest.raises(InstanceError) as err:
        routes_from_json(doc["routes"], root="history[0].routes")
    assert err.value.field == "history[0].routes[0].charges[0].charger"


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (lambda r: r.update(charges={"charger": "c1"}), "routes[0].charges"),
        (lambda r: r["charges"].append(3), "routes[0].charges[1]"),
        (lambda r: r["charges"][0].pop("wh"), "routes[0].charges[0].wh"),
        (lambda r: r["charges"][0].pop("after_position"), "routes[0].charges[0].after_position"),
        (lambda r: r["charges"][0].update(after_position=4), "routes[0].charges[0].after_position"),
        (lambda r: r["charges"][0].update(after_position=1.0), "routes[0].charges[0].after_position"),
        (lambda r: r["charges"][0].update(start_s="17"), "routes[0].charges[0].start_s"),
        (lambda r: r["charges"][0].update(end_s=True), "routes[0].charges[0].end_s"),
        (lambda r: r["charges"][0].update(charger=2), "routes[0].charges[0].charger"),
        (lambda r: r["charges"][0].update(charger=None), "routes[0].charges[0].charger"),
        (lambda r: r.update(energy_wh=[1.0, 2.0]), "routes[0].energy_wh"),
        (lambda r: r["energy_wh"].__setitem__(1, "x"), "routes[0].energy_wh[1]"),
        (lambda r: r.update(return_energy_wh=False), "routes[0].return_energy_wh"),
    ],
)
def test_bad_charges_name_the_field(doc, edit, field):
    data = copy.deepcopy(doc)
    edit(data["routes"][0])
    with pytest.raises(InstanceError) as err:
        solution_from_dict(data)
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_a_file_without_charges_reads_as_before(tmp_path):
    inst = generate("A", 5, 2, seed=1)
    plan = Plan.from_routes(inst, [[1, 2], [3, 4, 5]])
    data = solution_to_dict(inst, _result(inst, plan))
    assert all(set(r) == {"robot", "nodes", "arrival_s", "return_s"} for r in data["routes"])
    sol = solution_from_dict(json.loads(json.dumps(data)))
    assert sol.plan is not None and sol.plan.charges == () and sol.energy_wh is None
    assert solution_violations(sol) == []
    # an empty charges list is no charge
    data["routes"][0]["charges"] = []
    sol = solution_from_dict(json.loads(json.dumps(data)))
    assert sol.plan is not None and sol.plan.charges == ()


def test_the_replan_reader_keeps_the_charges(doc):
    """``beamroute replan`` reads the plan with its instance's chargers, and the re-plan keeps
    the charges begun before the events."""
    from beamroute.operations.replan import replan
    from beamroute.verify.files import document_violations
    from beamroute.verify.replan import check_replan

    _, problems, schedule = document_violations(copy.deepcopy(doc))
    assert problems == [] and schedule is not None
    assert [c.charger for cs in schedule.plan.charges for c in cs] == [0, 1]
    events = {"format": "beamroute.events/1", "events": [{"at_s": 10.0, "type": "cancel_task", "node": 3}]}
    new = replan(schedule, events)
    begun = [c for cs in schedule.plan.charges for c in cs if c.start <= 10.0]
    assert all(any(c == d for cs in new.plan.charges for d in cs) for c in begun)
    assert check_replan(schedule, 10.0, new.step.events, new.plan, schedule.scheme) == []
