"""Re-plan latency: how long ``beamroute.operations.replan`` takes after one event.

For each size (``--sizes n:K``, scenario B on hex_grid(1) = 7 cells, windows and depot window
``[0, --horizon]``) the plan is made once with the heuristic (``--plan-time`` s), then
``--events`` events of each of the six kinds (new task, delay, robot down, robot up, cancel,
window) happen at seeded random times inside the plan; each is re-planned from the same plan
with the heuristic (``--replan-time`` s budget) and the re-planned schedule is validated
(:func:`beamroute.operations.check_replan`). A ``robot_up`` is re-planned from the schedule in
which that robot went down 60–300 s earlier (that first re-plan is not timed); a ``window``
event moves a task's close to a random time between now and its old close. Latency is the
wall time of ``replan`` (build the residual problem, solve, stitch), reported as p50 / p95 /
max per kind; ``--scratch N`` also solves the first N residual problems of each kind from
scratch for ``--scratch-time`` s and reports the re-plan's objective relative to it (the
residual problem's objective, not the frozen part). ``--cli N`` times N ``beamroute replan``
processes (a delay event each) from the shell's view: wall time of the process against the
``runtime_s`` it writes, and one ``beamroute replan --follow`` process fed N event lines
(from writing a line to reading that the re-planned file is written).

    taskset -c 1 python benchmarks/replan.py --sizes 50:5,200:10 --events 50 --scratch 8 --cli 10
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from beamroute import generate, hex_grid, solve
from beamroute.formats import write_solution
from beamroute.operations import events_from_dict, from_plan, replan, state_at
from beamroute.verify import check_replan

KINDS = ("new_task", "delay", "robot_down", "robot_up", "cancel_task", "window")


def _doc(*events: dict) -> list:
    return events_from_dict({"format": "beamroute.events/1", "events": list(events)})


def _event(kind: str, inst, sched, t: float, rng) -> dict:
    robot = int(rng.integers(1, inst.robots + 1))
    if kind == "new_task":
        return {"at_s": t, "type": kind, "xy_m": inst.network.sample_cells(rng, 1)[0].tolist()}
    if kind == "delay":
        return {"at_s": t, "type": kind, "robot": robot, "delay_s": 20.0}
    if kind in ("robot_down", "robot_up"):
        return {"at_s": t, "type": kind, "robot": robot}
    started = {v for s in state_at(inst, sched.tracks, t) for v in s.done}
    node = int(rng.choice(sorted(set(range(1, inst.n + 1)) - started)))
    if kind == "cancel_task":
        return {"at_s": t, "type": kind, "node": node}
    lo, hi = inst.windows[node]
    close = float(rng.uniform(max(t, lo) + 1.0, max(hi, t + 2.0)))
    return {"at_s": t, "type": kind, "node": node, "window_s": [float(lo), close]}


def _start(kind: str, inst, sched, t: float, rng, args):
    """The schedule an event of ``kind`` at ``t`` is re-planned from, and the event: a robot_up
    comes after that robot went down earlier (that re-plan is set-up, not timed)."""
    ev = _event(kind, inst, sched, t, rng)
    if kind != "robot_up":
        return sched, ev
    t_down = max(t - float(rng.uniform(60.0, 300.0)), 1.0)
    down = replan(
        sched,
        _doc({"at_s": t_down, "type": "robot_down", "robot": ev["robot"]}),
        "heuristic",
        args.replan_time,
        seed=args.seed,
    )
    return down, ev


def cli_latency(inst, plan_res, args) -> None:
    """Wall time of ``beamroute replan`` processes (a cold interpreter each) against their
    ``runtime_s``."""
    with tempfile.TemporaryDirectory() as tmp:
        plan = Path(tmp) / "plan.json"
        write_solution(plan, inst, plan_res)
        rng = np.random.default_rng(args.seed + 1)
        wall, rt = [], []
        for i in range(args.cli):
            t = float(rng.uniform(0.05, 0.6) * plan_res.plan.makespan())
            ev = Path(tmp) / f"ev{i}.json"
            ev.write_text(
                json.dumps(
                    {
                        "format": "beamroute.events/1",
                        "events": [
                            {
                                "at_s": t,
                                "type": "delay",
                                "robot": int(rng.integers(1, inst.robots + 1)),
                                "delay_s": 20.0,
                            }
                        ],
                    }
                )
            )
            out = Path(tmp) / f"new{i}.json"
            clock = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "beamroute",
                    "replan",
                    str(plan),
                    "--events",
                    str(ev),
                    "-o",
                    str(out),
                    "--solver",
                    "heuristic",
                    "--time-limit",
                    str(args.replan_time),
                ],
                check=True,
                capture_output=True,
            )
            wall.append(time.perf_counter() - clock)
            rt.append(json.loads(out.read_text())["runtime_s"])
        print(
            f"\nCLI `beamroute replan` ({args.cli} processes, delay events): wall p50 {np.median(wall):.2f} s, "
            f"p95 {np.percentile(wall, 95):.2f} s; runtime_s p50 {np.median(rt):.3f} s, "
            f"p95 {np.percentile(rt, 95):.3f} s",
            flush=True,
        )
        follow_latency(plan, plan_res, Path(tmp) / "live.json", rng, args)


def follow_latency(plan: Path, plan_res, out: Path, rng, args) -> None:
    """``beamroute replan --follow``: from writing an event line to its stdin to reading the
    line that says the re-planned file is written (a delay event each, at increasing times)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "beamroute",
            "replan",
            str(plan),
            "--events",
            "-",
            "--follow",
            "-o",
            str(out),
            "--solver",
            "heuristic",
            "--time-limit",
            str(args.replan_time),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    assert proc.stdin is not None and proc.stdout is not None
    assert proc.stdout.readline().startswith("ready")  # the engine is loaded
    times = np.sort(rng.uniform(0.05, 0.6, args.cli)) * plan_res.plan.makespan()
    lat, robots = [], len(plan_res.plan.routes)
    for t in times:
        robot = int(rng.integers(1, robots + 1))
        line = json.dumps({"at_s": float(t), "type": "delay", "robot": robot, "delay_s": 20.0})
        clock = time.perf_counter()
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
        reply = proc.stdout.readline()
        lat.append(time.perf_counter() - clock)
        assert "wrote" in reply, reply
    proc.stdin.close()
    assert proc.wait() == 0
    print(
        f"CLI `beamroute replan --follow` ({args.cli} lines, one process): line → file written p50 "
        f"{np.median(lat):.3f} s, p95 {np.percentile(lat, 95):.3f} s, max {max(lat):.3f} s",
        flush=True,
    )


def run(n: int, k: int, args) -> None:
    inst = generate(
        "B", n, k, seed=args.seed, network=hex_grid(1), window_s=(0, args.horizon), depot_window_s=(0, args.horizon)
    )
    res = solve(inst, "ca", "heuristic", time_limit=args.plan_time, seed=args.seed)
    assert res.plan is not None, res.message
    sched = from_plan(inst, res.plan, "ca")
    replan(sched, _doc({"at_s": 1.0, "type": "delay", "robot": 1, "delay_s": 1.0}), "heuristic", 0.05)  # warm up
    rng = np.random.default_rng(args.seed)
    print(f"\n### n = {n}, K = {k}: plan {res.objective:.1f} s travel, makespan {res.plan.makespan():.1f} s\n")
    print(
        "| event | re-plans | valid | latency p50 s | p95 s | max s |"
        + (" vs scratch p50 | worst |" if args.scratch else "")
    )
    print("|---|---|---|---|---|---|" + ("---|---|" if args.scratch else ""))
    for kind in KINDS:
        lat, ok, ratio = [], 0, []
        for i in range(args.events):
            t = float(rng.uniform(0.05, 0.6) * res.plan.makespan())
            base, ev = _start(kind, inst, sched, t, rng, args)
            evs = _doc(ev)
            clock = time.perf_counter()
            new = replan(base, evs, "heuristic", args.replan_time, seed=args.seed)
            lat.append(time.perf_counter() - clock)
            ok += check_replan(base, t, evs, new.plan, "ca") == []
            if i < args.scratch:
                step = new.step
                cold = solve(step.residual.instance, "ca", "heuristic", time_limit=args.scratch_time, seed=args.seed)
                if cold.objective:
                    ratio.append(step.result.objective / cold.objective - 1.0)
        p50, p95 = np.percentile(lat, [50, 95])
        row = f"| {kind} | {len(lat)} | {ok} | {p50:.3f} | {p95:.3f} | {max(lat):.3f} |"
        if args.scratch:
            row += f" {100 * np.median(ratio):+.2f} % | {100 * max(ratio):+.2f} % |"
        print(row, flush=True)
    if args.cli:
        cli_latency(inst, res, args)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="50:5,200:10")
    ap.add_argument("--events", type=int, default=50)
    ap.add_argument("--horizon", type=float, default=3600.0)
    ap.add_argument("--plan-time", type=float, default=10.0)
    ap.add_argument("--replan-time", type=float, default=0.3)
    ap.add_argument("--scratch", type=int, default=0, help="residual problems per kind also solved from scratch")
    ap.add_argument("--scratch-time", type=float, default=10.0)
    ap.add_argument("--cli", type=int, default=0, help="beamroute replan processes timed (per size)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    for part in args.sizes.split(","):
        n, k = (int(x) for x in part.split(":"))
        run(n, k, args)


if __name__ == "__main__":
    main()
