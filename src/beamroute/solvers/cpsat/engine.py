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

import math
import time
from dataclasses import dataclass, field

import numpy as np
import ortools

from ...instance import Instance
from ...plan import Plan, collisions, validate
from ..lns.params import LNSParams
from ..options import SolveOptions
from ..registry import ENGINES
from ..result import EngineStats, Result, Status, Termination, engine_statuses, relative_gap
from .horizon import _too_long_sets
from .model import _add_pair, _add_set_cut, _build, _hint, _Model
from .params import CPSATParams
from .repair import _Checker, _improve, _repair, _reversals, _split_repair, _valid
from .rounds import _plan_from_solution, _routes, _run, _solver
from .scaling import CHECK_TOL, MIN_IMPROVEMENT, OPTIMAL_REL_GAP, _bound_true, _prepare

__all__ = ["CPSAT_STATUS", "CPSATStats", "solve_cpsat"]

#: CP-SAT status name of one solve → (our status with a solution, without one).
#: A round's FEASIBLE/OPTIMAL solution still has to pass the full problem's check (lazy
#: collisions); :func:`solve_cpsat` downgrades OPTIMAL otherwise.
CPSAT_STATUS: dict[str, tuple[Status, Status]] = engine_statuses("cpsat")  # rows of result.STATUS_TABLE

SOLVER_NAME = "cpsat"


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
    objective = options.objective.kind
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
        if val < best_obj - MIN_IMPROVEMENT:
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
                mm = _build(d, with_time, options.objective)
                if with_time and (not lazy):
                    for i, j in d.pairs:
                        _add_pair(mm, d, int(i), int(j))
            if best_plan is not None:
                _hint(mm, best_plan)
            elif last_routes is not None:
                _hint(mm, Plan.from_routes(instance, last_routes))
            build_time += time.perf_counter() - tb
            solver = _solver(threads, seed, linearization_level)
            p = solver.parameters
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
                bound = max(bound, _bound_true(solver.BestObjectiveBound(), d, options.objective))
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
                    mm = _build(d, True, options.objective)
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
