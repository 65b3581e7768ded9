"""Benchmark of ``beamroute pareto``: time of the front and the goal point.

For each seed: scenario A, three cells, n = ``--nodes`` (18), K = 3, ``--service`` s (30) of
service, no waiting, ``beam_pairs``; :func:`beamroute.experiments.pareto.pareto` with the default
8 λ values (relative to λ₀) and no wider conflict graphs, heuristic ``--iterations`` per plan,
seed 0, the reversals picked on one channel draw (seed 0, 64 draws) and every rate the expected
rate over 30 independent realisations (``ParetoSettings.realisations``). Printed per seed: the
seconds of the front (numba loaded before, in the same process: the baseline is the first,
warm-up run, not timed), the best expected rate within 5 % extra travel over MP-CUA (under
``all``), the best rate of the front at any travel, and the *ceiling*: the expected rate on the
same realisations if every node were served alone (one robot serving all nodes in a row, no
concurrency at all) — no plan of any travel can exceed it.

    taskset -c 1 python benchmarks/pareto.py --seeds 0,1,2,3,4
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from beamroute.evaluate import evaluate
from beamroute.experiments.pareto import Front, ParetoSettings, expected_rates, pareto
from beamroute.instance import generate
from beamroute.plan import Plan


def ceiling(ins, front: Front) -> float:
    """Mean rate (Mbit/s, ``all``) with no two nodes served at once, on the front's channels:
    its realisations (each node meets the same channel as in the front's plans), else its draw."""
    long = ins.replace(robots=1, depot_window=[0, 1e6], windows=np.tile([0.0, 1e6], (ins.n, 1)))
    plan = Plan.from_routes(long, [list(range(1, ins.n + 1))])
    if front.expected is not None:
        return expected_rates(long, [plan], front.channel, front.channel_seed, front.realisations)[0][0]
    ev = evaluate(long, plan, channel=front.channel, seed=front.channel_seed)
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
    print(
        "| seed | plans | seconds | CUA Mbit/s | best ≤ 5 % travel: gain % (travel %) | best of front: gain % "
        "(travel %) | ceiling gain % |"
    )
    print("|---:|---:|---:|---:|---|---|---:|")
    for seed in (int(s) for s in args.seeds.split(",")):
        ins = generate("A", args.nodes, 3, seed=seed, service_s=args.service)
        t0 = time.perf_counter()
        front = pareto(ins, settings)
        secs = time.perf_counter() - t0
        cua = front.cua

        def pct(p, cua=cua, front=front) -> str:
            return (
                f"{100 * (front.rate(p) / front.rate(cua) - 1):+.2f} "
                f"({100 * (p.travel_time_s / cua.travel_time_s - 1):+.2f})"
            )

        best5 = front.best_within(5.0)
        top = max(front.on_front(), key=front.rate)
        print(
            f"| {seed} | {len(front.points)} | {secs:.1f} | {front.rate(cua):.1f} | {pct(best5)} | {pct(top)} | "
            f"{100 * (ceiling(ins, front) / front.rate(cua) - 1):+.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
