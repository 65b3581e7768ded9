"""Running one CP-SAT solve (a Ctrl-C stops it cleanly), its parameters, and reading the routes
and plan of its solution (``docs/design/cpsat.md``, "Ctrl-C")."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from ortools.sat.python import cp_model

from ...instance import Instance
from ...plan import Plan
from ...timing import next_start
from ..options import SolveError
from ..runner import STOP_GRACE_S, run_interruptible
from .model import _Model
from .scaling import TIME_SCALE, _Data


class _Progress(cp_model.CpSolverSolutionCallback):
    """Calls ``report(best objective bound of the integer model, solutions so far)`` on a
    solution, at most every ``every`` seconds (from CP-SAT's thread)."""

    def __init__(self, report: Callable[[float, int], None], every: float):
        super().__init__()
        self._report, self._every, self._next, self.solutions = report, every, 0.0, 0

    def on_solution_callback(self) -> None:
        self.solutions += 1
        now = time.perf_counter()
        if now >= self._next:
            self._next = now + self._every
            self._report(float(self.BestObjectiveBound()), self.solutions)


def _run(
    solver, model, deadline: float | None = None, grace: float = STOP_GRACE_S, callback: _Progress | None = None
) -> tuple[int, bool, bool]:
    """``solver.Solve(model, callback)`` through the engines' one runner
    (:func:`~beamroute.solvers.runner.run_interruptible`, ``StopSearch()`` its stop hook), so a
    Ctrl-C or ``deadline`` stops it: ``(status, interrupted, finished)``.

    CP-SAT's own SIGINT catching is off (it leaves SIGINT at the C default after a solve, so
    a Ctrl-C *between* two solves killed the process without a word, and one that landed
    just as a solve finished was lost); ``interrupted`` tells the caller to stop. Some of
    CP-SAT's phases (presolve of a large model) react neither to its time limit nor to
    ``StopSearch()`` for many seconds: if the solve has not returned ``grace`` seconds after the
    stop, ``finished`` is ``False`` and the status ``UNKNOWN``; the solver must then not be read.
    """
    solver.parameters.catch_sigint_signal = False
    out = run_interruptible(
        lambda: solver.Solve(model, callback), solver.StopSearch, deadline, grace, name="beamroute-cpsat"
    )
    status = int(cp_model.UNKNOWN) if out.value is None else out.value
    return status, out.interrupted, out.finished


# ------------------------------------------------------------------ helpers
def _solver(threads: int, seed: int | None, linearization_level: int) -> cp_model.CpSolver:
    """A CP-SAT solver with ``threads`` workers, ``seed`` (``None``: CP-SAT's default) and LP
    ``linearization_level`` (2: circuit cuts in the LP, ``docs/design/cpsat.md``)."""
    solver = cp_model.CpSolver()
    p = solver.parameters
    p.num_workers = int(threads)
    if seed is not None:
        p.random_seed = int(seed)
    p.linearization_level = int(linearization_level)
    return solver


def _set_extra(p: Any, extra: Mapping[str, Any]) -> None:
    """Set the user's extra CP-SAT parameters (``CPSATParams.cpsat_params``) on ``p``; an
    unknown name or a value of the wrong type is a :class:`SolveError` naming it."""
    for key, val in extra.items():
        try:
            setattr(p, key, val)
        except (AttributeError, TypeError, ValueError) as exc:
            raise SolveError(
                f"cpsat: cpsat_params[{key!r}] = {val!r} is not a CP-SAT parameter setting "
                f"({type(exc).__name__}); see OR-Tools' SatParameters"
            ) from None


def check_extra(extra: Mapping[str, Any]) -> None:
    """:func:`_set_extra` on a throwaway solver: a bad setting is refused before any work."""
    _set_extra(cp_model.CpSolver().parameters, extra)


def _routes(solver, mm: _Model, n: int) -> list[list[int]]:
    """The routes (visit nodes, depot omitted) of the solver's solution, one per arc out of the depot."""
    succ = {i: j for (i, j), b in mm.x.items() if solver.BooleanValue(b)}
    routes = []
    for j in range(1, n + 1):
        if (0, j) in mm.x and solver.BooleanValue(mm.x[0, j]):
            r = [j]
            while succ[r[-1]] != 0 and len(r) <= n:
                r.append(succ[r[-1]])
            routes.append(r)
    return routes


def _plan_from_solution(ins: Instance, d: _Data, solver, mm: _Model, routes) -> Plan:
    """The plan of the solution: earliest (no-wait: exact) times of ``routes``, or with waiting
    the model's start times ``τ / TIME_SCALE`` and the returns that follow from them."""
    if not d.wait or mm.tau is None:
        return Plan.from_routes(ins, routes)
    T, w = ins.travel, ins.all_service
    start = [tuple(solver.Value(mm.tau[v]) / TIME_SCALE for v in r) for r in routes]
    # the return: the forward pass's step to the end depot (no window there)
    returns = [next_start(s[-1], w[r[-1]], T[r[-1], ins.end], 0.0, False) for r, s in zip(routes, start)]
    return Plan(tuple(map(tuple, routes)), tuple(start), tuple(returns))
