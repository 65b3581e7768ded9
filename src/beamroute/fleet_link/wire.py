"""VDA 5050 2.1 on MQTT: broker addresses, topics, time stamps, and the check of every
incoming message against the official schema (``docs/fleet_link.md``).

A message is bytes from anyone on the broker: :func:`decode` reads it with a size limit, as
JSON, and checks it against the schema of its topic (``schemas/``, the standard's own files);
anything else is a :class:`WireError` the caller logs and drops. Nothing of a message names a
file or a table: serials are checked against VDA 5050's topic characters before use.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from functools import cache
from importlib import resources
from typing import Any
from urllib.parse import unquote, urlsplit

from ..errors import ArgumentError, BeamrouteError

__all__ = [
    "BrokerUrl",
    "WireError",
    "parse_broker",
    "with_credentials",
    "redact",
    "topic",
    "parse_topic",
    "decode",
    "stamp",
    "parse_stamp",
    "check_message",
    "MAX_MESSAGE_BYTES",
    "TOPICS",
    "VERSION",
    "SERIAL_RE",
]

VERSION = "2.1.0"
#: a message larger than this is dropped unread (an order of 1000 nodes is ≈ 0.5 MB)
MAX_MESSAGE_BYTES = 4 * 2**20
#: the topics of VDA 5050 2.1 and their schema files
TOPICS = {
    "order": "order",
    "instantActions": "instantActions",
    "state": "state",
    "connection": "connection",
    "factsheet": "factsheet",
    "visualization": None,
}
#: VDA 5050's topic-level characters (also the service's serials)
SERIAL_RE = re.compile(r"[A-Za-z0-9_:\-][A-Za-z0-9_.:\-]{0,199}")
_LEVEL_RE = re.compile(r"[A-Za-z0-9_.:\-]{1,200}")


class WireError(BeamrouteError, ValueError):
    """A message that is not a VDA 5050 message of its topic (one line: what is wrong)."""


@dataclass(frozen=True)
class BrokerUrl:
    """Where the broker is: ``mqtt://HOST:PORT`` (``mqtts://`` for TLS, default ports 1883 / 8883);
    a user and password may be in the URL or given as options."""

    host: str
    port: int
    tls: bool = False
    username: str | None = None
    password: str | None = None


def parse_broker(url: str) -> BrokerUrl:
    """``mqtt://HOST[:PORT]`` or ``mqtts://…`` → :class:`BrokerUrl`; a ``ValueError`` naming ``--mqtt``."""
    try:
        parts = urlsplit(url.strip())
        port = parts.port
    except ValueError as exc:
        raise ArgumentError("mqtt", f"{url[:80]!r} is not a broker address ({exc}); give mqtt://HOST:PORT") from None
    if parts.scheme not in ("mqtt", "mqtts", "tcp", "ssl") or not parts.hostname:
        raise ArgumentError("mqtt", f"{url[:80]!r} is not a broker address; give mqtt://HOST:PORT (mqtts:// for TLS)")
    if parts.path not in ("", "/") or parts.query:
        raise ArgumentError("mqtt", f"{url[:80]!r} has a path or query; give mqtt://HOST:PORT")
    tls = parts.scheme in ("mqtts", "ssl")
    return BrokerUrl(
        parts.hostname,
        port or (8883 if tls else 1883),
        tls,
        unquote(parts.username) if parts.username else None,
        unquote(parts.password) if parts.password else None,
    )


def with_credentials(broker: BrokerUrl, username: str | None, password_file: str | None) -> BrokerUrl:
    """``broker`` with the user of ``--…-username`` and the password held in ``password_file``
    (its first line, stripped); either left as in the URL when not given. An unreadable file is
    an ``OSError`` the caller reports."""
    secret = broker.password
    if password_file is not None:
        with open(password_file, encoding="utf-8") as fh:
            secret = fh.readline().strip()
    return BrokerUrl(broker.host, broker.port, broker.tls, username or broker.username, secret)


def redact(url: str) -> str:
    """A broker URL fit to print: a password in it becomes ``***``."""
    try:
        parts = urlsplit(url.strip())
        if parts.password is None:
            return url.strip()
        user = parts.username or ""
        host = parts.netloc.rpartition("@")[2]
        return parts._replace(netloc=f"{user}:***@{host}").geturl()
    except ValueError:
        return "the --mqtt address"


def check_level(value: str, what: str) -> str:
    """A topic level (interface, major version, manufacturer): VDA 5050's characters, no wildcards."""
    if not isinstance(value, str) or not _LEVEL_RE.fullmatch(value):
        raise ValueError(f"{what}: {str(value)[:40]!r} is not a VDA 5050 topic level; use only A-Z a-z 0-9 _ . : -")
    return value


def topic(interface: str, major: str, manufacturer: str, serial: str, name: str) -> str:
    """``{interface}/{majorVersion}/{manufacturer}/{serialNumber}/{topic}``."""
    return f"{interface}/{major}/{manufacturer}/{serial}/{name}"


def parse_topic(text: str) -> tuple[str, str, str, str, str] | None:
    """The five levels of a VDA 5050 topic, or ``None`` for anything else."""
    parts = text.split("/")
    if len(parts) != 5 or parts[4] not in TOPICS or not all(_LEVEL_RE.fullmatch(p) for p in parts[:4]):
        return None
    if not SERIAL_RE.fullmatch(parts[3]):
        return None
    return parts[0], parts[1], parts[2], parts[3], parts[4]


@cache
def _validator(name: str) -> Any:
    import jsonschema  # lazy: the service extra, only when messages are checked

    text = resources.files(__package__).joinpath("schemas", f"{name}.schema").read_text(encoding="utf-8")
    schema = json.loads(text)
    cls = jsonschema.validators.validator_for(schema)
    return cls(schema, format_checker=None)


def check_message(name: str, doc: Any) -> None:
    """Raise :class:`WireError` unless ``doc`` passes the official schema of topic ``name``."""
    schema = TOPICS.get(name)
    if schema is None:
        return
    err = next(iter(_validator(schema).iter_errors(doc)), None)
    if err is not None:
        where = "/".join(str(p) for p in err.absolute_path) or "the message"
        raise WireError(f"{name}: {where}: {' '.join(str(err.message).split())[:200]}")


def decode(name: str, payload: bytes) -> dict[str, Any]:
    """A message of topic ``name``: JSON, an object, and valid under its schema; else :class:`WireError`."""
    if len(payload) > MAX_MESSAGE_BYTES:
        raise WireError(f"{name}: {len(payload)} bytes, more than the {MAX_MESSAGE_BYTES} taken")
    try:
        doc = json.loads(payload.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise WireError(f"{name}: not JSON ({' '.join(str(exc).split())[:120]})") from None
    if not isinstance(doc, dict):
        raise WireError(f"{name}: not a JSON object")
    check_message(name, doc)
    return doc


def _no_constant(text: str) -> Any:
    raise ValueError(f"{text} is not a JSON number")


_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)


def stamp(seconds: float) -> str:
    """The VDA 5050 time stamp (ISO 8601, UTC, milliseconds) of ``seconds`` since the epoch."""
    ms = round(seconds * 1000)
    t = _EPOCH + timedelta(milliseconds=ms)
    return t.strftime("%Y-%m-%dT%H:%M:%S.") + f"{ms % 1000:03d}Z"


def parse_stamp(text: Any) -> float | None:
    """Seconds since the epoch of a VDA 5050 time stamp; ``None`` when it is not one."""
    if not isinstance(text, str) or len(text) > 40:
        return None
    try:
        when = datetime.fromisoformat(text.strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except ValueError:
        return None
    if when.tzinfo is None:
        when = when.replace(tzinfo=UTC)
    return (when - _EPOCH).total_seconds()
