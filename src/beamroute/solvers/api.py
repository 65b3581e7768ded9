"""One entry point for every engine: :func:`solve`.

``solve`` checks the request against the engine's declared capabilities, applies the common
options (the route-duration cap, windows closed at the reachable horizon —
:func:`~beamroute.solvers.bounds.clamp_windows` —, the precheck), runs the engine and hands its plan to the
independent :func:`~beamroute.verify.plan_checks.validate` before returning it; a plan that fails is never
reported as a solution (status ``error``, the violations in ``message``).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..feasibility import precheck
from ..instance import Instance
from ..verify.plan_checks import validate
from . import registry
from .bounds import clamp_windows, quick_lower_bound
from .charge_rounds import solve_with_charging
from .colgen import MAX_COLGEN_NODES
from .idle import slotted_routes, with_idle_slots, without_idle_slots
from .load import check_load
from .options import EngineParams, ProgressEvent, SolveError, SolveOptions
from .registry import ENGINES, check_request, engine, params_for, resolve_engine
from .result import OPTIMAL_GAP, EngineStats, Result, Status, Termination, map_status, relative_gap
from .shift import as_requested, engine_instance
from .stop import MaxRuntime

__all__ = [
    "solve",
    "with_max_route_duration",
    "check_result",
    "solve_auto",
    "auto_choice",
    "AutoChoice",
    "AutoStats",
    "bound_source",
    "heuristic_warm_start",
    "with_warm_start",
    "AUTO_BOUND_SHARE",
    "AUTO_BOUND_MIN_LIMIT_S",
    "AUTO_DEFAULT_TIME_LIMIT",
    "AUTO_FIRST_PLAN_S",
    "AUTO_DIRECT_MAX_N",
    "AUTO_EXACT_MAX_N",
]


def solve(
    instance: Instance,
    scheme: str = "ca",
    solver: str = "auto",
    options: SolveOptions | None = None,
    *,
    params: EngineParams | Mapping[str, Any] | None = None,
    **fields: Any,
) -> Result:
    """Solve MP-CA (``scheme="ca"``) or MP-CUA (``"cua"``) on ``instance``.

    Args:
        solver: an engine of :data:`~beamroute.solvers.registry.ENGINES` or ``"auto"``: the
            portfolio of :func:`solve_auto` (a heuristic plan first, then the exact engine of
            :data:`~beamroute.solvers.registry.AUTO_ORDER` warm-started from it where proving is
            within reach, else the heuristic for the whole time; ``docs/auto.md``). With
            ``params`` given, ``auto`` is the exact engine those knobs belong to (the first
            importable of ``AUTO_ORDER``), as before the portfolio.
        options: the common options (:class:`SolveOptions`: time limit, seed, threads,
            objective, max route duration, precheck, initial routes).
        params: the engine's own knobs: its params dataclass (e.g.
            :class:`~beamroute.solvers.lns.params.LNSParams`) or a mapping checked against it.
        fields: shorthand for fields of :class:`SolveOptions` (``time_limit=60``,
            ``objective="makespan"``, ``weights=(a, b)`` for ``weighted``), applied on top of
            ``options``. An unknown name is a :class:`SolveError`.

    Returns:
        A :class:`Result` whose plan, if any, passed :func:`validate`; its objective is
        recomputed from the plan (:meth:`~beamroute.objective.Objective.value`).

    Raises:
        SolveError: an unknown engine, scheme, option or knob, or a request the engine's
            capabilities do not cover (e.g. ``brute`` on more than 7 nodes), or one whose memory
            floor cannot fit this machine (:func:`~beamroute.solvers.load.check_load`).

    Warns:
        LoadWarning: before the run, a request beyond the engine's reach or memory comfort
            (e.g. ``milp`` at n = 500), with the memory it will need and the engines that fit.
    """
    portfolio = solver == "auto" and params is None
    name = "auto" if portfolio else resolve_engine(solver)
    _no_knobs_as_options(name, fields)
    opts = SolveOptions.build(options, **fields)
    if instance.has_batteries:  # every engine plans the routes, then the charging stops are placed
        default = AUTO_DEFAULT_TIME_LIMIT if solver == "auto" else None  # for all the rounds together
        return check_result(instance, solve_with_charging(instance, scheme, solver, opts, params, solve, default))
    if instance.robots_may_idle:  # one exact reduction to the paper's every-robot rule, for every engine
        if opts.initial is not None:
            opts = dataclasses.replace(opts, initial=slotted_routes(opts.initial, instance.n))
        result = solve(with_idle_slots(instance), scheme, solver, opts, params=params)
        return check_result(instance, without_idle_slots(result, instance))
    check_request(registry.HEURISTIC if portfolio else name, instance, scheme, opts)
    knobs = None if portfolio else params_for(name, params)
    if opts.max_route_duration is not None:
        instance = with_max_route_duration(instance, opts.max_route_duration)
    instance = clamp_windows(instance, opts.objective.kind)  # beyond any plan's reach: same optimum, smaller numbers
    if opts.check:
        causes = precheck(instance)
        if causes:
            return Result(
                status=map_status("precheck", "cause_found", False),
                termination=Termination.INFEASIBLE,
                scheme=scheme,
                solver=f"{name}/precheck",
                message="; ".join(map(str, causes)),
                objective_spec=opts.objective,
            )
    if portfolio:
        return check_result(instance, solve_auto(instance, scheme, opts))
    load = check_load(name, instance, scheme, opts)  # before anything is built: warn, or refuse what cannot fit
    if load is not None:
        warnings.warn(load, stacklevel=2)
    assert knobs is not None  # not the portfolio
    return check_result(instance, run_engine(name, instance, scheme, opts, knobs))


def run_engine(name: str, instance: Instance, scheme: str, opts: SolveOptions, knobs: EngineParams) -> Result:
    """Engine ``name`` on the instance it plans (:func:`~.shift.engine_instance`: capacity-1
    resources as conflict pairs), its result labelled as the request; not validated here."""
    caps = engine(name).capabilities
    inst, planned, note = engine_instance(instance, scheme, "resources" in caps.shift_rules)
    result = engine(name).load()(inst, planned, with_warm_start(name, opts), knobs)
    return as_requested(result, scheme, note)


def heuristic_warm_start(instance: Instance, scheme: str, options: SolveOptions, iterations: int) -> Result:
    """The warm start :func:`solve` gives an engine with ``Capabilities.warm_start``
    (``SolveOptions.warm_start``): the registry's heuristic (:data:`~.registry.HEURISTIC`) with
    ``options`` (its time limit, seed and objective) for at most ``iterations`` iterations; its
    plan is not validated here (the engine checks every plan it takes)."""
    heuristic = engine(registry.HEURISTIC)
    run = heuristic.load()  # lazy: the heuristic's numba kernels load only for a warm start
    inst, planned, _ = engine_instance(instance, scheme, "resources" in heuristic.capabilities.shift_rules)
    return run(inst, planned, options, heuristic.params.from_dict({"iterations": iterations}))


def with_warm_start(name: str, opts: SolveOptions) -> SolveOptions:
    """``opts`` with :func:`heuristic_warm_start` for engine ``name`` if it takes a warm start
    and the caller gave none."""
    if opts.warm_start is None and engine(name).capabilities.warm_start:
        return dataclasses.replace(opts, warm_start=heuristic_warm_start)
    return opts


def _no_knobs_as_options(name: str, fields: Mapping[str, Any]) -> None:
    """An engine knob passed as a solve option (``iterations=…``) is a :class:`SolveError`
    that says where it belongs (``params=``)."""
    common = {f.name for f in dataclasses.fields(SolveOptions)} | {"weights"}
    for key in fields:
        if key in common:
            continue
        owners = [e.name for e in ENGINES.values() if key in e.params.knobs()]
        if owners:
            where = "" if name in owners else f" (solver {name!r} has no such knob)"
            raise SolveError(
                f"solve: {key!r} is a knob of the {' / '.join(owners)} engine, not a solve option: "
                f"pass params={{{key!r}: …}}{where}"
            )


def with_max_route_duration(instance: Instance, max_route_duration: float) -> Instance:
    """``instance`` with every robot's time away capped at ``max_route_duration`` seconds: all
    robots leave at ``e_0``, so this is the depot window ``[e_0, min(l_0, e_0 + D)]``."""
    d = SolveOptions(max_route_duration=max_route_duration).max_route_duration
    assert d is not None
    e0, l0 = (float(v) for v in instance.depot_window)
    return instance.replace(depot_window=[e0, min(l0, e0 + float(d))])


def check_result(instance: Instance, result: Result) -> Result:
    """Validate a result's plan; replace its objective by the one recomputed from the plan."""
    if result.plan is None:
        return result
    problems = validate(instance, result.plan, result.scheme)
    if problems:
        text = "; ".join(map(str, problems[:5])) + (f"; … {len(problems) - 5} more" if len(problems) > 5 else "")
        return result.with_(
            status=Status.ERROR,
            termination=Termination.ERROR,
            plan=None,
            objective=None,
            gap=None,
            message=f"{result.solver} returned a plan that fails validation: {text}",
            rejected_plan=result.plan,
        )
    obj = result.objective_spec.value(instance, result.plan)
    if result.objective is not None and abs(obj - result.objective) > 1e-4 * max(1.0, abs(obj)):
        return result.with_(
            status=Status.ERROR,
            termination=Termination.ERROR,
            message=(
                f"{result.solver} reported {result.objective_name} {result.objective:.6f} but its plan gives {obj:.6f}"
            ),
        )
    bound = result.bound
    if bound is not None and bound > obj:
        bound = obj  # rounding: a bound can never exceed an achieved objective
    result = result.with_(objective=obj, bound=bound, gap=relative_gap(obj, bound))
    if result.status is Status.OPTIMAL and (result.gap is None or result.gap > OPTIMAL_GAP):
        result = result.with_(
            status=Status.FEASIBLE,
            message=f"{result.message} (gap {result.gap} above {OPTIMAL_GAP:g}: not proven optimal)",
        )
    return result


# ------------------------------------------------------------------ solver="auto": the portfolio
#: seconds ``auto`` gives the heuristic when no exact engine can prove the instance and no time
#: limit is given (``beamroute solve`` without ``--time-limit``; docs/auto.md)
AUTO_DEFAULT_TIME_LIMIT = 10.0
#: seconds of the heuristic's first plan before the exact engine starts (at most a tenth of the
#: time limit)
AUTO_FIRST_PLAN_S = 0.5
#: up to this many visit nodes the exact engine runs alone: CP-SAT proves these in well under a
#: second (travel time) and warm-starts itself when a round needs a plan (docs/design/cpsat.md)
AUTO_DIRECT_MAX_N = 20
#: the most visit nodes the exact engine is run on, by objective: measured with
#: ``--solver cpsat --time-limit 15`` on scenario A (3 robots, windows [0, 300] s) and scenario B
#: on 7 cells (horizon 3600 s), MP-CA, seed 0: travel time proven at n = 50 in 4–5 s (with and
#: without waiting; the horizon made no difference), not at n = 60; makespan proven at n = 10
#: in 6 s, not at n = 15 (weighted alike) — docs/auto.md
AUTO_EXACT_MAX_N: dict[str, int] = {"travel_time": 50, "makespan": 12, "weighted": 12}
#: with ``allow_wait`` the start times are free variables: the limit is lowered to this share
AUTO_WAIT_SHARE = 0.8
#: below this time limit (s) the travel-time limit is 40 nodes (n = 50 takes ~5 s)
AUTO_SHORT_LIMIT_S = 10.0
#: beyond exact reach, this share of the time limit goes to the heuristic's stronger bound (its
#: ``bound_time``: the column generation, docs/design/bounds.md) on objectives with a travel
#: part, up to ``MAX_COLGEN_NODES`` nodes, with a time limit of at least
#: :data:`AUTO_BOUND_MIN_LIMIT_S`; the search gets the rest
AUTO_BOUND_SHARE = 0.25
#: below this time limit (s) the search keeps all of it: at 10 s on the Solomon R2/RC2 files the
#: 2.5 s bound left 29-36 % gaps and cost the plans up to 3.7 % (R210: 1.0557 x PyVRP, against
#: 1.0192 with the whole 10 s; benchmarks/README.md, "VRPTW")
AUTO_BOUND_MIN_LIMIT_S = 20.0


@dataclass(frozen=True)
class AutoChoice:
    """What ``auto`` runs on an instance: ``exact`` (an engine name) after a first heuristic
    plan, or ``None`` (the heuristic alone, with its lower bound); ``direct``: the exact engine
    alone (small instances); ``reason`` in words."""

    exact: str | None
    direct: bool
    reason: str


@dataclass
class AutoPhase:
    """One engine run of the portfolio: its name, seconds (search + build), status, objective,
    bound and its own stats."""

    engine: str
    seconds: float
    status: str
    objective: float | None
    bound: float | None
    stats: EngineStats | None = None


@dataclass
class AutoStats(EngineStats):
    """What ``auto`` did: why (:attr:`AutoChoice.reason`), each phase in order and where the
    reported bound came from (:func:`bound_source`)."""

    choice: str = ""
    phases: list[AutoPhase] = field(default_factory=list)
    bound_source: str | None = None


def bound_source(result: Result) -> str | None:
    """Where ``result.bound`` came from: ``assignment``, ``colgen`` or ``cpsat`` (the
    heuristic's bounds, ``BoundStats.kind``), an exact engine's name (its own proof), ``auto``'s
    choice among them (:attr:`AutoStats.bound_source`); ``None`` without a bound."""
    if result.bound is None:
        return None
    stats = result.stats
    if isinstance(stats, AutoStats):
        return stats.bound_source
    kind = getattr(getattr(stats, "bound", None), "kind", None)  # the heuristic's BoundStats
    return str(kind) if kind is not None else result.solver


def _exact_engine(instance: Instance, scheme: str, opts: SolveOptions) -> tuple[str | None, str]:
    """The first engine of ``AUTO_ORDER`` that imports and serves this request, or ``None`` and why."""
    why = []
    for name in registry.AUTO_ORDER:  # looked up now: tests put their engine first
        try:
            ENGINES[name].load()
            check_request(name, instance, scheme, dataclasses.replace(opts, initial=None))
        except ImportError:
            why.append(f"{name} is not installed")
            continue
        except SolveError as exc:
            why.append(str(exc))
            continue
        return name, ""
    return None, "; ".join(why) or "no exact engine"


def auto_choice(instance: Instance, scheme: str, opts: SolveOptions) -> AutoChoice:
    """Which engines ``auto`` runs, from the instance's size, waiting rule, objective and the time
    limit (:data:`AUTO_EXACT_MAX_N`; docs/auto.md)."""
    kind = opts.objective.kind
    limit = AUTO_EXACT_MAX_N.get(kind, AUTO_EXACT_MAX_N["makespan"])
    if kind == "travel_time" and opts.time_limit is not None and opts.time_limit < AUTO_SHORT_LIMIT_S:
        limit = 40
    if instance.allow_wait:
        limit = int(limit * AUTO_WAIT_SHARE)
    n = instance.n
    if n > limit:
        return AutoChoice(
            None,
            False,
            f"n = {n} > {limit}: beyond exact proof for {kind}"
            f"{' with waiting' if instance.allow_wait else ''}; heuristic with its bound",
        )
    exact, why = _exact_engine(instance, scheme, opts)
    if exact is None:
        return AutoChoice(None, False, f"no exact engine for this request ({why}); heuristic with its bound")
    # alone only if it can also take the caller's starting routes (else the heuristic starts from them)
    direct = n <= AUTO_DIRECT_MAX_N and (opts.initial is None or ENGINES[exact].capabilities.initial)
    return AutoChoice(
        exact,
        direct,
        f"n = {n} <= {limit}: {exact} proves within reach" + ("" if direct else ", warm-started from the heuristic"),
    )


def _relay(
    progress: Callable[[ProgressEvent], None] | None, offset: float, best: float | None, bound: float | None
) -> Callable[[ProgressEvent], None] | None:
    """A progress callback for one phase: elapsed from the portfolio's start, the best objective
    of the phases before and the quick lower bound kept."""
    if progress is None:
        return None

    def relay(ev: ProgressEvent) -> None:
        objs = [v for v in (ev.objective, best) if v is not None]
        bounds = [v for v in (ev.bound, bound) if v is not None]
        progress(
            dataclasses.replace(
                ev,
                elapsed=ev.elapsed + offset,
                phase="auto: " + ev.phase,
                objective=min(objs) if objs else None,
                bound=max(bounds) if bounds else None,
            )
        )

    return relay


def _bound_knobs(instance: Instance, opts: SolveOptions, time_limit: float) -> dict[str, Any] | None:
    """The heuristic's knobs beyond exact reach: :data:`AUTO_BOUND_SHARE` of the time limit for
    its stronger bound where the column generation applies (a travel part, n ≤
    ``MAX_COLGEN_NODES``) and the time limit is at least :data:`AUTO_BOUND_MIN_LIMIT_S`, else
    its defaults (``None``). With optional tasks the heuristic has no stronger bound
    (:func:`~beamroute.solvers.lns.bound.heuristic_bound`): the search keeps the whole time."""
    if opts.objective.coefficients[0] <= 0 or instance.n > MAX_COLGEN_NODES or time_limit < AUTO_BOUND_MIN_LIMIT_S:
        return None
    if instance.penalty is not None:
        return None
    return {"bound_time": AUTO_BOUND_SHARE * time_limit}


def _display_bound(instance: Instance, opts: SolveOptions) -> float | None:
    """The cheap lower bound the progress line shows from the start (only with a progress
    callback; ~0.1 s at n = 1000): :func:`~beamroute.solvers.bounds.quick_lower_bound`."""
    if opts.progress is None:
        return None
    lb = quick_lower_bound(instance, opts.objective)
    return lb.bound if lb is not None and math.isfinite(lb.bound) else None


def _phase(
    name: str, instance: Instance, scheme: str, opts: SolveOptions, knobs: Mapping[str, Any] | None = None
) -> tuple[Result, AutoPhase]:
    """Run engine ``name`` with its default knobs (or ``knobs``); its plan validated
    (:func:`check_result`)."""
    r = check_result(instance, run_engine(name, instance, scheme, opts, params_for(name, knobs)))
    return r, AutoPhase(name, round(r.runtime + r.build_time, 4), r.status.value, r.objective, r.bound, r.stats)


def solve_auto(instance: Instance, scheme: str, opts: SolveOptions) -> Result:
    """``solver="auto"``: the best answer in the time given (docs/auto.md).

    * the exact engine alone up to :data:`AUTO_DIRECT_MAX_N` nodes;
    * within :data:`AUTO_EXACT_MAX_N`: the heuristic for a first plan (:data:`AUTO_FIRST_PLAN_S`),
      then the exact engine warm-started from it (``initial``) for the rest of the time; the
      better plan and the larger of the two proven bounds;
    * beyond: the heuristic for the whole time limit (:data:`AUTO_DEFAULT_TIME_LIMIT` without
      one), with its lower bound.

    The result's ``solver`` names the engines (``auto(heuristic→cpsat)``), ``stats`` is an
    :class:`AutoStats`; ``optimal`` only when a bound proves it.
    """
    choice = auto_choice(instance, scheme, opts)
    if choice.exact is not None and choice.direct:
        r, ph = _phase(choice.exact, instance, scheme, opts)
        return r.with_(solver=f"auto({choice.exact})", stats=AutoStats(choice.reason, [ph], bound_source(r)))
    t0 = time.perf_counter()
    lb0 = _display_bound(instance, opts)
    if choice.exact is None:
        tl = opts.time_limit if opts.time_limit is not None else AUTO_DEFAULT_TIME_LIMIT
        h, ph = _phase(
            registry.HEURISTIC,
            instance,
            scheme,
            dataclasses.replace(opts, time_limit=tl, progress=_relay(opts.progress, 0.0, None, lb0)),
            _bound_knobs(instance, opts, tl),
        )
        message = f"{h.message}; auto: {choice.reason}" + (
            "" if opts.time_limit is not None else f" (default time limit {tl:g} s)"
        )
        return h.with_(solver="auto(heuristic)", message=message, stats=AutoStats(choice.reason, [ph], bound_source(h)))
    first = AUTO_FIRST_PLAN_S if opts.time_limit is None else min(AUTO_FIRST_PLAN_S, 0.1 * opts.time_limit)
    h, ph = _phase(
        registry.HEURISTIC,
        instance,
        scheme,
        dataclasses.replace(opts, time_limit=first, progress=_relay(opts.progress, 0.0, None, lb0)),
    )
    stats = AutoStats(choice.reason, [ph], bound_source(h))
    if h.termination is Termination.INTERRUPTED or h.status is Status.OPTIMAL:
        return h.with_(solver="auto(heuristic)", stats=stats)
    jit = float(getattr(h.stats, "jit_s", 0.0) or 0.0)  # kernel loading: not search time
    spent = time.perf_counter() - t0 - jit
    rest = None if opts.time_limit is None else MaxRuntime(opts.time_limit).left(spent)
    if rest is not None and rest <= 0.05:
        return h.with_(solver="auto(heuristic)", stats=stats)
    takes = ENGINES[choice.exact].capabilities.initial
    initial = [list(r) for r in h.plan.routes] if h.plan is not None and takes else (opts.initial if takes else None)
    eopts = dataclasses.replace(
        opts,
        time_limit=rest,
        initial=None if initial is None else tuple(map(tuple, initial)),
        progress=_relay(
            opts.progress,
            time.perf_counter() - t0,
            h.objective,
            max([b for b in (lb0, h.bound) if b is not None], default=None),
        ),
    )
    e, pe = _phase(choice.exact, instance, scheme, eopts)
    stats.phases.append(pe)
    return _combine(h, e, choice.exact, stats)


def _combine(h: Result, e: Result, exact: str, stats: AutoStats) -> Result:
    """The portfolio's result from the heuristic's ``h`` and the exact engine's ``e``: the better
    plan, the larger proven bound, ``optimal`` only if the exact engine proved it or the bound
    meets the plan."""
    name = f"auto(heuristic→{exact})"
    runtime, build = h.runtime + e.runtime, h.build_time + e.build_time
    bounds = [b for b in (h.bound, e.bound) if b is not None and math.isfinite(b)]
    if e.plan is None and h.plan is None:
        return e.with_(solver=name, runtime=runtime, build_time=build, stats=stats)
    best = e if e.plan is not None and (h.plan is None or e.cost() <= h.cost()) else h
    bound = max(bounds) if bounds else None
    stats.bound_source = None if bound is None else (bound_source(e) if e.bound == bound else bound_source(h))
    if bound is not None and best.objective is not None:
        bound = min(bound, best.objective)
    gap = relative_gap(best.objective, bound)
    proven = (best is e and e.status is Status.OPTIMAL) or (gap is not None and gap <= OPTIMAL_GAP)
    status = Status.OPTIMAL if proven else Status.FEASIBLE
    termination = Termination.OPTIMAL if proven else e.termination
    if best is e:
        message = f"{e.message} (warm-started from the heuristic's {h.objective:.3f} s plan)" if h.plan else e.message
    else:
        message = f"{exact} found no better plan ({e.status.value}: {e.message}); the heuristic's plan"
    return best.with_(
        status=status,
        termination=termination,
        solver=name,
        solver_version=e.solver_version,
        bound=bound,
        gap=gap,
        runtime=runtime,
        build_time=build,
        message=message,
        stats=stats,
    )
