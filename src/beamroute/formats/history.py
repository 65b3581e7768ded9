"""The re-plan history of a solution file (``docs/formats.md``, "Re-planned solutions").

A re-planned solution is a solution file of format ``beamroute.solution/2``: its top level is
the shift as it stands (every task so far in ``instance``, the stitched ``routes``, the shift's
stated numbers), ``original`` holds the plan made from scratch once (a whole
``beamroute.solution/1`` document, its instance embedded), and ``history`` lists the re-plans
in order, each with its time, its events, the routes it made and its stated numbers::

    {"format": "beamroute.solution/2", …the shift…, "instance": {…},
     "original": {"format": "beamroute.solution/1", …, "instance": {…}},
     "history": [{"at_s": 60.0, "events": [...], "routes": [...], "status": "feasible",
                  "objective_s": …, "bound_s": …, "robots": [...], "changes": [...], …}, …]}

Each re-plan adds one entry: the file grows by what changed, not by a copy of itself.

The nested files written before (``beamroute.solution/1`` with ``replan.previous`` inside
``replan.previous``) are converted on read (:func:`flat_document`), so every reader sees the flat
form. This module parses and converts only; the re-plan's schedule is rebuilt by
:mod:`beamroute.operations.document` and judged by :mod:`beamroute.verify.replan`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..instance import InstanceError, short_repr
from ..plan import Plan
from .json_numbers import json_path
from .nested import ENTRY_CLAIMS, SOLUTION_FORMAT, SOLUTION_FORMAT_2, flat_document
from .solution_routes import routes_from_json

__all__ = [
    "SOLUTION_FORMAT_2",
    "HistoryEntry",
    "ENTRY_CLAIMS",
    "is_replanned",
    "flat_document",
    "history_of",
    "original_of",
]


@dataclass(frozen=True)
class HistoryEntry:
    """One re-plan of a history: at ``at`` seconds, after ``events`` (the events documents'
    entries, as written), the stitched ``plan`` it made; ``data`` is the entry as written and
    ``where`` its path (``history[2].``) for messages."""

    at: float
    events: list[Any]
    plan: Plan
    data: dict[str, Any]
    where: str


def is_replanned(data: Any) -> bool:
    """``data`` is a re-planned solution document (flat ``history`` or nested ``replan``)."""
    return isinstance(data, dict) and (
        data.get("history") is not None or data.get("replan") is not None or "original" in data
    )


def original_of(data: dict[str, Any]) -> dict[str, Any]:
    """The ``original`` document of a flat re-planned solution (a plan from scratch).

    Raises:
        InstanceError: missing, not a ``beamroute.solution/1`` object, or itself re-planned.
    """
    orig = data.get("original")
    if not isinstance(orig, dict) or orig.get("format") != SOLUTION_FORMAT:
        raise InstanceError(
            "original",
            f"expected the plan made from scratch, a solution document ({SOLUTION_FORMAT!r}), got {short_repr(orig)}",
        )
    if is_replanned(orig):
        raise InstanceError(
            "original", "the original plan is itself re-planned; a history lists every re-plan once, under 'history'"
        )
    return orig


def history_of(data: dict[str, Any]) -> tuple[HistoryEntry, ...]:
    """The ``history`` entries of a flat re-planned solution, each with its time, events and plan.

    Raises:
        InstanceError: ``history`` not a non-empty list of objects, an entry without a finite
            ``at_s``, an ``events`` list or valid ``routes`` (the path named: ``history[2].at_s``).
    """
    hist = data.get("history")
    if not isinstance(hist, list) or not hist:
        raise InstanceError("history", f"expected the list of re-plans (at least one), got {short_repr(hist)}")
    out = []
    for k, entry in enumerate(hist):
        where = f"history[{k}]"
        if not isinstance(entry, dict):
            raise InstanceError(where, f"expected a re-plan object (at_s, events, routes, …), got {short_repr(entry)}")
        at = entry.get("at_s")
        if isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at):
            raise InstanceError(json_path(where, "at_s"), f"expected the re-plan time in seconds, got {short_repr(at)}")
        events = entry.get("events")
        if not isinstance(events, list):
            raise InstanceError(json_path(where, "events"), f"expected the list of events, got {short_repr(events)}")
        routes = entry.get("routes")
        if not routes:
            raise InstanceError(json_path(where, "routes"), "a re-plan needs the routes it made (a plan)")
        plan = routes_from_json(routes, root=json_path(where, "routes"))
        out.append(HistoryEntry(float(at), events, plan, entry, f"{where}."))
    return tuple(out)
