"""The ruin-and-recreate LNS heuristic (``solver="heuristic"``): :func:`solve_lns` builds a first
solution (:mod:`.construction`), then anneals over ruin-and-recreate, local search and kicks
(:mod:`.operators`) on the penalised cost of a :class:`~.state.SearchState`, and reports the
best feasible plan with a lower bound (:mod:`.bound`). The design, and the measurements behind
it, are in ``docs/design/lns.md``."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypedDict

import numpy as np

from ..._version import __version__
from ...instance import Instance, generate
from ...objective import Objective
from ...plan import Plan
from ...verify.plan_checks import validate
from ..assignment import assignment
from ..colgen.bound import warm_up as warm_up_colgen
from ..jit import CompileNotice, compiling
from ..options import PROGRESS_EVERY_S, ProgressEvent, SolveOptions
from ..result import OPTIMAL_GAP, EngineStats, Result, Termination, map_status, relative_gap
from ..stop import FirstOf, SearchProgress, stop_criteria
from . import kernels as kn
from . import rules
from .bound import BoundStats, heuristic_bound
from .construction import construct
from .operators import bridge, keep_busy, recreate, route_ls, ruin, two_opt, two_opt_star
from .params import DEFAULT_ITERATIONS, LNSParams
from .state import Components, SearchState

__all__ = ["LNSStats", "solve_lns", "warm_up"]

_WARM = False


#: About how long a cold compile of every kernel takes on this project's reference machine
#: (2 cores; ``benchmarks/README.md``, "Start-up and the first run"), said before it starts.
COLD_COMPILE_S = 30


def warm_up(on_compile: Callable[[], None] | None = None) -> float:
    """Compile the kernels once (from the on-disk cache when there is one) on a tiny instance;
    a Ctrl-C meanwhile is raised when the compilation is over (:func:`~beamroute.solvers.jit.sigint_held`).

    When numba has to compile (an empty or stale cache: the first run of a checkout or an
    install), one line on stderr says so before it starts, and one how long it took, whether or
    not stderr is a terminal; ``on_compile`` is called then too (the live progress line).

    Returns:
        The seconds spent compiling (0.0 when every kernel came from the cache, or was loaded).
    """
    global _WARM
    if _WARM:
        return 0.0
    notice = CompileNotice("the heuristic's kernels", COLD_COMPILE_S, on_compile)
    with compiling(notice):
        _compile_kernels()
    _WARM = True
    return notice.done()


def _compile_kernels() -> None:
    assignment(np.zeros((2, 2)))  # the assignment bound's solver (every heuristic result has that bound)
    inst = generate("A", 4, 2, seed=0)
    params = LNSParams()
    for wait in (False, True):
        S = SearchState(
            inst.replace(allow_wait=wait), "ca", Objective("weighted", (1.0, 0.1)), params, np.random.default_rng(0)
        )
        construct(S)
        for q in (1, 2, 3):  # several ruin sizes: every removal operator gets compiled
            recreate(S, ruin(S, q))
        ls = params.local_search
        two_opt(S, 0, params.construction.spread_two_opt_moves, ls.two_opt_tries, ls.two_opt_span)
        route_ls(S, 0, 10, 100)
        two_opt_star(S, 0, 1, params.local_search.two_opt_star_tries)
        S.components()
        S.total_overlap()


@dataclass
class LNSStats(EngineStats):
    """What one LNS run did: iterations, accepted moves, restarts before the first plan
    (``annealing.restart_infeasible``), when the first feasible plan was found
    (s from the start of the search), every improvement ``(time s, objective)``, the
    construction and kernel-loading times (s; `compile_s` of the latter compiling: first run only),
    whether Ctrl-C ended it, and the lower bound's
    provenance (:func:`~beamroute.solvers.lns.bound.heuristic_bound`)."""

    iterations: int = 0
    accepted: int = 0
    restarts: int = 0
    first_feasible_s: float | None = None
    history: list[tuple[float, float]] = field(default_factory=list)
    construction_s: float = 0.0
    interrupted: bool = False
    jit_s: float = 0.0
    compile_s: float = 0.0
    bound: BoundStats | None = None


class _Run:
    """A search in progress: iterations and accepted moves so far (what a Ctrl-C leaves), and
    the best feasible solution, when the first was found and every improvement."""

    def __init__(self, t_begin: float, progress: Callable[[ProgressEvent], None] | None = None):
        self.t_begin = t_begin
        self.progress = progress
        self.next_report = 0.0
        self.iterations = 0
        self.accepted = 0
        self.restarts = 0
        self.routes: list[list[int]] | None = None
        self.objective = math.inf
        self.first_feasible: float | None = None
        self.history: list[tuple[float, float]] = []
        self.best_iteration = 0  # the iteration of the last new best (0: none yet)
        self.stopped: Termination | None = None  # the stop criterion that fired
        #: the least (window violation s, overlap s, idle robots, unserved mandatory nodes,
        #: ride violation s) of the infeasible solutions visited (violation, overlap and ride first)
        self.closest: tuple[float, float, int, int, float] | None = None

    def record(self, S: SearchState, comp: Components) -> None:
        """Keep the current solution if it is feasible and better than the best; else keep its
        violation and overlap if they are the least seen (what a "no plan" then reports)."""
        if not S.feasible(comp):
            near = (comp[2], comp[3], int((S.rlen == 0).sum()), S.unserved(), comp[7])
            c = self.closest
            if c is None or (near[0] + near[1] + near[4], near[2:4]) < (c[0] + c[1] + c[4], c[2:4]):
                self.closest = near
        else:
            obj = S.objective(comp)
            if obj < self.objective - 1e-9:
                self.objective, self.routes = obj, S.snapshot()
                self.best_iteration = self.iterations
                now = time.perf_counter() - self.t_begin
                if self.first_feasible is None:
                    self.first_feasible = now
                self.history.append((round(now, 4), obj))

    def report(self, elapsed: float) -> None:
        """Call the progress callback, at most every :data:`PROGRESS_EVERY_S` seconds."""
        if self.progress is not None and elapsed >= self.next_report:
            self.next_report = elapsed + PROGRESS_EVERY_S
            self.progress(
                ProgressEvent(
                    elapsed, "heuristic", None if self.routes is None else self.objective, None, self.iterations
                )
            )


def _ruin_size(n: int, p: LNSParams) -> tuple[int, int]:
    """``(qmin, qmax)``: the fewest and most nodes one ruin removes."""
    r = p.ruin
    qmax = int(r.max_remove) if r.max_remove else int(np.clip(round(r.remove_share * n), r.remove_min, r.remove_max))
    qmax = max(1, min(qmax, n))
    return min(r.min_remove, qmax), qmax


def _move(S: SearchState, q: int, mean_arc: float) -> None:
    """One iteration's move: a kick or a ruin-and-recreate of ``q`` nodes, then 2-opt, the
    route local search and 2-opt* on the changed routes."""
    rng, p = S.rng, S.params
    S.noise = p.recreate.noise * mean_arc if rng.random() < p.recreate.noise_share else 0.0
    if not (p.local_search.kick > 0 and rng.random() < p.local_search.kick and bridge(S)):
        recreate(S, ruin(S, q))
    if S.mixed and not S.rlen.all():  # an empty route nothing removed could fill (the cost does not see it)
        keep_busy(S)
    ks = sorted(S.touched)
    for k in ks:
        two_opt(S, k, p.local_search.two_opt_moves, p.local_search.two_opt_tries, p.local_search.two_opt_span)
        route_ls(S, k, p.local_search.ls_moves, p.local_search.ls_evals)
    if S.K > 1:
        for k1 in ks:
            k2 = int(rng.integers(0, S.K - 1))
            two_opt_star(S, k1, k2 + (k2 >= k1), p.local_search.two_opt_star_tries)
    if S.has_pairs and rules.repair(S):  # a kick can split a pair, an insertion stretch a ride
        keep_busy(S)


def _anneal(S: SearchState, run: _Run, stop: FirstOf) -> None:
    """Simulated annealing over :func:`_move` on the penalised cost until a ``stop`` criterion
    fires (its termination in ``run.stopped``: the iteration or time limit, or
    ``budget.no_improvement`` iterations in a row without a new best feasible plan), counting
    in ``run`` and keeping the best feasible solution there (a KeyboardInterrupt propagates;
    ``run`` is up to date). The temperature falls with the share of the budget used."""
    rng, p = S.rng, S.params
    comp = S.components()
    cur = S.penalised(comp)
    run.record(S, comp)
    qmin, qmax = _ruin_size(S.n, p)
    mean_arc = max(comp[0] / (S.n + S.K), 1e-9)
    t_hi, t_lo = p.annealing.temperature[0] * mean_arc, max(p.annealing.temperature[1] * mean_arc, 1e-12)
    restart, stuck = p.annealing.restart_infeasible, 0
    while True:
        it = run.iterations
        elapsed = time.perf_counter() - run.t_begin
        at = SearchProgress(it, it - run.best_iteration, elapsed)
        run.stopped = stop(at)
        if run.stopped is not None:
            break
        run.report(elapsed)
        temp = t_hi * (t_lo / t_hi) ** min(stop.share(at), 1.0)
        S.touched = set()
        old_R, old_len = S.R.copy(), S.rlen.copy()
        _move(S, int(rng.integers(qmin, qmax + 1)), mean_arc)
        new_comp = S.components()
        if S.penalised(new_comp) < cur - temp * math.log(max(rng.random(), 1e-300)):
            comp = new_comp
            run.accepted += 1
            run.record(S, comp)
        else:
            S.rollback(old_R, old_len, comp[3])
        S.adapt_penalties(comp)  # on the current solution
        stuck = 0 if S.feasible(comp) else stuck + 1
        if restart and stuck >= restart and run.routes is None:
            S.alpha, S.beta = p.penalties.alpha_start, p.penalties.beta_start
            S.touched = set()
            recreate(S, ruin(S, min(S.n, 3 * qmax)))
            if S.has_pairs and rules.repair(S):
                keep_busy(S)
            comp, stuck = S.components(), 0
            run.restarts += 1
            run.record(S, comp)
        cur = S.penalised(comp)
        run.iterations = it + 1


def _start(
    instance: Instance,
    scheme: str,
    options: SolveOptions,
    params: LNSParams,
    rng: np.random.Generator,
    t_begin: float,
    limit: float | None,
) -> SearchState:
    """A search state with its first solution: ``options.initial`` or the construction (its
    slow candidates end at ``construction_share`` of the search's ``limit``, seconds)."""
    S = SearchState(instance, scheme, options.objective, params, rng)
    if limit is not None:
        S.deadline = t_begin + params.construction.construction_share * limit
        S.stop_at = t_begin + limit
    initial = options.initial_routes(instance.n, instance.robots, instance.optional)  # may leave optional tasks out
    if initial is not None:
        allowed = instance.allowed
        if allowed is None:
            S.restore(initial)
        else:  # a mixed fleet: nodes given to a robot that may not serve them are re-inserted
            S.restore([[v for v in r if allowed[k, v]] for k, r in enumerate(initial)])
            recreate(S, [v for k, r in enumerate(initial) for v in r if not allowed[k, v]])
    else:
        construct(S)
    if S.has_rules:  # pairs whole and pickup first, optional tasks only where worth their penalty
        rules.settle(S)
        keep_busy(S)
        S.touched = set()
    S.blink = float(params.recreate.blink)
    return S


class _Common(TypedDict):
    """The :class:`Result` fields every outcome of :func:`_result` shares."""

    scheme: str
    solver: str
    solver_version: str
    runtime: float
    build_time: float
    objective_spec: Objective
    stats: LNSStats


def _result(
    instance: Instance,
    scheme: str,
    options: SolveOptions,
    params: LNSParams,
    run: _Run,
    stats: LNSStats,
    term: Termination,
    runtime: float,
) -> Result:
    """The Result of a finished search: the best plan, validated, with its lower bound."""
    it, interrupted = stats.iterations, stats.interrupted
    code = "interrupted" if interrupted else "done"
    stopped = " (interrupted)" if interrupted else ""
    if term is Termination.NO_IMPROVEMENT:
        stopped = f" (stopped: no new best in the last {params.budget.no_improvement})"
    common = _Common(
        scheme=scheme,
        solver="heuristic-lns",
        solver_version=__version__,
        runtime=runtime,
        build_time=stats.construction_s + stats.jit_s,
        objective_spec=options.objective,
        stats=stats,
    )
    if run.routes is None:
        return Result(
            status=map_status("heuristic", code, False),
            termination=term,
            **common,
            message=f"no feasible plan found in {it} iterations ({runtime:.2f} s){stopped}{_closest(run)}",
        )
    plan = Plan.from_routes(instance, run.routes)
    problems = validate(instance, plan, scheme)
    if problems:  # pragma: no cover - would be a bug in the search's bookkeeping
        return Result(
            status=map_status("heuristic", "invalid_plan", True),
            termination=Termination.ERROR,
            **common,
            message="internal error, best plan fails validation: " + "; ".join(map(str, problems[:3])),
            rejected_plan=plan,
        )
    obj = options.objective.value(instance, plan)
    # the bound comes after the search, inside the time limit: the CP-SAT bound gets what the
    # search left (_search_limit reserved it); the assignment bound is O(n³) and not limited
    bound_time = 0.0 if interrupted else params.budget.bound_time
    if options.time_limit is not None:
        bound_time = max(0.0, min(bound_time, options.time_limit - runtime))
    if options.progress is not None and bound_time > 0:
        options.progress(ProgressEvent(runtime, "bound (column generation / CP-SAT relaxation)", obj, None, it))
    lb, stats.bound = heuristic_bound(
        instance,
        scheme,
        options.objective,
        obj,
        seed=options.seed,
        threads=options.threads,
        bound_time=bound_time,
        routes=run.routes,
    )
    common["runtime"] = runtime + stats.bound.seconds
    gap = relative_gap(obj, lb)
    if gap is not None and gap <= OPTIMAL_GAP:  # the bound proves the plan optimal
        code = "closed_gap"
        if not interrupted:  # a Ctrl-C stays why it stopped (a warm start or auto's first plan stops on it)
            term = Termination.OPTIMAL
    return Result(
        status=map_status("heuristic", code, True),
        termination=term,
        **common,
        objective=obj,
        bound=lb,
        gap=gap,
        plan=plan,
        message=f"best of {it} ruin-and-recreate iterations{stopped}",
    )


def _closest(run: _Run) -> str:
    """What the least infeasible solution of a search without a plan broke, for its message."""
    if run.closest is None:
        return ""
    tw, ov, idle, unserved, ride = run.closest
    what = [
        f"{tw:.3g} s of window violation" if tw > 0 else "",
        f"{ov:.3g} s of collisions" if ov > 0 else "",
        f"{idle} robot(s) serving nothing" if idle else "",
        f"{unserved} node(s) no robot serves" if unserved else "",
        f"{ride:.3g} s of rides past max_ride_s" if ride > 0 else "",
    ]
    return "; the closest it came: " + " and ".join(x for x in what if x)


def _search_limit(time_limit: float | None, bound_time: float) -> float | None:
    """The search's seconds within ``time_limit``: all of it, less the CP-SAT bound's
    ``bound_time`` (at most half of the limit), which runs after the search."""
    if time_limit is None:
        return None
    return time_limit - min(bound_time, 0.5 * time_limit)


def solve_lns(instance: Instance, scheme: str, options: SolveOptions, params: LNSParams) -> Result:
    """MP-CA (``scheme="ca"``) or MP-CUA (``"cua"``) by ruin-and-recreate LNS (``docs/design/lns.md``).

    Reads ``options.time_limit`` (the best plan found by then is returned), ``options.seed``
    (with ``params.budget.iterations`` and no time limit the run is deterministic), ``options.objective``
    and ``options.initial`` (starting routes instead of the construction; need not be feasible);
    ``options.threads`` only reaches the CP-SAT bound of ``params.budget.bound_time``.

    Returns:
        A :class:`Result` with status ``feasible`` (``optimal`` when the lower bound meets the
        plan), the best valid plan and a lower ``bound``, or ``time_limit_no_solution`` when no
        feasible plan was found within the budget; ``stats`` is an :class:`LNSStats`.
    """
    iterations = params.budget.iterations
    if iterations is None and options.time_limit is None:
        iterations = DEFAULT_ITERATIONS
    t_jit = time.perf_counter()
    progress = options.progress
    if progress is not None:
        progress(ProgressEvent(0.0, "heuristic (loading kernels, construction)"))
    compiled = warm_up(
        None
        if progress is None
        # numba: compiles (or loads from its cache) once per process
        else lambda: progress(ProgressEvent(0.0, "heuristic (compiling kernels, first run only)"))
    )
    if params.budget.bound_time > 0:  # the column-generation bound's kernel: outside the time limit too
        compiled += warm_up_colgen()
    t_begin = time.perf_counter()
    rng = np.random.default_rng(options.seed)
    kn.seed_kernels(int(rng.integers(0, 2**31 - 1)))
    # with optional tasks no stronger bound runs (heuristic_bound): the search keeps the time
    limit = _search_limit(options.time_limit, 0.0 if instance.penalty is not None else params.budget.bound_time)
    S = _start(instance, scheme, options, params, rng, t_begin, limit)
    stats = LNSStats(construction_s=time.perf_counter() - t_begin, jit_s=t_begin - t_jit, compile_s=compiled)
    run = _Run(t_begin, options.progress)
    stop = stop_criteria(iterations, params.budget.no_improvement, limit)
    try:  # Ctrl-C (KeyboardInterrupt) ends the search and keeps the best plan
        _anneal(S, run, stop)
        if run.routes is None and run.stopped is Termination.TIME_LIMIT and limit != options.time_limit:
            # no plan when the bound's seconds begin: a bound proves nothing without a plan, so
            # the search keeps them (c2_4_1, n = 400: its first plan came after 7.5 of 10 s)
            S.stop_at = t_begin + float(options.time_limit or 0.0)
            _anneal(S, run, stop_criteria(iterations, params.budget.no_improvement, options.time_limit))
    except KeyboardInterrupt:
        stats.interrupted = True
    runtime = time.perf_counter() - t_begin
    stats.iterations, stats.accepted, stats.restarts = run.iterations, run.accepted, run.restarts
    stats.first_feasible_s, stats.history = run.first_feasible, run.history
    term = Termination.INTERRUPTED if stats.interrupted or run.stopped is None else run.stopped
    return _result(instance, scheme, options, params, run, stats, term, runtime)
