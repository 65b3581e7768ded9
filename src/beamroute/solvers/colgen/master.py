"""The restricted master LP of the column generation, on HiGHS.

Rows: one per visit node, ``Σ_r a_ir λ_r = 1`` (``a_ir``: how often route r visits i; an
ng-route may visit a node twice), and ``Σ_r λ_r = K`` (every robot serves a node, SPEC p1).
Every row also has an artificial column of a large cost, so the LP is feasible from the first
round on; the Lagrangian bound
(:mod:`.bound`) holds for any duals, so the artificial columns never make it invalid.
"""

from __future__ import annotations

import os
import sys

import highspy
import numpy as np

__all__ = ["Master", "quiet_highs"]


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
        lower = upper = np.r_[np.ones(n), float(robots)]
        self.h.addRows(n + 1, lower, upper, 0, np.zeros(0, dtype=np.int32), np.zeros(0, dtype=np.int32),
                       np.zeros(0))
        idx = np.arange(n + 1, dtype=np.int32)
        self.h.addCols(n + 1, np.full(n + 1, artificial_cost), np.zeros(n + 1), np.full(n + 1, inf), n + 1, idx,
                       idx, np.ones(n + 1))
        self.routes: list[tuple[int, ...]] = []
        self.costs: list[float] = []
        self._known: set[tuple[int, ...]] = set()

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
