"""A plan as a VRPLIB solution file (``beamroute export --format vrplib``).

The format the VRPLIB benchmark sets use (and :func:`beamroute.formats.vrplib.read_vrplib_solution`
reads): one line ``Route #k: c1 c2 …`` per robot that serves a node, customers numbered as the
visit nodes 1..n (the depot is implicit at both ends), then ``Cost x`` with the plan's total
travel time in seconds (the paper's objective, ``Plan.travel_time``).
"""

from __future__ import annotations

from pathlib import Path

from ...instance import Instance
from ...plan import Plan
from ..atomic import atomic_write_text

__all__ = ["vrplib_solution_text", "write_vrplib_solution"]


def vrplib_solution_text(instance: Instance, plan: Plan) -> str:
    """The text of the VRPLIB solution file of ``plan`` (routes of robots that serve nodes, numbered
    1, 2, … in robot order; ``Cost`` the travel time, seconds, to 1 µs)."""
    lines: list[str] = []
    for route in plan.routes:
        if route:
            lines.append(f"Route #{len(lines) + 1}: {' '.join(str(v) for v in route)}")
    lines.append(f"Cost {plan.travel_time(instance):.6f}")
    return "\n".join(lines) + "\n"


def write_vrplib_solution(path: str | Path, instance: Instance, plan: Plan) -> Path:
    """Write :func:`vrplib_solution_text` to ``path`` atomically; returns the path."""
    return atomic_write_text(path, vrplib_solution_text(instance, plan))
