"""The fleet link end to end (``docs/fleet_link.md``): a broker, ``beamroute serve --mqtt`` and
``beamroute fleet-sim``, the wire recorded and checked.

Starts mosquitto (the system's) on a free loopback port, the service (``--workers 1``, a fresh
database in a temporary folder) and the virtual fleet (``--agvs`` vehicles, ``--speedup`` times
real time, ``--failures`` of them failing ``--fail-at`` simulated seconds after their first
order, spread out); posts a live plan of ``--tasks`` tasks (scenario B, hex_grid(1), seeded,
heuristic for ``--plan-time`` s) and waits until its ``fleet_state`` is ``finished``. The
recording is judged by :func:`beamroute.fleet_link.record.check_wire` (schemas, every task
served once, no conflicting overlap under MP-CA, nothing after a fault) and the re-plan
reaction is the link's own: the wall time from the message that caused a re-plan to its order
updates published (p50 / p95 / max).

    python benchmarks/fleet.py --agvs 10 --tasks 200 --failures 2 --speedup 20
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

import beamroute as br
from beamroute.fleet_link.live import conflict_pairs
from beamroute.fleet_link.record import Recorder, check_wire
from beamroute.fleet_link.wire import parse_broker
from beamroute.formats import instance_to_dict


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def percentile(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))] if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agvs", type=int, default=10)
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--failures", type=int, default=2)
    ap.add_argument("--fail-at", type=float, default=60.0, help="simulated seconds after the first order")
    ap.add_argument("--speedup", type=float, default=20.0)
    ap.add_argument("--plan-time", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=300.0, help="wall seconds to wait for the fleet to finish")
    args = ap.parse_args()
    mosquitto = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
    if not os.path.exists(mosquitto):
        sys.exit("benchmarks/fleet.py needs mosquitto (apt-get install mosquitto)")
    tmp = Path(tempfile.mkdtemp(prefix="beamroute-fleet-bench-"))
    procs: list[subprocess.Popen] = []
    try:
        port = free_port()
        (tmp / "mosquitto.conf").write_text(f"listener {port} 127.0.0.1\nallow_anonymous true\n")
        procs.append(
            subprocess.Popen(
                [mosquitto, "-c", str(tmp / "mosquitto.conf")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
            )
        )
        url = f"mqtt://127.0.0.1:{port}"
        inst = br.generate(
            "B",
            args.tasks,
            args.agvs,
            seed=args.seed,
            network=br.hex_grid(1),
            window_s=(0, 3600),
            depot_window_s=(0, 3600),
        )
        doc = instance_to_dict(inst)
        (tmp / "inst.json").write_text(json.dumps(doc))
        serials = [f"amr{k + 1}" for k in range(args.agvs)]
        http_port = free_port()
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "beamroute",
                    "serve",
                    "--port",
                    str(http_port),
                    "--db",
                    str(tmp / "db.sqlite"),
                    "--workers",
                    "1",
                    "--mqtt",
                    url,
                ],
                stdout=open(tmp / "serve.log", "wb"),
                stderr=subprocess.STDOUT,  # noqa: SIM115
                start_new_session=True,
            )
        )
        fails = [
            f"{serials[(k * args.agvs) // max(args.failures, 1)]}@{args.fail_at * (1 + k)}"
            for k in range(args.failures)
        ]
        sim = [
            sys.executable,
            "-m",
            "beamroute",
            "fleet-sim",
            "--mqtt",
            url,
            "--manufacturer",
            "bench",
            "--serials",
            ",".join(serials),
            "--instance",
            str(tmp / "inst.json"),
            "--speedup",
            str(args.speedup),
            "--log",
            str(tmp / "sim.jsonl"),
        ]
        for f in fails:
            sim += ["--fail", f]
        procs.append(
            subprocess.Popen(
                sim,
                stdout=subprocess.DEVNULL,
                stderr=open(tmp / "sim.err", "wb"),  # noqa: SIM115
                start_new_session=True,
            )
        )
        base = f"http://127.0.0.1:{http_port}"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.2)
        rec = Recorder(parse_broker(url), "bench").start()
        clock = time.monotonic()
        r = httpx.post(
            f"{base}/v1/plans",
            json={
                "instance": doc,
                "scheme": "ca",
                "solver": "heuristic",
                "time_limit_s": args.plan_time,
                "fleet": {"manufacturer": "bench", "serials": serials},
            },
            timeout=60,
        )
        r.raise_for_status()
        plan_id = r.json()["id"]
        got: dict = {}
        deadline = time.monotonic() + args.timeout
        while time.monotonic() < deadline:
            got = httpx.get(f"{base}/v1/plans/{plan_id}", timeout=30).json()
            if got.get("fleet_state") == "finished":
                break
            time.sleep(0.5)
        wall = time.monotonic() - clock
        wire = rec.stop()
        fleet = got.get("fleet") or {}
        report = check_wire(wire, args.tasks, conflict_pairs(doc))
        reactions = fleet.get("reaction_s", [])
        downs = (fleet.get("reaction_by_event_s") or {}).get("robot_down", [])
        out = {
            "agvs": args.agvs,
            "tasks": args.tasks,
            "failures": fails,
            "speedup": args.speedup,
            "fleet_state": got.get("fleet_state"),
            "wall_s": round(wall, 1),
            "plan_t_s": fleet.get("plan_t_s"),
            "revisions": fleet.get("revision"),
            "replans": fleet.get("replans"),
            "messages": report.messages,
            "invalid_messages": len(report.invalid),
            "tasks_served": len(report.served),
            "missing": report.missing,
            "served_twice": report.twice,
            "interfering_overlaps": len(report.overlaps),
            "served_after_fault": report.after_fault,
            "reaction_s": {
                "n": len(reactions),
                "p50": round(percentile(reactions, 0.5), 3),
                "p95": round(percentile(reactions, 0.95), 3),
                "max": round(max(reactions), 3) if reactions else None,
            },
            "failure_reaction_s": {
                "n": len(downs),
                "p50": round(percentile(downs, 0.5), 3),
                "p95": round(percentile(downs, 0.95), 3),
                "max": max(downs) if downs else None,
            },
            "replan_timings_s": fleet.get("replan_timings_s"),
            "fault_to_other_order_s": [round(x, 3) for x in report.reassign_s],
            "ok": report.ok and got.get("fleet_state") == "finished",
        }
        print(json.dumps(out, indent=1))
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                try:
                    os.killpg(p.pid, signal.SIGTERM) if p.pid != procs[0].pid else p.terminate()
                    p.wait(timeout=20)
                except (OSError, subprocess.TimeoutExpired):
                    p.kill()
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
