"""The fleet link's messages out: orders and order updates extended by the release rule
(:mod:`.release`), ``cancelOrder`` where a released base changed, and the tick that publishes what
is due and watches for silent vehicles (``docs/fleet_link.md``).
"""

from __future__ import annotations

import asyncio
import functools
import logging
import time
from typing import TYPE_CHECKING

from ..service.config import ServiceConfig
from .bus import Bus
from .hold import blocks, expired
from .live import Clock, Live, Vehicle, resource_full, unfinished_before
from .release import Service, release_index, wire_nodes
from .wire import VERSION, stamp, topic

__all__ = ["OutboundMixin", "TICK_S", "RESEND_S"]

log = logging.getLogger("beamroute.fleet_link")

TICK_S = 0.05
#: a vehicle whose state shows no sign of its order this many wall seconds after it was sent gets
#: the order again, whole
RESEND_S = 1.0


class OutboundMixin:
    """The orders, cancels and release rule of :class:`~.link.FleetLink`, and its tick.

    Uses the link's ``live``, ``clock``, ``bus`` (``publish``, ``connected``), ``major``,
    ``config`` (``fleet_silent_s``) and ``connected_since``, its ``_plan_t`` and ``_save``, and
    :class:`~.inbound.InboundMixin`'s ``_down`` and ``_hand_on``.
    """

    live: dict[str, Live]
    clock: Clock
    bus: Bus
    major: str
    config: ServiceConfig
    connected_since: float

    if TYPE_CHECKING:

        def _plan_t(self, live: Live, stamp_s: float | None = None) -> float: ...

        def _save(self, live: Live) -> None: ...

        def _down(self, live: Live, v: Vehicle, wall: float, why: str) -> None: ...

        def _hand_on(self, live: Live, node: int, duration: float, wall: float) -> None: ...

    # ------------------------------------------------------------------ orders out
    def _cancel(self, live: Live, v: Vehicle) -> None:
        v.cancel_id, v.cancel_sent = f"{v.order_id}-cancel-{live.revision}", False
        self._send_cancel(live, v)

    def _send_cancel(self, live: Live, v: Vehicle) -> None:
        """Publish ``v``'s pending cancelOrder; one not published (the broker away) or not heard
        of goes again on a later tick (``_publish_due``), under the same actionId."""
        assert v.cancel_id is not None
        doc = {
            **self._header(live, v, "instantActions"),
            "actions": [{"actionType": "cancelOrder", "actionId": v.cancel_id, "blockingType": "HARD"}],
        }
        if self.bus.publish(
            topic(live.interface, self.major, live.manufacturer, v.serial, "instantActions"), doc, qos=1
        ):
            v.cancel_sent, v.cancel_wall = True, time.time()
            live.orders_sent += 1
        else:
            v.headers["instantActions"] -= 1

    def _header(self, live: Live, v: Vehicle, kind: str) -> dict[str, object]:
        """The VDA 5050 message header of ``v``'s next ``kind`` message (its ``headerId`` counted)."""
        return {
            "headerId": v.header(kind),
            "timestamp": stamp(self.clock.now()),
            "version": VERSION,
            "manufacturer": live.manufacturer,
            "serialNumber": v.serial,
        }

    def _cleared(self, live: Live, v: Vehicle, s: Service) -> bool:
        if blocks(live, v.serial, s.node):
            return False
        if any(unfinished_before(live, v.serial, u, s.start_s) for u in live.conflicts.get(s.node, ())):
            return False
        return not resource_full(live, v.serial, s.node, s.start_s)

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
            **self._header(live, v, "order"),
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
            and not live.replanning
            and not live.held
            and all(v.status in ("back", "down", "silent") for v in live.vehicles.values())
        ):
            live.state = "finished"
