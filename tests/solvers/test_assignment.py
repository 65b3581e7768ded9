"""The assignment bound's own solver gives scipy's matching, ties included, so the bounds (and
the golden corpus) stay bit-identical without importing scipy.optimize."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from beamroute.solvers.assignment import assignment
from conftest import examples


@st.composite
def cost_matrices(draw):
    n = draw(st.integers(1, 12))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    kind = draw(st.sampled_from(["uniform", "ties", "euclidean", "forbidden"]))
    if kind == "uniform":
        return rng.random((n, n)) * 100
    if kind == "ties":  # few distinct values: many optimal matchings
        return rng.integers(0, 3, (n, n)).astype(float)
    if kind == "euclidean":  # symmetric, as a travel matrix: reversed cycles tie
        xy = rng.random((n, 2))
        c = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
        c[np.eye(n, dtype=bool)] = 1e3
        return c
    c = rng.integers(0, 4, (n, n)).astype(float)  # bound-style: big finite cells for forbidden arcs
    c[rng.random((n, n)) < 0.3] = 1e6
    return c


@settings(max_examples=examples(300), deadline=None, derandomize=True)
@given(cost=cost_matrices())
def test_the_same_matching_as_scipy(cost):
    rows, cols = linear_sum_assignment(cost)
    mine = assignment(cost)
    assert mine is not None
    assert np.array_equal(mine, cols)
    assert float(cost[rows, mine].sum()) == float(cost[rows, cols].sum())  # the bound, bit for bit


def test_a_larger_matrix_is_optimal_and_a_permutation():
    rng = np.random.default_rng(7)
    cost = rng.random((300, 300)) * 50
    cols = assignment(cost)
    assert cols is not None and sorted(cols.tolist()) == list(range(300))
    r, c = linear_sum_assignment(cost)
    assert cost[np.arange(300), cols].sum() == pytest.approx(cost[r, c].sum(), rel=1e-12)


def test_forbidden_everywhere_is_no_matching_and_bad_input_is_refused():
    cost = np.array([[np.inf, 1.0], [np.inf, 2.0]])  # column 0 cannot be matched
    assert assignment(cost) is None
    assert assignment(np.zeros((0, 0))).shape == (0,)
    for bad in (np.zeros((2, 3)), np.array([[np.nan, 0.0], [0.0, 0.0]]), np.array([[-np.inf, 0.0], [0.0, 0.0]])):
        with pytest.raises(ValueError, match="assignment"):
            assignment(bad)
