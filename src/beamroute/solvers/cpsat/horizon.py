"""Horizon cuts: node sets that no single route can serve within the horizon, proven by a
small CP-SAT circuit each (``docs/design/cpsat.md``, "Horizon cuts")."""

from __future__ import annotations

import math
import time

import numpy as np
from ortools.sat.python import cp_model

from ...instance import Instance
from ...plan import TIME_TOL, Plan
from .rounds import _run, _solver
from .scaling import COST_SCALE, _costs, _Data


def _one_route_too_long(ins: Instance, d: _Data, S: frozenset, time_limit: float, min_time: float) -> bool | None:
    """Can no single route serve every node of ``S``? (``True``: proven; else ``None``.)

    A route that serves ``S`` (with or without other nodes, in any order, waiting or not)
    lasts at least ``TSP(S ∪ {0}) + Σ_S w_i`` with the tour's legs costed by the *shortest*
    travel (:meth:`~beamroute.instance.Instance.shortest_travel`, :func:`_tour_costs`): the legs
    between consecutive nodes of ``S`` on the route, through other nodes or not, take at least
    that long. (Under euclidean or lane-graph travel and a closed matrix that is the travel
    itself — the triangle inequality: shortcutting the other nodes never makes a tour longer;
    for a matrix with ``closure="none"`` its Floyd–Warshall closure, without which the cut
    would be wrong.) A CP-SAT circuit over ``S ∪ {0}`` with the travel
    capped at ``l_0 − e_0 − Σ_S w_i + TIME_TOL`` (plus the integer rounding of the costs)
    that is INFEASIBLE proves it: then ``x(δ⁺(S)) ≥ 2`` is valid for every plan the
    validator accepts.
    """

    if time_limit <= min_time:
        return None
    nodes = [0, *sorted(S)]
    e0, l0 = (float(v) for v in ins.depot_window)
    cap = l0 - e0 - float(ins.all_service[list(S)].sum()) + TIME_TOL
    # integer tour cost c satisfies true ≥ (c − (|S| + 1)·δ)/COST_SCALE; c > cap_int ⇒ true > cap
    C, cost_err = _tour_costs(ins, d)
    cap_int = math.floor(cap * COST_SCALE + len(nodes) * cost_err)
    if cap_int < 0:
        return True
    m = cp_model.CpModel()
    arcs, cost = [], []
    for a, i in enumerate(nodes):
        for b, j in enumerate(nodes):
            if a != b:
                lit = m.new_bool_var("")
                arcs.append((a, b, lit))
                cost.append(int(C[i, j]) * lit)
    m.add_circuit(arcs)
    m.add(sum(cost) <= cap_int)
    solver = _solver(1, None, 2)
    solver.parameters.max_time_in_seconds = time_limit
    st, interrupted, finished = _run(solver, m, time.perf_counter() + time_limit)
    if interrupted:
        raise KeyboardInterrupt
    return True if finished and solver.StatusName(st) == "INFEASIBLE" else None


def _tour_costs(ins: Instance, d: _Data) -> tuple[np.ndarray, float]:
    """Integer costs (and their rounding error) of the shortest travel between the merged
    graph's nodes: ``d.C`` itself when the travel is its own shortest travel."""
    Ts = ins.shortest_travel()
    if Ts is ins.travel:
        return d.C, d.cost_err
    return _costs(ins, Ts)


def _too_long_sets(
    ins: Instance, d: _Data, plan: Plan, known: list, deadline: float | None, set_cut_time: float, set_cut_min_s: float
) -> list:
    """Node sets of the routes of ``plan`` that return late and that no single route can serve
    in any order (:func:`_one_route_too_long`): each is a valid horizon cut. A set with an
    optional node is never one: a plan may drop it (and ``x(δ⁺(S))`` be 0)."""
    l0 = float(ins.depot_window[1])
    optional = ins.optional
    out = []
    for r, ret in zip(plan.routes, plan.returns):
        S = frozenset(r)
        if ret <= l0 + TIME_TOL or len(S) < 2 or S in known or S in out or any(optional[v] for v in S):
            continue
        left = set_cut_time if deadline is None else min(set_cut_time, deadline - time.perf_counter())
        if _one_route_too_long(ins, d, S, left, set_cut_min_s):
            out.append(S)
    return out
