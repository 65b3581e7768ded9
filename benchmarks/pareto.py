"""Benchmark of ``beamroute pareto``: time of the front and the goal point.

For each seed: scenario A, three cells, n = ``--nodes`` (18), K = 3, ``--service`` s (30) of
service, no waiting, ``beam_pairs``; :func:`beamroute.experiments.pareto.pareto` with the default
8 λ values (relative to λ₀) and no wider conflict graphs, heuristic ``--iterations`` per plan,
seed 0, one channel draw (seed 0, 64 draws). Printed per seed: the seconds of the front (numba
loaded before, in the same process: the baseline is the first, warm-up run, not timed), the
best mean rate within 5 % extra travel over MP-CUA (under ``all``), the best rate of the front
at any travel, and the *ceiling*: the mean rate if every node were served alone (one robot
serving all nodes in a row, no concurrency at all) — no plan of any travel can exceed it.

    taskset -c 1 python benchmarks/pareto.py --seeds 0,1,2,3,4
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from beamroute.evaluate import evaluate
from beamroute.experiments.pareto import ParetoSettings, pareto
from beamroute.instance import generate
from beamroute.plan import Plan


def ceiling(ins) -> float:
    """Mean rate (Mbit/s, ``all``, channel seed 0) with no two nodes served at once."""
    long = ins.replace(robots=1, depot_window=[0, 1e6], windows=np.tile([0.0, 1e6], (ins.n, 1)))
    ev = evaluate(long, Plan.from_routes(long, [list(range(1, ins.n + 1))]), seed=0)
    assert ev.overall_mbps is not None
    return ev.overall_mbps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--nodes", type=int, default=18)
    ap.add_argument("--service", type=float, default=30.0)
    ap.add_argument("--iterations", type=int, default=1500)
    args = ap.parse_args()
    settings = ParetoSettings(iterations=args.iterations, conflict_sweep=())
    pareto(generate("A", 6, 3, seed=0, service_s=args.service), ParetoSettings(iterations=10, conflict_sweep=()))
    print("| seed | plans | seconds | CUA Mbit/s | best ≤ 5 % travel: gain % (travel %) | best of front: gain % "
          "(travel %) | ceiling gain % |")
    print("|---:|---:|---:|---:|---|---|---:|")
    for seed in (int(s) for s in args.seeds.split(",")):
        ins = generate("A", args.nodes, 3, seed=seed, service_s=args.service)
        t0 = time.perf_counter()
        front = pareto(ins, settings)
        secs = time.perf_counter() - t0
        cua = front.cua

        def pct(p, cua=cua) -> str:
            return (f"{100 * (p.rate_mbps / cua.rate_mbps - 1):+.2f} "
                    f"({100 * (p.travel_time_s / cua.travel_time_s - 1):+.2f})")

        best5 = front.best_within(5.0)
        top = max(front.on_front(), key=lambda p: p.rate_mbps)
        print(f"| {seed} | {len(front.points)} | {secs:.1f} | {cua.rate_mbps:.1f} | {pct(best5)} | {pct(top)} | "
              f"{100 * (ceiling(ins) / cua.rate_mbps - 1):+.2f} |", flush=True)


if __name__ == "__main__":
    main()
