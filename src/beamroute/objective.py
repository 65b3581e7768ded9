"""What a plan is judged by: one :class:`Objective` (kind and weights) and its value.

* ``travel_time`` — the paper's objective (eq. 1 of MP-CUA / MP-CA): ``Σ T_ij x_ij`` over the
  used arcs, seconds, service excluded;
* ``makespan`` — the latest return to the depot, seconds;
* ``weighted`` — ``a·travel_time + b·makespan`` for ``weights = (a, b)``, both ≥ 0, not both 0.

Soft windows (issue 16, ``Instance.late_weight``): every kind plus ``Σ_i late_weight_i ·
max(0, t_i − l_i)`` (:func:`lateness_cost`); without them nothing changes.

Every engine reads its cost coefficients from :attr:`Objective.coefficients` and every reported
objective is :meth:`Objective.value` of the returned plan (:func:`beamroute.solvers.solve`
recomputes it), so there is one definition of each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # typing only: plan imports nothing from here
    from .instance import Instance
    from .plan import Plan

__all__ = ["Objective", "OBJECTIVES", "ObjectiveError", "lateness", "lateness_cost"]

#: The objective kinds, in the order the CLI lists them.
OBJECTIVES: tuple[str, ...] = ("travel_time", "makespan", "weighted")


class ObjectiveError(ValueError):
    """An unknown objective kind or invalid weights."""


@dataclass(frozen=True)
class Objective:
    """An objective kind with its weights.

    Attributes:
        kind: ``travel_time``, ``makespan`` or ``weighted``.
        weights: ``(a, b)`` of ``a·travel_time + b·makespan``; only read for ``weighted``
            (the other kinds keep the default ``(1.0, 0.0)``).
    """

    kind: str = "travel_time"
    weights: tuple[float, float] = (1.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in OBJECTIVES:
            raise ObjectiveError(f"unknown objective {self.kind!r}; use one of {', '.join(OBJECTIVES)}")
        try:
            a, b = (float(v) for v in self.weights)
        except (TypeError, ValueError):
            raise ObjectiveError(f"objective weights must be two numbers (a, b), got {self.weights!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)) or min(a, b) < 0 or a + b <= 0:
            raise ObjectiveError(f"objective weights need finite a, b >= 0, not both 0, got {self.weights!r}")
        object.__setattr__(self, "weights", (a, b))

    @property
    def coefficients(self) -> tuple[float, float]:
        """``(a, b)`` such that the objective is ``a·travel_time + b·makespan``."""
        if self.kind == "travel_time":
            return (1.0, 0.0)
        if self.kind == "makespan":
            return (0.0, 1.0)
        return self.weights

    def combine(self, travel_time: float, makespan: float) -> float:
        """The objective of a plan with this travel time and makespan (seconds)."""
        if self.kind == "travel_time":
            return travel_time
        if self.kind == "makespan":
            return makespan
        a, b = self.weights
        return a * travel_time + b * makespan

    def value(self, instance: Instance, plan: Plan) -> float:
        """The objective of ``plan`` on ``instance``, seconds (or weighted seconds); with soft
        windows plus their lateness cost :func:`lateness_cost`."""
        if self.kind == "travel_time":
            base = plan.travel_time(instance)
        elif self.kind == "makespan":
            base = plan.makespan()
        else:
            base = self.combine(plan.travel_time(instance), plan.makespan())
        return base if instance.late_weight is None else base + lateness_cost(instance, plan)

    def __str__(self) -> str:
        if self.kind == "weighted":
            return f"weighted({self.weights[0]:g}·travel_time + {self.weights[1]:g}·makespan)"
        return self.kind


def lateness(instance: Instance, plan: Plan) -> np.ndarray:
    """``[n]`` seconds: how late each visit node's service starts after its window closes
    (``max(0, t_i − l_i)``; 0 for unserved nodes), soft and hard windows alike."""
    t = plan.service_start(instance.n)[1:]
    with np.errstate(invalid="ignore"):
        late = np.where(np.isnan(t), 0.0, np.maximum(t - instance.windows[:, 1], 0.0))
    return late


def lateness_cost(instance: Instance, plan: Plan) -> float:
    """Soft windows (issue 16): ``Σ_i late_weight_i · max(0, t_i − l_i)`` (0 without soft
    windows); added to every objective kind by :meth:`Objective.value`."""
    if instance.late_weight is None:
        return 0.0
    return float(np.dot(instance.late_weight, lateness(instance, plan)))
