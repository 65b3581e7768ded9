"""Benchmark: planning on a warehouse floor.

A seeded warehouse-like lane graph — ``--aisles`` vertical aisles (``--aisle-gap`` m apart)
of ``--slots`` vertices (``--slot-gap`` m apart), every vertex joined to its neighbours in the
aisle and to the next aisle's, every lane both ways; every ``--cross-every``-th row is a cross
aisle without a speed limit, aisles are limited to 1.5 m/s and the short links between aisles to
1.0 m/s. The default 100 × 50 floor has 5,000 vertices and 19,700 lanes (300 m × 100 m).

Parts (``--parts``):

* ``build`` — building the instance with ``--tasks`` task vertices drawn with ``--seed``
  (:func:`beamroute.formats.floor_instance.floor_instance`: the lane graph, Dijkstra from the depot and
  task vertices only, the hex cells covering the floor, the conflict pairs, the validated
  instance), median of ``--repeats``; beside it, in the same process, the same instance with
  euclidean travel (the baseline). The target is ≤ 2 s.
* ``heuristic`` — the heuristic (MP-CA) at n = 200 (K = 10) and n = 1000 (K = 30) on the floor
  and on the euclidean instance with the same tasks, network and windows, with a fixed number of
  iterations (``--iters-200``, ``--iters-1000``; no time limit, so the same seed gives the same
  plan); the plans are checked with :func:`beamroute.plan.validate`.

Run pinned on a shared machine and note the load::

    taskset -c 1 python benchmarks/floors.py --parts build,heuristic
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from beamroute.formats.floor_instance import floor_instance
from beamroute.formats.floors import FloorGraph
from beamroute.solvers import solve
from beamroute.verify.plan_checks import validate


def warehouse_floor(
    aisles: int = 100, slots: int = 50, aisle_gap: float = 3.0, slot_gap: float = 2.0, cross_every: int = 10
) -> FloorGraph:
    """The warehouse lane graph of the module docstring (vertex ``a * slots + s`` is slot ``s`` of
    aisle ``a``; the depot, a charger, is vertex 0)."""
    a, s = np.meshgrid(np.arange(aisles), np.arange(slots), indexing="ij")
    xy = np.column_stack([a.ravel() * aisle_gap, s.ravel() * slot_gap])
    vid = a * slots + s
    along = np.column_stack([vid[:, :-1].ravel(), vid[:, 1:].ravel()])  # up the aisles
    across = np.column_stack([vid[:-1, :].ravel(), vid[1:, :].ravel()])  # to the next aisle
    cross = (s[:-1, :].ravel() % cross_every) == 0
    lanes = np.vstack([along, along[:, ::-1], across, across[:, ::-1]])
    limit = np.r_[np.full(2 * len(along), 1.5), np.tile(np.where(cross, np.inf, 1.0), 2)]
    V = len(xy)
    charger = np.zeros(V, dtype=bool)
    charger[0] = True
    names = tuple(f"a{i // slots}s{i % slots}" for i in range(V))
    return FloorGraph(
        xy=xy,
        lanes=lanes,
        speed_limit=limit,
        names=names,
        charger=charger,
        parking=np.zeros(V, dtype=bool),
        waypoint=np.zeros(V, dtype=bool),
        source="warehouse",
    )


def _instance(floor: FloorGraph, n: int, k: int, seed: int, horizon: float):
    return floor_instance(
        floor, k, random_tasks=n, seed=seed, speed_mps=2.0, window_s=(0.0, horizon), depot_window_s=(0.0, horizon)
    )


def part_build(floor: FloorGraph, args) -> dict:
    """Median seconds to build the floor instance and its euclidean twin."""
    times, cpu, eu = [], [], []
    inst = None
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        inst = _instance(floor, args.tasks, 30, args.seed, args.horizon)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        t0 = time.perf_counter()
        inst.replace(travel_model=None)
        eu.append(time.perf_counter() - t0)
    assert inst is not None
    g = inst.travel_model.graph
    t0, c0 = time.perf_counter(), time.process_time()
    g.time_matrix(np.r_[inst.travel_model.depot_vertex, inst.travel_model.node_vertex], inst.speed)
    dijkstra, dijkstra_cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {
        "vertices": g.n_vertices,
        "lanes": g.n_lanes,
        "tasks": inst.n,
        "cells": inst.network.n_bs,
        "conflict_pairs": int(len(inst.conflicts)),
        "build_s": float(np.median(times)),
        "build_all_s": [round(t, 4) for t in times],
        "build_cpu_s": float(np.median(cpu)),
        "dijkstra_s": dijkstra,
        "dijkstra_cpu_s": dijkstra_cpu,
        "euclidean_build_s": float(np.median(eu)),
    }
    print(
        f"\nfloor: {out['vertices']} vertices, {out['lanes']} lanes; {out['tasks']} tasks, {out['cells']} cells, "
        f"{out['conflict_pairs']} conflict pairs"
    )
    print(f"| step | median wall s (of {args.repeats}) | median CPU s |")
    print("|---|---|---|")
    print(
        f"| floor instance: lane graph + Dijkstra from {inst.n + 1} vertices + cells + conflicts + checks "
        f"| {out['build_s']:.3f} | {out['build_cpu_s']:.3f} |"
    )
    print(f"| of which the shortest-path matrix alone (once) | {dijkstra:.3f} | {dijkstra_cpu:.3f} |")
    print(f"| the same instance with euclidean travel (baseline) | {out['euclidean_build_s']:.3f} | |")

    def verdict(x: float) -> str:
        return "meets" if x <= 2.0 else "MISSES"

    print(
        f"target ≤ 2 s: wall {verdict(out['build_s'])}, CPU {verdict(out['build_cpu_s'])} (the wall "
        f"time is the CPU time stretched by the machine's load)"
    )
    return out


def part_heuristic(floor: FloorGraph, args) -> list[dict]:
    """The heuristic at fixed iterations on the floor and on its euclidean twin."""
    rows = []
    print("\n| n, K | travel | conflicts (pairs) | iterations | objective (s) | runtime (s) | valid |")
    print("|---|---|---|---|---|---|---|")
    for n, k, iters in ((200, 10, args.iters_200), (1000, 30, args.iters_1000)):
        floor_inst = _instance(floor, n, k, args.seed, args.horizon)
        for label, inst in (("graph", floor_inst), ("euclidean", floor_inst.replace(travel_model=None))):
            res = solve(inst, "ca", "heuristic", seed=args.seed, params={"iterations": iters})
            problems = validate(inst, res.plan, "ca") if res.plan is not None else ["no plan"]
            row = {
                "n": n,
                "K": k,
                "travel": label,
                "pairs": int(len(inst.conflicts)),
                "iterations": iters,
                "objective_s": res.objective,
                "runtime_s": res.runtime,
                "valid": not problems,
                "status": res.status.value,
            }
            rows.append(row)
            obj = "—" if res.objective is None else f"{res.objective:.1f}"
            print(
                f"| {n}, {k} | {label} | {row['pairs']} | {iters} | {obj} | {res.runtime:.2f} | "
                f"{'yes' if not problems else problems[0]} |"
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--parts", default="build,heuristic")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--aisles", type=int, default=100)
    ap.add_argument("--slots", type=int, default=50)
    ap.add_argument("--aisle-gap", type=float, default=3.0)
    ap.add_argument("--slot-gap", type=float, default=2.0)
    ap.add_argument("--cross-every", type=int, default=10)
    ap.add_argument("--tasks", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--horizon", type=float, default=3600.0)
    ap.add_argument("--iters-200", type=int, default=3000)
    ap.add_argument("--iters-1000", type=int, default=1000)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    load = os.getloadavg()
    print(
        f"python {platform.python_version()}, {os.cpu_count()} cpus, affinity {sorted(os.sched_getaffinity(0))}, "
        f"load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    floor = warehouse_floor(args.aisles, args.slots, args.aisle_gap, args.slot_gap, args.cross_every)
    out: dict = {"load": load, "args": vars(args)}
    parts = args.parts.split(",")
    if "build" in parts:
        out["build"] = part_build(floor, args)
    if "heuristic" in parts:
        out["heuristic"] = part_heuristic(floor, args)
    print(f"load after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
