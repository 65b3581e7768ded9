"""One entry point for every engine: :func:`solve`.

Engines are looked up by name in :data:`ENGINES` and imported on first use. Whatever the
engine, the returned plan is checked by the independent :func:`~beamroute.plan.validate`
before :func:`solve` returns; a plan that fails is never reported as a solution (status
``error``, the violations in ``message``).
"""

from __future__ import annotations

import importlib
import math
from typing import Any, Callable

from ..instance import Instance
from ..plan import validate
from .result import OPTIMAL_GAP, Result, Status, map_status, relative_gap

__all__ = ["solve", "ENGINES", "SCHEMES", "OBJECTIVES", "Result", "Status", "available_engines", "SolveError",
           "with_max_route_duration"]

SCHEMES = ("ca", "cua")
OBJECTIVES = ("travel_time", "makespan", "weighted")

#: engine name → "module:function" (imported lazily).
ENGINES: dict[str, str] = {
    "milp": "beamroute.solvers.milp:solve_milp",
    "brute": "beamroute.solvers.brute:solve_brute",
    "cpsat": "beamroute.solvers.cpsat:solve_cpsat",
    "heuristic": "beamroute.solvers.heuristic:solve_heuristic",
}
#: what ``solver="auto"`` tries, fastest exact engine first.
AUTO_ORDER: tuple[str, ...] = ("cpsat", "milp")


class SolveError(ValueError):
    """A bad argument to :func:`solve` (unknown engine, scheme, objective, …)."""


def _engine(name: str) -> Callable[..., Result]:
    target = ENGINES[name]
    mod, _, func = target.partition(":")
    return getattr(importlib.import_module(mod), func)


def available_engines() -> list[str]:
    """Engine names whose dependencies import on this machine."""
    out = []
    for name in ENGINES:
        try:
            _engine(name)
        except ImportError:
            continue
        out.append(name)
    return out


def resolve_engine(solver: str) -> str:
    """The engine ``solver`` names (``auto`` → the fastest exact engine available)."""
    if solver == "auto":
        avail = available_engines()
        for name in AUTO_ORDER:
            if name in avail:
                return name
        raise SolveError("solve: no exact engine is available; install highspy")
    if solver not in ENGINES:
        raise SolveError(f"solve: unknown solver {solver!r}; use one of {['auto', *ENGINES]}")
    return solver


def solve(
    instance: Instance,
    scheme: str = "ca",
    solver: str = "auto",
    *,
    time_limit: float | None = None,
    seed: int = 0,
    threads: int = 1,
    objective: str = "travel_time",
    max_route_duration: float | None = None,
    check: bool = True,
    **options: Any,
) -> Result:
    """Solve MP-CA (``scheme="ca"``) or MP-CUA (``"cua"``) on ``instance``.

    Args:
        solver: an engine of :data:`ENGINES` or ``"auto"``.
        time_limit: wall-clock seconds for the engine (``None``: no limit).
        seed: the engine's random seed (same seed, same plan).
        threads: engine threads (1: deterministic).
        objective: ``travel_time`` (paper), ``makespan`` or ``weighted`` (then pass
            ``weights=(a, b)`` for ``a·travel_time + b·makespan``).
        max_route_duration: optional cap on every robot's time away from the depot, seconds.
            All robots leave at ``e_0``, so this is the depot window ``[e_0, min(l_0, e_0 + D)]``
            (:func:`with_max_route_duration`): every engine gets it for free, and the plan is
            validated against the tightened instance.
        check: run the cheap infeasibility checks of :func:`beamroute.feasibility.precheck`
            first; a cause found there is returned as ``infeasible`` without solving.
        options: engine-specific options (e.g. the heuristic's ``iterations``, ``initial`` and
            ``bound_time``: seconds of CP-SAT for a stronger lower bound after its search; see
            :mod:`beamroute.solvers.bounds` for the bound every heuristic result carries).

    Returns:
        A :class:`Result` whose plan, if any, passed :func:`validate`.
    """
    if scheme not in SCHEMES:
        raise SolveError(f"solve: unknown scheme {scheme!r}; use 'ca' (MP-CA) or 'cua' (MP-CUA)")
    if objective not in OBJECTIVES:
        raise SolveError(f"solve: unknown objective {objective!r}; use one of {OBJECTIVES}")
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and time_limit > 0 and math.isfinite(time_limit)):
        raise SolveError(f"solve: time_limit must be a positive number of seconds, got {time_limit!r}")
    name = resolve_engine(solver)
    if max_route_duration is not None:
        instance = with_max_route_duration(instance, max_route_duration)
    if check:
        from ..feasibility import precheck

        causes = precheck(instance)
        if causes:
            return Result(map_status("precheck", "cause_found", False), scheme, f"{name}/precheck", message="; ".join(map(str, causes)),
                          objective_name=objective, stats={"causes": causes})
    kwargs: dict[str, Any] = dict(scheme=scheme, time_limit=time_limit, seed=seed, threads=threads, **options)
    if objective != "travel_time":
        kwargs["objective"] = objective
    result = _engine(name)(instance, **kwargs)
    return check_result(instance, result, options.get("weights", (1.0, 0.0)))


def with_max_route_duration(instance: Instance, max_route_duration: float) -> Instance:
    """``instance`` with every robot's time away capped at ``max_route_duration`` seconds: all
    robots leave at ``e_0``, so this is the depot window ``[e_0, min(l_0, e_0 + D)]``."""
    if isinstance(max_route_duration, bool) or not (isinstance(max_route_duration, (int, float))
                                                    and 0 < max_route_duration < math.inf):
        raise SolveError(f"solve: max_route_duration (--max-route-duration) must be a positive finite number of seconds, "
                         f"got {max_route_duration!r}")
    e0, l0 = (float(v) for v in instance.depot_window)
    return instance.replace(depot_window=[e0, min(l0, e0 + float(max_route_duration))])


def initial_routes(instance: Instance, initial, engine: str) -> list[list[int]]:
    """An engine's ``initial=`` option as routes of visit-node numbers; ``ValueError`` unless it
    gives one route per robot and covers every visit node exactly once."""
    routes = [list(map(int, r)) for r in initial]
    if len(routes) != instance.robots or sorted(v for r in routes for v in r) != list(range(1, instance.n + 1)):
        raise ValueError(f"{engine}: initial must give one route per robot covering every visit node once")
    return routes


def plan_objective(instance: Instance, plan, objective: str, weights: tuple[float, float] = (1.0, 0.0)) -> float:
    """The objective of a plan: ``travel_time`` (Σ T_ij, s), ``makespan`` (latest return, s) or
    ``weighted`` (``a·travel_time + b·makespan`` for ``weights=(a, b)``)."""
    if objective == "travel_time":
        return plan.travel_time(instance)
    if objective == "makespan":
        return plan.makespan()
    a, b = weights
    return float(a) * plan.travel_time(instance) + float(b) * plan.makespan()


def check_result(instance: Instance, result: Result, weights: tuple[float, float] = (1.0, 0.0)) -> Result:
    """Validate a result's plan; replace its objective by the one recomputed from the plan."""
    if result.plan is None:
        return result
    problems = validate(instance, result.plan, result.scheme)
    if problems:
        text = "; ".join(map(str, problems[:5])) + (f"; … {len(problems) - 5} more" if len(problems) > 5 else "")
        return result.with_(status=Status.ERROR, plan=None, objective=None, gap=None,
                            message=f"{result.solver} returned a plan that fails validation: {text}",
                            stats={**result.stats, "invalid_plan": result.plan})
    obj = plan_objective(instance, result.plan, result.objective_name, weights)
    if result.objective is not None and abs(obj - result.objective) > 1e-4 * max(1.0, abs(obj)):
        return result.with_(status=Status.ERROR, message=(
            f"{result.solver} reported {result.objective_name} {result.objective:.6f} but its plan gives {obj:.6f}"))
    bound = result.bound
    if bound is not None and bound > obj:
        bound = obj  # rounding: a bound can never exceed an achieved objective
    result = result.with_(objective=obj, bound=bound, gap=relative_gap(obj, bound))
    if result.status is Status.OPTIMAL and (result.gap is None or result.gap > OPTIMAL_GAP):
        result = result.with_(status=Status.FEASIBLE,
                              message=f"{result.message} (gap {result.gap} above {OPTIMAL_GAP:g}: not proven optimal)")
    return result
