"""``beamroute solve`` on the solve API: engine knobs from the engines' declarations, ``--params``
files, ``--solver`` from the registry, every SolveError one line and exit 2.

The runs go through the real :func:`beamroute.solve` with the tests' exact enumerator
registered as engine ``fake`` (``tests/fake_engine.py``), which declares ``--iterations`` and
``--bound-time`` like the heuristic.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from typing import ClassVar

import pytest
import typer
from typer.testing import CliRunner

import fake_engine
from beamroute import conflict_pairs, generate
from beamroute.cli import main
from beamroute.cli import solve as cli_solve
from beamroute.cli.app import app
from beamroute.cli.engine_flags import add_engine_flags, cli_fields, declaring, engine_flags
from beamroute.formats import read_solution, write_instance
from beamroute.solvers import registry
from beamroute.solvers.options import EngineParams
from beamroute.solvers.registry import Capabilities, Engine


@pytest.fixture
def fake(monkeypatch):
    return fake_engine.register(monkeypatch)


@pytest.fixture
def inst_file(tmp_path) -> Path:
    return write_instance(tmp_path / "i.json", generate("A", 6, 2, seed=3))


def _one_line_error(capsys) -> str:
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in out + err, err
    return lines[0]


# ------------------------------------------------------------------ flags from declarations
def test_every_declared_knob_is_a_solve_option():
    flags = {f.name: f for f in engine_flags()}
    declared = {flag for e in registry.ENGINES.values() for flag in cli_fields(e.params)}
    assert set(flags) == declared and declared  # e.g. the heuristic's --iterations, --bound-time
    text = CliRunner().invoke(app, ["solve", "--help"], terminal_width=200).output
    for flag in declared:
        assert flag in text
        assert f"With --solver {' / '.join(declaring(flag))}:" in flags[flag].help


def test_no_engine_is_named_in_cli_solve():
    source = Path(cli_solve.__file__).read_text(encoding="utf-8")
    for name in registry.ENGINES:
        assert not re.search(rf"\b{re.escape(name)}\b", source), name


def test_a_flag_of_another_engine_is_a_one_line_error(capsys, inst_file):
    owners = declaring("--iterations")
    for other in (n for n in registry.ENGINES if n not in owners):
        assert main(["solve", str(inst_file), "--solver", other, "--iterations", "5"]) == 2
        line = _one_line_error(capsys)
        assert line.startswith(f"error: --iterations is only for --solver {' or '.join(owners)}"), line


def test_auto_must_pick_an_engine_that_takes_the_flag(capsys, inst_file, monkeypatch):
    owners = declaring("--bound-time")
    other = next(n for n in registry.ENGINES if n not in owners)
    monkeypatch.setattr(registry, "resolve_engine", lambda solver: other if solver == "auto" else solver)
    assert main(["solve", str(inst_file), "--bound-time", "3"]) == 2
    assert f"(auto picks {other})" in _one_line_error(capsys)


def test_flags_reach_the_engine_params(fake, capsys, inst_file):
    assert (
        main(
            [
                "solve",
                str(inst_file),
                "--solver",
                "fake",
                "--iterations",
                "7",
                "--bound-time",
                "1.5",
                "--scheme",
                "cua",
                "--seed",
                "4",
                "--time-limit",
                "30",
            ]
        )
        == 0
    )
    inst, scheme, options, params = fake_engine.CALLS[-1]
    assert params == fake_engine.FakeParams(iterations=7, bound_time=1.5) and scheme == "cua"
    assert options.seed == 4 and options.time_limit == 30 and options.threads == 1
    assert "optimal" in capsys.readouterr().out
    # without knobs the engine gets its defaults; auto picks the fake (first in AUTO_ORDER here)
    assert main(["solve", str(inst_file), "--scheme", "cua"]) == 0
    assert fake_engine.CALLS[-1][3] == fake_engine.FakeParams()
    assert main(["solve", str(inst_file), "--iterations", "2", "--scheme", "cua"]) == 0
    assert fake_engine.CALLS[-1][3].iterations == 2


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--iterations", "-1"], "iterations must be a whole number >= 0"),
        (["--bound-time", "inf"], "bound_time (--bound-time) must be a finite number"),
        (["--iterations", "many"], "--iterations"),
    ],
)
def test_bad_knob_values_are_one_line_errors(fake, capsys, inst_file, argv, words):
    assert main(["solve", str(inst_file), "--solver", "fake", *argv]) == 2
    assert words in _one_line_error(capsys)


# ------------------------------------------------------------------ --params FILE.toml
def test_params_file_tables_and_flags_override(fake, capsys, inst_file, tmp_path):
    toml = tmp_path / "p.toml"
    toml.write_text("[fake]\niterations = 3\ndepth_first = false\n\n[heuristic]\niterations = 50\n")
    assert main(["solve", str(inst_file), "--solver", "fake", "--scheme", "cua", "--params", str(toml)]) == 0
    assert fake_engine.CALLS[-1][3] == fake_engine.FakeParams(iterations=3, depth_first=False)
    assert (
        main(
            ["solve", str(inst_file), "--solver", "fake", "--scheme", "cua", "--params", str(toml), "--iterations", "9"]
        )
        == 0
    )
    assert fake_engine.CALLS[-1][3] == fake_engine.FakeParams(iterations=9, depth_first=False)


@pytest.mark.parametrize(
    "text, words",
    [
        ("[fake]\niteratons = 3\n", "unknown fake parameter 'iteratons'; did you mean 'iterations'?"),
        ("[heuristic]\nbogus_knob = 1\n", "[heuristic] unknown heuristic parameter 'bogus_knob'"),
        ("[gurobi]\nthreads = 2\n", "[gurobi] is not an engine"),
        ("[fake]\niterations = -2\n", "iterations must be a whole number >= 0"),
        ("[fake]\ndepth_first = 3\n", "depth_first must be true or false"),
        ("iterations = 3\n", "'iterations' must be a table"),
        ("[fake\n", "not valid TOML"),
    ],
)
def test_bad_params_files_are_one_line_errors(fake, capsys, inst_file, tmp_path, text, words):
    toml = tmp_path / "p.toml"
    toml.write_text(text)
    assert main(["solve", str(inst_file), "--solver", "fake", "--params", str(toml)]) == 2
    line = _one_line_error(capsys)
    assert words in line and str(toml) in line


def test_missing_params_file(fake, capsys, inst_file, tmp_path):
    assert main(["solve", str(inst_file), "--solver", "fake", "--params", str(tmp_path / "none.toml")]) == 2
    assert "cannot read it" in _one_line_error(capsys)


# ------------------------------------------------------------------ --solver and SolveErrors
def test_solver_choices_come_from_the_registry(fake, capsys, inst_file):
    assert main(["solve", str(inst_file), "--solver", "gurobi"]) == 2
    line = _one_line_error(capsys)
    assert line == f"error: unknown --solver 'gurobi'; use one of auto, {', '.join(registry.ENGINES)}"
    assert "fake" in line
    for cmd in (["explain", str(inst_file)], ["reproduce", "--runs", "1", "--out", str(inst_file.parent / "r")]):
        assert main([*cmd, "--solver", "gurobi"]) == 2
        assert "unknown --solver 'gurobi'" in _one_line_error(capsys)


def test_a_request_the_engine_cannot_serve_is_a_one_line_error(fake, capsys, tmp_path):
    big = write_instance(tmp_path / "big.json", generate("A", fake_engine.MAX_NODES + 1, 3, seed=0))
    assert main(["solve", str(big), "--solver", "fake"]) == 2
    assert f"takes at most {fake_engine.MAX_NODES} visit nodes" in _one_line_error(capsys)


def test_objective_conflicts_and_route_cap_reach_the_solve(fake, capsys, inst_file, tmp_path):
    sol = tmp_path / "s.json"
    assert (
        main(
            [
                "solve",
                str(inst_file),
                "--solver",
                "fake",
                "--objective",
                "weighted",
                "--weights",
                "1,0.5",
                "--conflicts",
                "main_lobe",
                "--max-route-duration",
                "250",
                "--scheme",
                "cua",
                "--json",
                str(sol),
            ]
        )
        == 0
    )
    inst, scheme, options, _ = fake_engine.CALLS[-1]
    assert options.objective.kind == "weighted" and options.objective.weights == (1.0, 0.5)
    assert inst.conflicts.tolist() == conflict_pairs(inst.network, inst.xy, "main_lobe").tolist()
    assert inst.depot_window.tolist() == [0.0, 250.0]
    data = json.loads(sol.read_text())
    assert data["instance"]["conflicts"] == {"model": "main_lobe"} and data["objective_name"] == "weighted"
    assert read_solution(sol).plan is not None and main(["validate", str(sol)]) == 0
    for bad in (["--weights", "1"], ["--weights", "-1,0"]):
        capsys.readouterr()
        assert main(["solve", str(inst_file), "--solver", "fake", "--objective", "weighted", *bad]) == 2
        assert "--weights" in _one_line_error(capsys)


def test_infeasible_instance_exit_1_names_the_cause(fake, capsys, tmp_path):
    from conftest import line_instance

    f = write_instance(
        tmp_path / "clash.json", line_instance([2.0, 2.0], robots=2, window=(0.0, 100.0), pairs=[(1, 2)])
    )
    assert main(["solve", str(f), "--solver", "fake"]) == 1
    out = capsys.readouterr().out
    assert "infeasible" in out and "conflict pairs [[1, 2]]" in out
    assert main(["explain", str(f), "--solver", "fake"]) == 1


# ------------------------------------------------------------------ the mechanism itself
@dataclasses.dataclass(frozen=True, kw_only=True)
class _Knobs(EngineParams):
    engine: ClassVar[str] = "toy"
    greedy: bool = dataclasses.field(default=False, metadata={"cli": "--greedy", "help": "be greedy"})
    label: str | None = dataclasses.field(default=None, metadata={"cli": "--label"})
    hidden: int = 3


def _engines(params: type[EngineParams]) -> dict[str, Engine]:
    return {"toy": Engine("toy", "a toy", Capabilities(), params, "nowhere:none")}


def test_engine_flags_types_and_a_built_command():
    flags = {f.name: f for f in engine_flags(_engines(_Knobs))}
    assert set(flags) == {"--greedy", "--label"}
    assert flags["--greedy"].type is bool and flags["--label"].type is str
    assert flags["--greedy"].help == "With --solver toy: be greedy."

    def cmd(x: int = typer.Option(1, "--x"), engine_flags: dict | None = None) -> None:
        seen.append((x, engine_flags))

    seen: list = []
    toy = typer.Typer()
    toy.command()(add_engine_flags(cmd, list(flags.values())))
    runner = CliRunner()
    assert runner.invoke(toy, ["--x", "4", "--no-greedy", "--label", "a"]).exit_code == 0
    assert runner.invoke(toy, []).exit_code == 0
    assert seen == [(4, {"--greedy": False, "--label": "a"}), (1, {})]


def test_bad_declarations_fail_loudly():
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Pair(EngineParams):
        engine: ClassVar[str] = "toy"
        span: tuple[float, float] = dataclasses.field(default=(0.0, 1.0), metadata={"cli": "--span"})

    with pytest.raises(TypeError, match="bool, int, float or str"):
        engine_flags(_engines(Pair))

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Other(EngineParams):
        engine: ClassVar[str] = "toy2"
        greedy: int = dataclasses.field(default=0, metadata={"cli": "--greedy"})

    both = {**_engines(_Knobs), "toy2": Engine("toy2", "", Capabilities(), Other, "nowhere:none")}
    with pytest.raises(TypeError, match="--greedy is declared as bool and as int"):
        engine_flags(both)

    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Clash(EngineParams):
        engine: ClassVar[str] = "toy"
        x: int = dataclasses.field(default=0, metadata={"cli": "--x"})

    def cmd(x: int = typer.Option(1, "--x"), engine_flags: dict | None = None) -> None: ...

    with pytest.raises(TypeError, match="clashes"):
        add_engine_flags(cmd, engine_flags(_engines(Clash)))


def test_no_exact_engine_for_the_cause_points_to_explain(fake, capsys, tmp_path, monkeypatch):
    """The cause search after an infeasible solve needs ``auto``; when it cannot run, solve still
    exits 1 and says which command finds the cause (not an internal error)."""
    from beamroute.solvers.options import SolveError
    from conftest import line_instance

    f = write_instance(
        tmp_path / "clash.json", line_instance([2.0, 2.0], robots=2, window=(0.0, 100.0), pairs=[(1, 2)])
    )

    def no_auto(*args, **kwargs):
        raise SolveError("solve: no exact engine is available; install ortools or highspy")

    monkeypatch.setattr(cli_solve, "explain", no_auto)
    assert main(["solve", str(f), "--solver", "fake"]) == 1
    assert f"run: beamroute explain {f} --scheme ca" in capsys.readouterr().out
