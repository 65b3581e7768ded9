"""The command line loads only what a command uses: ``beamroute --help`` and ``--version`` import
no numpy, engine or plotting library; each command's module is imported when it is asked for;
the listed summaries are the registered commands."""

from __future__ import annotations

import importlib
import importlib.metadata
import subprocess
import sys

import pytest
import typer

from beamroute.cli import COMMANDS, app, main

HEAVY = ("numpy", "scipy", "numba", "ortools", "highspy", "matplotlib", "plotly", "simpy", "yaml")


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys\nprint(' '.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return set(out.stdout.split())


def test_importing_the_cli_loads_no_heavy_library() -> None:
    loaded = _modules_after("import beamroute.cli")
    assert not {m for m in loaded if m.split(".")[0] in HEAVY}


def test_help_and_version_load_no_heavy_library() -> None:
    for argv in (["--help"], ["--version"]):
        loaded = _modules_after(
            f"from beamroute.cli import main\nimport contextlib, io\n"
            f"with contextlib.redirect_stdout(io.StringIO()): main({argv!r})"
        )
        assert not {m for m in loaded if m.split(".")[0] in HEAVY}, argv


@pytest.mark.slow
def test_a_command_loads_its_own_module_only() -> None:
    loaded = _modules_after(
        "from beamroute.cli import main\nimport contextlib, io\n"
        "with contextlib.redirect_stdout(io.StringIO()): main(['validate', '--help'])"
    )
    assert "beamroute.cli.verify" in loaded
    assert (
        not {"beamroute.cli.animate", "beamroute.cli.reproduce", "beamroute.cli.pareto", "beamroute.cli.simulate"}
        & loaded
    )
    assert not {m for m in loaded if m.split(".")[0] in ("matplotlib", "plotly", "simpy", "ortools")}


def test_version_is_the_package_metadata(capsys) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"beamroute {importlib.metadata.version('beamroute')}"


def test_the_listed_commands_are_the_registered_ones(capsys) -> None:
    for module in {c.module for c in COMMANDS.values()}:
        importlib.import_module(f"beamroute.cli.{module}")
    group = typer.main.get_command(app)
    registered = {name for name in group.commands}  # type: ignore[attr-defined]
    assert registered == set(COMMANDS)
    assert main(["--help"]) == 0
    listing = capsys.readouterr().out
    for name, command in COMMANDS.items():
        assert name in listing and command.summary.split()[0] in listing


def test_an_unknown_command_is_bad_input(capsys) -> None:
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "frobnicate" in err


@pytest.mark.slow
def test_a_heuristic_replan_process_imports_no_ortools_or_pandas(tmp_path) -> None:
    """OR-Tools (and the pandas it imports, ~0.4 s of a start) load only for CP-SAT; the
    heuristic's bound loads CP-SAT's relaxation only when asked for (``bound_time``)."""
    code = f"""
import json
from beamroute import generate, solve
from beamroute.formats import write_solution
inst = generate("A", 10, 2, seed=1)
res = solve(inst, "ca", "heuristic", params={{"iterations": 200}}, seed=0)
write_solution({str(tmp_path / "plan.json")!r}, inst, res)
json.dump({{"format": "beamroute.events/1", "events": [{{"at_s": 5.0, "type": "delay", "robot": 1, "delay_s": 3.0}}]}},
          open({str(tmp_path / "ev.json")!r}, "w"))
from beamroute.cli import main
assert main(["replan", {str(tmp_path / "plan.json")!r}, "--events", {str(tmp_path / "ev.json")!r}, "-o",
             {str(tmp_path / "new.json")!r}, "--solver", "heuristic", "--time-limit", "0.2"]) == 0
"""
    loaded = _modules_after(code)
    assert "beamroute.solvers.lns.search" in loaded  # the heuristic ran
    assert not {m for m in loaded if m.split(".")[0] in ("ortools", "pandas", "matplotlib", "plotly")}
