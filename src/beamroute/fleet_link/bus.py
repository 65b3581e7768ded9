"""One MQTT connection (paho-mqtt 2.x, its network loop in a thread): connect and reconnect,
subscriptions renewed on every (re)connect, a last will, JSON out. Shared by the service's
fleet link and the virtual fleet.
"""

from __future__ import annotations

import json
import ssl
import threading
from collections.abc import Callable
from typing import Any

from .wire import BrokerUrl

__all__ = ["Bus"]


class Bus:
    """An MQTT client. ``on_message(topic, payload)`` runs in paho's thread; ``on_connect()``
    after every (re)connect, once the subscriptions are renewed."""

    def __init__(self, broker: BrokerUrl, client_id: str, on_message: Callable[[str, bytes], None],
                 on_connect: Callable[[], None] | None = None, *, ca_file: str | None = None,
                 will: tuple[str, str] | None = None, keepalive: int = 10):
        import paho.mqtt.client as mqtt  # lazy: the service extra (paho-mqtt), only with --mqtt / fleet-sim

        self._mqtt = mqtt
        self.broker = broker
        self._subs: set[str] = set()
        self._lock = threading.Lock()
        self.connected = threading.Event()
        self.connects = 0
        self._on_message, self._on_connect = on_message, on_connect
        c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=client_id, protocol=mqtt.MQTTv311,
                        clean_session=True)
        if broker.username is not None:
            c.username_pw_set(broker.username, broker.password)
        if broker.tls:
            ctx = ssl.create_default_context(cafile=ca_file)
            c.tls_set_context(ctx)
        if will is not None:
            c.will_set(will[0], will[1], qos=1, retain=True)
        c.reconnect_delay_set(min_delay=1, max_delay=2)
        c.on_connect = self._connected
        c.on_disconnect = self._disconnected
        c.on_message = self._message
        self._client = c
        self._keepalive = keepalive

    def start(self, wait_s: float = 10.0) -> bool:
        """Connect (in the background: a broker not up yet is retried) and start the loop;
        returns whether the connection was made within ``wait_s``."""
        self._client.connect_async(self.broker.host, self.broker.port, keepalive=self._keepalive)
        self._client.loop_start()
        return self.connected.wait(wait_s)

    def stop(self, last: tuple[str, str] | None = None) -> None:
        """Publish ``last`` (topic, text) if connected, disconnect and stop the loop."""
        if last is not None and self.connected.is_set():
            info = self._client.publish(last[0], last[1], qos=1)
            try:
                info.wait_for_publish(2.0)
            except (RuntimeError, ValueError):
                pass
        self._client.disconnect()
        self._client.loop_stop()

    def subscribe(self, pattern: str) -> None:
        with self._lock:
            new = pattern not in self._subs
            self._subs.add(pattern)
        if new and self.connected.is_set():
            self._client.subscribe(pattern, qos=1)

    def unsubscribe(self, pattern: str) -> None:
        with self._lock:
            self._subs.discard(pattern)
        if self.connected.is_set():
            self._client.unsubscribe(pattern)

    def publish(self, topic: str, doc: dict[str, Any] | str, qos: int = 0, retain: bool = False) -> bool:
        """Publish a JSON document; ``False`` when not connected (the caller re-sends after a reconnect)."""
        text = doc if isinstance(doc, str) else json.dumps(doc, separators=(",", ":"))
        if not self.connected.is_set():
            return False
        info = self._client.publish(topic, text, qos=qos, retain=retain)
        return bool(info.rc == self._mqtt.MQTT_ERR_SUCCESS)

    # paho's callbacks (its thread)
    def _connected(self, client: Any, userdata: Any, flags: Any, reason: Any, properties: Any = None) -> None:
        if getattr(reason, "is_failure", False):
            return
        with self._lock:
            subs = sorted(self._subs)
        for s in subs:
            client.subscribe(s, qos=1)
        self.connects += 1
        self.connected.set()
        if self._on_connect is not None:
            try:
                self._on_connect()
            except Exception:  # noqa: BLE001 — a callback's bug must not stop the network loop
                pass

    def _disconnected(self, client: Any, userdata: Any, flags: Any, reason: Any, properties: Any = None) -> None:
        self.connected.clear()

    def _message(self, client: Any, userdata: Any, msg: Any) -> None:
        try:
            self._on_message(str(msg.topic), bytes(msg.payload))
        except Exception:  # noqa: BLE001 — one bad message must not stop the network loop
            pass
