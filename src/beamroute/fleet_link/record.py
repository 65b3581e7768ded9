"""Record the wire and check it (the tests and ``benchmarks/fleet.py``; ``docs/fleet_link.md``).

:class:`Recorder` subscribes to every VDA 5050 topic of a manufacturer and keeps each message
with its arrival time. :func:`check_wire` judges a recording on its own, from the messages
alone: every message passes the official schema of its topic; every task is served (its
``beamroute:serve`` action FINISHED) exactly once; no conflicting pair of tasks is served at
overlapping times (from the vehicles' state stamps), and no resource serves more than its
capacity at once; nothing is served by a vehicle after its
FATAL error; and how long after each FATAL error a new order (update) went to another vehicle.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..formats.instance_json import instance_from_dict
from .bus import Bus
from .wire import BrokerUrl, WireError, check_message, parse_stamp

__all__ = ["Recorder", "WireReport", "check_wire", "charger_rules"]


class Recorder:
    """Every message under ``{interface}/{major}/{manufacturer}/#``: ``(wall, topic, payload)``."""

    def __init__(
        self,
        broker: BrokerUrl,
        manufacturer: str,
        interface: str = "uagv",
        major: str = "v2",
        ca_file: str | None = None,
    ):
        self.messages: list[tuple[float, str, bytes]] = []
        self._lock = threading.Lock()
        self.bus = Bus(broker, f"beamroute-recorder-{time.time_ns() % 10**9}", self._got, ca_file=ca_file)
        self.bus.subscribe(f"{interface}/{major}/{manufacturer}/#")

    def _got(self, topic: str, payload: bytes) -> None:
        with self._lock:
            self.messages.append((time.time(), topic, payload))

    def start(self) -> Recorder:
        if not self.bus.start(10.0):
            raise RuntimeError("the recorder could not connect to the broker")
        time.sleep(0.2)  # the subscription is on its way
        return self

    def stop(self) -> list[tuple[float, str, bytes]]:
        self.bus.stop()
        with self._lock:
            return list(self.messages)


@dataclass
class WireReport:
    """What :func:`check_wire` found."""

    messages: int = 0
    invalid: list[str] = field(default_factory=list)
    served: dict[int, list[tuple[str, float, float]]] = field(default_factory=dict)  # node → [(serial, start, end)]
    missing: list[int] = field(default_factory=list)
    twice: list[int] = field(default_factory=list)
    overlaps: list[tuple[int, int]] = field(default_factory=list)
    overloads: list[tuple[int, float]] = field(default_factory=list)  # (node, wall stamp): began on a full resource
    #: charger name → [(serial, start, end)]: each charge (``startCharging`` RUNNING → FINISHED)
    charges: dict[str, list[tuple[str, float, float]]] = field(default_factory=dict)
    charger_overloads: list[tuple[str, float]] = field(default_factory=list)  # (charger, stamp): began on a full one
    after_fault: list[tuple[str, int]] = field(default_factory=list)
    reassign_s: list[float] = field(default_factory=list)  # FATAL error → next order to another vehicle (wall)

    @property
    def ok(self) -> bool:
        return not (
            self.invalid
            or self.missing
            or self.twice
            or self.overlaps
            or self.overloads
            or self.charger_overloads
            or self.after_fault
        )

    def summary(self) -> dict[str, Any]:
        return {
            "messages": self.messages,
            "invalid": len(self.invalid),
            "served": len(self.served),
            "missing": self.missing,
            "twice": self.twice,
            "overlaps": self.overlaps,
            "overloads": self.overloads,
            "charges": sum(map(len, self.charges.values())),
            "charger_overloads": self.charger_overloads,
            "after_fault": self.after_fault,
            "reassign_s": [round(x, 3) for x in self.reassign_s],
        }


def check_wire(
    messages: list[tuple[float, str, bytes]],
    tasks: int,
    conflicts: list[tuple[int, int]],
    resources: Sequence[tuple[int, set[int]]] = (),
    optional: Collection[int] = (),
    chargers: Sequence[tuple[str, int]] = (),
) -> WireReport:
    """Judge a recording (see the module docstring); ``tasks``: visit nodes 1..tasks; ``conflicts``:
    the instance's pairs; ``resources``: its shared resources ``(capacity, member nodes)``
    (:func:`~beamroute.fleet_link.live.instance_rules`): a service that began while
    ``capacity`` other member services ran is an ``overload``; ``optional``: the optional tasks
    (``penalty_s``), which a plan may drop: one never served is not ``missing`` (served twice
    still counts); ``chargers``: ``(name, capacity)`` of the instance's chargers
    (:func:`charger_rules`): a charge that began while ``capacity`` others ran at its charger
    is a ``charger_overload``."""
    rep = WireReport(messages=len(messages))
    action_node: dict[str, int] = {}
    action_charger: dict[str, str] = {}
    running: dict[str, tuple[str, float]] = {}
    finished: set[str] = set()
    fault_at: dict[str, tuple[float, float]] = {}  # serial → (stamp, wall) of its first FATAL state
    order_walls: list[tuple[float, str]] = []
    for wall, topic, payload in messages:
        name, serial = topic.split("/")[-1], topic.split("/")[-2]
        try:
            doc = json.loads(payload)
            check_message(name, doc)
        except (ValueError, WireError) as exc:
            rep.invalid.append(f"{topic}: {exc}"[:300])
            continue
        if name == "order":
            order_walls.append((wall, serial))
            _order_actions(doc, action_node, action_charger)
        elif name == "state":
            ts = parse_stamp(doc["timestamp"]) or 0.0
            if any(e["errorLevel"] == "FATAL" for e in doc["errors"]) and serial not in fault_at:
                fault_at[serial] = (ts, wall)
            for a in doc["actionStates"]:
                aid = a["actionId"]
                if aid in action_charger:
                    _charge_state(rep, a, serial, ts, action_charger[aid], running, finished)
                    continue
                if aid not in action_node:
                    continue
                if a["actionStatus"] == "RUNNING" and aid not in running:
                    running[aid] = (serial, ts)
                elif a["actionStatus"] == "FINISHED" and aid not in finished:
                    finished.add(aid)
                    who, start = running.get(aid, (serial, ts))
                    rep.served.setdefault(action_node[aid], []).append((who, start, ts))
                    if who in fault_at and start >= fault_at[who][0]:
                        rep.after_fault.append((who, action_node[aid]))
    _judge(rep, tasks, conflicts, fault_at, order_walls, set(optional))
    rep.overloads = _overloads(rep.served, resources)
    rep.charger_overloads = [
        (name, s0)
        for name, capacity in chargers
        for _, s0 in _overloads({0: rep.charges.get(name, [])}, [(capacity, {0})])
    ]
    return rep


def _order_actions(doc: dict[str, Any], action_node: dict[str, int], action_charger: dict[str, str]) -> None:
    """An order's serve actions (actionId → visit node) and charges (actionId → charger name)."""
    for n in doc["nodes"]:
        for a in n.get("actions", []):
            p = {q["key"]: q["value"] for q in a.get("actionParameters", [])}
            if a["actionType"] == "beamroute:serve":
                action_node[a["actionId"]] = int(p["node"])
            elif a["actionType"] == "startCharging" and "charger" in p:
                action_charger[a["actionId"]] = str(p["charger"])


def _charge_state(
    rep: WireReport,
    a: dict[str, Any],
    serial: str,
    ts: float,
    charger: str,
    running: dict[str, tuple[str, float]],
    finished: set[str],
) -> None:
    """A ``startCharging`` action state: its first RUNNING starts the charge, FINISHED ends it."""
    aid = a["actionId"]
    if a["actionStatus"] == "RUNNING" and aid not in running:
        running[aid] = (serial, ts)
    elif a["actionStatus"] == "FINISHED" and aid not in finished:
        finished.add(aid)
        who, start = running.get(aid, (serial, ts))
        rep.charges.setdefault(charger, []).append((who, start, ts))


def charger_rules(instance: dict[str, Any]) -> list[tuple[str, int]]:
    """``(name, capacity)`` of each charger of an instance document (``check_wire``'s
    ``chargers``)."""
    return [(ch.name, ch.capacity) for ch in instance_from_dict(instance).chargers]


def _overloads(
    served: dict[int, list[tuple[str, float, float]]], resources: Sequence[tuple[int, set[int]]]
) -> list[tuple[int, float]]:
    """The services (node, start stamp) that began while ``capacity`` other services of one of
    their resources were running, by the vehicles' own reports."""
    out = []
    for capacity, members in resources:
        spans = sorted((s0, s1, v) for v in members for _, s0, s1 in served.get(v, []))
        for i, (s0, _, v) in enumerate(spans):
            if sum(1 for _, a1, _ in spans[:i] if a1 > s0) >= capacity:
                out.append((v, s0))
    return out


def _judge(
    rep: WireReport,
    tasks: int,
    conflicts: list[tuple[int, int]],
    fault_at: dict[str, tuple[float, float]],
    order_walls: list[tuple[float, str]],
    optional: set[int],
) -> None:
    rep.missing = [v for v in range(1, tasks + 1) if v not in rep.served and v not in optional]
    rep.twice = [v for v, got in rep.served.items() if len(got) > 1]
    for i, j in conflicts:
        for _, a0, a1 in rep.served.get(i, []):
            for _, b0, b1 in rep.served.get(j, []):
                if a0 < b1 and b0 < a1:
                    rep.overlaps.append((i, j))
    for serial, (_, wall) in fault_at.items():
        later = [w for w, s in order_walls if s != serial and w >= wall]
        if later:
            rep.reassign_s.append(min(later) - wall)
