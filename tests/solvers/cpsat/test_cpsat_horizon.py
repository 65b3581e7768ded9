"""Horizon cuts (n = 50): the "no single route can serve S" proofs and the cut rounds."""

import itertools

import pytest
from cpsat_checks import SETTINGS, check, same
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import Status, generate, solve
from beamroute.plan import TIME_TOL, Plan
from beamroute.solvers.cpsat.horizon import _one_route_too_long
from beamroute.solvers.cpsat.params import CPSATParams
from beamroute.solvers.cpsat.scaling import _prepare


@pytest.mark.slow
@settings(**SETTINGS)
@given(st.sampled_from(["A", "B"]), st.integers(0, 10_000), st.integers(2, 6), st.floats(10.0, 80.0))
def test_horizon_cut_proofs_are_sound(scenario, seed, size, horizon):
    """``_one_route_too_long`` says "no route can serve S" only when no order of S returns in
    time (enumeration), and it does say so whenever every order is late by a clear margin."""
    inst = generate(scenario, 6, 1, seed=seed).replace(depot_window=[0.0, horizon])
    S = frozenset(range(1, size + 1))
    best = min(Plan.from_routes(inst, [list(p)]).returns[0] for p in itertools.permutations(sorted(S)))
    proven = _one_route_too_long(inst, _prepare(inst, "cua"), S, 5.0, CPSATParams().set_cut_min_s)
    if proven:
        assert best > horizon + TIME_TOL
    if best > horizon + 1e-3:
        assert proven


def test_no_proof_without_time():
    """With less than ``set_cut_min_s`` left a proof is not even tried."""
    inst = generate("A", 6, 1, seed=0).replace(depot_window=[0.0, 10.0])
    S = frozenset(range(1, 7))
    d = _prepare(inst, "cua")
    assert _one_route_too_long(inst, d, S, 5.0, 0.01) is True
    assert _one_route_too_long(inst, d, S, 0.005, 0.01) is None


@pytest.mark.parametrize(
    "scheme, seed",
    [(s, 3) for s in ("ca", "cua")]
    + [pytest.param(s, seed, marks=pytest.mark.slow) for seed in (0, 5) for s in ("ca", "cua")],
)
@pytest.mark.slow
def test_horizon_cuts_agree_with_milp(scheme, seed):
    """A horizon that the routing optimum breaks (one long route): the cut rounds run and the
    optimum is the MILP's and the engine's without cuts."""
    inst = generate("A", 10, 2, seed=seed).replace(depot_window=[0.0, 60.0])
    cut = solve(inst, scheme, "cpsat")
    assert cut.stats.set_cuts > 0
    check(inst, cut, scheme)
    same(cut, solve(inst, scheme, "cpsat", params={"horizon_cuts": False}))
    same(cut, solve(inst, scheme, "milp"))


@pytest.mark.slow
def test_horizon_cuts_on_an_infeasible_horizon_end_infeasible():
    """No plan fits: the cut rounds stop after ``max_set_cut_rounds`` and the time model proves it."""
    inst = generate("A", 10, 2, seed=0).replace(depot_window=[0.0, 45.0])
    r = solve(inst, "ca", "cpsat")
    assert r.status is Status.INFEASIBLE and r.plan is None
    assert r.stats.round_kind.count("routing") <= CPSATParams().max_set_cut_rounds + 1
    few = solve(inst, "ca", "cpsat", params={"max_set_cut_rounds": 2})
    assert few.status is Status.INFEASIBLE and few.stats.round_kind.count("routing") <= 3
