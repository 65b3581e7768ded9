"""Pricing for the column generation: a shortest path with resource constraints over ng-routes.

The routes priced are those of the capacity-free VRPTW relaxation (:mod:`.network`): from the
start depot through visit nodes to the end depot, on arcs :func:`~beamroute.solvers.bounds.usable_arcs`
keeps, service starting at ``max(e_j, arrival)`` (waiting allowed: a relaxation of no-wait
too) and no later than the node's latest start. A label is ``(node, time, reduced cost,
memory)``; the memory is the ng-route set (Baldacci, Mingozzi and Roberti, 2011): a route may
not return to node ``j`` while ``j`` is in its memory, and on entering node ``i`` the memory
keeps only the nodes of ``i``'s neighbourhood ``N_i`` (its nearest nodes, itself included).
Every elementary route is an ng-route, so the minimum reduced cost over ng-routes is a lower
bound on the minimum over elementary ones — which is what the Lagrangian bound needs.

Dominance (exact for ng-routes): at one node, label A dominates B when ``t_A ≤ t_B``,
``c_A ≤ c_B`` and ``memory_A ⊆ memory_B``. Labels are extended in order of time (a heap), so
the search is a label-setting one; ``deadline`` stops it (the result is then not exact and
must not be used for a bound).
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass, field

import numpy as np

from .network import Network

__all__ = ["Pricing", "ng_neighbourhoods", "price"]


@dataclass
class Pricing:
    """One pricing round's outcome.

    Attributes:
        exact: the search ran to the end: ``min_cost`` is the minimum reduced cost over every
            ng-route (else it stopped at the deadline and ``min_cost`` means nothing).
        min_cost: the least ``Σ T − Σ π`` over the routes seen (the Lagrangian bound's term).
        routes: up to ``max_routes`` distinct routes (visit nodes) of most negative reduced
            cost below ``threshold``, most negative first.
        labels: labels created.
    """

    exact: bool
    min_cost: float
    routes: list[tuple[int, ...]] = field(default_factory=list)
    labels: int = 0


def ng_neighbourhoods(net: Network, size: int) -> list[int]:
    """Bit masks ``N_i`` (bit ``j`` for visit node ``j``; index 0 unused): node ``i`` and its
    ``size − 1`` nearest visit nodes by the travel time both ways."""
    n = net.n
    masks = [0] * (n + 1)
    if n == 0:
        return masks
    T = net.travel[1 : n + 1, 1 : n + 1]
    d = np.where(np.isfinite(T), T, np.inf) + np.where(np.isfinite(T.T), T.T, np.inf)
    for i in range(n):
        d[i, i] = -1.0  # itself first
        order = np.argsort(d[i], kind="stable")[: max(1, size)]
        m = 0
        for j in order:
            m |= 1 << (int(j) + 1)
        masks[i + 1] = m
    return masks


def price(net: Network, duals: np.ndarray, ng: list[int], *, threshold: float, max_routes: int,
          deadline: float | None = None) -> Pricing:
    """Search every ng-route for the least reduced cost ``Σ_arcs T − Σ_visits π``.

    Args:
        net: the routing network (arcs, times, windows).
        duals: ``[n + 1]`` the cover rows' duals ``π`` (index 0 unused).
        ng: the neighbourhoods of :func:`ng_neighbourhoods`.
        threshold: routes of reduced cost below it are returned as columns.
        max_routes: at most this many routes are returned.
        deadline: a ``time.perf_counter()`` value at which to give up (result not exact).
    """
    n, end = net.n, net.n + 1
    T, w, e, hi, succ = net.travel, net.service, net.opens, net.latest, net.succ
    pi = [0.0, *(float(v) for v in duals[1:])]
    l_node: list[int] = [0]
    l_t: list[float] = [net.start]
    l_c: list[float] = [0.0]
    l_m: list[int] = [0]
    l_par: list[int] = [-1]
    alive: list[bool] = [True]
    bucket: list[list[int]] = [[] for _ in range(n + 1)]
    heap: list[tuple[float, int]] = [(net.start, 0)]
    done: list[tuple[float, int]] = []  # (reduced cost, last label)
    best = float("inf")
    popped = 0
    while heap:
        t, lid = heapq.heappop(heap)
        if not alive[lid]:
            continue
        popped += 1
        if deadline is not None and popped % 256 == 0 and time.perf_counter() > deadline:
            return Pricing(False, best, _routes(done, l_node, l_par, max_routes), len(l_node))
        i, c, m = l_node[lid], l_c[lid], l_m[lid]
        Ti, ti = T[i], t + w[i]
        for j in succ[i]:
            arrive = ti + Ti[j]
            if j == end:
                if arrive <= hi[end]:
                    rc = c + Ti[j]
                    if rc < best:
                        best = rc
                    if rc < threshold:
                        done.append((rc, lid))
                continue
            if (m >> j) & 1:
                continue
            tj = arrive if arrive > e[j] else e[j]
            if tj > hi[j]:
                continue
            cj = c + Ti[j] - pi[j]
            mj = (m & ng[j]) | (1 << j)
            bj = bucket[j]
            dominated = False
            for k in bj:
                if l_t[k] <= tj and l_c[k] <= cj and not (l_m[k] & ~mj):
                    dominated = True
                    break
            if dominated:
                continue
            keep = []
            for k in bj:
                if tj <= l_t[k] and cj <= l_c[k] and not (mj & ~l_m[k]):
                    alive[k] = False
                else:
                    keep.append(k)
            new = len(l_node)
            keep.append(new)
            bucket[j] = keep
            l_node.append(j)
            l_t.append(tj)
            l_c.append(cj)
            l_m.append(mj)
            l_par.append(lid)
            alive.append(True)
            heapq.heappush(heap, (tj, new))
    return Pricing(True, best, _routes(done, l_node, l_par, max_routes), len(l_node))


def _routes(done: list[tuple[float, int]], node: list[int], parent: list[int], limit: int) -> list[tuple[int, ...]]:
    """The distinct routes of the most negative completed labels, with their node sequences."""
    done.sort()
    out: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()
    for _, lid in done:
        seq = []
        k = lid
        while k > 0:
            seq.append(node[k])
            k = parent[k]
        route = tuple(reversed(seq))
        if route in seen:
            continue
        seen.add(route)
        out.append(route)
        if len(out) >= limit:
            break
    return out
