import json
import warnings

import numpy as np
import pytest

from beamroute import DEFAULTS, InstanceError, InstanceWarning, conflict_pairs, generate, hex_grid
from beamroute.formats import instance_from_dict, instance_to_dict, instance_to_json, read_instance, write_instance
from beamroute.instance import pairs_match_model, with_conflict_model


def test_generate_is_seeded():
    a, b = generate("A", 16, 3, seed=7), generate("A", 16, 3, seed=7)
    np.testing.assert_array_equal(a.xy, b.xy)
    np.testing.assert_array_equal(a.conflicts, b.conflicts)
    assert not np.array_equal(a.xy, generate("A", 16, 3, seed=8).xy)
    assert a.network.in_collision_area(a.xy).all()
    bb = generate("B", 200, 3, seed=1)
    assert bb.network.in_cells(bb.xy).all() and not bb.network.in_collision_area(bb.xy).all()


def test_defaults_and_travel_matrix():
    inst = generate("A", 5, 2, seed=0)
    assert inst.speed == DEFAULTS.speed_mps == 5.0
    np.testing.assert_array_equal(inst.service, 5.0)
    np.testing.assert_array_equal(inst.windows, [[0, 300]] * 5)
    T = inst.travel
    assert T.shape == (7, 7)
    d = np.hypot(*(inst.xy[2] - inst.xy[0]))
    assert T[1, 3] == pytest.approx(d / 5.0)
    assert T[0, 6] == 0.0 and np.allclose(T, T.T)
    np.testing.assert_allclose(T[0, 1:6], T[1:6, 6])


def test_json_round_trip(tmp_path):
    inst = generate("B", 9, 3, seed=4, conflicts="main_lobe")
    path = tmp_path / "i.json"
    write_instance(path, inst)
    back = read_instance(path)
    np.testing.assert_allclose(back.xy, inst.xy)
    np.testing.assert_array_equal(back.conflicts, inst.conflicts)
    assert back.conflict_spec == {"model": "main_lobe"} and back.robots == 3
    data = json.loads(path.read_text())
    assert data["format"] == "beamroute.instance/1" and len(data["nodes"]) == 9
    # explicit pairs and hex_grid layouts survive too
    inst2 = generate("A", 6, 2, seed=1, network=hex_grid(1)).replace(conflict_spec={}, conflicts=[[1, 2], [3, 5]])
    back2 = instance_from_dict(json.loads(instance_to_json(inst2)))
    assert back2.conflicts.tolist() == [[1, 2], [3, 5]] and back2.network.n_bs == 7
    assert back2.conflict_label == "explicit"


def test_read_only_and_replace(inst12):
    with pytest.raises(ValueError):
        inst12.xy[0, 0] = 3.0
    with pytest.raises(ValueError):
        inst12.travel[0, 1] = 3.0
    moved = inst12.replace(xy=inst12.xy[::-1])  # pairs are data: replace never recomputes them
    np.testing.assert_array_equal(moved.conflicts, inst12.conflicts)
    assert moved.conflict_label == "beam_pairs"
    with pytest.raises(TypeError, match="unknown field"):
        inst12.replace(colour="red")


def test_with_conflict_model_recomputes_the_pairs(inst12):
    other = with_conflict_model(inst12, "main_lobe")
    assert other.conflict_spec == {"model": "main_lobe"} and other.conflict_label == "main_lobe"
    np.testing.assert_array_equal(other.conflicts, conflict_pairs(inst12.network, inst12.xy, "main_lobe"))
    assert len(with_conflict_model(inst12, "none").conflicts) == 0
    sinr = with_conflict_model(inst12, "sinr", threshold_db=6)
    assert sinr.conflict_spec == {"model": "sinr", "threshold_db": 6.0}
    np.testing.assert_array_equal(sinr.conflicts, conflict_pairs(inst12.network, inst12.xy, "sinr", threshold_db=6))
    assert pairs_match_model(sinr) and not pairs_match_model(inst12.replace(conflicts=[[1, 2]]))
    assert not pairs_match_model(inst12.replace(conflict_spec={}))
    for model, params, field in (
        ("psychic", {}, "conflicts.model"),
        ("beam_pairs", {"threshold_db": 3}, "threshold_db"),
        ("sinr", {"threshold_db": -1}, "threshold_db"),
        ("sinr", {"gain": 2}, "conflicts"),
    ):
        with pytest.raises(InstanceError, match=field):
            with_conflict_model(inst12, model, **params)
    bare = inst12.replace(network=None, conflict_spec={})
    with pytest.raises(InstanceError, match="needs a network"):
        with_conflict_model(bare, "beam_pairs")
    assert len(with_conflict_model(bare, "none").conflicts) == 0


def test_conflict_spec_is_metadata_only(inst12):
    with pytest.raises(InstanceError, match="pairs are data"):
        inst12.replace(conflict_spec={"pairs": [[1, 2]]})
    with pytest.raises(InstanceError, match="needs a network"):
        inst12.replace(network=None)  # the beam_pairs model cannot stand without a network
    assert inst12.replace(conflict_spec={"model": "sinr", "threshold_db": 2}).conflict_spec["threshold_db"] == 2.0


def test_extra_fields_warn(tmp_path):
    data = instance_to_dict(generate("A", 4, 2, seed=0))
    data["colour"] = "blue"
    data["nodes"][0]["colour"] = "red"
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        instance_from_dict(data)
    assert sum(issubclass(x.category, InstanceWarning) for x in w) == 2


def _base():
    return instance_to_dict(generate("A", 4, 2, seed=0))


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.pop("format"), "format"),
        (lambda d: d.update(format="beamroute.instance/9"), "format"),
        (lambda d: d.pop("robots"), "robots"),
        (lambda d: d.update(robots=0), "robots"),
        (lambda d: d.update(robots=5), "robots"),
        (lambda d: d.update(robots="3"), "robots"),
        (lambda d: d.update(speed_mps=0), "speed_mps"),
        (lambda d: d.update(speed_mps=-2.0), "speed_mps"),
        (lambda d: d.update(depot_window_s=[10, 5]), "depot_window_s"),
        (lambda d: d["nodes"][1].update(window_s=[50, 20]), r"nodes\[1\].window_s"),
        (lambda d: d["nodes"][2].update(service_s=0), r"nodes\[2\].service_s"),
        (lambda d: d["nodes"][0].update(xy_m=[float("nan"), 0.0]), r"nodes\[0\].xy_m"),
        (lambda d: d["nodes"][0].update(xy_m=[500.0, 0.0]), r"nodes\[0\].xy_m"),
        (lambda d: d["nodes"][3].pop("window_s"), r"nodes\[3\].window_s"),
        (lambda d: d.update(nodes=[]), "nodes"),
        (lambda d: d.update(network={"layout": "octagon"}), "network.layout"),
        (lambda d: d.update(network={"layout": "hex_grid"}), "network.rings"),
        (lambda d: d.update(network={"layout": "three_cell", "beams": 0}), "network.beams"),
        (lambda d: d.update(conflicts={"model": "psychic"}), "conflicts.model"),
        (lambda d: d.update(conflicts={"pairs": [[1, 9]]}), r"conflicts.pairs\[0\]"),
        (lambda d: d.update(conflicts={"pairs": [[2, 2]]}), r"conflicts.pairs\[0\]"),
        (lambda d: d.update(conflicts={"pairs": [[1, 2], [2, 1]]}), "conflicts.pairs"),
        (lambda d: d.update(allow_wait="yes"), "allow_wait"),
    ],
)
def test_invalid_fields_are_named(mutate, field):
    data = _base()
    mutate(data)
    with pytest.raises(InstanceError, match=f"'{field}'"):
        instance_from_dict(data)


def test_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{not json")
    with pytest.raises(InstanceError, match="not valid JSON"):
        read_instance(p)
    with pytest.raises(InstanceError, match="no such file"):
        read_instance(tmp_path / "missing.json")


def test_generate_errors():
    with pytest.raises(InstanceError, match="scenario"):
        generate("C", 5)
    with pytest.raises(InstanceError, match="robots"):
        generate("A", 2, 3)
