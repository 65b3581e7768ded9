"""One command-line vocabulary: every command spells an idea one way, with one default.

``--help`` of every command is read as a user reads it; the old spellings are hidden aliases
that still work and say, in one line, what to write instead.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

import beamroute.cli.reproduce as cli_reproduce
import beamroute.cli.simulate as cli_simulate
from beamroute import generate
from beamroute.cli import main
from beamroute.cli.app import COMMANDS, app
from beamroute.cli.options import Alias, add_aliases
from beamroute.cli.pareto import _conflict_sweep
from beamroute.cli.solve_options import AUTO, anytime_engine, resolve_anytime
from beamroute.conflicts import CONFLICT_MODELS
from beamroute.formats import read_instance, write_instance
from beamroute.solvers import registry


def _help(command: str) -> str:
    result = CliRunner().invoke(app, [command, "--help"], terminal_width=240)
    assert result.exit_code == 0, result.output
    return result.output


@pytest.fixture(scope="module")
def helps() -> dict[str, str]:
    # every command's module, then its --help
    for name in COMMANDS:
        assert main([name, "--help"]) == 0
    return {name: _help(name) for name in COMMANDS}


def _options(text: str) -> set[str]:
    return set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", text))


def test_service_time_is_spelled_one_way(helps):
    for name, text in helps.items():
        opts = _options(text)
        assert not {"--service", "--task-service-s"} & opts, name
    assert {n for n, t in helps.items() if "--service-s" in _options(t)} == {"generate", "reproduce", "simulate"}


def test_solver_has_one_default_everywhere(helps):
    with_solver = {n: t for n, t in helps.items() if "--solver" in _options(t)}
    assert {"solve", "explain", "reproduce", "replan", "simulate", "pareto"} <= set(with_solver)
    for name, text in with_solver.items():
        block = text[text.index("--solver") :]
        block = block[: block.index("\n  -", 1)] if "\n  -" in block[1:] else block
        assert f"[default: {AUTO}]" in " ".join(block.split()), name
        for engine in registry.ENGINES:  # the choices are the registry's
            assert engine in block, (name, engine)


def test_time_limit_seed_and_out_read_alike(helps):
    for name, text in helps.items():
        opts = _options(text)
        if "--time-limit" in opts:
            assert re.search(r"--time-limit SECONDS", text), name
        if "--out" in opts:  # every output is -o/--out
            assert re.search(r"-o, --out", text), name
    assert "--out" in _options(helps["simulate"])  # simulate used to refuse -o
    assert "--out" in _options(helps["fleet-sim"]) and "--log" not in _options(helps["fleet-sim"])
    assert "--no-progress" not in _options(helps["reproduce"]) and "--quiet" in _options(helps["reproduce"])


def test_input_format_and_output_format_are_two_words(helps):
    for name in ("solve", "explain", "pareto"):
        opts = _options(helps[name])
        assert "--input-format" in opts and "--format" not in opts, name
    assert "--format" in _options(helps["export"])  # the output format


def test_engine_flags_on_every_command_that_runs_an_engine(helps):
    flags = {
        f
        for e in registry.ENGINES.values()
        for f in (fl.metadata.get("cli") for _, fl in e.params.knobs().values())
        if f
    }
    assert flags
    for name in ("solve", "replan", "simulate", "pareto", "reproduce"):
        assert flags <= _options(helps[name]), name
        assert "--params" in _options(helps[name]), name
    assert "default 300" in " ".join(helps["simulate"].split())  # per re-plan, as before
    assert "default 1500" in " ".join(helps["pareto"].split())


def test_auto_of_the_replanning_commands_is_the_anytime_engine():
    name = anytime_engine()
    assert not registry.ENGINES[name].capabilities.proves_optimality
    assert resolve_anytime(AUTO) == name and resolve_anytime("brute") == "brute"


def test_choices_come_from_the_core_tuples():
    assert _conflict_sweep(",".join(m for m in CONFLICT_MODELS if m != "sinr")) == tuple(
        (m, None) for m in CONFLICT_MODELS if m != "sinr"
    )
    with pytest.raises(typer.Exit):
        _conflict_sweep("none_of_these")


# ------------------------------------------------------------------ the old spellings
def _warnings(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("warning:")]


def test_generate_service_alias_warns_and_works(tmp_path, capsys):
    out = tmp_path / "i.json"
    assert main(["generate", "-n", "4", "--service", "7.5", "-o", str(out)]) == 0
    assert _warnings(capsys.readouterr().err) == ["warning: --service is deprecated; use --service-s"]
    assert read_instance(out).service.tolist() == [7.5] * 4
    assert main(["generate", "-n", "4", "--service-s", "7.5", "-o", str(tmp_path / "j.json")]) == 0
    assert not _warnings(capsys.readouterr().err)
    assert (tmp_path / "j.json").read_text() == out.read_text()


def test_an_alias_and_its_new_spelling_together_is_one_error(tmp_path, capsys):
    code = main(["generate", "-n", "4", "--service", "7", "--service-s", "8", "-o", str(tmp_path / "i.json")])
    assert code == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert err == ["error: --service and --service-s are one option; give --service-s only"]
    assert not (tmp_path / "i.json").exists()


def test_solve_format_alias(tmp_path, capsys):
    inst = write_instance(tmp_path / "i.json", generate("A", 5, 2, seed=1))
    args = ["solve", str(inst), "--solver", "heuristic", "--iterations", "20", "-q"]
    assert main([*args, "--format", "json"]) == 0
    old = capsys.readouterr()
    assert _warnings(old.err) == ["warning: --format is deprecated; use --input-format"]
    assert main([*args, "--input-format", "json"]) == 0
    new = capsys.readouterr()
    assert not _warnings(new.err)
    strip = re.compile(r"runtime .*\n")
    assert strip.sub("", old.out) == strip.sub("", new.out)


def test_simulate_task_service_alias_reaches_the_shift(tmp_path, capsys, monkeypatch):
    seen = []

    def fake_run(jobs, executor, workers, scheduler):
        seen.extend(jobs)
        return {}

    monkeypatch.setattr(cli_simulate, "_run", fake_run)
    inst = write_instance(tmp_path / "i.json", generate("A", 4, 2, seed=1))
    assert main(["simulate", str(inst), "-o", str(tmp_path / "o"), "--task-service-s", "9"]) == 1  # no run finished
    assert _warnings(capsys.readouterr().err) == ["warning: --task-service-s is deprecated; use --service-s"]
    assert seen and seen[0].params.task_service_s == 9.0
    p = seen[0].params
    assert p.solver == anytime_engine() and p.iterations == 300  # auto: the same shift as --solver heuristic
    assert p.options.objective.kind == "travel_time"


def test_simulate_engine_flags_and_objective_group(tmp_path, capsys, monkeypatch):
    seen = []
    monkeypatch.setattr(cli_simulate, "_run", lambda jobs, *a: seen.extend(jobs) or {})
    inst = write_instance(tmp_path / "i.json", generate("A", 4, 2, seed=1))
    base = ["simulate", str(inst), "-o", str(tmp_path / "o")]
    main([*base, "--iterations", "0", "--objective", "weighted", "--weights", "1,2", "--time-limit", "0.7"])
    p = seen[-1].params
    assert p.iterations is None and p.replan_time() == 0.7  # 0: no iteration cap
    assert p.options.objective.kind == "weighted" and p.options.objective.weights == (1.0, 2.0)
    main([*base, "--no-improvement", "5"])
    assert seen[-1].params.iterations is None and seen[-1].params.params.budget.no_improvement == 5
    capsys.readouterr()
    assert main([*base, "--solver", "brute", "--iterations", "5"]) == 2
    err = capsys.readouterr().err
    assert "--iterations is only for --solver" in err and err.count("\n") == 1


def test_reproduce_passes_engine_flags_to_every_task(tmp_path, capsys, monkeypatch):
    seen = []
    monkeypatch.setattr(cli_reproduce, "run_reproduce", lambda config, *a, **k: seen.append(config) or 0)
    base = ["reproduce", "--runs", "1", "--sizes", "4", "--out", str(tmp_path / "r")]
    assert main([*base, "--solver", "heuristic", "--iterations", "30", "--no-improvement", "7"]) == 0
    params = seen[-1].params
    assert params.budget.iterations == 30 and params.budget.no_improvement == 7
    capsys.readouterr()
    assert main([*base, "--solver", "cpsat", "--iterations", "30"]) == 2
    err = capsys.readouterr().err
    assert "--iterations is only for --solver heuristic" in err and err.count("\n") == 1
    study = tmp_path / "s.toml"
    study.write_text("[study]\n")
    assert main(["reproduce", "--study", str(study), "--iterations", "30", "--out", str(tmp_path / "s")]) == 2
    assert "beside --study" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_progress_aliases(tmp_path, capsys, monkeypatch):
    calls = []
    monkeypatch.setattr(cli_reproduce, "run_reproduce", lambda *a, **k: calls.append(k["progress"]) or 0)
    base = ["reproduce", "--runs", "1", "--sizes", "4", "--out", str(tmp_path / "r")]
    for extra, want, warned in (
        ([], True, []),
        (["-q"], False, []),
        (["--no-progress"], False, ["warning: --no-progress is deprecated; use --quiet"]),
        (["--progress"], True, ["warning: --progress is deprecated; use --quiet"]),
    ):
        assert main([*base, *extra]) == 0
        assert calls[-1] is want and _warnings(capsys.readouterr().err) == warned, extra


def test_add_aliases_checks_its_declarations():
    def cmd(x: float = typer.Option(1.0, "--x")) -> None:
        """A command."""

    with pytest.raises(TypeError, match="no parameter"):
        add_aliases(cmd, [Alias("--old", "--x", "y")])


@pytest.mark.slow
def test_replan_auto_gives_the_heuristics_plan(tmp_path, capsys):
    inst = write_instance(tmp_path / "i.json", generate("A", 8, 2, seed=2))
    plan = tmp_path / "p.json"
    assert main(["solve", str(inst), "--solver", "heuristic", "--iterations", "50", "--json", str(plan), "-q"]) == 0
    ev = tmp_path / "ev.json"
    ev.write_text(
        '{"format": "beamroute.events/1", "events": [{"at_s": 5.0, "type": "delay", "robot": 1, "delay_s": 3.0}]}'
    )
    outs = []
    for extra in ([], ["--solver", "heuristic"]):
        out = tmp_path / f"new{len(outs)}.json"
        assert (
            main(
                [
                    "replan",
                    str(plan),
                    "--events",
                    str(ev),
                    "-o",
                    str(out),
                    "--iterations",
                    "40",
                    "--time-limit",
                    "30",
                    *extra,
                ]
            )
            == 0
        )
        outs.append(re.sub(r'"(runtime_s|build_time_s|runtime)": [0-9.e-]+', "", Path(out).read_text()))
    assert outs[0] == outs[1]
