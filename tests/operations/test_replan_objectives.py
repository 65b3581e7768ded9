"""A re-plan under every objective: the whole shift's objective is :meth:`Objective.value` of the
stitched plan (``rate_aware``'s interference over frozen and new services, soft windows'
lateness), the file states it and the validator's claim check agrees; ``replan`` and ``simulate``
check their outputs before any work."""

from __future__ import annotations

import json

import pytest

from beamroute import solve
from beamroute.cli import main
from beamroute.formats import read_solution, write_instance
from beamroute.formats.solution_json import solution_from_dict
from beamroute.instance import generate as generate_scenario
from beamroute.objective import Objective, interference_cost, lateness_cost
from beamroute.operations import events_from_dict, from_plan, replan
from beamroute.operations.document import schedule_to_dict
from beamroute.plan import Plan
from beamroute.verify.files import file_violations

from .helpers import small

LAM = 0.05  # s per Mbit: small, so MP-CUA plans keep overlaps and the term is not 0

EVENTS = {
    "format": "beamroute.events/1",
    "events": [
        {"at_s": 20.0, "type": "new_task", "xy_m": [12.5, 31.25], "service_s": 5.0, "window_s": [0, 3600]},
        {"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 15.0},
    ],
}


@pytest.fixture(scope="module")
def rate_aware_shift():
    inst = generate_scenario("A", 8, robots=2, seed=3)
    obj = Objective("rate_aware", rate_weight=LAM)
    r = solve(inst, "cua", "heuristic", objective=obj, params={"iterations": 300}, seed=0)
    assert r.plan is not None
    s = from_plan(inst, r.plan, "cua", obj, result=r)
    return s, replan(s, events_from_dict(EVENTS), "heuristic", 5.0, params={"iterations": 300})


def test_rate_aware_replan_counts_the_interference_of_the_whole_shift(rate_aware_shift):
    old, new = rate_aware_shift
    mbit = interference_cost(new.instance, new.plan, new.objective)
    assert mbit > 0  # MP-CUA at a small λ: some cross-cell services overlap
    assert new.objective_value == pytest.approx(new.travel_time + LAM * mbit, rel=1e-12)
    assert new.objective_value > new.travel_time  # not travel (+ makespan) only


def test_rate_aware_replan_file_states_it_and_validates(rate_aware_shift, tmp_path, capsys):
    _, new = rate_aware_shift
    doc = schedule_to_dict(new)
    assert doc["objective_name"] == "rate_aware"
    assert doc["objective_spec"]["rate_weight_s_per_mbit"] == LAM
    assert doc["objective_s"] == pytest.approx(new.objective_value, rel=1e-9)
    assert file_violations(solution_from_dict(doc)) == []
    path = tmp_path / "new.json"
    path.write_text(json.dumps(doc))
    assert main(["validate", str(path)]) == 0
    capsys.readouterr()
    # the old re-plan's number (travel only) is now a wrong claim
    path.write_text(json.dumps(dict(doc, objective_s=new.travel_time)))
    assert main(["validate", str(path)]) == 1
    assert "objective_s" in capsys.readouterr().out
    # a spec with another λ is checked with that λ: the stated objective no longer matches
    path.write_text(json.dumps(dict(doc, objective_spec=dict(doc["objective_spec"], rate_weight_s_per_mbit=1.0))))
    assert main(["validate", str(path)]) == 1


def test_soft_windows_compose_with_rate_aware():
    # three nodes without a network: rate_aware needs one, so use a generated instance
    inst = generate_scenario("A", 6, robots=2, seed=1)
    plan = solve(inst, "cua", "heuristic", params={"iterations": 100}).plan
    assert plan is not None
    t = plan.service_start(inst.n)[1:]
    soft = inst.replace(windows=[[0.0, max(float(x) - 3.0, 0.0)] for x in t], late_weight=[2.0] * inst.n)
    obj = Objective("rate_aware", rate_weight=LAM)
    late = lateness_cost(soft, plan)
    assert late == pytest.approx(2.0 * sum(min(3.0, float(x)) for x in t))
    assert obj.value(soft, plan) == pytest.approx(obj.value(inst, plan) + late)
    parts = obj.parts(soft, plan)
    assert parts["travel_time_s"] + parts["interference_cost_s"] + parts["lateness_cost_s"] == pytest.approx(
        obj.value(soft, plan)
    )


def test_weighted_replan_with_soft_windows_validates(tmp_path):
    inst = small(pairs=()).replace(windows=[[0, 1000], [0, 27], [0, 1000]], late_weight=[0.0, 1.5, 0.0])
    obj = Objective("weighted", (1.0, 0.5))
    s = from_plan(inst, Plan.from_routes(inst, [[1, 2], [3]]), "ca", obj)
    new = replan(
        s,
        events_from_dict(
            {"format": "beamroute.events/1", "events": [{"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 7.0}]}
        ),
        "brute",
    )
    # node 2 at 32 (5 s late, cost 7.5); travel 60 s, last return 57 s
    assert new.objective_value == pytest.approx(60.0 + 0.5 * 57.0 + 7.5)
    doc = schedule_to_dict(new)
    assert doc["lateness"] == [{"node": 2, "late_s": 5.0}]
    assert file_violations(solution_from_dict(doc)) == []
    bad = dict(doc, lateness=[{"node": 2, "late_s": 1.0}])
    assert [v.kind for v in file_violations(solution_from_dict(bad))] == ["claim"]


@pytest.fixture(scope="module")
def plan_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("outs")
    inst = small(pairs=())
    write_instance(d / "inst.json", inst)
    assert main(["solve", str(d / "inst.json"), "--solver", "brute", "--json", str(d / "plan.json")]) == 0
    (d / "ev.json").write_text(
        json.dumps(
            {"format": "beamroute.events/1", "events": [{"at_s": 12.0, "type": "delay", "robot": 1, "delay_s": 3.0}]}
        )
    )
    return d


@pytest.mark.parametrize("which", ["plan.json", "ev.json"])
def test_replan_refuses_to_write_over_an_input(plan_files, which, capsys):
    before = (plan_files / which).read_text()
    args = [
        "replan",
        str(plan_files / "plan.json"),
        "--events",
        str(plan_files / "ev.json"),
        "-o",
        str(plan_files / which),
        "--solver",
        "brute",
    ]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "is the input file" in err and "Traceback" not in err
    assert (plan_files / which).read_text() == before


def test_replan_to_stdout_writes_the_file_only(plan_files, capsys):
    assert (
        main(
            [
                "replan",
                str(plan_files / "plan.json"),
                "--events",
                str(plan_files / "ev.json"),
                "-o",
                "-",
                "--solver",
                "brute",
            ]
        )
        == 0
    )
    cap = capsys.readouterr()
    doc = json.loads(cap.out)  # standard output is the solution file and nothing else
    assert doc["history"][-1]["at_s"] == 12.0 and "re-plan at 12 s" in cap.err
    assert file_violations(solution_from_dict(doc)) == []


def test_replan_refuses_a_folder_output_before_solving(plan_files, capsys):
    assert (
        main(
            [
                "replan",
                str(plan_files / "plan.json"),
                "--events",
                str(plan_files / "ev.json"),
                "-o",
                str(plan_files),
                "--solver",
                "brute",
            ]
        )
        == 2
    )
    assert "not a regular file" in capsys.readouterr().err


def test_simulate_checks_its_folder_first(plan_files, capsys):
    args = ["simulate", str(plan_files / "inst.json"), "--seed", "1", "--no-figures"]
    assert main([*args, "--out", str(plan_files / "plan.json")]) == 2  # a file, not a folder
    assert "not a folder" in capsys.readouterr().err
    assert main([*args, "--out", "-"]) == 2
    assert "standard output" in capsys.readouterr().err


def test_validate_reads_a_replan_file_with_unserved_nodes(plan_files, tmp_path):
    assert (
        main(
            [
                "replan",
                str(plan_files / "plan.json"),
                "--events",
                str(plan_files / "ev.json"),
                "-o",
                str(tmp_path / "new.json"),
                "--solver",
                "brute",
            ]
        )
        == 0
    )
    sol = read_solution(tmp_path / "new.json")
    assert file_violations(sol) == []
