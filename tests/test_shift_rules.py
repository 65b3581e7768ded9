"""Shift rules — resources, pickup–delivery pairs, optional tasks: read and written by the
instance file, judged by the one validator, planned by brute (the cross-check), bounded
honestly, refused where an engine or a command cannot plan them."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamroute as br
from beamroute.cli import main
from beamroute.errors import BeamrouteError
from beamroute.formats import instance_from_dict, instance_to_dict
from beamroute.objective import Objective
from beamroute.plan import Plan
from beamroute.shift_rules import PickupDelivery, Resource, peak_load
from beamroute.solvers import solve
from beamroute.solvers.bounds import quick_lower_bound
from beamroute.verify.plan_checks import validate
from conftest import examples


def _line(robots: int = 2, **extra) -> dict:
    """Four nodes on a line, 10 m apart at 1 m/s, services of 20 s, wide windows, no conflicts."""
    doc = {
        "format": "beamroute.instance/1",
        "network": None,
        "depot_xy_m": [0, 0],
        "robots": robots,
        "speed_mps": 1,
        "depot_window_s": [0, 1000],
        "nodes": [{"xy_m": [10 * (k + 1), 0], "service_s": 20, "window_s": [0, 900]} for k in range(4)],
        "conflicts": {"pairs": []},
    }
    doc.update(extra)
    return doc


# ------------------------------------------------------------------ the file
def test_the_rules_round_trip_and_members_may_be_named():
    doc = _line(
        resources=[{"name": "dock", "capacity": 2, "nodes": ["east", 1, 2]}],
        pickup_delivery=[[1, 2], {"pickup": 3, "delivery": 4, "max_ride_s": 30}],
    )
    doc["nodes"][3]["name"] = "east"
    for v in (2, 3):  # the pair (3, 4) is optional as a whole
        doc["nodes"][v]["penalty_s"] = 40
    inst = instance_from_dict(doc)
    assert inst.resources == (Resource("dock", 2, (1, 2, 4)),)
    assert inst.pickup_delivery == (PickupDelivery(1, 2), PickupDelivery(3, 4, 30.0))
    assert inst.optional.tolist() == [False, False, False, True, True]
    again = instance_to_dict(inst)
    assert instance_from_dict(again).resources == inst.resources
    assert again["pickup_delivery"] == [[1, 2], {"pickup": 3, "delivery": 4, "max_ride_s": 30.0}]
    assert [node.get("penalty_s") for node in again["nodes"]] == [None, None, 40.0, 40.0]


def test_a_priority_is_a_penalty_of_whole_shifts():
    doc = _line()
    doc["nodes"][0]["priority"] = 2
    assert instance_from_dict(doc).penalty[0] == 2 * 1000.0  # the depot window's length
    doc["priority_unit_s"] = 60
    assert instance_from_dict(doc).penalty[0] == 120.0


def test_a_file_without_rules_keeps_its_meaning():
    inst = br.generate("A", nodes=6, robots=2, seed=3)
    doc = instance_to_dict(inst)
    assert not {"resources", "pickup_delivery"} & set(doc)
    assert not inst.has_shift_rules and inst.penalty is None


@pytest.mark.parametrize(
    ("extra", "node", "field", "words"),
    [
        ({"resources": {"name": "dock"}}, {}, "resources", "list"),
        ({"resources": [{"name": "dock", "nodes": [1, 9]}]}, {}, "resources[0].nodes[1]", "outside 1..4"),
        ({"resources": [{"name": "dock", "nodes": [1, 1]}]}, {}, "resources[0].nodes", "twice"),
        ({"resources": [{"name": "dock", "capacity": 0, "nodes": [1]}]}, {}, "resources[0].capacity", ">= 1"),
        ({"resources": [{"name": "dock", "capacity": 1.5, "nodes": [1]}]}, {}, "resources[0].capacity", "whole"),
        ({"resources": [{"nodes": [1]}]}, {}, "resources[0].name", "missing"),
        ({"resources": [{"name": "a", "nodes": [1]}, {"name": "a", "nodes": [2]}]}, {}, "resources[1].name", "twice"),
        ({"resources": [{"name": "a", "nodes": ["nowhere"]}]}, {}, "resources[0].nodes[0]", "no node has"),
        ({"resources": [{"name": "a", "nodes": [1], "size": 2}]}, {}, "resources[0].size", "unknown"),
        ({"pickup_delivery": [[1, 1]]}, {}, "pickup_delivery[0]", "two nodes"),
        ({"pickup_delivery": [[1, 2], [2, 3]]}, {}, "pickup_delivery[1]", "one pair at most"),
        ({"pickup_delivery": [[1, 2, 3]]}, {}, "pickup_delivery[0]", "[pickup, delivery]"),
        ({"pickup_delivery": [{"pickup": 1, "delivery": 2, "max_ride_s": -1}]}, {}, "max_ride_s", ">= 0"),
        ({"pickup_delivery": [[1, 2]]}, {"penalty_s": 5}, "pickup_delivery[0]", "as a whole"),
        ({}, {"penalty_s": -1}, "nodes[0].penalty_s", "[0, 1e+09]"),
        ({}, {"penalty_s": "5"}, "nodes[0].penalty_s", ""),
        ({}, {"priority": 0}, "nodes[0].priority", "1 to 1000"),
        ({}, {"priority": 1, "penalty_s": 3}, "nodes[0].priority", "not both"),
        ({"priority_unit_s": 0}, {"priority": 1}, "priority_unit_s", "(0,"),
    ],
)
def test_a_bad_rule_is_refused_naming_its_field(extra, node, field, words):
    doc = _line(**extra)
    doc["nodes"][0].update(node)
    with pytest.raises(BeamrouteError) as exc:
        instance_from_dict(doc)
    assert field in exc.value.field and words in str(exc.value)


def test_the_cli_says_one_line_and_exits_2_on_a_bad_resource(tmp_path, capsys):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(_line(resources=[{"name": "dock", "capacity": 0, "nodes": [1, 2]}])))
    assert main(["solve", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "resources[0].capacity" in err[0] and "Traceback" not in err[0]


# ------------------------------------------------------------------ the validator
def _plan(inst, routes):
    return Plan.from_routes(inst, routes)


def test_the_validator_judges_pairs():
    inst = instance_from_dict(_line(pickup_delivery=[{"pickup": 1, "delivery": 3, "max_ride_s": 5}]))
    kinds = lambda routes: [v.kind for v in validate(inst, _plan(inst, routes))]  # noqa: E731
    assert kinds([[1, 3], [2, 4]]) == ["pair"]  # 1 ends at 30 s, 3 starts at 50 s: a 20 s ride
    assert kinds([[3, 1], [2, 4]]) == ["pair"]  # delivered before picked up
    assert kinds([[1, 2], [3, 4]]) == ["pair"]  # two robots
    free = instance_from_dict(_line(pickup_delivery=[[1, 3]]))
    assert validate(free, _plan(free, [[1, 3], [2, 4]])) == []
    msg = str(validate(free, _plan(free, [[1, 2], [3, 4]]))[0])
    assert "served by robots 1 and 2" in msg


def test_the_validator_judges_resources_with_the_time_and_the_nodes():
    doc = _line(robots=3, resources=[{"name": "dock", "capacity": 2, "nodes": [1, 2, 3]}])
    for node in doc["nodes"]:
        node["service_s"] = 25
    inst = instance_from_dict(doc)
    bad = validate(inst, _plan(inst, [[1], [2], [3, 4]]))  # 1, 2, 3 start at 10, 20, 30 s for 25 s each
    assert [v.kind for v in bad] == ["resource"]
    assert "3 nodes at once" in str(bad[0]) and "[2, 3]" not in str(bad[0])
    doc["resources"][0]["capacity"] = 3
    ok = instance_from_dict(doc)
    assert validate(ok, _plan(ok, [[1], [2], [3, 4]])) == []


def test_a_resource_binds_both_schemes_and_touching_services_do_not_overlap():
    inst = instance_from_dict(_line(resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2]}]))
    plan = _plan(inst, [[1, 3], [2, 4]])  # 1 at [10, 30), 2 at [20, 40)
    assert [v.kind for v in validate(inst, plan, "cua")] == ["resource"]
    doc = _line(resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2]}])
    doc["nodes"][1]["xy_m"] = [20, 10]  # 2 reached at 22.36 s ... and a window opening at 30 s
    doc["nodes"][1]["window_s"] = [30, 30]
    doc["allow_wait"] = True
    touch = instance_from_dict(doc)
    plan = Plan.from_routes(touch, [[1, 3], [2, 4]])
    assert plan.start[1][0] == 30.0 and validate(touch, plan) == []


def test_an_optional_task_may_be_missing_and_a_mandatory_one_may_not():
    doc = _line()
    doc["nodes"][3]["penalty_s"] = 7
    inst = instance_from_dict(doc)
    plan = _plan(inst, [[1, 2], [3]])
    assert validate(inst, plan) == [] and plan.dropped(inst) == (4,)
    assert Objective("travel_time").value(inst, plan) == pytest.approx(plan.travel_time(inst) + 7)
    assert [v.kind for v in validate(inst, _plan(inst, [[1, 4], [3]]))] == ["coverage"]


@given(
    starts=st.lists(st.integers(0, 40), min_size=1, max_size=7),
    lengths=st.lists(st.integers(1, 15), min_size=7, max_size=7),
)
@settings(max_examples=examples(60), deadline=None)
def test_peak_load_is_the_most_intervals_covering_one_instant(starts, lengths):
    spans = [(float(s), float(s + w)) for s, w in zip(starts, lengths)]
    load, at = peak_load(spans)
    # independently: the load just after each start (integer times: +0.5 never crosses another end)
    best = max(sum(a <= s + 0.5 < b for a, b in spans) for s, _ in spans)
    assert load == best and sum(a <= at < b for a, b in spans) == best


# ------------------------------------------------------------------ engines
def test_brute_staggers_a_dock_and_keeps_a_pair_on_one_robot():
    inst = instance_from_dict(
        _line(resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2]}], pickup_delivery=[[3, 4]])
    )
    r = solve(inst, "ca", "brute")
    assert r.status.value == "optimal" and validate(inst, r.plan) == []
    rob = r.plan.robot_of(4)
    assert rob[3] == rob[4]
    # by hand: the route through node 4 (40 m out) drives >= 80 s and the other >= 20 s, so 100 s
    # at best; [2, 3, 4] + [1] serves 1 and 2 at [10, 30) and [20, 40) s (the dock refuses it),
    # [3, 4, 2] + [1] serves 2 at [100, 120) s: 100 s, the optimum, on the dock's terms
    assert r.objective == pytest.approx(100.0)
    assert r.plan.start[rob[2] - 1][r.plan.routes[rob[2] - 1].index(2)] >= 30.0


def test_brute_drops_an_optional_task_only_when_its_penalty_is_below_the_detour():
    for penalty, dropped in ((10.0, (4,)), (1000.0, ())):
        doc = _line()
        doc["nodes"][3]["penalty_s"] = penalty  # node 4 at 40 m: 20 s of extra driving on the way of 3
        inst = instance_from_dict(doc)
        r = solve(inst, "ca", "brute")
        assert r.plan.dropped(inst) == dropped
        assert r.objective == pytest.approx(Objective("travel_time").value(inst, r.plan))


def test_engines_that_cannot_plan_a_rule_refuse_it_naming_those_that_can(tmp_path, capsys):
    doc = _line(resources=[{"name": "dock", "capacity": 2, "nodes": [1, 2, 3]}])
    f = tmp_path / "dock2.json"
    f.write_text(json.dumps(doc))
    assert main(["solve", str(f), "--solver", "milp"]) == 2
    err = capsys.readouterr().err.strip()
    assert "resources of capacity above 1" in err and "cpsat" in err and "milp," not in err


def test_a_capacity_one_resource_is_planned_by_the_milp_as_conflict_pairs():
    inst = instance_from_dict(_line(robots=2, resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2]}]))
    for scheme in ("ca", "cua"):
        m, b = solve(inst, scheme, "milp", time_limit=20), solve(inst, scheme, "brute")
        assert m.scheme == scheme and validate(inst, m.plan, scheme) == []
        assert m.objective == pytest.approx(b.objective, rel=1e-6)


def test_the_precheck_does_not_blame_an_optional_task():
    doc = _line()
    doc["nodes"][3]["window_s"] = [0, 1]  # cannot be reached in time
    assert solve(instance_from_dict(doc), "ca", "brute").status.value == "infeasible"
    doc["nodes"][3]["penalty_s"] = 50
    r = solve(instance_from_dict(doc), "ca", "brute")
    assert r.status.value == "optimal" and r.plan.dropped(instance_from_dict(doc)) == (4,)


@given(seed=st.integers(0, 10_000), drop=st.lists(st.booleans(), min_size=5, max_size=5))
@settings(max_examples=examples(15), deadline=None)
def test_the_quick_bound_holds_with_optional_tasks(seed, drop):
    inst = br.generate("A", nodes=5, robots=2, seed=seed, window_s=(0.0, 600.0), depot_window_s=(0.0, 600.0))
    pen = np.where(drop, 15.0, np.inf)
    inst = inst.replace(penalty=pen)
    for objective in (Objective("travel_time"), Objective("makespan"), Objective("weighted", (1.0, 2.0))):
        r = solve(inst, "cua", "brute", objective=objective)
        lb = quick_lower_bound(inst, objective)
        if r.plan is not None and lb is not None:
            assert lb.bound <= r.objective + 1e-6


# ------------------------------------------------------------------ floors and commands
def test_a_floor_makes_each_shared_vertex_a_station_and_lets_robots_idle(tmp_path):
    out = tmp_path / "fl.json"
    floor = "examples/floor_nav2.geojson"
    assert main(["generate", "--floor", floor, "--tasks", "3,3,5,7,7,7", "--robots", "3", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["robots_may_idle"] is True
    assert [(r["capacity"], r["nodes"]) for r in doc["resources"]] == [(1, [1, 2]), (1, [4, 5, 6])]
    args = ["generate", "--floor", floor, "--tasks", "3,3,5", "--station-capacity", "0", "--no-idle"]
    assert main([*args, "--robots", "2", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert "resources" not in doc and "robots_may_idle" not in doc


def test_station_capacity_needs_a_floor(capsys):
    assert main(["generate", "--station-capacity", "2", "--out", "-"]) == 2
    assert "--station-capacity needs --floor" in capsys.readouterr().err


def test_mutex_groups_are_refused_or_planned_over_services(tmp_path, capsys):
    text = open("examples/floor_rmf.yaml").read()
    text = text.replace("{name: pick_a1}", "{name: pick_a1, mutex: cellA}")
    text = text.replace("{name: pick_a2}", "{name: pick_a2, mutex: cellA}")
    text = text.replace("- [3, 13, {speed_limit: 0.5}]", "- [3, 13, {speed_limit: 0.5, mutex: dockA}]")
    floor = tmp_path / "mutex.yaml"
    floor.write_text(text)
    out = tmp_path / "m.json"
    args = ["generate", "--floor", str(floor), "--tasks", "pick_a1,pick_a2,pick_b1", "--robots", "2", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "'cellA', 'dockA'" in err and "--mutex services" in err
    assert main([*args, "--mutex", "services"]) == 0
    assert json.loads(out.read_text())["resources"] == [{"name": "mutex cellA", "capacity": 1, "nodes": [1, 2]}]


def test_brute_cpsat_and_the_heuristic_agree_with_a_resource_a_pair_and_an_optional_task():
    doc = _line(
        robots=2,
        resources=[{"name": "dock", "capacity": 1, "nodes": [1, 2]}],
        pickup_delivery=[[3, 4]],
    )
    doc["nodes"].append({"xy_m": [0, 45], "service_s": 20, "window_s": [0, 900], "penalty_s": 60})
    inst = instance_from_dict(doc)
    results = {
        name: solve(
            inst, "ca", name, time_limit=20, seed=0, **({"params": {"iterations": 400}} if name == "heuristic" else {})
        )
        for name in ("brute", "cpsat", "heuristic")
    }
    for name, r in results.items():
        assert r.plan is not None and validate(inst, r.plan) == [], name
    objectives = {name: r.objective for name, r in results.items()}
    assert objectives["cpsat"] == pytest.approx(objectives["brute"], rel=1e-6)
    assert objectives["heuristic"] == pytest.approx(objectives["brute"], rel=1e-6)
    # by hand: node 5 lies 45 m north of the depot; its cheapest detour, node 4 → 5 → depot, adds
    # 60.2 + 45 − 40 = 65.2 s of travel, more than its 60 s penalty
    assert results["brute"].plan.dropped(inst) == (5,)


def test_a_dropped_task_has_no_rate_and_the_solution_file_stays_valid(tmp_path, capsys):
    from beamroute.evaluate import evaluate

    inst = br.generate("A", nodes=5, robots=2, seed=1)
    pen = np.full(5, np.inf)
    pen[4] = 1e-3  # cheaper to drop than any detour
    inst = inst.replace(penalty=pen)
    r = solve(inst, "ca", "brute")
    assert r.plan.dropped(inst) == (5,)
    ev = evaluate(inst, r.plan, seed=0)
    assert np.isnan(ev.rate_bps[4]) and np.isfinite(ev.rate_bps[:4]).all()
    assert ev.overall_bps == pytest.approx(float(ev.rate_bps[:4].mean()))
    f = tmp_path / "inst.json"
    f.write_text(json.dumps(instance_to_dict(inst)))
    out = tmp_path / "sol.json"
    assert main(["solve", str(f), "--solver", "brute", "--json", str(out), "--quiet"]) == 0
    sol = json.loads(out.read_text())
    assert sol["rate"]["per_node_mbps"][4] is None and sol["dropped"] == [5]
    assert main(["validate", str(out)]) == 0
