"""Robots that may idle (``robots_may_idle``): every engine plans them by the idle-slot
reduction, and the optimum is the best over every smaller fleet of the paper's rule."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamroute as br
from beamroute.cli import main
from beamroute.fleet import Robot
from beamroute.formats import instance_from_dict, instance_to_dict, read_solution
from beamroute.solvers import SolveError
from beamroute.solvers.idle import IDLE_SERVICE_S, slotted_routes, with_idle_slots
from beamroute.verify.plan_checks import validate
from conftest import examples


@given(
    seed=st.integers(0, 10_000),
    n=st.integers(2, 4),
    robots=st.integers(2, 4),
    scheme=st.sampled_from(["ca", "cua"]),
    objective=st.sampled_from(["travel_time", "makespan"]),
)
@settings(max_examples=examples(24), deadline=None)
def test_the_idle_optimum_is_the_best_smaller_fleet(seed, n, robots, scheme, objective):
    base = br.generate("A", nodes=n, robots=1, seed=seed, window_s=(0.0, 200.0), depot_window_s=(0.0, 200.0))
    idle = base.replace(robots=robots, robots_may_idle=True)
    got = br.solve(idle, scheme, "brute", objective=objective)
    assert got.plan is not None and validate(idle, got.plan, scheme) == []
    assert len(got.plan.routes) == robots and all(v <= n for r in got.plan.routes for v in r)
    best = min(
        r.objective
        for r in (
            br.solve(base.replace(robots=k), scheme, "brute", objective=objective) for k in range(1, min(n, robots) + 1)
        )
        if r.objective is not None
    )
    assert got.objective == pytest.approx(best, abs=1e-6)


@pytest.mark.slow
def test_every_engine_finds_the_same_idle_optimum():
    inst = br.generate("A", nodes=3, robots=3, seed=4).replace(robots=5, robots_may_idle=True)
    values = {}
    for engine in ("brute", "cpsat", "milp", "heuristic"):
        r = br.solve(
            inst, "ca", engine, objective="makespan", seed=0, **({} if engine == "heuristic" else {"time_limit": 30})
        )
        assert r.plan is not None and validate(inst, r.plan, "ca") == [], engine
        values[engine] = r.objective
    assert max(values.values()) - min(values.values()) < 1e-6, values


def test_more_robots_than_tasks_plan_and_leave_the_rest_at_the_depot(tmp_path, capsys):
    f, sol = tmp_path / "i.json", tmp_path / "s.json"
    assert main(["generate", "-n", "7", "-k", "8", "--seed", "3", "-o", str(f)]) == 2
    assert "--allow-idle" in capsys.readouterr().err  # the error says how
    assert main(["generate", "-n", "7", "-k", "8", "--seed", "3", "--allow-idle", "-o", str(f)]) == 0
    assert json.loads(f.read_text())["robots_may_idle"] is True
    assert main(["solve", str(f), "--solver", "heuristic", "--iterations", "300", "--json", str(sol)]) == 0
    s = read_solution(sol)
    assert s.plan is not None and sum(not r for r in s.plan.routes) >= 1
    assert sorted(v for r in s.plan.routes for v in r) == list(range(1, 8))
    capsys.readouterr()
    assert main(["validate", str(sol)]) == 0 and "idle (robots may idle)" in capsys.readouterr().out
    # on the paper's rule the same file is not even an instance: 8 robots for 7 tasks
    doc = json.loads(sol.read_text())
    doc["instance"].pop("robots_may_idle")
    bad = tmp_path / "p1.json"
    bad.write_text(json.dumps(doc))
    assert main(["validate", str(bad)]) == 2 and "robots" in capsys.readouterr().err


def test_an_empty_route_breaks_the_papers_rule_and_not_the_idle_one():
    inst = br.generate("A", nodes=4, robots=2, seed=5, window_s=(0.0, 300.0))
    r = br.solve(inst.replace(robots_may_idle=True), "ca", "brute")
    assert r.plan is not None and () in r.plan.routes  # travel: one robot does it all
    assert validate(inst.replace(robots_may_idle=True), r.plan, "ca") == []
    assert any("serves no node" in str(v) for v in validate(inst, r.plan, "ca"))


def test_the_flag_round_trips_and_is_absent_by_default():
    inst = br.generate("B", nodes=4, robots=2, seed=1)
    assert "robots_may_idle" not in instance_to_dict(inst)
    idle = inst.replace(robots=6, robots_may_idle=True)
    again = instance_from_dict(json.loads(json.dumps(instance_to_dict(idle))))
    assert again.robots_may_idle and again.robots == 6
    with pytest.raises(br.InstanceError, match="robots_may_idle"):
        instance_from_dict({**instance_to_dict(idle), "robots_may_idle": "yes"})


def test_slots_stand_at_the_depot_open_only_at_its_opening():
    inst = br.generate("A", nodes=5, robots=4, seed=2, allow_wait=True).replace(robots_may_idle=True)
    s = with_idle_slots(inst)
    assert (s.n, s.robots, s.robots_may_idle) == (8, 4, False)
    assert np.allclose(s.xy[5:], inst.depot_xy) and np.allclose(s.service[5:], IDLE_SERVICE_S)
    assert np.all(s.windows[5:, 0] == inst.depot_window[0]) and np.all(s.windows[5:, 1] - s.windows[5:, 0] <= 1e-3)
    assert not np.isin(np.asarray(s.conflicts), [6, 7, 8]).any()
    assert slotted_routes(((), (1, 2), (), (3, 4, 5)), 5) == ((6, 8), (1, 2), (7,), (3, 4, 5))


def test_a_fleet_starting_away_from_the_depot_is_refused():
    inst = br.generate("A", nodes=3, robots=2, seed=2)
    away = inst.replace(fleet=(Robot(), Robot(start_xy=(5.0, 5.0))), robots_may_idle=True)
    with pytest.raises(SolveError, match="robots_may_idle"):
        br.solve(away, "ca", "brute")


@pytest.mark.slow
def test_a_large_idle_fleet_never_waits_through_the_depot():
    """Under no-wait a slot in mid-route would be a detour that lets a robot wait; the slots'
    window forbids it, so the makespan plan of 20 robots on 16 tasks validates after the slots go."""
    inst = br.generate("A", nodes=16, robots=3, seed=7).replace(robots=20, robots_may_idle=True)
    r = br.solve(inst, "ca", "heuristic", objective="makespan", seed=1, params={"iterations": 2000})
    assert r.plan is not None and validate(inst, r.plan, "ca") == []
