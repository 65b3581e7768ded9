"""``beamroute warmup`` compiles the heuristic's and the column generation's kernels into numba's
cache, says so on stderr (without a terminal too), and a second run loads them instead."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.mark.slow
def test_warmup_compiles_once_and_says_so(tmp_path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # an empty cache, for the children only
    cmd = [sys.executable, "-m", "beamroute", "warmup"]
    cold = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert cold.returncode == 0, cold.stderr
    lines = cold.stderr.splitlines()
    assert lines[0].startswith("compiling the heuristic's kernels, first run only, about ")
    assert str(tmp_path / "cache") in lines[0]  # where they go
    assert lines[1].startswith("compiled the heuristic's kernels in ")
    assert lines[2].startswith("compiling the column generation's pricing kernel, first run only")
    assert lines[3].startswith("compiled the column generation's pricing kernel in ") and len(lines) == 4
    assert "compiled in" in cold.stdout
    assert any((tmp_path / "cache").rglob("*.nbi"))
    warm = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert warm.returncode == 0 and warm.stderr == ""
    assert "already compiled: loaded from the cache" in warm.stdout
