"""Ctrl-C and CP-SAT: the engine's solves leave Python's SIGINT handler in place."""

import os
import signal
import time

import pytest
from ortools.sat.python import cp_model

from beamroute.solvers.cpsat.rounds import _run


def test_sigint_after_a_cpsat_solve_is_a_keyboard_interrupt(sigint_handled):
    """CP-SAT's own SIGINT catching leaves SIGINT at the C default after a solve (a Ctrl-C
    between two solves killed the process); the engine's solves leave Python's handler, so a
    Ctrl-C afterwards is a KeyboardInterrupt."""
    m = cp_model.CpModel()
    x = m.NewIntVar(0, 10, "x")
    m.Maximize(x)
    solver = cp_model.CpSolver()
    status, interrupted, finished = _run(solver, m)
    assert solver.StatusName(status) == "OPTIMAL" and not interrupted and finished
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1.0)
