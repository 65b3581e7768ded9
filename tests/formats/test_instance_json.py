"""The instance file (SPEC §8, docs/formats.md): round trips are the identity, and conflict
pairs are data while the conflict model is metadata."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import InstanceError, InstanceWarning, conflict_pairs, from_positions, generate, hex_grid, three_cell
from beamroute.formats import instance_from_dict, instance_to_dict, instance_to_json, read_instance, write_instance
from beamroute.instance import pairs_match_model
from conftest import examples

DATA = Path(__file__).parent / "data"
CORPUS = Path(__file__).resolve().parents[1] / "golden" / "corpus.json"


def _networks():
    return st.sampled_from(
        [
            three_cell(),
            hex_grid(1),
            hex_grid(1, 40.0, 8),
            from_positions([(0.0, 0.0), (86.60254037844386, 0.0), (43.30127018922193, 75.0)]),
        ]
    )


@st.composite
def instances(draw):
    """Generated instances of every conflict model, some with edited pairs (the model then
    disagrees with them), some with pairs and no model, some without a network."""
    n = draw(st.integers(1, 25))
    k = draw(st.integers(1, min(4, n)))
    model = draw(st.sampled_from(["beam_pairs", "main_lobe", "sinr", "none"]))
    threshold = draw(st.sampled_from([None, 1.5, 6.0])) if model == "sinr" else None
    inst = generate(
        draw(st.sampled_from("AB")),
        n,
        k,
        seed=draw(st.integers(0, 10_000)),
        network=draw(_networks()),
        conflicts=model,
        threshold_db=threshold,
        allow_wait=draw(st.booleans()),
    )
    if draw(st.booleans()):
        rng = np.random.default_rng(draw(st.integers(0, 100)))
        lo = rng.uniform(0, 100, n)
        inst = inst.replace(windows=np.stack([lo, lo + rng.uniform(1, 200, n)], 1), name="")
    edit = draw(st.sampled_from(["none", "drop", "add", "explicit", "no_network"]))
    pairs = inst.conflicts.tolist()
    if edit == "drop" and pairs:
        inst = inst.replace(conflicts=pairs[1:])
    elif edit == "add" and n >= 2:
        extra = [[i, j] for i in range(1, n + 1) for j in range(i + 1, n + 1) if [i, j] not in pairs]
        if extra:
            inst = inst.replace(conflicts=sorted(pairs + [extra[draw(st.integers(0, len(extra) - 1))]]))
    elif edit == "explicit":
        inst = inst.replace(conflict_spec={})
    elif edit == "no_network":
        inst = inst.replace(network=None, conflict_spec={"model": "none"} if not pairs else {})
    return inst


@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances())
def test_round_trip_is_the_identity(inst):
    d = instance_to_dict(inst)
    text = instance_to_json(inst)
    assert json.loads(text) == d
    back = instance_from_dict(json.loads(text))
    assert instance_to_dict(back) == d
    np.testing.assert_array_equal(back.conflicts, inst.conflicts)
    assert back.conflict_spec == inst.conflict_spec and back.conflict_label == inst.conflict_label
    # the writer gives the pairs exactly when the model alone would not reproduce them
    assert ("pairs" in d["conflicts"]) == (not pairs_match_model(inst))


def test_a_file_whose_model_disagrees_with_its_pairs_keeps_its_pairs(tmp_path):
    path = DATA / "model_disagrees_with_pairs.json"
    data = json.loads(path.read_text())
    assert data["conflicts"] == {"model": "beam_pairs", "pairs": [[1, 2]]}
    inst = read_instance(path)
    assert conflict_pairs(inst.network, inst.xy, "beam_pairs").tolist() == []  # the model says: none
    assert inst.conflicts.tolist() == [[1, 2]] and inst.conflict_spec == {"model": "beam_pairs"}
    assert instance_to_dict(inst) == data
    write_instance(tmp_path / "copy.json", inst)
    assert json.loads((tmp_path / "copy.json").read_text()) == data


def test_without_pairs_the_model_computes_them_and_with_both_the_pairs_win():
    base = instance_to_dict(generate("B", 12, 3, seed=5, conflicts="main_lobe"))
    assert base["conflicts"] == {"model": "main_lobe"}
    computed = instance_from_dict(base)
    assert len(computed.conflicts) > 0
    np.testing.assert_array_equal(computed.conflicts, conflict_pairs(computed.network, computed.xy, "main_lobe"))
    both = {**base, "conflicts": {"model": "main_lobe", "pairs": [[2, 7]]}}
    assert instance_from_dict(both).conflicts.tolist() == [[2, 7]]
    # pairs equal to the model's: read as given, written back as the model alone (same meaning)
    same = {**base, "conflicts": {"model": "main_lobe", "pairs": computed.conflicts.tolist()}}
    assert instance_to_dict(instance_from_dict(same)) == base
    only = {**base, "conflicts": {"pairs": [[1, 3], [2, 7]]}}
    inst = instance_from_dict(only)
    assert inst.conflict_spec == {} and inst.conflict_label == "explicit" and instance_to_dict(inst) == only


@pytest.mark.parametrize(
    "conflicts, field",
    [
        ({"model": "beam_pairs", "pairs": [[1, 9]]}, r"conflicts.pairs\[0\]"),
        ({"model": "psychic", "pairs": [[1, 2]]}, "conflicts.model"),
        ({"model": "beam_pairs", "threshold_db": 3, "pairs": []}, "conflicts.threshold_db"),
        ({"model": "sinr", "threshold_db": "loud"}, "conflicts.threshold_db"),
        ({"model": "sinr", "gain": 3}, "conflicts"),
        ({"model": "main_lobe", "pairs": "1-2"}, "conflicts.pairs"),
        ({}, "conflicts.model"),
        ([["1", "2"]], "conflicts"),
    ],
)
def test_bad_conflicts_name_the_field(conflicts, field):
    data = instance_to_dict(generate("A", 4, 2, seed=0))
    data["conflicts"] = conflicts
    with pytest.raises(InstanceError, match=f"'{field}'"):
        instance_from_dict(data)


def test_a_model_needs_a_network_even_with_pairs():
    data = instance_to_dict(generate("A", 4, 2, seed=0))
    data["network"] = None
    data["conflicts"] = {"model": "sinr", "pairs": [[1, 2]]}
    with pytest.raises(InstanceError, match="needs a network"):
        instance_from_dict(data)
    data["conflicts"] = {"pairs": [[1, 2]]}
    assert instance_from_dict(data).conflicts.tolist() == [[1, 2]]


def test_extra_fields_of_explicit_pairs_warn():
    data = instance_to_dict(generate("A", 4, 2, seed=0))
    data["conflicts"] = {"pairs": [[1, 2]], "note": "measured"}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        inst = instance_from_dict(data)
    assert inst.conflicts.tolist() == [[1, 2]]
    assert [str(w.message) for w in caught if issubclass(w.category, InstanceWarning)] == [
        "conflicts: ignoring unknown field(s) ['note']"
    ]


@pytest.mark.skipif(not CORPUS.exists(), reason="no golden corpus")
def test_golden_corpus_instances_round_trip():
    """The instances recorded before this architecture (old writer) read and write back unchanged."""
    corpus = json.loads(CORPUS.read_text())
    for name, case in corpus.items():
        assert instance_to_dict(instance_from_dict(case["instance"])) == case["instance"], name


def test_write_instance_is_atomic_and_makes_the_folder(tmp_path):
    inst = generate("A", 5, 2, seed=1)
    path = write_instance(tmp_path / "new" / "i.json", inst)
    assert path.read_text().endswith("}\n") and read_instance(path).n == 5
    assert [p.name for p in path.parent.iterdir()] == ["i.json"]
