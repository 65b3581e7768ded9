"""Hostile command lines: each test is a case that broke through the command line — a hang,
an exit 3, a silent conversion — and is now a one-line error with exit 2 (or the right answer)."""

from __future__ import annotations

import json
import os
import stat

import pytest

from beamroute import generate, solve
from beamroute.formats import write_instance, write_solution
from conftest import one_line_error, run_cli

SOLOMON = """TINY3

VEHICLE
NUMBER     CAPACITY
  2         200

CUSTOMER
CUST NO.  XCOORD.    YCOORD.    DEMAND   READY TIME  DUE DATE   SERVICE TIME

    0      50         50          0          0       1000          0
    1      27         68         10          0        900         10
    2      65         34         10          0        900         10
    3      81         71         10          0        900         10
"""


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """An instance file and the solution file of its optimal plan (6 nodes, 2 robots)."""
    folder = tmp_path_factory.mktemp("hostile")
    inst = generate("A", 6, 2, seed=1)
    result = solve(inst, "ca", "cpsat", time_limit=30, seed=0)
    write_instance(folder / "inst.json", inst)
    write_solution(folder / "sol.json", inst, result)
    return folder


# ------------------------------------------------------------------ inputs that are not files
@pytest.mark.parametrize("command", ["validate", "solve", "evaluate"])
def test_a_device_as_input_is_refused_unread(command, capsys):
    """/dev/zero as input used to be read forever (memory growing without bound)."""
    code, _, err = run_cli([command, "/dev/zero"], capsys)
    one_line_error(code, err, "/dev/zero", "a device")


def test_a_symlink_to_a_device_is_refused(tmp_path, capsys):
    link = tmp_path / "sol.json"
    link.symlink_to("/dev/zero")
    code, _, err = run_cli(["validate", str(link)], capsys)
    one_line_error(code, err, "a device")


@pytest.mark.parametrize("fmt", ["json", "solomon", "vrplib"])
def test_a_fifo_nobody_writes_to_does_not_hang(tmp_path, capsys, fmt):
    """A FIFO without a writer used to block in open() for ever; it now reads as no data."""
    fifo = tmp_path / "in.fifo"
    os.mkfifo(fifo)
    code, _, err = run_cli(["solve", str(fifo), "--input-format", fmt, "-k", "2", "-q"], capsys)
    one_line_error(code, err, "pipe that gave no data")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_pipe_is_still_read(files, capsys, monkeypatch):
    """README's `solve … --json - | beamroute validate /dev/stdin`: a pipe with data is read."""
    r, w = os.pipe()
    os.write(w, (files / "sol.json").read_bytes())
    os.close(w)
    try:
        code, out, _ = run_cli(["validate", f"/proc/self/fd/{r}"], capsys)
    finally:
        os.close(r)
    assert code == 0 and out.startswith("valid:")


def test_a_file_too_large_is_refused_before_reading(tmp_path, capsys, monkeypatch):
    from beamroute.formats import inputs

    monkeypatch.setattr(inputs, "MAX_INPUT_BYTES", 1000)
    big = tmp_path / "big.json"
    big.write_text(" " * 2000 + "{}")
    code, _, err = run_cli(["validate", str(big)], capsys)
    one_line_error(code, err, "larger than")


def test_a_file_needing_more_memory_than_available_is_refused(tmp_path, capsys, monkeypatch):
    from beamroute import resources

    monkeypatch.setattr(resources, "available_memory", lambda: 10_000)
    big = tmp_path / "big.json"
    big.write_text(" " * 5000 + "{}")
    code, _, err = run_cli(["solve", str(big), "-q"], capsys)
    one_line_error(code, err, "memory")


# ------------------------------------------------------------------ Solomon / VRPLIB numbers
def _solomon(tmp_path, text):
    path = tmp_path / "s.txt"
    path.write_text(text)
    return path


@pytest.mark.parametrize("token", ["9" * 400, "9" * 5000, "-" + "9" * 25])
def test_solomon_integer_too_large_is_bad_input(tmp_path, capsys, token):
    """A 400-digit integer used to end in exit 3 (OverflowError inside vrplib); a 5000-digit one
    printed all its digits."""
    path = _solomon(tmp_path, SOLOMON.replace("900", token, 1))
    code, _, err = run_cli(["solve", str(path), "--input-format", "solomon", "-k", "2", "-q"], capsys)
    one_line_error(code, err, "too large", "line 11")
    assert len(err) < 300


def test_solomon_non_ascii_digits_are_not_numbers(tmp_path, capsys):
    """int('２７') is 27 in Python; a Solomon file holds ASCII integers."""
    path = _solomon(tmp_path, SOLOMON.replace("27         68", "２７         68"))
    code, _, err = run_cli(["solve", str(path), "--input-format", "solomon", "-k", "2", "-q"], capsys)
    one_line_error(code, err, "is not a number")


def test_vrplib_integer_too_large_for_a_float_is_bad_input(tmp_path, capsys):
    text = (
        "NAME : t\nTYPE : VRPTW\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n"
        f"1 0 0\n2 {'9' * 400} 1\n3 2 2\nSERVICE_TIME_SECTION\n1 0\n2 5\n3 5\nDEPOT_SECTION\n1\n-1\nEOF\n"
    )
    path = tmp_path / "t.vrp"
    path.write_text(text)
    code, _, err = run_cli(["solve", str(path), "--input-format", "vrplib", "-k", "1", "-q"], capsys)
    one_line_error(code, err, "NODE_COORD_SECTION")


def test_solomon_file_is_read_once(capsys):
    """The text checked line by line is the text parsed: vrplib used to reopen the path, so a
    Solomon file from a pipe (read once) failed."""
    r, w = os.pipe()
    os.write(w, SOLOMON.encode())
    os.close(w)
    try:
        code, out, _ = run_cli(
            ["solve", f"/proc/self/fd/{r}", "--input-format", "solomon", "-k", "2", "--solver", "cpsat", "-q"], capsys
        )
    finally:
        os.close(r)
    assert code == 0 and "optimal" in out


# ------------------------------------------------------------------ instance fields
@pytest.mark.parametrize(
    "field, edit",
    [
        ("conflicts.pairs", lambda d: d.__setitem__("conflicts", {"pairs": [["1", 2]]})),
        ("conflicts.pairs", lambda d: d.__setitem__("conflicts", {"pairs": [[True, 2]]})),
        ("nodes[0].xy_m", lambda d: d["nodes"][0].__setitem__("xy_m", ["2.2", 14.3])),
        ("nodes[0].window_s", lambda d: d["nodes"][0].__setitem__("window_s", [False, 300])),
        ("depot_xy_m", lambda d: d.__setitem__("depot_xy_m", ["0", "0"])),
        ("name", lambda d: d.__setitem__("name", ["a"])),
    ],
)
def test_instance_strings_and_booleans_are_not_converted(files, tmp_path, capsys, field, edit):
    """np.array(dtype=float) turned "1" into 1.0 and true into 1.0 without a word."""
    doc = json.loads((files / "inst.json").read_text())
    edit(doc)
    path = tmp_path / "i.json"
    path.write_text(json.dumps(doc))
    code, _, err = run_cli(["solve", str(path), "-q"], capsys)
    one_line_error(code, err, f"'{field}'")


@pytest.mark.parametrize("device", ["/dev/zero", "fifo"])
def test_params_file_that_is_not_a_file_is_refused(files, tmp_path, capsys, device):
    """`solve --params /dev/zero` (or a FIFO) used to read for ever."""
    if device == "fifo":
        device = str(tmp_path / "p.fifo")
        os.mkfifo(device)
    code, _, err = run_cli(["solve", str(files / "inst.json"), "--params", device, "-q"], capsys)
    one_line_error(code, err, "not a regular file")
