"""``beamroute fleet-sim``: virtual AGVs speaking VDA 5050 2.1 over MQTT (``docs/fleet_link.md``).

Thin: the options are checked here (one line, exit 2), the simulation is
:class:`beamroute.fleet_link.sim.FleetSim`; paho-mqtt (the ``service`` extra) is imported only
when the command runs.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import typer

from ..fleet_link.bus import probe
from ..fleet_link.sim import FleetSim, parse_drop, parse_fail
from ..fleet_link.wire import check_level, parse_broker, redact, with_credentials
from ..formats.export.vda5050 import check_serials
from .app import app, fail
from .common import load_instance
from .options import Alias, aliased, out_option
from .solve_options import seed_option

__all__ = ["fleet_sim_cmd"]


@app.command("fleet-sim")
@aliased([Alias("--log", "--out", "log", Path)])
def fleet_sim_cmd(
    mqtt: str = typer.Option(..., "--mqtt", metavar="URL", help="The broker: mqtt://HOST:PORT (mqtts:// for TLS)."),
    manufacturer: str = typer.Option(..., "--manufacturer", help="The vehicles' manufacturer (a topic level)."),
    serials: str = typer.Option(
        ...,
        "--serials",
        metavar="S1,S2,...",
        help="The vehicles' serial numbers, in the instance's robot order (robot k drives at robot k's speed).",
    ),
    instance: Path = typer.Option(..., "--instance", help="The instance file (beamroute.instance/1): speeds, starts."),
    speedup: float = typer.Option(1.0, "--speedup", min=0.01, max=1000.0, help="Simulated seconds per wall second."),
    seed: int = seed_option(0, "Seed of the client ids."),
    fail_at: list[str] = typer.Option(
        [],
        "--fail",
        metavar="SERIAL@T",
        help="That vehicle stops T simulated seconds after its first order and reports a FATAL error (repeatable).",
    ),
    drop_at: list[str] = typer.Option(
        [],
        "--drop",
        metavar="SERIAL@T[+R]",
        help="That vehicle's connection "
        "breaks T simulated seconds after its first order (sN: as its N-th service "
        "starts; the broker sends its last will) while it drives on; back after R "
        "more seconds (repeatable).",
    ),
    interface: str = typer.Option("uagv", "--interface", help="The topics' interface name."),
    major: str = typer.Option("v2", "--major", help="The topics' major version."),
    username: str | None = typer.Option(None, "--username", help="Broker user name."),
    password_file: Path | None = typer.Option(None, "--password-file", help="A file holding the broker password."),
    ca_file: Path | None = typer.Option(None, "--ca-file", help="CA certificates for mqtts:// (default: system)."),
    log: Path | None = out_option("JSON Lines of what the vehicles did (default: stdout).", None),
    duration: float | None = typer.Option(None, "--duration", min=0.0, help="Stop after this many wall seconds."),
) -> None:
    """Virtual AGVs: accept orders and updates, drive, serve, publish state, connection, factsheet."""
    try:
        broker = parse_broker(mqtt)
        names = [s.strip() for s in serials.split(",")]
        check_serials(names)
        for what, level in (("--manufacturer", manufacturer), ("--interface", interface), ("--major", major)):
            check_level(level, what)
        fails = parse_fail(fail_at, names)
        drops = parse_drop(drop_at, names)
    except ValueError as exc:
        raise fail(exc) from None
    try:
        import paho.mqtt  # noqa: F401  # lazy: the service extra, only when the command runs
    except ImportError:
        raise fail("beamroute fleet-sim needs paho-mqtt: pip install 'beamroute[service]'") from None
    try:
        broker = with_credentials(broker, username, None if password_file is None else str(password_file))
    except OSError as exc:
        raise fail(f"--password-file {password_file}: {exc.strerror or exc}") from None
    if ca_file is not None and not ca_file.is_file():
        raise fail(f"--ca-file {ca_file}: not a file")
    inst = load_instance(instance)
    kind, why = probe(broker, None if ca_file is None else str(ca_file))
    if kind == "refused":
        raise fail(f"--mqtt {redact(mqtt)}: {why}")
    if kind == "unreachable":
        typer.echo(f"beamroute fleet-sim: warning: --mqtt {redact(mqtt)}: {why}; the vehicles keep trying", err=True)
    out = open(log, "a", encoding="utf-8") if log is not None else sys.stdout  # noqa: SIM115
    lock = threading.Lock()

    def write(rec: dict[str, Any]) -> None:
        with lock:
            out.write(json.dumps(rec) + "\n")
            out.flush()

    sim = FleetSim(
        broker,
        manufacturer,
        names,
        inst,
        interface=interface,
        major=major,
        speedup=speedup,
        seed=seed,
        fail=fails,
        log=write,
        ca_file=None if ca_file is None else str(ca_file),
        drop=drops,
    )
    signal.signal(signal.SIGTERM, lambda *a: sim.stop())
    try:
        sim.run(duration)
    except KeyboardInterrupt:
        sim.stop()
    finally:
        if out is not sys.stdout:
            out.close()
