"""Reading floor files: Open-RMF nav graphs, Nav2 route graphs, matrix CSVs.

Values are checked by hand against the small files (``examples/floor_*``, ``tests/formats/data/floors``)
and against the real Open-RMF office graph in ``../shared/standards`` when it is there.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from beamroute.formats.floors import FloorError, FloorGraph, FloorMatrix, floor_format, read_floor

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).parent / "data" / "floors"
EXAMPLES = ROOT / "examples"
OFFICE = ROOT.parent / "shared" / "standards" / "open-rmf" / "office_nav.yaml"


def _floor_error(path: Path, part: str, *words: str, **kw) -> FloorError:
    with pytest.raises(FloorError) as info:
        read_floor(path, **kw)
    err = info.value
    assert err.part == part, str(err)
    text = str(err)
    assert "\n" not in text and path.name in text
    for w in words:
        assert w in text, text
    return err


# ------------------------------------------------------------------ Open-RMF
def test_rmf_example_vertices_lanes_flags():
    f = read_floor(EXAMPLES / "floor_rmf.yaml")
    assert isinstance(f, FloorGraph) and f.source == "rmf" and f.level == "L1"
    assert f.n_vertices == 15
    # 13 two-way lanes written twice + 3 one-way lanes
    assert len(f.lanes) == 29
    assert f.names[0] == "charger_1" and f.names[1] == "#1" and f.names[-1] == "dock_in"
    assert f.charger.tolist() == [True] + [False] * 14
    assert f.parking.nonzero()[0].tolist() == [0, 13]
    lanes = {tuple(x) for x in f.lanes.tolist()}
    assert (2, 6) in lanes and (6, 2) not in lanes  # aisle B is one-way
    limits = {tuple(x): lim for x, lim in zip(f.lanes.tolist(), f.speed_limit)}
    assert limits[(3, 13)] == limits[(13, 3)] == 0.5 and math.isinf(limits[(0, 1)])


def test_rmf_example_shortest_times_by_hand():
    g = read_floor(EXAMPLES / "floor_rmf.yaml").lane_graph()
    pick_b1, pick_b2, dock_out = g.vertex("pick_b1"), g.vertex("pick_b2"), g.vertex("dock_out")
    t = g.times_from([pick_b2], 1.0)[0]
    # pick_b2 (10, 8) -> (10, 12) -> (16, 12) -> (16, 8) -> (16, 4) -> (16, 0) -> dock_out at 0.5 m/s
    assert t[dock_out] == pytest.approx(4 + 6 + 4 + 4 + 4 + 4 / 0.5)
    # one-way aisle: pick_b2 -> pick_b1 must go round: up, west aisle A down to (4,0), east, up B
    assert t[pick_b1] == pytest.approx(4 + 6 + 4 + 4 + 4 + 6 + 4)


def test_rmf_real_office_file():
    if not OFFICE.exists():
        pytest.skip("../shared/standards not present")
    f = read_floor(OFFICE)
    assert f.n_vertices == 24 and len(f.lanes) == 54 and f.level == "L1"
    assert [f.names[i] for i in np.flatnonzero(f.charger)] == ["magni1_charger", "magni2_charger"]
    assert f.names[3] == "station_1" and f.parking[3]
    assert f.xy[0].tolist() == pytest.approx([6.897922288138119, -2.0253696576910034])
    g = f.lane_graph()
    assert np.all(np.isfinite(g.time_matrix(range(24), 1.0)))  # every lane is two-way: strongly connected


def test_rmf_level_choice(tmp_path):
    path = DATA / "rmf_two_levels.yaml"
    first = read_floor(path)
    assert first.level == "ground" and first.names == ("g0", "g1")
    assert first.charger.tolist() == [True, False]
    assert sorted(first.speed_limit.tolist()) == [0.5, math.inf]
    other = read_floor(path, level="first")
    assert other.level == "first" and other.names == ("f0", "f1", "f2") and other.parking.tolist() == [0, 0, 1]
    _floor_error(path, "level", "'attic'", "ground, first", level="attic")


def test_rmf_speed_limit_zero_means_none(tmp_path):
    p = tmp_path / "z.yaml"
    p.write_text("levels:\n  L:\n    vertices: [[0, 0, {}], [1, 0]]\n    lanes: [[0, 1, {speed_limit: 0}], [1, 0]]\n")
    f = read_floor(p)
    assert f.speed_limit.tolist() == [math.inf, math.inf]
    assert f.names == ("#0", "#1")


def test_rmf_duplicate_name_and_unnamed_clash(tmp_path):
    p = tmp_path / "dup.yaml"
    p.write_text("levels:\n  L:\n    vertices: [[0, 0, {name: a}], [1, 0, {name: a}]]\n    lanes: [[0, 1]]\n")
    _floor_error(p, "levels.L.vertices[1].name", "'a'", "unique")
    p.write_text("levels:\n  L:\n    vertices: [[0, 0, {name: '#1'}], [1, 0, {name: ''}]]\n    lanes: [[0, 1]]\n")
    assert read_floor(p).names == ("#1", "#1'")


@pytest.mark.parametrize(
    "name, part, words",
    [
        ("rmf_no_levels.yaml", "levels", ["missing"]),
        ("rmf_vertex_without_x.yaml", "levels.L1.vertices[1].x", ["x in metres", "None"]),
        ("rmf_lane_to_unknown.yaml", "levels.L1.lanes[1].to", ["unknown vertex 7", "0..1"]),
        ("rmf_bad_speed.yaml", "levels.L1.lanes[0].speed_limit", ["'fast'"]),
    ],
)
def test_rmf_malformed_parts(name, part, words):
    _floor_error(DATA / name, part, *words)


@pytest.mark.parametrize(
    "body, part",
    [
        ("levels: [1, 2]\n", "levels"),
        ("levels:\n  L:\n    lanes: [[0, 1]]\n", "levels.L.vertices"),
        ("levels:\n  L:\n    vertices: [[0, 0]]\n", "levels.L.lanes"),
        ("levels:\n  L:\n    vertices: [[0, 0], [1]]\n    lanes: [[0, 1]]\n", "levels.L.vertices[1]"),
        ("levels:\n  L:\n    vertices: [[0, 0], [1, .inf]]\n    lanes: [[0, 1]]\n", "levels.L.vertices[1].y"),
        (
            "levels:\n  L:\n    vertices: [[0, 0], [1, 0, {is_charger: maybe}]]\n    lanes: [[0, 1]]\n",
            "levels.L.vertices[1].is_charger",
        ),
        ("levels:\n  L:\n    vertices: [[0, 0], [1, 0]]\n    lanes: [[0, 1.5]]\n", "levels.L.lanes[0].to"),
        (
            "levels:\n  L:\n    vertices: [[0, 0], [1, 0]]\n    lanes: [[0, .inf]]\n",
            "levels.L.lanes[0].to",
        ),  # was a crash
        ("levels:\n  L:\n    vertices: [[0, 0], [1, 0]]\n    lanes: [[.nan, 1]]\n", "levels.L.lanes[0].from"),
        ("levels:\n  L:\n    vertices: [[0, 0], [1, 0]]\n    lanes: [[true, 1]]\n", "levels.L.lanes[0].from"),
        ("levels:\n  L:\n    vertices: [[0, 0], [1, 0]]\n    lanes: [[0, 1, [1]]]\n", "levels.L.lanes[0]"),
        ("levels:\n  L: [\n", "<file>"),
    ],
)
def test_rmf_hostile_inline(tmp_path, body, part):
    p = tmp_path / "bad.yaml"
    p.write_text(body)
    _floor_error(p, part)


# ------------------------------------------------------------------ Nav2
def test_nav2_example():
    f = read_floor(EXAMPLES / "floor_nav2.geojson")
    assert isinstance(f, FloorGraph) and f.source == "nav2"
    # 9 nodes + 2 waypoints of the drawn detour 2 -> 8
    assert f.n_vertices == 11 and f.waypoint.tolist() == [False] * 9 + [True, True]
    assert f.names[:9] == tuple(str(i) for i in range(9))
    g = f.lane_graph()
    # rows both ways (12), columns 0 and 2 both ways (8), column 1 one way (2), the detour as
    # 3 lanes; the self-loop 4 -> 4 dropped
    assert g.n_lanes == 12 + 8 + 2 + 3
    t = g.times_from([g.vertex("1")], 1.0)[0]
    assert t[g.vertex("4")] == pytest.approx(5.0)
    # 4 -> 1 is against the one-way middle column: 4 -> 3 -> 0 -> 1
    assert g.times_from([g.vertex("4")], 1.0)[0][g.vertex("1")] == pytest.approx(15.0)
    # the detour follows its drawing: (10,0) (12,2.5) (12,7.5) (10,10)
    detour = 2 * math.hypot(2, 2.5) + 5
    assert g.times_from([g.vertex("2")], 2.0)[0][g.vertex("8")] == pytest.approx(min(detour, 10) / 2.0)
    assert g.path(g.vertex("2"), g.vertex("8"), 1.0) == [2, 5, 8]  # straight is shorter than the detour


def test_nav2_drawn_edge_is_taken_when_shorter(tmp_path):
    feats = [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": c}, "properties": {"id": i}}
        for i, c in enumerate([[0, 0], [10, 0]])
    ]
    feats.append(
        {
            "type": "Feature",
            "properties": {"id": 5, "startid": 0, "endid": 1, "cost": 0.0},
            "geometry": {"type": "LineString", "coordinates": [[0, 0], [5, 5], [10, 0]]},
        }
    )
    feats.append(
        {
            "type": "Feature",
            "properties": {"id": 6, "startid": 1, "endid": 0},
            "geometry": {"type": "MultiLineString", "coordinates": []},
        }
    )
    p = tmp_path / "g.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    g = read_floor(p).lane_graph()
    assert g.names == ("0", "1", "5/1")
    assert g.times_from([0], 1.0)[0][1] == pytest.approx(2 * math.hypot(5, 5))
    assert g.times_from([1], 1.0)[0][0] == pytest.approx(10.0)


@pytest.mark.parametrize(
    "name, part, words",
    [
        ("nav2_unknown_node.geojson", "features[3].properties.endid", ["unknown node 9"]),
        ("nav2_bad_cost.geojson", "features[2].properties.cost", ["'cheap'"]),
    ],
)
def test_nav2_malformed_parts(name, part, words):
    _floor_error(DATA / name, part, *words)


def _fc(*features) -> str:
    return json.dumps({"type": "FeatureCollection", "features": list(features)})


_P0 = {"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]}, "properties": {"id": 0}}
_P1 = {"type": "Feature", "geometry": {"type": "Point", "coordinates": [1, 0]}, "properties": {"id": 1}}
_E = {"type": "Feature", "geometry": {"type": "MultiLineString"}, "properties": {"id": 2, "startid": 0, "endid": 1}}


@pytest.mark.parametrize(
    "text, part",
    [
        ("[]", "type"),
        ('{"type": "FeatureCollection"}', "features"),
        (_fc(_E), "features"),
        (_fc(_P0, _P1), "features"),
        (_fc(_P0, {**_P1, "properties": {"id": 0}}, _E), "features[1].properties.id"),
        (_fc(_P0, {**_P1, "properties": {}}, _E), "features[1].properties.id"),
        (_fc(_P0, {**_P1, "geometry": {"type": "Point", "coordinates": [1]}}, _E), "features[1].geometry.coordinates"),
        (
            _fc(_P0, {**_P1, "geometry": {"type": "Point", "coordinates": ["a", 0]}}, _E),
            "features[1].geometry.coordinates[0]",
        ),
        (_fc(_P0, _P1, {**_E, "properties": {"id": 2, "endid": 1}}), "features[2].properties.startid"),
        (
            _fc(_P0, _P1, {**_E, "properties": {"id": 2, "startid": 0, "endid": 1, "cost": -1}}),
            "features[2].properties.cost",
        ),
        (
            _fc(_P0, _P1, {**_E, "geometry": {"type": "LineString", "coordinates": [[0, "x"]]}}),
            "features[2].geometry.coordinates",
        ),
        (_fc(_P0, _P1, {"type": "Feature"}), "features[2]"),
        ("{not json", "<file>"),
    ],
)
def test_nav2_hostile_inline(tmp_path, text, part):
    p = tmp_path / "bad.geojson"
    p.write_text(text)
    _floor_error(p, part)


def test_nav2_zero_cost_and_self_loop_accepted(tmp_path):
    loop = {**_E, "properties": {"id": 3, "startid": 1, "endid": 1, "cost": 0}}
    p = tmp_path / "ok.geojson"
    p.write_text(_fc(_P0, _P1, _E, loop))
    g = read_floor(p).lane_graph()
    assert g.n_lanes == 1 and g.times_from([0], 2.0)[0].tolist() == [0.0, 0.5]


# ------------------------------------------------------------------ CSV
def test_matrix_with_and_without_header(tmp_path):
    f = read_floor(DATA / "matrix_header.csv")
    assert isinstance(f, FloorMatrix) and f.names == ("depot", "a", "b")
    assert f.matrix.tolist() == [[0, 10, 20], [10, 0, 5], [20, 5, 0]]
    p = tmp_path / "plain.csv"
    p.write_text("0, 3.5\n7,0\n")
    g = read_floor(p)
    assert g.names == ("0", "1") and g.matrix.tolist() == [[0, 3.5], [7, 0]]  # asymmetric is fine
    p.write_text(",depot,x\ndepot,0,1\nx,2,0\n")
    assert read_floor(p).names == ("depot", "x")
    p.write_text("name,depot,x\ndepot,0,1\nx,2,0\n")
    assert read_floor(p).names == ("depot", "x")


@pytest.mark.parametrize(
    "name, part, words",
    [
        ("matrix_ragged.csv", "line 3", ["2 values, expected 3"]),
        ("matrix_non_numeric.csv", "line 1 column 3", ["'x'"]),
    ],
)
def test_matrix_malformed_files(name, part, words):
    _floor_error(DATA / name, part, *words)


@pytest.mark.parametrize(
    "text, part",
    [
        ("", "<file>"),
        ("a,b\n", "<file>"),
        ("0\n", "<file>"),
        ("0,1\n1,2\n", "row 2"),
        ("0,-1\n1,0\n", "line 1 column 2"),
        ("0,inf\n1,0\n", "line 1 column 2"),
        ("0,1,2\n1,0,2\n", "line 1"),
        ("a,b,c\n0,1\n1,0\n", "<header>"),
        ("a,a\n0,1\n1,0\n", "<header>"),
    ],
)
def test_matrix_hostile_inline(tmp_path, text, part):
    p = tmp_path / "m.csv"
    p.write_text(text)
    _floor_error(p, part)


# ------------------------------------------------------------------ dispatch
def test_format_from_extension_and_content(tmp_path):
    assert floor_format("x.yml") == "rmf" and floor_format("x.geojson") == "nav2" and floor_format("x.csv") == "matrix"
    cases = (("levels:\n  L: {}\n", "rmf"), ('{"type": "FeatureCollection"}', "nav2"), ("0,1\n1,0\n", "matrix"))
    for text, fmt in cases:
        p = tmp_path / "floor"
        p.write_text(text)
        assert floor_format(p) == fmt
    p = tmp_path / "route.yaml"  # GeoJSON is valid YAML: read as the route graph it is
    p.write_text((EXAMPLES / "floor_nav2.geojson").read_text())
    assert read_floor(p).source == "nav2"
    p = tmp_path / "floor.bin"
    p.write_text("hello")
    _floor_error(p, "<file>", "not a floor file")
    _floor_error(tmp_path / "missing.yaml", "<file>", "no such file")
    _floor_error(DATA / "matrix_header.csv", "level", "only Open-RMF", level="L1")


def test_nav2_older_edge_keys_and_parallel_edges(tmp_path):
    """Older route graphs name an edge's ends start_node / end_node (and repeat some edges);
    their drawn coordinates repeat the end nodes, so no waypoint is added."""

    def edge(eid, a, b, pa, pb):
        return {
            "type": "Feature",
            "properties": {"edge_id": eid, "start_node": a, "end_node": b},
            "geometry": {"type": "MultiLineString", "coordinates": [[pa, pb]]},
        }

    pts = {1: [0.0, 0.0], 2: [1.5, 0.0], 3: [1.5, 2.0]}
    feats = [
        {"type": "Feature", "properties": {"id": i}, "geometry": {"type": "Point", "coordinates": c}}
        for i, c in pts.items()
    ]
    feats += [
        edge(10, 1, 2, pts[1], pts[2]),
        edge(11, 2, 3, pts[2], pts[3]),
        edge(12, 3, 1, pts[3], pts[1]),
        edge(13, 1, 2, pts[1], pts[2]),
    ]
    p = tmp_path / "old.geojson"
    p.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    f = read_floor(p)
    assert f.names == ("1", "2", "3") and not f.waypoint.any()
    g = f.lane_graph()
    assert g.n_lanes == 3  # the repeated 1 -> 2 merged
    assert g.times_from([g.vertex("2")], 1.0)[0][g.vertex("1")] == pytest.approx(2.0 + 2.5)  # one-way ring
    feats[-1]["properties"].pop("end_node")
    p.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    _floor_error(p, "features[6].properties.endid", "missing")
