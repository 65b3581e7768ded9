"""The instance file's batteries and chargers (docs/formats.md, "Batteries and charging"):
``robot_defaults.battery``, ``fleet[k].battery``, ``chargers``; round trips under every travel
model, the defaults, and one error per malformed part naming its field (API and CLI)."""

import copy
import json
import warnings
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamroute as br
from beamroute.battery import Battery, Charger
from beamroute.cli import main
from beamroute.formats import instance_from_dict, instance_to_dict
from beamroute.instance import InstanceError
from conftest import examples

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
GRAPH = json.loads((EXAMPLES / "travel_graph.json").read_text())
MATRIX = json.loads((EXAMPLES / "travel_matrix.json").read_text())
BASE = instance_to_dict(br.generate("A", nodes=5, robots=2, seed=2))
CELL = {"capacity_wh": 100.0, "wh_per_m": 0.1}


def _doc(base: dict = BASE, **fields: object) -> dict:
    doc = copy.deepcopy(base)
    doc.update(copy.deepcopy(fields))
    return doc


def _read(doc: dict) -> br.Instance:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every field is known: nothing is ignored
        return instance_from_dict(json.loads(json.dumps(doc)))


def _round_trips(doc: dict) -> dict:
    """The written document of ``doc``, which reads back to itself."""
    written = instance_to_dict(_read(doc))
    again = instance_to_dict(_read(written))
    assert again == written
    return written


# ------------------------------------------------------------------ round trips
def test_a_file_without_the_fields_keeps_its_meaning_and_is_written_without_them():
    inst = _read(BASE)
    assert inst.batteries is None and inst.chargers == ()
    assert instance_to_dict(inst) == BASE


def test_euclidean_round_trip_with_point_and_node_chargers():
    doc = _doc(
        robot_defaults={"battery": {**CELL, "reserve_wh": 10.0, "wh_per_service_s": 0.01}},
        chargers=[
            {"name": "dock", "xy_m": [1.0, -2.0], "rate_w": 400, "capacity": 2},
            {"at_node": 3, "rate_w": 250.5, "conflicts_with": [4, 1]},
        ],
    )
    inst = _read(doc)
    b = Battery(100.0, 100.0, 10.0, 0.1, 0.01)
    assert inst.batteries == (b, b)
    dock, at3 = inst.chargers
    assert dock == Charger("dock", (1.0, -2.0), 400.0, 2)
    assert at3.name == "charger 2" and at3.node == 3 and at3.vertex is None and at3.capacity == 1
    assert at3.xy == tuple(inst.xy[2]) and at3.conflicts == (1, 4)
    written = _round_trips(doc)
    assert written["robot_defaults"] == {
        "battery": {**CELL, "initial_wh": 100.0, "reserve_wh": 10.0, "wh_per_service_s": 0.01}
    }
    assert written["chargers"] == [
        {"name": "dock", "xy_m": [1.0, -2.0], "rate_w": 400.0, "capacity": 2},
        {"name": "charger 2", "at_node": 3, "rate_w": 250.5, "capacity": 1, "conflicts_with": [1, 4]},
    ]
    assert "fleet" not in written
    assert _read(written).chargers == inst.chargers and _read(written).batteries == inst.batteries


def test_a_charger_without_a_queue_is_written_so_and_the_default_is_not():
    doc = _doc(
        robot_defaults={"battery": CELL},
        chargers=[{"at_node": 1, "rate_w": 10, "queue": False}, {"at_node": 2, "rate_w": 10, "queue": True}],
    )
    a, b = _read(doc).chargers
    assert a.queue is False and b.queue is True and Charger("x", (0.0, 0.0), 1.0).queue is True
    assert [ch.get("queue") for ch in _round_trips(doc)["chargers"]] == [False, None]


def test_nodes_by_name():
    doc = _doc(chargers=[{"at_node": "pick-2", "rate_w": 100, "conflicts_with": ["pick-4", 5]}])
    doc["nodes"][1]["name"] = "pick-2"
    doc["nodes"][3]["name"] = "pick-4"
    (ch,) = _read(doc).chargers
    assert ch.node == 2 and ch.conflicts == (4, 5)
    assert _round_trips(doc)["chargers"][0]["at_node"] == 2  # written as the number


def test_graph_round_trip_with_vertex_point_and_node_chargers():
    doc = _doc(
        GRAPH,
        robot_defaults={"battery": CELL},
        chargers=[
            {"name": "dock charger", "vertex": "dock", "rate_w": 300},
            {"name": "by point", "xy_m": [0.0, 10.0], "rate_w": 300},  # vertex D's position
            {"name": "by index", "vertex": 3, "rate_w": 300},
            {"name": "at B", "at_node": 1, "rate_w": 300},
        ],
    )
    inst = _read(doc)
    dock, point, index, at_b = inst.chargers
    assert dock.vertex == 0 and dock.xy == (0.0, 0.0) and dock.node is None
    assert point.vertex == 3 and point.xy == (0.0, 10.0)
    assert index.vertex == 3
    assert at_b.node == 1 and at_b.xy == (20.0, 0.0)
    written = _round_trips(doc)
    assert [c.get("vertex") for c in written["chargers"]] == ["dock", "D", "D", None]
    assert written["chargers"][3]["at_node"] == 1
    assert _read(written).chargers == inst.chargers


def test_matrix_takes_chargers_at_nodes():
    doc = _doc(MATRIX, robot_defaults={"battery": CELL}, chargers=[{"at_node": 2, "rate_w": 600}])
    (ch,) = _read(doc).chargers
    assert ch.node == 2 and ch.xy == (10.0, 10.0)
    assert _round_trips(doc)["chargers"] == [{"name": "charger 1", "at_node": 2, "rate_w": 600.0, "capacity": 1}]


# ------------------------------------------------------------------ batteries: defaults and overrides
def test_battery_defaults():
    (b, _) = _read(_doc(robot_defaults={"battery": CELL})).batteries
    assert b == Battery(capacity_wh=100.0, initial_wh=100.0, reserve_wh=0.0, wh_per_m=0.1, wh_per_service_s=0.0)


def test_robot_defaults_apply_to_every_robot_without_a_fleet():
    inst = _read(_doc(robot_defaults={"battery": CELL}, robots=3, nodes=BASE["nodes"]))
    assert inst.batteries is not None and len(inst.batteries) == 3 and len(set(inst.batteries)) == 1


def test_a_robot_overrides_the_default_or_has_no_limit():
    own = {"capacity_wh": 50, "wh_per_m": 0.2, "initial_wh": 40}
    doc = _doc(
        robots=3,
        robot_defaults={"battery": CELL},
        fleet=[{"name": "a"}, {"battery": own}, {"battery": None}],
    )
    inst = _read(doc)
    default = Battery(100.0, 100.0, 0.0, 0.1, 0.0)
    assert inst.batteries == (default, Battery(50.0, 40.0, 0.0, 0.2, 0.0), None)
    written = _round_trips(doc)
    assert "robot_defaults" not in written  # robots differ: each robot's own battery
    assert [rob.get("battery", {}).get("capacity_wh") for rob in written["fleet"]] == [100.0, 50.0, None]
    assert written["fleet"][0]["name"] == "a"
    assert _read(written).batteries == inst.batteries


def test_a_battery_in_the_fleet_alone():
    doc = _doc(fleet=[{}, {"battery": CELL}])
    inst = _read(doc)
    assert inst.batteries == (None, Battery(100.0, 100.0, 0.0, 0.1, 0.0))
    assert _round_trips(doc)["fleet"] == [
        {},
        {"battery": {**CELL, "initial_wh": 100.0, "reserve_wh": 0.0, "wh_per_service_s": 0.0}},
    ]


def test_no_battery_anywhere_is_no_battery_model():
    inst = _read(_doc(robot_defaults={"battery": None}, fleet=[{"battery": None}, {}]))
    assert inst.batteries is None
    assert "robot_defaults" not in instance_to_dict(inst)


def test_the_same_battery_for_every_robot_is_written_as_the_default():
    doc = _doc(fleet=[{"battery": CELL}, {"battery": CELL, "speed_mps": 3.0}])
    written = _round_trips(doc)
    assert written["fleet"] == [{}, {"speed_mps": 3.0}] and written["robot_defaults"]["battery"]["capacity_wh"] == 100.0


batteries = st.one_of(
    st.none(),
    st.builds(
        lambda cap, frac_init, frac_res, per_m, per_s: Battery(
            cap, cap * max(frac_init, frac_res), cap * frac_res, per_m, per_s
        ),
        st.floats(0.5, 1e4),
        st.floats(0, 1),
        st.floats(0, 0.9),
        st.floats(0, 10),
        st.floats(0, 1),
    ),
)


@given(bats=st.lists(batteries, min_size=2, max_size=2), fleet=st.booleans())
@settings(max_examples=examples(40), deadline=None)
def test_batteries_round_trip(bats, fleet):
    inst = _read(BASE).replace(batteries=tuple(bats), fleet=(br.Robot(), br.Robot(name="b")) if fleet else None)
    doc = json.loads(json.dumps(instance_to_dict(inst)))
    back = _read(doc)
    assert back.batteries == inst.batteries
    assert instance_to_dict(back) == doc


# ------------------------------------------------------------------ errors
def _charger(**keys: object) -> dict:
    return _doc(chargers=[{"at_node": 1, "rate_w": 100}, {"rate_w": 100, **keys}])


BAD = [
    # robot_defaults
    (_doc(robot_defaults=[CELL]), "robot_defaults"),
    (_doc(robot_defaults={"battery": CELL, "speed_mps": 2}), "robot_defaults.speed_mps"),
    (_doc(robot_defaults={"battery": 100}), "robot_defaults.battery"),
    (_doc(robot_defaults={"battery": {"capacity_wh": 100}}), "robot_defaults.battery.wh_per_m"),
    (_doc(robot_defaults={"battery": {**CELL, "volts": 24}}), "robot_defaults.battery.volts"),
    (_doc(robot_defaults={"battery": {**CELL, "capacity_wh": 0}}), "robot_defaults.battery.capacity_wh"),
    (_doc(robot_defaults={"battery": {**CELL, "wh_per_m": -1}}), "robot_defaults.battery.wh_per_m"),
    (_doc(robot_defaults={"battery": {**CELL, "initial_wh": 200}}), "robot_defaults.battery.initial_wh"),
    (_doc(robot_defaults={"battery": {**CELL, "reserve_wh": 100}}), "robot_defaults.battery.reserve_wh"),
    (_doc(robot_defaults={"battery": {**CELL, "wh_per_service_s": "1"}}), "robot_defaults.battery.wh_per_service_s"),
    # fleet[k].battery
    (_doc(fleet=[{}, {"battery": {"wh_per_m": 1}}]), "fleet[1].battery.capacity_wh"),
    (_doc(fleet=[{"battery": [100, 0.1]}, {}]), "fleet[0].battery"),
    (_doc(fleet=[{}, {"battery": {**CELL, "initial_wh": 5, "reserve_wh": 10}}]), "fleet[1].battery.initial_wh"),
    # chargers
    (_doc(chargers={"at_node": 1, "rate_w": 100}), "chargers"),
    (_doc(chargers=["dock"]), "chargers[0]"),
    (_charger(), "chargers[1]"),
    (_charger(at_node=1, xy_m=[0, 0]), "chargers[1].xy_m"),
    (_charger(at_node=1, volts=48), "chargers[1].volts"),
    (_charger(at_node=0), "chargers[1].at_node"),
    (_charger(at_node=6), "chargers[1].at_node"),
    (_charger(at_node=1.5), "chargers[1].at_node"),
    (_charger(at_node="nowhere"), "chargers[1].at_node"),
    (_charger(xy_m=[1.0]), "chargers[1].xy_m"),
    (_charger(xy_m=["a", "b"]), "chargers[1].xy_m"),
    (_charger(vertex="dock"), "chargers[1].vertex"),  # euclidean: no lane graph
    (_doc(chargers=[{"at_node": 1}]), "chargers[0].rate_w"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 0}]), "chargers[0].rate_w"),
    (_doc(chargers=[{"at_node": 1, "rate_w": True}]), "chargers[0].rate_w"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 10, "capacity": 0}]), "chargers[0].capacity"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 10, "capacity": 1.5}]), "chargers[0].capacity"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 10, "name": 3}]), "chargers[0].name"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 10, "queue": "yes"}]), "chargers[0].queue"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 10, "queue": 0}]), "chargers[0].queue"),
    (_doc(chargers=[{"at_node": 1, "rate_w": 10, "name": ""}]), "chargers[0].name"),
    (_charger(at_node=2, name="charger 1"), "chargers[1].name"),  # the first one's default name
    (_charger(at_node=2, conflicts_with=3), "chargers[1].conflicts_with"),
    (_charger(at_node=2, conflicts_with=[1, 9]), "chargers[1].conflicts_with[1]"),
    (_charger(at_node=2, conflicts_with=["nowhere"]), "chargers[1].conflicts_with[0]"),
    (_doc(MATRIX, chargers=[{"xy_m": [0.0, 0.0], "rate_w": 10}]), "chargers[0].xy_m"),
    (_doc(MATRIX, chargers=[{"vertex": 0, "rate_w": 10}]), "chargers[0].vertex"),
    (_doc(GRAPH, chargers=[{"vertex": "nowhere", "rate_w": 10}]), "chargers[0].vertex"),
    (_doc(GRAPH, chargers=[{"vertex": 9, "rate_w": 10}]), "chargers[0].vertex"),
    (_doc(GRAPH, chargers=[{"vertex": [0], "rate_w": 10}]), "chargers[0].vertex"),
    (_doc(GRAPH, chargers=[{"xy_m": [5.0, 5.0], "rate_w": 10}]), "chargers[0].xy_m"),  # no vertex there
]


@pytest.mark.parametrize(("doc", "field"), BAD, ids=[f"{k}-{f}" for k, (_, f) in enumerate(BAD)])
def test_a_malformed_field_is_named(doc, field):
    with pytest.raises(InstanceError) as exc:
        _read(doc)
    assert exc.value.field == field, str(exc.value)
    msg = str(exc.value)
    assert msg.startswith(f"instance field '{field}': ") and "\n" not in msg


def test_named_errors_say_the_fix():
    def reason(doc: dict) -> str:
        with pytest.raises(InstanceError) as exc:
            _read(doc)
        return exc.value.reason

    assert "at_node" in reason(_doc(MATRIX, chargers=[{"xy_m": [0.0, 0.0], "rate_w": 10}]))
    assert "give exactly one of at_node" in reason(_charger())
    assert "no node has that name" in reason(_charger(at_node="nowhere"))
    assert "known vertices" in reason(_doc(GRAPH, chargers=[{"vertex": "nowhere", "rate_w": 10}]))


# ------------------------------------------------------------------ the CLI
BAD_FILES = {  # the file, the field its one line names
    "robot_defaults": (
        _doc(robot_defaults={"battery": {"capacity_wh": -1, "wh_per_m": 0.1}}),
        "robot_defaults.battery.capacity_wh",
    ),
    "fleet": (_doc(fleet=[{}, {"battery": {"capacity_wh": 10}}]), "fleet[1].battery.wh_per_m"),
    "chargers": (_charger(at_node=1, xy_m=[0, 0]), "chargers[1].xy_m"),
    "matrix": (_doc(MATRIX, chargers=[{"xy_m": [0.0, 0.0], "rate_w": 10}]), "chargers[0].xy_m"),
}


def _one_line_exit_2(code: int, capsys: pytest.CaptureFixture[str]) -> str:
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("error: instance field '") and "Traceback" not in out + err
    return lines[0]


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_the_cli_solve_exits_2_with_one_line(case, tmp_path, capsys):
    f = tmp_path / "bad.json"
    doc, field = BAD_FILES[case]
    f.write_text(json.dumps(doc))
    line = _one_line_exit_2(main(["solve", str(f), "--solver", "heuristic", "--time-limit", "0.2"]), capsys)
    assert f"'{field}'" in line


def test_the_cli_validate_exits_2_on_a_solution_whose_instance_is_malformed(tmp_path, capsys):
    f, sol = tmp_path / "ok.json", tmp_path / "sol.json"
    f.write_text(json.dumps(BASE))
    assert main(["solve", str(f), "--solver", "heuristic", "--time-limit", "0.2", "--json", str(sol)]) == 0
    capsys.readouterr()
    doc = json.loads(sol.read_text())
    doc["instance"]["chargers"] = [{"at_node": 1, "rate_w": 100, "capacity": 0}]
    sol.write_text(json.dumps(doc))
    line = _one_line_exit_2(main(["validate", str(sol)]), capsys)
    assert "'chargers[0].capacity'" in line


def test_the_documented_example_reads():
    text = (Path(__file__).resolve().parents[2] / "docs" / "formats.md").read_text()
    section = text.split("### Batteries and charging", 1)[1]
    example = json.loads(section.split("```json\n", 1)[1].split("```", 1)[0])
    doc = _doc(BASE, robots=3, **example)
    doc["nodes"][0]["name"] = "dock-1"
    inst = _read(doc)
    tug, cart, third = inst.batteries
    assert tug.reserve_wh == 0.0 and cart is None and third.reserve_wh == 50.0  # no merging with the default
    assert inst.chargers[0].node == 1 and inst.chargers[1].conflicts == (3, 4)
    _round_trips(doc)
