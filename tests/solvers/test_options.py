"""Typed options, engine params and capabilities: a wrong option, knob or request is refused
by every engine with a SolveError that names the fix; what an engine can do, it does."""

from __future__ import annotations

import dataclasses

import pytest

from beamroute import Status, generate, solve
from beamroute.objective import Objective
from beamroute.solvers import ENGINES, SolveError, SolveOptions, Termination, registry
from beamroute.solvers.cpsat.params import CPSATParams
from beamroute.solvers.lns.params import LNSParams
from beamroute.solvers.options import load_params_toml
from beamroute.solvers.registry import params_for
from beamroute.solvers.result import Result
from conftest import line_instance


@pytest.fixture(scope="module")
def inst6():
    return generate("A", 6, 2, seed=1)


@pytest.mark.parametrize("engine", list(ENGINES))
def test_misspelt_option_is_refused_by_every_engine(inst6, engine):
    with pytest.raises(SolveError, match="did you mean 'time_limit'"):
        solve(inst6, "ca", engine, time_limt=5)


@pytest.mark.parametrize("engine", list(ENGINES))
def test_misspelt_knob_is_refused_by_every_engine(inst6, engine):
    with pytest.raises(SolveError, match="unknown .* parameter 'verbos"):
        solve(inst6, "ca", engine, params={"verbos": True})


def test_engine_knob_given_as_option_says_where_it_belongs(inst6):
    with pytest.raises(SolveError, match=r"'iterations' is a knob of the heuristic engine.*params=\{'iterations'"):
        solve(inst6, "ca", "heuristic", iterations=10)
    with pytest.raises(SolveError, match="solver 'milp' has no such knob"):
        solve(inst6, "ca", "milp", iterations=10)


def test_unknown_engine_scheme_and_objective(inst6):
    with pytest.raises(SolveError, match="unknown solver 'gurobi'"):
        solve(inst6, "ca", "gurobi")
    with pytest.raises(SolveError, match="unknown scheme 'xx'"):
        solve(inst6, "xx", "cpsat")
    with pytest.raises(SolveError, match="unknown objective 'speed'"):
        solve(inst6, "ca", "cpsat", objective="speed")
    with pytest.raises(SolveError, match="weights"):
        solve(inst6, "ca", "cpsat", objective="weighted", weights=(-1, 0))


def test_capabilities_are_enforced():
    big = generate("A", 8, 2, seed=0)
    with pytest.raises(SolveError, match="'brute' takes at most 7 visit nodes, got 8; use cpsat, milp, heuristic"):
        solve(big, "ca", "brute")
    wait = generate("A", 5, 2, seed=0, allow_wait=True)
    with pytest.raises(SolveError, match="'brute' does not solve 'ca' with waiting"):
        solve(wait, "ca", "brute")
    assert solve(wait, "cua", "brute").status is Status.OPTIMAL  # MP-CUA with waiting it can
    small = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match="'brute' runs on at most 1 thread"):
        solve(small, "ca", "brute", threads=2)
    for name in ("milp", "brute"):
        with pytest.raises(SolveError, match=f"{name!r} does not take initial routes"):
            solve(small, "ca", name, initial=[[1, 2, 3], [4, 5]])


def test_every_engine_declares_its_capabilities():
    for e in ENGINES.values():
        c = e.capabilities
        assert c.schemes and c.objectives and dataclasses.is_dataclass(e.params)
        assert e.params.engine == e.name
    assert ENGINES["cpsat"].capabilities.proves_optimality and not ENGINES["heuristic"].capabilities.proves_optimality


def test_params_type_and_range_checks():
    with pytest.raises(SolveError, match=r"iterations \(--iterations\) must be a whole number"):
        LNSParams(iterations="5")
    with pytest.raises(SolveError, match=r"iterations \(--iterations\) must be a whole number"):
        LNSParams(iterations=True)
    with pytest.raises(SolveError, match="kick must be a probability"):
        LNSParams(kick=2.0)
    with pytest.raises(SolveError, match="bound_time"):
        LNSParams(bound_time=-1.0)
    with pytest.raises(SolveError, match="lazy must be"):
        CPSATParams(lazy="sometimes")
    assert LNSParams(temperature=[0.4, 0.02]).annealing.temperature == (0.4, 0.02)  # a TOML list becomes the tuple
    blink = LNSParams(blink=0).recreate.blink
    assert blink == 0.0 and isinstance(blink, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        LNSParams().local_search.kick = 0.5  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        LNSParams().budget = None  # type: ignore[misc,assignment]


def test_params_of_another_engine_are_refused(inst6):
    with pytest.raises(SolveError, match="takes CPSATParams, got LNSParams"):
        solve(inst6, "ca", "cpsat", params=LNSParams())
    assert isinstance(params_for("heuristic", {"kick": 0.0}), LNSParams)


def test_params_from_toml(tmp_path, inst6):
    f = tmp_path / "p.toml"
    f.write_text("[heuristic]\niterations = 50\nkick = 0.0\ntemperature = [0.4, 0.02]\n\n[cpsat]\nwarm_start = false\n")
    tables = load_params_toml(f)
    h = params_for("heuristic", tables["heuristic"])
    assert (h.budget.iterations, h.local_search.kick, h.annealing.temperature) == (50, 0.0, (0.4, 0.02))
    r = solve(inst6, "ca", "heuristic", params=tables["heuristic"])
    assert r.stats.iterations == 50 and r.termination is Termination.ITERATION_LIMIT
    assert params_for("cpsat", tables["cpsat"]).warm_start is False
    f.write_text("[heuristic]\niteration = 5\n")
    with pytest.raises(SolveError, match="did you mean 'iterations'"):
        params_for("heuristic", load_params_toml(f)["heuristic"])
    f.write_text("[heuristic\n")
    with pytest.raises(SolveError, match="not valid TOML"):
        load_params_toml(f)


def test_options_dataclass_checks():
    with pytest.raises(SolveError, match="time_limit must be a positive"):
        SolveOptions(time_limit=0)
    with pytest.raises(SolveError, match="time_limit"):
        SolveOptions(time_limit=float("inf"))
    with pytest.raises(SolveError, match="threads must be"):
        SolveOptions(threads=0)
    with pytest.raises(SolveError, match="seed must be a whole number"):
        SolveOptions(seed=1.5)
    with pytest.raises(SolveError, match="max_route_duration"):
        SolveOptions(max_route_duration=float("inf"))
    with pytest.raises(SolveError, match="initial must be"):
        SolveOptions(initial=[[1.5]])
    assert SolveOptions(objective="makespan").objective == Objective("makespan")
    o = SolveOptions.build(SolveOptions(seed=3), objective="weighted", weights=(1, 0.5))
    assert o.seed == 3 and o.objective == Objective("weighted", (1.0, 0.5))


def test_result_is_keyword_only_and_frozen():
    with pytest.raises(TypeError):
        Result(Status.OPTIMAL, Termination.OPTIMAL, "ca", "x")  # type: ignore[misc]
    r = Result(status=Status.OPTIMAL, termination=Termination.OPTIMAL, scheme="ca", solver="x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.objective = 1.0  # type: ignore[misc]


def test_termination_says_why_each_engine_stopped(inst6):
    assert solve(inst6, "ca", "cpsat").termination is Termination.OPTIMAL
    assert solve(inst6, "ca", "milp").termination is Termination.OPTIMAL
    assert solve(inst6, "ca", "brute").termination is Termination.OPTIMAL
    h = solve(inst6, "ca", "heuristic", params={"iterations": 20})
    assert h.termination in (Termination.ITERATION_LIMIT, Termination.OPTIMAL)
    t = solve(inst6, "ca", "heuristic", time_limit=0.2)
    assert t.termination in (Termination.TIME_LIMIT, Termination.OPTIMAL)
    bad = line_instance([1.0, 2.0], robots=1, window=(0.0, 0.5))
    pre = solve(bad, "ca", "cpsat")
    assert pre.status is Status.INFEASIBLE and pre.termination is Termination.INFEASIBLE
    assert solve(bad, "ca", "milp", check=False).termination is Termination.INFEASIBLE


@pytest.mark.parametrize("objective", ["makespan", "weighted"])
def test_brute_optimises_every_objective(objective):
    """Enumeration now optimises the objective asked for (it used to report the travel-time
    optimum as optimal for any objective); cross-checked against the MILP and CP-SAT."""
    inst = generate("A", 5, 2, seed=3)
    kw = {"objective": objective, "weights": (1.0, 0.5)} if objective == "weighted" else {"objective": objective}
    b = solve(inst, "cua", "brute", **kw)
    assert b.status is Status.OPTIMAL and b.objective_name == objective
    for other in ("milp", "cpsat"):
        o = solve(inst, "cua", other, **kw)
        assert o.status is Status.OPTIMAL
        assert b.objective == pytest.approx(o.objective, rel=1e-6, abs=1e-6)


def test_solve_gives_the_heuristic_warm_start_only_to_engines_that_take_one():
    from beamroute.solvers.api import heuristic_warm_start, with_warm_start

    opts = SolveOptions()
    for name, e in ENGINES.items():
        given = with_warm_start(name, opts).warm_start
        assert (given is heuristic_warm_start) == e.capabilities.warm_start, name
    assert [n for n, e in ENGINES.items() if e.capabilities.warm_start] == ["cpsat"]

    def mine(instance, scheme, options, iterations):
        raise AssertionError("not called here")

    assert with_warm_start("cpsat", SolveOptions(warm_start=mine)).warm_start is mine  # the caller's stays
    with pytest.raises(SolveError, match="warm_start must be a callable"):
        SolveOptions(warm_start=3)


def test_capabilities_say_what_engine_names_used_to():
    for name, e in ENGINES.items():
        assert e.capabilities.iteration_limit == ("iterations" in e.params.knobs()), name
    assert [n for n, e in ENGINES.items() if not e.capabilities.negative_times] == ["milp"]
    assert registry.offers("heuristic", lambda c: c.iteration_limit)
    assert not registry.offers("auto", lambda c: c.iteration_limit)
    assert not registry.offers("cpsat", lambda c: c.iteration_limit)
    with pytest.raises(SolveError, match="unknown solver"):
        registry.offers("simplex", lambda c: True)
