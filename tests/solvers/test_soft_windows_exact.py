"""Soft windows in the exact engines CP-SAT and the MILP: the same optimum as brute
force on small random instances (identical robots and mixed fleets, both schemes, with and
without waiting), a hand-checked trade-off between lateness and a detour, weight 0 as a hard
window, and a re-plan's residual problem (a mixed fleet with anchors)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Instance, Plan, Status, generate, solve, validate
from beamroute.instance import Robot
from beamroute.objective import Objective, lateness
from beamroute.solvers import available_engines
from conftest import examples

EXACT = [e for e in ("milp", "cpsat") if e in available_engines()]
SOFT = settings(
    max_examples=examples(15), deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
FEW = settings(SOFT, max_examples=examples(8))
#: CP-SAT's integer times carry µs of rounding per soft node (docs/design/cpsat.md, "Soft
#: windows"): its optimum is proven to this gap, not always to result.OPTIMAL_GAP
PROOF_GAP = 1e-5


def square(late_weight: float | None, allow_wait: bool = False) -> Instance:
    """One robot (1 m/s, service 5 s), nodes 1 (10, 0), 2 (10, 10), 3 (0, 10): the square tour
    1, 2, 3 (or 3, 2, 1) travels 40 s and starts node 2 at 25 s; node 2's window closes at 20 s,
    so on time it must come first: 2, 1, 3 travels 20√2 + 20 ≈ 48.28 s."""
    inst = Instance(
        xy=np.array([[10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]),
        service=np.full(3, 5.0),
        windows=np.array([[0.0, 1000.0], [0.0, 20.0], [0.0, 1000.0]]),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 1000.0]),
        robots=1,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=int),
        allow_wait=allow_wait,
    )
    return inst if late_weight is None else inst.replace(late_weight=[0.0, late_weight, 0.0])


def _checked(inst: Instance, scheme: str, r, objective: Objective) -> float | None:
    """The result's objective after the checks every soft-window plan must pass: valid, the
    stated objective equal to Objective.value, the bound below it; ``None`` without a plan."""
    if r.plan is None:
        assert r.status is Status.INFEASIBLE, r
        return None
    assert validate(inst, r.plan, scheme) == []
    assert r.objective == pytest.approx(objective.value(inst, r.plan), rel=1e-12, abs=1e-9)
    assert r.bound is not None and r.bound <= r.objective + 1e-9
    assert r.status is Status.OPTIMAL or (r.status is Status.FEASIBLE and r.gap <= PROOF_GAP), r
    return r.objective


@pytest.mark.parametrize("engine", EXACT)
@pytest.mark.parametrize("wait", [False, True])
def test_late_is_cheaper_than_the_detour_at_weight_1_not_at_2(engine, wait):
    # weight 1: the square tour, node 2 at 25 s, 5 s late: 40 + 5 = 45 < 48.28
    r = solve(square(1.0, wait), "ca", engine)
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(45.0, abs=1e-6)
    assert r.plan.routes in (((1, 2, 3),), ((3, 2, 1),))
    assert lateness(square(1.0, wait), r.plan).tolist() == pytest.approx([0.0, 5.0, 0.0])
    # weight 2: late costs 40 + 10 = 50 > 48.28: the detour, on time (as with the hard window)
    detour = 20 * math.sqrt(2) + 20
    for inst in (square(2.0, wait), square(None, wait)):
        r = solve(inst, "cua", engine)
        assert r.status is Status.OPTIMAL and r.objective == pytest.approx(detour, abs=1e-6)
        assert r.plan.routes[0][0] == 2 and lateness(inst, r.plan).max() == 0.0


@pytest.mark.parametrize("engine", EXACT)
def test_weight_0_is_a_hard_window(engine):
    # node 2 of the square (window closing at 20 s, reached at 14.1 s at the earliest) made
    # unreachable in time: 1 m/s → 0.5 m/s doubles every leg, 28.3 s > 20 s
    slow = square(None).replace(speed=0.5)
    assert slow.replace(late_weight=[0.0, 0.0, 0.0]).late_weight is None
    hard2 = slow.replace(late_weight=[3.0, 0.0, 3.0])  # soft elsewhere, hard at node 2
    r = solve(hard2, "ca", engine, check=False)  # no precheck: the engine itself must refuse
    assert r.plan is None and r.status is Status.INFEASIBLE
    soft2 = slow.replace(late_weight=[0.0, 1.0, 0.0])
    r = solve(soft2, "ca", engine)
    ref = solve(soft2, "ca", "brute")
    assert _checked(soft2, "ca", r, Objective()) == pytest.approx(ref.objective, rel=1e-9)


@st.composite
def soft_instances(draw, fleet: bool = False):
    """Scenario A/B instances, 3–6 nodes, 1–3 robots, tight random windows and random late
    weights (0 = hard) with at least one soft window; with ``fleet`` per-robot speeds, starts
    and task lists (as tests/solvers/test_fleet_engines.py)."""
    n = draw(st.integers(3, 6 if not fleet else 5))
    k = draw(st.integers(1, min(3, n)))
    seed = draw(st.integers(0, 100_000))
    inst = generate(draw(st.sampled_from("AB")), n, k, seed=seed, allow_wait=draw(st.booleans()))
    rng = np.random.default_rng(seed)
    lo = rng.uniform(0, 15, n)
    weights = np.array(draw(st.lists(st.sampled_from([0.0, 0.25, 1.0, 2.5, 10.0]), min_size=n, max_size=n)))
    weights[draw(st.integers(0, n - 1))] = draw(st.sampled_from([0.5, 1.0, 3.0]))
    inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(4, 40, n)], 1), late_weight=weights)
    if fleet:
        robots = []
        for _ in range(k):
            speed = draw(st.sampled_from([None, 1.5, 3.0, 8.0]))
            start = tuple(rng.uniform(-60, 60, 2).round(1)) if draw(st.booleans()) else None
            tasks = sorted(draw(st.sets(st.integers(1, n), min_size=1, max_size=n))) if draw(st.booleans()) else None
            robots.append(Robot(speed=speed, start_xy=start, tasks=tasks))
        inst = inst.replace(fleet=tuple(robots))
    return inst


def _objectives():
    return st.sampled_from([Objective(), Objective("makespan"), Objective("weighted", (1.0, 0.5))])


def _agree(inst: Instance, scheme: str, objective: Objective, engines) -> None:
    if inst.allow_wait and scheme == "ca":
        scheme = "cua"  # brute's earliest-start timing is complete only for MP-CUA with waiting
    ref = solve(inst, scheme, "brute", objective=objective, check=False)
    ref_value = _checked(inst, scheme, ref, objective)
    for engine in engines:
        r = solve(inst, scheme, engine, objective=objective, seed=0, check=False)
        value = _checked(inst, scheme, r, objective)
        assert (value is None) == (ref_value is None), (engine, r, ref)
        if value is not None:
            assert value == pytest.approx(ref_value, rel=1e-6, abs=1e-6), (engine, r, ref)


@pytest.mark.slow
@SOFT
@given(inst=soft_instances(), scheme=st.sampled_from(["ca", "cua"]), objective=_objectives())
def test_exact_engines_equal_brute_with_soft_windows(inst, scheme, objective):
    _agree(inst, scheme, objective, EXACT)


@pytest.mark.slow
@SOFT
@given(inst=soft_instances(fleet=True), scheme=st.sampled_from(["ca", "cua"]), objective=_objectives())
def test_mixed_fleets_equal_brute_with_soft_windows(inst, scheme, objective):
    """CP-SAT's per-robot model (``cpsat/fleet.py``) and the robot-indexed MILP."""
    _agree(inst, scheme, objective, EXACT)


@FEW
@given(
    inst=soft_instances(),
    odd=st.floats(0.05, 7.0),
    objective=st.sampled_from(
        [
            Objective(),
            Objective("makespan"),
            Objective("weighted", (1.0, 0.37)),
            Objective("rate_aware", rate_weight=3e-3),
        ]
    ),
)
def test_the_engines_own_bound_never_exceeds_the_optimum(inst, objective, odd):
    """The bound as the engine states it (before ``solve`` caps it at the plan's objective):
    never above brute force's optimum, with weights no power of ten makes whole (CP-SAT's
    coefficient rounding) and weighted weights not exact in thousandths."""
    from beamroute.solvers.bounds import clamp_windows
    from beamroute.solvers.options import SolveOptions
    from beamroute.solvers.registry import ENGINES, params_for

    lw = np.array(inst.late_weight)
    lw[lw > 0] *= odd
    inst = inst.replace(late_weight=lw, allow_wait=inst.allow_wait and objective.kind != "rate_aware")
    scheme = "cua" if inst.allow_wait else "ca"
    ref = solve(inst, scheme, "brute", objective=objective, check=False)
    if ref.plan is None:
        return
    clamped = clamp_windows(inst, objective.kind)
    for engine in EXACT:
        if objective.kind == "rate_aware" and engine == "milp":
            continue
        r = ENGINES[engine].load()(clamped, scheme, SolveOptions(objective=objective, seed=0), params_for(engine, None))
        assert r.bound is not None and r.bound <= ref.objective + 1e-9 * max(1.0, ref.objective), (engine, r, ref)


@pytest.mark.skipif("cpsat" not in EXACT, reason="ortools not installed")
@FEW
@given(inst=soft_instances(), scheme=st.sampled_from(["ca", "cua"]), lam=st.sampled_from([1e-4, 1e-2]))
def test_cpsat_rate_aware_with_soft_windows_equals_brute(inst, scheme, lam):
    """The rate term and the lateness share one multiplier ``R`` (no waiting: brute's timing is
    optimal for rate_aware only there)."""
    inst = inst.replace(allow_wait=False)
    _agree(inst, scheme, Objective("rate_aware", rate_weight=lam), ["cpsat"])


@pytest.mark.parametrize("engine", EXACT)
def test_a_late_replan_with_anchors(engine):
    """Robot 2 (route 2, 4, 3, 5, starts 2.4 … 33.4 s, windows closing at 35 s) is held up 30 s
    at 5 s: the re-plan (the residual problem: a mixed fleet whose anchors hold the robots'
    ready times and the running service) hands 3 and 5 to robot 1 and still serves 4 and 5
    late — each engine gives brute's optimum."""
    from beamroute.operations import events_from_dict, from_plan, replan

    inst = generate("A", 5, 2, seed=2)
    inst = inst.replace(windows=np.column_stack([np.zeros(5), np.full(5, 35.0)]), late_weight=[1.0, 2.0, 0.0, 1.0, 0.5])
    start = solve(inst, "ca", "brute")
    assert start.plan is not None and start.plan.routes == ((1,), (2, 4, 3, 5))
    events = events_from_dict(
        {"format": "beamroute.events/1", "events": [{"at_s": 5.0, "type": "delay", "robot": 2, "delay_s": 30.0}]}
    )
    ref = replan(from_plan(inst, start.plan, "ca"), events, "brute")
    new = replan(from_plan(inst, start.plan, "ca"), events, engine)
    assert new.step.result.status is Status.OPTIMAL
    assert new.objective_value == pytest.approx(ref.objective_value, rel=1e-9)
    assert new.plan.routes == ref.plan.routes == ((1, 3, 5), (2, 4))
    assert lateness(new.instance, new.plan)[[3, 4]] == pytest.approx([5.8, 4.25], abs=0.01)


@pytest.mark.skipif("cpsat" not in EXACT, reason="ortools not installed")
@pytest.mark.parametrize("soft", [False, True])
def test_a_rate_aware_replan_on_cpsat(soft):
    """The residual problem is a mixed fleet: CP-SAT's per-robot model with the overlap term
    (and the lateness) gives brute's re-plan (the same routes and shift objective)."""
    from beamroute.operations import events_from_dict, from_plan, replan

    inst = generate("A", 5, 2, seed=2)
    if soft:
        inst = inst.replace(
            windows=np.column_stack([np.zeros(5), np.full(5, 35.0)]), late_weight=[1.0, 2.0, 0.0, 1.0, 0.5]
        )
    obj = Objective("rate_aware", rate_weight=0.001)
    start = solve(inst, "ca", "brute", objective=obj)
    events = events_from_dict(
        {"format": "beamroute.events/1", "events": [{"at_s": 5.0, "type": "delay", "robot": 2, "delay_s": 30.0}]}
    )
    ref = replan(from_plan(inst, start.plan, "ca", obj), events, "brute")
    new = replan(from_plan(inst, start.plan, "ca", obj), events, "cpsat")
    assert new.step.result.status in (Status.OPTIMAL, Status.FEASIBLE) and new.step.result.gap <= PROOF_GAP
    assert new.plan.routes == ref.plan.routes
    assert new.objective_value == pytest.approx(ref.objective_value, rel=1e-9)


@pytest.mark.slow
def test_the_cpsat_warm_start_works_with_soft_windows():
    """n = 10 (the warm start's smallest size) with tight windows: the heuristic's plan becomes
    the first incumbent, valid on the soft instance, valued with its lateness cost."""
    pytest.importorskip("ortools")
    inst = generate("A", 10, 3, seed=3)
    rng = np.random.default_rng(3)
    lo = rng.uniform(0, 15, 10)
    inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(4, 30, 10)], 1), late_weight=rng.choice([1.0, 2.0], 10))
    r = solve(inst, "ca", "cpsat", time_limit=60, seed=0)
    assert r.stats.warm_start_objective is not None
    assert r.plan is not None and validate(inst, r.plan, "ca") == []
    assert r.objective <= r.stats.warm_start_objective + 1e-9
    assert r.objective == pytest.approx(Objective().value(inst, r.plan))
    assert r.bound <= r.objective and r.gap <= PROOF_GAP
    assert r.plan is not None and isinstance(r.plan, Plan)
