"""``beamroute serve``: the planner as an HTTP service (``docs/service.md``).

Thin: the settings go to :class:`~beamroute.service.ServiceConfig` (checked here, so a bad
flag is one line and exit 2), and uvicorn loads the application by name. FastAPI and uvicorn
are the ``service`` extra and are imported only when the command runs.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer

from ..fleet_link.bus import probe
from ..fleet_link.wire import check_level, parse_broker, redact, with_credentials
from ..service.config import CONFIG_ENV, DEFAULT_PORT, ConfigError, ServiceConfig
from .app import app, fail
from .errors import message
from .options import time_limit_option

__all__ = ["serve_cmd"]


@app.command("serve")
def serve_cmd(
    host: str = typer.Option("127.0.0.1", "--host", help="Address to listen on; beyond loopback needs --token-file."),
    port: int = typer.Option(DEFAULT_PORT, "--port", min=0, max=65535, help="TCP port."),
    db: Path = typer.Option(
        Path("beamroute.sqlite"),
        "--db",
        help="SQLite file of every plan, revision, event and order (created; a restart on it finds them).",
    ),
    workers: int = typer.Option(2, "--workers", min=1, max=256, help="Solve processes (one more re-plans)."),
    token_file: Path | None = typer.Option(
        None,
        "--token-file",
        help="Bearer tokens, one per line: every /v1 call then needs 'Authorization: Bearer TOKEN'.",
    ),
    max_body_bytes: int = typer.Option(8 * 2**20, "--max-body-bytes", min=1, help="Largest request body (413)."),
    max_nodes: int = typer.Option(1000, "--max-nodes", min=1, help="Largest instance, visit nodes (422)."),
    max_time_limit: float = typer.Option(
        300.0, "--max-time-limit", min=1e-3, help="Longest solve a request may ask for, seconds (422)."
    ),
    time_limit: float = time_limit_option(10.0, "A plan's solve time when the request gives none, seconds."),
    replan_time_limit: float = typer.Option(
        0.3, "--replan-time-limit", min=1e-3, help="A re-plan's engine time when the request gives none, seconds."
    ),
    max_jobs: int = typer.Option(64, "--max-jobs", min=1, help="Solves queued or running at once; more is 429."),
    max_plans: int = typer.Option(100_000, "--max-plans", min=1, help="Plans stored; more is 429."),
    executor: str = typer.Option(
        "local",
        "--executor",
        help="local: the process pool of --workers; dask: solves "
        "on the Dask cluster at --scheduler (needs beamroute[dask]).",
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        metavar="ADDRESS",
        help="The Dask scheduler, e.g. tcp://10.0.0.5:8786 (with --executor dask).",
    ),
    log_level: str = typer.Option("warning", "--log-level", help="uvicorn's log level (info logs every request)."),
    mqtt: str | None = typer.Option(
        None,
        "--mqtt",
        metavar="URL",
        help="Fleet link: the MQTT broker "
        "(mqtt://HOST:PORT, mqtts:// for TLS); plans with a live fleet go to their "
        "vehicles (docs/fleet_link.md).",
    ),
    interface: str = typer.Option("uagv", "--interface", help="Fleet link: the VDA 5050 topics' interface name."),
    major: str = typer.Option("v2", "--major", help="Fleet link: the topics' major version."),
    mqtt_username: str | None = typer.Option(None, "--mqtt-username", help="Fleet link: the broker user."),
    mqtt_password_file: Path | None = typer.Option(
        None, "--mqtt-password-file", help="Fleet link: a file holding the broker password."
    ),
    mqtt_ca_file: Path | None = typer.Option(None, "--mqtt-ca-file", help="Fleet link: CA certificates for mqtts://."),
    delay_threshold: float = typer.Option(
        10.0,
        "--delay-threshold",
        min=1e-3,
        help="Fleet link: plan seconds a service may start late before it is a delay event (a re-plan).",
    ),
    vehicle_timeout: float = typer.Option(
        10.0,
        "--vehicle-timeout",
        min=1e-3,
        help="Fleet link: wall seconds without a vehicle's state before it is taken as down.",
    ),
    hold_timeout: float = typer.Option(
        30.0,
        "--hold-timeout",
        min=1e-3,
        help="Fleet link: wall seconds the "
        "released services of a vehicle lost by its connection stay with it "
        "before they go to others.",
    ),
) -> None:
    """Serve plans over HTTP: POST /v1/plans (202 + id), GET the best plan so far, DELETE to stop,
    POST events to re-plan, VDA 5050 orders; OpenAPI at /openapi.json, docs at /docs."""
    try:
        import fastapi  # noqa: F401  # lazy: the service extra (pip install 'beamroute[service]')
        import uvicorn  # lazy: the service extra, only when serving
    except ImportError:
        raise fail("beamroute serve needs FastAPI and uvicorn: pip install 'beamroute[service]'") from None
    config = ServiceConfig(
        db=str(db),
        workers=workers,
        host=host,
        port=port,
        token_file=None if token_file is None else str(token_file),
        max_body_bytes=max_body_bytes,
        max_nodes=max_nodes,
        max_time_limit_s=max_time_limit,
        default_time_limit_s=time_limit,
        replan_time_limit_s=replan_time_limit,
        max_jobs=max_jobs,
        max_plans=max_plans,
        executor=executor,
        scheduler=scheduler,
        mqtt=mqtt,
        mqtt_interface=interface,
        mqtt_major=major,
        mqtt_username=mqtt_username,
        mqtt_password_file=None if mqtt_password_file is None else str(mqtt_password_file),
        mqtt_ca_file=None if mqtt_ca_file is None else str(mqtt_ca_file),
        fleet_delay_s=delay_threshold,
        fleet_silent_s=vehicle_timeout,
        fleet_hold_s=hold_timeout,
    )
    try:
        config.checked()
        if mqtt is not None:
            try:
                parse_broker(mqtt)
                check_level(interface, "--interface")
                check_level(major, "--major")
            except ValueError as exc:
                raise ConfigError(message(exc)) from None
            try:
                import jsonschema  # noqa: F401  # lazy: the service extra, only with --mqtt
                import paho.mqtt  # noqa: F401  # lazy: the service extra, only with --mqtt
            except ImportError:
                raise ConfigError("--mqtt needs paho-mqtt and jsonschema: pip install 'beamroute[service]'") from None
            if mqtt_password_file is not None and not mqtt_password_file.is_file():
                raise ConfigError(f"--mqtt-password-file {mqtt_password_file}: not a file")
            if mqtt_ca_file is not None and not mqtt_ca_file.is_file():
                raise ConfigError(f"--mqtt-ca-file {mqtt_ca_file}: not a file")
            _check_broker(config)
        if db.exists() and not db.is_file():
            raise ConfigError(f"--db {db}: not a file; give the path of an SQLite file")
    except ConfigError as exc:
        raise fail(exc) from None
    os.environ[CONFIG_ENV] = config.to_json()
    where = f"solves on the Dask cluster at {scheduler}" if executor == "dask" else f"{workers} worker(s)"
    typer.echo(
        f"beamroute serve: http://{host}:{port} (docs at /docs, database {db}, {where}"
        f"{', bearer tokens' if token_file else ''})",
        err=True,
    )
    if mqtt is not None:
        typer.echo(f"beamroute serve: fleet link on {redact(mqtt)} (topics {interface}/{major}/...)", err=True)
    factory = "beamroute.fleet_link.link:app_from_env" if mqtt is not None else "beamroute.service.app:app_from_env"
    uvicorn.run(
        factory, factory=True, host=host, port=port, log_level=log_level, workers=1, timeout_graceful_shutdown=15
    )


def _check_broker(config: ServiceConfig) -> None:
    """Try the broker once before serving: a refusal (credentials, TLS) is a ``ConfigError``; a
    broker not up yet is a warning (the link keeps trying)."""
    assert config.mqtt is not None
    try:
        broker = with_credentials(parse_broker(config.mqtt), config.mqtt_username, config.mqtt_password_file)
    except OSError as exc:
        raise ConfigError(f"--mqtt-password-file {config.mqtt_password_file}: {exc.strerror or exc}") from None
    kind, why = probe(broker, config.mqtt_ca_file)
    if kind == "refused":
        raise ConfigError(f"--mqtt {redact(config.mqtt)}: {why}")
    if kind == "unreachable":
        typer.echo(
            f"beamroute serve: warning: --mqtt {redact(config.mqtt)}: {why}; the fleet link keeps trying", err=True
        )
