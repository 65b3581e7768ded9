"""`beamroute reproduce` and the experiments package: small sweeps end to end,
resumption after deleted task files and after SIGKILL, the Dask executor, the CUA tie-break,
and the report's numbers against the CSV."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from beamroute.cli import main
from beamroute.experiments import SweepConfig, read_csv, run_sweep
from beamroute.experiments import worker as worker_mod
from beamroute.experiments.config import Task, instance_seed
from beamroute.experiments.runner import TIMING_COLUMNS, SerialExecutor
from beamroute.experiments.worker import build_instance, canonical_routes, reversal_variants
from beamroute.plan import Plan
from beamroute.verify.plan_checks import validate

SMALL = dict(runs=2, sizes=(5, 6), solver="brute")


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """`beamroute reproduce --runs 2 --sizes 5,6 --solver brute` on the local process pool."""
    out = tmp_path_factory.mktemp("reproduce")
    code = main(
        [
            "reproduce",
            "--runs",
            "2",
            "--sizes",
            "5,6",
            "--solver",
            "brute",
            "--out",
            str(out),
            "--workers",
            "2",
            "--sensitivity-runs",
            "1",
            "--no-progress",
        ]
    )
    assert code == 0
    return out


@pytest.mark.slow
def test_cli_writes_csv_figures_tables_report(small):
    rows = _rows(small / "results.csv")
    assert len(rows) == 2 * 2 * 2 * 2  # scenarios x sizes x runs x schemes
    keys = {(r["scenario"], r["n"], r["run"], r["scheme"]) for r in rows}
    assert len(keys) == len(rows)
    assert all(r["state"] == "done" and r["status"] == "optimal" and r["valid"] == "true" for r in rows)
    for col in (
        "objective_s",
        "bound_s",
        "gap",
        "runtime_s",
        "collisions",
        "rate_all_mbps",
        "rate_paired_mbps",
        "master_seed",
        "instance_spawn_key",
        "channel_spawn_key",
    ):
        assert all(r[col] != "" for r in rows), col
    assert len(list((small / "tasks").glob("*.json"))) == 8 + 4  # main sweep + conflict-model sweep
    for stem in ("fig1_system_model", "fig2_routes", "fig3_nodes", "fig4_rates_A", "fig5_rates_B"):
        for suffix in (".png", ".pdf"):
            assert (small / "figures" / f"{stem}{suffix}").stat().st_size > 1000, stem
    tables = (small / "tables.md").read_text()
    assert "Table II" in tables and "Table III" in tables and "mean gain" in tables
    report = (small / "report.md").read_text()
    assert "| quantity (SPEC §7) | paper | ours |" in report
    for fig in re.findall(r"\]\((figures/[^)]+\.png)\)", report):
        assert (small / fig).exists(), fig
    assert (small / "results_main_lobe.csv").exists()


@pytest.mark.slow
def test_ca_rows_collision_free_and_never_shorter(small):
    rows = read_csv(small / "results.csv")
    by = {}
    for r in rows:
        by.setdefault((r["scenario"], r["n"], r["run"]), {})[r["scheme"]] = r
    for pair in by.values():
        assert pair["ca"]["collisions"] == 0
        assert pair["ca"]["objective_s"] >= pair["cua"]["objective_s"] - 1e-9
        assert pair["cua"]["var_collisions_min"] <= pair["cua"]["collisions"] <= pair["cua"]["var_collisions_max"]
        # same instance, same draw: a CA plan equal to the CUA plan has the same rate
        if pair["ca"]["routes"] == pair["cua"]["routes"]:
            assert pair["ca"]["rate_all_mbps"] == pair["cua"]["rate_all_mbps"]
        # a collision-free CUA pick is an MP-CA optimum and is kept: gain exactly 0
        if pair["cua"]["collisions"] == 0:
            assert pair["ca"]["same_as_cua"] is True
            assert pair["ca"]["routes"] == pair["cua"]["routes"]
            assert pair["ca"]["rate_paired_mbps"] == pair["cua"]["rate_paired_mbps"]


@pytest.mark.slow
def test_report_numbers_match_csv(small):
    rows = read_csv(small / "results.csv")
    report = (small / "report.md").read_text()
    for scen in ("A", "B"):
        section = report.split(f"mean total travel time, scenario {scen}")[1]
        line = next(ln for ln in section.splitlines() if ln.startswith("| MP-CUA (ours)"))
        shown = [float(x) for x in re.findall(r"([\d.]+) s", line)]
        want = [
            np.mean([r["objective_s"] for r in rows if r["scenario"] == scen and r["n"] == n and r["scheme"] == "cua"])
            for n in (5, 6)
        ]
        assert shown == pytest.approx(want, abs=1e-4)
        gains = report.split(f"Rate gain of MP-CA over MP-CUA, scenario {scen}")[1]
        for n in (5, 6):
            line = next(ln for ln in gains.splitlines() if ln.startswith(f"| {n} |"))
            shown_gain = float(line.split("|")[2].strip().rstrip(" %"))
            per_run = []
            for run in (0, 1):
                u, a = (
                    [r for r in rows if (r["scenario"], r["n"], r["run"], r["scheme"]) == (scen, n, run, s)][0]
                    for s in ("cua", "ca")
                )
                per_run.append(100 * (a["rate_paired_mbps"] / u["rate_paired_mbps"] - 1))
            # the first gain table is the paper's interference model (paired_only), `all` second
            assert shown_gain == pytest.approx(np.mean(per_run), abs=0.006)


@pytest.mark.slow
def test_resume_after_deleting_task_files_is_identical(small, tmp_path):
    cfg = SweepConfig(**SMALL)
    ref = _rows(small / "results.csv")
    out = tmp_path / "again"
    run_sweep(cfg, out, executor="serial", progress=False)
    assert _strip(_rows(out / "results.csv")) == _strip(ref)  # serial == process pool
    files = sorted((out / "tasks").glob("*.json"))
    for f in files[::3]:
        f.unlink()
    outcome = run_sweep(cfg, out, executor="serial", progress=False)
    assert outcome.ran == len(files[::3]) and outcome.skipped == len(files) - len(files[::3])
    assert _strip(_rows(out / "results.csv")) == _strip(ref)


@pytest.mark.slow
def test_resume_after_sigkill_is_identical(tmp_path):
    args = [
        "reproduce",
        "--runs",
        "3",
        "--sizes",
        "6,7",
        "--scenarios",
        "A",
        "--solver",
        "brute",
        "--workers",
        "2",
        "--no-figures",
        "--sensitivity-runs",
        "0",
        "--no-progress",
    ]
    ref = tmp_path / "ref"
    run_sweep(
        SweepConfig(runs=3, sizes=(6, 7), scenarios=("A",), solver="brute"), ref, executor="serial", progress=False
    )
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-c",
        "import sys; from beamroute.cli import run; sys.argv[0] = 'beamroute'; run()",
        *args,
        "--out",
        str(out),
    ]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    # a task's record, not an atomic write's temporary file (.NAME.XXXXXXXX.tmp.json), which a
    # kill between its write and its rename leaves behind and a resume rightly ignores
    records = "[!.]*.json"
    while time.time() < deadline and len(list((out / "tasks").glob(records))) < 2 and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its pool workers
    proc.wait()
    # finished tasks only: a worker killed a moment before the CLI may leave a 'failed' record,
    # which a resume runs again
    partial = sum(json.loads(f.read_text()).get("state") == "done" for f in (out / "tasks").glob(records))
    assert 1 <= partial < 6, "the kill should land mid-sweep"
    assert not (out / "results.csv").exists()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"{6 - partial} task(s) run, {partial} resumed" in done.stdout
    assert _strip(_rows(out / "results.csv")) == _strip(_rows(ref / "results.csv"))


@pytest.mark.slow
def test_dask_local_cluster_matches_local_pool(small, tmp_path):
    pytest.importorskip("distributed")
    from beamroute.experiments.runner import DaskExecutor

    ex = DaskExecutor(workers=2, processes=False)
    try:
        assert len(ex.client.scheduler_info()["workers"]) == 2
        run_sweep(SweepConfig(**SMALL), tmp_path / "dask", executor=ex, progress=False)
    finally:
        ex.close()
    assert _strip(_rows(tmp_path / "dask" / "results.csv")) == _strip(_rows(small / "results.csv"))


@pytest.mark.slow
def test_dask_executor_on_a_running_scheduler(small, tmp_path):
    """`--scheduler ADDRESS`: the executor connects to a cluster it did not start."""
    distributed = pytest.importorskip("distributed")
    from beamroute.experiments.runner import DaskExecutor

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        ex = DaskExecutor(scheduler=cluster.scheduler_address)
        try:
            run_sweep(SweepConfig(**SMALL), tmp_path / "remote", executor=ex, progress=False)
        finally:
            ex.close()
    assert _strip(_rows(tmp_path / "remote" / "results.csv")) == _strip(_rows(small / "results.csv"))


def test_failing_task_is_recorded_not_fatal_and_retried(tmp_path, monkeypatch):
    cfg = SweepConfig(runs=2, sizes=(5,), scenarios=("A",), solver="brute")
    real = worker_mod._solve_task

    def flaky(task):
        if task.run == 1:
            raise RuntimeError("boom")
        return real(task)

    monkeypatch.setattr(worker_mod, "_solve_task", flaky)
    outcome = run_sweep(cfg, tmp_path, executor=SerialExecutor(), progress=False)
    assert outcome.failed == 1
    rows = read_csv(tmp_path / "results.csv")
    bad = [r for r in rows if r["run"] == 1]
    assert len(bad) == 2 and all(r["state"] == "failed" and "boom" in r["error"] for r in bad)
    assert all(r["state"] == "done" for r in rows if r["run"] == 0)
    monkeypatch.setattr(worker_mod, "_solve_task", real)
    outcome = run_sweep(cfg, tmp_path, executor=SerialExecutor(), progress=False)
    assert outcome.ran == 1 and outcome.failed == 0
    assert all(r["state"] == "done" for r in read_csv(tmp_path / "results.csv"))


def test_seeds_derived_from_master_and_independent_of_selection():
    both = SweepConfig(runs=2, sizes=(5, 6), scenarios=("A", "B"), solver="brute")
    only_b = SweepConfig(runs=2, sizes=(6,), scenarios=("B",), solver="brute")
    assert {t.key() for t in only_b.tasks()} <= {t.key() for t in both.tasks()}
    t = Task("B", 6, 1, both)
    assert instance_seed(2024, "B", 6, 1).spawn_key == (1, 6, 1)
    np.testing.assert_array_equal(build_instance(t).xy, build_instance(Task("B", 6, 1, only_b)).xy)
    assert not np.array_equal(build_instance(t).xy, build_instance(Task("B", 6, 0, both)).xy)
    other = SweepConfig(runs=2, sizes=(5, 6), scenarios=("A", "B"), solver="brute", master_seed=7)
    assert Task("B", 6, 1, other).key() != t.key()
    assert not np.array_equal(build_instance(Task("B", 6, 1, other)).xy, build_instance(t).xy)


def test_reversal_variants_are_equally_short_and_canonical():
    cfg = SweepConfig(runs=1, sizes=(7,), scenarios=("A",), solver="brute")
    inst = build_instance(Task("A", 7, 0, cfg))
    routes = [(3, 1, 5), (2,), (7, 4, 6)]
    variants = reversal_variants(routes)
    assert len(variants) == 4  # the one-node route has no distinct reverse
    lengths = {round(Plan.from_routes(inst, rs).travel_time(inst), 9) for _, rs in variants}
    assert len(lengths) == 1
    assert canonical_routes([tuple(reversed(r)) for r in routes][::-1]) == canonical_routes(routes)
    assert [m for m, _ in reversal_variants([tuple(reversed(r)) for r in routes])] == [m for m, _ in variants]


@pytest.mark.slow
def test_tie_break_is_seeded_and_recorded(small):
    rows = read_csv(small / "results.csv")
    for r in (r for r in rows if r["scheme"] == "cua"):
        assert r["tie_break"] == "seeded" and r["variants"] >= 1
        assert r["var_gain_all_min"] <= r["var_gain_all_mean"] <= r["var_gain_all_max"]
    # the recorded CUA plan is the variant the seeded rule picks
    cfg = SweepConfig(**SMALL)
    rec = worker_mod.run_task(Task("A", 6, 1, cfg))
    again = worker_mod.run_task(Task("A", 6, 1, cfg))
    assert rec["tie_break"] == again["tie_break"]
    assert rec["schemes"]["cua"]["routes"] == again["schemes"]["cua"]["routes"]


def test_cli_rejects_bad_lists(tmp_path, capsys):
    assert main(["reproduce", "--sizes", "12,x", "--out", str(tmp_path)]) == 2
    assert "comma-separated" in capsys.readouterr().err
    assert main(["reproduce", "--scenarios", "C", "--out", str(tmp_path)]) == 2


@pytest.mark.slow
def test_seeded_tie_break_does_not_depend_on_the_engines_orientation(monkeypatch):
    """An engine returning every route reversed (an equally optimal plan) changes nothing recorded."""
    cfg = SweepConfig(runs=1, sizes=(7,), scenarios=("A",), solver="brute")
    task = Task("A", 7, 0, cfg)
    ref = worker_mod.run_task(task)
    real = worker_mod.solve

    def reversed_solve(inst, scheme, *args, **kwargs):
        res = real(inst, scheme, *args, **kwargs)
        flipped = Plan.from_routes(inst, [tuple(reversed(r)) for r in res.plan.routes][::-1])
        if scheme == "ca" and validate(inst, flipped, "ca"):
            flipped = res.plan  # reversing would collide: an engine could not return it
        return res.with_(plan=flipped)

    monkeypatch.setattr(worker_mod, "solve", reversed_solve)
    other = worker_mod.run_task(task)
    for scheme in ("cua", "ca"):
        assert other["schemes"][scheme]["routes"] == ref["schemes"][scheme]["routes"]
        assert other["schemes"][scheme]["rate_all_mbps"] == ref["schemes"][scheme]["rate_all_mbps"]
        assert other["tie_break"][scheme]["chosen_mask"] == ref["tie_break"][scheme]["chosen_mask"]
    assert ref["schemes"]["ca"]["collisions"] == 0


def _sleepy(task):
    """Module-level (picklable) task function: task 1 hangs, the others return at once."""
    import time as _t

    if task == 1:
        _t.sleep(600)
    return {"state": "done", "task": task}


@pytest.mark.slow
def test_hung_task_costs_one_task_not_the_sweep():
    from beamroute.experiments.runner import LocalExecutor

    ex = LocalExecutor(workers=2, task_timeout=3.0)
    t0 = time.monotonic()
    try:
        results = dict(ex.run(_sleepy, [0, 1, 2, 3, 4]))
    finally:
        ex.close()
    assert time.monotonic() - t0 < 60
    assert isinstance(results[1], TimeoutError)
    assert all(results[k] == {"state": "done", "task": k} for k in (0, 2, 3, 4))
