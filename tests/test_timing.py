"""The one forward pass, interval overlap and route reversal (beamroute.timing)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import Plan, generate
from beamroute.timing import overlap, pair_overlaps, reversals, route_times
from conftest import examples, line_instance


def test_route_times_by_hand():
    # nodes at x = 2, 5 m, speed 1 m/s, service 1 s, depot at 0
    inst = line_instance([2.0, 5.0], service=1.0)
    w, e = inst.all_service, inst.all_windows[:, 0]
    times, back = route_times(inst.travel, w, e, 0.0, inst.end, [1, 2], False)
    assert times == [2.0, 6.0] and back == 12.0  # 2; 2 + 1 + 3; 6 + 1 + 5
    assert route_times(inst.travel, w, e, 10.0, inst.end, [], False) == ([], 10.0)
    late = line_instance([2.0, 5.0], window=(8.0, 100.0), allow_wait=True)
    times, back = route_times(late.travel, late.all_service, late.all_windows[:, 0], 0.0, late.end, [1, 2], True)
    assert times == [8.0, 12.0] and back == 18.0  # waits for the window at node 1 only


def test_overlap_is_half_open():
    assert overlap(0.0, 5.0, 5.0, 5.0) == 0.0  # touching: no overlap
    assert overlap(0.0, 5.0, 3.0, 5.0) == 2.0
    assert overlap(0.0, 5.0, 6.0, 1.0) < 0
    ov, lo = pair_overlaps(np.array([np.nan, 0.0, 3.0]), np.array([0.0, 5.0, 5.0]), np.array([1]), np.array([2]))
    assert ov.tolist() == [2.0] and lo.tolist() == [3.0]


def test_reversals_skip_single_node_flips():
    got = list(reversals([[1, 2], [3]]))
    assert got == [[[1, 2], [3]], [[2, 1], [3]]]
    assert len(list(reversals([[1, 2], [3, 4], [5, 6]]))) == 8


@settings(max_examples=examples(40), deadline=None)
@given(n=st.integers(2, 9), k=st.integers(1, 3), seed=st.integers(0, 10_000), wait=st.booleans())
def test_plan_from_routes_is_the_forward_pass(n, k, seed, wait):
    inst = generate("B", n, min(k, n), seed=seed, allow_wait=wait)
    rng = np.random.default_rng(seed)
    perm = (rng.permutation(n) + 1).tolist()
    cuts = sorted(rng.choice(np.arange(1, n), size=inst.robots - 1, replace=False).tolist()) if inst.robots > 1 else []
    routes = [perm[a:b] for a, b in zip([0, *cuts], [*cuts, n])]
    plan = Plan.from_routes(inst, routes)
    for r, s, back in zip(routes, plan.start, plan.returns):
        t, ret = route_times(
            inst.travel, inst.all_service, inst.all_windows[:, 0], float(inst.depot_window[0]), inst.end, r, wait
        )
        assert tuple(t) == s and ret == back
