"""``beamroute warmup``: compile the numba kernels (the heuristic's, the column generation's) ahead of time."""

from __future__ import annotations

import time

import typer

from ..solvers.colgen.bound import warm_up as warm_up_colgen
from ..solvers.lns.search import warm_up
from .app import app

__all__ = ["warmup_cmd"]


@app.command("warmup")
def warmup_cmd() -> None:
    """Compile the heuristic's numba kernels and the column-generation bound's pricing kernel
    into numba's on-disk cache now, so that no later run pays for it (a container image, a CI
    step, a fresh install). Without a writable package folder numba caches in the user's cache
    folder (or in NUMBA_CACHE_DIR when set)."""
    t0 = time.perf_counter()
    compiled = warm_up() + warm_up_colgen()
    took = time.perf_counter() - t0
    how = f"compiled in {compiled:.1f} s" if compiled else "already compiled: loaded from the cache"
    typer.echo(f"kernels ready ({how}; {took:.1f} s in all)")
