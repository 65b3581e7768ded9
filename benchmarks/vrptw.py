"""beamroute's heuristic beside PyVRP on Solomon-format VRPTW files, at the same time limit.

Both solve the same capacity-free problem: each file read by
:func:`beamroute.formats.read_solomon` (demand and capacity ignored, travel time = the exact,
unrounded Euclidean distance, waiting allowed), K vehicles, MP-CUA (no conflicts). PyVRP gets
that instance's own numbers: its integer distances are the exact ones × :data:`SCALE`, rounded,
its durations rounded *up* (a plan PyVRP finds on time is on time at the exact distances too),
and its plan is then timed and checked by beamroute (``Plan.from_routes`` + ``validate``) and
priced at the exact distances. Only the objective differs: both minimise the total distance.

K is ``--robots``, else the number of routes of the file's ``.sol`` next to it (C2), else
``hier_bks_vehicles`` of ``bks.csv`` in its folder. beamroute uses every robot (paper p1);
PyVRP may use fewer (its plan is then one of a relaxation; the table says so).

Per file: both objectives, the ratio beamroute / PyVRP, beamroute's lower bound and its gap;
then the geometric mean and the worst ratio. Each solver runs once per file, one after the
other (``--time-limit`` s each, ``--seed``, one thread); beamroute's kernels are loaded first,
outside the clock. PyVRP is not a beamroute dependency: ``uv pip install pyvrp``.

    python benchmarks/vrptw.py /work/shared/benchmarks/solomon/C20[1-3].txt --time-limit 10
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from beamroute.formats import read_solomon, read_vrplib_solution
from beamroute.instance import Instance
from beamroute.plan import Plan
from beamroute.solvers import ENGINES, solve
from beamroute.solvers.api import bound_source
from beamroute.verify.plan_checks import validate

#: PyVRP's integer units per distance unit
SCALE = 10_000


def bks_row(path: Path) -> dict[str, str] | None:
    """``path``'s row of ``bks.csv`` in its folder (``None``: no table or no row)."""
    table = path.parent / "bks.csv"
    if not table.exists():
        return None
    with open(table, newline="") as fh:
        return next((row for row in csv.DictReader(fh) if row["file"] == path.name), None)


def fleet_size(path: Path, robots: int | None) -> int:
    """K for ``path``: ``robots``, else the routes of ``path``'s ``.sol``, else ``bks.csv``'s
    ``hier_bks_vehicles`` for it (``SystemExit`` naming the file when none says)."""
    if robots is not None:
        return robots
    sol = path.with_suffix(".sol")
    if sol.exists():
        return len(read_vrplib_solution(sol)["routes"])
    row = bks_row(path)
    if row is not None and row.get("hier_bks_vehicles"):
        return int(row["hier_bks_vehicles"])
    raise SystemExit(f"vrptw.py: {path}: no .sol and no bks.csv row gives its vehicle count; give --robots K")


def pyvrp_routes(inst: Instance, time_limit: float, seed: int) -> list[list[int]]:
    """PyVRP (HGS) on ``inst`` for ``time_limit`` s: its routes as visit-node lists (1-based)."""
    from pyvrp import Model
    from pyvrp.stop import MaxRuntime

    n = inst.n
    T = inst.travel[: n + 1, : n + 1]  # node n + 1 is the depot again: the same row as 0
    dist = np.rint(T * SCALE).astype(np.int64)
    dur = np.ceil(T * SCALE - 1e-9).astype(np.int64)
    e0, l0 = (int(round(v * SCALE)) for v in inst.depot_window)
    m = Model()
    locs = [m.add_location(float(inst.depot_xy[0]), float(inst.depot_xy[1]))]
    locs += [m.add_location(float(x), float(y)) for x, y in inst.xy]
    m.add_depot(locs[0], tw_early=e0, tw_late=l0)
    for i in range(n):
        lo, hi = inst.windows[i]
        m.add_client(
            locs[i + 1],
            service_duration=int(math.ceil(inst.service[i] * SCALE)),
            tw_early=int(math.ceil(lo * SCALE)),
            tw_late=int(math.floor(hi * SCALE)),
        )
    m.add_vehicle_type(num_available=inst.robots, tw_early=e0, tw_late=l0)
    for a in range(n + 1):
        for b in range(n + 1):
            if a != b:
                m.add_edge(locs[a], locs[b], distance=int(dist[a, b]), duration=int(dur[a, b]))
    res = m.solve(MaxRuntime(time_limit), seed=seed, display=False)
    if not res.is_feasible():
        return []
    return [[act.idx + 1 for act in route if act.is_client()] for route in res.best.routes()]


def priced(inst: Instance, routes: list[list[int]]) -> float | None:
    """The exact total distance of ``routes`` once beamroute has timed and checked them
    (``None``: no routes, or a violation); fewer routes than robots are checked as a fleet of
    that many."""
    if not routes:
        return None
    fleet = inst if len(routes) == inst.robots else inst.replace(robots=len(routes))
    plan = Plan.from_routes(fleet, routes)
    bad = validate(fleet, plan, "cua")
    if bad:
        print(f"vrptw.py: PyVRP's plan fails beamroute's check: {bad[0].message}", file=sys.stderr)
        return None
    return plan.travel_time(fleet)


def run_file(path: Path, robots: int | None, time_limit: float, seed: int, solver: str = "heuristic") -> dict:
    """One file: beamroute (``solver``: ``heuristic``, or ``auto``, which gives a quarter of the
    time to the column-generation bound), then PyVRP, each ``time_limit`` s."""
    K = fleet_size(path, robots)
    inst = read_solomon(path, K, allow_wait=True)
    t0 = time.perf_counter()
    res = solve(inst, "cua", solver, time_limit=time_limit, seed=seed)
    t_br = time.perf_counter() - t0
    if res.plan is not None:
        assert not validate(inst, res.plan, "cua")
    t0 = time.perf_counter()
    routes = pyvrp_routes(inst, time_limit, seed)
    t_py = time.perf_counter() - t0
    ours, theirs = res.objective, priced(inst, routes)
    return {
        "file": path.name,
        "n": inst.n,
        "K": K,
        "beamroute": ours,
        "bound": res.bound,
        "bound_gap": res.gap,
        "bound_source": bound_source(res),
        "pyvrp": theirs,
        "pyvrp_routes": len(routes),
        "ratio": None if ours is None or theirs is None else ours / theirs,
        "beamroute_s": round(t_br, 2),
        "pyvrp_s": round(t_py, 2),
    }


def _fmt(v: float | None, spec: str) -> str:
    return "—" if v is None else format(v, spec)


def report(rows: list[dict]) -> str:
    """The Markdown table and the summary lines."""
    out = [
        "| file | n | K | beamroute | PyVRP (routes) | ratio | beamroute bound (source) | bound gap |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        gap = None if r["bound_gap"] is None else 100 * r["bound_gap"]
        out.append(
            f"| {r['file']} | {r['n']} | {r['K']} | {_fmt(r['beamroute'], '.2f')} | "
            f"{_fmt(r['pyvrp'], '.2f')} ({r['pyvrp_routes']}) | {_fmt(r['ratio'], '.4f')} | "
            f"{_fmt(r['bound'], '.2f')} ({r.get('bound_source') or '—'}) | {_fmt(gap, '.2f')} % |"
        )
    ratios = [r["ratio"] for r in rows if r["ratio"] is not None]
    if ratios:
        worst = max(rows, key=lambda r: -math.inf if r["ratio"] is None else r["ratio"])
        out.append(
            f"\ngeometric mean ratio {math.exp(sum(map(math.log, ratios)) / len(ratios)):.4f} over "
            f"{len(ratios)} file(s); worst {worst['ratio']:.4f} ({worst['file']})"
        )
    gaps = [r["bound_gap"] for r in rows if r["bound_gap"] is not None]
    if gaps:
        out.append(f"mean bound gap {100 * sum(gaps) / len(gaps):.2f} % over {len(gaps)} file(s) with a plan")
    missing = [r["file"] for r in rows if r["ratio"] is None]
    if missing:
        out.append(f"no ratio (a solver found no plan): {', '.join(missing)}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", type=Path, help="Solomon-format .txt files")
    ap.add_argument("--robots", "-k", type=int, default=None, help="K for every file (default: from .sol / bks.csv)")
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds per solver per file")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--solver",
        choices=("heuristic", "auto"),
        default="heuristic",
        help="beamroute's engine (auto: a quarter of the time to the column-generation bound)",
    )
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = ap.parse_args(argv)
    try:
        import pyvrp
    except ImportError:
        print(
            "vrptw.py: PyVRP is not installed (it is not a beamroute dependency): uv pip install pyvrp", file=sys.stderr
        )
        return 2
    from importlib.metadata import version

    ENGINES["heuristic"].prepare()  # the kernels load outside the clock
    print(
        f"# beamroute {args.solver} vs PyVRP {version('pyvrp')} ({pyvrp.__name__}), {args.time_limit:g} s each, "
        f"seed {args.seed}, {platform.machine()} Python {platform.python_version()}",
        flush=True,
    )
    rows = []
    for path in args.files:
        rows.append(run_file(path, args.robots, args.time_limit, args.seed, args.solver))
        print(json.dumps(rows[-1]), flush=True)
    print(report(rows))
    if args.json is not None:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
