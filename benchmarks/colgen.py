"""The column-generation lower bound at n = 100: how close it gets to a plan within its budget.

For each instance: the heuristic (MP-CA, ``--heuristic-s`` seconds, seed 0) for a plan, the
assignment bound (:func:`~beamroute.solvers.bounds.quick_lower_bound`), then
:func:`~beamroute.solvers.colgen.colgen_travel_bound` with ``--budget`` seconds started from the
plan's routes. Printed: both bounds, the gap of each to the plan ``(plan − bound) / plan``, the
Solomon files' best-known cost and the gap of the bound to it (that part of the gap is the
bound's own), the seconds, the master rounds and whether the LP converged. The baseline is the
assignment bound of the same instance. Usage (one at a time, ~1.5 min an instance)::

    python benchmarks/colgen.py --instances A100s0,C201,C205 --budget 60
    python benchmarks/colgen.py --instances ../shared/benchmarks/vrptw/R202.txt --budget 60
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from beamroute import generate, solve
from beamroute.formats.vrplib import read_solomon, read_vrplib_solution
from beamroute.instance import Instance
from beamroute.solvers.bounds import quick_lower_bound
from beamroute.solvers.colgen import colgen_travel_bound
from vrptw import bks_row, fleet_size  # the sibling benchmark (this folder is on sys.path when run as a script)

SOLOMON = Path("/work/shared/benchmarks/solomon")
#: Solomon C2's best vehicle counts (the best-known solutions' routes)
C2_ROBOTS = 3


def load(name: str) -> tuple[Instance, float | None]:
    """``A100s0`` (scenario A, n = 100, K = 3, seed 0), a Solomon C2 file's name (K = 3, with
    its best-known cost) or the path of a Solomon-format file (K and the best-known cost from
    its ``.sol`` or ``bks.csv``'s ``hier_bks_vehicles`` / ``hier_bks_distance``, as
    ``vrptw.py``)."""
    if name.startswith("A") and "/" not in name:
        n, seed = name[1:].split("s")
        return generate("A", int(n), 3, seed=int(seed)), None
    if "/" not in name:
        inst = read_solomon(SOLOMON / f"{name}.txt", C2_ROBOTS)
        return inst, read_vrplib_solution(SOLOMON / f"{name}.sol")["cost"]
    path = Path(name)
    inst = read_solomon(path, fleet_size(path, None))
    sol = path.with_suffix(".sol")
    if sol.exists():
        return inst, read_vrplib_solution(sol)["cost"]
    row = bks_row(path)
    return inst, float(row["hier_bks_distance"]) if row and row.get("hier_bks_distance") else None


def run(name: str, budget: float, heuristic_s: float) -> dict:
    """One instance's row (module docstring)."""
    inst, best_known = load(name)
    h = solve(inst, "ca", "heuristic", time_limit=heuristic_s, seed=0)
    quick = quick_lower_bound(inst)
    t0 = time.perf_counter()
    lb, stats = colgen_travel_bound(inst, budget, routes=h.plan.routes if h.plan else ())
    seconds = time.perf_counter() - t0
    plan = h.objective
    row = {
        "instance": name,
        "n": inst.n,
        "K": inst.robots,
        "plan": plan,
        "best_known": best_known,
        "assignment": quick.bound if quick else None,
        "colgen": lb.bound if lb else None,
        "seconds": seconds,
        "rounds": stats.rounds,
        "columns": stats.columns,
        "converged": stats.converged,
    }
    for key in ("assignment", "colgen"):
        if row[key] is not None and plan:
            row[f"gap_{key}"] = (plan - row[key]) / plan
    if lb is not None and best_known:
        row["gap_colgen_best_known"] = (best_known - lb.bound) / best_known
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", default="A100s0,C201,C205")
    ap.add_argument("--budget", type=float, default=60.0, help="seconds of column generation")
    ap.add_argument("--heuristic-s", type=float, default=20.0, help="seconds of the heuristic for the plan")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    rows = []
    for name in args.instances.split(","):
        row = run(name, args.budget, args.heuristic_s)
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
