"""Compiled pickup–delivery pairs: the joint insertion of a pair (:func:`best_insert_pair`;
committed by :func:`~.core.insert_at`, one node at a time), and the checks that keep the local
search's moves from splitting a pair or serving its delivery first (``docs/design/lns.md``,
"Optional tasks and pickup–delivery pairs").

A pair is described by ``Problem.mate`` (the other node, −1 for a node outside every pair),
``Problem.pick`` (the node is the pickup) and ``Problem.rmax`` (at the pickup: the ride limit,
s). Every kernel here reads them only when ``Problem.has_pairs`` is set, so an instance
without pairs runs the same operations as before.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .bundle import Problem, State, entry, float64, int64
from .core import eval_route, robot_T, seq_cross, seq_rate, seq_ride

__all__ = ["best_insert_pair", "splits_pair", "string_keeps_pairs", "cuts_keeping_pairs"]


@njit(cache=True, error_model="numpy")
def splits_pair(R, k, lo, hi, mate, rob, loc):
    """Would reversing ``R[k, lo:hi]`` serve some delivery before its pickup? True when both
    nodes of a pair of route ``k`` lie inside the segment (``loc``: each node's position)."""
    for z in range(lo, hi):
        c = mate[R[k, z]]
        if c >= 0 and rob[c] == k and lo <= loc[c] < hi:
            return True
    return False


@njit(cache=True, error_model="numpy")
def string_keeps_pairs(R, k, m, i, L, j, rev, mate, pick, rob, loc):
    """Does moving the string ``R[k, i:i+L]`` (reversed if ``rev``) before position ``j`` of the
    rest of route ``k`` (``m`` nodes) keep every pickup of the route before its delivery?"""
    for y in range(L):
        u = R[k, i + y]
        c = mate[u]
        if c < 0 or rob[c] != k:
            continue
        pc = loc[c]
        if i <= pc < i + L:
            if rev:  # both nodes in the string: reversing it swaps them
                return False
            continue
        pcr = pc if pc < i else pc - L  # the partner's position in the rest
        if pick[u] and j > pcr:  # the string lands after the delivery
            return False
        if not pick[u] and j <= pcr:  # the string lands before the pickup
            return False
    return True


@njit(cache=True, error_model="numpy")
def cuts_keeping_pairs(R, k, m, mate, pick, rob, pos, ok):
    """``ok[p] &= …`` for p = 0..m: cutting route ``k`` before position ``p`` (a 2-opt* tail
    exchange) leaves both nodes of each of its pairs on one side."""
    cnt = np.zeros(m + 2, dtype=np.int64)
    for x in range(m):
        u = R[k, x]
        c = mate[u]
        if c >= 0 and pick[u] and rob[c] == k and pos[c] > x:
            cnt[x + 1] += 1
            cnt[pos[c] + 1] -= 1
    run = 0
    for p in range(m + 1):
        run += cnt[p]
        if run != 0:
            ok[p] = False


@njit(cache=True, error_model="numpy")
def _serves_pair(P, k, pu, du, only_k, skip_k):
    """May route ``k`` take the pair (its robot may serve both nodes; ``only_k`` ≥ 0: only that
    route may, ``skip_k``: that route may not)?"""
    if (only_k >= 0 and k != only_k) or k == skip_k:
        return False
    return not P.restricted or (P.allowed[k, pu] and P.allowed[k, du])


@njit(cache=True, error_model="numpy")
def _pair_positions(P, S, pu, du, span, only_k, skip_k):
    """Every joint position of the pair ``(pu, du)``: route k (:func:`_serves_pair`), the
    pickup's position i and the delivery's j (i < j ≤ i + ``span``) in the route with both
    inserted; and the travel delta of each. Returns ``(dtr, ck, ci, cj, count)``."""
    tm = P.tm
    R, rlen = S.R, S.rlen
    K = R.shape[0]
    total = 0
    for k in range(K):
        if _serves_pair(P, k, pu, du, only_k, skip_k):
            m = rlen[k]
            for i in range(m + 1):
                total += min(m + 1, i + span) - i
    dtr = np.empty(total)
    ck = np.empty(total, dtype=np.int64)
    ci = np.empty(total, dtype=np.int64)
    cj = np.empty(total, dtype=np.int64)
    c = 0
    for k in range(K):
        if not _serves_pair(P, k, pu, du, only_k, skip_k):
            continue
        T = robot_T(tm, k)
        m = rlen[k]
        for i in range(m + 1):
            a = 0 if i == 0 else R[k, i - 1]
            b = tm.end if i == m else R[k, i]
            ab = T[a, b] if m > 0 else 0.0  # an empty route travels nothing
            dp = T[a, pu] + T[pu, b] - ab
            for j in range(i + 1, min(m + 1, i + span) + 1):
                if j == i + 1:
                    d = T[a, pu] + T[pu, du] + T[du, b] - ab
                else:  # the delivery between the old nodes j − 2 and j − 1
                    x = R[k, j - 2]
                    y = tm.end if j - 1 == m else R[k, j - 1]
                    d = dp + T[x, du] + T[du, y] - T[x, y]
                dtr[c], ck[c], ci[c], cj[c] = d, k, i, j
                c += 1
    return dtr, ck, ci, cj, c


@njit(cache=True, error_model="numpy")
def _cheapest_first(dtr, c, sel):
    """The indices of ``dtr[:c]``: the ``sel`` smallest (ties at the cut included) sorted, and
    the rest unsorted (sorted by the caller only if it gets that far): a full sort of the
    O(m²) joint positions cost more than timing the few that get timed."""
    if c <= sel:
        return np.argsort(dtr[:c]), np.empty(0, dtype=np.int64)
    thr = np.partition(dtr[:c].copy(), sel - 1)[sel - 1]
    low = np.flatnonzero(dtr[:c] <= thr)
    return low[np.argsort(dtr[low])], np.flatnonzero(dtr[:c] > thr)


@njit(cache=True, error_model="numpy")
def _with_pair(R, k, m, pu, i, du, j, out):
    """``out[:m + 2]`` ← route ``k`` with ``pu`` at position ``i`` and ``du`` at ``j`` (> i)."""
    src = 0
    for z in range(m + 2):
        if z == i:
            out[z] = pu
        elif z == j:
            out[z] = du
        else:
            out[z] = R[k, src]
            src += 1


@njit(cache=True, error_model="numpy")
def _route_penalties(P, S, k, beta):
    """``(β·overlap + ρ·weighted overlap, overlap s)`` of route ``k``'s nodes with the other
    robots now (``S.buf`` is used)."""
    if not (P.has_conf or P.has_rate):
        return 0.0, 0.0
    m = S.rlen[k]
    tm, R, buf = P.tm, S.R, S.buf
    for q in range(m):
        buf[q] = S.tstart[R[k, q]]
    pen, ov = 0.0, 0.0
    if P.has_conf:
        ov = seq_cross(R[k], m, buf, k, np.inf, S.tstart, S.rob, tm.w, P.cptr, P.cidx)
        pen += beta * ov
    if P.has_rate:
        pen += P.rho * seq_rate(R[k], m, buf, k, np.inf, S.tstart, S.rob, tm.w, P.rptr, P.ridx, P.rwt)
    return pen, ov


@njit(cache=True, error_model="numpy")
def _timed(P, S, k, pu, i, du, j, alpha, mk_now):
    """Route ``k`` with the pair at ``(i, j)`` into ``S.tmp`` (its starts into ``S.buf2``), and
    the change of the route's cost without its overlaps: ``a·travel + α·(violation + ride
    violation) + lateness cost + b·(return past the makespan mk_now)``."""
    m = S.rlen[k]
    _with_pair(S.R, k, m, pu, i, du, j, S.tmp)
    ret, travel, tw, lc = eval_route(P.tm, S.tmp, m + 2, S.buf2, k)
    ride = seq_ride(S.tmp, m + 2, S.buf2, P.mate, P.pick, P.rmax, P.tm.w, S.pk)
    cost = P.a * (travel - S.rtravel[k]) + alpha * (tw + ride - S.rtw[k] - S.rrv[k]) + (lc - S.rlc[k])
    if P.b > 0.0 and ret > mk_now:
        cost += P.b * (ret - mk_now)
    return cost


@njit(cache=True, error_model="numpy")
def _new_penalties(P, S, k, beta):
    """``(β·overlap + ρ·weighted overlap, overlap s)`` of the route in ``S.tmp`` (``S.rlen[k] +
    2`` nodes served at ``S.buf2`` by robot ``k``) with the other robots."""
    m, tm = S.rlen[k] + 2, P.tm
    pen, ov = 0.0, 0.0
    if P.has_conf:
        ov = seq_cross(S.tmp, m, S.buf2, k, np.inf, S.tstart, S.rob, tm.w, P.cptr, P.cidx)
        pen += beta * ov
    if P.has_rate:
        pen += P.rho * seq_rate(S.tmp, m, S.buf2, k, np.inf, S.tstart, S.rob, tm.w, P.rptr, P.ridx, P.rwt)
    return pen, ov


@entry(Problem, State, int64, int64, float64, float64, float64, float64, float64, int64, int64, int64, int64)
@njit(cache=True, error_model="numpy")
def best_insert_pair(P, S, pu, du, alpha, beta, mk_now, reduc, noise, max_eval, span, only_k, skip_k):
    """Cheapest joint insertion of the unassigned pair ``(pu, du)`` (pickup ``pu`` first, one
    route) in penalised cost: (route, pickup position, delivery position in the route with both
    inserted, cost, Δoverlap s); route −1 when no route may take both (``only_k`` ≥ 0: only
    that route is tried; ``skip_k`` ≥ 0: that route is not).

    Positions are tried in travel-delta order (the delivery at most ``span`` positions after the
    pickup); each is timed exactly (:func:`_timed`: windows, the return, the lateness cost,
    every ride of the route), its overlaps with the other robots last. ``reduc`` (the most
    penalties any position can remove) prunes as in :func:`~.insertion.best_insert`, and each
    route's own penalties per position; at most ``max_eval`` positions are timed once one is
    found. ``noise`` adds a uniform [0, noise) term per position. ``mk_now``: the makespan (0
    when it costs nothing). Uses ``S.tmp``, ``S.buf``, ``S.buf2``."""
    dtr, ck, ci, cj, c = _pair_positions(P, S, pu, du, span, only_k, skip_k)
    first, rest = _cheapest_first(dtr, c, 4 * max(max_eval, 1))
    K, a = S.R.shape[0], P.a
    old_pen = np.full(K, -1.0)  # per route: β·overlap (+ ρ·rate) now, once needed
    old_ov = np.zeros(K)  # per route: its overlap now, s
    best = np.inf
    bk, bi, bj, bov = -1, -1, -1, 0.0
    n_eval = 0
    stop = False
    for phase in range(2):
        if phase == 1 and (stop or len(rest) == 0):
            break
        order = first if phase == 0 else rest[np.argsort(dtr[rest])]
        for q in order:
            if (n_eval >= max_eval and bk >= 0) or a * dtr[q] - reduc >= best:
                stop = True
                break
            k = ck[q]
            if old_pen[k] < 0.0:
                old_pen[k], old_ov[k] = _route_penalties(P, S, k, beta)
            held = alpha * (S.rtw[k] + S.rrv[k]) + S.rlc[k] + old_pen[k]  # the most route k can shed
            if a * dtr[q] - held - 1e-9 >= best:
                continue
            cost = _timed(P, S, k, pu, ci[q], du, cj[q], alpha, mk_now)
            if noise > 0.0:
                cost += noise * np.random.random()
            n_eval += 1
            if cost - old_pen[k] - 1e-9 >= best:  # even with no overlap left it cannot win
                continue
            dov = 0.0
            if P.has_conf or P.has_rate:
                pen, xov = _new_penalties(P, S, k, beta)
                cost += pen - old_pen[k]
                dov = xov - old_ov[k]
            if cost < best:
                best = cost
                bk, bi, bj, bov = k, ci[q], cj[q], dov
    return bk, bi, bj, best, bov
