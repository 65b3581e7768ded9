"""The one result shape every solver returns (SPEC §5).

``Status`` is coarse and honest; each engine maps its own termination codes onto it in
one table in its module:

* ``optimal`` — a plan whose objective equals the proven bound (gap 0 within tolerances);
* ``feasible`` — a valid plan without an optimality proof (time limit, interrupt, heuristic);
* ``infeasible`` — proven that no plan exists;
* ``time_limit_no_solution`` — stopped before any plan was found;
* ``error`` — the engine failed, or returned a plan that did not pass :func:`validate`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace
from typing import Any

from ..plan import Plan

__all__ = ["Status", "Result", "relative_gap", "OPTIMAL_GAP"]

#: A result is ``optimal`` only if its relative gap is at most this (rounding of the bound or
#: of an engine's integer scaling; 1e-6 of a 60 s objective is 60 µs).
OPTIMAL_GAP = 1e-6


class Status(str, enum.Enum):
    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    TIME_LIMIT_NO_SOLUTION = "time_limit_no_solution"
    ERROR = "error"

    def __str__(self) -> str:
        return self.value

    @property
    def has_plan(self) -> bool:
        return self in (Status.OPTIMAL, Status.FEASIBLE)


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    """``(objective − bound) / |objective|`` (0 when both are 0), ``None`` if either is missing."""
    if objective is None or bound is None or not math.isfinite(objective) or not math.isfinite(bound):
        return None
    if objective == 0:
        return 0.0 if abs(bound) < 1e-12 else math.inf
    return max(0.0, (objective - bound) / abs(objective))


@dataclass(frozen=True)
class Result:
    """What a solve returns.

    Attributes:
        status: see :class:`Status`.
        scheme: ``"ca"`` (MP-CA) or ``"cua"`` (MP-CUA).
        solver: engine name (``"milp-highs"``, …); ``solver_version`` its version.
        objective: objective of ``plan`` (total travel time in seconds unless another
            objective was asked for), ``None`` without a plan.
        bound: best proven lower bound on the objective, ``None`` if the engine has none.
        gap: relative gap ``(objective − bound)/objective``, ``None`` without both.
        runtime: solve wall time, seconds; ``build_time``: model build time, seconds.
        plan: the validated plan, or ``None``.
        message: the engine's own termination words, or why the status is what it is.
        objective_name: ``"travel_time"`` (paper), ``"makespan"`` or ``"weighted"``.
        stats: engine-specific numbers (nodes, iterations, cuts, …).
    """

    status: Status
    scheme: str
    solver: str
    solver_version: str = ""
    objective: float | None = None
    bound: float | None = None
    gap: float | None = None
    runtime: float = 0.0
    build_time: float = 0.0
    plan: Plan | None = None
    message: str = ""
    objective_name: str = "travel_time"
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def is_feasible(self) -> bool:
        return self.status.has_plan and self.plan is not None

    def cost(self) -> float:
        """The objective, or infinity when there is no plan."""
        return self.objective if self.is_feasible and self.objective is not None else math.inf

    def with_(self, **changes: Any) -> "Result":
        return replace(self, **changes)

    def __repr__(self) -> str:
        obj = "—" if self.objective is None else f"{self.objective:.4f}"
        bnd = "—" if self.bound is None else f"{self.bound:.4f}"
        if self.gap is None:
            gap = "—"
        elif self.gap < 1e-9:  # a numerically closed gap, not worth printing as 3e-12%
            gap = "0%"
        else:
            gap = f"{100 * self.gap:.3g}%"
        return (
            f"Result(status={self.status.value}, scheme={self.scheme}, solver={self.solver}, "
            f"objective={obj}, bound={bnd}, gap={gap}, runtime={self.runtime:.3f}s)"
        )

    def summary(self, instance: Any = None) -> str:
        """A few readable lines: status, objective, bound/gap, runtime, routes.

        With the instance, also the travel time, makespan and collisions of the plan.
        """
        lines = [repr(self)]
        if self.message:
            lines.append(f"  {self.message}")
        if self.plan is not None:
            lines += ["  " + s for s in self.plan.summary(instance).splitlines()]
        return "\n".join(lines)

    def plot(self, instance: Any, ax=None, **kwargs: Any):
        """The route map of the plan (:func:`beamroute.plotting.plot_plan`), titled with the
        scheme and objective; returns the Axes.

        Raises:
            ValueError: the result has no plan.
        """
        if self.plan is None:
            raise ValueError(f"Result.plot: no plan to draw (status {self.status.value})")
        from ..plotting import plot_plan  # matplotlib only when drawing

        name = {"ca": "MP-CA", "cua": "MP-CUA"}.get(self.scheme, self.scheme)
        obj = "" if self.objective is None else f": {self.objective:.3f} s"
        kwargs.setdefault("title", f"{name}{obj} ({self.solver}, {self.status.value})")
        return plot_plan(instance, self.plan, ax=ax, **kwargs)
