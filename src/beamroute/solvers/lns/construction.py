"""The LNS's first solution: a *chain* (K − 1 singletons near the depot, one long route), if that
breaks a window a *parallel sweep* of P robots over angular sectors, and only if no sweep is
feasible a *spread* (farthest-point seeds, then cheapest insertion). Why these shapes, and what
they measured, is in ``docs/design/lns.md``. Every shape is built over ``SearchState.core``:
every visit node, or with pickup–delivery pairs the nodes outside them (the pairs are inserted
afterwards, :func:`.rules.settle`)."""

from __future__ import annotations

import time
from typing import Literal, overload

import numpy as np

from ... import timing
from . import kernels as kn
from .operators import insert, route_ls, two_opt
from .state import Components, SearchState

__all__ = [
    "construct",
    "construct_chain",
    "construct_fleet",
    "construct_parallel",
    "construct_spread",
    "pick_singles",
    "clash",
]

#: Singleton candidates per singleton needed, and beyond that (the nearest nodes to the depot).
_SINGLE_CANDIDATES = (10, 20)
#: The 2-opt of a construction's long routes: at most min(this × nodes, the cap) moves.
_LONG_TWO_OPT_PER_NODE, _LONG_TWO_OPT_CAP, _LONG_TWO_OPT_TRIES = 4, 400, 4
#: The chain's route local search: moves and evaluations per node, and its work cap in
#: multiples of ``params.local_search.ls_work``.
_CHAIN_LS_MOVES, _CHAIN_LS_EVALS, _CHAIN_LS_WORK = 50, 500, 100
#: Construction steps between two looks at the clock (spread insertions, sweep nodes).
_SPREAD_CLOCK, _SWEEP_CLOCK = 16, 32

Entry = tuple[int, float, set]  # a singleton: (node, start, its conflict set)


def clash(S: SearchState, v: int, tv: float, others: list[Entry]) -> bool:
    """Does ``v`` served at ``tv`` collide with one of ``others`` ((node, start, conflict set))?"""
    w = S.w
    for u, tu, nb in others:
        if v in nb and timing.overlap(tv, w[v], tu, w[u]) > kn.EPS:
            return True
    return False


def _single_starts(S: SearchState, count: int) -> tuple[list[int], dict[int, float]]:
    """The visit nodes (of ``S.core``) nearest the depot first, and the start of the nearest ones
    as singletons."""
    n = len(S.core)
    near = S.core[np.argsort(S.T[0, S.core], kind="stable")].tolist()
    single_t: dict[int, float] = {}
    per, extra = _SINGLE_CANDIDATES
    for v in near[: min(n, per * count + extra)] if count > 0 else []:
        S.R[0, 0] = v
        kn.eval_route(S.prob.tm, S.R[0], 1, S.st.buf, 0)  # k given: the one compiled signature
        single_t[v] = float(S.st.buf[0])
    return near, single_t


@overload
def pick_singles(S: SearchState, count: int, sets: Literal[False] = False, rank: int = 0) -> list[int] | None: ...


@overload
def pick_singles(S: SearchState, count: int, sets: Literal[True], rank: int = 0) -> list[Entry] | None: ...


def pick_singles(S: SearchState, count: int, sets: bool = False, rank: int = 0) -> list[int] | list[Entry] | None:
    """``count`` nodes near the depot for one-node routes, nearest first, no two colliding
    (the nearest ones if there are not enough collision-free candidates); with ``sets``, as
    :func:`clash` entries.

    ``rank`` > 0 forces the first pick: the ``rank``-th of the nearest nodes that collide
    pairwise as singletons (under ``sinr`` the nearest node of the rank-th cell around the
    depot), so that the greedy fills another group. ``None`` if there is no such node."""
    near, single_t = _single_starts(S, count)

    def entry(v: int, tv: float) -> Entry:
        return v, tv, set(S.cidx[S.cptr[v] : S.cptr[v + 1]].tolist())

    chosen: list[Entry] = []
    if rank > 0 and count > 0:
        heads: list[Entry] = []  # nodes that collide pairwise as singletons, nearest first
        for v, tv in single_t.items():
            if all(clash(S, v, tv, [h]) for h in heads):
                heads.append(entry(v, tv))
                if len(heads) > rank:
                    break
        if len(heads) <= rank:
            return None
        chosen.append(heads[rank])
    for v, tv in single_t.items():
        if len(chosen) == count:
            break
        if all(v != c[0] for c in chosen) and not clash(S, v, tv, chosen):
            chosen.append(entry(v, tv))
    for v in near:  # not enough collision-free candidates: the nearest ones
        if len(chosen) >= count:
            break
        if all(v != c[0] for c in chosen):
            chosen.append((v, single_t.get(v, 0.0), set()))
    return chosen if sets else [c[0] for c in chosen]


def _chain_order(S: SearchState, chosen: list[Entry]) -> list[int]:
    """Nearest-neighbour order of every node but the singletons; while the singletons are
    being served, the nearest of the ``chain_lookahead`` next nodes that collides with none."""
    w, T = S.w, S.T
    busy_until = max([tu + w[u] for u, tu, _ in chosen], default=-np.inf)
    left = np.zeros(S.n + 2, dtype=bool)
    left[S.core] = True
    left[[u for u, _, _ in chosen]] = False
    chain, u, t = [], 0, S.e0
    for _ in range(len(S.core) - len(chosen)):
        d = np.where(left, T[u], np.inf)
        nxt = int(np.argmin(d))
        if S.has_conf and t + w[u] < busy_until:
            for j in np.argsort(d, kind="stable")[: S.params.construction.chain_lookahead].tolist():
                if not left[j]:
                    break
                if not clash(S, j, timing.next_start(t, w[u], T[u, j], S.e[j], S.wait), chosen):
                    nxt = j
                    break
        t = timing.next_start(t, w[u], T[u, nxt], S.e[nxt], S.wait)
        chain.append(nxt)
        left[nxt] = False
        u = nxt
    return chain


def _long_two_opt(S: SearchState, k: int, m: int) -> None:
    """2-opt of a construction's long route ``k`` of ``m`` nodes (no span limit)."""
    two_opt(S, k, min(_LONG_TWO_OPT_PER_NODE * m, _LONG_TWO_OPT_CAP), _LONG_TWO_OPT_TRIES, m)


def construct_chain(S: SearchState, rank: int = 0) -> bool:
    """K − 1 robots serve one node each near the depot; the last robot chains the rest in
    nearest-neighbour order (then 2-opt and the route local search). Travel-optimal when the
    horizon is long, and free of collisions between robots except at the very start — the
    structure that dense conflict graphs (``sinr``) need. The singletons are picked greedily
    (nearest first) so that no two of them collide, and while they are being served the chain
    takes the nearest node that collides with none of them. ``rank``: see :func:`pick_singles`
    (returns False if that variant does not exist)."""
    n, K = S.n, S.K
    chosen = pick_singles(S, K - 1, sets=True, rank=rank)
    if chosen is None:
        return False
    chain = _chain_order(S, chosen)
    for k, (v, _, _) in enumerate(chosen):
        S.set_route(k, [v])
    S.set_route(K - 1, chain)
    S.ov = S.total_overlap()
    _long_two_opt(S, K - 1, n)
    route_ls(S, K - 1, _CHAIN_LS_MOVES * n, _CHAIN_LS_EVALS * n, work=_CHAIN_LS_WORK * S.params.local_search.ls_work)
    return True


def _sectors(S: SearchState, rest: np.ndarray, P: int) -> np.ndarray:
    """``region[v]``: which of P angular sectors around the depot (equal node counts) node v of
    ``rest`` falls in (−1 for other nodes); the cut starts at the widest angular gap, so that
    no sector wraps around it."""
    ang = np.arctan2(S.xy[rest, 1] - S.xy[0, 1], S.xy[rest, 0] - S.xy[0, 0])
    srt = np.sort(ang)
    gaps = np.diff(np.concatenate([srt, [srt[0] + 2 * np.pi]]))
    cut = srt[(int(np.argmax(gaps)) + 1) % len(srt)]
    rel = np.mod(ang - cut, 2 * np.pi)
    order = rest[np.argsort(rel, kind="stable")]
    region = np.full(S.n + 2, -1, dtype=np.int64)
    for r in range(P):
        region[order[r * len(order) // P : (r + 1) * len(order) // P]] = r
    return region


def _sweep_step(S: SearchState, k: int, u: int, t: float, mine: np.ndarray, others: np.ndarray) -> tuple[int, float]:
    """The node robot ``k`` (at ``u``, done at ``t``) serves next: the nearest of its sector
    ``mine`` that collides with no scheduled node of another robot, else the nearest such of
    ``others``, else the one with the least overlap; and its start."""
    T, w = S.T, S.w
    best_ov, best_j, best_t = np.inf, -1, 0.0
    cands = np.concatenate(
        [mine[np.argsort(T[u, mine], kind="stable")], others[np.argsort(T[u, others], kind="stable")]]
    )
    for j in cands.tolist():
        tj = timing.next_start(t, w[u], T[u, j], S.e[j], S.wait)
        ov = kn.node_cross(j, tj, k, S.tstart, S.rob, w, S.cptr, S.cidx) if S.has_conf else 0.0
        if ov <= kn.EPS:
            return j, tj
        if ov < best_ov:
            best_ov, best_j, best_t = ov, j, tj
    return best_j, best_t


def _sweep(S: SearchState, P: int, rest: np.ndarray, region: np.ndarray, check_time: bool) -> list[list[int]] | None:
    """The P sweeps, built together in time order (robots K − P … K − 1); ``None`` if
    abandoned at ``S.deadline``. Scheduled nodes get their robot and start as they are taken."""
    K, w = S.K, S.w
    left = region >= 0
    routes: list[list[int]] = [[] for _ in range(P)]
    cur_u = [0] * P
    cur_t = [S.e0] * P
    active = [True] * P
    done = 0
    while done < len(rest):
        if check_time and done % _SWEEP_CLOCK == 0 and time.perf_counter() > S.deadline:
            return None
        cand = [r for r in range(P) if active[r]]
        if not cand:
            break
        r = min(cand, key=lambda x: (cur_t[x] + w[cur_u[x]], x))
        k = K - P + r
        mine = np.flatnonzero(left & (region == r))
        if len(mine) == 0:
            active[r] = False
            continue
        pick, pick_t = _sweep_step(S, k, cur_u[r], cur_t[r], mine, np.flatnonzero(left & (region != r)))
        routes[r].append(pick)
        S.rob[pick] = k
        S.tstart[pick] = pick_t
        left[pick] = False
        cur_u[r], cur_t[r] = pick, pick_t
        done += 1
    return routes


def construct_parallel(S: SearchState, P: int, check_time: bool = True) -> bool:
    """K − P robots serve one node each near the depot (picked as in :func:`construct_chain`);
    P robots sweep P angular sectors around the depot (equal node counts) in parallel, built
    together in time order: the robot whose route ends earliest takes the next node, the
    nearest node of its sector whose service interval collides with no node already
    scheduled for another robot (a farther node when the near ones all collide — under no
    waiting the detour is the only way to shift a service in time). Every pair of nodes
    is checked when the later of the two is scheduled, so the result is collision-free
    unless no sector node at all is collision-free (then the nearest is taken and LNS
    repairs it). This is the shape a dense conflict graph (``sinr``) needs when the
    horizon is too short for one long route (n = 1000, 5 000 s of service in 3 600 s).
    The 2-opt afterwards runs with a high overlap penalty (``sweep_beta``), so it does not
    trade a collision for travel. Returns False if it was abandoned at ``S.deadline`` (or
    there are fewer than P nodes left for the sweeps)."""
    K = S.K
    P = max(1, min(P, K, len(S.core)))
    singles = pick_singles(S, K - P)
    assert singles is not None  # only a rank > 0 can find no first pick
    rest = np.setdiff1d(S.core, np.array(singles, dtype=np.int64))
    if len(rest) < P:
        return False
    for k, v in enumerate(singles):
        S.set_route(k, [v])
    routes = _sweep(S, P, rest, _sectors(S, rest, P), check_time)
    if routes is None:
        return False
    for r in range(P):
        S.set_route(K - P + r, routes[r])
    S.ov = S.total_overlap()
    beta = S.beta
    S.beta = max(beta, S.params.construction.sweep_beta)  # the 2-opt below must not trade a collision for travel
    for r in range(P):
        _long_two_opt(S, K - P + r, len(routes[r]))
    S.beta = beta
    return True


def construct_spread(S: SearchState, check_time: bool = True) -> bool:
    """Farthest-point seeds (far from the depot and each other), then far-first insertion.
    Returns False if it was abandoned at ``S.deadline``."""
    K, p, core = S.K, S.params, S.core
    dmin = S.T[0, core].copy()
    seeds: list[int] = []
    for _ in range(min(K, len(core))):
        x = int(np.argmax(dmin))
        v = int(core[x])
        seeds.append(v)
        dmin = np.minimum(dmin, S.T[v, core])
        dmin[np.isin(core, seeds)] = -1.0
    for k, v in enumerate(seeds):
        S.set_route(k, [v])
    S.ov = S.total_overlap()
    rest = np.setdiff1d(core, seeds)
    rest = rest[np.argsort(-S.T[0, rest], kind="stable")]
    for q, v in enumerate(rest.tolist()):
        if check_time and q % _SPREAD_CLOCK == 0 and time.perf_counter() > S.deadline:
            return False
        insert(S, v)
    for k in range(K):
        two_opt(S, k, p.construction.spread_two_opt_moves, p.local_search.two_opt_tries, p.local_search.two_opt_span)
    return True


def _fleet_seeds(S: SearchState) -> list[int]:
    """One node per robot of a mixed fleet (``S.allowed``), no two alike: robots with the fewest
    allowed nodes first, each its allowed node farthest from its start; if that greedy strands a
    robot, a maximum bipartite matching. 0: a robot with no node of its own."""
    assert S.allowed is not None
    TK, n, core = S.prob.tm.TK, S.n, S.core
    allowed = S.allowed[:, core]
    seeds = [0] * S.K
    taken = np.zeros(n + 1, dtype=bool)
    for k in np.argsort(allowed.sum(axis=1), kind="stable").tolist():
        cand = core[np.flatnonzero(allowed[k] & ~taken[core])]
        if len(cand) == 0:
            break
        row = TK[k if len(TK) > 1 else 0, 0]
        v = int(cand[np.argmax(row[cand])])
        seeds[k], taken[v] = v, True
    else:
        return seeds
    from scipy.sparse import csr_matrix  # lazy: only for a stranded robot of a mixed fleet
    from scipy.sparse.csgraph import maximum_bipartite_matching  # lazy: as above

    match = maximum_bipartite_matching(csr_matrix(allowed.astype(np.int8)), perm_type="column")
    return [int(core[c]) if c >= 0 else 0 for c in match.tolist()]


def construct_fleet(S: SearchState, check_time: bool = True) -> bool:
    """A mixed fleet with task lists: one seed node per robot (:func:`_fleet_seeds`), then
    far-first cheapest insertion (each node only into routes of robots that may serve it) and
    2-opt. Returns False if it was abandoned at ``S.deadline``."""
    p = S.params
    seeds = _fleet_seeds(S)
    for k, v in enumerate(seeds):
        if v:
            S.set_route(k, [v])
    S.ov = S.total_overlap()
    rest = np.setdiff1d(S.core, [v for v in seeds if v])
    rest = rest[np.argsort(-S.T[0, rest], kind="stable")]
    for q, v in enumerate(rest.tolist()):
        if check_time and q % _SPREAD_CLOCK == 0 and time.perf_counter() > S.deadline:
            return False
        insert(S, v)
    for k in range(S.K):
        two_opt(S, k, p.construction.spread_two_opt_moves, p.local_search.two_opt_tries, p.local_search.two_opt_span)
    return True


def _key(S: SearchState, comp: Components) -> tuple[bool, float]:
    """Ranks candidates: feasible (no violation, no overlap) first, then cheapest penalised."""
    return not (comp[2] == 0.0 and comp[3] == 0.0), S.penalised(comp)


def _best_chain(S: SearchState, comp: Components) -> None:
    """With conflicts, the chain built ``chain_variants`` times, its singletons from another
    group of pairwise-colliding nodes each time; the cheapest that fits the windows is kept."""
    best_chain = (S.penalised(comp), S.snapshot())
    for rank in range(1, S.params.construction.chain_variants):
        if time.perf_counter() > S.deadline:
            break
        S.reset()
        if not construct_chain(S, rank):
            break
        comp = S.components()
        if comp[2] == 0.0 and S.penalised(comp) < best_chain[0]:
            best_chain = (S.penalised(comp), S.snapshot())
    S.restore(best_chain[1])


def _fallbacks(S: SearchState, comp: Components) -> None:
    """The chain broke a window: parallel sweeps for P = 2, 3, … (up to the first P whose plan
    is feasible and costs more than a smaller P's), the spread only if none is feasible; the
    best candidate (:func:`_key`) is kept."""
    best = (_key(S, comp), S.snapshot())
    for P in range(2, min(S.K, S.params.construction.max_sweeps) + 1):
        S.reset()
        if not construct_parallel(S, P):
            break
        key = _key(S, S.components())
        if key < best[0]:
            best = (key, S.snapshot())
        elif not best[0][0] and not key[0]:
            break  # feasible, but dearer than a smaller P's feasible plan
    if best[0][0]:
        S.reset()
        if construct_spread(S) and _key(S, S.components()) < best[0]:
            return
    S.restore(best[1])


def construct(S: SearchState) -> None:
    """:func:`construct_chain`; if that breaks a window (the horizon is too short for one
    long route), :func:`construct_parallel` with P = 2, 3, … robots sweeping in parallel, and
    :func:`construct_spread` only if none of those is feasible (abandoned at ``S.deadline``);
    the cheapest in penalised cost is kept. A chain late on soft windows is
    compared with the sweeps the same way (lateness cost in the penalised cost).

    With conflicts, the chain is built ``chain_variants`` times, its singletons started from a
    different group of pairwise-colliding nodes near the depot each time (under ``sinr``: a
    different one of the depot's cells), and the cheapest variant is kept: which cell the
    extra robots serve decides where the long route can start, and no single rule wins.

    A mixed fleet whose robots may not serve every node gets :func:`construct_fleet` instead
    (the shapes above hand nodes to robots without asking)."""
    if S.allowed is not None:
        if not construct_fleet(S):  # abandoned at the deadline: finish it without the clock
            S.reset()
            construct_fleet(S, check_time=False)
        S.ov = S.total_overlap()
        return
    if S.K >= 1 and len(S.core) > S.K:
        construct_chain(S)
        comp = S.components()
        if comp[2] == 0.0 and comp[5] == 0.0:  # the chain fits the windows; LNS repairs the few early overlaps
            if S.has_conf and S.K > 1:
                _best_chain(S, comp)
            return
        _fallbacks(S, comp)
    else:
        construct_spread(S, check_time=False)
        S.ov = S.total_overlap()
