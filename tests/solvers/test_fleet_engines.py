"""Mixed fleets on every engine (``docs/fleet.md``): on small random instances with per-robot
speeds, starts and task lists, each engine's optimum equals brute force's, its plans validate
and no robot serves a node it may not (hypothesis, bounded)."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Status, generate, solve, validate
from beamroute.instance import Robot
from beamroute.objective import Objective
from beamroute.solvers import available_engines
from beamroute.solvers.bounds import quick_lower_bound
from beamroute.solvers.registry import ENGINES
from conftest import examples

FLEET_ENGINES = [
    e
    for e in ("milp", "cpsat", "heuristic")
    if e in available_engines() and ENGINES[e].capabilities.heterogeneous_fleet
]
FAST = settings(max_examples=examples(10), deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def fleet_instances(draw, n_max=6):
    """Scenario A/B instances (3–6 nodes, 1–3 robots), each robot with a random speed (or the
    default), half with a start off the depot, some with a task list; random windows half the time."""
    n = draw(st.integers(3, n_max))
    k = draw(st.integers(1, min(3, n)))
    seed = draw(st.integers(0, 100_000))
    inst = generate(draw(st.sampled_from("AB")), n, k, seed=seed, allow_wait=draw(st.booleans()))
    rng = np.random.default_rng(seed)
    if draw(st.booleans()):
        lo = rng.uniform(0, 15, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(10, 80, n)], 1))
    fleet = []
    for _ in range(k):
        speed = draw(st.sampled_from([None, 1.5, 3.0, 8.0]))
        start = tuple(rng.uniform(-60, 60, 2).round(1)) if draw(st.booleans()) else None
        tasks = None
        if draw(st.integers(0, 2)) == 0:
            tasks = sorted(draw(st.sets(st.integers(1, n), min_size=1, max_size=n)))
        fleet.append(Robot(speed=speed, start_xy=start, tasks=tasks))
    return inst.replace(fleet=tuple(fleet))


def _check(inst, scheme, r):
    if r.plan is not None:
        assert validate(inst, r.plan, scheme) == []
        for k, route in enumerate(r.plan.routes):
            assert all(inst.may_serve(k, v) for v in route)


@pytest.mark.slow
@pytest.mark.parametrize("engine", FLEET_ENGINES)
@FAST
@given(inst=fleet_instances(), scheme=st.sampled_from(["ca", "cua"]))
def test_engine_optimum_equals_brute_on_mixed_fleets(engine, inst, scheme):
    if inst.allow_wait and scheme == "ca":
        scheme = "cua"  # brute's earliest-start timing is complete only for MP-CUA with waiting
    ref = solve(inst, scheme, "brute", check=False)  # no precheck: each engine decides alone
    assert ref.status in (Status.OPTIMAL, Status.INFEASIBLE)
    _check(inst, scheme, ref)
    params = {"iterations": 400} if engine == "heuristic" else None
    r = solve(inst, scheme, engine, seed=0, params=params, check=False)
    _check(inst, scheme, r)
    if ref.status is Status.INFEASIBLE:
        assert r.plan is None
        return
    if engine == "heuristic":  # no proof, but on n <= 6 it finds the optimum
        assert r.plan is not None and r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)
        assert r.bound is None or r.bound <= ref.objective + 1e-6
    else:
        assert r.status is Status.OPTIMAL, r
        assert r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("engine", FLEET_ENGINES)
def test_a_robot_never_serves_a_task_it_may_not(engine):
    """Robot 2 may serve only node 4, the node nearest the depot: every engine must leave the
    other nodes to robot 1, even though splitting them would travel less."""
    inst = generate("A", 6, 2, seed=11)
    near = int(np.argmin(inst.travel[0, 1:7])) + 1
    inst = inst.replace(fleet=(Robot(), Robot(tasks=(near,), speed=2.0)))
    params = {"iterations": 300} if engine == "heuristic" else None
    r = solve(inst, "cua", engine, seed=0, params=params)
    assert r.plan is not None and r.plan.routes[1] == (near,)
    assert validate(inst, r.plan, "cua") == []


@pytest.mark.parametrize("engine", [e for e in FLEET_ENGINES if ENGINES[e].capabilities.initial])
def test_initial_routes_that_break_the_task_lists_are_mended(engine):
    inst = generate("A", 6, 2, seed=4).replace(fleet=(Robot(tasks=(1, 2, 3)), Robot(speed=3.0, start_xy=(20.0, 0.0))))
    initial = [[4, 5, 6], [1, 2, 3]]  # robot 1 may serve none of its nodes
    params = {"iterations": 300} if engine == "heuristic" else None
    r = solve(inst, "cua", engine, seed=0, initial=initial, params=params)
    ref = solve(inst, "cua", "brute")
    assert r.plan is not None and validate(inst, r.plan, "cua") == []
    assert r.objective == pytest.approx(ref.objective, rel=1e-6)


@FAST
@given(inst=fleet_instances(n_max=5), kind=st.sampled_from(["travel_time", "makespan", "weighted"]))
def test_quick_bound_never_exceeds_the_mixed_fleet_optimum(inst, kind):
    kw = {"objective": kind, **({"weights": (1.0, 0.5)} if kind == "weighted" else {})}
    ref = solve(inst, "cua", "brute", check=False, **kw)
    lb = quick_lower_bound(inst, Objective(kind, (1.0, 0.5)) if kind == "weighted" else kind)
    if ref.status is Status.OPTIMAL:
        assert lb is not None and lb.bound <= ref.objective + 1e-9
    elif lb is not None and math.isinf(lb.bound):
        assert ref.status is Status.INFEASIBLE


@pytest.mark.slow
def test_rate_aware_on_a_mixed_fleet_cpsat_brute_and_heuristic_agree() -> None:
    """CP-SAT's per-robot model has the overlap term: the same plan as brute force
    without waiting (proven optimal at a small λ, within the rate term's rounding gap above);
    with waiting (brute refuses rate_aware there) it waits to keep services apart, below the
    no-wait optimum, and is no worse than the heuristic, whose objective stays above its bound."""
    inst = generate("A", nodes=6, robots=2, seed=1).replace(fleet=(Robot(speed=3.0), Robot(tasks=(1, 2, 3, 4))))
    for lam, status in ((0.001, {Status.OPTIMAL}), (0.01, {Status.OPTIMAL, Status.FEASIBLE})):
        obj = Objective("rate_aware", rate_weight=lam)
        exact = solve(inst, "ca", "brute", objective=obj)
        r = solve(inst, "ca", "cpsat", objective=obj, seed=0)
        assert r.status in status and r.gap <= 1e-5
        assert r.plan.routes == exact.plan.routes and r.objective == pytest.approx(exact.objective, rel=1e-12)
        heur = solve(inst, "ca", "heuristic", objective=obj, params={"iterations": 500})
        assert not validate(inst, heur.plan, "ca")
        assert heur.objective == pytest.approx(exact.objective, rel=1e-9)
    waiting = inst.replace(allow_wait=True)
    obj = Objective("rate_aware", rate_weight=0.01)
    r = solve(waiting, "cua", "cpsat", objective=obj, seed=0)
    heur = solve(waiting, "cua", "heuristic", objective=obj, params={"iterations": 500})
    assert r.status is Status.OPTIMAL and not validate(waiting, r.plan, "cua")
    assert r.objective == pytest.approx(obj.value(waiting, r.plan), rel=1e-12)
    assert r.bound <= heur.objective and r.objective <= heur.objective + 1e-9
    no_wait = solve(inst, "cua", "brute", objective=obj)
    assert r.objective < no_wait.objective - 1.0


@pytest.mark.slow
@pytest.mark.skipif("cpsat" not in FLEET_ENGINES, reason="ortools not installed")
# ~half of these have no plan without waiting: more examples
@settings(max_examples=examples(20), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(inst=fleet_instances(n_max=5), scheme=st.sampled_from(["ca", "cua"]), lam=st.sampled_from([1e-4, 1e-3]))
def test_cpsat_rate_aware_on_mixed_fleets_equals_brute(inst, scheme, lam):
    inst = inst.replace(allow_wait=False)  # brute's timing is optimal for rate_aware only without waiting
    obj = Objective("rate_aware", rate_weight=lam)
    ref = solve(inst, scheme, "brute", objective=obj, check=False)
    r = solve(inst, scheme, "cpsat", objective=obj, seed=0, check=False)
    _check(inst, scheme, r)
    assert (r.plan is None) == (ref.plan is None), (r, ref)
    if ref.plan is not None:
        assert r.status in (Status.OPTIMAL, Status.FEASIBLE) and r.gap <= 1e-5, r
        assert r.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-6)
        assert r.objective == pytest.approx(obj.value(inst, r.plan), rel=1e-12)
