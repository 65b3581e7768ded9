"""The CLI on matrix and lane-graph instances: solve with every engine, validate,
evaluate, explain; a malformed travel model or an unreachable vertex exits 2 with one line."""

import json
from pathlib import Path

import pytest

from beamroute.cli import main
from beamroute.formats import read_solution
from beamroute.solvers import available_engines

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"


@pytest.mark.slow
@pytest.mark.parametrize("example, travel", [("travel_matrix.json", 45.0), ("travel_graph.json", 45.0)])
def test_solve_validate_evaluate_explain(tmp_path, capsys, example, travel):
    inst = EXAMPLES / example
    for engine in [e for e in ("brute", "milp", "cpsat", "heuristic") if e in available_engines()]:
        sol = tmp_path / f"{engine}.json"
        extra = ["--time-limit", "2"] if engine == "heuristic" else []
        assert main(["solve", str(inst), "--solver", engine, "--json", str(sol), *extra]) == 0
        got = read_solution(sol)
        assert got.plan.travel_time(got.instance) == pytest.approx(travel, abs=1e-6), engine
        assert main(["validate", str(sol)]) == 0
        assert main(["evaluate", str(sol)]) == 0
    assert main(["explain", str(inst)]) == 0
    assert "nothing to explain" in capsys.readouterr().out


def test_matrix_example_optimum_by_hand(tmp_path):
    """Three nodes, one robot: the best order is 1, 2, 3 (12 + 11 + 10 + 12 = 45 s of travel
    on the closed matrix; every other order costs more, e.g. 3, 2, 1: 14 + 9 + 13 + 15 = 51)."""
    sol = tmp_path / "s.json"
    assert main(["solve", str(EXAMPLES / "travel_matrix.json"), "--solver", "brute", "--json", str(sol)]) == 0
    assert json.loads(sol.read_text())["routes"][0]["nodes"] == [1, 2, 3]


@pytest.mark.parametrize(
    "edit, words",
    [
        (
            lambda d: d["travel"]["lanes"].pop(3),
            "instance field 'nodes[0].vertex': the depot vertex 'dock' cannot be reached from vertex 'B'",
        ),
        (lambda d: d["travel"]["lanes"][0].update({"to": "Z"}), "instance field 'travel.lanes[0].to'"),
        (lambda d: d["nodes"][0].update({"xy_m": [3.0, 3.0]}), "instance field 'nodes[0].xy_m'"),
    ],
)
def test_bad_graph_files_exit_2_with_one_line(tmp_path, capsys, edit, words):
    doc = json.loads((EXAMPLES / "travel_graph.json").read_text())
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    assert main(["solve", str(path), "--solver", "brute"]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_bad_matrix_entry_exits_2_naming_it(tmp_path, capsys):
    doc = json.loads((EXAMPLES / "travel_matrix.json").read_text())
    doc["travel"]["matrix_s"][3][1] = -2
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    assert main(["solve", str(path)]) == 2
    assert "travel.matrix_s[3][1]" in capsys.readouterr().err
