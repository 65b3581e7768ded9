"""The shift rules (:mod:`beamroute.shift_rules`) on every engine: what each plans itself, and
one exact reduction for the resource every engine already knows.

A capacity-1 resource says what a conflict pair says, for every pair of its members: no two
of their services overlap. So every engine plans it as conflict pairs (:func:`engine_instance`):
under MP-CA the resource's pairs join the beam pairs; under MP-CUA (the beams ignored) the
engine solves MP-CA over the resource's pairs alone and the result is labelled MP-CUA again.
The plans and optima are those of the original rule, and the one validator judges the result
against the original instance.

A resource of capacity above 1 is planned by the engines whose ``Capabilities.shift_rules``
has ``resources`` (CP-SAT's cumulative constraint, brute's check). The heuristic plans it as
capacity 1 — stricter, so its plans keep the rule — and says so in its message; an exact
engine that cannot plan it refuses (its "optimal" would be the optimum of another rule).
Pickup–delivery pairs and optional tasks are planned only by the engines that list them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..instance import Instance
from ..shift_rules import resource_pairs
from .result import Result

__all__ = ["rules_of", "engine_instance", "as_requested", "SHIFT_RULE_WORDS"]

#: what each rule is called in a refusal
SHIFT_RULE_WORDS = {
    "resources": "resources of capacity above 1",
    "pickup_delivery": "pickup–delivery pairs",
    "optional": "optional tasks (penalty_s / priority)",
}


def rules_of(instance: Instance) -> frozenset[str]:
    """The shift rules an engine must plan itself for ``instance`` (capacity-1 resources are
    not among them: every engine plans them as conflict pairs)."""
    out = set()
    if any(res.capacity > 1 for res in instance.resources):
        out.add("resources")
    if instance.pickup_delivery:
        out.add("pickup_delivery")
    if instance.penalty is not None:
        out.add("optional")
    return frozenset(out)


def engine_instance(instance: Instance, scheme: str, cumulative: bool) -> tuple[Instance, str, str]:
    """The instance and scheme an engine plans for ``instance`` under ``scheme``: capacity-1
    resources as conflict pairs (module docstring), and with ``cumulative`` false (the engine
    has no capacity above 1) every resource so. Returns ``(instance, scheme, note)``; ``note``
    says what was planned more strictly (``""``: nothing)."""
    if not instance.resources:
        return instance, scheme, ""
    as_pairs = [res for res in instance.resources if res.capacity == 1 or not cumulative]
    if not as_pairs:
        return instance, scheme, ""
    kept = tuple(res for res in instance.resources if res not in as_pairs)
    pairs = resource_pairs([dataclasses.replace(res, capacity=1) for res in as_pairs])
    stricter = [res.name for res in as_pairs if res.capacity > 1]
    note = (
        f"resource(s) {', '.join(repr(n) for n in stricter)} planned as capacity 1 (this engine has no "
        "capacity above 1; the plan keeps the real capacity too)"
        if stricter
        else ""
    )
    base = instance.conflicts if scheme == "ca" else np.zeros((0, 2), dtype=np.int64)
    joined = np.unique(np.vstack([base.reshape(-1, 2), pairs]), axis=0) if len(pairs) else base
    spec = instance.conflict_spec if scheme == "ca" and len(joined) == len(base) else {}
    return instance.replace(resources=kept, conflicts=joined, conflict_spec=spec), "ca", note


def as_requested(result: Result, scheme: str, note: str) -> Result:
    """An engine's ``result`` on :func:`engine_instance`'s instance as a result of the request:
    its scheme the one asked for, the stricter planning said in its message."""
    if scheme != result.scheme:
        result = result.with_(scheme=scheme)
    if note:
        result = result.with_(message=f"{result.message}; {note}" if result.message else note)
    return result
