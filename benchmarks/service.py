"""The service through HTTP (``docs/service.md``): re-plan latency, many plans at once, idle memory.

Starts ``beamroute serve`` (``--workers 2``, a fresh database in a temporary folder) on a free
loopback port and measures from the client's side, seeded:

1. **idle RSS** of the server process (and of its worker processes) once the workers are warm;
2. **event → new revision** at n = 200, K = 10 (scenario B, hex_grid(1), horizon 3600 s): the
   plan is solved once (heuristic, ``--plan-time`` s), one warm-up event, then ``--events``
   events of the six kinds one after another, each ``POST /v1/plans/{id}/events`` timed until
   its 201 (the re-plan's engine budget is the server's default 0.3 s); the last revision is
   checked by the validator;
3. **``--plans`` plans of n = 50 posted at once** (K = 5, heuristic, ``--plans-time`` s each),
   while a client thread ``GET``s random plans in a loop: every plan must end ``done`` and pass
   the validator, and the ``GET`` latencies are reported (p50 / p95 / max).

    python benchmarks/service.py --events 40 --plans 50
"""

from __future__ import annotations

import argparse
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from beamroute import generate, hex_grid
from beamroute.formats import instance_to_dict
from beamroute.formats.solution_json import solution_from_dict
from beamroute.verify.files import file_violations


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _wait(c: httpx.Client, pid: str, timeout: float = 300) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = c.get(f"/v1/plans/{pid}").json()
        if got["state"] in ("done", "stopped", "failed"):
            return got
        time.sleep(0.1)
    raise SystemExit(f"plan {pid} not finished in {timeout} s")


def _events(rng: random.Random, sol: dict, at: float, n_nodes: int, k: int) -> list[dict]:
    """Seeded events at time ``at``: one of the six kinds."""
    kind = rng.choice(["new_task", "delay", "robot_down", "robot_up", "cancel_task", "window"])
    started = {v for r in sol["routes"] for v, t in zip(r["nodes"], r["arrival_s"]) if t <= at}
    last = (sol.get("history") or [{}])[-1]  # the last re-plan (beamroute.solution/2)
    cancelled = set(last.get("cancelled", []))
    down = set(last.get("down", []))
    open_nodes = [
        v
        for v in range(1, n_nodes + 1)
        if v not in started and v not in cancelled and any(v in r["nodes"] for r in sol["routes"])
    ]
    robot = rng.randrange(1, k + 1)
    if kind == "robot_up" and down:
        return [{"at_s": at, "type": "robot_up", "robot": sorted(down)[0]}]
    if kind == "robot_down" and len(down) < k // 2 and robot not in down:
        return [{"at_s": at, "type": "robot_down", "robot": robot}]
    if kind == "cancel_task" and open_nodes:
        return [{"at_s": at, "type": "cancel_task", "node": rng.choice(open_nodes)}]
    if kind == "window" and open_nodes:
        return [{"at_s": at, "type": "window", "node": rng.choice(open_nodes), "window_s": [0, 3600]}]
    if kind == "new_task":
        node = sol["instance"]["nodes"][rng.randrange(len(sol["instance"]["nodes"]))]
        return [{"at_s": at, "type": "new_task", "xy_m": node["xy_m"], "service_s": 5.0, "window_s": [at, 3600]}]
    return [{"at_s": at, "type": "delay", "robot": robot, "delay_s": 10.0}]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--events", type=int, default=40)
    ap.add_argument("--plans", type=int, default=50)
    ap.add_argument("--plan-time", type=float, default=5.0)
    ap.add_argument("--plans-time", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    tmp = Path(tempfile.mkdtemp(prefix="beamroute-bench-"))
    port = _port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "beamroute",
            "serve",
            "--port",
            str(port),
            "--db",
            str(tmp / "bench.sqlite"),
            "--workers",
            "2",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        c = httpx.Client(base_url=url, timeout=120)
        for _ in range(600):
            try:
                if c.get("/health").status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        # warm: one tiny plan and one re-plan, so every process has loaded its engines
        tiny = instance_to_dict(generate("A", nodes=8, robots=2, seed=args.seed))
        t = c.post("/v1/plans", json={"instance": tiny, "scheme": "ca", "time_limit_s": 0.5}).json()["id"]
        _wait(c, t)
        c.post(
            f"/v1/plans/{t}/events",
            json={
                "format": "beamroute.events/1",
                "events": [{"at_s": 1.0, "type": "delay", "robot": 1, "delay_s": 1.0}],
            },
        )
        time.sleep(2)
        workers = _children(proc.pid)
        rss = _rss_mb(proc.pid)
        rss_workers = [_rss_mb(p) for p in workers]
        print(
            f"idle RSS: server {rss:.0f} MB; {len(rss_workers)} child processes "
            f"{', '.join(f'{r:.0f}' for r in rss_workers)} MB (total {rss + sum(rss_workers):.0f} MB)"
        )

        inst = instance_to_dict(
            generate("B", 200, 10, seed=args.seed, network=hex_grid(1), window_s=(0, 3600), depot_window_s=(0, 3600))
        )
        pid = c.post(
            "/v1/plans", json={"instance": inst, "scheme": "ca", "solver": "heuristic", "time_limit_s": args.plan_time}
        ).json()["id"]
        sol = _wait(c, pid)["solution"]
        horizon = max(r["return_s"] for r in sol["routes"])
        at = 0.05 * horizon
        lat = []
        for q in range(args.events + 1):
            at += (0.6 * horizon) / (args.events + 1)
            doc = {"format": "beamroute.events/1", "events": _events(rng, sol, at, len(sol["instance"]["nodes"]), 10)}
            clock = time.perf_counter()
            r = c.post(f"/v1/plans/{pid}/events", json=doc)
            took = time.perf_counter() - clock
            if r.status_code != 201:
                print(f"event {q} ({doc['events'][0]['type']}): {r.status_code} {r.json()['message'][:160]}")
                continue
            sol = r.json()["solution"]
            if q:  # the first is the warm-up
                lat.append(took)
        bad = file_violations(solution_from_dict(sol))
        last = c.get(f"/v1/plans/{pid}").json()["revision"]
        print(
            f"event → revision, n = 200, K = 10 ({len(lat)} events timed, revision {last}): "
            f"p50 {np.median(lat):.3f} s, p95 {np.percentile(lat, 95):.3f} s, max {max(lat):.3f} s; "
            f"last revision {'valid' if not bad else bad[0]}"
        )

        if args.plans <= 0:
            return
        small = [
            instance_to_dict(
                generate(
                    "B", 50, 5, seed=args.seed + s, network=hex_grid(1), window_s=(0, 3600), depot_window_s=(0, 3600)
                )
            )
            for s in range(args.plans)
        ]
        ids: list[str] = []
        gets: list[float] = []
        stop = threading.Event()

        def poll() -> None:
            with httpx.Client(base_url=url, timeout=30) as pc:
                while not stop.is_set():
                    if ids:
                        clock = time.perf_counter()
                        pc.get(f"/v1/plans/{rng.choice(ids)}")
                        gets.append(time.perf_counter() - clock)
                    time.sleep(0.02)

        poller = threading.Thread(target=poll, daemon=True)
        clock = time.perf_counter()

        def post(i: int) -> None:
            r = c.post(
                "/v1/plans",
                json={
                    "instance": small[i],
                    "scheme": "ca",
                    "solver": "heuristic",
                    "time_limit_s": args.plans_time,
                    "seed": i,
                },
            )
            assert r.status_code == 202, r.text
            ids.append(r.json()["id"])

        posters = [threading.Thread(target=post, args=(i,)) for i in range(args.plans)]
        for th in posters:
            th.start()
        poller.start()
        for th in posters:
            th.join()
        done = [_wait(c, i) for i in ids]
        wall = time.perf_counter() - clock
        stop.set()
        poller.join()
        valid = sum(d["state"] == "done" and not file_violations(solution_from_dict(d["solution"])) for d in done)
        print(
            f"{args.plans} plans of n = 50 posted at once: {valid}/{len(done)} done and valid in {wall:.1f} s; "
            f"GET /v1/plans/{{id}} meanwhile ({len(gets)} requests): p50 {1e3 * np.median(gets):.1f} ms, "
            f"p95 {1e3 * np.percentile(gets, 95):.1f} ms, max {1e3 * max(gets):.1f} ms"
        )
        print(json.dumps({"cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]}))
    finally:
        os.killpg(proc.pid, 15)
        proc.wait(30)


if __name__ == "__main__":
    main()
