"""The travel models (``beamroute.travel``) on their own: the closure, the expansion to all
nodes, restriction, and the checks (errors name the entry)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute.lanes import LaneGraph
from beamroute.travel import GraphTravel, MatrixTravel, TravelError, expand, shortest_closure
from conftest import examples


def test_closure_by_hand_keeps_zero_legs():
    M = np.array([[0, 10, 1], [0, 0, 5], [1, 0, 0]], float)
    np.testing.assert_array_equal(shortest_closure(M), [[0, 1, 1], [0, 0, 1], [0, 0, 0]])
    T = MatrixTravel(M).times()
    assert T.shape == (4, 4)
    np.testing.assert_array_equal(T[3], T[0])  # the end depot is the depot
    np.testing.assert_array_equal(T[:, 3], T[:, 0])
    np.testing.assert_array_equal(MatrixTravel(M, "none").times(), expand(M))


@settings(max_examples=examples(30), deadline=None)
@given(st.integers(1, 7), st.integers(0, 10_000))
def test_closure_is_the_least_chain_and_metric(n, seed):
    rng = np.random.default_rng(seed)
    M = rng.uniform(0, 20, (n + 1, n + 1)) * (rng.random((n + 1, n + 1)) < 0.8)
    np.fill_diagonal(M, 0)
    C = shortest_closure(M)
    assert np.all(C <= M)
    # triangle inequality, and every entry is the cost of some chain (the closure of C is C)
    assert np.all(C[:, None, :] <= C[:, :, None] + C[None, :, :] + 1e-9)
    np.testing.assert_allclose(shortest_closure(C), C)
    # restricting a closed matrix keeps the closed values
    keep = np.r_[1, np.arange(2, n + 1)[rng.random(n - 1) < 0.6]]
    sub = MatrixTravel(M).restrict(keep)
    np.testing.assert_allclose(sub.times(), MatrixTravel(M).times()[np.ix_(np.r_[0, keep, 0], np.r_[0, keep, 0])])


@pytest.mark.parametrize(
    ("value", "field"),
    [
        ([[0, 1], [1, 1]], "matrix_s[1][1]"),
        ([[0, -1], [1, 0]], "matrix_s[0][1]"),
        ([[0, float("inf")], [1, 0]], "matrix_s[0][1]"),
        ([[0, 1, 2], [1, 0]], "matrix_s[0]"),
        ([[0]], "matrix_s"),
        ("x", "matrix_s"),
        ([[0, True], [1, 0]], "matrix_s[0][1]"),
    ],
)
def test_bad_matrices(value, field):
    with pytest.raises(TravelError) as err:
        MatrixTravel(value)
    assert err.value.field == field


def test_bad_closure():
    with pytest.raises(TravelError, match="closure"):
        MatrixTravel([[0, 1], [1, 0]], "yes")


def test_graph_model_times_restrict_and_unreachable():
    g = LaneGraph(
        np.array([[0, 0], [10, 0], [10, 10], [50, 50]], float),
        np.array([[0, 1], [1, 2], [2, 0], [0, 3]]),
        np.array([np.inf, np.inf, 1.0, np.inf]),
        names=("d", "a", "b", "c"),
    )
    m = GraphTravel(g, np.array([1, 2]), 0)
    T = m.times(5.0)
    np.testing.assert_allclose(T[0, 1:3], [2.0, 4.0])
    np.testing.assert_allclose(T[2, [0, 3]], [np.hypot(10, 10), np.hypot(10, 10)])  # lane b→d at 1 m/s
    assert m.times(5.0) is not m.times(5.0)  # a fresh copy each time (cached inside)
    np.testing.assert_allclose(m.restrict([2]).times(5.0), T[np.ix_([0, 2, 3], [0, 2, 3])])
    with pytest.raises(TravelError, match="depot vertex 'd' cannot be reached from vertex 'c'") as err:
        GraphTravel(g, np.array([1, 3]), 0).times(5.0)
    assert err.value.field == "nodes[1].vertex"
    assert m.route_path([2, 1], 5.0) == [0, 1, 2, 0, 1, 2, 0]  # one-way triangle: round twice
    path = m.route_path([1, 2], 5.0)
    assert path == [0, 1, 2, 0]
    legs = sum(g.lane_times(5.0)[g.lane_index(a, b)] for a, b in zip(path, path[1:]))
    assert legs == pytest.approx(T[0, 1] + T[1, 2] + T[2, 3])
    with pytest.raises(TravelError, match="outside"):
        GraphTravel(g, np.array([7]), 0)
    with pytest.raises(TravelError, match="depot_vertex"):
        GraphTravel(g, np.array([1]), 9)
