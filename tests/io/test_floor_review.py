"""Acceptance review of issue 15's floor readers: files written as independent authors would."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from beamroute.fleet import Robot
from beamroute.io.floor_instance import floor_instance
from beamroute.io.floors import FloorMatrix, read_floor
from beamroute.plan import Plan
from beamroute.plotting.page import PlanView, task_rows

M = [[0, 12, 7], [14, 0, 3], [6, 3, 0]]


@pytest.mark.parametrize("raw", [
    b"\xef\xbb\xbfname;dock;s1;s2\r\ndock;0;12;7\r\ns1;14;0;3\r\ns2;6;3;0\r\n\r\n\r\n",   # Excel, decimal-comma locale
    b"dock;s1;s2\n0;12;7\n14;0;3\n6;3;0\n",
    b"# seconds, depot first\n0\t12\t7\n14\t0\t3\n6\t3\t0\n",                            # comment line with a comma
])
def test_csv_semicolons_and_comment_first_line(tmp_path, raw):
    path = tmp_path / "times.csv"
    path.write_bytes(raw)
    floor = read_floor(path)
    assert isinstance(floor, FloorMatrix)
    assert np.array_equal(floor.matrix, np.array(M, dtype=float))


def test_csv_semicolons_with_decimal_commas(tmp_path):
    path = tmp_path / "times.csv"
    path.write_text("a;b\n0;2,5\n1,25;0\n")
    floor = read_floor(path)
    assert isinstance(floor, FloorMatrix)
    assert floor.names == ("a", "b")
    assert np.array_equal(floor.matrix, np.array([[0, 2.5], [1.25, 0]]))


def test_report_task_rows_use_each_robots_own_travel(tmp_path):
    """The report's task table: a slow robot starting away from the depot arrives when *its*
    travel says (start vertex, its speed), not at the shared instance speed from the depot."""

    floor = tmp_path / "line.yaml"
    floor.write_text("levels:\n  L1:\n    vertices:\n    - [0, 0, {name: dock, is_charger: true}]\n"
                     "    - [10, 0, {name: a}]\n    - [20, 0, {name: b}]\n"
                     "    lanes: [[0, 1], [1, 0], [1, 2], [2, 1]]\n")
    inst = floor_instance(read_floor(floor), 1, tasks=["a", "b"], seed=0, speed_mps=5.0, allow_wait=True)
    inst = dataclasses.replace(inst, fleet=(Robot(speed=1.0, start_xy=(20.0, 0.0)),))
    assert inst.robot_speed(0) == 1.0
    plan = Plan.from_routes(inst, [[2, 1]])
    rows = {r["node"]: r for r in task_rows(inst, PlanView("x", plan))}
    assert rows[2]["arrival"] == pytest.approx(0.0)           # it starts on b
    assert rows[1]["arrival"] == pytest.approx(0.0 + 5.0 + 10.0)  # b's service, then 10 m at 1 m/s


def test_tiny_cell_side_is_bad_input_not_a_memory_error(tmp_path):
    """``--cell-side 0.01`` on a 15 m floor asked for ~176,000 cells and died allocating their
    [B, B] geometry (internal error, exit 3); it is an option error naming ``--cell-side``."""
    from beamroute.io.floor_instance import FloorOptionError, hex_cover

    xy = [(0.0, 0.0), (15.0, 6.0)]
    with pytest.raises(FloorOptionError, match=r"--cell-side: 0.01 m cells would need about"):
        hex_cover(xy, 0.01)
    assert len(hex_cover(xy, 1.0)) == 50  # a sane side still works


def test_tiny_cell_side_cli_exit_2(tmp_path):
    from typer.testing import CliRunner

    from beamroute.cli.app import app

    floor = tmp_path / "f.yaml"
    floor.write_text("levels:\n  L1:\n    vertices:\n    - [0, 0, {name: dock}]\n    - [15, 6, {name: a}]\n"
                     "    lanes: [[0, 1], [1, 0]]\n")
    r = CliRunner().invoke(app, ["generate", "--floor", str(floor), "--tasks", "a", "--robots", "1",
                                 "--cell-side", "0.01", "-o", str(tmp_path / "i.json")])
    assert r.exit_code == 2
    assert "--cell-side" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize("serial", ["a/b", "../up", ".hidden", "agv 1", "x#", "c+d"])
def test_vda5050_serial_that_is_a_path_is_refused(tmp_path, serial):
    """``--serials a/b,c`` wrote ``DIR/a/b.json`` (a sub-folder; ``../x`` escaped DIR); a
    serial number may only hold VDA 5050's topic-level characters."""
    from beamroute.instance import generate
    from beamroute.io.export import write_vda5050
    from beamroute.solvers import solve

    inst = generate("A", 3, robots=2, seed=1)
    plan = solve(inst, "ca", "brute").plan
    with pytest.raises(ValueError, match=r"--serials: .* VDA 5050 does not allow"):
        write_vda5050(tmp_path / "orders", inst, plan, serials=[serial, "agv-2"])
    assert not (tmp_path / "up.json").exists() and not (tmp_path / "orders").exists()
    paths = write_vda5050(tmp_path / "orders", inst, plan, serials=["agv:1", "AGV_2.b"])
    assert [p.name for p in paths] == ["agv:1.json", "AGV_2.b.json"]
