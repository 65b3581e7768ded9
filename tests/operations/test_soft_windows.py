"""Soft windows: a lateness cost instead of infeasibility (checked by hand on the three-node
instance of tests/operations/helpers.py; every engine optimises them, brute is the reference)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from beamroute import SolveError, solve
from beamroute.cli import main
from beamroute.formats import instance_from_dict, instance_to_dict, write_instance
from beamroute.objective import Objective, lateness, lateness_cost
from beamroute.plan import Plan
from beamroute.verify.plan_checks import validate

from .helpers import small


@pytest.fixture
def tight():
    # node 2 at (20, 0) cannot start before 20 s; its window closes at 15 s
    return small(pairs=()).replace(windows=[[0, 1000], [0, 15], [0, 1000]])


def test_hard_windows_stay_the_default(tight):
    assert tight.late_weight is None
    assert solve(tight, "ca", "brute").plan is None
    assert tight.replace(late_weight=[0.0, 0.0, 0.0]).late_weight is None  # all zero: hard


def test_a_late_plan_not_infeasible(tight):
    soft = tight.replace(late_weight=[0.0, 2.0, 0.0])
    r = solve(soft, "ca", "brute")
    # robot 1 goes to 2 first (late 5 s, cost 10) then 1: travel 20 + 10 + 10 + robot 2's 20 = 60
    assert r.plan.routes == ((2, 1), (3,)) and r.objective == pytest.approx(70.0)
    assert lateness(soft, r.plan).tolist() == [0.0, 5.0, 0.0]
    assert validate(soft, r.plan) == []
    other = Plan.from_routes(soft, [[1, 2], [3]])  # node 2 at 25: 10 s late
    assert lateness_cost(soft, other) == pytest.approx(20.0)
    assert Objective("makespan").value(soft, other) == pytest.approx(50.0 + 20.0)
    assert validate(tight, other)[0].kind == "window"  # hard: a violation


@pytest.mark.slow
@pytest.mark.parametrize("name", ["heuristic", "cpsat", "milp"])
def test_every_engine_optimises_soft_windows_as_brute_does(tight, name):
    soft = tight.replace(late_weight=[0.0, 2.0, 0.0])
    ref = solve(soft, "ca", "brute")
    r = solve(soft, "ca", name, time_limit=30, seed=0)
    assert r.plan is not None and validate(soft, r.plan) == []
    assert r.objective == pytest.approx(ref.objective, abs=1e-5)
    assert r.objective == pytest.approx(Objective().value(soft, r.plan), abs=1e-9)  # the stated cost is the real one


def test_an_engine_without_soft_windows_is_refused_naming_those_with(tight, monkeypatch):
    from dataclasses import replace

    from beamroute.solvers import registry

    monkeypatch.setitem(
        registry.ENGINES,
        "milp",
        replace(
            registry.ENGINES["milp"], capabilities=replace(registry.ENGINES["milp"].capabilities, soft_windows=False)
        ),
    )
    with pytest.raises(SolveError, match="soft windows.*use cpsat, heuristic, brute"):
        solve(tight.replace(late_weight=[0.0, 2.0, 0.0]), "ca", "milp")


def test_file_round_trip_and_cli(tight, tmp_path, capsys):
    soft = tight.replace(late_weight=[0.0, 2.0, 0.0])
    d = instance_to_dict(soft)
    assert [n.get("late_weight") for n in d["nodes"]] == [None, 2.0, None]
    assert np.array_equal(instance_from_dict(d).late_weight, [0.0, 2.0, 0.0])
    assert "late_weight" not in json.dumps(instance_to_dict(tight))
    bad = dict(d, nodes=[dict(d["nodes"][0], late_weight=-1.0), *d["nodes"][1:]])
    with pytest.raises(ValueError, match=r"nodes\[0\].late_weight"):
        instance_from_dict(bad)
    write_instance(tmp_path / "i.json", soft)
    assert main(["solve", str(tmp_path / "i.json"), "--solver", "brute", "--json", str(tmp_path / "s.json")]) == 0
    sol = json.loads((tmp_path / "s.json").read_text())
    assert sol["lateness"] == [{"node": 2, "late_s": 5.0}] and sol["objective_s"] == pytest.approx(70.0)
    capsys.readouterr()
    assert main(["validate", str(tmp_path / "s.json")]) == 0
    assert "node 2 5.000 s late" in capsys.readouterr().out
    assert main(["evaluate", str(tmp_path / "s.json"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["late_s"] == [0.0, 5.0, 0.0]


def test_a_delay_makes_a_late_replan_not_infeasible():
    from beamroute.operations import ReplanError, events_from_dict, from_plan, replan

    hard = small(pairs=()).replace(windows=[[0, 1000], [0, 27], [0, 1000]])  # node 2 planned at 25
    delay = events_from_dict(
        {"format": "beamroute.events/1", "events": [{"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 7.0}]}
    )
    with pytest.raises(ReplanError, match="no plan"):
        replan(from_plan(hard, Plan.from_routes(hard, [[1, 2], [3]])), delay, "brute")
    soft = hard.replace(late_weight=[0.0, 1.5, 0.0])
    s = from_plan(soft, Plan.from_routes(soft, [[1, 2], [3]]))
    new = replan(s, delay, "brute")
    # node 2 now at 32: 5 s late, cost 7.5 on top of the unchanged 60 s of travel
    assert new.plan.start[0][1] == pytest.approx(32.0)
    assert lateness(new.instance, new.plan)[1] == pytest.approx(5.0)
    assert new.objective_value == pytest.approx(60.0 + 7.5)


@pytest.mark.parametrize(
    "stated, ok",
    [
        ([{"node": 2, "late_s": 5.0}], True),  # the truth (node 2 at 20 s, closes at 15 s)
        (None, True),  # not stated: nothing to check
        ([], False),  # hides the late task
        ([{"node": 2, "late_s": 1.0}], False),  # wrong seconds
        ([{"node": 2, "late_s": 5.0}, {"node": 1, "late_s": 0.5}], False),  # an on-time task listed late
        ([{"node": "x"}], False),  # garbage
        ("late", False),
    ],
)
def test_validate_checks_the_stated_lateness(tight, tmp_path, capsys, stated, ok):
    """Acceptance: a solution file's ``lateness`` is a claim like ``collisions``; a
    wrong one was reported as 'stated numbers match the plan'."""
    write_instance(tmp_path / "i.json", tight.replace(late_weight=[0.0, 2.0, 0.0]))
    assert main(["solve", str(tmp_path / "i.json"), "--solver", "brute", "--json", str(tmp_path / "s.json")]) == 0
    sol = json.loads((tmp_path / "s.json").read_text())
    if stated is None:
        del sol["lateness"]
    else:
        sol["lateness"] = stated
    (tmp_path / "t.json").write_text(json.dumps(sol))
    capsys.readouterr()
    assert main(["validate", str(tmp_path / "t.json")]) == (0 if ok else 1)
    out = capsys.readouterr().out
    assert ("claim: lateness" in out) is not ok, out


@pytest.mark.parametrize("weight", [1e6 * 1.0001, 1e308])
def test_a_weight_beyond_the_cap_is_refused(tight, tmp_path, capsys, weight):
    # beyond LATE_WEIGHT_MAX the exact engines' integer objectives overflow (1e308: CP-SAT "feasible" without routes)
    d = instance_to_dict(tight.replace(late_weight=[0.0, 2.0, 0.0]))
    d["nodes"][1]["late_weight"] = weight
    f = tmp_path / "i.json"
    f.write_text(json.dumps(d))
    assert main(["solve", str(f), "--solver", "cpsat"]) == 2
    err = capsys.readouterr().err
    assert "nodes[1].late_weight" in err and "[0, 1e+06]" in err and err.count("\n") == 1
    d["nodes"][1]["late_weight"] = 1e6  # the cap itself is a valid weight: every engine agrees with brute
    f.write_text(json.dumps(d))
    ref = solve(instance_from_dict(d), "ca", "brute")
    assert solve(instance_from_dict(d), "ca", "cpsat", time_limit=30).objective == pytest.approx(ref.objective)
