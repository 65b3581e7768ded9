"""The CP-SAT engine plans the shift rules exactly (``beamroute.shift_rules``): resources of
capacity above 1 (a cumulative constraint), pickup–delivery pairs (one robot, pickup first,
ride limit) and optional tasks (dropped at their penalty) — hand-checked cases, and the optimum
of brute force on random small instances, for identical robots and mixed fleets."""

import math

import numpy as np
import pytest
from cpsat_checks import check
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import beamroute as br
from beamroute import Status, validate
from beamroute.instance import Instance, Robot
from beamroute.shift_rules import PickupDelivery, Resource, peak_load
from beamroute.solvers import SolveError, solve
from beamroute.solvers.cpsat.relaxation import lower_bound
from beamroute.solvers.cpsat.scaling import _prepare
from beamroute.solvers.registry import ENGINES
from conftest import examples, line_instance

REL = 1e-6


def _dock(**kw):
    """Nodes at x = 10, 11, 12 m (1 m/s, service 5 s), three robots, all three in a dock of
    capacity 2: each robot serves one node, straight from the depot."""
    return line_instance([10.0, 11.0, 12.0], robots=3, service=5.0, **kw).replace(
        resources=(Resource("dock", 2, (1, 2, 3)),)
    )


def _load(inst, plan, res):
    """The most services of ``res`` at once in ``plan``."""
    t = plan.service_start(inst.n)
    return peak_load([(t[v], t[v] + inst.service[v - 1]) for v in res.nodes if not math.isnan(t[v])], 1e-6)[0]


def test_cpsat_declares_every_shift_rule():
    assert ENGINES["cpsat"].capabilities.shift_rules == {"resources", "pickup_delivery", "optional"}


def test_capacity_two_dock_staggers_three_simultaneous_services():
    # without waiting the three services [10, 15), [11, 16), [12, 17) overlap: no plan
    assert solve(_dock(), "cua", "cpsat").status is Status.INFEASIBLE
    # with waiting one robot starts later: node 1 at 16 s or node 2 at 15 s (back at 31 s),
    # not node 3 (back at 32 s); without the dock the makespan is 29 s
    inst = _dock(allow_wait=True)
    free = solve(inst.replace(resources=()), "cua", "cpsat", objective="makespan")
    assert free.status is Status.OPTIMAL and free.objective == pytest.approx(29.0)
    for scheme in ("ca", "cua"):
        r = solve(inst, scheme, "cpsat", objective="makespan")
        check(inst, r, scheme)
        assert r.status is Status.OPTIMAL and r.objective == pytest.approx(31.0, abs=1e-6)
        assert _load(inst, r.plan, inst.resources[0]) == 2
    tt = solve(inst, "cua", "cpsat")  # waiting is free for travel time: the same 66 s
    assert tt.status is Status.OPTIMAL and tt.objective == pytest.approx(66.0) and validate(inst, tt.plan, "cua") == []


def test_capacity_two_dock_without_waiting_matches_brute():
    # a fourth node at x = 30 m: apart, {1}, {2}, {3, 4} (102 s) serves the dock three at once;
    # the dock's windows close at 20 s, so one robot serves two dock nodes in a row: {1}, {2, 3},
    # {4} (104 s)
    inst = line_instance([10.0, 11.0, 12.0, 30.0], robots=3, service=5.0).replace(
        resources=(Resource("dock", 2, (1, 2, 3)),), windows=np.array([[0.0, 20.0]] * 3 + [[0.0, 1000.0]])
    )
    assert solve(inst.replace(resources=()), "cua", "cpsat").objective == pytest.approx(102.0)
    for scheme in ("ca", "cua"):
        r, b = solve(inst, scheme, "cpsat"), solve(inst, scheme, "brute")
        check(inst, r, scheme)
        assert r.status is b.status is Status.OPTIMAL
        assert r.objective == pytest.approx(104.0) and b.objective == pytest.approx(104.0)
        assert sorted(r.plan.routes) == [(1,), (2, 3), (4,)]


def test_back_to_back_services_at_one_spot_share_the_dock():
    # nodes 1 and 2 at one spot, served back to back by one robot while another serves node 3
    # next to them: the dock never holds more than 2 (1 ends as 2 starts), although with these
    # inexact durations (E > 0) the integer model's margin would make 1 and 2 overlap
    xy = np.array([[7.31234, 3.1], [7.31234, 3.1], [7.6, 2.9], [1.0, 0.0]])
    inst = Instance(
        xy=xy,
        service=np.array([5.0123457, 5.0123457, 12.03, 1.0]),
        windows=np.tile([0.0, 200.0], (4, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 200.0]),
        robots=3,
        speed=1.0371,
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), dtype=int),
    ).replace(resources=(Resource("dock", 2, (1, 2, 3)),))
    assert _prepare(inst, "cua").E > 0
    r, b = solve(inst, "cua", "cpsat", objective="makespan"), solve(inst, "cua", "brute", objective="makespan")
    check(inst, r, "cua")
    assert r.status is b.status is Status.OPTIMAL and r.objective == pytest.approx(b.objective, rel=REL)
    assert (1, 2) in r.plan.routes


def _pair(ride=None, **kw):
    """Pickup at x = 10, delivery at x = −10, a third node at x = 20 (1 m/s, service 1 s), two
    robots: apart the robots would serve {1, 3} and {2} (60 s); as a pair 1 and 2 share a robot."""
    return line_instance([10.0, -10.0, 20.0], robots=2, **kw).replace(pickup_delivery=(PickupDelivery(1, 2, ride),))


def test_pair_is_served_by_one_robot_pickup_first():
    inst = _pair()
    assert solve(inst.replace(pickup_delivery=()), "ca", "cpsat").objective == pytest.approx(60.0)
    r = solve(inst, "ca", "cpsat")
    check(inst, r, "ca")
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(80.0)
    assert sorted(r.plan.routes) == [(1, 2), (3,)]  # pickup 1 first, then delivery 2
    back = solve(inst.replace(pickup_delivery=(PickupDelivery(2, 1),)), "ca", "cpsat")
    assert back.status is Status.OPTIMAL and sorted(back.plan.routes) == [(2, 1), (3,)]


def test_ride_limit_at_and_below_the_ride():
    # the load rides from 11 s (pickup served) to 31 s (delivery starts): 20 s
    at = solve(_pair(ride=20.0), "ca", "cpsat")
    assert at.status is Status.OPTIMAL and at.objective == pytest.approx(80.0)
    assert solve(_pair(ride=19.0), "ca", "cpsat").status is Status.INFEASIBLE
    # with waiting the robot may wait before the pickup, never shorten the ride below 20 s
    assert solve(_pair(ride=19.0, allow_wait=True), "ca", "cpsat").status is Status.INFEASIBLE


def _detour(penalty):
    """One robot, nodes at x = 10 and 20 (1 m/s): node 2 costs a 20 s detour."""
    return line_instance([10.0, 20.0]).replace(penalty=np.array([np.inf, penalty]))


@pytest.mark.parametrize(
    "objective, penalty, routes, value",
    [
        ("travel_time", 15.0, ((1,),), 20.0 + 15.0),  # dropped: 15 s < the 20 s detour
        ("travel_time", 25.0, ((1, 2),), 40.0),
        ("makespan", 15.0, ((1,),), 21.0 + 15.0),  # back at 21 s, or at 42 s with node 2
        ("makespan", 25.0, ((1, 2),), 42.0),
    ],
)
def test_optional_node_is_dropped_only_below_its_detour(objective, penalty, routes, value):
    inst = _detour(penalty)
    r = solve(inst, "ca", "cpsat", objective=objective)
    check(inst, r, "ca")
    assert r.status is Status.OPTIMAL and r.plan.routes == routes
    assert r.objective == pytest.approx(value) and r.bound <= r.objective + 1e-9
    assert r.plan.dropped(inst) == ((2,) if routes == ((1,),) else ())


def test_optional_node_no_robot_reaches_in_time_is_dropped():
    inst = _detour(7.0).replace(windows=np.array([[0.0, 1000.0], [0.0, 5.0]]))
    r = solve(inst, "ca", "cpsat")
    assert r.status is Status.OPTIMAL and r.plan.routes == ((1,),) and r.objective == pytest.approx(27.0)
    mandatory = inst.replace(penalty=None)
    assert solve(mandatory, "ca", "cpsat").status is Status.INFEASIBLE


def test_dropped_node_collides_with_nothing():
    # two robots, nodes 1 and 2 at the same distance conflict (MP-CA); node 3 far away is
    # optional: dropping 2 and 3 is cheaper than serving 3 with the robot that avoids 2
    inst = line_instance([10.0, -10.0, 100.0], robots=2, pairs=[(1, 2)], service=5.0).replace(
        penalty=np.array([np.inf, 30.0, 30.0])
    )
    r, b = solve(inst, "ca", "cpsat"), solve(inst, "ca", "brute")
    check(inst, r, "ca")
    assert r.status is b.status is Status.OPTIMAL and r.objective == pytest.approx(b.objective, rel=REL)


def test_initial_routes_may_leave_optional_nodes_out():
    inst = _detour(15.0)
    r = solve(inst, "ca", "cpsat", initial=[[1]])
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(35.0)
    with pytest.raises(SolveError, match="optional tasks may be left out"):
        solve(inst.replace(penalty=np.array([15.0, np.inf])), "ca", "cpsat", initial=[[1]])


def test_relaxation_bound_counts_drops():
    # every node served would cost 40 s; the optimum drops node 2 at 15 s: 35 s
    inst = _detour(15.0)
    lb = lower_bound(inst, "ca", time_limit=5.0)
    assert lb.proven and lb.bound == pytest.approx(35.0, abs=1e-6) and lb.bound <= 35.0 + 1e-9
    paired = _pair()
    assert lower_bound(paired, "ca", time_limit=5.0).bound == pytest.approx(80.0, abs=1e-6)


def test_penalties_too_large_for_the_integer_objective_are_refused():
    inst = line_instance([10.0, 20.0, 30.0]).replace(penalty=np.full(3, 1e9))
    assert solve(inst, "ca", "cpsat").status is Status.OPTIMAL  # travel time: 1e15 units a node
    with pytest.raises(SolveError, match="drop penalties"):
        solve(inst, "ca", "cpsat", objective="weighted", weights=(1.0, 0.5))


def test_mixed_fleet_pair_and_drop():
    # robot 1 is fast but may not serve node 3; the pair (1, 2) goes with one robot
    inst = _pair().replace(fleet=(Robot(speed=2.0, tasks=(1, 2)), Robot()), penalty=np.array([np.inf, np.inf, 25.0]))
    for scheme in ("ca", "cua"):
        r, b = solve(inst, scheme, "cpsat"), solve(inst, scheme, "brute")
        check(inst, r, scheme)
        assert r.status is b.status is Status.OPTIMAL
        assert r.objective == pytest.approx(b.objective, rel=REL)


def test_mixed_fleet_dock_staggers_with_waiting():
    inst = _dock(allow_wait=True).replace(fleet=(Robot(), Robot(), Robot(speed=2.0)))
    r = solve(inst, "cua", "cpsat", objective="makespan")
    check(inst, r, "cua")
    assert r.status is Status.OPTIMAL and _load(inst, r.plan, inst.resources[0]) <= 2


# ----------------------------------------------------------------- property: the optimum of brute
@st.composite
def ruled(draw):
    """A random small instance (n ≤ 6, 1–3 robots, no waiting) with a capacity-2 resource, a
    pickup–delivery pair (a ride limit or not), random optional penalties and sometimes windows,
    a shorter horizon or a mixed fleet."""
    n = draw(st.integers(3, 6))
    k = draw(st.integers(1, min(3, n)))
    inst = br.generate(draw(st.sampled_from(["A", "B"])), n, k, seed=draw(st.integers(0, 10_000)))
    inst = inst.replace(service=np.full(n, draw(st.sampled_from([5.0, 10.0]))))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if draw(st.integers(0, 2)) == 0:
        lo = rng.uniform(0, 20, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(20, 60, n)], 1))
    if draw(st.integers(0, 2)) == 0:
        inst = inst.replace(depot_window=[0.0, draw(st.sampled_from([60.0, 90.0]))])
    members = draw(st.lists(st.integers(1, n), min_size=2, max_size=n, unique=True))
    p, d = draw(st.lists(st.integers(1, n), min_size=2, max_size=2, unique=True))
    ride = draw(st.one_of(st.none(), st.floats(0.0, 40.0)))
    pen = np.where(rng.random(n) < 0.4, np.inf, rng.uniform(0.0, 40.0, n))
    pen[d - 1] = pen[p - 1]  # a pair is optional as a whole
    inst = inst.replace(
        resources=(Resource("dock", 2, tuple(members)),),
        pickup_delivery=(PickupDelivery(p, d, ride),),
        penalty=None if np.isinf(pen).all() else pen,
    )
    if k > 1 and draw(st.integers(0, 3)) == 0:
        inst = inst.replace(fleet=tuple(Robot(speed=draw(st.sampled_from([0.5, 1.0, 2.0]))) for _ in range(k)))
    return inst


@settings(
    max_examples=examples(60),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(ruled(), st.sampled_from(["ca", "cua"]))
def test_optimum_equals_brute(inst, scheme):
    cp = solve(inst, scheme, "cpsat", time_limit=5.0)
    check(inst, cp, scheme)
    bf = solve(inst, scheme, "brute", time_limit=5.0)
    conclusive = (Status.OPTIMAL, Status.INFEASIBLE)
    if cp.status not in conclusive or bf.status not in conclusive:
        return  # a time limit: nothing proven to compare
    assert cp.status is bf.status, (cp.message, bf.message)
    if cp.status is Status.OPTIMAL:
        assert cp.objective == pytest.approx(bf.objective, rel=REL, abs=1e-9)
