"""The fleet link's messages in: a vehicle's ``state``, ``connection`` and ``factsheet`` become
events (:data:`.link.EVENTS`) posted to its live plan (``docs/fleet_link.md``, "Events").

Paho's thread only hands a message over (:meth:`InboundMixin._received`); everything else runs on
the service's event loop.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import TYPE_CHECKING, Any

from ..service.config import ServiceConfig
from .bus import Bus
from .hold import LOST, hold_services, to_hand_on
from .live import Clock, Live, Vehicle
from .outbound import RESEND_S
from .wire import WireError, decode, parse_stamp, parse_topic

__all__ = ["InboundMixin", "BROKEN_GRACE_S"]

log = logging.getLogger("beamroute.fleet_link")

#: a last will (CONNECTIONBROKEN) stands when this many wall seconds pass without the link losing
#: the broker itself and without a word from the vehicle
BROKEN_GRACE_S = 0.4


class InboundMixin:
    """The vehicle-message handlers of :class:`~.link.FleetLink`.

    Uses the link's ``loop``, ``major``, ``live``, ``by_vehicle``, ``clock``, ``bus`` (``connects``,
    ``connected``), ``config`` (``fleet_delay_s``, ``fleet_hold_s``), ``dropped`` and
    ``connected_since``, its ``_plan_t`` and :class:`~.outbound.OutboundMixin`'s ``_cancel``.
    """

    loop: asyncio.AbstractEventLoop | None
    major: str
    live: dict[str, Live]
    by_vehicle: dict[tuple[str, str, str], str]
    clock: Clock
    bus: Bus
    config: ServiceConfig
    dropped: int
    connected_since: float

    if TYPE_CHECKING:

        def _plan_t(self, live: Live, stamp_s: float | None = None) -> float: ...

        def _cancel(self, live: Live, v: Vehicle) -> None: ...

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
