"""``beamroute replan --follow``: a planner that stays up for a shift (``docs/operations.md``,
"A planner that stays up").

Events arrive as JSON Lines on ``--events`` (``-``: standard input, or a file or named pipe
read line by line as lines arrive): each line is an events document (``beamroute.events/1``)
or one event object. Every line is re-planned at once from the current schedule and ``-o``
is rewritten atomically, so the file on disk is always the latest valid re-plan; the engine
and its kernels are loaded once, so a re-plan costs its ``runtime_s`` and no process start. A
bad line (exit 2 at the end) or a line without a plan (exit 1) is reported on one line and
leaves the plan as it was; the next lines go on from it.
"""

from __future__ import annotations

import json
import os
import stat
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from rich.console import Console

from ..io.instance_json import parse_json
from ..io.operations_json import chain_room, schedule_to_dict
from ..operations import ReplanError, Schedule, changes, events_from_dict, replan
from ..operations.events import EventError
from ..solvers import SolveError
from .app import EXIT_BAD_INPUT, EXIT_NO_PLAN, fail
from .common import emit_text

__all__ = ["follow", "MAX_LINE_BYTES"]

#: the longest events line read (a line is one events document; 16 MiB is thousands of events)
MAX_LINE_BYTES = 16 * 2**20


def _lines(stream: IO[str]) -> Iterator[tuple[int, str]]:
    """Numbered non-blank lines of ``stream`` as they arrive; a line over :data:`MAX_LINE_BYTES`
    is an error naming it (it is not read into memory whole)."""
    number = 0
    while True:
        line = stream.readline(MAX_LINE_BYTES + 1)
        if not line:
            return
        number += 1
        if len(line) > MAX_LINE_BYTES and not line.endswith("\n"):
            raise fail(f"--events line {number}: longer than {MAX_LINE_BYTES // 2**20} MiB; give one events "
                       "document or event per line")
        if line.strip():
            yield number, line


def _open(events: Path) -> IO[str]:
    """``events`` for reading line by line: standard input for ``-``, a regular file or a named
    pipe (a device is refused: it could be read for ever)."""
    if str(events) == "-":
        return sys.stdin
    try:
        mode = os.stat(events).st_mode
    except OSError as exc:
        raise fail(f"--events {events}: cannot read it ({exc.strerror or exc}); give an events file, a named pipe "
                   "or - for standard input") from None
    if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):
        raise fail(f"--events {events}: not a file or a named pipe; give an events file, a named pipe or - for "
                   "standard input")
    return open(events, encoding="utf-8")  # noqa: SIM115 — closed by follow()


def _events(line: str, number: int) -> list:
    """The events of one line: an events document, or one event object (wrapped in one)."""
    try:
        data: Any = parse_json(line)
    except ValueError as exc:
        raise EventError(f"line {number}", str(exc).split(": ", 1)[-1]) from None
    if isinstance(data, dict) and "format" not in data and "type" in data:
        data = {"format": "beamroute.events/1", "events": [data]}
    return list(events_from_dict(data))


def follow(schedule: Schedule, data: dict, events: Path, out: Path, solver: str, time_limit: float, seed: int,
           warm: bool) -> int:
    """Re-plan ``schedule`` (read from the document ``data``) after every line of ``events`` and
    rewrite ``out`` each time; returns the exit code (0, or 2 if a line was bad input, else 1 if
    a re-plan found no plan)."""
    console = Console(highlight=False, soft_wrap=True, file=sys.stdout, markup=False)  # paths are text
    known: dict[int, dict] = {id(schedule): data}  # documents already made: each write adds one level
    current, worst = schedule, 0
    stream = _open(events)
    console.print(f"ready: re-planning after every line of {events} (writing {out})")
    try:
        for number, line in _lines(stream):
            clock = time.perf_counter()
            try:
                evs = _events(line, number)
                if (full := chain_room(current, evs)) is not None:
                    raise EventError(f"line {number}", full)
                new = replan(current, evs, solver, time_limit, seed, warm)
            except (EventError, SolveError) as exc:
                print(f"error: --events line {number}: {exc}; the plan stays as it was", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT)
                continue
            except ReplanError as exc:
                print(f"error: --events line {number}: {exc}; the plan stays as it was", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT if exc.bad_input else EXIT_NO_PLAN)
                continue
            if new is current:  # nothing to re-plan (no events on the line)
                continue
            doc = schedule_to_dict(new, known)
            known[id(new)] = doc
            emit_text(out, json.dumps(doc, indent=1) + "\n")
            current = new
            step = new.step
            assert step is not None
            moved = sum(c.kind == "moved" for c in changes(new))
            console.print(f"line {number}: re-plan at {step.at:g} s, {moved} task(s) moved, "
                          f"{step.result.status.value} in {step.runtime:.3f} s; {new.objective} "
                          f"{new.objective_value:.3f} s; wrote {out} ({time.perf_counter() - clock:.3f} s)")
    finally:
        if stream is not sys.stdin:
            stream.close()
    return worst
