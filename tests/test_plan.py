import pytest

from beamroute import Plan, collisions, validate
from beamroute.plan import PlanError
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
