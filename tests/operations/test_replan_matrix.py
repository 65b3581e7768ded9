"""Re-planning on travel-matrix instances: a robot on a leg resumes at the node it
drives to when it gets there; new tasks stand ``at_node``. Every number below is worked out by
hand on the asymmetric 4-node matrix ``M`` (see ``plan_by_hand``)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Instance, solve
from beamroute.cli import main
from beamroute.fleet import Robot
from beamroute.formats.solution_json import solution_from_dict
from beamroute.operations import (
    EventError,
    ReplanError,
    changes,
    events_from_dict,
    from_plan,
    replan,
    state_at,
)
from beamroute.operations.document import schedule_to_dict
from beamroute.plan import Plan
from beamroute.travel import MatrixTravel
from beamroute.verify.files import check_solution_dict, file_violations
from beamroute.verify.replan import check_replan
from conftest import examples

from .helpers import small

#: seconds, depot first; asymmetric; with closure "none" 2 → 4 is 40 s although 2 → 3 → 4 is 18 s
M = np.array(
    [[0, 10, 20, 15, 30], [12, 0, 8, 25, 18], [22, 9, 0, 11, 40], [14, 30, 13, 0, 7], [28, 20, 16, 6, 0]], dtype=float
)


def matrix_instance(closure: str = "none", fleet=None, allow_wait: bool = False) -> Instance:
    """2 robots, service 5 s, windows [0, 1000], nodes 2 and 3 conflict; no positions (xy 0)."""
    return Instance(
        xy=np.zeros((4, 2)),
        service=np.full(4, 5.0),
        windows=np.tile([0.0, 1000.0], (4, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 1000.0]),
        robots=2,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.array([[2, 3]]),
        allow_wait=allow_wait,
        travel_model=MatrixTravel(M, closure),
        fleet=fleet,
    )


def ev(*events):
    return events_from_dict({"format": "beamroute.events/1", "events": list(events)})


def plan_by_hand(closure: str = "none", fleet=None):
    """Robot 1: 1 then 2; robot 2: 3 then 4. Closure none: 1 at 10 (0→1 10 s), 2 at 23 (+5 +8),
    home at 50 (+5 +22); 3 at 15, 4 at 27 (+5 +7), home at 60 (+5 +28). Travel 40 + 50 = 90 s."""
    inst = matrix_instance(closure, fleet)
    return from_plan(inst, Plan.from_routes(inst, [[1, 2], [3, 4]]), "ca")


def valid(new, prev, t):
    """The re-plan keeps every frozen prefix, serves every live task once and validates (the
    function and the file, down the chain)."""
    for k, x in enumerate(state_at(prev.instance, prev.tracks, t)):
        m = len(x.done)
        assert new.plan.routes[k][:m] == prev.plan.routes[k][:m]
        assert new.plan.start[k][:m] == prev.plan.start[k][:m]
    served = sorted(v for r in new.plan.routes for v in r)
    assert served == sorted(set(range(1, new.instance.n + 1)) - new.cancelled)
    assert check_replan(prev, t, new.step.events, new.plan, new.scheme) == []
    doc = json.loads(json.dumps(schedule_to_dict(new)))
    assert check_solution_dict(doc) == [] and file_violations(solution_from_dict(doc)) == []
    return doc


def test_the_plan_by_hand():
    s = plan_by_hand()
    assert s.plan.start == ((10.0, 23.0), (15.0, 27.0)) and s.plan.returns == (50.0, 60.0)
    assert s.travel_time == 90.0
    sp = plan_by_hand("shortest_path")  # 2 → 0 is 21 via 1, 4 → 0 is 20 via 3
    assert sp.plan.returns == (49.0, 52.0)


def test_state_on_a_leg_is_free_at_the_node_it_drives_to():
    s = plan_by_hand()
    r1, r2 = state_at(s.instance, s.tracks, 18.0)
    assert (r1.doing, r1.node, r1.place, r1.free_at, r1.fraction) == ("travelling", 2, 2, 23.0, 0.375)
    assert (r2.doing, r2.node, r2.place, r2.free_at) == ("in_service", 3, 3, 20.0)
    r1, r2 = state_at(s.instance, s.tracks, 55.0)
    assert (r1.doing, r1.place) == ("returned", 0)
    assert (r2.doing, r2.node, r2.place, r2.free_at) == ("travelling", None, 0, 60.0)  # on its way home
    r1, _ = state_at(s.instance, s.tracks, -1.0)
    assert (r1.doing, r1.place, r1.free_at) == ("idle", 0, 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["cpsat", "heuristic", "milp"])
def test_a_delay_mid_leg_holds_the_robot_at_the_next_node(solver):
    s = plan_by_hand()
    new = replan(s, ev({"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0}), solver, 5)
    # robot 1 reaches node 2 at 23 and stands until 27; robot 2 is free at node 3 at 20
    rs = new.step.residual.resumes
    assert (rs[0].stop.place, rs[0].stop.arrive, rs[0].stop.leave) == (2, 23.0, 27.0)
    assert (rs[1].stop.place, rs[1].stop.leave, rs[1].carries) == (3, 20.0, 3)
    assert new.plan.routes == ((1, 2), (3, 4))
    assert new.plan.start == ((10.0, pytest.approx(27.0)), (15.0, pytest.approx(27.0)))
    assert new.plan.returns == (pytest.approx(54.0), pytest.approx(60.0))
    assert new.travel_time == pytest.approx(90.0)  # standing still is not driving
    assert [(c.node, c.kind) for c in changes(new)] == [(2, "retimed")]
    doc = valid(new, s, 18.0)
    assert doc["history"][-1]["robots"][0]["at_node"] == 2 and doc["history"][-1]["robots"][0]["ready_s"] == 27.0


def test_a_new_task_at_a_node_takes_its_row_and_column():
    s = plan_by_hand("shortest_path")
    new = replan(s, ev({"at_s": 18.0, "type": "new_task", "at_node": 4, "service_s": 3.0}), "cpsat", 5)
    grown = new.instance.travel_model
    assert grown.closure == "shortest_path" and grown.matrix.shape == (6, 6)
    assert grown.matrix[5].tolist() == [28, 20, 16, 6, 0, 0] and grown.matrix[:, 5].tolist() == [30, 18, 40, 7, 0, 0]
    # robot 2 (free at node 3 at 20) drives 7 s to node 4's place and serves 4 and 5 there; robot 1
    # serves 2 at 23 and goes home (21 s, closed): residual 21 + 7 + 20, the shift 18 + 15 + 48 = 81
    assert new.plan.routes[0] == (1, 2) and sorted(new.plan.routes[1]) == [3, 4, 5]
    assert new.objective_value == pytest.approx(81.0)
    assert new.instance.windows[4].tolist() == [18.0, 1000.0]  # default window [at_s, l_0]
    valid(new, s, 18.0)


def test_a_robot_down_mid_leg_stops_at_the_node_it_drives_to_and_comes_back():
    s = plan_by_hand()
    new = replan(s, ev({"at_s": 18.0, "type": "robot_down", "robot": 1}), "cpsat", 5)
    # robot 1 stops at node 2 at 23 without serving it; robot 2 from node 3 (free at 20): 4 at 27,
    # 2 at 48 (4 → 2 is 16 s), home at 75; the other order would drive 13 + 40 s
    assert new.plan.routes == ((1,), (3, 4, 2)) and new.down == frozenset({0})
    assert new.plan.start[1] == (15.0, pytest.approx(27.0), pytest.approx(48.0))
    assert new.plan.returns == (23.0, pytest.approx(75.0))
    assert new.travel_time == pytest.approx(18.0 + 60.0)
    assert [(c.node, c.kind, c.old_robot, c.new_robot) for c in changes(new)] == [(2, "moved", 1, 2)]
    r1, _ = state_at(new.instance, new.tracks, 30.0)
    assert (r1.doing, r1.place) == ("down", 2)
    valid(new, s, 18.0)
    # up at 30 at node 2: it takes node 2 back (30..35, home 22 s) while robot 2 goes home from 4
    up = replan(new, ev({"at_s": 30.0, "type": "robot_up", "robot": 1}), "cpsat", 5)
    assert up.plan.routes == ((1, 2), (3, 4)) and up.plan.start[0] == (10.0, pytest.approx(30.0))
    assert up.travel_time == pytest.approx(90.0)
    doc = valid(up, new, 30.0)
    assert doc["history"][-2]["at_s"] == 18.0


def test_cancel_and_window():
    s = plan_by_hand()
    new = replan(
        s,
        ev(
            {"at_s": 18.0, "type": "cancel_task", "node": 4},
            {"at_s": 18.0, "type": "window", "node": 2, "window_s": [0, 24]},
        ),
        "cpsat",
        5,
    )
    # robot 2 goes home from node 3 (14 s); robot 1 serves 2 at 23, inside its new window
    assert new.plan.routes == ((1, 2), (3,)) and new.cancelled == frozenset({4})
    assert new.travel_time == pytest.approx(40.0 + 29.0)
    valid(new, s, 18.0)
    with pytest.raises(ReplanError, match="no plan") as exc:  # node 4 cannot start before 27
        replan(s, ev({"at_s": 18.0, "type": "window", "node": 4, "window_s": [0, 26]}), "cpsat", 5)
    assert not exc.value.bad_input


def test_a_fleet_without_the_right_robot_has_no_plan():
    s = plan_by_hand(fleet=(Robot(tasks=(1, 2)), Robot()))
    with pytest.raises(ReplanError, match="no plan"):  # robot 2 down: robot 1 may not serve 3 and 4
        replan(s, ev({"at_s": 5.0, "type": "robot_down", "robot": 2}), "cpsat", 5)
    new = replan(s, ev({"at_s": 5.0, "type": "new_task", "at_node": 3, "service_s": 1.0}), "cpsat", 5)
    assert 5 in new.plan.routes[1]  # the new task goes to the robot that serves every node
    valid(new, s, 5.0)


def test_a_second_delay_keeps_the_first():
    """A robot held at its resume point by a delay is still held at a later re-plan."""
    s = plan_by_hand()
    one = replan(s, ev({"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 10.0}), "cpsat", 5)
    assert one.step.residual.resumes[0].stop.leave == 33.0
    two = replan(one, ev({"at_s": 20.0, "type": "cancel_task", "node": 4}), "cpsat", 5)
    assert two.step.residual.resumes[0].stop.leave == 33.0  # still on its way to node 2, held there to 33
    assert two.plan.start[0] == (10.0, pytest.approx(33.0))
    valid(two, one, 20.0)


def test_like_euclidean_where_the_robot_is_at_a_node():
    """The small euclidean plan of the other tests as a matrix of its own travel times: a robot
    in service resumes at its node in both; on a leg the matrix robot drives on to the node."""
    e = small(pairs=())
    m = e.replace(travel_model=MatrixTravel(np.asarray(e.travel)[:-1, :-1]))
    plan = Plan.from_routes(e, [[1, 2], [3]])
    se, sm = from_plan(e, plan), from_plan(m, plan)
    down = ev({"at_s": 12.0, "type": "robot_down", "robot": 1})
    a, b = replan(se, down, "cpsat", 5), replan(sm, down, "cpsat", 5)
    assert a.plan.routes == b.plan.routes == ((1,), (3, 2))
    assert b.plan.start[1] == pytest.approx(a.plan.start[1]) and a.objective_value == pytest.approx(b.objective_value)
    mid = ev({"at_s": 20.0, "type": "robot_down", "robot": 1})  # robot 1 half-way from node 1 to node 2
    a, b = replan(se, mid, "cpsat", 5), replan(sm, mid, "cpsat", 5)
    assert a.plan.returns[0] == 20.0 and b.plan.returns[0] == 25.0  # stopped where it is / at node 2
    valid(b, sm, 20.0)


def test_an_early_replan_does_not_open_before_zero():
    """At 0.5 s the residual opens at 0.25 s (not −0.5 s): the MILP (t ≥ 0) finds the optimum too."""
    s = plan_by_hand()
    events = ev({"at_s": 0.5, "type": "delay", "robot": 1, "delay_s": 4.0})
    by = {name: replan(s, events, name, 10) for name in ("milp", "cpsat", "brute")}
    assert by["milp"].step.residual.open_s == 0.25
    # nothing has started: robot 1 reaches node 1 at 10 (free at 14) and need not serve it there;
    # one optimum: robot 1 home from node 1 (10 + 12), robot 2 3, 4, 2, 1 (15 + 7 + 16 + 9 + 12)
    for new in by.values():
        assert new.objective_value == pytest.approx(81.0)
        valid(new, s, 0.5)


@pytest.mark.parametrize(
    "event, field, needle",
    [
        ({"at_s": 18.0, "type": "new_task", "xy_m": [1.0, 2.0]}, "events[0].xy_m", "at_node"),
        ({"at_s": 18.0, "type": "new_task", "vertex": "B"}, "events[0].vertex", "at_node"),
        ({"at_s": 18.0, "type": "new_task", "at_node": 5}, "events[0].at_node", "1..4"),
        ({"at_s": 18.0, "type": "new_task", "at_node": 99}, "events[0].at_node", "does not exist"),
    ],
)
def test_new_tasks_a_matrix_cannot_place(event, field, needle):
    with pytest.raises(EventError, match=re.escape(f"'{field}'")) as exc:
        replan(plan_by_hand(), ev(event), "cpsat", 5)
    assert needle in str(exc.value)


@pytest.mark.parametrize(
    "raw, field",
    [
        ({"at_s": 1, "type": "new_task", "at_node": -1}, "events[0].at_node"),
        ({"at_s": 1, "type": "new_task", "at_node": 1.5}, "events[0].at_node"),
        ({"at_s": 1, "type": "new_task", "at_node": True}, "events[0].at_node"),
        ({"at_s": 1, "type": "new_task", "at_node": "2"}, "events[0].at_node"),
        ({"at_s": 1, "type": "new_task", "at_node": 2, "xy_m": [0, 0]}, "events[0].at_node"),
    ],
)
def test_malformed_at_node(raw, field):
    with pytest.raises(EventError, match=re.escape(f"'{field}'")):
        ev(raw)


def test_at_node_on_euclidean_and_lane_graph_instances():
    s = from_plan(small(pairs=()), Plan.from_routes(small(pairs=()), [[1, 2], [3]]))
    new = replan(s, ev({"at_s": 12.0, "type": "new_task", "at_node": 3, "service_s": 2.0}), "cpsat", 5)
    assert new.instance.xy[3].tolist() == [0.0, 10.0]  # where node 3 is
    assert new.plan.routes[1] == (3, 4) and new.plan.start[1][1] == pytest.approx(15.0)
    valid(new, s, 12.0)


# ------------------------------------------------------------------ the command line
@pytest.fixture(scope="module")
def cli_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("matrix")
    doc = {
        "format": "beamroute.instance/1",
        "name": "m4",
        "network": None,
        "depot_xy_m": [0.0, 0.0],
        "robots": 2,
        "speed_mps": 1.0,
        "depot_window_s": [0.0, 1000.0],
        "nodes": [{"xy_m": [0.0, 0.0], "service_s": 5.0, "window_s": [0.0, 1000.0]} for _ in range(4)],
        "conflicts": {"pairs": [[2, 3]]},
        "allow_wait": False,
        "travel": {"model": "matrix", "matrix_s": M.tolist(), "closure": "none"},
    }
    (d / "inst.json").write_text(json.dumps(doc))
    assert (
        main(["solve", str(d / "inst.json"), "--solver", "cpsat", "--time-limit", "5", "--json", str(d / "plan.json")])
        == 0
    )
    (d / "ev.json").write_text(
        json.dumps(
            {
                "format": "beamroute.events/1",
                "events": [
                    {"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0},
                    {"at_s": 18.0, "type": "new_task", "at_node": 4, "service_s": 3.0},
                    {"at_s": 29.0, "type": "robot_down", "robot": 2},
                    {"at_s": 40.0, "type": "robot_up", "robot": 2},
                    {"at_s": 40.0, "type": "window", "node": 5, "window_s": [0, 900]},
                ],
            }
        )
    )
    assert (
        main(
            [
                "replan",
                str(d / "plan.json"),
                "--events",
                str(d / "ev.json"),
                "-o",
                str(d / "new.json"),
                "--solver",
                "cpsat",
                "--time-limit",
                "5",
            ]
        )
        == 0
    )
    return d


def test_cli_replan_chain_validates(cli_files, capsys):
    capsys.readouterr()
    assert main(["validate", str(cli_files / "new.json")]) == 0
    doc = json.loads((cli_files / "new.json").read_text())
    assert doc["history"][-3]["at_s"] == 18.0
    assert sorted(v for r in doc["routes"] for v in r["nodes"]) == [1, 2, 3, 4, 5]
    assert doc["instance"]["travel"]["matrix_s"][5] == [28.0, 20.0, 16.0, 6.0, 0.0, 0.0]
    assert all("at_node" in r for r in doc["history"][-1]["robots"])


@pytest.mark.parametrize(
    "event, needle",
    [
        ({"at_s": 18.0, "type": "new_task", "xy_m": [1.0, 2.0]}, "'events[0].xy_m'"),
        ({"at_s": 18.0, "type": "new_task", "at_node": 7}, "'events[0].at_node'"),
    ],
)
def test_cli_hostile_events_exit_2(cli_files, tmp_path, event, needle, capsys):
    (tmp_path / "ev.json").write_text(json.dumps({"format": "beamroute.events/1", "events": [event]}))
    capsys.readouterr()
    rc = main(
        ["replan", str(cli_files / "plan.json"), "--events", str(tmp_path / "ev.json"), "-o", str(tmp_path / "x.json")]
    )
    err = capsys.readouterr().err
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "x.json").exists()


# ------------------------------------------------------------------ random matrix instances
@st.composite
def matrix_case(draw):
    n = draw(st.integers(3, 6))
    seed = draw(st.integers(0, 10_000))
    rng = np.random.default_rng(seed)
    mat = rng.integers(1, 40, size=(n + 1, n + 1)).astype(float)
    np.fill_diagonal(mat, 0.0)
    closure = draw(st.sampled_from(["none", "shortest_path"]))
    pairs = [(i, j) for i in range(1, n + 1) for j in range(i + 1, n + 1) if rng.random() < 0.2]
    inst = Instance(
        xy=np.zeros((n, 2)),
        service=rng.uniform(2, 8, n).round(1),
        windows=np.tile([0.0, 5000.0], (n, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 5000.0]),
        robots=2,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.array(pairs, dtype=int).reshape(-1, 2),
        allow_wait=draw(st.booleans()),
        travel_model=MatrixTravel(mat, closure),
    )
    return (
        inst,
        seed,
        draw(st.floats(0.0, 1.0)),
        draw(st.floats(0.0, 1.0)),
        draw(st.sets(st.sampled_from(["new_task", "delay", "robot_down", "cancel_task", "window"]), min_size=1)),
    )


@pytest.mark.slow
@settings(max_examples=examples(12), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=matrix_case())
def test_random_matrix_replans_keep_frozen_prefixes_and_validate(case):
    inst, seed, f1, f2, kinds = case
    # 1000 iterations: at 50 the heuristic sometimes found no plan (seed 3959); wide windows always have one
    res = solve(inst, "ca", "heuristic", time_limit=10, seed=seed, params={"iterations": 1000})
    assert res.plan is not None  # wide windows: always a plan
    s = from_plan(inst, res.plan, "ca")
    rng = np.random.default_rng(seed)
    t1 = f1 * res.plan.makespan()
    t2 = t1 + f2 * (1000.0 - t1) * 0.1
    started = {v for x in state_at(inst, s.tracks, t1) for v in x.done}
    left = sorted(set(range(1, inst.n + 1)) - started)
    raw = []
    if "new_task" in kinds:
        raw.append({"at_s": t1, "type": "new_task", "at_node": int(rng.integers(0, inst.n + 1)), "service_s": 3.0})
    if "delay" in kinds:
        raw.append({"at_s": t1, "type": "delay", "robot": int(rng.integers(1, 3)), "delay_s": 12.5})
    if "robot_down" in kinds:
        raw.append({"at_s": t1, "type": "robot_down", "robot": 2})
        raw.append({"at_s": t2, "type": "robot_up", "robot": 2})
    if "cancel_task" in kinds and left:
        raw.append({"at_s": t1, "type": "cancel_task", "node": int(left[0])})
    if "window" in kinds and len(left) > 1:
        raw.append({"at_s": t1, "type": "window", "node": int(left[-1]), "window_s": [0.0, 4000.0]})
    if "delay" in kinds and "robot_down" in kinds:
        raw = [e for e in raw if e["type"] != "delay" or e["robot"] != 2]
    if not raw:
        return
    events = ev(*raw)
    new = replan(s, events, "heuristic", 10, seed=seed, params={"iterations": 1000})
    prev = new.step.previous
    if prev is not s:  # two re-plan times: check the first against the plan, then the second
        valid(prev, s, t1)
    valid(new, prev, new.step.at)
    # a leg on a matrix is driven to its end: every resume point is a node, and a travelling
    # robot's resume time is its planned arrival there (plus a delay)
    first = prev if prev is not s else new
    for x, rs in zip(state_at(inst, s.tracks, t1), first.step.residual.resumes):
        assert rs.stop.place is not None and 0 <= rs.stop.place <= first.instance.n
        if x.doing == "travelling":
            assert rs.stop.arrive == x.free_at and rs.stop.place == x.place


def test_a_matrix_replan_charges_at_a_node_and_refuses_a_charger_at_a_served_one():
    # 1 Wh per second driven (speed 1, 1 Wh/m), 40 Wh: robot 1 on 1 → 2 drives 10 + 8 + 9 s back
    # (27 Wh) and robot 2 on 3 → 4 drives 15 + 7 + 28 = 50 s: it must charge at node 3's charger
    from beamroute.battery import Battery, Charger

    bat = Battery(capacity_wh=40.0, initial_wh=40.0, reserve_wh=2.0, wh_per_m=1.0)
    inst = matrix_instance(allow_wait=True).replace(
        batteries=(bat, bat), chargers=(Charger("dock", (0.0, 0.0), rate_w=36_000.0, node=3),)
    )
    res = solve(inst, "ca", "cpsat", time_limit=10)
    assert res.plan is not None and res.plan.charges
    s = from_plan(inst, res.plan, "ca")
    events = events_from_dict(
        {"format": "beamroute.events/1", "events": [{"at_s": 2.0, "type": "delay", "robot": 1, "delay_s": 3.0}]}
    )
    new = replan(s, events, "cpsat", 10)
    assert check_replan(s, 2.0, new.step.events, new.plan, "ca") == []
    assert check_solution_dict(schedule_to_dict(new)) == []
    # once node 3 is served its charger has no place in the residual matrix
    after = float(res.plan.service_start(4)[3]) + 1.0
    late = events_from_dict(
        {"format": "beamroute.events/1", "events": [{"at_s": after, "type": "delay", "robot": 1, "delay_s": 1.0}]}
    )
    with pytest.raises(ReplanError, match="charger 'dock' stands at node 3") as exc:
        replan(s, late, "cpsat", 10)
    assert exc.value.field == "chargers[0].at_node"
