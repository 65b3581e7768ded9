"""The LNS moves on a :class:`~.state.SearchState`: ruin (string, related, random, route and
conflict removal), recreate (exact cheapest insertion), 2-opt, 2-opt*, the route local search
and the double-bridge kick. Their compiled parts are in :mod:`.kernels`; the design and its
measurements are in ``docs/design/lns.md``. Optional tasks and pickup–delivery pairs go through
:mod:`.rules` (only on instances that have them)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from . import rules
from .params import RUIN_OPERATORS
from .state import SearchState

__all__ = [
    "best_insert",
    "insert",
    "two_opt",
    "route_ls",
    "bridge",
    "two_opt_star",
    "ruin",
    "recreate",
    "keep_busy",
    "RUIN_TABLE",
    "RuinOperator",
]

#: The kick's repair: route local search moves and evaluations per position of its window.
_KICK_LS_MOVES, _KICK_LS_EVALS = 4, 40


# ------------------------------------------------------------ recreate
def best_insert(S: SearchState, v: int, skip_k: int = -1) -> tuple[int, int, float, float, float]:
    """Cheapest position of ``v`` (:func:`.kernels.best_insert`): (route, position, cost,
    Δviolation, Δoverlap); route −1 if there is none (every route skipped)."""
    reduc, mk = _insert_bounds(S)
    return S.kern.best_insert(v, S.alpha, S.beta, mk, reduc, S.blink, S.noise, S.max_eval, skip_k)


def _insert_bounds(S: SearchState) -> tuple[float, float]:
    """What an insertion's pruning needs: the largest reduction of penalties still possible
    (the current violation and overlap, and the soft windows' lateness cost) and the makespan
    (0 when it costs nothing)."""
    reduc = S.alpha * float(S.rtw.sum()) + S.beta * S.ov + 1e-9
    if S.soft:
        reduc += S.lateness_cost()
    return reduc, S.makespan() if S.b > 0 else 0.0


def insert(S: SearchState, v: int) -> int:
    """Insert ``v`` at its cheapest position (:func:`.kernels.insert`); returns its route."""
    reduc, mk = _insert_bounds(S)
    k, dov = S.kern.insert(v, S.alpha, S.beta, mk, reduc, S.blink, S.noise, S.max_eval)
    S.ov = max(0.0, S.ov + dov)
    return int(k)  # −1: no robot may serve v (it stays unassigned; the state is infeasible)


def _alone_costs(S: SearchState, k: int, pool: list[int]) -> list[tuple[float, int]]:
    """Penalised cost of each node of ``pool`` served alone by the empty route ``k``, cheapest
    first (:func:`.kernels.alone_costs`)."""
    m = len(pool)
    S.st.tmp2[:m] = pool
    S.kern.alone_costs(k, m, S.alpha, S.beta, S.makespan() if S.b > 0 else 0.0)
    return sorted(zip(S.st.buf2[:m].tolist(), pool))


def _fill_empty_routes(S: SearchState, pool: list[int]) -> None:
    """Every robot serves a node (paper p1): hand each empty route the node of ``pool`` that
    gains most from being alone (alone cost minus its best insertion elsewhere), taken out of
    ``pool`` (with shift rules a node or a whole pair, :func:`.rules.fill_route`)."""
    order: list[int] = list(range(S.K))
    if S.mixed:  # a mixed fleet: robots differ, so which one chooses first matters: vary it
        order = S.rng.permutation(S.K).tolist()
    for k in order:
        if S.rlen[k] or not pool:
            continue
        if S.has_rules:
            rules.fill_route(S, k, pool)
            continue
        mine = pool if S.allowed is None else [v for v in pool if S.allowed[k, v]]
        if not mine:  # nothing robot k may serve was removed: recreate takes one from a longer route
            continue
        best = None
        for cost, v in _alone_costs(S, k, mine)[: S.params.recreate.empty_route_candidates]:
            if len(pool) > 1 and int((S.rlen > 0).sum()) > 0:
                other = best_insert(S, v, skip_k=k)
                if other[0] >= 0:
                    cost -= other[2]
            if S.noise > 0:
                cost += S.noise * S.rng.random()
            if best is None or cost < best[0]:
                best = (cost, v)
        assert best is not None  # pool is not empty and params.recreate.empty_route_candidates >= 1
        v = best[1]
        pool.remove(v)
        S.touched.add(k)
        S.set_route(k, [v])


def _steal_pair(S: SearchState, k: int) -> None:
    """:func:`_steal` of a pair: the empty route ``k`` takes a random pair it may serve from a
    route of three or more nodes (none: the route stays empty)."""
    ok = [
        q
        for q, (p, d) in enumerate(zip(S.pair_p.tolist(), S.pair_d.tolist()))
        if S.rob[p] >= 0
        and S.rob[p] == S.rob[d]
        and S.rlen[S.rob[p]] >= 3
        and (S.allowed is None or (S.allowed[k, p] and S.allowed[k, d]))
    ]
    if not ok:
        return
    q = ok[int(S.rng.integers(0, len(ok)))]
    p, d = int(S.pair_p[q]), int(S.pair_d[q])
    rules.take_out(S, [p, d])
    S.touched.add(k)
    S.set_route(k, [p, d])


def _steal(S: SearchState, k: int) -> None:
    """Mixed fleet: give the empty route ``k`` a random node it may serve from a route of two or
    more nodes (none: the route stays empty, the state infeasible — the penalised cost does not
    see an empty route, so one left empty would let the search settle on infeasible states).
    A pair node is not taken alone: with none left, a whole pair (:func:`_steal_pair`)."""
    mine = _mine(S, k)
    cands = _longer_singles(S, mine)
    if not cands:
        if S.has_pairs:
            _steal_pair(S, k)
        if S.rlen[k] == 0:
            _swap_alone(S, k, mine)
        return
    _take(S, k, cands)


def _mine(S: SearchState, k: int) -> np.ndarray:
    """The visit nodes robot ``k`` may serve."""
    return np.arange(1, S.n + 1) if S.allowed is None else np.flatnonzero(S.allowed[k, 1 : S.n + 1]) + 1


def _longer_singles(S: SearchState, mine: np.ndarray) -> list[int]:
    """The nodes of ``mine`` outside pairs served on routes of two or more (taking one leaves
    its route busy)."""
    return [int(v) for v in mine if S.rob[v] >= 0 and S.rlen[S.rob[v]] >= 2 and S.mate[v] < 0]


def _take(S: SearchState, k: int, cands: list[int]) -> None:
    """The empty route ``k`` takes a random node of ``cands`` (each on a route of two or more)."""
    v = int(cands[int(S.rng.integers(0, len(cands)))])
    j = int(S.rob[v])
    rest = [u for u in S.route(j) if u != v]
    S.unassign([v])
    S.touched.update((j, k))
    S.set_route(j, rest)
    S.set_route(k, [v])


def _steal_from_longer(S: SearchState, j: int) -> None:
    """The empty route ``j`` takes a random single node it may serve from a route of two or more."""
    cands = _longer_singles(S, _mine(S, j))
    if cands:
        _take(S, j, cands)


def _swap_alone(S: SearchState, k: int, mine: np.ndarray) -> None:
    """Mixed fleet, nothing to steal: the empty route ``k`` takes the only node ``v`` of a
    route ``j`` whose robot can serve something else: a unit of the unserved nodes
    (:func:`.rules.fill_route`; e.g. a dropped pair ``k``'s robot may not serve), else a node
    of a longer route (:func:`_steal`) — a robot that may serve only ``v`` gets it. Tried in
    random order; none: the route stays empty (the state infeasible)."""
    unserved = (np.flatnonzero(S.rob[1 : S.n + 1] < 0) + 1).tolist()
    alone = [int(v) for v in mine if S.rob[v] >= 0 and S.rlen[S.rob[v]] == 1 and S.mate[v] < 0]
    for i in S.rng.permutation(len(alone)).tolist():
        v = alone[i]
        j = int(S.rob[v])
        S.unassign([v])
        S.set_route(j, [])
        S.set_route(k, [v])  # k is no longer empty: j does not steal it back
        if unserved:
            rules.fill_route(S, j, list(unserved))
        if not S.rlen[j]:
            _steal_from_longer(S, j)
        if S.rlen[j]:
            S.touched.update((j, k))
            return
        S.unassign([v])  # robot j can serve nothing else: undo
        S.set_route(k, [])
        S.set_route(j, [v])


def keep_busy(S: SearchState) -> None:
    """Shift rules: every robot serves a node (p1) after :func:`.rules.settle` or
    :func:`.rules.repair` too: an empty route takes a unit of the unserved nodes
    (:func:`.rules.fill_route`), else a node or a pair from a longer route (:func:`_steal`).
    The penalised cost does not see an empty route, so the search would not refill it."""
    empty = np.flatnonzero(S.rlen == 0).tolist()
    if not empty:
        return
    for k in empty:
        unserved = (np.flatnonzero(S.rob[1 : S.n + 1] < 0) + 1).tolist()
        rules.fill_route(S, int(k), unserved)
        if S.rlen[k] == 0:
            _steal(S, int(k))
    S.ov = S.total_overlap()


def _place(S: SearchState, v: int) -> int:
    """Recreate's insertion of ``v`` under the shift rules (:mod:`.rules`): a pair node with its
    partner (taken out first if it is served), an optional node only where it is worth its
    penalty, any other at its cheapest position. Returns the route (−1: not inserted, or
    already inserted with its partner)."""
    c = int(S.mate[v]) if S.has_pairs else -1
    if c >= 0:
        if S.rob[v] >= 0:  # inserted with its partner already
            return -1
        if S.rob[c] >= 0:
            rules.take_out(S, [c])
            S.ov = S.total_overlap()
        return rules.insert_pair(S, v, c) if S.pick[v] else rules.insert_pair(S, c, v)
    if S.penalty[v] < np.inf:
        return rules.insert_optional(S, v)
    return insert(S, v)


def recreate(S: SearchState, removed: list[int]) -> None:
    """Reinsert ``removed``: first one node into each empty route, the rest at their cheapest
    positions in random, far-first or deadline order. Past ``S.stop_at`` (the time limit) each
    insertion evaluates one position only, so the iteration ends cheaply. With optional tasks
    the dropped ones are re-tried too (:func:`.rules.retry_pool`), and pair nodes and optional
    nodes are inserted by :func:`_place`."""
    rng = S.rng
    pool = rules.retry_pool(S, removed) if S.has_optional else list(removed)
    _fill_empty_routes(S, pool)
    S.ov = S.total_overlap()
    order = int(rng.integers(0, 3))
    arr = np.array(pool, dtype=np.int64)
    if order == 0:
        rng.shuffle(arr)
    elif order == 1:
        arr = arr[np.argsort(-S.T[0, arr] + 1e-9 * rng.random(len(arr)), kind="stable")]
    else:
        arr = arr[np.argsort(S.close[arr] + 1e-9 * rng.random(len(arr)), kind="stable")]
    max_eval = S.max_eval
    for v in arr.tolist():
        if time.perf_counter() > S.stop_at:  # past the time limit: finish the iteration cheaply
            S.max_eval = 1
        k = _place(S, v) if S.has_rules else insert(S, v)
        if k >= 0:
            S.touched.add(k)
    S.max_eval = max_eval
    if S.mixed:  # a robot none of the removed nodes suited: it takes one from a longer route (p1)
        for k in np.flatnonzero(S.rlen == 0).tolist():
            _steal(S, int(k))
        S.ov = S.total_overlap()


# ------------------------------------------------------------ local search
def two_opt(S: SearchState, k: int, max_moves: int, tries: int, span: int) -> None:
    """Up to ``max_moves`` best-of-``tries`` improving reversals (at most ``span`` nodes) of route ``k``."""
    for _ in range(max_moves):
        mk_others = S.makespan(k) if S.b > 0 else 0.0
        if not S.kern.two_opt(k, S.alpha, S.beta, mk_others, tries, span):
            return
        S.apply(k)


def route_ls(
    S: SearchState,
    k: int,
    max_moves: int,
    max_evals: int,
    lo: int = 0,
    hi: int | None = None,
    work: float | None = None,
) -> int:
    """Or-opt and neighbour-list 2-opt inside route ``k`` (:func:`.kernels.route_ls`); re-times it.
    The exact evaluations are also capped so that their estimated work (route length plus
    the conflict lists of the nodes served while another robot is busy, per evaluation)
    stays within ``work`` operations (default ``params.local_search.ls_work``)."""
    m = int(S.rlen[k])
    if m < 3:
        return 0
    mk_others = S.makespan(k) if S.b > 0 else 0.0
    moves = S.kern.route_ls(
        k,
        S.alpha,
        S.beta,
        mk_others,
        lo,
        m if hi is None else hi,
        max_moves,
        max_evals,
        S.params.local_search.ls_work if work is None else work,
    )
    if moves:
        S.apply(k)
    return int(moves)


def bridge(S: SearchState) -> bool:
    """Double-bridge kick (iterated local search, Martin–Otto–Felten) on a route of at least
    ``kick_min_nodes`` nodes, picked with probability proportional to its length: segments B
    and C of A·B·C·D are swapped inside a window of ``kick_span`` positions, a change no
    2-opt or or-opt move makes in one step, then :func:`route_ls` repairs the region around
    the window. Returns False if no route is long enough."""
    rng = S.rng
    long_k = np.flatnonzero(S.rlen >= S.params.local_search.kick_min_nodes)
    if len(long_k) == 0:
        return False
    k = int(long_k[rng.choice(len(long_k), p=S.rlen[long_k] / S.rlen[long_k].sum())])
    r = S.route(k)
    m = len(r)
    span = min(m, S.params.local_search.kick_span)
    lo = int(rng.integers(0, m - span + 1))
    p1, p2, p3 = sorted((lo + rng.choice(span - 1, size=3, replace=False) + 1).tolist())
    S.touched.add(k)
    S.set_route(k, r[:p1] + r[p2:p3] + r[p1:p2] + r[p3:])
    route_ls(S, k, _KICK_LS_MOVES * span, _KICK_LS_EVALS * span, lo - span, lo + 2 * span)
    return True  # S.ov is resynchronised by the caller's components(), as after 2-opt


def two_opt_star(S: SearchState, k1: int, k2: int, tries: int) -> bool:
    """Apply the best improving tail exchange between routes ``k1`` and ``k2`` (exact re-check)."""
    if k1 == k2 or S.rlen[k1] == 0 or S.rlen[k2] == 0:
        return False
    mk_others = S.makespan(k1, k2) if S.b > 0 else 0.0
    p1, p2 = S.kern.two_opt_star(k1, k2, S.alpha, mk_others, tries)
    if p1 < 0:
        return False
    r1, r2 = S.route(k1), S.route(k2)
    check = S.has_conf or S.has_rate or S.has_pairs  # the kernel screened travel, windows, makespan only
    before = S.penalised(S.components()) if check else 0.0
    S.set_route(k1, r1[:p1] + r2[p2:])
    S.set_route(k2, r2[:p2] + r1[p1:])
    if check and S.penalised(S.components()) >= before - 1e-9:
        S.unassign(S.R[k1, : S.rlen[k1]])
        S.unassign(S.R[k2, : S.rlen[k2]])
        S.set_route(k1, r1)
        S.set_route(k2, r2)
        S.ov = S.total_overlap()
        return False
    S.touched.update((k1, k2))
    return True


# ------------------------------------------------------------ ruin
def _strings(S: SearchState, c: int, q: int, removed: list[int], new_routes: dict[int, list[int]]) -> None:
    """String removal around ``c``: from each route near ``c`` (not yet cut) a string of
    consecutive nodes through the nearest node of that route, until ``q`` nodes are removed."""
    rng = S.rng
    lmax = int(max(1, min(S.params.ruin.max_string, round(S.n / S.K))))
    for u in [c, *S.neigh[c].tolist()]:
        if len(removed) >= q:
            break
        k = int(S.rob[u])
        if k < 0 or k in new_routes:
            continue
        r = S.route(k)
        ell = int(rng.integers(1, min(lmax, len(r)) + 1))
        start = int(S.pos[u]) - int(rng.integers(0, ell))
        start = min(max(start, 0), len(r) - ell)
        removed.extend(r[start : start + ell])
        new_routes[k] = r[:start] + r[start + ell :]


def _route_and_strings(S: SearchState, q: int, removed: list[int], new_routes: dict[int, list[int]]) -> None:
    """(Part of) a whole route, then strings of the routes around it."""
    rng = S.rng
    k = int(rng.integers(0, S.K))
    r = S.route(k)
    if not r:  # an empty route (a mixed fleet that could not fill it): strings elsewhere
        _strings(S, int(rng.integers(1, S.n + 1)), q, removed, new_routes)
        return
    cut = min(len(r), max(q, 1))
    start = int(rng.integers(0, len(r) - cut + 1))
    removed.extend(r[start : start + cut])
    new_routes[k] = r[:start] + r[start + cut :]
    _strings(S, int(removed[0]), q, removed, new_routes)


def _related(S: SearchState, q: int) -> list[int]:
    """Shaw removal: ``q`` of the ``2q`` nodes closest to a random seed in space and in window."""
    rng = S.rng
    c = int(rng.integers(1, S.n + 1))
    idx = np.arange(1, S.n + 1)
    rel = S.T[c, idx] / S.tmax + (np.abs(S.e[idx] - S.e[c]) + np.abs(S.close[idx] - S.close[c])) / S.wscale
    near = idx[np.argsort(rel, kind="stable")[: min(S.n, 2 * q)]]
    return rng.choice(near, size=min(q, len(near)), replace=False).tolist()


def _conflicting(S: SearchState, q: int, ncoll: int) -> list[int]:
    """Up to ``q`` nodes of the colliding pairs (``q // 2`` of them, each maybe with its successor)."""
    rng = S.rng
    hit = S.st.coll[:ncoll]
    nodes = np.unique(np.concatenate([S.pi[hit], S.pj[hit]]))
    rng.shuffle(nodes)
    picks = []
    for u in nodes[: max(1, q // 2)].tolist():
        picks.append(u)
        if rng.random() < S.params.ruin.conflict_successor:
            k = int(S.rob[u])
            p = int(S.pos[u])
            if p + 1 < S.rlen[k]:
                picks.append(int(S.R[k, p + 1]))
    return list(dict.fromkeys(picks))[:q]


def _string_removal(S: SearchState, q: int, ncoll: int) -> tuple[list[int], dict[int, list[int]]]:
    """SISR's string removal around a random seed node."""
    removed: list[int] = []
    new_routes: dict[int, list[int]] = {}
    _strings(S, int(S.rng.integers(1, S.n + 1)), q, removed, new_routes)
    return removed, new_routes


def _route_removal(S: SearchState, q: int, ncoll: int) -> tuple[list[int], dict[int, list[int]]]:
    """A piece of a random route, then strings around its first node."""
    removed: list[int] = []
    new_routes: dict[int, list[int]] = {}
    _route_and_strings(S, q, removed, new_routes)
    return removed, new_routes


def _dropped(S: SearchState, removed: list[int]) -> tuple[list[int], dict[int, list[int]]]:
    """``removed`` and the routes without them."""
    drop = set(removed)
    new_routes: dict[int, list[int]] = {}
    for u in removed:
        k = int(S.rob[u])
        if k >= 0 and k not in new_routes:
            new_routes[k] = [x for x in S.route(k) if x not in drop]
    return removed, new_routes


def _random_removal(S: SearchState, q: int, ncoll: int) -> tuple[list[int], dict[int, list[int]]]:
    """``q`` nodes drawn uniformly."""
    return _dropped(S, (S.rng.choice(S.n, size=min(q, S.n), replace=False) + 1).tolist())


def _related_removal(S: SearchState, q: int, ncoll: int) -> tuple[list[int], dict[int, list[int]]]:
    """Shaw removal (:func:`_related`)."""
    return _dropped(S, _related(S, q))


def _conflict_removal(S: SearchState, q: int, ncoll: int) -> tuple[list[int], dict[int, list[int]]]:
    """Nodes of the ``ncoll`` colliding pairs (:func:`_conflicting`)."""
    return _dropped(S, _conflicting(S, q, ncoll))


#: A ruin operator: ``(state, about how many nodes, colliding pairs) -> (removed nodes, the
#: changed routes without them)``.
RuinOperator = Callable[[SearchState, int, int], tuple[list[int], dict[int, list[int]]]]
#: The ruin operators by name (``Ruin.weights`` / ``Ruin.weights_conflict`` draw them by
#: these names, in this order: :data:`~.params.RUIN_OPERATORS`).
RUIN_TABLE: dict[str, RuinOperator] = {
    "string": _string_removal,
    "related": _related_removal,
    "random": _random_removal,
    "route": _route_removal,
    "conflict": _conflict_removal,
}
assert tuple(RUIN_TABLE) == RUIN_OPERATORS, "the table and the params' operator names must agree"


def ruin(S: SearchState, q: int) -> list[int]:
    """Remove about ``q`` nodes by one operator of :data:`RUIN_TABLE`, drawn by the params'
    ``ruin.weights`` (``ruin.weights_conflict`` while pairs collide); returns them."""
    ncoll = S.kern.colliding() if S.has_conf else 0
    names, probs = S.params.ruin.draw(bool(ncoll))
    op = names[int(S.rng.choice(len(names), p=probs))]
    removed, new_routes = RUIN_TABLE[op](S, q, ncoll)
    if S.has_pairs:  # a pair leaves whole
        rules.with_partners(S, removed, new_routes)
    S.unassign(removed)
    for k, r in new_routes.items():
        S.touched.add(k)
        S.set_route(k, r)
    S.ov = S.total_overlap()
    return removed
