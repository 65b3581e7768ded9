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
import json
import logging
import time
from contextlib import asynccontextmanager
from typing import Any

from ..service.answers import ApiError
from ..service.app import apply_events, create_app, revision_orders
from ..service.config import ServiceConfig
from .bus import Bus
from .inbound import BROKEN_GRACE_S as BROKEN_GRACE_S
from .inbound import InboundMixin
from .live import Clock, Live, Vehicle, fleet_view, instance_rules, service_time, unserved_started
from .outbound import RESEND_S as RESEND_S
from .outbound import TICK_S as TICK_S
from .outbound import OutboundMixin
from .persist import overlay, restore, snapshot
from .release import same_base, services_of
from .wire import BrokerUrl, parse_broker, topic, with_credentials

__all__ = ["FleetLink", "link_lifespan", "link_broker", "app_from_env", "EVENTS"]

log = logging.getLogger("beamroute.fleet_link")

#: how the wire becomes events (docs/fleet_link.md, "Events")
EVENTS = {
    "FATAL error in state, connection OFFLINE / CONNECTIONBROKEN, no state for --vehicle-timeout": "robot_down",
    "back ONLINE and no FATAL error": "robot_up",
    "a service starts more than --delay-threshold plan seconds after its plan": "delay",
    "a service cut short by a fault": "new_task at the same node (served again by another vehicle)",
}
#: a live plan's link state is written at most this often (wall seconds) — and whenever orders went out
SAVE_S = 0.5


class FleetLink(InboundMixin, OutboundMixin):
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

    def _plan_t(self, live: Live, stamp_s: float | None = None) -> float:
        now = self.clock.now() if stamp_s is None else stamp_s
        return now - (live.origin if live.origin is not None else now)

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
                    for _, members in live.resources:  # and the same resources
                        if live.redo[w] in members:
                            members.add(w)
            else:
                live.conflicts = {}
                pairs, live.resources = await asyncio.to_thread(instance_rules, inst)
                for i, j in pairs:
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
            if v.status == "back" and any(s.node not in live.served for s in services):
                v.status = "running"  # back at the depot, given more work by the re-plan

    async def _replan(self, live: Live) -> None:
        live.replanning = True  # until the new orders are in: the shift is not finished meanwhile
        try:
            await self._replan_batch(live)
        finally:
            live.replanning = False

    async def _replan_batch(self, live: Live) -> None:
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
