"""The LNS moves on a SearchState: exact pruned insertion, the route local search and the kick,
the time index (same overlaps, same search)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.instance import generate
from beamroute.network import hex_grid
from beamroute.objective import Objective
from beamroute.solvers import solve
from beamroute.solvers.lns import kernels as kn
from beamroute.solvers.lns.construction import construct, construct_spread
from beamroute.solvers.lns.kernels.local_search import _ls_budget
from beamroute.solvers.lns.operators import _alone_costs, bridge, recreate, route_ls, ruin
from beamroute.solvers.lns.params import LNSParams
from beamroute.solvers.lns.state import SearchState
from conftest import check_cheapest_insertion, examples, line_instance


def _sinr(n, robots, seed, horizon, depot=None, wait=False):
    """Scenario B on the 7-cell hex grid with ``sinr`` conflicts (dense: the insertion's bounds and
    time index have work), windows within ``(0, horizon)``, the depot open ``(0, depot)`` (default
    the horizon), s."""
    return generate(
        "B",
        n,
        robots,
        seed=seed,
        network=hex_grid(1),
        conflicts="sinr",
        window_s=(0, horizon),
        depot_window_s=(0, horizon if depot is None else depot),
        allow_wait=wait,
    )


def _state(inst, scheme="ca", objective="travel_time", seed=0, **params):
    return SearchState(inst, scheme, Objective(objective), LNSParams(**params), np.random.default_rng(seed))


@pytest.mark.parametrize("wait", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pruned_insertion_finds_the_cheapest_position(seed, wait):
    # the cascade bound (per route and position) must never prune the best position: compare
    # with brute force over every position, on a dense (sinr) instance whose current solution
    # collides and breaks windows, so that the bound has penalties to account for; with
    # waiting the late starts are time-warped (the cascade and the route timing must agree)
    inst = _sinr(40, 4, seed, 150, depot=200, wait=wait)
    S = _state(inst, seed=seed)
    construct_spread(S, check_time=False)
    S.blink = S.noise = 0.0
    S.max_eval = 10_000
    rng = np.random.default_rng(seed)
    for v in rng.choice(np.arange(1, 41), size=6, replace=False).tolist():
        # penalties present once v is out: the bound is not trivial
        check_cheapest_insertion(S, v, lambda S, base: base > S.components()[0])


@settings(max_examples=examples(30), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(4, 40),
    robots=st.integers(1, 4),
    seed=st.integers(0, 10_000),
    conflicts=st.sampled_from(["beam_pairs", "sinr"]),
    allow_wait=st.booleans(),
    objective=st.sampled_from(["travel_time", "makespan"]),
)
def test_route_local_search_and_kick_keep_the_route_and_never_raise_the_cost(
    n, robots, seed, conflicts, allow_wait, objective
):
    # or-opt / 2-opt inside a route: a permutation of the same nodes, and the exact penalised
    # cost (timing, windows, overlaps with the other robots) never goes up
    robots = min(robots, n)
    inst = generate(
        "B",
        n,
        robots,
        seed=seed,
        network=hex_grid(1),
        conflicts=conflicts,
        allow_wait=allow_wait,
        window_s=(0, 400),
        depot_window_s=(0, 400),
    )
    S = _state(inst, objective=objective, seed=seed)
    construct_spread(S, check_time=False)
    rng = np.random.default_rng(seed)
    for k in range(robots):  # scramble the routes so that there is something to improve
        S.set_route(k, rng.permutation(S.route(k)).tolist())
    S.ov = S.total_overlap()
    for k in range(robots):
        before_nodes = sorted(S.route(k))
        before = S.penalised(S.components())
        route_ls(S, k, 10 * n, 100 * n)
        assert sorted(S.route(k)) == before_nodes
        assert S.penalised(S.components()) <= before + 1e-9
    S.touched = set()
    if bridge(S):  # a kick changes one route of >= 8 nodes and keeps every node once
        (k,) = S.touched
        assert sorted(v for kk in range(robots) for v in S.route(kk)) == list(range(1, n + 1))


def test_route_local_search_untangles_a_line():
    # nodes on a ray from the depot, visited out of order: the best route goes out and back,
    # 2 × the farthest node's distance; or-opt / 2-opt must reach it from any order
    inst = line_instance([10.0, 20.0, 30.0, 40.0, 50.0, 60.0], service=5.0, window=(0.0, 1e4), depot_window=(0.0, 1e4))
    S = _state(inst, scheme="cua")
    S.set_route(0, [4, 1, 6, 2, 5, 3])
    route_ls(S, 0, 100, 1000)
    assert S.rtravel[0] == pytest.approx(2 * 60.0)


@settings(max_examples=examples(25), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(50, 90), robots=st.integers(2, 6), seed=st.integers(0, 10_000), wait=st.booleans())
def test_time_index_overlaps_equal_the_conflict_lists(n, robots, seed, wait):
    """The insertions' time index (node_cross_t) gives the same overlap as the CSR scan
    (node_cross) for any node, time and robot, on states the search actually visits."""
    inst = _sinr(n, robots, seed, 900, wait=wait)
    S = _state(inst, seed=seed)
    rng = np.random.default_rng(seed)
    construct(S)
    for _ in range(3):
        recreate(S, ruin(S, 5))
    assert S.cm is not None  # sinr: dense enough for the index
    S.unassign(S.route(0)[:2])  # unassigned nodes must be ignored by both
    S.prob = S.prob._replace(degree=np.inf)  # force the index on for the comparison
    S.kern = kn.Kernels(S.prob, S.st)
    used, nts = S.time_index()
    assert used and nts == int((S.rob[1 : n + 1] >= 0).sum())
    mk = S.makespan()
    for _ in range(60):
        u = int(rng.integers(1, n + 1))
        t = float(rng.uniform(0, mk))
        k = int(rng.integers(0, robots))
        a = kn.node_cross(u, t, k, S.tstart, S.rob, S.w, S.cptr, S.cidx)
        b = kn.node_cross_t(u, t, k, S.rob, S.w, S.st.ts, S.st.tn, nts, S.wmax, S.cm)
        assert b == pytest.approx(a, abs=1e-9)


def _numpy_time_index(S):
    """The time index as numpy computed it before it moved into the insertion kernel."""
    if S.cm is None:
        return False, 0, None, None
    idx = np.flatnonzero(S.rob[1 : S.n + 1] >= 0) + 1
    nts = len(idx)
    if nts < 2:
        return False, nts, None, None
    starts = S.tstart[idx]
    span = float(starts.max() - starts.min()) + S.wmax
    if nts * (S.wmax + S.prob.wmean) / span >= 0.5 * S.prob.degree:
        return False, nts, None, None
    order = np.argsort(starts, kind="stable")
    return True, nts, starts[order], idx[order]


@settings(max_examples=examples(15), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(30, 90),
    robots=st.integers(2, 6),
    seed=st.integers(0, 10_000),
    wait=st.booleans(),
    force=st.booleans(),
)
def test_time_index_kernel_is_the_numpy_index(n, robots, seed, wait, force):
    """The compiled time index decides and sorts exactly as the numpy one did, on the states a
    search visits (equal starts of different nodes keep node order)."""
    inst = _sinr(n, robots, seed, 900, wait=wait)
    S = _state(inst, seed=seed)
    if force:
        S.prob = S.prob._replace(degree=np.inf)
        S.kern = kn.Kernels(S.prob, S.st)
    construct(S)
    for _ in range(4):
        recreate(S, ruin(S, 6))
        used, nts = S.time_index()
        ref = _numpy_time_index(S)
        assert (used, nts) == ref[:2]
        if used:
            assert S.st.ts[:nts].tolist() == ref[2].tolist() and S.st.tn[:nts].tolist() == ref[3].tolist()


@pytest.mark.parametrize("objective", ["travel_time", "makespan"])
@pytest.mark.parametrize("wait", [False, True])
def test_alone_costs_are_the_python_loop(objective, wait):
    """The compiled alone costs of an emptied route: the floats the Python loop over
    eval_route / node_cross computed, bit for bit."""
    inst = _sinr(40, 5, 4, 600, depot=700, wait=wait)
    S = _state(inst, objective=objective, seed=4)
    construct(S)
    for _ in range(3):
        recreate(S, ruin(S, 6))
    k = int(np.argmin(S.rlen))
    pool = S.route(k)
    S.unassign(pool)
    S.set_route(k, [])
    pool += S.route((k + 1) % S.K)[:3]
    mk = S.makespan()
    expected = []
    for v in pool:
        S.R[k, 0] = v
        ret, travel, tw, _ = kn.eval_route(S.prob.tm, S.R[k], 1, S.st.buf)
        cost = S.a * travel + S.alpha * tw
        cost += S.beta * kn.node_cross(v, S.st.buf[0], k, S.tstart, S.rob, S.w, S.cptr, S.cidx)
        if S.b > 0 and ret > mk:
            cost += S.b * (ret - mk)
        expected.append((cost, v))
    assert _alone_costs(S, k, pool) == sorted(expected)


@pytest.mark.parametrize("work", [2e6, 3e3, 1.0])
def test_route_ls_budget_is_the_numpy_budget(work):
    """The route local search's overlap horizon and evaluation cap, now computed in the kernel:
    what numpy computed before, on the routes of visited states."""
    inst = _sinr(50, 4, 7, 900)
    S = _state(inst, seed=7)
    construct(S)
    for _ in range(3):
        recreate(S, ruin(S, 6))
        for k in range(S.K):
            m = int(S.rlen[k])
            busy_until, per_eval = -np.inf, m
            others = (S.rob >= 0) & (S.rob != k)
            if others.any():
                busy_until = float((S.tstart[others] + S.w[others]).max())
                mine = S.R[k, :m]
                hot = mine[S.tstart[mine] < busy_until]
                per_eval += int((S.cptr[hot + 1] - S.cptr[hot]).sum())
            for max_evals in (1, 50, 10**6):
                expected = (busy_until, max(1, min(max_evals, int(work / per_eval))))
                got = _ls_budget(S.R, k, m, S.rob, S.tstart, S.w, S.cptr, True, max_evals, work, False, S.cptr)
                assert got == expected


def test_time_index_search_is_the_same_search():
    """With and without the time index the search makes the same moves (fixed iterations)."""
    inst = _sinr(60, 4, 5, 1800)
    with_index = solve(inst, "ca", "heuristic", params={"iterations": 150}, seed=2)
    without = solve(inst, "ca", "heuristic", params={"iterations": 150, "time_index_max_n": 0}, seed=2)
    assert with_index.plan.routes == without.plan.routes
    assert with_index.objective == pytest.approx(without.objective, abs=1e-9)
