"""``generate --floor … --chargers N --battery-wh C``: chargers at the floor's charging spots,
then at the vertices nearest the depot without a task (ties by index); every robot the battery
asked for; one-line errors (exit 2) naming the option; the options need ``--floor``."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from beamroute.battery import Battery
from beamroute.cli import main
from beamroute.formats import read_instance
from beamroute.formats.floor_energy import CHARGE_RATE_W, WH_PER_M
from beamroute.formats.floor_instance import FloorOptionError, floor_instance
from beamroute.formats.floors import read_floor
from beamroute.instance_fields import InstanceWarning

ROOT = Path(__file__).resolve().parents[2]
RMF = ROOT / "examples" / "floor_rmf.yaml"
NAV2 = ROOT / "examples" / "floor_nav2.geojson"
MATRIX = ROOT / "tests" / "formats" / "data" / "floors" / "matrix_header.csv"
OFFICE = ROOT.parent / "shared" / "standards" / "open-rmf" / "office_nav.yaml"
TASKS = "pick_a1,pick_b2,pick_c1,dock_in"


def _generate(tmp_path, *extra: str, floor: Path = RMF) -> tuple[int, Path]:
    out = tmp_path / "inst.json"
    args = ["generate", "--floor", str(floor), "--robots", "2", *extra, "--out", str(out)]
    return main(args), out


def test_cli_puts_the_charging_spot_first_then_the_nearest_free_vertices(tmp_path, capsys):
    # charger_1 (vertex 0, the depot) is the floor's charging spot; then the round trips from
    # it at 1 m/s: #1 (4, 0) 8 s, #2 (10, 0) 20 s; pick_a1 at 8 s round trip holds a task
    code, out = _generate(
        tmp_path, "--tasks", TASKS, "--chargers", "3", "--charge-rate-w", "300", "--charger-capacity", "2",
        "--battery-wh", "80", "--initial-wh", "60", "--reserve-wh", "4", "--wh-per-m", "0.02",
        "--wh-per-service-s", "0.01",
    )  # fmt: skip
    assert code == 0
    assert "warning" not in capsys.readouterr().err
    inst = read_instance(out)  # the instance file carries them (formats/instance_json.py)
    assert [(c.name, c.vertex) for c in inst.chargers] == [
        ("charger charger_1", 0),
        ("charger #1", 1),
        ("charger #2", 2),
    ]
    assert [c.xy for c in inst.chargers] == [(0.0, 0.0), (4.0, 0.0), (10.0, 0.0)]
    assert {(c.rate_w, c.capacity, c.node) for c in inst.chargers} == {(300.0, 2, None)}
    assert inst.batteries == (Battery(80.0, 60.0, 4.0, 0.02, 0.01),) * 2


def test_defaults_full_battery_tenth_reserve_and_one_charger_at_the_spot():
    inst = floor_instance(read_floor(RMF), 3, tasks=TASKS.split(","), chargers=1, battery_wh=50)
    assert inst.batteries == (Battery(50.0, 50.0, 5.0, WH_PER_M, 0.0),) * 3
    (charger,) = inst.chargers
    assert (charger.name, charger.vertex, charger.rate_w, charger.capacity) == (
        "charger charger_1",
        0,
        CHARGE_RATE_W,
        1,
    )
    plain = floor_instance(read_floor(RMF), 3, tasks=TASKS.split(","))
    assert plain.batteries is None and plain.chargers == ()


def test_a_floor_without_charging_spots_ties_by_vertex_index():
    # Nav2 grid, depot node 0; round trips at 1 m/s: 3 -> 10 s, 2 and 6 -> 20 s (tie: 2 first);
    # 1 and 4 hold tasks; the depot itself holds none and is nearest
    floor = read_floor(NAV2)
    inst = floor_instance(floor, 2, tasks=["1", "4", "8"], chargers=3)
    assert [(c.name, c.vertex) for c in inst.chargers] == [("charger 0", 0), ("charger 3", 3), ("charger 2", 2)]
    # the waypoints of the drawn edge are never chargers: asking for every place there is
    every = floor_instance(floor, 2, tasks=["1", "4", "8"], chargers=6)
    assert sorted(c.vertex for c in every.chargers) == [0, 2, 3, 5, 6, 7]
    with pytest.raises(FloorOptionError) as exc:
        floor_instance(floor, 2, tasks=["1", "4", "8"], chargers=7)
    assert exc.value.field == "chargers" and "only 6 places" in exc.value.reason


def test_office_floor_uses_both_of_its_chargers_first():
    if not OFFICE.exists():
        pytest.skip("Open-RMF office floor not present")
    floor = read_floor(OFFICE)
    inst = floor_instance(floor, 2, random_tasks=5, seed=3, chargers=3)
    names = [c.name for c in inst.chargers]
    assert names[:2] == ["charger magni1_charger", "charger magni2_charger"]
    assert all(floor.charger[c.vertex] for c in inst.chargers[:2]) and not floor.charger[inst.chargers[2].vertex]


def test_same_seed_same_chargers_and_never_on_a_drawn_task():
    floor = read_floor(OFFICE if OFFICE.exists() else RMF)
    picks = []
    for seed in (1, 1, 2):
        inst = floor_instance(floor, 2, random_tasks=6, seed=seed, chargers=4, battery_wh=30)
        tasks = set(inst.travel_model.node_vertex.tolist())
        fallback = [c.vertex for c in inst.chargers if not floor.charger[c.vertex]]
        assert not tasks & set(fallback)
        picks.append([c.vertex for c in inst.chargers])
    assert picks[0] == picks[1]


def test_a_charging_spot_outside_the_cells_is_skipped():
    # one cell of side 11 m centred at (10, 6) leaves vertex 0 (charger_1, the depot) outside
    inst = floor_instance(
        read_floor(RMF), 2, tasks=["pick_a1", "pick_b2"], chargers=2, bs_xy=[[10.0, 6.0]], cell_side=11.0
    )
    assert [c.vertex for c in inst.chargers] == [1, 2]


def test_a_matrix_floor_puts_them_at_the_task_nodes_nearest_the_depot():
    # rows depot, a (10 s each way), b (20 s): a first
    inst = floor_instance(read_floor(MATRIX), 2, tasks=["b", "a"], chargers=2, battery_wh=20)
    assert [(c.name, c.node, c.vertex) for c in inst.chargers] == [("charger a", 2, None), ("charger b", 1, None)]
    with pytest.raises(FloorOptionError) as exc:
        floor_instance(read_floor(MATRIX), 2, tasks=["a", "a"], chargers=2)
    assert exc.value.field == "chargers" and "1 task rows" in exc.value.reason


def test_a_matrix_instance_file_keeps_its_chargers_at_nodes(tmp_path):
    code, out = _generate(tmp_path, "--chargers", "1", "--battery-wh", "20", floor=MATRIX)
    assert code == 0
    (charger,) = read_instance(out).chargers
    assert (charger.name, charger.node, charger.vertex) == ("charger a", 1, None)


def test_batteries_without_chargers_warn_on_stderr(tmp_path, capsys):
    code, out = _generate(tmp_path, "--tasks", TASKS, "--battery-wh", "40")
    assert code == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning")]
    assert len(err) == 1 and "no chargers" in err[0]
    with pytest.warns(InstanceWarning, match="no chargers"):
        floor_instance(read_floor(RMF), 2, tasks=["pick_a1"], battery_wh=40)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        floor_instance(read_floor(RMF), 2, tasks=["pick_a1"], battery_wh=40, chargers=1)


@pytest.mark.parametrize(
    ("extra", "flag", "words"),
    [
        (("--chargers", "-1"), "--chargers", "whole number"),
        (("--chargers", "40"), "--chargers", "only 11 places"),
        (("--chargers", "1", "--charge-rate-w", "0"), "--charge-rate-w", "positive"),
        (("--chargers", "1", "--charge-rate-w", "nan"), "--charge-rate-w", "positive"),
        (("--chargers", "1", "--charger-capacity", "0"), "--charger-capacity", "whole number"),
        (("--charge-rate-w", "300"), "--charge-rate-w", "none are asked for"),
        (("--charger-capacity", "2"), "--charger-capacity", "none are asked for"),
        (("--battery-wh", "0"), "--battery-wh", "positive"),
        (("--battery-wh", "inf"), "--battery-wh", "positive"),
        (("--battery-wh", "50", "--initial-wh", "60"), "--initial-wh", "more than"),
        (("--battery-wh", "50", "--initial-wh", "3"), "--initial-wh", "below the reserve of 5 Wh"),
        (("--battery-wh", "50", "--initial-wh", "20", "--reserve-wh", "30"), "--initial-wh", "below the reserve"),
        (("--battery-wh", "50", "--reserve-wh", "50"), "--reserve-wh", "leaves nothing"),
        (("--battery-wh", "50", "--reserve-wh", "-1"), "--reserve-wh", ">= 0"),
        (("--battery-wh", "50", "--wh-per-m", "-0.1"), "--wh-per-m", ">= 0"),
        (("--battery-wh", "50", "--wh-per-service-s", "nan"), "--wh-per-service-s", "finite"),
        (("--wh-per-m", "0.1"), "--wh-per-m", "none are given"),
        (("--initial-wh", "10"), "--initial-wh", "none are given"),
    ],
)
def test_bad_values_exit_2_with_one_line_naming_the_option(tmp_path, capsys, extra, flag, words):
    code, out = _generate(tmp_path, "--tasks", TASKS, *extra)
    assert code == 2 and not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {flag}: ") and words in err[0], err


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--chargers", "2"),
        ("--charge-rate-w", "300"),
        ("--charger-capacity", "2"),
        ("--battery-wh", "50"),
        ("--initial-wh", "40"),
        ("--reserve-wh", "5"),
        ("--wh-per-m", "0.1"),
        ("--wh-per-service-s", "0.01"),
    ],
)
def test_the_options_need_a_floor(tmp_path, capsys, flag, value):
    out = tmp_path / "inst.json"
    assert main(["generate", "-n", "4", flag, value, "--out", str(out)]) == 2 and not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {flag} needs --floor FILE (a floor's vertices to put tasks on); add it or drop {flag}"]


def test_the_chargers_are_reachable_and_keep_their_vertex_positions():
    floor = read_floor(RMF)
    inst = floor_instance(floor, 2, tasks=TASKS.split(","), chargers=5)
    for c in inst.chargers:
        assert np.allclose(c.xy, floor.xy[c.vertex]) and c.name == f"charger {floor.names[c.vertex]}"
