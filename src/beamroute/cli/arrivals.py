"""``beamroute simulate --arrivals``: the CSV of arriving tasks (``docs/operations.md``,
"Simulating a shift"), read and checked row by row (one line naming the row and column)."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from ..formats.inputs import PARSE_COST, read_text_file
from ..instance import MAX_NODES, Instance, InstanceError
from ..operations.simulate import Arrival
from .app import fail

__all__ = ["read_arrivals"]


def read_arrivals(path: Path, service: float, instance: Instance | None = None) -> tuple[Arrival, ...]:
    """A CSV of arrivals: ``at_s`` and ``x_m``, ``y_m`` (or ``vertex``, or ``at_node``: where node
    j of ``instance`` is, 0 the depot — on a travel-matrix instance the only way), optional
    ``service_s``, ``window_open_s``, ``window_close_s``; a bad row is a one-line error naming it
    (and the column)."""
    try:  # the guarded entry of every input file (a FIFO, /dev/zero, a huge file: refused)
        text = read_text_file(path, "CSV of arrivals (at_s, x_m, y_m, …)", PARSE_COST["csv"])
    except InstanceError as exc:
        raise fail(f"--arrivals: {exc.reason}") from None
    out = []
    room = MAX_NODES - (instance.n if instance is not None else 0)  # the grown instance's nodes
    for k, row in enumerate(_rows(text)):
        if k >= room:
            raise fail(
                f"--arrivals: more than {room} rows; an instance holds at most {MAX_NODES} tasks in all "
                "(its own and every arrival); split the shift"
            )
        at_node = _at_node(row, k, instance)
        try:
            at = _ascii_number(row["at_s"], "at_s")
            vertex = (
                int(_ascii_number(row["vertex"], "vertex", whole=True))
                if at_node is None and row.get("vertex") not in (None, "")
                else None
            )
            xy = (
                None
                if vertex is not None or at_node is not None
                else (_ascii_number(row["x_m"], "x_m"), _ascii_number(row["y_m"], "y_m"))
            )
            w = _ascii_number(row.get("service_s") or service, "service_s")
            win = None
            if row.get("window_close_s") not in (None, ""):
                win = (
                    _ascii_number(row.get("window_open_s") or at, "window_open_s"),
                    _ascii_number(row["window_close_s"], "window_close_s"),
                )
        except KeyError as exc:
            raise fail(
                f"--arrivals row {k + 2}: no {exc.args[0]} column; give at_s and x_m, y_m (or vertex, or at_node)"
            ) from None
        except (ValueError, TypeError) as exc:
            raise fail(
                f"--arrivals row {k + 2}: {exc}; give at_s and x_m, y_m (or vertex, or at_node) as numbers"
            ) from None
        if not all(math.isfinite(v) for v in (at, w, *(xy or ()), *(win or ()))) or w <= 0:
            raise fail(f"--arrivals row {k + 2}: values must be finite, service_s > 0")
        if at < 0:
            raise fail(f"--arrivals row {k + 2}: at_s must be >= 0 (seconds into the shift), got {at:g}")
        out.append(Arrival(at, xy, vertex, w, win, at_node))
    return tuple(sorted(out, key=lambda a: a.at))


def _rows(text: str) -> Any:
    """The rows of an arrivals CSV as dicts (a byte-order mark dropped); a cell over 128 KiB or
    broken quoting is a one-line error naming the line."""
    reader = csv.DictReader(io.StringIO(text[1:] if text.startswith("\ufeff") else text))
    done = 0  # the lines read whole: the bad row starts on the next
    while True:
        try:
            if not done and reader.fieldnames is not None:  # the header first: its own line
                done = reader.line_num
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise fail(
                f"--arrivals line {done + 1}: not a CSV row this reads ({exc}); give plain cells of numbers"
            ) from None
        done = reader.line_num
        yield row


def _ascii_number(raw: Any, column: str, whole: bool = False) -> float:
    """A cell as a number: ASCII only (``float`` and ``int`` read ``'١٢'``), else a ValueError
    naming ``column`` and quoting at most 20 characters of the cell."""
    if isinstance(raw, (int, float)):
        return float(raw)
    text = str(raw).strip() if raw is not None else ""
    shown = repr(text[:20]) + ("…" if len(text) > 20 else "")
    if not text.isascii() or "_" in text or (whole and not text.lstrip("+-").isdigit()):
        raise ValueError(f"{column} {shown} is not {'a whole number' if whole else 'a number'}")
    try:
        return float(text) if not whole else float(int(text))
    except (ValueError, OverflowError):
        raise ValueError(f"{column} {shown} is not {'a whole number' if whole else 'a number'}") from None


def _at_node(row: dict, k: int, instance: Instance | None) -> int | None:
    """Row k's ``at_node`` (``None``: empty or no such column): a whole number 0..n of
    ``instance``; on a travel-matrix instance a row without one is refused, naming the column."""
    raw = row.get("at_node")
    if raw in (None, ""):
        if instance is not None and instance.travel_kind == "matrix":
            raise fail(
                f"--arrivals row {k + 2}: at_node is needed on a travel-matrix instance (it has no travel times "
                "from x_m, y_m or a vertex); add an at_node column: the node the task stands at, 0 = the "
                f"depot, 1..{instance.n} a visit node"
            )
        return None
    n = None if instance is None else instance.n
    cell = str(raw).strip()
    j = int(cell) if cell.isascii() and cell.isdigit() and len(cell) < 20 else -1
    if j < 0 or (n is not None and j > n):
        span = "a visit node" if n is None else f"1..{n} a visit node"
        raise fail(
            f"--arrivals row {k + 2}: at_node must be a node of the instance (0 = the depot, {span}), got {cell[:20]!r}"
        )
    return j
