"""Benchmarks for the heuristic engine and scale.

Parts (``--parts``, comma-separated):

* ``small``   — n ≤ 30, three cells, K = 3, scenario A: the heuristic at ``--small-time`` s
  against the proven optimum of the exact engine (cpsat if present, else milp).
* ``large``   — n = 200 (K = 10, hex_grid(1)) and n = 1000 (K = 30, hex_grid(2)), scenario B,
  ``beam_pairs`` and ``sinr`` conflicts, windows and depot window ``[0, --horizon]``: time to
  the first collision-free plan, objective at each budget, peak memory (each run in its own
  process, ``ru_maxrss``), and OR-Tools routing (pywrapcp, zero-slack time dimension, every
  robot used, conflicts ignored) at the same budget as the reference.
* ``solomon`` — C201–C208 with K = 3 and waiting, against the unrounded best-known distance
  of the ``.sol`` files.
* ``structure`` — n = 200 ``sinr``: why MP-CA costs more than MP-CUA there (conflicts among
  the nodes nearest the depot, heuristic MP-CA/MP-CUA for K = 1, 4, 7, 10, and an *estimate*
  — not a bound — of the best one-route-plus-singletons plans; see :func:`part_structure`).
* ``bound``   — n = 200 (K = 10, hex_grid(1)), seeds ``--seed`` … ``+ --bound-seeds − 1``: a
  *proven* lower bound on MP-CA (:func:`beamroute.solvers.cpsat.relaxation.lower_bound`: routing
  relaxation + first-node conflicts, ``--bound-time`` s) beside the heuristic's MP-CA and
  OR-Tools' MP-CUA at ``--budgets[0]`` s. A bound above 1.02 × OR-Tools proves that no plan
  can meet the n = 200 ratio target on that instance.

Every run is seeded (``--seed``). Results are printed as Markdown tables and, with
``--json``, written to a file. Run heavy parts one at a time on a shared machine.

    python benchmarks/heuristic.py --parts small,large,solomon --json out.json
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from beamroute.instance import generate
from beamroute.network import hex_grid
from beamroute.plan import Plan, collisions
from beamroute.solvers import ENGINES, available_engines, solve
from beamroute.solvers.cpsat.relaxation import lower_bound
from beamroute.solvers.lns.search import warm_up
from beamroute.verify.plan_checks import validate


# ---------------------------------------------------------------- OR-Tools reference
def ortools_cua(inst, time_limit: float, seed: int = 0) -> dict:
    """OR-Tools routing on MP-CUA: zero-slack time dimension (no waiting), every robot used."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    n, K = inst.n, inst.robots
    SC = 1000  # ms
    T = inst.travel
    w = inst.all_service
    win = inst.all_windows
    # OR-Tools node i = our node i for 0..n (0 is both start and end)
    cost = np.rint(T[: n + 1, : n + 1] * SC).astype(np.int64)
    transit = np.rint((w[: n + 1, None] + T[: n + 1, : n + 1]) * SC).astype(np.int64)
    manager = pywrapcp.RoutingIndexManager(n + 1, K, 0)
    routing = pywrapcp.RoutingModel(manager)
    cost_l = cost.tolist()
    transit_l = transit.tolist()

    def c_cb(i, j):
        return cost_l[manager.IndexToNode(i)][manager.IndexToNode(j)]

    def t_cb(i, j):
        return transit_l[manager.IndexToNode(i)][manager.IndexToNode(j)]

    ci = routing.RegisterTransitCallback(c_cb)
    routing.SetArcCostEvaluatorOfAllVehicles(ci)
    ti = routing.RegisterTransitCallback(t_cb)
    horizon = int(np.ceil(inst.depot_window[1] * SC))
    routing.AddDimension(ti, 0, horizon, False, "Time")
    dim = routing.GetDimensionOrDie("Time")
    e0 = int(round(inst.depot_window[0] * SC))
    for v in range(K):
        dim.CumulVar(routing.Start(v)).SetRange(e0, e0)
        dim.CumulVar(routing.End(v)).SetRange(e0, horizon)
        routing.solver().Add(routing.NextVar(routing.Start(v)) != routing.End(v))  # every robot used
    for i in range(1, n + 1):
        lo, hi = int(np.ceil(win[i, 0] * SC)), int(np.floor(win[i, 1] * SC))
        dim.CumulVar(manager.NodeToIndex(i)).SetRange(lo, hi)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(int(time_limit * 1000))
    t0 = time.perf_counter()
    # OR-Tools' first-solution strategies all fail with "every vehicle used" (checked:
    # path cheapest arc, parallel/local cheapest insertion, savings, Christofides), so the
    # search starts from a neutral sweep: nodes by polar angle around the depot, cut into K
    # equal consecutive groups.
    ang = np.arctan2(inst.xy[:, 1] - inst.depot_xy[1], inst.xy[:, 0] - inst.depot_xy[0])
    order = (np.argsort(ang, kind="stable") + 1).tolist()
    sweep = [order[q * n // K : (q + 1) * n // K] for q in range(K)]
    routing.CloseModelWithParameters(params)
    initial = routing.ReadAssignmentFromRoutes(sweep, True)
    sol = routing.SolveFromAssignmentWithParameters(initial, params) if initial is not None else None
    rt = time.perf_counter() - t0
    if sol is None:
        return {
            "objective": None,
            "runtime_s": rt,
            "valid_cua": False,
            "collisions": None,
            "start_from_sweep": initial is not None,
        }
    routes = []
    for v in range(K):
        idx = routing.Start(v)
        r = []
        idx = sol.Value(routing.NextVar(idx))
        while not routing.IsEnd(idx):
            r.append(manager.IndexToNode(idx))
            idx = sol.Value(routing.NextVar(idx))
        routes.append(r)
    plan = Plan.from_routes(inst, routes)
    return {
        "objective": plan.travel_time(inst),
        "runtime_s": rt,
        "valid_cua": not validate(inst, plan, "cua"),
        "collisions": len(collisions(inst, plan)),
        "sweep_objective": Plan.from_routes(inst, sweep).travel_time(inst),
        "routes": [len(r) for r in routes],
    }


# ---------------------------------------------------------------- parts
def exact_engine() -> str:
    return "cpsat" if "cpsat" in ENGINES and "cpsat" in available_engines() else "milp"


def part_small(args) -> list[dict]:
    eng = exact_engine()
    rows = []
    for n in args.small_n:
        for s in range(args.seeds):
            inst = generate("A", n, 3, seed=args.seed + s)
            for scheme in ("cua", "ca"):
                ex = solve(inst, scheme, eng, time_limit=args.exact_limit, seed=0)
                he = solve(inst, scheme, "heuristic", time_limit=args.small_time, seed=args.seed + s)
                gap = None
                if ex.status.value == "optimal" and he.objective is not None:
                    gap = (he.objective - ex.objective) / ex.objective
                rows.append(
                    {
                        "n": n,
                        "seed": args.seed + s,
                        "scheme": scheme,
                        "exact_engine": eng,
                        "exact_status": ex.status.value,
                        "optimum": ex.objective,
                        "heuristic": he.objective,
                        "heuristic_status": he.status.value,
                        "gap": gap,
                    }
                )
                print(
                    f"small n={n} seed={args.seed + s} {scheme}: opt={ex.objective} heur={he.objective} gap={gap}",
                    flush=True,
                )
    return rows


def _large_instance(n, K, rings, conflicts, horizon, seed):
    return generate(
        "B",
        n,
        K,
        seed=seed,
        network=hex_grid(rings),
        conflicts=conflicts,
        window_s=(0.0, horizon),
        depot_window_s=(0.0, horizon),
    )


def _heur_child(q, n, K, rings, conflicts, horizon, seed, budget, scheme):
    warm_up()
    t0 = time.perf_counter()
    inst = _large_instance(n, K, rings, conflicts, horizon, seed)
    t_inst = time.perf_counter() - t0
    res = solve(inst, scheme, "heuristic", time_limit=budget, seed=seed)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    stats = res.stats  # LNSStats
    q.put(
        {
            "objective": res.objective,
            "status": res.status.value,
            "first_feasible_s": stats.first_feasible_s if stats else None,
            "iterations": stats.iterations if stats else None,
            "runtime_s": res.runtime,
            "instance_build_s": t_inst,
            "pairs": int(len(inst.conflicts)),
            "peak_rss_mb": peak_mb,
            "collisions": None if res.plan is None else len(collisions(inst, res.plan)),
            "routes": None if res.plan is None else [len(r) for r in res.plan.routes],
        }
    )


def _ort_child(q, n, K, rings, conflicts, horizon, seed, budget):
    inst = _large_instance(n, K, rings, conflicts, horizon, seed)
    out = ortools_cua(inst, budget, seed)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    q.put(out)


def _in_child(target, *a):
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=target, args=(q, *a))
    p.start()
    out = q.get()
    p.join()
    return out


def part_large(args) -> list[dict]:
    rows = []
    configs = {200: (10, 1), 1000: (30, 2)}
    for n in args.sizes:
        K, rings = configs[n]
        for conflicts in args.conflicts:
            for budget in args.budgets:
                for scheme in args.large_schemes if args.heuristic else []:
                    h = _in_child(_heur_child, n, K, rings, conflicts, args.horizon, args.seed, budget, scheme)
                    rows.append(
                        {
                            "n": n,
                            "K": K,
                            "cells": 1 + 3 * rings * (rings + 1),
                            "conflicts": conflicts,
                            "budget_s": budget,
                            "engine": f"heuristic-{scheme}",
                            **h,
                        }
                    )
                    print("large", rows[-1], flush=True)
                if args.ortools:
                    o = _in_child(_ort_child, n, K, rings, conflicts, args.horizon, args.seed, budget)
                    rows.append(
                        {
                            "n": n,
                            "K": K,
                            "cells": 1 + 3 * rings * (rings + 1),
                            "conflicts": conflicts,
                            "budget_s": budget,
                            "engine": "ortools-cua",
                            **o,
                        }
                    )
                    print("large", rows[-1], flush=True)
    return rows


def part_bound(args) -> list[dict]:

    rows = []
    budget = args.budgets[0]
    for conflicts in args.conflicts:
        for seed in range(args.seed, args.seed + args.bound_seeds):
            inst = _large_instance(200, 10, 1, conflicts, args.horizon, seed)
            t0 = time.perf_counter()
            relax = lower_bound(inst, "ca", time_limit=args.bound_time, seed=seed)
            lb, proven, routes = relax.bound, relax.proven, relax.routes
            t_lb = time.perf_counter() - t0
            h = _in_child(_heur_child, 200, 10, 1, conflicts, args.horizon, seed, budget, "ca")
            o = _in_child(_ort_child, 200, 10, 1, conflicts, args.horizon, seed, budget)
            # the relaxation's solution (collides after the first nodes) as the heuristic's start
            warm = (
                None
                if routes is None
                else solve(inst, "ca", "heuristic", time_limit=budget, seed=seed, initial=routes).objective
            )
            rows.append(
                {
                    "n": 200,
                    "conflicts": conflicts,
                    "seed": seed,
                    "lower_bound": lb,
                    "lb_proven": proven,
                    "lb_s": t_lb,
                    "heuristic_ca": h["objective"],
                    "ortools_cua": o["objective"],
                    "heuristic_ca_warm": warm,
                    "budget_s": budget,
                }
            )
            print("bound", rows[-1], flush=True)
    return rows


def part_solomon(args) -> list[dict]:
    from beamroute.formats import read_solomon, read_vrplib_solution

    rows = []
    d = Path(args.solomon_dir)
    for name in args.solomon:
        inst = read_solomon(d / f"{name}.txt", 3, allow_wait=True)
        bks = read_vrplib_solution(d / f"{name}.sol")
        bplan = Plan.from_routes(inst, bks["routes"])
        assert not validate(inst, bplan, "cua")
        best = bplan.travel_time(inst)
        res = solve(inst, "cua", "heuristic", time_limit=args.solomon_time, seed=args.seed)
        t_hit = next((t for t, obj in res.stats.history if obj <= best * 1.02), None)
        rows.append(
            {
                "instance": name,
                "best_known": best,
                "heuristic": res.objective,
                "gap": None if res.objective is None else (res.objective - best) / best,
                "time_to_2pct_s": t_hit,
                "iterations": res.stats.iterations,
                "budget_s": args.solomon_time,
            }
        )
        print("solomon", rows[-1], flush=True)
    return rows


def part_structure(args) -> list[dict]:
    """Why MP-CA costs more than MP-CUA on n = 200 ``sinr`` (README): conflicts near
    the depot, the cost of each extra robot, and the best one-route-plus-singletons plans.

    The singleton estimate is *not* a bound: it takes the heuristic K = 1 route (a TSP path),
    removes K − 1 nodes (saving each node's detour in that route, as if the savings added up)
    and gives each its own robot (2·T_0v); CP-SAT picks the cheapest set, with or without the
    MP-CA condition on them (conflicting singletons must start ≥ w apart: a singleton is served
    at T_0v, fixed)."""
    from ortools.sat.python import cp_model

    n, K = 200, 10
    inst = _large_instance(n, K, 1, "sinr", args.horizon, args.seed)
    T, w = inst.travel, inst.all_service
    bs = np.asarray(inst.network.serving_bs(inst.xy))
    H = np.zeros((n + 2, n + 2), dtype=bool)  # h_ij over all nodes
    H[inst.conflicts[:, 0], inst.conflicts[:, 1]] = H[inst.conflicts[:, 1], inst.conflicts[:, 0]] = True
    near = (np.argsort(T[0, 1 : n + 1], kind="stable") + 1)[:24]
    cross = [(a, b) for q, a in enumerate(near) for b in near[q + 1 :] if bs[a - 1] != bs[b - 1]]
    same = [(a, b) for q, a in enumerate(near) for b in near[q + 1 :] if bs[a - 1] == bs[b - 1]]
    rows = [
        {
            "what": "nearest 24 nodes",
            "max_T0_s": float(T[0, near[-1]]),
            "cells": sorted({int(bs[v - 1]) for v in near}),
            "cross_cell_pairs": len(cross),
            "cross_cell_conflicting": sum(bool(H[a, b]) for a, b in cross),
            "same_cell_pairs": len(same),
            "same_cell_conflicting": sum(bool(H[a, b]) for a, b in same),
        }
    ]
    print("structure", rows[-1], flush=True)
    tsp = None
    for k in (1, 4, 7, 10):
        row = {"what": "robots", "K": k}
        for scheme in ("cua", "ca"):
            res = solve(inst.replace(robots=k), scheme, "heuristic", time_limit=args.structure_time, seed=args.seed)
            row[scheme] = res.objective
            row[f"{scheme}_routes"] = sorted(len(r) for r in res.plan.routes)
            if k == 1 and scheme == "cua":
                tsp = (res.objective, list(res.plan.routes[0]))
        rows.append(row)
        print("structure", row, flush=True)
    tour = [0, *tsp[1], n + 1]
    save = {
        tour[q]: T[tour[q - 1], tour[q]] + T[tour[q], tour[q + 1]] - T[tour[q - 1], tour[q + 1]]
        for q in range(1, len(tour) - 1)
    }
    cand = (np.argsort(T[0, 1 : n + 1], kind="stable") + 1)[:60].tolist()
    net = {v: 2 * T[0, v] - save[v] for v in cand}
    for ca in (False, True):
        m = cp_model.CpModel()
        x = {v: m.NewBoolVar(f"x{v}") for v in cand}
        m.Add(sum(x.values()) == K - 1)
        if ca:
            for q, a in enumerate(cand):
                for b in cand[q + 1 :]:
                    if H[a, b] and min(T[0, a] + w[a], T[0, b] + w[b]) - max(T[0, a], T[0, b]) > 1e-9:
                        m.AddBoolOr([x[a].Not(), x[b].Not()])
        m.Minimize(sum(round(1e4 * float(net[v])) * x[v] for v in cand))
        sol = cp_model.CpSolver()
        sol.parameters.num_workers = 1
        sol.parameters.max_time_in_seconds = 60
        st = sol.Solve(m)
        pick = [v for v in cand if sol.Value(x[v])]
        rows.append(
            {
                "what": "singleton estimate",
                "scheme": "ca" if ca else "cua",
                "cp_status": sol.StatusName(st),
                "tsp_path": tsp[0],
                "singletons_net": sum(net[v] for v in pick),
                "estimate": tsp[0] + sum(net[v] for v in pick),
                "cells": sorted({int(bs[v - 1]) for v in pick}),
            }
        )
        print("structure", rows[-1], flush=True)
    return rows


def machine() -> dict:
    def sh(cmd):
        try:
            return subprocess.run(cmd, shell=True, capture_output=True, text=True, timeout=10).stdout.strip()
        except Exception:  # pragma: no cover
            return ""

    return {
        "nproc": sh("nproc"),
        "lscpu": sh("lscpu | head -15"),
        "python": platform.python_version(),
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--parts", default="small,large,solomon")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", type=int, default=10, help="instances per n in the small part")
    ap.add_argument("--small-n", type=lambda s: [int(x) for x in s.split(",")], default=[10, 15, 20, 25, 30])
    ap.add_argument("--small-time", type=float, default=1.0)
    ap.add_argument("--exact-limit", type=float, default=300.0)
    ap.add_argument("--sizes", type=lambda s: [int(x) for x in s.split(",")], default=[200, 1000])
    ap.add_argument("--conflicts", type=lambda s: s.split(","), default=["beam_pairs", "sinr"])
    ap.add_argument("--budgets", type=lambda s: [float(x) for x in s.split(",")], default=[10.0, 60.0])
    ap.add_argument("--large-schemes", type=lambda s: s.split(","), default=["ca"])
    ap.add_argument("--horizon", type=float, default=3600.0)
    ap.add_argument("--no-ortools", dest="ortools", action="store_false")
    ap.add_argument(
        "--no-heuristic", dest="heuristic", action="store_false", help="large part: only the OR-Tools reference"
    )
    ap.add_argument("--solomon", type=lambda s: s.split(","), default=[f"C20{k}" for k in range(1, 9)])
    ap.add_argument("--solomon-time", type=float, default=30.0)
    ap.add_argument("--solomon-dir", default=os.environ.get("BEAMROUTE_SOLOMON_DIR", "/work/shared/benchmarks/solomon"))
    ap.add_argument("--structure-time", type=float, default=8.0, help="structure part: budget per heuristic run")
    ap.add_argument("--bound-seeds", type=int, default=4, help="bound part: instances (seeds)")
    ap.add_argument("--bound-time", type=float, default=240.0, help="bound part: CP-SAT seconds per bound")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    warm_up()
    out = {"machine": machine(), "args": {k: v for k, v in vars(args).items()}}
    for part in args.parts.split(","):
        out[part] = {
            "small": part_small,
            "large": part_large,
            "solomon": part_solomon,
            "structure": part_structure,
            "bound": part_bound,
        }[part](args)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str))
    summarise(out)
    return 0


def summarise(out: dict) -> None:
    if "bound" in out:
        print(
            "\n| conflicts | seed | MP-CA lower bound | heuristic MP-CA | OR-Tools MP-CUA | bound / OR-Tools "
            "| heuristic / bound | heuristic from the relaxation's plan |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for r in out["bound"]:
            lb, h, o, hw = r["lower_bound"], r["heuristic_ca"], r["ortools_cua"], r.get("heuristic_ca_warm")
            ratio = f"{lb / o:.3f}" if o else "—"
            hb = f"{h / lb:.3f}" if h else "—"
            print(
                f"| {r['conflicts']} | {r['seed']} | {lb:.1f} | {h if h is None else round(h, 1)} | "
                f"{o if o is None else round(o, 1)} | {ratio} | {hb} | {hw if hw is None else round(hw, 1)} |"
            )
    if "small" in out:
        print("\n| n | scheme | instances proven | mean gap | max gap |\n|---|---|---|---|---|")
        rows = out["small"]
        for n in sorted({r["n"] for r in rows}):
            for scheme in ("cua", "ca"):
                # |gap| < 1e-9: float noise between two exact travel-time sums (shown as 0)
                g = [
                    0.0 if abs(r["gap"]) < 1e-9 else r["gap"]
                    for r in rows
                    if r["n"] == n and r["scheme"] == scheme and r["gap"] is not None
                ]
                tot = sum(1 for r in rows if r["n"] == n and r["scheme"] == scheme)
                if g:
                    print(f"| {n} | {scheme} | {len(g)}/{tot} | {100 * np.mean(g):.3f} % | {100 * np.max(g):.3f} % |")
    if "large" in out:
        print(
            "\n| n | conflicts | pairs | budget | engine | objective | first feasible | collisions | iterations "
            "| peak RSS |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|")
        for r in out["large"]:
            obj = "—" if r.get("objective") is None else f"{r['objective']:.1f}"
            ff = r.get("first_feasible_s")
            print(
                f"| {r['n']} | {r['conflicts']} | {r.get('pairs', '')} | {r['budget_s']:g} s | {r['engine']} "
                f"| {obj} | {'—' if ff is None else f'{ff:.2f} s'} | {r.get('collisions')} "
                f"| {r.get('iterations', '')} | {r['peak_rss_mb']:.0f} MB |"
            )
    if "solomon" in out:
        print("\n| instance | best known (unrounded) | heuristic | gap | time to ≤ 2 % |\n|---|---|---|---|---|")
        for r in out["solomon"]:
            t = r["time_to_2pct_s"]
            print(
                f"| {r['instance']} | {r['best_known']:.2f} | {r['heuristic']:.2f} | {100 * r['gap']:.2f} % | "
                f"{'—' if t is None else f'{t:.2f} s'} |"
            )


if __name__ == "__main__":
    sys.exit(main())
