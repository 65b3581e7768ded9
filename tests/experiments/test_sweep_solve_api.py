"""The experiments on the solve API: a sweep names any engine of the registry, ``auto`` is
resolved before hashing, and every task's plans go through ``solve`` (the tests' enumerator,
``tests/fake_engine.py``, in this process: the serial executor)."""

from __future__ import annotations

import pytest

import fake_engine
from beamroute.experiments import SweepConfig, read_csv, run_sweep
from beamroute.experiments.config import Task
from beamroute.experiments.worker import run_task


@pytest.fixture
def fake(monkeypatch):
    return fake_engine.register(monkeypatch)


def test_auto_resolves_to_an_engine_before_hashing(fake):
    cfg = SweepConfig(runs=1, sizes=(5,), scenarios=("A",))
    assert cfg.solver == "auto" and cfg.resolved().solver == "fake"
    assert Task("A", 5, 0, cfg.resolved()).inputs()["solver"] == "fake"


def test_a_task_solves_both_schemes_through_solve(fake):
    rec = run_task(Task("A", 5, 0, SweepConfig(runs=1, sizes=(5,), scenarios=("A",), solver="fake")))
    assert rec["state"] == "done", rec.get("traceback")
    for scheme in ("cua", "ca"):
        s = rec["schemes"][scheme]
        assert s["solver"] == "fake" and s["status"] == "optimal" and s["valid"]
    assert sorted(call[1] for call in fake_engine.CALLS) == ["ca", "cua"]
    assert all(call[2].threads == 1 and call[2].seed == 0 for call in fake_engine.CALLS)


def test_a_serial_sweep_end_to_end(fake, tmp_path):
    cfg = SweepConfig(runs=2, sizes=(5,), scenarios=("A", "B"), solver="fake", noise_figures_db=())
    outcome = run_sweep(cfg, tmp_path, executor="serial", progress=False)
    assert outcome.failed == 0 and outcome.ran == 4
    rows = read_csv(outcome.csv_path)
    assert len(rows) == 2 * 2 * 2 and all(r["state"] == "done" and r["valid"] for r in rows)
    assert {r["solver"] for r in rows} == {"fake"}
    assert run_sweep(cfg, tmp_path, executor="serial", progress=False).skipped == 4  # resumed
