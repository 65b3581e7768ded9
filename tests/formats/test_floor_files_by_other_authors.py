"""The floor readers on files written as independent authors would write them."""

from __future__ import annotations

import dataclasses
import heapq
import json
import math
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml

from beamroute.fleet import Robot
from beamroute.formats.floor_instance import floor_instance
from beamroute.formats.floors import FloorMatrix, read_floor
from beamroute.plan import Plan
from beamroute.plotting.page import PlanView, task_rows
from beamroute.solvers import solve

M = [[0, 12, 7], [14, 0, 3], [6, 3, 0]]


@pytest.mark.parametrize(
    "raw",
    [
        # Excel, decimal-comma locale
        b"\xef\xbb\xbfname;dock;s1;s2\r\ndock;0;12;7\r\ns1;14;0;3\r\ns2;6;3;0\r\n\r\n\r\n",
        b"dock;s1;s2\n0;12;7\n14;0;3\n6;3;0\n",
        b"# seconds, depot first\n0\t12\t7\n14\t0\t3\n6\t3\t0\n",  # comment line with a comma
    ],
)
def test_csv_semicolons_and_comment_first_line(tmp_path, raw):
    path = tmp_path / "times.csv"
    path.write_bytes(raw)
    floor = read_floor(path)
    assert isinstance(floor, FloorMatrix)
    assert np.array_equal(floor.matrix, np.array(M, dtype=float))


def test_csv_semicolons_with_decimal_commas(tmp_path):
    path = tmp_path / "times.csv"
    path.write_text("a;b\n0;2,5\n1,25;0\n")
    floor = read_floor(path)
    assert isinstance(floor, FloorMatrix)
    assert floor.names == ("a", "b")
    assert np.array_equal(floor.matrix, np.array([[0, 2.5], [1.25, 0]]))


def test_report_task_rows_use_each_robots_own_travel(tmp_path):
    """The report's task table: a slow robot starting away from the depot arrives when *its*
    travel says (start vertex, its speed), not at the shared instance speed from the depot."""

    floor = tmp_path / "line.yaml"
    floor.write_text(
        "levels:\n  L1:\n    vertices:\n    - [0, 0, {name: dock, is_charger: true}]\n"
        "    - [10, 0, {name: a}]\n    - [20, 0, {name: b}]\n"
        "    lanes: [[0, 1], [1, 0], [1, 2], [2, 1]]\n"
    )
    inst = floor_instance(read_floor(floor), 1, tasks=["a", "b"], seed=0, speed_mps=5.0, allow_wait=True)
    inst = dataclasses.replace(inst, fleet=(Robot(speed=1.0, start_xy=(20.0, 0.0)),))
    assert inst.robot_speed(0) == 1.0
    plan = Plan.from_routes(inst, [[2, 1]])
    rows = {r["node"]: r for r in task_rows(inst, PlanView("x", plan))}
    assert rows[2]["arrival"] == pytest.approx(0.0)  # it starts on b
    assert rows[1]["arrival"] == pytest.approx(0.0 + 5.0 + 10.0)  # b's service, then 10 m at 1 m/s


def test_tiny_cell_side_is_bad_input_not_a_memory_error(tmp_path):
    """``--cell-side 0.01`` on a 15 m floor asked for ~176,000 cells and died allocating their
    [B, B] geometry (internal error, exit 3); it is an option error naming ``--cell-side``."""
    from beamroute.formats.floor_instance import FloorOptionError, hex_cover

    xy = [(0.0, 0.0), (15.0, 6.0)]
    with pytest.raises(FloorOptionError, match=r"^cell_side: 0.01 m cells would need about"):
        hex_cover(xy, 0.01)
    assert len(hex_cover(xy, 1.0)) == 50  # a sane side still works


def test_tiny_cell_side_cli_exit_2(tmp_path):
    from typer.testing import CliRunner

    from beamroute.cli.app import app

    floor = tmp_path / "f.yaml"
    floor.write_text(
        "levels:\n  L1:\n    vertices:\n    - [0, 0, {name: dock}]\n    - [15, 6, {name: a}]\n"
        "    lanes: [[0, 1], [1, 0]]\n"
    )
    r = CliRunner().invoke(
        app,
        [
            "generate",
            "--floor",
            str(floor),
            "--tasks",
            "a",
            "--robots",
            "1",
            "--cell-side",
            "0.01",
            "-o",
            str(tmp_path / "i.json"),
        ],
    )
    assert r.exit_code == 2
    assert "--cell-side" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize("serial", ["a/b", "../up", ".hidden", "agv 1", "x#", "c+d"])
def test_vda5050_serial_that_is_a_path_is_refused(tmp_path, serial):
    """``--serials a/b,c`` wrote ``DIR/a/b.json`` (a sub-folder; ``../x`` escaped DIR); a
    serial number may only hold VDA 5050's topic-level characters."""
    from beamroute.formats.export import write_vda5050
    from beamroute.instance import generate

    inst = generate("A", 3, robots=2, seed=1)
    plan = solve(inst, "ca", "brute").plan
    with pytest.raises(ValueError, match=r"^serials: .* VDA 5050 does not allow"):
        write_vda5050(tmp_path / "orders", inst, plan, serials=[serial, "agv-2"])
    assert not (tmp_path / "up.json").exists() and not (tmp_path / "orders").exists()
    paths = write_vda5050(tmp_path / "orders", inst, plan, serials=["agv:1", "AGV_2.b"])
    assert [p.name for p in paths] == ["agv:1.json", "AGV_2.b.json"]


# ------------------------------------------------------------------ end to end, own Dijkstra
DATA = Path(__file__).parent / "data" / "floors"
SCHEMA = Path(__file__).resolve().parents[3] / "shared" / "standards" / "vda5050-2.1.0" / "order.schema"


def _dijkstra(adj: dict, src, speed: float) -> dict:
    """Least seconds from ``src`` over ``adj[u] = [(v, metres, limit or None)]`` (own code)."""
    dist, heap = {src: 0.0}, [(0.0, src)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist[u]:
            continue
        for v, length, limit in adj[u]:
            nd = d + length / (min(speed, limit) if limit else speed)
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return dist


def _rmf_adjacency(path: Path, level: str) -> tuple[list[str], dict]:
    lv = yaml.safe_load(path.read_text())["levels"][level]
    xy = [(float(v[0]), float(v[1])) for v in lv["vertices"]]
    names = [((v[2] or {}).get("name") if len(v) > 2 else "") or f"#{i}" for i, v in enumerate(lv["vertices"])]
    adj: dict = {i: [] for i in range(len(xy))}
    for a, b, *rest in lv["lanes"]:
        limit = (rest[0] or {}).get("speed_limit") if rest else None
        adj[a].append((b, math.dist(xy[a], xy[b]), limit if limit and limit > 0 else None))
    return names, adj


def _nav2_adjacency(path: Path) -> tuple[list[str], dict]:
    feats = json.loads(path.read_text())["features"]
    xy = {f["properties"]["id"]: tuple(f["geometry"]["coordinates"]) for f in feats if f["geometry"]["type"] == "Point"}
    adj: dict = {k: [] for k in xy}
    for f in feats:
        g, p = f["geometry"], f["properties"]
        if g["type"] != "MultiLineString":
            continue
        pts = [c for line in g.get("coordinates", []) for c in line] or [xy[p["startid"]], xy[p["endid"]]]
        adj[p["startid"]].append((p["endid"], sum(math.dist(a, b) for a, b in zip(pts, pts[1:])), None))
    return [str(k) for k in xy], {str(k): [(str(v), length, lim) for v, length, lim in e] for k, e in adj.items()}


@pytest.mark.slow
@pytest.mark.parametrize("case", ["rmf_L1", "rmf_L2", "nav2"])
def test_independent_floor_files_end_to_end(case):
    """Files written the way Open-RMF's and Nav2's tools write them (two levels with lifts,
    doors, ``graph_idx``, orientation constraints, ``speed_limit: 0``, self-loops; a Nav2 graph
    with CRS, ``frame``, ``metadata``, ``operations``, edges without coordinates, 0 costs, one-way
    edges, a drawn polyline, a polygon region): every engine's optimum equals brute, each route's
    travel time equals my own Dijkstra on the raw file, and every order passes the schema."""
    from beamroute.formats.export import vda5050_orders

    if case == "nav2":
        path = DATA / "review_nav2_sample_style.geojson"
        names, adj = _nav2_adjacency(path)
        tasks, level = ["1", "2", "4", "5", "6"], None
    else:
        path, level = DATA / "review_two_levels.yaml", case[-2:]
        names, adj = _rmf_adjacency(path, level)
        tasks = ["pick_a", "pick_b", "drop_c", "#1"] if level == "L1" else ["upstairs_pick", "lift_1_L2"]
        adj = {names[k]: [(names[v], length, lim) for v, length, lim in e] for k, e in adj.items()}
    inst = floor_instance(read_floor(path, level=level), 2, tasks=tasks, seed=0)
    depot = inst.travel_model.graph.names[inst.travel_model.depot_vertex]
    vertex = [depot, *tasks, depot]
    ref = solve(inst, "ca", "brute")
    for engine in ("milp", "cpsat", "heuristic"):
        r = solve(inst, "ca", engine, seed=0, time_limit=5)
        assert r.objective == pytest.approx(ref.objective, abs=1e-6), engine
    mine = sum(
        _dijkstra(adj, vertex[a], inst.speed)[vertex[b]]
        for route in ref.plan.routes
        if route
        for a, b in zip([0, *route], [*route, inst.n + 1])
    )
    assert ref.plan.travel_time(inst) == pytest.approx(mine, abs=1e-9)
    if SCHEMA.exists():
        schema = json.loads(SCHEMA.read_text())
        for order in vda5050_orders(inst, ref.plan):
            jsonschema.validate(order, schema)
