"""Planning with batteries on every engine: the rounds of ``docs/design/charging.md``.

:func:`solve_with_charging` is what :func:`beamroute.solvers.solve` does with an instance whose
robots carry batteries: the engine plans the routes (with a full charge per robot as a task when
the fleet surely must charge), the charging stops are placed (:mod:`.charge_stops`), and where they do
not fit the engine plans again with the charges as tasks (:mod:`.charge_tasks`). ``solve`` is
passed in (this module sits below :mod:`.api`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ..instance import Instance
from ..plan import Plan
from .bounds import quick_lower_bound
from .charge_stops import (
    CHARGE_ROUNDS,
    CHARGE_SHARE,
    FIRST_SHARE,
    place_charges,
    trim_charges,
    without_batteries,
)
from .charge_tasks import charge_instance, from_charge_plan, upfront_tasks, wanted_tasks, with_charge_nodes
from .options import EngineParams, SolveError, SolveOptions
from .registry import engine, resolve_engine
from .result import Result, Status, Termination

__all__ = ["solve_with_charging"]


@dataclass
class _Budget:
    """The clock of :func:`_solve_charging`: ``end`` for the engine runs, the stops a bit more."""

    t0: float
    limit: float | None

    @property
    def end(self) -> float | None:
        return None if self.limit is None else self.t0 + self.limit * (1.0 - CHARGE_SHARE)

    def left(self, opts: SolveOptions, share: float) -> SolveOptions:
        """``opts`` with ``share`` of the engines' time that is left (at least 0.5 s)."""
        end = self.end
        if end is None:
            return opts
        return dataclasses.replace(opts, time_limit=max(0.5, share * (end - time.perf_counter())))

    def repair_by(self) -> float | None:
        """A repair's deadline: a share of what is left (the engine's next run may do better)."""
        end = self.end
        return None if end is None else time.perf_counter() + max(3.0, 0.6 * (end - time.perf_counter()))

    def stops_by(self) -> float | None:
        """The last stops' deadline: their share even if an engine ran over."""
        return (
            None if self.limit is None else max(self.t0 + self.limit, time.perf_counter() + CHARGE_SHARE * self.limit)
        )

    def out(self) -> bool:
        end = self.end
        return end is not None and time.perf_counter() > end - 0.5


def solve_with_charging(
    instance: Instance,
    scheme: str,
    solver: str,
    opts: SolveOptions,
    params: EngineParams | Mapping[str, Any] | None,
    solve: Callable[..., Result],
    default_limit: float | None = None,
) -> Result:
    """:func:`beamroute.solvers.solve` (passed as ``solve``) on an instance with batteries
    (``docs/design/charging.md``): the engine on the instance without them (with a full charge
    per robot as a task, :func:`~.charge_tasks.upfront_tasks`, when the fleet surely must charge),
    then :func:`_charge_rounds`; the best plan,
    its idle charging cut (:func:`~.charge_stops.trim_charges`), with a bound that stays one.
    ``default_limit``: seconds for all the runs together when ``opts`` has no time limit (the
    portfolio's default). Not validated here (``solve`` does)."""
    limit = opts.time_limit
    if limit is None:
        limit = default_limit
    clock = _Budget(time.perf_counter(), limit)
    free = without_batteries(instance)
    upfront = upfront_tasks(instance) if _surely_charges(instance, free) else []
    first: Result | None = None
    if upfront:
        try:
            first = solve(
                charge_instance(instance, upfront), scheme, solver, clock.left(opts, FIRST_SHARE), params=params
            )
        except SolveError:  # e.g. brute: more nodes than it enumerates
            first = None
    if first is None or first.plan is None:  # no charges as tasks, or they did not fit: the routes alone
        upfront = []
        first = solve(free, scheme, solver, clock.left(opts, FIRST_SHARE), params=params)
    if first.plan is None:
        return first
    start = from_charge_plan(instance, upfront, first.plan) if upfront else first.plan
    best, why, rounds = _charge_rounds(instance, scheme, solver, opts, params, clock, start, solve)
    if best is None:
        return first.with_(
            status=Status.TIME_LIMIT_NO_SOLUTION,
            termination=Termination.TIME_LIMIT if "time limit" in why else Termination.NO_IMPROVEMENT,
            plan=None,
            objective=None,
            gap=None,
            runtime=time.perf_counter() - clock.t0,
            message=f"{first.message}; charging ({rounds} round{'s' if rounds != 1 else ''}): {why}",
        )
    best = trim_charges(instance, best, scheme, clock.stops_by())
    stops = sum(map(len, best.charges)) if best.charges else 0
    note = f"{stops} charging stop{'' if stops == 1 else 's'} ({rounds} round{'s' if rounds != 1 else ''})"
    # bounds: the engine's of the instance without batteries (with waiting: a plan with charges,
    # waiting instead, is one of it), else the quick bound (no timing; metric travel: a detour to
    # a charger never shortens a route)
    bound = first.bound if instance.allow_wait and not upfront else None
    if bound is None and instance.metric:
        lb = quick_lower_bound(free, opts.objective)
        bound = None if lb is None or not math.isfinite(lb.bound) else lb.bound
    keep = instance.allow_wait and not upfront and (first.status is not Status.OPTIMAL or not stops)
    return first.with_(
        status=first.status if keep else Status.FEASIBLE,
        plan=best,
        objective=opts.objective.value(instance, best),
        bound=bound,
        runtime=time.perf_counter() - clock.t0,
        message=f"{first.message}; {note}" if first.message else note,
    )


def _surely_charges(instance: Instance, free: Instance) -> bool:
    """The fleet cannot serve every mandatory task on the energy it starts with: the quick travel
    bound (at the slowest consumption) and the services need more than every battery holds above
    its reserve, so some robot must charge (robots without a battery: never)."""
    bats = instance.batteries or ()
    if any(b is None for b in bats) or not bats:
        return False
    lb = quick_lower_bound(free, "travel_time")
    if lb is None or not math.isfinite(lb.bound):
        return False
    speed = min(instance.robot_speed(k) for k in range(instance.robots))
    mandatory = ~instance.optional[1:]
    need = lb.bound * speed * min(b.wh_per_m for b in bats if b is not None)
    need += float(instance.service[mandatory].sum()) * min(b.wh_per_service_s for b in bats if b is not None)
    return need > sum(b.initial_wh - b.reserve_wh for b in bats if b is not None)


def _charge_rounds(
    instance: Instance,
    scheme: str,
    solver: str,
    opts: SolveOptions,
    params: EngineParams | Mapping[str, Any] | None,
    clock: _Budget,
    cur: Plan,
    solve: Callable[..., Result],
) -> tuple[Plan | None, str, int]:
    """Rounds of placing the stops ``cur`` needs (:func:`~.charge_stops.place_charges`) and,
    where they do not fit, the engine again with the charges it wants as tasks
    (:mod:`.charge_tasks`), warm-started; once a plan charges validly, one more such run to
    improve it. Returns ``(best plan or None, why not, rounds)``."""
    best: Plan | None = None
    why, rounds = "", 0
    for rounds in range(1, CHARGE_ROUNDS + 1):
        fixed, why = place_charges(instance, cur, scheme, clock.repair_by())
        best = fixed if fixed is not None else best
        base = fixed if fixed is not None else cur
        tasks = wanted_tasks(instance, base, scheme)
        if not tasks or clock.out() or (fixed is not None and rounds > 1):
            break
        run = clock.left(opts, 0.4 if fixed is None else 1.0)
        if solver == "auto" or engine(resolve_engine(solver)).capabilities.initial:
            run = dataclasses.replace(run, initial=with_charge_nodes(base, tasks, instance.n))
        try:
            again = solve(charge_instance(instance, tasks), scheme, solver, run, params=params)
        except SolveError as exc:  # e.g. brute: the charges as nodes are more than it enumerates
            why = why or f"the charges as tasks are beyond the engine ({exc})"
            break
        if again.plan is None:
            break
        cur = from_charge_plan(instance, tasks, again.plan)
        if fixed is not None:  # the improving run: kept only if it charges validly and is better
            better, _ = place_charges(instance, cur, scheme, clock.stops_by())
            if better is not None and opts.objective.value(instance, better) < opts.objective.value(instance, fixed):
                best = better
            break
    return best, why, rounds
