"""The paper's MILP for MP-CUA and MP-CA as sparse matrices (the model only; the HiGHS run
is :mod:`.milp`).

Variables (paper eq. path, time, col): ``x_ijk`` binary for every arc ``(i, j)`` of
``A = {(i, j): i ≠ n+1, j ≠ 0, i ≠ j}`` and robot k; ``t_i ≥ 0`` for visit nodes;
``z_ij`` binary for both orders of every conflict pair (MP-CA only).

Constraints, exactly as the paper writes them (SPEC §5):

* p1 ``Σ_j x_0jk = 1``, p2 ``Σ_j x_j,n+1,k = 1`` for every k; p3 ``Σ_k Σ_i x_ijk = 1`` for
  every visit node j; p4 flow conservation at every *visit* node and robot (the paper
  writes ``∀ j ∈ V``, which at the depot would contradict p1; we read it as ``V_p``);
* tw1, tw2, tw3, tw_arriv1, tw_arriv2 with big-M, tw4 as bounds on ``t``;
* col1 (``Σ z = ½ Σ h``, redundant with col2 but kept), col2 ``z_ij = 1 − z_ji``,
  col3 ``t_i + w_i ≤ t_j + M(1 − z_ij)``, col4 binary ``z`` — MP-CA only.

Notes on reading the paper: the arc ``(0, n+1)`` (a robot that serves nothing) lies in A but
is excluded by p1/p2 together with "every robot serves a node"; we leave it out. With
``allow_wait`` (SPEC §4, not in the paper) tw_arriv1–2 are dropped.

Every big-M is the tightest value that keeps its row redundant when the binary is off
(computed from the windows and travel times), so it changes no solution. HiGHS runs with
``mip_rel_gap = 0``: "optimal" means proven optimal.

Objectives beyond the paper (``objective="makespan"`` or ``"weighted"``) add one continuous
variable ``C`` ≥ every robot's return time.

Soft windows (``Instance.late_weight``): for every soft node a lateness column
``L_i ≥ 0`` with ``L_i ≥ t_i − l_i``, costing ``late_weight_i`` per second in every objective;
its window close (tw4) is dropped, and in the big-M rows its latest start is the reachable end
:func:`~beamroute.solvers.bounds.latest_starts` (back at the depot by ``l_0``), which no valid
plan exceeds, so every M stays valid and finite.

Mixed fleets (``docs/fleet.md``): the model is robot-indexed already, so robot k's arcs cost
and time at its own travel ``T^k`` (:meth:`~beamroute.instance.Instance.robot_travel`, row 0
from its start), with big-Ms per robot; ``x_ijk`` is fixed to 0 on arcs into or out of a
node robot k may not serve; tw_arriv2 and the makespan rows, which the paper sums over k, get
one row per robot. Route k of the plan is robot k's. Identical robots keep exactly the rows
above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..instance import Instance
from ..objective import Objective
from .bounds import latest_starts

__all__ = ["MilpModel", "build_milp"]

_INF = np.inf


@dataclass
class MilpModel:
    """A built model: ``min c·x`` s.t. ``row_lo ≤ A x ≤ row_hi``, ``lb ≤ x ≤ ub``."""

    c: np.ndarray
    A: sp.csc_matrix
    row_lo: np.ndarray
    row_hi: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    integer: np.ndarray  # bool per column
    arcs: np.ndarray  # [A, 2] (i, j)
    n_x: int
    t0: int  # first t column (t_1 at t0)
    z_pairs: np.ndarray  # [Z, 2] ordered pairs (i, j) for z columns
    z0: int
    c_col: int | None  # makespan column or None
    row_names: list[tuple[str, int]]  # (constraint family, row count)
    late_nodes: np.ndarray | None = None  # soft-window visit nodes, their L_i from late0
    late0: int = 0


class _Rows:
    """Collects sparse rows ``lo ≤ Σ v·x ≤ hi`` in blocks."""

    def __init__(self) -> None:
        self.r: list[np.ndarray] = []
        self.c: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.lo: list[np.ndarray] = []
        self.hi: list[np.ndarray] = []
        self.count = 0
        self.families: list[tuple[str, int]] = []

    def add(
        self, name: str, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> None:
        """``rows`` are local (0..m-1) row ids of this block; ``lo``/``hi`` have length m."""
        m = len(lo)
        if m == 0:
            return
        self.r.append(np.asarray(rows, dtype=np.int64) + self.count)
        self.c.append(np.asarray(cols, dtype=np.int64))
        self.v.append(np.asarray(vals, dtype=float))
        self.lo.append(np.asarray(lo, dtype=float))
        self.hi.append(np.asarray(hi, dtype=float))
        self.count += m
        self.families.append((name, m))

    def matrix(self, ncols: int) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
        cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0)  # noqa: E731
        A = sp.coo_matrix(
            (cat(self.v), (cat(self.r).astype(np.int64), cat(self.c).astype(np.int64))), shape=(self.count, ncols)
        ).tocsc()
        A.sum_duplicates()
        return A, cat(self.lo), cat(self.hi)


@dataclass(frozen=True)
class _Layout:
    """The instance's data and the MILP's column layout: x_ijk (arc a of A without (0, n+1),
    robot k at column ``k·|A| + a``), then t_i (i = 1..n), then z_ij (MP-CA: one per ordered
    conflict pair), then the makespan C (makespan / weighted objectives only), then the
    lateness L_i of each soft-window node. ``l`` is each node's latest start: its
    window close, for a soft node the reachable end (:func:`~beamroute.solvers.bounds.latest_starts`)."""

    n: int
    K: int
    T: np.ndarray
    w: np.ndarray
    e: np.ndarray
    l: np.ndarray
    e0: float
    l0: float
    arcs: np.ndarray
    inner: np.ndarray
    n_x: int
    t0: int
    z_pairs: np.ndarray
    z0: int
    c_col: int | None
    ncols: int
    TK: np.ndarray  # [K, n+2, n+2] each robot's travel (a mixed fleet), or [1, n+2, n+2]: T for all
    allowed: np.ndarray | None  # [K, n+2] bool: robot k may serve node i (None: all)
    het: bool  # a mixed fleet (not Instance.is_homogeneous): rows per robot where the paper sums over k
    late_nodes: np.ndarray  # [m] soft-window visit nodes (empty without soft windows)
    late_w: np.ndarray  # [m] their late_weight, cost per second late
    late_close: np.ndarray  # [m] their l_i, seconds: where lateness starts
    late0: int  # the column of L of late_nodes[0]

    def kx(self, kk: np.ndarray) -> np.ndarray:
        """The ``TK`` index of robots ``kk``: themselves in a mixed fleet, else 0 (the shared T)."""
        return kk if len(self.TK) > 1 else np.zeros_like(kk)

    @property
    def end(self) -> int:
        return self.n + 1

    @property
    def V(self) -> np.ndarray:
        return np.arange(1, self.n + 1)

    @property
    def ks(self) -> np.ndarray:
        return np.arange(self.K)

    @property
    def a_from0(self) -> np.ndarray:  # arcs (0, j), j = a + 1
        return np.arange(self.n)

    @property
    def a_inner(self) -> np.ndarray:
        return np.arange(self.n, self.n + len(self.inner))

    @property
    def a_toend(self) -> np.ndarray:  # arcs (i, n+1)
        return np.arange(self.n + len(self.inner), len(self.arcs))

    def xcol(self, a: np.ndarray, k: np.ndarray) -> np.ndarray:
        return k * len(self.arcs) + a

    def tcol(self, i: np.ndarray) -> np.ndarray:
        return self.t0 + np.asarray(i) - 1


def _layout(instance: Instance, scheme: str, objective: Objective) -> _Layout:
    n, K = instance.n, instance.robots
    end = n + 1
    win = instance.all_windows
    V = np.arange(1, n + 1)
    ii, jj = np.meshgrid(V, V, indexing="ij")
    off = ii != jj
    inner = np.stack([ii[off], jj[off]], axis=1)
    arcs = np.vstack([np.stack([np.zeros(n, int), V], 1), inner, np.stack([V, np.full(n, end)], 1)])
    n_x = len(arcs) * K
    z_pairs = np.zeros((0, 2), dtype=int)
    if scheme == "ca" and len(instance.conflicts):
        p = instance.conflicts
        z_pairs = np.vstack([p, p[:, ::-1]])
    z0 = n_x + n
    ncols = z0 + len(z_pairs)
    c_col = None
    if objective.kind in ("makespan", "weighted"):
        c_col = ncols
        ncols += 1
    close = win[:, 1].copy()
    late_nodes = np.zeros(0, dtype=int)
    if instance.late_weight is not None:  # soft windows: the reachable end instead of inf
        late_nodes = np.flatnonzero(instance.late_weight > 0) + 1
        close[late_nodes] = np.maximum(latest_starts(instance)[late_nodes - 1], win[late_nodes, 0])
    late0 = ncols
    ncols += len(late_nodes)
    late_w = np.zeros(0) if instance.late_weight is None else instance.late_weight[late_nodes - 1]
    shared = all(instance.robot_travel(k) is instance.travel for k in range(K))
    TK = instance.travel[None] if shared else np.stack([instance.robot_travel(k) for k in range(K)])
    return _Layout(
        n,
        K,
        instance.travel,
        instance.all_service,
        win[:, 0],
        close,
        float(instance.depot_window[0]),
        float(instance.depot_window[1]),
        arcs,
        inner,
        n_x,
        n_x,
        z_pairs,
        z0,
        c_col,
        ncols,
        TK,
        instance.allowed,
        not instance.is_homogeneous,
        late_nodes,
        late_w,
        instance.windows[late_nodes - 1, 1].astype(float),
        late0,
    )


def _columns(L: _Layout, objective: Objective) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Costs (eq. 1: Σ T_ij x_ijk, plus the makespan's weight), bounds (tw4, t ≥ 0) and integrality."""
    c = np.zeros(L.ncols)
    travel_w, makespan_w = objective.coefficients
    if L.het:  # a mixed fleet: robot k's arcs at robot k's travel times
        c[: L.n_x] = travel_w * L.TK[L.kx(L.ks)][:, L.arcs[:, 0], L.arcs[:, 1]].ravel()
    else:
        c[: L.n_x] = travel_w * np.tile(L.T[L.arcs[:, 0], L.arcs[:, 1]], L.K)
    if L.c_col is not None:
        c[L.c_col] = makespan_w
    lb = np.zeros(L.ncols)
    ub = np.ones(L.ncols)
    if L.allowed is not None:  # robot k takes no arc into or out of a node it may not serve
        ub[: L.n_x] = (L.allowed[:, L.arcs[:, 0]] & L.allowed[:, L.arcs[:, 1]]).ravel()
    lb[L.t0 : L.t0 + L.n], ub[L.t0 : L.t0 + L.n] = np.maximum(L.e[1 : L.end], 0.0), L.l[1 : L.end]  # tw4 and t ≥ 0
    if L.c_col is not None:
        lb[L.c_col], ub[L.c_col] = L.e0, L.l0
    late = L.late0 + np.arange(len(L.late_nodes))  # L_i ∈ [0, latest start − l_i]: soft windows
    c[late] = L.late_w
    ub[late] = np.maximum(L.l[L.late_nodes] - L.late_close, 0.0)
    integer = np.zeros(L.ncols, dtype=bool)
    integer[: L.n_x] = True
    integer[L.z0 : L.z0 + len(L.z_pairs)] = True
    return c, lb, ub, integer


def _routing_rows(R: _Rows, L: _Layout) -> None:
    """p1–p4: every robot leaves and returns once, every node is entered once, flow is kept."""
    n, K, ks, arcs, xcol = L.n, L.K, L.ks, L.arcs, L.xcol
    # p1: Σ_j x_0jk = 1 ∀k
    kk, aa = np.meshgrid(ks, L.a_from0, indexing="ij")
    R.add("p1", kk.ravel(), xcol(aa, kk).ravel(), np.ones(kk.size), np.ones(K), np.ones(K))
    # p2: Σ_j x_j,n+1,k = 1 ∀k
    kk, aa = np.meshgrid(ks, L.a_toend, indexing="ij")
    R.add("p2", kk.ravel(), xcol(aa, kk).ravel(), np.ones(kk.size), np.ones(K), np.ones(K))
    # p3: Σ_k Σ_i x_ijk = 1 ∀ j ∈ V_p
    into = np.flatnonzero(arcs[:, 1] <= n)
    kk, aa = np.meshgrid(ks, into, indexing="ij")
    R.add("p3", (arcs[aa, 1] - 1).ravel(), xcol(aa, kk).ravel(), np.ones(kk.size), np.ones(n), np.ones(n))
    # p4: Σ_i x_ijk − Σ_h x_jhk = 0 ∀ j ∈ V_p, k
    out_of = np.flatnonzero(arcs[:, 0] >= 1)
    kk1, aa1 = np.meshgrid(ks, into, indexing="ij")
    kk2, aa2 = np.meshgrid(ks, out_of, indexing="ij")
    rows = np.concatenate([(kk1 * n + arcs[aa1, 1] - 1).ravel(), (kk2 * n + arcs[aa2, 0] - 1).ravel()])
    cols = np.concatenate([xcol(aa1, kk1).ravel(), xcol(aa2, kk2).ravel()])
    vals = np.concatenate([np.ones(kk1.size), -np.ones(kk2.size)])
    R.add("p4", rows, cols, vals, np.zeros(n * K), np.zeros(n * K))


def _time_rows(R: _Rows, L: _Layout) -> None:
    """tw1–tw3: start times follow the arcs used (big-M), and every robot is back by l_0."""
    T, w, e, l, e0, l0, end, xcol, tcol = L.TK, L.w, L.e, L.l, L.e0, L.l0, L.end, L.xcol, L.tcol
    i, ks, n = L.V, L.ks, L.n
    # (T[q] is robot q's travel in a mixed fleet, else T[0] is every robot's: index L.kx(kk))
    # tw1: e0 + T_0i ≤ t_i + M(1 − x_0ik)  ⇔  t_i − M x_0ik ≥ e0 + T_0i − M
    M1 = np.maximum(0.0, e0 + T[:, 0, i] - e[i])
    kk, ia = np.meshgrid(ks, np.arange(n), indexing="ij")
    kx = L.kx(kk)
    m = kk.size
    rr = np.arange(m)
    R.add(
        "tw1",
        np.concatenate([rr, rr]),
        np.concatenate([tcol(i[ia]).ravel(), xcol(L.a_from0[ia], kk).ravel()]),
        np.concatenate([np.ones(m), -M1[kx, ia].ravel()]),
        (e0 + T[kx, 0, i[ia]] - M1[kx, ia]).ravel(),
        np.full(m, _INF),
    )
    # tw2: t_i + w_i + T_ij ≤ t_j + M(1 − x_ijk)  ⇔  t_i − t_j + M x_ijk ≤ M − w_i − T_ij
    pi, pj = L.inner[:, 0], L.inner[:, 1]
    M2 = np.maximum(0.0, l[pi] + w[pi] + T[:, pi, pj] - e[pj])
    kk, qa = np.meshgrid(ks, np.arange(len(L.inner)), indexing="ij")
    kx = L.kx(kk)
    m = kk.size
    rr = np.arange(m)
    R.add(
        "tw2",
        np.concatenate([rr, rr, rr]),
        np.concatenate([tcol(pi[qa]).ravel(), tcol(pj[qa]).ravel(), xcol(L.a_inner[qa], kk).ravel()]),
        np.concatenate([np.ones(m), -np.ones(m), M2[kx, qa].ravel()]),
        np.full(m, -_INF),
        (M2[kx, qa] - w[pi[qa]] - T[kx, pi[qa], pj[qa]]).ravel(),
    )
    # tw3: t_i + w_i + T_i,n+1 ≤ x_i,n+1,k (l0 − M) + M  ⇔  t_i + (M − l0) x ≤ M − w_i − T_i,n+1
    M3 = np.maximum(l0, l[i] + w[i] + T[:, i, end])
    kk, ia = np.meshgrid(ks, np.arange(n), indexing="ij")
    kx = L.kx(kk)
    m = kk.size
    rr = np.arange(m)
    R.add(
        "tw3",
        np.concatenate([rr, rr]),
        np.concatenate([tcol(i[ia]).ravel(), xcol(L.a_toend[ia], kk).ravel()]),
        np.concatenate([np.ones(m), (M3[kx, ia] - l0).ravel()]),
        np.full(m, -_INF),
        (M3[kx, ia] - w[i[ia]] - T[kx, i[ia], end]).ravel(),
    )


def _no_wait_rows(R: _Rows, L: _Layout) -> None:
    """tw_arriv1–2 (no waiting, the paper): service starts on arrival."""
    T, w, e, l, e0, xcol, tcol = L.TK, L.w, L.e, L.l, L.e0, L.xcol, L.tcol
    i, ks, n = L.V, L.ks, L.n
    pi, pj = L.inner[:, 0], L.inner[:, 1]
    # tw_arriv1: t_i ≤ e0 + T_0i + M(1 − x_0ik)  ⇔  t_i + M x_0ik ≤ e0 + T_0i + M
    Ma1 = np.maximum(0.0, l[i] - e0 - T[:, 0, i])
    kk, ia = np.meshgrid(ks, np.arange(n), indexing="ij")
    kx = L.kx(kk)
    m = kk.size
    rr = np.arange(m)
    R.add(
        "tw_arriv1",
        np.concatenate([rr, rr]),
        np.concatenate([tcol(i[ia]).ravel(), xcol(L.a_from0[ia], kk).ravel()]),
        np.concatenate([np.ones(m), Ma1[kx, ia].ravel()]),
        np.full(m, -_INF),
        (e0 + T[kx, 0, i[ia]] + Ma1[kx, ia]).ravel(),
    )
    if L.het:
        _no_wait_robot_rows(R, L)
        return
    T = L.T
    # tw_arriv2: t_j ≤ t_i + w_i + T_ij + M(1 − Σ_k x_ijk)
    Ma2 = np.maximum(0.0, l[pj] - e[pi] - w[pi] - T[pi, pj])
    q = np.arange(len(L.inner))
    kk, qa = np.meshgrid(ks, q, indexing="ij")
    R.add(
        "tw_arriv2",
        np.concatenate([q, q, qa.ravel()]),
        np.concatenate([tcol(pj), tcol(pi), xcol(L.a_inner[qa], kk).ravel()]),
        np.concatenate([np.ones(len(q)), -np.ones(len(q)), Ma2[qa].ravel()]),
        np.full(len(q), -_INF),
        Ma2 + w[pi] + T[pi, pj],
    )


def _no_wait_robot_rows(R: _Rows, L: _Layout) -> None:
    """tw_arriv2 of a mixed fleet, one row per robot (its own travel time):
    ``t_j ≤ t_i + w_i + T^k_ij + M(1 − x_ijk)``."""
    T, w, e, l = L.TK, L.w, L.e, L.l
    pi, pj = L.inner[:, 0], L.inner[:, 1]
    kk, qa = np.meshgrid(L.ks, np.arange(len(L.inner)), indexing="ij")
    kx = L.kx(kk)
    Ma2 = np.maximum(0.0, l[pj[qa]] - e[pi[qa]] - w[pi[qa]] - T[kx, pi[qa], pj[qa]]).ravel()
    m = kk.size
    rr = np.arange(m)
    R.add(
        "tw_arriv2",
        np.concatenate([rr, rr, rr]),
        np.concatenate([L.tcol(pj[qa]).ravel(), L.tcol(pi[qa]).ravel(), L.xcol(L.a_inner[qa], kk).ravel()]),
        np.concatenate([np.ones(m), -np.ones(m), Ma2]),
        np.full(m, -_INF),
        Ma2 + (w[pi[qa]] + T[kx, pi[qa], pj[qa]]).ravel(),
    )


def _collision_rows(R: _Rows, L: _Layout) -> None:
    """col1–col3 (MP-CA): each conflict pair is served in one order, the first done first."""
    P = len(L.z_pairs) // 2
    zc = L.z0 + np.arange(2 * P)
    # col1: Σ z = ½ Σ h
    R.add("col1", np.zeros(2 * P, int), zc, np.ones(2 * P), np.array([float(P)]), np.array([float(P)]))
    # col2: z_ij + z_ji = 1
    R.add("col2", np.concatenate([np.arange(P), np.arange(P)]), zc, np.ones(2 * P), np.ones(P), np.ones(P))
    # col3: t_i + w_i ≤ t_j + M(1 − z_ij)  ⇔  t_i − t_j + M z_ij ≤ M − w_i
    zi, zj = L.z_pairs[:, 0], L.z_pairs[:, 1]
    Mc = np.maximum(0.0, L.l[zi] + L.w[zi] - L.e[zj])
    rr = np.arange(2 * P)
    R.add(
        "col3",
        np.concatenate([rr, rr, rr]),
        np.concatenate([L.tcol(zi), L.tcol(zj), zc]),
        np.concatenate([np.ones(2 * P), -np.ones(2 * P), Mc]),
        np.full(2 * P, -_INF),
        Mc - L.w[zi],
    )


def _makespan_rows(R: _Rows, L: _Layout) -> None:
    """C ≥ t_i + w_i + T_i,n+1 − M(1 − Σ_k x_i,n+1,k): C is the latest return."""
    assert L.c_col is not None
    if L.het:
        _makespan_robot_rows(R, L)
        return
    i, n, T, w = L.V, L.n, L.T, L.w
    Mm = np.maximum(0.0, L.l[i] + w[i] + T[i, L.end] - L.e0)
    kk, ia = np.meshgrid(L.ks, np.arange(n), indexing="ij")
    R.add(
        "makespan",
        np.concatenate([np.arange(n), np.arange(n), ia.ravel()]),
        np.concatenate([L.tcol(i), np.full(n, L.c_col), L.xcol(L.a_toend[ia], kk).ravel()]),
        np.concatenate([np.ones(n), -np.ones(n), Mm[ia].ravel()]),
        np.full(n, -_INF),
        Mm - w[i] - T[i, L.end],
    )


def _makespan_robot_rows(R: _Rows, L: _Layout) -> None:
    """The makespan rows of a mixed fleet, one per robot and node (its own way back):
    ``C ≥ t_i + w_i + T^k_i,n+1 − M(1 − x_i,n+1,k)``."""
    assert L.c_col is not None
    i, w = L.V, L.w
    kk, ia = np.meshgrid(L.ks, np.arange(L.n), indexing="ij")
    back = (w[i[ia]] + L.TK[L.kx(kk), i[ia], L.end]).ravel()
    Mm = np.maximum(0.0, L.l[i[ia]].ravel() + back - L.e0)
    m = kk.size
    rr = np.arange(m)
    R.add(
        "makespan",
        np.concatenate([rr, rr, rr]),
        np.concatenate([L.tcol(i[ia]).ravel(), np.full(m, L.c_col), L.xcol(L.a_toend[ia], kk).ravel()]),
        np.concatenate([np.ones(m), -np.ones(m), Mm]),
        np.full(m, -_INF),
        Mm - back,
    )


def _lateness_rows(R: _Rows, L: _Layout) -> None:
    """Soft windows: ``L_i ≥ t_i − l_i``  ⇔  ``L_i − t_i ≥ −l_i`` per soft node."""
    m = len(L.late_nodes)
    rr = np.arange(m)
    R.add(
        "late",
        np.concatenate([rr, rr]),
        np.concatenate([L.late0 + rr, L.tcol(L.late_nodes)]),
        np.concatenate([np.ones(m), -np.ones(m)]),
        -L.late_close,
        np.full(m, _INF),
    )


def build_milp(instance: Instance, scheme: str = "ca", objective: Objective | str = "travel_time") -> MilpModel:
    """Build the paper's MILP as sparse matrices (see the module docstring)."""
    obj = objective if isinstance(objective, Objective) else Objective(objective)
    L = _layout(instance, scheme, obj)
    c, lb, ub, integer = _columns(L, obj)
    R = _Rows()
    _routing_rows(R, L)
    _time_rows(R, L)
    if not instance.allow_wait:
        _no_wait_rows(R, L)
    if len(L.z_pairs):
        _collision_rows(R, L)
    if L.c_col is not None:
        _makespan_rows(R, L)
    if len(L.late_nodes):
        _lateness_rows(R, L)
    A, row_lo, row_hi = R.matrix(L.ncols)
    return MilpModel(
        c,
        A,
        row_lo,
        row_hi,
        lb,
        ub,
        integer,
        L.arcs,
        L.n_x,
        L.t0,
        L.z_pairs,
        L.z0,
        L.c_col,
        R.families,
        L.late_nodes if len(L.late_nodes) else None,
        L.late0,
    )
