"""A real MQTT broker (mosquitto from the system's packages) on a free loopback port per test
module, and helpers to run ``beamroute serve --mqtt`` and ``beamroute fleet-sim`` beside it.

Without mosquitto (``apt-get install mosquitto``; ``.ci/run`` installs it) the broker tests
skip, saying so.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

pytest.importorskip("paho.mqtt")
pytest.importorskip("fastapi")

from tests.service.conftest import start_server  # noqa: E402

MOSQUITTO = shutil.which("mosquitto") or next((p for p in ("/usr/sbin/mosquitto",) if os.path.exists(p)), None)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Broker:
    port: int
    config: Path
    proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"mqtt://127.0.0.1:{self.port}"

    def start(self) -> None:
        log = open(self.config.with_suffix(".log"), "ab")  # noqa: SIM115 — the broker's, closed with it
        self.proc = subprocess.Popen([str(MOSQUITTO), "-c", str(self.config)], stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.05)
        raise RuntimeError("mosquitto did not start")

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=10)


@pytest.fixture(scope="module")
def broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Broker]:
    if MOSQUITTO is None:
        pytest.skip("mosquitto is not installed (apt-get install mosquitto): the MQTT broker tests need it")
    tmp = tmp_path_factory.mktemp("broker")
    port = free_port()
    conf = tmp / "mosquitto.conf"
    conf.write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\n")
    b = Broker(port, conf)
    b.start()
    yield b
    b.stop()


def start_sim(
    tmp: Path,
    broker: Broker,
    serials: list[str],
    instance: Path,
    speedup: float,
    *extra: str,
    manufacturer: str = "M",
    url: str | None = None,
) -> tuple[subprocess.Popen, Path]:
    log = tmp / f"sim-{time.time_ns()}.jsonl"
    args = [
        sys.executable,
        "-m",
        "beamroute",
        "fleet-sim",
        "--mqtt",
        url or broker.url,
        "--manufacturer",
        manufacturer,
        "--serials",
        ",".join(serials),
        "--instance",
        str(instance),
        "--speedup",
        str(speedup),
        "--log",
        str(log),
        *extra,
    ]
    proc = subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=open(tmp / "sim.err", "ab"),  # noqa: SIM115
        start_new_session=True,
    )
    return proc, log


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


def serve(tmp: Path, broker: Broker, *extra: str):  # type: ignore[no-untyped-def]
    return start_server(tmp, token=None, extra=("--mqtt", broker.url, *extra))


def read_log(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
