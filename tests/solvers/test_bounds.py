"""Lower bounds (solvers/bounds.py): valid against proven optima, right by hand (the heuristic's
use of them is tested in tests/solvers/lns/test_lns_bound.py)."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from beamroute import Status, solve
from beamroute.objective import Objective
from beamroute.solvers import bounds
from beamroute.solvers.bounds import quick_lower_bound, travel_lower_bound, usable_arcs
from conftest import examples, line_instance, small_instances

OBJECTIVES = [("travel_time", (1.0, 0.0)), ("makespan", (1.0, 0.0)), ("weighted", (1.0, 0.5))]


def qlb(inst, kind="travel_time", weights=(1.0, 0.0)):
    """The quick bound's value (``None`` above MAX_BOUND_NODES)."""
    lb = quick_lower_bound(inst, Objective(kind, weights))
    return None if lb is None else lb.bound


@pytest.mark.slow
@settings(max_examples=examples(10), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=small_instances(seed_max=100_000, lo_max=15, span_min=4, draw_wait=True))
def test_quick_bound_never_exceeds_the_proven_optimum(inst):
    for scheme in ("cua", "ca"):
        for objective, weights in OBJECTIVES:
            lb = qlb(inst, objective, weights)
            r = solve(inst, scheme, "cpsat", objective=objective, weights=weights, time_limit=20, seed=0)
            assert lb is not None
            if r.status is Status.OPTIMAL:
                assert lb <= r.objective + 1e-9, (scheme, objective, lb, r)
            elif r.status is Status.INFEASIBLE:
                continue  # any bound is valid; inf when the windows alone prove it
            else:
                assert r.plan is not None and lb <= r.objective + 1e-9, (scheme, objective, lb, r)


def test_assignment_bound_by_hand_on_a_line():
    # nodes at x = 1, 2, 3 (speed 1): one robot may close the subtour 2 ↔ 3 in the relaxation:
    # depot → 1 → return (1 + 1) plus 2 → 3 → 2 (1 + 1) = 4 (the optimum is 6)
    one = line_instance([1, 2, 3], robots=1)
    assert travel_lower_bound(one) == pytest.approx(4.0)
    assert solve(one, "cua", "cpsat").objective == pytest.approx(6.0)
    # three robots, one node each (p1): the relaxation is exact, 2 + 4 + 6
    three = line_instance([1, 2, 3], robots=3)
    assert qlb(three) == pytest.approx(12.0)
    # makespan: the robot of node 3 is back at 3 + 1 (service) + 3 at the earliest
    assert qlb(three, "makespan") == pytest.approx(7.0, abs=1e-4)
    assert qlb(three, "makespan") <= 7.0
    assert qlb(three, "weighted", (1.0, 2.0)) == pytest.approx(12.0 + 14.0, abs=1e-4)
    # one robot: (a) 7, (b) e_0 + (4 + 3 s of service) / 1 = 7; the optimum is 6 + 3 = 9
    assert qlb(one, "makespan") == pytest.approx(7.0, abs=1e-4)


def test_window_pruning_by_hand():
    # node 3 must be first (window [0, 3]: reached at 3 directly, at 4 or later via 1 or 2),
    # so 1 → 3 and 2 → 3 are unusable and the subtour 2 ↔ 3 is gone: bound 6 = optimum
    w = np.array([[0, 1000.0], [0, 1000.0], [0, 3.0]])
    inst = line_instance([1, 2, 3], robots=1).replace(windows=w)
    ok = usable_arcs(inst)
    assert not ok[1, 3] and not ok[2, 3] and ok[0, 3] and ok[3, 2]
    assert travel_lower_bound(inst, prune=False) == pytest.approx(4.0)
    assert travel_lower_bound(inst) == pytest.approx(6.0)
    assert solve(inst, "cua", "cpsat").objective == pytest.approx(6.0)


def test_no_wait_pruning_only_without_waiting():
    # node 1 opens at 5: without waiting it cannot be a first node (reached at 1), with waiting it can
    w = np.array([[5.0, 1000.0], [0, 1000.0], [0, 1000.0]])
    nowait = line_instance([1, 2, 3], robots=1).replace(windows=w)
    wait = nowait.replace(allow_wait=True)
    assert not usable_arcs(nowait)[0, 1] and usable_arcs(wait)[0, 1]
    assert travel_lower_bound(nowait) == pytest.approx(6.0)  # depot → 3 → 2 → 1 → depot (or 2, 3, 1)
    assert travel_lower_bound(wait) == pytest.approx(4.0)
    for inst in (nowait, wait):
        assert solve(inst, "cua", "cpsat").objective == pytest.approx(6.0)


def test_windows_that_leave_no_plan_give_inf_and_large_instances_none(monkeypatch):
    inst = line_instance([1, 2, 3], robots=1, window=(0.0, 0.5))  # nothing reachable by 0.5 s
    assert usable_arcs(inst) is None and math.isinf(qlb(inst))
    with pytest.raises(ValueError, match="weights"):
        qlb(line_instance([1, 2, 3]), "weighted", (-1.0, 1.0))
    monkeypatch.setattr(bounds, "MAX_BOUND_NODES", 2)
    assert qlb(line_instance([1, 2, 3])) is None
    with pytest.raises(ValueError, match="objective"):
        qlb(inst, "distance")
