"""Solomon / VRPLIB import (issue 5)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from beamroute.instance import InstanceError
from beamroute.plan import Plan, validate
from beamroute.solvers import solve
from beamroute.solvers.result import Status
from beamroute.vrplib_io import read_solomon, read_vrplib_solution

_REPO = Path(__file__).resolve().parents[1]
_CANDIDATES = [
    _REPO / "tests" / "data" / "solomon",
    _REPO.parent / "shared" / "benchmarks" / "solomon",
    Path(os.environ.get("BEAMROUTE_SOLOMON_DIR", "/work/shared/benchmarks/solomon")),
]


def _solomon_dir() -> Path:
    for d in _CANDIDATES:
        if (d / "C201.txt").is_file():
            return d
    pytest.skip("Solomon C201 files not found (set BEAMROUTE_SOLOMON_DIR)")


@pytest.fixture(scope="module")
def c201_path() -> Path:
    return _solomon_dir() / "C201.txt"


@pytest.fixture(scope="module")
def c201(c201_path):
    return read_solomon(c201_path, robots=3)


def test_c201_parses(c201):
    inst = c201
    assert inst.n == 100 and inst.robots == 3
    assert inst.network is None and len(inst.conflicts) == 0 and inst.conflict_label == "none"
    assert inst.allow_wait is True and inst.speed == 1.0
    assert np.all(inst.service == 90)
    assert inst.depot_xy.tolist() == [40.0, 50.0]
    assert inst.depot_window.tolist() == [0.0, 3390.0]
    assert inst.windows[0].tolist() == [311.0, 471.0]  # customer 1
    assert inst.xy[0].tolist() == [52.0, 75.0]
    # travel time = unrounded Euclidean distance
    assert inst.travel[0, 1] == pytest.approx(np.hypot(12, 25))
    assert inst.name == "C201"


def test_best_known_solution_validates(c201, c201_path):
    sol = read_vrplib_solution(c201_path.with_suffix(".sol"))
    assert len(sol["routes"]) == 3 and sol["cost"] == pytest.approx(589.1)
    assert sorted(v for r in sol["routes"] for v in r) == list(range(1, 101))
    plan = Plan.from_routes(c201, sol["routes"])
    assert validate(c201, plan, "cua") == []
    assert plan.travel_time(c201) == pytest.approx(591.5566, abs=1e-3)


def test_short_heuristic_run_gives_valid_plan(c201):
    res = solve(c201, "cua", "heuristic", time_limit=3, seed=0)
    assert res.is_feasible
    assert validate(c201, res.plan, "cua") == []
    assert res.objective >= 591.5566 - 1e-3  # never below the best known
    # C201's windows are so tight that the assignment bound with window-pruned arcs is
    # already 591.5566 (the best known, unrounded): a plan at the best known is proven optimal
    assert res.bound == pytest.approx(591.5566, abs=1e-3)
    assert res.status is (Status.OPTIMAL if res.objective <= 591.5566 + 1e-3 else Status.FEASIBLE)


def test_no_wait_option(c201_path):
    inst = read_solomon(c201_path, robots=25, allow_wait=False)
    assert inst.allow_wait is False and inst.robots == 25


# ---------------------------------------------------------------- malformed files
def _lines(c201_path) -> list[str]:
    return c201_path.read_text().splitlines()


def _write(tmp_path, lines, name="bad.txt") -> Path:
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def _row_index(lines, customer: int) -> int:
    for k, line in enumerate(lines):
        parts = line.split()
        if len(parts) == 7 and parts[0] == str(customer):
            return k
    raise AssertionError(customer)


def test_missing_file(tmp_path):
    with pytest.raises(InstanceError, match="no such file"):
        read_solomon(tmp_path / "nope.txt", 3)


def test_empty_file(tmp_path):
    with pytest.raises(InstanceError, match="is empty"):
        read_solomon(_write(tmp_path, [""]), 3)


def test_not_solomon(tmp_path):
    with pytest.raises(InstanceError, match="VEHICLE"):
        read_solomon(_write(tmp_path, ["hello", "world"]), 3)


def test_bad_column_header(tmp_path, c201_path):
    lines = _lines(c201_path)
    k = next(i for i, s in enumerate(lines) if "XCOORD" in s)
    lines[k] = "CUST NO. X Y"
    with pytest.raises(InstanceError, match="column header"):
        read_solomon(_write(tmp_path, lines), 3)


def test_bad_vehicle_line(tmp_path, c201_path):
    lines = _lines(c201_path)
    k = next(i for i, s in enumerate(lines) if s.split() == ["25", "700"])
    lines[k] = "25 seven hundred"
    with pytest.raises(InstanceError, match="vehicle count"):
        read_solomon(_write(tmp_path, lines), 3)


def test_short_row(tmp_path, c201_path):
    lines = _lines(c201_path)
    k = _row_index(lines, 7)
    lines[k] = " ".join(lines[k].split()[:6])
    with pytest.raises(InstanceError, match="7 numbers"):
        read_solomon(_write(tmp_path, lines), 3)


@pytest.mark.parametrize("customer, field, value, match", [
    (3, 4, "soon", "'soon' is not a number"),
    (3, 1, "62.5", "whole number"),
    (5, 6, "0", "customer 5 has service time 0"),
    (6, 0, "60", "out of order"),
])
def test_bad_field(tmp_path, c201_path, customer, field, value, match):
    """One field of one customer row replaced: a field-naming error."""
    lines = _lines(c201_path)
    k = _row_index(lines, customer)
    parts = lines[k].split()
    parts[field] = value
    lines[k] = " ".join(parts)
    with pytest.raises(InstanceError, match=match):
        read_solomon(_write(tmp_path, lines), 3)


def test_ready_after_due(tmp_path, c201_path):
    lines = _lines(c201_path)
    k = _row_index(lines, 4)
    parts = lines[k].split()
    parts[4], parts[5] = parts[5], parts[4]
    lines[k] = " ".join(parts)
    with pytest.raises(InstanceError, match="customer 4 has ready time"):
        read_solomon(_write(tmp_path, lines), 3)


def test_depot_only(tmp_path, c201_path):
    lines = _lines(c201_path)
    k = _row_index(lines, 1)
    with pytest.raises(InstanceError, match="at least one customer"):
        read_solomon(_write(tmp_path, lines[:k]), 3)


def test_too_many_robots(c201_path):
    with pytest.raises(InstanceError, match="only 100 customers"):
        read_solomon(c201_path, 101)


def test_malformed_solution(tmp_path):
    p = tmp_path / "x.sol"
    p.write_text("Cost 12\n")
    with pytest.raises(InstanceError, match="Route"):
        read_vrplib_solution(p)
    p.write_text("Route #1: 1 2 x\nCost 12\n")
    with pytest.raises(InstanceError, match="'x' is not a customer number"):
        read_vrplib_solution(p)
