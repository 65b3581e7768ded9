"""Shared checks of the CP-SAT engine's tests: hypothesis settings, instance strategies, and
what every result of an exact engine must satisfy."""

import pytest
from hypothesis import HealthCheck
from hypothesis import strategies as st

from beamroute import Status, generate, validate
from beamroute.solvers.cpsat.scaling import OPTIMAL_REL_GAP
from conftest import examples

REL = 1e-6  # "the same optimum": relative agreement of two exact engines

SETTINGS = dict(
    max_examples=examples(25),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

#: (scenario, n, robots, seed, l_0): 30 s and 45 s horizons often make the horizon bind.
INSTANCES = st.tuples(
    st.sampled_from(["A", "B"]),
    st.integers(3, 6),
    st.integers(1, 3),
    st.integers(0, 10_000),
    st.sampled_from([300.0, 45.0, 30.0]),
)


def instance(scenario, n, robots, seed, horizon, allow_wait=False):
    inst = generate(scenario, n, robots, seed=seed, allow_wait=allow_wait)
    return inst.replace(depot_window=[0.0, horizon])


def same(a, b):
    """Two results of exact engines agree: same status, same optimum."""
    assert a.status == b.status, (a, b)
    if a.status is Status.OPTIMAL:
        assert a.objective == pytest.approx(b.objective, rel=REL, abs=1e-6), (a, b)


def check(inst, r, scheme):
    """A result is honest: no error, a valid plan, a bound below it, a closed gap if optimal."""
    assert r.status is not Status.ERROR, r.message
    if r.plan is not None:
        assert validate(inst, r.plan, scheme) == []
        assert r.bound is None or r.bound <= r.objective + 1e-9
    if r.status is Status.OPTIMAL:
        assert r.gap is not None and r.gap <= OPTIMAL_REL_GAP
