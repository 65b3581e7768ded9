"""The versions of the solution file, and the nested re-plan files of ``beamroute.solution/1``.

``beamroute.solution/1`` is a plan (from scratch); ``beamroute.solution/2`` a re-planned one with
its flat history (:mod:`beamroute.formats.history`). Before the flat history a re-planned file
was a ``/1`` document embedding the whole file before it under ``replan.previous``, inside its
``replan.previous`` and so on; such files are still read: :func:`flat_document` converts them, and
:func:`check_solution_numbers` checks their numbers level by level.
"""

from __future__ import annotations

from typing import Any

from ..instance import InstanceError, short_repr
from .json_numbers import check_json_numbers

__all__ = [
    "SOLUTION_FORMAT",
    "SOLUTION_FORMAT_2",
    "SOLUTION_FORMATS",
    "ENTRY_CLAIMS",
    "check_solution_numbers",
    "flat_document",
]

#: The format of a solution file: a plan made from scratch.
SOLUTION_FORMAT = "beamroute.solution/1"
#: The format of a re-planned solution file: a plan from scratch (``original``) and its re-plans
#: (``history``). A file without ``history`` reads as a plain solution (``beamroute.solution/1``).
SOLUTION_FORMAT_2 = "beamroute.solution/2"

#: The fields of a solution document that a re-plan entry takes from each level of a nested file:
#: the routes that re-plan made and the numbers it stated.
ENTRY_CLAIMS = (
    "routes",
    "solver",
    "solver_version",
    "status",
    "objective_s",
    "bound_s",
    "gap",
    "runtime_s",
    "build_time_s",
    "message",
    "travel_time_s",
    "makespan_s",
)
#: Every version a reader accepts.
SOLUTION_FORMATS = (SOLUTION_FORMAT, SOLUTION_FORMAT_2)


def check_solution_numbers(data: Any) -> None:
    """The JSON number and nesting checks of a solution document
    (:func:`~beamroute.formats.json_numbers.check_json_numbers`). A nested re-plan file
    (``beamroute.solution/1`` with ``replan.previous``) is checked level by level, each embedded
    solution named ``replan.previous^k`` (k re-plans back), so that its depth counts per level."""
    if not (
        isinstance(data, dict)
        and data.get("format") == SOLUTION_FORMAT
        and isinstance(data.get("replan"), dict)
        and isinstance(data["replan"].get("previous"), dict)
    ):
        check_json_numbers(data)
        return
    for k, level in enumerate(_levels(data)):
        check_json_numbers(_without_previous(level), f"replan.previous^{k}" if k else "")


def _levels(data: dict[str, Any]) -> list[dict[str, Any]]:
    """The documents of a nested re-plan file, the last re-plan first, down to the plan from
    scratch (a loop, not recursion: a chain is as long as it is)."""
    out = [data]
    while isinstance(out[-1].get("replan"), dict) and isinstance(out[-1]["replan"].get("previous"), dict):
        out.append(out[-1]["replan"]["previous"])
    return out


def _without_previous(level: dict[str, Any]) -> dict[str, Any]:
    block = level.get("replan")
    if not isinstance(block, dict) or not isinstance(block.get("previous"), dict):
        return level
    return {**level, "replan": {k: v for k, v in block.items() if k != "previous"}}


def flat_document(data: Any) -> Any:
    """``data`` in the flat form: a nested re-plan file (``beamroute.solution/1`` with
    ``replan.previous``) as the ``beamroute.solution/2`` document of the same shift, its plan from
    scratch as ``original`` and one ``history`` entry per level (the level's ``replan`` block
    without ``previous`` and the routes and numbers it stated, :data:`ENTRY_CLAIMS`). Anything
    else is returned as it is. The embedded instances of the levels between are dropped: each
    is the one before with the events applied (the top-level instance is checked against the
    original's with every event applied).

    Raises:
        InstanceError: a ``replan`` block that is not an object with ``previous`` (the path named).
    """
    if not (isinstance(data, dict) and data.get("format") == SOLUTION_FORMAT and "replan" in data):
        return data
    levels = _levels(data)
    for k, level in enumerate(levels):
        block = level.get("replan")
        where = "replan" if k == 0 else f"replan.previous^{k}.replan"
        if block is None and k:
            break
        if not isinstance(block, dict) or not isinstance(block.get("previous"), dict):
            raise InstanceError(where, "needs 'at_s', 'events' and 'previous' (the solution re-planned)")
    root = levels[-1]
    if root.get("format") != SOLUTION_FORMAT:
        raise InstanceError(
            f"replan.previous^{len(levels) - 1}.format",
            f"expected a solution file ({SOLUTION_FORMAT!r}), got {short_repr(root.get('format'))}",
        )
    history = []
    for level in reversed(levels[:-1]):
        entry = {k: v for k, v in level["replan"].items() if k != "previous"}
        entry.update({k: level[k] for k in ENTRY_CLAIMS if k in level})
        history.append(entry)
    top = {k: v for k, v in data.items() if k not in ("replan", "instance")}
    return {**top, "format": SOLUTION_FORMAT_2, "original": root, "history": history, "instance": data.get("instance")}
