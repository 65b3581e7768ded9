"""The state at time t, checked by hand on a three-node plan (tests/operations/helpers.py)."""

from __future__ import annotations

import math

import pytest

from beamroute.operations import from_plan, state_at

from .helpers import small, small_plan


@pytest.fixture
def sched():
    inst = small(pairs=())
    return from_plan(inst, small_plan(inst), "cua")


def test_the_plan_by_hand(sched):
    assert sched.plan.start == ((10.0, 25.0), (10.0,))
    assert sched.plan.returns == (50.0, 25.0)
    assert sched.travel_time == pytest.approx(40.0 + 20.0)


def test_in_service(sched):
    r1, r2 = state_at(sched.instance, sched.tracks, 12.0)
    assert (r1.doing, r1.node, r1.done, r1.left, r1.xy, r1.free_at) == ("in_service", 1, (1,), (2,), (10.0, 0.0), 15.0)
    assert (r2.doing, r2.node, r2.done, r2.left, r2.xy) == ("in_service", 3, (3,), (), (0.0, 10.0))


def test_on_a_leg(sched):
    r1, r2 = state_at(sched.instance, sched.tracks, 20.0)
    assert (r1.doing, r1.node, r1.done, r1.left) == ("travelling", 2, (1,), (2,))
    assert r1.fraction == pytest.approx(0.5) and r1.xy == pytest.approx((15.0, 0.0)) and r1.free_at == 20.0
    # robot 2 drives home from (0, 10): 10 s, half of it done
    assert (r2.doing, r2.node, r2.done) == ("travelling", None, (3,))
    assert r2.xy == pytest.approx((0.0, 5.0)) and r2.fraction == pytest.approx(0.5)


def test_before_the_start_and_after_the_end(sched):
    inst = small(pairs=()).replace(depot_window=[5.0, 1000.0])
    s = from_plan(inst, small_plan(inst), "cua")
    r1, _ = state_at(inst, s.tracks, 1.0)
    assert (r1.doing, r1.done, r1.left, r1.free_at) == ("idle", (), (1, 2), 5.0)
    r1, r2 = state_at(sched.instance, sched.tracks, 60.0)
    assert r1.doing == r2.doing == "returned" and r1.xy == (0.0, 0.0) and r1.left == ()
    assert r1.done == (1, 2)


def test_service_start_counts_as_started(sched):
    r1, _ = state_at(sched.instance, sched.tracks, 25.0)
    assert r1.doing == "in_service" and r1.done == (1, 2)
    r1, _ = state_at(sched.instance, sched.tracks, math.nextafter(25.0, 0.0))
    assert r1.doing == "travelling" and r1.done == (1,)


def test_waiting_before_a_window_opens():
    inst = small(pairs=(), allow_wait=True).replace(windows=[[0, 1000], [40, 1000], [0, 1000]])
    s = from_plan(inst, small_plan(inst), "cua")
    assert s.plan.start[0] == (10.0, 40.0)
    r1, _ = state_at(inst, s.tracks, 30.0)  # arrived at node 2 at 25, waits for 40
    assert (r1.doing, r1.node, r1.done, r1.xy) == ("waiting", 2, (1,), (20.0, 0.0))
    assert s.travel_time == pytest.approx(60.0)  # waiting is not travel
