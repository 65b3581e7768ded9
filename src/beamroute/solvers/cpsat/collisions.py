"""Lazy collision cuts: the conflict pairs a round's optimum (or a reversal of it, same cost)
serves at overlapping times enter the model as disjunctions; a plan the integer model accepts
but the exact check rejects is excluded by a no-good (``docs/design/cpsat.md``, "Collision cuts")."""

from __future__ import annotations

from ...instance import Instance
from ...plan import Collision, Plan, collisions
from .model import _Model
from .repair import _reversals
from .scaling import CHECK_TOL


def _round_collisions(
    instance: Instance, plan: Plan, routes: list[list[int]], reversal: bool, wait: bool
) -> list[Collision]:
    """The collisions of ``plan`` and, with ``reversal``, no waiting and symmetric travel, of
    every combination of its reversed routes (same cost, so a later round would find them next;
    on asymmetric travel a reversal costs something else, and only ``plan`` is looked at)."""
    variants = _reversals(instance, routes) if reversal and not wait and instance.symmetric else [plan]
    bad: list[Collision] = []
    for alt in variants:
        bad += collisions(instance, alt, CHECK_TOL)
    return bad


def _pairs(bad: list[Collision]) -> list[tuple[int, int]]:
    """The distinct conflict pairs of ``bad``, sorted."""
    return sorted({(c.nodes[0], c.nodes[1]) for c in bad})


def _new_pairs(instance: Instance, mm: _Model, plan: Plan, bad: list[Collision]) -> list[tuple[int, int]]:
    """The pairs of ``bad`` not yet in the model — none if ``plan`` itself (the model's own
    solution) breaks no pair outside it: then the rejection is a rounding artefact."""
    new = sorted({(c.nodes[0], c.nodes[1]) for c in bad} - mm.pairs_in)
    if not any((c.nodes[0], c.nodes[1]) not in mm.pairs_in for c in collisions(instance, plan, CHECK_TOL)):
        return []
    return new


def _add_no_good(mm: _Model, routes: list[list[int]]) -> None:
    """Exclude the arcs of ``routes`` together (the integer model accepted a plan the exact
    check rejects)."""
    used = [mm.x[a] for r in routes for a in zip([0, *r], [*r, 0])]
    mm.model.add_bool_or([b.Not() for b in used])
