"""``simulate --seeds N`` through the executors of ``reproduce`` (process pool, Dask, serial):
the same files whatever the executor and worker count, rows by seed then scheme, and a failing
run reported after the others are written."""

from __future__ import annotations

import csv
import pickle

import pytest

from beamroute import generate
from beamroute.cli import main
from beamroute.formats import write_instance
from beamroute.operations import ReplanError
from beamroute.operations import simulate as simulate_module
from beamroute.operations.simulate import SimJob, SimParams, run_job, simulate, summary
from beamroute.solvers import SolveOptions

TINY = [
    "--rate-per-h",
    "300",
    "--arrival-area",
    "collision",
    "--shift-s",
    "300",
    "--iterations",
    "40",
    "--time-limit",
    "5",
    "--failures-per-h",
    "4",
    "--repair-s",
    "60",
    "--no-figures",
]


@pytest.fixture(scope="module")
def inst_file(tmp_path_factory):
    f = tmp_path_factory.mktemp("inst") / "i.json"
    write_instance(f, generate("A", 6, 3, seed=2, window_s=(0, 400), depot_window_s=(0, 400)))
    return f


def _files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _rows(folder):
    return list(csv.DictReader((folder / "summary.csv").open()))


@pytest.fixture(scope="module")
def serial(inst_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    assert (
        main(
            [
                "simulate",
                str(inst_file),
                "--seed",
                "3",
                "--seeds",
                "3",
                "--compare",
                "ca,cua",
                *TINY,
                "--executor",
                "serial",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    return out


@pytest.mark.slow
def test_rows_by_seed_then_scheme(serial):
    assert [(r["seed"], r["scheme"]) for r in _rows(serial)] == [
        ("3", "ca"),
        ("3", "cua"),
        ("4", "ca"),
        ("4", "cua"),
        ("5", "ca"),
        ("5", "cua"),
    ]
    assert {"services_ca.csv", "services_cua.csv", "timeline_ca.csv", "collisions_cua.json"} <= set(_files(serial))


@pytest.mark.slow
def test_common_random_numbers_every_arrival_counted(serial):
    rows = _rows(serial)
    by = {(r["seed"], r["scheme"]): r for r in rows}
    for r in rows:
        assert int(r["served"]) + int(r["rejected"]) == int(r["tasks"])  # an arrival is served or rejected
        assert r["tasks"] == by[(r["seed"], "ca")]["tasks"]  # the same arrivals under both schemes
    # this shift is one where the schemes differ and some re-plans find no plan (a task rejected)
    assert any(by[(s, "ca")]["mean_rate_mbps"] != by[(s, "cua")]["mean_rate_mbps"] for s in ("3", "4", "5"))
    assert any(int(r["failed_replans"]) > 0 and int(r["rejected"]) > 0 for r in rows)


@pytest.mark.slow
def test_the_serial_runs_are_the_library_runs(serial, inst_file):
    from beamroute.formats import read_instance

    inst = read_instance(inst_file)
    p = SimParams(
        arrival_rate_per_h=300,
        arrival_area="collision",
        shift_s=300,
        params={"iterations": 40},
        options=SolveOptions(time_limit=5),
        failures_per_h=4,
        repair_s=60,
        scheme="cua",
    )
    s = summary(simulate(inst, p, seed=4))
    row = _rows(serial)[3]
    assert row["seed"] == "4" and row["scheme"] == "cua"
    assert int(row["served"]) == s["served"] and int(row["replans"]) == s["replans"]
    assert float(row["utilisation_pct"]) == pytest.approx(s["utilisation_pct"], abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("workers", ["1", "2"])
def test_the_process_pool_writes_the_same_files(serial, inst_file, tmp_path, workers):
    out = tmp_path / "pool"
    assert (
        main(
            [
                "simulate",
                str(inst_file),
                "--seed",
                "3",
                "--seeds",
                "3",
                "--compare",
                "ca,cua",
                *TINY,
                "--executor",
                "local",
                "--workers",
                workers,
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert _files(out) == _files(serial)


@pytest.mark.slow
def test_dask_writes_the_same_files(serial, inst_file, tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "dask"
    assert (
        main(
            [
                "simulate",
                str(inst_file),
                "--seed",
                "3",
                "--seeds",
                "3",
                "--compare",
                "ca,cua",
                *TINY,
                "--executor",
                "dask",
                "--workers",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert _files(out) == _files(serial)


def test_a_job_and_its_record_pickle(inst_file):
    from beamroute.formats import read_instance

    job = SimJob(
        read_instance(inst_file),
        SimParams(shift_s=100, params={"iterations": 20}, options=SolveOptions(time_limit=5)),
        1,
        keep=True,
    )
    assert pickle.loads(pickle.dumps(job)).key() == job.key()
    assert job.key() != SimJob(job.instance, job.params, 2, keep=True).key()
    rec = pickle.loads(pickle.dumps(run_job(job)))
    assert rec["seed"] == 1 and rec["scheme"] == "ca" and rec["outcome"].services == rec["outcome"].services
    assert rec["summary"]["served"] == len(rec["outcome"].services)


def _failing(seed, exc):
    real = simulate_module.simulate

    def fake(instance, params=None, s=0):
        if s == seed:
            raise exc
        return real(instance, params, s)

    return fake


@pytest.mark.slow
@pytest.mark.parametrize(
    "exc, code, words",
    [
        (ReplanError("the re-plan at 12 s found no plan (infeasible)"), 1, "found no plan"),
        (ReplanError("a time after the shift", bad_input=True), 2, "a time after the shift"),
        (RuntimeError("boom"), 1, "RuntimeError: boom"),
    ],
)
def test_a_failing_seed_keeps_the_others(inst_file, tmp_path, capsys, monkeypatch, exc, code, words):
    monkeypatch.setattr(simulate_module, "simulate", _failing(4, exc))  # serial: run_job runs here
    out = tmp_path / "o"
    assert (
        main(
            [
                "simulate",
                str(inst_file),
                "--seed",
                "3",
                "--seeds",
                "3",
                *TINY,
                "--executor",
                "serial",
                "--out",
                str(out),
            ]
        )
        == code
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: seed 4 CA: ") and words in err
    assert "the 2 finished run(s) are in" in err
    assert [(r["seed"], r["scheme"]) for r in _rows(out)] == [("3", "ca"), ("5", "ca")]
    assert (out / "services_ca.csv").exists()  # the first seed finished


def test_every_run_failing_writes_nothing(inst_file, tmp_path, capsys, monkeypatch):
    def fake(instance, params=None, s=0):
        raise ReplanError("no plan for the tasks known at the start (infeasible)")

    monkeypatch.setattr(simulate_module, "simulate", fake)
    out = tmp_path / "o"
    assert main(["simulate", str(inst_file), "--seeds", "2", *TINY, "--executor", "serial", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "seed 0 CA: no plan" in err and "1 more run(s) failed" in err
    assert not (out / "summary.csv").exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, words",
    [
        (["--workers", "0"], "--workers"),
        (["--executor", "threads"], "--executor"),
        (["--compare", "ca,ca"], "--compare"),
        (["--seeds", "0"], "--seeds"),
        (["--seeds", "1000000000"], "--seeds"),
        (["--seed", "-1"], "--seed"),
        (["--seeds", "100000", "--compare", "ca,cua", "--workers", "100000"], "--workers"),
        (["--seed", "2147483647", "--seeds", "2"], "--seeds"),
    ],
)
def test_bad_pool_options_exit_2(inst_file, tmp_path, capsys, args, words):
    assert main(["simulate", str(inst_file), "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1, err


def test_the_time_limit_is_a_safety_cap_under_an_iteration_cap():
    from beamroute.operations.simulate import REPLAN_TIME_S, SAFETY_CAP_S

    assert SimParams().replan_time() == SAFETY_CAP_S  # heuristic, 300 iterations: the iterations end the search
    assert SimParams(params={"iterations": None}).replan_time() == REPLAN_TIME_S
    assert SimParams(solver="cpsat").replan_time() == REPLAN_TIME_S
    assert SimParams(options=SolveOptions(time_limit=0.5)).replan_time() == 0.5
    with pytest.raises(ValueError, match="late_weight"):
        SimParams(late_weight=-1.0)
    with pytest.raises(ValueError, match="options"):
        SimParams(options="travel_time")  # type: ignore[arg-type]  # a SolveOptions, not a kind name
    with pytest.raises(ValueError, match="iterations"):
        SimParams(params={"iterations": -1})  # the engine's own range check, up front
