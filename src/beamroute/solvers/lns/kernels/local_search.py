"""Compiled local search: 2-opt (segment reversal), 2-opt* (tail exchange between two routes)
and the intra-route local search over the neighbour lists (or-opt and neighbour 2-opt). Moves
are screened by travel delta and accepted on the exact penalised cost. With pickup–delivery
pairs (``Problem.has_pairs``) no move splits a pair or serves its delivery first, and the rides
past their limit are priced (α per second, as window violation)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .bundle import Problem, State, entry, float64, int64
from .core import eval_route, robot_T, seq_cross, seq_rate, seq_ride
from .pairs import cuts_keeping_pairs, splits_pair, string_keeps_pairs

__all__ = ["two_opt", "two_opt_star", "route_cost", "route_ls"]


@njit(cache=True, error_model="numpy")
def _reversal_candidates(R, k, m, T, end, span, cand_d, cand_p, cand_q):
    """The ``len(cand_d)`` most negative travel deltas of reversing ``R[k, p:q]`` (q − p ≤
    ``span`` + 1), sorted, in ``cand_*``; returns how many there are."""
    tries = len(cand_d)
    ncand = 0
    for p in range(m - 1):
        sp = 0 if p == 0 else R[k, p - 1]
        sp1 = R[k, p]
        c1 = T[sp, sp1]
        for q in range(p + 2, min(m, p + 2 + span) + 1):
            sq = R[k, q - 1]
            sq1 = end if q == m else R[k, q]
            d = T[sp, sq] + T[sp1, sq1] - c1 - T[sq, sq1]
            if d < -1e-9 and (ncand < tries or d < cand_d[ncand - 1]):
                x = ncand if ncand < tries else tries - 1
                while x > 0 and cand_d[x - 1] > d:
                    cand_d[x] = cand_d[x - 1]
                    cand_p[x] = cand_p[x - 1]
                    cand_q[x] = cand_q[x - 1]
                    x -= 1
                cand_d[x] = d
                cand_p[x] = p
                cand_q[x] = q
                if ncand < tries:
                    ncand += 1
    return ncand


@entry(Problem, State, int64, float64, float64, float64, int64, int64)
@njit(cache=True, error_model="numpy")
def two_opt(P, S, k, alpha, beta, mk_others, tries, span):
    """Best-of-``tries`` improving segment reversal of route ``k``; apply it to ``S.R`` (the
    caller re-times it); return True if there was one (with pairs: none reversing a pair, rides
    priced). Uses ``S.buf``, ``S.buf2``, ``S.tmp``."""
    tm, R, a, b, buf, buf2, tmp = P.tm, S.R, P.a, P.b, S.buf, S.buf2, S.tmp
    tstart, rob, w, cptr, cidx = S.tstart, S.rob, tm.w, P.cptr, P.cidx
    m = S.rlen[k]
    if m < 3:
        return False
    # keep the ``tries`` most negative travel deltas (sorted), no big allocation
    cand_d = np.zeros(tries)
    cand_p = np.zeros(tries, dtype=np.int64)
    cand_q = np.zeros(tries, dtype=np.int64)
    ncand = _reversal_candidates(R, k, m, robot_T(tm, k), tm.end, span, cand_d, cand_p, cand_q)
    if ncand == 0:
        return False
    # current cost of the route
    cur = a * S.rtravel[k] + alpha * S.rtw[k] + S.rlc[k]
    if P.has_pairs:
        cur += alpha * S.rrv[k]
    if P.has_conf:
        for q in range(m):
            buf[q] = tstart[R[k, q]]
        cur += beta * seq_cross(R[k], m, buf, k, np.inf, tstart, rob, w, cptr, cidx)
    if P.has_rate:
        for q in range(m):
            buf[q] = tstart[R[k, q]]
        cur += P.rho * seq_rate(R[k], m, buf, k, np.inf, tstart, rob, w, P.rptr, P.ridx, P.rwt)
    if b > 0.0:
        cur += b * max(mk_others, S.rret[k])
    best = cur - 1e-9
    bi = -1
    for i in range(ncand):
        p, q = cand_p[i], cand_q[i]
        if P.has_pairs and splits_pair(R, k, p, q, P.mate, rob, S.pos):
            continue
        for x in range(m):
            tmp[x] = R[k, x]
        for x in range(p, q):
            tmp[x] = R[k, p + q - 1 - x]
        ret, travel, tw, lc = eval_route(tm, tmp, m, buf2, k)
        cost = a * travel + alpha * tw + lc
        if P.has_pairs:
            cost += alpha * seq_ride(tmp, m, buf2, P.mate, P.pick, P.rmax, w, S.pk)
        if b > 0.0:
            cost += b * max(mk_others, ret)
        if cost >= best:
            continue
        if P.has_conf:
            cost += beta * seq_cross(tmp, m, buf2, k, np.inf, tstart, rob, w, cptr, cidx)
        if P.has_rate:
            cost += P.rho * seq_rate(tmp, m, buf2, k, np.inf, tstart, rob, w, P.rptr, P.ridx, P.rwt)
        if cost < best:
            best = cost
            bi = i
    if bi < 0:
        return False
    p, q = cand_p[bi], cand_q[bi]
    for x in range(m):
        tmp[x] = R[k, x]
    for x in range(p, q):
        R[k, x] = tmp[p + q - 1 - x]
    return True


@njit(cache=True, error_model="numpy")
def _join(dst, R, k1, p1, k2, p2, m2):
    """``dst`` ← ``R[k1, :p1]`` followed by ``R[k2, p2:m2]``; returns the length."""
    n = 0
    for x in range(p1):
        dst[n] = R[k1, x]
        n += 1
    for x in range(p2, m2):
        dst[n] = R[k2, x]
        n += 1
    return n


@njit(cache=True, error_model="numpy")
def _tails_allowed(R, k, m, to_k, allowed, ok):
    """``ok[p]``: robot ``to_k`` may serve every node of ``R[k, p:m]`` (p = 0..m)."""
    ok[m] = True
    for p in range(m - 1, -1, -1):
        ok[p] = ok[p + 1] and allowed[to_k, R[k, p]]


@njit(cache=True, error_model="numpy")
def _exchange_candidates(
    R, k1, m1, k2, m2, T, T2, end, mixed, alpha, rtw, rlc, cand_d, cand_p, cand_q, restricted, allowed, pr
):
    """Tail exchanges (p1, p2) of routes ``k1``, ``k2`` worth evaluating: improving in travel
    (route k1 on ``T``, k2 on ``T2``), or any while the two routes break windows or are late
    on soft windows (``rlc``); (0, 0), the two whole routes swapped, only when the robots
    differ (``mixed``: one travel matrix per robot, where one-node routes have no other exchange); with
    ``restricted`` only those that give each robot nodes it may serve; with pairs (``pr =
    (has_pairs, mate, pick, rob, pos)``) only cuts that split none; returns how many (in
    ``cand_*``)."""
    nc = 0
    ok1 = np.ones(m2 + 1, dtype=np.bool_)  # k1 may take k2's tail from p2
    ok2 = np.ones(m1 + 1, dtype=np.bool_)  # k2 may take k1's tail from p1
    if restricted:
        _tails_allowed(R, k2, m2, k1, allowed, ok1)
        _tails_allowed(R, k1, m1, k2, allowed, ok2)
    if pr[0]:
        cuts_keeping_pairs(R, k2, m2, pr[1], pr[2], pr[3], pr[4], ok1)
        cuts_keeping_pairs(R, k1, m1, pr[1], pr[2], pr[3], pr[4], ok2)
    for p1 in range(m1 + 1):
        a1 = 0 if p1 == 0 else R[k1, p1 - 1]
        b1 = end if p1 == m1 else R[k1, p1]
        for p2 in range(m2 + 1):
            if p1 + m2 - p2 < 1 or p2 + m1 - p1 < 1:
                continue
            if (p1 == 0 and p2 == 0 and not mixed) or (p1 == m1 and p2 == m2):
                continue
            if not (ok1[p2] and ok2[p1]):
                continue
            a2 = 0 if p2 == 0 else R[k2, p2 - 1]
            b2 = end if p2 == m2 else R[k2, p2]
            d = T[a1, b2] + T2[a2, b1] - T[a1, b1] - T2[a2, b2]
            if d < -1e-9 or (alpha > 0.0 and rtw[k1] + rtw[k2] > 0.0) or rlc[k1] + rlc[k2] > 0.0:
                cand_d[nc] = d
                cand_p[nc] = p1
                cand_q[nc] = p2
                nc += 1
    return nc


@entry(Problem, State, int64, int64, float64, float64, int64)
@njit(cache=True, error_model="numpy")
def two_opt_star(P, S, k1, k2, alpha, mk_others, tries):
    """Best-of-``tries`` tail exchange (2-opt*) between routes ``k1`` and ``k2`` by travel,
    violation, lateness cost and makespan (conflicts and rides are checked by the caller; no
    exchange splits a pair). Returns (p1, p2) or (-1, -1).
    Uses ``S.buf``, ``S.tmp``, ``S.tmp2``."""
    R, a, b, rtravel, rtw, rlc, rret, t1, t2 = S.R, P.a, P.b, S.rtravel, S.rtw, S.rlc, S.rret, S.tmp, S.tmp2
    m1, m2 = S.rlen[k1], S.rlen[k2]
    size = (m1 + 1) * (m2 + 1)
    cand_d = np.empty(size)
    cand_p = np.empty(size, dtype=np.int64)
    cand_q = np.empty(size, dtype=np.int64)
    nc = _exchange_candidates(
        R,
        k1,
        m1,
        k2,
        m2,
        robot_T(P.tm, k1),
        robot_T(P.tm, k2),
        P.tm.end,
        P.tm.TK.shape[0] > 1,
        alpha,
        rtw,
        rlc,
        cand_d,
        cand_p,
        cand_q,
        P.restricted,
        P.allowed,
        (P.has_pairs, P.mate, P.pick, S.rob, S.pos),
    )
    if nc == 0:
        return -1, -1
    order = np.argsort(cand_d[:nc])
    cur = a * (rtravel[k1] + rtravel[k2]) + alpha * (rtw[k1] + rtw[k2]) + (rlc[k1] + rlc[k2])
    if b > 0.0:
        cur += b * max(mk_others, rret[k1], rret[k2])
    best = cur - 1e-9
    bp, bq = -1, -1
    for idx in range(min(tries, nc)):
        i = order[idx]
        p1, p2 = cand_p[i], cand_q[i]
        n1 = _join(t1, R, k1, p1, k2, p2, m2)
        n2 = _join(t2, R, k2, p2, k1, p1, m1)
        ret1, tr1, tw1, lc1 = eval_route(P.tm, t1, n1, S.buf, k1)
        ret2, tr2, tw2, lc2 = eval_route(P.tm, t2, n2, S.buf, k2)
        cost = a * (tr1 + tr2) + alpha * (tw1 + tw2) + (lc1 + lc2)
        if b > 0.0:
            cost += b * max(mk_others, ret1, ret2)
        if cost < best:
            best = cost
            bp, bq = p1, p2
    return bp, bq


@njit(cache=True, error_model="numpy")
def route_cost(seq, m, k, cx):
    """Penalised cost of route ``k`` if it were ``seq[:m]``: ``a·travel + α·violation +
    lateness cost + β·overlap + b·max(makespan of the others, return)``, ``cx`` the cost context of
    :func:`route_ls` ``(tm, a, b, alpha, beta, mk_others, busy_until, has_conf, tstart, rob,
    cptr, cidx, buf, rt, pr)``, ``rt = (has_rate, rho, rptr, ridx, rwt)`` the weighted pairs of
    ``rate_aware`` (``+ rho·weighted overlap``), ``pr = (has_pairs, mate, pick, rmax, pk)`` the
    pickup–delivery pairs (``+ α·ride violation``, :func:`~.core.seq_ride`). Nodes served after
    ``busy_until`` (the end of the last service of any other robot) cannot overlap and are not
    checked."""
    tm, a, b, alpha, beta, mk_others, busy_until, has_conf, tstart, rob, cptr, cidx, buf, rt, pr = cx
    ret, travel, tw, lc = eval_route(tm, seq, m, buf, k)
    cost = a * travel + alpha * tw + lc
    if b > 0.0:
        cost += b * max(mk_others, ret)
    if has_conf:
        cost += beta * seq_cross(seq, m, buf, k, busy_until, tstart, rob, tm.w, cptr, cidx)
    if rt[0]:
        cost += rt[1] * seq_rate(seq, m, buf, k, busy_until, tstart, rob, tm.w, rt[2], rt[3], rt[4])
    if pr[0]:
        cost += alpha * seq_ride(seq, m, buf, pr[1], pr[2], pr[3], tm.w, pr[4])
    return cost


@njit(cache=True, error_model="numpy")
def _moved_string(R, k, m, i, L, j, rev, tmp):
    """``tmp`` ← route ``k`` with the string ``R[k, i:i+L]`` (reversed if ``rev``) moved before
    position ``j`` of the rest."""
    q = 0
    for z in range(m - L + 1):
        if z == j:
            for y in range(L):
                tmp[q] = R[k, i + (L - 1 - y if rev else y)]
                q += 1
        if z < m - L:
            tmp[q] = R[k, z if z < i else z + L]
            q += 1


@njit(cache=True, error_model="numpy")
def _string_gain(R, k, m, i, L, T, end):
    """Travel saved by taking the string ``R[k, i:i+L]`` out of route ``k`` (≥ 0 on a metric;
    0 when its ends are in line with their neighbours, common on a grid)."""
    pr = 0 if i == 0 else R[k, i - 1]
    nx = end if i + L == m else R[k, i + L]
    return T[pr, R[k, i]] + T[R[k, i + L - 1], nx] - T[pr, nx]


@njit(cache=True, error_model="numpy")
def _or_opt(R, k, m, i, L, gain, T, end, neigh, rob, loc, tmp, cx, cur, evals, max_evals):
    """First improving move of the string ``R[k, i:i+L]`` (whose removal saves ``gain``,
    :func:`_string_gain`) next to a neighbour of one of its ends (either side, either
    orientation); applied to ``R`` / ``loc`` if found; with pairs none that serves a delivery
    before its pickup. Returns (moved, cost, evaluations)."""
    G = neigh.shape[1]
    s0 = R[k, i]
    sL = R[k, i + L - 1]
    for g in range(2 * G):
        src = s0 if g < G else sL
        c = neigh[src, g % G]
        if rob[c] != k:
            continue
        pc = loc[c]
        if i <= pc < i + L:
            continue
        pcr = pc if pc < i else pc - L  # position of c once the string is out
        for side in range(2):
            j = pcr + side  # insert the string before position j of the rest
            if j == i:
                continue
            aa = 0 if j == 0 else R[k, j - 1 if j - 1 < i else j - 1 + L]
            bb = end if j == m - L else R[k, j if j < i else j + L]
            for rev in range(2):
                x0 = sL if rev else s0
                x1 = s0 if rev else sL
                d = T[aa, x0] + T[x1, bb] - T[aa, bb] - gain
                if d >= -1e-9:
                    continue
                pr = cx[14]
                if pr[0] and not string_keeps_pairs(R, k, m, i, L, j, rev, pr[1], pr[2], rob, loc):
                    continue
                _moved_string(R, k, m, i, L, j, rev, tmp)
                evals += 1
                cost = route_cost(tmp, m, k, cx)
                if cost < cur - 1e-9:
                    for z in range(m):
                        R[k, z] = tmp[z]
                        loc[tmp[z]] = z
                    return True, cost, evals
            if evals >= max_evals:
                return False, cur, evals
        if evals >= max_evals:
            return False, cur, evals
    return False, cur, evals


@njit(cache=True, error_model="numpy")
def _neighbour_two_opt(R, k, m, i, T, end, neigh, rob, loc, tmp, cx, cur, moves, evals, max_moves, max_evals):
    """2-opt moves that make the node at position ``i`` adjacent to one of its neighbours by
    reversing the segment between them, applied while they improve (with pairs: none that
    reverses a pair). Returns (cost, moves, evaluations, whether one was applied)."""
    improved = False
    t1 = R[k, i]
    for g in range(neigh.shape[1]):
        if moves >= max_moves or evals >= max_evals:
            break
        c = neigh[t1, g]
        if rob[c] != k:
            continue
        q = loc[c]
        i1 = loc[t1]
        if q > i1 + 1:  # reverse [i1+1, q]: new edges t1–c and succ(t1)–succ(c)
            lo, hi = i1 + 1, q
            s_ = end if q == m - 1 else R[k, q + 1]
            d = T[t1, c] + T[R[k, lo], s_] - T[t1, R[k, lo]] - T[c, s_]
        elif q < i1 - 1:  # reverse [q, i1-1]: new edges pred(c)–pred(t1) and c–t1
            lo, hi = q, i1 - 1
            p_ = 0 if q == 0 else R[k, q - 1]
            d = T[p_, R[k, hi]] + T[c, t1] - T[p_, c] - T[R[k, hi], t1]
        else:
            continue
        if d >= -1e-9:
            continue
        pr = cx[14]
        if pr[0] and splits_pair(R, k, lo, hi + 1, pr[1], rob, loc):
            continue
        for z in range(m):
            tmp[z] = R[k, z]
        for z in range(lo, hi + 1):
            tmp[z] = R[k, lo + hi - z]
        evals += 1
        cost = route_cost(tmp, m, k, cx)
        if cost < cur - 1e-9:
            for z in range(lo, hi + 1):
                R[k, z] = tmp[z]
                loc[tmp[z]] = z
            cur = cost
            moves += 1
            improved = True
    return cur, moves, evals, improved


@njit(cache=True, error_model="numpy")
def _ls_budget(R, k, m, rob, tstart, w, cptr, has_conf, max_evals, work, has_rate, rptr):
    """``(busy_until, evaluations)`` of :func:`route_ls` on route ``k``: the end of the last
    service of any other robot (−inf if none, or without conflicts) and ``max_evals`` capped
    so that the estimated work — the route length plus the conflict lists of the nodes served
    before ``busy_until``, per evaluation — stays within ``work`` (at least one)."""
    busy_until = -np.inf
    per_eval = m
    if has_conf or has_rate:
        for u in range(len(rob)):
            if rob[u] >= 0 and rob[u] != k:
                busy_until = max(busy_until, tstart[u] + w[u])
        for x in range(m):
            u = R[k, x]
            if tstart[u] < busy_until:
                if has_conf:
                    per_eval += cptr[u + 1] - cptr[u]
                if has_rate:
                    per_eval += rptr[u + 1] - rptr[u]
    cap = work / per_eval
    return busy_until, max(1, max_evals if cap >= max_evals else int(cap))


@entry(Problem, State, int64, float64, float64, float64, int64, int64, int64, int64, float64)
@njit(cache=True, error_model="numpy")
def route_ls(P, S, k, alpha, beta, mk_others, ilo, ihi, max_moves, max_evals, work):
    """Local search inside route ``k`` to a local optimum (or ``max_moves`` applied moves /
    ``max_evals`` exact evaluations): or-opt (a string of 1–3 nodes moved next to a
    neighbour of one of its ends, either orientation) and 2-opt (segment reversal) that
    makes two neighbours adjacent, both over the ``P.neigh`` lists, so a pass is O(m·G) and
    not O(m²) — the moves a long route (one robot serving most of the floor) needs and
    that ruin-and-recreate alone does too slowly. First improvement: a move whose travel
    delta is negative is evaluated exactly (timing, windows, overlaps with the other
    robots, rides past their limit, :func:`route_cost`) and applied if the penalised cost
    drops (with pairs no move serves a delivery before its pickup); nodes served after
    every other robot's last service are not checked for overlaps, and the evaluations are
    also capped by the estimated ``work`` (:func:`_ls_budget`). Only strings starting, and
    2-opt moves anchored, at positions ``ilo ≤ i < ihi`` are tried (a kick needs repairing
    only where it cut). Returns the number of moves applied; ``S.R[k]`` holds the new order
    (the caller re-times it). Uses ``S.loc``, ``S.buf``, ``S.tmp``."""
    R, loc, tmp, rob, neigh, T, end = S.R, S.loc, S.tmp, S.rob, P.neigh, robot_T(P.tm, k), P.tm.end
    m = S.rlen[k]
    if m < 3:
        return 0
    busy_until, max_evals = _ls_budget(
        R, k, m, rob, S.tstart, P.tm.w, P.cptr, P.has_conf, max_evals, work, P.has_rate, P.rptr
    )
    rt = (P.has_rate, P.rho, P.rptr, P.ridx, P.rwt)
    pr = (P.has_pairs, P.mate, P.pick, P.rmax, S.pk)
    cx = (P.tm, P.a, P.b, alpha, beta, mk_others, busy_until, P.has_conf, S.tstart, rob, P.cptr, P.cidx, S.buf, rt, pr)
    for x in range(m):
        loc[R[k, x]] = x
    cur = route_cost(R[k], m, k, cx)
    moves = np.int64(0)  # int64, not a literal 0: a literal argument costs a second compile of _or_opt
    evals = np.int64(0)
    improved = True
    while improved and moves < max_moves and evals < max_evals:
        improved = False
        for i in range(max(ilo, 0), min(ihi, m)):
            if moves >= max_moves or evals >= max_evals:
                break
            for L in range(1, 4):
                if i + L > m or m - L < 1:
                    break
                gain = _string_gain(R, k, m, i, L, T, end)
                if gain <= 1e-9:
                    continue  # screened here, not in _or_opt: half the strings on a grid, and a call costs
                done, cur, evals = _or_opt(R, k, m, i, L, gain, T, end, neigh, rob, loc, tmp, cx, cur, evals, max_evals)
                if done:
                    moves += 1
                    improved = True
                    break
            cur, moves, evals, better = _neighbour_two_opt(
                R, k, m, i, T, end, neigh, rob, loc, tmp, cx, cur, moves, evals, max_moves, max_evals
            )
            improved = improved or better
    return moves
