"""Soft windows in the CP-SAT models: one lateness variable per soft node, its integer
cost, and what the rounding can hide in a bound (``docs/design/cpsat.md``, "Soft windows").

The objective of every kind is ``base + Σ_i late_weight_i · max(0, t_i − l_i)``
(:func:`beamroute.objective.lateness_cost`). In integer units the model minimises
``R·base_int + Σ_i c_i·L_i`` with ``L_i ≥ τ_i − close_i``, ``0 ≤ L_i ≤ hi_i − close_i`` (time
units; ``hi_i`` the node's latest start, back at the depot by ``l_0``; a soft node's window
close is not a constraint), ``close_i = ⌈l_i·TIME_SCALE⌉ + δ`` and
``c_i = round(R·k·late_weight_i)``, ``k`` the base objective's integer units per time unit
per second of cost. ``δ`` is how much later than ``TIME_SCALE·t`` a valid plan's integer image
can start a node (``E``, or the waiting rounding), so the model's lateness of that image is at
most the plan's: CP-SAT's bound stays valid with no slack but the coefficients' rounding, and
the plan found is at most ``Σ w_i·δ/TIME_SCALE`` (µs) worse than the integer model thinks —
which the gap, computed from the plan's true objective, shows.

``R`` is the smallest power of ten (≤ 1e9) that makes every ``c_i`` exact — 1 for whole
weights on ``travel_time`` and ``makespan``, where the base model keeps its numbers — or,
failing that, as large as int64 allows; ``rate_aware`` shares the rate term's ``R``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ortools.sat.python import cp_model

from ...instance import Instance
from ...objective import Objective
from .scaling import COST_SCALE, TIME_SCALE, _Data, _int_weights, _objective_scale, _up

__all__ = ["LATE_MAX_R", "add_late_term", "base_size", "late_scale", "late_size", "late_term"]

#: the largest multiplier ``R`` of the base objective (as the rate term's).
LATE_MAX_R = 10**9
#: largest magnitude the integer objective may reach with the lateness term (CP-SAT works in int64).
_MAX_OBJ = 2.0**60
#: relative error below which ``R·k·w`` counts as a whole number.
_EXACT = 1e-12


@dataclass(frozen=True)
class _LateTerm:
    """The lateness term in integer units: the soft visit nodes, where their lateness starts
    (``close``, time units), its most units (``cap``), the coefficients ``coef`` per unit, the
    multiplier ``R`` of the base objective and ``err``, the integer objective units the rounding
    can hide (subtracted from CP-SAT's bound before it becomes seconds)."""

    nodes: np.ndarray  # [m] visit nodes 1..n with late_weight > 0
    close: np.ndarray  # [m] int: ⌈l_i·TIME_SCALE⌉ + δ (_parts)
    cap: np.ndarray  # [m] int: hi_i − close_i (≥ 0)
    coef: np.ndarray  # [m] int
    R: int
    err: float


def _has_rate(objective: Objective) -> bool:
    """The model has the rate term (``model._rate_term``): ``rate_aware`` with λ > 0."""
    return objective.kind == "rate_aware" and objective.rate_weight > 0


def late_scale(objective: Objective) -> float:
    """``k``: integer units of the base objective (``R = 1``) per time unit late, per second of
    lateness cost — ``scaling._objective_scale`` (travel time: ``COST_SCALE``; makespan:
    ``TIME_SCALE``; weighted: in thousandths of the larger weight) over ``TIME_SCALE``;
    ``rate_aware`` (λ > 0)'s base is the travel's ``COST_SCALE`` (λ = 0: the weighted model's)."""
    if _has_rate(objective):
        return COST_SCALE / TIME_SCALE
    return _objective_scale(objective) / TIME_SCALE


def base_size(d: _Data, objective: Objective) -> float:
    """An upper bound on the base objective in integer units (``R = 1``): every usable arc's
    cost, the latest return, or the weighted sum of both."""
    arcs = float(np.abs(np.where(d.arc_ok, d.C, 0)).sum())
    if objective.kind == "travel_time" or _has_rate(objective):
        return arcs
    if objective.kind == "makespan":
        return float(d.L0)
    wa, wb = _int_weights(*objective.coefficients)
    return wa * arcs + wb * float(d.L0)


def _delta(d: _Data) -> int:
    """Time units by which a valid plan's integer image can start a node later than
    ``TIME_SCALE·t``: ``E`` without waiting, the rounded-up durations' ``wait_err`` with it, and
    one unit for the rounding of the window openings."""
    return int(d.E + math.ceil(d.wait_err) + 1)


def _parts(ins: Instance, d: _Data) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The soft nodes, their weights, ``close`` and ``cap`` (time units): lateness counts from
    ``⌈l_i·S⌉ + δ`` (:func:`_delta`), so a valid plan's image is never later in the model than
    the plan is in seconds — the integer lateness is a lower estimate, and the bound needs no
    slack for it."""
    assert ins.late_weight is not None
    nodes = np.flatnonzero(ins.late_weight > 0) + 1
    close = _up(ins.windows[nodes - 1, 1] * TIME_SCALE) + _delta(d)
    hi = np.where(np.isfinite(d.hi[nodes]), d.hi[nodes], close)
    cap = np.maximum(hi - close, 0.0)
    return nodes, ins.late_weight[nodes - 1].astype(float), close, cap


def late_size(ins: Instance, d: _Data, objective: Objective) -> float:
    """The most the lateness term adds, integer units at ``R = 1`` (0 without soft windows)."""
    if ins.late_weight is None:
        return 0.0
    _, w, _, cap = _parts(ins, d)
    return float(np.dot(late_scale(objective) * w, cap))


def late_term(
    ins: Instance, d: _Data, objective: Objective, R: int | None = None, base: float | None = None
) -> _LateTerm | None:
    """The integer lateness term of ``ins`` (``None`` without soft windows); ``R``: the
    multiplier the objective already has (``rate_aware``'s), else chosen here (module docstring);
    ``base``: an upper bound on the base objective's integer units (default :func:`base_size`)."""
    if ins.late_weight is None:
        return None
    nodes, w, close, cap = _parts(ins, d)
    exact = late_scale(objective) * w  # per time unit late, at R = 1
    if R is None:
        size = base_size(d, objective) if base is None else base
        room = _MAX_OBJ / (size + float(np.dot(exact, cap)) + 1.0)
        top = int(max(1, min(LATE_MAX_R, room)))
        R = top
        for r in (10**p for p in range(10)):
            if r > top:
                break
            if np.all(np.abs(r * exact - np.round(r * exact)) <= _EXACT * np.maximum(1.0, r * exact)):
                R = r
                break
    coef = np.round(R * exact).astype(np.int64)
    # a valid plan's image has L_i ≤ S·late_i and L_i ≤ cap_i: only the coefficients' rounding
    err = float(np.dot(np.abs(coef - R * exact), cap))
    return _LateTerm(nodes, close.astype(np.int64), cap.astype(np.int64), coef, int(R), err)


def add_late_term(
    m: cp_model.CpModel,
    tau: dict[int, cp_model.IntVar],
    lt: _LateTerm,
    skip: dict[int, cp_model.IntVar] | None = None,
) -> cp_model.LinearExpr:
    """One lateness variable ``L_i ∈ [0, cap_i]``, ``L_i ≥ τ_i − close_i``, per soft node, and
    their weighted sum ``Σ c_i·L_i`` (minimised, so ``L_i = max(0, τ_i − close_i)``); ``skip``:
    the drop literals of optional nodes (a dropped node is never late, ``lateness``)."""
    terms = []
    for i, close, cap, c in zip(lt.nodes.tolist(), lt.close.tolist(), lt.cap.tolist(), lt.coef.tolist()):
        if c <= 0:
            continue
        late = m.new_int_var(0, int(cap), f"late{i}")
        ct = m.add(late >= tau[i] - int(close))
        if skip and i in skip:
            ct.only_enforce_if(skip[i].Not())
        terms.append(c * late)
    return cp_model.LinearExpr.sum(terms)  # a LinearExpr also when empty (sum([]) is 0)
