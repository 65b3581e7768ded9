"""Soft windows in the heuristic: a soft window's lateness is a cost in the search,
not a violation. Checked against brute force (which enumerates every plan) on small random
instances, identical and mixed fleets, and by hand on an instance where being late is cheaper
than a detour."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Instance, Plan, Status, generate, solve, validate
from beamroute.cli import main
from beamroute.formats import write_instance
from beamroute.instance import Robot
from beamroute.network import hex_grid
from beamroute.objective import Objective, lateness, lateness_cost
from beamroute.solvers.lns.bound import opened
from beamroute.solvers.lns.construction import construct_spread
from beamroute.solvers.lns.operators import route_ls, two_opt, two_opt_star
from beamroute.solvers.lns.params import LNSParams
from beamroute.solvers.lns.state import SearchState
from conftest import check_cheapest_insertion, examples

FAST = settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
OBJECTIVES = [Objective("travel_time"), Objective("makespan"), Objective("weighted", (1.0, 0.5))]


@st.composite
def soft_instances(draw, n_max=6, fleet=False):
    """Scenario A/B instances (3–n_max nodes, 1–3 robots) with narrow windows (so that plans are
    often late) and a late weight per node from {0 (hard), 0.5, 1, 3}; with ``fleet`` each robot
    gets a random speed and maybe a start off the depot or a task list."""
    n = draw(st.integers(3, n_max))
    k = draw(st.integers(1, min(3, n)))
    seed = draw(st.integers(0, 100_000))
    inst = generate(draw(st.sampled_from("AB")), n, k, seed=seed, allow_wait=draw(st.booleans()))
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0, 15, n)
    weights = draw(st.lists(st.sampled_from([0.0, 0.5, 1.0, 3.0]), min_size=n, max_size=n))
    weights[draw(st.integers(0, n - 1))] = draw(st.sampled_from([0.5, 1.0, 3.0]))  # at least one soft window
    inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(4, 40, n)], 1), late_weight=weights)
    if fleet:
        robots = []
        for _ in range(k):
            tasks = sorted(draw(st.sets(st.integers(1, n), min_size=1, max_size=n))) if draw(st.booleans()) else None
            robots.append(
                Robot(
                    speed=draw(st.sampled_from([None, 1.5, 3.0])),
                    tasks=tasks,
                    start_xy=tuple(rng.uniform(-60, 60, 2).round(1)) if draw(st.booleans()) else None,
                )
            )
        inst = inst.replace(fleet=tuple(robots))
    return inst


def _against_brute(inst: Instance, scheme: str, obj: Objective, iterations: int = 400, must_find: bool = True):
    """The heuristic's and brute's results; checks every plan and every stated number (and,
    with ``must_find``, that the heuristic finds a plan when brute does)."""
    if inst.allow_wait:
        scheme = "cua"  # brute's earliest-start timing is complete only for MP-CUA with waiting
    ref = solve(inst, scheme, "brute", objective=obj, check=False)
    r = solve(inst, scheme, "heuristic", objective=obj, seed=0, params={"iterations": iterations}, check=False)
    assert ref.status in (Status.OPTIMAL, Status.INFEASIBLE)
    for res in (ref, r):
        if res.plan is not None:
            assert validate(inst, res.plan, scheme) == []
            assert res.objective == obj.value(inst, res.plan)  # the stated objective is the plan's
    if ref.plan is None:
        assert r.plan is None  # only hard windows (weight 0) and the return can make it infeasible
        return ref, r
    if r.plan is None and not must_find:
        assert r.status is Status.TIME_LIMIT_NO_SOLUTION  # not a claim that no plan exists
        return ref, r
    assert r.plan is not None
    assert r.objective >= ref.objective - 1e-6
    assert r.bound is None or r.bound <= ref.objective + 1e-6  # the bound stays valid
    if r.status is Status.OPTIMAL:
        assert r.objective == pytest.approx(ref.objective, rel=1e-9, abs=1e-9)
    return ref, r


@pytest.mark.slow
@FAST
@given(inst=soft_instances(), scheme=st.sampled_from(["ca", "cua"]), kind=st.integers(0, 2))
def test_heuristic_finds_brute_optimum_with_soft_windows(inst, scheme, kind):
    """n <= 6: never below brute's optimum, and with 400 iterations on it (0 misses in 300
    seeded trials of this strategy while writing the test)."""
    ref, r = _against_brute(inst, scheme, OBJECTIVES[kind])
    if ref.plan is not None:
        assert r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)


@pytest.mark.slow
@FAST
@given(inst=soft_instances(fleet=True), scheme=st.sampled_from(["ca", "cua"]), kind=st.integers(0, 2))
def test_mixed_fleets_with_soft_windows_equal_brute(inst, scheme, kind):
    """1000 iterations: with 400 one of 200 seeded trials missed (a robot whose task list the
    search leaves empty for a while, as with hard windows); with 1000 none did."""
    ref, r = _against_brute(inst, scheme, OBJECTIVES[kind], iterations=1000)
    if ref.plan is not None:
        assert r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)
        for k, route in enumerate(r.plan.routes):
            assert all(inst.may_serve(k, v) for v in route)


@pytest.mark.slow
@settings(max_examples=examples(6), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=soft_instances(), scheme=st.sampled_from(["ca", "cua"]))
def test_few_iterations_never_beat_brute(inst, scheme):
    """A short search (20 iterations) may miss the optimum (or every plan), but never reports a
    plan better than brute's, and its plan and numbers are honest."""
    _against_brute(inst, scheme, Objective(), iterations=20, must_find=False)


def _detour(weight_b: float) -> Instance:
    """One robot, speed 1 m/s, service 5 s. A = (0, 10) must be served first (hard close 12 s);
    then either C = (30, 0) and B = (0, −10) (travel 10 + 2·√1000 + 10 = 83.25 s, B starts at
    83.25 s: 43.25 s past its close of 40 s) or the detour B then C (10 + 20 + √1000 + 30 =
    91.62 s, B on time at 35 s)."""
    xy = np.array([[0.0, 10.0], [0.0, -10.0], [30.0, 0.0]])
    return Instance(
        xy=xy,
        service=np.full(3, 5.0),
        windows=np.array([[0.0, 12.0], [0.0, 40.0], [0.0, 1000.0]]),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 1000.0]),
        robots=1,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=int),
        late_weight=[0.0, weight_b, 0.0],
    )


def test_being_late_is_cheaper_than_a_detour():
    s = math.sqrt(1000.0)
    late_travel, late_s, detour = 20.0 + 2 * s, 10.0 + 5.0 + s + 5.0 + s - 40.0, 10.0 + 20.0 + s + 30.0
    cheap = _detour(0.1)  # 0.1 × 43.25 = 4.32 < the detour's 8.38 s more travel
    r = solve(cheap, "ca", "heuristic", params={"iterations": 200})
    assert r.plan.routes == ((1, 3, 2),)
    assert lateness(cheap, r.plan).tolist() == pytest.approx([0.0, late_s, 0.0])
    assert r.objective == pytest.approx(late_travel + 0.1 * late_s)
    assert r.objective == solve(cheap, "ca", "brute").objective
    dear = _detour(1.0)  # 43.25 > 8.38: the detour
    r = solve(dear, "ca", "heuristic", params={"iterations": 200})
    assert r.plan.routes == ((1, 2, 3),) and r.objective == pytest.approx(detour)
    assert lateness_cost(dear, r.plan) == 0.0


def test_weight_zero_is_a_hard_window():
    """B's weight 0: its close of 40 s is hard, so the detour is the only plan; and a hard
    close that cannot be met leaves no plan even though another node is soft."""
    r = solve(_detour(0.0).replace(late_weight=[0.0, 0.0, 0.5]), "ca", "heuristic", params={"iterations": 200})
    assert r.plan.routes == ((1, 2, 3),) and validate(_detour(0.0), r.plan) == []
    # A's hard close at 5 s: unreachable (10 s away), no plan, whatever B's weight
    tight = _detour(2.0).replace(windows=np.array([[0.0, 5.0], [0.0, 40.0], [0.0, 1000.0]]))
    r = solve(tight, "ca", "heuristic", params={"iterations": 100}, check=False)
    assert r.plan is None and r.status is Status.TIME_LIMIT_NO_SOLUTION
    assert solve(tight, "ca", "brute", check=False).plan is None


@pytest.mark.slow
def test_the_bound_ignores_lateness_and_stays_valid():
    """Both of the heuristic's bounds (assignment and CP-SAT's routing relaxation) are of the
    opened instance: never above brute's optimum, even when every plan is late."""
    inst = generate("A", 6, 2, seed=3)
    rng = np.random.default_rng(0)
    lo = rng.uniform(0, 15, 6)
    inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(1, 5, 6)], 1), late_weight=[1.0] * 6)
    assert solve(inst.replace(late_weight=None), "ca", "brute", check=False).plan is None  # hard: no plan
    ref = solve(inst, "ca", "brute")
    assert lateness_cost(inst, ref.plan) > 0
    r = solve(inst, "ca", "heuristic", params={"iterations": 300, "bound_time": 1.0})
    assert r.stats.bound.cpsat is not None and r.bound is not None
    assert r.bound <= ref.objective + 1e-6 and r.gap > 0 and r.status is Status.FEASIBLE
    o = opened(inst)
    assert o.late_weight is None and np.all(o.windows[:, 1] > inst.depot_window[1])
    assert opened(o) is o  # no soft windows: the instance itself


def test_auto_falls_back_to_the_heuristic():
    r = solve(_detour(0.1), "ca", "auto", time_limit=1.0)
    assert r.plan is not None and r.plan.routes == ((1, 3, 2),)
    assert r.objective == pytest.approx(solve(_detour(0.1), "ca", "brute").objective)


@pytest.mark.slow
def test_soft_windows_with_conflicts_under_ca():
    """Windows closing at 8 s, every one soft: plans are late, and under MP-CA still free of
    collisions (``_against_brute`` validates them); the heuristic meets brute's optimum."""
    inst = generate("A", 6, 3, seed=5)
    assert len(inst.conflicts) > 0
    soft = inst.replace(windows=np.tile([0.0, 8.0], (6, 1)), late_weight=[1.0] * 6)
    for scheme in ("ca", "cua"):
        ref, r = _against_brute(soft, scheme, Objective("weighted", (1.0, 1.0)))
        assert ref.plan is not None and r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)
        assert lateness_cost(soft, r.plan) > 0


def test_replan_after_a_delay_with_the_heuristic():
    """The operations tests' delay, re-planned by the heuristic: a late plan, as brute's."""
    from beamroute.operations import events_from_dict, from_plan, replan

    xy = np.array([[10.0, 0.0], [20.0, 0.0], [0.0, 10.0]])
    soft = Instance(
        xy=xy,
        service=np.full(3, 5.0),
        windows=np.array([[0, 1000], [0, 27], [0, 1000]]),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 1000.0]),
        robots=2,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=int),
        late_weight=[0.0, 1.5, 0.0],
    )
    delay = events_from_dict(
        {"format": "beamroute.events/1", "events": [{"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 7.0}]}
    )
    sched = from_plan(soft, Plan.from_routes(soft, [[1, 2], [3]]))
    new = replan(sched, delay, "heuristic", params={"iterations": 200})
    # node 2 now at 32: 5 s late, cost 7.5 on top of the unchanged 60 s of travel
    assert new.plan.start[0][1] == pytest.approx(32.0)
    assert new.objective_value == pytest.approx(60.0 + 7.5)
    assert new.objective_value == pytest.approx(replan(sched, delay, "brute").objective_value)


def test_cli_solve_gives_a_late_plan_and_validate_reports_it(tmp_path, capsys):
    xy = np.array([[10.0, 0.0], [20.0, 0.0], [0.0, 10.0]])
    # node 2 at (20, 0) cannot start before 20 s; its window closes at 15 s (soft, weight 2)
    soft = Instance(
        xy=xy,
        service=np.full(3, 5.0),
        windows=np.array([[0, 1000], [0, 15], [0, 1000]]),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 1000.0]),
        robots=2,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=int),
        late_weight=[0.0, 2.0, 0.0],
    )
    write_instance(tmp_path / "i.json", soft)
    assert (
        main(
            [
                "solve",
                str(tmp_path / "i.json"),
                "--solver",
                "heuristic",
                "--iterations",
                "200",
                "--json",
                str(tmp_path / "s.json"),
            ]
        )
        == 0
    )
    sol = json.loads((tmp_path / "s.json").read_text())
    # robot 1 serves 2 first (at 20 s: 5 s late, cost 10), then 1; travel 60 s
    assert sol["lateness"] == [{"node": 2, "late_s": 5.0}] and sol["objective_s"] == pytest.approx(70.0)
    capsys.readouterr()
    assert main(["validate", str(tmp_path / "s.json")]) == 0
    assert "node 2 5.000 s late" in capsys.readouterr().out
    hard = dict(json.loads((tmp_path / "i.json").read_text()))
    for node in hard["nodes"]:
        node.pop("late_weight", None)
    (tmp_path / "h.json").write_text(json.dumps(hard))
    assert main(["solve", str(tmp_path / "h.json"), "--solver", "heuristic", "--iterations", "50"]) == 1


# ------------------------------------------------------------ the search state and its moves
def _soft_state(seed: int, wait: bool = False, objective: str = "travel_time"):
    """A dense (sinr) instance whose windows close long before the depot does, a third of them
    hard, its spread construction late on many soft windows (and breaking some hard ones)."""
    inst = generate(
        "B",
        40,
        4,
        seed=seed,
        network=hex_grid(1),
        conflicts="sinr",
        window_s=(0, 80),
        depot_window_s=(0, 500),
        allow_wait=wait,
    )
    inst = inst.replace(late_weight=np.random.default_rng(seed).choice([0.0, 0.5, 2.0], inst.n))
    S = SearchState(inst, "ca", Objective(objective), LNSParams(), np.random.default_rng(seed))
    construct_spread(S, check_time=False)
    return inst, S


@pytest.mark.parametrize("seed", [0, 1])
def test_the_state_prices_lateness_as_the_objective_does(seed):
    inst, S = _soft_state(seed)
    comp = S.components()
    plan = Plan.from_routes(inst, S.snapshot())
    assert comp[5] > 0 and comp[5] == pytest.approx(lateness_cost(inst, plan), rel=1e-12)
    assert S.objective(comp) == pytest.approx(Objective().value(inst, plan), rel=1e-12)
    # lateness on a soft window is no violation: only the hard windows (weight 0) count
    late = lateness(inst, plan)
    assert comp[2] == pytest.approx(float(late[inst.late_weight == 0].sum()), abs=1e-6)


@pytest.mark.parametrize("seed,wait", [(0, False), (1, True), (2, False)])
def test_pruned_insertion_prices_lateness(seed, wait):
    """Every position's cost includes the lateness of v and of the cascade after it, and the
    suffix bounds prune none that could win: the cheapest position equals brute force over
    every position of the exact penalised cost (as tests/solvers/lns/test_lns_operators.py)."""
    _, S = _soft_state(seed, wait)
    S.blink = S.noise = 0.0
    S.max_eval = 10_000
    rng = np.random.default_rng(seed)
    for v in rng.choice(np.arange(1, 41), size=6, replace=False).tolist():
        check_cheapest_insertion(S, v, lambda S, base: S.components()[5] > 0)  # lateness present


@pytest.mark.parametrize("objective", ["travel_time", "makespan"])
def test_local_search_never_raises_the_cost_with_lateness(objective):
    """2-opt, the route local search and 2-opt* accept a move only if the exact penalised cost,
    lateness included, drops; scrambled routes are late, and the moves must reduce it."""
    _, S = _soft_state(3, objective=objective)
    rng = np.random.default_rng(3)
    for k in range(S.K):
        S.set_route(k, rng.permutation(S.route(k)).tolist())
    S.ov = S.total_overlap()
    start = S.penalised(S.components())
    for k in range(S.K):
        for move in ("two_opt", "route_ls", "two_opt_star"):
            before = S.penalised(S.components())
            if move == "two_opt":
                two_opt(S, k, 5, 8, 150)
            elif move == "route_ls":
                route_ls(S, k, 50, 500)
            else:
                two_opt_star(S, k, (k + 1) % S.K, 12)
            assert S.penalised(S.components()) <= before + 1e-9
    assert S.penalised(S.components()) < start


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_soft_windows_with_rate_aware_equal_brute(seed):
    """``rate_aware`` + lateness: both parts of the objective outside the violations, priced
    together in the search (no waiting: brute's timing is complete there)."""
    inst = generate("A", 5, 2, seed=seed)
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0, 10, 5)
    soft = inst.replace(windows=np.stack([lo, lo + rng.uniform(2, 20, 5)], 1), late_weight=[0.0, 1.0, 2.0, 0.5, 1.0])
    for scheme in ("ca", "cua"):
        ref, r = _against_brute(soft, scheme, Objective("rate_aware", rate_weight=0.05))
        if ref.plan is not None:
            assert r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)
