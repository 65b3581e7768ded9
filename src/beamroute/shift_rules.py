"""The shift's planning rules beyond the paper: shared resources, pickup–delivery pairs and
optional tasks (``docs/formats.md``, "Shift rules").

* A :class:`Resource` (a dock, a pick station, a narrow aisle) is shared by its member visit
  nodes: at no time do more than ``capacity`` of their service intervals ``[t_i, t_i + w_i)``
  overlap. An interfering beam pair of the paper is the same idea with two members and
  capacity 1, which is why a capacity-1 resource is planned by every engine as conflict pairs
  among its members (:func:`resource_pairs`).
* A :class:`PickupDelivery` pair: one robot serves both, the pickup first; with
  ``max_ride_s`` the delivery starts at most that many seconds after the pickup's service
  ends (the load is on board that long).
* An optional task has a finite ``penalty`` (seconds of objective, the same unit as travel
  time): a plan may leave it out (*drop* it) at that cost. A pair is served or dropped as a
  whole, so it is optional only when both its nodes are.

Node numbers are 1-based visit nodes, as everywhere in an :class:`~beamroute.instance.Instance`.
The checks raise :class:`~beamroute.instance_fields.InstanceError` naming the field as the
instance file spells it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .checks import short_repr
from .instance_fields import InstanceError, _read_only, finite_array

__all__ = [
    "Resource",
    "PickupDelivery",
    "PENALTY_MAX",
    "check_resources",
    "check_pickup_delivery",
    "check_penalties",
    "resource_pairs",
    "peak_load",
    "restricted_rules",
]

#: the largest drop penalty (seconds of objective): far beyond any shift's travel, and small
#: enough for CP-SAT's integer objective and the float sums.
PENALTY_MAX: float = 1e9


@dataclass(frozen=True)
class Resource:
    """A resource shared by visit nodes: at most ``capacity`` of the service intervals of
    ``nodes`` (1-based, sorted, distinct) overlap at any time. ``name`` labels it in messages
    and files."""

    name: str
    capacity: int
    nodes: tuple[int, ...]


@dataclass(frozen=True)
class PickupDelivery:
    """Visit node ``pickup`` and visit node ``delivery`` (1-based) are served by one robot,
    the pickup first; ``max_ride_s``: at most this many seconds from the end of the pickup's
    service to the start of the delivery's (``None``: no limit)."""

    pickup: int
    delivery: int
    max_ride_s: float | None = None


def _node(value: Any, n: int, name: str) -> int:
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InstanceError(name, f"expected a visit node number 1..{n}, got {short_repr(value)}")
    if not 1 <= int(value) <= n:
        raise InstanceError(name, f"node {int(value)} is outside 1..{n} (visit nodes are 1-based)")
    return int(value)


def check_resources(value: Any, n: int) -> tuple[Resource, ...]:
    """The instance's resources (``()`` when absent): names distinct and non-empty, capacity a
    whole number >= 1, members distinct visit nodes (sorted here)."""
    if value is None:
        return ()
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise InstanceError("resources", f"expected a list of resources, got {short_repr(value)}")
    out: list[Resource] = []
    seen: set[str] = set()
    for k, res in enumerate(value):
        at = f"resources[{k}]"
        if not isinstance(res, Resource):
            raise InstanceError(at, f"expected a Resource, got {short_repr(res)}")
        if not isinstance(res.name, str) or not res.name.strip():
            raise InstanceError(f"{at}.name", f"expected a non-empty string, got {short_repr(res.name)}")
        if res.name in seen:
            raise InstanceError(f"{at}.name", f"resource {res.name!r} is listed twice; give each resource one name")
        seen.add(res.name)
        cap: Any = res.capacity
        if isinstance(cap, float) and cap.is_integer():
            cap = int(cap)
        if isinstance(cap, bool) or not isinstance(cap, (int, np.integer)) or cap < 1:
            raise InstanceError(
                f"{at}.capacity", f"must be a whole number >= 1 (services at once), got {short_repr(res.capacity)}"
            )
        if isinstance(res.nodes, (str, bytes)) or not isinstance(res.nodes, Iterable):
            raise InstanceError(f"{at}.nodes", f"expected a list of visit node numbers, got {short_repr(res.nodes)}")
        nodes = [_node(v, n, f"{at}.nodes[{j}]") for j, v in enumerate(res.nodes)]
        if len(set(nodes)) != len(nodes):
            dup = next(v for v in nodes if nodes.count(v) > 1)
            raise InstanceError(f"{at}.nodes", f"node {dup} is listed twice; list each member once")
        if not nodes:
            raise InstanceError(f"{at}.nodes", "a resource needs at least one member node")
        out.append(Resource(res.name, int(cap), tuple(sorted(nodes))))
    return tuple(out)


def check_pickup_delivery(value: Any, n: int) -> tuple[PickupDelivery, ...]:
    """The instance's pickup–delivery pairs (``()`` when absent): two different visit nodes
    each, no node in two pairs, ``max_ride_s`` finite and >= 0 when given."""
    if value is None:
        return ()
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise InstanceError("pickup_delivery", f"expected a list of [pickup, delivery] pairs, got {short_repr(value)}")
    out: list[PickupDelivery] = []
    used: dict[int, int] = {}
    for k, pair in enumerate(value):
        at = f"pickup_delivery[{k}]"
        if not isinstance(pair, PickupDelivery):
            raise InstanceError(at, f"expected a PickupDelivery, got {short_repr(pair)}")
        p, d = _node(pair.pickup, n, f"{at}.pickup"), _node(pair.delivery, n, f"{at}.delivery")
        if p == d:
            raise InstanceError(at, f"pickup and delivery are both node {p}; a pair needs two nodes")
        for v in (p, d):
            if v in used:
                raise InstanceError(
                    at, f"node {v} is already in pickup_delivery[{used[v]}]; a node belongs to one pair at most"
                )
            used[v] = k
        ride = pair.max_ride_s
        if ride is not None:
            if isinstance(ride, bool) or not isinstance(ride, (int, float)) or not math.isfinite(ride) or ride < 0:
                raise InstanceError(
                    f"{at}.max_ride_s", f"must be a finite number of seconds >= 0, got {short_repr(ride)}"
                )
            ride = float(ride)
        out.append(PickupDelivery(p, d, ride))
    return tuple(out)


def check_penalties(value: Any, n: int) -> np.ndarray | None:
    """Drop penalties: ``[n]`` seconds, ``inf`` for a mandatory node, else in
    ``[0, PENALTY_MAX]``; read-only. ``None`` when absent or every node mandatory."""
    if value is None:
        return None
    arr = np.array(value, dtype=float) if not isinstance(value, np.ndarray) else value.astype(float)
    finite = np.where(np.isposinf(arr), 0.0, arr) if arr.shape == (n,) else arr
    finite_array(finite, (n,), "nodes[].penalty_s")
    bad = np.flatnonzero(~np.isposinf(arr) & ((arr < 0) | (arr > PENALTY_MAX)))
    if len(bad):
        k = int(bad[0])
        raise InstanceError(
            f"nodes[{k}].penalty_s",
            f"must be in [0, {PENALTY_MAX:g}] seconds (the cost of dropping the task), got {arr[k]:g}",
        )
    if np.isposinf(arr).all():
        return None
    return _read_only(arr.copy())


def resource_pairs(resources: Sequence[Resource], capacity: int = 1) -> np.ndarray:
    """``[P, 2]`` int: every pair ``i < j`` of members of a resource of capacity ``capacity``
    (sorted, each once): at capacity 1 exactly the conflict pairs that say the same rule."""
    pairs = {
        (a, b)
        for res in resources
        if res.capacity == capacity
        for i, a in enumerate(res.nodes)
        for b in res.nodes[i + 1 :]
    }
    if not pairs:
        return np.zeros((0, 2), dtype=np.int64)
    return np.array(sorted(pairs), dtype=np.int64)


def peak_load(intervals: Sequence[tuple[float, float]], tol: float = 0.0) -> tuple[int, float]:
    """The most of ``intervals`` (``[start, end)``, seconds) that overlap at one time, each
    shrunk by ``tol`` at both ends (touching or within-tolerance overlaps count as none), and
    the earliest time that peak is reached (``nan`` for no intervals)."""
    events: list[tuple[float, int]] = []
    for s, e in intervals:
        if e - s > 2 * tol:
            events.append((s + tol, 1))
            events.append((e - tol, -1))
    events.sort(key=lambda ev: (ev[0], ev[1]))  # an end before a start at the same time
    load, best, at = 0, 0, math.nan
    for t, step in events:
        load += step
        if load > best:
            best, at = load, t
    return best, at


def restricted_rules(
    resources: Sequence[Resource],
    pairs: Sequence[PickupDelivery],
    penalty: np.ndarray | None,
    keep: Sequence[int],
) -> dict[str, Any]:
    """The shift rules of an instance cut down to visit nodes ``keep`` (1-based, in their new
    order 1..m), as :class:`~beamroute.instance.Instance` keyword arguments: a resource keeps its
    kept members (dropped when none is kept), a pair is kept when both its nodes are."""
    new_id = {int(v): i + 1 for i, v in enumerate(keep)}
    res = tuple(
        Resource(r.name, r.capacity, tuple(new_id[v] for v in r.nodes if v in new_id))
        for r in resources
        if any(v in new_id for v in r.nodes)
    )
    pds = tuple(
        PickupDelivery(new_id[pd.pickup], new_id[pd.delivery], pd.max_ride_s)
        for pd in pairs
        if pd.pickup in new_id and pd.delivery in new_id
    )
    pen = None if penalty is None else np.asarray(penalty, dtype=float)[np.asarray(keep, dtype=np.int64) - 1]
    return {"resources": res, "pickup_delivery": pds, "penalty": pen}
