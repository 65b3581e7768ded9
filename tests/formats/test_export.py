"""Plans out: VDA 5050 2.1.0 orders checked with ``jsonschema`` against the official
schema, and VRPLIB ``.sol`` files read back with :func:`read_vrplib_solution`.

The drive of every order is checked independently of the export: each edge must be a lane of
the floor (or, on euclidean/matrix instances, join two stops), and the edges' length / maxSpeed
summed per robot must equal the plan's travel time, i.e. the shortest-path times the instance
was built with.
"""

from __future__ import annotations

import json
import math
import re
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute.formats import read_vrplib_solution, write_solution
from beamroute.formats.export import SERVE_ACTION, vda5050_orders, write_vda5050, write_vrplib_solution
from beamroute.formats.floor_instance import floor_instance
from beamroute.formats.floors import read_floor
from beamroute.instance import generate
from beamroute.plan import Plan
from beamroute.solvers import solve
from beamroute.travel import GraphTravel
from conftest import examples

jsonschema = pytest.importorskip("jsonschema")

ROOT = Path(__file__).resolve().parents[2]
SCHEMA_PATH = ROOT.parent / "shared" / "standards" / "vda5050-2.1.0" / "order.schema"
EXAMPLES = ROOT / "examples"
OFFICE = ROOT.parent / "shared" / "standards" / "open-rmf" / "office_nav.yaml"


@pytest.fixture(scope="module")
def validator():
    if not SCHEMA_PATH.exists():
        pytest.skip("../shared/standards/vda5050-2.1.0/order.schema not present")
    schema = json.loads(SCHEMA_PATH.read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema, format_checker=cls.FORMAT_CHECKER)


def _partition_plan(instance, seed: int) -> Plan:
    """Every node once, every robot at least one, in a seeded order (earliest times)."""
    rng = np.random.default_rng(seed)
    nodes = rng.permutation(np.arange(1, instance.n + 1))
    cuts = np.sort(rng.choice(np.arange(1, instance.n), size=instance.robots - 1, replace=False))
    return Plan.from_routes(instance, [list(map(int, r)) for r in np.split(nodes, cuts)])


def _check_orders(instance, plan: Plan, orders: list[dict], validator) -> None:
    assert len(orders) == plan.n_robots
    model = instance.travel_model
    graph = model.graph if isinstance(model, GraphTravel) else None
    served = []
    for order, route in zip(orders, plan.routes):
        validator.validate(order)
        assert order["version"] == "2.1.0"
        # the schema's date-time format needs an optional checker: check VDA 5050's form here
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d\dZ", order["timestamp"])
        nodes, edges = order["nodes"], order["edges"]
        assert len(edges) == len(nodes) - 1
        assert [n["sequenceId"] for n in nodes] == list(range(0, 2 * len(nodes), 2))
        assert [e["sequenceId"] for e in edges] == list(range(1, 2 * len(edges), 2))
        assert all(x["released"] for x in nodes + edges)
        assert nodes[0]["nodeId"] == nodes[-1]["nodeId"]  # depot to depot
        seconds = 0.0
        for e, a, b in zip(edges, nodes[:-1], nodes[1:]):
            assert (e["startNodeId"], e["endNodeId"]) == (a["nodeId"], b["nodeId"])
            if graph is not None:
                u, v = graph.vertex(a["nodeId"]), graph.vertex(b["nodeId"])
                lane = graph.lane_index(u, v)  # raises if the edge is no lane
                assert e["length"] == pytest.approx(graph.lane_length(lane))
                assert e["maxSpeed"] == pytest.approx(min(instance.speed, graph.speed_limit[lane]))
            if "length" in e:
                pa, pb = a["nodePosition"], b["nodePosition"]
                assert e["length"] == pytest.approx(math.hypot(pb["x"] - pa["x"], pb["y"] - pa["y"]), abs=1e-9)
                seconds += e["length"] / e["maxSpeed"]
        want = float(instance.travel[[0, *route], [*route, instance.end]].sum()) if route else 0.0
        if instance.travel_kind != "matrix":
            assert seconds == pytest.approx(want, rel=1e-9, abs=1e-9)
        acts = [(n, a) for n in nodes for a in n["actions"]]
        assert [a["actionType"] for _, a in acts] == [SERVE_ACTION] * len(route)
        for (node, act), v, t in zip(acts, route, plan.start[plan.routes.index(route)]):
            params = {p["key"]: p["value"] for p in act["actionParameters"]}
            assert params["node"] == v and params["duration"] == pytest.approx(instance.service[v - 1])
            if order["timestamp"].startswith("1970-01-01T00:00:00"):  # start at the epoch: t_i seconds after
                when = datetime.fromisoformat(params["startTime"].replace("Z", "+00:00")).timestamp()
                assert when == pytest.approx(t, abs=0.006)
            if "nodePosition" in node:
                assert [node["nodePosition"]["x"], node["nodePosition"]["y"]] == pytest.approx(instance.xy[v - 1])
            served.append(v)
        assert len({a["actionId"] for _, a in acts}) == len(acts)
    assert sorted(served) == list(range(1, instance.n + 1))


def test_orders_on_rmf_floor_solved_by_brute(validator, tmp_path):
    floor = read_floor(EXAMPLES / "floor_rmf.yaml")
    inst = floor_instance(floor, 2, tasks=["pick_a1", "pick_b2", "pick_c1", "dock_in"])
    res = solve(inst, "ca", "brute")
    assert res.plan is not None
    paths = write_vda5050(
        tmp_path / "orders", inst, res.plan, serials=["agv-7", "agv-9"], map_id="L1", start="2026-12-15T08:00:00Z"
    )
    assert [p.name for p in paths] == ["agv-7.json", "agv-9.json"]
    orders = [json.loads(p.read_text()) for p in paths]
    _check_orders(inst, res.plan, orders, validator)
    assert orders[0]["orderId"].endswith("agv-7") and orders[0]["nodes"][0]["nodePosition"]["mapId"] == "L1"
    assert orders[0]["timestamp"] == "2026-12-15T08:00:00.00Z"


def test_one_way_aisle_route_by_hand(validator):
    """pick_b2 -> pick_b1 against the one-way aisle goes round by aisle A: the order says so."""
    floor = read_floor(EXAMPLES / "floor_rmf.yaml")
    inst = floor_instance(floor, 1, tasks=["pick_b2", "pick_b1"], speed_mps=1.0)
    plan = Plan.from_routes(inst, [[1, 2]])
    (order,) = vda5050_orders(inst, plan)
    _check_orders(inst, plan, [order], validator)
    ids = [n["nodeId"] for n in order["nodes"]]
    assert ids[:5] == ["charger_1", "#1", "#2", "pick_b1", "pick_b2"]  # up the aisle: 4 + 6 + 4 + 4 m
    # back to pick_b1 against the aisle: round by aisle A or aisle C (a tie, 32 m either way)
    assert ids[5] == "#11" and ids[6] in ("#10", "#12") and ids[10:12] == ["#2", "pick_b1"]
    # and home: aisle B is one-way north, so up again and down aisle A (no tie: 30 m)
    assert ids[12:] == ["pick_b2", "#11", "#10", "pick_a2", "pick_a1", "#1", "charger_1"]
    assert ("pick_b2", "pick_b1") not in {(e["startNodeId"], e["endNodeId"]) for e in order["edges"]}
    assert sum(e["length"] for e in order["edges"][4:11]) == pytest.approx(32.0)
    # served: pick_b2 (node 1) at the 5th node, pick_b1 (node 2) at the 12th
    assert [i for i, n in enumerate(order["nodes"]) if n["actions"]] == [4, 11]
    params = {p["key"]: p["value"] for p in order["nodes"][4]["actions"][0]["actionParameters"]}
    assert params["startTime"] == "1970-01-01T00:00:18.00Z"  # 4 + 6 + 4 + 4 m at 1 m/s


def test_orders_nav2_with_waypoints_and_office(validator):
    inst = floor_instance(read_floor(EXAMPLES / "floor_nav2.geojson"), 2, tasks=["8", "6", "2"], depot="0")
    plan = _partition_plan(inst, 1)
    _check_orders(inst, plan, vda5050_orders(inst, plan), validator)
    if OFFICE.exists():
        inst = floor_instance(read_floor(OFFICE), 3, random_tasks=9, seed=5)
        plan = _partition_plan(inst, 2)
        _check_orders(inst, plan, vda5050_orders(inst, plan), validator)


@pytest.mark.slow
def test_orders_euclidean_nodes_are_the_stops(validator):
    inst = generate("B", 7, 2, seed=3)
    res = solve(inst, "ca", "brute")
    orders = vda5050_orders(inst, res.plan)
    _check_orders(inst, res.plan, orders, validator)
    for order, route in zip(orders, res.plan.routes):
        assert [n["nodeId"] for n in order["nodes"]] == ["depot", *(f"node{v}" for v in route), "depot"]


def test_orders_matrix_have_no_positions(validator, tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("depot,a,b,c\n0,4,9,3\n4,0,2,8\n9,2,0,6\n3,8,6,0\n")
    inst = floor_instance(read_floor(p), 2)
    plan = _partition_plan(inst, 0)
    orders = vda5050_orders(inst, plan)
    _check_orders(inst, plan, orders, validator)
    assert all("nodePosition" not in n for o in orders for n in o["nodes"])


@settings(max_examples=examples(25), deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 12), k=st.integers(1, 3))
def test_orders_property_random_tasks(validator, seed, n, k):
    floor = read_floor(EXAMPLES / "floor_rmf.yaml")
    inst = floor_instance(floor, min(k, n), random_tasks=n, seed=seed)
    plan = _partition_plan(inst, seed)
    _check_orders(inst, plan, vda5050_orders(inst, plan), validator)


def test_serials_checked():
    inst = generate("A", 3, 2, seed=0)
    plan = _partition_plan(inst, 0)
    with pytest.raises(ValueError, match="'a' is given twice"):
        vda5050_orders(inst, plan, serials=["a", "a"])
    with pytest.raises(ValueError, match="ISO 8601"):
        vda5050_orders(inst, plan, start="yesterday")


# ------------------------------------------------------------------ VRPLIB .sol
@pytest.mark.parametrize(
    "make",
    [
        lambda: generate("A", 9, 3, seed=2),
        lambda: floor_instance(read_floor(EXAMPLES / "floor_nav2.geojson"), 2, random_tasks=6, seed=3),
    ],
)
def test_vrplib_solution_round_trip(tmp_path, make):
    inst = make()
    plan = _partition_plan(inst, 4)
    path = write_vrplib_solution(tmp_path / "plan.sol", inst, plan)
    sol = read_vrplib_solution(path)
    assert sol["routes"] == [list(r) for r in plan.routes]
    assert sol["cost"] == pytest.approx(plan.travel_time(inst), abs=1e-6)
    again = Plan.from_routes(inst, sol["routes"])
    assert again.travel_time(inst) == pytest.approx(sol["cost"], abs=1e-6)
    assert path.read_text().splitlines()[0] == f"Route #1: {' '.join(map(str, plan.routes[0]))}"


# ------------------------------------------------------------------ CLI
def _cli(*args: str) -> int:
    from beamroute.cli import main

    return main(list(args))


def test_cli_generate_solve_validate_export(tmp_path, capsys, validator):
    inst_path, sol_path = tmp_path / "inst.json", tmp_path / "plan.json"
    assert (
        _cli(
            "generate",
            "--floor",
            str(EXAMPLES / "floor_rmf.yaml"),
            "--tasks",
            "pick_a1,pick_b2,dock_in",
            "--robots",
            "2",
            "-o",
            str(inst_path),
        )
        == 0
    )
    assert _cli("solve", str(inst_path), "--solver", "brute", "--json", str(sol_path)) == 0
    assert _cli("validate", str(sol_path)) == 0
    assert _cli("export", str(sol_path), "--format", "vda5050", "-o", str(tmp_path / "orders"), "--serials", "a,b") == 0
    for p in sorted((tmp_path / "orders").glob("*.json")):
        validator.validate(json.loads(p.read_text()))
    assert _cli("export", str(sol_path), "--format", "vrplib", "-o", str(tmp_path / "plan.sol")) == 0
    assert read_vrplib_solution(tmp_path / "plan.sol")["routes"]
    capsys.readouterr()
    assert _cli("export", str(sol_path), "--format", "vda5050", "-o", str(tmp_path / "o2"), "--serials", "a") == 2
    assert "--serials" in capsys.readouterr().err
    assert _cli("export", str(inst_path), "--format", "vrplib", "-o", str(tmp_path / "x.sol")) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1


def test_cli_export_refuses_invalid_or_empty_plan(tmp_path, capsys):
    inst = generate("A", 4, 2, seed=0)
    res = solve(inst, "ca", "brute")
    path = write_solution(tmp_path / "p.json", inst, res)
    data = json.loads(path.read_text())
    data["routes"][0]["arrival_s"] = [t + 50 for t in data["routes"][0]["arrival_s"]]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert _cli("export", str(bad), "--format", "vrplib", "-o", str(tmp_path / "b.sol")) == 1
    assert "cannot export an invalid plan" in capsys.readouterr().err
    data["routes"] = []
    bad.write_text(json.dumps(data))
    assert _cli("export", str(bad), "--format", "vda5050", "-o", str(tmp_path / "e")) == 1
    assert not (tmp_path / "b.sol").exists()


# ------------------------------------------------------------------ charging stops
def _charged_orders_check(instance, plan: Plan, orders: list[dict], validator) -> list[list[tuple[str, list]]]:
    """Schema-valid orders whose edges drive the plan's travel (charger detours included);
    returns per order its nodes as ``(nodeId, [actionType, …])``."""
    out = []
    for k, order in enumerate(orders):
        validator.validate(order)
        nodes, edges = order["nodes"], order["edges"]
        assert len(edges) == len(nodes) - 1
        assert [n["sequenceId"] for n in nodes] == list(range(0, 2 * len(nodes), 2))
        for e, a, b in zip(edges, nodes[:-1], nodes[1:]):
            assert (e["startNodeId"], e["endNodeId"]) == (a["nodeId"], b["nodeId"])
        seconds = sum(e["length"] / e["maxSpeed"] for e in edges)
        one = Plan((plan.routes[k],), (plan.start[k],), (plan.returns[k],), (plan.route_charges(k),))
        assert seconds == pytest.approx(one.travel_time(instance), rel=1e-9, abs=1e-9)
        acts = [a for n in nodes for a in n["actions"]]
        assert len({a["actionId"] for a in acts}) == len(acts)
        for n in nodes:
            for a in n["actions"]:
                if a["actionType"] in ("startCharging", "stopCharging"):
                    assert a["blockingType"] == "HARD"
        out.append([(n["nodeId"], [a["actionType"] for a in n["actions"]]) for n in nodes])
    return out


def _when(action: dict) -> float:
    params = {p["key"]: p["value"] for p in action["actionParameters"]}
    return datetime.fromisoformat(params["startTime"].replace("Z", "+00:00")).timestamp()


def test_orders_with_charging_stops(validator):
    from charged_plan import charged_instance, charged_plan

    inst = charged_instance()
    plan = charged_plan(inst)
    orders = vda5050_orders(inst, plan)
    shapes = _charged_orders_check(inst, plan, orders, validator)
    charge = ["startCharging", "stopCharging"]
    assert shapes[0] == [
        ("depot", []),
        ("node1", [SERVE_ACTION]),
        ("charger:c1", charge),
        ("node2", [SERVE_ACTION]),
        ("node3", [SERVE_ACTION]),
        ("depot", []),
    ]
    assert shapes[1][2] == ("charger:c2", charge)
    node = orders[0]["nodes"][2]
    assert [node["nodePosition"]["x"], node["nodePosition"]["y"]] == pytest.approx([10.0, -30.0])
    start, stop = node["actions"]
    (c,) = plan.charges[0]
    assert _when(start) == pytest.approx(c.start, abs=0.006) and _when(stop) == pytest.approx(c.end, abs=0.006)
    params = {p["key"]: p["value"] for p in start["actionParameters"]}
    assert params["charger"] == "c1" and params["duration"] == pytest.approx(40.0)
    assert params["energy"] == pytest.approx(c.wh)


def test_orders_charge_along_the_lanes(validator):
    """On a floor: a charge at the start's own vertex shares the first node; one at a lane
    vertex is the node of that vertex on the lane path, between the two services."""
    from beamroute.battery import Battery, Charge, Charger
    from beamroute.charging import route_timeline

    floor = read_floor(EXAMPLES / "floor_rmf.yaml")
    base = floor_instance(floor, 1, tasks=["pick_b2", "pick_b1"], speed_mps=1.0)
    g = base.travel_model.graph
    home, aisle = g.vertex("charger_1"), g.vertex("#11")
    inst = base.replace(
        batteries=(Battery(100.0, 20.0, 5.0, 0.5),),
        chargers=(
            Charger("home", tuple(map(float, g.xy[home])), 3600.0, vertex=home),
            Charger("aisle", tuple(map(float, g.xy[aisle])), 3600.0, vertex=aisle),
        ),
    )
    route = (1, 2)
    tl = route_timeline(
        inst, 0, route, Plan.from_routes(inst, [route]).start[0], [Charge(0, 0, 0, 30, 0), Charge(1, 1, 0, 20, 0)]
    )
    plan = Plan((route,), (tl.starts,), (tl.back,), (tl.charges,))
    from beamroute.verify.plan_checks import validate

    assert validate(inst, plan) == []
    (order,) = vda5050_orders(inst, plan)
    (shape,) = _charged_orders_check(inst, plan, [order], validator)
    charge = ["startCharging", "stopCharging"]
    assert shape[0] == ("charger_1", charge)  # charging where it starts: the first node
    ids = [i for i, _ in shape]
    served = [i for i, (_, a) in enumerate(shape) if SERVE_ACTION in a]
    at_aisle = [i for i, (_, a) in enumerate(shape) if a == charge and i > 0]
    assert len(served) == 2 and len(at_aisle) == 1 and served[0] < at_aisle[0] < served[1]
    assert ids[at_aisle[0]] == "#11" and ids[at_aisle[0] - 1] == "pick_b2"
    for u, v in zip(ids[:-1], ids[1:]):  # every edge a lane
        g.lane_index(g.vertex(u), g.vertex(v))


def test_orders_charge_at_a_served_node_shares_its_node(validator):
    from beamroute.battery import Battery, Charge, Charger
    from beamroute.charging import route_timeline

    base = generate("A", 4, 1, seed=0)
    inst = base.replace(
        batteries=(Battery(100.0, 60.0, 5.0, 0.2),),
        chargers=(Charger("n2", tuple(map(float, base.xy[1])), 1000.0, node=2),),
    )
    route = (1, 2, 3, 4)
    tl = route_timeline(inst, 0, route, Plan.from_routes(inst, [route]).start[0], [Charge(0, 2, 0, 15, 0)])
    plan = Plan((route,), (tl.starts,), (tl.back,), (tl.charges,))
    (order,) = vda5050_orders(inst, plan)
    (shape,) = _charged_orders_check(inst, plan, [order], validator)
    assert shape == [
        ("depot", []),
        ("node1", [SERVE_ACTION]),
        ("node2", [SERVE_ACTION, "startCharging", "stopCharging"]),
        ("node3", [SERVE_ACTION]),
        ("node4", [SERVE_ACTION]),
        ("depot", []),
    ]


def test_cli_exports_a_charged_plan(tmp_path, validator):
    from beamroute.solvers.result import Result, Status, Termination
    from charged_plan import charged_instance, charged_plan

    inst = charged_instance()
    plan = charged_plan(inst)
    res = Result(
        status=Status.FEASIBLE,
        termination=Termination.TIME_LIMIT,
        scheme="ca",
        solver="fixed",
        objective=plan.travel_time(inst),
        plan=plan,
    )
    path = write_solution(tmp_path / "plan.json", inst, res)
    assert _cli("export", str(path), "--format", "vda5050", "-o", str(tmp_path / "orders")) == 0
    orders = [json.loads(p.read_text()) for p in sorted((tmp_path / "orders").glob("*.json"))]
    assert orders == vda5050_orders(inst, plan)
    for order in orders:
        validator.validate(order)
