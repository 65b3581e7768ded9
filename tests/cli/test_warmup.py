"""A cold kernel cache (a fresh checkout or install): the first run says on stderr that it
compiles (without a terminal too), a Ctrl-C during that compile is a clean interrupt, ``beamroute
warmup`` compiles what is still missing into numba's cache, and a second warmup loads it all.
One test, so that the suite pays for one cold compile (~30 s), not one per behaviour."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from beamroute.formats import write_instance
from beamroute.instance import generate


@pytest.mark.slow
def test_a_cold_cache_compiles_once_says_so_and_survives_a_ctrl_c(tmp_path, sigint_handled) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # an empty cache, for the children only
    # 1. a Ctrl-C while numba compiles the heuristic's kernels used to crash the process (SIGSEGV)
    #    or end in "internal error: no compiled object yet"; it is held until the compile is over
    #    and ends the run as an interrupt (exit 130)
    f = tmp_path / "inst.json"
    write_instance(f, generate("A", 12, 3, seed=0))
    proc = subprocess.Popen(
        [sys.executable, "-m", "beamroute", "solve", str(f), "--solver", "heuristic", "--time-limit", "30"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=400)  # a cold compile: ~30 s idle, minutes beside other work
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "internal error" not in err and "Traceback" not in err
    lines = err.splitlines()
    assert lines[0].startswith("compiling the heuristic's kernels, first run only, about ")  # said, no terminal
    assert str(tmp_path / "cache") in lines[0]  # where they go
    assert any((tmp_path / "cache").rglob("*.nbi"))  # what it compiled is kept
    # 2. warmup: the heuristic's kernels are in the cache now; the column generation's is compiled
    cmd = [sys.executable, "-m", "beamroute", "warmup"]
    cold = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert cold.returncode == 0, cold.stderr
    lines = cold.stderr.splitlines()
    assert lines[0].startswith("compiling the column generation's pricing kernel, first run only")
    assert lines[1].startswith("compiled the column generation's pricing kernel in ") and len(lines) == 2
    assert "compiled in" in cold.stdout
    # 3. and a second warmup loads everything, silently
    warm = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert warm.returncode == 0 and warm.stderr == ""
    assert "already compiled: loaded from the cache" in warm.stdout
