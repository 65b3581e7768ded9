"""``beamroute replan --follow``: a planner that stays up for a shift (``docs/operations.md``,
"A planner that stays up").

Events arrive as JSON Lines on ``--events`` (``-``: standard input, or a file or named pipe
read line by line as lines arrive): each line is an events document (``beamroute.events/1``)
or one event object. Every line is re-planned at once from the current schedule and ``-o``
is rewritten atomically, so the file on disk is always the latest valid re-plan; the engine
and its kernels are loaded once, so a re-plan costs its ``runtime_s`` and no process start. A
bad line (exit 2 at the end) or a line without a plan (exit 1) is reported on one line and
leaves the plan as it was; the next lines go on from it — whatever the line holds: invalid
UTF-8, a line over :data:`MAX_LINE_BYTES` (skipped unread) or garbage is one line on stderr.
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

from ..formats.events import EventError
from ..formats.instance_json import parse_json
from ..instance import InstanceError
from ..operations import ReplanError, Schedule, changes, events_from_dict, replan
from ..operations.document import schedule_to_dict
from ..solvers import SolveError
from ..solvers.options import EngineParams
from .app import EXIT_BAD_INPUT, EXIT_NO_PLAN, fail
from .common import emit_text

__all__ = ["follow", "MAX_LINE_BYTES"]

#: the longest events line read (a line is one events document; 16 MiB is thousands of events)
MAX_LINE_BYTES = 16 * 2**20


def _lines(stream: IO[bytes]) -> Iterator[tuple[int, str | None, str | None]]:
    """Numbered non-blank lines of ``stream`` as they arrive, as ``(number, text, None)``, or
    ``(number, None, problem)`` for a line that cannot be read: longer than
    :data:`MAX_LINE_BYTES` (its rest is skipped unread, never held in memory whole) or not
    UTF-8. Nothing a line holds stops the loop."""
    number = 0
    while True:
        raw = stream.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        number += 1
        if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
            while raw and not raw.endswith(b"\n"):  # skip to the end of the line, a chunk at a time
                raw = stream.readline(1 << 20)
            yield (
                number,
                None,
                (f"longer than {MAX_LINE_BYTES // 2**20} MiB, skipped; give one events document or event per line"),
            )
            continue
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            yield number, None, f"not UTF-8 text (byte {exc.start + 1}), skipped; send the events as UTF-8 JSON"
            continue
        if line.strip():
            yield number, line, None


class _Encoded:
    """A text stream read as UTF-8 bytes (standard input replaced by a text-only object)."""

    def __init__(self, stream: IO[str]) -> None:
        self._stream = stream
        self._rest = b""

    def readline(self, size: int = -1) -> bytes:
        if not self._rest:
            self._rest = self._stream.readline().encode("utf-8", "surrogateescape")
        out, self._rest = (self._rest, b"") if size < 0 else (self._rest[:size], self._rest[size:])
        return out

    def close(self) -> None:
        pass


def _open(events: Path) -> IO[bytes]:
    """``events`` for reading line by line, as bytes: standard input for ``-``, a regular file or
    a named pipe (a device is refused: it could be read for ever)."""
    if str(events) == "-":
        buffer = getattr(sys.stdin, "buffer", None)
        return buffer if buffer is not None else _Encoded(sys.stdin)  # type: ignore[return-value]
    try:
        mode = os.stat(events).st_mode
    except OSError as exc:
        raise fail(
            f"--events {events}: cannot read it ({exc.strerror or exc}); give an events file, a named pipe "
            "or - for standard input"
        ) from None
    if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):
        raise fail(
            f"--events {events}: not a file or a named pipe; give an events file, a named pipe or - for standard input"
        )
    try:
        return open(events, "rb")  # noqa: SIM115 — closed by follow()
    except OSError as exc:
        raise fail(
            f"--events {events}: cannot read it ({exc.strerror or exc}); give an events file, a named pipe "
            "or - for standard input"
        ) from None


def _one_line(exc: Exception) -> str:
    """An error as one line of at most 2000 characters (a line may quote what it was given)."""
    text = " ".join(str(exc).split())
    return text if len(text) <= 2000 else text[:1997] + "..."


def _events(line: str, number: int) -> list:
    """The events of one line: an events document, or one event object (wrapped in one)."""
    try:
        data: Any = parse_json(line)
    except InstanceError as exc:  # not JSON: the reason, at the line
        raise EventError(f"line {number}", exc.reason) from None
    if isinstance(data, dict) and "format" not in data and "type" in data:
        data = {"format": "beamroute.events/1", "events": [data]}
    return list(events_from_dict(data))


def follow(
    schedule: Schedule,
    data: dict,
    events: Path,
    out: Path,
    solver: str,
    time_limit: float,
    seed: int,
    warm: bool,
    params: EngineParams | None = None,
) -> int:
    """Re-plan ``schedule`` (read from the document ``data``) after every line of ``events`` and
    rewrite ``out`` each time (``params``: the engine's knobs); returns the exit code (0, or 2 if a
    line was bad input, else 1 if a re-plan found no plan)."""
    console = Console(highlight=False, soft_wrap=True, file=sys.stdout, markup=False)  # paths are text
    base, current, worst = data, schedule, 0  # the document last written: each write adds its re-plans
    stream = _open(events)
    console.print(f"ready: re-planning after every line of {events} (writing {out})")
    stdin = str(events) == "-"
    try:
        for number, line, problem in _lines(stream):
            clock = time.perf_counter()
            if line is None:
                print(f"error: --events line {number}: {problem}; the plan stays as it was", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT)
                continue
            try:
                evs = _events(line, number)
                new = replan(current, evs, solver, time_limit, seed, warm, params=params)
            except ReplanError as exc:
                print(f"error: --events line {number}: {_one_line(exc)}; the plan stays as it was", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT if exc.bad_input else EXIT_NO_PLAN)
                continue
            except (EventError, SolveError, ValueError) as exc:  # ValueError: any other bad value of the line
                print(f"error: --events line {number}: {_one_line(exc)}; the plan stays as it was", file=sys.stderr)
                worst = max(worst, EXIT_BAD_INPUT)
                continue
            if new is current:  # nothing to re-plan (no events on the line)
                continue
            doc = schedule_to_dict(new, base)
            base = doc
            emit_text(out, json.dumps(doc, indent=1) + "\n")
            current = new
            step = new.step
            assert step is not None
            moved = sum(c.kind == "moved" for c in changes(new))
            console.print(
                f"line {number}: re-plan at {step.at:g} s, {moved} task(s) moved, "
                f"{step.result.status.value} in {step.runtime:.3f} s; {new.objective} "
                f"{new.objective_value:.3f} s; wrote {out} ({time.perf_counter() - clock:.3f} s)"
            )
    finally:
        if not stdin:
            stream.close()
    return worst
