"""The shift rules (:mod:`beamroute.shift_rules`) in both CP-SAT models — the cut loop's one
multiple circuit (:mod:`.model`) and the mixed fleet's per-robot circuits (:mod:`.fleet`)
(``docs/design/cpsat.md``, "Shift rules").

* **Optional tasks.** An optional visit node ``i`` has a drop literal ``s_i``, a self-loop of
  its circuit, so the node's in- and out-arcs sum to its presence ``1 − s_i`` instead of 1.
  The objective gains ``c_i·s_i`` with ``c_i`` the penalty in the objective's integer units
  (:func:`penalty_scale` times the objective's multiplier ``R``) rounded *down*: the integer
  image of a plan never costs more than the plan, so CP-SAT's bound stays a bound once
  ``err`` (values snapped up to an integer, at most :data:`~.scaling.SNAP` units each) is
  taken off. Every constraint that ties a node's time to another's (collision pairs,
  resources, ``rate_aware``'s overlaps, lateness, ride limits) holds only while the node is
  present (:func:`present`). A node no robot can reach in time is dropped (the circuit has
  only its self-loop).
* **Pickup–delivery pairs.** ``s_p = s_d`` (served or dropped whole); the pickup first on its
  route by a position ``π`` per node (1 on a route's first node, one more per arc:
  ``π_p < π_d``), which needs no times, so the routing rounds keep it. One robot: in the
  multiple circuit a label per node (the number of its route's first node, carried along the
  route: ``λ_p = λ_d``); in the per-robot model the robots' service literals
  (``y_kp = y_kd``). The ride limit (rounds with times): ``τ_d − τ_p ≤ ⌊S·(max_ride + w_p)⌋
  − 2E`` — the two starts are each within ``E`` units of ``S·t``, so an integer-feasible ride
  is a real one (as the collision margin ``2E``; exact data: ``E = 0``).
* **Resources** (capacity ``c``; capacity 1 reaches the engine only as conflict pairs,
  :mod:`beamroute.solvers.shift`): ``AddCumulative`` of one interval per member, present iff
  the node is served, demand 1, of ``W_i + 2E`` units (service rounded up, plus the
  collision margin): two such intervals that do not overlap are real intervals that do not
  overlap, and by Helly's theorem on the line a moment with ``c + 1`` real services at once
  is one with ``c + 1`` model intervals at once. The validator shrinks each interval by
  ``TIME_TOL`` at both ends, so the model is at most that much stricter. As in
  :func:`.model._add_pair`, a direct successor on the same robot that the margin would
  overlap (nodes almost on top of each other, ``D_ij < W_i + 2E``) ends the interval at the
  successor's start instead (``τ_i + D_ij = τ_j`` without waiting): the two then count as
  one chain ``[τ_i, τ_j + W_j + 2E)``, still a sound image of the real services.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from ortools.sat.python import cp_model

from ...instance import Instance
from ...objective import Objective
from ..options import SolveError
from .lateness import _has_rate, base_size
from .scaling import COST_SCALE, TIME_SCALE, _Data, _down, _objective_scale

__all__ = [
    "add_drops",
    "add_pair_order",
    "add_resources",
    "add_ride_limits",
    "drop_cost",
    "penalty_scale",
    "penalty_size",
    "present",
    "rules_for",
]

#: the largest magnitude the integer objective may reach with the drop penalties (int64 with room
#: for CP-SAT's own sums, as :mod:`.lateness`'s bound)
_MAX_OBJ = 2.0**61

#: an arc of a circuit between visit nodes: ``(i, j, literal, D_ij)``, ``D_ij`` the integer
#: duration from the start of ``i`` to the start of ``j`` of the robot that drives it
Arc = tuple[int, int, cp_model.IntVar, int]


@dataclass(frozen=True)
class _Pair:
    """A pickup–delivery pair in integer units: ``ride`` the most time units from the pickup's
    start to the delivery's (``None``: no ride limit)."""

    pickup: int
    delivery: int
    ride: int | None


@dataclass(frozen=True)
class _Rules:
    """The shift rules of one instance in integer units: the optional nodes and their drop
    penalties ``coef`` (objective units, rounded down), ``err`` the objective units the
    coefficients can exceed the exact penalties by (snapping), the pickup–delivery ``pairs``,
    the ``resources`` as ``(capacity, member nodes)`` and the interval ``margin`` (``2E``)."""

    optional: tuple[int, ...]
    coef: tuple[int, ...]
    err: float
    pairs: tuple[_Pair, ...]
    resources: tuple[tuple[int, tuple[int, ...]], ...]
    margin: int


def penalty_scale(objective: Objective) -> float:
    """Integer objective units per second of drop penalty at multiplier ``R = 1``: those of the
    base objective (``rate_aware`` with λ > 0: the travel's ``COST_SCALE``)."""
    return COST_SCALE if _has_rate(objective) else _objective_scale(objective)


def penalty_size(ins: Instance, objective: Objective) -> float:
    """The most the drop penalties add to the integer objective at ``R = 1`` (0 without optional
    tasks): what the multiplier of ``rate_aware`` and soft windows must leave room for."""
    if ins.penalty is None:
        return 0.0
    pen = ins.penalty[np.isfinite(ins.penalty)]
    return float(pen.sum()) * penalty_scale(objective)


def rules_for(ins: Instance, d: _Data, objective: Objective, R: int = 1, base: float | None = None) -> _Rules | None:
    """The shift rules of ``ins`` for a model on ``d`` minimising ``objective`` with multiplier
    ``R`` (:func:`.model.multiplier`); ``base``: a bound on the base objective's integer units at
    ``R = 1`` (default :func:`~.lateness.base_size`). ``None`` when ``ins`` has none (the model is
    then the one without them, unchanged).

    Raises:
        SolveError: the penalties do not fit CP-SAT's integer objective for this objective.
    """
    if not ins.has_shift_rules:
        return None
    optional = np.flatnonzero(ins.optional[1:]) + 1
    coef = np.zeros(0)
    err = 0.0
    if len(optional):
        assert ins.penalty is not None
        exact = ins.penalty[optional - 1] * (penalty_scale(objective) * R)
        coef = _down(exact)
        err = float(np.maximum(coef - exact, 0.0).sum())
        size = R * (base_size(d, objective) if base is None else base) + float(coef.sum())
        if not size <= _MAX_OBJ:
            raise SolveError(
                f"cpsat: the drop penalties (up to {float(ins.penalty[optional - 1].max()):g} s) do not fit the "
                f"integer objective of {objective} ({size:.3g} units > {_MAX_OBJ:.3g}); use smaller penalty_s, "
                "the travel_time objective, or the heuristic"
            )
    margin = 2 * int(d.E)
    w = ins.all_service
    pairs = tuple(
        _Pair(
            pd.pickup, pd.delivery, None if pd.max_ride_s is None else _ride(pd.max_ride_s, float(w[pd.pickup]), margin)
        )
        for pd in ins.pickup_delivery
    )
    resources = tuple((res.capacity, res.nodes) for res in ins.resources)
    return _Rules(tuple(int(v) for v in optional), tuple(int(c) for c in coef), err, pairs, resources, margin)


def _ride(max_ride_s: float, service_s: float, margin: int) -> int:
    """The most time units from a pickup's start to its delivery's: ``max_ride_s`` plus the
    pickup's service ``service_s`` (seconds) rounded down, less the two starts' error ``margin``."""
    return int(_down(np.array(TIME_SCALE * (max_ride_s + service_s)))) - margin


def add_drops(m: cp_model.CpModel, optional: Sequence[int]) -> dict[int, cp_model.IntVar]:
    """One drop literal ``s_i`` per optional node (true: not served)."""
    return {i: m.new_bool_var(f"drop{i}") for i in optional}


def present(skip: Mapping[int, cp_model.IntVar], *nodes: int) -> list[cp_model.BoolVarT]:
    """The literals "served" of those of ``nodes`` that are optional (``skip``: drop literals):
    what a constraint on their times is enforced by (``[]``: all mandatory, always enforced)."""
    return [skip[v].Not() for v in nodes if v in skip]


def _when(ct: cp_model.Constraint, lits: list[cp_model.BoolVarT]) -> None:
    """``ct`` enforced by ``lits`` (always, if there are none)."""
    if lits:
        ct.only_enforce_if(lits)


def drop_cost(skip: Mapping[int, cp_model.IntVar], rules: _Rules) -> cp_model.LinearExpr:
    """``Σ c_i·s_i``: the integer penalties of the dropped nodes."""
    return cp_model.LinearExpr.sum([c * skip[i] for i, c in zip(rules.optional, rules.coef) if c > 0])


def add_pair_order(
    m: cp_model.CpModel,
    n: int,
    arcs: Sequence[tuple[int, int, cp_model.IntVar]],
    skip: Mapping[int, cp_model.IntVar],
    rules: _Rules,
    labels: bool,
) -> None:
    """Each pickup–delivery pair served or dropped whole, the pickup first on its route (node
    positions over ``arcs``, ``(i, j, literal)`` with 0 the depot) and, with ``labels`` (one
    multiple circuit), on the delivery's route (the route's first node carried along it)."""
    if not rules.pairs:
        return
    pos = {i: m.new_int_var(1, n, f"pos{i}") for i in range(1, n + 1)}
    lab = {i: m.new_int_var(1, n, f"route{i}") for i in range(1, n + 1)} if labels else {}
    for i, j, b in arcs:
        if j == 0 or i == j:
            continue
        m.add(pos[j] == (1 if i == 0 else pos[i] + 1)).only_enforce_if(b)
        if labels:
            m.add(lab[j] == (j if i == 0 else lab[i])).only_enforce_if(b)
    for pr in rules.pairs:
        p, q = pr.pickup, pr.delivery
        if p in skip or q in skip:
            m.add(skip[p] == skip[q])
        on = present(skip, p, q)
        _when(m.add(pos[p] + 1 <= pos[q]), on)
        if labels:
            _when(m.add(lab[p] == lab[q]), on)


def add_ride_limits(
    m: cp_model.CpModel, tau: Mapping[int, cp_model.IntVar], skip: Mapping[int, cp_model.IntVar], rules: _Rules
) -> None:
    """``τ_d − τ_p ≤ ride`` for every pair with a ride limit, while the pair is served."""
    for pr in rules.pairs:
        if pr.ride is not None:
            _when(m.add(tau[pr.delivery] - tau[pr.pickup] <= pr.ride), present(skip, pr.pickup, pr.delivery))


def add_resources(
    m: cp_model.CpModel,
    d: _Data,
    tau: Mapping[int, cp_model.IntVar],
    skip: Mapping[int, cp_model.IntVar],
    rules: _Rules,
    arcs: Sequence[Arc],
) -> None:
    """One ``AddCumulative`` per resource over its members' intervals (module docstring); ``d``:
    the start bounds ``lo``/``hi`` (a node with ``lo > hi`` is never served) and the service
    ``W``; ``arcs``: the arcs between visit nodes, for the direct successors within the margin."""
    for r, (cap, nodes) in enumerate(rules.resources):
        members = set(nodes)
        intervals = []
        for i in nodes:
            if not d.lo[i] <= d.hi[i]:
                continue  # dropped: no robot reaches it in time
            full = int(d.W[i]) + rules.margin
            close = [(b, full - dij) for a, j, b, dij in arcs if a == i and j in members and dij < full]
            span = (int(d.lo[i]), int(d.hi[i]) + full)
            intervals.append(_interval(m, tau[i], full, close, present(skip, i), span, f"r{r}_{i}"))
        if len(intervals) > cap:
            m.add_cumulative(intervals, [1] * len(intervals), cap)


def _interval(
    m: cp_model.CpModel,
    start: cp_model.IntVar,
    full: int,
    close: list[tuple[cp_model.IntVar, int]],
    on: list[cp_model.BoolVarT],
    span: tuple[int, int],
    name: str,
) -> cp_model.IntervalVar:
    """A member's interval from ``start``: ``full`` units, or ``full − shrink`` when the arc
    literal of a close successor ``(literal, shrink)`` is taken; optional by ``on``; ``span``:
    the earliest start and the latest end (time units)."""
    if not close:
        if on:
            return m.new_optional_fixed_size_interval_var(start, full, on[0], name)
        return m.new_fixed_size_interval_var(start, full, name)
    size = m.new_int_var(max(0, full - max(s for _, s in close)), full, f"{name}_size")
    m.add(size == full - cp_model.LinearExpr.sum([s * b for b, s in close]))
    end = m.new_int_var(span[0], span[1], f"{name}_end")
    if on:
        return m.new_optional_interval_var(start, size, end, on[0], name)
    return m.new_interval_var(start, size, end, name)
