"""The solution file (SPEC §8): write, read back, errors; the atomic writers."""

from __future__ import annotations

import json
import os
import re

import numpy as np
import pytest

from beamroute import InstanceError, Plan, generate
from beamroute.evaluate import evaluate
from beamroute.formats import (
    atomic_write_bytes,
    atomic_write_text,
    instance_to_dict,
    read_solution,
    solution_to_dict,
    write_solution,
)
from beamroute.formats.solution_json import plan_from_routes_json, routes_to_json
from beamroute.objective import Objective
from beamroute.plan import PlanError
from beamroute.solvers.result import Result, Status, Termination
from beamroute.verify.claims import claim_violations, solution_violations
from conftest import line_instance


def _result(inst, plan, scheme="cua") -> Result:
    return Result(
        status=Status.FEASIBLE,
        termination=Termination.ITERATION_LIMIT,
        scheme=scheme,
        solver="test",
        solver_version="0",
        objective=plan.travel_time(inst),
        plan=plan,
        runtime=0.25,
        message="ok",
    )


def test_routes_round_trip_and_errors():
    inst = line_instance([3.0, 5.0], robots=1)
    plan = Plan.from_routes(inst, [[2, 1]])
    back = plan_from_routes_json(routes_to_json(plan))
    assert back.routes == plan.routes and np.allclose(back.start, plan.start) and back.returns == plan.returns
    assert routes_to_json(plan) == [{"robot": 1, "nodes": [2, 1], "arrival_s": [5.0, 8.0], "return_s": 12.0}]
    with pytest.raises(PlanError, match=r"routes\[0\]"):
        plan_from_routes_json([{"nodes": [1]}])
    with pytest.raises(PlanError, match="a list"):
        plan_from_routes_json({"nodes": [1]})


def test_write_read_solution(tmp_path):
    inst = generate("A", 6, 2, seed=3)
    plan = Plan.from_routes(inst, [[1, 2, 3], [4, 5, 6]])
    ev = evaluate(inst, plan, seed=0)
    path = write_solution(tmp_path / "deep" / "s.json", inst, _result(inst, plan), ev)
    data = json.loads(path.read_text())
    assert data == solution_to_dict(inst, _result(inst, plan), ev)
    assert data["format"] == "beamroute.solution/1" and data["instance"] == instance_to_dict(inst)
    assert data["objective_name"] == "travel_time" and data["rate"]["interference"] == "all"
    assert len(data["rate"]["per_node_mbps"]) == 6 and data["collisions"] == [
        {"nodes": list(c.nodes), "robots": list(c.robots), "overlap_s": round(c.overlap, 9)} for c in ev.collisions
    ]
    sol = read_solution(path)
    assert sol.plan.routes == plan.routes and sol.scheme == "cua" and sol.status is Status.FEASIBLE
    assert sol.objective == pytest.approx(plan.travel_time(inst)) and sol.runtime == 0.25 and sol.solver == "test"
    assert instance_to_dict(sol.instance) == instance_to_dict(inst)


def test_solution_without_plan_has_no_routes(tmp_path):
    inst = generate("A", 4, 2, seed=0)
    r = Result(status=Status.INFEASIBLE, termination=Termination.INFEASIBLE, scheme="ca", solver="test")
    path = write_solution(tmp_path / "s.json", inst, r)
    sol = read_solution(path)
    assert sol.plan is None and sol.status is Status.INFEASIBLE and sol.objective is None
    assert "travel_time_s" not in sol.data and "collisions" not in sol.data


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d.update(format="beamroute.instance/1"), "format"),
        (lambda d: d.pop("instance"), "instance"),
        (lambda d: d.update(routes=[{"nodes": [1]}]), "routes[0].arrival_s"),
        (lambda d: d.update(scheme="xx"), "scheme"),
        (lambda d: d.update(status="great"), "status"),
        (lambda d: d["instance"].update(robots=0), "robots"),
    ],
)
def test_bad_solution_files_name_the_field(tmp_path, edit, field):
    inst = generate("A", 4, 2, seed=0)
    plan = Plan.from_routes(inst, [[1, 2], [3, 4]])
    data = solution_to_dict(inst, _result(inst, plan))
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InstanceError) as info:
        read_solution(path)
    assert info.value.field == field and "\n" not in str(info.value)


def test_read_solution_missing_and_not_json(tmp_path):
    with pytest.raises(InstanceError, match="no such file"):
        read_solution(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{ nope")
    with pytest.raises(InstanceError, match="not valid JSON"):
        read_solution(tmp_path / "x.json")


def test_atomic_writes_replace_whole_files_and_leave_no_temporaries(tmp_path, monkeypatch):
    target = tmp_path / "a" / "b.txt"
    atomic_write_text(target, "first\n")
    assert target.read_text() == "first\n"
    assert atomic_write_bytes(target, b"\x00second") == target and target.read_bytes() == b"\x00second"
    atomic_write_text(target, "ünïcode")
    assert target.read_bytes() == "ünïcode".encode()

    def boom(src, dst):
        raise OSError(28, "No space left on device", str(dst))

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError):
        atomic_write_text(target, "lost")
    assert target.read_bytes() == "ünïcode".encode()
    assert sorted(p.name for p in target.parent.iterdir()) == ["b.txt"]


# ------------------------------------------------------------------ strict reading, claims
def _claims_file(tmp_path, inst, result, edit=None):
    data = solution_to_dict(inst, result)
    if edit is not None:
        edit(data)
    path = tmp_path / "claims.json"
    path.write_text(json.dumps(data))
    return read_solution(path)


def test_routes_are_put_in_robot_order_and_numbers_must_be_integers_in_range():
    routes = [
        {"robot": 2, "nodes": [3], "arrival_s": [10.0], "return_s": 21.0},
        {"robot": 1, "nodes": [1, 2], "arrival_s": [3.0, 6], "return_s": 12},
    ]
    plan = plan_from_routes_json(routes, n=3, robots=2)
    assert plan.routes == ((1, 2), (3,)) and plan.start == ((3.0, 6.0), (10.0,))
    for bad, where in (
        ({"nodes": [1.9]}, "nodes[0]"),
        ({"nodes": ["1"]}, "nodes[0]"),
        ({"nodes": [4]}, "nodes[0]"),
        ({"robot": 3}, "robot"),
        ({"robot": True}, "robot"),
        ({"arrival_s": [float("nan")]}, "arrival_s"),
        ({"return_s": float("inf")}, "return_s"),
        ({"arrival_s": []}, "arrival_s"),
    ):
        r = {"robot": 1, "nodes": [1], "arrival_s": [3.0], "return_s": 7.0, **bad}
        with pytest.raises(PlanError, match=re.escape(f"'routes[0].{where}")):
            plan_from_routes_json([r], n=3, robots=2)


def test_claims_of_a_true_file_hold_and_forged_ones_are_named(tmp_path):
    inst = line_instance([3.0, 5.0, 10.0], robots=2, service=1.0)
    plan = Plan.from_routes(inst, [[1, 2], [3]])  # travel 10 + 20 = 30 s, back at 12 and 21 s
    true = Result(
        status=Status.OPTIMAL,
        termination=Termination.OPTIMAL,
        scheme="ca",
        solver="test",
        objective=30.0,
        bound=30.0,
        gap=0.0,
        plan=plan,
    )
    sol = _claims_file(tmp_path, inst, true)
    assert (sol.travel_time, sol.makespan, sol.collision_pairs) == (30.0, 21.0, None)
    assert solution_violations(sol) == [] and claim_violations(sol) == []
    cases = [
        (lambda d: d.update(objective_s=30.0 + 4e-5), "objective_s is 30.00004 but the plan's travel_time is 30"),
        (lambda d: d.update(bound_s=31.0, gap=0.0), "bound_s 31 is above the plan's travel_time 30"),
        (lambda d: d.update(bound_s=20.0, gap=1 / 3), "status 'optimal' needs a gap of at most 1e-06"),
        (lambda d: d.update(status="feasible", bound_s=20.0, gap=0.5), "gap is 0.5 but (objective − bound)/objective"),
        (lambda d: d.update(bound_s=None), "needs a gap of at most 1e-06, but the file has no bound_s"),
        (lambda d: d.update(status="error"), "status 'error' says there is no plan"),
        (lambda d: d.update(makespan_s=12.0), "makespan_s is 12 but the plan's last return is 21 s"),
        (
            lambda d: d.update(collisions=[{"nodes": [1, 3], "robots": [1, 2], "overlap_s": 1.0}]),
            "collisions lists 1 collision(s) (1–3) but the plan has 0",
        ),
    ]
    for edit, words in cases:
        problems = claim_violations(_claims_file(tmp_path, inst, true, edit))
        assert [p.kind for p in problems] and {p.kind for p in problems} == {"claim"}, words
        assert any(words in p.message for p in problems), (words, problems)
    # below the tolerances: harmless
    # (the objective's tolerance is 1e-6 relative: 30 µs at 30 s)
    for edit in (
        lambda d: d.update(objective_s=30.0 + 2.9e-5),
        lambda d: d.update(gap=4e-7),
        lambda d: d.update(status="feasible"),
        lambda d: d.update(bound_s=None, gap=None, status="feasible"),
    ):
        assert claim_violations(_claims_file(tmp_path, inst, true, edit)) == []
    # a file without routes claims no plan
    none = _claims_file(tmp_path, inst, true, lambda d: d.update(routes=[]))
    assert [p.message for p in claim_violations(none)] == [
        "status 'optimal' says there is a plan, but the file has no routes",
        "objective_s 30 is stated, but the file has no routes",
    ]


def test_the_objective_is_recomputed_with_the_files_objective_and_weights(tmp_path):
    inst = line_instance([3.0, 5.0, 10.0], robots=2, service=1.0)
    plan = Plan.from_routes(inst, [[1, 2], [3]])  # travel 30 s, makespan 21 s
    spec = Objective("weighted", (1.0, 0.5))
    r = Result(
        status=Status.FEASIBLE,
        termination=Termination.TIME_LIMIT,
        scheme="ca",
        solver="test",
        objective=spec.value(inst, plan),
        plan=plan,
        objective_spec=spec,
    )
    assert solution_to_dict(inst, r)["objective_weights"] == [1.0, 0.5]
    sol = _claims_file(tmp_path, inst, r)
    assert sol.objective_spec == spec and sol.objective == 40.5 and solution_violations(sol) == []
    assert claim_violations(_claims_file(tmp_path, inst, r, lambda d: d.update(objective_weights=[1.0, 1.0])))
    assert claim_violations(_claims_file(tmp_path, inst, r, lambda d: d.update(objective_name="makespan")))
    with pytest.raises(InstanceError, match="objective_weights"):
        _claims_file(tmp_path, inst, r, lambda d: d.pop("objective_weights"))
    with pytest.raises(InstanceError, match="objective_name"):
        _claims_file(tmp_path, inst, r, lambda d: d.update(objective_name="profit"))


def test_non_finite_numbers_are_written_as_null(tmp_path):
    inst = generate("A", 4, 2, seed=0)
    r = Result(
        status=Status.INFEASIBLE, termination=Termination.INFEASIBLE, scheme="ca", solver="test", bound=float("inf")
    )
    path = write_solution(tmp_path / "s.json", inst, r)
    assert json.loads(path.read_text())["bound_s"] is None and read_solution(path).bound is None
