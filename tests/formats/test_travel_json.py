"""The instance file's ``travel`` object (docs/formats.md "Travel models"): the example files,
round trips, what each model means (by hand), and one error per malformed part."""

import copy
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from beamroute import generate, solve
from beamroute.formats import instance_from_dict, instance_to_dict, read_instance, read_solution, write_solution
from beamroute.instance import InstanceError, InstanceWarning
from beamroute.travel import GraphTravel, MatrixTravel

EXAMPLES = Path(__file__).resolve().parents[2] / "docs" / "examples"
MATRIX = json.loads((EXAMPLES / "travel_matrix.json").read_text())
GRAPH = json.loads((EXAMPLES / "travel_graph.json").read_text())


def test_examples_read_and_round_trip():
    for doc in (MATRIX, GRAPH):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            inst = instance_from_dict(doc)
        assert instance_to_dict(inst) == doc
        assert instance_to_dict(instance_from_dict(instance_to_dict(inst))) == doc


def test_matrix_example_means_the_closed_matrix():
    inst = read_instance(EXAMPLES / "travel_matrix.json")
    assert isinstance(inst.travel_model, MatrixTravel) and inst.travel_kind == "matrix"
    T = inst.travel
    assert T[0, 2] == 23.0  # 30 straight, 12 + 11 via node 1
    assert T[1, 3] == 21.0 and T[2, 4] == 22.0 and T[3, 1] == 22.0  # 40 → 11 + 10, 25 → 10 + 12, 35 → 9 + 13
    assert T[0, 1] == 12.0 and T[1, 4] == 15.0 and T[0, 4] == 0.0  # end depot = depot
    assert inst.metric and not inst.symmetric
    raw = instance_from_dict({**MATRIX, "travel": {**MATRIX["travel"], "closure": "none"}})
    assert raw.travel[0, 2] == 30.0 and not raw.metric
    assert raw.shortest_travel()[0, 2] == 23.0


def test_closure_defaults_to_shortest_path_and_is_written():
    doc = copy.deepcopy(MATRIX)
    del doc["travel"]["closure"]
    inst = instance_from_dict(doc)
    assert inst.travel_model.closure == "shortest_path"
    assert instance_to_dict(inst)["travel"]["closure"] == "shortest_path"


def test_graph_example_travel_by_hand():
    inst = read_instance(EXAMPLES / "travel_graph.json")
    model = inst.travel_model
    assert isinstance(model, GraphTravel) and model.depot_vertex == 0 and model.node_vertex.tolist() == [1, 2]
    # dock→B 20 m at 2 m/s; B→C 10 m at the 0.5 m/s limit; C→D→dock 20 + 10 m at 2 m/s
    np.testing.assert_allclose(inst.travel[0, 1:3], [10.0, 30.0])
    np.testing.assert_allclose(inst.travel[1, [2, 3]], [20.0, 35.0])
    np.testing.assert_allclose(inst.travel[2, [1, 3]], [20.0, 15.0])
    assert model.graph.flags["charger"].tolist() == [True, False, False, False]
    assert model.graph.flags["parking"].tolist() == [False, False, False, True]
    faster = inst.replace(speed=4.0)  # the limited lane stays at 0.5 m/s
    np.testing.assert_allclose(faster.travel[1, 2], 20.0)
    np.testing.assert_allclose(faster.travel[0, 1], 5.0)


def test_graph_positions_are_filled_in_from_the_vertices():
    doc = copy.deepcopy(GRAPH)
    del doc["depot_xy_m"]
    for node in doc["nodes"]:
        del node["xy_m"]
    doc["nodes"][1]["vertex"] = 2  # an index works too
    inst = instance_from_dict(doc)
    assert inst.xy.tolist() == [[20.0, 0.0], [20.0, 10.0]] and inst.depot_xy.tolist() == [0.0, 0.0]
    assert instance_to_dict(inst) == GRAPH


def test_euclidean_is_the_default_and_writes_no_travel():
    inst = generate("A", 4, 2, seed=1)
    doc = instance_to_dict(inst)
    assert "travel" not in doc and inst.travel_kind == "euclidean" and inst.travel_model is None
    explicit = instance_from_dict({**doc, "travel": {"model": "euclidean"}})
    np.testing.assert_array_equal(explicit.travel, inst.travel)
    assert instance_to_dict(explicit) == doc


def _bad(doc, edit):
    doc = copy.deepcopy(doc)
    edit(doc)
    return doc


def _set(path, value):
    def edit(doc):
        *head, last = path
        target = doc
        for key in head:
            target = target[key]
        if value is KeyError:
            del target[last]
        else:
            target[last] = value

    return edit


@pytest.mark.parametrize(
    ("doc", "edit", "field"),
    [
        (MATRIX, _set(["travel", "matrix_s", 3, 1], -1.0), "travel.matrix_s[3][1]"),
        (MATRIX, _set(["travel", "matrix_s", 2, 0], float("nan")), "travel.matrix_s[2][0]"),
        (MATRIX, _set(["travel", "matrix_s", 2, 2], 1.0), "travel.matrix_s[2][2]"),
        (MATRIX, _set(["travel", "matrix_s", 1, 2], 1e300), "travel.matrix_s[1][2]"),
        (MATRIX, _set(["travel", "matrix_s", 0, 1], "a"), "travel.matrix_s[0][1]"),
        (MATRIX, _set(["travel", "matrix_s", 1], [0.0, 1.0]), "travel.matrix_s[1]"),
        (MATRIX, _set(["travel", "matrix_s"], [[0.0, 1.0], [1.0, 0.0]]), "travel.matrix_s"),
        (MATRIX, _set(["travel", "matrix_s"], KeyError), "travel.matrix_s"),
        (MATRIX, _set(["travel", "closure"], "floyd"), "travel.closure"),
        (MATRIX, _set(["travel", "model"], "taxi"), "travel.model"),
        (MATRIX, _set(["travel"], [1, 2]), "travel"),
        (GRAPH, _set(["travel", "lanes", 3, "to"], "Z"), "travel.lanes[3].to"),
        (GRAPH, _set(["travel", "lanes", 0, "from"], 9), "travel.lanes[0].from"),
        (GRAPH, _set(["travel", "lanes", 1, "speed_limit_mps"], 0), "travel.lanes[1].speed_limit_mps"),
        (GRAPH, _set(["travel", "lanes", 1, "to"], KeyError), "travel.lanes[1].to"),
        (GRAPH, _set(["travel", "lanes"], KeyError), "travel.lanes"),
        (GRAPH, _set(["travel", "vertices", 2, "name"], "B"), "travel.vertices[2].name"),
        (GRAPH, _set(["travel", "vertices", 2, "xy_m"], [1.0]), "travel.vertices[2].xy_m"),
        (GRAPH, _set(["travel", "vertices", 1, "charger"], "yes"), "travel.vertices[1].charger"),
        (GRAPH, _set(["travel", "vertices"], []), "travel.vertices"),
        (GRAPH, _set(["travel", "depot_vertex"], "nowhere"), "travel.depot_vertex"),
        (GRAPH, _set(["travel", "depot_vertex"], KeyError), "travel.depot_vertex"),
        (GRAPH, _set(["nodes", 1, "vertex"], KeyError), "nodes[1].vertex"),
        (GRAPH, _set(["nodes", 1, "vertex"], "Q"), "nodes[1].vertex"),
        (GRAPH, _set(["nodes", 1, "xy_m"], [1.0, 1.0]), "nodes[1].xy_m"),
        (GRAPH, _set(["depot_xy_m"], [5.0, 5.0]), "depot_xy_m"),
    ],
)
def test_malformed_travel_names_the_field(doc, edit, field):
    with pytest.raises(InstanceError) as err:
        instance_from_dict(_bad(doc, edit))
    assert err.value.field == field, str(err.value)


def test_a_vertex_off_the_depot_component_is_bad_input_naming_it():
    no_way_back = _bad(GRAPH, lambda d: d["travel"]["lanes"].pop(3))  # D → dock removed
    with pytest.raises(InstanceError, match="depot vertex 'dock' cannot be reached from vertex 'B'") as err:
        instance_from_dict(no_way_back)
    assert err.value.field == "nodes[0].vertex"
    island = _bad(GRAPH, lambda d: d["travel"]["lanes"].pop(0))  # dock → B removed: B, C unreachable
    with pytest.raises(InstanceError, match="vertex 'B' cannot be reached from the depot"):
        instance_from_dict(island)


def test_a_node_vertex_without_graph_travel_warns():
    doc = _bad(MATRIX, lambda d: d["nodes"][0].update(vertex="A"))
    with pytest.warns(InstanceWarning, match=r"nodes\[0\].*vertex"):
        instance_from_dict(doc)


def test_unknown_travel_fields_warn():
    doc = _bad(GRAPH, lambda d: d["travel"]["lanes"][0].update(width_m=2))
    with pytest.warns(InstanceWarning, match=r"travel.lanes\[0\].*width_m"):
        instance_from_dict(doc)


def test_solution_file_embeds_the_travel_model(tmp_path):
    inst = instance_from_dict(GRAPH)
    res = solve(inst, "ca", "milp")
    path = write_solution(tmp_path / "s.json", inst, res)
    sol = read_solution(path)
    assert isinstance(sol.instance.travel_model, GraphTravel)
    np.testing.assert_array_equal(sol.instance.travel, inst.travel)
    assert sol.plan.travel_time(sol.instance) == pytest.approx(45.0)
