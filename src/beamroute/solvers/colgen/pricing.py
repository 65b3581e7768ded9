"""Pricing for the column generation: a shortest path with resource constraints over ng-routes.

The routes priced are those of the capacity-free VRPTW relaxation (:mod:`.network`): from the
start depot through visit nodes to the end depot, on the arcs the network keeps; service
starts at ``max(e_j, arrival)`` (the network lets robots wait), no later than the node's
latest start.

A label is ``(node, time, reduced cost, memory)``; the memory is the **ng-route** set
(Baldacci, Mingozzi and Roberti, 2011): a route may not enter node ``j`` while ``j`` is in its
memory, and on entering ``j`` the memory keeps only the nodes of ``j``'s neighbourhood ``N_j``
(its ``size − 1`` nearest nodes and itself). Every elementary route is an ng-route, so the
least reduced cost over ng-routes is at most the least over elementary ones: the Lagrangian
bound (:mod:`.bound`) built on it stays valid. ``N_j`` holds at most 64 nodes, so a memory is
one ``uint64`` over the positions in ``N_j``.

Dominance at one node: label A dominates B when ``c_A ≤ c_B``, ``memory_A ⊆ memory_B`` and
``t_A ≤ t_B`` (A can wait to B's time). Labels are extended in the order of their time (a binary heap), a label-setting
search compiled with numba (``cache=True``, like the assignment bound's kernel).

Two modes: **exact** (the search above: ``Pricing.exact`` when it ran to the end within its
label budget and its deadline) and **heuristic** (memory left out of the dominance: far fewer labels, still
valid ng-routes as columns, but its minimum says nothing and gives no bound).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .network import Network

__all__ = ["Pricing", "ng_neighbourhoods", "price", "MAX_NG"]

#: the largest ng-neighbourhood (a memory is one 64-bit word over its positions)
MAX_NG = 64


@dataclass
class Pricing:
    """One pricing round's outcome.

    Attributes:
        exact: the exact search ran to the end: ``min_cost`` is the least reduced cost
            ``Σ T − Σ π`` over every ng-route (else it means nothing for a bound).
        min_cost: the least reduced cost over the routes completed.
        routes: up to ``max_routes`` distinct routes (visit nodes) of least reduced cost,
            most negative first.
        labels: labels created.
        work: extensions tried plus labels the dominance scanned (what the time follows).
    """

    exact: bool
    min_cost: float
    routes: list[tuple[int, ...]] = field(default_factory=list)
    labels: int = 0
    work: int = 0


def ng_neighbourhoods(net: Network, size: int) -> tuple[np.ndarray, np.ndarray]:
    """``(nodes [n + 1, s], pos [n + 1, n + 2])``: ``nodes[i]`` node ``i`` first, then its
    ``s − 1`` nearest visit nodes by the travel time both ways (``s = min(size, n, 64)``);
    ``pos[i, j]`` the position of ``j`` in ``nodes[i]`` or −1. Row 0 (the start depot) is empty."""
    n = net.n
    s = max(1, min(size, n, MAX_NG))
    nodes = np.full((n + 1, s), -1, dtype=np.int64)
    pos = np.full((n + 1, n + 2), -1, dtype=np.int64)
    if n == 0:
        return nodes, pos
    T = net.travel[1 : n + 1, 1 : n + 1]
    d = T + T.T
    for i in range(n):
        d[i, i] = -1.0  # itself first
        order = np.argsort(d[i], kind="stable")[:s]
        for p, j in enumerate(order):
            nodes[i + 1, p] = j + 1
            pos[i + 1, j + 1] = p
    return nodes, pos


def price(
    net: Network,
    duals: np.ndarray,
    ng: tuple[np.ndarray, np.ndarray],
    *,
    max_routes: int,
    max_labels: int,
    deadline: float = math.inf,
    heuristic: bool = False,
) -> Pricing:
    """Search the ng-routes for the least reduced cost ``Σ_arcs T − Σ_visits π``.

    Args:
        net: the routing network (arcs, times, windows).
        duals: ``[n + 1]`` the cover rows' duals ``π`` (index 0 unused).
        ng: the neighbourhoods of :func:`ng_neighbourhoods`.
        max_routes: at most this many routes are returned, those of least reduced cost.
        max_labels: the search stops (not exact) after creating this many labels.
        deadline: ... or at this ``time.perf_counter()``: the compiled search runs in chunks of
            :data:`CHUNK_WORK` work (a fraction of a second) and the clock is read between them.
        heuristic: dominance without the memory (columns only, never exact).
    """
    nodes, pos = ng
    pi = np.asarray(duals, dtype=np.float64)
    n = net.travel.shape[0] - 2
    lab = _Labels(max(16, int(max_labels)), n, net.start)
    args = (net.travel, net.arc_ok, np.asarray(net.service), np.asarray(net.opens), np.asarray(net.latest))
    while True:
        _extend(*args, pi, nodes, pos, *lab.arrays, lab.state, CHUNK_WORK, heuristic)
        if lab.state[_DONE] or lab.state[_STOPPED]:
            break
        if time.perf_counter() > deadline:
            lab.state[_STOPPED] = 1
            break
    n_lab, stopped, work = int(lab.state[_COUNT]), bool(lab.state[_STOPPED]), int(lab.state[_WORK])
    if stopped and not heuristic:  # an unfinished exact search proves nothing; its routes are not read
        return Pricing(False, float("inf"), [], n_lab, work)
    rc_end = _closing_costs(net.travel, net.arc_ok, np.asarray(net.service), np.asarray(net.latest), *lab.arrays, n_lab)
    done = rc_end[:n_lab]
    best = float(done.min()) if n_lab and np.isfinite(done).any() else float("inf")
    cand = np.flatnonzero(np.isfinite(done))
    if len(cand) > 4 * max_routes:  # the routes end at distinct labels, some share a node sequence
        cand = cand[np.argpartition(done[cand], 4 * max_routes)[: 4 * max_routes]]
    cand = cand[np.argsort(done[cand], kind="stable")]
    node, parent = lab.arrays[0][:n_lab], lab.arrays[4][:n_lab]
    return Pricing(not stopped and not heuristic, best, _routes(cand, node, parent, max_routes), n_lab, work)


#: work (extensions tried plus labels the dominance scanned) of one compiled chunk of a pricing
#: between two looks at the clock: 5e6 is 0.05–0.2 s on the reference machine
CHUNK_WORK = 5_000_000
# positions in a pricing's state vector
_HEAP, _COUNT, _STOPPED, _DONE, _WORK = 0, 1, 2, 3, 4


class _Labels:
    """A pricing's labels and heap (arrays of ``cap`` entries) and its state vector
    (``int64 [5]``: heap size, labels, stopped, done, work), the root label at the start depot."""

    def __init__(self, cap: int, n: int, start: float) -> None:
        l_node = np.empty(cap, dtype=np.int64)
        l_t, l_c = np.empty(cap), np.empty(cap)
        l_m = np.empty(cap, dtype=np.uint64)
        l_par = np.empty(cap, dtype=np.int64)
        alive = np.empty(cap, dtype=np.bool_)
        nxt = np.full(cap, -1, dtype=np.int64)  # the next label at the same node (a linked list)
        head = np.full(n + 2, -1, dtype=np.int64)
        heap_t, heap_id = np.empty(cap), np.empty(cap, dtype=np.int64)
        l_node[0], l_t[0], l_c[0], l_m[0], l_par[0], alive[0] = 0, start, 0.0, np.uint64(0), -1, True
        heap_t[0], heap_id[0] = start, 0
        self.arrays = (l_node, l_t, l_c, l_m, l_par, alive, nxt, head, heap_t, heap_id)
        self.state = np.array([1, 1, 0, 0, 0], dtype=np.int64)


@njit(cache=True, error_model="numpy")
def _pop(heap_t, heap_id, hn):  # pragma: no cover - compiled
    """Take the earliest entry off the binary heap of ``hn`` entries: ``(time, label, hn − 1)``."""
    t, lid = heap_t[0], heap_id[0]
    hn -= 1
    if hn > 0:  # sift the last entry down from the root
        lt, li = heap_t[hn], heap_id[hn]
        k = 0
        while True:
            c1 = 2 * k + 1
            if c1 >= hn:
                break
            if c1 + 1 < hn and heap_t[c1 + 1] < heap_t[c1]:
                c1 += 1
            if heap_t[c1] >= lt:
                break
            heap_t[k], heap_id[k] = heap_t[c1], heap_id[c1]
            k = c1
        heap_t[k], heap_id[k] = lt, li
    return t, lid, hn


@njit(cache=True, error_model="numpy")
def _push(heap_t, heap_id, hn, t, lid):  # pragma: no cover - compiled
    """Put label ``lid`` of time ``t`` on the heap of ``hn`` entries; returns ``hn + 1``."""
    k = hn
    while k > 0:
        par = (k - 1) // 2
        if heap_t[par] <= t:
            break
        heap_t[k], heap_id[k] = heap_t[par], heap_id[par]
        k = par
    heap_t[k], heap_id[k] = t, lid
    return hn + 1


@njit(cache=True, error_model="numpy")
def _memory(m, i, j, nodes, pos):  # pragma: no cover - compiled
    """The ng-memory on entering ``j`` from ``i`` with memory ``m`` (over ``N_i``'s positions):
    ``j`` itself and the nodes of ``m`` that are in ``N_j``, over ``N_j``'s positions."""
    one = np.uint64(1)
    mj = one  # j itself, position 0 of N_j
    if i > 0:
        for q in range(nodes.shape[1]):
            if (m >> np.uint64(q)) & one:
                pj = pos[j, nodes[i, q]]
                if pj >= 0:
                    mj |= one << np.uint64(pj)
    return mj


@njit(cache=True, error_model="numpy")
def _dominated(j, tj, cj, mj, head, nxt, alive, l_t, l_c, l_m, heuristic):  # pragma: no cover - compiled
    """Is a label ``(tj, cj, mj)`` at ``j`` dominated by one there? Labels it dominates are
    marked dead (and unlinked from ``j``'s list on the way). Returns ``(dominated, scanned)``:
    ``scanned`` the labels looked at, the work of the call."""
    prev = -1
    k = head[j]
    scanned = 0
    while k >= 0:
        scanned += 1
        if not alive[k]:  # unlink labels dominated earlier
            k2 = nxt[k]
            if prev < 0:
                head[j] = k2
            else:
                nxt[prev] = k2
            k = k2
            continue
        if l_t[k] <= tj and l_c[k] <= cj and (heuristic or (l_m[k] & ~mj) == 0):
            return True, scanned
        if tj <= l_t[k] and cj <= l_c[k] and (heuristic or (mj & ~l_m[k]) == 0):
            alive[k] = False
        prev = k
        k = nxt[k]
    return False, scanned


@njit(cache=True, error_model="numpy")
def _extend(
    T,
    arc_ok,
    w,
    e,
    hi,
    pi,
    nodes,
    pos,
    l_node,
    l_t,
    l_c,
    l_m,
    l_par,
    alive,
    nxt,
    head,
    heap_t,
    heap_id,
    state,
    chunk,
    heuristic,
):  # pragma: no cover - compiled
    """The labelling (module docstring), resumed from ``state`` (:class:`_Labels`) for about
    ``chunk`` work: labels are taken off the heap in time order and extended to every node
    they may enter, a label dominated at its node is not kept. It returns between two labels
    (so it can be resumed) once the chunk's work is done, and sets ``done`` when the heap is
    empty or ``stopped`` when the label arrays are full. Work: extensions tried plus labels the
    dominance scanned (the scans grow with the labels at a node, so labels alone do not
    measure the time)."""
    n = T.shape[0] - 2
    cap = l_node.shape[0]
    hn, count, work = state[0], state[1], state[4]
    stop_at = work + chunk
    one = np.uint64(1)
    stopped = False
    while hn > 0 and not stopped and work < stop_at:
        t, lid, hn = _pop(heap_t, heap_id, hn)
        if not alive[lid]:
            continue
        i, c, m = l_node[lid], l_c[lid], l_m[lid]
        for j in range(1, n + 1):
            if not arc_ok[i, j]:
                continue
            if i > 0 and pos[i, j] >= 0 and (m >> np.uint64(pos[i, j])) & one:
                continue  # j is in the memory
            arrive = t + w[i] + T[i, j]
            if arrive > hi[j]:
                continue
            tj = arrive if arrive > e[j] else e[j]
            cj = c + T[i, j] - pi[j]
            mj = _memory(m, i, j, nodes, pos)
            dominated, scanned = _dominated(j, tj, cj, mj, head, nxt, alive, l_t, l_c, l_m, heuristic)
            work += scanned + 1
            if dominated:
                continue
            if count >= cap:
                stopped = True
                break
            l_node[count], l_t[count], l_c[count], l_m[count], l_par[count], alive[count] = j, tj, cj, mj, lid, True
            nxt[count] = head[j]
            head[j] = count
            hn = _push(heap_t, heap_id, hn, tj, count)
            count += 1
    state[0], state[1], state[4] = hn, count, work
    if stopped:
        state[2] = 1
    elif hn == 0:
        state[3] = 1


@njit(cache=True, error_model="numpy")
def _closing_costs(
    T, arc_ok, w, hi, l_node, l_t, l_c, l_m, l_par, alive, nxt, head, heap_t, heap_id, count
):  # pragma: no cover - compiled
    """Per label, the reduced cost of closing its route at the end depot (``inf`` where it cannot)."""
    n = T.shape[0] - 2
    rc_end = np.full(count, np.inf)
    for k in range(1, count):
        i = l_node[k]
        if arc_ok[i, n + 1] and l_t[k] + w[i] + T[i, n + 1] <= hi[n + 1]:
            rc_end[k] = l_c[k] + T[i, n + 1]
    return rc_end


def _routes(cand: np.ndarray, node: np.ndarray, parent: np.ndarray, limit: int) -> list[tuple[int, ...]]:
    """The distinct routes of the labels ``cand`` (best first), as visit-node sequences."""
    out: list[tuple[int, ...]] = []
    seen: set[tuple[int, ...]] = set()
    for lid in cand:
        seq = []
        k = int(lid)
        while k > 0:
            seq.append(int(node[k]))
            k = int(parent[k])
        route = tuple(reversed(seq))
        if route in seen:
            continue
        seen.add(route)
        out.append(route)
        if len(out) >= limit:
            break
    return out
