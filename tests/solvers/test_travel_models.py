"""Every engine on every travel model: random asymmetric and non-metric travel
matrices (no closure), closed matrices and lane graphs, against ``brute``; and the pieces that
used to assume Euclidean travel (precheck, bounds, horizon cuts, reversals), checked on small
matrices worked out by hand."""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import floyd_warshall

from beamroute import Plan, Status, generate, solve, validate
from beamroute.feasibility import precheck, subinstance
from beamroute.lanes import LaneGraph
from beamroute.objective import Objective
from beamroute.plan import TIME_TOL
from beamroute.solvers import available_engines
from beamroute.solvers.bounds import makespan_lower_bound, quick_lower_bound, travel_lower_bound
from beamroute.solvers.cpsat.horizon import _one_route_too_long
from beamroute.solvers.cpsat.repair import _by_travel, _Checker, _two_opts
from beamroute.solvers.cpsat.scaling import _prepare
from beamroute.travel import GraphTravel, MatrixTravel
from conftest import examples

EXACT = [e for e in ("brute", "milp", "cpsat") if e in available_engines()]
HEURISTIC = "heuristic" in available_engines()
FAST = settings(max_examples=examples(10), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def random_matrix(rng, n, closure_free=True):
    """An asymmetric ``(n + 1)²`` matrix of seconds with some long direct legs (a detour is then
    faster: not metric) and some zero legs."""
    M = rng.uniform(1.0, 45.0, (n + 1, n + 1))
    long = rng.random((n + 1, n + 1)) < 0.3
    M = np.where(long, M * rng.uniform(2.0, 5.0, M.shape), M)
    M = np.where(rng.random(M.shape) < 0.05, 0.0, M)
    np.fill_diagonal(M, 0.0)
    return np.round(M, 3)


@st.composite
def matrix_instances(draw, n_max=6):
    n = draw(st.integers(2, n_max))
    k = draw(st.integers(1, min(2, n)))
    seed = draw(st.integers(0, 100_000))
    rng = np.random.default_rng(seed)
    closure = draw(st.sampled_from(["none", "none", "shortest_path"]))
    inst = generate(draw(st.sampled_from("AB")), n, k, seed=seed).replace(
        travel_model=MatrixTravel(random_matrix(rng, n), closure),
        depot_window=[0.0, float(draw(st.sampled_from([120.0, 200.0, 300.0])))],
    )
    if draw(st.booleans()):
        lo = rng.uniform(0, 60, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(10, 120, n)], 1))
    return inst.replace(allow_wait=draw(st.booleans()))


def opt(inst, scheme, engine, objective="travel_time"):
    """The engine's optimum (``None``: infeasible); brute, the reference, without the precheck
    (which the others share), so that a wrong precheck shows."""
    r = solve(inst, scheme, engine, seed=0, objective=objective, check=engine != "brute")
    assert r.status in (Status.OPTIMAL, Status.INFEASIBLE), (engine, r.status, r.message)
    if r.plan is not None:
        assert validate(inst, r.plan, scheme) == []
    return r.objective if r.status is Status.OPTIMAL else None


def engines_for(inst, scheme):
    return [e for e in EXACT if not (e == "brute" and inst.allow_wait and scheme == "ca")]


def test_the_random_matrices_really_are_asymmetric_and_not_metric():
    rng = np.random.default_rng(1)
    inst = generate("A", 6, 2, seed=1).replace(travel_model=MatrixTravel(random_matrix(rng, 6), "none"))
    assert not inst.symmetric and not inst.metric
    assert np.all(inst.shortest_travel() <= inst.travel) and np.any(inst.shortest_travel() < inst.travel)


@pytest.mark.slow
@FAST
@given(inst=matrix_instances())
def test_exact_engines_agree_with_brute_on_matrices(inst):
    for scheme in ("cua", "ca"):
        names = engines_for(inst, scheme)
        values = {e: opt(inst, scheme, e) for e in names}
        ref = values[names[0]]
        for v in values.values():
            assert (v is None) == (ref is None), values
            if v is not None:
                assert v == pytest.approx(ref, rel=1e-6, abs=1e-6), values
        bound = quick_lower_bound(inst)
        if ref is not None and bound is not None:
            assert bound.bound <= ref + 1e-6
        if ref is not None:
            assert precheck(inst) == []


@pytest.mark.slow
@FAST
@given(inst=matrix_instances(n_max=5))
def test_makespan_optimum_matches_brute_and_the_bound_holds(inst):
    if inst.allow_wait:
        inst = inst.replace(allow_wait=False)
    ref = opt(inst, "cua", "brute", "makespan")
    for e in EXACT[1:]:
        v = opt(inst, "cua", e, "makespan")
        assert (v is None) == (ref is None)
        if v is not None:
            assert v == pytest.approx(ref, rel=1e-6, abs=1e-6)
    if ref is not None:
        assert quick_lower_bound(inst, "makespan").bound <= ref + 1e-6
        assert makespan_lower_bound(inst, travel_lower_bound(inst)) <= ref + 1e-6


@pytest.mark.slow
@pytest.mark.skipif(not HEURISTIC, reason="heuristic engine not installed")
@FAST
@given(inst=matrix_instances())
def test_heuristic_plans_are_valid_and_never_below_the_optimum(inst):
    for scheme in ("cua", "ca"):
        ref = opt(inst, scheme, engines_for(inst, scheme)[-1])
        r = solve(inst, scheme, "heuristic", seed=0, time_limit=2.0, params={"iterations": 500})
        if r.plan is None:
            continue
        assert validate(inst, r.plan, scheme) == []
        assert ref is not None and r.objective >= ref - 1e-6
        if r.bound is not None:
            assert r.bound <= ref + 1e-6


# ------------------------------------------------------------------ by hand
def detour_instance(window_1=(0.0, 50.0), robots=1):
    """Node 1 is 100 s straight from the depot but 1 s + 5 s service + 1 s via node 2."""
    M = np.array([[0, 100, 1], [100, 0, 1], [1, 1, 0]], float)
    inst = generate("A", 2, robots, seed=0)
    return inst.replace(travel_model=MatrixTravel(M, "none"), windows=np.array([window_1, [0.0, 300.0]]))


def test_precheck_and_bounds_see_the_detour():
    inst = detour_instance()
    assert inst.shortest_travel()[0, 1] == 2.0 and inst.travel[0, 1] == 100.0
    assert precheck(inst) == []  # node 1 is reachable by 7 s (via 2), its window closes at 50 s
    r = solve(inst, "cua", "brute")
    assert r.status is Status.OPTIMAL and r.plan.routes == ((2, 1),)
    assert r.objective == pytest.approx(1 + 1 + 100)
    for e in EXACT:
        assert solve(inst, "ca", e).objective == pytest.approx(102.0)
    lb = quick_lower_bound(inst, "makespan").bound
    assert lb <= r.plan.makespan() + 1e-9
    # the closed matrix: the robot drives 0 → 2 → 1 without serving 2 in between
    closed = inst.replace(travel_model=MatrixTravel(inst.travel_model.matrix, "shortest_path"))
    assert closed.travel[0, 1] == 2.0 and closed.travel[1, 3] == 2.0 and closed.metric


def test_precheck_still_finds_what_no_detour_can_reach():
    inst = detour_instance(window_1=(0.0, 1.5))  # even via node 2 the robot needs 2 s
    causes = precheck(inst)
    assert [c.kind for c in causes] == ["unreachable"] and causes[0].nodes == (1,)
    assert all(solve(inst, "cua", e).status is Status.INFEASIBLE for e in EXACT)


def test_horizon_cut_is_not_fooled_by_a_detour_through_another_node():
    """S = {1, 2}: 0 → 1 → 2 → 0 straight takes 100 s of travel, but 0 → 1 → 3 → 2 → 0 only
    4 s plus 15 s of service; a route serving S fits a 30 s horizon, so no cut may be proven."""
    M = np.full((4, 4), 1.0)
    M[1, 2] = M[2, 1] = 98.0
    np.fill_diagonal(M, 0.0)
    inst = generate("A", 3, 1, seed=0).replace(travel_model=MatrixTravel(M, "none"), depot_window=[0.0, 30.0])
    S = frozenset({1, 2})
    assert _one_route_too_long(inst, _prepare(inst, "cua"), S, 5.0, 0.0) is None
    ok = Plan.from_routes(inst, [[1, 3, 2]])
    assert ok.returns[0] <= 30.0 + TIME_TOL and validate(inst, ok, "cua") == []
    # a truly too-long set is still proven: with a 10 s horizon nothing fits
    short = inst.replace(depot_window=[0.0, 10.0])
    assert _one_route_too_long(short, _prepare(short, "cua"), S, 5.0, 0.0) is True


def test_cpsat_with_horizon_cuts_on_a_non_metric_matrix_agrees_with_brute():
    """Two robots, a horizon that a one-route routing optimum breaks, long direct legs."""
    rng = np.random.default_rng(7)
    n = 6
    M = random_matrix(rng, n)
    inst = generate("B", n, 2, seed=7).replace(travel_model=MatrixTravel(M, "none"), depot_window=[0.0, 110.0])
    for scheme in ("cua", "ca"):
        ref = opt(inst, scheme, "brute")
        assert opt(inst, scheme, "cpsat") == pytest.approx(ref, abs=1e-6) if ref is not None else True
        assert (opt(inst, scheme, "cpsat") is None) == (ref is None)


def test_reversal_helpers_compare_asymmetric_routes_by_their_travel():
    M = np.array([[0, 1, 9, 9], [9, 0, 1, 9], [9, 9, 0, 1], [1, 9, 9, 0]], float)  # a one-way ring
    inst = generate("A", 3, 1, seed=0).replace(travel_model=MatrixTravel(M, "none"))
    chk = _Checker(inst, "cua")
    assert not chk.symmetric
    order = _by_travel(chk, [[[3, 2, 1]], [[1, 2, 3]]])
    assert order[0] == [[1, 2, 3]] and chk.travel(order[0]) == 4.0
    # reversing r[0:3] of [3, 2, 1] gives [1, 2, 3]: the delta is exact, 4 − 36
    moves = _two_opts(inst.travel, inst.end, [[3, 2, 1]], symmetric=False)
    best = min(moves)
    assert best[1:] == (0, 0, 3) and best[0] == pytest.approx(4.0 - chk.travel([[3, 2, 1]]))
    for delta, _k, i, j in moves:
        new = [[3, 2, 1]]
        new[0][i:j] = new[0][i:j][::-1]
        assert delta == pytest.approx(chk.travel(new) - chk.travel([[3, 2, 1]]))


# ------------------------------------------------------------------ lane graphs
def ring_floor(one_way=True):
    """A 4 × 3 grid of 10 m aisles; lanes one way round the outer ring and both ways inside."""
    xs, ys = np.meshgrid(np.arange(4) * 10.0, np.arange(3) * 10.0)
    xy = np.stack([xs.ravel(), ys.ravel()], 1)
    idx = np.arange(12).reshape(3, 4)
    lanes = []
    for r in range(3):  # bottom row eastwards, top row westwards, the middle both ways
        for c in range(3):
            east, west = (idx[r, c], idx[r, c + 1]), (idx[r, c + 1], idx[r, c])
            lanes += [east, west] if not one_way or r == 1 else [west if r == 2 else east]
    for c in range(4):  # left column southwards, right column northwards, inner ones both ways
        for r in range(2):
            north, south = (idx[r, c], idx[r + 1, c]), (idx[r + 1, c], idx[r, c])
            lanes += [north, south] if not one_way or c in (1, 2) else [south if c == 0 else north]
    lanes = np.array(lanes)
    limit = np.where(np.arange(len(lanes)) % 3 == 0, 1.0, np.inf)
    return LaneGraph(xy, lanes, limit)


@pytest.mark.slow
@FAST
@given(seed=st.integers(0, 10_000), k=st.integers(1, 2), wait=st.booleans())
def test_engines_agree_on_a_one_way_lane_graph(seed, k, wait):
    g = ring_floor()
    rng = np.random.default_rng(seed)
    verts = rng.choice(np.arange(1, 12), size=5, replace=False)
    model = GraphTravel(g, verts, 0)
    inst = generate("A", 5, k, seed=seed)
    inst = inst.replace(
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), int),
        xy=g.xy[verts],
        depot_xy=g.xy[0],
        travel_model=model,
        speed=2.0,
        allow_wait=wait,
        depot_window=[0.0, 200.0],
    )
    T = inst.travel
    # a route's travel time is the shortest-path time recomputed independently (Floyd–Warshall)
    dense = np.full((12, 12), np.inf)
    for (u, v), s in zip(g.lanes, g.speed_limit):
        dense[u, v] = np.hypot(*(g.xy[v] - g.xy[u])) / min(2.0, s)
    np.fill_diagonal(dense, 0)
    sp = floyd_warshall(dense)
    allv = model.vertices
    np.testing.assert_allclose(T, sp[np.ix_(allv, allv)], rtol=1e-12)
    assert inst.metric
    for scheme in ("cua", "ca"):
        names = engines_for(inst, scheme)
        vals = [opt(inst, scheme, e) for e in names]
        assert all((v is None) == (vals[0] is None) for v in vals)
        if vals[0] is not None:
            assert all(v == pytest.approx(vals[0], abs=1e-6) for v in vals)


def test_two_way_lanes_count_as_symmetric_one_way_lanes_do_not():
    verts = np.array([5, 6, 10, 3])
    for one_way in (True, False):
        ring = ring_floor(one_way)
        g = LaneGraph(ring.xy, ring.lanes, np.full(ring.n_lanes, np.inf))  # the same limit both ways
        inst = generate("A", 4, 1, seed=0).replace(
            network=None,
            conflict_spec={},
            conflicts=np.zeros((0, 2), int),
            xy=g.xy[verts],
            depot_xy=g.xy[0],
            travel_model=GraphTravel(g, verts, 0),
        )
        assert inst.symmetric is not one_way and inst.metric


def test_subinstance_keeps_the_travel_model():
    inst = detour_instance()
    sub = subinstance(inst, [2])
    assert isinstance(sub.travel_model, MatrixTravel)
    np.testing.assert_array_equal(sub.travel, inst.travel[np.ix_([0, 2, 3], [0, 2, 3])])
    g = ring_floor()
    model = GraphTravel(g, np.array([3, 5, 7]), 0)
    ginst = generate("A", 3, 1, seed=0).replace(
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), int),
        xy=g.xy[[3, 5, 7]],
        depot_xy=g.xy[0],
        travel_model=model,
    )
    gsub = subinstance(ginst, [1, 3])
    assert gsub.travel_model.node_vertex.tolist() == [3, 7]
    np.testing.assert_allclose(gsub.travel, ginst.travel[np.ix_([0, 1, 3, 4], [0, 1, 3, 4])])


def test_every_plan_of_brute_costs_what_the_matrix_says():
    inst = detour_instance(robots=1)
    for perm in itertools.permutations([1, 2]):
        plan = Plan.from_routes(inst, [list(perm)])
        legs = [0, *perm, 3]
        assert Objective().value(inst, plan) == pytest.approx(sum(inst.travel[a, b] for a, b in zip(legs, legs[1:])))
