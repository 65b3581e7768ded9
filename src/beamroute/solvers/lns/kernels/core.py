"""Compiled timing and overlaps: the forward pass of a route, window violations, and the
service-interval overlaps of conflicting nodes served by different robots.

:func:`eval_route` and :func:`overlap` are compiled copies of :func:`beamroute.timing.route_times`
and :func:`beamroute.timing.overlap` with the same floating-point operations (copies, not
``njit(timing.…)``: numba's cache would not notice a change to ``timing.py``);
``tests/solvers/lns/test_kernels.py`` pins them equal.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .bundle import Problem, State, entry, int64

__all__ = [
    "EPS",
    "seed_kernels",
    "viol",
    "late",
    "late_cost",
    "overlap",
    "robot_T",
    "eval_route",
    "apply_route",
    "insert_at",
    "node_cross",
    "node_cross_t",
    "cross",
    "seq_cross",
    "total_overlap",
    "node_overlaps",
    "colliding",
    "node_rate",
    "seq_rate",
    "total_rate",
    "node_rates",
    "seq_ride",
]

#: Overlaps / violations below this many seconds count as none (validator tolerance: 1e-6).
EPS = 1e-7


@njit(cache=True, error_model="numpy")
def seed_kernels(seed):
    """Seed the kernels' generator (blinks and noise of the insertion)."""
    np.random.seed(seed)


@njit(cache=True, error_model="numpy")
def viol(t, e_u, l_u, wait):
    """Window violation (s) of a start at ``t``: late, and under no-wait also early."""
    v = 0.0
    x = t - l_u
    if x > EPS:
        v += x
    if not wait:
        y = e_u - t
        if y > EPS:
            v += y
    return v


@njit(cache=True, error_model="numpy")
def late(t, lim):
    """Lateness (s) of ``t`` past ``lim`` if it exceeds :data:`EPS`, else 0."""
    x = t - lim
    return x if x > EPS else 0.0


@njit(cache=True, error_model="numpy")
def late_cost(t, lw_u, ls_u):
    """Soft window: the cost ``lw_u · max(0, t − ls_u)`` of a start at ``t``
    (:func:`beamroute.objective.lateness_cost` of one node, without a tolerance)."""
    x = t - ls_u
    return lw_u * x if x > 0.0 else 0.0


@njit(cache=True, error_model="numpy")
def overlap(s1, w1, s2, w2):
    """Overlap (s) of the service intervals ``[s1, s1 + w1)`` and ``[s2, s2 + w2)``
    (:func:`beamroute.timing.overlap`) if it exceeds :data:`EPS`, else 0."""
    ov = min(s1 + w1, s2 + w2) - max(s1, s2)
    return ov if ov > EPS else 0.0


@njit(cache=True, error_model="numpy")
def robot_T(tm, k):
    """Robot ``k``'s travel matrix: ``tm.TK[k]`` in a mixed fleet, else the shared one."""
    return tm.TK[k if tm.TK.shape[0] > 1 else 0]


@njit(cache=True, error_model="numpy")
def eval_route(tm, nodes, m, s_out, k=0):
    """Time ``nodes[:m]`` as robot ``k``'s route (:func:`beamroute.timing.route_times`; ``tm`` a
    :class:`~.bundle.Timing`); write the starts to ``s_out``; return (return time, travel,
    window violation, lateness cost of the soft windows — 0 without them). Under ``tm.warp`` a
    late start is counted and moved back to the window's close (time warp, :class:`~.bundle.Timing`)."""
    T, w, e, l, wait, soft, lw, ls, warp = robot_T(tm, k), tm.w, tm.e, tm.l, tm.wait, tm.soft, tm.lw, tm.ls, tm.warp
    t = tm.e0
    prev = 0
    travel = 0.0
    tw = 0.0
    lc = 0.0
    for q in range(m):
        u = nodes[q]
        t = t + w[prev] + T[prev, u]
        if wait and t < e[u]:
            t = e[u]
        x = viol(t, e[u], l[u], wait)
        tw += x
        if warp and x > 0.0:
            t = l[u]
        if soft:
            lc += late_cost(t, lw[u], ls[u])
        travel += T[prev, u]
        s_out[q] = t
        prev = u
    ret = t + w[prev] + T[prev, tm.end]
    travel += T[prev, tm.end]
    tw += late(ret, tm.l0)
    return ret, travel, tw, lc


@njit(cache=True, error_model="numpy")
def seq_ride(seq, m, starts, mate, pick, rmax, w, pk):
    """Ride violation (s) of the route ``seq[:m]`` served at ``starts[:m]``: for each
    pickup–delivery pair with both nodes on it, pickup first, how far the ride (delivery's start
    minus the end of the pickup's service) exceeds the pair's ``rmax`` (beyond :data:`EPS`). A
    pair split or out of order is not counted (the search repairs those). ``pk`` (``[n + 2]``,
    NaN) is a work buffer, NaN again on return."""
    tot = 0.0
    for x in range(m):
        u = seq[x]
        c = mate[u]
        if c < 0:
            continue
        if pick[u]:
            pk[u] = starts[x] + w[u]
        else:
            done = pk[c]
            if done == done:  # not NaN: the pickup came earlier on this route
                r = starts[x] - done - rmax[c]
                if r > EPS:
                    tot += r
    for x in range(m):
        u = seq[x]
        if mate[u] >= 0 and pick[u]:
            pk[u] = np.nan
    return tot


@entry(Problem, State, int64)
@njit(cache=True, error_model="numpy")
def apply_route(P, S, k):
    """Re-time route ``k`` and write its nodes' start, robot, position and violation (``S.tv``;
    with pairs its ride violation ``S.rrv[k]``; ``S.buf`` is used)."""
    R, buf = S.R, S.buf
    m = S.rlen[k]
    if m == 0:
        S.rtravel[k] = 0.0
        S.rtw[k] = 0.0
        S.rlc[k] = 0.0
        S.rret[k] = P.tm.e0
        if P.has_pairs:
            S.rrv[k] = 0.0
        return
    ret, travel, tw, lc = eval_route(P.tm, R[k], m, buf, k)
    tm = P.tm
    T, w, e, l, wait = robot_T(tm, k), tm.w, tm.e, tm.l, tm.wait
    tstart, rob, pos, tv = S.tstart, S.rob, S.pos, S.tv
    prev = 0
    t = tm.e0
    for q in range(m):
        u = R[k, q]
        arr = t + w[prev] + T[prev, u]  # the arrival eval_route computed (from the start before)
        if wait and arr < e[u]:
            arr = e[u]
        tv[u] = viol(arr, e[u], l[u], wait)
        t = buf[q]
        tstart[u] = t
        rob[u] = k
        pos[u] = q
        prev = u
    S.rtravel[k] = travel
    S.rtw[k] = tw
    S.rlc[k] = lc
    S.rret[k] = ret
    if P.has_pairs:
        S.rrv[k] = seq_ride(R[k], m, buf, P.mate, P.pick, P.rmax, w, S.pk)


@entry(Problem, State, int64, int64, int64)
@njit(cache=True, error_model="numpy")
def insert_at(P, S, v, k, p):
    """Insert the unassigned node ``v`` at position ``p`` of route ``k`` and re-time the route."""
    R = S.R
    m = S.rlen[k]
    for x in range(m, p, -1):
        R[k, x] = R[k, x - 1]
    R[k, p] = v
    S.rlen[k] = m + 1
    apply_route(P, S, k)


@njit(cache=True, error_model="numpy")
def node_cross(u, su, k, tstart, rob, w, cptr, cidx):
    """Overlap (s) of node ``u`` served at ``su`` by robot ``k`` with conflicting nodes of other robots."""
    tot = 0.0
    for q in range(cptr[u], cptr[u + 1]):
        j = cidx[q]
        rj = rob[j]
        if rj >= 0 and rj != k:
            tot += overlap(su, w[u], tstart[j], w[j])
    return tot


@njit(cache=True, error_model="numpy")
def node_cross_t(u, su, k, rob, w, ts, tn, nts, wmax, cm):
    """:func:`node_cross` through a time index: ``tn[:nts]`` are the assigned nodes sorted by
    their start ``ts``; only those whose service can meet ``[su, su + w_u)`` (a start within
    ``(su − wmax, su + w_u)``) are looked at, and ``cm`` (dense conflict matrix) says whether
    they conflict with ``u``. The same overlaps as the CSR scan, far fewer looks when a node
    has hundreds of conflicts but few nodes are served near its time (``sinr``)."""
    lo = np.searchsorted(ts[:nts], su - wmax, side="right")
    hi = np.searchsorted(ts[:nts], su + w[u], side="left")
    tot = 0.0
    for x in range(lo, hi):
        j = tn[x]
        rj = rob[j]
        if rj >= 0 and rj != k and cm[u, j]:
            tot += overlap(su, w[u], ts[x], w[j])
    return tot


@njit(cache=True, error_model="numpy")
def cross(u, su, k, tstart, rob, w, cptr, cidx, use_idx, ts, tn, nts, wmax, cm):
    """:func:`node_cross_t` with the time index (``use_idx``), else :func:`node_cross`."""
    if use_idx:
        return node_cross_t(u, su, k, rob, w, ts, tn, nts, wmax, cm)
    return node_cross(u, su, k, tstart, rob, w, cptr, cidx)


@njit(cache=True, error_model="numpy")
def seq_cross(seq, m, starts, k, until, tstart, rob, w, cptr, cidx):
    """Summed :func:`node_cross` of ``seq[:m]`` served at ``starts[:m]`` by robot ``k``; nodes
    served from ``until`` on (after every other robot's last service) are not checked."""
    tot = 0.0
    for x in range(m):
        if starts[x] >= until:
            break  # starts never decrease along a route
        tot += node_cross(seq[x], starts[x], k, tstart, rob, w, cptr, cidx)
    return tot


@njit(cache=True, error_model="numpy")
def _pair_overlap(i, j, tstart, rob, w):
    """Overlap (s) of the service intervals of i and j if two different robots serve them
    and it exceeds :data:`EPS`, else 0."""
    ri = rob[i]
    rj = rob[j]
    if ri < 0 or rj < 0 or ri == rj:
        return 0.0
    return overlap(tstart[i], w[i], tstart[j], w[j])


@entry(Problem, State)
@njit(cache=True, error_model="numpy")
def total_overlap(P, S):
    """Exact total overlap (s) over all conflict pairs served by two different robots, and the count."""
    pi, pj, tstart, rob, w = P.pi, P.pj, S.tstart, S.rob, P.tm.w
    tot = 0.0
    cnt = 0
    for q in range(len(pi)):
        ov = _pair_overlap(pi[q], pj[q], tstart, rob, w)
        if ov > 0.0:
            tot += ov
            cnt += 1
    return tot, cnt


@njit(cache=True, error_model="numpy")
def node_overlaps(pi, pj, tstart, rob, w, ovn):
    """``ovn[u]``: summed overlap (s) of node u with conflicting nodes of other robots."""
    ovn[:] = 0.0
    for q in range(len(pi)):
        i = pi[q]
        j = pj[q]
        ov = _pair_overlap(i, j, tstart, rob, w)
        if ov > 0.0:
            ovn[i] += ov
            ovn[j] += ov


@entry(Problem, State)
@njit(cache=True, error_model="numpy")
def colliding(P, S):
    """Write the indices of the colliding conflict pairs to ``S.coll``; return their count."""
    pi, pj, tstart, rob, w, out = P.pi, P.pj, S.tstart, S.rob, P.tm.w, S.coll
    c = 0
    for q in range(len(pi)):
        ov = _pair_overlap(pi[q], pj[q], tstart, rob, w)
        if ov > 0.0:
            out[c] = q
            c += 1
    return c


# ------------------------------------------------------------ rate_aware: weighted pair overlaps
@njit(cache=True, error_model="numpy")
def node_rate(u, su, k, tstart, rob, w, rptr, ridx, rwt):
    """Weighted overlap (Mbit: weight Mbit/s × overlap s) of node ``u`` served at ``su`` by robot
    ``k`` with the nodes of its weighted pairs served by other robots (``rate_aware``)."""
    tot = 0.0
    for q in range(rptr[u], rptr[u + 1]):
        j = ridx[q]
        rj = rob[j]
        if rj >= 0 and rj != k:
            tot += rwt[q] * overlap(su, w[u], tstart[j], w[j])
    return tot


@njit(cache=True, error_model="numpy")
def seq_rate(seq, m, starts, k, until, tstart, rob, w, rptr, ridx, rwt):
    """Summed :func:`node_rate` of ``seq[:m]`` served at ``starts[:m]`` by robot ``k``; nodes served
    from ``until`` on are not checked (as :func:`seq_cross`)."""
    tot = 0.0
    for x in range(m):
        if starts[x] >= until:
            break
        tot += node_rate(seq[x], starts[x], k, tstart, rob, w, rptr, ridx, rwt)
    return tot


@entry(Problem, State)
@njit(cache=True, error_model="numpy")
def total_rate(P, S):
    """Exact weighted overlap (Mbit) over all weighted pairs served by two different robots."""
    ri, rj, rw, tstart, rob, w = P.ri, P.rj, P.rw, S.tstart, S.rob, P.tm.w
    tot = 0.0
    for q in range(len(ri)):
        tot += rw[q] * _pair_overlap(ri[q], rj[q], tstart, rob, w)
    return tot


@njit(cache=True, error_model="numpy")
def node_rates(ri, rj, rw, tstart, rob, w, rn):
    """``rn[u]``: weighted overlap (Mbit) of node u with its weighted pairs' nodes of other robots;
    returns the total (each pair once)."""
    rn[:] = 0.0
    tot = 0.0
    for q in range(len(ri)):
        i = ri[q]
        j = rj[q]
        c = rw[q] * _pair_overlap(i, j, tstart, rob, w)
        if c > 0.0:
            rn[i] += c
            rn[j] += c
            tot += c
    return tot
