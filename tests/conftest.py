"""Shared fixtures: tiny hand-made instances and seeded generated ones."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def _bytecode_cache() -> None:
    """With ``PYTHONDONTWRITEBYTECODE`` set (some CI images and sandboxes set it), every test
    run — each pytest-xdist worker, each CLI subprocess — compiled every module and re-wrote every
    test module's asserts from source: collecting took 17 s a worker instead of 5 s, the fast
    tier 60 s instead of 54 s (measured, ``docs/development.md``). The tests then cache
    bytecode, but under ``.pytest_cache/pycache`` (``sys.pycache_prefix``), never beside the
    sources, which stay as the setting wants them.
    ``BEAMROUTE_TEST_NO_BYTECODE=1`` keeps the setting as it is."""
    if not os.environ.get("PYTHONDONTWRITEBYTECODE") or os.environ.get("BEAMROUTE_TEST_NO_BYTECODE"):
        return
    prefix = str(Path(__file__).resolve().parent.parent / ".pytest_cache" / "pycache")
    sys.pycache_prefix, sys.dont_write_bytecode = prefix, False
    os.environ["PYTHONPYCACHEPREFIX"] = prefix  # the CLI subprocesses the tests start, likewise
    del os.environ["PYTHONDONTWRITEBYTECODE"]


_bytecode_cache()

from hypothesis import settings  # noqa: E402

from beamroute import Instance, generate, three_cell  # noqa: E402

#: Hypothesis profiles (``HYPOTHESIS_PROFILE``, ``docs/development.md``): ``repeatable`` (the
#: default) draws the same examples on every run, so a CI run cannot turn red on a new draw that
#: its commit did not cause; ``explore`` draws new ones each run (how to look for bugs: one such
#: full run found two heuristic misses on 2026-12-25); ``thorough`` draws new ones, four times
#: as many (:func:`examples`).
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.register_profile("thorough", derandomize=False)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "repeatable")
settings.load_profile(PROFILE)

#: True in the fast tier (``-m "not slow"``): :func:`examples` then runs a quarter of the examples
FAST_TIER = False


def examples(n: int) -> int:
    """A hypothesis test's ``max_examples``: ``n`` in the full run (CI), a quarter of it (at
    least 3) in the fast tier, the edit loop (``docs/development.md``, "Tests"); four times ``n``
    under the ``thorough`` profile."""
    if PROFILE == "thorough":
        return 4 * n
    return max(3, n // 4) if FAST_TIER else n


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto`` (``pyproject.toml``): one worker more than the cores this process may use.
    The broker, fleet-link and service tests wait on sleeps and sockets most of their time (up
    to 35 s each), so a third worker on a 2-core machine runs CPU-bound tests beside them: the
    full suite took 507 s with 3 workers against 633 s with 2 (``docs/development.md``)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores + 1


def pytest_configure(config: pytest.Config) -> None:
    """Note the fast tier for :func:`examples`; compile the heuristic's numba kernels once, in
    the main process, before any worker starts (pytest-xdist): the workers and the CLI's
    subprocesses then load them from numba's on-disk cache, so no test pays for a cold compile
    (or sees its notice on stderr) and two workers never compile the same kernels side by side."""
    global FAST_TIER
    FAST_TIER = " ".join(str(config.getoption("markexpr", "")).split()) == "not slow"
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: the main process did it
        return
    from beamroute.solvers.colgen.bound import warm_up as warm_up_colgen
    from beamroute.solvers.lns.search import warm_up

    warm_up()
    warm_up_colgen()  # the column-generation bound's pricing kernel, likewise


def run_cli(argv, capsys):
    """``beamroute ARGV`` in this process: (exit code, stdout, stderr), never a traceback or an
    internal error."""
    from beamroute.cli import main

    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err and "internal error" not in err, err
    return code, out, err


def one_line_error(code, err, *words):
    """Bad input: exit 2 and one ``error:`` line on stderr holding every word of ``words``."""
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    for word in words:
        assert word in lines[0], lines[0]


def line_instance(
    xs, robots=1, service=1.0, window=(0.0, 1000.0), depot_window=(0.0, 1000.0), pairs=(), speed=1.0, allow_wait=False
) -> Instance:
    """Visit nodes on the x axis at ``xs`` (metres), depot at the origin, no network."""
    n = len(xs)
    return Instance(
        xy=np.stack([np.asarray(xs, float), np.zeros(n)], axis=1),
        service=np.full(n, float(service)),
        windows=np.tile(np.asarray(window, float), (n, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.asarray(depot_window, float),
        robots=robots,
        speed=speed,
        network=None,
        conflict_spec={},
        conflicts=np.asarray(pairs, dtype=int).reshape(-1, 2),
        allow_wait=allow_wait,
    )


def small_instances(seed_max: int, lo_max: float, span_min: float, draw_wait: bool = False):
    """Hypothesis strategy: scenario A/B instances with 3–6 nodes and 1–3 robots, half of them
    with random windows ``[lo, lo + U(span_min, 60)]``, ``lo ~ U(0, lo_max)`` (s); with
    ``draw_wait`` also a random ``allow_wait``."""
    from hypothesis import strategies as st

    @st.composite
    def build(draw):
        n = draw(st.integers(3, 6))
        k = draw(st.integers(1, min(3, n)))
        seed = draw(st.integers(0, seed_max))
        scenario = draw(st.sampled_from(["A", "B"]))
        wait = draw(st.booleans()) if draw_wait else False
        inst = generate(scenario, n, k, seed=seed, allow_wait=wait)
        if draw(st.booleans()):
            rng = np.random.default_rng(seed)
            lo = rng.uniform(0, lo_max, n)
            inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(span_min, 60, n)], 1))
        return inst

    return build()


@pytest.fixture
def paper_net():
    return three_cell()


@pytest.fixture
def inst12():
    return generate("A", 12, 3, seed=1)


@pytest.fixture
def sigint_handled():
    """Python's KeyboardInterrupt handler for SIGINT during the test, also when the run was
    started as a shell's background job (which inherits SIGINT ignored; then Python installs no
    handler, and children started from here would inherit the ignore too — a handler, unlike an
    ignore, is reset to the default by exec). These tests are about beamroute's Ctrl-C
    handling, not about how the test run was started."""
    inherited = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, inherited)


def check_cheapest_insertion(S, v, removed=None) -> None:
    """Take visit node ``v`` out of the LNS state ``S``, then check that ``best_insert`` prices
    its cheapest position exactly: equal to brute force over every position of every route of
    the exact penalised cost (``S.penalised(S.components())``); ``v`` is inserted again.
    ``removed(S, base)`` says whether what must hold once ``v`` is out does (``base``: the penalised cost)."""
    from beamroute.solvers.lns.operators import best_insert, insert

    k0 = int(S.rob[v])
    S.unassign([v])
    S.set_route(k0, [x for x in S.route(k0) if x != v])
    S.ov = S.total_overlap()
    base = S.penalised(S.components())
    if removed is not None:
        assert removed(S, base), "the precondition once v is out"
    _, _, cost, _, _ = best_insert(S, v)
    brute = float("inf")
    routes = S.snapshot()
    for kk in range(S.K):
        for pp in range(len(routes[kk]) + 1):
            S.set_route(kk, routes[kk][:pp] + [v] + routes[kk][pp:])
            brute = min(brute, S.penalised(S.components()) - base)
            S.unassign([v])
            S.set_route(kk, routes[kk])
    S.ov = S.total_overlap()
    assert abs(cost - brute) <= 1e-6, (cost, brute)
    insert(S, v)
