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

__all__ = ["Clock", "Vehicle", "Live", "conflict_pairs"]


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
    dirty: bool = False
    headers: dict[str, int] = field(default_factory=dict)
    state: dict[str, Any] | None = None
    state_wall: float | None = None
    sent_wall: float | None = None
    online: bool | None = None
    fatal: bool = False
    speed_max: float | None = None
    down_posted: bool = False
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
    starts: dict[int, float] = field(default_factory=dict)  # node → planned start (plan s), this revision
    robot_of: dict[int, str] = field(default_factory=dict)  # node → serial, this revision
    served: dict[int, dict[str, Any]] = field(default_factory=dict)  # node → {serial, start_s, end_s}
    failed: dict[int, str] = field(default_factory=dict)  # node → serial whose fault cut it short
    redo: dict[int, int] = field(default_factory=dict)  # new node → the original node
    action_node: dict[str, int] = field(default_factory=dict)  # serve actionId → node
    late_posted: set[int] = field(default_factory=set)
    pending: list[tuple[dict[str, Any], float]] = field(default_factory=list)  # (event, wall of its message)
    last_at: float = 0.0
    n_nodes: int = 0
    conflict_n: int = 0  # the nodes ``conflicts`` covers
    reactions: list[tuple[str, float]] = field(default_factory=list)  # (event, message → updates out, wall s)
    replans: int = 0
    timings: list[tuple[float, float, float]] = field(default_factory=list)  # re-plan, orders, publish (s)
    orders_sent: int = 0
    worker: asyncio.Task | None = None
    wake: asyncio.Event = field(default_factory=asyncio.Event)


def conflict_pairs(instance: dict[str, Any]) -> list[tuple[int, int]]:
    """The conflict pairs of an instance document, as the library reads it (a model's pairs are
    computed, not stored)."""
    return [(int(i), int(j)) for i, j in instance_from_dict(instance).conflicts.tolist()]
