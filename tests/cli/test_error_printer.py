"""The CLI's one error printer: a library error's argument field printed as its flag, one line,
the exit code by the error's kind."""

from __future__ import annotations

from pathlib import Path

import pytest

from beamroute.cli import main
from beamroute.cli.errors import exit_code, flag_of, message
from beamroute.errors import ArgumentError, ErrorKind, FieldError
from beamroute.formats import write_instance
from beamroute.formats.floor_instance import FloorOptionError
from beamroute.instance import InstanceError, generate
from beamroute.operations.residual import ReplanError
from beamroute.solvers import SolveError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_an_argument_field_prints_as_its_flag():
    assert flag_of("random_tasks") == "--random-tasks" and flag_of("bs_xy") == "--bs"
    assert message(FloorOptionError("random_tasks", "must be a whole number >= 1, got 0")) == (
        "--random-tasks: must be a whole number >= 1, got 0"
    )
    seed = SolveError("must be a whole number, got -1", field="seed")
    assert message(seed) == "--seed: must be a whole number, got -1" and str(seed).startswith("solve: seed must")
    assert message(ArgumentError("serials", "an empty serial number")) == "--serials: an empty serial number"


def test_a_file_field_prints_as_the_library_renders_it():
    exc = InstanceError("robots", "must be a whole number >= 1, got 0")
    assert message(exc) == str(exc) == "instance field 'robots': must be a whole number >= 1, got 0"
    assert message(SolveError("unknown solver 'x'")) == "unknown solver 'x'"
    assert message(FieldError("a", "two\n lines")) == "a: two lines"  # always one line
    assert message("plain text") == "plain text"


@pytest.mark.parametrize(
    ("exc", "code"),
    [
        (InstanceError("robots", "bad"), 2),
        (ReplanError("every robot is down"), 1),
        (ReplanError("after the shift", bad_input=True), 2),
        (FieldError("x", "y", kind=ErrorKind.VIOLATION), 1),
        (ValueError("x"), 2),
    ],
)
def test_the_exit_code_follows_the_kind(exc, code):
    assert exit_code(exc) == code


@pytest.mark.slow
def test_the_command_line_names_the_flag(tmp_path, capsys):
    out = tmp_path / "x.json"
    assert (
        main(
            [
                "generate",
                "--floor",
                str(EXAMPLES / "floor_rmf.yaml"),
                "--random-tasks",
                "999",
                "-k",
                "1",
                "-o",
                str(out),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --random-tasks: 999 tasks but only ")
    f = tmp_path / "i.json"
    write_instance(f, generate("A", 5, 2, seed=1))
    assert main(["solve", str(f), "--solver", "brute", "--threads", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --threads: must be 1..1: solver 'brute' runs on at most 1")
    assert main(["solve", str(f), "--seed", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--seed" in err[0] and "Traceback" not in err[0]
