"""A ruin-and-recreate heuristic for MP-CUA and MP-CA that scales to a thousand nodes.

Design
------
The search is a large-neighbourhood search (LNS) with simulated-annealing acceptance over
a *penalised* cost, in the style of SISR (slack induction by string removals) and of
Ropke–Pisinger's ALNS:

``cost = a·travel + b·makespan + α·(time-window violation) + β·(conflict overlap)``

* **Exact timing.** A route is timed exactly as :meth:`Plan.from_routes` and the validator
  time it, with the same floating-point operations: no-wait (paper, tw_arriv1–2)
  ``t_j = t_i + w_i + T_ij``; with ``allow_wait`` (SPEC §4) the earliest start
  ``max(e_j, t_i + w_i + T_ij)``. Window violation (late start, late return; under no-wait
  also an early start) is measured in seconds.
* **Exact conflicts.** The conflict pairs are held as a CSR adjacency. The overlap of a node
  is the summed overlap (seconds) of its service interval with those of conflicting nodes
  served by *other* robots (a robot never overlaps itself). Touching intervals are disjoint;
  overlaps below :data:`_EPS` count as none, well inside the validator's tolerance (1e-6 s).
  The total overlap is recomputed exactly over all pairs once per iteration (no drift).
* **Construction.** First a *chain*: K − 1 robots serve one node each near the depot (picked
  so that no two of them collide) and the last robot serves all the rest in nearest-neighbour
  order, steering its first nodes away from collisions with the singletons, then 2-opt (with
  conflicts: three variants, the singletons drawn from a different group of mutually
  colliding nodes near the depot each time — under ``sinr`` a different cell — the cheapest
  kept). With no waiting and a loose horizon this is the travel-optimal shape (every extra
  robot costs two depot trips), and it is collision-free by construction, which dense
  conflict graphs (``sinr``) need. If the chain breaks a window (horizon too short for one route), a
  *parallel sweep* is tried for P = 2, 3, … robots: K − P singletons as above, and P robots
  sweeping P angular sectors around the depot (equal node counts), built together in time
  order — the robot whose route ends earliest takes the nearest node of its sector whose
  service interval collides with no node already scheduled for another robot, a farther one
  (a detour: under no waiting the only way to shift a service in time) when the near ones all
  collide, another sector's node when none of its own is free. Each pair is checked when the
  later of its two nodes is scheduled, so the sweep is collision-free unless no node at all is
  free. This is what ``sinr`` at n = 1000 in a 3 600 s horizon needs (5 000 s of service: one
  route cannot fit, and 30 % of all node pairs conflict, 80–90 % between adjacent cells).
  Only if no sweep is feasible is a *spread* construction tried — farthest-point seeds, one
  per robot, then far-first cheapest insertion. The best candidate is kept: feasible first,
  then cheapest in penalised cost.
* **Insertion (recreate).** For a node v every position of every route is considered. The
  positions are sorted by travel delta and evaluated *exactly* in that order: v's start, then
  the cascade of later start times (under waiting the cascade stops where a wait absorbs the
  delay), their window violations and their overlaps before and after. Evaluation stops once
  the travel delta alone, minus the largest reduction of penalties still possible (the current
  total violation and overlap — zero when the current solution is feasible), cannot beat the
  best position found; at most ``max_eval`` cascades per insertion. The bound is kept per
  route and position: the most a cascade from position q can still reduce the penalties is
  the window violation and overlap of the route's nodes from q on (per-node overlaps are
  refreshed, O(#pairs), before each insertion), so a cascade stops as soon as its cost minus
  that bound reaches the best — with 300 conflicts per node (``sinr``, n = 1000) the cascades
  are the whole cost of the search, and this doubled the iteration rate there. There the
  overlaps of a cascade step are also found through a *time index* (the assigned nodes
  sorted by start, and a dense conflict matrix) instead of the node's conflict list when
  fewer nodes are served near any moment than half a node's conflicts: 2.4–3.6× the
  iterations at n = 1000 ``sinr``, the same moves. Positions are skipped
  with a small probability (SISR's *blinks*) and, on half of the iterations, the costs get a
  random *noise* term. Nodes are reinserted in random, far-first or deadline order.
* **Removal (ruin).** String removal around a random seed node (strings of consecutive nodes
  cut from several nearby routes), Shaw removal (nodes close in space *and* in window),
  random removal, removal of (part of) a whole route followed by strings around it, and — for
  MP-CA — removal of nodes currently in a collision with their route successors.
* **Local search.** Changed routes get 2-opt (segment reversal) and 2-opt* (exchange of route
  tails with another route — the move that repairs routes whose ends are swapped, which
  ruin-and-recreate alone cannot do when every route is nearly full in time, as on Solomon
  C2). Moves are screened by travel delta and accepted on the exact penalised cost, so a move
  that creates a collision or breaks a window is refused.
* **Long routes.** Under no waiting with a loose horizon, and with a dense conflict graph,
  the best plans have one robot serving most of the floor, so the quality of that one long
  route (a TSP path) decides the objective; ruin-and-recreate and the short-span 2-opt
  above left it 2–3 % above a closed LKH tour of its nodes (n = 200 ``sinr``; with the moves
  below its collision-free part is within 0.16 % of LKH's fixed-ends path).
  Every changed route therefore also gets a few moves of an *intra-route local search*
  over the nearest-neighbour lists — or-opt (a string of 1–3 nodes moved next to a
  neighbour of one of its ends, either orientation) and 2-opt that makes two neighbours
  adjacent, O(m·G) per pass instead of O(m²), screened by travel delta and accepted on the
  exact penalised cost (nodes served after every other robot's last service skip the
  overlap check) — and with probability ``kick`` an iteration is a *double-bridge kick*
  on a long route followed by that local search (iterated local search), accepted or
  refused by the same annealing test. The construction's chain is brought to a local
  optimum of the same local search.
* **Every robot serves a node** (paper p1): a ruin that empties a route hands it the removed
  node that gains most from being alone (its alone cost minus its best insertion elsewhere)
  before the others are reinserted.
* **Penalties** α, β adapt: they grow while the current solution breaks windows / collides
  and shrink (to ``alpha_min`` / 0.5) while it does not. The incumbent is the best *feasible*
  solution (no violation, no overlap, every robot used); the returned plan is rebuilt with
  :meth:`Plan.from_routes` and checked with :func:`validate` before it is reported.
* **Anytime and deterministic.** All randomness comes from ``numpy.random.default_rng(seed)``
  (the compiled kernels' generator is seeded from it); with ``iterations`` (and no
  ``time_limit``) the same seed gives the same plan. With a ``time_limit`` the search stops
  at the limit and returns the best plan found; the annealing temperature follows the
  fraction of the budget used.

Speed: the inner loops (route timing, insertion evaluation, overlaps, 2-opt, 2-opt*) are
compiled with numba (``cache=True``; the first call in a fresh environment compiles for
about 7 s, outside the ``time_limit``). Profiling the first, pure-numpy version showed the
time going to per-call overhead of many small array operations (≈1 ms per iteration at
n = 30); numba gave ~10× more iterations at n = 30 and made exact insertion affordable.
Memory is O(n²) only through the instance's own travel matrix.

Objectives: ``travel_time`` (paper), ``makespan`` and ``weighted`` (``a·travel + b·makespan``
with ``weights=(a, b)``). After the search (outside ``time_limit``, inside ``runtime``:
``stats["bound_s"]``) a valid lower bound is computed: the assignment relaxation of
:mod:`beamroute.solvers.bounds`, ~40 ms at n = 1000, ``None`` above n = 3000; with
``bound_time > 0`` also CP-SAT's routing relaxation for that many seconds. The status is
``optimal`` when that bound meets the plan (gap ≤ ``OPTIMAL_GAP``), else ``feasible``.

Choices where the issue/SPEC is silent: the default budget when neither ``iterations`` nor
``time_limit`` is given is :data:`DEFAULT_ITERATIONS` iterations; with ``allow_wait`` the
heuristic always starts service at the earliest feasible moment (it does not wait *on purpose*
to dodge a collision; collisions are avoided by the choice and order of routes).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..._version import __version__
from ...instance import Instance, generate
from ...objective import Objective
from ...plan import Plan, validate
from .bound import BoundStats, heuristic_bound
from ..options import SolveOptions
from ..result import OPTIMAL_GAP, EngineStats, Result, Termination, map_status, relative_gap
from .params import DEFAULT_ITERATIONS, LNSParams

__all__ = ["LNSStats", "solve_lns"]
#: Longest segment (nodes) a 2-opt move reverses during the search (the construction's
#: 2-opt of the long chain has no limit): keeps a pass O(m) on very long routes.
_TWO_OPT_SPAN = 150
#: Overlaps / violations below this many seconds count as none (validator tolerance: 1e-6).
_EPS = 1e-7
#: Work cap (≈ elementary operations) of one :meth:`_Search.route_ls` call in the search.
_LS_WORK = 2e6
#: Moves / exact evaluations of the route local search on each changed route per iteration.
_LS_MOVES, _LS_EVALS = 5, 50
#: Window (positions) of a double-bridge kick.
_KICK_SPAN = 50
#: Chain constructions tried under conflicts (singletons from different groups near the depot).
_CHAIN_VARIANTS = 3
#: The insertions' time index (:meth:`_Search._time_index`) exists from this mean number of
#: conflicts per node on, and up to this many nodes (its dense conflict matrix is n² bytes).
_TIME_INDEX_MIN_DEGREE, _TIME_INDEX_MAX_N = 16.0, 8000
_NO_MATRIX = np.zeros((1, 1), dtype=np.bool_)  # the kernels' argument when there is no time index


# ---------------------------------------------------------------- compiled kernels
@njit(cache=True)
def _seed_kernels(seed):
    np.random.seed(seed)


@njit(cache=True)
def _viol(t, e_u, l_u, wait):
    """Window violation (s) of a start at ``t``: late, and under no-wait also early."""
    v = 0.0
    x = t - l_u
    if x > _EPS:
        v += x
    if not wait:
        y = e_u - t
        if y > _EPS:
            v += y
    return v


@njit(cache=True)
def _late(t, lim):
    x = t - lim
    return x if x > _EPS else 0.0


@njit(cache=True)
def _overlap(s1, w1, s2, w2):
    """Overlap (s) of the service intervals ``[s1, s1 + w1)`` and ``[s2, s2 + w2)`` if it
    exceeds :data:`_EPS`, else 0."""
    ov = min(s1 + w1, s2 + w2) - max(s1, s2)
    return ov if ov > _EPS else 0.0


@njit(cache=True)
def _node_cross(u, su, k, tstart, rob, w, cptr, cidx):
    """Overlap (s) of node ``u`` served at ``su`` by robot ``k`` with conflicting nodes of other robots."""
    tot = 0.0
    for q in range(cptr[u], cptr[u + 1]):
        j = cidx[q]
        rj = rob[j]
        if rj >= 0 and rj != k:
            tot += _overlap(su, w[u], tstart[j], w[j])
    return tot


@njit(cache=True)
def _node_cross_t(u, su, k, tstart, rob, w, ts, tn, nts, wmax, cm):
    """:func:`_node_cross` through a time index: ``tn[:nts]`` are the assigned nodes sorted by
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
            tot += _overlap(su, w[u], ts[x], w[j])
    return tot


@njit(cache=True)
def _cross(u, su, k, tstart, rob, w, cptr, cidx, use_idx, ts, tn, nts, wmax, cm):
    """:func:`_node_cross_t` with the time index (``use_idx``), else :func:`_node_cross`."""
    if use_idx:
        return _node_cross_t(u, su, k, tstart, rob, w, ts, tn, nts, wmax, cm)
    return _node_cross(u, su, k, tstart, rob, w, cptr, cidx)


@njit(cache=True)
def _eval_route(nodes, m, T, w, e, l, e0, l0, wait, end, s_out):
    """Time ``nodes[:m]``; write starts to ``s_out``; return (return time, travel, violation)."""
    t = e0
    prev = 0
    travel = 0.0
    tw = 0.0
    for q in range(m):
        u = nodes[q]
        t = t + w[prev] + T[prev, u]
        if wait and t < e[u]:
            t = e[u]
        tw += _viol(t, e[u], l[u], wait)
        travel += T[prev, u]
        s_out[q] = t
        prev = u
    ret = t + w[prev] + T[prev, end]
    travel += T[prev, end]
    tw += _late(ret, l0)
    return ret, travel, tw


@njit(cache=True)
def _apply_route(k, R, rlen, T, w, e, l, e0, l0, wait, end, tstart, rob, pos, rtravel, rtw, rret, buf):
    """Re-time route ``k`` and write its nodes' start, robot and position."""
    m = rlen[k]
    if m == 0:
        rtravel[k] = 0.0
        rtw[k] = 0.0
        rret[k] = e0
        return
    ret, travel, tw = _eval_route(R[k], m, T, w, e, l, e0, l0, wait, end, buf)
    for q in range(m):
        u = R[k, q]
        tstart[u] = buf[q]
        rob[u] = k
        pos[u] = q
    rtravel[k] = travel
    rtw[k] = tw
    rret[k] = ret


@njit(cache=True)
def _route_cross(k, R, rlen, s, tstart, rob, w, cptr, cidx):
    tot = 0.0
    for q in range(rlen[k]):
        tot += _node_cross(R[k, q], s[q], k, tstart, rob, w, cptr, cidx)
    return tot


@njit(cache=True)
def _pair_overlap(i, j, tstart, rob, w):
    """Overlap (s) of the service intervals of i and j if two different robots serve them
    and it exceeds :data:`_EPS`, else 0."""
    ri = rob[i]
    rj = rob[j]
    if ri < 0 or rj < 0 or ri == rj:
        return 0.0
    return _overlap(tstart[i], w[i], tstart[j], w[j])


@njit(cache=True)
def _total_overlap(pi, pj, tstart, rob, w):
    """Exact total overlap (s) over all conflict pairs served by two different robots, and the count."""
    tot = 0.0
    cnt = 0
    for q in range(len(pi)):
        i = pi[q]
        j = pj[q]
        ov = _pair_overlap(i, j, tstart, rob, w)
        if ov > 0.0:
            tot += ov
            cnt += 1
    return tot, cnt


@njit(cache=True)
def _node_overlaps(pi, pj, tstart, rob, w, ovn):
    """``ovn[u]``: summed overlap (s) of node u with conflicting nodes of other robots."""
    ovn[:] = 0.0
    for q in range(len(pi)):
        i = pi[q]
        j = pj[q]
        ov = _pair_overlap(i, j, tstart, rob, w)
        if ov > 0.0:
            ovn[i] += ov
            ovn[j] += ov


@njit(cache=True)
def _colliding(pi, pj, tstart, rob, w, out):
    c = 0
    for q in range(len(pi)):
        i = pi[q]
        j = pj[q]
        ov = _pair_overlap(i, j, tstart, rob, w)
        if ov > 0.0:
            out[c] = q
            c += 1
    return c


@njit(cache=True)
def _best_insert(v, R, rlen, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx, has_conf,
                 a, b, alpha, beta, mk_now, rret, reduc, dtr, ck, cp, blink, noise, max_eval, skip_k, ovn, sfx,
                 use_idx, ts, tn, nts, wmax, cm):
    """Cheapest position of ``v`` in penalised cost: (route, position, cost, Δviolation, Δoverlap).

    Each position is skipped with probability ``blink`` (SISR's blinks), except that the
    first position evaluated never is; ``noise`` adds a uniform [0, noise) term to the cost of
    each position (Ropke–Pisinger noise). Both leave the pruning valid (noise is non-negative).
    At most ``max_eval`` positions get the full cascade evaluation (in travel-delta order):
    exact when the solution is feasible (pruning stops far earlier), a cap on the work when
    it is not and the pruning bound is loose.

    ``ovn[u]`` is node u's current overlap (:func:`_node_overlaps`); ``sfx[k, q]`` gets the
    most a cascade from position q of route k can reduce the penalties (the suffix's window
    violation and overlap, and a late return), which prunes positions and cuts cascades short:
    once the cost, minus that bound, reaches the best found, the position cannot win.

    With ``use_idx`` the overlaps go through the time index ``ts``/``tn`` (:func:`_node_cross_t`)
    instead of the conflict lists; the values are the same."""
    K = R.shape[0]
    c = 0
    for k in range(K):
        if k == skip_k:
            continue
        m = rlen[k]
        acc = alpha * _late(rret[k], l0) if m > 0 else 0.0
        sfx[k, m] = acc
        for q in range(m - 1, -1, -1):
            u = R[k, q]
            acc += alpha * _viol(tstart[u], e[u], l[u], wait) + beta * ovn[u]
            sfx[k, q] = acc
        prev = 0
        for p in range(m + 1):
            nxt = R[k, p] if p < m else end
            dtr[c] = T[prev, v] + T[v, nxt] - T[prev, nxt]
            ck[c] = k
            cp[c] = p
            c += 1
            prev = nxt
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
        if p > 0:
            prev = R[k, p - 1]
            t = tstart[prev]
        else:
            prev = 0
            t = e0
        t = t + w[prev] + T[prev, v]
        if wait and t < e[v]:
            t = e[v]
        dtw = _viol(t, e[v], l[v], wait)
        dov = 0.0
        if has_conf:
            dov += _cross(v, t, k, tstart, rob, w, cptr, cidx, use_idx, ts, tn, nts, wmax, cm)
        cost = base + alpha * dtw + beta * dov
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
            if t == old:
                absorbed = True
                break
            d1 = _viol(t, e[u], l[u], wait) - _viol(old, e[u], l[u], wait)
            dtw += d1
            cost += alpha * d1
            if has_conf:
                d2 = _cross(u, t, k, tstart, rob, w, cptr, cidx, use_idx, ts, tn, nts, wmax, cm) - ovn[u]
                dov += d2
                cost += beta * d2
            pu = u
            if cost - sfx[k, q + 1] - 1e-9 >= best:  # the rest of the cascade cannot win
                break
        if cost - sfx[k, m] - 1e-9 >= best:
            continue
        if not absorbed:
            ret = t + w[pu] + T[pu, end]
            old_ret = rret[k] if m > 0 else e0
            d1 = _late(ret, l0) - _late(old_ret, l0)
            dtw += d1
            cost += alpha * d1
            if b > 0.0 and ret > mk_now:
                cost += b * (ret - mk_now)
        if cost < best:
            best = cost
            bk, bp = k, p
            btw, bov = dtw, dov
    return bk, bp, best, btw, bov


@njit(cache=True)
def _two_opt(k, R, rlen, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx, has_conf,
             a, b, alpha, beta, mk_others, rtravel, rtw, rret, tries, span, buf, buf2, tmp):
    """Best-of-``tries`` improving segment reversal of route ``k``; apply it; return True if one was."""
    m = rlen[k]
    if m < 3:
        return False
    # keep the ``tries`` most negative travel deltas (sorted), no big allocation
    cand_d = np.zeros(tries)
    cand_p = np.zeros(tries, dtype=np.int64)
    cand_q = np.zeros(tries, dtype=np.int64)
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
    if ncand == 0:
        return False
    # current cost of the route
    cur = a * rtravel[k] + alpha * rtw[k]
    if has_conf:
        for q in range(m):
            buf[q] = tstart[R[k, q]]
        cur += beta * _route_cross(k, R, rlen, buf, tstart, rob, w, cptr, cidx)
    if b > 0.0:
        cur += b * max(mk_others, rret[k])
    best = cur - 1e-9
    bi = -1
    for i in range(ncand):
        p, q = cand_p[i], cand_q[i]
        for x in range(m):
            tmp[x] = R[k, x]
        for x in range(p, q):
            tmp[x] = R[k, p + q - 1 - x]
        ret, travel, tw = _eval_route(tmp, m, T, w, e, l, e0, l0, wait, end, buf2)
        cost = a * travel + alpha * tw
        if b > 0.0:
            cost += b * max(mk_others, ret)
        if cost >= best:
            continue
        if has_conf:
            ov = 0.0
            for x in range(m):
                ov += _node_cross(tmp[x], buf2[x], k, tstart, rob, w, cptr, cidx)
            cost += beta * ov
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


@njit(cache=True)
def _two_opt_star(k1, k2, R, rlen, T, w, e, l, e0, l0, wait, end, a, b, alpha, mk_others,
                  rtravel, rtw, rret, tries, buf, t1, t2):
    """Best-of-``tries`` tail exchange (2-opt*) between routes ``k1`` and ``k2`` by travel,
    violation and makespan (conflicts are checked by the caller). Returns (p1, p2) or (-1, -1)."""
    m1, m2 = rlen[k1], rlen[k2]
    size = (m1 + 1) * (m2 + 1)
    cand_d = np.empty(size)
    cand_p = np.empty(size, dtype=np.int64)
    cand_q = np.empty(size, dtype=np.int64)
    nc = 0
    for p1 in range(m1 + 1):
        a1 = 0 if p1 == 0 else R[k1, p1 - 1]
        b1 = end if p1 == m1 else R[k1, p1]
        for p2 in range(m2 + 1):
            if p1 + m2 - p2 < 1 or p2 + m1 - p1 < 1:
                continue
            if (p1 == 0 and p2 == 0) or (p1 == m1 and p2 == m2):
                continue
            a2 = 0 if p2 == 0 else R[k2, p2 - 1]
            b2 = end if p2 == m2 else R[k2, p2]
            d = T[a1, b2] + T[a2, b1] - T[a1, b1] - T[a2, b2]
            if d < -1e-9 or (alpha > 0.0 and rtw[k1] + rtw[k2] > 0.0):
                cand_d[nc] = d
                cand_p[nc] = p1
                cand_q[nc] = p2
                nc += 1
    if nc == 0:
        return -1, -1
    order = np.argsort(cand_d[:nc])
    cur = a * (rtravel[k1] + rtravel[k2]) + alpha * (rtw[k1] + rtw[k2])
    if b > 0.0:
        cur += b * max(mk_others, rret[k1], rret[k2])
    best = cur - 1e-9
    bp, bq = -1, -1
    for idx in range(min(tries, nc)):
        i = order[idx]
        p1, p2 = cand_p[i], cand_q[i]
        n1 = 0
        for x in range(p1):
            t1[n1] = R[k1, x]
            n1 += 1
        for x in range(p2, m2):
            t1[n1] = R[k2, x]
            n1 += 1
        n2 = 0
        for x in range(p2):
            t2[n2] = R[k2, x]
            n2 += 1
        for x in range(p1, m1):
            t2[n2] = R[k1, x]
            n2 += 1
        ret1, tr1, tw1 = _eval_route(t1, n1, T, w, e, l, e0, l0, wait, end, buf)
        ret2, tr2, tw2 = _eval_route(t2, n2, T, w, e, l, e0, l0, wait, end, buf)
        cost = a * (tr1 + tr2) + alpha * (tw1 + tw2)
        if b > 0.0:
            cost += b * max(mk_others, ret1, ret2)
        if cost < best:
            best = cost
            bp, bq = p1, p2
    return bp, bq


@njit(cache=True)
def _route_cost(seq, m, k, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx, has_conf,
                a, b, alpha, beta, mk_others, busy_until, buf):
    """Penalised cost of route ``k`` if it were ``seq[:m]``: ``a·travel + α·violation +
    β·overlap + b·max(makespan of the others, return)``. Nodes served after ``busy_until``
    (the end of the last service of any other robot) cannot overlap and are not checked."""
    ret, travel, tw = _eval_route(seq, m, T, w, e, l, e0, l0, wait, end, buf)
    cost = a * travel + alpha * tw
    if b > 0.0:
        cost += b * max(mk_others, ret)
    if has_conf:
        ov = 0.0
        for x in range(m):
            if buf[x] >= busy_until:
                break  # starts never decrease along a route
            ov += _node_cross(seq[x], buf[x], k, tstart, rob, w, cptr, cidx)
        cost += beta * ov
    return cost


@njit(cache=True)
def _route_ls(k, R, rlen, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx, has_conf,
              a, b, alpha, beta, mk_others, busy_until, neigh, ilo, ihi, max_moves, max_evals, loc, buf, tmp):
    """Local search inside route ``k`` to a local optimum (or ``max_moves`` applied moves /
    ``max_evals`` exact evaluations): or-opt (a string of 1–3 nodes moved next to a
    neighbour of one of its ends, either orientation) and 2-opt (segment reversal) that
    makes two neighbours adjacent, both over the ``neigh`` lists, so a pass is O(m·G) and
    not O(m²) — the moves a long route (one robot serving most of the floor) needs and
    that ruin-and-recreate alone does too slowly. First improvement: a move whose travel
    delta is negative is evaluated exactly (timing, windows, overlaps with the other
    robots, :func:`_route_cost`) and applied if the penalised cost drops. Only strings
    starting, and 2-opt moves anchored, at positions ``ilo ≤ i < ihi`` are tried (a kick
    needs repairing only where it cut). Returns the number of moves applied; ``R[k]``
    holds the new order (the caller re-times it)."""
    m = rlen[k]
    if m < 3:
        return 0
    G = neigh.shape[1]
    for x in range(m):
        loc[R[k, x]] = x
    cur = _route_cost(R[k], m, k, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx, has_conf,
                      a, b, alpha, beta, mk_others, busy_until, buf)
    moves = 0
    evals = 0
    improved = True
    while improved and moves < max_moves and evals < max_evals:
        improved = False
        for i in range(max(ilo, 0), min(ihi, m)):
            if moves >= max_moves or evals >= max_evals:
                break
            # ---- or-opt: the string R[i:i+L] next to a neighbour of its ends
            for L in range(1, 4):
                if i + L > m or m - L < 1:
                    break
                s0 = R[k, i]
                sL = R[k, i + L - 1]
                pr = 0 if i == 0 else R[k, i - 1]
                nx = end if i + L == m else R[k, i + L]
                gain = T[pr, s0] + T[sL, nx] - T[pr, nx]
                if gain <= 1e-9:
                    continue
                done = False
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
                            # build the candidate order
                            q = 0
                            for z in range(m - L + 1):
                                if z == j:
                                    for y in range(L):
                                        tmp[q] = R[k, i + (L - 1 - y if rev else y)]
                                        q += 1
                                if z < m - L:
                                    tmp[q] = R[k, z if z < i else z + L]
                                    q += 1
                            evals += 1
                            cost = _route_cost(tmp, m, k, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx,
                                               has_conf, a, b, alpha, beta, mk_others, busy_until, buf)
                            if cost < cur - 1e-9:
                                for z in range(m):
                                    R[k, z] = tmp[z]
                                    loc[tmp[z]] = z
                                cur = cost
                                moves += 1
                                improved = True
                                done = True
                                break
                        if done or evals >= max_evals:
                            break
                    if done or evals >= max_evals:
                        break
                if done:
                    break
            # ---- 2-opt: make i and a neighbour c adjacent by reversing the segment between
            t1 = R[k, i]
            for g in range(G):
                if moves >= max_moves or evals >= max_evals:
                    break
                c = neigh[t1, g]
                if rob[c] != k:
                    continue
                q = loc[c]
                i1 = loc[t1]
                if q > i1 + 1:  # reverse [i1+1, q]: new edges t1–c and succ(t1)–succ(c)
                    lo, hi = i1 + 1, q
                    p_ = t1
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
                for z in range(m):
                    tmp[z] = R[k, z]
                for z in range(lo, hi + 1):
                    tmp[z] = R[k, lo + hi - z]
                evals += 1
                cost = _route_cost(tmp, m, k, T, w, e, l, e0, l0, wait, end, tstart, rob, cptr, cidx,
                                   has_conf, a, b, alpha, beta, mk_others, busy_until, buf)
                if cost < cur - 1e-9:
                    for z in range(lo, hi + 1):
                        R[k, z] = tmp[z]
                        loc[tmp[z]] = z
                    cur = cost
                    moves += 1
                    improved = True
    return moves


# ---------------------------------------------------------------- the search
class _Search:
    def __init__(self, inst: Instance, scheme: str, objective: str, weights, rng: np.random.Generator):
        self.rng = rng
        n, K = inst.n, inst.robots
        self.n, self.K, self.end = n, K, n + 1
        self.T = np.ascontiguousarray(inst.travel, dtype=np.float64)
        self.xy = np.vstack([inst.depot_xy, inst.xy, inst.depot_xy]).astype(np.float64)
        self.w = np.ascontiguousarray(inst.all_service, dtype=np.float64)
        win = inst.all_windows
        self.e = np.ascontiguousarray(win[:, 0], dtype=np.float64)
        self.l = np.ascontiguousarray(win[:, 1], dtype=np.float64)
        self.e0, self.l0 = float(inst.depot_window[0]), float(inst.depot_window[1])
        self.wait = bool(inst.allow_wait)
        self.obj_name = objective
        if objective == "travel_time":
            self.a, self.b = 1.0, 0.0
        elif objective == "makespan":
            self.a, self.b = 1e-3, 1.0  # a small travel weight breaks ties between equal makespans
        else:
            self.a, self.b = float(weights[0]), float(weights[1])
            if self.a < 0 or self.b < 0 or self.a + self.b <= 0:
                raise ValueError(f"heuristic: weights must be non-negative and not both zero, got {weights!r}")
        pairs = np.asarray(inst.conflicts, dtype=np.int64).reshape(-1, 2) if scheme == "ca" else np.zeros((0, 2), np.int64)
        self.pi = np.ascontiguousarray(pairs[:, 0])
        self.pj = np.ascontiguousarray(pairs[:, 1])
        self.has_conf = len(pairs) > 0
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.argsort(src, kind="stable")
        self.cidx = np.ascontiguousarray(dst[order])
        self.cptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n + 2))]).astype(np.int64)
        # nearest visit-node neighbours (for string removal)
        G = min(30, n - 1)
        self.neigh = np.zeros((n + 2, max(G, 0)), dtype=np.int64)
        for lo in range(0, n if G > 0 else 0, 512):  # in row blocks: memory O(512 n)
            hi = min(n, lo + 512)
            D = self.T[1 + lo:1 + hi, 1:n + 1].copy()
            D[np.arange(hi - lo), np.arange(lo, hi)] = np.inf
            self.neigh[1 + lo:1 + hi] = np.argsort(D, axis=1, kind="stable")[:, :G] + 1
        # state
        self.R = np.zeros((K, n + 1), dtype=np.int64)
        self.rlen = np.zeros(K, dtype=np.int64)
        self.tstart = np.full(n + 2, np.nan)
        self.tstart[0] = self.e0
        self.rob = np.full(n + 2, -1, dtype=np.int64)
        self.pos = np.zeros(n + 2, dtype=np.int64)
        self.rtravel = np.zeros(K)
        self.rtw = np.zeros(K)
        self.rret = np.full(K, self.e0)
        self.alpha = 10.0  # window-violation penalty per second
        self.beta = 2.0  # overlap penalty per second
        self.ov = 0.0  # running total overlap (resynchronised every iteration)
        # work buffers
        self.buf = np.zeros(n + 2)
        self.buf2 = np.zeros(n + 2)
        self.tmp = np.zeros(n + 2, dtype=np.int64)
        self.tmp2 = np.zeros(n + 2, dtype=np.int64)
        self.dtr = np.zeros(n + K + 2)
        self.ck = np.zeros(n + K + 2, dtype=np.int64)
        self.cp = np.zeros(n + K + 2, dtype=np.int64)
        self.coll = np.zeros(max(len(pairs), 1), dtype=np.int64)
        # time index for the insertions' overlap checks (_time_index): a dense conflict matrix
        # (n² bytes, an eighth of the travel matrix) when a node has many conflicts
        self.degree = 2.0 * len(pairs) / max(n, 1)
        self.wmax = float(self.w[1:n + 1].max()) if n else 0.0
        self.wmean = float(self.w[1:n + 1].mean()) if n else 0.0
        self.cm = None
        if self.has_conf and self.degree >= _TIME_INDEX_MIN_DEGREE and n <= _TIME_INDEX_MAX_N:
            self.cm = np.zeros((n + 2, n + 2), dtype=np.bool_)
            self.cm[self.pi, self.pj] = True
            self.cm[self.pj, self.pi] = True
        self.ts = np.zeros(n + 2)
        self.tn = np.zeros(n + 2, dtype=np.int64)
        self.ovn = np.zeros(n + 2)  # per-node overlap, refreshed before each insertion
        self.sfx = np.zeros((K, n + 2))  # suffix penalty bounds (see _best_insert)
        self.loc = np.zeros(n + 2, dtype=np.int64)  # positions inside one route (_route_ls)
        self.touched: set[int] = set()
        self.blink = 0.0
        self.noise = 0.0
        self.max_eval = 64
        self.deadline = math.inf  # construction: give up the slow candidates after this
        self.stop_at = math.inf  # search: the time limit (the last iteration ends cheaply)
        # relatedness scale for Shaw removal: distance and window differences
        self.tmax = max(float(self.T.max()), 1e-9)
        self.wscale = max(float(np.ptp(self.e[1:n + 1])), float(np.ptp(self.l[1:n + 1])), 1e-9)

    # ------------------------------------------------------------ helpers
    def route(self, k: int) -> list[int]:
        return self.R[k, :self.rlen[k]].tolist()

    def set_route(self, k: int, nodes: list[int]) -> None:
        m = len(nodes)
        self.R[k, :m] = nodes
        self.rlen[k] = m
        self.apply(k)

    def apply(self, k: int) -> None:
        _apply_route(k, self.R, self.rlen, self.T, self.w, self.e, self.l, self.e0, self.l0, self.wait, self.end,
                     self.tstart, self.rob, self.pos, self.rtravel, self.rtw, self.rret, self.buf)

    def unassign(self, nodes) -> None:
        nodes = np.asarray(nodes, dtype=np.int64)
        self.rob[nodes] = -1
        self.tstart[nodes] = np.nan

    def makespan(self, exclude: int = -1) -> float:
        used = self.rlen > 0
        if exclude >= 0:
            used[exclude] = False
        return float(self.rret[used].max()) if used.any() else self.e0

    def total_overlap(self) -> float:
        if not self.has_conf:
            return 0.0
        return _total_overlap(self.pi, self.pj, self.tstart, self.rob, self.w)[0]

    def components(self) -> tuple[float, float, float, float]:
        self.ov = self.total_overlap()
        return float(self.rtravel.sum()), self.makespan(), float(self.rtw.sum()), self.ov

    def penalised(self, comp) -> float:
        travel, mk, tw, ov = comp
        return self.a * travel + self.b * mk + self.alpha * tw + self.beta * ov

    def objective(self, comp) -> float:
        travel, mk, _, _ = comp
        if self.obj_name == "makespan":
            return mk
        return self.a * travel + self.b * mk

    def feasible(self, comp) -> bool:
        return (comp[2] == 0.0 and comp[3] == 0.0 and bool((self.rlen > 0).all())
                and int(self.rlen.sum()) == self.n)

    def snapshot(self) -> list[list[int]]:
        return [self.route(k) for k in range(self.K)]

    # ------------------------------------------------------------ moves
    def best_insert(self, v: int, skip_k: int = -1):
        reduc = self.alpha * float(self.rtw.sum()) + self.beta * self.ov + 1e-9
        mk = self.makespan() if self.b > 0 else 0.0
        if self.has_conf:
            _node_overlaps(self.pi, self.pj, self.tstart, self.rob, self.w, self.ovn)
        use_idx, nts = self._time_index()
        return _best_insert(
            v, self.R, self.rlen, self.T, self.w, self.e, self.l, self.e0, self.l0, self.wait, self.end,
            self.tstart, self.rob, self.cptr, self.cidx, self.has_conf, self.a, self.b, self.alpha, self.beta,
            mk, self.rret, reduc, self.dtr, self.ck, self.cp, self.blink, self.noise, self.max_eval, skip_k,
            self.ovn, self.sfx, use_idx, self.ts, self.tn, nts, self.wmax,
            self.cm if self.cm is not None else _NO_MATRIX)

    def _time_index(self) -> tuple[bool, int]:
        """Sort the assigned nodes by start time into ``self.ts`` / ``self.tn`` when that makes
        the insertions' overlap checks cheaper than the conflict lists: when fewer nodes are
        expected within a service time of any moment (assigned nodes × (w_max + w_mean) / span
        of the starts) than half a node's mean number of conflicts. Returns (use it, count)."""
        if self.cm is None:
            return False, 0
        idx = np.flatnonzero(self.rob[1:self.n + 1] >= 0) + 1
        nts = len(idx)
        if nts < 2:
            return False, nts
        starts = self.tstart[idx]
        span = float(starts.max() - starts.min()) + self.wmax
        if nts * (self.wmax + self.wmean) / span >= 0.5 * self.degree:
            return False, nts
        order = np.argsort(starts, kind="stable")
        self.tn[:nts] = idx[order]
        self.ts[:nts] = starts[order]
        return True, nts

    def insert(self, v: int) -> int:
        k, p, _, _, dov = self.best_insert(v)
        m = int(self.rlen[k])
        self.R[k, p + 1:m + 1] = self.R[k, p:m].copy()
        self.R[k, p] = v
        self.rlen[k] = m + 1
        self.apply(k)
        self.ov = max(0.0, self.ov + dov)
        return int(k)

    def two_opt(self, k: int, max_moves: int = 3, tries: int = 8, span: int = _TWO_OPT_SPAN) -> None:
        for _ in range(max_moves):
            mk_others = self.makespan(exclude=k) if self.b > 0 else 0.0
            done = _two_opt(k, self.R, self.rlen, self.T, self.w, self.e, self.l, self.e0, self.l0, self.wait,
                            self.end, self.tstart, self.rob, self.cptr, self.cidx, self.has_conf, self.a, self.b,
                            self.alpha, self.beta, mk_others, self.rtravel, self.rtw, self.rret, tries,
                            span, self.buf, self.buf2, self.tmp)
            if not done:
                return
            self.apply(k)

    def route_ls(self, k: int, max_moves: int, max_evals: int, lo: int = 0, hi: int | None = None,
                 work: float = _LS_WORK) -> int:
        """Or-opt and neighbour-list 2-opt inside route ``k`` (:func:`_route_ls`); re-times it.
        The exact evaluations are also capped so that their estimated work (route length plus
        the conflict lists of the nodes served while another robot is busy, per evaluation)
        stays within ``work`` operations."""
        m = int(self.rlen[k])
        if m < 3:
            return 0
        mk_others = self.makespan(exclude=k) if self.b > 0 else 0.0
        busy_until = -np.inf
        per_eval = m
        if self.has_conf:
            others = (self.rob >= 0) & (self.rob != k)
            if others.any():
                busy_until = float((self.tstart[others] + self.w[others]).max())
                mine = self.R[k, :m]
                hot = mine[self.tstart[mine] < busy_until]
                per_eval += int((self.cptr[hot + 1] - self.cptr[hot]).sum())
        max_evals = max(1, min(max_evals, int(work / per_eval)))
        moves = _route_ls(k, self.R, self.rlen, self.T, self.w, self.e, self.l, self.e0, self.l0, self.wait,
                          self.end, self.tstart, self.rob, self.cptr, self.cidx, self.has_conf, self.a, self.b,
                          self.alpha, self.beta, mk_others, busy_until, self.neigh, lo,
                          int(self.rlen[k]) if hi is None else hi, max_moves, max_evals,
                          self.loc, self.buf, self.tmp)
        if moves:
            self.apply(k)
        return int(moves)

    def bridge(self) -> bool:
        """Double-bridge kick (iterated local search, Martin–Otto–Felten) on a route of ≥ 8
        nodes, picked with probability proportional to its length: segments B and C of
        A·B·C·D are swapped inside a window of :data:`_KICK_SPAN` positions, a change no
        2-opt or or-opt move makes in one step, then :meth:`route_ls` repairs the region
        around the window. Returns False if no route has 8 nodes."""
        long_k = np.flatnonzero(self.rlen >= 8)
        if len(long_k) == 0:
            return False
        k = int(long_k[self.rng.choice(len(long_k), p=self.rlen[long_k] / self.rlen[long_k].sum())])
        r = self.route(k)
        m = len(r)
        span = min(m, _KICK_SPAN)
        lo = int(self.rng.integers(0, m - span + 1))
        p1, p2, p3 = sorted((lo + self.rng.choice(span - 1, size=3, replace=False) + 1).tolist())
        self.touched.add(k)
        self.set_route(k, r[:p1] + r[p2:p3] + r[p1:p2] + r[p3:])
        self.route_ls(k, 4 * span, 40 * span, lo - span, lo + 2 * span)
        return True  # self.ov is resynchronised by the caller's components(), as after 2-opt

    def two_opt_star(self, k1: int, k2: int, tries: int = 12) -> bool:
        """Apply the best improving tail exchange between routes ``k1`` and ``k2`` (exact re-check)."""
        if k1 == k2 or self.rlen[k1] == 0 or self.rlen[k2] == 0:
            return False
        mk_others = 0.0
        if self.b > 0:
            used = self.rlen > 0
            used[[k1, k2]] = False
            mk_others = float(self.rret[used].max()) if used.any() else self.e0
        p1, p2 = _two_opt_star(k1, k2, self.R, self.rlen, self.T, self.w, self.e, self.l, self.e0, self.l0,
                               self.wait, self.end, self.a, self.b, self.alpha, mk_others, self.rtravel, self.rtw,
                               self.rret, tries, self.buf, self.tmp, self.tmp2)
        if p1 < 0:
            return False
        r1, r2 = self.route(k1), self.route(k2)
        before = self.penalised(self.components()) if self.has_conf else 0.0
        self.set_route(k1, r1[:p1] + r2[p2:])
        self.set_route(k2, r2[:p2] + r1[p1:])
        if self.has_conf and self.penalised(self.components()) >= before - 1e-9:
            self.unassign(self.R[k1, :self.rlen[k1]])
            self.unassign(self.R[k2, :self.rlen[k2]])
            self.set_route(k1, r1)
            self.set_route(k2, r2)
            self.ov = self.total_overlap()
            return False
        self.touched.update((k1, k2))
        return True

    def ruin(self, q: int) -> list[int]:
        rng = self.rng
        ncoll = _colliding(self.pi, self.pj, self.tstart, self.rob, self.w, self.coll) if self.has_conf else 0
        ops = ["string", "related", "random", "route"]
        probs = [0.45, 0.25, 0.2, 0.1]
        if ncoll:
            ops.append("conflict")
            probs = [0.3, 0.15, 0.05, 0.1, 0.4]
        op = ops[int(rng.choice(len(ops), p=probs))]
        removed: list[int] = []
        new_routes: dict[int, list[int]] = {}
        lmax = int(max(1, min(10, round(self.n / self.K))))

        def strings(c: int) -> None:
            for u in [c, *self.neigh[c].tolist()]:
                if len(removed) >= q:
                    break
                k = int(self.rob[u])
                if k < 0 or k in new_routes:
                    continue
                r = self.route(k)
                ell = int(rng.integers(1, min(lmax, len(r)) + 1))
                start = int(self.pos[u]) - int(rng.integers(0, ell))
                start = min(max(start, 0), len(r) - ell)
                removed.extend(r[start:start + ell])
                new_routes[k] = r[:start] + r[start + ell:]

        if op == "string":
            strings(int(rng.integers(1, self.n + 1)))
        elif op == "route":
            # (part of) a whole route, then strings of the routes around it
            k = int(rng.integers(0, self.K))
            r = self.route(k)
            cut = min(len(r), max(q, 1))
            start = int(rng.integers(0, len(r) - cut + 1))
            removed.extend(r[start:start + cut])
            new_routes[k] = r[:start] + r[start + cut:]
            strings(int(removed[0]))
        else:
            if op == "random":
                picks = (rng.choice(self.n, size=min(q, self.n), replace=False) + 1).tolist()
            elif op == "related":
                # Shaw removal: nodes close in space and in window to a random seed
                c = int(rng.integers(1, self.n + 1))
                idx = np.arange(1, self.n + 1)
                rel = (self.T[c, idx] / self.tmax + (np.abs(self.e[idx] - self.e[c])
                       + np.abs(self.l[idx] - self.l[c])) / self.wscale)
                near = idx[np.argsort(rel, kind="stable")[: min(self.n, 2 * q)]]
                picks = rng.choice(near, size=min(q, len(near)), replace=False).tolist()
            else:
                hit = self.coll[:ncoll]
                nodes = np.unique(np.concatenate([self.pi[hit], self.pj[hit]]))
                rng.shuffle(nodes)
                picks = []
                for u in nodes[: max(1, q // 2)].tolist():
                    picks.append(u)
                    if rng.random() < 0.5:
                        k = int(self.rob[u])
                        p = int(self.pos[u])
                        if p + 1 < self.rlen[k]:
                            picks.append(int(self.R[k, p + 1]))
                picks = list(dict.fromkeys(picks))[:q]
            drop = set(picks)
            for u in picks:
                k = int(self.rob[u])
                if k >= 0 and k not in new_routes:
                    new_routes[k] = [x for x in self.route(k) if x not in drop]
            removed = picks
        self.unassign(removed)
        for k, r in new_routes.items():
            self.touched.add(k)
            self.set_route(k, r)
        self.ov = self.total_overlap()
        return removed

    def recreate(self, removed: list[int]) -> None:
        rng = self.rng
        pool = list(removed)
        for k in range(self.K):
            if self.rlen[k] or not pool:
                continue
            # hand the empty route the removed node that gains most from being alone
            # (alone cost minus its best insertion elsewhere; paper p1)
            alone = []
            for v in pool:
                self.R[k, 0] = v
                ret, travel, tw = _eval_route(self.R[k], 1, self.T, self.w, self.e, self.l, self.e0, self.l0,
                                              self.wait, self.end, self.buf)
                cost = self.a * travel + self.alpha * tw
                if self.has_conf:
                    cost += self.beta * _node_cross(v, self.buf[0], k, self.tstart, self.rob, self.w, self.cptr, self.cidx)
                if self.b > 0 and ret > self.makespan():
                    cost += self.b * (ret - self.makespan())
                alone.append((cost, v))
            alone.sort()
            best = None
            for cost, v in alone[:6]:  # the six cheapest alone: subtract their best insertion elsewhere
                if len(pool) > 1 and int((self.rlen > 0).sum()) > 0:
                    other = self.best_insert(v, skip_k=k)
                    if other[0] >= 0:
                        cost -= other[2]
                if self.noise > 0:
                    cost += self.noise * rng.random()
                if best is None or cost < best[0]:
                    best = (cost, v)
            v = best[1]
            pool.remove(v)
            self.touched.add(k)
            self.set_route(k, [v])
        self.ov = self.total_overlap()
        order = int(rng.integers(0, 3))
        arr = np.array(pool, dtype=np.int64)
        if order == 0:
            rng.shuffle(arr)
        elif order == 1:
            arr = arr[np.argsort(-self.T[0, arr] + 1e-9 * rng.random(len(arr)), kind="stable")]
        else:
            arr = arr[np.argsort(self.l[arr] + 1e-9 * rng.random(len(arr)), kind="stable")]
        max_eval = self.max_eval
        for v in arr.tolist():
            if time.perf_counter() > self.stop_at:  # past the time limit: finish the iteration cheaply
                self.max_eval = 1
            self.touched.add(self.insert(v))
        self.max_eval = max_eval

    def restore(self, routes: list[list[int]]) -> None:
        """Make ``routes`` (one list of visit nodes per robot, e.g. a :meth:`snapshot`) the state."""
        self.reset()
        for k, r in enumerate(routes):
            self.set_route(k, r)
        self.ov = self.total_overlap()

    def reset(self) -> None:
        self.rob[:] = -1
        self.tstart[1:] = np.nan
        self.rlen[:] = 0
        for k in range(self.K):
            self.apply(k)
        self.ov = 0.0

    def construct_spread(self, check_time: bool = True) -> bool:
        """Farthest-point seeds (far from the depot and each other), then far-first insertion.
        Returns False if it was abandoned at ``self.deadline``."""
        n, K = self.n, self.K
        dmin = self.T[0, 1:n + 1].copy()
        seeds: list[int] = []
        for _ in range(K):
            v = int(np.argmax(dmin)) + 1
            seeds.append(v)
            dmin = np.minimum(dmin, self.T[v, 1:n + 1])
            dmin[np.array(seeds) - 1] = -1.0
        for k, v in enumerate(seeds):
            self.set_route(k, [v])
        self.ov = self.total_overlap()
        rest = np.setdiff1d(np.arange(1, n + 1), seeds)
        rest = rest[np.argsort(-self.T[0, rest], kind="stable")]
        for q, v in enumerate(rest.tolist()):
            if check_time and q % 16 == 0 and time.perf_counter() > self.deadline:
                return False
            self.insert(v)
        for k in range(K):
            self.two_opt(k)
        return True

    def _clash(self, v: int, tv: float, others) -> bool:
        """Does ``v`` served at ``tv`` collide with one of ``others`` ((node, start, conflict set))?"""
        w = self.w
        for u, tu, nb in others:
            if v in nb and min(tv + w[v], tu + w[u]) - max(tv, tu) > _EPS:
                return True
        return False

    def _pick_singles(self, count: int, sets: bool = False, rank: int = 0):
        """``count`` nodes near the depot for one-node routes, nearest first, no two colliding
        (the nearest ones if there are not enough collision-free candidates).

        ``rank`` > 0 forces the first pick: the ``rank``-th of the nearest nodes that collide
        pairwise as singletons (under ``sinr`` the nearest node of the rank-th cell around the
        depot), so that the greedy fills another group. ``None`` if there is no such node."""
        n, w = self.n, self.w
        near = (np.argsort(self.T[0, 1:n + 1], kind="stable") + 1).tolist()
        single_t: dict[int, float] = {}
        for v in near[: min(n, 10 * count + 20)] if count > 0 else []:
            self.R[0, 0] = v
            _eval_route(self.R[0], 1, self.T, w, self.e, self.l, self.e0, self.l0, self.wait, self.end, self.buf)
            single_t[v] = float(self.buf[0])
        def entry(v: int, tv: float) -> tuple:  # what _clash takes: (node, start, conflict set)
            return v, tv, set(self.cidx[self.cptr[v]:self.cptr[v + 1]].tolist())

        chosen: list = []
        if rank > 0 and count > 0:
            heads: list = []  # nodes that collide pairwise as singletons, nearest first
            for v, tv in single_t.items():
                if all(self._clash(v, tv, [h]) for h in heads):
                    heads.append(entry(v, tv))
                    if len(heads) > rank:
                        break
            if len(heads) <= rank:
                return None
            chosen.append(heads[rank])
        for v, tv in single_t.items():
            if len(chosen) == count:
                break
            if all(v != c[0] for c in chosen) and not self._clash(v, tv, chosen):
                chosen.append(entry(v, tv))
        for v in near:  # not enough collision-free candidates: the nearest ones
            if len(chosen) >= count:
                break
            if all(v != c[0] for c in chosen):
                chosen.append((v, single_t.get(v, 0.0), set()))
        return chosen if sets else [c[0] for c in chosen]

    def construct_chain(self, rank: int = 0) -> bool:
        """K − 1 robots serve one node each near the depot; the last robot chains the rest in
        nearest-neighbour order (then 2-opt). Travel-optimal when the horizon is long, and free
        of collisions between robots except at the very start — the structure that dense
        conflict graphs (``sinr``) need. The singletons are picked greedily (nearest first)
        so that no two of them collide, and while they are being served the chain takes the
        nearest node that collides with none of them. ``rank``: see :meth:`_pick_singles`
        (returns False if that variant does not exist)."""
        n, K = self.n, self.K
        w = self.w
        chosen = self._pick_singles(K - 1, sets=True, rank=rank)
        if chosen is None:
            return False
        singles = [u for u, _, _ in chosen]
        clash = self._clash
        busy_until = max([tu + w[u] for u, tu, _ in chosen], default=-np.inf)
        left = np.ones(n + 2, dtype=bool)
        left[0] = left[n + 1] = False
        left[singles] = False
        chain, u, t = [], 0, self.e0
        for _ in range(n - len(singles)):
            d = np.where(left, self.T[u], np.inf)
            nxt = int(np.argmin(d))
            if self.has_conf and t + w[u] < busy_until:
                for j in np.argsort(d, kind="stable")[:64].tolist():
                    if not left[j]:
                        break
                    tj = t + w[u] + self.T[u, j]
                    if self.wait:
                        tj = max(tj, self.e[j])
                    if not clash(j, tj, chosen):
                        nxt = j
                        break
            t = t + w[u] + self.T[u, nxt]
            if self.wait:
                t = max(t, self.e[nxt])
            chain.append(nxt)
            left[nxt] = False
            u = nxt
        for k, v in enumerate(singles):
            self.set_route(k, [v])
        self.set_route(K - 1, chain)
        self.ov = self.total_overlap()
        self.two_opt(K - 1, max_moves=min(4 * n, 400), tries=4, span=n)
        self.route_ls(K - 1, 50 * n, 500 * n, work=100 * _LS_WORK)
        return True

    def construct_parallel(self, P: int, check_time: bool = True) -> bool:
        """K − P robots serve one node each near the depot (picked as in :meth:`construct_chain`);
        P robots sweep P angular sectors around the depot (equal node counts) in parallel, built
        together in time order: the robot whose route ends earliest takes the next node, the
        nearest node of its sector whose service interval collides with no node already
        scheduled for another robot (a farther node when the near ones all collide — under no
        waiting the detour is the only way to shift a service in time). Every pair of nodes
        is checked when the later of the two is scheduled, so the result is collision-free
        unless no sector node at all is collision-free (then the nearest is taken and LNS
        repairs it). This is the shape a dense conflict graph (``sinr``) needs when the
        horizon is too short for one long route (n = 1000, 5 000 s of service in 3 600 s).
        The 2-opt afterwards runs with a high overlap penalty, so it does not trade a collision
        for travel. Returns False if it was abandoned at ``self.deadline`` (or there are
        fewer than P nodes left for the sweeps)."""
        n, K, w, T = self.n, self.K, self.w, self.T
        P = max(1, min(P, K, n))
        singles = self._pick_singles(K - P)
        rest = np.setdiff1d(np.arange(1, n + 1), np.array(singles, dtype=np.int64))
        if len(rest) < P:
            return False
        for k, v in enumerate(singles):
            self.set_route(k, [v])
        ang = np.arctan2(self.xy[rest, 1] - self.xy[0, 1], self.xy[rest, 0] - self.xy[0, 0])
        # start the sector cut at the widest angular gap, so that no sector wraps around it
        srt = np.sort(ang)
        gaps = np.diff(np.concatenate([srt, [srt[0] + 2 * np.pi]]))
        cut = srt[(int(np.argmax(gaps)) + 1) % len(srt)]
        rel = np.mod(ang - cut, 2 * np.pi)
        order = rest[np.argsort(rel, kind="stable")]
        region = np.full(n + 2, -1, dtype=np.int64)
        for r in range(P):
            region[order[r * len(order) // P:(r + 1) * len(order) // P]] = r
        left = region >= 0
        routes: list[list[int]] = [[] for _ in range(P)]
        cur_u = [0] * P
        cur_t = [self.e0] * P
        active = [True] * P
        done = 0
        while done < len(rest):
            if check_time and done % 32 == 0 and time.perf_counter() > self.deadline:
                return False
            cand = [r for r in range(P) if active[r]]
            if not cand:
                break
            r = min(cand, key=lambda x: (cur_t[x] + w[cur_u[x]], x))
            k = K - P + r
            u, t = cur_u[r], cur_t[r]
            mine = np.flatnonzero(left & (region == r))
            if len(mine) == 0:
                active[r] = False
                continue
            pick, pick_t = -1, 0.0
            best_ov, best_j, best_t = np.inf, -1, 0.0
            # the sector's nodes nearest first, then (all of them collide) any other node
            others = np.flatnonzero(left & (region != r))
            cands = np.concatenate([mine[np.argsort(T[u, mine], kind="stable")],
                                    others[np.argsort(T[u, others], kind="stable")]])
            for j in cands.tolist():
                tj = t + w[u] + T[u, j]
                if self.wait and tj < self.e[j]:
                    tj = self.e[j]
                ov = _node_cross(j, tj, k, self.tstart, self.rob, w, self.cptr, self.cidx) if self.has_conf else 0.0
                if ov <= _EPS:
                    pick, pick_t = j, tj
                    break
                if ov < best_ov:
                    best_ov, best_j, best_t = ov, j, tj
            if pick < 0:
                pick, pick_t = best_j, best_t
            routes[r].append(pick)
            self.rob[pick] = k
            self.tstart[pick] = pick_t
            left[pick] = False
            cur_u[r], cur_t[r] = pick, pick_t
            done += 1
        for r in range(P):
            self.set_route(K - P + r, routes[r])
        self.ov = self.total_overlap()
        beta = self.beta
        self.beta = max(beta, 1e3)  # the 2-opt below must not trade a collision for travel
        for r in range(P):
            self.two_opt(K - P + r, max_moves=min(4 * len(routes[r]), 400), tries=4, span=len(routes[r]))
        self.beta = beta
        return True

    def construct(self) -> None:
        """:meth:`construct_chain`; if that breaks a window (the horizon is too short for one
        long route), :meth:`construct_parallel` with P = 2, 3, … robots sweeping in parallel
        (up to the first P whose plan is feasible and costs more than a smaller P's), and
        :meth:`construct_spread` only if none of those is feasible (abandoned at
        ``self.deadline``); the cheapest in penalised cost is kept.

        With conflicts, the chain is built :data:`_CHAIN_VARIANTS` times, its singletons
        started from a different group of pairwise-colliding nodes near the depot each time
        (under ``sinr``: a different one of the depot's cells), and the cheapest variant is
        kept: which cell the extra robots serve decides where the long route can start, and
        no single rule wins (n = 200 ``sinr``: the nearest cell is best on some floors, the
        second on others; the construction's cost picked the better one on 3 of 4 seeds)."""
        if self.K >= 1 and self.n > self.K:
            self.construct_chain()
            comp = self.components()
            if comp[2] == 0.0:  # the chain fits the windows; LNS repairs the few early overlaps
                if self.has_conf and self.K > 1:
                    best_chain = (self.penalised(comp), self.snapshot())
                    for rank in range(1, _CHAIN_VARIANTS):
                        if time.perf_counter() > self.deadline:
                            break
                        self.reset()
                        if not self.construct_chain(rank):
                            break
                        comp = self.components()
                        if comp[2] == 0.0 and self.penalised(comp) < best_chain[0]:
                            best_chain = (self.penalised(comp), self.snapshot())
                    self.restore(best_chain[1])
                return
            best = ((True, self.penalised(comp)), self.snapshot())  # key: (infeasible, penalised)
            for P in range(2, min(self.K, 8) + 1):
                self.reset()
                if not self.construct_parallel(P):
                    break
                comp = self.components()
                key = (not (comp[2] == 0.0 and comp[3] == 0.0), self.penalised(comp))
                if key < best[0]:
                    best = (key, self.snapshot())
                elif not best[0][0] and not key[0]:
                    break  # feasible, but dearer than a smaller P's feasible plan
            if best[0][0]:
                self.reset()
                if self.construct_spread():
                    comp = self.components()
                    if (not (comp[2] == 0.0 and comp[3] == 0.0), self.penalised(comp)) < best[0]:
                        return
            self.restore(best[1])
        else:
            self.construct_spread(check_time=False)
            self.ov = self.total_overlap()


_WARM = False


def _warm_up() -> None:
    """Compile the kernels once (from the on-disk cache when there is one) on a tiny instance."""
    global _WARM
    if _WARM:
        return
    inst = generate("A", 4, 2, seed=0)
    for wait in (False, True):
        S = _Search(inst.replace(allow_wait=wait), "ca", "weighted", (1.0, 0.1), np.random.default_rng(0))
        S.construct()
        for q in (1, 2, 3):  # several ruin sizes: every removal operator gets compiled
            S.recreate(S.ruin(q))
        S.two_opt(0)
        S.route_ls(0, 10, 100)
        S.two_opt_star(0, 1)
        S.components()
        S.total_overlap()
    _WARM = True


@dataclass
class LNSStats(EngineStats):
    """What one LNS run did: iterations, accepted moves, when the first feasible plan was found
    (s from the start of the search), every improvement ``(time s, objective)``, the
    construction and kernel-loading times (s), whether Ctrl-C ended it, and the lower bound's
    provenance (:func:`~beamroute.solvers.bounds.heuristic_bound`)."""

    iterations: int = 0
    accepted: int = 0
    first_feasible_s: float | None = None
    history: list[tuple[float, float]] = field(default_factory=list)
    construction_s: float = 0.0
    interrupted: bool = False
    jit_s: float = 0.0
    bound: BoundStats | None = None


def solve_lns(instance: Instance, scheme: str, options: SolveOptions, params: LNSParams) -> Result:
    """MP-CA (``scheme="ca"``) or MP-CUA (``"cua"``) by ruin-and-recreate LNS (``docs/design/lns.md``).

    Reads ``options.time_limit`` (the best plan found by then is returned), ``options.seed``
    (with ``params.iterations`` and no time limit the run is deterministic), ``options.objective``
    and ``options.initial`` (starting routes instead of the construction; need not be feasible);
    ``options.threads`` only reaches the CP-SAT bound of ``params.bound_time``.

    Returns:
        A :class:`Result` with status ``feasible`` (``optimal`` when the lower bound meets the
        plan), the best valid plan and a lower ``bound``, or ``time_limit_no_solution`` when no
        feasible plan was found within the budget; ``stats`` is an :class:`LNSStats`.
    """
    time_limit, seed, threads = options.time_limit, options.seed, options.threads
    objective, weights = options.objective.kind, options.objective.weights
    iterations, temperature, max_remove = params.iterations, params.temperature, params.max_remove
    blink, alpha_min, noise, kick, max_eval = params.blink, params.alpha_min, params.noise, params.kick, params.max_eval
    initial, bound_time = options.initial_routes(instance.n, instance.robots), params.bound_time
    if iterations is None and time_limit is None:
        iterations = DEFAULT_ITERATIONS
    t_jit = time.perf_counter()
    _warm_up()  # numba: compiles (or loads from its cache) once per process
    t_begin = time.perf_counter()
    jit_s = t_begin - t_jit
    rng = np.random.default_rng(seed)
    _seed_kernels(int(rng.integers(0, 2**31 - 1)))
    S = _Search(instance, scheme, objective, weights, rng)
    S.max_eval = max(1, int(max_eval))
    if time_limit is not None:
        S.deadline = t_begin + 0.3 * time_limit
        S.stop_at = t_begin + time_limit
    if initial is not None:
        S.restore(initial)
    else:
        S.construct()
    S.blink = float(blink)
    build_time = time.perf_counter() - t_begin

    comp = S.components()
    cur = S.penalised(comp)
    best_routes, best_obj, first_feasible = None, math.inf, None
    history: list[tuple[float, float]] = []

    def record(comp) -> None:
        nonlocal best_routes, best_obj, first_feasible
        if S.feasible(comp):
            obj = S.objective(comp)
            if obj < best_obj - 1e-9:
                best_obj, best_routes = obj, S.snapshot()
                now = time.perf_counter() - t_begin
                if first_feasible is None:
                    first_feasible = now
                history.append((round(now, 4), obj))

    record(comp)
    n = instance.n
    qmax = int(max_remove) if max_remove else int(np.clip(round(0.4 * n), 8, 30))
    qmax = max(1, min(qmax, n))
    qmin = min(2, qmax)
    mean_arc = max(comp[0] / (n + instance.robots), 1e-9)
    t_hi, t_lo = temperature[0] * mean_arc, max(temperature[1] * mean_arc, 1e-12)
    it = accepted = 0
    interrupted = False
    try:  # Ctrl-C (KeyboardInterrupt) ends the search and keeps the best plan
        while True:
            if iterations is not None and it >= iterations:
                break
            elapsed = time.perf_counter() - t_begin
            if time_limit is not None and elapsed >= time_limit:
                break
            frac = it / iterations if iterations else 0.0
            if time_limit is not None:
                frac = max(frac, elapsed / time_limit)
            temp = t_hi * (t_lo / t_hi) ** min(frac, 1.0)
            S.touched = set()
            old_R, old_len = S.R.copy(), S.rlen.copy()
            q = int(rng.integers(qmin, qmax + 1))
            S.noise = noise * mean_arc if rng.random() < 0.5 else 0.0
            if not (kick > 0 and rng.random() < kick and S.bridge()):
                S.recreate(S.ruin(q))
            ks = sorted(S.touched)
            for k in ks:
                S.two_opt(k, max_moves=2)
                S.route_ls(k, _LS_MOVES, _LS_EVALS)
            if instance.robots > 1:
                for k1 in ks:
                    k2 = int(rng.integers(0, instance.robots - 1))
                    S.two_opt_star(k1, k2 + (k2 >= k1))
            new_comp = S.components()
            new = S.penalised(new_comp)
            if new < cur - temp * math.log(max(rng.random(), 1e-300)):
                comp = new_comp
                accepted += 1
                record(comp)
            else:
                for k in S.touched:
                    S.unassign(S.R[k, :S.rlen[k]])
                for k in sorted(S.touched):
                    S.R[k] = old_R[k]
                    S.rlen[k] = old_len[k]
                    S.apply(k)
                S.ov = comp[3]
            # adapt the penalties on the current solution
            S.alpha = min(S.alpha * 1.05, 1e6) if comp[2] > 0 else max(S.alpha / 1.02, alpha_min)
            if S.has_conf:
                S.beta = min(S.beta * 1.05, 1e6) if comp[3] > 0 else max(S.beta / 1.02, 0.5)
            cur = S.penalised(comp)
            it += 1
    except KeyboardInterrupt:
        interrupted = True
    runtime = time.perf_counter() - t_begin
    stats = LNSStats(iterations=it, accepted=accepted, first_feasible_s=first_feasible, history=history,
                     construction_s=build_time, interrupted=interrupted, jit_s=jit_s)
    build_time += jit_s  # reported apart from the search, like an exact engine's model build
    stopped = " (interrupted)" if interrupted else ""
    code = "interrupted" if interrupted else "done"
    if interrupted:
        term = Termination.INTERRUPTED
    elif iterations is not None and it >= iterations:
        term = Termination.ITERATION_LIMIT
    else:
        term = Termination.TIME_LIMIT
    common = dict(scheme=scheme, solver="heuristic-lns", solver_version=__version__, runtime=runtime,
                  build_time=build_time, objective_spec=options.objective, stats=stats)
    if best_routes is None:
        return Result(status=map_status("heuristic", code, False), termination=term, **common,
                      message=f"no feasible plan found in {it} iterations ({runtime:.2f} s){stopped}")
    plan = Plan.from_routes(instance, best_routes)
    problems = validate(instance, plan, scheme)
    if problems:  # pragma: no cover - would be a bug in the search's bookkeeping
        return Result(status=map_status("heuristic", "invalid_plan", True), termination=Termination.ERROR, **common,
                      message="internal error, best plan fails validation: " + "; ".join(map(str, problems[:3])),
                      rejected_plan=plan)
    obj = options.objective.value(instance, plan)
    # the bound is computed after the search, outside time_limit; its time counts in runtime
    lb, stats.bound = heuristic_bound(instance, scheme, options.objective, obj, seed=seed, threads=threads,
                                      bound_time=0.0 if interrupted else bound_time)
    common["runtime"] = runtime + stats.bound.seconds
    gap = relative_gap(obj, lb)
    if gap is not None and gap <= OPTIMAL_GAP:
        code, term = "closed_gap", Termination.OPTIMAL  # the bound proves the plan optimal
    return Result(status=map_status("heuristic", code, True), termination=term, **common, objective=obj, bound=lb,
                  gap=gap, plan=plan, message=f"best of {it} ruin-and-recreate iterations{stopped}")
