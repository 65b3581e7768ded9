"""Numbers at the edge, engine side: seeds and threads outside what the engines take
are refused naming the range; huge windows and horizons are solved correctly (checked against
enumeration) or refused naming the limit — never ``status error``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Status, generate, solve, validate
from beamroute.solvers import available_engines
from beamroute.solvers.bounds import CLAMP_FROM, clamp_windows, reachable_horizon
from beamroute.solvers.brute import solve_brute
from beamroute.solvers.options import MAX_SEED, SolveError, SolveOptions
from beamroute.solvers.params import BruteParams
from beamroute.solvers.registry import ENGINES, MAX_THREADS, check_request
from conftest import examples

EXACT = [e for e in ("milp", "cpsat") if e in available_engines()]
ALL = [*EXACT, "heuristic", "brute"]


def _solve(inst, scheme, engine, **kw):
    params = {"iterations": 300} if engine == "heuristic" else None
    return solve(inst, scheme, engine, params=params, **kw)


# ------------------------------------------------------------------ seeds
@pytest.mark.parametrize("seed", [-1, MAX_SEED + 1, 2**64, 10**30])
def test_seed_out_of_range_is_refused_naming_the_range(seed):
    range_words = rf"^solve: seed must be a whole number in \[0, {MAX_SEED}\] \(the engines'"
    with pytest.raises(SolveError, match=range_words) as err:
        SolveOptions(seed=seed)
    assert err.value.field == "seed" and "--seed" not in str(err.value)


@pytest.mark.parametrize("engine", ALL)
def test_every_engine_takes_the_largest_seed(engine):
    inst = generate("A", 5, 2, seed=1)
    r = _solve(inst, "cua", engine, seed=MAX_SEED)
    assert r.status.has_plan and validate(inst, r.plan, "cua") == []
    assert SolveOptions(seed=np.int64(7)).seed == 7 and type(SolveOptions(seed=np.int64(7)).seed) is int


def test_bad_seed_on_the_command_line(tmp_path, capsys):
    from beamroute.cli import main
    from beamroute.formats import write_instance

    f = tmp_path / "i.json"
    write_instance(f, generate("A", 5, 2, seed=1))
    for seed in ("-1", str(2**31), str(10**30)):
        assert main(["solve", str(f), "--solver", "heuristic", "--seed", seed]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "2147483647" in err[0] and "--seed" in err[0]


# ------------------------------------------------------------------ threads
@pytest.mark.parametrize("engine", list(ENGINES))
def test_threads_beyond_the_engine_limit_are_refused(engine):
    inst = generate("A", 5, 2, seed=1)
    limit = ENGINES[engine].capabilities.max_threads
    assert limit is not None and limit <= MAX_THREADS
    check_request(engine, inst, "cua", SolveOptions(threads=limit))
    with pytest.raises(
        SolveError,
        match=rf"^solve: threads must be 1\.\.{limit}: solver '{engine}' runs on at most "
        rf"{limit} thread\(s\), got {limit + 1}",
    ):
        check_request(engine, inst, "cua", SolveOptions(threads=limit + 1))
    for bad in (0, -2):
        with pytest.raises(SolveError, match="threads must be a whole number >= 1"):
            SolveOptions(threads=bad)


def test_threads_errors_on_the_command_line(tmp_path, capsys):
    from beamroute.cli import main
    from beamroute.formats import write_instance

    f = tmp_path / "i.json"
    write_instance(f, generate("A", 5, 2, seed=1))
    assert main(["solve", str(f), "--solver", "brute", "--threads", "2"]) == 2
    assert "at most 1 thread(s)" in capsys.readouterr().err
    assert main(["solve", str(f), "--solver", "heuristic", "--threads", str(10**6)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"1..{MAX_THREADS}" in err[0]


# ------------------------------------------------------------------ huge windows
def _huge(inst, window=(0.0, 1e15), depot=(0.0, 1e300)):
    return inst.replace(windows=np.tile(np.asarray(window, float), (inst.n, 1)), depot_window=list(depot))


@pytest.mark.slow
@pytest.mark.parametrize("engine", ALL)
@pytest.mark.parametrize("seed", [0, 3])
def test_huge_windows_solved_like_enumeration(engine, seed):
    inst = _huge(generate("A", 6, 2, seed=seed))
    ref = solve_brute(inst, "ca", SolveOptions(), BruteParams())  # floats, no clamp: the reference
    r = _solve(inst, "ca", engine)
    assert r.status is not Status.ERROR, r.message
    assert r.status.has_plan and validate(inst, r.plan, "ca") == []
    if engine != "heuristic":
        assert r.status is Status.OPTIMAL
    assert r.objective == pytest.approx(ref.objective, rel=1e-9)


@pytest.mark.parametrize("engine", EXACT)
def test_huge_opening_times_are_refused_naming_the_limit(engine):
    inst = _huge(generate("A", 5, 2, seed=1), window=(1e15, 1e15 + 100), depot=(0.0, 1e300)).replace(allow_wait=True)
    with pytest.raises(SolveError, match=rf"{engine}: times up to 1e\+15 s .* range of .*; use the heuristic engine"):
        _solve(inst, "cua", engine)
    h = _solve(inst, "cua", "heuristic")  # floats: the heuristic solves it
    assert h.status is Status.FEASIBLE and validate(inst, h.plan, "cua") == []


def test_huge_window_relaxation_bound():
    from beamroute.solvers.cpsat.relaxation import lower_bound

    inst = _huge(generate("A", 6, 2, seed=3))
    lb = lower_bound(inst, "ca", time_limit=10.0)
    ref = solve_brute(inst, "ca", SolveOptions(), BruteParams())
    assert lb.bound <= ref.objective + 1e-6


def test_clamp_keeps_ordinary_instances_untouched():
    inst = generate("A", 8, 3, seed=0)  # windows [0, 300] s: above the horizon, but ordinary numbers
    assert reachable_horizon(inst) < 300 and clamp_windows(inst) is inst
    edge = _huge(inst, (0.0, CLAMP_FROM), (0.0, CLAMP_FROM))  # up to CLAMP_FROM: left alone
    assert clamp_windows(edge) is edge
    big = _huge(inst)
    c = clamp_windows(big)
    H = reachable_horizon(big)
    assert float(c.windows[:, 1].max()) <= H + 1.0 and float(c.depot_window[1]) < 1e300
    assert np.array_equal(c.windows[:, 0], big.windows[:, 0])


@pytest.mark.slow
@settings(max_examples=examples(25), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 500), n=st.integers(3, 6), k=st.integers(1, 3), wait=st.booleans(), late=st.floats(0.0, 200.0)
)
def test_clamp_keeps_the_optimum(seed, n, k, wait, late):
    """Enumeration on the instance and on its clamped copy (windows opening up to ``late`` s,
    closing at 1e12 s) gives the same optimum: no plan a solver needs lies beyond the horizon."""
    k = min(k, n)
    base = generate("A", n, k, seed=seed)
    rng = np.random.default_rng(seed)
    opens = rng.uniform(0.0, late, n)
    inst = base.replace(windows=np.stack([opens, np.full(n, 1e12)], axis=1), depot_window=[0.0, 1e13], allow_wait=wait)
    scheme = "cua" if wait else "ca"  # brute refuses MP-CA with waiting
    for objective in ("travel_time", "makespan"):
        opts = SolveOptions(objective=objective, check=False)
        a = solve_brute(inst, scheme, opts, BruteParams())
        b = solve_brute(clamp_windows(inst), scheme, opts, BruteParams())
        assert (a.objective is None) == (b.objective is None)
        if a.objective is not None:
            assert b.objective == pytest.approx(a.objective, rel=1e-12, abs=1e-9)


def test_clamp_only_where_earlier_starts_never_cost_more():
    big = _huge(generate("A", 5, 2, seed=1))
    waiting = big.replace(allow_wait=True)
    assert clamp_windows(waiting, "rate_aware") is waiting  # an earlier start could add an overlap
    assert clamp_windows(waiting, "makespan") is not waiting
    assert clamp_windows(big, "rate_aware") is not big  # no waiting: the routes fix the times
