"""``beamroute warmup``: compile the heuristic's numba kernels ahead of time."""

from __future__ import annotations

import time

import typer

from ..solvers.lns.search import warm_up
from .app import app

__all__ = ["warmup_cmd"]


@app.command("warmup")
def warmup_cmd() -> None:
    """Compile the heuristic's numba kernels into numba's on-disk cache now, so that no later run
    pays for it (a container image, a CI step, a fresh install). Without a writable package folder
    numba caches in the user's cache folder (or in NUMBA_CACHE_DIR when set)."""
    t0 = time.perf_counter()
    compiled = warm_up()
    took = time.perf_counter() - t0
    how = f"compiled in {compiled:.1f} s" if compiled else "already compiled: loaded from the cache"
    typer.echo(f"heuristic kernels ready ({how}; {took:.1f} s in all)")
