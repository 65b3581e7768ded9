"""Live progress (``beamroute.cli.progress``): the status line's words, that it is drawn only on
a terminal, and that it never reaches stdout (a pty for stderr, a pipe for stdout)."""

from __future__ import annotations

import io
import os
import pty
import select
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from beamroute import generate, write_instance
from beamroute.cli.progress import SolveProgress, TaskBar, frame_bar, live_enabled, status_line
from beamroute.experiments import SweepConfig, run_sweep
from beamroute.solvers import ProgressEvent

SRC = Path(__file__).resolve().parents[2] / "src"


def test_status_line_words():
    line = status_line(3.25, ProgressEvent(3.0, "cpsat round 2 (time)", 100.0, 90.0, 12))
    assert line == "  3.2 s | cpsat round 2 (time) | best 100.000 | bound 90.000 | gap 10.00 % | it 12"
    assert status_line(0.5, ProgressEvent(0.5, "heuristic")).endswith("best — | bound — | gap —")
    assert "starting" in status_line(0.1, None)
    assert "bound 0.000" in status_line(1, ProgressEvent(1, "x", 5.0, -0.0))  # never "-0.000"


def test_drawn_only_on_a_terminal_and_not_when_quiet():
    assert live_enabled(False) is sys.stderr.isatty()
    assert live_enabled(True) is False
    assert SolveProgress(False).callback is None
    with frame_bar(3, "x", False) as advance:
        advance(1, 3)  # a no-op


def test_enabled_progress_records_and_renders():
    out = io.StringIO()
    with SolveProgress(True, Console(file=out, force_terminal=True, width=120)) as live:
        assert live.callback is live
        live(ProgressEvent(0.4, "heuristic", 61.5, None, 40))
        assert "best 61.500" in str(live.__rich__()) and live.events == 1


def test_task_bar_off_a_terminal_prints_a_plain_line_at_start_and_end(capsys):
    with TaskBar("sweep", 4, 1, console=Console(file=io.StringIO())) as advance:
        advance(2, 0)  # within 30 s of the start: no line
        advance(4, 1)  # the last task: a line
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2 and lines[0].startswith("sweep: 1/4 tasks") and lines[0].endswith("failed 0")
    assert lines[1].startswith("sweep: 4/4 tasks") and lines[1].endswith("failed 1")
    with TaskBar("quiet", 4, enabled=False) as advance:
        advance(4, 0)
    with TaskBar("frames", 4, console=Console(file=io.StringIO()), plain_every=None) as advance:
        advance(4, 0)
    assert capsys.readouterr().err == ""


def test_task_bar_on_a_terminal_draws_the_counts():
    out = io.StringIO()
    with TaskBar("sweep", 3, console=Console(file=out, force_terminal=True, width=120)) as advance:
        advance(3, 1)
    assert "3/3" in out.getvalue() and "failed 1" in out.getvalue()


def test_run_sweep_reports_to_the_progress_it_is_given(tmp_path, capsys):
    seen: list[tuple] = []

    class Recorder:
        def __init__(self, label: str, total: int, done: int) -> None:
            seen.append(("open", label, total, done))

        def __enter__(self):
            return lambda done, failed: seen.append((done, failed))

        def __exit__(self, *exc) -> None:
            seen.append(("close",))

    cfg = SweepConfig(runs=1, sizes=(4,), scenarios=("A",), solver="brute")
    run_sweep(cfg, tmp_path, executor="serial", progress=Recorder, label="x")
    assert seen == [("open", "x", 1, 0), (1, 0), ("close",)]
    seen.clear()
    run_sweep(cfg, tmp_path, executor="serial", progress=Recorder, label="x")  # resumed: nothing left to run
    assert seen == [("open", "x", 1, 1), ("close",)]
    run_sweep(cfg, tmp_path, executor="serial")  # the library itself draws nothing
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_progress_goes_to_the_terminal_never_to_stdout(tmp_path):
    inst = write_instance(tmp_path / "i.json", generate("B", 60, 3, seed=1))
    master, slave = pty.openpty()
    env = {**os.environ, "PYTHONPATH": str(SRC), "COLUMNS": "150"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "beamroute",
            "solve",
            str(inst),
            "--time-limit",
            "1.5",
            "--json",
            str(tmp_path / "p.json"),
        ],
        stdout=subprocess.PIPE,
        stderr=slave,
        env=env,
    )
    os.close(slave)
    seen = b""
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
        elif proc.poll() is not None:
            break
    stdout = proc.stdout.read().decode() if proc.stdout else ""
    assert proc.wait(timeout=120) == 0
    os.close(master)
    assert b"heuristic" in seen and b" | best " in seen, seen[-500:]
    assert " | best " not in stdout and "status" in stdout
    assert " | best " not in (tmp_path / "p.json").read_text()
    # --quiet: nothing on the terminal but errors
    master, slave = pty.openpty()
    proc = subprocess.run(
        [sys.executable, "-m", "beamroute", "solve", str(inst), "--time-limit", "0.5", "-q"],
        stdout=subprocess.PIPE,
        stderr=slave,
        env=env,
        timeout=120,
    )
    os.close(slave)
    quiet = b""
    while select.select([master], [], [], 0.1)[0]:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        quiet += chunk
    os.close(master)
    assert proc.returncode == 0 and b" | best " not in quiet
