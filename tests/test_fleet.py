"""Mixed fleets (``docs/fleet.md``): the instance's ``fleet``, its file round trip, the
validator, the precheck and brute force, checked on hand-made instances."""

import json
import math

import numpy as np
import pytest

from beamroute import Plan, generate, solve, validate
from beamroute.feasibility import precheck, subinstance, travel_range
from beamroute.formats.instance_json import instance_from_dict, instance_to_dict, read_instance, write_instance
from beamroute.instance import InstanceError, Robot
from beamroute.solvers.bounds import quick_lower_bound
from conftest import line_instance


def _line(**kw):
    """Nodes at x = 10, 20, 30 m, depot at 0, 1 m/s, service 1 s, no conflicts."""
    return line_instance([10.0, 20.0, 30.0], **kw)


def test_absent_fleet_is_homogeneous_and_shares_the_travel_matrix():
    inst = _line(robots=2)
    assert inst.fleet is None and inst.is_homogeneous and inst.allowed is None
    assert inst.robot_travel(0) is inst.travel and inst.robot_travel(1) is inst.travel
    default = inst.replace(fleet=(Robot(), Robot(speed=1.0)))  # every key at its default
    assert default.is_homogeneous and default.robot_travel(1) is default.travel


def test_robot_travel_uses_the_robots_speed_and_start():
    inst = _line(robots=2).replace(fleet=(Robot(speed=2.0), Robot(start_xy=(25.0, 0.0))))
    assert not inst.is_homogeneous
    T0, T1 = inst.robot_travel(0), inst.robot_travel(1)
    assert T0[0, 1] == 5.0 and T0[1, 3] == 10.0 and T0[3, 4] == 15.0  # half the times at 2 m/s
    assert T1[0, 1] == 15.0 and T1[0, 3] == 5.0 and T1[0, 4] == 25.0  # from x = 25 m, back to the depot
    assert T1[1, 4] == 10.0 and T1 is not inst.travel
    assert not T0.flags.writeable
    with pytest.raises(IndexError):
        inst.robot_travel(2)


def test_allowed_mask_from_task_lists():
    inst = _line(robots=2).replace(fleet=(Robot(tasks=[3, 1]), Robot()))
    assert inst.fleet[0].tasks == (1, 3)
    assert inst.allowed.tolist() == [[True, True, False, True, True], [True] * 5]
    assert inst.may_serve(0, 1) and not inst.may_serve(0, 2) and inst.may_serve(1, 2)
    assert not inst.is_homogeneous and inst.robot_travel(0) is inst.travel


@pytest.mark.parametrize(
    "fleet, field",
    [
        ((Robot(),), "fleet"),
        ((Robot(speed=0.0), Robot()), "fleet[0].speed_mps"),
        ((Robot(), Robot(speed=math.inf)), "fleet[1].speed_mps"),
        ((Robot(start_xy=(1.0, math.nan)), Robot()), "fleet[0].start_xy_m"),
        ((Robot(tasks=(0,)), Robot()), "fleet[0].tasks"),
        ((Robot(tasks=(4,)), Robot()), "fleet[0].tasks"),
        ((Robot(), Robot(tasks=(1, 1))), "fleet[1].tasks"),
        ((Robot(), Robot(tasks=(1.5,))), "fleet[1].tasks"),
    ],
)
def test_bad_fleet_names_the_field(fleet, field):
    with pytest.raises(InstanceError) as err:
        _line(robots=2).replace(fleet=fleet)
    assert err.value.field == field


def test_file_round_trip_and_defaults(tmp_path):
    base = generate("A", 5, 2, seed=3)
    inst = base.replace(fleet=(Robot(speed=2.5, start_xy=(10.0, -4.0), name="tug"), Robot(tasks=(2, 5))))
    d = instance_to_dict(inst)
    assert d["fleet"] == [{"name": "tug", "speed_mps": 2.5, "start_xy_m": [10.0, -4.0]}, {"tasks": [2, 5]}]
    path = write_instance(tmp_path / "fleet.json", inst)
    back = read_instance(path)
    assert instance_to_dict(back) == d
    for k in range(2):
        assert np.array_equal(back.robot_travel(k), inst.robot_travel(k))
    assert np.array_equal(back.allowed, inst.allowed)
    assert "fleet" not in instance_to_dict(base)  # no fleet, no key: old files keep their bytes
    no_robots = {k: v for k, v in d.items() if k != "robots"}  # 'robots' may be left to the fleet
    assert instance_from_dict(no_robots).robots == 2


@pytest.mark.parametrize(
    "fleet, field",
    [
        ("fast", "fleet"),
        (["fast", {}], "fleet[0]"),
        ([{"speed_mps": "2"}, {}], "fleet[0].speed_mps"),
        ([{}, {"start_xy_m": [1]}], "fleet[1].start_xy_m"),
        ([{}, {"tasks": 3}], "fleet[1].tasks"),
        ([{}, {"tasks": [9]}], "fleet[1].tasks"),
        ([{"name": 3}, {}], "fleet[0].name"),
        ([{}], "fleet"),
        ([], "fleet"),
    ],
)
def test_bad_fleet_in_the_file_names_the_field(fleet, field):
    d = instance_to_dict(generate("A", 5, 2, seed=3))
    d["fleet"] = fleet
    with pytest.raises(InstanceError) as err:
        instance_from_dict(json.loads(json.dumps(d)))
    assert err.value.field == field


def test_plan_is_timed_with_each_robots_own_travel():
    inst = _line(robots=2).replace(fleet=(Robot(speed=2.0), Robot(start_xy=(25.0, 0.0))))
    plan = Plan.from_routes(inst, [[1], [3, 2]])
    # robot 1: 10 m at 2 m/s, serve 1 s, back 10 m at 2 m/s; robot 2: 5 m, serve, 10 m, serve, 20 m at 1 m/s
    assert plan.start == ((5.0,), (5.0, 16.0)) and plan.returns == (11.0, 37.0)
    assert plan.travel_time(inst) == 10.0 + 35.0
    assert validate(inst, plan, "cua") == []


def test_validator_rejects_a_disallowed_robot_and_the_wrong_robots_times():
    inst = _line(robots=2).replace(fleet=(Robot(speed=2.0, tasks=(1,)), Robot(start_xy=(25.0, 0.0))))
    bad = Plan.from_routes(inst, [[2], [1, 3]])
    kinds = [v.kind for v in validate(inst, bad, "cua")]
    assert kinds == ["fleet"]
    # the same routes timed as if the robots were the instance's default ones (depot, 1 m/s)
    homogeneous = Plan.from_routes(inst.replace(fleet=None), [[1], [3, 2]])
    kinds = {v.kind for v in validate(inst, homogeneous, "cua")}
    assert kinds == {"timing"}
    swapped = Plan.from_routes(inst, [[3, 2], [1]])  # robot 1 may not serve 3 or 2
    assert {v.kind for v in validate(inst, swapped, "cua")} == {"fleet"}


def test_precheck_names_a_task_no_robot_may_serve():
    inst = _line(robots=2).replace(fleet=(Robot(tasks=(1,)), Robot(tasks=(1, 3))))
    causes = precheck(inst)
    assert [(c.kind, c.nodes) for c in causes] == [("fleet", (2,))]
    assert "node 2" in causes[0].message
    r = solve(inst, "ca", "brute")
    assert r.status.value == "infeasible" and "node 2" in r.message


def test_precheck_robots_that_cannot_each_get_a_node():
    inst = line_instance([10.0, 20.0, 30.0], robots=3).replace(fleet=(Robot(tasks=(1,)), Robot(tasks=(1,)), Robot()))
    causes = precheck(inst)
    assert [c.kind for c in causes] == ["fleet"] and "[2]" in causes[0].message


def test_precheck_judges_a_node_by_the_robots_that_may_serve_it():
    # node 3 at x = 30 m closes at 20 s: only the fast robot (2 m/s, 15 s) makes it
    win = np.array([[0.0, 1000.0], [0.0, 1000.0], [0.0, 20.0]])
    inst = _line(robots=2).replace(windows=win, fleet=(Robot(tasks=(1, 2)), Robot(speed=2.0)))
    assert precheck(inst) == []
    slow = inst.replace(fleet=(Robot(), Robot(speed=2.0, tasks=(1, 2))))
    assert [(c.kind, c.nodes) for c in precheck(slow)] == [("unreachable", (3,))]
    starts_near = inst.replace(fleet=(Robot(start_xy=(25.0, 0.0)), Robot(speed=2.0, tasks=(1, 2))))
    assert precheck(starts_near) == []


def test_travel_range_is_the_least_and_most_any_allowed_robot_takes():
    inst = _line(robots=2).replace(fleet=(Robot(speed=2.0, tasks=(1,)), Robot()))
    lo, hi = travel_range(inst)
    assert lo[1, 4] == 5.0 and hi[1, 4] == 10.0  # both robots may serve node 1
    assert lo[2, 3] == 10.0 and hi[2, 3] == 10.0  # only robot 2 serves 2 and 3
    assert lo[0, 2] == 20.0
    h = _line(robots=2)
    assert all(m is h.travel for m in travel_range(h))


def test_brute_optimum_by_hand():
    # robot 1 (2 m/s) may serve only node 1; robot 2 (1 m/s) starts at x = 25 m
    inst = _line(robots=2).replace(fleet=(Robot(speed=2.0, tasks=(1,)), Robot(start_xy=(25.0, 0.0))))
    r = solve(inst, "cua", "brute")
    assert r.status.value == "optimal"
    # robot 1 must serve 1 alone (10 s); robot 2: 25 → 30 → 20 → 0 = 35 s (25 → 20 → 30 → 0: 45 s)
    assert r.plan.routes == ((1,), (3, 2)) and r.objective == pytest.approx(45.0)
    assert validate(inst, r.plan, "cua") == []


def test_quick_bound_stays_below_the_brute_optimum_on_mixed_fleets():
    rng = np.random.default_rng(5)
    for seed in range(6):
        base = generate("A", 5, 2, seed=seed)
        inst = base.replace(
            fleet=(
                Robot(speed=float(rng.uniform(1, 8)), start_xy=tuple(rng.uniform(-40, 40, 2))),
                Robot(speed=float(rng.uniform(1, 8)), tasks=(1, 2, 3)),
            )
        )
        for kind in ("travel_time", "makespan"):
            r = solve(inst, "ca", "brute", objective=kind)
            if r.objective is not None:
                assert quick_lower_bound(inst, kind).bound <= r.objective + 1e-9


def test_subinstance_keeps_the_fleet_and_renumbers_tasks():
    inst = _line(robots=2).replace(fleet=(Robot(tasks=(1, 3), speed=2.0), Robot()))
    sub = subinstance(inst, [2, 3])
    assert sub.fleet[0].tasks == (2,) and sub.fleet[0].speed == 2.0 and sub.robots == 2
    one = subinstance(inst, [3])
    assert one.robots == 1 and one.fleet == (inst.fleet[0].__class__(speed=2.0, tasks=(1,)),)


def test_plots_start_each_robot_at_its_start():
    pytest.importorskip("matplotlib")
    from beamroute.plotting import plot_plan
    from beamroute.plotting.motion import tracks

    inst = _line(robots=2).replace(fleet=(Robot(speed=2.0), Robot(start_xy=(25.0, 5.0))))
    plan = Plan.from_routes(inst, [[1], [3, 2]])
    ax = plot_plan(inst, plan)
    routes = [ln for ln in ax.get_lines() if ln.get_gid() == "route"]
    assert routes[0].get_xydata()[0].tolist() == [0.0, 0.0]
    assert routes[1].get_xydata()[0].tolist() == [25.0, 5.0]
    starts = [ln for ln in ax.get_lines() if ln.get_gid() == "robot-start"]
    assert len(starts) == 1 and starts[0].get_xydata()[0].tolist() == [25.0, 5.0]
    tr = tracks(inst, plan)
    assert tr[1].at(0.0).tolist() == [25.0, 5.0]
    assert tr[0].at(2.5).tolist() == [5.0, 0.0]  # robot 1 drives at 2 m/s
    arrive = plan.start[1][0]  # robot 2 reaches node 3 from (25, 5) at 1 m/s
    assert arrive == pytest.approx(math.hypot(5.0, 5.0))
    assert tr[1].at(arrive).tolist() == pytest.approx([30.0, 0.0])


def test_a_robot_that_reaches_no_node_in_time_is_named_and_no_engine_drops_it():
    # robot 1 starts 60 m out at 1 m/s: every window closes before it arrives
    win = np.array([[0.0, 30.0], [0.0, 40.0], [0.0, 50.0]])
    inst = _line(robots=2).replace(windows=win, fleet=(Robot(start_xy=(-60.0, 0.0)), Robot()))
    causes = precheck(inst)
    assert [c.kind for c in causes] == ["fleet"] and "[1]" in causes[0].message
    for engine in ("brute", "milp", "cpsat", "heuristic"):
        params = {"iterations": 50} if engine == "heuristic" else None
        r = solve(inst, "cua", engine, check=False, params=params)
        assert r.plan is None, engine


def test_a_node_only_unreachable_robots_may_serve_is_named():
    # node 3 (x = 30 m, closes at 20 s): robot 2 (2 m/s) would make it but may not serve it
    win = np.array([[0.0, 1000.0], [0.0, 1000.0], [0.0, 20.0]])
    inst = _line(robots=2).replace(windows=win, fleet=(Robot(start_xy=(-5.0, 0.0)), Robot(speed=2.0, tasks=(1, 2))))
    assert [(c.kind, c.nodes) for c in precheck(inst)] == [("unreachable", (3,))]
    # robot 1 (from x = 28 m at 0.1 m/s) arrives at 20 s but is back only after 300 s; robot 2 (from
    # the depot at 1 m/s) would be back by 61 s but arrives at 30 s: neither serves node 3
    inst2 = _line(robots=2).replace(
        windows=win, depot_window=np.array([0.0, 70.0]), fleet=(Robot(start_xy=(28.0, 0.0), speed=0.1), Robot())
    )
    causes = [(c.kind, c.nodes) for c in precheck(inst2)]
    assert ("fleet", (3,)) in causes and not any(kind in ("unreachable", "no_return") for kind, _ in causes)
