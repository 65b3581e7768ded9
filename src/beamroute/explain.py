"""A small infeasible core of an instance that has no plan, found by re-solving sub-instances.

:func:`explain` is for an instance that a solver proved infeasible although it passes
:func:`~beamroute.feasibility.precheck`: a deletion filter over visit nodes (drop a node; if
what is left is still infeasible, it stays dropped) and then over conflict pairs leaves a
small set of nodes and pairs that is infeasible on its own (irreducible with respect to single
deletions), and it reports which windows, when widened to the depot window, make that core
feasible. When the precheck names a cause, that is the explanation (no solve).

Layer 9 of ``docs/design/architecture.md``: above the engines it calls (``solvers``), below
everything that reports it (``cli``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .feasibility import Cause, precheck, subinstance
from .instance import Instance
from .solvers import resolve_engine, solve
from .solvers.result import Status

__all__ = ["Explanation", "explain"]


@dataclass(frozen=True)
class Explanation:
    """What :func:`explain` found.

    Attributes:
        feasible: the instance has a plan after all (nothing to explain) — or, with
            ``complete`` False, the first solve hit its limit without a plan or a proof:
            :attr:`undecided`.
        causes: precheck causes (if any, the core search is skipped).
        nodes: a small set of visit nodes (original numbering) that is infeasible on its own.
        pairs: conflict pairs among ``nodes`` that the core needs (MP-CA); empty if the
            nodes are infeasible even without conflicts.
        windows: nodes of the core whose window, widened to the depot window, makes the core
            feasible.
        solves: how many solves the search took; ``complete``: False if a solve hit its limit
            (the core may then not be minimal).
    """

    feasible: bool
    causes: list[Cause] = field(default_factory=list)
    nodes: tuple[int, ...] = ()
    pairs: tuple[tuple[int, int], ...] = ()
    windows: tuple[int, ...] = ()
    solves: int = 0
    complete: bool = True

    @property
    def undecided(self) -> bool:
        """True when the first solve hit its time limit with no plan and no proof of
        infeasibility: nothing is known (not "feasible")."""
        return self.feasible and not self.complete

    def lines(self) -> list[str]:
        """Readable sentences."""
        if self.undecided:
            return [
                "undecided: the solve hit its time limit with neither a plan nor a proof of infeasibility; "
                "try a longer --time-limit"
            ]
        if self.feasible:
            return ["the instance is feasible: nothing to explain"]
        if self.causes:
            return [str(c) for c in self.causes]
        out = [
            f"nodes {list(self.nodes)} cannot all be served on their own"
            + ("" if not self.pairs else f" without serving conflict pairs {[list(p) for p in self.pairs]} at once")
        ]
        if self.windows:
            out.append(f"widening the window of node(s) {list(self.windows)} to the depot window makes them feasible")
        if not self.complete:
            out.append("(some solves hit their time limit: the set may not be minimal)")
        return out


def explain(instance: Instance, scheme: str = "ca", solver: str = "auto", time_limit: float = 10.0) -> Explanation:
    """Find why ``instance`` has no plan (see the module docstring).

    Args:
        scheme: the problem that has no plan, ``"ca"`` or ``"cua"``.
        solver: the exact engine of the sub-solves (or ``"auto"``).
        time_limit: seconds per sub-solve; a sub-solve that hits it counts as feasible and the
            explanation is marked ``complete=False``.
    """
    causes = precheck(instance)
    if causes:
        return Explanation(False, causes)
    solver = resolve_engine(solver)  # "auto": its exact engine (the portfolio's heuristic proves no infeasibility)
    count = 0
    complete = True

    def infeasible(inst: Instance, sch: str) -> bool:
        nonlocal count, complete
        count += 1
        r = solve(inst, sch, solver, time_limit=time_limit, check=False)
        if r.status is Status.TIME_LIMIT_NO_SOLUTION:
            complete = False
            return False
        return r.status is Status.INFEASIBLE

    if not infeasible(instance, scheme):
        return Explanation(True, solves=count, complete=complete)
    # is it the conflicts? (MP-CA infeasible but MP-CUA feasible)
    use_pairs = scheme == "ca" and len(instance.conflicts) > 0 and not infeasible(instance, "cua")
    sch = "ca" if use_pairs else "cua"
    nodes = list(range(1, instance.n + 1))
    for v in list(nodes):
        trial = [u for u in nodes if u != v]
        if trial and infeasible(subinstance(instance, trial), sch):
            nodes = trial
    pairs = [(int(p[0]), int(p[1])) for p in instance.conflicts if p[0] in nodes and p[1] in nodes] if use_pairs else []
    for p in list(pairs):
        trial_pairs = [q for q in pairs if q != p]
        if infeasible(subinstance(instance, nodes, np.array(trial_pairs, dtype=int).reshape(-1, 2)), sch):
            pairs = trial_pairs
    core_pairs = np.array(pairs, dtype=int).reshape(-1, 2)
    widen = []
    e0, l0 = (float(v) for v in instance.depot_window)
    for v in nodes:
        win = instance.windows.copy()
        win[v - 1] = [e0, l0]
        if not infeasible(subinstance(instance, nodes, core_pairs, windows=win), sch):
            widen.append(v)
    return Explanation(False, [], tuple(nodes), tuple(pairs), tuple(widen), count, complete)
