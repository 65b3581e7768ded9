"""Properties over random small instances, for every engine installed (hypothesis, bounded)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Plan, Status, generate, solve, validate
from beamroute.evaluate import evaluate
from beamroute.solvers import available_engines
from conftest import examples

EXACT = [e for e in ("brute", "milp", "cpsat") if e in available_engines()]
HEURISTIC = "heuristic" in available_engines()
FAST = settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def instances(draw, n_max=6):
    n = draw(st.integers(3, n_max))
    k = draw(st.integers(1, min(3, n)))
    seed = draw(st.integers(0, 100_000))
    inst = generate(draw(st.sampled_from("AB")), n, k, seed=seed)
    if draw(st.booleans()):
        rng = np.random.default_rng(seed)
        lo = rng.uniform(0, 15, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(4, 60, n)], 1))
    return inst


def opt(inst, scheme, engine):
    r = solve(inst, scheme, engine, seed=0)
    assert r.status in (Status.OPTIMAL, Status.INFEASIBLE), (engine, r)
    if r.plan is not None:
        assert validate(inst, r.plan, scheme) == []
    return r.objective if r.status is Status.OPTIMAL else None


@pytest.mark.slow
@FAST
@given(inst=instances())
def test_exact_engines_agree_and_ca_not_below_cua(inst):
    for scheme in ("cua", "ca"):
        values = {e: opt(inst, scheme, e) for e in EXACT}
        ref = values[EXACT[0]]
        for v in values.values():
            assert (v is None) == (ref is None), values
            if v is not None:
                assert v == pytest.approx(ref, rel=1e-6, abs=1e-6), values
    cua, ca = opt(inst, "cua", EXACT[-1]), opt(inst, "ca", EXACT[-1])
    if ca is not None:
        assert cua is not None and ca >= cua - 1e-6


@FAST
@given(inst=instances(), data=st.data())
def test_widening_a_window_or_dropping_a_pair_never_raises_the_optimum(inst, data):
    engine = EXACT[-1]
    base = opt(inst, "ca", engine)
    k = data.draw(st.integers(0, inst.n - 1))
    w = inst.windows.copy()
    w[k] = [min(w[k, 0], 0.0), max(w[k, 1], inst.horizon)]
    wider = opt(inst.replace(windows=w), "ca", engine)
    if base is not None:
        assert wider is not None and wider <= base + 1e-6
    if len(inst.conflicts):
        p = data.draw(st.integers(0, len(inst.conflicts) - 1))
        pairs = np.delete(inst.conflicts, p, axis=0)
        fewer = opt(inst.replace(conflict_spec={}, conflicts=pairs), "ca", engine)
        if base is not None:
            assert fewer is not None and fewer <= base + 1e-6


@FAST
@given(inst=instances(), perm_seed=st.integers(0, 1000))
def test_relabelling_nodes_and_robots_changes_nothing(inst, perm_seed):
    engine = EXACT[-1]
    rng = np.random.default_rng(perm_seed)
    perm = rng.permutation(inst.n)  # new node k+1 is old node perm[k]+1
    old_to_new = np.empty(inst.n + 1, int)
    old_to_new[perm + 1] = np.arange(1, inst.n + 1)
    pairs = np.sort(old_to_new[inst.conflicts], axis=1) if len(inst.conflicts) else inst.conflicts
    relabelled = inst.replace(
        xy=inst.xy[perm], service=inst.service[perm], windows=inst.windows[perm], conflict_spec={}, conflicts=pairs
    )
    for scheme in ("cua", "ca"):
        a, b = opt(inst, scheme, engine), opt(relabelled, scheme, engine)
        assert (a is None) == (b is None)
        if a is not None:
            assert a == pytest.approx(b, rel=1e-6, abs=1e-6)
    r = solve(inst, "ca", engine)
    if r.plan is not None:
        order = rng.permutation(inst.robots)
        swapped = Plan(
            tuple(r.plan.routes[i] for i in order),
            tuple(r.plan.start[i] for i in order),
            tuple(r.plan.returns[i] for i in order),
        )
        assert validate(inst, swapped, "ca") == []
        assert swapped.travel_time(inst) == pytest.approx(r.plan.travel_time(inst))
        np.testing.assert_allclose(evaluate(inst, swapped, seed=3).rate_bps, evaluate(inst, r.plan, seed=3).rate_bps)


@pytest.mark.slow
@pytest.mark.skipif(not HEURISTIC, reason="heuristic engine not installed")
@FAST
@given(inst=instances())
def test_heuristic_never_below_a_proven_optimum(inst):
    for scheme in ("cua", "ca"):
        best = opt(inst, scheme, EXACT[-1])
        h = solve(inst, scheme, "heuristic", seed=1, params={"iterations": 200})
        assert h.status is not Status.ERROR
        if h.plan is not None:
            assert validate(inst, h.plan, scheme) == []
            assert best is not None and h.objective >= best - 1e-6
            if h.status is Status.OPTIMAL:  # claimed through its own bound: must be the optimum
                assert h.objective == pytest.approx(best, rel=1e-6, abs=1e-6)


@pytest.mark.slow
@FAST
@given(inst=instances())
def test_same_seed_same_plan_and_rates(inst):
    for engine in EXACT[1:] + (["heuristic"] if HEURISTIC else []):
        kw = {"iterations": 100} if engine == "heuristic" else None
        a = solve(inst, "ca", engine, seed=5, params=kw)
        b = solve(inst, "ca", engine, seed=5, params=kw)
        assert a.status == b.status
        if a.plan is not None:
            assert a.plan.routes == b.plan.routes and a.plan.start == b.plan.start
            np.testing.assert_array_equal(
                evaluate(inst, a.plan, seed=9).rate_bps, evaluate(inst, b.plan, seed=9).rate_bps
            )
