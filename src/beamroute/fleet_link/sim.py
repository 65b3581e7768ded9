"""``beamroute fleet-sim``: virtual AGVs that speak VDA 5050 2.1 over MQTT (``docs/fleet_link.md``).

Each vehicle accepts an ``order`` and its updates (same ``orderId``, higher ``orderUpdateId``,
stitched at the last base node), drives along the released edges at ``maxSpeed`` (the robot's
speed of the instance, capped by the lane), stops at the last released node and waits there
for more, runs the ``beamroute:serve`` action of a node for its ``duration`` and the standard's
``startCharging`` for its ``duration`` too, not before its ``startTime`` (it stands at the
charger, its ``batteryState`` says ``charging``; ``stopCharging`` then ends at once), and takes the instant action
``cancelOrder`` (it stops at the node it drives to; a running service or charge ends first).
It publishes ``state`` on every change and at least once a second, ``connection`` (ONLINE;
OFFLINE on exit; CONNECTIONBROKEN as its last will) and a ``factsheet``. Times are
simulated: the clock starts at the wall-clock time of the start and runs ``speedup`` times as
fast; every time stamp is on that clock. ``fail`` makes a vehicle stop that many simulated
seconds after its first order and report a FATAL error; ``drop`` breaks a vehicle's connection
(no DISCONNECT: the broker sends its last will) that many simulated seconds after its first order
while it drives on and serves its base, for good or for a while. What it does goes to ``log``
as JSON Lines.
"""

from __future__ import annotations

import functools
import json
import math
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .bus import Bus
from .sim_faults import Drop, parse_drop, parse_fail
from .wire import VERSION, BrokerUrl, WireError, decode, parse_stamp, parse_topic, stamp, topic

__all__ = ["FleetSim", "Vehicle", "Drop", "SERVE_ACTION", "parse_fail", "parse_drop"]

SERVE_ACTION = "beamroute:serve"
#: VDA 5050's predefined charging actions (§6.8.1), as beamroute's orders carry them
START_CHARGING, STOP_CHARGING = "startCharging", "stopCharging"
#: a vehicle's state goes out at least this often (wall seconds), and on every change
STATE_PERIOD_S = 0.5


@dataclass
class Vehicle:
    """One virtual AGV: position, order, progress, actions."""

    serial: str
    speed: float
    xy: tuple[float, float]
    fail_after: float | None = None
    drop: Drop | None = None  # when its connection breaks (--drop)
    cut_at: float | None = None  # simulated time its connection broke (None: connected)
    services_started: int = 0
    order_id: str = ""
    update_id: int = 0
    nodes: list[dict[str, Any]] = field(default_factory=list)
    edges: list[dict[str, Any]] = field(default_factory=list)
    at: int = -1  # index in nodes of the last node reached
    last_node: str = ""
    last_seq: int = 0
    actions: dict[str, dict[str, Any]] = field(default_factory=dict)  # actionId → actionState
    serving: tuple[str, float] | None = None  # (actionId, end time) of a service or a charge
    charging: bool = False  # the running action in ``serving`` is a charge
    cancelling: str | None = None  # the cancelOrder actionId
    first_order_t: float | None = None
    failed: bool = False
    errors: list[dict[str, Any]] = field(default_factory=list)
    driving: bool = False
    header: dict[str, int] = field(default_factory=dict)
    dirty: bool = True

    def next_header(self, name: str) -> int:
        self.header[name] = self.header.get(name, -1) + 1
        return self.header[name]


def _no_log(rec: dict[str, Any]) -> None:
    pass


class FleetSim:
    """The virtual fleet. :meth:`run` until :meth:`stop` (or ``duration_s`` wall seconds)."""

    def __init__(
        self,
        broker: BrokerUrl,
        manufacturer: str,
        serials: list[str],
        instance: Any,
        *,
        interface: str = "uagv",
        major: str = "v2",
        speedup: float = 1.0,
        seed: int = 0,
        fail: dict[str, float] | None = None,
        log: Callable[[dict[str, Any]], None] | None = None,
        ca_file: str | None = None,
        tick_s: float = 0.01,
        drop: dict[str, Drop] | None = None,
    ):
        self.manufacturer, self.interface, self.major = manufacturer, interface, major
        self.speedup, self.tick_s = float(speedup), tick_s
        self.rng = random.Random(seed)
        self._log: Callable[[dict[str, Any]], None] = log or _no_log
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.wall0 = time.time()
        fail = fail or {}
        self.vehicles: dict[str, Vehicle] = {}
        for k, s in enumerate(serials):
            speed = float(instance.robot_speed(k)) if k < instance.robots else float(instance.speed)
            start = instance.robot_start(k) if k < instance.robots else instance.depot_xy
            self.vehicles[s] = Vehicle(s, speed, (float(start[0]), float(start[1])), fail.get(s), (drop or {}).get(s))
        self._inbox: list[tuple[str, bytes]] = []
        self.buses: dict[str, Bus] = {}
        for s in serials:
            will = (self._topic(s, "connection"), json.dumps(self._connection(self.vehicles[s], "CONNECTIONBROKEN")))
            self.buses[s] = Bus(
                broker,
                f"beamroute-sim-{manufacturer}-{s}-{self.rng.getrandbits(32):08x}",
                self._received,
                functools.partial(self._online, s),
                ca_file=ca_file,
                will=will,
            )
            self.buses[s].subscribe(self._topic(s, "order"))
            self.buses[s].subscribe(self._topic(s, "instantActions"))

    # ------------------------------------------------------------------ clock, topics, log
    def now(self) -> float:
        """Simulated seconds since the epoch."""
        return self.wall0 + (time.time() - self.wall0) * self.speedup

    def _topic(self, serial: str, name: str) -> str:
        return topic(self.interface, self.major, self.manufacturer, serial, name)

    def log(self, event: str, serial: str | None = None, **fields: Any) -> None:
        rec = {"t": stamp(self.now()), "event": event}
        if serial is not None:
            rec["serial"] = serial
        rec.update(fields)
        self._log(rec)

    def _header(self, v: Vehicle, name: str) -> dict[str, Any]:
        return {
            "headerId": v.next_header(name),
            "timestamp": stamp(self.now()),
            "version": VERSION,
            "manufacturer": self.manufacturer,
            "serialNumber": v.serial,
        }

    def _connection(self, v: Vehicle, what: str) -> dict[str, Any]:
        return {**self._header(v, "connection"), "connectionState": what}

    def _online(self, serial: str) -> None:
        v = self.vehicles[serial]
        with self._lock:
            conn = self._connection(v, "ONLINE")
            fact = self._factsheet(v)
            v.dirty = True
        bus = self.buses[serial]
        bus.publish(self._topic(serial, "connection"), conn, qos=1, retain=True)
        bus.publish(self._topic(serial, "factsheet"), fact, qos=1, retain=True)
        self.log("online", serial)

    def _factsheet(self, v: Vehicle) -> dict[str, Any]:
        return {
            **self._header(v, "factsheet"),
            "typeSpecification": {
                "seriesName": "beamroute-virtual",
                "agvKinematic": "DIFF",
                "agvClass": "CARRIER",
                "maxLoadMass": 0,
                "localizationTypes": ["NATURAL"],
                "navigationTypes": ["AUTONOMOUS"],
            },
            "physicalParameters": {
                "speedMin": 0.0,
                "speedMax": v.speed,
                "accelerationMax": 10.0,
                "decelerationMax": 10.0,
                "heightMax": 1.0,
                "width": 0.6,
                "length": 0.8,
            },
            "protocolLimits": {
                "maxStringLens": {},
                "maxArrayLens": {},
                "timing": {"minOrderInterval": 0.0, "minStateInterval": 0.0},
            },
            "protocolFeatures": {
                "optionalParameters": [],
                "agvActions": [
                    {"actionType": SERVE_ACTION, "actionScopes": ["NODE"]},
                    {"actionType": START_CHARGING, "actionScopes": ["NODE"]},
                    {"actionType": STOP_CHARGING, "actionScopes": ["NODE"]},
                    {"actionType": "cancelOrder", "actionScopes": ["INSTANT"]},
                ],
            },
            "agvGeometry": {},
            "loadSpecification": {},
        }

    def _state(self, v: Vehicle) -> dict[str, Any]:
        ahead = range(v.at + 1, len(v.nodes)) if v.at >= 0 else range(len(v.nodes))
        node_states = [
            {
                "nodeId": v.nodes[i]["nodeId"],
                "sequenceId": v.nodes[i]["sequenceId"],
                "released": bool(v.nodes[i].get("released")),
            }
            for i in ahead
        ]
        first_edge = v.at if v.at >= 0 else 0
        edge_states = [
            {"edgeId": e["edgeId"], "sequenceId": e["sequenceId"], "released": bool(e.get("released"))}
            for e in v.edges[first_edge:]
        ]
        return {
            **self._header(v, "state"),
            "orderId": v.order_id,
            "orderUpdateId": v.update_id,
            "lastNodeId": v.last_node,
            "lastNodeSequenceId": v.last_seq,
            "nodeStates": node_states,
            "edgeStates": edge_states,
            "driving": v.driving,
            "actionStates": list(v.actions.values()),
            "batteryState": {"batteryCharge": 100.0, "charging": v.charging},
            "operatingMode": "AUTOMATIC",
            "errors": list(v.errors),
            "safetyState": {"eStop": "NONE", "fieldViolation": False},
            "agvPosition": {"x": v.xy[0], "y": v.xy[1], "theta": 0.0, "mapId": "map", "positionInitialized": True},
        }

    # ------------------------------------------------------------------ messages in
    def _received(self, topic_text: str, payload: bytes) -> None:
        with self._lock:
            self._inbox.append((topic_text, payload))

    def _handle(self, topic_text: str, payload: bytes) -> None:
        parts = parse_topic(topic_text)
        if parts is None or parts[3] not in self.vehicles:
            return
        v, name = self.vehicles[parts[3]], parts[4]
        try:
            doc = decode(name, payload)
        except WireError as exc:
            self.log("rejected", v.serial, topic=name, why=str(exc))
            return
        if doc.get("serialNumber") != v.serial:
            self.log("rejected", v.serial, topic=name, why="serialNumber is not this vehicle's")
            return
        if name == "order":
            self._order(v, doc)
        elif name == "instantActions":
            for a in doc["actions"]:
                self._instant(v, a)

    def _order(self, v: Vehicle, doc: dict[str, Any]) -> None:
        if v.failed:
            self.log("order_ignored", v.serial, orderId=doc["orderId"], why="the vehicle has a FATAL error")
            return
        oid, uid = doc["orderId"], int(doc["orderUpdateId"])
        nodes = sorted(doc["nodes"], key=lambda n: n["sequenceId"])
        edges = sorted(doc["edges"], key=lambda e: e["sequenceId"])
        if oid == v.order_id:
            if uid <= v.update_id:
                self.log("order_ignored", v.serial, orderId=oid, orderUpdateId=uid, why="not a newer update")
                return
            # stitch: the update's first node is the last base node of the order so far
            base = [i for i, n in enumerate(v.nodes) if n.get("released")]
            last = v.nodes[base[-1]] if base else None
            if (
                last is None
                or not nodes
                or nodes[0]["sequenceId"] != last["sequenceId"]
                or nodes[0]["nodeId"] != last["nodeId"]
            ):
                self.log(
                    "order_rejected",
                    v.serial,
                    orderId=oid,
                    orderUpdateId=uid,
                    why="the update does not start at the last base node",
                )
                v.errors.append(
                    {
                        "errorType": "orderUpdateError",
                        "errorLevel": "WARNING",
                        "errorDescription": "update does not start at the last base node",
                    }
                )
                v.dirty = True
                return
            keep = base[-1]
            v.nodes = v.nodes[:keep] + nodes
            v.edges = [e for e in v.edges if e["sequenceId"] < last["sequenceId"]] + edges
            v.update_id = uid
            for n in nodes[1:]:
                for a in n.get("actions", []):
                    v.actions.setdefault(
                        a["actionId"],
                        {"actionId": a["actionId"], "actionType": a["actionType"], "actionStatus": "WAITING"},
                    )
            self.log(
                "order_update",
                v.serial,
                orderId=oid,
                orderUpdateId=uid,
                released=[n["nodeId"] for n in nodes if n.get("released")],
            )
        else:
            if v.nodes and not self._idle(v):
                self.log("order_rejected", v.serial, orderId=oid, why="a new order while the last one runs")
                v.errors.append(
                    {
                        "errorType": "orderError",
                        "errorLevel": "WARNING",
                        "errorDescription": "new order while the current one is active",
                    }
                )
                v.dirty = True
                return
            v.order_id, v.update_id, v.nodes, v.edges, v.at = oid, uid, nodes, edges, -1
            v.actions = {
                a["actionId"]: {"actionId": a["actionId"], "actionType": a["actionType"], "actionStatus": "WAITING"}
                for n in nodes
                for a in n.get("actions", [])
            }
            v.errors = [e for e in v.errors if e["errorLevel"] == "FATAL"]
            if v.first_order_t is None:
                v.first_order_t = self.now()
            self.log(
                "order",
                v.serial,
                orderId=oid,
                orderUpdateId=uid,
                nodes=len(nodes),
                released=sum(bool(n.get("released")) for n in nodes),
            )
        v.dirty = True

    def _idle(self, v: Vehicle) -> bool:
        """No released node ahead and no action running: the order is done (or cancelled)."""
        ahead = any(n.get("released") for n in v.nodes[v.at + 1 :])
        return not ahead and v.serving is None and not v.driving

    def _instant(self, v: Vehicle, a: dict[str, Any]) -> None:
        aid = a["actionId"]
        if a["actionType"] == "cancelOrder":
            v.actions[aid] = {"actionId": aid, "actionType": "cancelOrder", "actionStatus": "RUNNING"}
            v.cancelling = aid
            # everything after the node being driven to goes; waiting actions fail
            target = v.at + 1 if v.driving else v.at
            dropped = v.nodes[target + 1 :] if target >= 0 else v.nodes
            for n in dropped:
                for na in n.get("actions", []):
                    st = v.actions.get(na["actionId"])
                    if st is not None and st["actionStatus"] == "WAITING":
                        st["actionStatus"] = "FAILED"
                        st["resultDescription"] = "cancelled"
            v.nodes = v.nodes[: max(target + 1, 0)]
            v.edges = [e for e in v.edges if v.nodes and e["sequenceId"] < v.nodes[-1]["sequenceId"]]
            self.log("cancel_order", v.serial, orderId=v.order_id)
        else:
            v.actions[aid] = {
                "actionId": aid,
                "actionType": a["actionType"],
                "actionStatus": "FAILED",
                "resultDescription": "not supported",
            }
        v.dirty = True

    # ------------------------------------------------------------------ the simulation
    def _step(self, v: Vehicle, now: float, dt: float) -> None:
        if v.failed:
            return
        if v.fail_after is not None and v.first_order_t is not None and now - v.first_order_t >= v.fail_after:
            v.failed, v.driving, v.dirty = True, False, True
            v.errors.append(
                {
                    "errorType": "beamroute:fault",
                    "errorLevel": "FATAL",
                    "errorDescription": "simulated fault (--fail): the vehicle stopped",
                }
            )
            if v.serving is not None:
                v.actions[v.serving[0]].update(actionStatus="FAILED", resultDescription="vehicle fault")
                v.serving, v.charging = None, False
            self.log("fault", v.serial, lastNodeId=v.last_node)
            return
        if v.serving is not None:
            aid, end = v.serving
            if now >= end:
                v.actions[aid]["actionStatus"] = "FINISHED"
                self.log("charged" if v.charging else "served", v.serial, actionId=aid, nodeId=v.last_node)
                v.serving, v.charging, v.dirty = None, False, True
            else:
                return
        # run the node's remaining actions (arrival)
        if v.at >= 0 and self._start_actions(v, v.nodes[v.at], now):
            return
        nxt = v.at + 1
        if nxt >= len(v.nodes) or not v.nodes[nxt].get("released"):
            if v.driving:
                v.driving, v.dirty = False, True
            if v.cancelling is not None:
                v.actions[v.cancelling]["actionStatus"] = "FINISHED"
                v.cancelling, v.dirty = None, True
            return
        node = v.nodes[nxt]
        pos = node.get("nodePosition")
        edge = next((e for e in v.edges if e["sequenceId"] == node["sequenceId"] - 1), None)
        speed = min(v.speed, float(edge["maxSpeed"])) if edge is not None and "maxSpeed" in edge else v.speed
        if pos is None:  # no positions (a travel matrix): the edge's length, else at once
            target = v.xy
        else:
            target = (float(pos["x"]), float(pos["y"]))
        dist = math.dist(v.xy, target)
        step = speed * dt
        if not v.driving:
            v.driving, v.dirty = True, True
        if dist <= step + 1e-9:
            v.xy = target
            v.at, v.last_node, v.last_seq = nxt, node["nodeId"], int(node["sequenceId"])
            v.dirty = True
            self.log("reached", v.serial, nodeId=node["nodeId"], sequenceId=node["sequenceId"])
            if not self._start_actions(v, node, now) and not (
                nxt + 1 < len(v.nodes) and v.nodes[nxt + 1].get("released")
            ):
                v.driving = False
        else:
            f = step / dist
            v.xy = (v.xy[0] + (target[0] - v.xy[0]) * f, v.xy[1] + (target[1] - v.xy[1]) * f)

    def _start_actions(self, v: Vehicle, node: dict[str, Any], now: float) -> bool:
        """Start the node's waiting actions; ``True`` while one runs (the vehicle stands)."""
        for a in node.get("actions", []):
            st = v.actions.get(a["actionId"])
            if st is None or st["actionStatus"] != "WAITING":
                continue
            if a["actionType"] in (SERVE_ACTION, START_CHARGING):
                params = {p["key"]: p["value"] for p in a.get("actionParameters", [])}
                try:
                    duration = max(float(params.get("duration", 0.0)), 0.0)
                except (TypeError, ValueError):
                    duration = 0.0
                begin = parse_stamp(params.get("startTime")) if a["actionType"] == START_CHARGING else None
                if begin is not None and now < begin:  # the charger is planned busy until then: it waits there
                    if v.driving:
                        v.driving, v.dirty = False, True
                    return True
                st["actionStatus"] = "RUNNING"
                if a["actionType"] == START_CHARGING:  # it stands at the charger for the planned stay
                    v.serving, v.charging, v.driving, v.dirty = (a["actionId"], now + duration), True, False, True
                    self.log(
                        "charge",
                        v.serial,
                        actionId=a["actionId"],
                        charger=params.get("charger"),
                        nodeId=node["nodeId"],
                        duration_s=duration,
                    )
                    return True
                v.serving = (a["actionId"], now + duration)
                v.services_started += 1
                v.driving, v.dirty = False, True
                self.log(
                    "serve",
                    v.serial,
                    actionId=a["actionId"],
                    node=params.get("node"),
                    task=params.get("task"),
                    nodeId=node["nodeId"],
                    duration_s=duration,
                )
                return True
            st["actionStatus"] = "FINISHED"
            v.dirty = True
        return False

    def run(self, duration_s: float | None = None) -> None:
        """Connect every vehicle and simulate until :meth:`stop` (or ``duration_s`` wall seconds)."""
        for bus in self.buses.values():
            bus.start(wait_s=0.0)
        self.log("start", vehicles=list(self.vehicles), speedup=self.speedup)
        end = None if duration_s is None else time.monotonic() + duration_s
        last = self.now()
        sent: dict[str, float] = {}
        while not self._stop.is_set() and (end is None or time.monotonic() < end):
            with self._lock:
                inbox, self._inbox = self._inbox, []
                for t, p in inbox:
                    self._handle(t, p)
                now = self.now()
                dt, last = now - last, now
                out = []
                links = self._links(now)
                for v in self.vehicles.values():
                    self._step(v, now, dt)
                    wall = time.monotonic()
                    if v.dirty or wall - sent.get(v.serial, 0.0) >= STATE_PERIOD_S:
                        out.append((v.serial, self._state(v)))
                        v.dirty = False
                        sent[v.serial] = wall
            for s, cut in links:  # outside the lock: paho's thread may be waiting for it
                if cut:
                    self.buses[s].cut()
                else:
                    self.buses[s].resume()
            for s, doc in out:
                self.buses[s].publish(self._topic(s, "state"), doc, qos=0)
            time.sleep(self.tick_s)
        for s, v in self.vehicles.items():
            with self._lock:
                off = json.dumps(self._connection(v, "OFFLINE"))
            self.buses[s].stop(last=(self._topic(s, "connection"), off))
        self.log("stop")

    def _links(self, now: float) -> list[tuple[str, bool]]:
        """The connections to break (``True``) or restore now (``--drop``)."""
        out = []
        for v in self.vehicles.values():
            if v.drop is None or v.first_order_t is None:
                continue
            d = v.drop
            due = (
                v.services_started >= d.at_service
                if d.at_service is not None
                else d.after_s is not None and now - v.first_order_t >= d.after_s
            )
            if v.cut_at is None and due:
                v.cut_at = now
                out.append((v.serial, True))
                self.log("connection_lost", v.serial, lastNodeId=v.last_node, back_after_s=d.back_s)
            elif v.cut_at is not None and d.back_s is not None and now - v.cut_at >= d.back_s:
                v.drop, v.cut_at, v.dirty = None, None, True
                out.append((v.serial, False))
                self.log("reconnect", v.serial, lastNodeId=v.last_node)
        return out

    def stop(self) -> None:
        self._stop.set()
