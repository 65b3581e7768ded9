"""The paper's MILP (:mod:`.milp_model`) solved by HiGHS: time limit and Ctrl-C watchdog,
progress, status and plan extraction (SPEC §5)."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import highspy
import numpy as np

from ..instance import Instance
from ..objective import Objective
from ..plan import Plan
from .bounds import time_magnitude
from .milp_model import MilpModel, build_milp
from .options import PROGRESS_EVERY_S, ProgressEvent, SolveError, SolveOptions
from .params import MILPParams
from .registry import HEURISTIC
from .result import OPTIMAL_GAP, EngineStats, Result, Status, Termination, engine_statuses, relative_gap
from .runner import STOP_GRACE_S, run_interruptible, stop_grace

__all__ = ["solve_milp", "build_milp", "HIGHS_STATUS"]

_INF = np.inf
#: the largest time (window end, depot window end, travel sum) the engine takes, seconds: its
#: big-M coefficients are of this size, and HiGHS's integrality and feasibility tolerances
#: (1e-9) times a larger M could let a plan through that misses a window by more than the
#: validator's 1 µs. Windows beyond every plan's reach are closed first
#: (:func:`~beamroute.solvers.bounds.clamp_windows`), so only huge opening times or travel
#: times meet this limit.
MAX_SECONDS = 1e6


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
    return within the grace time, :func:`~.runner.stop_grace`, of the deadline or the Ctrl-C)
    and how often HiGHS called the interrupt callbacks."""

    rows: int = 0
    cols: int = 0
    nodes: int = 0
    highs_status: str = ""
    interrupted: bool = False
    abandoned: bool = False
    callback_checks: int = 0


_TERMINATION = {
    "kOptimal": Termination.OPTIMAL,
    "kInfeasible": Termination.INFEASIBLE,
    "kUnboundedOrInfeasible": Termination.INFEASIBLE,
    "kTimeLimit": Termination.TIME_LIMIT,
    "kInterrupt": Termination.INTERRUPTED,
    "kHighsInterrupt": Termination.INTERRUPTED,
    "kIterationLimit": Termination.ITERATION_LIMIT,
    "kSolutionLimit": Termination.ITERATION_LIMIT,
}


def solve_milp(instance: Instance, scheme: str, options: SolveOptions, params: MILPParams) -> Result:
    """Solve MP-CUA (``scheme="cua"``) or MP-CA (``"ca"``) with the paper's MILP on HiGHS.

    ``options.time_limit`` is the solve's wall-clock budget after the model is built (the
    build is ``build_time``): HiGHS's own ``time_limit`` and a deadline that HiGHS's interrupt
    callbacks check (:class:`_Watch`); a Ctrl-C stops the solve the same way. Parts of HiGHS
    (presolve, the MIP's setup) check neither for tens of seconds at n = 300, so the engine
    waits at most the grace time (:func:`~.runner.stop_grace`) after the deadline or the
    Ctrl-C and then returns the incumbent the improving-solution callback kept
    (``stats.abandoned``; HiGHS stops on its own at its next check)."""
    big = time_magnitude(instance)
    if not big <= MAX_SECONDS:
        raise SolveError(
            f"milp: times up to {big:.3g} s (windows, depot window or (n + K)·longest travel) exceed the "
            f"big-M rows' range of {MAX_SECONDS:g} s; use the {HEURISTIC} engine"
        )
    t_build = time.perf_counter()
    model = build_milp(instance, scheme, options.objective)
    h = _highs_for(model, options, params)
    if options.progress is not None:
        _report_progress(h, options.progress)
    build_time = time.perf_counter() - t_build
    version = _highs_version(h)
    t0 = time.perf_counter()
    watch = _Watch(None if options.time_limit is None else t0 + float(options.time_limit))
    grace = stop_grace(options.time_limit)
    finished, interrupted = _run_interruptible(h, watch, grace)
    runtime = time.perf_counter() - t0
    stats = MILPStats(
        rows=int(model.A.shape[0]),
        cols=len(model.c),
        interrupted=interrupted,
        abandoned=not finished,
        callback_checks=watch.checks,
    )
    base = Result(
        status=Status.ERROR,
        termination=Termination.ERROR,
        scheme=scheme,
        solver="milp-highs",
        solver_version=version,
        runtime=runtime,
        build_time=build_time,
        objective_spec=options.objective,
        stats=stats,
    )
    if not finished:
        return _abandoned_result(instance, model, watch, base, interrupted, grace)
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
    obj = _plan_objective(instance, options.objective, plan, float(info.objective_function_value))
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

    def request_stop(self) -> None:
        """The runner's stop hook: the callbacks interrupt HiGHS at their next check."""
        self.stop = True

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
    """Run HiGHS through the engines' one runner (:func:`~beamroute.solvers.runner.run_interruptible`),
    stopped by ``watch`` (deadline, Ctrl-C) through its interrupt callbacks: ``(finished,
    interrupted)``. A Ctrl-C sets ``watch.stop``; with ``finished = False`` (HiGHS did not
    return ``grace`` seconds after the stop became due) HiGHS must not be queried."""
    h.cbSimplexInterrupt += watch.on_check
    h.cbIpmInterrupt += watch.on_check
    h.cbMipInterrupt += watch.on_check
    h.cbMipImprovingSolution += watch.on_solution
    out = run_interruptible(h.run, watch.request_stop, watch.deadline, grace, name="beamroute-highs")
    return out.finished, out.interrupted


def _abandoned_result(
    instance: Instance, model: MilpModel, watch: _Watch, base: Result, interrupted: bool, grace: float = STOP_GRACE_S
) -> Result:
    """The result of a solve HiGHS did not end within the grace time: the callback's incumbent
    (``feasible``) or none (``time_limit_no_solution``), bound and gap as the callback saw them."""
    term = Termination.INTERRUPTED if interrupted else Termination.TIME_LIMIT
    why = "interrupted (Ctrl-C)" if interrupted else "time limit reached"
    msg = f"HiGHS: {why}; it did not return within {grace:g} s (inside a phase without checks)"
    bound = watch.bound if np.isfinite(watch.bound) else None
    if watch.x is None:
        return base.with_(status=HIGHS_STATUS["kTimeLimit"][1], termination=term, bound=bound, message=msg)
    plan = _extract_plan(instance, model, watch.x)
    obj = _plan_objective(instance, base.objective_spec, plan, watch.objective)
    return base.with_(
        status=HIGHS_STATUS["kTimeLimit"][0],
        termination=term,
        objective=obj,
        bound=bound,
        gap=relative_gap(obj, bound),
        plan=plan,
        message=msg,
    )


def _plan_objective(instance: Instance, objective: Objective, plan: Plan, highs_objective: float) -> float:
    """The objective to report: HiGHS's, or with soft windows the plan's own
    (:meth:`~beamroute.objective.Objective.value`): an incumbent's lateness columns ``L_i`` need
    only be at least the lateness, so HiGHS's value can lie above what its plan costs."""
    return highs_objective if instance.late_weight is None else objective.value(instance, plan)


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
        progress(
            ProgressEvent(
                now,
                "milp (HiGHS branch and bound)",
                primal if abs(primal) < 1e30 else None,
                dual if abs(dual) < 1e30 else None,
                int(data_out.mip_node_count) or None,
            )
        )

    # highspy's subscriptions, not setCallback (which would replace the dispatcher that
    # :func:`_run_interruptible`'s deadline and Ctrl-C checks are subscribed to)
    h.cbMipImprovingSolution += report
    h.cbMipInterrupt += report


def _extract_plan(instance: Instance, model: MilpModel, x: np.ndarray) -> Plan:
    n, K = instance.n, instance.robots
    nA = len(model.arcs)
    routes: list[list[int]] = []
    for k in range(K):
        used = model.arcs[x[k * nA : (k + 1) * nA] > 0.5]
        succ = {int(a): int(b) for a, b in used}
        route: list[int] = []
        v = succ.get(0)
        while v is not None and v != n + 1 and len(route) <= n:
            route.append(v)
            v = succ.get(v)
        routes.append(route)
    if not instance.allow_wait:
        return Plan.from_routes(instance, routes)
    t = x[model.t0 : model.t0 + n]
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
