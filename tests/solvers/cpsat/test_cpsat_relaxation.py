"""CP-SAT's routing relaxation as a lower bound (``cpsat.relaxation.lower_bound``)."""

import math

import pytest
from cpsat_checks import INSTANCES, SETTINGS, instance
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import Status, generate, solve
from beamroute.solvers import LowerBound
from beamroute.solvers.cpsat.relaxation import lower_bound
from conftest import line_instance


@pytest.mark.slow
@settings(**SETTINGS)
@given(INSTANCES, st.sampled_from(["ca", "cua"]))
def test_lower_bound_is_below_the_optimum(spec, scheme):
    """The relaxation bound for large instances never exceeds the proven optimum."""
    scenario, n, k, seed, horizon = spec
    inst = instance(scenario, n, min(k, n), seed, horizon)
    exact = solve(inst, scheme, "cpsat")
    lb = lower_bound(inst, scheme, time_limit=10)
    assert isinstance(lb, LowerBound) and lb.kind == "cpsat" and lb.seconds >= 0
    assert lb.proven
    assert exact.status in (Status.OPTIMAL, Status.INFEASIBLE)
    if exact.status is Status.OPTIMAL:
        assert lb.bound <= exact.objective + 1e-9


def test_lower_bound_first_nodes_bind():
    """Node 1 at x = 10 conflicts with nodes 2 and 3 at x = −10, −11 (service 2 s): the
    MP-CUA optimum {1}, {2, 3} (42 s) starts both robots on conflicting nodes at t ≈ 10 s in
    either order, so MP-CA must pair 1 with one of them (62 s). The first-node bound sees
    exactly that; the MP-CUA bound is the routing optimum."""
    inst = line_instance([10.0, -10.0, -11.0], robots=2, service=2.0, pairs=[(1, 2), (1, 3)])
    cua = lower_bound(inst, "cua").bound
    ca = lower_bound(inst, "ca")
    assert ca.proven
    assert sorted(map(sorted, ca.routes)) in ([[1, 3], [2]], [[1, 2], [3]])
    assert cua == pytest.approx(42.0, abs=1e-5)
    assert ca.bound == pytest.approx(62.0, abs=1e-5)
    assert solve(inst, "ca", "cpsat").objective == pytest.approx(62.0, abs=1e-9)
    assert solve(inst, "cua", "cpsat").objective == pytest.approx(42.0, abs=1e-9)


def test_lower_bound_without_a_plan_and_bad_scheme():
    inst = generate("A", 6, 2, seed=3)
    w = inst.windows.copy()
    w[0] = [0.0, 0.01]  # nobody reaches node 1 in time: no plan at all
    lb = lower_bound(inst.replace(windows=w), "ca", time_limit=5)
    assert lb.bound == math.inf and lb.proven and lb.routes is None
    with pytest.raises(ValueError, match="scheme"):
        lower_bound(inst, "xx")
