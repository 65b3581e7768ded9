"""The service's settings and limits (``docs/service.md``, "Limits" and "Security").

A :class:`ServiceConfig` travels from ``beamroute serve`` to the application factory as JSON in
the environment variable :data:`CONFIG_ENV` (uvicorn imports the app by name, in its own
process state), so the settings are plain data.
"""

from __future__ import annotations

import ipaddress
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import BeamrouteError

__all__ = ["ServiceConfig", "ConfigError", "CONFIG_ENV", "read_tokens", "is_loopback", "DEFAULT_PORT"]

#: the environment variable that carries the JSON of a :class:`ServiceConfig` to the app factory
CONFIG_ENV = "BEAMROUTE_SERVICE_CONFIG"
DEFAULT_PORT = 8750


class ConfigError(BeamrouteError, ValueError):
    """A setting that cannot be served (one line, naming the flag)."""


@dataclass(frozen=True)
class ServiceConfig:
    """What ``beamroute serve`` was started with.

    Attributes:
        db: the SQLite file (created); every plan, revision, event and order lives there.
        workers: processes of the solve pool (a separate process re-plans, validates and
            builds orders, so events are answered while solves run).
        host, port: where uvicorn listens; only a loopback host goes without ``token_file``.
        token_file: bearer tokens, one per line (``#`` comments and blank lines ignored).
        max_body_bytes: the largest request body (413 above it).
        max_nodes: the largest instance (visit nodes, also after a re-plan's new tasks).
        max_time_limit_s: the longest solve a request may ask for (``time_limit_s``).
        default_time_limit_s: a plan's solve time when the request gives none.
        replan_time_limit_s: a re-plan's engine time when the request gives none.
        max_jobs: solves queued or running at once; one more is 429 with ``Retry-After``.
        max_plans: plans stored; one more is 429 (delete plans or use another ``--db``).
        executor: ``local`` (the process pool) or ``dask``: solves go to the Dask cluster at
            ``scheduler`` (re-plans, validation and orders stay in the local process).
        mqtt: the broker of the fleet link (``mqtt://HOST:PORT``; ``docs/fleet_link.md``), with
            the topics' ``mqtt_interface`` and ``mqtt_major``, a user and password file, a CA
            file for TLS; ``fleet_delay_s``: plan seconds behind its plan before a vehicle's
            lateness is a ``delay`` event; ``fleet_silent_s``: wall seconds without a vehicle's
            state after its order before it is taken as down; ``fleet_hold_s``: wall seconds the
            released services of a vehicle lost by its connection stay with it before they go
            to others.
    """

    db: str = "beamroute.sqlite"
    workers: int = 2
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    token_file: str | None = None
    max_body_bytes: int = 8 * 2**20
    max_nodes: int = 1000
    max_time_limit_s: float = 300.0
    default_time_limit_s: float = 10.0
    replan_time_limit_s: float = 0.3
    max_jobs: int = 64
    max_plans: int = 100_000
    executor: str = "local"
    scheduler: str | None = None
    mqtt: str | None = None
    mqtt_interface: str = "uagv"
    mqtt_major: str = "v2"
    mqtt_username: str | None = None
    mqtt_password_file: str | None = None
    mqtt_ca_file: str | None = None
    fleet_delay_s: float = 10.0
    fleet_silent_s: float = 10.0
    fleet_hold_s: float = 30.0
    tokens: tuple[str, ...] = field(default=(), repr=False)

    def checked(self) -> ServiceConfig:
        """This configuration with its tokens read, or a :class:`ConfigError` naming the flag."""
        if self.workers < 1:
            raise ConfigError(f"--workers: expected at least 1 process, got {self.workers}")
        for flag, value in (
            ("--max-body-bytes", self.max_body_bytes),
            ("--max-nodes", self.max_nodes),
            ("--max-jobs", self.max_jobs),
            ("--max-plans", self.max_plans),
        ):
            if value < 1:
                raise ConfigError(f"{flag}: expected a positive whole number, got {value}")
        for flag, t in (
            ("--max-time-limit", self.max_time_limit_s),
            ("--time-limit", self.default_time_limit_s),
            ("--replan-time-limit", self.replan_time_limit_s),
        ):
            if not t > 0:
                raise ConfigError(f"{flag}: expected a positive number of seconds, got {t}")
        if self.default_time_limit_s > self.max_time_limit_s:
            raise ConfigError(
                f"--time-limit {self.default_time_limit_s:g} is above --max-time-limit {self.max_time_limit_s:g}"
            )
        if self.executor not in ("local", "dask"):
            raise ConfigError(f"--executor: expected local or dask, got {self.executor!r}")
        if self.executor == "dask" and not self.scheduler:
            raise ConfigError("--executor dask: give the cluster's --scheduler ADDRESS (e.g. tcp://10.0.0.5:8786)")
        if self.executor == "local" and self.scheduler:
            raise ConfigError("--scheduler: only with --executor dask")
        for flag, t in (
            ("--delay-threshold", self.fleet_delay_s),
            ("--vehicle-timeout", self.fleet_silent_s),
            ("--hold-timeout", self.fleet_hold_s),
        ):
            if not t > 0:
                raise ConfigError(f"{flag}: expected a positive number of seconds, got {t}")
        tokens = read_tokens(self.token_file) if self.token_file is not None else ()
        if not tokens and not is_loopback(self.host):
            raise ConfigError(
                f"--host {self.host}: binding beyond the loopback interface needs --token-file "
                "(bearer tokens, one per line)"
            )
        return ServiceConfig(**{**asdict(self), "tokens": tokens})

    def to_json(self) -> str:
        """The settings as JSON, for :data:`CONFIG_ENV` (tokens are re-read from the file)."""
        d = asdict(self)
        d.pop("tokens")
        return json.dumps(d)

    @classmethod
    def from_env(cls) -> ServiceConfig:
        """The configuration ``beamroute serve`` put in :data:`CONFIG_ENV` (defaults without it)."""
        raw = os.environ.get(CONFIG_ENV)
        return (cls(**json.loads(raw)) if raw else cls()).checked()


def read_tokens(path: str | Path) -> tuple[str, ...]:
    """The bearer tokens of ``path``: one per line, blank lines and ``#`` comments skipped; a
    missing file, an empty one or a token shorter than 16 characters is a :class:`ConfigError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"--token-file {path}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from None
    tokens = tuple(t for t in (line.strip() for line in text.splitlines()) if t and not t.startswith("#"))
    if not tokens:
        raise ConfigError(f"--token-file {path}: no token in it; write one token (16+ characters) per line")
    short = next((k for k, t in enumerate(tokens) if len(t) < 16 or any(c.isspace() for c in t)), None)
    if short is not None:
        raise ConfigError(
            f"--token-file {path}: token {short + 1} is shorter than 16 characters or has a space; "
            "use long random tokens (e.g. python3 -c 'import secrets; print(secrets.token_urlsafe())')"
        )
    return tokens


def is_loopback(host: str) -> bool:
    """``host`` is a loopback name or address (``localhost``, 127.0.0.0/8, ``::1``)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
