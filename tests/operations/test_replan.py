"""Re-planning: frozen prefixes kept exactly, each event's effect checked by hand on the
three-node plan of tests/operations/helpers.py, and the validator of re-planned plans."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import generate, solve
from beamroute.operations import (
    EventError,
    ReplanError,
    changes,
    events_from_dict,
    from_plan,
    replan,
    state_at,
)
from beamroute.operations.document import schedule_from_dict, schedule_to_dict
from beamroute.plan import Plan
from beamroute.verify.files import check_solution_dict
from beamroute.verify.replan import check_replan
from conftest import examples

from .helpers import small, small_plan


def ev(*events):
    return events_from_dict({"format": "beamroute.events/1", "events": list(events)})


@pytest.fixture
def sched():
    inst = small(pairs=())
    return from_plan(inst, small_plan(inst), "ca")


def test_a_delay_shifts_the_robot(sched):
    new = replan(sched, ev({"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 7.0}), "cpsat", 10)
    # robot 1 is at (15, 0) at 20 s, stands 7 s, drives 5 s: node 2 at 32 (was 25), home at 57
    assert new.plan.routes == ((1, 2), (3,))
    assert new.plan.start[0] == (10.0, pytest.approx(32.0)) and new.plan.start[1] == (10.0,)
    assert new.plan.returns[0] == pytest.approx(57.0)
    assert [(c.node, c.kind, c.old_start_s, pytest.approx(c.new_start_s)) for c in changes(new)] == [
        (2, "retimed", 25.0, 32.0)
    ]
    assert check_replan(sched, 20.0, new.step.events, new.plan, "ca") == []
    assert new.travel_time == pytest.approx(sched.travel_time)  # standing still is not driving


def test_a_down_robot_serves_nothing_more(sched):
    new = replan(sched, ev({"at_s": 12.0, "type": "robot_down", "robot": 1}), "cpsat", 10)
    # robot 1 finishes node 1 (started at 10) and stops; robot 2, free at 15 at (0, 10), takes node 2
    assert new.plan.routes == ((1,), (3, 2))
    assert new.plan.start[1] == (10.0, pytest.approx(15.0 + math.hypot(20, 10)))
    assert new.down == frozenset({0})
    assert [(c.node, c.kind, c.old_robot, c.new_robot) for c in changes(new)] == [(2, "moved", 1, 2)]
    r1, _ = state_at(new.instance, new.tracks, 100.0)
    assert r1.doing == "down" and r1.xy == (10.0, 0.0)
    # back in service at 30 s: it has nothing left to do but the plan stays valid
    up = replan(new, ev({"at_s": 30.0, "type": "robot_up", "robot": 1}), "cpsat", 10)
    assert up.down == frozenset() and check_replan(new, 30.0, up.step.events, up.plan, "ca") == []


def test_cancel_and_new_task(sched):
    new = replan(
        sched,
        ev(
            {"at_s": 12.0, "type": "cancel_task", "node": 2},
            {"at_s": 12.0, "type": "new_task", "xy_m": [0.0, 12.0], "service_s": 2.0},
        ),
        "cpsat",
        10,
    )
    assert new.instance.n == 4 and new.cancelled == frozenset({2})
    # the new task (node 4) goes to robot 2 right after node 3: at (0, 10) at 15, 2 m away
    assert new.plan.routes == ((1,), (3, 4))
    assert new.plan.start[1] == (10.0, pytest.approx(17.0))
    assert new.plan.returns[0] == pytest.approx(25.0)
    assert {c.kind for c in changes(new)} == {"cancelled", "new"}


@pytest.mark.slow
def test_frozen_service_stays_in_the_collision_check():
    inst = small(pairs=(), allow_wait=True).replace(service=[30.0, 5.0, 5.0])  # node 1 served 10..40
    s = from_plan(inst, Plan.from_routes(inst, [[1, 2], [3]]), "ca")
    task = {"at_s": 12.0, "type": "new_task", "xy_m": [0.0, 12.0], "service_s": 2.0, "conflicts_with": [1]}
    for solver in ("cpsat", "heuristic"):
        cua = replan(from_plan(inst, s.plan, "cua"), ev(task), solver, 2)
        ca = replan(s, ev(task), solver, 2)
        assert cua.plan.routes[1] == (3, 4) and cua.plan.start[1][1] == pytest.approx(17.0)
        # under MP-CA node 4 may not be served while node 1 (frozen, 10..40) still is
        t4 = ca.plan.service_start(4)[4]
        assert t4 >= 40.0 - 1e-6, solver
        assert check_replan(s, 12.0, ca.step.events, ca.plan, "ca") == []
        assert check_replan(s, 12.0, ca.step.events, cua.plan, "ca") != []


def test_window_change_without_a_plan(sched):
    with pytest.raises(ReplanError, match="no plan"):
        replan(sched, ev({"at_s": 12.0, "type": "window", "node": 2, "window_s": [0, 20]}), "cpsat", 5)


@pytest.mark.parametrize(
    "event, field",
    [
        ({"at_s": 12.0, "type": "cancel_task", "node": 1}, "events[0].node"),  # started at 10
        ({"at_s": 12.0, "type": "delay", "robot": 5, "delay_s": 1.0}, "events[0].robot"),
        ({"at_s": 12.0, "type": "robot_up", "robot": 1}, "events[0].robot"),
        ({"at_s": 12.0, "type": "window", "node": 9, "window_s": [0, 1]}, "events[0].node"),
        ({"at_s": 12.0, "type": "new_task", "vertex": "B"}, "events[0].vertex"),
    ],
)
def test_events_that_do_not_fit(sched, event, field):
    with pytest.raises(EventError, match=re.escape(f"'{field}'")):
        replan(sched, ev(event), "cpsat", 5)


def test_events_at_two_times_and_the_file_chain(sched):
    events = ev(
        {"at_s": 12.0, "type": "new_task", "xy_m": [0.0, 12.0], "service_s": 2.0},
        {"at_s": 30.0, "type": "delay", "robot": 2, "delay_s": 3.0},
    )
    new = replan(sched, events, "cpsat", 5)
    assert new.step.at == 30.0 and new.step.previous.step.at == 12.0
    doc = schedule_to_dict(new)
    assert [e["at_s"] for e in doc["history"]] == [12.0, 30.0] and "replan" not in doc
    assert check_solution_dict(doc) == []
    again = schedule_from_dict(doc)
    assert again.plan.routes == new.plan.routes and again.travel_time == pytest.approx(new.travel_time)
    # forging the frozen part of the intermediate plan is caught down the chain
    doc["history"][0]["routes"][0]["arrival_s"][0] += 1.0
    assert any(v.kind in ("frozen", "timing") for v in check_solution_dict(doc))


@pytest.mark.slow
@settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 500),
    frac=st.floats(0.05, 0.95),
    kinds=st.sets(st.sampled_from(["new_task", "delay", "robot_down", "cancel_task"]), min_size=1),
)
def test_random_replans_keep_frozen_prefixes_and_validate(seed, frac, kinds):
    inst = generate("B", 8, 3, seed=seed, window_s=(0, 900), depot_window_s=(0, 900))
    res = solve(inst, "ca", "heuristic", time_limit=0.2, seed=seed)
    if res.plan is None:
        return
    s = from_plan(inst, res.plan, "ca")
    t = frac * res.plan.makespan()
    rng = np.random.default_rng(seed)
    states = state_at(inst, s.tracks, t)
    started = {v for x in states for v in x.done}
    raw = []
    if "new_task" in kinds:
        raw.append({"at_s": t, "type": "new_task", "xy_m": inst.network.sample_cells(rng, 1)[0].tolist()})
    if "delay" in kinds:
        raw.append({"at_s": t, "type": "delay", "robot": int(rng.integers(1, 4)), "delay_s": 15.0})
    if "robot_down" in kinds and "delay" not in kinds:
        raw.append({"at_s": t, "type": "robot_down", "robot": int(rng.integers(1, 4))})
    left = sorted(set(range(1, 9)) - started)
    if "cancel_task" in kinds and left:
        raw.append({"at_s": t, "type": "cancel_task", "node": int(rng.choice(left))})
    if not raw:  # nothing left to cancel
        assert replan(s, ev(), "heuristic", 0.2) is s
        return
    new = replan(s, ev(*raw), "heuristic", 0.2, seed=seed)
    for k, x in enumerate(states):
        m = len(x.done)
        assert new.plan.routes[k][:m] == s.plan.routes[k][:m]
        assert new.plan.start[k][:m] == s.plan.start[k][:m]  # exactly
    served = sorted(v for r in new.plan.routes for v in r)
    assert served == sorted(set(range(1, new.instance.n + 1)) - new.cancelled)
    assert check_replan(s, t, new.step.events, new.plan, "ca") == []
    assert check_solution_dict(schedule_to_dict(new)) == []


@pytest.mark.slow
@settings(max_examples=examples(10), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 300), frac=st.floats(0.1, 0.8), scheme=st.sampled_from(["ca", "cua"]))
def test_exact_engines_agree_on_the_residual_optimum(seed, frac, scheme):
    inst = generate("A", 5, 2, seed=seed, window_s=(0, 600), depot_window_s=(0, 600))
    res = solve(inst, scheme, "brute")
    if res.plan is None:
        return
    s = from_plan(inst, res.plan, scheme)
    t = frac * res.plan.makespan()
    xy = inst.network.sample_collision_area(np.random.default_rng(seed), 1)[0].tolist()
    events = ev({"at_s": t, "type": "new_task", "xy_m": xy}, {"at_s": t, "type": "delay", "robot": 1, "delay_s": 4.0})
    if len(state_at(inst, s.tracks, t)[0].left) + len(state_at(inst, s.tracks, t)[1].left) + 3 > 7:
        return  # brute's limit: 2 anchors + remaining + the new task
    by = {name: replan(s, events, name, 20) for name in ("brute", "cpsat", "milp")}
    objs = {name: x.step.result.objective for name, x in by.items()}
    assert objs["cpsat"] == pytest.approx(objs["brute"], rel=1e-6, abs=1e-6), objs
    assert objs["milp"] == pytest.approx(objs["brute"], rel=1e-6, abs=1e-6), objs
    for x in by.values():
        assert check_replan(s, t, x.step.events, x.plan, scheme) == []
        assert x.objective_value == pytest.approx(by["brute"].objective_value, rel=1e-6, abs=1e-6)
