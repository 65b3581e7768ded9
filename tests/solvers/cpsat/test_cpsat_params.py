"""The CP-SAT engine's knobs (``CPSATParams``), its status table and its argument checks."""

import random

import pytest
from ortools.sat.python import cp_model

from beamroute import Plan, Status, generate, solve, validate
from beamroute.solvers import SolveError
from beamroute.solvers.cpsat.engine import CPSAT_STATUS
from beamroute.solvers.cpsat.params import CPSATParams
from beamroute.solvers.cpsat.repair import _Checker
from beamroute.solvers.cpsat.scaling import CHECK_TOL
from beamroute.solvers.params import MILPParams

#: every numeric knob with a value just outside its range and one just inside
RANGES = {
    "max_rounds": (0, 1),
    "linearization_level": (3, 0),
    "eager_max_pairs": (-1, 0),
    "max_set_cut_rounds": (-1, 0),
    "warm_min_n": (-1, 0),
    "repair_max_checks": (-1, 0),
    "warm_iterations": (0, 1),
    "split_max_dissolve": (0, 1),
    "set_cut_time": (-0.1, 0.0),
    "set_cut_min_s": (-0.1, 0.0),
    "warm_min_left": (-1.0, 0.0),
    "repair_max_s": (-0.1, 0.0),
    "round_min_left": (-0.1, 0.0),
    "round_margin": (-0.1, 0.0),
    "warm_max_s": (0.0, 0.1),
    "round_min_time": (0.0, 1e-4),
    "warm_frac": (0.0, 1.0),
    "repair_frac": (1.5, 1.0),
}


def test_defaults_are_the_measured_constants():
    p = CPSATParams()
    assert (p.eager_max_pairs, p.set_cut_time, p.set_cut_min_s, p.max_set_cut_rounds) == (24, 2.0, 0.01, 25)
    assert (p.warm_min_n, p.warm_min_left, p.warm_iterations, p.warm_max_s, p.warm_frac) == (10, 5.0, 500, 2.0, 0.1)
    assert (p.repair_max_s, p.repair_frac, p.repair_max_checks, p.split_max_dissolve) == (0.25, 0.1, 4000, 5)
    assert (p.round_min_left, p.round_margin, p.round_min_time) == (0.005, 0.01, 0.001)


def test_a_misspelt_param_names_the_right_one():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match="warm_start"):
        solve(inst, "ca", "cpsat", params={"warm_strat": False})
    with pytest.raises(SolveError, match="warm_start"):
        CPSATParams.from_dict({"warm_strat": False})


@pytest.mark.parametrize("name", sorted(RANGES))
def test_each_knob_is_range_checked(name):
    bad, good = RANGES[name]
    with pytest.raises(SolveError, match=name):
        CPSATParams(**{name: bad})
    assert getattr(CPSATParams(**{name: good}), name) == good


def test_knob_types_and_lazy_are_checked():
    with pytest.raises(SolveError, match="lazy"):
        CPSATParams(lazy="sometimes")
    with pytest.raises(SolveError, match="repair_max_checks"):
        CPSATParams(repair_max_checks=1.5)
    with pytest.raises(SolveError, match="warm_max_s"):
        CPSATParams(warm_max_s=float("inf"))
    assert CPSATParams(lazy="auto").lazy == "auto" and CPSATParams(lazy=False).lazy is False
    assert CPSATParams(repair_max_s=1).repair_max_s == 1.0 and CPSATParams().replace(warm_frac=0.5).warm_frac == 0.5


def test_params_object_or_mapping():
    inst = generate("A", 6, 2, seed=3)
    a = solve(inst, "ca", "cpsat", params=CPSATParams(repair=False, reversal=False))
    b = solve(inst, "ca", "cpsat", params={"repair": False, "reversal": False})
    assert a.status is b.status is Status.OPTIMAL and a.plan.routes == b.plan.routes
    with pytest.raises(SolveError, match="CPSATParams"):
        solve(inst, "ca", "cpsat", params=MILPParams())


def test_status_table_covers_every_cpsat_status():
    names = {
        cp_model.CpSolver().status_name(s)
        for s in (cp_model.OPTIMAL, cp_model.FEASIBLE, cp_model.INFEASIBLE, cp_model.MODEL_INVALID, cp_model.UNKNOWN)
    }
    assert names == set(CPSAT_STATUS)
    for with_sol, without in CPSAT_STATUS.values():
        assert isinstance(with_sol, Status) and isinstance(without, Status)
    assert CPSAT_STATUS["INFEASIBLE"][1] is Status.INFEASIBLE
    assert CPSAT_STATUS["UNKNOWN"] == (Status.FEASIBLE, Status.TIME_LIMIT_NO_SOLUTION)


def test_bad_arguments():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match="scheme"):
        solve(inst, "xx", "cpsat")
    with pytest.raises(SolveError, match="weights"):
        solve(inst, "ca", "cpsat", objective="weighted", weights=(0.0, 0.0))


@pytest.mark.parametrize("wait", [False, True])
def test_repair_checker_agrees_with_validate(wait):
    """The repair's fast check (one forward pass and overlap, ``beamroute.timing``) accepts
    exactly the plans the validator accepts, on random routes with binding windows."""
    rng = random.Random(4)
    for seed in range(12):
        inst = generate("A", 9, 3, seed=seed, allow_wait=wait).replace(depot_window=[0.0, 120.0])
        lo = [rng.uniform(0, 30) for _ in range(9)]
        inst = inst.replace(windows=[[a, a + rng.uniform(5, 80)] for a in lo])
        for scheme in ("ca", "cua"):
            chk = _Checker(inst, scheme)
            for _ in range(20):
                nodes = list(range(1, 10))
                rng.shuffle(nodes)
                routes = [nodes[:3], nodes[3:6], nodes[6:]]
                assert chk.ok(routes) == (validate(inst, Plan.from_routes(inst, routes), scheme, tol=CHECK_TOL) == [])


@pytest.mark.parametrize("extra", [{"num_workers": "x"}, {"no_such_parameter": 1}])
def test_bad_extra_cpsat_parameters_are_refused_before_solving(extra):
    """A wrong ``cpsat_params`` entry is a SolveError naming it (it was an internal error
    mid-solve), through the API and the CLI's --params file."""
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match=r"cpsat_params\["):
        solve(inst, "ca", "cpsat", params={"cpsat_params": extra})
