"""The compiled insertion (recreate): the cheapest position of a node in penalised cost, each
position evaluated exactly (its start, the cascade of later starts, their windows and overlaps)
in travel-delta order and pruned by per-route suffix bounds (``docs/design/lns.md``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .bundle import Problem, State, entry, float64, int64
from .core import (
    cross,
    eval_route,
    insert_at,
    late,
    late_cost,
    node_cross,
    node_overlaps,
    node_rate,
    node_rates,
    robot_T,
    viol,
)

__all__ = ["time_index", "best_insert", "insert", "alone_costs"]


@njit(cache=True, error_model="numpy")
def _time_index(has_index, n, rob, tstart, wmax, wmean, degree, ts, tn):
    """:func:`time_index` on plain arrays (``n`` visit nodes)."""
    if not has_index:
        return False, 0
    nts = 0
    first, last = np.inf, -np.inf
    for u in range(1, n + 1):  # the assigned nodes, in node order (the stable sort keeps it for ties)
        if rob[u] >= 0:
            tn[nts] = u
            ts[nts] = tstart[u]
            first, last = min(first, tstart[u]), max(last, tstart[u])
            nts += 1
    if nts < 2:
        return False, nts
    span = (last - first) + wmax
    if nts * (wmax + wmean) / span >= 0.5 * degree:
        return False, nts
    # plain loops, not fancy indexing: numpy's take and its shape errors cost seconds of compile
    order = np.argsort(ts[:nts], kind="mergesort")
    nodes = np.empty(nts, dtype=np.int64)
    starts = np.empty(nts)
    for i in range(nts):
        nodes[i], starts[i] = tn[order[i]], ts[order[i]]
    for i in range(nts):
        tn[i], ts[i] = nodes[i], starts[i]
    return True, nts


@entry(Problem, State)
@njit(cache=True, error_model="numpy")
def time_index(P, S):
    """Sort the assigned nodes by start time into ``S.ts`` / ``S.tn`` when that makes the
    insertions' overlap checks cheaper than the conflict lists (``P.has_index``): when fewer
    nodes are expected within a service time of any moment (assigned nodes × (w_max + w_mean) /
    span of the starts) than half a node's mean number of conflicts (``P.degree``). Returns
    (use it, number of assigned nodes; 0 without an index)."""
    return _time_index(P.has_index, P.tm.end - 1, S.rob, S.tstart, P.wmax, P.wmean, P.degree, S.ts, S.tn)


@njit(cache=True, error_model="numpy")
def _positions(P, S, v, alpha, beta, skip_k):
    """Every position of ``v`` (all routes but ``skip_k``): travel delta, route and position in
    ``S.dtr`` / ``S.ck`` / ``S.cp``; ``S.sfx[k, q]`` gets the most a cascade from position q of
    route k can reduce the penalties (and the soft windows' lateness cost). Returns the number
    of positions."""
    tm = P.tm
    R, rlen, tstart, ovn, sfx = S.R, S.rlen, S.tstart, S.ovn, S.sfx
    soft, lw, ls = tm.soft, tm.lw, tm.ls
    K = R.shape[0]
    c = 0
    for k in range(K):
        if k == skip_k or (P.restricted and not P.allowed[k, v]):
            continue
        T = robot_T(tm, k)
        m = rlen[k]
        acc = alpha * late(S.rret[k], tm.l0) if m > 0 else 0.0
        sfx[k, m] = acc
        for q in range(m - 1, -1, -1):
            u = R[k, q]
            acc += alpha * S.tv[u] + beta * ovn[u]
            if P.has_rate:
                acc += P.rho * S.rn[u]
            if soft:
                acc += late_cost(tstart[u], lw[u], ls[u])
            sfx[k, q] = acc
        prev = 0
        for p in range(m + 1):
            nxt = R[k, p] if p < m else tm.end
            # an empty route travels nothing (a robot starting off the depot has T[0, end] > 0)
            S.dtr[c] = T[prev, v] + T[v, nxt] - (T[prev, nxt] if m > 0 else 0.0)
            S.ck[c] = k
            S.cp[c] = p
            c += 1
            prev = nxt
    return c


@entry(Problem, State, int64, float64, float64, float64, float64, float64, float64, int64, int64)
@njit(cache=True, error_model="numpy")
def best_insert(P, S, v, alpha, beta, mk_now, reduc, blink, noise, max_eval, skip_k):
    """Cheapest position of ``v`` in penalised cost: (route, position, cost, Δviolation, Δoverlap).

    Positions are evaluated in travel-delta order: v's start, then the cascade of later starts
    (until a wait absorbs the delay), their window and overlap changes, and the return. Each
    position is skipped with probability ``blink`` (SISR's blinks), except the first evaluated;
    ``noise`` adds a uniform [0, noise) term to each position's cost (Ropke–Pisinger noise); both
    leave the pruning valid. At most ``max_eval`` positions get the cascade. ``reduc`` is the
    largest reduction of penalties still possible (the current violation and overlap, and the
    soft windows' lateness cost, which a position's cost includes for v and its cascade);
    ``S.ovn[u]`` gets node u's current overlap and ``S.sfx[k, q]`` the most a cascade from
    position q of route k can reduce the penalties: once a cost, minus that bound, reaches the
    best found, the position cannot win. When the time index pays (:func:`time_index`) the
    overlaps go through it (:func:`~.core.node_cross_t`); the values are the same."""
    tm = P.tm
    w, e, l, wait, end, e0, l0, warp = tm.w, tm.e, tm.l, tm.wait, tm.end, tm.e0, tm.l0, tm.warp
    soft, lw, ls = tm.soft, tm.lw, tm.ls
    R, rlen, tstart, rob, rret, ovn, sfx, ts, tn, tv = (
        S.R,
        S.rlen,
        S.tstart,
        S.rob,
        S.rret,
        S.ovn,
        S.sfx,
        S.ts,
        S.tn,
        S.tv,
    )
    cptr, cidx, wmax, cm, has_conf, a, b = P.cptr, P.cidx, P.wmax, P.cm, P.has_conf, P.a, P.b
    use_idx, nts = _time_index(P.has_index, end - 1, rob, tstart, wmax, P.wmean, P.degree, ts, tn)
    if has_conf:
        node_overlaps(P.pi, P.pj, tstart, rob, w, ovn)
    has_rate, rho, rptr, ridx, rwt, rn = P.has_rate, P.rho, P.rptr, P.ridx, P.rwt, S.rn
    if has_rate:  # rate_aware: the weighted overlaps, and what removing them could still save
        reduc += rho * node_rates(P.ri, P.rj, P.rw, tstart, rob, w, rn)
    c = _positions(P, S, v, alpha, beta, skip_k)
    dtr, ck, cp = S.dtr, S.ck, S.cp
    order = np.argsort(dtr[:c])
    best = np.inf
    bk, bp = -1, -1
    btw, bov = 0.0, 0.0
    n_eval = 0
    for idx in range(c):
        if n_eval >= max_eval and bk >= 0:
            break
        i = order[idx]
        base = a * dtr[i]
        if base - reduc >= best:
            break
        if blink > 0.0 and bk >= 0 and np.random.random() < blink:
            continue
        k = ck[i]
        p = cp[i]
        m = rlen[k]
        T = robot_T(tm, k)
        if p > 0:
            prev = R[k, p - 1]
            t = tstart[prev]
        else:
            prev = 0
            t = e0
        t = t + w[prev] + T[prev, v]
        if wait and t < e[v]:
            t = e[v]
        dtw = viol(t, e[v], l[v], wait)
        if warp and dtw > 0.0:
            t = l[v]
        dov = 0.0
        if has_conf:
            dov += cross(v, t, k, tstart, rob, w, cptr, cidx, use_idx, ts, tn, nts, wmax, cm)
        cost = base + alpha * dtw + beta * dov
        if soft:
            cost += late_cost(t, lw[v], ls[v])
        if has_rate:
            cost += rho * node_rate(v, t, k, tstart, rob, w, rptr, ridx, rwt)
        if noise > 0.0:
            cost += noise * np.random.random()
        if cost - sfx[k, p] - 1e-9 >= best:
            continue
        n_eval += 1
        pu = v
        absorbed = False
        for q in range(p, m):
            u = R[k, q]
            t = t + w[pu] + T[pu, u]
            if wait and t < e[u]:
                t = e[u]
            old = tstart[u]
            x = viol(t, e[u], l[u], wait)
            d1 = x - tv[u]
            dtw += d1
            cost += alpha * d1
            if warp and x > 0.0:
                t = l[u]
            if t == old:  # u starts as before: so does the rest of the route
                absorbed = True
                break
            if soft:
                cost += late_cost(t, lw[u], ls[u]) - late_cost(old, lw[u], ls[u])
            if has_conf:
                d2 = cross(u, t, k, tstart, rob, w, cptr, cidx, use_idx, ts, tn, nts, wmax, cm) - ovn[u]
                dov += d2
                cost += beta * d2
            if has_rate:
                cost += rho * (node_rate(u, t, k, tstart, rob, w, rptr, ridx, rwt) - rn[u])
            pu = u
            if cost - sfx[k, q + 1] - 1e-9 >= best:  # the rest of the cascade cannot win
                break
        if cost - sfx[k, m] - 1e-9 >= best:
            continue
        if not absorbed:
            ret = t + w[pu] + T[pu, end]
            old_ret = rret[k] if m > 0 else e0
            d1 = late(ret, l0) - late(old_ret, l0)
            dtw += d1
            cost += alpha * d1
            if b > 0.0 and ret > mk_now:
                cost += b * (ret - mk_now)
        if cost < best:
            best = cost
            bk, bp = k, p
            btw, bov = dtw, dov
    return bk, bp, best, btw, bov


@entry(Problem, State, int64, float64, float64, float64, float64, float64, float64, int64)
@njit(cache=True, error_model="numpy")
def insert(P, S, v, alpha, beta, mk_now, reduc, blink, noise, max_eval):
    """Insert ``v`` at its cheapest position (:func:`best_insert`) and re-time its route;
    returns (route, Δoverlap); route −1 (nothing inserted) if no robot may serve ``v``."""
    # an int64, not the literal -1: numba compiles a second best_insert (seconds) for a literal argument
    k, p, _, _, dov = best_insert(P, S, v, alpha, beta, mk_now, reduc, blink, noise, max_eval, np.int64(-1))
    if k < 0:  # no robot may serve v (a mixed fleet): v stays unassigned
        return k, 0.0
    insert_at(P, S, v, k, p)
    return k, dov


@entry(Problem, State, int64, int64, float64, float64, float64)
@njit(cache=True, error_model="numpy")
def alone_costs(P, S, k, count, alpha, beta, mk_now):
    """Penalised cost of each of the nodes ``S.tmp2[:count]`` served alone by the empty route
    ``k``, into ``S.buf2[:count]``: ``a·travel + α·violation`` + its lateness cost, plus β·overlap with the other
    robots and ``b·(return − mk_now)`` if it returns after the makespan ``mk_now``. Uses
    ``S.buf``; leaves ``S.R[k, 0]`` at the last node (the route stays empty)."""
    tm, R, buf, nodes, out = P.tm, S.R, S.buf, S.tmp2, S.buf2
    for x in range(count):
        v = nodes[x]
        R[k, 0] = v
        ret, travel, tw, lc = eval_route(tm, R[k], np.int64(1), buf, k)  # int64: no literal specialisation
        cost = P.a * travel + alpha * tw + lc
        if P.has_conf:
            cost += beta * node_cross(v, buf[0], k, S.tstart, S.rob, tm.w, P.cptr, P.cidx)
        if P.has_rate:
            cost += P.rho * node_rate(v, buf[0], k, S.tstart, S.rob, tm.w, P.rptr, P.ridx, P.rwt)
        if P.b > 0.0 and ret > mk_now:
            cost += P.b * (ret - mk_now)
        out[x] = cost
