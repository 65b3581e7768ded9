"""A tiny exact engine for tests of the layers above the engines (CLI, experiments, explain).

It enumerates plans depth-first (routes in the order of their first nodes; a partial route
whose window breaks is cut) and keeps the best
one that :func:`beamroute.validate` accepts — exact, and fast up to about 8 visit nodes. It
follows the engine contract of ``docs/design/architecture.md``:
``(instance, scheme, options, params) -> Result``, knobs in :class:`FakeParams` (two of them
offered on the command line, as an engine declares them).

``register(monkeypatch)`` adds it to the registry as ``"fake"`` (also the first ``auto``
choice); every call is recorded in :data:`CALLS`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar

from beamroute.instance import Instance
from beamroute.plan import TIME_TOL, Plan
from beamroute.solvers import registry
from beamroute.solvers.options import EngineParams, SolveError, SolveOptions
from beamroute.solvers.registry import Capabilities, Engine
from beamroute.solvers.result import Result, Status, Termination
from beamroute.verify.plan_checks import validate

__all__ = ["FakeParams", "solve_fake", "register", "CALLS", "MAX_NODES"]

MAX_NODES = 9
#: (instance, scheme, options, params) of every call
CALLS: list[tuple[Instance, str, SolveOptions, FakeParams]] = []


@dataclass(frozen=True, kw_only=True)
class FakeParams(EngineParams):
    """Knobs of the fake engine: ``iterations`` and ``bound_time`` are declared like the
    heuristic's (the same flags), ``depth_first`` only in a params file."""

    engine: ClassVar[str] = "fake"
    iterations: int | None = field(
        default=None, metadata={"cli": "--iterations", "metavar": "N", "help": "ignored: the fake engine enumerates"}
    )
    bound_time: float = field(default=0.0, metadata={"cli": "--bound-time", "metavar": "SECONDS", "help": "ignored"})
    depth_first: bool = True

    def check(self) -> None:
        if self.iterations is not None and self.iterations < 0:
            raise SolveError(f"fake: iterations must be a whole number >= 0, got {self.iterations!r}")


def _search(instance: Instance, scheme: str, options: SolveOptions) -> Plan | None:
    T, w, win = instance.travel, instance.all_service, instance.all_windows
    e0, l0 = (float(v) for v in instance.depot_window)
    n, K, end = instance.n, instance.robots, instance.end
    best: list[Any] = [math.inf, None]
    wait = instance.allow_wait

    def leaf(routes: list[list[int]]) -> None:
        plan = Plan.from_routes(instance, routes)
        if validate(instance, plan, scheme):
            return
        value = options.objective.value(instance, plan)
        if value < best[0] - 1e-12:
            best[0], best[1] = value, plan

    def open_route(routes: list[list[int]], left: set[int], after: int, cost: float) -> None:
        """Start the next route at a node above the previous route's first (fixes route order)."""
        for v in sorted(u for u in left if u > after):
            start = max(e0 + T[0, v], win[v, 0]) if wait else e0 + T[0, v]
            if start <= win[v, 1] + TIME_TOL and (wait or start >= win[v, 0] - TIME_TOL):
                grow(routes + [[v]], left - {v}, v, start, cost + T[0, v])

    def grow(routes: list[list[int]], left: set[int], prev: int, t: float, cost: float) -> None:
        if options.objective.kind == "travel_time" and cost >= best[0] - 1e-12:
            return
        if t + w[prev] + T[prev, end] <= l0 + TIME_TOL:  # close this route here
            if not left:
                leaf(routes)
            elif len(routes) < K and len(left) >= K - len(routes):
                open_route(routes, left, routes[-1][0], cost + T[prev, end])
        if len(left) < K - len(routes):
            return
        for v in sorted(left):
            arrive = t + w[prev] + T[prev, v]
            start = max(arrive, win[v, 0]) if wait else arrive
            if start > win[v, 1] + TIME_TOL or (not wait and start < win[v, 0] - TIME_TOL):
                continue
            grow(routes[:-1] + [routes[-1] + [v]], left - {v}, v, start, cost + T[prev, v])

    open_route([], set(range(1, n + 1)), 0, 0.0)
    return best[1]


def solve_fake(instance: Instance, scheme: str, options: SolveOptions, params: FakeParams) -> Result:
    """The engine entry: the optimum, or ``infeasible`` when no plan exists."""
    CALLS.append((instance, scheme, options, params))
    t0 = time.perf_counter()
    plan = _search(instance, scheme, options)
    if plan is None:
        return Result(
            status=Status.INFEASIBLE,
            termination=Termination.INFEASIBLE,
            scheme=scheme,
            solver="fake",
            solver_version="1",
            runtime=time.perf_counter() - t0,
            objective_spec=options.objective,
            message="enumerated: no plan",
        )
    value = options.objective.value(instance, plan)
    return Result(
        status=Status.OPTIMAL,
        termination=Termination.OPTIMAL,
        scheme=scheme,
        solver="fake",
        solver_version="1",
        objective=value,
        bound=value,
        gap=0.0,
        runtime=time.perf_counter() - t0,
        plan=plan,
        objective_spec=options.objective,
        message="enumerated",
    )


ENGINE = Engine(
    "fake", "exact enumeration for tests", Capabilities(max_nodes=MAX_NODES), FakeParams, f"{__name__}:solve_fake"
)


def register(monkeypatch) -> Engine:
    """Add the fake engine to the registry (and make it ``auto``'s first choice) for one test."""
    monkeypatch.setitem(registry.ENGINES, "fake", ENGINE)
    monkeypatch.setattr(registry, "AUTO_ORDER", ("fake", *registry.AUTO_ORDER))
    CALLS.clear()
    return ENGINE
