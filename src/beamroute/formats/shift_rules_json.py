"""The shift rules of the instance file (``docs/formats.md``, "Shift rules"): ``resources``,
``pickup_delivery``, the nodes' ``penalty_s`` / ``priority`` and ``priority_unit_s``, read into
and written from the :class:`~beamroute.instance.Instance` fields of
:mod:`beamroute.shift_rules`.

A member node is named by its 1-based number or by its ``name`` (unique among the nodes).
``priority: p`` (a whole number >= 1) is the convenience form of ``penalty_s = p ·
priority_unit_s``; the unit defaults to the depot window's length ``l_0 − e_0``: dropping a
priority-1 task costs as much as a robot driving the whole shift, so a task is dropped only
when it cannot be fitted, and a higher priority is dropped after a lower one. The writer gives
``penalty_s`` (the same meaning).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..checks import number, short_repr, whole
from ..instance import Instance, InstanceError, PickupDelivery, Resource
from ..shift_rules import PENALTY_MAX

__all__ = ["shift_rules_from_dict", "shift_rules_to_dict", "PRIORITY_MAX"]

#: the highest priority a node may give (``priority × unit`` stays far below ``PENALTY_MAX``)
PRIORITY_MAX = 1000

_RESOURCE_FIELDS = {"name", "capacity", "nodes"}
_PAIR_FIELDS = {"pickup", "delivery", "max_ride_s"}


def _node_ref(value: Any, names: Mapping[str, list[int]], at: str) -> Any:
    """A member given by name as its 1-based number (numbers are judged by the instance)."""
    if not isinstance(value, str):
        return value
    hits = names.get(value, [])
    if len(hits) != 1:
        why = "no node has that name" if not hits else f"{len(hits)} nodes have that name ({hits})"
        raise InstanceError(at, f"node {value!r}: {why}; name a node by its number 1..n or by a unique name")
    return hits[0]


def _names(nodes: list) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for k, node in enumerate(nodes):
        if isinstance(node, Mapping) and isinstance(node.get("name"), str) and node["name"]:
            out.setdefault(node["name"], []).append(k + 1)
    return out


def _resources(data: Any, names: Mapping[str, list[int]]) -> tuple[Resource, ...]:
    if data is None:
        return ()
    if not isinstance(data, list):
        raise InstanceError("resources", f"expected a list of {{name, capacity, nodes}}, got {short_repr(data)}")
    out = []
    for k, res in enumerate(data):
        at = f"resources[{k}]"
        if not isinstance(res, Mapping):
            raise InstanceError(at, f"expected an object {{name, capacity, nodes}}, got {short_repr(res)}")
        extra = sorted(set(res) - _RESOURCE_FIELDS)
        if extra:
            raise InstanceError(f"{at}.{extra[0]}", "unknown field of a resource; use name, capacity and nodes")
        for key in ("name", "nodes"):
            if key not in res:
                raise InstanceError(f"{at}.{key}", f'missing required field; every resource needs "{key}"')
        nodes = res["nodes"]
        if not isinstance(nodes, list):
            raise InstanceError(f"{at}.nodes", f"expected a list of node numbers or names, got {short_repr(nodes)}")
        members = tuple(_node_ref(v, names, f"{at}.nodes[{j}]") for j, v in enumerate(nodes))
        out.append(Resource(res["name"], res.get("capacity", 1), members))
    return tuple(out)


def _pairs(data: Any, names: Mapping[str, list[int]]) -> tuple[PickupDelivery, ...]:
    if data is None:
        return ()
    if not isinstance(data, list):
        raise InstanceError("pickup_delivery", f"expected a list of [pickup, delivery] pairs, got {short_repr(data)}")
    out = []
    for k, pair in enumerate(data):
        at = f"pickup_delivery[{k}]"
        if isinstance(pair, list) and len(pair) == 2:
            out.append(PickupDelivery(_node_ref(pair[0], names, at), _node_ref(pair[1], names, at)))
            continue
        if not isinstance(pair, Mapping):
            raise InstanceError(
                at, f"expected [pickup, delivery] or {{pickup, delivery, max_ride_s}}, got {short_repr(pair)}"
            )
        extra = sorted(set(pair) - _PAIR_FIELDS)
        if extra:
            raise InstanceError(f"{at}.{extra[0]}", "unknown field of a pair; use pickup, delivery and max_ride_s")
        for key in ("pickup", "delivery"):
            if key not in pair:
                raise InstanceError(f"{at}.{key}", f'missing required field; every pair needs "{key}"')
        ride = pair.get("max_ride_s")
        if ride is not None:
            ride = number(ride, f"{at}.max_ride_s", "seconds >= 0", error=InstanceError)
        out.append(
            PickupDelivery(
                _node_ref(pair["pickup"], names, f"{at}.pickup"),
                _node_ref(pair["delivery"], names, f"{at}.delivery"),
                ride,
            )
        )
    return tuple(out)


def _priority_unit(data: Mapping, depot_window: Any) -> float:
    if "priority_unit_s" in data:
        unit = number(data["priority_unit_s"], "priority_unit_s", "seconds > 0", error=InstanceError)
        if not 0 < unit <= PENALTY_MAX / PRIORITY_MAX:
            raise InstanceError(
                "priority_unit_s", f"must be in (0, {PENALTY_MAX / PRIORITY_MAX:g}] seconds, got {unit:g}"
            )
        return unit
    try:
        e0, l0 = (float(v) for v in depot_window)
    except (TypeError, ValueError):
        return 1.0  # the depot window itself is refused by the instance, with its own message
    return max(l0 - e0, 1.0) if math.isfinite(l0 - e0) else 1.0


def _penalties(nodes: list, unit: float) -> np.ndarray | None:
    if not any(isinstance(node, Mapping) and ("penalty_s" in node or "priority" in node) for node in nodes):
        return None
    out = np.full(len(nodes), math.inf)
    for k, node in enumerate(nodes):
        if not isinstance(node, Mapping):
            continue  # refused by the nodes' reader
        if "penalty_s" in node and "priority" in node:
            raise InstanceError(f"nodes[{k}].priority", "give penalty_s or priority, not both")
        if "penalty_s" in node:
            out[k] = number(node["penalty_s"], f"nodes[{k}].penalty_s", "seconds >= 0", error=InstanceError)
        elif "priority" in node:
            p = whole(node["priority"], f"nodes[{k}].priority", lo=1, hi=PRIORITY_MAX, error=InstanceError)
            out[k] = p * unit
    return out


def shift_rules_from_dict(data: Mapping, depot_window: Any) -> dict[str, Any]:
    """The :class:`~beamroute.instance.Instance` keyword arguments of the file's shift rules
    (``{}`` when it has none); ``depot_window`` is the file's ``depot_window_s`` (the default
    priority unit)."""
    nodes = data.get("nodes")
    if not isinstance(nodes, list):
        return {}
    names = _names(nodes)
    out: dict[str, Any] = {}
    if "resources" in data:
        out["resources"] = _resources(data["resources"], names)
    if "pickup_delivery" in data:
        out["pickup_delivery"] = _pairs(data["pickup_delivery"], names)
    penalty = _penalties(nodes, _priority_unit(data, depot_window))
    if penalty is not None:
        out["penalty"] = penalty
    if "objective" in data:
        out["objective"] = _objective(data["objective"])
    return out


def _objective(spec: Any) -> dict[str, Any]:
    """The instance's own objective (``travel_time``, ``makespan`` or ``weighted`` with its
    weights), normalised as the writer gives it."""
    if not isinstance(spec, Mapping) or not isinstance(spec.get("kind"), str):
        raise InstanceError("objective", f'expected {{"kind": "weighted", "weights": [a, b]}}, got {short_repr(spec)}')
    extra = sorted(set(spec) - {"kind", "weights"})
    if extra:
        raise InstanceError(f"objective.{extra[0]}", "unknown field; an instance's objective has kind and weights")
    kind = spec["kind"]
    if kind not in ("travel_time", "makespan", "weighted"):
        raise InstanceError(
            "objective.kind",
            f"must be travel_time, makespan or weighted, got {kind!r} "
            "(rate_aware is chosen when solving, with its rate weight)",
        )
    if kind != "weighted":
        if "weights" in spec:
            raise InstanceError("objective.weights", "only with kind weighted")
        return {"kind": kind}
    w = spec.get("weights")
    if not isinstance(w, list) or len(w) != 2:
        raise InstanceError("objective.weights", f"expected [a, b] for a·travel_time + b·makespan, got {short_repr(w)}")
    a = number(w[0], "objective.weights[0]", "a number >= 0", error=InstanceError)
    b = number(w[1], "objective.weights[1]", "a number >= 0", error=InstanceError)
    if min(a, b) < 0 or a + b <= 0:
        raise InstanceError("objective.weights", f"need a, b >= 0 and not both 0, got [{a:g}, {b:g}]")
    return {"kind": "weighted", "weights": [a, b]}


def shift_rules_to_dict(instance: Instance) -> dict[str, Any]:
    """The top-level shift-rule fields of ``instance``'s file (the nodes' ``penalty_s`` is
    written with each node); ``{}`` when it has none, so older files stay as they were."""
    out: dict[str, Any] = {}
    if instance.resources:
        out["resources"] = [
            {"name": res.name, "capacity": res.capacity, "nodes": list(res.nodes)} for res in instance.resources
        ]
    if instance.pickup_delivery:
        out["pickup_delivery"] = [
            [pd.pickup, pd.delivery]
            if pd.max_ride_s is None
            else {"pickup": pd.pickup, "delivery": pd.delivery, "max_ride_s": pd.max_ride_s}
            for pd in instance.pickup_delivery
        ]
    if instance.objective is not None:
        out["objective"] = dict(instance.objective)
    return out
