"""The release rule and the shape of orders on the wire (``docs/fleet_link.md``, "Timing").

A robot's order of a revision (``vda5050_orders`` through the service's ``revision_orders``)
is its whole route, every node released. On the wire the base (released nodes) reaches only
as far as the plan allows *now*: the base runs through every node up to the next **service
node** (a node with a ``beamroute:serve`` action) and includes it only when

* its planned start ``t_i`` is near: ``now ≥ t_i − d_i``, where ``d_i`` is the drive over the
  edge into it at the edge's ``maxSpeed`` (the fastest the vehicle may go), so the vehicle
  waits at the node before and arrives at ``t_i`` at the earliest — never early; and
* every conflicting service planned before it on another robot (``h_ij = 1``, ``t_j < t_i``)
  has ended on the wire (its action FINISHED or FAILED, or its robot down): a vehicle running
  late cannot push a service into an interfering overlap, whatever the lateness.

The planned times order the services, so the waits form no cycle.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .wire import parse_stamp, stamp

__all__ = ["Service", "services_of", "release_index", "wire_nodes", "same_base", "SERVE_ACTION"]

SERVE_ACTION = "beamroute:serve"


@dataclass(frozen=True)
class Service:
    """A service node of an order: its index in the order's nodes, the visit node, the planned
    start (plan seconds), the duration, the drive into it (seconds at ``maxSpeed``), the actionId."""

    index: int
    node: int
    start_s: float
    duration_s: float
    drive_s: float
    action_id: str


def services_of(order: dict[str, Any]) -> list[Service]:
    """The services of a full order (its ``startTime`` parameters are on the 1970 clock of the
    export: seconds since the epoch are plan seconds)."""
    out = []
    edges = {e["sequenceId"]: e for e in order["edges"]}
    for i, node in enumerate(order["nodes"]):
        for a in node.get("actions", []):
            if a.get("actionType") != SERVE_ACTION:
                continue
            params = {p["key"]: p["value"] for p in a.get("actionParameters", [])}
            edge = edges.get(node["sequenceId"] - 1)
            drive = 0.0
            if edge is not None and edge.get("length") is not None and edge.get("maxSpeed"):
                drive = float(edge["length"]) / float(edge["maxSpeed"])
            start = parse_stamp(params.get("startTime"))
            out.append(
                Service(
                    i,
                    int(params["node"]),
                    float(start or 0.0),
                    float(params.get("duration", 0.0)),
                    drive,
                    a["actionId"],
                )
            )
    return out


def release_index(
    order: dict[str, Any], services: list[Service], now_s: float, cleared: Callable[[Service], bool], at_least: int = 0
) -> int:
    """The index of the last node of the base now: every node up to the first service node that
    may not start yet (the rule of the module docstring). ``cleared(s)``: the conflicting
    services before ``s`` have ended."""
    limit = len(order["nodes"]) - 1
    for s in services:
        if s.index <= at_least:
            continue
        if now_s < s.start_s - s.drive_s or not cleared(s):
            limit = s.index - 1
            break
    return max(limit, at_least, 0)


def wire_nodes(
    order: dict[str, Any], first: int, released: int, rename: dict[str, str] | None = None, start_s: float = 0.0
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The nodes ``first..`` of a full order and the edges between them, ``released`` the last
    node of the base (edges released when both ends are); service start times moved by
    ``start_s`` (the wall-clock time of the plan's t = 0); ``rename`` maps nodeIds."""
    rename = rename or {}
    nodes = []
    for i, n in enumerate(order["nodes"][first:], start=first):
        node = copy.deepcopy(n)
        node["nodeId"] = rename.get(node["nodeId"], node["nodeId"])
        node["released"] = i <= released
        for a in node.get("actions", []):
            for p in a.get("actionParameters", []):
                if p["key"] == "startTime":
                    t = parse_stamp(p["value"])
                    if t is not None:
                        p["value"] = stamp(start_s + t)
        nodes.append(node)
    lo = order["nodes"][first]["sequenceId"]
    hi_released = order["nodes"][released]["sequenceId"] if released >= first else -1
    edges = []
    for e in order["edges"]:
        if e["sequenceId"] < lo:
            continue
        edge = copy.deepcopy(e)
        edge["startNodeId"] = rename.get(edge["startNodeId"], edge["startNodeId"])
        edge["endNodeId"] = rename.get(edge["endNodeId"], edge["endNodeId"])
        edge["edgeId"] = f"{edge['startNodeId']}->{edge['endNodeId']}"
        edge["released"] = edge["sequenceId"] < hi_released
        edges.append(edge)
    return nodes, edges


def _key(node: dict[str, Any]) -> tuple[Any, ...]:
    return (node["nodeId"], node["sequenceId"], tuple(a["actionId"] for a in node.get("actions", [])))


def same_base(old: dict[str, Any], new: dict[str, Any], upto: int) -> bool:
    """The new order keeps the old one's nodes ``0..upto`` (what was released): an order update
    may follow; else VDA 5050 needs the order cancelled first."""
    a, b = old["nodes"], new["nodes"]
    return len(b) > upto and all(_key(a[i]) == _key(b[i]) for i in range(upto + 1))
