"""The CP-SAT cut loop (``solver="cpsat"``): exact MP-CUA / MP-CA as a sequence of relaxations
— routing rounds (with horizon cuts), then rounds with integer times and lazy collision cuts —
each round's plan checked exactly, repaired, and a heuristic warm start when a hard round would
start without a plan. Design, measurements and the integer scaling: ``docs/design/cpsat.md``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import ortools

from ...instance import Instance
from ...plan import Plan
from ...verify.plan_checks import validate
from ..options import PROGRESS_EVERY_S, ProgressEvent, SolveOptions
from ..result import EngineStats, Result, Status, Termination, engine_statuses, relative_gap
from ..runner import stop_grace
from .collisions import _add_no_good, _new_pairs, _pairs, _round_collisions
from .fleet import solve_fleet
from .horizon import _too_long_sets
from .lateness import _LateTerm
from .model import _add_pair, _add_set_cut, _build, _hint, _Model, _objective_bound, _RateTerm, _terms, multiplier
from .params import CPSATParams
from .repair import _Checker, _repair_routes, _reversals, _valid
from .rounds import _plan_from_solution, _Progress, _routes, _run, _set_extra, _solver, check_extra
from .rules import _Rules, penalty_size, rules_for
from .scaling import CHECK_TOL, MIN_IMPROVEMENT, OPTIMAL_REL_GAP, _Data, _prepare, check_range
from .warm import _warm_start

__all__ = ["CPSAT_STATUS", "CPSATStats", "solve_cpsat"]

#: CP-SAT status name of one solve → (our status with a solution, without one).
#: A round's FEASIBLE/OPTIMAL solution still has to pass the full problem's check (lazy
#: collisions); :func:`solve_cpsat` downgrades OPTIMAL otherwise.
CPSAT_STATUS: dict[str, tuple[Status, Status]] = engine_statuses("cpsat")  # rows of result.STATUS_TABLE

SOLVER_NAME = "cpsat"
#: the OR-Tools release (its root package ships no py.typed, so mypy sees a namespace package
#: without attributes; the module does define __version__)
_ORTOOLS_VERSION: str = ortools.__version__  # type: ignore[attr-defined]


@dataclass
class CPSATStats(EngineStats):
    """What the cut loop did: rounds (status, seconds, kind ``routing`` / ``time`` of each),
    collision pairs in the model (``lazy_pairs`` of ``pairs`` that can collide), the time
    scaling error ``E_units``, usable arcs, horizon cuts, no-goods, repair and warm-start
    seconds, the warm start's objective, whether Ctrl-C ended it, and whether a round's solve
    did not return within the grace time after the deadline or the Ctrl-C (``abandoned``:
    ``rounds._run``)."""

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
    abandoned: bool = False


@dataclass
class _Loop:
    """The state of the cut loop between rounds: the incumbent, the bound, the model and what
    the next round solves (routing only or with times, which cuts), and how it ended."""

    instance: Instance
    scheme: str
    options: SolveOptions
    params: CPSATParams
    d: _Data
    lazy: bool  # collision pairs enter only when violated
    deadline: float | None
    build_time: float
    stats: CPSATStats
    checker: _Checker
    with_time: bool  # the next round's model has start times
    time_binds: bool  # windows or the horizon bind (unknown before a routing round: assume so)
    warm_tried: bool
    best_plan: Plan | None = None
    best_obj: float = math.inf
    bound: float = -math.inf
    mm: _Model | None = None
    last_routes: list[list[int]] | None = None
    set_cuts: list[frozenset] = field(default_factory=list)  # node sets no single route can serve
    cut_rounds: int = 0
    status: Status | None = None
    message: str = ""
    t_start: float = field(default_factory=time.perf_counter)
    solutions: int = 0  # CP-SAT solutions over all rounds (the progress's iterations)
    rate: _RateTerm | None = None  # rate_aware's weighted overlaps (None for the other objectives)
    late: _LateTerm | None = None  # soft windows' lateness (None without them)
    rules: _Rules | None = None  # the shift rules (None without them)

    def true_bound(self, bound_int: float) -> float:
        """CP-SAT's integer bound of a round as a valid bound in true seconds (the drop
        penalties' snapping taken off first)."""
        if self.rules is not None:
            bound_int -= self.rules.err
        return _objective_bound(bound_int, self.d, self.options.objective, self.rate, self.late)

    def consider(self, plan: Plan) -> bool:
        """Is ``plan`` valid for the full problem? If so it becomes the incumbent when better."""
        if not _valid(self.instance, plan, self.scheme):
            return False
        val = self.options.objective.value(self.instance, plan)
        if val < self.best_obj - MIN_IMPROVEMENT:
            self.best_plan, self.best_obj = plan, val
        return True

    def left(self) -> float | None:
        """Seconds left before the deadline (``None``: no time limit)."""
        return None if self.deadline is None else self.deadline - time.perf_counter()

    def stop(self, status: Status, message: str) -> bool:
        self.status, self.message = status, message
        return True

    def stop_anytime(self, message: str) -> bool:
        """Stop with the incumbent (``feasible``) or, without one, ``time_limit_no_solution``;
        ``message`` says why it stopped, and this adds what it has."""
        if self.best_plan is not None:
            return self.stop(Status.FEASIBLE, f"{message}: the best plan so far, not proven optimal")
        return self.stop(Status.TIME_LIMIT_NO_SOLUTION, f"{message}, before any plan valid for the full problem")

    def report(self, phase: str, round_bound: float | None = None) -> None:
        """Tell ``options.progress`` (if any) the incumbent, the bound and the solutions so far."""
        if self.options.progress is None:
            return
        bound = self.bound if round_bound is None else max(self.bound, round_bound)
        self.options.progress(
            ProgressEvent(
                time.perf_counter() - self.t_start,
                phase,
                self.best_obj if self.best_plan is not None else None,
                bound if math.isfinite(bound) else None,
                self.solutions,
            )
        )


def solve_cpsat(instance: Instance, scheme: str, options: SolveOptions, params: CPSATParams) -> Result:
    """Solve MP-CUA (``scheme="cua"``) or MP-CA (``"ca"``) exactly with CP-SAT: a cut loop of
    relaxations (``docs/design/cpsat.md``).

    Reads ``options.time_limit`` (the whole solve, all rounds), ``options.seed`` (CP-SAT's
    ``random_seed``; deterministic with ``options.threads = 1``), ``options.threads`` (CP-SAT
    workers), ``options.objective`` (weighted: the integer model keeps the weights in
    thousandths of the larger one; weights like (1, 0.5) are exact and get proven optima, others
    (1, 1/3) return ``feasible`` with the honest gap) and ``options.initial`` (starting routes:
    if valid, the first incumbent, else the first hint). ``params`` are the loop's switches and
    budgets (:class:`CPSATParams`).

    Returns:
        A :class:`Result`; ``objective`` and ``bound`` in true seconds; ``stats`` a :class:`CPSATStats`.
    """
    if not instance.is_homogeneous:  # robots differ: per-robot circuits, not the cut loop (docs/fleet.md)
        return solve_fleet(instance, scheme, options, params)
    initial = options.initial_routes(instance.n, instance.robots, instance.optional)
    check_extra(params.cpsat_params)
    check_range(instance)
    t_start = time.perf_counter()
    deadline = None if options.time_limit is None else t_start + float(options.time_limit)
    d = _prepare(instance, scheme)
    build_time = time.perf_counter() - t_start
    lazy = len(d.pairs) > params.eager_max_pairs if params.lazy == "auto" else bool(params.lazy)
    dead = np.flatnonzero(d.lo[1:] > d.hi[1:]) + 1
    dead = dead[~instance.optional[dead]]  # an optional node no robot reaches in time is dropped
    if len(dead):
        return Result(
            status=Status.INFEASIBLE,
            termination=Termination.INFEASIBLE,
            scheme=scheme,
            solver=SOLVER_NAME,
            solver_version=_ORTOOLS_VERSION,
            build_time=build_time,
            objective_spec=options.objective,
            message=f"node {int(dead[0])} cannot start service inside its window and still return by l_0",
            stats=CPSATStats(),
        )
    # soft windows: lateness needs the times from the first round
    needs_time = options.objective.kind != "travel_time" or not params.routing_first or instance.late_weight is not None
    rate, late = _terms(instance, d, options.objective, extra=penalty_size(instance, options.objective))
    rules = rules_for(instance, d, options.objective, multiplier(rate, late))
    lp = _Loop(
        instance,
        scheme,
        options,
        params,
        d,
        lazy,
        deadline,
        build_time,
        CPSATStats(lazy=lazy, pairs=int(len(d.pairs)), E_units=d.E, arcs=int(d.arc_ok.sum())),
        _Checker(instance, scheme),
        with_time=needs_time,
        time_binds=needs_time,
        warm_tried=not params.warm_start or options.warm_start is None or d.n < params.warm_min_n,
        rate=rate,
        late=late,
        rules=rules,
    )
    lp.t_start = t_start
    if initial is not None and not lp.consider(Plan.from_routes(instance, initial)):
        lp.last_routes = initial  # not valid: still a hint
    try:  # Ctrl-C: inside a solve _run stops it (and the round ends here); else KeyboardInterrupt
        for rnd in range(params.max_rounds):
            if _round(lp, rnd):
                break
        else:
            lp.stop_anytime(f"CP-SAT: stopped after {params.max_rounds} rounds")
    except KeyboardInterrupt:
        lp.stop(
            CPSAT_STATUS["UNKNOWN"][0 if lp.best_plan is not None else 1], "interrupted (Ctrl-C): the best plan so far"
        )
        lp.stats.interrupted = True
    return _result(lp, time.perf_counter() - t_start - lp.build_time)


def _round(lp: _Loop, rnd: int) -> bool:
    """One round of the cut loop (the warm start first if it is due); ``True``: stop."""
    if (lp.with_time or lp.set_cuts) and lp.best_plan is None and not lp.warm_tried:  # no plan, and finding one is hard
        _warm_step(lp)
    remaining = lp.left()
    if remaining is not None and remaining <= lp.params.round_min_left:
        return lp.stop_anytime(f"CP-SAT: time limit reached before round {rnd + 1}")
    solver, name, interrupted = _solve_round(lp, rnd, remaining)
    if name in ("OPTIMAL", "FEASIBLE"):
        return _solution_step(lp, solver, name, interrupted, rnd)
    if name == "INFEASIBLE":
        if lp.best_plan is not None:
            return lp.stop(
                Status.FEASIBLE,
                f"CP-SAT: round {rnd + 1} has no solution left beside the cuts; the plan "
                "found is kept, not proven optimal",
            )
        return lp.stop(Status.INFEASIBLE, "CP-SAT: INFEASIBLE (no plan satisfies the constraints)")
    if interrupted:
        raise KeyboardInterrupt
    with_sol, without = CPSAT_STATUS.get(name, (Status.ERROR, Status.ERROR))
    status = with_sol if lp.best_plan is not None else without
    if status is Status.ERROR:
        return lp.stop(status, f"CP-SAT: {name} in round {rnd + 1}")
    return lp.stop_anytime(f"CP-SAT: stopped in round {rnd + 1} ({name}: time limit)")


def _warm_step(lp: _Loop) -> None:
    """The warm start (once): the heuristic's plan becomes the incumbent; its kernel loading
    counts as build time and extends the deadline, as in the heuristic itself."""
    lp.warm_tried = True
    left = lp.left()
    if left is not None and left < lp.params.warm_min_left:
        return
    assert lp.options.warm_start is not None  # warm_tried is set without one
    warm = _warm_start(lp.options.warm_start, lp.instance, lp.scheme, lp.options, lp.params, left)
    lp.build_time += warm.jit_s
    if lp.deadline is not None:
        lp.deadline += warm.jit_s
    lp.stats.warm_start_s = warm.seconds
    lp.stats.warm_start_objective = warm.objective
    if warm.plan is not None:
        lp.consider(warm.plan)
    lp.report("cpsat warm start (heuristic)")
    if warm.interrupted:  # Ctrl-C during the warm start: stop here too
        raise KeyboardInterrupt


def _solve_round(lp: _Loop, rnd: int, remaining: float | None):
    """Build the model if needed, hint the best plan known, solve: ``(solver, status name,
    interrupted)``; the round is recorded in the stats."""
    params, d = lp.params, lp.d
    tb = time.perf_counter()
    if lp.mm is None:
        lp.mm = _build(d, lp.with_time, lp.options.objective, lp.rate, lp.late, lp.rules)
        if lp.with_time and not lp.lazy:
            for i, j in d.pairs:
                _add_pair(lp.mm, d, int(i), int(j))
    if lp.best_plan is not None:
        _hint(lp.mm, lp.best_plan)
    elif lp.last_routes is not None:
        _hint(lp.mm, Plan.from_routes(lp.instance, lp.last_routes))
    lp.build_time += time.perf_counter() - tb
    solver = _solver(lp.options.threads, lp.options.seed, params.linearization_level)
    p = solver.parameters
    if lp.with_time and params.lb_tree_search and not lp.time_binds:
        p.optimize_with_lb_tree_search = True
    _set_extra(p, params.cpsat_params)
    p.log_search_progress = bool(params.verbose)
    if remaining is not None:
        p.max_time_in_seconds = max(params.round_min_time, remaining - params.round_margin)
    phase = f"cpsat round {rnd + 1} ({'time' if lp.with_time else 'routing'})"
    lp.report(phase)
    callback, base = None, lp.solutions
    if lp.options.progress is not None:

        def on_solution(bound_int: float, solutions: int) -> None:
            lp.solutions = base + solutions
            lp.report(phase, lp.true_bound(bound_int))

        callback = _Progress(on_solution, PROGRESS_EVERY_S)
    t_round = time.perf_counter()
    st, interrupted, finished = _run(solver, lp.mm.model, lp.deadline, stop_grace(lp.options.time_limit), callback)
    if callback is not None:
        lp.solutions = base + callback.solutions
    name = solver.StatusName(st) if finished else "UNKNOWN"  # not finished: the solver must not be read
    lp.stats.rounds = rnd + 1
    lp.stats.abandoned = lp.stats.abandoned or not finished
    lp.stats.round_status.append(name)
    lp.stats.round_s.append(round(solver.WallTime() if finished else time.perf_counter() - t_round, 3))
    lp.stats.round_kind.append("time" if lp.with_time else "routing")
    return solver, name, interrupted


def _solution_step(lp: _Loop, solver, name: str, interrupted: bool, rnd: int) -> bool:
    """A round with a solution: take its bound and plan (repaired if invalid); stop if the
    incumbent meets the bound or the round was stopped, else add cuts. ``True``: stop."""
    assert lp.mm is not None
    lp.bound = max(lp.bound, lp.true_bound(solver.BestObjectiveBound()))
    routes = _routes(solver, lp.mm, lp.d.n)
    lp.last_routes = routes
    plan = _plan_from_solution(lp.instance, lp.d, solver, lp.mm, routes)
    ok = lp.consider(plan)
    if not ok:
        _mend(lp, routes)
    proven = name == "OPTIMAL"
    gap = relative_gap(lp.best_obj, lp.bound) if lp.best_plan is not None else None
    if proven and lp.best_plan is not None and gap is not None and gap <= OPTIMAL_REL_GAP:
        return lp.stop(Status.OPTIMAL, f"CP-SAT: OPTIMAL after {rnd + 1} round(s)")
    if interrupted:
        raise KeyboardInterrupt
    if proven and ok:  # valid and proven, but the rounding slack exceeds the tolerance
        shown = "unknown" if gap is None else f"{gap:.2e}"  # None: a non-finite objective or bound
        return lp.stop(
            Status.FEASIBLE,
            f"CP-SAT: integer model optimal, but its rounding leaves a true gap {shown} "
            f"> {OPTIMAL_REL_GAP:g}: not proven optimal",
        )
    if not proven:
        return lp.stop_anytime(f"CP-SAT: time limit in round {rnd + 1} ({lp.stats.round_kind[-1]})")
    _cut_step(lp, routes, plan)
    return False


def _mend(lp: _Loop, routes: list[list[int]]) -> None:
    """A round's plan the full problem rejects: for ``travel_time`` its cheapest valid
    neighbour (repair), else its reversals, may still give an incumbent."""
    params = lp.params
    if params.repair and lp.options.objective.kind == "travel_time":
        left = lp.left()
        budget = params.repair_max_s if left is None else max(0.0, min(params.repair_max_s, params.repair_frac * left))
        tr = time.perf_counter()
        fixed = _repair_routes(lp.checker, routes, budget, params, lp.best_plan is not None)
        lp.stats.repair_s += time.perf_counter() - tr
        if fixed is not None:
            lp.consider(Plan.from_routes(lp.instance, fixed))
    elif params.reversal:
        for alt in _reversals(lp.instance, routes)[1:]:
            lp.consider(alt)


def _cut_step(lp: _Loop, routes: list[list[int]], plan: Plan) -> None:
    """A proven optimum of a relaxation that the full problem rejects: cut it off. After a
    routing round, horizon cuts (and the routing round again) or the move to the model with
    times; after a round with times, collision cuts or a no-good."""
    bad = _round_collisions(lp.instance, plan, routes, lp.params.reversal, lp.d.wait) if lp.scheme == "ca" else []
    if lp.with_time:
        _collision_step(lp, routes, plan, bad)
    elif not _horizon_step(lp, plan):
        _to_time_model(lp, plan, bad)


def _horizon_step(lp: _Loop, plan: Plan) -> bool:
    """Horizon cuts for the routes of ``plan`` that no single route can serve in time; ``True``
    if any were added (the routing round runs again without these sets as routes)."""
    if not lp.params.horizon_cuts or lp.cut_rounds >= lp.params.max_set_cut_rounds:
        return False
    assert lp.mm is not None
    tc = time.perf_counter()
    added = 0
    for S in _too_long_sets(
        lp.instance, lp.d, plan, lp.set_cuts, lp.deadline, lp.params.set_cut_time, lp.params.set_cut_min_s
    ):
        lp.set_cuts.append(S)
        _add_set_cut(lp.mm, S)
        added += 1
    lp.cut_rounds += bool(added)
    lp.stats.set_cuts = len(lp.set_cuts)
    lp.stats.set_cut_s += time.perf_counter() - tc
    return bool(added)


def _to_time_model(lp: _Loop, plan: Plan, bad: list) -> None:
    """From the routing rounds to the model with times: the horizon cuts found so far, and the
    collision pairs (all, or lazily those of this round)."""
    # windows or the horizon bind: the incumbent is the hard part (no LB search)
    lp.time_binds = bool(lp.set_cuts) or any(
        v.kind != "collision" for v in validate(lp.instance, plan, lp.scheme, tol=CHECK_TOL)
    )
    lp.stats.time_binds = lp.time_binds
    lp.with_time = True
    mm = lp.mm = _build(lp.d, True, lp.options.objective, lp.rate, lp.late, lp.rules)
    for S in lp.set_cuts:
        _add_set_cut(mm, S)
    for i, j in map(tuple, lp.d.pairs) if not lp.lazy else _pairs(bad):
        _add_pair(mm, lp.d, int(i), int(j))
    lp.stats.lazy_pairs = len(mm.pairs_in)


def _collision_step(lp: _Loop, routes: list[list[int]], plan: Plan, bad: list) -> None:
    """The new collision pairs of this round enter the model; if there are none, the integer
    model accepted a plan the exact check rejects (a rounding artefact): a no-good excludes it."""
    assert lp.mm is not None
    new = _new_pairs(lp.instance, lp.mm, plan, bad)
    if not new:
        _add_no_good(lp.mm, routes)
        lp.stats.nogoods += 1
        return
    for i, j in new:
        _add_pair(lp.mm, lp.d, i, j)
    lp.stats.lazy_pairs = len(lp.mm.pairs_in)


def _result(lp: _Loop, runtime: float) -> Result:
    """The loop's outcome as a :class:`Result` (the bound capped at the incumbent)."""
    assert lp.status is not None  # every way out of the loop sets it (lp.stop)
    termination = _termination(lp.status, lp.message, lp.stats)
    bound, best_obj = lp.bound, lp.best_obj
    objective: float | None = None
    gap: float | None = None
    if lp.best_plan is None:
        b = bound if math.isfinite(bound) else None
    else:
        objective = best_obj
        b = min(bound, best_obj) if math.isfinite(bound) else None
        gap = relative_gap(best_obj, b)
        if lp.status is Status.OPTIMAL:
            gap = 0.0 if gap is not None and gap <= OPTIMAL_REL_GAP else gap
    return Result(
        status=lp.status,
        termination=termination,
        scheme=lp.scheme,
        solver=SOLVER_NAME,
        solver_version=_ORTOOLS_VERSION,
        objective=objective,
        bound=b,
        gap=gap,
        runtime=runtime,
        build_time=lp.build_time,
        plan=lp.best_plan,
        message=lp.message,
        objective_spec=lp.options.objective,
        stats=lp.stats,
    )


def _termination(status: Status | None, message: str, stats: CPSATStats) -> Termination:
    """Why the cut loop stopped, from its final status and message."""
    if stats.interrupted:
        return Termination.INTERRUPTED
    if status is Status.INFEASIBLE:
        return Termination.INFEASIBLE
    if status is Status.OPTIMAL or message.startswith(("CP-SAT: OPTIMAL", "CP-SAT: integer model optimal")):
        return Termination.OPTIMAL
    if message.startswith("CP-SAT: stopped after"):
        return Termination.ITERATION_LIMIT
    if status is Status.ERROR:
        return Termination.ERROR
    return Termination.TIME_LIMIT
