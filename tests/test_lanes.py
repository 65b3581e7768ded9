"""The lane graph (``beamroute.lanes``): validation, names, shortest-path times and paths,
checked by hand on small floors and against Floyd–Warshall on random ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import floyd_warshall

from beamroute.lanes import LaneError, LaneGraph
from conftest import examples

INF = math.inf


def square(limit=(INF, INF, INF, INF)):
    """A 10 m square A(0,0) → B(10,0) → C(10,10) → D(0,10) → A, one way round."""
    return LaneGraph(
        xy=np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float),
        lanes=np.array([[0, 1], [1, 2], [2, 3], [3, 0]]),
        speed_limit=np.array(limit, float),
        names=("A", "B", "C", "D"),
        flags={"charger": np.array([True, False, False, False])},
    )


def test_one_way_square_times_by_hand():
    g = square()
    t = g.times_from([0, 2], speed=2.0)
    assert t.shape == (2, 4)
    np.testing.assert_allclose(t[0], [0, 5, 10, 15])  # 10 m per lane at 2 m/s
    np.testing.assert_allclose(t[1], [10, 15, 0, 5])
    # to A: from D one lane, from B three
    np.testing.assert_allclose(g.times_to([0], 2.0)[0], [0, 15, 10, 5])
    np.testing.assert_allclose(g.time_matrix([0, 1], 2.0), [[0, 5], [15, 0]])
    assert g.path(1, 0, 2.0) == [1, 2, 3, 0]
    assert g.path(2, 2, 2.0) == [2]
    assert g.path_through([0, 2, 1], 2.0) == [0, 1, 2, 3, 0, 1]
    assert g.flags["charger"].tolist() == [True, False, False, False]


def test_speed_limit_caps_the_robot_speed_per_lane():
    g = square(limit=(1.0, INF, INF, 4.0))
    np.testing.assert_allclose(g.lane_times(2.0), [10, 5, 5, 5])  # lane D→A: min(2, 4) = 2
    np.testing.assert_allclose(g.times_from([0], 2.0)[0], [0, 10, 15, 20])
    np.testing.assert_allclose(g.times_from([0], 0.5)[0], [0, 20, 40, 60])


def test_a_faster_detour_wins_and_its_path_is_returned():
    # A→C direct at 1 m/s (≈14.1 s) vs A→B→C unlimited at 5 m/s (4 s)
    g = LaneGraph(
        xy=np.array([[0, 0], [10, 0], [10, 10]], float),
        lanes=np.array([[0, 2], [0, 1], [1, 2]]),
        speed_limit=np.array([1.0, INF, INF]),
    )
    assert g.times_from([0], 5.0)[0, 2] == pytest.approx(4.0)
    assert g.path(0, 2, 5.0) == [0, 1, 2]
    assert g.names == ("0", "1", "2")


def test_unreachable_is_inf_and_path_says_which_vertex():
    g = square()
    g2 = LaneGraph(
        xy=np.vstack([g.xy, [[50, 50]]]), lanes=g.lanes, speed_limit=g.speed_limit, names=("A", "B", "C", "D", "far")
    )
    assert np.isinf(g2.times_from([0], 1.0)[0, 4])
    assert np.isinf(g2.times_to([0], 1.0)[0, 4])
    with pytest.raises(LaneError, match="'far'.*cannot be reached"):
        g2.path(0, 4, 1.0)


def test_zero_length_lane_is_an_edge_of_zero_seconds():
    g = LaneGraph(
        xy=np.array([[0, 0], [0, 0], [3, 4]], float), lanes=np.array([[0, 1], [1, 2]]), speed_limit=np.array([INF, INF])
    )
    np.testing.assert_allclose(g.times_from([0], 1.0)[0], [0, 0, 5])
    assert g.path(0, 2, 1.0) == [0, 1, 2]


def test_self_loops_dropped_parallel_lanes_keep_the_fastest():
    g = LaneGraph(
        xy=np.array([[0, 0], [10, 0]], float),
        lanes=np.array([[0, 0], [0, 1], [1, 0], [0, 1]]),
        speed_limit=np.array([1.0, 1.0, 2.0, 5.0]),
    )
    assert g.lanes.tolist() == [[0, 1], [1, 0]]
    assert g.speed_limit.tolist() == [5.0, 2.0]
    assert g.lane_index(1, 0) == 1 and g.lane_length(0) == 10.0
    with pytest.raises(LaneError, match="no such lane"):
        LaneGraph(xy=g.xy, lanes=np.array([[0, 1]]), speed_limit=np.array([INF])).lane_index(1, 0)
    assert not g.lanes.flags.writeable


def test_vertex_by_name_then_index():
    g = LaneGraph(xy=np.zeros((3, 2)), lanes=np.zeros((0, 2), int), speed_limit=np.zeros(0), names=("dock", "", "2x"))
    assert g.vertex("dock") == 0 and g.vertex("1") == 1 and g.vertex(2) == 2 and g.vertex("2x") == 2
    with pytest.raises(LaneError, match="vertex 'nope'.*no vertex has this name.*'dock'"):
        g.vertex("nope")
    with pytest.raises(LaneError, match="vertex 7.*outside 0..2"):
        g.vertex(7)
    # a name wins over an index: vertex named "0" is index 1 here
    h = LaneGraph(xy=np.zeros((2, 2)), lanes=np.zeros((0, 2), int), speed_limit=np.zeros(0), names=("x", "0"))
    assert h.vertex("0") == 1 and h.vertex(0) == 0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"xy": [[0, 0], [np.nan, 1]]}, "xy[1]"),
        ({"xy": [[0, 0, 0]]}, "xy"),
        ({"lanes": [[0, 5]]}, "lanes[0]"),
        ({"lanes": [[0, 1], [-1, 0]], "speed_limit": [1.0, 1.0]}, "lanes[1]"),
        ({"lanes": [[0, 1.5]]}, "lanes[0]"),
        ({"xy": [[-1e308, 0], [1e308, 0]]}, "lanes[0]"),
        ({"speed_limit": [0.0]}, "speed_limit[0]"),
        ({"speed_limit": [np.nan]}, "speed_limit[0]"),
        ({"speed_limit": [1.0, 2.0]}, "speed_limit"),
        ({"names": ("a", "a")}, "names[1]"),
        ({"names": ("", "0")}, "names[1]"),  # vertex 0 unnamed is "0"
        ({"names": ("a",)}, "names"),
        ({"flags": {"charger": [True]}}, "flags['charger']"),
    ],
)
def test_bad_graphs_name_the_field(kwargs, field):
    base = {"xy": [[0, 0], [1, 0]], "lanes": [[0, 1]], "speed_limit": [INF], "names": (), "flags": {}}
    base.update(kwargs)
    with pytest.raises(LaneError) as err:
        LaneGraph(
            xy=np.asarray(base["xy"], float),
            lanes=np.asarray(base["lanes"]),
            speed_limit=np.asarray(base["speed_limit"], float),
            names=base["names"],
            flags=base["flags"],
        )
    assert err.value.field == field


def test_bad_speed_and_source():
    g = square()
    with pytest.raises(LaneError, match="speed"):
        g.times_from([0], 0.0)
    with pytest.raises(LaneError, match="vertex 9"):
        g.times_from([9], 1.0)


@settings(max_examples=examples(40), deadline=None)
@given(st.integers(2, 9), st.integers(0, 10_000), st.floats(0.3, 6.0))
def test_random_graphs_match_floyd_warshall(V, seed, speed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 50, (V, 2))
    L = int(rng.integers(0, 3 * V))
    lanes = rng.integers(0, V, (L, 2))
    limit = np.where(rng.random(L) < 0.5, INF, rng.uniform(0.5, 4.0, L))
    g = LaneGraph(xy=xy, lanes=lanes, speed_limit=limit)
    dense = np.full((V, V), INF)
    for (u, v), s in zip(lanes, limit):
        if u != v:
            dense[u, v] = min(dense[u, v], np.hypot(*(xy[v] - xy[u])) / min(speed, s))
    np.fill_diagonal(dense, 0.0)
    want = floyd_warshall(dense, directed=True)
    src = rng.choice(V, size=min(V, 3), replace=False)
    np.testing.assert_allclose(g.times_from(src, speed), want[src], rtol=1e-12)
    np.testing.assert_allclose(g.times_to(src, speed), want[:, src].T, rtol=1e-12)
    np.testing.assert_allclose(g.time_matrix(src, speed), want[np.ix_(src, src)], rtol=1e-12)
    for a in src:
        for b in range(V):
            if np.isfinite(want[a, b]):
                p = g.path(int(a), b, speed)
                assert p[0] == a and p[-1] == b
                t = sum(g.lane_times(speed)[g.lane_index(x, y)] for x, y in zip(p, p[1:]))
                assert t == pytest.approx(want[a, b], rel=1e-12, abs=1e-12)
