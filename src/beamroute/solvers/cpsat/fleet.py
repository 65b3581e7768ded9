"""CP-SAT for mixed fleets (``docs/fleet.md``): robots with their own speed, start or task
list are not interchangeable, so instead of the cut loop's one multiple circuit
(:mod:`.model`) every robot k gets its own circuit over the depot and the nodes it may serve,
with a self-loop literal ``¬y_ki`` that skips node i (an optional node), and
``Σ_k y_ki = 1`` serves each node once (p3). Integer start times ``τ_i`` follow robot k's own
scaled durations on its arcs (:func:`.scaling._prepare` with its travel matrix: row 0 from
its start); ``y_ki`` bounds ``τ_i`` by robot k's earliest / latest start; conflict pairs enter
all at once (col2–col3, no big-M). One solve; a solution the exact check rejects (a rounding
artefact) is cut off by a no-good and the model solved again.

No symmetry is broken: route k of the plan is robot k's. Objectives, integer scaling and the
bound back in seconds are the cut loop's (:mod:`.scaling`), ``rate_aware``'s overlap term
(:func:`.model._rate_term`) and soft windows' lateness (:mod:`.lateness`) included, on the
robots' shared start times ``τ_i`` and widest bounds. The shift rules are :mod:`.rules`': an
optional node's drop literal joins ``Σ_k y_ki`` (which then sums to its presence), a
pickup–delivery pair has ``y_kp = y_kd`` for every robot and the pickup's position first.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import ortools
from ortools.sat.python import cp_model

from ...instance import Instance
from ...objective import Objective
from ...plan import Plan
from ...timing import next_start
from ...verify.plan_checks import validate
from ..options import SolveOptions
from ..result import EngineStats, Result, Status, Termination, engine_statuses, relative_gap
from ..runner import stop_grace
from .lateness import _LateTerm, add_late_term, base_size
from .model import _add_rate_term, _objective_bound, _RateTerm, _terms, multiplier
from .params import CPSATParams
from .rounds import _run, _set_extra, _solver, check_extra
from .rules import (
    _Rules,
    add_drops,
    add_pair_order,
    add_resources,
    add_ride_limits,
    drop_cost,
    penalty_size,
    present,
    rules_for,
)
from .scaling import (
    CHECK_TOL,
    OPTIMAL_REL_GAP,
    TIME_SCALE,
    _collidable_pairs,
    _Data,
    _int_weights,
    _prepare,
)

__all__ = ["FleetStats", "solve_fleet"]

_STATUS = engine_statuses("cpsat")
_ORTOOLS_VERSION: str = ortools.__version__  # type: ignore[attr-defined]


@dataclass
class FleetStats(EngineStats):
    """What the mixed-fleet model did: solves (the first, then one per no-good), their CP-SAT
    statuses, the robot arcs and conflict pairs in the model, the scaling error ``E_units`` and
    whether Ctrl-C ended it."""

    rounds: int = 0
    round_status: list[str] | None = None
    arcs: int = 0
    pairs: int = 0
    E_units: float = 0.0
    nogoods: int = 0
    interrupted: bool = False


@dataclass
class _FleetModel:
    """The model: arc literals ``x[k, i, j]`` (0 = the depot, start and end), service literals
    ``y[k, i]``, start times ``tau[i]``, the makespan ``cmax`` (``None`` if unused) and the drop
    literals ``skip[i]`` of the optional nodes (:mod:`.rules`)."""

    model: cp_model.CpModel
    x: dict[tuple[int, int, int], cp_model.IntVar]
    y: dict[tuple[int, int], cp_model.IntVar]
    tau: dict[int, cp_model.IntVar]
    cmax: cp_model.IntVar | None
    skip: dict[int, cp_model.IntVar] = field(default_factory=dict)


def _robot_data(instance: Instance, scheme: str) -> list[_Data]:
    """Each robot's scaled, pruned data (robots sharing a travel matrix share it)."""
    cache: dict[int, _Data] = {}
    out = []
    for k in range(instance.robots):
        T = instance.robot_travel(k)
        if id(T) not in cache:
            cache[id(T)] = _prepare(instance, scheme, T)
        out.append(cache[id(T)])
    return out


def _merged(instance: Instance, ds: list[_Data], scheme: str) -> _Data:
    """One :class:`_Data` for what the robots share: the widest start bounds of the robots that
    may serve each node, the largest errors, and the conflict pairs that can collide."""
    n, K = instance.n, instance.robots
    allowed = instance.allowed
    lo, hi = np.full(n + 1, np.inf), np.full(n + 1, -np.inf)
    for k, d in enumerate(ds):
        ok = np.ones(n + 1, dtype=bool) if allowed is None else allowed[k, : n + 1].copy()
        ok &= d.lo <= d.hi
        lo = np.where(ok, np.minimum(lo, d.lo), lo)
        hi = np.where(ok, np.maximum(hi, d.hi), hi)
    E = max(d.E for d in ds)
    pairs = _collidable_pairs(instance, scheme, lo, hi, ds[0].W, E)
    return replace(
        ds[0],
        K=K,
        cost_err=max(d.cost_err for d in ds),
        E=E,
        wait_err=max(d.wait_err for d in ds),
        lo=lo,
        hi=hi,
        L0=max(d.L0 for d in ds),
        pairs=pairs,
    )


def _build(
    instance: Instance,
    ds: list[_Data],
    dm: _Data,
    objective: Objective,
    rate: _RateTerm | None = None,
    late: _LateTerm | None = None,
    rules: _Rules | None = None,
) -> _FleetModel:
    """Per-robot circuits with optional nodes, start times, collision pairs and the objective
    (with ``rate_aware``'s overlaps ``rate`` and soft windows' lateness ``late``: :func:`.model._terms`;
    ``rules``: the shift rules, :func:`_add_rules`)."""
    n, K = instance.n, instance.robots
    m = cp_model.CpModel()
    lo = np.where(np.isfinite(dm.lo), dm.lo, 0)
    hi = np.where(np.isfinite(dm.hi), dm.hi, -1)
    tau = {i: m.new_int_var(int(lo[i]), max(int(hi[i]), int(lo[i])), f"t{i}") for i in range(1, n + 1)}
    x: dict[tuple[int, int, int], cp_model.IntVar] = {}
    y: dict[tuple[int, int], cp_model.IntVar] = {}
    for k, d in enumerate(ds):
        ok = np.array([instance.may_serve(k, i) and d.lo[i] <= d.hi[i] for i in range(n + 1)])
        ok[0] = True
        arcs = []
        for i in range(1, n + 1):
            y[k, i] = m.new_bool_var(f"y{k}_{i}")
            if not ok[i]:
                m.add(y[k, i] == 0)
            arcs.append((i, i, y[k, i].Not()))
        for i in range(n + 1):
            for j in range(n + 1):
                if i != j and ok[i] and ok[j] and d.arc_ok[i, j]:
                    b = m.new_bool_var(f"x{k}_{i}_{j}")
                    x[k, i, j] = b
                    arcs.append((i, j, b))
        m.add_circuit(arcs)
        # robot k leaves and comes back (p1): without this a robot none of whose arcs out of
        # the depot is usable would drop out of its circuit and serve nothing
        m.add_exactly_one([b for (q, i, _), b in x.items() if q == k and i == 0])
        for i in range(1, n + 1):
            if ok[i]:  # robot k serving i starts it within its own bounds
                m.add(tau[i] >= int(d.lo[i])).only_enforce_if(y[k, i])
                m.add(tau[i] <= int(d.hi[i])).only_enforce_if(y[k, i])
    skip = add_drops(m, () if rules is None else rules.optional)
    for i in range(1, n + 1):
        if i in skip:  # served by one robot or dropped
            m.add_exactly_one([*(y[k, i] for k in range(K)), skip[i]])
        else:
            m.add_exactly_one(y[k, i] for k in range(K))
    _times(m, ds, x, tau)
    if rules is not None:
        _add_rules(m, ds, dm, x, y, tau, skip, rules)
    for i, j in dm.pairs:
        _pair(m, ds, dm, x, tau, int(i), int(j), skip)
    cmax = _makespan(m, ds, dm, x, tau) if objective.coefficients[1] > 0 else None
    extra = None
    if rate is not None or late is not None:
        extra = _Extra(
            rate,
            None if rate is None else _add_rate_term(m, dm, tau, rate, skip),
            late,
            None if late is None else add_late_term(m, tau, late, skip),
        )
    _minimise(m, ds, x, cmax, objective, extra, None if rules is None else drop_cost(skip, rules))
    return _FleetModel(m, x, y, tau, cmax, skip)


def _add_rules(
    m: cp_model.CpModel,
    ds: list[_Data],
    dm: _Data,
    x: dict[tuple[int, int, int], cp_model.IntVar],
    y: dict[tuple[int, int], cp_model.IntVar],
    tau: dict[int, cp_model.IntVar],
    skip: dict[int, cp_model.IntVar],
    rules: _Rules,
) -> None:
    """The shift rules on the per-robot circuits (:mod:`.rules`): each pickup–delivery pair on
    one robot (``y_kp = y_kd``), pickup first, within its ride limit; the resources' cumulative
    constraints over the shared start times (the close successors of every robot's arcs)."""
    K = len(ds)
    for pr in rules.pairs:
        for k in range(K):
            m.add(y[k, pr.pickup] == y[k, pr.delivery])
    add_pair_order(m, dm.n, [(i, j, b) for (_, i, j), b in x.items()], skip, rules, labels=False)
    add_ride_limits(m, tau, skip, rules)
    if rules.resources:
        arcs = [(i, j, b, int(ds[k].D[i, j])) for (k, i, j), b in x.items() if i and j]
        add_resources(m, dm, tau, skip, rules, arcs)


def _times(m: cp_model.CpModel, ds: list[_Data], x: dict, tau: dict) -> None:
    """What robot k taking arc i → j implies for the start times, at its own durations: back by
    l0 (tw3), the first start (tw1 / tw_arriv1), each next one (tw2 / tw_arriv2)."""
    for (k, i, j), b in x.items():
        d = ds[k]
        dij = int(d.D[i, j])
        if j == 0:
            m.add(tau[i] + dij <= d.L0).only_enforce_if(b)
        elif i == 0:
            (m.add(tau[j] >= dij) if d.wait else m.add(tau[j] == dij)).only_enforce_if(b)
        else:
            (m.add(tau[j] >= tau[i] + dij) if d.wait else m.add(tau[j] == tau[i] + dij)).only_enforce_if(b)


def _pair(
    m: cp_model.CpModel, ds: list[_Data], dm: _Data, x: dict, tau: dict, i: int, j: int, skip: dict | None = None
) -> None:
    """col2–col3 for pair (i, j), as :func:`.model._add_pair` (the margin is waived on a direct
    successor arc of any robot whose rounded duration is within it; a dropped node, ``skip``,
    collides with nothing)."""
    z = m.new_bool_var(f"z{i}_{j}")
    margin = 2 * dm.E
    on = present({} if skip is None else skip, i, j)
    first: list = [z, *on]
    second: list = [z.Not(), *on]
    for k, d in enumerate(ds):
        if margin and (k, i, j) in x and d.D[i, j] - d.W[i] < margin:
            first.append(x[k, i, j].Not())
        if margin and (k, j, i) in x and d.D[j, i] - d.W[j] < margin:
            second.append(x[k, j, i].Not())
    m.add(tau[i] + int(dm.W[i]) + margin <= tau[j]).only_enforce_if(first)
    m.add(tau[j] + int(dm.W[j]) + margin <= tau[i]).only_enforce_if(second)


def _makespan(m: cp_model.CpModel, ds: list[_Data], dm: _Data, x: dict, tau: dict) -> cp_model.IntVar:
    """The makespan: at least every robot's return at its own duration back."""
    cmax = m.new_int_var(0, int(dm.L0), "makespan")
    for (k, i, j), b in x.items():
        if j == 0:
            m.add(cmax >= tau[i] + int(ds[k].D[i, 0])).only_enforce_if(b)
    return cmax


@dataclass(frozen=True)
class _Extra:
    """The objective's terms beyond travel, makespan and weights and their sums in the model:
    ``rate_aware``'s overlaps and soft windows' lateness (one multiplier ``R``)."""

    rate: _RateTerm | None
    rate_sum: cp_model.LinearExpr | int | None
    late: _LateTerm | None
    late_sum: cp_model.LinearExpr | int | None


def _minimise(
    m: cp_model.CpModel,
    ds: list[_Data],
    x: dict,
    cmax: cp_model.IntVar | None,
    objective: Objective,
    extra: _Extra | None = None,
    drops: cp_model.LinearExpr | None = None,
) -> None:
    """Travel time (each robot's own integer costs), makespan or the weighted sum (as
    :func:`.model._base_objective`); with ``extra``: ``R`` times that (``rate_aware``: the
    travel) plus the weighted overlaps and the lateness (as :func:`.model._build`); with
    ``drops``: plus the drop penalties (:func:`.rules.drop_cost`)."""
    travel = sum(int(ds[k].C[i, j]) * b for (k, i, j), b in x.items())
    obj: cp_model.LinearExpr | int
    if extra is not None and extra.rate is not None:
        assert extra.rate_sum is not None
        obj = extra.rate.R * travel + extra.rate_sum
    elif objective.kind == "travel_time":
        obj = travel
    elif objective.kind == "makespan":
        assert cmax is not None
        obj = cmax
    else:
        wa, wb = _int_weights(*objective.coefficients)
        obj = wa * travel + (wb * cmax if cmax is not None else 0)
    if extra is not None and extra.late is not None:
        assert extra.late_sum is not None
        obj = (obj if extra.rate is not None else extra.late.R * obj) + extra.late_sum
    m.minimize(obj if drops is None else obj + drops)


def _routes(solver: cp_model.CpSolver, fm: _FleetModel, n: int, K: int) -> list[list[int]]:
    """Robot k's route (visit nodes, depot omitted) from its arc literals."""
    routes = []
    for k in range(K):
        succ = {i: j for (q, i, j), b in fm.x.items() if q == k and solver.BooleanValue(b)}
        r: list[int] = []
        v = succ.get(0, 0)
        while v != 0 and len(r) <= n:
            r.append(v)
            v = succ.get(v, 0)
        routes.append(r)
    return routes


def _plan(
    instance: Instance,
    solver: cp_model.CpSolver,
    fm: _FleetModel,
    routes: list[list[int]],
    scheme: str,
    rate: Objective | None = None,
) -> Plan | None:
    """The solution's valid plan: earliest times (no-wait: exact), or with waiting the model's
    starts ``τ / TIME_SCALE`` when the earliest ones are not valid; ``None`` if neither is. With
    ``rate`` (a ``rate_aware`` objective) and waiting, whichever valid one it values lower: the
    model may wait on purpose to keep two services apart."""
    plan = Plan.from_routes(instance, routes)
    early = plan if not validate(instance, plan, scheme, tol=CHECK_TOL) else None
    if early is not None and (rate is None or not instance.allow_wait):
        return early
    if not instance.allow_wait:
        return None
    w = instance.all_service
    start = [tuple(solver.Value(fm.tau[v]) / TIME_SCALE for v in r) for r in routes]
    returns = [
        next_start(s[-1], w[r[-1]], instance.robot_travel(k)[r[-1], instance.end], 0.0, False)
        for k, (r, s) in enumerate(zip(routes, start))
    ]
    plan = Plan(tuple(map(tuple, routes)), tuple(start), tuple(returns))
    timed = plan if not validate(instance, plan, scheme, tol=CHECK_TOL) else None
    if early is None or timed is None or rate is None:
        return timed if timed is not None else early
    return timed if rate.value(instance, timed) < rate.value(instance, early) else early


def _hint(fm: _FleetModel, routes: list[list[int]]) -> None:
    """Hint robot k's arcs of ``routes`` (the initial routes) and the optional nodes they drop."""
    used = {(k, a, b) for k, r in enumerate(routes) for a, b in zip([0, *r], [*r, 0])}
    for key, b in fm.x.items():
        fm.model.add_hint(b, key in used)
    served = {v for r in routes for v in r}
    for i, s in fm.skip.items():
        fm.model.add_hint(s, i not in served)


def solve_fleet(instance: Instance, scheme: str, options: SolveOptions, params: CPSATParams) -> Result:
    """MP-CUA / MP-CA exactly on a mixed fleet (module docstring). Reads ``options.time_limit``,
    ``seed``, ``threads``, ``objective`` and ``initial`` (a hint); of ``params`` the LP level,
    ``max_rounds`` (solves, each after a no-good), ``verbose`` and ``cpsat_params``."""
    check_extra(params.cpsat_params)
    t_start = time.perf_counter()
    deadline = None if options.time_limit is None else t_start + float(options.time_limit)
    ds = _robot_data(instance, scheme)
    dm = _merged(instance, ds, scheme)
    base = max(base_size(d, options.objective) for d in ds) * instance.robots
    rate, late = _terms(instance, dm, options.objective, base, penalty_size(instance, options.objective))
    rules = rules_for(instance, dm, options.objective, multiplier(rate, late), base)
    fm = _build(instance, ds, dm, options.objective, rate, late, rules)
    initial = options.initial_routes(instance.n, instance.robots, instance.optional)
    if initial is not None:
        _hint(fm, initial)
    stats = FleetStats(round_status=[], arcs=len(fm.x), pairs=int(len(dm.pairs)), E_units=dm.E)
    build_time = time.perf_counter() - t_start
    best: Plan | None = None
    bound, status, message = -math.inf, Status.ERROR, ""
    for _ in range(params.max_rounds):
        solver = _solver(options.threads, options.seed, params.linearization_level)
        _set_extra(solver.parameters, params.cpsat_params)
        solver.parameters.log_search_progress = bool(params.verbose)
        if deadline is not None:
            solver.parameters.max_time_in_seconds = max(params.round_min_time, deadline - time.perf_counter())
        st, interrupted, finished = _run(solver, fm.model, deadline, stop_grace(options.time_limit))
        name = solver.StatusName(st)
        if not finished:  # CP-SAT did not return after the stop: it must not be read
            status, message = (
                (Status.FEASIBLE if best else Status.TIME_LIMIT_NO_SOLUTION),
                f"CP-SAT: stopped ({'Ctrl-C' if interrupted else 'time limit'}) before the solve returned",
            )
            stats.interrupted = interrupted
            break
        stats.rounds += 1
        assert stats.round_status is not None
        stats.round_status.append(name)
        stats.interrupted = interrupted
        if name not in ("OPTIMAL", "FEASIBLE"):
            with_sol, without = _STATUS.get(name, (Status.ERROR, Status.ERROR))
            status, message = without, f"CP-SAT: {name}"
            break
        snapped = 0.0 if rules is None else rules.err  # the drop penalties' snapping (.rules)
        bound = max(bound, _objective_bound(solver.BestObjectiveBound() - snapped, dm, options.objective, rate, late))
        routes = _routes(solver, fm, instance.n, instance.robots)
        plan = _plan(instance, solver, fm, routes, scheme, None if rate is None else options.objective)
        if plan is not None:
            best = plan
            proven = name == "OPTIMAL" and not interrupted
            status = Status.OPTIMAL if proven else Status.FEASIBLE
            message = f"CP-SAT: {name} (mixed fleet, per-robot circuits)"
            break
        used = [fm.x[k, a, b] for k, r in enumerate(routes) for a, b in zip([0, *r], [*r, 0])]
        fm.model.add_bool_or([b.Not() for b in used])  # a rounding artefact: exclude it, solve again
        stats.nogoods += 1
        status, message = Status.TIME_LIMIT_NO_SOLUTION, "no plan passed the exact check"
        if interrupted or (deadline is not None and time.perf_counter() >= deadline):
            break
    return _fleet_result(
        instance,
        scheme,
        options,
        best,
        bound,
        status,
        message,
        stats,
        build_time,
        time.perf_counter() - t_start - build_time,
    )


def _fleet_result(
    instance: Instance,
    scheme: str,
    options: SolveOptions,
    best: Plan | None,
    bound: float,
    status: Status,
    message: str,
    stats: FleetStats,
    build_time: float,
    runtime: float,
) -> Result:
    """The :class:`Result`: objective recomputed from the plan, bound capped at it."""
    objective = gap = None
    b = bound if math.isfinite(bound) else None
    if best is not None:
        objective = options.objective.value(instance, best)
        b = min(bound, objective) if b is not None else None
        gap = relative_gap(objective, b)
        if status is Status.OPTIMAL:
            if gap is not None and gap <= OPTIMAL_REL_GAP:
                gap = 0.0
            else:
                status = Status.FEASIBLE
    if stats.interrupted:
        term = Termination.INTERRUPTED
    elif status is Status.OPTIMAL:
        term = Termination.OPTIMAL
    elif status is Status.INFEASIBLE:
        term = Termination.INFEASIBLE
    elif status is Status.ERROR:
        term = Termination.ERROR
    else:
        term = Termination.TIME_LIMIT
    return Result(
        status=status,
        termination=term,
        scheme=scheme,
        solver="cpsat",
        solver_version=_ORTOOLS_VERSION,
        objective=objective,
        bound=b,
        gap=gap,
        runtime=runtime,
        build_time=build_time,
        plan=best,
        message=message,
        objective_spec=options.objective,
        stats=stats,
    )
