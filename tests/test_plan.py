import pytest

from beamroute import Plan, collisions, validate
from beamroute.plan import PlanError, recomputed_times, robot_travel
from conftest import line_instance


def kinds(v):
    return sorted({x.kind for x in v})


def test_from_routes_no_wait_times():
    inst = line_instance([3.0, 5.0, 10.0], robots=2, service=1.0, speed=1.0)
    plan = Plan.from_routes(inst, [[1, 2], [3]])
    assert plan.start == ((3.0, 6.0), (10.0,))
    assert plan.returns == (12.0, 21.0)
    assert plan.travel_time(inst) == pytest.approx(10.0 + 20.0)
    assert validate(inst, plan, "ca") == []


def test_validator_catches_every_kind():
    inst = line_instance([3.0, 5.0, 10.0], robots=2, service=1.0, window=(0.0, 100.0), depot_window=(0, 100))
    good = Plan.from_routes(inst, [[1, 2], [3]])
    assert validate(inst, good) == []
    # a node missing and one twice
    bad = Plan.from_routes(inst, [[1, 1], [3]])
    v = validate(inst, bad)
    assert kinds(v) == ["coverage", "timing"] or "coverage" in kinds(v)
    assert any("node 2 is not visited" in x.message for x in v)
    assert any("visited 2 times" in x.message for x in v)
    # wrong number of robots, empty route
    assert "robots" in kinds(validate(inst, Plan.from_routes(inst, [[1, 2, 3]])))
    assert "robots" in kinds(validate(inst, Plan.from_routes(inst, [[1, 2, 3], []])))
    # unknown node
    odd = Plan(((1, 2, 7), (3,)), ((3.0, 6.0, 9.0), (10.0,)), (20.0, 21.0))
    assert "unknown_node" in kinds(validate(inst, odd))
    # a start time that does not follow from the route (no waiting)
    shifted = Plan(good.routes, ((3.0, 6.5), (10.0,)), (12.5, 21.0))
    assert kinds(validate(inst, shifted)) == ["timing"]
    # a window violation
    tight = line_instance([3.0, 5.0, 10.0], robots=2, service=1.0, window=(0.0, 5.0), depot_window=(0, 100))
    assert kinds(validate(tight, Plan.from_routes(tight, [[1, 2], [3]]))) == ["window"]
    # back at the depot too late
    short = line_instance([3.0, 5.0, 10.0], robots=2, service=1.0, window=(0.0, 100.0), depot_window=(0, 15))
    assert kinds(validate(short, Plan.from_routes(short, [[1, 2], [3]]))) == ["return"]
    # all at once: every violation is returned, not just the first
    # (windows are judged on the recomputed times: node 3 is reached at 11 s whatever is stated)
    v = validate(tight, Plan(((1, 1, 3),), ((3.0, 99.0, 4.0),), (200.0,)))
    assert {"robots", "coverage", "timing", "window"} <= set(kinds(v))


def test_collisions_and_ca_scheme():
    # node 1 at x=3 served [3, 4), node 3 at x=3.5 served [3.5, 4.5) by another robot: overlap 0.5
    inst = line_instance([3.0, 5.0, 3.5], robots=2, service=1.0, pairs=[(1, 3)])
    plan = Plan.from_routes(inst, [[1, 2], [3]])
    col = collisions(inst, plan)
    assert len(col) == 1 and col[0].nodes == (1, 3) and col[0].robots == (1, 2)
    assert col[0].overlap == pytest.approx(0.5)
    assert kinds(validate(inst, plan, "ca")) == ["collision"]
    assert validate(inst, plan, "cua") == []
    # touching intervals are not a collision
    inst2 = line_instance([3.0, 5.0, 4.0], robots=2, service=1.0, pairs=[(1, 3)])
    assert collisions(inst2, Plan.from_routes(inst2, [[1, 2], [3]])) == []


def test_allow_wait_semantics():
    inst = line_instance([3.0, 5.0], robots=1, service=1.0, window=(10.0, 100.0), allow_wait=True)
    plan = Plan.from_routes(inst, [[1, 2]])
    assert plan.start == ((10.0, 13.0),)
    assert validate(inst, plan) == []
    early = Plan(((1, 2),), ((2.0, 13.0),), (18.0,))
    assert "timing" in kinds(validate(inst, early))


def test_from_routes_refuses_unknown_nodes():
    inst = line_instance([3.0, 5.0], robots=1)
    with pytest.raises(PlanError):
        Plan.from_routes(inst, [[1, 9]])


def _drifted(plan, per_stop):
    """``plan`` with the k-th start of each route (and its return) moved ``(k + 1)·per_stop`` s."""
    start = tuple(tuple(t + (q + 1) * per_stop for q, t in enumerate(s)) for s in plan.start)
    returns = tuple(ret + (len(s) + 1) * per_stop for s, ret in zip(plan.start, plan.returns))
    return Plan(plan.routes, start, returns)


@pytest.mark.parametrize("wait", [False, True])
def test_drift_within_tolerance_per_stop_does_not_accumulate(wait):
    # 1,000 stops, each stated 0.9 µs later than the one before allows: every step is within the
    # 1 µs tolerance, the route as a whole is 0.9 ms off, so (from the second stop on) it fails
    n = 1000
    inst = line_instance(
        [float(x) for x in range(1, n + 1)],
        robots=1,
        service=1.0,
        window=(0.0, 1e5),
        depot_window=(0.0, 1e5),
        allow_wait=wait,
    )
    good = Plan.from_routes(inst, [list(range(1, n + 1))])
    assert validate(inst, good) == []
    early = _drifted(good, -0.9e-6)  # too early: both rules refuse it
    v = validate(inst, early)
    assert kinds(v) == ["timing"] and len(v) == n  # n − 1 starts and the return
    assert "robot 1 starts node 2" in v[0].message and "tolerance 1e-06 s" in v[0].message
    late = _drifted(good, 0.9e-6)  # later: no-wait refuses it; waiting makes the starts decisions
    assert (validate(inst, late) == []) is wait
    assert validate(inst, _drifted(good, 0.4e-6 / n)) == []  # the whole drift below tolerance: fine


@pytest.mark.slow
def test_5000_stop_route_drifting_1_microsecond_per_stop_fails():
    n = 5000
    inst = line_instance(
        [float(x % 50) for x in range(n)], robots=1, service=1.0, window=(0.0, 1e6), depot_window=(0.0, 1e6)
    )
    good = Plan.from_routes(inst, [list(range(1, n + 1))])
    assert validate(inst, good) == []
    bad = validate(inst, _drifted(good, 1e-6))
    assert kinds(bad) == ["timing"] and len(bad) == n


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_times_are_violations(value):
    inst = line_instance(
        [3.0, 5.0, 10.0], robots=2, service=1.0, window=(0.0, 5.0), depot_window=(0, 100), pairs=[(1, 3)]
    )
    good = Plan.from_routes(inst, [[1, 2], [3]])
    nan_start = Plan(good.routes, ((value, value), (value,)), good.returns)
    v = validate(inst, nan_start)
    assert sum("not a finite time" in x.message for x in v) == 3
    assert "window" in kinds(v)  # node 3 is reached at 10 s, outside [0, 5], whatever is stated
    nan_return = Plan(good.routes, good.start, (value, good.returns[1]))
    assert [x.message for x in validate(inst, nan_return) if x.kind == "timing"] == [
        f"robot 1 returns at {value!r}, not a finite time"
    ]
    wait = inst.replace(allow_wait=True)
    assert "timing" in kinds(validate(wait, nan_start))


def test_windows_returns_and_collisions_are_judged_on_recomputed_times():
    # node 1 at x=3 served [3, 4), node 3 at x=3.5 by robot 2 served [3.5, 4.5): a collision,
    # which a forged start of node 3 at 10 s cannot hide (the start is reported, the collision too)
    inst = line_instance([3.0, 5.0, 3.5], robots=2, service=1.0, pairs=[(1, 3)], window=(0.0, 50.0))
    real = Plan.from_routes(inst, [[1, 2], [3]])
    forged = Plan(real.routes, (real.start[0], (10.0,)), (real.returns[0], 17.0))
    assert kinds(validate(inst, forged, "ca")) == ["collision", "timing"]
    # a route that is back after l_0 but claims an early return
    short = line_instance([3.0, 5.0], robots=1, service=1.0, depot_window=(0.0, 11.0))
    plan = Plan.from_routes(short, [[1, 2]])  # back at 12 s
    assert kinds(validate(short, Plan(plan.routes, plan.start, (10.0,)))) == ["return", "timing"]


def test_waiting_starts_are_decisions_and_returns_must_follow():
    inst = line_instance([3.0, 5.0], robots=1, service=1.0, window=(0.0, 100.0), allow_wait=True)
    plan = Plan(((1, 2),), ((7.0, 20.0),), (26.0,))  # waits 4 s at node 1 and 12 s at node 2
    assert validate(inst, plan) == []
    assert recomputed_times(inst, 0, [1, 2], [7.0, 20.0]) == ([7.0, 20.0], 26.0)
    assert recomputed_times(inst, 0, [1, 2], [float("nan"), 0.0]) == ([3.0, 6.0], 12.0)  # no decision: no wait
    late_return = Plan(plan.routes, plan.start, (30.0,))  # a return must be the real one, waiting or not
    assert kinds(validate(inst, late_return)) == ["timing"]
    assert robot_travel(inst, 0) is inst.travel


@pytest.mark.parametrize("node", [1.9, "2", True, None])
def test_plan_node_numbers_must_be_whole_numbers(node):
    with pytest.raises(PlanError, match="whole numbers"):
        Plan(((1, node),), ((3.0, 6.0),), (12.0,))
    assert Plan(((1, 2.0),), ((3.0, 6.0),), (12.0,)).routes == ((1, 2),)  # an integral float is that integer


@pytest.mark.parametrize("t", ["3.0", True, None])
def test_plan_times_must_be_numbers(t):
    with pytest.raises(PlanError, match="numbers of seconds"):
        Plan(((1,),), ((t,),), (12.0,))
