"""One thing wrong with a plan: the :class:`Violation` every check of :mod:`beamroute.verify`
reports."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Violation"]


@dataclass(frozen=True)
class Violation:
    """One thing wrong with a plan.

    ``kind`` is one of ``coverage`` (a node unvisited or visited twice), ``unknown_node``,
    ``robots`` (wrong number of routes, or an empty route), ``pair`` (a pickup–delivery pair
    split, out of order or riding too long), ``resource`` (more services of a resource at once
    than its capacity), ``timing`` (a stated start or
    return that is not a finite number or not within tolerance of the recomputed one),
    ``window``, ``return`` (back at the depot after ``l_0``), ``collision`` (MP-CA only), and
    for a solution file ``claim`` (a stated objective, bound, gap, status, travel time,
    makespan or collision list that the plan does not bear out), ``fleet`` (a robot serves a
    node outside its allowed tasks), ``energy`` (a battery below its reserve) and ``charge`` (a
    charging stop at no charger or place, of no length, claiming energy it does not gain, or
    over its charger's capacity).
    """

    kind: str
    message: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.message}"
