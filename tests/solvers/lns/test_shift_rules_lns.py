"""The heuristic plans optional tasks and pickup–delivery pairs (``docs/design/lns.md``,
"Optional tasks and pickup–delivery pairs"): hand-checked floors, the pair-aware moves and the
joint insertion on a search state, and brute force (every drop set, every plan) on small random
instances; a 200-node shift with 20 pairs and 20 optional tasks in the slow tier."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import beamroute as br
from beamroute import Instance, Status, validate
from beamroute.instance import Robot
from beamroute.objective import Objective
from beamroute.shift_rules import PickupDelivery
from beamroute.solvers import solve
from beamroute.solvers.lns import rules
from beamroute.solvers.lns.construction import construct
from beamroute.solvers.lns.operators import bridge, recreate, route_ls, ruin, two_opt, two_opt_star
from beamroute.solvers.lns.params import LNSParams
from beamroute.solvers.lns.state import SearchState
from conftest import examples

ITERATIONS = {"iterations": 300}


def _floor(xy, robots=1, pairs=(), penalty=None, service=1.0) -> Instance:
    """Visit nodes at ``xy`` (metres, 1 m/s), the depot at the origin, wide windows, no
    conflicts; with the given pairs and drop penalties."""
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    return Instance(
        xy=xy,
        service=np.full(n, float(service)),
        windows=np.tile([0.0, 10_000.0], (n, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 10_000.0]),
        robots=robots,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=int),
        pickup_delivery=tuple(pairs),
        penalty=penalty,
    )


def _heuristic(inst: Instance, scheme: str = "ca", **kw):
    return solve(inst, scheme, "heuristic", seed=0, params=ITERATIONS, **kw)


def _state(inst: Instance, seed: int = 0) -> SearchState:
    return SearchState(inst, "ca", Objective(), LNSParams(), np.random.default_rng(seed))


# ------------------------------------------------------------ hand-checked floors
@pytest.mark.parametrize(("penalty", "dropped"), [(100.0, (3,)), (1000.0, ())])
def test_a_far_optional_task_is_dropped_when_its_penalty_is_below_the_detour(penalty, dropped):
    # nodes 1, 2 at 10 m and 20 m, node 3 at 300 m: serving it is a 560 s detour (1 m/s)
    inst = _floor([[10, 0], [20, 0], [300, 0]], penalty=np.array([np.inf, np.inf, penalty]))
    r = _heuristic(inst)
    assert r.status is Status.FEASIBLE and validate(inst, r.plan, "ca") == []
    assert r.plan.dropped(inst) == dropped
    assert r.objective == pytest.approx(40.0 + penalty if dropped else 600.0)
    assert r.objective == pytest.approx(solve(inst, "ca", "brute").objective)
    # only the quick bound is valid once a task may be dropped: it relaxes the mandatory nodes
    assert r.stats.bound.kind == "assignment" and r.bound <= r.objective
    assert (
        solve(inst, "ca", "heuristic", seed=0, params={**ITERATIONS, "bound_time": 1.0}).stats.bound.kind
        == "assignment"
    )


def test_a_pair_ends_on_one_robot_pickup_first():
    # without the pair two robots serve one side of the depot each; node 2 (east) must be
    # picked up before node 3 (west) is delivered, by one robot
    inst = _floor([[10, 0], [20, 0], [-10, 0], [-20, 0]], robots=2)
    paired = inst.replace(pickup_delivery=(PickupDelivery(2, 3),))
    r = _heuristic(paired)
    assert validate(paired, r.plan, "ca") == []
    route = next(x for x in r.plan.routes if 2 in x)
    assert 3 in route and route.index(2) < route.index(3)
    assert r.objective == pytest.approx(solve(paired, "ca", "brute").objective)
    assert r.objective > _heuristic(inst).objective + 1.0  # the pair costs a detour
    assert r.bound is not None and r.bound <= r.objective  # pairs only restrict: the bound stays valid


def test_a_ride_limit_is_honoured():
    # pickup 1 at (10, 0), delivery 2 at (10, 10), node 3 at (20, 0): the cheapest tour 1, 3, 2
    # (48.28 m) rides 25.1 s; with max_ride_s = 12 the load must go straight to 2 (1, 2, 3 or
    # 3, 1, 2: 54.14 m)
    xy = [[10, 0], [10, 10], [20, 0]]
    free = _floor(xy, pairs=[PickupDelivery(1, 2)])
    limited = _floor(xy, pairs=[PickupDelivery(1, 2, 12.0)])
    r_free, r_lim = _heuristic(free), _heuristic(limited)
    assert r_free.plan.routes == ((1, 3, 2),)
    assert r_free.objective == pytest.approx(20 + 2 * math.hypot(10, 10))
    assert validate(limited, r_lim.plan, "ca") == []
    start = r_lim.plan.service_start(3)
    assert start[2] - (start[1] + 1.0) <= 12.0 + 1e-9
    assert r_lim.objective == pytest.approx(40 + math.hypot(10, 10))


def test_a_pair_no_robot_may_serve_whole_finds_no_plan():
    inst = _floor([[10, 0], [-10, 0], [0, 10]], robots=2, pairs=[PickupDelivery(1, 2)])
    inst = inst.replace(fleet=(Robot(tasks=[1, 3]), Robot(tasks=[2, 3])))
    r = _heuristic(inst)
    assert r.plan is None and r.status is Status.TIME_LIMIT_NO_SOLUTION
    assert "no robot serves" in r.message
    assert solve(inst, "ca", "brute").status is Status.INFEASIBLE


def test_initial_routes_that_split_a_pair_or_leave_a_task_out_get_a_valid_plan():
    inst = br.generate("A", 12, 3, seed=3)
    routes = [list(x) for x in _heuristic(inst).plan.routes]
    a, b = routes[0][0], routes[1][-1]  # a pair split between two robots
    c, d = routes[2][-1], routes[2][0]  # a pair served delivery first
    pen = np.full(12, np.inf)
    left_out = next(v for v in routes[2][1:-1])
    pen[left_out - 1] = 3.0
    paired = inst.replace(pickup_delivery=(PickupDelivery(a, b), PickupDelivery(c, d, 30.0)), penalty=pen)
    start = [[v for v in r if v != left_out] for r in routes]  # the optional task dropped
    fleet = paired.replace(fleet=(Robot(tasks=[v for v in range(1, 13) if v != b]), Robot(), Robot(speed=2.0)))
    for case in (paired, fleet):
        r = _heuristic(case, initial=start)
        assert r.status is Status.FEASIBLE and validate(case, r.plan, "ca") == []


# ------------------------------------------------------------ the search state
def _rules_instance(n: int = 40, robots: int = 4, seed: int = 0, ride: float | None = 40.0) -> Instance:
    """Scenario B with conflicts and windows (penalties in play), ``n // 5`` pairs (every other
    one with ride limit ``ride``) and ``n // 8`` optional tasks."""
    rng = np.random.default_rng(seed)
    inst = br.generate("B", n, robots, seed=seed, window_s=(0, 200), depot_window_s=(0, 260))
    nodes = rng.permutation(np.arange(1, n + 1))
    pairs = tuple(
        PickupDelivery(int(nodes[2 * q]), int(nodes[2 * q + 1]), ride if q % 2 else None) for q in range(n // 5)
    )
    pen = np.full(n, np.inf)
    opt = nodes[2 * len(pairs) : 2 * len(pairs) + n // 8]
    pen[opt - 1] = rng.uniform(1.0, 20.0, len(opt))
    return inst.replace(pickup_delivery=pairs, penalty=pen)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_local_search_keeps_pairs_whole(seed):
    # 2-opt, the route local search and 2-opt* never split a pair or serve a delivery first
    # (no repair in between); a kick may, and the repair makes every pair whole again
    S = _state(_rules_instance(seed=seed), seed)
    construct(S)
    rules.settle(S)
    assert S.pairs_intact()
    for _ in range(30):
        S.touched = set()
        recreate(S, ruin(S, 8))
        assert S.pairs_intact()
        for k in range(S.K):
            two_opt(S, k, 3, 8, 150)
            assert S.pairs_intact()
            route_ls(S, k, 10, 100)
            assert S.pairs_intact()
            two_opt_star(S, k, (k + 1) % S.K, 12)
            assert S.pairs_intact()
        if bridge(S):
            rules.repair(S)
            assert S.pairs_intact()  # a ride may stay past its limit: the penalty then works on it


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_joint_insertion_finds_the_cheapest_positions(seed):
    # every (route, pickup position, delivery position) timed exactly against the kernel's
    # pruned search, on a state that collides and breaks windows (the bounds have work)
    S = _state(_rules_instance(seed=seed, ride=15.0), seed)
    construct(S)
    rules.settle(S)
    S.noise = 0.0
    for p, d in list(zip(S.pair_p.tolist(), S.pair_d.tolist()))[:4]:
        rules.take_out(S, [p, d])
        S.ov = S.total_overlap()
        base = S.penalised(S.components())
        reduc, mk = rules._bounds(S, True)
        k, i, j, cost, _ = S.kern.best_insert_pair(p, d, S.alpha, S.beta, mk, reduc, 0.0, 10_000, 10_000, -1, -1)
        routes, brute = S.snapshot(), math.inf
        for kk in range(S.K):
            for ii in range(len(routes[kk]) + 1):
                for jj in range(ii + 1, len(routes[kk]) + 2):
                    r = routes[kk][:ii] + [p] + routes[kk][ii:]
                    S.set_route(kk, r[:jj] + [d] + r[jj:])
                    brute = min(brute, S.penalised(S.components()) - base)
                    S.unassign([p, d])
                    S.set_route(kk, routes[kk])
        S.ov = S.total_overlap()
        assert cost == pytest.approx(brute, abs=1e-6)
        S.kern.insert_at(p, k, i)
        S.kern.insert_at(d, k, j)


def test_a_ride_past_its_limit_is_penalised_and_infeasible():
    inst = _floor([[10, 0], [10, 10], [20, 0]], pairs=[PickupDelivery(1, 2, 12.0)])
    S = _state(inst)
    S.set_route(0, [1, 3, 2])  # rides 25.14 s
    comp = S.components()
    assert comp[7] == pytest.approx(1.0 + 10.0 + math.hypot(10, 10) - 12.0)
    assert not S.feasible(comp)
    assert S.penalised(comp) == pytest.approx(comp[0] + S.alpha * comp[7])
    S.set_route(0, [1, 2, 3])
    assert S.feasible(S.components())


# ------------------------------------------------------------ against brute force
def _random_rules(inst: Instance, rng: np.random.Generator, wait: bool, fleet: bool) -> Instance:
    """``inst`` with 0–2 random pairs (a ride limit on some, never with waiting: brute refuses
    that), drop penalties on about half the nodes (a pair's both alike), maybe a task list."""
    n = inst.n
    pen = np.where(rng.random(n) < 0.5, rng.uniform(0.0, 40.0, n), np.inf)
    nodes = rng.permutation(np.arange(1, n + 1))
    pairs = []
    for q in range(int(rng.integers(0, min(2, n // 2) + 1))):
        a, b = int(nodes[2 * q]), int(nodes[2 * q + 1])
        pen[b - 1] = pen[a - 1]
        pairs.append(PickupDelivery(a, b, None if wait or rng.random() < 0.5 else float(rng.uniform(0, 30))))
    if fleet and inst.robots == 2:
        tasks = sorted(rng.choice(np.arange(1, n + 1), n - 1, replace=False).tolist())
        inst = inst.replace(fleet=(Robot(speed=1.5), Robot(tasks=tasks)))
    return inst.replace(pickup_delivery=tuple(pairs), penalty=pen if np.isfinite(pen).any() else None)


def _case(seed: int, n: int, robots: int, scenario: str, wait: bool, windows: bool, fleet: bool):
    inst = br.generate(scenario, nodes=n, robots=robots, seed=seed, allow_wait=wait)
    rng = np.random.default_rng(seed)
    if windows:
        lo = rng.uniform(0, 30, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(10, 60, n)], 1))
    return _random_rules(inst, rng, wait, fleet), "cua" if wait else "ca"


def _against_brute(inst: Instance, scheme: str):
    """Brute's and the heuristic's results; the heuristic's plan valid, its stated objective the
    plan's, never below brute's optimum, and a plan whenever brute has one."""
    ref = solve(inst, scheme, "brute")
    r = _heuristic(inst, scheme)
    assert ref.status in (Status.OPTIMAL, Status.INFEASIBLE)
    if r.plan is not None:
        assert validate(inst, r.plan, scheme) == []
        assert r.objective == Objective().value(inst, r.plan)
    if ref.plan is None:
        assert r.plan is None
    else:
        assert r.plan is not None and r.objective >= ref.objective - 1e-6
    return ref, r


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 100_000),
    n=st.integers(3, 6),
    robots=st.integers(1, 2),
    scenario=st.sampled_from("AB"),
    wait=st.booleans(),
    windows=st.booleans(),
    fleet=st.booleans(),
)
def test_heuristic_plans_are_valid_and_never_below_brute(seed, n, robots, scenario, wait, windows, fleet):
    _against_brute(*_case(seed, n, robots, scenario, wait, windows, fleet))


@pytest.mark.slow
def test_heuristic_meets_brute_on_most_random_cases():
    # fixed draws: 11 of the 16 have a plan, and the heuristic met brute's optimum on every one
    # (and on all 328 cases with a plan of a like generator, 450 seeds, when this was written);
    # at least 80 % must
    met = total = 0
    for seed in range(16):
        rng = np.random.default_rng(10_000 + seed)
        n, robots = int(rng.integers(3, 7)), int(rng.integers(1, 3))
        scenario, wait, windows, fleet = (
            str(rng.choice(["A", "B"])),
            rng.random() < 0.3,
            rng.random() < 0.4,
            rng.random() < 0.3,
        )
        ref, r = _against_brute(*_case(seed, n, robots, scenario, wait, windows, fleet))
        if ref.plan is not None:
            total += 1
            met += bool(abs(r.objective - ref.objective) <= 1e-6)
    assert total >= 10 and met >= 0.8 * total


# ------------------------------------------------------------ at scale
def _shift_200() -> tuple[Instance, Instance]:
    """Scenario A, 200 nodes, 10 robots: the plain instance and the same with 20
    pickup–delivery pairs (every other one with a 60 s ride limit) and 20 optional tasks
    (penalties 0.5–10 s)."""
    base = br.generate("A", nodes=200, robots=10, seed=0)
    rng = np.random.default_rng(0)
    nodes = rng.permutation(np.arange(1, base.n + 1))
    pairs = tuple(PickupDelivery(int(nodes[2 * q]), int(nodes[2 * q + 1]), 60.0 if q % 2 else None) for q in range(20))
    pen = np.full(base.n, np.inf)
    pen[nodes[40:60] - 1] = rng.uniform(0.5, 10.0, 20)
    return base, base.replace(pickup_delivery=pairs, penalty=pen)


@pytest.mark.slow
def test_a_200_node_shift_with_pairs_and_optional_tasks_gets_a_valid_plan():
    _, inst = _shift_200()
    t0 = time.perf_counter()
    r = solve(inst, "ca", "heuristic", seed=0, time_limit=10)
    assert time.perf_counter() - t0 < 20
    assert r.status is Status.FEASIBLE and validate(inst, r.plan, "ca") == []
    assert r.stats.first_feasible_s is not None and r.stats.first_feasible_s < 10
    for pd in inst.pickup_delivery:
        route = next((x for x in r.plan.routes if pd.pickup in x), None)
        assert route is None or route.index(pd.pickup) < route.index(pd.delivery)
