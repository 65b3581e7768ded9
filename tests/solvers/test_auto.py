"""``solver="auto"``: the portfolio of :func:`beamroute.solvers.api.solve_auto`.

Checked against the engines named explicitly: where auto runs CP-SAT it reaches the same proven
optimum, where it cannot prove it returns the heuristic's valid plan with a bound below it and
status ``feasible``; ``optimal`` only with a proof. The progress callback is checked to leave the
engines' plans unchanged.
"""

from __future__ import annotations

import dataclasses

import pytest

from beamroute import generate, validate
from beamroute.plan import Plan
from beamroute.solvers import ProgressEvent, SolveError, SolveOptions, Status, solve
from beamroute.solvers import api as auto
from beamroute.solvers.result import Result, Termination


@pytest.fixture(scope="module")
def inst30():
    return generate("A", 30, 3, seed=1)


def test_small_instances_run_the_exact_engine_alone():
    inst = generate("A", 12, 3, seed=2)
    r = solve(inst, "ca", time_limit=30)
    ref = solve(inst, "ca", "cpsat", time_limit=30)
    assert r.solver == "auto(cpsat)" and r.status is Status.OPTIMAL
    assert r.objective == pytest.approx(ref.objective, rel=1e-9)
    assert [p.engine for p in r.stats.phases] == ["cpsat"]


def test_within_reach_the_heuristic_warm_starts_cpsat(inst30):
    r = solve(inst30, "ca", time_limit=60)
    ref = solve(inst30, "ca", "cpsat", time_limit=60)
    assert r.solver == "auto(heuristic→cpsat)" and ref.status is Status.OPTIMAL
    assert r.status is Status.OPTIMAL and r.objective == pytest.approx(ref.objective, rel=1e-6)
    assert [p.engine for p in r.stats.phases] == ["heuristic", "cpsat"]
    assert r.stats.phases[0].objective >= r.objective - 1e-9  # the exact engine starts from it
    assert validate(inst30, r.plan, "ca") == [] and r.bound <= r.objective + 1e-9


def test_beyond_reach_the_heuristic_runs_with_its_bound():
    inst = generate("B", 80, 4, seed=0)
    r = solve(inst, "ca", time_limit=1.0)
    assert r.solver == "auto(heuristic)" and r.plan is not None and validate(inst, r.plan, "ca") == []
    assert r.status in (Status.FEASIBLE, Status.OPTIMAL) and r.bound is not None and r.bound <= r.objective
    assert r.status is Status.FEASIBLE or r.gap <= 1e-6  # optimal only when the bound proves it
    assert "beyond exact proof" in r.message


@pytest.mark.slow  # 8 s, half of it column generation: enough to rise above the assignment bound under load
def test_beyond_reach_the_column_generation_bound_takes_a_share_of_the_time(monkeypatch):
    monkeypatch.setattr(auto, "AUTO_BOUND_MIN_LIMIT_S", 8.0)
    monkeypatch.setattr(auto, "AUTO_BOUND_SHARE", 0.5)
    inst = generate("A", 60, 3, seed=0)
    r = solve(inst, "ca", time_limit=12.0)  # 6 s of column generation: it converges beside two other workers
    assert solve(inst, "ca", time_limit=4.0).stats.phases[0].stats.bound.colgen is None  # below the least limit
    assert r.solver == "auto(heuristic)" and r.plan is not None
    bstats = r.stats.phases[0].stats.bound
    assert bstats.colgen is not None and bstats.colgen >= bstats.assignment - 1e-9  # never below the quick bound
    assert bstats.colgen_seconds <= auto.AUTO_BOUND_SHARE * 12.0 + 1.0
    assert auto.bound_source(r) == r.stats.bound_source == bstats.kind
    assert bstats.kind == "colgen" and r.bound == pytest.approx(bstats.colgen) and r.bound <= r.objective
    # makespan has no travel part: no column generation, the heuristic's default knobs
    m = solve(inst, "ca", objective="makespan", time_limit=2.0)
    assert m.stats.phases[0].stats.bound.colgen is None and auto.bound_source(m) == "assignment"


def test_default_time_limit_when_none_is_given(monkeypatch):
    monkeypatch.setattr(auto, "AUTO_DEFAULT_TIME_LIMIT", 0.3)
    inst = generate("B", 80, 4, seed=0)
    r = solve(inst, "ca")
    assert r.solver == "auto(heuristic)" and r.plan is not None
    assert "default time limit 0.3 s" in r.message
    # named explicitly, the heuristic keeps its own budget (iterations) without a limit
    assert "default time limit" not in solve(inst, "ca", "heuristic", params={"iterations": 5}).message


@pytest.mark.parametrize(
    "n, fields, exact",
    [
        (45, {"time_limit": 20.0}, "cpsat"),
        (45, {"time_limit": 5.0}, None),  # a short limit: n = 45 is not proven in 5 s
        (55, {"time_limit": 60.0}, None),
        (15, {"objective": "makespan"}, None),  # makespan: proven up to n ≈ 12
        (12, {"objective": "makespan"}, "cpsat"),
    ],
)
def test_choice_by_size_objective_and_limit(n, fields, exact):
    inst = generate("A", n, 3, seed=0)
    c = auto.auto_choice(inst, "ca", SolveOptions(**fields))
    assert c.exact == exact, c.reason


def test_waiting_lowers_the_reach():
    inst = generate("A", 45, 3, seed=0)
    assert auto.auto_choice(inst, "ca", SolveOptions(time_limit=60)).exact == "cpsat"
    assert auto.auto_choice(inst.replace(allow_wait=True), "ca", SolveOptions(time_limit=60)).exact is None


def _result(status, obj, bound, plan, solver="x"):
    return Result(
        status=status,
        termination=Termination.TIME_LIMIT,
        scheme="ca",
        solver=solver,
        objective=obj,
        bound=bound,
        plan=plan,
    )


def test_combine_is_honest():
    inst = generate("A", 6, 2, seed=0)
    plan = Plan.from_routes(inst, [[1, 2, 3], [4, 5, 6]])
    stats = auto.AutoStats("test")
    h = _result(Status.FEASIBLE, 10.0, 8.0, plan)
    # the exact engine found nothing better: the heuristic's plan, the larger bound, not proven
    e = _result(Status.TIME_LIMIT_NO_SOLUTION, None, 9.0, None)
    r = auto._combine(h, e, "cpsat", stats)
    assert (r.status, r.objective, r.bound, r.solver) == (Status.FEASIBLE, 10.0, 9.0, "auto(heuristic→cpsat)")
    assert r.gap == pytest.approx(0.1) and "found no better plan" in r.message
    # a bound that meets the plan proves it, whoever found it
    r = auto._combine(h, _result(Status.TIME_LIMIT_NO_SOLUTION, None, 10.0, None), "cpsat", stats)
    assert r.status is Status.OPTIMAL and r.termination is Termination.OPTIMAL
    # neither has a plan: the exact engine's status
    r = auto._combine(dataclasses.replace(h, plan=None, objective=None), e, "cpsat", stats)
    assert r.status is Status.TIME_LIMIT_NO_SOLUTION and r.plan is None


def test_params_with_auto_go_to_its_exact_engine():
    inst = generate("A", 8, 2, seed=0)
    r = solve(inst, "ca", params={"lazy": False})
    assert r.solver == "cpsat"  # as before the portfolio: the knobs belong to the engine auto resolves to
    with pytest.raises(SolveError):
        solve(inst, "ca", params={"iterations": 5})


@pytest.mark.slow
def test_progress_events_and_plans_unchanged(inst30):
    events: list[ProgressEvent] = []
    r = solve(inst30, "ca", time_limit=60, progress=events.append)
    assert r.status is Status.OPTIMAL and events
    phases = [e.phase for e in events]
    assert any(p.startswith("auto: heuristic") for p in phases) and any(p.startswith("auto: cpsat") for p in phases)
    assert all(b.elapsed >= a.elapsed - 1e-9 for a, b in zip(events, events[1:]))
    for e in events:
        assert e.bound is None or e.bound <= r.objective + 1e-6  # a bound is never above the optimum
        assert e.objective is None or e.objective >= r.objective - 1e-6
    # the callback changes nothing: same seed, same plan
    opts = {"seed": 4, "params": {"iterations": 300}}
    quiet = solve(inst30, "ca", "heuristic", **opts)
    seen: list[ProgressEvent] = []
    loud = solve(inst30, "ca", "heuristic", progress=seen.append, **opts)
    assert loud.plan.routes == quiet.plan.routes and seen and seen[-1].iterations <= 300
    assert solve(inst30, "ca", "cpsat", progress=seen.append).objective == pytest.approx(r.objective, rel=1e-6)


def test_progress_must_be_callable():
    with pytest.raises(SolveError, match="progress must be a callable"):
        SolveOptions(progress=3)


@pytest.mark.slow
@pytest.mark.parametrize("n, k, layout", [(200, 10, 1), (1000, 30, 2)])
def test_large_floors_get_a_valid_plan(n, k, layout):
    from beamroute import hex_grid

    inst = generate("B", n, k, seed=5, network=hex_grid(layout), window_s=(0.0, 7200.0), depot_window_s=(0.0, 7200.0))
    r = solve(inst, "ca", time_limit=3.0)
    assert r.solver == "auto(heuristic)" and r.plan is not None and validate(inst, r.plan, "ca") == []
    assert r.status is Status.FEASIBLE and r.bound is not None and 0 < r.bound <= r.objective


@pytest.mark.slow
def test_milp_reports_progress_from_the_highs_callback():
    inst = generate("A", 6, 2, seed=3)
    seen: list[ProgressEvent] = []
    r = solve(inst, "ca", "milp", progress=seen.append)
    assert r.status is Status.OPTIMAL and seen and all(e.phase.startswith("milp") for e in seen)
    assert all(e.bound is None or e.bound <= r.objective + 1e-6 for e in seen)
    assert solve(inst, "ca", "milp").objective == pytest.approx(r.objective, rel=1e-9)
