"""The paper's MILP for MP-CUA and MP-CA, built as sparse matrices and solved by HiGHS.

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

Mixed fleets (``docs/fleet.md``): the model is robot-indexed already, so robot k's arcs cost
and time at its own travel ``T^k`` (:meth:`~beamroute.instance.Instance.robot_travel`, row 0
from its start), with big-Ms per robot; ``x_ijk`` is fixed to 0 on arcs into or out of a
node robot k may not serve; tw_arriv2 and the makespan rows, which the paper sums over k, get
one row per robot. Route k of the plan is robot k's. Identical robots keep exactly the rows
above.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import highspy
import numpy as np
import scipy.sparse as sp

from ..instance import Instance
from ..objective import Objective
from ..plan import Plan
from .bounds import time_magnitude
from .options import PROGRESS_EVERY_S, ProgressEvent, SolveError, SolveOptions
from .params import MILPParams
from .result import OPTIMAL_GAP, EngineStats, Result, Status, Termination, engine_statuses, relative_gap

__all__ = ["solve_milp", "build_milp", "HIGHS_STATUS"]

_INF = np.inf
#: the largest time (window end, depot window end, travel sum) the engine takes, seconds: its
#: big-M coefficients are of this size, and HiGHS's integrality and feasibility tolerances
#: (1e-9) times a larger M could let a plan through that misses a window by more than the
#: validator's 1 µs. Windows beyond every plan's reach are closed first
#: (:func:`~beamroute.solvers.bounds.clamp_windows`), so only huge opening times or travel
#: times meet this limit.
MAX_SECONDS = 1e6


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

    def add(self, name: str, rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, lo: np.ndarray,
            hi: np.ndarray) -> None:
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
        A = sp.coo_matrix((cat(self.v), (cat(self.r).astype(np.int64), cat(self.c).astype(np.int64))),
                          shape=(self.count, ncols)).tocsc()
        A.sum_duplicates()
        return A, cat(self.lo), cat(self.hi)


@dataclass(frozen=True)
class _Layout:
    """The instance's data and the MILP's column layout: x_ijk (arc a of A without (0, n+1),
    robot k at column ``k·|A| + a``), then t_i (i = 1..n), then z_ij (MP-CA: one per ordered
    conflict pair), then the makespan C (makespan / weighted objectives only)."""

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
    shared = all(instance.robot_travel(k) is instance.travel for k in range(K))
    TK = instance.travel[None] if shared else np.stack([instance.robot_travel(k) for k in range(K)])
    return _Layout(n, K, instance.travel, instance.all_service, win[:, 0], win[:, 1], float(instance.depot_window[0]),
                   float(instance.depot_window[1]), arcs, inner, n_x, n_x, z_pairs, z0, c_col, ncols, TK,
                   instance.allowed, not instance.is_homogeneous)


def _columns(L: _Layout, objective: Objective) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Costs (eq. 1: Σ T_ij x_ijk, plus the makespan's weight), bounds (tw4, t ≥ 0) and integrality."""
    c = np.zeros(L.ncols)
    travel_w, makespan_w = objective.coefficients
    if L.het:  # a mixed fleet: robot k's arcs at robot k's travel times
        c[:L.n_x] = travel_w * L.TK[L.kx(L.ks)][:, L.arcs[:, 0], L.arcs[:, 1]].ravel()
    else:
        c[:L.n_x] = travel_w * np.tile(L.T[L.arcs[:, 0], L.arcs[:, 1]], L.K)
    if L.c_col is not None:
        c[L.c_col] = makespan_w
    lb = np.zeros(L.ncols)
    ub = np.ones(L.ncols)
    if L.allowed is not None:  # robot k takes no arc into or out of a node it may not serve
        ub[:L.n_x] = (L.allowed[:, L.arcs[:, 0]] & L.allowed[:, L.arcs[:, 1]]).ravel()
    lb[L.t0:L.t0 + L.n], ub[L.t0:L.t0 + L.n] = np.maximum(L.e[1:L.end], 0.0), L.l[1:L.end]  # tw4 and t ≥ 0
    if L.c_col is not None:
        lb[L.c_col], ub[L.c_col] = L.e0, L.l0
    integer = np.zeros(L.ncols, dtype=bool)
    integer[:L.n_x] = True
    integer[L.z0:L.z0 + len(L.z_pairs)] = True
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
    R.add("tw1", np.concatenate([rr, rr]), np.concatenate([tcol(i[ia]).ravel(), xcol(L.a_from0[ia], kk).ravel()]),
          np.concatenate([np.ones(m), -M1[kx, ia].ravel()]), (e0 + T[kx, 0, i[ia]] - M1[kx, ia]).ravel(),
          np.full(m, _INF))
    # tw2: t_i + w_i + T_ij ≤ t_j + M(1 − x_ijk)  ⇔  t_i − t_j + M x_ijk ≤ M − w_i − T_ij
    pi, pj = L.inner[:, 0], L.inner[:, 1]
    M2 = np.maximum(0.0, l[pi] + w[pi] + T[:, pi, pj] - e[pj])
    kk, qa = np.meshgrid(ks, np.arange(len(L.inner)), indexing="ij")
    kx = L.kx(kk)
    m = kk.size
    rr = np.arange(m)
    R.add("tw2", np.concatenate([rr, rr, rr]),
          np.concatenate([tcol(pi[qa]).ravel(), tcol(pj[qa]).ravel(), xcol(L.a_inner[qa], kk).ravel()]),
          np.concatenate([np.ones(m), -np.ones(m), M2[kx, qa].ravel()]),
          np.full(m, -_INF), (M2[kx, qa] - w[pi[qa]] - T[kx, pi[qa], pj[qa]]).ravel())
    # tw3: t_i + w_i + T_i,n+1 ≤ x_i,n+1,k (l0 − M) + M  ⇔  t_i + (M − l0) x ≤ M − w_i − T_i,n+1
    M3 = np.maximum(l0, l[i] + w[i] + T[:, i, end])
    kk, ia = np.meshgrid(ks, np.arange(n), indexing="ij")
    kx = L.kx(kk)
    m = kk.size
    rr = np.arange(m)
    R.add("tw3", np.concatenate([rr, rr]), np.concatenate([tcol(i[ia]).ravel(), xcol(L.a_toend[ia], kk).ravel()]),
          np.concatenate([np.ones(m), (M3[kx, ia] - l0).ravel()]), np.full(m, -_INF),
          (M3[kx, ia] - w[i[ia]] - T[kx, i[ia], end]).ravel())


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
    R.add("tw_arriv1", np.concatenate([rr, rr]),
          np.concatenate([tcol(i[ia]).ravel(), xcol(L.a_from0[ia], kk).ravel()]),
          np.concatenate([np.ones(m), Ma1[kx, ia].ravel()]), np.full(m, -_INF),
          (e0 + T[kx, 0, i[ia]] + Ma1[kx, ia]).ravel())
    if L.het:
        _no_wait_robot_rows(R, L)
        return
    T = L.T
    # tw_arriv2: t_j ≤ t_i + w_i + T_ij + M(1 − Σ_k x_ijk)
    Ma2 = np.maximum(0.0, l[pj] - e[pi] - w[pi] - T[pi, pj])
    q = np.arange(len(L.inner))
    kk, qa = np.meshgrid(ks, q, indexing="ij")
    R.add("tw_arriv2", np.concatenate([q, q, qa.ravel()]),
          np.concatenate([tcol(pj), tcol(pi), xcol(L.a_inner[qa], kk).ravel()]),
          np.concatenate([np.ones(len(q)), -np.ones(len(q)), Ma2[qa].ravel()]),
          np.full(len(q), -_INF), Ma2 + w[pi] + T[pi, pj])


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
    R.add("tw_arriv2", np.concatenate([rr, rr, rr]),
          np.concatenate([L.tcol(pj[qa]).ravel(), L.tcol(pi[qa]).ravel(), L.xcol(L.a_inner[qa], kk).ravel()]),
          np.concatenate([np.ones(m), -np.ones(m), Ma2]), np.full(m, -_INF),
          Ma2 + (w[pi[qa]] + T[kx, pi[qa], pj[qa]]).ravel())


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
    R.add("col3", np.concatenate([rr, rr, rr]), np.concatenate([L.tcol(zi), L.tcol(zj), zc]),
          np.concatenate([np.ones(2 * P), -np.ones(2 * P), Mc]), np.full(2 * P, -_INF), Mc - L.w[zi])


def _makespan_rows(R: _Rows, L: _Layout) -> None:
    """C ≥ t_i + w_i + T_i,n+1 − M(1 − Σ_k x_i,n+1,k): C is the latest return."""
    assert L.c_col is not None
    if L.het:
        _makespan_robot_rows(R, L)
        return
    i, n, T, w = L.V, L.n, L.T, L.w
    Mm = np.maximum(0.0, L.l[i] + w[i] + T[i, L.end] - L.e0)
    kk, ia = np.meshgrid(L.ks, np.arange(n), indexing="ij")
    R.add("makespan", np.concatenate([np.arange(n), np.arange(n), ia.ravel()]),
          np.concatenate([L.tcol(i), np.full(n, L.c_col), L.xcol(L.a_toend[ia], kk).ravel()]),
          np.concatenate([np.ones(n), -np.ones(n), Mm[ia].ravel()]), np.full(n, -_INF), Mm - w[i] - T[i, L.end])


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
    R.add("makespan", np.concatenate([rr, rr, rr]),
          np.concatenate([L.tcol(i[ia]).ravel(), np.full(m, L.c_col), L.xcol(L.a_toend[ia], kk).ravel()]),
          np.concatenate([np.ones(m), -np.ones(m), Mm]), np.full(m, -_INF), Mm - back)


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
    A, row_lo, row_hi = R.matrix(L.ncols)
    return MilpModel(c, A, row_lo, row_hi, lb, ub, integer, L.arcs, L.n_x, L.t0, L.z_pairs, L.z0, L.c_col,
                     R.families)


#: HiGHS model status name → (our status when a solution exists, without one); see
#: :data:`beamroute.solvers.result.STATUS_TABLE`.
HIGHS_STATUS: dict[str, tuple[Status, Status]] = engine_statuses("highs")


def new_highs() -> highspy.Highs:
    """A ``highspy.Highs`` with logging off.

    HiGHS 1.16 prints its banner from the C++ constructor, before any option can be set, so
    the process's stdout file descriptor is pointed at /dev/null for the construction only.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.setOptionValue("output_flag", False)
    return h


def _highs_version(h) -> str:
    try:
        return f"{h.versionMajor()}.{h.versionMinor()}.{h.versionPatch()}"
    except AttributeError:  # pragma: no cover - very old highspy
        return "unknown"


@dataclass
class MILPStats(EngineStats):
    """The model's size, HiGHS's branch-and-bound nodes and final model status, whether Ctrl-C
    ended the solve, whether the engine stopped waiting for HiGHS (``abandoned``: it did not
    return within :data:`STOP_GRACE_S` of the deadline or the Ctrl-C) and how often HiGHS
    called the interrupt callbacks."""

    rows: int = 0
    cols: int = 0
    nodes: int = 0
    highs_status: str = ""
    interrupted: bool = False
    abandoned: bool = False
    callback_checks: int = 0


_TERMINATION = {"kOptimal": Termination.OPTIMAL, "kInfeasible": Termination.INFEASIBLE,
                "kUnboundedOrInfeasible": Termination.INFEASIBLE, "kTimeLimit": Termination.TIME_LIMIT,
                "kInterrupt": Termination.INTERRUPTED, "kHighsInterrupt": Termination.INTERRUPTED,
                "kIterationLimit": Termination.ITERATION_LIMIT, "kSolutionLimit": Termination.ITERATION_LIMIT}


def solve_milp(instance: Instance, scheme: str, options: SolveOptions, params: MILPParams) -> Result:
    """Solve MP-CUA (``scheme="cua"``) or MP-CA (``"ca"``) with the paper's MILP on HiGHS.

    ``options.time_limit`` is the solve's wall-clock budget after the model is built (the
    build is ``build_time``): HiGHS's own ``time_limit`` and a deadline that HiGHS's interrupt
    callbacks check (:class:`_Watch`); a Ctrl-C stops the solve the same way. Parts of HiGHS
    (presolve, the MIP's setup) check neither for tens of seconds at n = 300, so the engine
    waits at most :data:`STOP_GRACE_S` after the deadline or the Ctrl-C and then returns the
    incumbent the improving-solution callback kept (``stats.abandoned``; HiGHS stops on its own
    at its next check)."""
    big = time_magnitude(instance)
    if not big <= MAX_SECONDS:
        raise SolveError(f"milp: times up to {big:.3g} s (windows, depot window or (n + K)·longest travel) exceed the "
                         f"big-M rows' range of {MAX_SECONDS:g} s; use --solver heuristic")
    t_build = time.perf_counter()
    model = build_milp(instance, scheme, options.objective)
    h = _highs_for(model, options, params)
    if options.progress is not None:
        _report_progress(h, options.progress)
    build_time = time.perf_counter() - t_build
    version = _highs_version(h)
    t0 = time.perf_counter()
    watch = _Watch(None if options.time_limit is None else t0 + float(options.time_limit))
    finished, interrupted = _run_interruptible(h, watch)
    runtime = time.perf_counter() - t0
    stats = MILPStats(rows=int(model.A.shape[0]), cols=len(model.c), interrupted=interrupted,
                      abandoned=not finished, callback_checks=watch.checks)
    base = Result(status=Status.ERROR, termination=Termination.ERROR, scheme=scheme, solver="milp-highs",
                  solver_version=version, runtime=runtime,
                  build_time=build_time, objective_spec=options.objective, stats=stats)
    if not finished:
        return _abandoned_result(instance, model, watch, base, interrupted)
    ms = h.getModelStatus()
    name = str(ms).split(".")[-1]
    info = h.getInfo()
    has_sol = info.primal_solution_status == 2  # kSolutionStatusFeasible
    with_sol, without = HIGHS_STATUS.get(name, (Status.ERROR, Status.ERROR))
    status = with_sol if has_sol else without
    if status is Status.ERROR and not has_sol and watch.due():
        status = Status.TIME_LIMIT_NO_SOLUTION  # stopped (deadline, Ctrl-C) in a phase that reports no status
    stats.nodes, stats.highs_status = int(info.mip_node_count), name
    term = _TERMINATION.get(name, Termination.ERROR)
    if interrupted:
        term = Termination.INTERRUPTED
    elif term is Termination.INTERRUPTED:  # our deadline callback, not a Ctrl-C
        term = Termination.TIME_LIMIT
    base = base.with_(status=status, termination=term, message=f"HiGHS: {h.modelStatusToString(ms)}")
    if not has_sol:
        return base.with_(bound=float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else None)
    x = np.asarray(h.getSolution().col_value)
    plan = _extract_plan(instance, model, x)
    obj = float(info.objective_function_value)
    bound = float(info.mip_dual_bound)
    gap = relative_gap(obj, bound)
    if status is Status.OPTIMAL and (gap is None or gap > OPTIMAL_GAP):
        status = Status.FEASIBLE  # HiGHS "optimal within its gap tolerances" is not a proof here
    return base.with_(status=status, objective=obj, bound=bound, gap=gap, plan=plan)


def _highs_for(model: MilpModel, options: SolveOptions, params: MILPParams) -> highspy.Highs:
    """A HiGHS instance holding ``model``, with the options' seed, threads and time limit."""
    h = new_highs()
    h.setOptionValue("output_flag", params.verbose)
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_feasibility_tolerance", params.mip_feasibility_tolerance)
    h.setOptionValue("primal_feasibility_tolerance", params.primal_feasibility_tolerance)
    h.setOptionValue("random_seed", int(options.seed))
    h.setOptionValue("threads", int(options.threads))
    if options.time_limit is not None:
        h.setOptionValue("time_limit", float(options.time_limit))
    lp = highspy.HighsLp()
    lp.num_col_ = len(model.c)
    lp.num_row_ = model.A.shape[0]
    lp.col_cost_ = model.c
    lp.col_lower_ = model.lb
    lp.col_upper_ = model.ub
    lp.row_lower_ = model.row_lo
    lp.row_upper_ = model.row_hi
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = model.A.indptr
    lp.a_matrix_.index_ = model.A.indices
    lp.a_matrix_.value_ = model.A.data
    lp.integrality_ = [highspy.HighsVarType.kInteger if b else highspy.HighsVarType.kContinuous for b in model.integer]
    h.passModel(lp)
    return h


#: seconds the engine waits for HiGHS to return after the deadline or a Ctrl-C before it
#: returns without it (the incumbent from the callback; HiGHS stops at its next check).
STOP_GRACE_S = 1.0
#: seconds between two looks of the waiting main thread at the running solve.
_POLL_S = 0.05


@dataclass
class _Watch:
    """The stop conditions HiGHS's interrupt callbacks check, and the incumbent its
    improving-solution callback reports (so a solve that does not return in time still has it).

    Attributes:
        deadline: ``time.perf_counter()`` value at which the solve stops (``None``: none).
        stop: a Ctrl-C asked the solve to stop.
        checks: how many times HiGHS called the interrupt callbacks.
        x, objective, bound: the last improving solution (columns of the original model), its
            objective and the MIP's dual bound at that moment.
    """

    deadline: float | None
    stop: bool = False
    checks: int = 0
    x: np.ndarray | None = None
    objective: float = _INF
    bound: float = -_INF

    def due(self, now: float | None = None) -> bool:
        """Should the solve stop now (Ctrl-C or past the deadline)?"""
        if self.stop:
            return True
        return self.deadline is not None and (time.perf_counter() if now is None else now) >= self.deadline

    def on_check(self, event) -> None:
        """HiGHS's simplex / IPM / MIP interrupt callback: interrupt when :meth:`due`."""
        self.checks += 1
        if self.due():
            event.interrupt()

    def on_solution(self, event) -> None:
        """HiGHS's improving-solution callback: keep a copy of the solution."""
        out = event.data_out
        self.x = np.array(out.mip_solution, dtype=float, copy=True)
        self.objective = float(out.objective_function_value)
        self.bound = float(out.mip_dual_bound)


def _run_interruptible(h, watch: _Watch, grace: float = STOP_GRACE_S) -> tuple[bool, bool]:
    """Run HiGHS in a worker thread, stopped by ``watch`` (deadline, Ctrl-C) through its
    interrupt callbacks: ``(finished, interrupted)``. A KeyboardInterrupt in the waiting main
    thread sets ``watch.stop``; if HiGHS has not returned ``grace`` seconds after the stop
    became due (at most 2 % of the time limit for the deadline), the wait ends with
    ``finished = False`` and HiGHS must not be queried (its thread ends at its next check).

    The thread is ours, not highspy's ``startSolve``: that one guards every ``Highs`` with one
    class-wide lock, so a solve left running would block every later solve in the process."""
    h.cbSimplexInterrupt += watch.on_check
    h.cbIpmInterrupt += watch.on_check
    h.cbMipInterrupt += watch.on_check
    h.cbMipImprovingSolution += watch.on_solution
    done = threading.Event()
    box: dict = {}

    def work() -> None:
        try:
            box["status"] = h.run()
        except BaseException as exc:  # pragma: no cover - re-raised below
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=work, daemon=True, name="beamroute-highs").start()
    interrupted = False
    give_up = math.inf
    limit_grace = grace if watch.deadline is None else min(grace, 0.02 * max(0.0, watch.deadline - time.perf_counter()))
    while not done.is_set():
        try:
            done.wait(_POLL_S)
            now = time.perf_counter()
            if give_up == math.inf and watch.due(now):
                give_up = now + (grace if interrupted else limit_grace)
            if now >= give_up and not done.is_set():
                return False, interrupted
        except KeyboardInterrupt:
            interrupted = watch.stop = True
            give_up = min(give_up, time.perf_counter() + grace)
    if "error" in box:
        raise box["error"]
    return True, interrupted


def _abandoned_result(instance: Instance, model: MilpModel, watch: _Watch, base: Result, interrupted: bool) -> Result:
    """The result of a solve HiGHS did not end within the grace time: the callback's incumbent
    (``feasible``) or none (``time_limit_no_solution``), bound and gap as the callback saw them."""
    term = Termination.INTERRUPTED if interrupted else Termination.TIME_LIMIT
    why = "interrupted (Ctrl-C)" if interrupted else "time limit reached"
    msg = f"HiGHS: {why}; it did not return within {STOP_GRACE_S:g} s (inside a phase without checks)"
    bound = watch.bound if np.isfinite(watch.bound) else None
    if watch.x is None:
        return base.with_(status=HIGHS_STATUS["kTimeLimit"][1], termination=term, bound=bound, message=msg)
    obj = watch.objective
    return base.with_(status=HIGHS_STATUS["kTimeLimit"][0], termination=term, objective=obj, bound=bound,
                      gap=relative_gap(obj, bound), plan=_extract_plan(instance, model, watch.x), message=msg)


def _report_progress(h, progress: Callable[[ProgressEvent], None]) -> None:
    """Call ``progress`` from HiGHS's MIP callbacks (an improving solution, and its periodic
    interrupt check), at most every :data:`PROGRESS_EVERY_S` seconds: incumbent, dual bound, nodes."""
    t0, due = time.perf_counter(), [0.0]

    def report(event) -> None:
        data_out = event.data_out
        now = time.perf_counter() - t0
        if now < due[0]:
            return
        due[0] = now + PROGRESS_EVERY_S
        primal, dual = float(data_out.mip_primal_bound), float(data_out.mip_dual_bound)
        progress(ProgressEvent(now, "milp (HiGHS branch and bound)", primal if abs(primal) < 1e30 else None,
                               dual if abs(dual) < 1e30 else None, int(data_out.mip_node_count) or None))

    # highspy's subscriptions, not setCallback (which would replace the dispatcher that
    # :func:`_run_interruptible`'s deadline and Ctrl-C checks are subscribed to)
    h.cbMipImprovingSolution += report
    h.cbMipInterrupt += report


def _extract_plan(instance: Instance, model: MilpModel, x: np.ndarray) -> Plan:
    n, K = instance.n, instance.robots
    nA = len(model.arcs)
    routes: list[list[int]] = []
    for k in range(K):
        used = model.arcs[x[k * nA:(k + 1) * nA] > 0.5]
        succ = {int(a): int(b) for a, b in used}
        route: list[int] = []
        v = succ.get(0)
        while v is not None and v != n + 1 and len(route) <= n:
            route.append(v)
            v = succ.get(v)
        routes.append(route)
    if not instance.allow_wait:
        return Plan.from_routes(instance, routes)
    t = x[model.t0:model.t0 + n]
    earliest = Plan.from_routes(instance, routes)
    start, returns = [], []
    w = instance.all_service
    for k, (r, s_early) in enumerate(zip(routes, earliest.start)):
        T = instance.robot_travel(k)
        s = [max(float(t[v - 1]), se) for v, se in zip(r, s_early)]
        # keep the chain consistent after the max (waiting may shift later nodes)
        for q in range(1, len(r)):
            s[q] = max(s[q], s[q - 1] + w[r[q - 1]] + T[r[q - 1], r[q]])
        start.append(tuple(s))
        returns.append(s[-1] + w[r[-1]] + T[r[-1], n + 1] if r else float(instance.depot_window[0]))
    return Plan(tuple(map(tuple, routes)), tuple(start), tuple(returns))
