"""Re-planned files written before the flat history (``beamroute.solution/1``, each re-plan
nesting the file before under ``replan.previous``; ``tests/data/replan_v1``): they are read
(converted on read), validate, re-plan into the flat form and export."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from beamroute.cli import main
from beamroute.fleet_link.wire import check_message
from beamroute.formats import read_solution
from beamroute.formats.nested import flat_document
from beamroute.operations.document import schedule_from_dict
from beamroute.verify.files import check_solution_dict, file_violations

DATA = Path(__file__).resolve().parents[1] / "data" / "replan_v1"
#: file → (scheme, re-plans)
FILES = {
    "chain1_ca.json": ("ca", 1),
    "readme_chain2_ca.json": ("ca", 2),
    "chain3_cua.json": ("cua", 3),
    "chain10_ca.json": ("ca", 10),
    "rmf_weighted_chain3_ca.json": ("ca", 3),
    "rate_aware_chain2_ca.json": ("ca", 2),
}


def _nested(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def _depth(doc: dict) -> int:
    k = 0
    while "replan" in doc:
        doc, k = doc["replan"]["previous"], k + 1
    return k


@pytest.mark.parametrize("name", sorted(FILES))
def test_a_nested_file_reads_as_its_flat_history(name):
    doc = _nested(name)
    scheme, k = FILES[name]
    assert doc["format"] == "beamroute.solution/1" and _depth(doc) == k
    flat = flat_document(doc)
    assert flat["format"] == "beamroute.solution/2" and len(flat["history"]) == k
    assert "replan" not in flat and "previous" not in json.dumps(flat)
    assert flat["original"]["format"] == "beamroute.solution/1" and "replan" not in flat["original"]
    assert [e["at_s"] for e in flat["history"]] == sorted(e["at_s"] for e in flat["history"])
    assert flat["history"][-1]["routes"] == doc["routes"] and flat["instance"] == doc["instance"]
    sol = read_solution(DATA / name)
    assert sol.scheme == scheme and sol.data["history"] == flat["history"]
    assert file_violations(sol) == []
    rebuilt = schedule_from_dict(doc)
    assert rebuilt.plan.routes == sol.plan.routes and rebuilt.step is not None
    assert rebuilt.step.at == flat["history"][-1]["at_s"]


def test_a_forged_level_of_a_nested_file_fails():
    doc = _nested("chain3_cua.json")
    mid = doc["replan"]["previous"]  # the second re-plan
    route = next(r for r in mid["routes"] if r["arrival_s"])
    route["arrival_s"][-1] += 2.0
    assert check_solution_dict(doc) != []
    doc = _nested("chain3_cua.json")
    doc["replan"]["previous"]["replan"]["at_s"] = float("nan")
    with pytest.raises(ValueError, match=r"replan\.previous\^1\.replan\.at_s"):
        check_solution_dict(doc)


def _orders_pass_the_schema(folder: Path, robots: int) -> None:
    files = sorted(folder.glob("*.json"))
    assert len(files) == robots
    for f in files:
        check_message("order", json.loads(f.read_text()))  # the official VDA 5050 2.1.0 order schema


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FILES))
def test_a_nested_file_validates_replans_and_exports(name, tmp_path, capsys):
    src = DATA / name
    assert main(["validate", str(src)]) == 0
    assert "valid re-plan" in capsys.readouterr().out
    assert main(["export", str(src), "--format", "vda5050", "-o", str(tmp_path / "orders")]) == 0
    robots = len(_nested(name)["routes"])
    _orders_pass_the_schema(tmp_path / "orders", robots)
    last = max(e["at_s"] for e in flat_document(_nested(name))["history"])
    ev = tmp_path / "ev.json"
    event = (
        {"type": "delay", "robot": 2, "delay_s": 2.0}
        if name.startswith("rmf")
        # a lane graph
        else {"type": "new_task", "xy_m": [15.0, 20.0], "service_s": 3.0, "window_s": [0, 3600]}
    )
    ev.write_text(json.dumps({"format": "beamroute.events/1", "events": [{"at_s": last + 5.0, **event}]}))
    out = tmp_path / "more.json"
    assert (
        main(["replan", str(src), "-e", str(ev), "-o", str(out), "--solver", "heuristic", "--time-limit", "0.2"]) == 0
    )
    more = json.loads(out.read_text())
    k = FILES[name][1]
    assert more["format"] == "beamroute.solution/2" and len(more["history"]) == k + 1
    assert more["history"][:k] == flat_document(_nested(name))["history"]  # the history as read, then the new one
    assert "previous" not in json.dumps(more)
    assert main(["validate", str(out)]) == 0
    assert main(["export", str(out), "--format", "vda5050", "-o", str(tmp_path / "orders2")]) == 0
    _orders_pass_the_schema(tmp_path / "orders2", robots)
