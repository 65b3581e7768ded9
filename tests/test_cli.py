"""The command line end to end (generate → solve → validate → evaluate)."""

import json

import pytest

from beamroute import Instance, generate
from beamroute.cli import main
from beamroute.solution import read_solution


def test_generate_solve_validate(tmp_path, capsys):
    inst_f, sol_f = tmp_path / "inst.json", tmp_path / "sol.json"
    assert main(["generate", "--scenario", "A", "--nodes", "8", "--robots", "3", "--seed", "7", "-o", str(inst_f)]) == 0
    inst = Instance.from_json(inst_f)
    assert inst.n == 8 and inst.robots == 3
    assert main(["solve", str(inst_f), "--scheme", "ca", "--solver", "milp", "--json", str(sol_f)]) == 0
    out = capsys.readouterr().out
    for word in ("status", "optimal", "objective", "bound", "gap", "runtime", "robot", "collisions 0", "Mbps"):
        assert word in out
    data = json.loads(sol_f.read_text())
    for key in ("format", "scheme", "solver", "status", "objective_s", "bound_s", "gap", "runtime_s", "routes",
                "collisions", "rate", "instance"):
        assert key in data
    assert data["format"] == "beamroute.solution/1" and data["status"] == "optimal"
    assert len(data["rate"]["per_node_mbps"]) == 8 and data["collisions"] == []
    assert sorted(v for r in data["routes"] for v in r["nodes"]) == list(range(1, 9))
    sol = read_solution(sol_f)
    assert sol.plan.travel_time(sol.instance) == pytest.approx(data["objective_s"], abs=1e-6)
    assert main(["validate", str(sol_f)]) == 0
    assert main(["evaluate", str(sol_f), "--json"]) == 0
    # tamper: move a start time → the validator names a timing violation and exits 1
    data["routes"][0]["arrival_s"][0] += 1.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    capsys.readouterr()
    assert main(["validate", str(bad)]) == 1
    assert "timing" in capsys.readouterr().out


def test_solve_scenario_in_one_go(capsys):
    assert main(["solve", "--scenario", "A", "--nodes", "7", "--seed", "7", "--scheme", "cua", "--solver", "milp"]) == 0
    out = capsys.readouterr().out
    assert "optimal" in out and "Mbps" in out


def test_evaluate_json(tmp_path, capsys):
    sol_f = tmp_path / "s.json"
    assert main(["solve", "--scenario", "B", "--nodes", "6", "--seed", "1", "--solver", "milp", "--json", str(sol_f)]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(sol_f), "--json", "--noise-figure-db", "7"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["rate"]["overall_mbps"] > 0 and len(ev["rate"]["per_node_mbps"]) == 6


def test_overrides(tmp_path, capsys):
    f = tmp_path / "i.json"
    generate("A", 6, 3, seed=2).to_json(f)
    assert main(["solve", str(f), "--robots", "2", "--conflicts", "none", "--allow-wait", "--solver", "milp",
                 "--objective", "makespan"]) == 0
    out = capsys.readouterr().out
    assert out.count("→") >= 2 and "makespan" in out
