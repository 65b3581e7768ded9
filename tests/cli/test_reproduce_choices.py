"""`beamroute reproduce`'s choice options: the names it offers are the ones the library takes,
and they reach the sweep (and the logged command line) as plain names."""

from __future__ import annotations

import json

import pytest

from beamroute.cli import main
from beamroute.cli import reproduce as reproduce_mod
from beamroute.experiments import runner
from beamroute.experiments.config import CONFLICT_MODELS, SweepConfig


def test_conflict_choices_are_the_sweeps():
    assert reproduce_mod.CONFLICT_MODELS is CONFLICT_MODELS


def test_executor_choices_are_the_runners(monkeypatch):
    monkeypatch.setattr(runner, "DaskExecutor", lambda *args, **kwargs: "dask")  # no cluster for this
    for name in reproduce_mod.EXECUTORS:
        ex = runner.make_executor(name)
        if hasattr(ex, "close"):
            ex.close()
    with pytest.raises(ValueError, match="unknown executor"):
        runner.make_executor("threads")


def test_tie_break_choices_are_the_sweeps():
    for rule in reproduce_mod.TIE_BREAKS:
        assert SweepConfig(tie_break=rule).tie_break == rule
    with pytest.raises(ValueError, match="tie_break"):
        SweepConfig(tie_break="random")


def test_choices_reach_the_sweep_and_the_logged_command(tmp_path):
    out = tmp_path / "r"
    code = main(
        [
            "reproduce",
            "--runs",
            "1",
            "--sizes",
            "5",
            "--scenarios",
            "A",
            "--solver",
            "brute",
            "--executor",
            "serial",
            "--conflicts",
            "main_lobe",
            "--tie-break",
            "solver",
            "--sensitivity-runs",
            "1",
            "--sensitivity-conflicts",
            "sinr",
            "--no-figures",
            "-q",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    (log,) = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert log["executor"] == "serial"
    assert log["config"]["conflicts"] == "main_lobe" and log["config"]["tie_break"] == "solver"
    for words in ("--executor serial", "--conflicts main_lobe", "--tie-break solver", "--sensitivity-conflicts sinr"):
        assert words in log["command"]
    assert (out / "results_sinr.csv").exists()


@pytest.mark.parametrize(
    "option, value",
    [
        ("--executor", "threads"),
        ("--conflicts", "none"),
        ("--tie-break", "random"),
        ("--sensitivity-conflicts", "none"),
    ],
)
def test_unknown_choice_is_refused(tmp_path, capsys, option, value):
    assert main(["reproduce", option, value, "--out", str(tmp_path / "r")]) == 2
    assert "is not one of" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_bad_sensitivity_service_names_its_option(tmp_path, capsys):
    assert main(["reproduce", "--sensitivity-service", "15,abc", "--out", str(tmp_path / "r")]) == 2
    assert "--sensitivity-service: expected a comma-separated list" in capsys.readouterr().err
