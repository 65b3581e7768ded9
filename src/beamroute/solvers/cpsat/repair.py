"""Repair of a round's invalid plan by local moves: route reversals, single-node relocations,
a split of a too-long route, and a descent over valid plans (``docs/design/cpsat.md``).

On asymmetric travel (a travel matrix, one-way lanes) reversing a route changes its travel
time: reversals are then tried cheapest first (:func:`_by_travel`), segment-reversal deltas
include the reversed inner legs, and the split keeps the exact cost of what it returns. The
moves only propose plans; every plan is checked exactly, on every travel model."""

from __future__ import annotations

import math
import time

import numpy as np

from ...instance import Instance
from ...plan import Plan
from ...timing import next_start, pair_overlaps, reversals
from ...verify.plan_checks import validate
from .params import CPSATParams
from .scaling import CHECK_TOL, MIN_GAIN


def _valid(ins: Instance, plan: Plan, scheme: str) -> bool:
    return not validate(ins, plan, scheme, tol=CHECK_TOL)


def _reversals(ins: Instance, routes) -> list[Plan]:
    """Plans with every combination of reversed routes (earliest times), identity first."""
    return [Plan.from_routes(ins, rs) for rs in reversals(routes)]


class _Checker:
    """Fast exact validity check of candidate routes: the forward pass and the overlaps of
    :mod:`beamroute.timing` (those of :meth:`Plan.from_routes` and :func:`validate`), stopping
    at the first broken window; the accepted plan is re-checked by :func:`validate`."""

    def __init__(self, ins: Instance, scheme: str) -> None:
        self.ins = ins
        self.T = ins.travel
        self.w = ins.all_service
        self.e = ins.all_windows[:, 0]
        self.l = ins.all_windows[:, 1]
        self.e0, self.l0 = float(ins.depot_window[0]), float(ins.depot_window[1])
        self.end = ins.end
        self.wait = bool(ins.allow_wait)
        self.symmetric = ins.symmetric
        p = np.asarray(ins.conflicts, dtype=np.int64).reshape(-1, 2) if scheme == "ca" else np.zeros((0, 2), int)
        self.pi, self.pj = p[:, 0], p[:, 1]

    def ok(self, routes) -> bool:
        T, w, e, l, tol = self.T, self.w, self.e, self.l, CHECK_TOL
        n = self.ins.n
        t = np.zeros(n + 2)
        rob = np.zeros(n + 2, dtype=np.int64)
        for k, r in enumerate(routes):
            tt, prev = self.e0, 0
            for v in r:
                tt = next_start(tt, w[prev], T[prev, v], e[v], self.wait)
                if tt < e[v] - tol or tt > l[v] + tol:
                    return False
                t[v] = tt
                rob[v] = k + 1
                prev = v
            if next_start(tt, w[prev], T[prev, self.end], 0.0, False) > self.l0 + tol:  # the return
                return False
        if len(self.pi):
            overlap, _ = pair_overlaps(t, w, self.pi, self.pj)
            served = (rob[self.pi] > 0) & (rob[self.pj] > 0)  # a dropped optional node collides with nothing
            if np.any(served & (rob[self.pi] != rob[self.pj]) & (overlap > tol)):
                return False
        return True

    def travel(self, routes) -> float:
        T = self.T
        return float(sum(T[[0, *r], [*r, self.end]].sum() for r in routes))


def _relocations(T: np.ndarray, end: int, routes) -> list[tuple]:
    """Every single-node relocation ``(delta travel, v, from route, to route, position)``,
    sorted by delta; a route's last node is never moved out (every robot serves a node)."""
    K = len(routes)
    cands = []  # (delta, v, from route, to route, position)
    for a, r in enumerate(routes):
        if len(r) == 1:
            continue  # every robot must serve a node
        for p, v in enumerate(r):
            pa = r[p - 1] if p > 0 else 0
            na = r[p + 1] if p + 1 < len(r) else end
            rem = T[pa, na] - T[pa, v] - T[v, na]
            reduced = r[:p] + r[p + 1 :]
            for b in range(K):
                rb = reduced if b == a else routes[b]
                ins = _insert_deltas(T, end, rb, v)
                for q in range(len(ins)):
                    if b == a and q == p:
                        continue
                    cands.append((rem + ins[q], v, a, b, q))
    cands.sort(key=lambda c: c[0])
    return cands


def _insert_deltas(T: np.ndarray, end: int, r, v: int) -> np.ndarray:
    """The travel added by inserting ``v`` into route ``r`` at each position ``0..len(r)``."""
    xs = np.array([0, *r])
    ys = np.array([*r, end])
    return T[xs, v] + T[v, ys] - T[xs, ys]


def _by_travel(chk: _Checker, cands) -> list:
    """Candidate routes as given (symmetric travel: reversals keep the travel time), or sorted
    by their exact travel (stable) when the travel is asymmetric."""
    cands = list(cands)
    return cands if chk.symmetric else sorted(cands, key=chk.travel)


def _relocated(routes, v: int, a: int, b: int, q: int) -> list[list[int]]:
    """A copy of ``routes`` with ``v`` moved from route ``a`` to position ``q`` of route ``b``."""
    new = [list(r) for r in routes]
    new[a].remove(v)
    new[b].insert(q, v)
    return new


def _segment_reversed(routes, k: int, i: int, j: int) -> list[list[int]]:
    """A copy of ``routes`` with ``routes[k][i:j]`` reversed (a 2-opt move)."""
    new = [list(r) for r in routes]
    new[k][i:j] = new[k][i:j][::-1]
    return new


def _flips(routes, changed):
    """``routes`` with every combination of the routes ``changed`` (indices) reversed, as given
    first (:func:`~beamroute.timing.reversals`; the others are kept)."""
    for sub in reversals([routes[k] for k in changed]):
        out = [list(r) for r in routes]
        for k, r in zip(changed, sub):
            out[k] = r
        yield out


def _two_opts(T: np.ndarray, end: int, routes, symmetric: bool = True) -> list[tuple]:
    """Every segment reversal ``(delta travel, route, i, j)`` (reverse ``r[i:j]``), sorted; on
    asymmetric travel the delta includes the inner legs driven the other way."""
    out = []
    for k, r in enumerate(routes):
        seq = np.array([0, *r, end])
        m = len(r)
        if not symmetric:  # prefix sums of the legs forwards and backwards
            fwd = np.r_[0.0, np.cumsum(T[seq[:-1], seq[1:]])]
            bwd = np.r_[0.0, np.cumsum(T[seq[1:], seq[:-1]])]
        for i in range(m - 1):
            a, b = seq[i], seq[i + 1]
            js = np.arange(i + 2, m + 1)
            c, dd = seq[js], seq[js + 1]
            delta = T[a, c] + T[b, dd] - T[a, b] - T[c, dd]
            if not symmetric:
                delta = delta + (bwd[js] - bwd[i + 1]) - (fwd[js] - fwd[i + 1])
            out += [(float(x), k, i, int(j)) for x, j in zip(delta, js)]
    out.sort(key=lambda c: c[0])
    return out


def _improve(chk: _Checker, routes, budget_s: float):
    """Descent over valid plans: apply the cheapest improving valid relocation or segment
    reversal until none is left (or the budget is spent). Returns routes."""
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    routes = [list(r) for r in routes]
    while time.perf_counter() < t_end:
        new = _first_gain(chk, routes, _relocations(T, end, routes), _relocated, t_end)
        if new is None:
            new = _first_gain(chk, routes, _two_opts(T, end, routes, chk.symmetric), _segment_reversed, t_end)
        if new is None:
            break
        routes = new
    return routes


def _first_gain(chk: _Checker, routes, moves: list[tuple], apply, t_end: float):
    """The first of ``moves`` (``(delta travel, *move)``, sorted) that saves travel and whose
    routes ``apply(routes, *move)`` are valid; ``None`` if none is (or time is up first)."""
    for delta, *move in moves:
        if delta >= -MIN_GAIN or time.perf_counter() > t_end:
            return None
        new = apply(routes, *move)
        if chk.ok(new):
            return new
    return None


def _repair(chk: _Checker, routes, budget_s: float, max_checks: int):
    """Cheapest valid plan among the route reversals and single-node relocations of ``routes``.

    Candidates are sorted by travel-time increase and checked exactly in that order, so the
    first valid one is the cheapest valid neighbour. Returns routes or ``None``.
    """
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    routes = [list(r) for r in routes]
    for cand in _by_travel(chk, reversals(routes)):
        if chk.ok(cand):
            return cand
    cands = _relocations(T, end, routes)
    checks = 0
    for _, v, a, b, q in cands:
        for cand in _by_travel(chk, _flips(_relocated(routes, v, a, b, q), sorted({a, b}))):
            checks += 1
            if chk.ok(cand):
                return cand
        if checks >= max_checks or time.perf_counter() > t_end:
            break
    return None


def _valid_reversal(chk: _Checker, routes, below: float) -> tuple[list[list[int]], float] | None:
    """``(routes, travel)`` of the cheapest valid combination of reversed ``routes`` if it travels
    less than ``below`` seconds (symmetric travel: every reversal travels the same), else ``None``."""
    cost = chk.travel(routes)
    if cost >= below and chk.symmetric:
        return None
    for cand in _by_travel(chk, reversals(routes)):
        if chk.ok(cand):
            exact = cost if chk.symmetric else chk.travel(cand)
            return (cand, exact) if exact < below else None
    return None


def _split_repair(chk: _Checker, routes, budget_s: float, max_dissolve: int):
    """A valid plan for a too-long route: cut one route in two, dissolve another route into
    the rest by cheapest insertion (keeps K routes), try the reversals; cheapest valid wins.

    For plans whose routing optimum breaks the horizon (one long route, n ≈ 50). Returns
    routes or ``None``.
    """
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    K = len(routes)
    best, best_cost = None, math.inf

    def cheapest_insert(rs, v):
        top = (math.inf, 0, 0)
        for b, r in enumerate(rs):
            delta = _insert_deltas(T, end, r, v)
            q = int(np.argmin(delta))
            if delta[q] < top[0]:
                top = (float(delta[q]), b, q)
        rs[top[1]].insert(top[2], v)

    for a, r in enumerate(routes):
        if len(r) < 2:
            continue
        for p in range(1, len(r)):
            base = [list(x) for k, x in enumerate(routes) if k != a] + [list(r[:p]), list(r[p:])]
            for q in range(len(base)):
                if len(base[q]) > max_dissolve:
                    continue  # dissolve only small routes (cheap, and what pays)
                rest = [list(x) for k, x in enumerate(base) if k != q]
                for v in sorted(base[q], key=lambda u: -T[0, u]):
                    cheapest_insert(rest, v)
                if len(rest) != K or any(len(x) == 0 for x in rest):
                    continue
                found = _valid_reversal(chk, rest, best_cost)
                if found is not None:
                    best, best_cost = found
            if time.perf_counter() > t_end:
                return best
    return best


def _repair_routes(chk: _Checker, routes, budget_s: float, params: CPSATParams, have_incumbent: bool):
    """A valid plan near a round's invalid ``routes``: the cheapest valid reversal or
    relocation (:func:`_repair`); failing that and with no incumbent yet, a split of a
    too-long route (:func:`_split_repair`) improved by descent (:func:`_improve`). Each step
    gets ``budget_s`` seconds. Returns routes or ``None``."""
    fixed = _repair(chk, routes, budget_s, params.repair_max_checks)
    if fixed is None and not have_incumbent:
        fixed = _split_repair(chk, routes, budget_s, params.split_max_dissolve)
        if fixed is not None:
            fixed = _improve(chk, fixed, budget_s)
    return fixed
