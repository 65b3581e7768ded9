"""Exact engines: CP-SAT (``cpsat``) against the paper's MILP on HiGHS (``milp``).

For every size n and scheme, on seeded scenario-A instances (K robots, service 5 s), it
reports the median and largest wall time of ``solve(..., "cpsat")`` (model building,
solving and validation included), the share of seeds proven optimal within the time
limit, and — for n ≤ ``--milp-max-n``, where the MILP is run in the same process — the
MILP's median time, the median speed-up on the instances both engines prove, and how many
of those optima agree (relative 1e-6); for seeds not proven, the median remaining gap.

Usage::

    python benchmarks/exact.py --sizes 12,14,16,18,25,30,40,50 --seeds 10 --time-limit 60

Single thread (``threads=1``), seed = instance seed, so a rerun gives the same plans.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time

from beamroute import generate
from beamroute.solvers import Status, solve


def _run(inst, scheme, engine, time_limit, seed):
    t0 = time.perf_counter()
    r = solve(inst, scheme, engine, time_limit=time_limit, seed=seed, threads=1)
    return r, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="12,14,16,18,25,30,40,50", help="comma-separated n")
    ap.add_argument("--seeds", type=int, default=10, help="instances per size: seeds first-seed .. first-seed+N-1")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds per solve (cpsat)")
    ap.add_argument("--milp-time-limit", type=float, default=300.0, help="seconds per MILP solve")
    ap.add_argument("--schemes", default="ca,cua")
    ap.add_argument("--milp-max-n", type=int, default=18, help="run the MILP only up to this n")
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--scenario", default="A")
    ap.add_argument("--json", default=None, help="also write every run to this JSON file")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s]
    schemes = [s for s in args.schemes.split(",") if s]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))

    # warm up: imports and first-call costs stay out of the timings
    warm = generate(args.scenario, 6, min(args.robots, 6), seed=0)
    solve(warm, "ca", "cpsat")
    if any(n <= args.milp_max_n for n in sizes):
        solve(warm, "ca", "milp")

    print(
        f"# python {platform.python_version()}, {platform.machine()}, scenario {args.scenario}, "
        f"K={args.robots}, seeds {seeds[0]}..{seeds[-1]}, time limit {args.time_limit:g} s, threads 1"
    )
    rows, runs = [], []
    for n in sizes:
        for scheme in schemes:
            cp_t, cp_ok, mi_t, ratio, agree, both, gaps = [], 0, [], [], 0, 0, []
            for seed in seeds:
                inst = generate(args.scenario, n, args.robots, seed=seed)
                r, dt = _run(inst, scheme, "cpsat", args.time_limit, seed)
                proven = r.status is Status.OPTIMAL
                cp_ok += proven
                cp_t.append(dt)
                if not proven:
                    gaps.append(r.gap if r.gap is not None else float("inf"))
                run = {
                    "n": n,
                    "scheme": scheme,
                    "seed": seed,
                    "cpsat_status": str(r.status),
                    "cpsat_s": dt,
                    "cpsat_obj": r.objective,
                    "cpsat_bound": r.bound,
                    "cpsat_gap": r.gap,
                    "rounds": getattr(r.stats, "rounds", None),
                }  # CPSATStats; None after a precheck
                if n <= args.milp_max_n:
                    m, mt = _run(inst, scheme, "milp", args.milp_time_limit, seed)
                    run.update(milp_status=str(m.status), milp_s=mt, milp_obj=m.objective)
                    if m.status is Status.OPTIMAL:
                        mi_t.append(mt)
                    if proven and m.status is Status.OPTIMAL:
                        both += 1
                        ratio.append(mt / dt)
                        agree += abs(m.objective - r.objective) <= 1e-6 * max(1.0, abs(m.objective))
                runs.append(run)
                print(
                    f"  n={n:3d} {scheme:3s} seed={seed:3d} cpsat {str(r.status):9s} {dt:8.3f}s "
                    f"obj={r.objective if r.objective is not None else float('nan'):.6f}"
                    + (f" | milp {run['milp_status']:9s} {run['milp_s']:8.3f}s" if "milp_s" in run else ""),
                    file=sys.stderr,
                    flush=True,
                )
            rows.append(
                {
                    "n": n,
                    "scheme": scheme,
                    "seeds": len(seeds),
                    "proven": cp_ok / len(seeds),
                    "median": statistics.median(cp_t),
                    "max": max(cp_t),
                    "milp_median": statistics.median(mi_t) if mi_t else None,
                    "speedup": statistics.median(ratio) if ratio else None,
                    "agree": f"{agree}/{both}" if n <= args.milp_max_n else "—",
                    "open_gap": statistics.median(gaps) if gaps else None,
                }
            )
            _print_row(rows[-1], header=len(rows) == 1)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"args": vars(args), "rows": rows, "runs": runs}, fh, indent=1)
    return 0


def _fmt(v, spec):
    return "—" if v is None else format(v, spec)


def _print_row(row, header=False):
    if header:
        print(
            "|   n | scheme | seeds | proven | median s | max s | MILP median s | speed-up | optima agree "
            "| gap unproven |"
        )
        print(
            "|----:|:------:|------:|-------:|---------:|------:|--------------:|---------:|:------------:"
            "|-------------:|"
        )
    open_gap = "—" if row["open_gap"] is None else _fmt(100 * row["open_gap"], ".2f") + "%"
    print(
        f"| {row['n']:3d} | {row['scheme']:^6s} | {row['seeds']:5d} | {100 * row['proven']:5.0f}% "
        f"| {row['median']:8.3f} | {row['max']:5.2f} | {_fmt(row['milp_median'], '.2f'):>13s} "
        f"| {_fmt(row['speedup'], '7.0f') + '×' if row['speedup'] else '—':>8s} | {row['agree']:^12s} "
        f"| {open_gap:>12s} |",
        flush=True,
    )


if __name__ == "__main__":
    raise SystemExit(main())
