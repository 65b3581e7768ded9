"""Bad input, infeasibility explained, interrupts."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from beamroute import InstanceError, Status, generate, solve
from beamroute.cli import main
from beamroute.explain import explain
from beamroute.feasibility import precheck
from beamroute.formats import read_instance, write_instance
from conftest import line_instance

BAD = sorted((Path(__file__).parents[1] / "data" / "bad").glob("*.json"))


def test_corpus_is_large():
    assert len(BAD) >= 25


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_file_api(path):
    with pytest.raises(InstanceError) as info:
        read_instance(path)
    assert isinstance(info.value, ValueError)
    msg = str(info.value)
    assert msg.startswith("instance field '") and "\n" not in msg
    assert info.value.field in msg


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_file_cli(path, capsys):
    code = main(["solve", str(path)])
    out, err = capsys.readouterr()
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: instance field '")
    assert "Traceback" not in out + err


def test_bad_options_cli(tmp_path, capsys):
    inst = generate("A", 5, 2, seed=0)
    f = tmp_path / "i.json"
    write_instance(f, inst)
    for argv in (
        ["solve", str(f), "--bogus"],
        ["solve", str(f), "--scheme", "xx"],
        ["solve", str(f), "--solver", "gurobi"],
        ["solve", str(f), "--time-limit", "-1"],
        ["frobnicate"],
        ["solve"],
        ["solve", str(f), "--scenario", "A"],
    ):
        code = main(argv)
        out, err = capsys.readouterr()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2, argv
        assert len(lines) == 1 and lines[0].startswith("error:"), (argv, err)
        assert "Traceback" not in err


def test_precheck_names_causes():
    inst = line_instance([3.0, 50.0, 8.0], robots=1, window=(0.0, 1000.0), depot_window=(0.0, 60.0))
    w = inst.windows.copy()
    w[0] = [0.0, 2.0]
    causes = precheck(inst.replace(windows=w))
    kinds = {c.kind for c in causes}
    assert "unreachable" in kinds and "no_return" in kinds
    assert any(c.nodes == (1,) for c in causes if c.kind == "unreachable")
    assert any(c.nodes == (2,) for c in causes if c.kind == "no_return")
    # too much service for the horizon
    busy = line_instance([1.0, 2.0, 3.0], robots=1, service=30.0, depot_window=(0.0, 80.0), window=(0.0, 80.0))
    assert [c.kind for c in precheck(busy)] == ["horizon"]
    assert precheck(generate("A", 8, 3, seed=1)) == []


def test_explain_two_tight_windows():
    # one robot; nodes at −10 m and +10 m must both be served by t = 10.5 s: each alone is fine
    inst = line_instance([-10.0, 10.0, 3.0], robots=1, window=(0.0, 1000.0))
    w = inst.windows.copy()
    w[0] = w[1] = [0.0, 10.5]
    inst = inst.replace(windows=w)
    assert precheck(inst) == []
    ex = explain(inst, "cua", "milp")
    assert not ex.feasible and ex.nodes == (1, 2) and ex.pairs == ()
    assert set(ex.windows) == {1, 2}


def test_explain_conflict_pair():
    # two robots must serve nodes 1 and 2 at the same moment, and they form a conflict pair
    inst = line_instance([5.0, -5.0, 8.0, -8.0], robots=2, pairs=[(1, 2), (3, 4)], window=(0.0, 1000.0))
    w = inst.windows.copy()
    w[0] = w[1] = [5.0, 5.2]
    inst = inst.replace(windows=w)
    assert solve(inst, "cua", "milp").status is Status.OPTIMAL
    assert solve(inst, "ca", "milp").status is Status.INFEASIBLE
    ex = explain(inst, "ca", "milp")
    assert ex.nodes == (1, 2) and ex.pairs == ((1, 2),)
    assert explain(generate("A", 5, 2, seed=0), "ca", "milp").feasible


def test_cli_infeasible_exit_1_names_cause(tmp_path, capsys):
    inst = line_instance([3.0, 5.0], robots=1, window=(0.0, 100.0))
    w = inst.windows.copy()
    w[0] = [0.0, 1.0]
    f = tmp_path / "inf.json"
    write_instance(f, inst.replace(windows=w))
    assert main(["solve", str(f), "--solver", "milp"]) == 1
    out = capsys.readouterr().out
    assert "infeasible" in out and "node 1 cannot be reached" in out
    assert main(["explain", str(f), "--solver", "milp"]) == 1
    assert "node 1 cannot be reached" in capsys.readouterr().out


def test_cli_solver_proven_infeasible_names_cause(tmp_path, capsys, monkeypatch):
    """Infeasible only through a conflict (no precheck cause): solve names the minimal cause
    itself on small instances, and says how to get it on large ones."""
    from beamroute.cli import solve as cli_solve

    inst = line_instance([2.0, 2.0], robots=2, window=(0.0, 100.0), pairs=[(1, 2)])
    f = tmp_path / "clash.json"
    write_instance(f, inst)
    assert main(["solve", str(f)]) == 1
    out = capsys.readouterr().out
    assert "infeasible" in out and "cause" in out and "conflict pairs [[1, 2]]" in out
    monkeypatch.setattr(cli_solve, "EXPLAIN_MAX_N", 1)
    assert main(["solve", str(f)]) == 1
    assert f"run: beamroute explain {f} --scheme ca" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.parametrize("engine, wait", [("milp", 8.0), ("cpsat", 10.0), ("heuristic", 12.0)])
def test_ctrl_c_keeps_incumbent(tmp_path, engine, wait, sigint_handled):
    """SIGINT during a long solve: the CLI prints and saves the best plan so far. The waits leave
    room for a loaded machine (the full run's pytest-xdist workers beside it): cpsat's first plan
    of n = 50 comes after imports, the model and the heuristic's warm start, ~4 s when idle."""
    from beamroute import hex_grid

    if engine == "heuristic":
        # compile the LNS kernels into numba's on-disk cache first (a cold compile takes ~20 s
        # on a fresh checkout): the child then loads them and is searching when SIGINT comes
        solve(generate("A", 6, 2, seed=0), "ca", "heuristic", params={"iterations": 5})
        inst = generate("B", 400, 10, seed=1, network=hex_grid(1), window_s=(0, 3600), depot_window_s=(0, 3600))
    else:
        # cpsat: n = 50 seed 12 MP-CA is one of the instances it cannot prove within a minute
        # milp: HiGHS finds its first plan of n = 24 seed 2 after ~7.6 s (in a sub-MIP heuristic;
        # sub-MIPs check no interrupt); the engine waits at most 1 s after a Ctrl-C
        inst = generate("A", 24 if engine == "milp" else 50, 3, seed=2 if engine == "milp" else 12)
    f, out = tmp_path / "big.json", tmp_path / "sol.json"
    write_instance(f, inst)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "beamroute",
            "solve",
            str(f),
            "--solver",
            engine,
            "--time-limit",
            "300",
            "--json",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(wait)
    proc.send_signal(signal.SIGINT)
    try:
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:  # never leave a 300 s solve running behind a failed test
            proc.kill()
            proc.communicate()
    assert "Traceback" not in stderr
    if stdout.splitlines() and "optimal" in stdout.splitlines()[0]:
        pytest.skip("solved before the interrupt")
    if engine == "milp" and "did not return within" in stdout and proc.returncode == 1:
        # HiGHS was inside a sub-MIP heuristic (they check no interrupt) before its first plan:
        # after 1 s the engine returns what it has, here nothing — honestly. With a
        # plan already found (a quiet machine) it returns that plan: the checks below
        assert json.loads(out.read_text())["status"] == "time_limit_no_solution"
        pytest.skip("HiGHS had no plan yet when the Ctrl-C came (machine under load)")
    assert proc.returncode == 0, (stdout, stderr)
    assert "feasible" in stdout and out.exists()
    data = json.loads(out.read_text())
    assert data["status"] == "feasible" and data["routes"]
    assert main(["validate", str(out)]) == 0


BAD_SOLOMON = sorted((Path(__file__).parents[1] / "data" / "bad" / "solomon").glob("*.txt"))


@pytest.mark.parametrize("path", BAD_SOLOMON, ids=[p.stem for p in BAD_SOLOMON])
def test_bad_solomon_file(path, capsys):
    from beamroute.formats import read_solomon

    with pytest.raises(InstanceError) as info:
        read_solomon(path, 3)
    assert "\n" not in str(info.value) and str(info.value).startswith("instance field '")
    code = main(["solve", str(path), "--input-format", "solomon", "--robots", "3", "--solver", "heuristic"])
    _, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:") and "Traceback" not in err
    assert len(BAD_SOLOMON) >= 10


@pytest.mark.slow
def test_cli_output_files_survive_a_closed_stdout_and_bad_paths(tmp_path, capsys):
    """`solve … | head -1` still writes --json and --plot; an unwritable --json path (a file where a
    folder is needed) is a one-line exit-2 error before solving; a --plot suffix that cannot be drawn is refused before
    solving."""
    sol, fig = tmp_path / "p.json", tmp_path / "p.png"
    cmd = f"{sys.executable} -m beamroute solve --scenario A --nodes 8 --seed 3 --json {sol} --plot {fig} | head -1"
    proc = subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=120, check=False)
    assert proc.stdout.startswith("status") and proc.stdout.count("\n") == 1
    assert "Traceback" not in proc.stderr
    assert json.loads(sol.read_text())["routes"] and fig.stat().st_size > 0
    capsys.readouterr()
    (tmp_path / "f.json").write_text("{}")  # a file where a folder is needed
    assert main(["solve", "--scenario", "A", "--nodes", "6", "--json", str(tmp_path / "f.json" / "x.json")]) == 2
    out, err = capsys.readouterr()
    assert "status" not in out  # refused before solving (outputs are checked first)
    assert err.startswith("error: --json") and "not a folder" in err and err.count("\n") == 1
    assert main(["solve", "--scenario", "A", "--nodes", "6", "--plot", str(tmp_path / "p.txt")]) == 2
    out, err = capsys.readouterr()
    assert "status" not in out  # refused before solving
    assert "--plot" in err and ".png" in err and err.count("\n") == 1


def test_cli_unwritable_output_paths_are_bad_input(tmp_path, capsys):
    """Any command given an output path that cannot be written: one line naming the path, exit 2
    (it was an 'internal error', exit 3)."""
    blocker = tmp_path / "file"
    blocker.write_text("x")  # a file where a folder is needed
    bad = blocker / "out"
    for argv in (
        ["generate", "-n", "5", "-o", str(bad / "i.json")],
        ["reproduce", "--runs", "1", "--sizes", "6", "--scenarios", "A", "--out", str(bad)],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("error:") and str(blocker) in err and err.count("\n") == 1 and "internal" not in err


def test_cli_max_route_duration_is_the_problem_solved_saved_and_explained(tmp_path, capsys):
    """--max-route-duration: the solution file embeds the tightened depot window (so `validate`
    checks the cap), and solve's own cause and `explain --max-route-duration` agree."""
    inst = line_instance([3.0, 5.0], robots=1, window=(0.0, 100.0), depot_window=(0.0, 100.0))
    f, sol = tmp_path / "i.json", tmp_path / "s.json"
    write_instance(f, inst)
    assert main(["solve", str(f), "--max-route-duration", "12", "--json", str(sol)]) == 0  # 0→3→5→0: 12 s
    assert json.loads(sol.read_text())["instance"]["depot_window_s"] == [0.0, 12.0]
    assert main(["validate", str(sol)]) == 0
    capsys.readouterr()
    assert main(["solve", str(f), "--max-route-duration", "11.5"]) == 1
    out = capsys.readouterr().out
    assert "infeasible" in out and "cause" in out
    assert main(["explain", str(f), "--max-route-duration", "11.5"]) == 1
    assert main(["explain", str(f)]) == 0  # without the cap it has a plan
    assert main(["solve", str(f), "--max-route-duration", "inf"]) == 2
    assert "--max-route-duration" in capsys.readouterr().err
