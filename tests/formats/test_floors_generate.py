"""``beamroute generate --floor`` and :func:`floor_instance`: tasks and depot on
vertices, the travel model, the cells covering the floor, and one-line errors (exit 2)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute.cli import main
from beamroute.formats import read_instance
from beamroute.formats.floor_instance import FloorOptionError, default_cell_side, floor_instance, hex_cover
from beamroute.formats.floors import read_floor
from beamroute.instance import InstanceError
from beamroute.network import from_positions
from beamroute.travel import GraphTravel, MatrixTravel
from conftest import examples

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
DATA = Path(__file__).parent / "data" / "floors"
OFFICE = ROOT.parent / "shared" / "standards" / "open-rmf" / "office_nav.yaml"


def test_named_tasks_depot_default_charger_and_positions():
    floor = read_floor(EXAMPLES / "floor_rmf.yaml")
    inst = floor_instance(floor, 2, tasks=["pick_a1", "pick_b2", "dock_in"], speed_mps=2.0)
    model = inst.travel_model
    assert isinstance(model, GraphTravel)
    assert [floor.names[v] for v in model.node_vertex] == ["pick_a1", "pick_b2", "dock_in"]
    assert floor.names[model.depot_vertex] == "charger_1"  # the charger
    assert inst.depot_xy.tolist() == [0.0, 0.0] and inst.xy.tolist() == [[4, 4], [10, 8], [20, 12]]
    # by hand at 2 m/s: depot -> pick_a1 8 m; pick_a1 -> pick_b2: down 4, east 6, up 8 = 18 m
    assert inst.travel[0, 1] == pytest.approx(4.0) and inst.travel[1, 2] == pytest.approx(9.0)
    # dock_in lane is limited to 0.5 m/s: pick_b2 -> (10,12) -> (16,12) 10 m, then 4 m at 0.5
    assert inst.travel[2, 3] == pytest.approx(10 / 2.0 + 4 / 0.5)
    assert inst.network is not None and inst.network.cell_side == 5.0  # 20 m floor: a quarter
    assert np.all(inst.network.in_cells(floor.xy))


def test_depot_parking_then_first_vertex_and_named(tmp_path):
    p = tmp_path / "f.yaml"
    p.write_text(
        "levels:\n  L:\n    vertices: [[0, 0], [3, 0, {name: p, is_parking_spot: true}], [6, 0, {name: q}]]\n"
        "    lanes: [[0, 1], [1, 0], [1, 2], [2, 1]]\n"
    )
    floor = read_floor(p)
    assert floor_instance(floor, 1, tasks=["q"]).travel_model.depot_vertex == 1
    assert floor_instance(floor, 1, tasks=["q"], depot="#0").travel_model.depot_vertex == 0
    nav2 = read_floor(EXAMPLES / "floor_nav2.geojson")
    assert floor_instance(nav2, 1, tasks=["4"]).travel_model.depot_vertex == 0
    assert floor_instance(nav2, 1, tasks=["4"], depot="8").depot_xy.tolist() == [10.0, 10.0]


def test_random_tasks_seeded_distinct_reachable_no_waypoints():
    nav2 = read_floor(EXAMPLES / "floor_nav2.geojson")
    a = floor_instance(nav2, 2, random_tasks=8, seed=11)
    b = floor_instance(nav2, 2, random_tasks=8, seed=11)
    verts = a.travel_model.node_vertex
    assert verts.tolist() == b.travel_model.node_vertex.tolist()
    assert len(set(verts.tolist())) == 8 and 0 not in verts  # the depot (vertex 0) is no task
    assert not nav2.waypoint[verts].any()  # the detour's two waypoints are never tasks
    with pytest.raises(FloorOptionError, match="only 8 vertices"):
        floor_instance(nav2, 2, random_tasks=9)


def test_unreachable_named_task_is_bad_input(tmp_path):
    p = tmp_path / "oneway.yaml"
    p.write_text(
        "levels:\n  L:\n    vertices: [[0, 0, {name: d, is_charger: true}], [5, 0, {name: t}], "
        "[9, 0, {name: u}]]\n    lanes: [[0, 1], [1, 0], [1, 2]]\n"
    )
    floor = read_floor(p)
    with pytest.raises(InstanceError, match="'u'"):
        floor_instance(floor, 1, tasks=["u"])
    inst = floor_instance(floor, 1, random_tasks=1)  # only t can be reached from d and back
    assert floor.names[inst.travel_model.node_vertex[0]] == "t"


def test_matrix_floor_tasks_subset_and_depot(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("hub,a,b,c\n0,4,9,3\n4,0,2,8\n9,2,0,6\n3,8,6,0\n")
    floor = read_floor(p)
    inst = floor_instance(floor, 1, tasks=["c", "a"])
    assert isinstance(inst.travel_model, MatrixTravel) and inst.network is None
    assert inst.travel_model.matrix.tolist() == [[0, 3, 4], [3, 0, 8], [4, 8, 0]]
    inst = floor_instance(floor, 1, tasks=["hub"], depot="b")
    assert inst.travel_model.matrix.tolist() == [[0, 9], [9, 0]]
    assert floor_instance(floor, 3).n == 3
    with pytest.raises(FloorOptionError, match="cell_side: a travel-time matrix has no positions") as err:
        floor_instance(floor, 1, cell_side=3.0)
    assert err.value.field == "cell_side" and err.value.argument and "--" not in str(err.value)
    with pytest.raises(FloorOptionError, match="no row named 'z'"):
        floor_instance(floor, 1, tasks=["z"])


def test_hex_cover_default_side():
    assert default_cell_side([[0, 0], [20, 8]]) == 5.0
    assert default_cell_side([[0, 0], [1, 1]]) == 2.0 and default_cell_side([[0, 0], [900, 0]]) == 50.0


@settings(max_examples=examples(40), deadline=None)
@given(w=st.floats(0.0, 100.0), h=st.floats(0.0, 100.0), side=st.floats(4.0, 60.0), x0=st.floats(-500, 500))
def test_hex_cover_covers_the_box(w, h, side, x0):
    box = np.array([[x0, -h / 2], [x0 + w, h / 2]])
    bs = hex_cover(box, side)
    net = from_positions(bs, side, 12)  # valid: neighbours exactly sqrt(3)·side apart
    rng = np.random.default_rng(0)
    pts = box[0] + rng.random((200, 2)) * (box[1] - box[0])
    assert np.all(net.in_cells(np.vstack([pts, box, [[x0, h / 2], [x0 + w, -h / 2]]])))
    # and not wastefully: no cell centre farther than a cell from the box
    gap = np.maximum(np.maximum(box[0] - bs, bs - box[1]), 0)
    assert np.all(np.hypot(gap[:, 0], gap[:, 1]) <= side * (1 + 1e-9))


# ------------------------------------------------------------------ CLI
def test_cli_generate_floor_writes_graph_instance(tmp_path, capsys):
    out = tmp_path / "inst.json"
    args = [
        "generate",
        "--floor",
        str(EXAMPLES / "floor_rmf.yaml"),
        "--tasks",
        "pick_a1,pick_c2",
        "--robots",
        "2",
        "--cell-side",
        "4",
        "--speed",
        "1.5",
        "-o",
        str(out),
    ]
    assert main(args) == 0
    inst = read_instance(out)
    assert inst.travel_kind == "graph" and inst.network.cell_side == 4.0 and inst.speed == 1.5
    assert inst.xy.tolist() == [[4, 4], [16, 8]]
    # 4 m + 4 m, then (4,4) -> (4,0) -> (16,0) -> (16,8): 4 + 12 + 8 = 24 m
    assert inst.travel[0, 1] == pytest.approx(8 / 1.5) and inst.travel[1, 2] == pytest.approx(24 / 1.5)
    bs = tmp_path / "bs.json"
    two = f"5,5;{5 + math.sqrt(3) * 5.7},5"  # two neighbouring cells of side 5.7 m
    assert (
        main(
            [
                "generate",
                "--floor",
                str(EXAMPLES / "floor_rmf.yaml"),
                "--tasks",
                "pick_a1,pick_c1",
                "-k",
                "1",
                "--bs",
                two,
                "--cell-side",
                "5.7",
                "-o",
                str(bs),
            ]
        )
        == 0
    )
    assert read_instance(bs).network.bs_xy.tolist() == [[5, 5], [pytest.approx(5 + math.sqrt(3) * 5.7), 5]]


def test_cli_generate_office_level_and_csv(tmp_path):
    if OFFICE.exists():
        out = tmp_path / "office.json"
        assert (
            main(
                [
                    "generate",
                    "--floor",
                    str(OFFICE),
                    "--level",
                    "L1",
                    "--tasks",
                    "pantry,lounge,coe",
                    "-k",
                    "2",
                    "-o",
                    str(out),
                ]
            )
            == 0
        )
        inst = read_instance(out)
        assert inst.depot_xy.tolist() == pytest.approx([11.553368836072618, -11.315970962255989])  # magni1_charger
    out = tmp_path / "m.json"
    assert main(["generate", "--floor", str(DATA / "matrix_header.csv"), "-k", "1", "-o", str(out)]) == 0
    assert read_instance(out).travel_kind == "matrix"


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--tasks", "pick_a1,nowhere"], ["--tasks", "'nowhere'"]),
        ([], ["--tasks", "--random-tasks"]),
        (["--tasks", "pick_a1,,pick_b1"], ["empty name"]),
        (["--random-tasks", "3", "--nodes", "4"], ["--nodes"]),
        (["--random-tasks", "3", "--layout", "hex_grid"], ["--layout"]),
        (["--random-tasks", "99"], ["--random-tasks"]),
        (["--random-tasks", "2", "--depot", "5,5"], ["--depot", "'5,5'"]),
        (["--random-tasks", "2", "--level", "L9"], ["level", "'L9'", "L1"]),
        (["--random-tasks", "2", "--bs", "0,0;1,1"], ["base station"]),
        (["--tasks", "pick_a1", "--random-tasks", "2"], ["not both"]),
    ],
)
def test_cli_generate_floor_bad_options(tmp_path, capsys, extra, words):
    code = main(
        ["generate", "--floor", str(EXAMPLES / "floor_rmf.yaml"), "-k", "1", "-o", str(tmp_path / "x.json"), *extra]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err, err
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize(
    "name", ["rmf_no_levels.yaml", "rmf_lane_to_unknown.yaml", "nav2_bad_cost.geojson", "matrix_ragged.csv"]
)
def test_cli_generate_malformed_floor_files(tmp_path, capsys, name):
    code = main(
        ["generate", "--floor", str(DATA / name), "--random-tasks", "1", "-k", "1", "-o", str(tmp_path / "x.json")]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and name in err and "Traceback" not in err


def test_cli_floor_options_need_floor(tmp_path, capsys):
    assert main(["generate", "--tasks", "a", "-o", str(tmp_path / "x.json")]) == 2
    assert "--floor" in capsys.readouterr().err
    # without --floor, generate keeps its meaning (defaults unchanged)
    out = tmp_path / "e.json"
    assert main(["generate", "-o", str(out)]) == 0
    inst = read_instance(out)
    assert inst.n == 16 and inst.network.layout == "three_cell" and inst.network.cell_side == 50.0
    assert math.isclose(inst.speed, 5.0) and inst.travel_kind == "euclidean"


def _dijkstra(floor, src: int, speed: float) -> list[float]:
    """Shortest-path seconds from ``src`` over the floor file's lanes, written here with heapq
    (independent of LaneGraph and scipy)."""
    import heapq

    out = {}
    adj: dict[int, list[tuple[int, float]]] = {}
    for (u, v), lim in zip(floor.lanes.tolist(), floor.speed_limit.tolist()):
        if u != v:
            d = math.dist(floor.xy[u], floor.xy[v])
            adj.setdefault(u, []).append((v, d / min(speed, lim)))
    heap = [(0.0, src)]
    while heap:
        t, u = heapq.heappop(heap)
        if u in out:
            continue
        out[u] = t
        for v, c in adj.get(u, []):
            if v not in out:
                heapq.heappush(heap, (t + c, v))
    return [out.get(i, math.inf) for i in range(floor.n_vertices)]


@pytest.mark.parametrize(
    "path, tasks", [(EXAMPLES / "floor_rmf.yaml", 10), (EXAMPLES / "floor_nav2.geojson", 8), (OFFICE, 15)]
)
def test_travel_equals_independent_shortest_paths(path, tasks):
    if not path.exists():
        pytest.skip("floor file not present")
    floor = read_floor(path)
    inst = floor_instance(floor, 2, random_tasks=tasks, seed=7, speed_mps=1.3)
    verts = inst.travel_model.vertices  # depot, tasks, depot
    for a, va in enumerate(verts):
        row = _dijkstra(floor, int(va), 1.3)
        np.testing.assert_allclose(inst.travel[a], [row[int(vb)] for vb in verts], rtol=1e-12, atol=1e-9)
