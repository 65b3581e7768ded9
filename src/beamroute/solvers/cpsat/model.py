"""The CP-SAT model of one round: arc literals on one multiple circuit, optional integer
start times, the objective, the shift rules (:mod:`.rules`: drop literals, pickup–delivery
pairs, resources) and the cuts the loop adds (collision pairs, horizon set cuts), plus the
hint of a known plan (``docs/design/cpsat.md``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from ortools.sat.python import cp_model

from ...instance import Instance
from ...objective import Objective, rate_pairs
from ...plan import Plan
from .lateness import _LateTerm, add_late_term, base_size, late_size, late_term
from .rules import _Rules, add_drops, add_pair_order, add_resources, add_ride_limits, drop_cost, present
from .scaling import COST_SCALE, TIME_SCALE, _bound_true, _Data, _int_weights


@dataclass
class _Model:
    """One round's CP-SAT model: its arc literals ``x[i, j]``, start times ``tau`` (one per visit
    node ``1..n``; ``None`` in a routing round), makespan variable ``cmax`` (``None`` unless the
    objective has one), the collision pairs already in it and the drop literals of the optional
    nodes (:mod:`.rules`; empty without optional tasks)."""

    model: cp_model.CpModel
    x: dict[tuple[int, int], cp_model.IntVar]  # (i, j) → literal
    tau: dict[int, cp_model.IntVar] | None
    cmax: cp_model.IntVar | None
    pairs_in: set[tuple[int, int]] = field(default_factory=set)
    skip: dict[int, cp_model.IntVar] = field(default_factory=dict)  # i → "node i is dropped"


@dataclass(frozen=True)
class _RateTerm:
    """``rate_aware`` in integer units: the weighted pairs that can overlap, their integer
    coefficients per unit of overlap (``round(R·λ·w_p)``), the scale ``R`` of the whole objective
    (``R·C`` per arc), and the slack (true seconds) the rounding can hide in a bound."""

    pairs: np.ndarray  # [P, 2]
    coef: np.ndarray  # [P] int
    R: int
    slack: float


#: largest magnitude the integer rate_aware objective may reach (CP-SAT works in int64).
_RATE_MAX_OBJ = 2.0**60


def _rate_term(
    ins: Instance, d: _Data, objective: Objective, extra: float = 0.0, travel: float | None = None
) -> _RateTerm | None:
    """The integer rate term of ``objective`` (``None`` unless ``rate_aware`` with λ > 0): the
    weighted pairs whose possible service intervals meet, and an objective scale ``R`` as large
    as int64 allows (at most 1e9), so the rounded coefficients keep ~9 digits; ``extra``: the
    integer units per unit of ``R`` other terms add (soft windows' lateness, :mod:`.lateness`);
    ``travel``: a bound on the integer travel (default: every usable arc of ``d``; a mixed fleet's
    robots each have their own)."""
    if objective.kind != "rate_aware" or objective.rate_weight <= 0:
        return None
    rp = rate_pairs(ins, objective.interference, objective.radio_map, objective.weights_fading)
    p = np.asarray(rp.pairs, dtype=np.int64).reshape(-1, 2)
    wt = np.asarray(rp.weights_mbps, dtype=float)
    i, j = p[:, 0], p[:, 1]
    meet = (d.lo[i] - d.E < d.hi[j] + d.W[j] + d.E) & (d.lo[j] - d.E < d.hi[i] + d.W[i] + d.E)
    p, wt = p[meet], wt[meet]
    lam = objective.rate_weight
    minw = np.minimum(d.W[p[:, 0]], d.W[p[:, 1]]) if len(p) else np.zeros(0)  # integer time units
    arcs = float(np.abs(np.where(d.arc_ok, d.C, 0)).sum()) if travel is None else travel
    size = arcs + float(lam * np.dot(wt, minw)) + 1.0 + extra
    R = int(max(1.0, min(1e9, _RATE_MAX_OBJ / size)))
    coef = np.round(R * lam * wt).astype(np.int64)
    # true − integer/(R·COST_SCALE): coefficient rounding (≤ 0.5/R per s of overlap) and the
    # overlap's own rounding (start-time error E on both ends, W rounded up: 2E + 1 units)
    slack = float(np.sum(0.5 / R * minw / TIME_SCALE + lam * wt * (2 * d.E + 1) / TIME_SCALE))
    return _RateTerm(p, coef, R, slack)


def _add_rate_term(
    m: cp_model.CpModel,
    d: _Data,
    tau: dict[int, cp_model.IntVar],
    rt: _RateTerm,
    skip: dict[int, cp_model.IntVar] | None = None,
) -> cp_model.LinearExpr:
    """One overlap variable per weighted pair, ``ov = max(0, min(τ_i + W_i, τ_j + W_j) − max(τ_i, τ_j))``
    (interval intersection; AddMin/AddMaxEquality), and their weighted sum; ``skip``: the drop
    literals of optional nodes (a dropped node overlaps nothing; one no robot can reach is left out)."""
    skip = {} if skip is None else skip
    terms = []
    for (i, j), c in zip(rt.pairs.tolist(), rt.coef.tolist()):
        if c <= 0 or not (d.lo[i] <= d.hi[i] and d.lo[j] <= d.hi[j]):
            continue
        wi, wj = int(d.W[i]), int(d.W[j])
        hi = m.new_int_var(int(min(d.lo[i] + wi, d.lo[j] + wj)), int(min(d.hi[i] + wi, d.hi[j] + wj)), f"oe{i}_{j}")
        lo = m.new_int_var(int(max(d.lo[i], d.lo[j])), int(max(d.hi[i], d.hi[j])), f"os{i}_{j}")
        m.add_min_equality(hi, [tau[i] + wi, tau[j] + wj])
        m.add_max_equality(lo, [tau[i], tau[j]])
        ov = m.new_int_var(0, min(wi, wj), f"ov{i}_{j}")
        ct = m.add(ov >= hi - lo)  # minimised with a positive weight: ov = max(0, hi − lo)
        if i in skip or j in skip:
            ct.only_enforce_if(present(skip, i, j))
        terms.append(c * ov)
    return cp_model.LinearExpr.sum(terms)  # a LinearExpr also when empty (sum([]) is 0)


def _build(
    d: _Data,
    with_time: bool,
    objective: Objective,
    rate: _RateTerm | None = None,
    late: _LateTerm | None = None,
    rules: _Rules | None = None,
) -> _Model:
    """The model of a round: a routing round (``with_time=False``: arcs only, for ``travel_time``)
    or a round with integer start times (windows, return, no-wait or waiting), minimising
    ``objective`` in integer units (``docs/design/cpsat.md``); ``rate``: the weighted overlaps
    of ``rate_aware`` (:func:`_rate_term`); ``late``: soft windows' lateness (:mod:`.lateness`);
    ``rules``: the shift rules (:mod:`.rules`; a routing round keeps the drops and the pairs'
    routes, the times keep the ride limits and the resources)."""
    m = cp_model.CpModel()
    x, skip = _arcs(m, d, () if rules is None else rules.optional)
    tau = _start_times(m, d, x) if with_time else None
    if rules is not None:
        _add_rules(m, d, x, tau, skip, rules)
    cmax = None
    if objective.coefficients[1] > 0:
        if tau is None:
            raise AssertionError("makespan needs time variables")
        cmax = _makespan(m, d, x, tau)
    if rate is not None or late is not None:
        if tau is None:
            raise AssertionError("rate_aware and soft windows need time variables")
        obj: cp_model.LinearExpr | int
        if rate is not None:
            obj = rate.R * sum(int(d.C[i, j]) * b for (i, j), b in x.items()) + _add_rate_term(m, d, tau, rate, skip)
        else:
            assert late is not None
            obj = late.R * _base_objective(d, x, cmax, objective)
        goal = obj if late is None else obj + add_late_term(m, tau, late, skip)
    else:
        goal = _base_objective(d, x, cmax, objective)
    m.minimize(goal if rules is None else goal + drop_cost(skip, rules))
    return _Model(m, x, tau, cmax, set(), skip)


def _add_rules(
    m: cp_model.CpModel,
    d: _Data,
    x: dict[tuple[int, int], cp_model.IntVar],
    tau: dict[int, cp_model.IntVar] | None,
    skip: dict[int, cp_model.IntVar],
    rules: _Rules,
) -> None:
    """The shift rules on the multiple circuit (:mod:`.rules`): each pickup–delivery pair on one
    route, pickup first; with times, the ride limits and the resources' cumulative constraints."""
    add_pair_order(m, d.n, [(i, j, b) for (i, j), b in x.items()], skip, rules, labels=True)
    if tau is None:
        return
    add_ride_limits(m, tau, skip, rules)
    if rules.resources:
        arcs = [(i, j, b, int(d.D[i, j])) for (i, j), b in x.items() if i and j]
        add_resources(m, d, tau, skip, rules, arcs)


def _rate_bound_true(obj_bound_int: float, d: _Data, rate: _RateTerm) -> float:
    """A valid lower bound (true seconds) on ``rate_aware`` from CP-SAT's integer bound."""
    travel_err = (d.n + d.K) * d.cost_err / COST_SCALE
    return obj_bound_int / (rate.R * COST_SCALE) - travel_err - rate.slack


def _terms(
    ins: Instance, d: _Data, objective: Objective, base: float | None = None, extra: float = 0.0
) -> tuple[_RateTerm | None, _LateTerm | None]:
    """The objective's terms beyond travel, makespan and weights, in integer units:
    ``rate_aware``'s overlaps and soft windows' lateness (sharing one multiplier ``R``);
    ``base``: a bound on the base objective's integer units (default: from ``d``'s arcs);
    ``extra``: the integer units at ``R = 1`` other terms add (the drop penalties,
    :func:`.rules.penalty_size`), for which ``R`` must leave room."""
    if not extra:
        rate = _rate_term(ins, d, objective, late_size(ins, d, objective), base)
        return rate, late_term(ins, d, objective, None if rate is None else rate.R, base)
    rate = _rate_term(ins, d, objective, late_size(ins, d, objective) + extra, base)
    late_base = (base_size(d, objective) if base is None else base) + extra
    return rate, late_term(ins, d, objective, None if rate is None else rate.R, late_base)


def multiplier(rate: _RateTerm | None, late: _LateTerm | None) -> int:
    """The multiplier ``R`` of the integer objective built with these terms (1 without them):
    the drop penalties' coefficients scale with it (:func:`.rules.rules_for`)."""
    if rate is not None:
        return rate.R
    return 1 if late is None else late.R


def _objective_bound(
    obj_bound_int: float, d: _Data, objective: Objective, rate: _RateTerm | None = None, late: _LateTerm | None = None
) -> float:
    """A valid lower bound (true seconds) on ``objective`` from CP-SAT's integer bound of a
    model built with these terms (:func:`_terms`): the lateness term's rounding ``late.err``
    comes off first, then the base (or rate) objective's own conversion (``docs/design/cpsat.md``)."""
    if late is not None:
        obj_bound_int -= late.err
    if rate is not None:
        return _rate_bound_true(obj_bound_int, d, rate)
    return _bound_true(obj_bound_int / (1 if late is None else late.R), d, objective)


def _arcs(
    m: cp_model.CpModel, d: _Data, optional: tuple[int, ...] = ()
) -> tuple[dict[tuple[int, int], cp_model.IntVar], dict[int, cp_model.IntVar]]:
    """One literal per usable arc (0 = depot), all on one multiple circuit through the depot
    that exactly K robots leave (p1–p4); each ``optional`` node gets a drop literal, its
    self-loop on the circuit (:mod:`.rules`). Returns the arc and the drop literals."""
    n = d.n
    x = {}
    arcs = []
    for i in range(n + 1):
        for j in range(n + 1):
            if d.arc_ok[i, j]:
                b = m.new_bool_var(f"x{i}_{j}")
                x[i, j] = b
                arcs.append((i, j, b))
    skip = add_drops(m, optional)
    for i, s in skip.items():
        if not d.lo[i] <= d.hi[i]:  # no robot reaches it in time (the scaling's tightened window)
            m.add(s == 1)
    arcs += [(i, i, s) for i, s in skip.items()]
    m.add_multiple_circuit(arcs)
    m.add(sum(x[0, j] for j in range(1, n + 1) if (0, j) in x) == d.K)
    return x, skip


def _start_times(
    m: cp_model.CpModel, d: _Data, x: dict[tuple[int, int], cp_model.IntVar]
) -> dict[int, cp_model.IntVar]:
    """Integer start times ``tau[1..n]`` and, for every arc, what taking it implies for them:
    back by l0 (tw3), the first start (tw1 / tw_arriv1) and each next one (tw2 / tw_arriv2) —
    at least (waiting) or exactly (no-wait) the duration later."""
    # a node no robot reaches in time (lo > hi) is an optional one, always dropped: any value
    tau = {i: m.new_int_var(int(d.lo[i]), int(max(d.lo[i], d.hi[i])), f"t{i}") for i in range(1, d.n + 1)}
    for (i, j), b in x.items():
        dij = int(d.D[i, j])
        if j == 0:  # tw3: back at the depot by l0 (tightened)
            m.add(tau[i] + dij <= d.L0).only_enforce_if(b)
        elif i == 0:  # tw1 / tw_arriv1
            if d.wait:
                m.add(tau[j] >= dij).only_enforce_if(b)
            else:
                m.add(tau[j] == dij).only_enforce_if(b)
        else:  # tw2 / tw_arriv2
            if d.wait:
                m.add(tau[j] >= tau[i] + dij).only_enforce_if(b)
            else:
                m.add(tau[j] == tau[i] + dij).only_enforce_if(b)
    return tau


def _makespan(
    m: cp_model.CpModel, d: _Data, x: dict[tuple[int, int], cp_model.IntVar], tau: dict[int, cp_model.IntVar]
) -> cp_model.IntVar:
    """The makespan variable: at least every robot's return (the last node's start plus its
    duration back to the depot)."""
    cmax = m.new_int_var(0, int(d.L0), "makespan")
    for (i, j), b in x.items():
        if j == 0:
            m.add(cmax >= tau[i] + int(d.D[i, 0])).only_enforce_if(b)
    return cmax


def _base_objective(
    d: _Data, x: dict[tuple[int, int], cp_model.IntVar], cmax: cp_model.IntVar | None, objective: Objective
) -> cp_model.LinearExpr | int:
    """The objective: travel time, makespan, or the weighted sum, in integer units."""
    travel_w, mk_w = objective.coefficients
    if objective.kind == "travel_time":
        return sum(int(d.C[i, j]) * b for (i, j), b in x.items())
    if objective.kind == "makespan":
        if cmax is None:
            raise AssertionError("makespan objective without a makespan variable")
        return cmax
    # weighted: a·travel + b·makespan in units of 1/COST_SCALE s; weights kept to 1e-3
    # of the larger weight by scaling both to integers (COST_SCALE == TIME_SCALE).
    wa, wb = _int_weights(travel_w, mk_w)
    obj = sum(wa * int(d.C[i, j]) * b for (i, j), b in x.items())
    if cmax is not None:  # mk_w > 0
        obj = obj + wb * cmax
    return obj


def _add_pair(mm: _Model, d: _Data, i: int, j: int) -> None:
    """col2–col3 for pair (i, j): either i ends before j starts or j before i (no big-M)."""
    if (i, j) in mm.pairs_in:
        return
    m, tau = mm.model, mm.tau
    if tau is None:
        raise AssertionError("collision pairs need time variables")
    mm.pairs_in.add((i, j))
    z = m.new_bool_var(f"z{i}_{j}")
    margin = 2 * d.E
    on = present(mm.skip, i, j)  # a dropped node collides with nothing
    first: list[cp_model.BoolVarT] = [z, *on]
    second: list[cp_model.BoolVarT] = [z.Not(), *on]
    # a direct successor never overlaps (exact no-wait times); only if the rounded duration is
    # within the margin (nodes almost on top of each other) must the margin not forbid the arc
    if margin and (i, j) in mm.x and d.D[i, j] - d.W[i] < margin:
        first.append(mm.x[i, j].Not())
    if margin and (j, i) in mm.x and d.D[j, i] - d.W[j] < margin:
        second.append(mm.x[j, i].Not())
    m.add(tau[i] + int(d.W[i]) + margin <= tau[j]).only_enforce_if(first)
    m.add(tau[j] + int(d.W[j]) + margin <= tau[i]).only_enforce_if(second)


def _add_set_cut(mm: _Model, S: frozenset[int]) -> None:
    """``x(δ⁺(S)) ≥ 2``: the nodes of ``S`` are not one contiguous stretch of one route."""
    mm.model.add(sum(b for (i, j), b in mm.x.items() if i in S and j not in S) >= 2)


def _hint(mm: _Model, plan: Plan) -> None:
    """Hint the arcs of ``plan`` (times follow from them) and which optional nodes it drops."""
    m = mm.model
    m.clear_hints()
    used: set[tuple[int, int]] = set()
    for r in plan.routes:
        seq = [0, *r, 0]
        used.update(zip(seq[:-1], seq[1:]))
    for key, b in mm.x.items():
        m.add_hint(b, key in used)
    served = {v for r in plan.routes for v in r}
    for i, s in mm.skip.items():
        m.add_hint(s, i not in served)
