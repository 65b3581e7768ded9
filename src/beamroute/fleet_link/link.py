"""The service side of the fleet link (``beamroute serve --mqtt``; ``docs/fleet_link.md``).

A plan posted with ``fleet: {interface, manufacturer, serials}`` is *live*. The link subscribes
to its vehicles' ``state``, ``connection`` and ``factsheet``; when the plan's solve has ended it
publishes one ``order`` per vehicle and from then on, every tick, extends each base by the
release rule (:mod:`.release`) with order updates (same ``orderId``, ``orderUpdateId`` + 1,
stitched at the last base node). The wire becomes events (:data:`EVENTS` below), re-planned by
the service's own path (:func:`beamroute.service.app.apply_events`), and each new revision goes
out as order updates — or ``cancelOrder`` and a new order where a released base changed.

Everything runs on the service's event loop; paho's thread only hands messages over. A message
is checked against its official schema first (:func:`.wire.decode`); one that fails is logged
and dropped. Nothing from a vehicle names a file: serials are matched against the plans' own.
"""

from __future__ import annotations

import asyncio
import functools
import json
import logging
import time
from contextlib import asynccontextmanager
from typing import Any

from ..service.app import ApiError, apply_events, create_app, revision_orders
from ..service.config import ServiceConfig
from .bus import Bus
from .hold import LOST, blocks, expired, hold_services, to_hand_on
from .live import Clock, Live, Vehicle, conflict_pairs, fleet_view, service_time, unserved_started
from .persist import overlay, restore, snapshot
from .release import Service, release_index, same_base, services_of, wire_nodes
from .wire import (
    VERSION,
    BrokerUrl,
    WireError,
    decode,
    parse_broker,
    parse_stamp,
    parse_topic,
    stamp,
    topic,
    with_credentials,
)

__all__ = ["FleetLink", "link_lifespan", "link_broker", "app_from_env", "EVENTS"]

log = logging.getLogger("beamroute.fleet_link")

#: how the wire becomes events (docs/fleet_link.md, "Events")
EVENTS = {
    "FATAL error in state, connection OFFLINE / CONNECTIONBROKEN, no state for --vehicle-timeout": "robot_down",
    "back ONLINE and no FATAL error": "robot_up",
    "a service starts more than --delay-threshold plan seconds after its plan": "delay",
    "a service cut short by a fault": "new_task at the same node (served again by another vehicle)",
}
TICK_S = 0.05
#: a last will (CONNECTIONBROKEN) stands when this many wall seconds pass without the link losing
#: the broker itself and without a word from the vehicle
BROKEN_GRACE_S = 0.4
#: a vehicle whose state shows no sign of its order this many wall seconds after it was sent gets
#: the order again, whole
RESEND_S = 1.0
#: a live plan's link state is written at most this often (wall seconds) — and whenever orders went out
SAVE_S = 0.5


class FleetLink:
    """The link of one service: one MQTT connection, the live plans."""

    def __init__(self, app: Any, config: ServiceConfig, broker: BrokerUrl):
        self.app, self.config, self.broker = app, config, broker
        self.major = config.mqtt_major
        self.live: dict[str, Live] = {}
        self.by_vehicle: dict[tuple[str, str, str], str] = {}  # (interface, manufacturer, serial) → plan id
        self.clock = Clock()
        self.loop: asyncio.AbstractEventLoop | None = None
        self.dropped = 0
        self.connected_since = time.time()  # silence is counted from here after a reconnect
        self._ticker: asyncio.Task | None = None
        self.bus = Bus(
            broker,
            f"beamroute-serve-{int(time.time() * 1000) % 10**9}",
            self._received,
            self._reconnected,
            ca_file=config.mqtt_ca_file,
        )

    # ------------------------------------------------------------------ life cycle
    async def start(self) -> None:
        self.loop = asyncio.get_running_loop()
        self.app.state.manager.listeners.append(self._notified)
        self.app.state.plan_extra = self.plan_extra
        await self._resume()
        await asyncio.to_thread(self.bus.start, 5.0)
        self._ticker = asyncio.create_task(self._tick())

    async def _resume(self) -> None:
        """The live plans a previous run of the service left unfinished carry on: the same
        orderIds and orderUpdateIds, the base as released (``docs/fleet_link.md``, "Restarts")."""
        store = self.app.state.store
        for plan_id, text in await asyncio.to_thread(store.links):
            try:
                live, kept = restore(text)
            except (ValueError, KeyError, TypeError, IndexError) as exc:
                log.error("fleet link: plan %s: its kept link state is unreadable (%s); not resumed", plan_id, exc)
                continue
            if live.state in ("waiting", "finished") or store.latest(plan_id) is None:
                continue
            self._attach(live)
            await self._load(live)
            overlay(live, kept)
            live.saved = text
            log.warning(
                "fleet link: plan %s resumed (revision %s, %s vehicles)", plan_id, live.revision, len(live.vehicles)
            )

    def _attach(self, live: Live) -> None:
        """Subscribe to a live plan's vehicles and start its worker."""
        self.live[live.plan_id] = live
        for s in live.vehicles:
            self.by_vehicle[(live.interface, live.manufacturer, s)] = live.plan_id
            for name in ("state", "connection", "factsheet"):
                self.bus.subscribe(topic(live.interface, self.major, live.manufacturer, s, name))
        live.worker = asyncio.create_task(self._work(live))

    def _save(self, live: Live) -> None:
        """Keep the link state of a dispatched plan in the database when it changed (right after
        orders go out, so that a restart never repeats an orderUpdateId)."""
        now = time.monotonic()
        if live.origin is None or (live.orders_sent == live.saved_sent and now - live.saved_at < SAVE_S):
            return
        text = snapshot(live)
        if text != live.saved:
            self.app.state.store.put_link(live.plan_id, text)
            live.saved = text
        live.saved_sent, live.saved_at = live.orders_sent, now

    async def close(self) -> None:
        if self._ticker is not None:
            self._ticker.cancel()
        for live in self.live.values():
            if live.worker is not None:
                live.worker.cancel()
        await asyncio.to_thread(self.bus.stop)

    def _notified(self, plan_id: str, kind: str) -> None:
        """The manager's notifications (any thread): a plan's solve changed state."""
        if kind in ("state", "plan") and self.loop is not None:
            self.loop.call_soon_threadsafe(self._consider, plan_id)

    def _consider(self, plan_id: str) -> None:
        """A plan that names a live fleet: subscribe to its vehicles; dispatch once it is solved."""
        live = self.live.get(plan_id)
        if live is None:
            row = self.app.state.store.plan(plan_id)
            fl = None if row is None else row.request.get("fleet_link")
            if not isinstance(fl, dict):
                return
            serials = [str(s) for s in fl.get("serials", [])]
            live = Live(
                plan_id,
                str(fl["interface"]),
                str(fl["manufacturer"]),
                {s: Vehicle(s, k) for k, s in enumerate(serials)},
            )
            self._attach(live)
        if live.state == "waiting":
            head = self.app.state.store.plan_head(plan_id)
            if head is not None and head.state in ("done", "stopped") and not self.app.state.manager.running(plan_id):
                if self.app.state.store.latest_status(plan_id) is not None:
                    live.wake.set()

    # ------------------------------------------------------------------ messages in
    def _received(self, topic_text: str, payload: bytes) -> None:
        wall = time.time()
        if self.loop is not None:
            self.loop.call_soon_threadsafe(self._message, topic_text, payload, wall)

    def _reconnected(self) -> None:
        """After a broker restart: every vehicle's order state is re-sent only if an update is due."""
        if self.loop is not None:
            self.loop.call_soon_threadsafe(self._mark_all)

    def _mark_all(self) -> None:
        self.connected_since = time.time()
        for live in self.live.values():
            for v in live.vehicles.values():
                if v.update_id < 0 and v.order is not None:
                    v.dirty = True
                if v.cancel_id is not None:
                    v.cancel_sent = False  # it may have been lost with the broker

    def _message(self, topic_text: str, payload: bytes, wall: float) -> None:
        parts = parse_topic(topic_text)
        if parts is None or parts[1] != self.major:
            return
        interface, _, manufacturer, serial, name = parts
        plan_id = self.by_vehicle.get((interface, manufacturer, serial))
        if plan_id is None or name not in ("state", "connection", "factsheet"):
            return
        live = self.live[plan_id]
        v = live.vehicles[serial]
        try:
            doc = decode(name, payload)
            if doc["serialNumber"] != serial or doc["manufacturer"] != manufacturer:
                raise WireError(f"{name}: serialNumber / manufacturer do not match the topic")
        except WireError as exc:
            self.dropped += 1
            log.warning("fleet link: dropped a message on %s: %s", topic_text[:200], exc)
            return
        try:
            if name == "state":
                self._state(live, v, doc, wall)
            elif name == "connection":
                self._connection(live, v, doc, wall)
            else:
                speed = doc.get("physicalParameters", {}).get("speedMax")
                v.speed_max = float(speed) if isinstance(speed, (int, float)) else None
        except (KeyError, TypeError, ValueError) as exc:  # valid under the schema, yet unusable
            self.dropped += 1
            log.warning("fleet link: ignored a %s message of %s: %s", name, serial, exc)

    def _plan_t(self, live: Live, stamp_s: float | None = None) -> float:
        now = self.clock.now() if stamp_s is None else stamp_s
        return now - (live.origin if live.origin is not None else now)

    def _state(self, live: Live, v: Vehicle, doc: dict[str, Any], wall: float) -> None:
        ts = parse_stamp(doc["timestamp"])
        if ts is not None:
            self.clock.seen(ts, wall)
        v.state, v.state_wall, v.restored = doc, wall, False
        if live.origin is None or v.order is None:
            return
        if v.update_id >= 0 and doc["orderId"] == v.order_id:
            v.acked = True
        if (
            v.update_id >= 0
            and v.cancel_id is None
            and doc["orderId"] != v.order_id
            and v.status not in ("down", "silent")
            and wall - v.last_send > RESEND_S
        ):
            v.resend = True  # it never got its order (it subscribed late, or the message was lost)
        t = self._plan_t(live, ts)
        fatal = any(e.get("errorLevel") == "FATAL" for e in doc["errors"])
        if doc["orderId"] == v.order_id and v.cancel_id is not None:
            for a in doc["actionStates"]:
                if a["actionId"] == v.cancel_id and a["actionStatus"] in ("FINISHED", "FAILED"):
                    v.cancel_id, v.needs_new_order, v.dirty = None, True, True
        self._actions(live, v, doc, t, wall, fatal)
        for node, duration in to_hand_on(live, v, doc):
            log.warning(
                "fleet link: %s of plan %s will not serve node %s it held: handed on",
                v.serial,
                live.plan_id,
                live.redo.get(node, node),
            )
            self._hand_on(live, node, duration, wall)
        if fatal and not v.fatal:
            v.fatal = True
            self._down(live, v, wall, "FATAL error")
        elif not fatal and v.fatal:
            v.fatal = False
            if v.online is not False:
                self._up(live, v, wall)
        elif v.status == "silent" and not fatal:  # it speaks again
            self._up(live, v, wall)
        if v.status in ("dispatched", "running") and v.order is not None:
            last = v.order["nodes"][-1]
            done = (
                doc["orderId"] == v.order_id
                and doc["lastNodeSequenceId"] == last["sequenceId"]
                and not doc["driving"]
                and v.released == len(v.order["nodes"]) - 1
                and not any(
                    a["actionStatus"] in ("RUNNING", "WAITING", "INITIALIZING")
                    for a in doc["actionStates"]
                    if a["actionId"] in live.action_node
                )
            )
            v.status = "back" if done else "running"

    def _actions(self, live: Live, v: Vehicle, doc: dict[str, Any], t: float, wall: float, fatal: bool) -> None:
        """Services started, finished or cut short (serve actionIds name plan, vehicle and node:
        the same in every order of the plan), and lateness as a delay."""
        for a in doc["actionStates"]:
            node = live.action_node.get(a["actionId"])
            status = a["actionStatus"]
            if node is None or v.actions.get(a["actionId"]) == status:
                continue
            v.actions[a["actionId"]] = status
            if status == "RUNNING":
                live.served.setdefault(node, {"serial": v.serial, "start_s": t})
                if live.state == "dispatched":
                    live.state = "running"
                planned = live.starts.get(node)
                if (
                    planned is not None
                    and t - planned > self.config.fleet_delay_s
                    and node not in live.late_posted
                    and not fatal
                ):
                    live.late_posted.add(node)
                    self._post(live, {"type": "delay", "robot": v.serial, "delay_s": round(t - planned, 3)}, wall)
            elif status == "FINISHED":
                live.served.setdefault(node, {"serial": v.serial, "start_s": t})["end_s"] = t
            elif status == "FAILED" and node in live.served and "end_s" not in live.served[node]:
                live.served.pop(node)
                live.failed[node] = v.serial
        if doc["driving"] and live.state == "dispatched":
            live.state = "running"

    def _connection(self, live: Live, v: Vehicle, doc: dict[str, Any], wall: float) -> None:
        what = doc["connectionState"]
        if what == "ONLINE":
            v.online = True
            if v.status in ("down", "silent") and not v.fatal and live.origin is not None:
                self._up(live, v, wall)
        elif what == "OFFLINE":
            v.online = False
            if live.origin is not None:
                self._down(live, v, wall, "connection OFFLINE")
        elif self.loop is not None:  # CONNECTIONBROKEN: a last will — the broker's too when it shuts down
            connects = self.bus.connects
            self.loop.call_later(BROKEN_GRACE_S, self._broken, live, v, wall, connects)

    def _broken(self, live: Live, v: Vehicle, wall: float, connects: int) -> None:
        """A last will stands when the link kept its own connection meanwhile and the vehicle
        said nothing since (a broker going down sends every will, then drops the link too)."""
        if not self.bus.connected.is_set() or self.bus.connects != connects:
            return
        if v.state_wall is not None and v.state_wall > wall:
            return
        v.online = False
        if live.origin is not None:
            self._down(live, v, wall, "connection CONNECTIONBROKEN")

    def _down(self, live: Live, v: Vehicle, wall: float, why: str) -> None:
        if v.status in ("down", "silent") or v.down_posted:
            return
        v.status, v.down_posted = ("silent" if why == "silent" else "down"), True
        log.warning("fleet link: %s of plan %s is down (%s)", v.serial, live.plan_id, why)
        if why in LOST and hold_services(live, v):  # it may drive on: its released services stay with it
            v.hold_until = wall + self.config.fleet_hold_s
            self._cancel(live, v)  # reaches it if it still hears the broker
        self._post(live, {"type": "robot_down", "robot": v.serial}, wall)

    def _hand_on(self, live: Live, node: int, duration: float, wall: float) -> None:
        """A held service the lost vehicle will not serve: served again by another, at the same node."""
        self._post(live, {"type": "new_task", "at_node": node, "service_s": duration}, wall)

    def _up(self, live: Live, v: Vehicle, wall: float) -> None:
        if not v.down_posted:
            return
        v.down_posted, v.status, v.cancel_id = False, "running", None
        if v.state is not None and v.state.get("orderId") == v.order_id and v.state.get("nodeStates"):
            self._cancel(live, v)  # it still holds the base it had: cancelled first, then a new order
        else:
            v.needs_new_order = True
        self._post(live, {"type": "robot_up", "robot": v.serial}, wall)

    def _post(self, live: Live, event: dict[str, Any], wall: float) -> None:
        live.pending.append((event, wall))
        live.wake.set()

    # ------------------------------------------------------------------ re-plans and orders
    async def _work(self, live: Live) -> None:
        """One live plan: dispatch when solved, then each batch of events one re-plan."""
        while True:
            await live.wake.wait()
            live.wake.clear()
            try:
                if live.state == "waiting":
                    if self.app.state.store.latest_status(live.plan_id) is None:
                        continue
                    await self._dispatch(live)
                elif live.pending:
                    await self._replan(live)
            except asyncio.CancelledError:
                raise
            except Exception as exc:  # noqa: BLE001 — a live plan's trouble must not end the link
                log.error("fleet link: plan %s: %s: %s", live.plan_id, type(exc).__name__, exc)
            if live.pending:
                live.wake.set()

    async def _dispatch(self, live: Live) -> None:
        deadline = time.monotonic() + 2.0
        while self.clock.last is None and time.monotonic() < deadline:  # the vehicles' clock, if they talk
            await asyncio.sleep(0.05)
        live.origin = self.clock.now()
        await self._load(live)
        live.state = "dispatched"
        now = time.time()
        for v in live.vehicles.values():
            v.sent_wall = now
        self._publish_due(live)
        self._save(live)

    async def _load(self, live: Live) -> None:
        """The latest revision's orders into the vehicles (their bases reconciled)."""
        store = self.app.state.store
        row = store.latest(live.plan_id)
        head = store.plan_head(live.plan_id)
        text = await revision_orders(self.app, live.plan_id, row, head.serials, head.tasks)
        orders = json.loads(text)
        data = json.loads(row.solution)
        inst = data.get("instance", {})
        n_old, live.n_nodes = live.conflict_n, len(inst.get("nodes", []))
        if live.n_nodes != n_old:
            if n_old and all(w in live.redo for w in range(n_old + 1, live.n_nodes + 1)):
                for w in range(n_old + 1, live.n_nodes + 1):  # served again where it was: the same pairs
                    live.conflicts[w] = set(live.conflicts.get(live.redo[w], ()))
                    for u in live.conflicts[w]:
                        live.conflicts.setdefault(u, set()).add(w)
            else:
                live.conflicts = {}
                for i, j in await asyncio.to_thread(conflict_pairs, inst):
                    live.conflicts.setdefault(int(i), set()).add(int(j))
                    live.conflicts.setdefault(int(j), set()).add(int(i))
            live.conflict_n = live.n_nodes
        live.revision = row.revision
        live.starts, live.robot_of = {}, {}
        for order, v in zip(orders, live.vehicles.values()):
            services = services_of(order)
            for s in services:
                live.starts[s.node], live.robot_of[s.node] = s.start_s, v.serial
                live.action_node[s.action_id] = s.node
            if v.order is None:
                v.order, v.services, v.dirty = order, services, True
                v.order_id = f"{live.plan_id}-{v.serial}"
                continue
            if v.status in ("down", "silent"):
                v.order, v.services = order, services
                continue
            if v.needs_new_order or same_base(v.order, order, v.released):
                v.order, v.services, v.dirty = order, services, True
            else:  # the released base changed: VDA 5050 needs the order cancelled first
                v.order, v.services = order, services
                self._cancel(live, v)

    def _cancel(self, live: Live, v: Vehicle) -> None:
        v.cancel_id, v.cancel_sent = f"{v.order_id}-cancel-{live.revision}", False
        self._send_cancel(live, v)

    def _send_cancel(self, live: Live, v: Vehicle) -> None:
        """Publish ``v``'s pending cancelOrder; one not published (the broker away) or not heard
        of goes again on a later tick (``_publish_due``), under the same actionId."""
        assert v.cancel_id is not None
        doc = {
            "headerId": v.header("instantActions"),
            "timestamp": stamp(self.clock.now()),
            "version": VERSION,
            "manufacturer": live.manufacturer,
            "serialNumber": v.serial,
            "actions": [{"actionType": "cancelOrder", "actionId": v.cancel_id, "blockingType": "HARD"}],
        }
        if self.bus.publish(
            topic(live.interface, self.major, live.manufacturer, v.serial, "instantActions"), doc, qos=1
        ):
            v.cancel_sent, v.cancel_wall = True, time.time()
            live.orders_sent += 1
        else:
            v.headers["instantActions"] -= 1

    async def _replan(self, live: Live) -> None:
        batch, live.pending = live.pending, []
        going_down = {ev["robot"] for ev, _ in batch if ev["type"] == "robot_down"}
        # a vehicle late and then down in one moment is down: a delay does not apply to a down robot
        batch = [(ev, w) for ev, w in batch if not (ev["type"] == "delay" and ev["robot"] in going_down)]
        at = max(self._plan_t(live), live.last_at)
        events: list[dict[str, Any]] = []
        for ev, _wall in batch:
            events.append({"at_s": round(at, 3), **ev})
            if ev["type"] == "robot_down":
                # what the plan takes as started by now on that robot but the wire has not seen
                # served (cut short by the fault, or never begun) is served again, at the same node;
                # a service held by a lost vehicle stays with it (out of the plan's hands)
                for node in unserved_started(live, ev["robot"], at):
                    live.failed.pop(node, None)
                    if node not in live.held:
                        events.append(
                            {
                                "at_s": round(at, 3),
                                "type": "new_task",
                                "at_node": node,
                                "service_s": service_time(live, node),
                            }
                        )
                events += [
                    {"at_s": round(at, 3), "type": "cancel_task", "node": node}
                    for node, h in live.held.items()
                    if h[0] == ev["robot"] and live.starts.get(node, -1.0) > at
                ]
        added = 0
        for e in events:  # a task served again is the original task on the wire
            if e["type"] == "new_task" and "at_node" in e:
                added += 1
                live.redo[live.n_nodes + added] = live.redo.get(e["at_node"], e["at_node"])
        clock = time.perf_counter()
        try:
            await apply_events(self.app, live.plan_id, {"format": "beamroute.events/1", "events": events})
        except ApiError as exc:
            log.error(
                "fleet link: plan %s: the re-plan after %s failed: %s",
                live.plan_id,
                [e["type"] for e in events],
                exc.message,
            )
            return
        live.last_at, live.replans = at, live.replans + 1
        replanned = time.perf_counter()
        await self._load(live)
        loaded = time.perf_counter()
        self._publish_due(live)
        live.timings.append(
            (round(replanned - clock, 3), round(loaded - replanned, 3), round(time.perf_counter() - loaded, 3))
        )
        done = time.time()
        live.reactions += [(ev["type"], done - w) for ev, w in batch]
        self._save(live)  # after the reaction is measured: the orders are out

    def _cleared(self, live: Live, v: Vehicle, s: Service) -> bool:
        if blocks(live, v.serial, s.node):
            return False
        for u in live.conflicts.get(s.node, ()):
            owner = live.robot_of.get(u)
            if owner is None or owner == v.serial or live.starts.get(u, float("inf")) >= s.start_s:
                continue
            if live.vehicles[owner].status in ("down", "silent"):
                continue
            got = live.served.get(u)
            if got is None or "end_s" not in got:
                return False
        return True

    def _publish_due(self, live: Live) -> None:
        """Extend every vehicle's base as the release rule allows now; publish what changed."""
        if live.origin is None:
            return
        t = self._plan_t(live)
        for v in live.vehicles.values():
            if v.order is None or v.status in ("down", "silent") or v.restored:
                continue
            if v.cancel_id is not None:
                heard = v.state is not None and (v.state_wall or 0.0) > v.cancel_wall + RESEND_S
                if not v.cancel_sent or (
                    heard and v.state is not None and all(a["actionId"] != v.cancel_id for a in v.state["actionStates"])
                ):
                    self._send_cancel(live, v)  # not out yet, or the vehicle shows no sign of it
                continue
            if v.needs_new_order:
                self._new_order(live, v)
            r = release_index(v.order, v.services, t, functools.partial(self._cleared, live, v), max(v.released, 0))
            if r > v.released or v.dirty or v.resend:
                self._send(live, v, r)

    def _new_order(self, live: Live, v: Vehicle) -> None:
        """After a cancel (or a vehicle back up): a new order from the node the vehicle stands at."""
        assert v.order is not None
        seq = v.state["lastNodeSequenceId"] if v.state is not None else 0
        first = next((i for i, n in enumerate(v.order["nodes"]) if n["sequenceId"] >= seq), 0)
        v.first, v.released, v.update_id = first, first, -1
        v.order_id = f"{live.plan_id}-{v.serial}-{live.revision}"
        v.needs_new_order, v.dirty = False, True
        node = v.order["nodes"][first]
        node["actions"] = [a for a in node.get("actions", []) if a["actionId"] not in v.actions]
        if v.state is not None and v.state.get("lastNodeId"):
            node["nodeId"] = v.state["lastNodeId"]

    def _rename(self, live: Live) -> dict[str, str]:
        return {f"node{new}": f"node{orig}" for new, orig in live.redo.items()}

    def _send(self, live: Live, v: Vehicle, released: int) -> None:
        assert v.order is not None and live.origin is not None
        stitch = v.first if v.update_id < 0 or v.resend else max(v.released, v.first)
        nodes, edges = wire_nodes(v.order, stitch, released, self._rename(live), live.origin)
        for n in nodes:  # the wire names the original task of a re-served one
            for a in n.get("actions", []):
                for p in a.get("actionParameters", []):
                    if p["key"] == "node" and p["value"] in live.redo:
                        p["value"] = live.redo[p["value"]]
        doc = {
            "headerId": v.header("order"),
            "timestamp": stamp(self.clock.now()),
            "version": VERSION,
            "manufacturer": live.manufacturer,
            "serialNumber": v.serial,
            "orderId": v.order_id,
            "orderUpdateId": v.update_id + 1,
            "nodes": nodes,
            "edges": edges,
        }
        if self.bus.publish(topic(live.interface, self.major, live.manufacturer, v.serial, "order"), doc, qos=1):
            v.update_id += 1
            v.released, v.dirty, v.resend, v.last_send = released, False, False, time.time()
            live.orders_sent += 1
        else:
            v.headers["order"] -= 1  # not sent: the same header next time

    async def _tick(self) -> None:
        while True:
            await asyncio.sleep(TICK_S)
            now = time.time()
            for live in list(self.live.values()):
                try:
                    self._publish_due(live)
                    self._watch(live, now)
                    self._save(live)
                except Exception as exc:  # noqa: BLE001 — one plan's trouble must not stop the others
                    log.error("fleet link: plan %s: %s: %s", live.plan_id, type(exc).__name__, exc)

    def _watch(self, live: Live, now: float) -> None:
        if live.origin is None:
            return
        for v in live.vehicles.values():
            if not self.bus.connected.is_set():
                return  # the link cannot hear anyone: no one is silent
            heard = max(v.state_wall or 0.0, v.sent_wall or 0.0, self.connected_since)
            if v.status not in ("down", "silent") and heard is not None and now - heard > self.config.fleet_silent_s:
                self._down(live, v, now, "silent")
            for node, duration in expired(live, v, now):
                log.warning(
                    "fleet link: %s of plan %s held node %s for --hold-timeout without a word: handed on "
                    "(served twice if it drives on unheard)",
                    v.serial,
                    live.plan_id,
                    live.redo.get(node, node),
                )
                self._hand_on(live, node, duration, now)
        if (
            live.state in ("dispatched", "running")
            and not live.pending
            and not live.held
            and all(v.status in ("back", "down", "silent") for v in live.vehicles.values())
        ):
            live.state = "finished"

    # ------------------------------------------------------------------ GET /v1/plans/{id}
    def plan_extra(self, plan_id: str) -> dict[str, Any] | None:
        live = self.live.get(plan_id)
        if live is None:
            return None
        plan_t = None if live.origin is None else round(self._plan_t(live), 3)
        return fleet_view(live, plan_t, self.clock.rate, self.dropped)


@asynccontextmanager
async def link_lifespan(app: Any) -> Any:
    """The app extension of ``serve --mqtt``: the link up while the service runs."""
    config: ServiceConfig = app.state.config
    link = FleetLink(app, config, link_broker(config))
    app.state.fleet_link = link
    await link.start()
    try:
        yield
    finally:
        await link.close()


def link_broker(config: ServiceConfig) -> BrokerUrl:
    """The broker of ``serve --mqtt``: the URL with ``--mqtt-username`` / ``--mqtt-password-file``."""
    assert config.mqtt is not None
    return with_credentials(parse_broker(config.mqtt), config.mqtt_username, config.mqtt_password_file)


def app_from_env() -> Any:
    """The uvicorn factory of ``beamroute serve --mqtt``: the service's app with the link."""
    return create_app(ServiceConfig.from_env(), extensions=[link_lifespan])
