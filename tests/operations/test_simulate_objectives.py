"""``simulate --objective rate_aware`` and ``--late-weight`` (soft windows): what the plans and
re-plans minimise, checked against brute (exact) on tiny instances and by hand on the
three-node instance of tests/operations/helpers.py. The soft-window shifts run on brute and on
the heuristic (the same expected numbers: optima the heuristic finds on n <= 4)."""

from __future__ import annotations

import csv

import pytest

from beamroute import generate, solve
from beamroute.cli import main
from beamroute.formats import write_instance
from beamroute.objective import Objective
from beamroute.operations import Event, ReplanError, from_plan, replan_once
from beamroute.operations.simulate import Arrival, SimParams, simulate, summary
from beamroute.solvers import SolveOptions, registry

from .helpers import small

STILL = {"travel_cv": 0.0, "service_cv": 0.0}  # nothing varies: the shift is the plan


@pytest.fixture(scope="module")
def inst4():
    # brute: the travel_time optimum is ((2, 1, 4), (3,)); rate_aware λ = 1 s/Mbit serves (1, 2, 4), (3,)
    # (487 Mbit lost to overlaps → 0, at 1.23 s more travel)
    return generate("A", 4, 2, seed=4, window_s=(0, 600), depot_window_s=(0, 600))


def _starts(out):
    return {r["node"]: (r["robot"], r["start_s"]) for r in out.services}


def test_rate_aware_plans_the_shift(inst4):
    lam = Objective("rate_aware", rate_weight=1.0)
    want = solve(inst4, "cua", "brute", objective=lam).plan
    assert want.routes != solve(inst4, "cua", "brute").plan.routes  # the objective matters here
    out = simulate(
        inst4,
        SimParams(scheme="cua", solver="brute", shift_s=600, options=SolveOptions(objective=lam), **STILL),
        seed=0,
    )
    assert _starts(out) == {
        v: (k + 1, pytest.approx(s)) for k, (r, st) in enumerate(zip(want.routes, want.start)) for v, s in zip(r, st)
    }


@pytest.mark.slow
def test_rate_aware_replans_the_shift(inst4):
    lam = Objective("rate_aware", rate_weight=1.0)
    new = Event(
        at=5.0, type="new_task", xy=(float(inst4.xy[0, 0]), float(inst4.xy[2, 1])), service=5.0, window=(5.0, 600.0)
    )
    p = SimParams(
        scheme="cua",
        solver="brute",
        shift_s=600,
        options=SolveOptions(objective=lam),
        arrivals=(Arrival(5.0, xy=new.xy, service=5.0),),
        task_window_s=595,
        **STILL,
    )
    out = simulate(inst4, p, seed=0)
    assert out.replans == 1 and not out.rejected
    # the same re-plan made by hand from the rate_aware plan, with the rate_aware objective: robot 1
    # takes the new task 5 (the travel_time re-plan of the same plan hands it to robot 2)
    plan0 = solve(inst4, "cua", "brute", objective=lam).plan
    want = replan_once(from_plan(inst4, plan0, "cua", lam), 5.0, [new], "brute").plan
    assert want.routes == ((1, 2, 5, 4), (3,))
    assert replan_once(from_plan(inst4, plan0, "cua"), 5.0, [new], "brute").plan.routes == ((1, 2, 4), (3, 5))
    assert _starts(out) == {
        v: (k + 1, pytest.approx(s)) for k, (r, st) in enumerate(zip(want.routes, want.start)) for v, s in zip(r, st)
    }


@pytest.mark.slow
def test_the_heuristic_replans_rate_aware_on_the_mixed_fleet_like_brute(inst4):
    # two arrivals, two re-plans of a residual mixed fleet: the heuristic's shift is brute's (exact)
    arr = (
        Arrival(5.0, xy=(float(inst4.xy[0, 0]), float(inst4.xy[2, 1])), service=5.0),
        Arrival(30.0, xy=(5.0, -20.0), service=5.0),
    )
    p = SimParams(
        scheme="cua",
        shift_s=600,
        options=SolveOptions(objective=Objective("rate_aware", rate_weight=1.0)),
        arrivals=arr,
        task_window_s=500,
        **STILL,
    )
    exact = simulate(inst4, SimParams(**{**p.__dict__, "solver": "brute"}), seed=0)
    heur = simulate(inst4, p, seed=0)
    assert heur.replans == exact.replans == 2 and len(heur.services) == 6
    assert _starts(heur) == {v: (k, pytest.approx(s)) for v, (k, s) in _starts(exact).items()}


@pytest.fixture
def tight():
    # node 2 at (20, 0) cannot start before 20 s; its window closes at 15 s (hard: no plan)
    return small(pairs=()).replace(windows=[[0, 1000], [0, 15], [0, 1000]])


@pytest.mark.parametrize("solver", ["brute", "heuristic"])
def test_soft_windows_give_a_late_shift_instead_of_none(tight, solver):
    p = SimParams(solver=solver, shift_s=1000, **STILL)
    with pytest.raises(ReplanError, match="no plan for the tasks known at the start"):
        simulate(tight, p, seed=0)
    out = simulate(tight, SimParams(**{**p.__dict__, "late_weight": 2.0}), seed=0)
    # brute's soft optimum (tests/operations/test_soft_windows.py): robot 1 serves 2 (at 20, 5 s late) then 1
    assert _starts(out) == {2: (1, 20.0), 1: (1, 35.0), 3: (2, 10.0)}
    s = summary(out)
    assert s["on_time_pct"] == pytest.approx(200 / 3) and s["max_late_s"] == 5.0
    assert s["mean_late_s"] == pytest.approx(5 / 3)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["brute", "heuristic"])
def test_a_late_arrival_is_served_late_not_rejected(solver):
    inst = small(pairs=())
    # at 20 s robot 2 is at (0, 5) on its way home: 7 m to the task at (0, 12), its window [20, 23]
    arr = (Arrival(20.0, xy=(0.0, 12.0), service=2.0),)
    p = SimParams(solver=solver, shift_s=1000, arrivals=arr, task_window_s=3.0, **STILL)
    hard = simulate(inst, p, seed=0)
    assert hard.rejected == [4] and summary(hard)["on_time_pct"] == 100.0
    soft = simulate(inst, SimParams(**{**p.__dict__, "late_weight": 2.0}), seed=0)
    assert soft.rejected == [] and _starts(soft)[4] == (2, pytest.approx(27.0))
    s = summary(soft)
    assert s["served"] == 4 and s["on_time_pct"] == 75.0
    assert s["max_late_s"] == pytest.approx(4.0) and s["mean_late_s"] == pytest.approx(1.0)


@pytest.mark.parametrize("solver", ["brute", "heuristic"])
def test_late_weight_on_the_command_line(tight, tmp_path, capsys, solver):
    f = tmp_path / "i.json"
    write_instance(f, tight)
    base = ["simulate", str(f), "--solver", solver, "--travel-cv", "0", "--service-cv", "0", "--no-figures"]
    assert main([*base, "--out", str(tmp_path / "hard")]) == 1
    assert "no plan for the tasks known at the start" in capsys.readouterr().err
    assert main([*base, "--late-weight", "2", "--out", str(tmp_path / "soft")]) == 0
    (row,) = csv.DictReader((tmp_path / "soft" / "summary.csv").open())
    assert float(row["on_time_pct"]) == pytest.approx(200 / 3) and float(row["max_late_s"]) == 5.0
    late = {r["node"]: float(r["late_s"]) for r in csv.DictReader((tmp_path / "soft" / "services_ca.csv").open())}
    assert late == {"1": 0.0, "2": 5.0, "3": 0.0}


@pytest.mark.parametrize(
    "args, words",
    [
        (["--late-weight", "-1"], "--late-weight"),
        (["--late-weight", "nan"], "--late-weight"),
        (["--late-weight", "inf"], "--late-weight"),
        (["--objective", "rate_aware"], "--rate-weight"),
        (["--rate-weight", "0.1"], "only with --objective rate_aware"),
        (["--objective", "rate_aware", "--rate-weight", "-1"], "--rate-weight"),
        (["--objective", "rate_aware", "--rate-weight", "inf"], "--rate-weight"),
        (["--objective", "fastest"], "--objective"),
        (["--objective", "rate_aware", "--rate-weight", "0.1", "--solver", "milp"], "does not optimise it at all"),
    ],
)
def test_bad_objective_options_exit_2(inst4, tmp_path, capsys, args, words):
    f = tmp_path / "i.json"
    write_instance(f, inst4)
    assert main(["simulate", str(f), "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1, err
    assert not (tmp_path / "o" / "summary.csv").exists()


def test_rate_aware_needs_a_network(tmp_path, capsys):
    f = tmp_path / "i.json"
    write_instance(f, small(pairs=()))
    assert (
        main(["simulate", str(f), "--out", str(tmp_path / "o"), "--objective", "rate_aware", "--rate-weight", "0.1"])
        == 2
    )
    err = capsys.readouterr().err
    assert "network" in err and err.count("\n") == 1


@pytest.fixture
def milp_without_soft_windows(monkeypatch):
    """Every engine optimises soft windows; the refusal path is checked on a milp that does not."""
    from dataclasses import replace

    e = registry.ENGINES["milp"]
    monkeypatch.setitem(registry.ENGINES, "milp", replace(e, capabilities=replace(e.capabilities, soft_windows=False)))
    return "milp"


def test_soft_windows_refused_up_front_by_an_engine_without_them(tight, tmp_path, capsys, milp_without_soft_windows):
    f = tmp_path / "i.json"
    write_instance(f, tight)
    assert (
        main(
            [
                "simulate",
                str(f),
                "--out",
                str(tmp_path / "o"),
                "--solver",
                milp_without_soft_windows,
                "--late-weight",
                "1",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "--late-weight" in err and "soft windows" in err and "brute" in err and err.count("\n") == 1


def test_an_instance_with_its_own_soft_windows_names_them(tight, tmp_path, capsys, milp_without_soft_windows):
    f = tmp_path / "i.json"
    write_instance(f, tight.replace(late_weight=[0.0, 2.0, 0.0]))
    assert main(["simulate", str(f), "--out", str(tmp_path / "o"), "--solver", milp_without_soft_windows]) == 2
    err = capsys.readouterr().err
    assert "nodes[].late_weight" in err and "--late-weight" not in err and err.count("\n") == 1
    # brute honours the file's own soft windows (--late-weight 0 keeps them): the late shift
    assert (
        main(
            [
                "simulate",
                str(f),
                "--out",
                str(tmp_path / "b"),
                "--solver",
                "brute",
                "--travel-cv",
                "0",
                "--service-cv",
                "0",
                "--no-figures",
            ]
        )
        == 0
    )
    (row,) = csv.DictReader((tmp_path / "b" / "summary.csv").open())
    assert float(row["max_late_s"]) == 5.0
