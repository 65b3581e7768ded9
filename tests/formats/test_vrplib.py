"""Solomon / VRPLIB import."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from beamroute.formats.vrplib import read_solomon, read_vrplib, read_vrplib_solution
from beamroute.instance import InstanceError
from beamroute.plan import Plan
from beamroute.solvers import solve
from beamroute.solvers.result import Status
from beamroute.verify.plan_checks import validate

_REPO = Path(__file__).resolve().parents[2]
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


@pytest.mark.slow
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


@pytest.mark.parametrize(
    "customer, field, value, match",
    [
        (3, 4, "soon", "'soon' is not a number"),
        (3, 1, "62.5", "whole number"),
        (5, 6, "0", "customer 5 has service time 0"),
        (6, 0, "60", "out of order"),
    ],
)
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


# ---------------------------------------------------------------- VRPLIB (.vrp) instances
def _vrp_text(inst, depot_at: int = 0, windows: bool = True, service: str = "section") -> str:
    """A VRPLIB file of ``inst`` (as read from Solomon): the depot as node ``depot_at + 1``."""
    rows = [(inst.xy[i], inst.windows[i], inst.service[i]) for i in range(inst.n)]
    rows.insert(depot_at, (inst.depot_xy, inst.depot_window, 0.0))
    out = [
        f"NAME : {inst.name}",
        "TYPE : VRPTW",
        f"DIMENSION : {len(rows)}",
        "EDGE_WEIGHT_TYPE : EUC_2D",
        "CAPACITY : 700",
    ]
    if service == "scalar":
        out.append(f"SERVICE_TIME : {int(inst.service[0])}")
    out.append("NODE_COORD_SECTION")
    out += [f"{i + 1} {xy[0]:g} {xy[1]:g}" for i, (xy, _, _) in enumerate(rows)]
    out += ["DEMAND_SECTION"] + [f"{i + 1} {0 if i == depot_at else 10}" for i in range(len(rows))]
    if service == "section":
        out += ["SERVICE_TIME_SECTION"] + [f"{i + 1} {s:g}" for i, (_, _, s) in enumerate(rows)]
    if windows:
        out += ["TIME_WINDOW_SECTION"] + [f"{i + 1} {tw[0]:g} {tw[1]:g}" for i, (_, tw, _) in enumerate(rows)]
    out += ["DEPOT_SECTION", str(depot_at + 1), "-1", "EOF"]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("depot_at,service", [(0, "section"), (0, "scalar"), (7, "section")])
def test_vrplib_file_reads_as_the_same_instance(tmp_path, c201, depot_at, service):
    p = tmp_path / "C201.vrp"
    p.write_text(_vrp_text(c201, depot_at, service=service))
    inst = read_vrplib(p, robots=3)
    assert inst.n == 100 and inst.name == "C201" and inst.allow_wait and inst.conflict_label == "none"
    for field in ("xy", "windows", "service", "depot_xy", "depot_window"):
        assert np.array_equal(getattr(inst, field), getattr(c201, field)), field
    assert np.array_equal(inst.travel, c201.travel)  # unrounded Euclidean although the file says EUC_2D
    # the best-known solution (VRPLIB numbering) is a valid plan of the VRPLIB-read instance
    sol = read_vrplib_solution(_solomon_dir() / "C201.sol")
    if depot_at == 0:
        plan = Plan.from_routes(inst, sol["routes"])
        assert validate(inst, plan, "cua") == []
        assert plan.travel_time(inst) == pytest.approx(591.5566, abs=1e-3)


def test_vrplib_without_windows_has_a_loose_horizon(tmp_path, c201):
    p = tmp_path / "x.vrp"
    p.write_text(_vrp_text(c201, windows=False))
    inst = read_vrplib(p, robots=1, allow_wait=False)
    one = Plan.from_routes(inst, [list(range(1, 101))])  # any single route fits the horizon
    assert validate(inst, one, "cua") == []
    assert np.all(inst.windows[:, 0] == 0) and inst.depot_window[1] == inst.windows[0, 1]


@pytest.mark.parametrize(
    "edit,field",
    [
        (
            lambda t: (
                "NAME : e\nTYPE : CVRP\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : "
                "FULL_MATRIX\nSERVICE_TIME : 5\nEDGE_WEIGHT_SECTION\n0 1 2\n1 0 1\n2 1 0\nDEPOT_SECTION\n1\n-1\nEOF\n"
            ),
            "no NODE_COORD_SECTION",
        ),
        (lambda t: t.replace("NODE_COORD_SECTION", "NODE_COORDS"), "cannot read it as a VRPLIB instance"),
        (
            lambda t: t.split("SERVICE_TIME_SECTION")[0] + "TIME_WINDOW_SECTION" + t.split("TIME_WINDOW_SECTION")[1],
            "SERVICE_TIME_SECTION",
        ),
        (lambda t: t.replace("DEPOT_SECTION\n1\n-1", "DEPOT_SECTION\n1\n2\n-1"), "DEPOT_SECTION"),
        (lambda t: t.replace("DIMENSION : 101", "DIMENSION : 99"), "DIMENSION"),
        (lambda t: t.replace("DIMENSION : 101", "DIMENSION : many"), "DIMENSION is many"),
        (lambda t: t.replace("DEPOT_SECTION\n1\n-1", "DEPOT_SECTION\n500\n-1"), "found \\[500\\]"),
        (lambda t: re.sub(r"(TIME_WINDOW_SECTION\n(?:.*\n){4})5 (\d+) (\d+)", r"\g<1>5 \3 \2", t), "ready time"),
        (lambda t: t.replace("\n3 90\n", "\n3 0\n"), "service time 0"),
        (lambda t: "", "empty"),
    ],
)
def test_vrplib_malformed(tmp_path, c201, edit, field):
    text = _vrp_text(c201)
    p = tmp_path / "bad.vrp"
    p.write_text(edit(text))
    assert p.read_text() != text
    with pytest.raises(InstanceError, match=field):
        read_vrplib(p, robots=3)


def test_cli_vrplib_format(tmp_path, c201, capsys):
    from beamroute.cli import main

    p = tmp_path / "C201.vrp"
    p.write_text(_vrp_text(c201))
    out = tmp_path / "sol.json"
    base = ["solve", str(p), "--input-format", "vrplib", "--solver", "heuristic", "--iterations", "50"]
    assert main([*base, "--robots", "3", "--json", str(out)]) == 0
    assert main(["validate", str(out)]) == 0
    capsys.readouterr()
    assert main(base) == 2  # no --robots
    err = capsys.readouterr().err
    assert "--input-format vrplib needs --robots" in err and err.count("\n") == 1
    p.write_text("NAME : x\nNODE_COORD_SECTION\n1 a b\n")
    assert main([*base, "--robots", "3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and err.count("\n") == 1 and "Traceback" not in err
