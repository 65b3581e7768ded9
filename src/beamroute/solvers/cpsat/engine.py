"""Fast exact engine for MP-CUA and MP-CA on OR-Tools CP-SAT (issue 4).

What it solves
--------------
The same problems as the paper's MILP (:mod:`beamroute.solvers.milp`): K identical robots
leave the depot at ``e_0``, together serve every visit node once (p1–p4), start service
inside the windows (tw4), are back by ``l_0`` (tw3), follow the no-wait timing of
tw_arriv1–2 (or may wait, ``instance.allow_wait``, SPEC §4), and under MP-CA
(``scheme="ca"``) never serve a conflict pair at overlapping times (col1–col4). Objectives:
``travel_time`` (paper: ``Σ T_ij x_ij``, seconds), ``makespan`` (latest return, seconds),
``weighted`` (``a·travel + b·makespan`` with ``weights=(a, b)``).

Design (each part measured to pay; see ``benchmarks/README.md``)
----------------------------------------------------------------
* **No robot index.** Robots are identical, so instead of the paper's ``x_ijk`` there is one
  literal ``x_ij`` per arc of the graph on ``{0, 1..n}`` (depot 0 stands for both 0 and
  n+1) and one ``AddMultipleCircuit`` (every visit node on exactly one depot circuit, p3–p4,
  no subtours) with exactly K arcs out of the depot (p1–p2; no ``0→0`` arc, so every robot
  serves a node). This removes the K! robot permutations of the MILP outright.
* **Routing first.** For ``travel_time`` the objective depends on the arcs only. Round 0
  solves the pure routing relaxation (no time variables at all). Its exact no-wait times
  follow from the routes (``Plan.from_routes``); if that plan is valid it is optimal.
* **Route reversal.** Reversing a route keeps its travel time (and under no-wait its
  duration) and changes only its times; so for every round's optimum all ``2^K`` reversal
  combinations are tried, and any valid one is optimal for the round's bound.
* **Repair heuristic (warm start).** If no reversal is valid, the reversals × single-node
  relocations of the round's optimum are sorted by travel-time increase and checked exactly
  in that order (a few ms); the first valid one is the cheapest valid neighbour. It becomes the
  incumbent and the next round's hint, and if its cost equals the round's bound it is
  optimal without another round. (Without it, finding any collision-free plan was the slow
  part of a round: ~10 s at n = 30 for one seed.) When the routing optimum breaks the
  horizon (n = 50: one 48-node route of ~325 s), a split heuristic (cut a route in two,
  dissolve a small route by cheapest insertion, then a descent of valid relocations and
  segment reversals) gives the first incumbent, so a time limit returns a plan.
* **Horizon cuts** (what makes n = 50 provable). When the routing optimum has a route that
  returns after ``l_0`` (n = 50: one 48-node route of ~325 s), its node set ``S`` is proven
  unable to form one route in *any* order — a CP-SAT circuit over ``S ∪ {0}`` with the
  travel capped at ``l_0 − e_0 − Σ_S w_i`` is infeasible; travel times are Euclidean, so
  no route containing ``S`` is shorter — and the valid inequality ``x(δ⁺(S)) ≥ 2`` (``S``
  is not one stretch of one route) enters the *routing* model, which is solved again. Each
  round is still a relaxation (its bound is valid); after 2–13 rounds of 0.1–2 s the routing
  optimum fits the horizon and is optimal, or the cuts go on into the model with times.
  Without them neither CP-SAT's LP (big-M time rows, an arc time-flow formulation, a
  per-robot duration row — all tried) nor its search (1 or 8 workers, LB tree search)
  lifted the bound above the routing bound: 2–4 % gaps at 60 s. Shrinking each set to a
  smaller proven-too-long subset before cutting was tried too: 2–5× slower at n = 50 (the
  proofs cost more than they save). At most :data:`MAX_SET_CUT_ROUNDS` such rounds: an
  infeasible horizon has exponentially many too-long sets, and the model with times proves
  infeasibility directly.
* **Collision cuts.** No-wait means the routes fix every time, so conflict pairs can enter the
  model only when a round's optimum (or one of its reversals) violates them: a cut loop.
  Each round is a relaxation of the full problem, so its bound is valid; the loop stops when
  a round's optimum, a reversal or the repair is valid at the bound. From round 1 on the
  model has integer start times ``τ_i`` (below) with the windows and the return
  constraint, and each pair is ``z → τ_i + w_i ≤ τ_j``, ``¬z → τ_j + w_j ≤ τ_i`` (col2–col3,
  no big-M). ``lazy="auto"`` puts all pairs that can collide in at once when there are at
  most :data:`EAGER_MAX_PAIRS` (n ≈ 18: one time round instead of two or three), else lazily
  (n ≥ 30: 1–8 of 30–100 pairs are ever needed).
* **LB tree search** (CP-SAT ``optimize_with_lb_tree_search``) in the rounds with times when
  only collisions bind: there the LP bound is right at once and the proof is the hard part
  (halves the worst n = 30 case). Not when the horizon binds (horizon cuts were needed, or
  windows bind): n = 50 seed 10 MP-CA 19.8 s without it, 39 s with it.
* **Tight bounds.** Earliest/latest start per node by a shortest-path fixpoint over
  ``w_i + T_ij`` (with windows), arcs that cannot be on any feasible route removed, and
  conflict pairs whose possible service intervals cannot meet never enter.
* ``linearization_level=2`` makes CP-SAT add its circuit (subtour) cuts to the LP; with a
  single worker the default level adds none, and the engine is ~10–100× slower (n = 30:
  0.06 s instead of 0.24–5 s for the routing round).

Tried and dropped: one robot index per route with ``AddCircuit`` per robot and a linear
duration row per robot (weaker and slower at n = 50), CP-SAT's ``interleave_search`` on one
worker (slower), and ``≥`` instead of ``=`` for the no-wait times (no better at n = 50).

Integer scaling (CP-SAT needs integers), and why it never lies
---------------------------------------------------------------
Travel costs are ``c_ij = round(T_ij · COST_SCALE)``. Every plan uses exactly ``n + K`` arcs,
so a plan's true travel time differs from ``c/COST_SCALE`` by at most
``(n + K)·δ/COST_SCALE`` (δ ≤ 0.5, the largest rounding error); the reported ``bound`` is the
CP-SAT bound minus that, in true seconds, and ``objective`` is the plan's exact travel
time. Times are integers in units of ``1/TIME_SCALE`` s.

* No-wait: ``τ_j = τ_i + round((w_i + T_ij)·TIME_SCALE)``, so ``|τ_j − TIME_SCALE·t_j| ≤ E``
  with ``E = ⌈(n + 1)·δ⌉ + 1`` units (δ ≤ 0.5 the largest rounding error; ``E = 0`` when every
  duration is a whole number of units, e.g. hand-made instances with round numbers, so
  touching service intervals stay allowed). Every time constraint that can bind is tightened
  by ``E`` (``2E`` for collisions, except between a node and its direct successor, which
  never overlap): an integer-feasible plan is exactly feasible in real seconds.
* Waiting: durations rounded *up* (values within :data:`SNAP` of an integer snap to it),
  windows rounded inwards, the returned start times are ``τ/TIME_SCALE``: again
  integer-feasible ⇒ exactly feasible.

So a returned plan is always valid (it is also re-checked here with 1e-9 s tolerance; a
failing plan would be excluded by a no-good cut and the round repeated). The optimality
proof holds for the problem whose time constraints are tightened by at most
``2E/TIME_SCALE`` seconds (2E = 20–54 µs for generated instances with n = 18–50; 0 for
exact data): it can differ from the real optimum only if a better plan has a time slack
below that. ``bound`` is always a valid bound of the *tightened* problem.

Status: one table, :data:`CPSAT_STATUS`, maps each CP-SAT status of a round to ours. The
engine returns ``optimal`` only if the last round was proven optimal *and* its plan (or a
reversal with the same cost) is valid for the full problem with the true gap ≤
:data:`OPTIMAL_REL_GAP`.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

import ortools
from ortools.sat.python import cp_model

from ...instance import Instance
from ...plan import TIME_TOL, Plan, collisions, validate
from ...timing import reversals
from ..lns.params import LNSParams
from ..options import SolveOptions
from ..registry import ENGINES
from ..result import OPTIMAL_GAP, EngineStats, Result, Status, Termination, engine_statuses, relative_gap
from .params import CPSATParams

__all__ = ["COST_SCALE", "CPSAT_STATUS", "OPTIMAL_REL_GAP", "TIME_SCALE", "CPSATStats", "solve_cpsat"]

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

#: CP-SAT status name of one solve → (our status with a solution, without one).
#: A round's FEASIBLE/OPTIMAL solution still has to pass the full problem's check (lazy
#: collisions); :func:`solve_cpsat` downgrades OPTIMAL otherwise.
CPSAT_STATUS: dict[str, tuple[Status, Status]] = engine_statuses("cpsat")  # rows of result.STATUS_TABLE

SOLVER_NAME = "cpsat"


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


def _prepare(ins: Instance, scheme: str) -> _Data:
    n, K = ins.n, ins.robots
    end = n + 1
    T, w, win = ins.travel, ins.all_service, ins.all_windows
    e0, l0 = float(ins.depot_window[0]), float(ins.depot_window[1])
    S = TIME_SCALE
    # durations on the merged graph: column 0 is the end depot n+1; row 0 leaves at e0
    idx = np.r_[np.arange(n + 1)]
    tgt = np.r_[end, np.arange(1, n + 1)]
    x = w[idx][:, None] + T[np.ix_(idx, tgt)]  # [n+1, n+1] seconds
    x[0, 1:] = e0 + T[0, 1:end]  # first node: τ_j = e0 + T_0j (absolute)
    x[0, 0] = np.inf
    wait = bool(ins.allow_wait)
    xs = x * S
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
    C = np.round(T[np.ix_(idx, tgt)] * COST_SCALE)
    cerr = np.abs(C - T[np.ix_(idx, tgt)] * COST_SCALE)
    np.fill_diagonal(cerr, 0.0)
    cost_err = float(cerr.max())

    # windows in integer time; no-wait tightens by E (conservative)
    el = np.r_[0.0, win[1:end, 0]]
    ll = np.r_[0.0, win[1:end, 1]]
    W = np.r_[0.0, _up(w[1:end] * S)]
    Lmax = int(_down(np.array(l0 * S))) - E
    win_lo = np.full(n + 1, -1.0)
    lo = np.full(n + 1, -np.inf)
    hi = np.full(n + 1, np.inf)
    # earliest start: shortest path in D from the depot (fixpoint, also with waiting)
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
    # latest start: must still reach the depot by Lmax, directly or via a successor
    # (greatest fixpoint from above, so every iterate is a valid upper bound)
    win_hi = _down(ll[1:] * S) - E
    hi[1:] = win_hi
    Dn = np.where(np.isfinite(D[1:, 1:]), D[1:, 1:], np.inf)
    for _ in range(n + 1):
        via = np.max(hi[None, 1:] - Dn, axis=1)
        new = np.minimum(win_hi, np.maximum(Lmax - D[1:, 0], via))
        if np.array_equal(new, hi[1:]):
            break
        hi[1:] = new
    arc_ok = np.isfinite(D)
    # an arc i→j is possible only if some start at i in [lo_i, hi_i] reaches j in time
    lo_i = np.r_[0.0, lo[1:]]
    reach = lo_i[:, None] + np.where(arc_ok, D, 0)
    reach[0, :] = D[0, :]
    arc_ok[:, 1:] &= reach[:, 1:] <= hi[None, 1:]
    if not wait:  # first node exactly at D[0, j]: must respect a binding lower window
        arc_ok[0, 1:] &= D[0, 1:] >= np.where(win_lo[1:] >= 0, win_lo[1:], -np.inf)
    arc_ok[1:, 0] &= lo[1:] + D[1:, 0] <= Lmax
    arc_ok[0, 0] = False

    pairs = np.zeros((0, 2), dtype=np.int64)
    if scheme == "ca" and len(ins.conflicts):
        p = np.asarray(ins.conflicts, dtype=np.int64)
        i, j = p[:, 0], p[:, 1]
        # intervals [lo, hi + W] that cannot meet never collide
        meet = (lo[i] - E < hi[j] + W[j] + E) & (lo[j] - E < hi[i] + W[i] + E)
        pairs = p[meet]
    return _Data(n, K, wait, D, C, cost_err, E, wait_err, lo, hi, win_lo, Lmax, W, arc_ok, pairs)


def _up(v: np.ndarray) -> np.ndarray:
    """Round up to integer units, snapping values within :data:`SNAP` of an integer to it."""
    r = np.round(v)
    with np.errstate(invalid="ignore"):
        return np.where(np.abs(v - r) <= SNAP, r, np.ceil(v))


def _down(v: np.ndarray) -> np.ndarray:
    """Round down to integer units, snapping values within :data:`SNAP` of an integer to it."""
    r = np.round(v)
    with np.errstate(invalid="ignore"):
        return np.where(np.abs(v - r) <= SNAP, r, np.floor(v))


# --------------------------------------------------------------------- model
@dataclass
class _Model:
    model: object
    x: dict  # (i, j) → literal
    tau: list | None
    cmax: object | None
    pairs_in: set = field(default_factory=set)
    objective_scale: float = COST_SCALE


def _build(d: _Data, with_time: bool, objective: str, weights: tuple[float, float]):

    m = cp_model.CpModel()
    n = d.n
    # variables: one literal per possible arc (0 = depot)
    x = {}
    arcs = []
    for i in range(n + 1):
        for j in range(n + 1):
            if d.arc_ok[i, j]:
                b = m.NewBoolVar(f"x{i}_{j}")
                x[i, j] = b
                arcs.append((i, j, b))
    # p1–p4: every node on one depot circuit; exactly K robots leave
    m.AddMultipleCircuit(arcs)
    m.Add(sum(x[0, j] for j in range(1, n + 1) if (0, j) in x) == d.K)
    tau, cmax = None, None
    if with_time:
        tau = [None] + [m.NewIntVar(int(d.lo[i]), int(d.hi[i]), f"t{i}") for i in range(1, n + 1)]
        for (i, j), b in x.items():
            dij = int(d.D[i, j])
            if j == 0:  # tw3: back at the depot by l0 (tightened)
                m.Add(tau[i] + dij <= d.L0).OnlyEnforceIf(b)
            elif i == 0:  # tw1 / tw_arriv1
                if d.wait:
                    m.Add(tau[j] >= dij).OnlyEnforceIf(b)
                else:
                    m.Add(tau[j] == dij).OnlyEnforceIf(b)
            else:  # tw2 / tw_arriv2
                if d.wait:
                    m.Add(tau[j] >= tau[i] + dij).OnlyEnforceIf(b)
                else:
                    m.Add(tau[j] == tau[i] + dij).OnlyEnforceIf(b)
    # objective
    travel_w, mk_w = _weights(objective, weights)
    scale = COST_SCALE
    if mk_w > 0:
        if not with_time:
            raise AssertionError("makespan needs time variables")
        cmax = m.NewIntVar(0, int(d.L0), "makespan")
        for (i, j), b in x.items():
            if j == 0:
                m.Add(cmax >= tau[i] + int(d.D[i, 0])).OnlyEnforceIf(b)
    if objective == "travel_time":
        m.Minimize(sum(int(d.C[i, j]) * b for (i, j), b in x.items()))
    elif objective == "makespan":
        m.Minimize(cmax)
        scale = TIME_SCALE
    else:
        # weighted: a·travel + b·makespan in units of 1/COST_SCALE s; weights kept to 1e-3
        # of the larger weight by scaling both to integers (COST_SCALE == TIME_SCALE).
        wa, wb = _int_weights(travel_w, mk_w)
        obj = sum(wa * int(d.C[i, j]) * b for (i, j), b in x.items())
        if mk_w > 0:
            obj = obj + wb * cmax
        m.Minimize(obj)
        scale = COST_SCALE * _WEIGHT_DEN / max(travel_w, mk_w)
    return _Model(m, x, tau, cmax, set(), scale)


_WEIGHT_DEN = 1000


def _weights(objective: str, weights: tuple[float, float]) -> tuple[float, float]:
    if objective == "travel_time":
        return 1.0, 0.0
    if objective == "makespan":
        return 0.0, 1.0
    a, b = (float(v) for v in weights)
    return a, b


def _int_weights(a: float, b: float) -> tuple[int, int]:
    top = max(a, b)
    return int(round(a / top * _WEIGHT_DEN)), int(round(b / top * _WEIGHT_DEN))


def _add_pair(mm: _Model, d: _Data, i: int, j: int) -> None:
    """col2–col3 for pair (i, j): either i ends before j starts or j before i (no big-M)."""
    if (i, j) in mm.pairs_in:
        return
    mm.pairs_in.add((i, j))
    m, tau = mm.model, mm.tau
    z = m.NewBoolVar(f"z{i}_{j}")
    margin = 2 * d.E
    first = [z]
    second = [z.Not()]
    # a direct successor never overlaps (exact no-wait times); only if the rounded duration is
    # within the margin (nodes almost on top of each other) must the margin not forbid the arc
    if margin and (i, j) in mm.x and d.D[i, j] - d.W[i] < margin:
        first.append(mm.x[i, j].Not())
    if margin and (j, i) in mm.x and d.D[j, i] - d.W[j] < margin:
        second.append(mm.x[j, i].Not())
    m.Add(tau[i] + int(d.W[i]) + margin <= tau[j]).OnlyEnforceIf(first)
    m.Add(tau[j] + int(d.W[j]) + margin <= tau[i]).OnlyEnforceIf(second)


def _add_set_cut(mm: _Model, S: frozenset) -> None:
    """``x(δ⁺(S)) ≥ 2``: the nodes of ``S`` are not one contiguous stretch of one route."""
    mm.model.Add(sum(b for (i, j), b in mm.x.items() if i in S and j not in S) >= 2)


def _one_route_too_long(ins: Instance, d: _Data, S: frozenset, time_limit: float, min_time: float) -> bool | None:
    """Can no single route serve every node of ``S``? (``True``: proven; else ``None``.)

    A route that serves ``S`` (with or without other nodes, in any order, waiting or not)
    lasts at least ``TSP(S ∪ {0}) + Σ_S w_i``: travel times are Euclidean, so shortcutting the
    other nodes never makes a tour longer. A CP-SAT circuit over ``S ∪ {0}`` with the travel
    capped at ``l_0 − e_0 − Σ_S w_i + TIME_TOL`` (plus the integer rounding of the costs)
    that is INFEASIBLE proves it: then ``x(δ⁺(S)) ≥ 2`` is valid for every plan the
    validator accepts.
    """

    if time_limit <= min_time:
        return None
    nodes = [0, *sorted(S)]
    e0, l0 = (float(v) for v in ins.depot_window)
    cap = l0 - e0 - float(ins.all_service[list(S)].sum()) + TIME_TOL
    # integer tour cost c satisfies true ≥ (c − (|S| + 1)·δ)/COST_SCALE; c > cap_int ⇒ true > cap
    cap_int = math.floor(cap * COST_SCALE + len(nodes) * d.cost_err)
    if cap_int < 0:
        return True
    m = cp_model.CpModel()
    arcs, cost = [], []
    for a, i in enumerate(nodes):
        for b, j in enumerate(nodes):
            if a != b:
                lit = m.NewBoolVar("")
                arcs.append((a, b, lit))
                cost.append(int(d.C[i, j]) * lit)
    m.AddCircuit(arcs)
    m.Add(sum(cost) <= cap_int)
    solver = cp_model.CpSolver()
    solver.parameters.num_workers = 1
    solver.parameters.linearization_level = 2
    solver.parameters.max_time_in_seconds = time_limit
    st, interrupted = _run(solver, m)
    if interrupted:
        raise KeyboardInterrupt
    return True if solver.StatusName(st) == "INFEASIBLE" else None


def _too_long_sets(ins: Instance, d: _Data, plan: Plan, known: list, deadline: float | None,
                   set_cut_time: float, set_cut_min_s: float) -> list:
    """Node sets of the routes of ``plan`` that return late and that no single route can serve
    in any order (:func:`_one_route_too_long`): each is a valid horizon cut."""
    l0 = float(ins.depot_window[1])
    out = []
    for r, ret in zip(plan.routes, plan.returns):
        S = frozenset(r)
        if ret <= l0 + TIME_TOL or len(S) < 2 or S in known or S in out:
            continue
        left = set_cut_time if deadline is None else min(set_cut_time, deadline - time.perf_counter())
        if _one_route_too_long(ins, d, S, left, set_cut_min_s):
            out.append(S)
    return out


def _run(solver, model) -> tuple[int, bool]:
    """``solver.Solve(model)`` that a Ctrl-C stops cleanly: ``(status, interrupted)``.

    CP-SAT's own SIGINT catching is off (it leaves SIGINT at the C default after a solve, so
    a Ctrl-C *between* two solves killed the process without a word, and one that landed
    just as a solve finished was lost). Instead the solve runs in a worker thread while the
    main thread waits; a ``KeyboardInterrupt`` there calls ``StopSearch()``, the solve returns
    what it has, and ``interrupted`` tells the caller to stop.
    """
    solver.parameters.catch_sigint_signal = False
    if threading.current_thread() is not threading.main_thread():
        return solver.Solve(model), False
    box: dict = {}
    done = threading.Event()  # not Thread.join: a KeyboardInterrupt inside join() can leave
    # is_alive() False while the thread still runs (CPython 3.11)

    def work() -> None:
        try:
            box["status"] = solver.Solve(model)
        except BaseException as exc:  # pragma: no cover - re-raised below
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=work, daemon=True).start()
    interrupted = False
    while not done.is_set():
        try:
            done.wait(0.05)
        except KeyboardInterrupt:
            interrupted = True
        if interrupted:
            # again on every wake-up: a StopSearch() that lands before the worker has
            # entered Solve() is a no-op (seen under load: the solve then ran on to its
            # time limit and the Ctrl-C test timed out)
            solver.StopSearch()
    if "error" in box:
        raise box["error"]
    return box["status"], interrupted


# ------------------------------------------------------------------ helpers
def _routes(solver, mm: _Model, n: int) -> list[list[int]]:
    succ = {i: j for (i, j), b in mm.x.items() if solver.BooleanValue(b)}
    routes = []
    for j in range(1, n + 1):
        if (0, j) in mm.x and solver.BooleanValue(mm.x[0, j]):
            r = [j]
            while succ[r[-1]] != 0 and len(r) <= n:
                r.append(succ[r[-1]])
            routes.append(r)
    return routes


def _plan_from_solution(ins: Instance, d: _Data, solver, mm: _Model, routes) -> Plan:
    if not d.wait or mm.tau is None:
        return Plan.from_routes(ins, routes)
    T, w = ins.travel, ins.all_service
    start = [tuple(solver.Value(mm.tau[v]) / TIME_SCALE for v in r) for r in routes]
    returns = [s[-1] + w[r[-1]] + T[r[-1], ins.end] for r, s in zip(routes, start)]
    return Plan(tuple(map(tuple, routes)), tuple(start), tuple(returns))


def _valid(ins: Instance, plan: Plan, scheme: str) -> bool:
    return not validate(ins, plan, scheme, tol=CHECK_TOL)


def _reversals(ins: Instance, routes) -> list[Plan]:
    """Plans with every combination of reversed routes (earliest times), identity first."""
    return [Plan.from_routes(ins, rs) for rs in reversals(routes)]


class _Checker:
    """Fast exact validity check of candidate routes (the same float operations as
    :meth:`Plan.from_routes`; the accepted plan is re-checked by :func:`validate`)."""

    def __init__(self, ins: Instance, scheme: str) -> None:
        self.ins = ins
        self.T = ins.travel
        self.w = ins.all_service
        self.e = ins.all_windows[:, 0]
        self.l = ins.all_windows[:, 1]
        self.e0, self.l0 = float(ins.depot_window[0]), float(ins.depot_window[1])
        self.end = ins.end
        self.wait = bool(ins.allow_wait)
        p = np.asarray(ins.conflicts, dtype=np.int64).reshape(-1, 2) if scheme == "ca" else np.zeros((0, 2), int)
        self.pi, self.pj = p[:, 0], p[:, 1]

    def ok(self, routes) -> bool:
        T, w, e, l, tol = self.T, self.w, self.e, self.l, CHECK_TOL
        n = self.ins.n
        t = np.zeros(n + 2)
        rob = np.zeros(n + 2, dtype=np.int64)
        for k, r in enumerate(routes):
            tt, prev = self.e0, 0
            for v in r:
                tt = tt + w[prev] + T[prev, v]
                if self.wait and tt < e[v]:
                    tt = float(e[v])
                if tt < e[v] - tol or tt > l[v] + tol:
                    return False
                t[v] = tt
                rob[v] = k + 1
                prev = v
            if tt + w[prev] + T[prev, self.end] > self.l0 + tol:
                return False
        if len(self.pi):
            i, j = self.pi, self.pj
            diff = rob[i] != rob[j]
            lo = np.maximum(t[i], t[j])
            hi = np.minimum(t[i] + w[i], t[j] + w[j])
            if np.any(diff & (hi - lo > tol)):
                return False
        return True

    def travel(self, routes) -> float:
        T = self.T
        return float(sum(T[[0, *r], [*r, self.end]].sum() for r in routes))


def _relocations(T: np.ndarray, end: int, routes) -> list[tuple]:
    """Every single-node relocation ``(delta travel, v, from route, to route, position)``,
    sorted by delta; a route's last node is never moved out (every robot serves a node)."""
    K = len(routes)
    cands = []  # (delta, v, from route, to route, position)
    for a, r in enumerate(routes):
        if len(r) == 1:
            continue  # every robot must serve a node
        for p, v in enumerate(r):
            pa = r[p - 1] if p > 0 else 0
            na = r[p + 1] if p + 1 < len(r) else end
            rem = T[pa, na] - T[pa, v] - T[v, na]
            reduced = r[:p] + r[p + 1:]
            for b in range(K):
                rb = reduced if b == a else routes[b]
                xs = np.array([0, *rb])
                ys = np.array([*rb, end])
                ins = T[xs, v] + T[v, ys] - T[xs, ys]
                for q in range(len(xs)):
                    if b == a and q == p:
                        continue
                    cands.append((rem + ins[q], v, a, b, q))
    cands.sort(key=lambda c: c[0])
    return cands


def _two_opts(T: np.ndarray, end: int, routes) -> list[tuple]:
    """Every segment reversal ``(delta travel, route, i, j)`` (reverse ``r[i:j]``), sorted."""
    out = []
    for k, r in enumerate(routes):
        seq = np.array([0, *r, end])
        m = len(r)
        for i in range(m - 1):
            a, b = seq[i], seq[i + 1]
            js = np.arange(i + 2, m + 1)
            c, dd = seq[js], seq[js + 1]
            delta = T[a, c] + T[b, dd] - T[a, b] - T[c, dd]
            out += [(float(x), k, i, int(j)) for x, j in zip(delta, js)]
    out.sort(key=lambda c: c[0])
    return out


def _improve(chk: _Checker, routes, budget_s: float):
    """Descent over valid plans: apply the cheapest improving valid relocation or segment
    reversal until none is left (or the budget is spent). Returns routes."""
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    routes = [list(r) for r in routes]
    while time.perf_counter() < t_end:
        moved = False
        for delta, v, a, b, q in _relocations(T, end, routes):
            if delta >= -1e-9 or time.perf_counter() > t_end:
                break
            new = [list(r) for r in routes]
            new[a].remove(v)
            new[b].insert(q, v)
            if chk.ok(new):
                routes, moved = new, True
                break
        if not moved:
            for delta, k, i, j in _two_opts(T, end, routes):
                if delta >= -1e-9 or time.perf_counter() > t_end:
                    break
                new = [list(r) for r in routes]
                new[k][i:j] = new[k][i:j][::-1]
                if chk.ok(new):
                    routes, moved = new, True
                    break
        if not moved:
            break
    return routes


def _repair(chk: _Checker, routes, budget_s: float, max_checks: int):
    """Cheapest valid plan among the route reversals and single-node relocations of ``routes``.

    Candidates are sorted by travel-time increase and checked exactly in that order, so the
    first valid one is the cheapest valid neighbour. Returns routes or ``None``.
    """
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    K = len(routes)
    routes = [list(r) for r in routes]

    def with_flips(rs, changed):
        for flips in itertools.product((False, True), repeat=len(changed)):
            out = [list(r) for r in rs]
            for f, k in zip(flips, changed):
                if f:
                    out[k].reverse()
            yield out

    for cand in with_flips(routes, [k for k in range(K) if len(routes[k]) > 1]):
        if chk.ok(cand):
            return cand
    cands = _relocations(T, end, routes)
    checks = 0
    for _, v, a, b, q in cands:
        new = [list(r) for r in routes]
        new[a].remove(v)
        new[b].insert(q, v)
        changed = sorted({a, b})
        changed = [k for k in changed if len(new[k]) > 1]
        for cand in with_flips(new, changed):
            checks += 1
            if chk.ok(cand):
                return cand
        if checks >= max_checks or time.perf_counter() > t_end:
            break
    return None


def _split_repair(chk: _Checker, routes, budget_s: float, max_dissolve: int):
    """A valid plan for a too-long route: cut one route in two, dissolve another route into
    the rest by cheapest insertion (keeps K routes), try the reversals; cheapest valid wins.

    For plans whose routing optimum breaks the horizon (one long route, n ≈ 50). Returns
    routes or ``None``.
    """
    t_end = time.perf_counter() + budget_s
    T, end = chk.T, chk.end
    K = len(routes)
    best, best_cost = None, math.inf

    def cheapest_insert(rs, v):
        top = (math.inf, 0, 0)
        for b, r in enumerate(rs):
            xs = np.array([0, *r])
            ys = np.array([*r, end])
            delta = T[xs, v] + T[v, ys] - T[xs, ys]
            q = int(np.argmin(delta))
            if delta[q] < top[0]:
                top = (float(delta[q]), b, q)
        rs[top[1]].insert(top[2], v)

    for a, r in enumerate(routes):
        if len(r) < 2:
            continue
        for p in range(1, len(r)):
            base = [list(x) for k, x in enumerate(routes) if k != a] + [list(r[:p]), list(r[p:])]
            for q in range(len(base)):
                if len(base[q]) > max_dissolve:
                    continue  # dissolve only small routes (cheap, and what pays)
                rest = [list(x) for k, x in enumerate(base) if k != q]
                for v in sorted(base[q], key=lambda u: -T[0, u]):
                    cheapest_insert(rest, v)
                if len(rest) != K or any(len(x) == 0 for x in rest):
                    continue
                cost = chk.travel(rest)
                if cost >= best_cost:
                    continue
                long_ = [k for k in range(K) if len(rest[k]) > 1]
                for flips in itertools.product((False, True), repeat=len(long_)):
                    cand = [list(x) for x in rest]
                    for f, k in zip(flips, long_):
                        if f:
                            cand[k].reverse()
                    if chk.ok(cand):
                        best, best_cost = cand, cost
                        break
            if time.perf_counter() > t_end:
                return best
    return best


def _hint(mm: _Model, plan: Plan) -> None:
    """Hint the arcs of ``plan`` (times follow from them)."""
    m = mm.model
    m.ClearHints()
    used = set()
    for r in plan.routes:
        seq = [0, *r, 0]
        used.update(zip(seq[:-1], seq[1:]))
    for key, b in mm.x.items():
        m.AddHint(b, key in used)


def _bound_true(obj_bound_int: float, mm: _Model, d: _Data, objective: str, weights) -> float:
    """A valid lower bound in true seconds from CP-SAT's integer bound (see module doc)."""
    a, b = _weights(objective, weights)
    if objective == "travel_time":
        return (obj_bound_int - (d.n + d.K) * d.cost_err) / COST_SCALE
    if objective == "makespan":
        return (obj_bound_int - d.E - d.wait_err) / TIME_SCALE
    top = max(a, b)
    wa, wb = _int_weights(a, b)
    # integer objective = wa·C + wb·cmax ≈ (DEN/top)·COST_SCALE·(a'·travel + b'·makespan)
    err = wa * (d.n + d.K) * d.cost_err + wb * (d.E + d.wait_err)
    approx = (obj_bound_int - err) / mm.objective_scale
    if abs(wa / _WEIGHT_DEN - a / top) < 1e-12 and abs(wb / _WEIGHT_DEN - b / top) < 1e-12:
        return approx  # the weights are exact in thousandths
    # the rounded weights differ from (a, b)/top by da, db: remove that slack (travel time is
    # at most K·l0 — each route travels less than it lasts — and the makespan at most l0)
    da, db = abs(wa / _WEIGHT_DEN - a / top), abs(wb / _WEIGHT_DEN - b / top)
    horizon = (float(d.L0) + d.E + 1) / TIME_SCALE
    return approx - top * (da * d.K * horizon + db * horizon)


# ----------------------------------------------------------------- engine
def solve_cpsat(instance: Instance, scheme: str, options: SolveOptions, params: CPSATParams) -> Result:
    """Solve MP-CUA (``scheme="cua"``) or MP-CA (``"ca"``) exactly with CP-SAT.

    Args:
        instance: the instance (no-wait per the paper, or ``allow_wait``).
        scheme: ``"ca"`` (MP-CA, col1–col4) or ``"cua"`` (MP-CUA).
        time_limit: wall-clock seconds for the whole solve (all rounds), ``None``: no limit.
        seed: CP-SAT ``random_seed``; with ``threads=1`` the result is deterministic.
        threads: CP-SAT ``num_workers``.
        objective: ``travel_time`` (seconds, paper), ``makespan`` (seconds) or ``weighted``
            (``weights=(a, b)`` → ``a·travel + b·makespan``). The integer model keeps the
            weights in thousandths of the larger one: weights like (1, 0.5) are exact and
            get proven optima; others (1, 1/3) return ``feasible`` with the honest gap.
        lazy: add collision pairs only when violated (cut loop); ``False``: all at once
            (after the routing round); ``"auto"``: all at once if at most
            :data:`EAGER_MAX_PAIRS` pairs can collide, else lazily.
        lb_tree_search: CP-SAT's lower-bound tree search in the rounds with times (where the
            proof, not the incumbent, is the hard part).
        routing_first: for ``travel_time``, solve the time-free routing relaxation first.
        reversal: try every combination of reversed routes of each round's optimum.
        repair: for ``travel_time``, search the reversals and single-node relocations of a
            round's (invalid) optimum for the cheapest valid plan: an incumbent and hint.
        horizon_cuts: when a routing round's route cannot return by ``l_0`` in any order,
            cut its node set (``x(δ⁺(S)) ≥ 2``) and repeat the routing round (module doc).
        linearization_level: CP-SAT LP level (2: circuit cuts; see module docstring).
        max_rounds: cap on cut-loop rounds.
        verbose: CP-SAT search log.
        cpsat_params: extra CP-SAT parameters (name → value), applied last.
        initial: optional starting routes (one list of visit nodes per robot, e.g. an earlier
            plan's): if valid, the first incumbent and every round's hint.
        warm_start: when a round with times — or a routing round after horizon cuts (the horizon
            binds) — is about to start without any plan, ``n ≥``
            :data:`WARM_MIN_N` and at least :data:`WARM_MIN_LEFT` s are left, first run the
            heuristic (at most :data:`WARM_ITERATIONS` iterations and :data:`WARM_MAX_S` s or
            :data:`WARM_FRAC` of the time left) for an incumbent and hint. Without it CP-SAT
            can end a time limit with no plan where the heuristic finds one in milliseconds
            (n = 22, K = 6, waiting, weighted objective: nothing in 20 s). ``stats`` records
            ``warm_start_s`` and ``warm_start_objective``.

    Returns:
        A :class:`Result`; ``objective`` and ``bound`` in true seconds (see module doc).
    """
    version = ortools.__version__
    time_limit, seed, threads = options.time_limit, options.seed, options.threads
    objective, weights = options.objective.kind, options.objective.weights
    lazy, lb_tree_search, routing_first = params.lazy, params.lb_tree_search, params.routing_first
    reversal, repair, horizon_cuts = params.reversal, params.repair, params.horizon_cuts
    linearization_level, max_rounds, verbose = params.linearization_level, params.max_rounds, params.verbose
    cpsat_params, warm_start = params.cpsat_params, params.warm_start
    initial = options.initial_routes(instance.n, instance.robots)
    if lazy == "auto":
        lazy = True  # decided below, once the pairs that can collide are known
        auto_lazy = True
    else:
        auto_lazy = False
    t_start = time.perf_counter()
    deadline = None if time_limit is None else t_start + float(time_limit)
    d = _prepare(instance, scheme)
    build_time = time.perf_counter() - t_start
    if auto_lazy:
        lazy = len(d.pairs) > params.eager_max_pairs
    stats_lazy = lazy
    dead = np.flatnonzero(d.lo[1:] > d.hi[1:]) + 1
    if len(dead):
        return Result(status=Status.INFEASIBLE, termination=Termination.INFEASIBLE, scheme=scheme, solver=SOLVER_NAME,
                      solver_version=version, build_time=build_time, objective_spec=options.objective,
                      message=f"node {int(dead[0])} cannot start service inside its window and still return by l_0",
                      stats=CPSATStats())
    needs_time = objective != "travel_time" or not routing_first
    checker = _Checker(instance, scheme)

    best_plan: Plan | None = None
    best_obj = math.inf
    bound = -math.inf
    stats = CPSATStats(lazy=stats_lazy, pairs=int(len(d.pairs)), E_units=d.E, arcs=int(d.arc_ok.sum()))
    message = ""
    status: Status | None = None
    mm: _Model | None = None
    with_time = needs_time
    last_routes = None
    set_cuts: list[frozenset] = []  # node sets no single route can serve (valid cuts)
    cut_rounds = 0
    nogoods = 0
    time_binds = needs_time  # unknown without a routing round: assume the times matter

    def consider(plan: Plan) -> bool:
        nonlocal best_plan, best_obj
        if not _valid(instance, plan, scheme):
            return False
        val = options.objective.value(instance, plan)
        if val < best_obj - 1e-12:
            best_plan, best_obj = plan, val
        return True

    if initial is not None:
        routes0 = initial
        if not consider(Plan.from_routes(instance, routes0)):
            last_routes = routes0  # not valid: still a hint
    warm_tried = not warm_start or d.n < params.warm_min_n

    try:  # Ctrl-C: inside a solve _run stops it (and the round ends here); else KeyboardInterrupt
        for rnd in range(max_rounds):
            if (with_time or set_cuts) and best_plan is None and not warm_tried:  # no plan, and finding one is hard
                warm_tried = True
                left = None if deadline is None else deadline - time.perf_counter()
                if left is None or left >= params.warm_min_left:
                    tw = time.perf_counter()
                    budget = params.warm_max_s if left is None else min(params.warm_max_s, params.warm_frac * left)
                    h = ENGINES["heuristic"].load()(  # lazy: numba kernels load only for a warm start
                        instance, scheme, SolveOptions(time_limit=budget, seed=seed, objective=options.objective),
                        LNSParams(iterations=params.warm_iterations))
                    jit = float(getattr(h.stats, "jit_s", 0.0) or 0.0)  # kernel loading: build time, not search
                    build_time += jit
                    if deadline is not None:
                        deadline += jit
                    stats.warm_start_s = round(time.perf_counter() - tw - jit, 3)
                    stats.warm_start_objective = h.objective
                    if h.plan is not None:
                        consider(h.plan)
                    if getattr(h.stats, "interrupted", False):  # Ctrl-C during the warm start: stop here too
                        raise KeyboardInterrupt
            remaining = None if deadline is None else deadline - time.perf_counter()
            if remaining is not None and remaining <= params.round_min_left:
                status = Status.FEASIBLE if best_plan is not None else Status.TIME_LIMIT_NO_SOLUTION
                message = "time limit reached between rounds"
                break
            tb = time.perf_counter()
            if mm is None:
                mm = _build(d, with_time, objective, weights)
                if with_time and (not lazy):
                    for i, j in d.pairs:
                        _add_pair(mm, d, int(i), int(j))
            if best_plan is not None:
                _hint(mm, best_plan)
            elif last_routes is not None:
                _hint(mm, Plan.from_routes(instance, last_routes))
            build_time += time.perf_counter() - tb
            solver = cp_model.CpSolver()
            p = solver.parameters
            p.num_workers = int(threads)
            p.random_seed = int(seed)
            p.linearization_level = int(linearization_level)
            if with_time and lb_tree_search and not time_binds:
                p.optimize_with_lb_tree_search = True
            for key, val in (cpsat_params or {}).items():
                setattr(p, key, val)
            p.log_search_progress = bool(verbose)
            if remaining is not None:
                p.max_time_in_seconds = max(params.round_min_time, remaining - params.round_margin)
            st, interrupted = _run(solver, mm.model)
            name = solver.StatusName(st)
            stats.rounds = rnd + 1
            stats.round_status.append(name)
            stats.round_s.append(round(solver.WallTime(), 3))
            stats.round_kind.append("time" if with_time else "routing")
            with_sol, without = CPSAT_STATUS.get(name, (Status.ERROR, Status.ERROR))
            if name in ("OPTIMAL", "FEASIBLE"):
                bound = max(bound, _bound_true(solver.BestObjectiveBound(), mm, d, objective, weights))
                routes = _routes(solver, mm, d.n)
                last_routes = routes
                plan = _plan_from_solution(instance, d, solver, mm, routes)
                ok = consider(plan)
                if not ok and repair and objective == "travel_time":
                    budget = params.repair_max_s if deadline is None else max(
                        0.0, min(params.repair_max_s, params.repair_frac * (deadline - time.perf_counter())))
                    tr = time.perf_counter()
                    fixed = _repair(checker, routes, budget, params.repair_max_checks)
                    if fixed is None and best_plan is None:
                        fixed = _split_repair(checker, routes, budget, params.split_max_dissolve)
                        if fixed is not None:
                            fixed = _improve(checker, fixed, budget)
                    stats.repair_s += time.perf_counter() - tr
                    if fixed is not None:
                        consider(Plan.from_routes(instance, fixed))
                elif not ok and reversal:
                    for alt in _reversals(instance, routes)[1:]:
                        consider(alt)
                proven = name == "OPTIMAL"
                gap = relative_gap(best_obj, bound) if best_plan is not None else None
                if proven and best_plan is not None and gap is not None and gap <= OPTIMAL_REL_GAP:
                    status, message = Status.OPTIMAL, f"CP-SAT: OPTIMAL after {rnd + 1} round(s)"
                    break
                if interrupted:
                    raise KeyboardInterrupt
                if proven and ok:  # valid and proven, but the rounding slack exceeds the tolerance
                    status = Status.FEASIBLE
                    message = f"CP-SAT: OPTIMAL for the integer model, true gap {gap:.2e} > {OPTIMAL_REL_GAP:g}"
                    break
                if not proven:
                    status = Status.FEASIBLE if best_plan is not None else Status.TIME_LIMIT_NO_SOLUTION
                    message = f"CP-SAT: {name} (stopped) in round {rnd + 1}"
                    break
                # proven optimum of a relaxation that the full problem rejects: cut and repeat
                # the collisions of this optimum and of its reversals (same cost, so a later round
                # would find them next): all of them enter as cuts at once
                bad = []
                if scheme == "ca":
                    variants = _reversals(instance, routes) if reversal and not d.wait else [plan]
                    for alt in variants:
                        bad += collisions(instance, alt, CHECK_TOL)
                if not with_time:
                    if horizon_cuts and cut_rounds < params.max_set_cut_rounds:
                        tc = time.perf_counter()
                        added = 0
                        for S in _too_long_sets(instance, d, plan, set_cuts, deadline, params.set_cut_time,
                                                params.set_cut_min_s):
                            set_cuts.append(S)
                            _add_set_cut(mm, S)
                            added += 1
                        cut_rounds += bool(added)
                        stats.set_cuts = len(set_cuts)
                        stats.set_cut_s += time.perf_counter() - tc
                        if added:
                            continue  # the routing round again, without these sets as routes
                    # windows or the horizon bind: the incumbent is the hard part (no LB search)
                    time_binds = bool(set_cuts) or any(
                        v.kind != "collision" for v in validate(instance, plan, scheme, tol=CHECK_TOL))
                    stats.time_binds = time_binds
                    with_time = True
                    continue_pairs = sorted({(c.nodes[0], c.nodes[1]) for c in bad})
                    mm = _build(d, True, objective, weights)
                    for S in set_cuts:
                        _add_set_cut(mm, S)
                    for i, j in (map(tuple, d.pairs) if not lazy else continue_pairs):
                        _add_pair(mm, d, int(i), int(j))
                    stats.lazy_pairs = len(mm.pairs_in)
                    continue
                new = sorted({(c.nodes[0], c.nodes[1]) for c in bad} - mm.pairs_in)
                if not any((c.nodes[0], c.nodes[1]) not in mm.pairs_in for c in collisions(instance, plan, CHECK_TOL)):
                    new = []  # the model's own plan breaks no new pair: a rounding artefact (below)
                if not new:
                    # the integer model accepted a plan the exact check rejects: exclude it (no-good)
                    used = [mm.x[a] for r in routes for a in zip([0, *r], [*r, 0])]
                    mm.model.AddBoolOr([b.Not() for b in used])
                    nogoods += 1
                    stats.nogoods = nogoods
                    continue
                for i, j in new:
                    _add_pair(mm, d, i, j)
                stats.lazy_pairs = len(mm.pairs_in)
                continue
            if name == "INFEASIBLE":
                status, message = (Status.FEASIBLE, "CP-SAT: INFEASIBLE after a plan was found") if best_plan else (
                    Status.INFEASIBLE, "CP-SAT: INFEASIBLE (no plan satisfies the constraints)")
                break
            if interrupted:
                raise KeyboardInterrupt
            status = with_sol if best_plan is not None else without
            message = f"CP-SAT: {name}"
            break
        else:
            status = Status.FEASIBLE if best_plan is not None else Status.TIME_LIMIT_NO_SOLUTION
            message = f"stopped after {max_rounds} rounds"
    except KeyboardInterrupt:
        status = CPSAT_STATUS["UNKNOWN"][0 if best_plan is not None else 1]
        message = "interrupted (Ctrl-C): the best plan so far"
        stats.interrupted = True

    runtime = time.perf_counter() - t_start - build_time
    common = dict(status=status, termination=_termination(status, message, stats), scheme=scheme,
                  solver=SOLVER_NAME, solver_version=version, runtime=runtime, build_time=build_time,
                  message=message, objective_spec=options.objective, stats=stats)
    if best_plan is None:
        return Result(**common, bound=bound if math.isfinite(bound) else None)
    b = min(bound, best_obj) if math.isfinite(bound) else None
    gap = relative_gap(best_obj, b)
    if status is Status.OPTIMAL:
        gap = 0.0 if gap is not None and gap <= OPTIMAL_REL_GAP else gap
    return Result(**common, objective=best_obj, bound=b, gap=gap, plan=best_plan)


def _termination(status: Status | None, message: str, stats: CPSATStats) -> Termination:
    """Why the cut loop stopped, from its final status and message."""
    if stats.interrupted:
        return Termination.INTERRUPTED
    if status is Status.INFEASIBLE:
        return Termination.INFEASIBLE
    if status is Status.OPTIMAL or message.startswith("CP-SAT: OPTIMAL"):
        return Termination.OPTIMAL
    if message.startswith("stopped after"):
        return Termination.ITERATION_LIMIT
    if status is Status.ERROR:
        return Termination.ERROR
    return Termination.TIME_LIMIT


@dataclass
class CPSATStats(EngineStats):
    """What the cut loop did: rounds (status, seconds, kind ``routing`` / ``time`` of each),
    collision pairs in the model (``lazy_pairs`` of ``pairs`` that can collide), the time
    scaling error ``E_units``, usable arcs, horizon cuts, no-goods, repair and warm-start
    seconds, the warm start's objective, and whether Ctrl-C ended it."""

    rounds: int = 0
    lazy: bool = False
    lazy_pairs: int = 0
    pairs: int = 0
    E_units: float = 0.0
    arcs: int = 0
    round_status: list[str] = field(default_factory=list)
    round_s: list[float] = field(default_factory=list)
    round_kind: list[str] = field(default_factory=list)
    repair_s: float = 0.0
    set_cuts: int = 0
    set_cut_s: float = 0.0
    time_binds: bool | None = None
    nogoods: int = 0
    warm_start_s: float | None = None
    warm_start_objective: float | None = None
    interrupted: bool = False
