"""The state of one LNS search (:class:`SearchState`): the instance as kernel arrays, the routes
and their times, the adaptive penalties and the penalised cost's components (with the shift
rules: the optional tasks' drop penalties and the pickup–delivery pairs' ride violation)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...instance import Instance
from ...objective import Objective, rate_pairs
from .kernels import NO_MATRIX, Kernels, Problem, State, Timing
from .params import LNSParams

__all__ = ["SearchState", "Components"]

#: ``(travel, makespan, window violation, overlap)`` of a state, seconds, for ``rate_aware``
#: the weighted overlap (Mbit; 0 otherwise), the soft windows' lateness cost
#: (:func:`~beamroute.objective.lateness_cost`, objective units; 0 without soft windows), the
#: drop cost (the penalties of the unserved optional tasks, :func:`~beamroute.objective.drop_cost`,
#: objective units; 0 without optional tasks) and the ride violation (s past the pairs'
#: ``max_ride_s``; 0 without pairs).
Components = tuple[float, float, float, float, float, float, float, float]


def _conflict_csr(pairs: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(cptr, cidx)``: the conflict pairs as a symmetric CSR adjacency over nodes 0..n+1."""
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    dst = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(src, kind="stable")
    cidx = np.ascontiguousarray(dst[order])
    cptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n + 2))]).astype(np.int64)
    return cptr, cidx


def _rate_arrays(inst: Instance, objective: Objective) -> dict[str, Any]:
    """The :class:`Problem` fields of ``rate_aware`` (λ > 0): the weighted pairs as lists and as a
    symmetric CSR with the weights aligned; empty arrays (``has_rate`` False) otherwise."""
    if objective.kind == "rate_aware" and objective.rate_weight > 0:
        rp = rate_pairs(inst, objective.interference, objective.radio_map, objective.weights_fading)
        pairs, wts = np.asarray(rp.pairs, dtype=np.int64).reshape(-1, 2), np.asarray(rp.weights_mbps, dtype=float)
    else:
        pairs, wts = np.zeros((0, 2), np.int64), np.zeros(0)
    rptr, ridx = _conflict_csr(pairs, inst.n)
    src = np.concatenate([pairs[:, 0], pairs[:, 1]])
    rwt = np.concatenate([wts, wts])[np.argsort(src, kind="stable")]
    return dict(
        has_rate=len(pairs) > 0,
        rho=float(objective.rate_weight),
        ri=_frozen(np.ascontiguousarray(pairs[:, 0])),
        rj=_frozen(np.ascontiguousarray(pairs[:, 1])),
        rw=_frozen(np.ascontiguousarray(wts)),
        rptr=_frozen(rptr),
        ridx=_frozen(ridx),
        rwt=_frozen(np.ascontiguousarray(rwt, dtype=np.float64)),
    )


def _neighbours(T: np.ndarray, n: int, count: int) -> np.ndarray:
    """``[n + 2, G]``: the ``G = min(count, n − 1)`` nearest visit nodes of each visit node."""
    G = min(count, n - 1)
    neigh = np.zeros((n + 2, max(G, 0)), dtype=np.int64)
    for lo in range(0, n if G > 0 else 0, 512):  # in row blocks: memory O(512 n)
        hi = min(n, lo + 512)
        D = T[1 + lo : 1 + hi, 1 : n + 1].copy()
        D[np.arange(hi - lo), np.arange(lo, hi)] = np.inf
        neigh[1 + lo : 1 + hi] = np.argsort(D, axis=1, kind="stable")[:, :G] + 1
    return neigh


def _search_costs(objective: Objective, params: LNSParams) -> tuple[float, float]:
    """``(a, b)`` of the search cost ``a·travel + b·makespan``: the objective's coefficients,
    with a small travel weight under ``makespan`` that breaks ties between equal makespans."""
    a, b = objective.coefficients
    if objective.kind == "makespan":
        a = params.penalties.makespan_tie_weight
    return float(a), float(b)


def _frozen(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a``: every :class:`Problem` array is read-only, so that every
    instance gives the bundle the same numba type (one compiled overload per kernel, the one
    ``warm_up`` compiled, whether or not the instance's own arrays are read-only)."""
    v = a.view()
    v.flags.writeable = False
    return v


def _problem(inst: Instance, scheme: str, objective: Objective, params: LNSParams) -> Problem:
    """The kernels' static arrays for ``inst`` (conflicts only under MP-CA), read-only."""
    n = inst.n
    T = np.ascontiguousarray(inst.travel, dtype=np.float64)
    w = np.ascontiguousarray(inst.all_service, dtype=np.float64)
    win = inst.all_windows
    pairs = np.asarray(inst.conflicts, dtype=np.int64).reshape(-1, 2) if scheme == "ca" else np.zeros((0, 2), np.int64)
    has_conf = len(pairs) > 0
    cptr, cidx = _conflict_csr(pairs, n)
    pi, pj = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    cm = NO_MATRIX
    # the insertions' time index needs a dense conflict matrix (n² bytes, an eighth of the travel
    # matrix), worth it when a node has many conflicts
    rc = params.recreate
    if has_conf and 2.0 * len(pairs) / max(n, 1) >= rc.time_index_min_degree and n <= rc.time_index_max_n:
        cm = np.zeros((n + 2, n + 2), dtype=np.bool_)
        cm[pi, pj] = True
        cm[pj, pi] = True
    a, b = _search_costs(objective, params)
    e, l = np.ascontiguousarray(win[:, 0], dtype=np.float64), np.ascontiguousarray(win[:, 1], dtype=np.float64)
    tm = Timing(
        T=_frozen(T),
        w=_frozen(w),
        e=_frozen(e),
        l=_frozen(l),
        e0=float(inst.depot_window[0]),
        l0=float(inst.depot_window[1]),
        wait=bool(inst.allow_wait),
        end=n + 1,
        TK=_frozen(_robot_travel(inst, T)),
        **_soft_arrays(inst, l),
        warp=bool(inst.allow_wait and params.penalties.time_warp),
    )
    allowed = inst.allowed
    return Problem(
        tm=tm,
        a=a,
        b=b,
        has_conf=has_conf,
        pi=_frozen(pi),
        pj=_frozen(pj),
        cptr=_frozen(cptr),
        cidx=_frozen(cidx),
        neigh=_frozen(_neighbours(T, n, params.ruin.neighbours)),
        cm=cm if cm is NO_MATRIX else _frozen(cm),
        has_index=cm is not NO_MATRIX,
        wmax=float(w[1 : n + 1].max()) if n else 0.0,
        wmean=float(w[1 : n + 1].mean()) if n else 0.0,
        degree=2.0 * len(pairs) / max(n, 1),
        restricted=allowed is not None,
        allowed=_frozen(np.ones((1, 1), dtype=np.bool_) if allowed is None else np.ascontiguousarray(allowed)),
        **_rate_arrays(inst, objective),
        **_pair_arrays(inst),
    )


def _pair_arrays(inst: Instance) -> dict[str, Any]:
    """The :class:`Problem` fields of the pickup–delivery pairs: ``mate`` (the other node of a
    node's pair, −1: none), ``pick`` (the node is a pickup) and ``rmax`` (at a pickup its ride
    limit, s; ``inf`` elsewhere and without a limit); ``has_pairs`` False without pairs."""
    n = inst.n
    mate = np.full(n + 2, -1, dtype=np.int64)
    pick = np.zeros(n + 2, dtype=np.bool_)
    rmax = np.full(n + 2, np.inf)
    for pd in inst.pickup_delivery:
        mate[pd.pickup], mate[pd.delivery] = pd.delivery, pd.pickup
        pick[pd.pickup] = True
        if pd.max_ride_s is not None:
            rmax[pd.pickup] = float(pd.max_ride_s)
    return dict(has_pairs=bool(inst.pickup_delivery), mate=_frozen(mate), pick=_frozen(pick), rmax=_frozen(rmax))


def _soft_arrays(inst: Instance, l: np.ndarray) -> dict[str, Any]:
    """The :class:`Timing` fields of soft windows: ``lw`` the cost per second late
    (0 at hard windows and the depot) and ``ls`` the soft closes (``l`` is ``inf`` there,
    :attr:`~beamroute.instance.Instance.all_windows`); without soft windows ``soft`` is False,
    ``lw`` zeros and ``ls`` the closes ``l`` themselves."""
    if inst.late_weight is None:
        return dict(soft=False, lw=_frozen(np.zeros(inst.n + 2)), ls=_frozen(l))
    lw = np.concatenate([[0.0], inst.late_weight, [0.0]]).astype(np.float64)
    ls = l.copy()
    ls[1 : inst.n + 1] = inst.windows[:, 1]
    return dict(soft=True, lw=_frozen(lw), ls=_frozen(np.ascontiguousarray(ls)))


def _robot_travel(inst: Instance, T: np.ndarray) -> np.ndarray:
    """``Timing.TK``: ``[K, n + 2, n + 2]`` every robot's travel matrix (a mixed fleet), or
    ``T[None]`` (``[1, n + 2, n + 2]``, no copy) when every robot drives the shared one."""
    if all(inst.robot_travel(k) is inst.travel for k in range(inst.robots)):
        return T[None]
    return np.ascontiguousarray(np.stack([inst.robot_travel(k) for k in range(inst.robots)]), dtype=np.float64)


def _state(n: int, K: int, e0: float, n_pairs: int) -> State:
    """An empty search state: every route empty, no node served."""
    tstart = np.full(n + 2, np.nan)
    tstart[0] = e0
    return State(
        R=np.zeros((K, n + 1), dtype=np.int64),
        rlen=np.zeros(K, dtype=np.int64),
        tstart=tstart,
        rob=np.full(n + 2, -1, dtype=np.int64),
        pos=np.zeros(n + 2, dtype=np.int64),
        rtravel=np.zeros(K),
        rtw=np.zeros(K),
        rlc=np.zeros(K),
        rret=np.full(K, e0),
        ovn=np.zeros(n + 2),
        sfx=np.zeros((K, n + 2)),
        ts=np.zeros(n + 2),
        tn=np.zeros(n + 2, dtype=np.int64),
        loc=np.zeros(n + 2, dtype=np.int64),
        coll=np.zeros(max(n_pairs, 1), dtype=np.int64),
        buf=np.zeros(n + 2),
        buf2=np.zeros(n + 2),
        tmp=np.zeros(n + 2, dtype=np.int64),
        tmp2=np.zeros(n + 2, dtype=np.int64),
        dtr=np.zeros(n + K + 2),
        ck=np.zeros(n + K + 2, dtype=np.int64),
        cp=np.zeros(n + K + 2, dtype=np.int64),
        rn=np.zeros(n + 2),
        tv=np.zeros(n + 2),
        rrv=np.zeros(K),
        pk=np.full(n + 2, np.nan),
    )


class SearchState:
    """One search: :attr:`prob` (the kernels' :class:`~.kernels.Problem`), :attr:`st` (their
    :class:`~.kernels.State`: routes, starts, robots, per-route travel / violation / return),
    :attr:`kern` (the entry kernels bound to those two, :class:`~.kernels.Kernels`), the
    penalties α (window violation) and β (overlap) per second, and the running overlap.

    The arrays of both bundles are also attributes (``S.R``, ``S.T``, …: the same objects).
    Search cost: ``a·travel + b·makespan + α·violation + β·overlap`` (:meth:`penalised`), with
    ``(a, b)`` from the objective's coefficients, plus ``ρ·weighted overlap`` (``rate_aware``)
    and the soft windows' lateness cost (a soft window's lateness is no violation, it
    is a part of the objective, weighted 1 as in :meth:`~beamroute.objective.Objective.value`),
    plus the drop cost of the unserved optional tasks (objective units) and ``α·ride violation``
    of the pickup–delivery pairs (:mod:`.rules`).
    """

    def __init__(self, inst: Instance, scheme: str, objective: Objective, params: LNSParams, rng: np.random.Generator):
        self.rng, self.params, self.objective_spec = rng, params, objective
        n, K = inst.n, inst.robots
        self.n, self.K, self.end = n, K, n + 1
        self.prob = P = _problem(inst, scheme, objective, params)
        self.st = S = _state(n, K, P.tm.e0, len(P.pi))
        self.kern = Kernels(P, S)
        self.T, self.w, self.e, self.l, self.e0, self.l0, self.wait = P.tm[:7]
        self.a, self.b, self.has_conf, self.pi, self.pj = P.a, P.b, P.has_conf, P.pi, P.pj
        self.has_rate, self.rho = P.has_rate, P.rho
        self.cptr, self.cidx, self.neigh, self.wmax = P.cptr, P.cidx, P.neigh, P.wmax
        self.cm = P.cm if P.cm is not NO_MATRIX else None
        self.allowed = inst.allowed  # bool [K, n + 2] (a mixed fleet's task lists) or None
        self.mixed = not inst.is_homogeneous  # robots differ (speed, start or tasks): route k is robot k's
        self.R, self.rlen, self.tstart, self.rob, self.pos = S.R, S.rlen, S.tstart, S.rob, S.pos
        self.rtravel, self.rtw, self.rret, self.rlc = S.rtravel, S.rtw, S.rret, S.rlc
        self.soft = P.tm.soft  # soft windows: per-route lateness cost rlc in the search cost
        # the windows' closes for relatedness and deadline order: a soft window's own close, not inf
        self.close = P.tm.ls if self.soft else self.l
        self.xy = np.vstack([inst.depot_xy, inst.xy, inst.depot_xy]).astype(np.float64)
        self.alpha = params.penalties.alpha_start  # window-violation penalty per second
        self.beta = params.penalties.beta_start  # overlap penalty per second
        self.ov = 0.0  # running total overlap (resynchronised every iteration)
        self.touched: set[int] = set()
        self.blink = 0.0
        self.noise = 0.0
        self.max_eval = params.recreate.max_eval
        self.deadline = math.inf  # construction: give up the slow candidates after this
        self.stop_at = math.inf  # search: the time limit (the last iteration ends cheaply)
        # relatedness scale for Shaw removal: distance and window differences
        self.tmax = max(float(self.T.max()), 1e-9)
        self.wscale = max(float(np.ptp(self.e[1 : n + 1])), float(np.ptp(self.close[1 : n + 1])), 1e-9)
        self._shift_rules(inst)

    def _shift_rules(self, inst: Instance) -> None:
        """The shift rules the search plans itself (:mod:`.rules`): ``penalty`` (``[n + 2]`` drop
        penalty per node, objective units; ``inf``: mandatory, and at the depot), the optional
        nodes and their penalties, the mandatory nodes, the pairs (``pair_p`` / ``pair_d``
        their pickups and deliveries, ``mate`` / ``pick`` as :class:`~.kernels.Problem`), and
        ``core``: the nodes the construction's shapes are built over (every visit node; with
        pairs the nodes outside them, unless those are too few to give every robot one)."""
        n = self.n
        self.penalty = np.full(n + 2, np.inf)
        if inst.penalty is not None:
            self.penalty[1 : n + 1] = inst.penalty
        self.has_optional = inst.penalty is not None
        self.opt_nodes = np.flatnonzero(np.isfinite(self.penalty)).astype(np.int64)
        self.opt_pen = self.penalty[self.opt_nodes]
        self.mand_nodes = np.flatnonzero(np.isinf(self.penalty[: n + 1]))[1:].astype(np.int64)  # not the depot
        self.has_pairs = bool(self.prob.has_pairs)
        self.mate, self.pick = self.prob.mate, self.prob.pick
        self.pair_p = np.array([pd.pickup for pd in inst.pickup_delivery], dtype=np.int64)
        self.pair_d = np.array([pd.delivery for pd in inst.pickup_delivery], dtype=np.int64)
        self.has_rules = self.has_optional or self.has_pairs
        self.core = np.arange(1, n + 1, dtype=np.int64)
        if self.has_pairs:
            single = np.flatnonzero(self.mate[1 : n + 1] < 0).astype(np.int64) + 1
            if len(single) > self.K:
                self.core = single

    # ------------------------------------------------------------ routes
    def route(self, k: int) -> list[int]:
        return self.R[k, : self.rlen[k]].tolist()

    def set_route(self, k: int, nodes: list[int]) -> None:
        m = len(nodes)
        self.R[k, :m] = nodes
        self.rlen[k] = m
        self.apply(k)

    def apply(self, k: int) -> None:
        """Re-time route ``k`` (its nodes' starts, robot, positions; its travel, violation, return)."""
        self.kern.apply_route(k)

    def unassign(self, nodes: ArrayLike) -> None:
        nodes = np.asarray(nodes, dtype=np.int64)
        self.rob[nodes] = -1
        self.tstart[nodes] = np.nan

    def snapshot(self) -> list[list[int]]:
        return [self.route(k) for k in range(self.K)]

    def restore(self, routes: list[list[int]]) -> None:
        """Make ``routes`` (one list of visit nodes per robot, e.g. a :meth:`snapshot`) the state."""
        self.reset()
        for k, r in enumerate(routes):
            self.set_route(k, r)
        self.ov = self.total_overlap()

    def rollback(self, old_R: np.ndarray, old_len: np.ndarray, ov: float) -> None:
        """Put the :attr:`touched` routes back as they were in ``old_R`` / ``old_len`` (copies
        taken before the move), with total overlap ``ov``."""
        for k in self.touched:
            self.unassign(self.R[k, : self.rlen[k]])
        for k in sorted(self.touched):
            self.R[k] = old_R[k]
            self.rlen[k] = old_len[k]
            self.apply(k)
        self.ov = ov

    def reset(self) -> None:
        self.rob[:] = -1
        self.tstart[1:] = np.nan
        self.rlen[:] = 0
        for k in range(self.K):
            self.apply(k)
        self.ov = 0.0

    # ------------------------------------------------------------ cost
    def makespan(self, *exclude: int) -> float:
        """The latest return of a used route, leaving out routes ``exclude`` (``e0`` if none)."""
        used = self.rlen > 0
        if exclude:
            used[list(exclude)] = False
        return float(self.rret[used].max()) if used.any() else self.e0

    def total_overlap(self) -> float:
        if not self.has_conf:
            return 0.0
        return self.kern.total_overlap()[0]

    def total_rate(self) -> float:
        """The weighted overlap of ``rate_aware`` (Mbit; 0 without weighted pairs)."""
        return float(self.kern.total_rate()) if self.has_rate else 0.0

    def lateness_cost(self) -> float:
        """The soft windows' lateness cost of the routes (0.0 without soft windows)."""
        return float(self.rlc.sum()) if self.soft else 0.0

    def drop_cost(self) -> float:
        """The penalties (objective units) of the optional nodes no route serves (0.0 without
        optional tasks)."""
        if not self.has_optional:
            return 0.0
        return float(self.opt_pen[self.rob[self.opt_nodes] < 0].sum())

    def ride_violation(self) -> float:
        """Seconds of ride past the pairs' ``max_ride_s`` over the routes (0.0 without pairs)."""
        return float(self.st.rrv.sum()) if self.has_pairs else 0.0

    def unserved(self) -> int:
        """The mandatory visit nodes no route serves (a dropped optional task is no failure)."""
        if not self.has_optional:
            return self.n - int(self.rlen.sum())
        return int((self.rob[self.mand_nodes] < 0).sum())

    def pairs_intact(self) -> bool:
        """Every pickup–delivery pair on one route with its pickup first, or wholly unserved."""
        if not self.has_pairs:
            return True
        rp, rd = self.rob[self.pair_p], self.rob[self.pair_d]
        return bool(np.all((rp == rd) & ((rp < 0) | (self.pos[self.pair_p] < self.pos[self.pair_d]))))

    def components(self) -> Components:
        self.ov = self.total_overlap()
        return (
            float(self.rtravel.sum()),
            self.makespan(),
            float(self.rtw.sum()),
            self.ov,
            self.total_rate(),
            self.lateness_cost(),
            self.drop_cost(),
            self.ride_violation(),
        )

    def penalised(self, comp: Components) -> float:
        """The search's cost of a state's components: ``a·travel + b·makespan + α·violation +
        β·overlap`` (+ ``ρ·weighted overlap``, the lateness cost, the drop cost and
        ``α·ride violation`` where the instance has them)."""
        travel, mk, tw, ov, rate, late, drop, ride = comp
        cost = self.a * travel + self.b * mk + self.alpha * tw + self.beta * ov
        if self.has_rate:
            cost += self.rho * rate
        cost = cost + late if self.soft else cost
        if self.has_optional:
            cost += drop
        if self.has_pairs:
            cost += self.alpha * ride
        return cost

    def objective(self, comp: Components) -> float:
        """The objective (:meth:`~beamroute.objective.Objective.combine`, plus the soft windows'
        lateness cost and the drop cost as :meth:`~beamroute.objective.Objective.value`) of a
        state's components."""
        travel, mk, _, _, rate, late, drop, _ = comp
        base = self.objective_spec.combine(travel, mk, rate)
        base = base + late if self.soft else base
        return base + drop if self.has_optional else base

    def feasible(self, comp: Components) -> bool:
        """No window violation, no overlap, every robot serving a node and every mandatory node
        served; with pairs also no ride past its limit and no pair split or out of order."""
        if not (comp[2] == 0.0 and comp[3] == 0.0 and bool((self.rlen > 0).all())):
            return False
        if not self.has_rules:
            return int(self.rlen.sum()) == self.n
        return comp[7] == 0.0 and self.unserved() == 0 and self.pairs_intact()

    def adapt_penalties(self, comp: Components) -> None:
        """α and β grow while the current solution breaks windows (or rides too long) / collides
        and shrink to their floors while it does not."""
        p = self.params
        self.alpha = (
            min(self.alpha * p.penalties.penalty_growth, p.penalties.penalty_max)
            if comp[2] > 0 or comp[7] > 0
            else max(self.alpha / p.penalties.penalty_decay, p.penalties.alpha_min)
        )
        if self.has_conf:
            self.beta = (
                min(self.beta * p.penalties.penalty_growth, p.penalties.penalty_max)
                if comp[3] > 0
                else max(self.beta / p.penalties.penalty_decay, p.penalties.beta_min)
            )

    # ------------------------------------------------------------ time index
    def time_index(self) -> tuple[bool, int]:
        """Sort the assigned nodes by start time into ``st.ts`` / ``st.tn`` when that makes the
        insertions' overlap checks cheaper (:func:`~.kernels.time_index`; every insertion
        does this itself). Returns (use it, count)."""
        use, nts = self.kern.time_index()
        return bool(use), int(nts)
