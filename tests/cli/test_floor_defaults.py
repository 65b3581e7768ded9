"""A floor's instance balances the fleet by default: it carries the objective weighted (1, K),
which `solve` minimises unless told otherwise; the instance file keeps it and refuses a bad one."""

import json

import pytest

from beamroute.cli import main
from beamroute.errors import BeamrouteError
from beamroute.formats import instance_from_dict, instance_to_dict

TASKS = "pick_a1,pick_a2,pick_b1,pick_b2,pick_c1"


def _floor(tmp_path, *extra: str) -> dict:
    out = tmp_path / "floor.json"
    args = ["generate", "--floor", "examples/floor_rmf.yaml", "--tasks", TASKS, "--robots", "2", "--no-idle"]
    assert main([*args, *extra, "--out", str(out)]) == 0
    return json.loads(out.read_text())


def _solve(tmp_path, doc: dict, *extra: str, capsys) -> dict:
    f = tmp_path / "inst.json"
    f.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["solve", str(f), "--solver", "brute", "--json", "-", "--quiet", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_solve_minimises_the_floors_balanced_objective_unless_told_otherwise(tmp_path, capsys):
    doc = _floor(tmp_path)
    assert doc["objective"] == {"kind": "weighted", "weights": [1.0, 2.0]}
    balanced = _solve(tmp_path, doc, capsys=capsys)
    assert balanced["objective_name"] == "weighted" and balanced["objective_weights"] == [1.0, 2.0]
    plain = _solve(tmp_path, doc, "--objective", "travel_time", capsys=capsys)
    assert plain["objective_name"] == "travel_time"
    # the balanced plan's longest route is no longer than the travel-time plan's
    assert balanced["makespan_s"] <= plain["makespan_s"] + 1e-9
    assert balanced["travel_time_s"] >= plain["travel_time_s"] - 1e-9
    assert "objective" not in _floor(tmp_path, "--no-balance")


def test_an_instance_objective_round_trips_and_a_bad_one_is_refused(tmp_path):
    doc = _floor(tmp_path)
    assert instance_to_dict(instance_from_dict(doc))["objective"] == doc["objective"]
    for bad, field in (
        ({"kind": "rate_aware"}, "objective.kind"),
        ({"kind": "weighted", "weights": [0, 0]}, "objective.weights"),
        ({"kind": "makespan", "weights": [1, 1]}, "objective.weights"),
        ({"kind": "weighted", "weights": [1, 1], "lambda": 2}, "objective.lambda"),
        ("makespan", "objective"),
    ):
        with pytest.raises(BeamrouteError) as exc:
            instance_from_dict({**doc, "objective": bad})
        assert exc.value.field == field
