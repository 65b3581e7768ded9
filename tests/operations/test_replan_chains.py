"""Long re-plan histories: a file holds the original plan once and one entry per re-plan (no
nested copies, no cap on their number), checking one rebuilds each re-plan once, and the JSON
depth limit never grows with the history."""

from __future__ import annotations

import json

import pytest

from beamroute import generate, solve
from beamroute.cli import main
from beamroute.formats.json_numbers import MAX_JSON_DEPTH, check_json_numbers
from beamroute.formats.nested import check_solution_numbers
from beamroute.instance import InstanceError
from beamroute.operations import events_from_dict, from_plan, replan
from beamroute.operations.document import schedule_from_dict, schedule_to_dict
from beamroute.verify import replan as verify_replan
from beamroute.verify.files import check_solution_dict


def _chain(levels: int):
    inst = generate("A", 3, 2, seed=1, window_s=(0, 5000), depot_window_s=(0, 5000))
    res = solve(inst, "ca", "brute")
    s = from_plan(inst, res.plan, "ca", result=res)
    evs = events_from_dict(
        {
            "format": "beamroute.events/1",
            "events": [
                {"at_s": 0.5 + 0.01 * i, "type": "delay", "robot": 1 + i % 2, "delay_s": 0.001} for i in range(levels)
            ],
        }
    )
    return s, replan(s, evs, "brute", 5)


@pytest.fixture(scope="module")
def deep(tmp_path_factory):
    """A history of 300 re-plans (more than the 250 a nested file could chain)."""
    _, new = _chain(300)
    f = tmp_path_factory.mktemp("chain") / "deep.json"
    f.write_text(json.dumps(schedule_to_dict(new)))
    return f


@pytest.mark.slow
def test_a_long_honest_history_validates_and_replans(deep, tmp_path, capsys):
    assert main(["validate", str(deep)]) == 0
    ev = tmp_path / "ev.json"
    ev.write_text(
        json.dumps(
            {"format": "beamroute.events/1", "events": [{"at_s": 5.0, "type": "delay", "robot": 1, "delay_s": 1.0}]}
        )
    )
    assert main(["replan", str(deep), "--events", str(ev), "-o", str(tmp_path / "more.json"), "--solver", "brute"]) == 0
    assert main(["validate", str(tmp_path / "more.json")]) == 0
    more = json.loads((tmp_path / "more.json").read_text())
    assert len(more["history"]) == 301 and more["history"][:300] == json.loads(deep.read_text())["history"]


@pytest.mark.slow
def test_each_replan_is_rebuilt_once_per_check(deep, monkeypatch):
    doc = json.loads(deep.read_text())
    assert "previous" not in json.dumps(doc) and doc["format"] == "beamroute.solution/2"
    calls = []
    real = verify_replan.split_replan
    monkeypatch.setattr(verify_replan, "split_replan", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert check_solution_dict(doc) == []
    assert len(calls) == 300  # one residual problem per re-plan, not 300 · 301 / 2
    route = next(r for r in doc["history"][150]["routes"] if r["arrival_s"])
    route["arrival_s"][-1] += 1.0  # a re-plan in the middle forged
    assert check_solution_dict(doc) != []


def test_a_short_history_holds_the_original_once_and_rebuilds():
    first, three = _chain(3)
    doc = json.loads(json.dumps(schedule_to_dict(three)))
    assert [e["at_s"] for e in doc["history"]] == [0.5, 0.51, 0.52] and "replan" not in doc
    assert doc["original"] == json.loads(json.dumps(schedule_to_dict(first)))
    assert check_solution_dict(doc) == []
    again = schedule_from_dict(doc)
    assert again.plan.routes == three.plan.routes and again.step is not None and again.step.at == 0.52
    assert again.root.plan.routes == first.plan.routes


def test_depth_counts_from_the_top_only():
    nested: list = []
    for _ in range(MAX_JSON_DEPTH):
        nested = [nested]
    with pytest.raises(InstanceError, match="nested deeper than 64"):
        check_json_numbers({"routes": nested})
    doc: dict = {"format": "x"}
    for _ in range(MAX_JSON_DEPTH):  # the generic walk knows nothing of re-plans: 2 · 64 levels are too deep
        doc = {"format": "x", "replan": {"at_s": 1.0, "previous": doc}}
    with pytest.raises(InstanceError, match="nested deeper than 64"):
        check_json_numbers(doc)


def test_a_nested_file_of_format_1_is_checked_level_by_level():
    """Files written before the flat history nest a level per re-plan: their numbers are checked
    per embedded solution (named ``replan.previous^k``), however long the chain."""
    doc: dict = {"format": "beamroute.solution/1", "routes": []}
    for _ in range(300):
        doc = {"format": "beamroute.solution/1", "replan": {"at_s": 1.0, "previous": doc}}
    check_solution_numbers(doc)
    inner = doc
    for _ in range(7):
        inner = inner["replan"]["previous"]
    inner["replan"]["at_s"] = float("nan")
    with pytest.raises(InstanceError, match=r"replan\.previous\^7\.replan\.at_s"):
        check_solution_numbers(doc)
