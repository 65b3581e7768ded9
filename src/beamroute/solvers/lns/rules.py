"""The shift rules the LNS plans itself: optional tasks (``Instance.penalty``) and
pickup–delivery pairs (``Instance.pickup_delivery``); the design is in ``docs/design/lns.md``,
"Optional tasks and pickup–delivery pairs".

* An optional node is inserted only when its cheapest insertion costs less (penalised cost)
  than its penalty; otherwise it stays *dropped* (unassigned) and its penalty is part of the
  cost. Dropped nodes join every recreate's pool (:func:`retry_pool`), so they are re-tried
  whenever the routes change.
* A pair is removed and inserted as a whole: its pickup and delivery go to one route, the
  pickup first, at the jointly cheapest positions (:func:`insert_pair`, the kernel
  :func:`~.kernels.pairs.best_insert_pair`); an optional pair is kept only when that costs
  less than both penalties. The local search's moves keep pairs whole; what else can split one
  (the double-bridge kick) or stretch a ride past its limit (an insertion between its nodes) is
  repaired after every move (:func:`repair`): the pair is taken out and inserted again.

Nothing here runs on an instance without these rules.
"""

from __future__ import annotations

import numpy as np

from .kernels import EPS
from .state import SearchState

__all__ = [
    "PAIR_SPAN",
    "insert_optional",
    "insert_pair",
    "fill_route",
    "with_partners",
    "retry_pool",
    "broken_pairs",
    "take_out",
    "repair",
    "settle",
]

#: The joint insertion puts a delivery at most this many positions after its pickup (the
#: positions of a route of m nodes are O(m · span), each timed in O(m) when evaluated).
PAIR_SPAN = 150


def _bounds(S: SearchState, rides: bool) -> tuple[float, float]:
    """``(reduc, makespan)`` of an insertion: the most penalties it can remove (the current
    violation, overlap and lateness cost, with ``rides`` also α·ride violation) and the
    makespan (0 when it costs nothing), as ``operators._insert_bounds``."""
    reduc = S.alpha * float(S.rtw.sum()) + S.beta * S.ov + 1e-9
    if S.soft:
        reduc += S.lateness_cost()
    if rides:
        reduc += S.alpha * S.ride_violation()
    return reduc, S.makespan() if S.b > 0 else 0.0


def insert_optional(S: SearchState, v: int) -> int:
    """Insert the unassigned optional node ``v`` at its cheapest position if that costs less
    than its penalty (:attr:`SearchState.penalty`, objective units); returns the route, −1 when
    ``v`` stays dropped."""
    reduc, mk = _bounds(S, False)
    k, p, cost, _, dov = S.kern.best_insert(v, S.alpha, S.beta, mk, reduc, S.blink, S.noise, S.max_eval, -1)
    if k < 0 or not cost < S.penalty[v]:
        return -1
    S.kern.insert_at(v, k, p)
    S.ov = max(0.0, S.ov + dov)
    return int(k)


def insert_pair(S: SearchState, p: int, d: int) -> int:
    """Insert the unassigned pair (pickup ``p``, delivery ``d``) at its jointly cheapest
    positions (one route, ``p`` first); an optional pair only if that costs less than its two
    penalties. Returns the route, −1 when the pair stays out (dropped, or no robot may serve
    both: a mandatory pair then leaves the state infeasible)."""
    reduc, mk = _bounds(S, True)
    k, i, j, cost, dov = S.kern.best_insert_pair(
        p, d, S.alpha, S.beta, mk, reduc, S.noise, S.max_eval, PAIR_SPAN, -1, -1
    )
    if k < 0 or not cost < S.penalty[p] + S.penalty[d]:
        return -1
    S.kern.insert_at(p, k, i)
    S.kern.insert_at(d, k, j)
    S.ov = max(0.0, S.ov + dov)
    return int(k)


def _elsewhere(S: SearchState, unit: tuple[int, ...], k: int) -> float:
    """The cheapest insertion (penalised cost) of ``unit`` (a node, or a pair pickup first) into
    a route other than ``k``, or its drop penalties when that is cheaper (``inf``: neither)."""
    pen = float(sum(S.penalty[u] for u in unit))
    if not int((S.rlen > 0).sum()):
        return pen
    if len(unit) == 1:
        reduc, mk = _bounds(S, False)
        r = S.kern.best_insert(unit[0], S.alpha, S.beta, mk, reduc, S.blink, S.noise, S.max_eval, k)
        return min(pen, r[2]) if r[0] >= 0 else pen
    reduc, mk = _bounds(S, True)
    r = S.kern.best_insert_pair(*unit, S.alpha, S.beta, mk, reduc, S.noise, S.max_eval, PAIR_SPAN, -1, k)
    return min(pen, r[3]) if r[0] >= 0 else pen


def _units(S: SearchState, k: int, pool: list[int]) -> list[tuple[float, tuple[int, ...]]]:
    """What the empty route ``k`` could serve alone from ``pool``, with its alone cost, cheapest
    first: the nodes outside pairs (:func:`~.kernels.alone_costs`) and the pairs with both
    nodes in ``pool`` (pickup first), all its robot may serve; the ``empty_route_candidates``
    cheapest."""
    allowed = S.allowed
    ok = (lambda v: True) if allowed is None else (lambda v: bool(allowed[k, v]))
    take = S.params.recreate.empty_route_candidates
    singles = [v for v in pool if ok(v) and S.mate[v] < 0]
    out: list[tuple[float, tuple[int, ...]]] = []
    mk = S.makespan() if S.b > 0 else 0.0
    if singles:
        S.st.tmp2[: len(singles)] = singles
        S.kern.alone_costs(k, len(singles), S.alpha, S.beta, mk)
        out += [(c, (v,)) for c, v in sorted(zip(S.st.buf2[: len(singles)].tolist(), singles))[:take]]
    if S.has_pairs:
        inside = set(pool)
        pairs = [(v, int(S.mate[v])) for v in pool if S.pick[v] and int(S.mate[v]) in inside]
        reduc, _ = _bounds(S, True)
        for p, d in [(p, d) for p, d in pairs if ok(p) and ok(d)]:
            r = S.kern.best_insert_pair(p, d, S.alpha, S.beta, mk, reduc, 0.0, 1, PAIR_SPAN, k, -1)
            out.append((r[3], (p, d)))
        out.sort()
    return out[:take]


def fill_route(S: SearchState, k: int, pool: list[int]) -> None:
    """Every robot serves a node (p1), under the shift rules: the empty route ``k`` gets the
    unit of ``pool`` (:func:`_units`: a node, or a pair whole) that gains most from being alone
    — its alone cost minus the cheaper of its best insertion elsewhere and its drop penalties
    (a drop is the other choice of an optional task) — taken out of ``pool``. Nothing when
    ``pool`` holds nothing robot ``k`` may serve (a mixed fleet: recreate steals later)."""
    units = _units(S, k, pool)
    compare = len(units) > 1
    best: tuple[float, tuple[int, ...]] | None = None
    for cost, unit in units:
        alt = _elsewhere(S, unit, k) if compare else np.inf
        if alt < np.inf:
            cost -= alt
        if S.noise > 0:
            cost += S.noise * S.rng.random()
        if best is None or cost < best[0]:
            best = (cost, unit)
    if best is None:
        return
    for u in best[1]:
        pool.remove(u)
    S.touched.add(k)
    S.set_route(k, list(best[1]))


def with_partners(S: SearchState, removed: list[int], new_routes: dict[int, list[int]]) -> None:
    """A ruin takes pairs out whole: the served partners of ``removed``'s pair nodes join it,
    taken out of their routes (``new_routes``: the changed routes, updated in place)."""
    out = set(removed)
    extra = [int(S.mate[u]) for u in removed if S.mate[u] >= 0 and int(S.mate[u]) not in out]
    for c in dict.fromkeys(extra):
        k = int(S.rob[c])
        if k >= 0:
            new_routes[k] = [x for x in new_routes.get(k, S.route(k)) if x != c]
        removed.append(c)


def retry_pool(S: SearchState, removed: list[int]) -> list[int]:
    """``removed`` and every dropped optional node not in it (unassigned, pairs whole): what a
    recreate reinserts, so that a dropped task is re-tried whenever the routes change."""
    out = set(removed)
    dropped = [int(v) for v in S.opt_nodes[S.rob[S.opt_nodes] < 0] if int(v) not in out]
    return list(removed) + dropped


def broken_pairs(S: SearchState) -> np.ndarray:
    """The indices (into ``S.pair_p`` / ``S.pair_d``) of the pairs split between routes, served
    delivery first, half served, or riding past their ``max_ride_s`` (beyond ``EPS``)."""
    p, d = S.pair_p, S.pair_d
    rp, rd = S.rob[p], S.rob[d]
    whole = (rp == rd) & ((rp < 0) | (S.pos[p] < S.pos[d]))
    with np.errstate(invalid="ignore"):  # unserved pairs: NaN starts, never a violation
        late = S.tstart[d] - (S.tstart[p] + S.w[p]) - S.prob.rmax[p] > EPS
    return np.flatnonzero(~whole | (late & (rp >= 0)))


def take_out(S: SearchState, nodes: list[int]) -> None:
    """Take ``nodes`` out of their routes (each route re-timed once; touched) and unassign them."""
    drop = set(nodes)
    for k in sorted({int(S.rob[u]) for u in nodes if S.rob[u] >= 0}):
        S.touched.add(k)
        S.set_route(k, [x for x in S.route(k) if x not in drop])
    S.unassign(nodes)


def _put_back(S: SearchState, pairs: list[tuple[int, int]], homes: list[set[int]]) -> None:
    """Insert the unassigned ``pairs`` again (:func:`insert_pair`), except that a pair whose
    taking out left one of its ``homes`` (the routes it came from) empty goes back there alone,
    pickup first: every robot serves a node (p1), and the penalised cost does not see an
    empty route, so the search would not refill it."""
    for (p, d), home in zip(pairs, homes):
        empty = [k for k in sorted(home) if S.rlen[k] == 0 and (S.allowed is None or S.allowed[k, p] & S.allowed[k, d])]
        if empty:
            S.touched.add(empty[0])
            S.set_route(empty[0], [p, d])
            continue
        k = insert_pair(S, p, d)
        if k >= 0:
            S.touched.add(k)


def repair(S: SearchState) -> int:
    """Take every :func:`broken_pairs` pair out and insert it again as a pair (an optional one
    may stay dropped; :func:`_put_back`); its routes are touched. Returns how many pairs were
    repaired."""
    bad = broken_pairs(S).tolist()
    if not bad:
        return 0
    pairs = [(int(S.pair_p[q]), int(S.pair_d[q])) for q in bad]
    homes = [{int(S.rob[p]), int(S.rob[d])} - {-1} for p, d in pairs]
    take_out(S, [v for pd in pairs for v in pd])
    S.ov = S.total_overlap()
    _put_back(S, pairs, homes)
    S.ov = S.total_overlap()
    return len(bad)


def _keep_or_drop(S: SearchState, v: int) -> None:
    """The served optional node ``v`` (outside pairs, not alone on its route) stays dropped if
    taking it out lowers the penalised cost, its penalty included; else it goes back where it
    was (the same route, re-timed to the same starts)."""
    k, p = int(S.rob[v]), int(S.pos[v])
    before = S.penalised(S.components())
    take_out(S, [v])
    if S.penalised(S.components()) < before:
        return
    S.kern.insert_at(v, k, p)
    S.ov = S.total_overlap()


def settle(S: SearchState) -> None:
    """Make a first solution keep the rules. The construction built its shapes over
    ``S.core`` (the nodes outside pairs): the pairs it left out are inserted jointly, farthest
    from the depot first, an optional pair only where it is worth its penalties
    (:func:`insert_pair`); a served pair that is split, out of order or riding too long (the
    caller's routes, or a construction over every node) is repaired (:func:`repair`). Then
    each served optional node is dropped if that lowers the cost (:func:`_keep_or_drop`).

    Taking a node out of a built schedule re-times the rest of its route (under no waiting
    every later start moves), which can make collisions the construction had avoided; hence
    the pairs are inserted rather than moved, and an optional node that stays is put back
    exactly. The insertions price violation and overlap at ``construction.sweep_beta`` (as the
    parallel sweep's 2-opt), so that they do not trade collisions for travel."""
    alpha, beta = S.alpha, S.beta
    S.alpha = S.beta = max(alpha, beta, S.params.construction.sweep_beta)
    S.ov = S.total_overlap()
    out = [(p, d) for p, d in zip(S.pair_p.tolist(), S.pair_d.tolist()) if S.rob[p] < 0 and S.rob[d] < 0]
    out.sort(key=lambda pd: -max(S.T[0, pd[0]], S.T[0, pd[1]]))
    for p, d in out:
        insert_pair(S, p, d)
    if S.has_pairs:
        repair(S)
    for v in S.opt_nodes.tolist():
        if S.mate[v] < 0 and S.rob[v] >= 0 and S.rlen[S.rob[v]] > 1:
            _keep_or_drop(S, v)
    S.ov = S.total_overlap()
    S.alpha, S.beta = alpha, beta
