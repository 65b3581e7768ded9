"""The CP-SAT model of one round: arc literals on one multiple circuit, optional integer
start times, the objective, and the cuts the loop adds (collision pairs, horizon set cuts),
plus the hint of a known plan (``docs/design/cpsat.md``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ortools.sat.python import cp_model

from ...objective import Objective
from ...plan import Plan
from .scaling import _Data, _int_weights


@dataclass
class _Model:
    """One round's CP-SAT model: its arc literals ``x[i, j]``, start times ``tau`` (``None`` in a
    routing round), makespan variable ``cmax`` (``None`` unless the objective has one) and the
    collision pairs already in it."""

    model: object
    x: dict  # (i, j) → literal
    tau: list | None
    cmax: object | None
    pairs_in: set = field(default_factory=set)


def _build(d: _Data, with_time: bool, objective: Objective) -> _Model:
    """The model of a round: a routing round (``with_time=False``: arcs only, for ``travel_time``)
    or a round with integer start times (windows, return, no-wait or waiting), minimising
    ``objective`` in integer units (``docs/design/cpsat.md``)."""
    m = cp_model.CpModel()
    n = d.n
    # variables: one literal per possible arc (0 = depot)
    x = {}
    arcs = []
    for i in range(n + 1):
        for j in range(n + 1):
            if d.arc_ok[i, j]:
                b = m.NewBoolVar(f"x{i}_{j}")
                x[i, j] = b
                arcs.append((i, j, b))
    # p1–p4: every node on one depot circuit; exactly K robots leave
    m.AddMultipleCircuit(arcs)
    m.Add(sum(x[0, j] for j in range(1, n + 1) if (0, j) in x) == d.K)
    tau, cmax = None, None
    if with_time:
        tau = [None] + [m.NewIntVar(int(d.lo[i]), int(d.hi[i]), f"t{i}") for i in range(1, n + 1)]
        for (i, j), b in x.items():
            dij = int(d.D[i, j])
            if j == 0:  # tw3: back at the depot by l0 (tightened)
                m.Add(tau[i] + dij <= d.L0).OnlyEnforceIf(b)
            elif i == 0:  # tw1 / tw_arriv1
                if d.wait:
                    m.Add(tau[j] >= dij).OnlyEnforceIf(b)
                else:
                    m.Add(tau[j] == dij).OnlyEnforceIf(b)
            else:  # tw2 / tw_arriv2
                if d.wait:
                    m.Add(tau[j] >= tau[i] + dij).OnlyEnforceIf(b)
                else:
                    m.Add(tau[j] == tau[i] + dij).OnlyEnforceIf(b)
    # objective
    travel_w, mk_w = objective.coefficients
    if mk_w > 0:
        if not with_time:
            raise AssertionError("makespan needs time variables")
        cmax = m.NewIntVar(0, int(d.L0), "makespan")
        for (i, j), b in x.items():
            if j == 0:
                m.Add(cmax >= tau[i] + int(d.D[i, 0])).OnlyEnforceIf(b)
    if objective.kind == "travel_time":
        m.Minimize(sum(int(d.C[i, j]) * b for (i, j), b in x.items()))
    elif objective.kind == "makespan":
        m.Minimize(cmax)
    else:
        # weighted: a·travel + b·makespan in units of 1/COST_SCALE s; weights kept to 1e-3
        # of the larger weight by scaling both to integers (COST_SCALE == TIME_SCALE).
        wa, wb = _int_weights(travel_w, mk_w)
        obj = sum(wa * int(d.C[i, j]) * b for (i, j), b in x.items())
        if mk_w > 0:
            obj = obj + wb * cmax
        m.Minimize(obj)
    return _Model(m, x, tau, cmax, set())


def _add_pair(mm: _Model, d: _Data, i: int, j: int) -> None:
    """col2–col3 for pair (i, j): either i ends before j starts or j before i (no big-M)."""
    if (i, j) in mm.pairs_in:
        return
    mm.pairs_in.add((i, j))
    m, tau = mm.model, mm.tau
    z = m.NewBoolVar(f"z{i}_{j}")
    margin = 2 * d.E
    first = [z]
    second = [z.Not()]
    # a direct successor never overlaps (exact no-wait times); only if the rounded duration is
    # within the margin (nodes almost on top of each other) must the margin not forbid the arc
    if margin and (i, j) in mm.x and d.D[i, j] - d.W[i] < margin:
        first.append(mm.x[i, j].Not())
    if margin and (j, i) in mm.x and d.D[j, i] - d.W[j] < margin:
        second.append(mm.x[j, i].Not())
    m.Add(tau[i] + int(d.W[i]) + margin <= tau[j]).OnlyEnforceIf(first)
    m.Add(tau[j] + int(d.W[j]) + margin <= tau[i]).OnlyEnforceIf(second)


def _add_set_cut(mm: _Model, S: frozenset) -> None:
    """``x(δ⁺(S)) ≥ 2``: the nodes of ``S`` are not one contiguous stretch of one route."""
    mm.model.Add(sum(b for (i, j), b in mm.x.items() if i in S and j not in S) >= 2)


def _hint(mm: _Model, plan: Plan) -> None:
    """Hint the arcs of ``plan`` (times follow from them)."""
    m = mm.model
    m.ClearHints()
    used = set()
    for r in plan.routes:
        seq = [0, *r, 0]
        used.update(zip(seq[:-1], seq[1:]))
    for key, b in mm.x.items():
        m.AddHint(b, key in used)
