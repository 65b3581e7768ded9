"""One MQTT connection (paho-mqtt 2.x, its network loop in a thread): connect and reconnect,
subscriptions renewed on every (re)connect, a last will, JSON out, TLS and a user / password.
Shared by the service's fleet link and the virtual fleet. :func:`probe` tries a broker once
(the commands check their address, credentials and certificates with it before they start).
"""

from __future__ import annotations

import json
import logging
import os
import socket
import ssl
import threading
from collections.abc import Callable
from typing import Any

from .wire import BrokerUrl

__all__ = ["Bus", "probe"]

log = logging.getLogger("beamroute.fleet_link")


def _client(broker: BrokerUrl, client_id: str, ca_file: str | None) -> Any:
    """A paho client for ``broker``: MQTT 3.1.1, a clean session, the user and password, TLS
    (the system's CAs or ``ca_file``; the host name checked) for ``mqtts://``."""
    import paho.mqtt.client as mqtt  # lazy: the service extra (paho-mqtt), only with --mqtt / fleet-sim

    c = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=client_id, protocol=mqtt.MQTTv311, clean_session=True)
    if broker.username is not None:
        c.username_pw_set(broker.username, broker.password)
    if broker.tls:
        c.tls_set_context(ssl.create_default_context(cafile=ca_file))
    return c


def probe(broker: BrokerUrl, ca_file: str | None = None, timeout_s: float = 5.0) -> tuple[str, str]:
    """Connect to ``broker`` once and leave: ``("ok", "")``, ``("refused", why)`` when the broker
    or its TLS certificate said no (wrong user or password, not authorised, certificate not
    trusted, TLS against a plain listener), or ``("unreachable", why)`` (nothing listening, no
    answer: the broker may come up later)."""
    c = _client(broker, f"beamroute-probe-{os.getpid()}-{threading.get_ident() % 10**6}", ca_file)
    got: dict[str, Any] = {}
    done = threading.Event()

    def connected(client: Any, userdata: Any, flags: Any, reason: Any, properties: Any = None) -> None:
        got["reason"] = reason
        done.set()

    def disconnected(client: Any, userdata: Any, flags: Any, reason: Any, properties: Any = None) -> None:
        done.set()

    c.on_connect, c.on_disconnect = connected, disconnected
    try:
        c.connect(broker.host, broker.port, keepalive=10)
    except ssl.SSLCertVerificationError as exc:
        return (
            "refused",
            f"TLS: the broker's certificate is not trusted ({exc.verify_message}); give its CA with the CA file option",
        )
    except ssl.SSLError as exc:
        return "refused", f"TLS handshake failed ({exc.reason or exc}); is it a TLS listener? (mqtts:// is TLS)"
    except (ConnectionResetError, BrokenPipeError) as exc:
        if broker.tls:  # a plain listener hangs up on a TLS hello
            return (
                "refused",
                f"{broker.host}:{broker.port} hung up on the TLS handshake; is it a TLS listener? (mqtt:// is plain)",
            )
        return "unreachable", f"{broker.host}:{broker.port} hung up ({exc.strerror or exc})"
    except (OSError, ValueError) as exc:
        return "unreachable", f"cannot connect to {broker.host}:{broker.port} ({getattr(exc, 'strerror', None) or exc})"
    c.loop_start()
    try:
        done.wait(timeout_s)
        c.disconnect()
    finally:
        c.loop_stop()
    reason = got.get("reason")
    if reason is None:
        hint = "" if broker.tls else "; a TLS listener needs mqtts://"
        return "unreachable", f"{broker.host}:{broker.port} did not answer as an MQTT broker{hint}"
    if getattr(reason, "is_failure", False):
        return "refused", f"the broker refused the connection: {reason}"
    return "ok", ""


class Bus:
    """An MQTT client. ``on_message(topic, payload)`` runs in paho's thread; ``on_connect()``
    after every (re)connect, once the subscriptions are renewed."""

    def __init__(
        self,
        broker: BrokerUrl,
        client_id: str,
        on_message: Callable[[str, bytes], None],
        on_connect: Callable[[], None] | None = None,
        *,
        ca_file: str | None = None,
        will: tuple[str, str] | None = None,
        keepalive: int = 10,
    ):
        import paho.mqtt.client as mqtt  # lazy: the service extra (paho-mqtt), only with --mqtt / fleet-sim

        self._mqtt = mqtt
        self.broker = broker
        self._subs: set[str] = set()
        self._lock = threading.Lock()
        self.connected = threading.Event()
        self.connects = 0
        #: the broker's last refusal (wrong password, not authorised), ``None`` once it took us
        self.refused: str | None = None
        self._on_message, self._on_connect = on_message, on_connect
        c = _client(broker, client_id, ca_file)
        if will is not None:
            c.will_set(will[0], will[1], qos=1, retain=True)
        c.reconnect_delay_set(min_delay=1, max_delay=2)
        c.on_connect = self._connected
        c.on_disconnect = self._disconnected
        c.on_message = self._message
        self._client = c
        self._keepalive = keepalive
        self._stopper: threading.Thread | None = None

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

    def cut(self) -> None:
        """Break the connection as a failing network would (no DISCONNECT: the broker sends the
        last will) and stay cut off until :meth:`resume` (the virtual fleet's ``--drop``)."""
        self.connected.clear()
        sock = self._client.socket()
        # the network thread stops in the background (it may sit in select for a second): the
        # caller — the virtual fleet's clock — does not wait for it
        self._stopper = threading.Thread(target=self._client.loop_stop, daemon=True)
        self._stopper.start()
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def resume(self) -> None:
        """Reconnect after :meth:`cut` (subscriptions renewed, ``on_connect`` called)."""
        if self._stopper is not None:
            self._stopper.join(5.0)
            self._stopper = None
        self._client.connect_async(self.broker.host, self.broker.port, keepalive=self._keepalive)
        self._client.loop_start()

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
            if self.refused != str(reason):
                log.warning("MQTT %s:%s refused the connection: %s", self.broker.host, self.broker.port, reason)
            self.refused = str(reason)
            return
        self.refused = None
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
