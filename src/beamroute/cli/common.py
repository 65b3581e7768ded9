"""What several commands share: option choices, reading an instance in any format, the
engine names ``--solver`` takes, and parsing ``x,y`` lists."""

from __future__ import annotations

import math
import warnings
from enum import Enum
from pathlib import Path

import typer

from ..instance import DEFAULTS, Instance, InstanceError, InstanceWarning
from ..io import read_instance, read_solomon, read_solution, read_vrplib
from ..network import Network, from_positions, hex_grid, three_cell
from ..solvers import registry
from .app import fail

__all__ = ["Scheme", "Scenario", "FileFormat", "ConflictModel", "ObjectiveKind", "Interference", "solver_names",
           "check_solver", "load_instance", "load_instance_or_solution", "parse_xy", "build_network"]


class Scheme(str, Enum):
    ca = "ca"
    cua = "cua"


class Scenario(str, Enum):
    A = "A"
    B = "B"


class FileFormat(str, Enum):
    json = "json"
    solomon = "solomon"
    vrplib = "vrplib"


class ConflictModel(str, Enum):
    beam_pairs = "beam_pairs"
    main_lobe = "main_lobe"
    sinr = "sinr"
    none = "none"


class ObjectiveKind(str, Enum):
    travel_time = "travel_time"
    makespan = "makespan"
    weighted = "weighted"
    rate_aware = "rate_aware"


class Interference(str, Enum):
    all = "all"
    paired_only = "paired_only"


def solver_names() -> list[str]:
    """What ``--solver`` accepts: ``auto`` and every engine of the registry."""
    return ["auto", *registry.ENGINES]


def check_solver(solver: str) -> str:
    """``solver`` if the registry knows it (or ``auto``); else a one-line exit-2 error."""
    if solver not in solver_names():
        raise fail(f"unknown --solver {solver!r}; use one of {', '.join(solver_names())}")
    return solver


def load_instance(path: Path, fmt: FileFormat = FileFormat.json, robots: int | None = None) -> Instance:
    """Read an instance file in the given format (warnings for ignored fields go to stderr)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InstanceWarning)
        if fmt is not FileFormat.json:
            if robots is None:
                raise fail(f"--format {fmt.value} needs --robots K ({fmt.value} files do not fix the fleet for this "
                           "problem)")
            inst = (read_solomon if fmt is FileFormat.solomon else read_vrplib)(path, robots)
        else:
            inst = read_instance(path)
    for w in caught:
        typer.echo(f"warning: {w.message}", err=True)
    return inst


def load_instance_or_solution(path: Path, fmt: FileFormat = FileFormat.json, robots: int | None = None) -> Instance:
    """An instance file, or the instance embedded in a solution file."""
    try:
        return load_instance(path, fmt, robots)
    except InstanceError as exc:
        if "solution file" not in str(exc):
            raise
    return read_solution(path).instance


def parse_xy(text: str, option: str, count: int | None = None) -> list[tuple[float, float]]:
    """``"x,y;x,y;…"`` → ``[(x, y), …]``; a one-line error naming ``option`` otherwise."""
    out = []
    for part in text.split(";"):
        try:
            x, y = (float(v) for v in part.split(","))
        except ValueError:
            what = ("x,y in metres (e.g. 10,-5)" if count == 1
                    else "x,y pairs in metres separated by ';' (e.g. 0,0;86.6,0)")
            raise fail(f"{option}: expected {what}, got {part.strip()!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise fail(f"{option}: coordinates must be finite numbers, got {part.strip()!r}")
        out.append((x, y))
    if count is not None and len(out) != count:
        raise fail(f"{option}: expected {count} x,y pair(s), got {len(out)}")
    return out


def build_network(layout: str, rings: int, cell_side: float = DEFAULTS.cell_side_m, beams: int = DEFAULTS.beams,
                  bs: str | None = None) -> Network:
    """The network of ``generate``'s ``--layout`` / ``--rings`` / ``--bs`` options."""
    if bs is not None:
        if layout != "three_cell":
            raise fail(f"--bs gives the base stations itself; drop --layout {layout} (or drop --bs)")
        return from_positions(parse_xy(bs, "--bs"), cell_side, beams)
    if layout == "three_cell":
        return three_cell(cell_side, beams)
    if layout == "hex_grid":
        return hex_grid(rings, cell_side, beams)
    raise fail(f"unknown --layout {layout!r}; use three_cell or hex_grid (or --bs for explicit positions)")
