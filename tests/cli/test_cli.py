"""The command line end to end (generate → solve → validate → evaluate)."""

import json

import pytest

from beamroute import generate
from beamroute.cli import main
from beamroute.formats import instance_to_dict, read_instance, read_solution, write_instance


@pytest.mark.slow
def test_generate_solve_validate(tmp_path, capsys):
    inst_f, sol_f = tmp_path / "inst.json", tmp_path / "sol.json"
    assert main(["generate", "--scenario", "A", "--nodes", "8", "--robots", "3", "--seed", "7", "-o", str(inst_f)]) == 0
    inst = read_instance(inst_f)
    assert inst.n == 8 and inst.robots == 3
    assert main(["solve", str(inst_f), "--scheme", "ca", "--solver", "milp", "--json", str(sol_f)]) == 0
    out = capsys.readouterr().out
    for word in ("status", "optimal", "objective", "bound", "gap", "runtime", "robot", "collisions 0", "Mbps"):
        assert word in out
    data = json.loads(sol_f.read_text())
    for key in (
        "format",
        "scheme",
        "solver",
        "status",
        "objective_s",
        "bound_s",
        "gap",
        "runtime_s",
        "routes",
        "collisions",
        "rate",
        "instance",
    ):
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


@pytest.mark.slow
def test_solve_scenario_in_one_go(capsys):
    assert main(["solve", "--scenario", "A", "--nodes", "7", "--seed", "7", "--scheme", "cua", "--solver", "milp"]) == 0
    out = capsys.readouterr().out
    assert "optimal" in out and "Mbps" in out


@pytest.mark.slow
def test_evaluate_json(tmp_path, capsys):
    sol_f = tmp_path / "s.json"
    assert (
        main(["solve", "--scenario", "B", "--nodes", "6", "--seed", "1", "--solver", "milp", "--json", str(sol_f)]) == 0
    )
    capsys.readouterr()
    assert main(["evaluate", str(sol_f), "--json", "--noise-figure-db", "7"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["rate"]["overall_mbps"] > 0 and len(ev["rate"]["per_node_mbps"]) == 6


@pytest.mark.slow
def test_overrides(tmp_path, capsys):
    f = tmp_path / "i.json"
    write_instance(f, generate("A", 6, 3, seed=2))
    assert (
        main(
            [
                "solve",
                str(f),
                "--robots",
                "2",
                "--conflicts",
                "none",
                "--allow-wait",
                "--solver",
                "milp",
                "--objective",
                "makespan",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert out.count("→") >= 2 and "makespan" in out


@pytest.mark.slow
def test_generate_general_networks(tmp_path, capsys):
    """generate: beams, cell side, explicit BS positions, the depot anywhere, service, speed and the
    sinr threshold reach the instance file; the same options through the API give the same file."""
    from beamroute.network import from_positions, hex_grid

    f1, f2 = tmp_path / "hex.json", tmp_path / "explicit.json"
    assert (
        main(
            [
                "generate",
                "--scenario",
                "B",
                "-n",
                "30",
                "-k",
                "3",
                "--layout",
                "hex_grid",
                "--rings",
                "2",
                "--beams",
                "8",
                "--cell-side",
                "40",
                "--depot",
                "10,-5",
                "--service",
                "3",
                "--speed",
                "2",
                "--conflicts",
                "sinr",
                "--threshold-db",
                "6",
                "--horizon",
                "900",
                "--seed",
                "4",
                "-o",
                str(f1),
            ]
        )
        == 0
    )
    inst = read_instance(f1)
    net = inst.network
    assert net.n_bs == 19 and net.beams == 8 and net.cell_side == 40.0
    assert inst.depot_xy.tolist() == [10.0, -5.0] and inst.speed == 2.0 and set(inst.service) == {3.0}
    assert inst.conflict_spec == {"model": "sinr", "threshold_db": 6.0}
    api = generate(
        "B",
        30,
        3,
        seed=4,
        network=hex_grid(2, 40.0, 8),
        conflicts="sinr",
        threshold_db=6.0,
        service_s=3.0,
        speed_mps=2.0,
        depot_xy=(10, -5),
        window_s=(0, 900),
        depot_window_s=(0, 900),
    )
    assert instance_to_dict(api) == instance_to_dict(inst)
    bs = [(0.0, 0.0), (86.60254037844386, 0.0), (43.30127018922193, 75.0)]
    assert (
        main(
            [
                "generate",
                "--scenario",
                "B",
                "-n",
                "20",
                "--bs",
                ";".join(f"{x},{y}" for x, y in bs),
                "--conflicts",
                "main_lobe",
                "-o",
                str(f2),
            ]
        )
        == 0
    )
    inst2 = read_instance(f2)
    assert inst2.network.n_bs == 3 and inst2.network.layout == "explicit"
    assert instance_to_dict(inst2) == instance_to_dict(
        generate("B", 20, 3, seed=0, network=from_positions(bs), conflicts="main_lobe")
    )
    capsys.readouterr()
    for bad, word in (
        (["--bs", "0,0;1"], "--bs"),
        (["--depot", "1,2,3"], "--depot"),
        (["--depot", "nan,1"], "--depot"),
        (["--bs", "0,0", "--layout", "hex_grid"], "--bs"),
        (["--threshold-db", "3"], "--threshold-db"),
        (["--beams", "0"], "--beams"),
        (["--cell-side", "-1"], "--cell-side"),
    ):
        assert main(["generate", "-o", str(tmp_path / "x.json"), *bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and word in err and err.count("\n") == 1 and "Traceback" not in err
