"""Inputs that used to get through: every reader through one guarded
entry, bounded YAML, unique keys, radio maps checked member by member. Each test is a case
that hung, ran out of memory, crashed (exit 3) or silently read something else, and is now a
one-line error naming the field (exit 2) or the right answer."""

from __future__ import annotations

import io
import json
import os
import resource
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from beamroute import generate, solve
from beamroute.channel import RadioMap, RadioMapError
from beamroute.formats import read_radio_map, read_vrplib_solution, write_solution
from beamroute.formats.floor_yaml import MAX_ALIAS_NODES, load_yaml
from beamroute.formats.floors import FloorError, read_floor
from beamroute.formats.inputs import PARSE_COST, read_text_file
from beamroute.formats.instance_json import parse_json
from beamroute.instance import InstanceError, short_repr
from conftest import one_line_error, run_cli

EXAMPLES = Path(__file__).parents[2] / "examples"
RMF = """levels:
  L1:
    vertices:
      - [0, 0, {name: depot}]
      - [10, 0, {name: a}]
      - [10, 10, {name: b}]
    lanes:
      - [0, 1, {}]
      - [1, 0, {}]
      - [1, 2, {}]
      - [2, 1, {}]
"""

#: 491 bytes of YAML that expand to 10⁹ strings (nine levels of ten aliases)
LAUGHS = (
    'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [{','.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8))
    + "levels: {L1: {vertices: *i, lanes: []}}\n"
)


@pytest.fixture(scope="module")
def sol(tmp_path_factory):
    folder = tmp_path_factory.mktemp("trust")
    inst = generate("A", 6, 2, seed=1)
    write_solution(folder / "sol.json", inst, solve(inst, "ca", "heuristic", params={"iterations": 50}))
    return folder / "sol.json"


# ------------------------------------------------------------------ YAML
def test_a_billion_laughs_is_refused_in_bounded_time_and_memory(tmp_path, capsys):
    assert len(LAUGHS.encode()) < 600
    f = tmp_path / "laughs.yaml"
    f.write_text(LAUGHS)
    t0 = time.perf_counter()
    with pytest.raises(FloorError, match="aliases expand") as info:
        read_floor(f)
    assert time.perf_counter() - t0 < 5  # was 54 s and a MemoryError
    assert len(str(info.value)) < 300
    code, _, err = run_cli(
        ["generate", "--floor", str(f), "--random-tasks", "1", "-o", str(tmp_path / "i.json")], capsys
    )
    one_line_error(code, err, "aliases")


def test_a_recursive_alias_is_refused():
    with pytest.raises(ValueError, match="recursive alias"):
        load_yaml("levels: &a {L1: *a}\n")


def test_a_few_aliases_of_shared_options_are_read():
    text = RMF.replace("[0, 1, {}]", "[0, 1, &fast {speed_limit: 2.0}]").replace("[1, 0, {}]", "[1, 0, *fast]")
    data = load_yaml(text)
    assert data["levels"]["L1"]["lanes"][1][2] == {"speed_limit": 2.0}
    assert MAX_ALIAS_NODES >= 10_000


def test_a_short_repr_of_a_huge_nested_value_is_bounded():
    value: list = ["lol"] * 10
    for _ in range(8):
        value = [value] * 10
    t0 = time.perf_counter()
    text = short_repr(value)
    assert time.perf_counter() - t0 < 0.1 and len(text) <= 60


def test_yaml_duplicate_keys_are_refused_naming_the_map(tmp_path):
    f = tmp_path / "dup.yaml"
    f.write_text(RMF + "  L1:\n    vertices: [[0, 0]]\n    lanes: []\n")
    with pytest.raises(FloorError, match=r"levels\.L1: given twice"):
        read_floor(f)


def test_yaml_12_floats_are_numbers(tmp_path):
    f = tmp_path / "e.yaml"
    f.write_text(RMF.replace("[10, 0, {name: a}]", "[1e1, 0, {name: a}]").replace("[10, 10,", "[1.0E+1, 10,"))
    floor = read_floor(f)
    assert floor.xy[1].tolist() == [10.0, 0.0] and floor.xy[2].tolist() == [10.0, 10.0]
    assert load_yaml("x: 1e3\ny: '1e3'\nz: 12\n") == {"x": 1000.0, "y": "1e3", "z": 12}


@pytest.mark.parametrize(
    "text",
    [
        "levels: !!python/object:os.system [x]\n",
        "levels: 2001-13-45\n",
        "levels: [" * 5000 + "]" * 5000,
        "\x00\x01",
        "levels: {L1: {vertices: [[1e400, 0]]}}",
        "levels: {L1: {vertices: [[" + "9" * 500 + ", 0]], lanes: [[0, 0]]}}",
    ],
)
def test_hostile_yaml_is_a_floor_error(tmp_path, text):
    f = tmp_path / "h.yaml"
    f.write_text(text)
    with pytest.raises(FloorError):
        read_floor(f)


def test_huge_coordinates_are_a_floor_error_not_a_crash(tmp_path, capsys):
    f = tmp_path / "far.yaml"
    f.write_text(
        RMF.replace("[10, 0, {name: a}]", "[1e308, 0, {name: a}]").replace(
            "[0, 0, {name: depot}]", "[-1e308, 0, {name: depot}]"
        )
    )
    code, _, err = run_cli(["generate", "--floor", str(f), "--tasks", "a,b", "-o", str(tmp_path / "i.json")], capsys)
    one_line_error(code, err, "levels.L1.vertices[0].x", "metres")
    g = tmp_path / "far2.yaml"  # each lane short, the floor absurdly large: was an OverflowError (exit 3)
    g.write_text(
        RMF.replace("[10, 0, {name: a}]", "[1e300, 1e300, {name: a}]")
        .replace("[0, 0, {name: depot}]", "[1e300, 1.0000001e300, {name: depot}]")
        .replace("[10, 10,", "[1e300, 0.9999999e300,")
    )
    code, _, err = run_cli(["generate", "--floor", str(g), "--tasks", "a,b", "-o", str(tmp_path / "i.json")], capsys)
    one_line_error(code, err, "vertices[0].x")
    assert "Warning" not in err


# ------------------------------------------------------------------ JSON
def test_json_duplicate_keys_are_refused_with_the_path(sol, tmp_path, capsys):
    text = sol.read_text()
    i = text.index('"routes"')
    dup = tmp_path / "dup.json"
    dup.write_text(text[:i] + '"routes": [],\n ' + text[i:])
    code, _, err = run_cli(["validate", str(dup)], capsys)
    one_line_error(code, err, "'routes'", "twice")
    with pytest.raises(InstanceError) as info:
        parse_json('{"a": {"b": [{"c": 1, "c": 2}]}}')
    assert info.value.field == "a.b[0].c"


def test_a_deeply_nested_nav2_file_is_a_floor_error(tmp_path, capsys):
    f = tmp_path / "deep.geojson"
    f.write_text('{"type": "FeatureCollection", "features": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(FloorError, match="nested"):
        read_floor(f)
    code, _, err = run_cli(
        ["generate", "--floor", str(f), "--random-tasks", "1", "-o", str(tmp_path / "i.json")], capsys
    )
    one_line_error(code, err, "nested")


# ------------------------------------------------------------------ CSV
def test_a_csv_byte_order_mark_is_dropped(tmp_path):
    f = tmp_path / "bom.csv"
    f.write_bytes("\ufeffdepot,a\n0,5\n5,0\n".encode())
    assert read_floor(f).names == ("depot", "a")


def test_a_csv_cell_over_128_kib_names_the_line(tmp_path, capsys):
    f = tmp_path / "long.csv"
    f.write_text("0,5\n5," + "1" * 200_000 + "\n")
    with pytest.raises(FloorError, match="line 2.*longer than 128 KiB"):
        read_floor(f)
    code, _, err = run_cli(["generate", "--floor", str(f), "-o", str(tmp_path / "i.json")], capsys)
    one_line_error(code, err, "line 2")


def test_unicode_digits_are_not_numbers(tmp_path, capsys):
    f = tmp_path / "u.csv"
    f.write_text("0,5\n5,0\n")
    code, _, err = run_cli(["generate", "--floor", str(f), "--tasks", "\u00b2", "-o", str(tmp_path / "i.json")], capsys)
    one_line_error(code, err, "--tasks")
    assert "invalid literal" not in err
    code, _, err = run_cli(
        ["generate", "--floor", str(EXAMPLES / "floor_rmf.yaml"), "--tasks", "\u00b2", "-o", str(tmp_path / "i.json")],
        capsys,
    )  # a lane graph: was "invalid literal for int()"
    one_line_error(code, err, "--tasks", "'\u00b2'")
    assert "invalid literal" not in err
    sol = tmp_path / "s.sol"
    sol.write_text("Route #1: 1 \u00b2\nCost 5\n")
    with pytest.raises(InstanceError, match="not a customer number"):
        read_vrplib_solution(sol)
    g = tmp_path / "arabic.csv"
    g.write_text("0,\u0665\n5,0\n")
    with pytest.raises(FloorError, match="column 2"):
        read_floor(g)


def test_memory_costs_are_per_format(tmp_path, monkeypatch):
    from beamroute import resources

    f = tmp_path / "m.csv"
    f.write_text("0,5\n5,0\n" + " " * 100_000)
    size = f.stat().st_size
    # room for the JSON cost of this file but not the CSV one: the CSV reader refuses it
    monkeypatch.setattr(resources, "available_memory", lambda: int(1.5 * PARSE_COST["json"] * size))
    read_text_file(f, "x", PARSE_COST["json"])
    with pytest.raises(FloorError, match="memory"):
        read_floor(f)
    assert PARSE_COST["yaml"] >= 263 and PARSE_COST["csv"] >= 54 and PARSE_COST["json"] >= 28


def test_a_10k_square_csv_is_refused_by_the_guard_before_it_is_read(tmp_path, monkeypatch):
    """A 10,000² matrix (≈ 600 MB of CSV, ~15 GB to parse) passed the assumed 12 B/B guard on a
    16 GiB machine; it is refused from its size alone (a sparse file: nothing is read)."""
    from beamroute import resources

    f = tmp_path / "big.csv"
    with open(f, "wb") as fh:
        fh.truncate(600 * 2**20)
    monkeypatch.setattr(resources, "available_memory", lambda: 16 * 2**30)
    t0 = time.perf_counter()
    with pytest.raises(FloorError, match="memory"):
        read_floor(f)
    assert time.perf_counter() - t0 < 1


# ------------------------------------------------------------------ radio maps
def _npy(shape, data=b"", dtype="<f8"):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue() + data


def _map_arrays(gain=1e-6):
    xs, ys = np.meshgrid(np.arange(-100.0, 200.0, 10.0), np.arange(-100.0, 200.0, 10.0))
    cc = np.stack([xs, ys], axis=-1)
    return cc, np.full((3, *cc.shape[:2]), gain)


def test_a_radio_map_reads_as_before(tmp_path):
    cc, pg = _map_arrays()
    np.savez_compressed(tmp_path / "m.npz", cell_centers=cc, path_gain=pg)
    rmap = read_radio_map(tmp_path / "m.npz")
    assert rmap.num_bs == 3 and np.allclose(rmap.path_gain, 1e-6) and rmap.source == str(tmp_path / "m.npz")


def test_a_radio_map_declaring_36_gib_is_refused_unread(tmp_path, sol, capsys):
    cc, _ = _map_arrays()
    f = tmp_path / "huge.npz"
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        buf = io.BytesIO()
        np.save(buf, cc)
        zf.writestr("cell_centers.npy", buf.getvalue())
        zf.writestr("path_gain.npy", _npy((3, 60_000, 27_000), b"\0" * 4096))
    assert f.stat().st_size < 20_000
    with pytest.raises(RadioMapError, match="path_gain"):
        read_radio_map(f)
    doc = json.loads(sol.read_text())
    doc["objective_spec"] = {"kind": "travel_time", "radio_map": str(f)}
    s = tmp_path / "s.json"
    s.write_text(json.dumps(doc))
    code, _, err = run_cli(["validate", str(s)], capsys)
    one_line_error(code, err, "objective_spec.radio_map")


def test_a_consistent_radio_map_declaring_more_than_the_cap_is_refused_before_inflating(tmp_path):
    f = tmp_path / "bomb.npz"
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("cell_centers.npy", _npy((16_384, 8_192, 2), b"\0" * (1 << 20)))
        zf.writestr("path_gain.npy", _npy((1, 16_384, 8_192), b"\0" * (1 << 20)))
    t0 = time.perf_counter()
    with pytest.raises(RadioMapError, match="GiB"):
        read_radio_map(f)
    assert time.perf_counter() - t0 < 2


def test_a_radio_map_that_is_a_fifo_is_refused_without_waiting(tmp_path, sol, capsys):
    fifo = tmp_path / "map.npz"
    os.mkfifo(fifo)
    doc = json.loads(sol.read_text())
    doc["objective_spec"] = {"kind": "travel_time", "radio_map": str(fifo)}
    s = tmp_path / "s.json"
    s.write_text(json.dumps(doc))
    t0 = time.perf_counter()
    code, _, err = run_cli(["validate", str(s)], capsys)
    one_line_error(code, err, "objective_spec.radio_map", "FIFO")
    assert time.perf_counter() - t0 < 10
    code, _, err = run_cli(["evaluate", str(sol), "--radio-map", "/dev/zero"], capsys)
    one_line_error(code, err, "radio map")


@pytest.mark.parametrize("case", ["gain above 1", "object array", "not a zip", "truncated", "missing", "1-d", "far"])
def test_bad_radio_maps_name_the_field(tmp_path, case):
    cc, pg = _map_arrays()
    f = tmp_path / "bad.npz"
    if case == "gain above 1":
        np.savez(f, cell_centers=cc, path_gain=pg * 1e7)
    elif case == "object array":
        with zipfile.ZipFile(f, "w") as zf:
            zf.writestr("cell_centers.npy", _npy((2, 2, 2), b"", "|O"))
            zf.writestr("path_gain.npy", _npy((1, 2, 2), b""))
    elif case == "not a zip":
        f.write_bytes(b"PK\3\4 not really")
    elif case == "truncated":
        with zipfile.ZipFile(f, "w") as zf:
            zf.writestr("cell_centers.npy", _npy(cc.shape, cc.tobytes()[:100]))
            zf.writestr("path_gain.npy", _npy(pg.shape, pg.tobytes()))
    elif case == "missing":
        np.savez(f, cell_centers=cc)
    elif case == "1-d":
        np.savez(f, cell_centers=np.zeros(3), path_gain=pg)
    else:
        np.savez(f, cell_centers=cc * 1e300, path_gain=pg)
    with pytest.raises(RadioMapError) as info:
        read_radio_map(f)
    assert "\n" not in str(info.value) and len(str(info.value)) < 400
    if case == "gain above 1":
        assert "'path_gain'" in str(info.value) and "at most 1" in str(info.value)
    with pytest.raises(RadioMapError):
        RadioMap(cc, pg * 1e7)


@pytest.mark.slow
def test_a_deflate_bomb_radio_map_is_refused_in_bounded_time_and_memory(tmp_path):
    """8.5 MB of deflate that inflate to 2 GiB: refused from its header, nothing inflated."""
    f = tmp_path / "bomb.npz"
    header = _npy((1, 16_384, 16_384))
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("cell_centers.npy", _npy((16_384, 16_384, 2)))
        with zf.open("path_gain.npy", "w", force_zip64=True) as m:
            m.write(header)
            zero = b"\0" * (1 << 24)
            for _ in range(128):  # 2 GiB of zeros
                m.write(zero)
    assert f.stat().st_size < 12 * 2**20
    code = (
        "import resource, sys, time\nfrom beamroute.formats import read_radio_map\nt = time.perf_counter()\n"
        f"try:\n    read_radio_map({str(f)!r})\nexcept ValueError as e:\n    print('refused', e)\n"
        # the peak of this process's own memory: VmHWM starts afresh at exec, while ru_maxrss
        # keeps the parent's peak (a large pytest-xdist worker) across fork and exec
        "hwm = [ln.split()[1] for ln in open('/proc/self/status') if ln.startswith('VmHWM:')]\n"
        "print(time.perf_counter() - t, hwm[0] if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120).stdout
    assert out.startswith("refused"), out
    seconds, rss_kib = out.split("\n")[-2].split()
    assert float(seconds) < 5 and int(rss_kib) < 400_000, out


def test_resource_module_is_available():  # the bomb test reads the peak RSS this way
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss > 0
    assert Path(sys.executable).exists()
