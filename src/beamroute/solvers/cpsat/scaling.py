"""Integer scaling of one instance for CP-SAT (durations, costs, windows in integer units),
the bounds that prune nodes, arcs and pairs, and the conversion of CP-SAT's integer bound back
to true seconds (``docs/design/cpsat.md``, "Integer scaling")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...instance import Instance
from ...objective import Objective
from ..bounds import time_magnitude
from ..options import SolveError
from ..registry import HEURISTIC
from ..result import OPTIMAL_GAP

__all__ = ["CHECK_TOL", "COST_SCALE", "MIN_GAIN", "MIN_IMPROVEMENT", "OPTIMAL_REL_GAP", "SNAP", "TIME_SCALE"]

#: integer cost units per second of travel time.
COST_SCALE = 1e6
#: integer time units per second.
TIME_SCALE = 1e6
#: largest true relative gap still reported as ``optimal`` (rounding of the integer model).
OPTIMAL_REL_GAP = OPTIMAL_GAP
#: integer units within which a scaled value counts as exact (1e-12 s at TIME_SCALE 1e6).
SNAP = 1e-6
#: tolerance (seconds) of the engine's own re-check of every plan (validate uses 1e-6).
CHECK_TOL = 1e-9
#: seconds a repair move must save to count as an improvement (not float noise).
MIN_GAIN = 1e-9
#: seconds by which a plan must beat the incumbent to replace it.
MIN_IMPROVEMENT = 1e-12
#: the largest time (and travel sum) the integer model holds, in integer units: 2^53, exact
#: in a float and, summed over a route's n + K arcs, far from CP-SAT's int64 overflow checks.
MAX_UNITS = 2.0**53


def check_range(ins: Instance) -> None:
    """A :class:`SolveError` naming the limit if ``ins``'s times (after
    :func:`~beamroute.solvers.bounds.clamp_windows`) do not fit the integer scaling:
    ``MAX_UNITS / TIME_SCALE`` seconds, ≈ 9.0e9 s."""
    big = time_magnitude(ins)
    if not big * max(TIME_SCALE, COST_SCALE) <= MAX_UNITS:
        raise SolveError(
            f"cpsat: times up to {big:.3g} s (windows, depot window or (n + K)·longest travel) exceed "
            f"the integer scaling's range of {MAX_UNITS / TIME_SCALE:.3g} s; use the {HEURISTIC} engine"
        )


# ---------------------------------------------------------------------- data
@dataclass
class _Data:
    """Scaled, pruned data of one instance (all integer times in 1/TIME_SCALE s)."""

    n: int
    K: int
    wait: bool
    D: np.ndarray  # [n+1, n+1] int: duration i → j (w_i + T_ij; column 0 = back to depot)
    C: np.ndarray  # [n+1, n+1] int: travel cost of arc i → j
    cost_err: float  # max |C − COST_SCALE·T|
    E: int  # no-wait error bound on τ (0 with waiting, or when every duration is exact)
    wait_err: float  # waiting: how much the rounded-up durations can add up along a route
    lo: np.ndarray  # [n+1] int: earliest τ (index 0 unused)
    hi: np.ndarray  # [n+1] int: latest τ
    win_lo: np.ndarray  # [n+1] int or None-like (-1: no constraint) — lower window as a τ bound
    L0: int  # latest (tightened) return time
    W: np.ndarray  # [n+1] int: service time rounded up
    arc_ok: np.ndarray  # [n+1, n+1] bool
    pairs: np.ndarray  # [P, 2] conflict pairs that can collide (scheme ca)


def _prepare(ins: Instance, scheme: str, T: np.ndarray | None = None) -> _Data:
    """``ins`` scaled to integers and pruned: durations, costs, earliest / latest starts, usable
    arcs and the conflict pairs that can collide (``docs/design/cpsat.md``, "Tight bounds"); with
    ``T``, for a robot driving that travel matrix (a mixed fleet's :meth:`Instance.robot_travel`)."""
    n, K = ins.n, ins.robots
    end = n + 1
    w, win = ins.all_service, ins.all_windows
    e0, l0 = float(ins.depot_window[0]), float(ins.depot_window[1])
    S = TIME_SCALE
    wait = bool(ins.allow_wait)
    D, E, wait_err = _durations(ins, T)
    C, cost_err = _costs(ins, T)
    # windows in integer time; no-wait tightens by E (conservative)
    el = np.r_[0.0, win[1:end, 0]]
    ll = np.r_[0.0, win[1:end, 1]]
    W = np.r_[0.0, _up(w[1:end] * S)]
    Lmax = int(_down(np.array(l0 * S))) - E
    lo, win_lo = _earliest(D, el, e0, E, wait)
    hi = _latest(D, ll, Lmax, E)
    arc_ok = _usable_arcs(D, lo, hi, win_lo, Lmax, wait)
    pairs = _collidable_pairs(ins, scheme, lo, hi, W, E)
    return _Data(n, K, wait, D, C, cost_err, E, wait_err, lo, hi, win_lo, Lmax, W, arc_ok, pairs)


def _merged(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the merged graph on ``{0, 1..n}`` in the instance's node indices:
    row 0 is the start depot, column 0 the end depot ``n + 1``."""
    return np.r_[np.arange(n + 1)], np.r_[n + 1, np.arange(1, n + 1)]


def _durations(ins: Instance, T: np.ndarray | None = None) -> tuple[np.ndarray, int, float]:
    """``(D, E, wait_err)``: integer durations ``w_i + T_ij`` of the merged graph (row 0: the
    absolute first start ``e_0 + T_0j``; diagonal and ``0 → 0`` infinite), the no-wait error
    bound ``E`` on every start and, with waiting, how much rounding up can add along a route."""
    n = ins.n
    T, w = ins.travel if T is None else T, ins.all_service
    e0 = float(ins.depot_window[0])
    idx, tgt = _merged(n)
    x = w[idx][:, None] + T[np.ix_(idx, tgt)]  # [n+1, n+1] seconds
    x[0, 1:] = e0 + T[0, 1 : n + 1]  # first node: τ_j = e0 + T_0j (absolute)
    x[0, 0] = np.inf
    wait = bool(ins.allow_wait)
    xs = x * TIME_SCALE
    if wait:
        # durations rounded up: integer-feasible times are feasible in seconds
        D = _up(xs)
        E = 0
    else:
        # no-wait: rounded durations; |τ − S·t| ≤ E on every route (0 if all are exact)
        D = np.round(xs)
        with np.errstate(invalid="ignore"):
            err = np.abs(D - xs)
        err = err[np.isfinite(err)]
        emax = float(err.max()) if len(err) else 0.0
        E = 0 if emax <= SNAP else int(math.ceil((n + 1) * emax)) + 1
    with np.errstate(invalid="ignore"):
        up_err = np.where(np.isfinite(xs), D - xs, 0.0)
    wait_err = (n + 1) * float(max(0.0, up_err.max())) if wait else 0.0
    np.fill_diagonal(D, np.inf)
    return D, E, wait_err


def _costs(ins: Instance, travel: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """``(C, cost_err)``: integer travel costs of the merged graph and their largest rounding
    error (off the diagonal), in units of ``1/COST_SCALE`` s; of ``travel`` (``[n + 2, n + 2]``
    seconds) instead of the instance's when given."""
    T = ins.travel if travel is None else travel
    idx, tgt = _merged(ins.n)
    C = np.round(T[np.ix_(idx, tgt)] * COST_SCALE)
    cerr = np.abs(C - T[np.ix_(idx, tgt)] * COST_SCALE)
    np.fill_diagonal(cerr, 0.0)
    return C, float(cerr.max())


def _earliest(D: np.ndarray, el: np.ndarray, e0: float, E: int, wait: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, win_lo)``: earliest start per node, a shortest path in ``D`` from the depot
    (fixpoint, also with waiting), and under no-wait the lower windows that can bind as start
    bounds (``-1``: none); ``el`` are the window openings in seconds (index 0 unused)."""
    n = len(D) - 1
    S = TIME_SCALE
    win_lo = np.full(n + 1, -1.0)
    lo = np.full(n + 1, -np.inf)
    lo[1:] = D[0, 1:]
    big_e = _up(el * S) + E
    for _ in range(n + 1):
        cand = np.min(lo[1:, None] + D[1:, 1:], axis=0)  # via another node
        new = np.minimum(D[0, 1:], cand)
        if wait:
            new = np.maximum(new, _up(el[1:] * S))
        if np.array_equal(new, lo[1:]):
            break
        lo[1:] = new
    if not wait:
        # lower windows only where they can bind (earliest real arrival below e_j)
        need = _up(el[1:] * S) > lo[1:] - E
        need &= el[1:] > e0  # e_j ≤ e0 never binds: nobody starts before e0
        win_lo[1:][need] = big_e[1:][need]
        lo[1:] = np.maximum(lo[1:], np.where(need, big_e[1:], -np.inf))
    return lo, win_lo


def _latest(D: np.ndarray, ll: np.ndarray, Lmax: int, E: int) -> np.ndarray:
    """Latest start per node: inside its window (``ll``, seconds, tightened by ``E``) and still
    back at the depot by ``Lmax``, directly or via a successor (greatest fixpoint from above,
    so every iterate is a valid upper bound). A soft window's close (``inf``) starts
    at ``Lmax`` minus the node's shortest leg out (every way back begins with one)."""
    n = len(D) - 1
    hi = np.full(n + 1, np.inf)
    win_hi = _down(ll[1:] * TIME_SCALE) - E
    soft = ~np.isfinite(win_hi)
    if soft.any():
        first_leg = np.min(np.where(np.isfinite(D[1:, :]), D[1:, :], np.inf), axis=1)
        win_hi = np.where(soft, Lmax - first_leg, win_hi)
    hi[1:] = win_hi
    Dn = np.where(np.isfinite(D[1:, 1:]), D[1:, 1:], np.inf)
    for _ in range(n + 1):
        via = np.max(hi[None, 1:] - Dn, axis=1)
        new = np.minimum(win_hi, np.maximum(Lmax - D[1:, 0], via))
        if np.array_equal(new, hi[1:]):
            break
        hi[1:] = new
    return hi


def _usable_arcs(
    D: np.ndarray, lo: np.ndarray, hi: np.ndarray, win_lo: np.ndarray, Lmax: int, wait: bool
) -> np.ndarray:
    """Arcs ``i → j`` some feasible route can use: a start at ``i`` in ``[lo_i, hi_i]`` reaches
    ``j`` by ``hi_j`` (and the depot by ``Lmax``); no ``0 → 0``."""
    arc_ok = np.isfinite(D)
    lo_i = np.r_[0.0, lo[1:]]
    reach = lo_i[:, None] + np.where(arc_ok, D, 0)
    reach[0, :] = D[0, :]
    arc_ok[:, 1:] &= reach[:, 1:] <= hi[None, 1:]
    if not wait:  # first node exactly at D[0, j]: must respect a binding lower window
        arc_ok[0, 1:] &= D[0, 1:] >= np.where(win_lo[1:] >= 0, win_lo[1:], -np.inf)
    arc_ok[1:, 0] &= lo[1:] + D[1:, 0] <= Lmax
    arc_ok[0, 0] = False
    return arc_ok


def _collidable_pairs(ins: Instance, scheme: str, lo: np.ndarray, hi: np.ndarray, W: np.ndarray, E: int) -> np.ndarray:
    """The conflict pairs (MP-CA) whose possible service intervals ``[lo, hi + W]`` can meet."""
    pairs = np.zeros((0, 2), dtype=np.int64)
    if scheme == "ca" and len(ins.conflicts):
        p = np.asarray(ins.conflicts, dtype=np.int64)
        i, j = p[:, 0], p[:, 1]
        meet = (lo[i] - E < hi[j] + W[j] + E) & (lo[j] - E < hi[i] + W[i] + E)
        pairs = p[meet]
    return pairs


def _up(v: np.ndarray) -> np.ndarray:
    """Round up to integer units, snapping values within :data:`SNAP` of an integer to it."""
    return _snap(v, np.ceil)


def _down(v: np.ndarray) -> np.ndarray:
    """Round down to integer units, snapping values within :data:`SNAP` of an integer to it."""
    return _snap(v, np.floor)


def _snap(v: np.ndarray, rounding) -> np.ndarray:
    """``rounding(v)`` (``np.ceil`` / ``np.floor``), but values within :data:`SNAP` of an
    integer become that integer."""
    r = np.round(v)
    with np.errstate(invalid="ignore"):
        return np.where(np.abs(v - r) <= SNAP, r, rounding(v))


#: weighted objectives: integer weights in thousandths of the larger weight.
_WEIGHT_DEN = 1000


def _int_weights(a: float, b: float) -> tuple[int, int]:
    top = max(a, b)
    return int(round(a / top * _WEIGHT_DEN)), int(round(b / top * _WEIGHT_DEN))


def _objective_scale(objective: Objective) -> float:
    """Integer objective units per true second of ``objective`` (weighted: of the objective
    divided by the larger weight, kept in thousandths, :data:`_WEIGHT_DEN`)."""
    if objective.kind == "travel_time":
        return COST_SCALE
    if objective.kind == "makespan":
        return TIME_SCALE
    return COST_SCALE * _WEIGHT_DEN / max(objective.coefficients)


def _bound_true(obj_bound_int: float, d: _Data, objective: Objective) -> float:
    """A valid lower bound in true seconds from CP-SAT's integer bound (``docs/design/cpsat.md``)."""
    a, b = objective.coefficients
    if objective.kind == "travel_time":
        return (obj_bound_int - (d.n + d.K) * d.cost_err) / COST_SCALE
    if objective.kind == "makespan":
        return (obj_bound_int - d.E - d.wait_err) / TIME_SCALE
    top = max(a, b)
    wa, wb = _int_weights(a, b)
    # integer objective = wa·C + wb·cmax ≈ (DEN/top)·COST_SCALE·(a'·travel + b'·makespan)
    err = wa * (d.n + d.K) * d.cost_err + wb * (d.E + d.wait_err)
    approx = (obj_bound_int - err) / _objective_scale(objective)
    if abs(wa / _WEIGHT_DEN - a / top) < 1e-12 and abs(wb / _WEIGHT_DEN - b / top) < 1e-12:
        return approx  # the weights are exact in thousandths
    # the rounded weights differ from (a, b)/top by da, db: remove that slack (travel time is
    # at most K·l0 — each route travels less than it lasts — and the makespan at most l0)
    da, db = abs(wa / _WEIGHT_DEN - a / top), abs(wb / _WEIGHT_DEN - b / top)
    horizon = (float(d.L0) + d.E + 1) / TIME_SCALE
    return approx - top * (da * d.K * horizon + db * horizon)
