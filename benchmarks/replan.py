"""Re-plan latency (issue 16): how long ``beamroute.operations.replan`` takes after one event.

For each size (``--sizes n:K``, scenario B on hex_grid(1) = 7 cells, windows and depot window
``[0, --horizon]``) the plan is made once with the heuristic (``--plan-time`` s), then
``--events`` events of each kind (new task, delay, robot down, cancel) happen at seeded random
times inside the plan; each is re-planned from the same plan with the heuristic
(``--replan-time`` s budget) and the re-planned schedule is validated
(:func:`beamroute.operations.check_replan`). Latency is the wall time of ``replan`` (build the
residual problem, solve, stitch), reported as p50 / p95 / max per kind; ``--scratch`` also
solves each residual problem from scratch for ``--scratch-time`` s and reports the re-plan's
objective relative to it (the residual travel, not the frozen part).

    taskset -c 1 python benchmarks/replan.py --sizes 50:5,200:10 --events 50
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from beamroute import generate, hex_grid, solve
from beamroute.operations import check_replan, events_from_dict, from_plan, replan, state_at

KINDS = ("new_task", "delay", "robot_down", "cancel_task")


def _event(kind: str, inst, sched, t: float, rng) -> dict:
    if kind == "new_task":
        return {"at_s": t, "type": kind, "xy_m": inst.network.sample_cells(rng, 1)[0].tolist()}
    if kind == "delay":
        return {"at_s": t, "type": kind, "robot": int(rng.integers(1, inst.robots + 1)), "delay_s": 20.0}
    if kind == "robot_down":
        return {"at_s": t, "type": kind, "robot": int(rng.integers(1, inst.robots + 1))}
    started = {v for s in state_at(inst, sched.tracks, t) for v in s.done}
    left = sorted(set(range(1, inst.n + 1)) - started)
    return {"at_s": t, "type": kind, "node": int(rng.choice(left))}


def run(n: int, k: int, args) -> None:
    inst = generate("B", n, k, seed=args.seed, network=hex_grid(1), window_s=(0, args.horizon),
                    depot_window_s=(0, args.horizon))
    res = solve(inst, "ca", "heuristic", time_limit=args.plan_time, seed=args.seed)
    assert res.plan is not None, res.message
    sched = from_plan(inst, res.plan, "ca")
    replan(sched, events_from_dict({"format": "beamroute.events/1", "events": [
        {"at_s": 1.0, "type": "delay", "robot": 1, "delay_s": 1.0}]}), "heuristic", 0.05)  # warm the kernels
    rng = np.random.default_rng(args.seed)
    print(f"\n### n = {n}, K = {k}: plan {res.objective:.1f} s travel, makespan {res.plan.makespan():.1f} s\n")
    print("| event | re-plans | valid | latency p50 s | p95 s | max s |" + (" vs scratch p50 | worst |" if args.scratch
                                                                                  else ""))
    print("|---|---|---|---|---|---|" + ("---|---|" if args.scratch else ""))
    for kind in KINDS:
        lat, ok, ratio = [], 0, []
        for _ in range(args.events):
            t = float(rng.uniform(0.05, 0.6) * res.plan.makespan())
            evs = events_from_dict({"format": "beamroute.events/1", "events": [_event(kind, inst, sched, t, rng)]})
            clock = time.perf_counter()
            new = replan(sched, evs, "heuristic", args.replan_time, seed=args.seed)
            lat.append(time.perf_counter() - clock)
            ok += check_replan(sched, t, evs, new.plan, "ca") == []
            if args.scratch:
                step = new.step
                cold = solve(step.residual.instance, "ca", "heuristic", time_limit=args.scratch_time, seed=args.seed)
                if cold.objective:
                    ratio.append(step.result.objective / cold.objective - 1.0)
        p50, p95 = np.percentile(lat, [50, 95])
        row = f"| {kind} | {len(lat)} | {ok} | {p50:.3f} | {p95:.3f} | {max(lat):.3f} |"
        if args.scratch:
            row += f" {100 * np.median(ratio):+.2f} % | {100 * max(ratio):+.2f} % |"
        print(row, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="50:5,200:10")
    ap.add_argument("--events", type=int, default=50)
    ap.add_argument("--horizon", type=float, default=3600.0)
    ap.add_argument("--plan-time", type=float, default=10.0)
    ap.add_argument("--replan-time", type=float, default=0.3)
    ap.add_argument("--scratch", action="store_true")
    ap.add_argument("--scratch-time", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    for part in args.sizes.split(","):
        n, k = (int(x) for x in part.split(":"))
        run(n, k, args)


if __name__ == "__main__":
    main()
