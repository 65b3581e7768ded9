"""Long chains of re-plans: every level is checked once (not once per level above it), the JSON
depth limit counts within each embedded solution, and a file never chains more re-plans than
``validate`` reads (``formats.json_numbers.MAX_REPLAN_CHAIN``)."""

from __future__ import annotations

import json

import pytest

from beamroute import generate, solve
from beamroute.cli import main
from beamroute.formats import json_numbers, operations_json
from beamroute.formats.json_numbers import MAX_JSON_DEPTH, check_json_numbers
from beamroute.formats.operations_json import chain_room, check_solution_dict, schedule_from_dict, schedule_to_dict
from beamroute.instance import InstanceError
from beamroute.operations import events_from_dict, from_plan, replan


def _chain(levels: int):
    inst = generate("A", 3, 2, seed=1, window_s=(0, 5000), depot_window_s=(0, 5000))
    res = solve(inst, "ca", "brute")
    s = from_plan(inst, res.plan, "ca", result=res)
    evs = events_from_dict({"format": "beamroute.events/1", "events": [
        {"at_s": 0.5 + 0.01 * i, "type": "delay", "robot": 1 + i % 2, "delay_s": 0.001} for i in range(levels)]})
    return s, replan(s, evs, "brute", 5)


@pytest.fixture(scope="module")
def deep(tmp_path_factory):
    """A chain of 40 re-plans (80 levels of nesting from the top: beyond MAX_JSON_DEPTH)."""
    _, new = _chain(40)
    f = tmp_path_factory.mktemp("chain") / "deep.json"
    f.write_text(json.dumps(schedule_to_dict(new)))
    return f


@pytest.mark.slow
def test_a_long_honest_chain_validates_and_replans(deep, tmp_path, capsys):
    assert main(["validate", str(deep)]) == 0
    ev = tmp_path / "ev.json"
    ev.write_text(json.dumps({"format": "beamroute.events/1", "events": [
        {"at_s": 2.0, "type": "delay", "robot": 1, "delay_s": 1.0}]}))
    assert main(["replan", str(deep), "--events", str(ev), "-o", str(tmp_path / "more.json"), "--solver", "brute"]) == 0
    assert main(["validate", str(tmp_path / "more.json")]) == 0


def test_each_level_is_rebuilt_once_per_check(deep, monkeypatch):
    doc = json.loads(deep.read_text())
    calls = []
    real = operations_json._schedule_from_dict
    monkeypatch.setattr(operations_json, "_schedule_from_dict", lambda d, w: calls.append(1) or real(d, w))
    assert check_solution_dict(doc) == []
    assert len(calls) == 40  # every solution below the top (39 re-plans, the plan from scratch) once, not 40 · 41 / 2
    # the cache ends with the check: a document changed afterwards is judged afresh
    route = next(r for r in doc["replan"]["previous"]["routes"] if r["arrival_s"])
    route["arrival_s"][0] += 1.0
    assert check_solution_dict(doc) != []
    schedule_from_dict(doc)  # and rebuilt outside a check too, not taken from a stale cache


def test_depth_counts_within_each_embedded_solution():
    inner: dict = {"format": "x"}
    doc = inner
    for _ in range(MAX_JSON_DEPTH):  # 2 levels per re-plan: 2 · 64 levels in all
        doc = {"format": "x", "replan": {"at_s": 1.0, "previous": doc}}
    check_json_numbers(doc)
    nested: list = []
    for _ in range(MAX_JSON_DEPTH):
        nested = [nested]
    with pytest.raises(InstanceError, match="nested deeper than 64"):
        check_json_numbers({"routes": nested})
    with pytest.raises(InstanceError, match="nested deeper than 64"):  # inside an embedded solution too
        check_json_numbers({"replan": {"previous": {"routes": nested}}})


def test_a_chain_longer_than_the_cap_is_refused(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(json_numbers, "MAX_REPLAN_CHAIN", 3)
    monkeypatch.setattr(operations_json, "MAX_REPLAN_CHAIN", 3)
    first, three = _chain(3)
    f = tmp_path / "three.json"
    f.write_text(json.dumps(schedule_to_dict(three)))
    assert main(["validate", str(f)]) == 0
    ev = tmp_path / "ev.json"
    ev.write_text(json.dumps({"format": "beamroute.events/1", "events": [
        {"at_s": 2.0, "type": "delay", "robot": 1, "delay_s": 1.0}]}))
    capsys.readouterr()
    assert main(["replan", str(f), "--events", str(ev), "-o", str(tmp_path / "four.json"), "--solver", "brute"]) == 2
    err = capsys.readouterr().err
    assert "would chain 4 re-plans (3 already)" in err and err.count("\n") == 1
    assert not (tmp_path / "four.json").exists()
    assert chain_room(first, events_from_dict({"format": "beamroute.events/1", "events": []})) is None
    _, four = _chain(4)
    (tmp_path / "forged.json").write_text(json.dumps(schedule_to_dict(four)))
    assert main(["validate", str(tmp_path / "forged.json")]) == 2
    assert "a chain of more than 3 re-plans" in capsys.readouterr().err
