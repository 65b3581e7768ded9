"""What the fleet link knows of one live plan on the wire: the vehicles' clock (:class:`Clock`),
each vehicle's state and order (:class:`Vehicle`), the plan's services, conflicts and what was
served (:class:`Live`), and the instance's conflict pairs (``docs/fleet_link.md``)."""

from __future__ import annotations

import asyncio
import time
from dataclasses import dataclass, field
from typing import Any

from ..formats.instance_json import instance_from_dict
from .release import Service

__all__ = [
    "Clock",
    "Vehicle",
    "Live",
    "conflict_pairs",
    "instance_rules",
    "resource_full",
    "unfinished_before",
    "fleet_view",
    "unserved_started",
    "service_time",
]


class Clock:
    """The plan's clock from the vehicles' state time stamps: the latest stamp, run on at the
    rate the stamps advance against the wall clock (a virtual fleet may run faster)."""

    def __init__(self) -> None:
        self.first: tuple[float, float] | None = None  # (stamp, wall)
        self.last: tuple[float, float] | None = None
        self.rate = 1.0
        self._high = 0.0

    def seen(self, stamp_s: float, wall: float) -> None:
        if self.first is None:
            self.first = (stamp_s, wall)
        if self.last is None or stamp_s >= self.last[0]:
            self.last = (stamp_s, wall)
        s0, w0 = self.first
        s1, w1 = self.last
        if w1 - w0 > 1.0 and s1 > s0:
            self.rate = (s1 - s0) / (w1 - w0)

    def now(self, wall: float | None = None) -> float:
        wall = time.time() if wall is None else wall
        t = wall if self.last is None else self.last[0] + self.rate * (wall - self.last[1])
        self._high = max(self._high, t)
        return self._high


@dataclass
class Vehicle:
    """A live plan's vehicle as the link sees it."""

    serial: str
    robot: int  # 0-based
    status: str = "dispatched"  # dispatched | running | back | down | silent
    order: dict[str, Any] | None = None  # the full order of the current revision
    services: list[Service] = field(default_factory=list)
    order_id: str = ""
    update_id: int = -1
    first: int = 0  # index of the wire order's first node in the full order
    released: int = -1  # index of the last released node in the full order
    needs_new_order: bool = False
    resend: bool = False
    last_send: float = 0.0  # wall time of the last order message
    cancel_id: str | None = None
    cancel_sent: bool = False  # the pending cancelOrder was published
    cancel_wall: float = 0.0  # when (wall s)
    dirty: bool = False
    headers: dict[str, int] = field(default_factory=dict)
    state: dict[str, Any] | None = None
    state_wall: float | None = None
    sent_wall: float | None = None
    online: bool | None = None
    fatal: bool = False
    speed_max: float | None = None
    down_posted: bool = False
    acked: bool = False  # its state has shown an order of the link's
    restored: bool = False  # resumed after a restart and not heard since: nothing is sent to it
    hold_until: float | None = None  # wall time its held services go to others (lost by its connection)
    hold_order: str = ""  # the orderId its held services are in
    actions: dict[str, str] = field(default_factory=dict)  # actionId → status on the wire

    def header(self, name: str) -> int:
        self.headers[name] = self.headers.get(name, -1) + 1
        return self.headers[name]


@dataclass
class Live:
    """A live plan."""

    plan_id: str
    interface: str
    manufacturer: str
    vehicles: dict[str, Vehicle]
    origin: float | None = None  # the vehicles' clock at the plan's t = 0
    revision: int = -1
    state: str = "waiting"  # waiting (for its plan) | dispatched | running | finished
    conflicts: dict[int, set[int]] = field(default_factory=dict)
    #: the instance's shared resources: (capacity, member nodes) — the release rule's 2 for them
    resources: list[tuple[int, set[int]]] = field(default_factory=list)
    starts: dict[int, float] = field(default_factory=dict)  # node → planned start (plan s), this revision
    robot_of: dict[int, str] = field(default_factory=dict)  # node → serial, this revision
    served: dict[int, dict[str, Any]] = field(default_factory=dict)  # node → {serial, start_s, end_s}
    failed: dict[int, str] = field(default_factory=dict)  # node → serial whose fault cut it short
    redo: dict[int, int] = field(default_factory=dict)  # new node → the original node
    #: node → (serial, actionId, duration) of a service held by a vehicle lost by its connection
    held: dict[int, tuple[str, str, float]] = field(default_factory=dict)
    action_node: dict[str, int] = field(default_factory=dict)  # serve actionId → node
    late_posted: set[int] = field(default_factory=set)
    pending: list[tuple[dict[str, Any], float]] = field(default_factory=list)  # (event, wall of its message)
    replanning: bool = False  # a batch of events is being re-planned (taken off ``pending``)
    last_at: float = 0.0
    n_nodes: int = 0
    conflict_n: int = 0  # the nodes ``conflicts`` covers
    reactions: list[tuple[str, float]] = field(default_factory=list)  # (event, message → updates out, wall s)
    replans: int = 0
    timings: list[tuple[float, float, float]] = field(default_factory=list)  # re-plan, orders, publish (s)
    orders_sent: int = 0
    worker: asyncio.Task | None = None
    saved: str = ""  # the link state last written to the database
    saved_sent: int = -1  # orders_sent then
    saved_at: float = 0.0  # and when (monotonic s)
    wake: asyncio.Event = field(default_factory=asyncio.Event)


def conflict_pairs(instance: dict[str, Any]) -> list[tuple[int, int]]:
    """The conflict pairs of an instance document, as the library reads it (a model's pairs are
    computed, not stored)."""
    return instance_rules(instance)[0]


def instance_rules(instance: dict[str, Any]) -> tuple[list[tuple[int, int]], list[tuple[int, set[int]]]]:
    """The conflict pairs and the shared resources ``(capacity, member nodes)`` of an instance
    document, as the library reads it (one parse)."""
    inst = instance_from_dict(instance)
    pairs = [(int(i), int(j)) for i, j in inst.conflicts.tolist()]
    return pairs, [(r.capacity, set(r.nodes)) for r in inst.resources]


def resource_full(live: Live, serial: str, node: int, start_s: float) -> bool:
    """A service of ``serial`` at ``node`` (planned to start at ``start_s``) waits: a resource
    of the node has ``capacity`` services of other vehicles that are planned before it and have
    not ended on the wire (running, still to come, or held by a vehicle lost on the wire). Rule 2
    of the release rule (``docs/fleet_link.md``) for a resource: at capacity 1 it is the rule of
    a conflict pair; the planned starts order the waits, so they form no cycle."""
    for capacity, members in live.resources:
        if node not in members:
            continue
        busy = sum(
            1
            for u in members
            if u != node
            and ((u in live.held and live.held[u][0] != serial) or unfinished_before(live, serial, u, start_s))
        )
        if busy >= capacity:
            return True
    return False


def unfinished_before(live: Live, serial: str, u: int, start_s: float) -> bool:
    """The service at node ``u`` is another vehicle's, planned to start before ``start_s``, and
    has not ended on the wire (its action neither ``FINISHED`` nor ``FAILED``) while its vehicle
    is neither down nor silent: a service after it waits (the release rule's 2)."""
    owner = live.robot_of.get(u)
    if owner is None or owner == serial or live.starts.get(u, float("inf")) >= start_s:
        return False
    if live.vehicles[owner].status in ("down", "silent"):
        return False
    got = live.served.get(u)
    return got is None or "end_s" not in got


def fleet_view(live: Live, plan_t: float | None, clock_rate: float, dropped: int) -> dict[str, Any]:
    """What ``GET /v1/plans/{id}`` adds for a live plan: ``fleet_state`` and ``fleet``."""
    state = None if live.state == "waiting" else live.state
    reactions = sorted(round(x, 3) for _, x in live.reactions)
    by_type: dict[str, list[float]] = {}
    for kind, x in live.reactions:
        by_type.setdefault(kind, []).append(round(x, 3))
    return {
        "fleet_state": state,
        "fleet": {
            "interface": live.interface,
            "manufacturer": live.manufacturer,
            "revision": live.revision,
            "plan_t_s": plan_t,
            "clock_rate": round(clock_rate, 3),
            "served": {str(live.redo.get(k, k)): val for k, val in sorted(live.served.items())},
            "replans": live.replans,
            "messages_sent": live.orders_sent,
            "dropped_messages": dropped,
            "held": {str(live.redo.get(k, k)): h[0] for k, h in sorted(live.held.items())},
            "reaction_s": reactions,
            "reaction_by_event_s": by_type,
            "replan_timings_s": live.timings,
            "vehicles": {
                s: {
                    "status": v.status,
                    "orderId": v.order_id,
                    "orderUpdateId": v.update_id,
                    "lastNodeId": None if v.state is None else v.state.get("lastNodeId"),
                    "online": v.online,
                    "speed_max": v.speed_max,
                }
                for s, v in live.vehicles.items()
            },
        },
    }


def unserved_started(live: Live, serial: str, at: float) -> list[int]:
    """Nodes of ``serial``'s route planned to start by ``at`` (plan s) that the wire shows not
    served (cut short by a fault, or never begun)."""
    out = [node for node, owner in live.failed.items() if owner == serial]
    for node, owner in live.robot_of.items():
        done = live.served.get(node)
        if (
            owner == serial
            and live.starts.get(node, float("inf")) <= at
            and node not in out
            and (done is None or "end_s" not in done)
        ):
            out.append(node)
    return sorted(out)


def service_time(live: Live, node: int) -> float:
    """The service duration of ``node`` in the current orders (5 s when no order has it)."""
    for v in live.vehicles.values():
        for s in v.services:
            if s.node == node:
                return s.duration_s
    return 5.0
