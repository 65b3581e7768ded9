"""The ruin-and-recreate heuristic (issue 5): validity, optimality cross-checks, determinism, scale."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.instance import generate
from beamroute.network import hex_grid
from beamroute.plan import collisions, validate
from beamroute.solvers import solve
from beamroute.solvers.heuristic import solve_heuristic
from beamroute.solvers.result import OPTIMAL_GAP, Status


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    scenario=st.sampled_from(["A", "B"]),
    n=st.integers(2, 9),
    robots=st.integers(1, 3),
    seed=st.integers(0, 10_000),
    conflicts=st.sampled_from(["beam_pairs", "main_lobe", "sinr"]),
    allow_wait=st.booleans(),
    scheme=st.sampled_from(["ca", "cua"]),
    objective=st.sampled_from(["travel_time", "makespan", "weighted"]),
)
def test_every_plan_validates(scenario, n, robots, seed, conflicts, allow_wait, scheme, objective):
    robots = min(robots, n)
    inst = generate(scenario, n, robots, seed=seed, conflicts=conflicts, allow_wait=allow_wait)
    if allow_wait:  # random windows so that waiting matters
        rng = np.random.default_rng(seed)
        lo = rng.uniform(0, 60, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(20, 240, n)], axis=1))
    res = solve_heuristic(inst, scheme=scheme, iterations=30, seed=seed, objective=objective, weights=(1.0, 0.5))
    assert res.status in (Status.FEASIBLE, Status.OPTIMAL, Status.TIME_LIMIT_NO_SOLUTION)
    if res.status is Status.OPTIMAL:  # only when its own lower bound meets the plan
        assert res.gap <= OPTIMAL_GAP
    if res.status is not Status.TIME_LIMIT_NO_SOLUTION:
        assert validate(inst, res.plan, scheme) == []
        assert all(len(r) >= 1 for r in res.plan.routes)  # paper p1
        if scheme == "ca":
            assert collisions(inst, res.plan) == []
        travel, mk = res.plan.travel_time(inst), res.plan.makespan()
        want = {"travel_time": travel, "makespan": mk, "weighted": travel + 0.5 * mk}[objective]
        assert res.objective == pytest.approx(want)
    else:
        assert res.plan is None and res.objective is None


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("scheme", ["ca", "cua"])
def test_never_below_brute_optimum_and_finds_it(seed, scheme):
    inst = generate("A", 6, 2, seed=seed, conflicts="main_lobe")
    opt = solve(inst, scheme, "brute")
    res = solve(inst, scheme, "heuristic", iterations=300, seed=seed)
    if opt.status is Status.INFEASIBLE:
        assert res.status is Status.TIME_LIMIT_NO_SOLUTION
        return
    assert res.is_feasible
    assert res.objective >= opt.objective - 1e-6
    assert res.objective == pytest.approx(opt.objective, abs=1e-6)  # tiny instance: finds the optimum


@pytest.mark.parametrize("scheme", ["ca", "cua"])
def test_never_below_milp_optimum(scheme):
    inst = generate("A", 8, 3, seed=5)
    opt = solve(inst, scheme, "milp", time_limit=60)
    res = solve(inst, scheme, "heuristic", iterations=300, seed=0)
    assert opt.status is Status.OPTIMAL and res.is_feasible
    assert res.objective >= opt.objective - 1e-6


def test_deterministic_with_seed_and_iterations():
    inst = generate("B", 25, 3, seed=7, network=hex_grid(1), conflicts="sinr",
                    window_s=(0, 600), depot_window_s=(0, 600))
    a = solve_heuristic(inst, scheme="ca", iterations=150, seed=11)
    b = solve_heuristic(inst, scheme="ca", iterations=150, seed=11)
    assert a.is_feasible
    assert a.plan.routes == b.plan.routes and a.plan.start == b.plan.start
    assert a.stats["iterations"] == 150


def test_cli_iterations_deterministic(tmp_path, capsys):
    """``beamroute solve --solver heuristic --iterations N --seed S`` writes the same plan twice
    (the issue's determinism check, through the CLI); another seed is a different run."""
    import json

    from beamroute.cli import main
    from beamroute.solvers.heuristic import DEFAULT_ITERATIONS

    inst_f = tmp_path / "inst.json"
    generate("B", 40, 4, seed=3, network=hex_grid(1), conflicts="sinr",
             window_s=(0, 900), depot_window_s=(0, 900)).to_json(inst_f)
    runs = {}
    for tag, seed in (("a", "5"), ("b", "5"), ("c", "6")):
        out = tmp_path / f"{tag}.json"
        assert main(["solve", str(inst_f), "--solver", "heuristic", "--iterations", "120", "--seed", seed,
                     "--json", str(out)]) == 0
        assert "best of 120 ruin-and-recreate iterations" in capsys.readouterr().out
        runs[tag] = json.loads(out.read_text())
        assert main(["validate", str(out)]) == 0
    assert runs["a"]["routes"] == runs["b"]["routes"] and runs["a"]["objective_s"] == runs["b"]["objective_s"]
    assert runs["a"]["routes"] != runs["c"]["routes"]
    capsys.readouterr()
    assert main(["solve", "--help"]) == 0
    assert f"{DEFAULT_ITERATIONS}" in capsys.readouterr().out  # the help names the real default
    for bad in (["--solver", "cpsat", "--iterations", "5"], ["--solver", "heuristic", "--iterations", "-1"],
                ["--solver", "heuristic", "--iterations", "many"]):
        assert main(["solve", str(inst_f), *bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and "--iterations" in err and err.count("\n") == 1 and "Traceback" not in err


def test_ca_plans_have_no_collisions_where_cua_collides():
    inst = generate("A", 14, 3, seed=3)
    cua = solve(inst, "cua", "heuristic", iterations=400, seed=0)
    ca = solve(inst, "ca", "heuristic", iterations=400, seed=0)
    assert ca.is_feasible and collisions(inst, ca.plan) == []
    assert ca.objective >= 0 and cua.objective >= 0


@pytest.mark.parametrize("conflicts", ["beam_pairs", "sinr"])
def test_200_nodes_collision_free(conflicts):
    inst = generate("B", 200, 10, seed=0, network=hex_grid(1), conflicts=conflicts,
                    window_s=(0, 3600), depot_window_s=(0, 3600))
    res = solve(inst, "ca", "heuristic", time_limit=4, seed=0)
    assert res.is_feasible
    assert collisions(inst, res.plan) == []
    assert res.stats["first_feasible_s"] is not None and res.stats["first_feasible_s"] < 4
    assert res.runtime < 8


def test_no_solution_status_when_infeasible():
    # windows close before any robot can arrive: no plan exists, none may be returned
    inst = generate("B", 6, 2, seed=1, network=hex_grid(1), window_s=(0, 0.5), depot_window_s=(0, 300))
    res = solve_heuristic(inst, scheme="cua", iterations=20, seed=0)
    assert res.status is Status.TIME_LIMIT_NO_SOLUTION and res.plan is None
    assert solve(inst, "cua", "heuristic", iterations=20).plan is None  # whatever solve()'s prechecks say


def test_time_limit_is_honoured():
    inst = generate("B", 120, 6, seed=2, network=hex_grid(1), window_s=(0, 3600), depot_window_s=(0, 3600))
    res = solve_heuristic(inst, scheme="ca", time_limit=0.5, seed=0)
    assert res.is_feasible
    assert res.runtime < 1.5


def test_waiting_lets_windows_be_met():
    inst = generate("A", 10, 2, seed=4, allow_wait=True)
    lo = np.linspace(0, 150, 10)
    inst = inst.replace(windows=np.stack([lo, lo + 40], axis=1))
    res = solve(inst, "ca", "heuristic", iterations=300, seed=0)
    assert res.is_feasible
    starts = res.plan.service_start(inst.n)[1:]
    assert np.all(starts >= inst.windows[:, 0] - 1e-9) and np.all(starts <= inst.windows[:, 1] + 1e-9)


def test_bad_arguments():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(ValueError, match="scheme"):
        solve_heuristic(inst, scheme="xx")
    with pytest.raises(ValueError, match="iterations"):
        solve_heuristic(inst, iterations=-1)
    with pytest.raises(ValueError, match="weights"):
        solve_heuristic(inst, objective="weighted", weights=(0.0, 0.0), iterations=1)
    with pytest.raises(ValueError, match="kick"):
        solve_heuristic(inst, kick=1.5, iterations=1)


def test_initial_routes_warm_start():
    inst = generate("A", 12, 3, seed=2)
    cua = solve_heuristic(inst, scheme="cua", iterations=100, seed=0)
    ca = solve_heuristic(inst, scheme="ca", iterations=100, seed=0, initial=cua.plan.routes)
    assert ca.is_feasible and validate(inst, ca.plan, "ca") == []
    with pytest.raises(ValueError, match="initial"):
        solve_heuristic(inst, iterations=1, initial=[[1, 2], [3]])


def test_parallel_sweep_when_one_route_cannot_fit():
    # sinr (dense) and 300 × 5 s = 1 500 s of service in a 1 200 s horizon: one long route plus
    # singletons cannot fit, so robots must serve in parallel without colliding. Before the
    # parallel-sweep construction the search found no collision-free plan here in 3 s.
    inst = generate("B", 300, 10, seed=1, network=hex_grid(2), conflicts="sinr",
                    window_s=(0, 1200), depot_window_s=(0, 1200))
    res = solve_heuristic(inst, scheme="ca", time_limit=3, seed=0)
    assert res.is_feasible
    assert validate(inst, res.plan, "ca") == [] and collisions(inst, res.plan) == []
    assert sum(len(r) >= 50 for r in res.plan.routes) >= 2  # at least two robots share the work
    assert res.stats["first_feasible_s"] < 1.0


def test_parallel_sweep_construction_is_collision_free():
    from beamroute.solvers.heuristic import _Search

    inst = generate("B", 400, 12, seed=2, network=hex_grid(2), conflicts="sinr",
                    window_s=(0, 1800), depot_window_s=(0, 1800))
    for P in (2, 3, 4):
        S = _Search(inst, "ca", "travel_time", (1.0, 0.0), np.random.default_rng(0))
        assert S.construct_parallel(P)
        _, _, _, ov = S.components()
        assert ov == 0.0 and bool((S.rlen >= 1).all())
        assert sorted(v for k in range(12) for v in S.route(k)) == list(range(1, 401))
        assert int((S.rlen >= 2).sum()) == P


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pruned_insertion_finds_the_cheapest_position(seed):
    # the cascade bound (per route and position) must never prune the best position: compare
    # with brute force over every position, on a dense (sinr) instance whose current solution
    # collides and breaks windows, so that the bound has penalties to account for
    from beamroute.solvers.heuristic import _Search

    inst = generate("B", 40, 4, seed=seed, network=hex_grid(1), conflicts="sinr",
                    window_s=(0, 150), depot_window_s=(0, 200))
    S = _Search(inst, "ca", "travel_time", (1.0, 0.0), np.random.default_rng(seed))
    S.construct_spread(check_time=False)
    S.blink = S.noise = 0.0
    S.max_eval = 10_000
    rng = np.random.default_rng(seed)
    for v in rng.choice(np.arange(1, 41), size=6, replace=False).tolist():
        k0 = int(S.rob[v])
        S.unassign([v])
        S.set_route(k0, [x for x in S.route(k0) if x != v])
        S.ov = S.total_overlap()
        base = S.penalised(S.components())
        assert base > S.components()[0]  # penalties present: the bound is not trivial
        _, _, cost, _, _ = S.best_insert(v)
        brute = np.inf
        routes = S.snapshot()
        for kk in range(S.K):
            for pp in range(len(routes[kk]) + 1):
                S.set_route(kk, routes[kk][:pp] + [v] + routes[kk][pp:])
                brute = min(brute, S.penalised(S.components()) - base)
                S.unassign([v])
                S.set_route(kk, routes[kk])
        S.ov = S.total_overlap()
        assert cost == pytest.approx(brute, abs=1e-6)
        S.insert(v)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(4, 40),
    robots=st.integers(1, 4),
    seed=st.integers(0, 10_000),
    conflicts=st.sampled_from(["beam_pairs", "sinr"]),
    allow_wait=st.booleans(),
    objective=st.sampled_from(["travel_time", "makespan"]),
)
def test_route_local_search_and_kick_keep_the_route_and_never_raise_the_cost(n, robots, seed, conflicts,
                                                                              allow_wait, objective):
    # or-opt / 2-opt inside a route: a permutation of the same nodes, and the exact penalised
    # cost (timing, windows, overlaps with the other robots) never goes up
    from beamroute.solvers.heuristic import _Search

    robots = min(robots, n)
    inst = generate("B", n, robots, seed=seed, network=hex_grid(1), conflicts=conflicts, allow_wait=allow_wait,
                    window_s=(0, 400), depot_window_s=(0, 400))
    S = _Search(inst, "ca", objective, (1.0, 0.0), np.random.default_rng(seed))
    S.construct_spread(check_time=False)
    rng = np.random.default_rng(seed)
    for k in range(robots):  # scramble the routes so that there is something to improve
        r = S.route(k)
        S.set_route(k, rng.permutation(r).tolist())
    S.ov = S.total_overlap()
    for k in range(robots):
        before_nodes = sorted(S.route(k))
        before = S.penalised(S.components())
        S.route_ls(k, 10 * n, 100 * n)
        assert sorted(S.route(k)) == before_nodes
        assert S.penalised(S.components()) <= before + 1e-9
    S.touched = set()
    if S.bridge():  # a kick changes one route of >= 8 nodes and keeps every node once
        (k,) = S.touched
        assert sorted(v for kk in range(robots) for v in S.route(kk)) == list(range(1, n + 1))


def test_route_local_search_untangles_a_line():
    # nodes on a ray from the depot, visited out of order: the best route goes out and back,
    # 2 × the farthest node's distance; or-opt / 2-opt must reach it from any order
    from conftest import line_instance

    from beamroute.solvers.heuristic import _Search

    inst = line_instance([10.0, 20.0, 30.0, 40.0, 50.0, 60.0], service=5.0, window=(0.0, 1e4), depot_window=(0.0, 1e4))
    S = _Search(inst, "cua", "travel_time", (1.0, 0.0), np.random.default_rng(0))
    S.set_route(0, [4, 1, 6, 2, 5, 3])
    S.route_ls(0, 100, 1000)
    assert S.rtravel[0] == pytest.approx(2 * 60.0)


def test_chain_variants_start_from_other_groups_and_the_cheapest_is_kept():
    # sinr near the depot: nodes of different cells collide, so rank r forces the singletons
    # into another group; construct() keeps the cheapest collision-free-in-windows variant
    from beamroute.solvers.heuristic import _CHAIN_VARIANTS, _Search

    inst = generate("B", 200, 10, seed=2, network=hex_grid(1), conflicts="sinr",
                    window_s=(0, 3600), depot_window_s=(0, 3600))
    S = _Search(inst, "ca", "travel_time", (1.0, 0.0), np.random.default_rng(0))
    firsts, costs = [], []
    for rank in range(_CHAIN_VARIANTS):
        singles = S._pick_singles(9, sets=True, rank=rank)
        assert singles is not None and len(singles) == 9
        firsts.append(singles[0])
        S.reset()
        assert S.construct_chain(rank)
        costs.append(S.penalised(S.components()))
    for a in range(len(firsts)):  # the forced first singletons collide pairwise
        for b in range(a):
            assert S._clash(firsts[a][0], firsts[a][1], [firsts[b]])
    S.reset()
    S.construct()
    assert S.penalised(S.components()) == pytest.approx(min(costs))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(50, 90), robots=st.integers(2, 6), seed=st.integers(0, 10_000), wait=st.booleans())
def test_time_index_overlaps_equal_the_conflict_lists(n, robots, seed, wait):
    """The insertions' time index (_node_cross_t) gives the same overlap as the CSR scan
    (_node_cross) for any node, time and robot, on states the search actually visits."""
    from beamroute.solvers.heuristic import _node_cross, _node_cross_t, _Search

    inst = generate("B", n, robots, seed=seed, network=hex_grid(1), conflicts="sinr", window_s=(0, 900),
                    depot_window_s=(0, 900), allow_wait=wait)
    rng = np.random.default_rng(seed)
    S = _Search(inst, "ca", "travel_time", (1.0, 0.0), rng)
    S.construct()
    for _ in range(3):
        S.recreate(S.ruin(5))
    assert S.cm is not None  # sinr: dense enough for the index
    S.unassign(S.route(0)[:2])  # unassigned nodes must be ignored by both
    S.degree = np.inf  # force the index on for the comparison
    used, nts = S._time_index()
    assert used and nts == int((S.rob[1:n + 1] >= 0).sum())
    mk = S.makespan()
    for _ in range(60):
        u = int(rng.integers(1, n + 1))
        t = float(rng.uniform(0, mk))
        k = int(rng.integers(0, robots))
        a = _node_cross(u, t, k, S.tstart, S.rob, S.w, S.cptr, S.cidx)
        b = _node_cross_t(u, t, k, S.tstart, S.rob, S.w, S.ts, S.tn, nts, S.wmax, S.cm)
        assert b == pytest.approx(a, abs=1e-9)


def test_time_index_search_is_the_same_search(monkeypatch):
    """With and without the time index the search makes the same moves (fixed iterations)."""
    from beamroute.solvers import heuristic

    inst = generate("B", 60, 4, seed=5, network=hex_grid(1), conflicts="sinr", window_s=(0, 1800),
                    depot_window_s=(0, 1800))
    with_index = solve_heuristic(inst, scheme="ca", iterations=150, seed=2)
    monkeypatch.setattr(heuristic, "_TIME_INDEX_MIN_DEGREE", np.inf)
    without = solve_heuristic(inst, scheme="ca", iterations=150, seed=2)
    assert with_index.plan.routes == without.plan.routes
    assert with_index.objective == pytest.approx(without.objective, abs=1e-9)
