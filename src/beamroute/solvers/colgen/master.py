"""The restricted master LP of the column generation, on HiGHS.

Rows: one per visit node, ``Σ_r a_ir λ_r = 1`` (``a_ir``: how often route r visits i; an
ng-route may visit a node twice), and ``Σ_r λ_r = K`` (every robot serves a node, SPEC p1). The
cover rows start as ``≥ 1`` (set covering: duals ``π ≥ 0``, a steadier column generation) and
become ``= 1`` (set partitioning, :meth:`Master.partition`) once that LP is solved: with the K
row the covering LP may cover a node twice to use its K routes, a weaker bound (n = 3, K = 3:
the plans are three single-node routes, the covering LP mixes in longer ones).
Every row also has an artificial column of a large cost, so the LP is feasible from the first
round on; the Lagrangian bound
(:mod:`.bound`) holds for any duals, so the artificial columns never make it invalid.
"""

from __future__ import annotations

import os
import sys

import highspy
import numpy as np

__all__ = ["Master", "assignment_duals", "quiet_highs"]


def quiet_highs() -> highspy.Highs:
    """A ``highspy.Highs`` that prints nothing (its banner comes from the C++ constructor, before
    any option can be set: the process's stdout descriptor goes to /dev/null meanwhile)."""
    sys.stdout.flush()
    kept = os.dup(1)
    try:
        with open(os.devnull, "w") as sink:
            os.dup2(sink.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(kept, 1)
        os.close(kept)
    h.setOptionValue("output_flag", False)
    return h


class Master:
    """The restricted master: add routes, solve, read the duals."""

    def __init__(self, n: int, robots: int, artificial_cost: float) -> None:
        self.n, self.robots = n, robots
        self.h = quiet_highs()
        self.h.setOptionValue("threads", 1)
        inf = highspy.kHighsInf
        lower = np.r_[np.ones(n), float(robots)]
        upper = np.r_[np.full(n, highspy.kHighsInf), float(robots)]  # covering first (:meth:`partition`)
        self.h.addRows(n + 1, lower, upper, 0, np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0))
        idx = np.arange(n + 1, dtype=np.int32)
        self.h.addCols(
            n + 1,
            np.full(n + 1, artificial_cost),
            np.zeros(n + 1),
            np.full(n + 1, inf),
            n + 1,
            idx,
            idx,
            np.ones(n + 1),
        )
        self.partitioning = False
        self.routes: list[tuple[int, ...]] = []
        self.costs: list[float] = []
        self._known: set[tuple[int, ...]] = set()

    def partition(self) -> None:
        """Make the cover rows equalities (module docstring)."""
        for i in range(self.n):
            self.h.changeRowBounds(i, 1.0, 1.0)
        self.partitioning = True

    def add(self, route: tuple[int, ...], cost: float) -> bool:
        """Add a route (visit nodes, 1-based) of travel ``cost``; ``False`` if it is already in."""
        if route in self._known:
            return False
        self._known.add(route)
        rows, counts = np.unique(np.asarray(route, dtype=np.int32) - 1, return_counts=True)
        rows = np.r_[rows, self.n].astype(np.int32)
        vals = np.r_[counts.astype(float), 1.0]
        self.h.addCol(float(cost), 0.0, highspy.kHighsInf, len(rows), rows, vals)
        self.routes.append(route)
        self.costs.append(float(cost))
        return True

    def solve(self) -> tuple[float, np.ndarray, float]:
        """Solve the LP: ``(objective, π [n + 1] with π_0 = 0, μ of the K row)``."""
        self.h.run()
        status = self.h.getModelStatus()
        if status != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError(f"restricted master: HiGHS status {self.h.modelStatusToString(status)}")
        sol = self.h.getSolution()
        dual = np.asarray(sol.row_dual, dtype=float)
        value = float(self.h.getInfo().objective_function_value)
        return value, np.r_[0.0, dual[: self.n]], float(dual[self.n])


def assignment_duals(travel: np.ndarray, arc_ok: np.ndarray, robots: int) -> tuple[np.ndarray, float] | None:
    """Cover duals ``π [n + 1]`` (``π_0 = 0``) whose Lagrangian bound is at least the assignment
    relaxation's value, from that relaxation's LP on HiGHS; ``None`` if it has no solution.

    The LP: arcs ``x_ij ≥ 0`` on the usable arcs (``arc_ok [n + 1, n + 2]``), one out and one in
    per visit node, ``robots`` out of the start depot and into the end depot. With its duals
    ``u`` (out rows) and ``v`` (in rows), ``π_i = u_i + v_i`` gives every route (ng-route or
    not) a reduced cost ``Σ_arcs (T_ab − u_a − v_b) + u_0 + v_{n+1} ≥ u_0 + v_{n+1}`` (the LP's
    reduced arc costs are ≥ 0), so ``Σ π + K·min ≥`` the LP's value: a stability centre that
    starts the column generation where :func:`~beamroute.solvers.bounds.travel_lower_bound`
    ends. Returns ``(π, LP value)``.
    """
    n = arc_ok.shape[0] - 1
    src, dst = np.nonzero(arc_ok)
    m = len(src)
    h = quiet_highs()
    h.setOptionValue("threads", 1)
    rhs = np.r_[float(robots), np.ones(n), np.ones(n), float(robots)]  # out 0..n, in 1..n+1
    h.addRows(2 * n + 2, rhs, rhs, 0, np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0))
    rows = np.empty(2 * m, dtype=np.int32)
    rows[0::2] = src
    rows[1::2] = n + dst  # in row of j is n + j (j = 1..n + 1)
    starts = np.arange(0, 2 * m, 2, dtype=np.int32)
    h.addCols(
        m,
        travel[src, dst].astype(float),
        np.zeros(m),
        np.full(m, highspy.kHighsInf),
        2 * m,
        starts,
        rows,
        np.ones(2 * m),
    )
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    dual = np.asarray(h.getSolution().row_dual, dtype=float)
    pi = np.r_[0.0, dual[1 : n + 1] + dual[n + 1 : 2 * n + 1]]
    return pi, float(h.getInfo().objective_function_value)
