"""The linear assignment problem (a min-cost perfect matching of a square cost matrix), for the
assignment-relaxation bound (:func:`beamroute.solvers.bounds.travel_lower_bound`).

A shortest-augmenting-path solver with dual potentials (Jonker & Volgenant's scheme, as Crouse
describes it for rectangular problems: *On implementing 2D rectangular assignment algorithms*,
IEEE TAES 52(4), 2016), compiled with numba and cached on disk beside the heuristic's kernels.
It replaces :func:`scipy.optimize.linear_sum_assignment` (same algorithm and the same choice
among equal-cost paths, so the same matching and bit-identical bounds) because importing
``scipy.optimize`` costs a heuristic or re-plan process ~0.4 s (it imports scipy.linalg,
numpy.f2py and unittest), more than a re-plan's search. ``tests/solvers/test_assignment.py``
checks both against each other, ties included.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["assignment", "min_cost_assignment"]


@njit(cache=True, error_model="numpy")
def _augment(cost, u, v, path, row4col, spc, i, SR, SC, remaining):  # pragma: no cover - compiled
    """One shortest augmenting path from free row ``i`` over reduced costs; returns (sink column,
    path length) or (-1, inf) when no column can be reached (every remaining cost infinite)."""
    nc = cost.shape[1]
    min_val = 0.0
    num_remaining = nc
    for it in range(nc):
        remaining[it] = nc - it - 1  # columns scanned from the last: Crouse's order
    SR[:] = False
    SC[:] = False
    spc[:] = np.inf
    sink = -1
    while sink == -1:
        index = -1
        lowest = np.inf
        SR[i] = True
        for it in range(num_remaining):
            j = remaining[it]
            r = min_val + cost[i, j] - u[i] - v[j]
            if r < spc[j]:
                path[j] = i
                spc[j] = r
            # among equal lowest costs prefer a free column: it ends the path (a new sink)
            if spc[j] < lowest or (spc[j] == lowest and row4col[j] == -1):
                lowest = spc[j]
                index = it
        min_val = lowest
        if min_val == np.inf:
            return -1, min_val
        j = remaining[index]
        if row4col[j] == -1:
            sink = j
        else:
            i = row4col[j]
        SC[j] = True
        num_remaining -= 1
        remaining[index] = remaining[num_remaining]
    return sink, min_val


@njit(cache=True, error_model="numpy")
def min_cost_assignment(cost):  # pragma: no cover - compiled
    """``col4row``: the column matched to each row of the square ``float64`` matrix ``cost`` in
    a minimum-cost perfect matching, or an empty array when there is none (infinite costs)."""
    n = cost.shape[0]
    u = np.zeros(n)
    v = np.zeros(n)
    spc = np.empty(n)
    path = np.full(n, -1, dtype=np.int64)
    col4row = np.full(n, -1, dtype=np.int64)
    row4col = np.full(n, -1, dtype=np.int64)
    SR = np.zeros(n, dtype=np.bool_)
    SC = np.zeros(n, dtype=np.bool_)
    remaining = np.empty(n, dtype=np.int64)
    for cur in range(n):
        sink, min_val = _augment(cost, u, v, path, row4col, spc, cur, SR, SC, remaining)
        if sink < 0:
            return np.empty(0, dtype=np.int64)
        u[cur] += min_val  # the dual variables
        for i in range(n):
            if SR[i] and i != cur:
                u[i] += min_val - spc[col4row[i]]
        for j in range(n):
            if SC[j]:
                v[j] -= min_val - spc[j]
        j = sink  # augment the matching along the path
        while True:
            i = path[j]
            row4col[j] = i
            col4row[i], j = j, col4row[i]
            if i == cur:
                break
    return col4row


def assignment(cost: np.ndarray) -> np.ndarray | None:
    """The column matched to each row in a minimum-cost perfect matching of the square matrix
    ``cost`` (finite or ``+inf`` entries: ``inf`` is a forbidden cell), or ``None`` when every
    perfect matching uses a forbidden cell."""
    c = np.ascontiguousarray(cost, dtype=np.float64)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise ValueError(f"assignment: a square matrix is needed, got shape {c.shape}")
    if c.shape[0] == 0:
        return np.empty(0, dtype=np.int64)
    if np.isnan(c).any() or np.isneginf(c).any():
        raise ValueError("assignment: the cost matrix holds NaN or -inf")
    col = min_cost_assignment(c)
    return None if len(col) == 0 else col
