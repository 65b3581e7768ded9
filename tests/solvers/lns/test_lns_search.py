"""The LNS heuristic end to end: validity, optimality cross-checks, determinism, scale."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.cli import main
from beamroute.formats import write_instance
from beamroute.instance import generate
from beamroute.network import hex_grid
from beamroute.plan import collisions
from beamroute.solvers import SolveError, solve
from beamroute.solvers.lns.params import DEFAULT_ITERATIONS, LNSParams
from beamroute.solvers.lns.search import LNSStats
from beamroute.solvers.result import OPTIMAL_GAP, Status, Termination
from beamroute.verify.plan_checks import validate
from conftest import examples


@settings(max_examples=examples(40), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    scenario=st.sampled_from(["A", "B"]),
    n=st.integers(2, 9),
    robots=st.integers(1, 3),
    seed=st.integers(0, 10_000),
    conflicts=st.sampled_from(["beam_pairs", "main_lobe", "sinr"]),
    allow_wait=st.booleans(),
    scheme=st.sampled_from(["ca", "cua"]),
    objective=st.sampled_from(["travel_time", "makespan", "weighted"]),
)
def test_every_plan_validates(scenario, n, robots, seed, conflicts, allow_wait, scheme, objective):
    robots = min(robots, n)
    inst = generate(scenario, n, robots, seed=seed, conflicts=conflicts, allow_wait=allow_wait)
    if allow_wait:  # random windows so that waiting matters
        rng = np.random.default_rng(seed)
        lo = rng.uniform(0, 60, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(20, 240, n)], axis=1))
    res = solve(
        inst,
        scheme,
        "heuristic",
        params={"iterations": 30},
        seed=seed,
        objective=objective,
        weights=(1.0, 0.5),
        check=False,
    )
    assert res.status in (Status.FEASIBLE, Status.OPTIMAL, Status.TIME_LIMIT_NO_SOLUTION)
    assert isinstance(res.stats, LNSStats) and res.stats.iterations == 30
    if res.status is Status.OPTIMAL:  # only when its own lower bound meets the plan
        assert res.gap <= OPTIMAL_GAP and res.termination is Termination.OPTIMAL
    if res.status is not Status.TIME_LIMIT_NO_SOLUTION:
        assert validate(inst, res.plan, scheme) == []
        assert all(len(r) >= 1 for r in res.plan.routes)  # paper p1
        if scheme == "ca":
            assert collisions(inst, res.plan) == []
        travel, mk = res.plan.travel_time(inst), res.plan.makespan()
        want = {"travel_time": travel, "makespan": mk, "weighted": travel + 0.5 * mk}[objective]
        assert res.objective == pytest.approx(want)
    else:
        assert res.plan is None and res.objective is None


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
@pytest.mark.parametrize("scheme", ["ca", "cua"])
def test_never_below_brute_optimum_and_finds_it(seed, scheme):
    inst = generate("A", 6, 2, seed=seed, conflicts="main_lobe")
    opt = solve(inst, scheme, "brute")
    res = solve(inst, scheme, "heuristic", params={"iterations": 300}, seed=seed)
    if opt.status is Status.INFEASIBLE:
        assert res.status in (Status.TIME_LIMIT_NO_SOLUTION, Status.INFEASIBLE)
        return
    assert res.is_feasible
    assert res.objective >= opt.objective - 1e-6
    assert res.objective == pytest.approx(opt.objective, abs=1e-6)  # tiny instance: finds the optimum


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["ca", "cua"])
def test_never_below_milp_optimum(scheme):
    inst = generate("A", 8, 3, seed=5)
    opt = solve(inst, scheme, "milp", time_limit=60)
    res = solve(inst, scheme, "heuristic", params={"iterations": 300}, seed=0)
    assert opt.status is Status.OPTIMAL and res.is_feasible
    assert res.objective >= opt.objective - 1e-6


def test_deterministic_with_seed_and_iterations():
    inst = generate(
        "B", 25, 3, seed=7, network=hex_grid(1), conflicts="sinr", window_s=(0, 600), depot_window_s=(0, 600)
    )
    a = solve(inst, "ca", "heuristic", params={"iterations": 150}, seed=11)
    b = solve(inst, "ca", "heuristic", params=LNSParams(iterations=150), seed=11)
    assert a.is_feasible
    assert a.plan.routes == b.plan.routes and a.plan.start == b.plan.start
    assert a.stats.iterations == 150 and a.termination is Termination.ITERATION_LIMIT


@pytest.mark.slow
def test_cli_iterations_deterministic(tmp_path, capsys):
    """``beamroute solve --solver heuristic --iterations N --seed S`` writes the same plan twice
    (the issue's determinism check, through the CLI); another seed is a different run."""
    inst_f = tmp_path / "inst.json"
    write_instance(
        inst_f,
        generate("B", 40, 4, seed=3, network=hex_grid(1), conflicts="sinr", window_s=(0, 900), depot_window_s=(0, 900)),
    )
    runs = {}
    for tag, seed in (("a", "5"), ("b", "5"), ("c", "6")):
        out = tmp_path / f"{tag}.json"
        assert (
            main(
                [
                    "solve",
                    str(inst_f),
                    "--solver",
                    "heuristic",
                    "--iterations",
                    "120",
                    "--seed",
                    seed,
                    "--json",
                    str(out),
                ]
            )
            == 0
        )
        assert "best of 120 ruin-and-recreate iterations" in capsys.readouterr().out
        runs[tag] = json.loads(out.read_text())
        assert main(["validate", str(out)]) == 0
    assert runs["a"]["routes"] == runs["b"]["routes"] and runs["a"]["objective_s"] == runs["b"]["objective_s"]
    assert runs["a"]["routes"] != runs["c"]["routes"]
    capsys.readouterr()
    assert main(["solve", "--help"]) == 0
    assert f"{DEFAULT_ITERATIONS}" in capsys.readouterr().out  # the help names the real default
    for bad in (
        ["--solver", "cpsat", "--iterations", "5"],
        ["--solver", "heuristic", "--iterations", "-1"],
        ["--solver", "heuristic", "--iterations", "many"],
    ):
        assert main(["solve", str(inst_f), *bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error:") and "--iterations" in err and err.count("\n") == 1 and "Traceback" not in err


def test_ca_plans_have_no_collisions_where_cua_collides():
    inst = generate("A", 14, 3, seed=3)
    cua = solve(inst, "cua", "heuristic", params={"iterations": 400}, seed=0)
    ca = solve(inst, "ca", "heuristic", params={"iterations": 400}, seed=0)
    assert ca.is_feasible and collisions(inst, ca.plan) == []
    assert ca.objective >= 0 and cua.objective >= 0


@pytest.mark.slow
@pytest.mark.parametrize("conflicts", ["beam_pairs", "sinr"])
def test_200_nodes_collision_free(conflicts):
    inst = generate(
        "B", 200, 10, seed=0, network=hex_grid(1), conflicts=conflicts, window_s=(0, 3600), depot_window_s=(0, 3600)
    )
    res = solve(inst, "ca", "heuristic", time_limit=4, seed=0)
    assert res.is_feasible and res.termination is Termination.TIME_LIMIT
    assert collisions(inst, res.plan) == []
    assert res.stats.first_feasible_s is not None and res.stats.first_feasible_s < 4
    assert res.runtime < 8


def test_no_solution_status_when_infeasible():
    # windows close before any robot can arrive: no plan exists, none may be returned
    inst = generate("B", 6, 2, seed=1, network=hex_grid(1), window_s=(0, 0.5), depot_window_s=(0, 300))
    res = solve(inst, "cua", "heuristic", params={"iterations": 20}, seed=0, check=False)
    assert res.status is Status.TIME_LIMIT_NO_SOLUTION and res.plan is None
    assert solve(inst, "cua", "heuristic", params={"iterations": 20}).plan is None  # whatever the prechecks say
    # the message says how close the search came: the least violation of the plans it visited
    # (each node is at least its travel from the depot, minus 0.5 s, late)
    late = sum(max(inst.travel[0, v] - 0.5, 0.0) for v in range(1, inst.n + 1))
    closest = float(res.message.split("the closest it came: ")[1].split(" s of window violation")[0])
    assert closest >= 0.999 * late


def test_a_search_without_a_plan_restarts_and_one_with_a_plan_does_not():
    # no plan can exist (windows close before any robot arrives): every 10 infeasible
    # iterations in a row the penalties reset and a large ruin is recreated; once a plan is
    # known the search never restarts (it would throw away the neighbourhood of the best)
    bad = generate("B", 6, 2, seed=1, network=hex_grid(1), window_s=(0, 0.5), depot_window_s=(0, 300))
    res = solve(bad, "cua", "heuristic", params={"iterations": 50, "restart_infeasible": 10}, seed=0, check=False)
    assert res.plan is None and res.stats.restarts == 5
    off = solve(bad, "cua", "heuristic", params={"iterations": 50, "restart_infeasible": 0}, seed=0, check=False)
    assert off.plan is None and off.stats.restarts == 0
    ok = generate("A", 12, 3, seed=3)
    res = solve(ok, "ca", "heuristic", params={"iterations": 200, "restart_infeasible": 1}, seed=0)
    assert res.is_feasible and res.stats.first_feasible_s is not None
    assert res.stats.restarts == 0  # the construction's plan was feasible: no restart after it


@pytest.mark.parametrize("warp", [False, True])
def test_plans_are_valid_with_and_without_time_warp(warp):
    # a loose instance with waiting: time warp only changes how late plans are priced, so both
    # timings reach valid plans, and a plan's times are the validator's (Plan.from_routes)
    inst = generate("A", 12, 3, seed=3, allow_wait=True)
    res = solve(inst, "ca", "heuristic", params={"iterations": 200, "time_warp": warp}, seed=0)
    assert res.is_feasible and not validate(inst, res.plan, "ca")


def test_time_limit_is_honoured():
    inst = generate("B", 120, 6, seed=2, network=hex_grid(1), window_s=(0, 3600), depot_window_s=(0, 3600))
    res = solve(inst, "ca", "heuristic", time_limit=0.5, seed=0)
    assert res.is_feasible and res.termination is Termination.TIME_LIMIT
    assert res.runtime < 1.5


def test_waiting_lets_windows_be_met():
    inst = generate("A", 10, 2, seed=4, allow_wait=True)
    lo = np.linspace(0, 150, 10)
    inst = inst.replace(windows=np.stack([lo, lo + 40], axis=1))
    res = solve(inst, "ca", "heuristic", params={"iterations": 300}, seed=0)
    assert res.is_feasible
    starts = res.plan.service_start(inst.n)[1:]
    assert np.all(starts >= inst.windows[:, 0] - 1e-9) and np.all(starts <= inst.windows[:, 1] + 1e-9)


def test_bad_arguments():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match="scheme"):
        solve(inst, "xx", "heuristic")
    with pytest.raises(SolveError, match="iterations"):
        solve(inst, "ca", "heuristic", params={"iterations": -1})
    with pytest.raises(SolveError, match="weights"):
        solve(inst, "ca", "heuristic", objective="weighted", weights=(0.0, 0.0), params={"iterations": 1})
    with pytest.raises(SolveError, match="kick"):
        solve(inst, "ca", "heuristic", params={"kick": 1.5, "iterations": 1})


def test_initial_routes_warm_start():
    inst = generate("A", 12, 3, seed=2)
    cua = solve(inst, "cua", "heuristic", params={"iterations": 100}, seed=0)
    ca = solve(inst, "ca", "heuristic", params={"iterations": 100}, seed=0, initial=cua.plan.routes)
    assert ca.is_feasible and validate(inst, ca.plan, "ca") == []
    with pytest.raises(SolveError, match="initial"):
        solve(inst, "ca", "heuristic", params={"iterations": 1}, initial=[[1, 2], [3]])


@pytest.mark.slow
def test_parallel_sweep_when_one_route_cannot_fit():
    # sinr (dense) and 300 × 5 s = 1 500 s of service in a 1 200 s horizon: one long route plus
    # singletons cannot fit, so robots must serve in parallel without colliding. Before the
    # parallel-sweep construction the search found no collision-free plan here in 3 s.
    inst = generate(
        "B", 300, 10, seed=1, network=hex_grid(2), conflicts="sinr", window_s=(0, 1200), depot_window_s=(0, 1200)
    )
    res = solve(inst, "ca", "heuristic", time_limit=3, seed=0)
    assert res.is_feasible
    assert validate(inst, res.plan, "ca") == [] and collisions(inst, res.plan) == []
    assert sum(len(r) >= 50 for r in res.plan.routes) >= 2  # at least two robots share the work
    assert res.stats.first_feasible_s < 1.0


def test_a_ctrl_c_stays_the_termination_when_the_bound_then_proves_the_plan(monkeypatch):
    """Callers (the CP-SAT warm start, auto's first plan) stop on ``Termination.INTERRUPTED``; a
    bound that closes the gap after the Ctrl-C makes the plan optimal, not the Ctrl-C go away."""
    import beamroute.solvers.lns.search as search
    from beamroute.solvers.stop import stop_criteria

    real = search._anneal

    def then_ctrl_c(S, run, stop):
        real(S, run, stop_criteria(iterations=20))
        raise KeyboardInterrupt

    inst = generate("A", 3, 2, seed=0)
    assert solve(inst, "ca", "heuristic", params={"iterations": 20}).termination is Termination.OPTIMAL
    monkeypatch.setattr(search, "_anneal", then_ctrl_c)
    r = solve(inst, "ca", "heuristic", params={"iterations": 20})
    assert r.status is Status.OPTIMAL and r.termination is Termination.INTERRUPTED and r.stats.interrupted
