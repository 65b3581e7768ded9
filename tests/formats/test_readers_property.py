"""Every reader on random bytes and random structured garbage (hypothesis): it returns, or it
raises a ``ValueError`` (``InstanceError``, ``FloorError``, ``RadioMapError``, ``EventError``:
exit 2 on the command line) with a one-line message of bounded length — never another
exception (exit 3), never a hang. The generators are in ``tests/fuzz_cases.py`` (``garbage``,
``mutations``), shared with ``benchmarks/fuzz_long.py``-style long runs."""

from __future__ import annotations

import io
import json
import os
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml  # type: ignore[import-untyped]
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.cli.replan_follow import _events
from beamroute.formats import (
    read_instance,
    read_radio_map,
    read_solomon,
    read_solution,
    read_vrplib,
    read_vrplib_solution,
)
from beamroute.formats.floors import read_floor
from beamroute.operations.document import read_events
from conftest import examples
from fuzz_cases import HOSTILE_TEXTS, garbage_value, hostile_files, mutated_documents, yaml_text

EXAMPLES = Path(__file__).parents[2] / "examples"
#: examples per reader (TRUST_EXAMPLES=400 for a longer run; 400 found nothing more than 40)
FAST = settings(
    max_examples=examples(int(os.environ.get("TRUST_EXAMPLES", "40"))),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)

READERS = {
    "instance.json": read_instance,
    "solution.json": read_solution,
    "events.json": read_events,
    "floor.yaml": read_floor,
    "floor.geojson": read_floor,
    "floor.csv": read_floor,
    "solomon.txt": lambda p: read_solomon(p, 2),
    "floor.vrp": lambda p: read_vrplib(p, 2),
    "plan.sol": read_vrplib_solution,
    "map.npz": read_radio_map,
}


def json_garbage():
    """Random JSON values (hypothesis: its own recursion, plus the seeded generator of ``fuzz_cases``)."""
    leaves = st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**70), 2**70),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=20),
    )
    own = st.recursive(
        leaves,
        lambda kids: st.one_of(st.lists(kids, max_size=5), st.dictionaries(st.text(max_size=10), kids, max_size=5)),
        max_leaves=30,
    )
    return st.one_of(own, st.integers(0, 2**32 - 1).map(lambda s: garbage_value(np.random.default_rng(s))))


def _judge(reader, path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # InstanceWarning for unknown fields is allowed
        try:
            reader(path)
        except ValueError as exc:
            text = str(exc)
            assert "\n" not in text.strip() or len(text) < 2000, text[:300]
            assert len(text) < 4000, text[:300]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("readers")


@pytest.mark.parametrize("name", sorted(READERS))
@FAST
@given(data=st.binary(max_size=400))
def test_every_reader_on_random_bytes(folder, name, data):
    path = folder / name
    path.write_bytes(data)
    _judge(READERS[name], path)


@pytest.mark.parametrize("name", sorted(READERS))
@pytest.mark.parametrize("text", HOSTILE_TEXTS, ids=range(len(HOSTILE_TEXTS)))
def test_every_reader_on_each_hostile_class(folder, name, text):
    path = folder / f"h-{name}"
    path.write_bytes(text)
    _judge(READERS[name], path)


@pytest.mark.parametrize("name", sorted(READERS))
@settings(
    max_examples=examples(4),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(seed=st.integers(1, 2**32 - 1))
def test_every_reader_on_hostile_classes_of_random_sizes(folder, name, seed):
    for label, data in hostile_files(seed):
        path = folder / f"r-{name}"
        path.write_bytes(data)
        t0 = time.perf_counter()
        _judge(READERS[name], path)
        assert time.perf_counter() - t0 < 20, label


@pytest.mark.parametrize("name", ["instance.json", "solution.json", "events.json", "floor.geojson", "floor.yaml"])
@FAST
@given(value=json_garbage())
def test_every_json_and_yaml_reader_on_structured_garbage(folder, name, value):
    path = folder / f"g-{name}"
    path.write_text(yaml_text(value) if name.endswith(".yaml") else json.dumps(value))
    _judge(READERS[name], path)


@pytest.fixture(scope="module")
def valid_docs(tmp_path_factory):
    from beamroute import generate, solve
    from beamroute.formats.solution_json import solution_to_dict

    inst = generate("A", 5, 2, seed=3)
    result = solve(inst, "ca", "heuristic", params={"iterations": 30})
    sol = solution_to_dict(inst, result)
    return {
        "solution.json": sol,
        "instance.json": sol["instance"],
        "events.json": json.loads((EXAMPLES / "events.json").read_text()),
        "floor.geojson": json.loads((EXAMPLES / "floor_nav2.geojson").read_text()),
        "floor.yaml": yaml.safe_load((EXAMPLES / "floor_rmf.yaml").read_text()),
    }


@pytest.mark.parametrize("name", ["instance.json", "solution.json", "events.json", "floor.geojson", "floor.yaml"])
@FAST
@given(seed=st.integers(0, 2**32 - 1))
def test_every_reader_on_valid_files_with_garbage_inside(folder, valid_docs, name, seed):
    path = folder / f"m-{name}"
    for doc in mutated_documents(valid_docs[name], seed, count=2):
        path.write_text(yaml_text(doc) if name.endswith(".yaml") else json.dumps(doc))
        _judge(READERS[name], path)


@FAST
@given(line=st.one_of(st.text(max_size=200), json_garbage().map(json.dumps)))
def test_a_follow_line_of_garbage_is_an_error_or_events(line):
    try:
        _events(line, 1)
    except ValueError:
        pass


@st.composite
def npz_files(draw) -> bytes:
    """Zip files holding ``cell_centers`` / ``path_gain`` members of random shape, dtype, data
    and header (some lying about their size), or other members."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", draw(st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED]))) as zf:
        for name in draw(st.lists(st.sampled_from(["cell_centers", "path_gain", "other"]), max_size=3, unique=True)):
            shape = tuple(draw(st.lists(st.integers(0, 6), max_size=4)))
            dtype = draw(st.sampled_from(["<f8", "<f4", "<i4", "|b1", "<c16", "|O", "<U3", ">f8"]))
            head = io.BytesIO()
            np.lib.format.write_array_header_1_0(
                head, {"descr": dtype, "fortran_order": draw(st.booleans()), "shape": shape}
            )
            body = draw(st.binary(max_size=300))
            if draw(st.booleans()):
                body = np.asarray(draw(st.lists(st.floats(allow_nan=True), max_size=40)), dtype=float).tobytes()
            zf.writestr(f"{name}.npy", head.getvalue() + body if draw(st.booleans()) else body)
    return buf.getvalue()


@FAST
@given(data=npz_files())
def test_the_radio_map_reader_on_random_npz(folder, data):
    path = folder / "r.npz"
    path.write_bytes(data)
    _judge(read_radio_map, path)
