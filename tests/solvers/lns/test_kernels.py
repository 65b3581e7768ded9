"""The compiled forward pass and overlap are copies of beamroute.timing's: the same floats."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import timing
from beamroute.instance import generate
from beamroute.solvers.lns import kernels as kn
from conftest import examples

_times = st.floats(0.0, 1e4, allow_nan=False, allow_infinity=False)


def _timing(T, w, e, l, e0, l0, wait):
    return kn.Timing(
        T=T,
        w=w,
        e=e,
        l=l,
        e0=float(e0),
        l0=float(l0),
        wait=bool(wait),
        end=len(w) - 1,
        TK=T[None],
        soft=False,
        lw=np.zeros(len(w)),
        ls=l,
        warp=False,
    )


@pytest.mark.slow
@settings(max_examples=examples(200), deadline=None)
@given(n=st.integers(1, 12), seed=st.integers(0, 2**32 - 1), wait=st.booleans(), e0=_times, data=st.data())
def test_eval_route_is_route_times(n, seed, wait, e0, data):
    """Random travel matrices, services, windows and routes (waiting on and off)."""
    rng = np.random.default_rng(seed)
    T = rng.uniform(0.0, 500.0, (n + 2, n + 2)) * rng.integers(0, 2, (n + 2, n + 2))  # zeros too
    w = np.concatenate([[0.0], rng.uniform(0.0, 60.0, n), [0.0]])
    e = np.concatenate([[e0], e0 + rng.uniform(-50.0, 2000.0, n), [e0]])
    l = e + rng.uniform(0.0, 500.0, n + 2)
    route = data.draw(st.permutations(list(range(1, n + 1))))[: data.draw(st.integers(1, n))]
    starts, ret = timing.route_times(T, w, e, e0, n + 1, route, wait)
    out = np.zeros(n + 2)
    k_ret, _, _, _ = kn.eval_route(
        _timing(T, w, e, l, e0, l[0], wait), np.asarray(route, dtype=np.int64), len(route), out
    )
    assert out[: len(route)].tolist() == starts  # bit for bit
    assert k_ret == ret


@settings(max_examples=examples(100), deadline=None)
@given(n=st.integers(1, 12), seed=st.integers(0, 2**32 - 1), data=st.data())
def test_time_warp_only_changes_late_routes_and_never_adds_violation(n, seed, data):
    """Time warp (waiting allowed): a route with no late start is timed bit for bit as the
    validator times it; a late one never starts a node later, and its violation is the sum of
    each node's lateness from the warped start before it — never more than without warp."""
    rng = np.random.default_rng(seed)
    T = rng.uniform(0.0, 300.0, (n + 2, n + 2))
    w = np.concatenate([[0.0], rng.uniform(0.0, 60.0, n), [0.0]])
    e = np.concatenate([[0.0], rng.uniform(0.0, 1500.0, n), [0.0]])
    l = e + rng.uniform(0.0, 400.0, n + 2)
    l[0] = l[-1] = 1e6
    route = data.draw(st.permutations(list(range(1, n + 1))))[: data.draw(st.integers(1, n))]
    r = np.asarray(route, dtype=np.int64)
    plain, warped = np.zeros(n + 2), np.zeros(n + 2)
    ret0, tr0, tw0, _ = kn.eval_route(_timing(T, w, e, l, 0.0, 1e6, True), r, len(r), plain)
    ret1, tr1, tw1, _ = kn.eval_route(_timing(T, w, e, l, 0.0, 1e6, True)._replace(warp=True), r, len(r), warped)
    assert tr1 == tr0 and tw1 <= tw0 + 1e-9 and ret1 <= ret0
    assert all(warped[q] <= plain[q] for q in range(len(r)))
    if tw0 == 0.0:
        assert warped[: len(r)].tolist() == plain[: len(r)].tolist() and ret1 == ret0
    t, prev, expect = 0.0, 0, 0.0
    for q, u in enumerate(route):
        arr = max(t + w[prev] + T[prev, u], e[u])
        expect += max(arr - l[u], 0.0) if arr - l[u] > kn.EPS else 0.0
        t = min(arr, l[u]) if arr - l[u] > kn.EPS else arr
        assert warped[q] == t
        prev = u
    assert tw1 == pytest.approx(expect, abs=1e-9)


@settings(max_examples=examples(50), deadline=None)
@given(seed=st.integers(0, 10_000), wait=st.booleans(), scenario=st.sampled_from(["A", "B"]))
def test_eval_route_is_route_times_on_instances(seed, wait, scenario):
    inst = generate(scenario, 9, 2, seed=seed, allow_wait=wait)
    T, w, win = inst.travel, inst.all_service, inst.all_windows
    e0 = float(inst.depot_window[0])
    route = (np.random.default_rng(seed).permutation(inst.n) + 1).tolist()
    starts, ret = timing.route_times(T, w, win[:, 0], e0, inst.n + 1, route, wait)
    out = np.zeros(inst.n + 2)
    tm = _timing(
        np.ascontiguousarray(T, dtype=np.float64),
        np.ascontiguousarray(w, dtype=np.float64),
        np.ascontiguousarray(win[:, 0], dtype=np.float64),
        np.ascontiguousarray(win[:, 1], dtype=np.float64),
        e0,
        inst.depot_window[1],
        wait,
    )
    k_ret, _, _, _ = kn.eval_route(tm, np.asarray(route, dtype=np.int64), len(route), out)
    assert out[: inst.n].tolist() == starts and k_ret == ret


@settings(max_examples=examples(300), deadline=None)
@given(s1=_times, w1=_times, s2=_times, w2=_times)
def test_overlap_is_timing_overlap(s1, w1, s2, w2):
    o = timing.overlap(s1, w1, s2, w2)
    assert kn.overlap(s1, w1, s2, w2) == (o if o > kn.EPS else 0.0)


def test_touching_intervals_do_not_overlap():
    assert kn.overlap(0.0, 5.0, 5.0, 3.0) == 0.0 == timing.overlap(0.0, 5.0, 5.0, 3.0)
    assert kn.overlap(0.0, 5.0, 4.0, 3.0) == 1.0
