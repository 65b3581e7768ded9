"""A real ``beamroute serve`` in a subprocess on a free loopback port, and an httpx client.

``start_server`` starts one (with a token file unless told otherwise): ``test_server.py`` shares
one per module, the crash test kills one with SIGKILL and restarts it on the same database.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
httpx = pytest.importorskip("httpx")

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "test-token-0123456789abcdef"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    proc: subprocess.Popen
    url: str
    db: Path
    token: str | None
    log: Path

    def client(self, token: str | None = "default", timeout: float = 60.0) -> httpx.Client:
        tok = self.token if token == "default" else token
        headers = {"Authorization": f"Bearer {tok}"} if tok else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=timeout)

    def kill(self, sig: int = signal.SIGKILL, group: bool = True) -> None:
        """Signal the server's process group (the server and its worker processes), or with
        ``group=False`` the server process alone."""
        try:
            if group:
                os.killpg(self.proc.pid, sig)
            else:
                os.kill(self.proc.pid, sig)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=30)

    def children(self) -> list[int]:
        out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(self.proc.pid)], capture_output=True, text=True)
        return [int(p) for p in out.stdout.split()]


def start_server(
    tmp: Path, db: Path | None = None, workers: int = 1, token: str | None = TOKEN, extra: tuple[str, ...] = ()
) -> Server:
    port = free_port()
    db = db or tmp / "service.sqlite"
    args = [
        sys.executable,
        "-m",
        "beamroute",
        "serve",
        "--port",
        str(port),
        "--db",
        str(db),
        "--workers",
        str(workers),
        *extra,
    ]
    if token:
        tf = tmp / "tokens.txt"
        tf.write_text(f"# test\n{token}\n")
        args += ["--token-file", str(tf)]
    log = tmp / f"server-{port}.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            args,
            stdout=out,
            stderr=subprocess.STDOUT,
            cwd=tmp,
            start_new_session=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
    srv = Server(proc, f"http://127.0.0.1:{port}", db, token, log)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"beamroute serve exited {proc.returncode}: {log.read_text()[-2000:]}")
        try:
            if httpx.get(f"{srv.url}/health", timeout=1).status_code == 200:
                return srv
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    srv.kill()
    raise RuntimeError(f"beamroute serve did not answer in 60 s: {log.read_text()[-2000:]}")


def small_instance(nodes: int = 12, robots: int = 3, seed: int = 7) -> dict:
    import beamroute as br
    from beamroute.formats import instance_to_dict

    return instance_to_dict(br.generate("A", nodes=nodes, robots=robots, seed=seed))


def wait_plan(client: httpx.Client, plan_id: str, timeout: float = 60.0, states=("done", "stopped", "failed")) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = client.get(f"/v1/plans/{plan_id}").json()
        if got["state"] in states:
            return got
        time.sleep(0.1)
    raise AssertionError(f"plan {plan_id} still {got['state']} after {timeout} s")


def validate_file(tmp: Path, solution: dict) -> subprocess.CompletedProcess:
    """``beamroute validate`` (the command line) on a solution document."""
    path = tmp / f"sol-{time.monotonic_ns()}.json"
    path.write_text(json.dumps(solution))
    return subprocess.run(
        [sys.executable, "-m", "beamroute", "validate", str(path)], capture_output=True, text=True, timeout=120
    )
