"""Repair of a round's invalid plan by local moves: route reversals, single-node relocations,
a split of a too-long route, and a descent over valid plans (``docs/design/cpsat.md``)."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np

from ...instance import Instance
from ...plan import Plan, validate
from ...timing import reversals
from .scaling import CHECK_TOL


def _valid(ins: Instance, plan: Plan, scheme: str) -> bool:
    return not validate(ins, plan, scheme, tol=CHECK_TOL)


def _reversals(ins: Instance, routes) -> list[Plan]:
    """Plans with every combination of reversed routes (earliest times), identity first."""
    return [Plan.from_routes(ins, rs) for rs in reversals(routes)]


class _Checker:
    """Fast exact validity check of candidate routes (the same float operations as
    :meth:`Plan.from_routes`; the accepted plan is re-checked by :func:`validate`)."""

    def __init__(self, ins: Instance, scheme: str) -> None:
        self.ins = ins
        self.T = ins.travel
        self.w = ins.all_service
        self.e = ins.all_windows[:, 0]
        self.l = ins.all_windows[:, 1]
        self.e0, self.l0 = float(ins.depot_window[0]), float(ins.depot_window[1])
        self.end = ins.end
        self.wait = bool(ins.allow_wait)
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
                tt = tt + w[prev] + T[prev, v]
                if self.wait and tt < e[v]:
                    tt = float(e[v])
                if tt < e[v] - tol or tt > l[v] + tol:
                    return False
                t[v] = tt
                rob[v] = k + 1
                prev = v
            if tt + w[prev] + T[prev, self.end] > self.l0 + tol:
                return False
        if len(self.pi):
            i, j = self.pi, self.pj
            diff = rob[i] != rob[j]
            lo = np.maximum(t[i], t[j])
            hi = np.minimum(t[i] + w[i], t[j] + w[j])
            if np.any(diff & (hi - lo > tol)):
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
            reduced = r[:p] + r[p + 1:]
            for b in range(K):
                rb = reduced if b == a else routes[b]
                xs = np.array([0, *rb])
                ys = np.array([*rb, end])
                ins = T[xs, v] + T[v, ys] - T[xs, ys]
                for q in range(len(xs)):
                    if b == a and q == p:
                        continue
                    cands.append((rem + ins[q], v, a, b, q))
    cands.sort(key=lambda c: c[0])
    return cands


def _two_opts(T: np.ndarray, end: int, routes) -> list[tuple]:
    """Every segment reversal ``(delta travel, route, i, j)`` (reverse ``r[i:j]``), sorted."""
    out = []
    for k, r in enumerate(routes):
        seq = np.array([0, *r, end])
        m = len(r)
        for i in range(m - 1):
            a, b = seq[i], seq[i + 1]
            js = np.arange(i + 2, m + 1)
            c, dd = seq[js], seq[js + 1]
            delta = T[a, c] + T[b, dd] - T[a, b] - T[c, dd]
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
        moved = False
        for delta, v, a, b, q in _relocations(T, end, routes):
            if delta >= -1e-9 or time.perf_counter() > t_end:
                break
            new = [list(r) for r in routes]
            new[a].remove(v)
            new[b].insert(q, v)
            if chk.ok(new):
                routes, moved = new, True
                break
        if not moved:
            for delta, k, i, j in _two_opts(T, end, routes):
                if delta >= -1e-9 or time.perf_counter() > t_end:
                    break
                new = [list(r) for r in routes]
                new[k][i:j] = new[k][i:j][::-1]
                if chk.ok(new):
                    routes, moved = new, True
                    break
        if not moved:
            break
    return routes


def _repair(chk: _Checker, routes, budget_s: float, max_checks: int):
    """Cheapest valid plan among the route reversals and single-node relocations of ``routes``.

    Candidates are sorted by travel-time increase and checked exactly in that order, so the
    first valid one is the cheapest valid neighbour. Returns routes or ``None``.
    """
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    K = len(routes)
    routes = [list(r) for r in routes]

    def with_flips(rs, changed):
        for flips in itertools.product((False, True), repeat=len(changed)):
            out = [list(r) for r in rs]
            for f, k in zip(flips, changed):
                if f:
                    out[k].reverse()
            yield out

    for cand in with_flips(routes, [k for k in range(K) if len(routes[k]) > 1]):
        if chk.ok(cand):
            return cand
    cands = _relocations(T, end, routes)
    checks = 0
    for _, v, a, b, q in cands:
        new = [list(r) for r in routes]
        new[a].remove(v)
        new[b].insert(q, v)
        changed = sorted({a, b})
        changed = [k for k in changed if len(new[k]) > 1]
        for cand in with_flips(new, changed):
            checks += 1
            if chk.ok(cand):
                return cand
        if checks >= max_checks or time.perf_counter() > t_end:
            break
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
            xs = np.array([0, *r])
            ys = np.array([*r, end])
            delta = T[xs, v] + T[v, ys] - T[xs, ys]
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
                cost = chk.travel(rest)
                if cost >= best_cost:
                    continue
                long_ = [k for k in range(K) if len(rest[k]) > 1]
                for flips in itertools.product((False, True), repeat=len(long_)):
                    cand = [list(x) for x in rest]
                    for f, k in zip(flips, long_):
                        if f:
                            cand[k].reverse()
                    if chk.ok(cand):
                        best, best_cost = cand, cost
                        break
            if time.perf_counter() > t_end:
                return best
    return best
