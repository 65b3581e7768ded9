"""The error model: every family member carries ``field``, ``reason`` and ``kind``, renders the
message beamroute has always printed, and survives a trip to another process (pickle)."""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import pytest

from beamroute.channel import RadioMapError
from beamroute.conflicts import ConflictError
from beamroute.errors import BeamrouteError, ErrorKind, FieldError, error_kind
from beamroute.experiments.pareto import NoFrontError
from beamroute.fleet import FleetError
from beamroute.formats.floor_instance import FloorOptionError
from beamroute.formats.floors import FloorError
from beamroute.instance import InstanceError, generate
from beamroute.lanes import LaneError
from beamroute.network import NetworkError, hex_grid
from beamroute.operations.events import EventError
from beamroute.operations.residual import ReplanError
from beamroute.solvers import SolveError
from beamroute.solvers.options import SolveOptions
from beamroute.travel import TravelError

SRC = Path(__file__).resolve().parents[1] / "src" / "beamroute"


@pytest.mark.parametrize(
    ("exc", "field", "text"),
    [
        (InstanceError("nodes[3].window_s", "bad"), "nodes[3].window_s", "instance field 'nodes[3].window_s': bad"),
        (EventError("events[0].at_s", "bad"), "events[0].at_s", "events field 'events[0].at_s': bad"),
        (TravelError("matrix_s[1][2]", "bad"), "matrix_s[1][2]", "travel field 'matrix_s[1][2]': bad"),
        (FleetError("fleet[1].tasks", "bad"), "fleet[1].tasks", "fleet field 'fleet[1].tasks': bad"),
        (LaneError("lanes[3]", "bad"), "lanes[3]", "lane graph lanes[3]: bad"),
        (ConflictError("model", "bad"), "model", "conflicts field 'model': bad"),
        (NetworkError("beams", "bad"), "beams", "network field 'beams': bad"),
        (FloorError("/x/office.yaml", "levels.L1", "bad"), "levels.L1", "floor file office.yaml: levels.L1: bad"),
        (FloorOptionError("random_tasks", "bad"), "random_tasks", "random_tasks: bad"),
        (SolveError("bad", field="seed"), "seed", "solve: seed bad"),
        (SolveError("unknown engine"), None, "unknown engine"),
        (RadioMapError("radio map x: bad"), None, "radio map x: bad"),
    ],
)
def test_every_member_carries_field_and_reason_and_renders_as_before(exc, field, text):
    assert isinstance(exc, BeamrouteError) and isinstance(exc, ValueError)
    assert exc.field == field and text.endswith(exc.reason)
    assert str(exc) == text
    assert exc.kind is ErrorKind.BAD_INPUT and error_kind(exc) is ErrorKind.BAD_INPUT
    back = pickle.loads(pickle.dumps(exc))  # the service's workers send errors between processes
    assert type(back) is type(exc) and str(back) == text and back.field == field and back.kind is exc.kind


def test_kinds_say_bad_input_or_no_plan():
    assert ReplanError("every robot is down").kind is ErrorKind.NO_PLAN
    assert ReplanError("a time after the shift", bad_input=True).kind is ErrorKind.BAD_INPUT
    assert NoFrontError("no plan").kind is ErrorKind.NO_PLAN and isinstance(NoFrontError("x"), RuntimeError)
    assert FieldError("x", "y", kind=ErrorKind.VIOLATION).kind is ErrorKind.VIOLATION
    assert error_kind(KeyError("k")) is ErrorKind.INTERNAL


def test_real_errors_name_the_field_and_the_reason_apart():
    with pytest.raises(InstanceError) as err:
        generate("A", 4, 0)
    assert err.value.field == "robots" and err.value.reason.startswith("must be a whole number >= 1")
    assert str(err.value) == f"instance field 'robots': {err.value.reason}"
    with pytest.raises(NetworkError) as nerr:
        hex_grid(31)
    assert nerr.value.field == "rings" and nerr.value.reason == "must be a whole number from 0 to 30, got 31"
    with pytest.raises(SolveError) as serr:
        SolveOptions(max_route_duration=float("inf"))
    assert serr.value.field == "max_route_duration" and serr.value.argument


# the two files that still re-parse error text are rewritten on another branch (the verify/
# package); delete this allowance once that branch is merged
def test_no_error_text_is_parsed_in_src():
    """An error's field and reason are attributes: no code splits a message at ``": "``."""
    pattern = re.compile(r"""\.(split|partition|rpartition)\(\s*(?:": "|': ')""")
    hits = [
        f"{p.relative_to(SRC)}:{n}"
        for p in sorted(SRC.rglob("*.py"))
        for n, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert hits == []


def test_the_library_names_no_command_line_flags_in_errors():
    """``raise …Error("… --flag …")`` outside the CLI and the service's own settings."""
    flag = re.compile(r"""raise \w*Error\([^)]*?["'][^"']*\s--[a-z][a-z-]+""", re.S)
    skip = ("cli/", "service/", "operations/replan.py")  # replan.py: rewritten on another branch
    hits = [
        str(p.relative_to(SRC))
        for p in sorted(SRC.rglob("*.py"))
        if not p.relative_to(SRC).as_posix().startswith(skip) and flag.search(p.read_text())
    ]
    assert hits == []
