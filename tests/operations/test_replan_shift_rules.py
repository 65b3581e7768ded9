"""Re-planning keeps the shift rules: a resource held by a running service, a delivery whose
load is on board, optional tasks dropped instead of "no plan" — each on a hand-timed line, then
the validator against forged re-plans, the re-planned file, the command line and random shifts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.cli import main
from beamroute.formats import instance_from_dict, instance_to_dict, solution_to_dict
from beamroute.operations import EventError, ReplanError, changes, events_from_dict, from_plan, replan, state_at
from beamroute.operations.document import schedule_to_dict
from beamroute.plan import Plan
from beamroute.shift_rules import Resource
from beamroute.solvers import solve
from beamroute.verify.files import check_solution_dict
from beamroute.verify.plan_checks import validate
from beamroute.verify.replan import check_replan
from conftest import examples


def ev(*events):
    return events_from_dict({"format": "beamroute.events/1", "events": list(events)})


def _instance(xy, robots=2, **extra):
    """Nodes at ``xy`` (metres), 1 m/s, services of 20 s, wide windows, waiting allowed."""
    doc = {
        "format": "beamroute.instance/1",
        "network": None,
        "depot_xy_m": [0, 0],
        "robots": robots,
        "speed_mps": 1,
        "allow_wait": True,
        "depot_window_s": [0, 1000],
        "nodes": [{"xy_m": list(p), "service_s": 20, "window_s": [0, 900]} for p in xy],
        "conflicts": {"pairs": []},
    }
    doc.update(extra)
    return instance_from_dict(doc)


def _schedule(inst, routes, starts):
    """The schedule of hand-timed routes; each robot drives home after its last service."""
    back = tuple(s[-1] + 20.0 + math.hypot(*inst.xy[r[-1] - 1]) for r, s in zip(routes, starts))
    plan = Plan(routes, starts, back)
    assert validate(inst, plan, "ca") == []
    return from_plan(inst, plan, "ca")


# ------------------------------------------------------------------ resources
@pytest.fixture
def dock():
    """Robot 1 serves node 1 (10 m) at 10..30, robot 2 node 2 (20 m) at 30..50: one dock."""
    inst = _instance([(10, 0), (20, 0)], resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2]}])
    return _schedule(inst, ((1,), (2,)), ((10.0,), (30.0,)))


def test_a_running_service_holds_its_resource_through_a_delay(dock):
    # at 15 s robot 1 is at the dock (10..30) and is held 10 s more: the dock is busy until 40
    events = ev({"at_s": 15.0, "type": "delay", "robot": 1, "delay_s": 10.0})
    new = replan(dock, events, "cpsat", 10)
    assert new.step.residual.instance.resources == (Resource("dock", 1, (1, 3)),)  # robot 1's anchor, node 2
    assert new.plan.routes == ((1,), (2,))
    assert new.plan.start[1][0] >= 40.0 - 1e-6
    assert check_replan(dock, 15.0, new.step.events, new.plan, "ca") == []
    # the old start (30 s) would put both robots at the dock from 30 to 40 s
    forged = Plan(((1,), (2,)), ((10.0,), (30.0,)), (50.0, 70.0))
    found = check_replan(dock, 15.0, new.step.events, forged, "ca")
    assert [v.kind for v in found] == ["resource"] and "dock" in found[0].message
    assert check_solution_dict(schedule_to_dict(new)) == []


def test_a_finished_service_frees_its_resource(dock):
    # at 35 s robot 1 is done; robot 2 is in service: it holds the dock, robot 1 does not
    new = replan(dock, ev({"at_s": 35.0, "type": "delay", "robot": 1, "delay_s": 10.0}), "cpsat", 10)
    assert new.step.residual.instance.resources == (Resource("dock", 1, (2,)),)
    assert check_replan(dock, 35.0, new.step.events, new.plan, "ca") == []


# ------------------------------------------------------------------ pickup–delivery pairs
@pytest.fixture
def load():
    """Robot 1 picks up at node 1 (10 m, 10..30) and delivers at node 2 (30 m, 50..70; at most
    25 s after the pickup ends); robot 2 serves node 3 at (30, 10), next to the delivery."""
    inst = _instance([(10, 0), (30, 0), (30, 10)], pickup_delivery=[{"pickup": 1, "delivery": 2, "max_ride_s": 25}])
    return _schedule(inst, ((1, 2), (3,)), ((10.0, 50.0), (math.hypot(30, 10),)))


def test_a_load_on_board_stays_on_its_robot_within_its_ride(load):
    # at 35 s robot 1 is on its leg at (15, 0); held 4 s it reaches the delivery at 54 <= 55
    new = replan(load, ev({"at_s": 35.0, "type": "delay", "robot": 1, "delay_s": 4.0}), "cpsat", 10)
    assert new.plan.routes[0] == (1, 2) and new.plan.start[0][1] == pytest.approx(54.0)
    res = new.step.residual.instance
    d = new.step.residual.residual_index()[2]
    assert float(res.windows[d - 1, 1]) == pytest.approx(55.0)  # 30 s pickup end + 25 s ride
    assert not res.may_serve(1, d) and res.pickup_delivery == ()  # robot 2 may not take the load
    assert check_replan(load, 35.0, new.step.events, new.plan, "ca") == []
    # robot 2 is closer (at node 3, 10 m away) but has not got the load
    forged = Plan(((1,), (3, 2)), ((10.0,), (new.plan.start[1][0], 60.0)), (39.0 + 15.0, 110.0))
    assert check_replan(load, 35.0, new.step.events, forged, "ca") != []


def test_a_ride_that_runs_out_or_a_robot_down_with_a_load_is_no_plan(load):
    with pytest.raises(ReplanError, match="no plan"):  # at 60 s, 5 s after max_ride_s ends
        replan(load, ev({"at_s": 35.0, "type": "delay", "robot": 1, "delay_s": 10.0}), "cpsat", 10)
    with pytest.raises(ReplanError, match="robot 1 is down with the load of pickup 1 on board"):
        replan(load, ev({"at_s": 35.0, "type": "robot_down", "robot": 1}), "cpsat", 10)


def test_a_pair_is_cancelled_whole_unless_its_load_is_on_board(load):
    with pytest.raises(EventError, match=r"pair \[1, 2\]: cancel node 2 too") as exc:
        replan(load, ev({"at_s": 5.0, "type": "cancel_task", "node": 1}), "cpsat", 10)
    assert exc.value.field == "events[0].node"
    both = replan(
        load,
        ev({"at_s": 5.0, "type": "cancel_task", "node": 1}, {"at_s": 5.0, "type": "cancel_task", "node": 2}),
        "cpsat",
        10,
    )
    assert both.plan.routes[0] == () or 1 not in both.plan.routes[0]
    assert check_solution_dict(schedule_to_dict(both)) == []
    taken_off = replan(load, ev({"at_s": 35.0, "type": "cancel_task", "node": 2}), "cpsat", 10)
    assert taken_off.plan.routes[0] == (1,) and taken_off.cancelled == frozenset({2})


# ------------------------------------------------------------------ optional tasks
@pytest.fixture
def optional():
    """Robot 2 serves the optional node 2 (20 m, penalty 1000 s) at 20..40."""
    inst = _instance([(10, 0), (20, 0)])
    inst = inst.replace(penalty=[math.inf, 1000.0])
    return _schedule(inst, ((1,), (2,)), ((10.0,), (20.0,)))


def test_an_optional_task_out_of_reach_is_dropped_not_no_plan(optional):
    # at 5 s node 2's window shrinks to [0, 12]: robot 2 (at 5 m) cannot start it before 20 s
    new = replan(optional, ev({"at_s": 5.0, "type": "window", "node": 2, "window_s": [0, 12]}), "cpsat", 10)
    assert new.plan.routes[1] == () or 2 not in new.plan.routes[1]
    assert new.dropped == (2,)
    # both robots are at (5, 0) at 5 s: either may take node 1
    assert [(c.node, c.kind) for c in changes(new) if c.kind != "moved"] == [(2, "dropped")]
    assert new.objective_value == pytest.approx(new.travel_time + 1000.0)
    doc = schedule_to_dict(new)
    assert doc["dropped"] == [2] and check_solution_dict(doc) == []
    doc["dropped"] = []
    assert any("dropped" in v.message for v in check_solution_dict(doc))


def test_a_cancelled_optional_task_costs_nothing_and_a_new_task_is_mandatory(optional):
    new = replan(
        optional,
        ev(
            {"at_s": 5.0, "type": "cancel_task", "node": 2},
            {"at_s": 5.0, "type": "new_task", "xy_m": [0, 10], "service_s": 5.0},
        ),
        "cpsat",
        10,
    )
    assert new.dropped == () and new.objective_value == pytest.approx(new.travel_time)
    assert math.isinf(new.instance.penalty[2]) and 3 in {v for r in new.plan.routes for v in r}
    assert check_solution_dict(schedule_to_dict(new)) == []


# ------------------------------------------------------------------ the command line
def test_replan_on_the_command_line_keeps_the_rules(tmp_path, load):
    inst = load.instance
    res = solve(inst, "ca", "cpsat", time_limit=5)
    (tmp_path / "plan.json").write_text(json.dumps(solution_to_dict(inst, res)))
    (tmp_path / "ev.json").write_text(
        json.dumps(
            {"format": "beamroute.events/1", "events": [{"at_s": 35.0, "type": "delay", "robot": 1, "delay_s": 4}]}
        )
    )
    out = tmp_path / "new.json"
    args = ["replan", str(tmp_path / "plan.json"), "--events", str(tmp_path / "ev.json"), "--solver", "cpsat"]
    assert main([*args, "-o", str(out)]) == 0
    assert main(["validate", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["instance"]["pickup_delivery"] == instance_to_dict(inst)["pickup_delivery"]


# ------------------------------------------------------------------ random shifts
@pytest.mark.slow
@settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    frac=st.floats(0.1, 0.9),
    kind=st.sampled_from(["delay", "robot_down", "new_task", "window"]),
)
def test_random_replans_with_every_rule_validate(seed, frac, kind):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-40, 40, size=(6, 2)).round(1)
    inst = _instance(
        [tuple(p) for p in xy],
        robots=2,
        resources=[{"name": "station", "capacity": 1, "nodes": [1, 2, 3]}],
        pickup_delivery=[[4, 5]],
    ).replace(penalty=[math.inf, math.inf, math.inf, math.inf, math.inf, 30.0])
    res = solve(inst, "ca", "heuristic", time_limit=0.3, seed=seed)
    assert res.plan is not None
    s = from_plan(inst, res.plan, "ca")
    t = frac * res.plan.makespan()
    raw = {
        "delay": {"at_s": t, "type": "delay", "robot": 1, "delay_s": 30.0},
        "robot_down": {"at_s": t, "type": "robot_down", "robot": 2},
        "new_task": {"at_s": t, "type": "new_task", "xy_m": [5.0, 5.0], "service_s": 10.0},
        "window": {"at_s": t, "type": "window", "node": 6, "window_s": [0, t + 1]},
    }[kind]
    states = state_at(inst, s.tracks, t)
    started = {v for x in states for v in x.done}
    if kind == "window" and 6 in started:
        return
    try:
        new = replan(s, ev(raw), "heuristic", 0.3, seed=seed)
    except ReplanError as exc:  # a robot down with a load on board, or a ride run out: said so
        assert "load" in str(exc) or "no plan" in str(exc)
        return
    assert check_replan(s, t, new.step.events, new.plan, "ca") == []
    assert check_solution_dict(schedule_to_dict(new)) == []
    for pd in new.instance.pickup_delivery:  # a pair stays on one robot, pickup first, across the re-plan
        rob = new.plan.robot_of(new.instance.n)
        assert rob[pd.pickup] == rob[pd.delivery]


# ------------------------------------------------------------------ the shift simulator
@pytest.mark.slow
def test_a_simulated_shift_keeps_pairs_on_one_robot_and_reports_its_rules():
    from beamroute.operations.simulate import SimParams, simulate, summary

    inst = _instance(
        [(10, 0), (20, 0), (30, 0), (0, 20), (0, 30), (20, 20)],
        resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2, 3]}],
        pickup_delivery=[[4, 5]],
    ).replace(penalty=[math.inf] * 5 + [50.0])
    out = simulate(inst, SimParams(service_cv=0.3, travel_cv=0.2, failures_per_h=20.0, repair_s=30.0), seed=3)
    assert out.replans >= 1
    rob = {r["node"]: r["robot"] for r in out.services}
    assert rob[4] == rob[5]
    start = {r["node"]: r["start_s"] for r in out.services}
    assert start[4] < start[5]
    row = summary(out)
    assert row["resource_overruns"] == len(out.overruns) and row["dropped"] == len(out.dropped)
    assert row["served"] + row["dropped"] + row["rejected"] == out.instance.n


def test_overruns_are_services_that_begin_while_their_resource_is_full():
    from beamroute.operations.outcome import _overruns

    dock = [{"name": "dock", "capacity": 2, "nodes": [1, 2, 3]}]
    inst = _instance([(10, 0), (20, 0), (30, 0)], robots=3, resources=dock)
    t = np.array([np.nan, 0.0, 5.0, 10.0])  # node 3 begins at 10 while 1 (0..20) and 2 (5..25) run
    assert _overruns(inst, t, np.array([20.0, 20.0, 20.0])) == [
        {"resource": "dock", "node": 3, "at_s": 10.0, "running": 2}
    ]
    assert _overruns(inst, t, np.array([10.0, 20.0, 20.0])) == []  # node 1 ends as node 3 begins
