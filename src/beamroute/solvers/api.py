"""One entry point for every engine: :func:`solve`.

``solve`` checks the request against the engine's declared capabilities, applies the common
options (the route-duration cap, windows closed at the reachable horizon —
:func:`~beamroute.solvers.bounds.clamp_windows` —, the precheck), runs the engine and hands its plan to the
independent :func:`~beamroute.plan.validate` before returning it; a plan that fails is never
reported as a solution (status ``error``, the violations in ``message``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from ..feasibility import precheck
from ..instance import Instance
from ..plan import validate
from .bounds import clamp_windows
from .options import EngineParams, SolveError, SolveOptions
from .registry import ENGINES, check_request, engine, params_for, resolve_engine
from .result import OPTIMAL_GAP, Result, Status, Termination, map_status, relative_gap

__all__ = ["solve", "with_max_route_duration", "check_result"]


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
        solver: an engine of :data:`~beamroute.solvers.registry.ENGINES` or ``"auto"`` (the
            fastest exact engine).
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
            capabilities do not cover (e.g. ``brute`` on more than 7 nodes).
    """
    name = resolve_engine(solver)
    _no_knobs_as_options(name, fields)
    opts = SolveOptions.build(options, **fields)
    check_request(name, instance, scheme, opts)
    knobs = params_for(name, params)
    if opts.max_route_duration is not None:
        instance = with_max_route_duration(instance, opts.max_route_duration)
    instance = clamp_windows(instance)  # windows beyond any plan's reach: the same optimum, smaller numbers
    if opts.check:
        causes = precheck(instance)
        if causes:
            return Result(status=map_status("precheck", "cause_found", False), termination=Termination.INFEASIBLE,
                          scheme=scheme, solver=f"{name}/precheck", message="; ".join(map(str, causes)),
                          objective_spec=opts.objective)
    result = engine(name).load()(instance, scheme, opts, knobs)
    return check_result(instance, result)


def _no_knobs_as_options(name: str, fields: Mapping[str, Any]) -> None:
    """An engine knob passed as a solve option (``iterations=…``) is a :class:`SolveError`
    that says where it belongs (``params=``)."""
    common = {f.name for f in dataclasses.fields(SolveOptions)} | {"weights"}
    for key in fields:
        if key in common:
            continue
        owners = [e.name for e in ENGINES.values() if key in {f.name for f in dataclasses.fields(e.params)}]
        if owners:
            where = "" if name in owners else f" (solver {name!r} has no such knob)"
            raise SolveError(f"solve: {key!r} is a knob of the {' / '.join(owners)} engine, not a solve option: "
                             f"pass params={{{key!r}: …}}{where}")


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
        return result.with_(status=Status.ERROR, termination=Termination.ERROR, plan=None, objective=None, gap=None,
                            message=f"{result.solver} returned a plan that fails validation: {text}",
                            rejected_plan=result.plan)
    obj = result.objective_spec.value(instance, result.plan)
    if result.objective is not None and abs(obj - result.objective) > 1e-4 * max(1.0, abs(obj)):
        return result.with_(status=Status.ERROR, termination=Termination.ERROR, message=(
            f"{result.solver} reported {result.objective_name} {result.objective:.6f} but its plan gives {obj:.6f}"))
    bound = result.bound
    if bound is not None and bound > obj:
        bound = obj  # rounding: a bound can never exceed an achieved objective
    result = result.with_(objective=obj, bound=bound, gap=relative_gap(obj, bound))
    if result.status is Status.OPTIMAL and (result.gap is None or result.gap > OPTIMAL_GAP):
        result = result.with_(status=Status.FEASIBLE,
                              message=f"{result.message} (gap {result.gap} above {OPTIMAL_GAP:g}: not proven optimal)")
    return result
