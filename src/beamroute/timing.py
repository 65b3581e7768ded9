"""Route timing and service-interval overlap: the one definition every engine and the
validator use (SPEC §4, the paper's tw_arriv1–2 and col1–col4).

* **Forward pass** (:func:`next_start`, :func:`route_times`): every robot leaves the depot at
  ``e_0``; under no-wait (the paper) the start of service at the next node is
  ``t_j = t_i + w_i + T_ij`` (``t`` of the depot is ``e_0`` with ``w_0 = 0``); with
  ``allow_wait`` it is ``max(t_i + w_i + T_ij, e_j)``. The return is ``t_last + w_last +
  T_last,end``. Windows are *not* checked here.
* **Service intervals** are half-open ``[t_i, t_i + w_i)``; two intervals overlap by
  ``min(t_i + w_i, t_j + w_j) − max(t_i, t_j)`` seconds (:func:`overlap`,
  :func:`pair_overlaps`); touching intervals (``t_i + w_i = t_j``) overlap by 0.
* **Route reversal** (:func:`reversals`): reversing a route keeps its travel time on a
  symmetric travel matrix and changes only its times. Travel need not be symmetric (a travel
  matrix, one-way lanes: :attr:`Instance.symmetric <beamroute.instance.Instance.symmetric>`);
  every user of the reversals then compares them by their exact travel, or skips them.

The LNS engine's compiled kernels (``solvers/lns/kernels/core.py``) repeat the forward pass and the
overlap in numba with the same floating-point operations; ``tests/solvers/lns/test_kernels.py`` pins them
equal to these functions on random routes.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence

import numpy as np

__all__ = ["next_start", "route_times", "overlap", "pair_overlaps", "reversals"]


def next_start(ready: float, w_prev: float, t_prev_v: float, e_v: float, wait: bool) -> float:
    """Start of service at the next node: ``ready + w_prev + T_prev,v``, or, with waiting,
    no earlier than its window opens ``e_v`` (seconds)."""
    t = ready + w_prev + t_prev_v
    if wait and t < e_v:
        t = float(e_v)
    return t


def route_times(
    T: np.ndarray, w: np.ndarray, e: np.ndarray, e0: float, end: int, route: Sequence[int], wait: bool
) -> tuple[list[float], float]:
    """Earliest service starts along ``route`` (visit nodes, depot omitted) and the return time.

    Args:
        T: ``[n + 2, n + 2]`` travel times, seconds (depot at 0 and ``end`` = n + 1).
        w: ``[n + 2]`` service times (0 at the depot), seconds.
        e: ``[n + 2]`` window openings, seconds (read only with ``wait``).
        e0: the depot's opening, when every robot leaves, seconds.
        wait: robots may wait for a window to open (SPEC §4).

    Returns:
        ``(starts, return)``: one start per node of ``route``, and the arrival back at the depot
        (``e0`` for an empty route).
    """
    t, prev, times = float(e0), 0, []
    for v in route:
        t = next_start(t, w[prev], T[prev, v], e[v], wait)
        times.append(t)
        prev = v
    return times, (t + w[prev] + T[prev, end] if route else float(e0))


def overlap(s1: float, w1: float, s2: float, w2: float) -> float:
    """Overlap of ``[s1, s1 + w1)`` and ``[s2, s2 + w2)``, seconds (≤ 0: disjoint)."""
    return min(s1 + w1, s2 + w2) - max(s1, s2)


def pair_overlaps(t: np.ndarray, w: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`overlap` of the service intervals of node pairs ``(i[k], j[k])``.

    Args:
        t: start of service per node index (NaN for an unserved node: its overlaps are NaN).
        w: service time per node index.

    Returns:
        ``(overlap, start)``: seconds of overlap (≤ 0: disjoint) and where the overlap begins.
    """
    lo = np.maximum(t[i], t[j])
    hi = np.minimum(t[i] + w[i], t[j] + w[j])
    return hi - lo, lo


def reversals(routes: Sequence[Sequence[int]]) -> Iterator[list[list[int]]]:
    """Every combination of reversed routes, the routes as given first; combinations that
    only reverse single-node routes (no change) are skipped."""
    for flips in itertools.product((False, True), repeat=len(routes)):
        if any(f and len(r) == 1 for r, f in zip(routes, flips)):
            continue
        yield [list(reversed(r)) if f else list(r) for r, f in zip(routes, flips)]
