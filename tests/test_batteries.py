"""Batteries and charging stops: the validator on hand-built plans, an independent energy
check, and the charging stops every engine's plan gets (``beamroute.solvers.charge_stops``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.battery import Battery, Charge, Charger
from beamroute.charging import charger_conflicts, route_timeline
from beamroute.instance import Instance, InstanceError, generate
from beamroute.plan import Plan
from beamroute.solvers import solve
from beamroute.solvers.result import Status
from beamroute.verify.plan_checks import validate


def line(wait: bool = False, wh_per_m: float = 0.25, capacity: int = 1, robots: int = 1, **kw) -> Instance:
    """Nodes at x = 10 and 20 m on a line from the depot at 0, 1 m/s, 1 s services; a battery
    of 10 Wh with a 1 Wh reserve; a 3600 W charger at node 1 (1 Wh per second)."""
    return Instance(
        xy=[[10.0, 0.0], [20.0, 0.0]] if robots == 1 else [[10.0, 0.0], [20.0, 0.0], [10.0, 1.0], [20.0, 1.0]],
        service=[1.0] * (2 if robots == 1 else 4),
        windows=[[0.0, 1000.0]] * (2 if robots == 1 else 4),
        depot_xy=[0.0, 0.0],
        depot_window=[0.0, 1000.0],
        robots=robots,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=np.int64),
        allow_wait=wait,
        batteries=(Battery(capacity_wh=10.0, initial_wh=10.0, reserve_wh=1.0, wh_per_m=wh_per_m),) * robots,
        chargers=(Charger("dock", (10.0, 0.0), rate_w=3600.0, capacity=capacity, node=1),),
        **kw,
    )


def charged_plan(inst: Instance, routes, charges) -> Plan:
    """The plan following ``routes`` with ``charges`` (stated start on arrival), its times and
    energies recomputed."""
    starts, backs, out = [], [], []
    for k, r in enumerate(routes):
        probe = route_timeline(inst, k, r, [0.0] * len(r), charges[k])
        starts.append(probe.starts)
        backs.append(probe.back)
        out.append(probe.charges)
    return Plan(tuple(map(tuple, routes)), tuple(starts), tuple(backs), tuple(out))


def independent_energy(inst: Instance, plan: Plan, k: int) -> list[float]:
    """Robot k's energy after every arc, service and charge, recomputed here from positions
    alone (euclidean travel): a second implementation of the battery rule of docs/formats.md."""
    bat = inst.batteries[k]
    pts = {0: inst.depot_xy, **{v: inst.xy[v - 1] for v in range(1, inst.n + 1)}}
    E, trace, here = bat.initial_wh, [bat.initial_wh], np.asarray(inst.depot_xy)
    stops: list[tuple[str, object]] = []
    route, cs = plan.routes[k], sorted(plan.route_charges(k), key=lambda c: (c.after, c.start))
    for pos in range(len(route) + 1):
        stops += [("charge", c) for c in cs if c.after == pos]
        if pos < len(route):
            stops.append(("node", route[pos]))
    stops.append(("end", None))
    for kind, what in stops:
        to = (
            np.asarray(inst.chargers[what.charger].xy)
            if kind == "charge"
            else np.asarray(pts[what])
            if kind == "node"
            else np.asarray(inst.depot_xy)
        )
        E -= bat.wh_per_m * float(np.hypot(*(to - here)))
        trace.append(E)
        here = to
        if kind == "node":
            E -= bat.wh_per_service_s * float(inst.service[what - 1])
            trace.append(E)
        elif kind == "charge":
            E = min(bat.capacity_wh, E + inst.chargers[what.charger].rate_w * (what.end - what.start) / 3600.0)
            trace.append(E)
    return trace


# ------------------------------------------------------------------ the validator
def test_hand_computed_charge_times_and_energy():
    inst = line()
    plan = charged_plan(inst, [(1, 2)], [[Charge(0, 1, 0.0, 1.0, 0.0)]])
    assert plan.start == ((10.0, 22.0),) and plan.returns == (43.0,)
    (c,) = plan.charges[0]
    assert (c.start, c.end, c.wh) == (11.0, 12.0, 1.0)
    assert validate(inst, plan) == []
    assert independent_energy(inst, plan, 0) == pytest.approx([10, 7.5, 7.5, 7.5, 8.5, 6.0, 6.0, 1.0])


def test_the_same_plan_without_its_charge_fails():
    inst = line()
    plan = charged_plan(inst, [(1, 2)], [[Charge(0, 1, 0.0, 1.0, 0.0)]])
    bare = Plan.from_routes(inst, plan.routes)
    (v,) = validate(inst, bare)
    assert v.kind == "energy" and "0.000000 Wh" in v.message and "reserve 1" in v.message


def test_a_charge_that_claims_more_energy_fails():
    inst = line()
    plan = charged_plan(inst, [(1, 2)], [[Charge(0, 1, 0.0, 1.0, 0.0)]])
    c = plan.charges[0][0]
    lying = plan.with_charges([[Charge(c.charger, c.after, c.start, c.end, 2.0)]])
    assert [v.kind for v in validate(inst, lying)] == ["charge"]


def test_a_charge_stated_before_the_robot_arrives_fails():
    inst = line()
    plan = charged_plan(inst, [(1, 2)], [[Charge(0, 1, 0.0, 1.0, 0.0)]])
    c = plan.charges[0][0]
    early = plan.with_charges([[Charge(0, 1, c.start - 0.5, c.end - 0.5, c.wh)]])
    kinds = {v.kind for v in validate(inst, early)}
    assert "timing" in kinds


@pytest.mark.parametrize(
    "bad, words",
    [
        (Charge(3, 1, 11.0, 12.0, 1.0), "not one of the 1"),
        (Charge(0, 5, 11.0, 12.0, 1.0), "outside 0..2"),
        (Charge(0, 1, 11.0, 11.0, 0.0), "not a positive stay"),
        (Charge(0, 1, math.nan, 12.0, 1.0), "not a positive stay"),
    ],
)
def test_malformed_charges_are_reported(bad, words):
    inst = line()
    plan = Plan(((1, 2),), ((10.0, 22.0),), (43.0,), ((bad,),))
    vs = validate(inst, plan)
    assert any(v.kind == "charge" and words in v.message for v in vs)


def test_a_charger_holds_at_most_its_capacity():
    two = dict(robots=2)
    routes = [(1, 2), (3, 4)]
    charges = [[Charge(0, 1, 0.0, 3.0, 0.0)], [Charge(0, 1, 0.0, 3.0, 0.0)]]
    one = line(**two)
    plan = charged_plan(one, routes, charges)
    assert any(v.kind == "charge" and "capacity 1" in v.message for v in validate(one, plan))
    both = line(capacity=2, **two)
    assert validate(both, charged_plan(both, routes, charges)) == []


def test_a_robot_queues_for_a_busy_charger_unless_the_charger_has_no_queue():
    # no waiting: services start on arrival. Robot 1 charges at node 1 from 11 to 14 s; robot 2
    # is at the charger at 12.05 s (node 3 at (10, 1) served 10.05..11.05, 1 m away) and waits
    # until 14 s: its charge 14..17 s, then node 4 at (20, 1) is sqrt(101) m on
    inst = line(robots=2)
    charges = [[Charge(0, 1, 0.0, 3.0, 0.0)], [Charge(0, 1, 14.0, 17.0, 0.0)]]
    plan = charged_plan(inst, [(1, 2), (3, 4)], charges)
    (a,), (b,) = plan.charges
    assert (a.start, a.end) == (11.0, 14.0) and (b.start, b.end) == (14.0, 17.0)
    assert plan.start[1][1] == pytest.approx(17.0 + math.hypot(10, 1))
    assert validate(inst, plan) == []
    no_queue = inst.replace(chargers=(dataclasses.replace(inst.chargers[0], queue=False),))
    late = charged_plan(no_queue, [(1, 2), (3, 4)], charges)
    assert late.charges[1][0].start == pytest.approx(11.0 + 1.0 + 0.05, abs=0.01)  # on arrival
    assert any(v.kind == "charge" and "capacity 1" in v.message for v in validate(no_queue, late))


def test_a_charge_collides_with_a_conflicting_service_under_ca_only():
    base = line(robots=2)
    inst = base.replace(chargers=(Charger("dock", (10.0, 0.0), rate_w=3600.0, node=1, conflicts=(3,)),))
    assert charger_conflicts(inst)[0] == ((3,),)
    # robot 1 charges 11..12 at the dock; robot 2 serves node 3 from 10.05 to 11.05 and 4 later
    plan = charged_plan(inst, [(1, 2), (3, 4)], [[Charge(0, 1, 0.0, 1.0, 0.0)], []])
    kinds = [v.kind for v in validate(inst, plan, "ca")]
    assert "collision" in kinds
    assert "collision" not in [v.kind for v in validate(inst, plan, "cua")]


def test_a_charger_at_a_node_inherits_its_conflict_partners():
    inst = line(robots=2).replace(conflicts=np.array([[1, 3], [2, 4]]))
    assert charger_conflicts(inst) == (((3,),), ((),))


def test_charger_conflicts_follow_the_conflict_model():
    inst = generate("A", nodes=8, robots=2, seed=1)
    near = inst.xy[0]
    inst = inst.replace(
        batteries=(Battery(50.0, 50.0, 5.0, 0.1),) * 2,
        chargers=(Charger("c", (float(near[0]), float(near[1])), 500.0),),
    )
    partners_of_1 = {int(j) for i, j in inst.conflicts if i == 1} | {int(i) for i, j in inst.conflicts if j == 1}
    # a charger on node 1's spot is served like node 1 by the model (plus node 1 itself if the
    # model pairs two points in one place)
    assert partners_of_1 <= set(charger_conflicts(inst)[0][0]) <= partners_of_1 | {1}


# ------------------------------------------------------------------ the charging stops
@pytest.mark.parametrize("solver", ["brute", "cpsat", pytest.param("heuristic", marks=pytest.mark.slow), "auto"])
@pytest.mark.parametrize("wait", [False, True])
def test_every_engine_plans_the_charge_the_line_needs(solver, wait):
    inst = line(wait=wait)
    scheme = "cua" if solver == "brute" and wait else "ca"  # brute has no MP-CA with waiting
    res = solve(inst, scheme, solver, time_limit=5, seed=0)
    assert res.status is Status.FEASIBLE, res.message
    assert validate(inst, res.plan, scheme) == []
    assert sum(map(len, res.plan.charges)) >= 1
    assert min(independent_energy(inst, res.plan, 0)) >= 1.0 - 1e-6
    assert "charging stop" in res.message
    # with waiting the engine's bound of the battery-free instance; without, the quick bound
    # (removing a charge moves later services earlier): 40 s, the line's travel, either way
    assert res.bound == pytest.approx(40.0) and res.bound <= res.objective + 1e-9


def test_a_battery_large_enough_needs_no_charge_and_keeps_the_optimum():
    inst = line(wait=True, wh_per_m=0.1)
    res = solve(inst, "ca", "cpsat", time_limit=5)
    assert res.status is Status.OPTIMAL and res.plan.charges == ()
    assert res.objective == pytest.approx(40.0)


def test_no_charger_and_too_small_a_battery_is_no_plan_with_the_reason():
    inst = line().replace(chargers=())
    res = solve(inst, "ca", "heuristic", time_limit=2)
    assert res.plan is None and res.status is Status.TIME_LIMIT_NO_SOLUTION
    assert "no charger" in res.message and "robot 1" in res.message


@st.composite
def battery_instances(draw):
    n = draw(st.integers(3, 6))
    robots = draw(st.integers(1, 2))
    seed = draw(st.integers(0, 10_000))
    wait = draw(st.booleans())
    inst = generate("A", nodes=n, robots=robots, seed=seed, allow_wait=wait)
    cap = draw(st.floats(8.0, 30.0))
    per_m = draw(st.floats(0.05, 0.4))
    rng = np.random.default_rng(seed)
    chargers = tuple(
        Charger(f"c{c}", (float(x), float(y)), rate_w=draw(st.floats(500.0, 5000.0)), capacity=draw(st.integers(1, 2)))
        for c, (x, y) in enumerate(rng.uniform(-20, 20, size=(draw(st.integers(1, 2)), 2)))
    )
    return inst.replace(
        batteries=(Battery(cap, cap, 0.1 * cap, per_m, draw(st.floats(0.0, 0.2))),) * robots, chargers=chargers
    )


@pytest.mark.slow
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=battery_instances(), solver=st.sampled_from(["brute", "cpsat", "heuristic"]))
def test_every_plan_with_charges_is_valid_and_never_below_reserve(inst, solver):
    scheme = "cua" if solver == "brute" and inst.allow_wait else "ca"  # brute has no MP-CA with waiting
    res = solve(inst, scheme, solver, time_limit=1, seed=0)
    if res.plan is None:
        assert res.status in (Status.TIME_LIMIT_NO_SOLUTION, Status.INFEASIBLE), res.message
        return
    assert validate(inst, res.plan, scheme) == []
    for k in range(inst.robots):
        assert min(independent_energy(inst, res.plan, k)) >= inst.batteries[k].reserve_wh - 1e-6
    # the charging stops never beat the plan without batteries
    free = solve(inst.replace(batteries=None), scheme, "brute" if solver == "brute" else "cpsat", time_limit=5)
    if free.status is Status.OPTIMAL and inst.allow_wait:
        assert res.objective >= free.objective - 1e-6


def test_a_charger_outside_every_cell_is_refused_when_the_instance_is_built():
    inst = generate("A", nodes=4, robots=1, seed=0)
    with pytest.raises(InstanceError, match=r"outside every cell"):
        inst.replace(chargers=(Charger("far", (5000.0, 5000.0), 500.0),))
