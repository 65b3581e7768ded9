"""The solution file (SPEC §8): write, read back, errors; the atomic writers."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from beamroute import InstanceError, Plan, generate
from beamroute.evaluate import evaluate
from beamroute.io import (
    atomic_write_bytes,
    atomic_write_text,
    instance_to_dict,
    read_solution,
    solution_to_dict,
    write_solution,
)
from beamroute.io.solution_json import plan_from_routes_json, routes_to_json
from beamroute.plan import PlanError
from beamroute.solvers.result import Result, Status, Termination
from conftest import line_instance


def _result(inst, plan, scheme="cua") -> Result:
    return Result(status=Status.FEASIBLE, termination=Termination.ITERATION_LIMIT, scheme=scheme, solver="test",
                  solver_version="0", objective=plan.travel_time(inst), plan=plan, runtime=0.25, message="ok")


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
        {"nodes": list(c.nodes), "robots": list(c.robots), "overlap_s": round(c.overlap, 9)} for c in ev.collisions]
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


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(format="beamroute.instance/1"), "format"),
    (lambda d: d.pop("instance"), "instance"),
    (lambda d: d.update(routes=[{"nodes": [1]}]), "routes[0].arrival_s"),
    (lambda d: d.update(scheme="xx"), "scheme"),
    (lambda d: d.update(status="great"), "status"),
    (lambda d: d["instance"].update(robots=0), "robots"),
])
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
