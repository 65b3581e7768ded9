"""A ruin-and-recreate heuristic for MP-CUA and MP-CA that scales to a thousand nodes.

Design
------
The search is a large-neighbourhood search (LNS) with simulated-annealing acceptance over
a *penalised* cost, in the style of SISR (slack induction by string removals):

``cost = a·travel + b·makespan + α·(time-window violation) + β·(conflict overlap)``

* **Exact timing.** A route is timed exactly as the validator times it: no-wait (paper,
  tw_arriv1–2) ``s = e_0 + cumsum(w + T)``; with ``allow_wait`` (SPEC §4) the earliest start
  ``s_k = max(e_k, s_{k-1} + w + T)``, computed as a max-plus prefix
  ``s = c + maximum.accumulate(max(E − c, e_0))`` with ``c`` the cumulative sum — one numpy
  call per route, no Python loop. Window violation (late start, late return; under no-wait
  also an early start) is measured in seconds.
* **Exact conflicts.** The conflict pairs are held as a CSR adjacency. The *cross overlap* of
  a route is the summed overlap (seconds) of its service intervals with those of conflicting
  nodes served by other robots; it is computed by one vectorised gather over the route's
  neighbours. Total overlap = ½ Σ cross overlaps, recomputed exactly over all pairs once
  per iteration (no drift). Intervals that touch count as disjoint; an overlap shorter than
  :data:`_EPS` is treated as none, well inside the validator's tolerance.
* **Insertion (recreate).** For a node v the candidate positions are granular: next to each of
  its nearest neighbours that is routed, plus the first and last position of every route and
  every empty route. Their travel delta and an estimate of the window violation (from each
  node's *maximal shift*: how far its start can move without breaking a later window,
  absorbing waits; a reverse cumulative minimum per route) are screened in one numpy pass;
  the best few are then evaluated exactly (route re-timed, cross overlap recomputed) and the
  cheapest one in penalised cost is applied. Nodes are inserted in random, far-first or
  deadline order.
* **Removal (ruin).** String removal around a random seed node (strings of consecutive
  nodes cut from several nearby routes), random removal, and — for MP-CA — removal of nodes
  currently in a collision together with their route neighbours.
* **Every robot serves a node** (paper p1): a ruin that empties a route hands one of the
  removed nodes back to it before the other nodes are reinserted; the construction seeds every
  route with a node (farthest-point seeds).
* **Penalties** α and β adapt: they grow while the current solution breaks windows / collides
  and shrink while it does not. The incumbent kept and returned is the best *feasible* plan
  (no violation, no overlap, every robot used); the returned plan is rebuilt with
  :meth:`Plan.from_routes` and checked with :func:`validate` before it is reported.
* **Local search.** After each recreate, changed routes get a 2-opt (segment reversal) pass
  whose candidate moves are screened by travel delta in one numpy array and accepted on the
  exact penalised cost, so reversals that would create a collision or break a window are
  refused.
* **Anytime and deterministic.** All randomness comes from ``numpy.random.default_rng(seed)``;
  with ``iterations`` (and no ``time_limit``) the same seed gives the same plan. With a
  ``time_limit`` the search stops at the limit and returns the best plan found so far; the
  annealing temperature follows the fraction of the budget used.

Objectives: ``travel_time`` (paper), ``makespan`` and ``weighted`` (``a·travel + b·makespan``
with ``weights=(a, b)``). No lower bound is computed (``bound=None``).

Choices where the issue/SPEC is silent: the default budget when neither ``iterations`` nor
``time_limit`` is given is :data:`DEFAULT_ITERATIONS` iterations; with ``allow_wait`` the
heuristic always starts service at the earliest feasible moment (it never waits *on purpose*
to avoid a collision; collisions are avoided by the choice of routes).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..instance import Instance
from ..plan import Plan, validate
from .result import Result, Status

__all__ = ["solve_heuristic", "DEFAULT_ITERATIONS"]

#: Iterations when neither ``iterations`` nor ``time_limit`` is given.
DEFAULT_ITERATIONS = 2000
#: Overlaps / violations below this many seconds count as none (validator tolerance: 1e-6).
_EPS = 1e-7
#: Number of nearest neighbours used for granular insertion and string removal.
_GRANULAR = 40


@dataclass
class _Eval:
    """Exact evaluation of one route: start times, return, travel, window violation, slack."""

    nodes: np.ndarray
    start: np.ndarray
    ret: float
    travel: float
    tw: float
    shift: np.ndarray  # [m + 1] maximal delay at each position, last entry for the return


class _Search:
    def __init__(self, inst: Instance, scheme: str, objective: str, weights, rng: np.random.Generator):
        self.inst = inst
        self.rng = rng
        n, K = inst.n, inst.robots
        self.n, self.K, self.end = n, K, n + 1
        self.T = np.ascontiguousarray(inst.travel, dtype=float)
        self.w = np.asarray(inst.all_service, dtype=float)
        win = inst.all_windows
        self.e = np.ascontiguousarray(win[:, 0], dtype=float)
        self.l = np.ascontiguousarray(win[:, 1], dtype=float)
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
        # conflicts as CSR over node ids 0..n+1 (depots have none)
        pairs = np.asarray(inst.conflicts, dtype=np.int64).reshape(-1, 2) if scheme == "ca" else np.zeros((0, 2), np.int64)
        self.pairs = pairs
        self.has_conf = len(pairs) > 0
        src = np.concatenate([pairs[:, 0], pairs[:, 1]])
        dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.argsort(src, kind="stable")
        self.cidx = dst[order]
        self.deg = np.bincount(src, minlength=n + 2).astype(np.int64)
        self.cptr = np.concatenate([[0], np.cumsum(self.deg)])
        # nearest visit-node neighbours of every visit node
        G = min(_GRANULAR, n - 1)
        if G > 0:
            D = self.T[1:n + 1, 1:n + 1].copy()
            np.fill_diagonal(D, np.inf)
            nb = np.argpartition(D, G - 1, axis=1)[:, :G] if G < n - 1 else np.argsort(D, axis=1)[:, :G]
            rows = np.arange(n)[:, None]
            nb = nb[rows, np.argsort(D[rows, nb], axis=1)]
            self.neigh = np.zeros((n + 2, G), dtype=np.int64)
            self.neigh[1:n + 1] = nb + 1
        else:
            self.neigh = np.zeros((n + 2, 0), dtype=np.int64)
        # state
        self.routes: list[list[int]] = [[] for _ in range(K)]
        self.tstart = np.full(n + 2, np.nan)
        self.tstart[0] = self.e0
        self.rob = np.full(n + 2, -1, dtype=np.int64)
        self.pos = np.zeros(n + 2, dtype=np.int64)
        self.pred = np.zeros(n + 2, dtype=np.int64)
        self.succ = np.zeros(n + 2, dtype=np.int64)
        self.mshift = np.zeros(n + 2)
        self.rtravel = np.zeros(K)
        self.rtw = np.zeros(K)
        self.rret = np.full(K, self.e0)
        self.rend = np.full(K, self.l0 - self.e0)  # maximal delay of each route's return
        self.alpha = 10.0  # window-violation penalty per second
        self.beta = 2.0  # overlap penalty per second
        self._cross_cache: dict[int, float] = {}
        self.L_exact = 8 if self.has_conf or self.b > 0 else 3

    # ------------------------------------------------------------ route timing
    def evaluate(self, nodes: np.ndarray) -> _Eval:
        T, w, e, l = self.T, self.w, self.e, self.l
        m = len(nodes)
        prev = np.empty(m, dtype=np.int64)
        prev[0] = 0
        prev[1:] = nodes[:-1]
        inc = w[prev] + T[prev, nodes]
        c = np.cumsum(inc)
        if self.wait:
            s = c + np.maximum.accumulate(np.maximum(e[nodes] - c, self.e0))
        else:
            s = self.e0 + c
        last = nodes[-1]
        ret = float(s[-1] + w[last] + T[last, self.end])
        travel = float(T[prev, nodes].sum() + T[last, self.end])
        late = s - l[nodes]
        tw = float(late[late > _EPS].sum()) + max(0.0, ret - self.l0 - _EPS)
        if not self.wait:
            early = e[nodes] - s
            tw += float(early[early > _EPS].sum())
        # maximal delay per position (reverse cumulative minimum, waits absorb delays)
        slack = np.empty(m + 1)
        slack[:m] = l[nodes] - s
        slack[m] = self.l0 - ret
        if self.wait:
            arr = np.empty(m)
            arr[0] = self.e0 + inc[0]
            arr[1:] = s[:-1] + inc[1:]
            W = np.zeros(m + 1)
            W[:m] = s - arr
            cw = np.cumsum(W)
            shift = np.minimum.accumulate((slack + cw)[::-1])[::-1] - cw
        else:
            shift = np.minimum.accumulate(slack[::-1])[::-1]
        return _Eval(nodes, s, ret, travel, tw, shift)

    def cross(self, nodes: np.ndarray, s: np.ndarray, k: int) -> float:
        """Summed overlap (s) of route ``k`` (nodes, starts) with conflicting nodes of other robots."""
        if not self.has_conf:
            return 0.0
        deg = self.deg[nodes]
        tot = int(deg.sum())
        if tot == 0:
            return 0.0
        ptr = self.cptr[nodes]
        cs = np.cumsum(deg)
        off = np.repeat(ptr - cs + deg, deg) + np.arange(tot)
        j = self.cidx[off]
        rj = self.rob[j]
        mask = (rj >= 0) & (rj != k)
        if not mask.any():
            return 0.0
        j = j[mask]
        si = np.repeat(s, deg)[mask]
        wi = np.repeat(self.w[nodes], deg)[mask]
        tj = self.tstart[j]
        ov = np.minimum(si + wi, tj + self.w[j]) - np.maximum(si, tj)
        return float(ov[ov > _EPS].sum())

    def total_overlap(self) -> tuple[float, np.ndarray]:
        """Exact total overlap and the colliding pairs (rows of ``pairs``)."""
        if not self.has_conf:
            return 0.0, np.zeros(0, dtype=np.int64)
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        ri, rj = self.rob[i], self.rob[j]
        ok = (ri >= 0) & (rj >= 0) & (ri != rj)
        ti, tj = self.tstart[i], self.tstart[j]
        with np.errstate(invalid="ignore"):
            ov = np.minimum(ti + self.w[i], tj + self.w[j]) - np.maximum(ti, tj)
        hit = ok & (ov > _EPS)
        return float(ov[hit].sum()), np.flatnonzero(hit)

    # ------------------------------------------------------------ state updates
    def set_route(self, k: int, nodes: list[int], ev: _Eval | None = None) -> None:
        self.routes[k] = nodes
        self._cross_cache.clear()
        if not nodes:
            self.rtravel[k] = 0.0
            self.rtw[k] = 0.0
            self.rret[k] = self.e0
            self.rend[k] = self.l0 - self.e0
            return
        arr = np.asarray(nodes, dtype=np.int64) if ev is None else ev.nodes
        if ev is None:
            ev = self.evaluate(arr)
        m = len(arr)
        self.tstart[arr] = ev.start
        self.rob[arr] = k
        self.pos[arr] = np.arange(m)
        self.pred[arr[0]] = 0
        self.pred[arr[1:]] = arr[:-1]
        self.succ[arr[:-1]] = arr[1:]
        self.succ[arr[-1]] = self.end
        self.mshift[arr] = ev.shift[:m]
        self.rend[k] = ev.shift[m]
        self.rtravel[k] = ev.travel
        self.rtw[k] = ev.tw
        self.rret[k] = ev.ret

    def unassign(self, nodes) -> None:
        nodes = np.asarray(nodes, dtype=np.int64)
        self.rob[nodes] = -1
        self.tstart[nodes] = np.nan

    def makespan(self) -> float:
        used = np.array([bool(r) for r in self.routes])
        return float(self.rret[used].max()) if used.any() else self.e0

    def components(self) -> tuple[float, float, float, float]:
        ov, _ = self.total_overlap()
        return float(self.rtravel.sum()), self.makespan(), float(self.rtw.sum()), ov

    def penalised(self, comp) -> float:
        travel, mk, tw, ov = comp
        return self.a * travel + self.b * mk + self.alpha * tw + self.beta * ov

    def objective(self, comp) -> float:
        travel, mk, _, _ = comp
        if self.obj_name == "makespan":
            return mk
        return self.a * travel + self.b * mk

    def snapshot(self):
        return [list(r) for r in self.routes]

    def restore(self, routes) -> None:
        self.rob[:] = -1
        self.tstart[1:] = np.nan
        for k, r in enumerate(routes):
            self.set_route(k, list(r))

    # ------------------------------------------------------------ insertion
    def insert(self, v: int) -> int:
        """Insert ``v`` at its cheapest position (penalised cost)."""
        T, w, e, l = self.T, self.w, self.e, self.l
        end = self.end
        nb = self.neigh[v]
        U = nb[self.rob[nb] >= 0]
        ks_used = [k for k in range(self.K) if self.routes[k]]
        ks_empty = [k for k in range(self.K) if not self.routes[k]]
        first = np.array([self.routes[k][0] for k in ks_used], dtype=np.int64)
        last = np.array([self.routes[k][-1] for k in ks_used], dtype=np.int64)
        kus = np.array(ks_used, dtype=np.int64)
        kem = np.array(ks_empty, dtype=np.int64)
        ne = len(kem)
        a = np.concatenate([self.pred[U], U, np.zeros(len(kus), np.int64), last, np.zeros(ne, np.int64)])
        b = np.concatenate([U, self.succ[U], first, np.full(len(kus), end), np.full(ne, end)])
        k = np.concatenate([self.rob[U], self.rob[U], kus, kus, kem])
        ta = self.tstart[a]
        arr_v = ta + w[a] + T[a, v]
        s_v = np.maximum(arr_v, e[v]) if self.wait else arr_v
        viol = np.maximum(0.0, s_v - l[v])
        if not self.wait:
            viol += np.maximum(0.0, e[v] - arr_v)
        new_b = s_v + w[v] + T[v, b]
        isend = b == end
        old_b = np.where(isend, self.rret[k], self.tstart[b])
        shift = new_b - old_b
        ms = np.where(isend, self.rend[k], self.mshift[b])
        viol += np.maximum(0.0, shift - np.maximum(ms, 0.0))
        dtravel = T[a, v] + T[v, b] - T[a, b]
        screen = self.a * dtravel + self.alpha * viol
        if self.b > 0:
            mk = self.makespan()
            screen += self.b * np.maximum(0.0, old_b + np.maximum(shift, 0.0) - mk) * isend
        L = min(self.L_exact, len(screen))
        if L < len(screen):
            top = np.argpartition(screen, L - 1)[:L]
            top = top[np.argsort(screen[top], kind="stable")]
        else:
            top = np.argsort(screen, kind="stable")
        best = None
        mk_now = self.makespan() if self.b > 0 else 0.0
        seen: set[tuple[int, int]] = set()
        for c in top:
            kk, bb = int(k[c]), int(b[c])
            p = len(self.routes[kk]) if bb == end else int(self.pos[bb])
            if (kk, p) in seen:
                continue
            seen.add((kk, p))
            old = self.routes[kk]
            new = old[:p] + [v] + old[p:]
            ev = self.evaluate(np.asarray(new, dtype=np.int64))
            delta = self.a * (ev.travel - self.rtravel[kk]) + self.alpha * (ev.tw - self.rtw[kk])
            if self.b > 0:
                delta += self.b * (max(mk_now, ev.ret) - mk_now)
            if self.has_conf:
                delta += self.beta * (self.cross(ev.nodes, ev.start, kk) - self._cross_route(kk))
            if best is None or delta < best[0] - 1e-12:
                best = (delta, kk, new, ev)
        _, kk, new, ev = best
        self.set_route(kk, new, ev)
        return kk

    def _cross_route(self, k: int) -> float:
        val = self._cross_cache.get(k)
        if val is None:
            r = self.routes[k]
            val = self.cross(np.asarray(r, dtype=np.int64), self.tstart[np.asarray(r, dtype=np.int64)], k) if r else 0.0
            self._cross_cache[k] = val
        return val

    def route_cost(self, k: int) -> float:
        """Penalised cost contribution of route k alone (travel, window, its cross overlap)."""
        return self.a * self.rtravel[k] + self.alpha * self.rtw[k] + self.beta * self._cross_route(k)

    # ------------------------------------------------------------ local search
    def two_opt(self, k: int, max_moves: int = 4, tries: int = 6) -> None:
        """Segment reversals in route ``k`` that lower its penalised cost (exact re-check)."""
        for _ in range(max_moves):
            r = self.routes[k]
            m = len(r)
            if m < 3:
                return
            S = np.empty(m + 2, dtype=np.int64)
            S[0], S[1:m + 1], S[m + 1] = 0, r, self.end
            T = self.T
            c = T[S[:-1], S[1:]]
            D = T[S[:-1, None], S[None, :-1]] + T[S[1:, None], S[None, 1:]] - c[:, None] - c[None, :]
            D = np.triu(D, k=2)
            cand = np.flatnonzero(D.ravel() < -1e-9)
            if len(cand) == 0:
                return
            if len(cand) > tries:
                cand = cand[np.argpartition(D.ravel()[cand], tries - 1)[:tries]]
            cand = cand[np.argsort(D.ravel()[cand], kind="stable")]
            base = self.route_cost(k)
            done = False
            for c_ in cand:
                p, q = divmod(int(c_), m + 1)
                new = r[:p] + r[p:q][::-1] + r[q:]
                ev = self.evaluate(np.asarray(new, dtype=np.int64))
                cost = self.a * ev.travel + self.alpha * ev.tw
                if self.has_conf:
                    cost += self.beta * self.cross(ev.nodes, ev.start, k)
                if self.b > 0:
                    others = [self.rret[j] for j in range(self.K) if j != k and self.routes[j]]
                    mk_old = max([self.rret[k], *others])
                    cost += self.b * (max([ev.ret, *others]) - mk_old)
                if cost < base - 1e-9:
                    self.set_route(k, new, ev)
                    done = True
                    break
            if not done:
                return

    # ------------------------------------------------------------ ruin
    def ruin(self, q: int) -> list[int]:
        rng = self.rng
        ops = ["string", "random"]
        probs = [0.7, 0.3]
        _, hit = self.total_overlap()
        if len(hit):
            ops.append("conflict")
            probs = [0.45, 0.15, 0.4]
        op = ops[int(rng.choice(len(ops), p=probs))]
        removed: list[int] = []
        new_routes: dict[int, list[int]] = {}
        if op == "string":
            mean_len = max(1.0, self.n / self.K)
            lmax = int(max(1, min(10, round(mean_len))))
            c = int(rng.integers(1, self.n + 1))
            for u in [c, *self.neigh[c].tolist()]:
                if len(removed) >= q:
                    break
                k = int(self.rob[u])
                if k < 0 or k in new_routes:
                    continue
                r = self.routes[k]
                ell = int(rng.integers(1, min(lmax, len(r)) + 1))
                start = int(self.pos[u]) - int(rng.integers(0, ell))
                start = min(max(start, 0), len(r) - ell)
                removed += r[start:start + ell]
                new_routes[k] = r[:start] + r[start + ell:]
        else:
            if op == "random":
                picks = (rng.choice(self.n, size=min(q, self.n), replace=False) + 1).tolist()
            else:
                nodes = np.unique(self.pairs[hit].ravel())
                rng.shuffle(nodes)
                picks = []
                for u in nodes[: max(1, q // 2)].tolist():
                    picks.append(u)
                    if rng.random() < 0.5:
                        s = int(self.succ[u])
                        if s != self.end:
                            picks.append(s)
                picks = list(dict.fromkeys(picks))[:q]
            drop = set(picks)
            for u in picks:
                k = int(self.rob[u])
                if k >= 0 and k not in new_routes:
                    new_routes[k] = [x for x in self.routes[k] if x not in drop]
            removed = picks
        self.unassign(removed)
        for k, r in new_routes.items():
            self.touched.add(k)
            self.set_route(k, r)
        return removed

    # ------------------------------------------------------------ recreate
    def recreate(self, removed: list[int]) -> None:
        rng = self.rng
        pool = list(removed)
        for k in range(self.K):
            if self.routes[k] or not pool:
                continue
            # hand the empty route the removed node that is cheapest alone (paper p1)
            best = None
            for v in pool:
                ev = self.evaluate(np.array([v], dtype=np.int64))
                cost = self.a * ev.travel + self.alpha * ev.tw
                if self.has_conf:
                    cost += self.beta * self.cross(ev.nodes, ev.start, k)
                if best is None or cost < best[0]:
                    best = (cost, v, ev)
            _, v, ev = best
            pool.remove(v)
            self.touched.add(k)
            self.set_route(k, [v], ev)
        order = int(rng.integers(0, 3))
        arr = np.array(pool, dtype=np.int64)
        if order == 0:
            rng.shuffle(arr)
        elif order == 1:
            arr = arr[np.argsort(-self.T[0, arr] + 1e-9 * rng.random(len(arr)), kind="stable")]
        else:
            arr = arr[np.argsort(self.l[arr] + 1e-9 * rng.random(len(arr)), kind="stable")]
        for v in arr.tolist():
            k = self.insert(v)
            self.touched.add(k)

    # ------------------------------------------------------------ construction
    def construct(self) -> None:
        n, K = self.n, self.K
        # farthest-point seeds: far from the depot and from each other
        dmin = self.T[0, 1:n + 1].copy()
        seeds = []
        for _ in range(K):
            v = int(np.argmax(dmin)) + 1
            seeds.append(v)
            dmin = np.minimum(dmin, self.T[v, 1:n + 1])
            dmin[v - 1] = -1.0
            dmin[np.array(seeds) - 1] = -1.0
        for k, v in enumerate(seeds):
            self.set_route(k, [v])
        rest = np.setdiff1d(np.arange(1, n + 1), seeds)
        rest = rest[np.argsort(-self.T[0, rest], kind="stable")]
        for v in rest.tolist():
            self.insert(v)
        for k in range(K):
            self.two_opt(k)

    def feasible(self, comp) -> bool:
        return comp[2] == 0.0 and comp[3] == 0.0 and all(self.routes) and not (self.rob[1:self.n + 1] < 0).any()


def solve_heuristic(
    instance: Instance,
    *,
    scheme: str = "ca",
    time_limit: float | None = None,
    seed: int = 0,
    threads: int = 1,
    objective: str = "travel_time",
    weights: tuple[float, float] = (1.0, 0.0),
    iterations: int | None = None,
    temperature: tuple[float, float] = (0.3, 0.01),
    max_remove: int | None = None,
    **_: object,
) -> Result:
    """MP-CA (``scheme="ca"``) or MP-CUA (``"cua"``) by ruin-and-recreate LNS (module docstring).

    Args:
        time_limit: wall-clock seconds; the best plan found by then is returned.
        seed: random seed; with ``iterations`` and no ``time_limit`` the run is deterministic.
        threads: ignored (the search is single-threaded).
        objective: ``travel_time``, ``makespan`` or ``weighted`` (``weights=(a, b)``).
        iterations: number of ruin-and-recreate iterations (default :data:`DEFAULT_ITERATIONS`
            when no ``time_limit`` is given, else unlimited).
        temperature: start and end annealing temperature, as fractions of the mean arc cost.
        max_remove: largest number of nodes removed per iteration (default ``clip(0.15 n, 4, 30)``).

    Returns:
        A :class:`Result` with status ``feasible`` and the best valid plan, or
        ``time_limit_no_solution`` when no feasible plan was found within the budget.
    """
    if scheme not in ("ca", "cua"):
        raise ValueError(f"heuristic: unknown scheme {scheme!r}; use 'ca' or 'cua'")
    if objective not in ("travel_time", "makespan", "weighted"):
        raise ValueError(f"heuristic: unknown objective {objective!r}")
    if iterations is not None and (isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 0):
        raise ValueError(f"heuristic: iterations must be a whole number >= 0, got {iterations!r}")
    if iterations is None and time_limit is None:
        iterations = DEFAULT_ITERATIONS
    t_begin = time.perf_counter()
    rng = np.random.default_rng(seed)
    S = _Search(instance, scheme, objective, weights, rng)
    S.touched = set()
    S.construct()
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
    qmax = int(max_remove) if max_remove else int(np.clip(round(0.15 * n), 4, 30))
    qmax = max(1, min(qmax, n))
    qmin = min(2, qmax)
    mean_arc = max(comp[0] / (n + instance.robots), 1e-9)
    t_hi, t_lo = temperature[0] * mean_arc, max(temperature[1] * mean_arc, 1e-12)
    it = 0
    accepted = 0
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
        old = {k: list(r) for k, r in enumerate(S.routes)}
        q = int(rng.integers(qmin, qmax + 1))
        removed = S.ruin(q)
        S.recreate(removed)
        for k in sorted(S.touched):
            S.two_opt(k, max_moves=2)
        new_comp = S.components()
        new = S.penalised(new_comp)
        if new < cur - temp * math.log(max(rng.random(), 1e-300)):
            comp, cur = new_comp, new
            accepted += 1
            record(comp)
        else:
            back = [v for k in S.touched for v in S.routes[k]]
            S.unassign(back)
            for k in sorted(S.touched):
                S.set_route(k, old[k])
        # adapt penalties on the current solution
        S.alpha = min(S.alpha * 1.05, 1e6) if comp[2] > 0 else max(S.alpha / 1.02, 1.0)
        if S.has_conf:
            S.beta = min(S.beta * 1.05, 1e6) if comp[3] > 0 else max(S.beta / 1.02, 0.5)
        cur = S.penalised(comp)
        it += 1
    runtime = time.perf_counter() - t_begin
    stats = {"iterations": it, "accepted": accepted, "first_feasible_s": first_feasible,
             "history": history, "build_time_s": build_time}
    from .. import __version__ as version

    if best_routes is None:
        return Result(Status.TIME_LIMIT_NO_SOLUTION, scheme, "heuristic-lns", version, None, None, None,
                      runtime, build_time, None,
                      f"no feasible plan found in {it} iterations ({runtime:.2f} s)", objective, stats)
    plan = Plan.from_routes(instance, best_routes)
    problems = validate(instance, plan, scheme)
    if problems:  # pragma: no cover - would be a bug in the search's bookkeeping
        return Result(Status.ERROR, scheme, "heuristic-lns", version, None, None, None, runtime, build_time,
                      None, "internal error: best plan fails validation: " + "; ".join(map(str, problems[:3])),
                      objective, stats)
    travel = plan.travel_time(instance)
    if objective == "travel_time":
        obj = travel
    elif objective == "makespan":
        obj = plan.makespan()
    else:
        obj = float(weights[0]) * travel + float(weights[1]) * plan.makespan()
    return Result(Status.FEASIBLE, scheme, "heuristic-lns", version, obj, None, None, runtime, build_time, plan,
                  f"best of {it} ruin-and-recreate iterations", objective, stats)
