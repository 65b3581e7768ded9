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
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from ..objective import Objective
from ..plan import Plan

__all__ = [
    "Status",
    "Termination",
    "Result",
    "LowerBound",
    "EngineStats",
    "relative_gap",
    "OPTIMAL_GAP",
    "STATUS_TABLE",
    "engine_statuses",
    "map_status",
]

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


class Termination(str, enum.Enum):
    """Why an engine stopped (beside :class:`Status`, which says what it has)."""

    OPTIMAL = "optimal"  #: the search space is exhausted / the bound meets the plan
    INFEASIBLE = "infeasible"  #: proven that no plan exists
    TIME_LIMIT = "time_limit"  #: the wall-clock limit was reached
    ITERATION_LIMIT = "iteration_limit"  #: an iteration / round limit was reached
    INTERRUPTED = "interrupted"  #: Ctrl-C (the best plan so far is kept)
    NO_IMPROVEMENT = "no_improvement"  #: a no-improvement stopping criterion fired
    ERROR = "error"  #: the engine failed or its plan did not validate

    def __str__(self) -> str:
        return self.value


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    """``(objective − bound) / |objective|`` (0 when both are 0), ``None`` if either is missing."""
    if objective is None or bound is None or not math.isfinite(objective) or not math.isfinite(bound):
        return None
    if objective == 0:
        return 0.0 if abs(bound) < 1e-12 else math.inf
    return max(0.0, (objective - bound) / abs(objective))


_O, _F, _I, _T, _E = (Status.OPTIMAL, Status.FEASIBLE, Status.INFEASIBLE, Status.TIME_LIMIT_NO_SOLUTION, Status.ERROR)

#: Every engine's own termination code → (our status when it has a plan, when it has none).
#: The one place where an engine's words become ours; each engine reads its rows from here and
#: a test covers every code each engine can return. Notes:
#:
#: * HiGHS ``kOptimal`` only means "within its gap tolerances"; the MILP engine runs with
#:   ``mip_rel_gap = 0`` and still downgrades to ``feasible`` if the gap exceeds
#:   :data:`OPTIMAL_GAP` (so does :func:`beamroute.solvers.check_result`, for every engine).
#: * CP-SAT ``UNKNOWN`` is a stopped search (time limit, Ctrl-C); CP-SAT's ``OPTIMAL`` is
#:   for one round of the cut loop and is downgraded unless the plan is valid for the full
#:   problem (see :mod:`beamroute.solvers.cpsat`).
#: * The heuristic proves optimality only when the lower bound it reports meets its plan
#:   (gap ≤ :data:`OPTIMAL_GAP`, code ``closed_gap``); otherwise ``feasible`` at best.
STATUS_TABLE: dict[tuple[str, str], tuple[Status, Status]] = {
    ("highs", "kOptimal"): (_O, _E),
    ("highs", "kInfeasible"): (_E, _I),
    ("highs", "kTimeLimit"): (_F, _T),
    ("highs", "kInterrupt"): (_F, _T),
    ("highs", "kHighsInterrupt"): (_F, _T),
    ("highs", "kIterationLimit"): (_F, _T),
    ("highs", "kSolutionLimit"): (_F, _T),
    ("highs", "kObjectiveBound"): (_F, _T),
    ("highs", "kObjectiveTarget"): (_F, _T),
    ("highs", "kMemoryLimit"): (_F, _E),
    ("highs", "kUnboundedOrInfeasible"): (_E, _I),
    ("highs", "kUnbounded"): (_E, _E),
    ("highs", "kNotset"): (_E, _E),
    ("highs", "kLoadError"): (_E, _E),
    ("highs", "kModelError"): (_E, _E),
    ("highs", "kPresolveError"): (_E, _E),
    ("highs", "kSolveError"): (_E, _E),
    ("highs", "kPostsolveError"): (_E, _E),
    ("highs", "kModelEmpty"): (_E, _E),
    ("highs", "kUnknown"): (_F, _E),
    ("cpsat", "OPTIMAL"): (_O, _E),
    ("cpsat", "FEASIBLE"): (_F, _E),
    ("cpsat", "INFEASIBLE"): (_E, _I),
    ("cpsat", "MODEL_INVALID"): (_E, _E),
    ("cpsat", "UNKNOWN"): (_F, _T),
    ("heuristic", "done"): (_F, _T),
    ("heuristic", "interrupted"): (_F, _T),
    ("heuristic", "closed_gap"): (_O, _E),
    ("heuristic", "invalid_plan"): (_E, _E),
    ("brute", "enumerated"): (_O, _I),
    ("brute", "time_limit"): (_F, _T),  # also after a Ctrl-C (termination interrupted)
    ("precheck", "cause_found"): (_E, _I),
}


def engine_statuses(engine: str) -> dict[str, tuple[Status, Status]]:
    """The rows of :data:`STATUS_TABLE` for one engine: ``{code: (with plan, without)}``."""
    return {code: v for (e, code), v in STATUS_TABLE.items() if e == engine}


def map_status(engine: str, code: str, has_plan: bool) -> Status:
    """Our status for an engine's termination code (unknown codes are ``error``)."""
    with_plan, without = STATUS_TABLE.get((engine, code), (_E, _E))
    return with_plan if has_plan else without


@dataclass(frozen=True)
class LowerBound:
    """A proven lower bound on an objective — the one type every bound function returns.

    Attributes:
        bound: the bound, in the objective's unit (seconds); ``inf`` when no plan exists.
        proven: the relaxation behind it was solved to optimality (else a solver's best bound,
            still valid but maybe weaker).
        kind: what produced it: ``assignment``, ``makespan``, ``cpsat``, … (``none``: no bound).
        seconds: wall time spent computing it.
        routes: a relaxation's solution (visit-node routes, may violate times), or ``None``.
    """

    bound: float
    proven: bool = True
    kind: str = ""
    seconds: float = 0.0
    routes: list[list[int]] | None = None


@dataclass
class EngineStats:
    """Base of the typed per-engine statistics a :class:`Result` carries (each engine defines
    its own subclass: iterations, rounds, cuts, …). ``as_dict()`` is their JSON form."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class Result:
    """What a solve returns.

    Attributes:
        status: see :class:`Status`; ``termination`` why the engine stopped (:class:`Termination`).
        scheme: ``"ca"`` (MP-CA) or ``"cua"`` (MP-CUA).
        solver: engine name (``"milp-highs"``, …); ``solver_version`` its version.
        objective: objective of ``plan`` (total travel time in seconds unless another
            objective was asked for), ``None`` without a plan.
        bound: best proven lower bound on the objective, ``None`` if the engine has none.
        gap: relative gap ``(objective − bound)/objective``, ``None`` without both.
        runtime: solve wall time, seconds; ``build_time``: model build time, seconds.
        plan: the validated plan, or ``None``.
        message: the engine's own termination words, or why the status is what it is.
        objective_spec: the :class:`~beamroute.objective.Objective` solved for.
        stats: the engine's typed statistics (an :class:`EngineStats` subclass), or ``None``.
        rejected_plan: a plan the engine returned that failed validation (status ``error``).
    """

    status: Status
    termination: Termination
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
    objective_spec: Objective = field(default_factory=Objective)
    stats: EngineStats | None = None
    rejected_plan: Plan | None = None

    @property
    def objective_name(self) -> str:
        """The objective kind: ``travel_time`` (paper), ``makespan`` or ``weighted``."""
        return self.objective_spec.kind

    @property
    def is_feasible(self) -> bool:
        return self.status.has_plan and self.plan is not None

    def cost(self) -> float:
        """The objective, or infinity when there is no plan."""
        return self.objective if self.is_feasible and self.objective is not None else math.inf

    def with_(self, **changes: Any) -> Result:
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
