"""Benchmark: a warehouse shift with shared resources, pickup–delivery pairs and optional tasks.

The instance (seeded, ``--seed``): the warehouse lane graph of ``benchmarks/floors.py``
(``--aisles`` × ``--slots``, lanes both ways, speed limits), ``--tasks`` tasks on ``--robots``
robots at 2 m/s with waiting allowed, windows over ``--horizon`` seconds (each task a random
quarter of it), services of 20–60 s. On it:

* 2 **docks** of capacity 1: two vertices that ``--dock-tasks`` tasks each share;
* a **station group** of capacity 2: two vertices with ``--station-tasks`` tasks each, one resource;
* every other vertex that several tasks share: a station of capacity 1 (``generate --floor``'s rule);
* ``--pairs`` **pickup–delivery pairs** (a pickup window before its delivery's, ``max_ride_s``
  the horizon's quarter), ``--optional`` **optional tasks** (``penalty_s`` drawn in [60, 600] s).

* ``--chargers`` **chargers** (``--charge-rate-w``, capacity 1) at the vertices nearest the depot
  that hold no task, and every robot a **battery** of ``--battery-wh`` (full at the start, or
  ``--initial-wh``: a shift that starts part-charged; a 10 % reserve) spending ``--wh-per-m``
  per metre and ``--wh-per-service-s`` per second of service:
  small enough that every robot of the baseline plan must charge at least once (the benchmark
  prints how many robots charge, of those that serve a task: robots may idle on a floor).

It runs ``beamroute solve``'s default engine (``auto``: the heuristic beyond exact reach) with a
``--time-limit`` and reports the time to the first valid plan (from the progress events), the
final objective, the bound and its gap, the drops and the validator's verdict; then, in the
same process and with the same limit, the *baseline*: the same tasks with every rule removed
(every task mandatory, no resources or pairs), and the ratio of the two objectives (the rules'
price, dropped penalties included). Run one at a time on an idle machine::

    python benchmarks/shift_rules.py --time-limit 20
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from beamroute.battery import Battery, Charger  # noqa: E402
from beamroute.formats.floor_instance import floor_instance  # noqa: E402
from beamroute.instance import Instance  # noqa: E402
from beamroute.shift_rules import PickupDelivery, Resource  # noqa: E402
from beamroute.solvers import solve  # noqa: E402
from beamroute.solvers.options import ProgressEvent  # noqa: E402
from beamroute.verify.plan_checks import validate  # noqa: E402
from floors import warehouse_floor  # noqa: E402


def shift_instance(args: argparse.Namespace) -> Instance:
    """The benchmark's instance (module docstring)."""
    rng = np.random.default_rng(args.seed)
    floor = warehouse_floor(args.aisles, args.slots)
    V = floor.n_vertices
    special = rng.choice(np.arange(1, V), size=4, replace=False)  # two docks, two stations of the group
    shared = [int(special[0])] * args.dock_tasks + [int(special[1])] * args.dock_tasks
    shared += [int(special[2])] * args.station_tasks + [int(special[3])] * args.station_tasks
    rest = args.tasks - len(shared)
    others = rng.choice(np.setdiff1d(np.arange(1, V), special), size=rest, replace=True)
    verts = np.r_[np.array(shared, dtype=np.int64), others]
    names = [floor.names[v] for v in verts]
    base = floor_instance(
        floor,
        args.robots,
        tasks=names,
        speed_mps=2.0,
        allow_wait=True,
        window_s=(0.0, args.horizon),
        depot_window_s=(0.0, args.horizon),
        station_capacity=1,
        balance=args.balance,
    )
    n, H = base.n, args.horizon
    opens = rng.uniform(0.0, 0.75 * H, size=n)
    windows = np.column_stack([opens, opens + 0.25 * H])
    service = rng.uniform(20.0, 60.0, size=n)
    d = args.dock_tasks
    s = args.station_tasks
    docks = (tuple(range(1, d + 1)), tuple(range(d + 1, 2 * d + 1)))
    group = tuple(range(2 * d + 1, 2 * d + 2 * s + 1))
    special_nodes = set(range(1, 2 * d + 2 * s + 1))
    resources = (
        Resource("dock 1", 1, docks[0]),
        Resource("dock 2", 1, docks[1]),
        Resource("station group", 2, group),
        *(r for r in base.resources if not set(r.nodes) & special_nodes),  # other shared vertices
    )
    free = rng.permutation(np.arange(2 * d + 2 * s + 1, n + 1))  # tasks in no dock or group
    pairs = []
    for q in range(args.pairs):
        p, dl = int(free[2 * q]), int(free[2 * q + 1])
        windows[dl - 1] = [windows[p - 1, 0] + 60.0, min(windows[p - 1, 1] + 0.25 * H, H)]
        pairs.append(PickupDelivery(p, dl, 0.25 * H))
    penalty = np.full(n, np.inf)
    optional = free[2 * args.pairs : 2 * args.pairs + args.optional]
    penalty[optional - 1] = rng.uniform(60.0, 600.0, size=len(optional))
    g = floor
    used = set(int(v) for v in verts)
    depot = int(base.travel_model.depot_vertex)  # type: ignore[union-attr]
    dist = np.hypot(*(g.xy - g.xy[depot]).T)
    spots = [int(v) for v in np.argsort(dist, kind="stable") if int(v) not in used and int(v) != depot][: args.chargers]
    chargers = tuple(
        Charger(f"charger {g.names[v]}", (float(g.xy[v, 0]), float(g.xy[v, 1])), args.charge_rate_w, 1, vertex=v)
        for v in spots
    )
    initial = args.battery_wh if args.initial_wh is None else args.initial_wh
    battery = Battery(args.battery_wh, initial, 0.1 * args.battery_wh, args.wh_per_m, args.wh_per_service_s)
    return base.replace(
        batteries=(battery,) * args.robots if args.chargers else None,
        chargers=chargers,
        windows=windows,
        service=service,
        resources=resources,
        pickup_delivery=tuple(pairs),
        penalty=penalty,
        name=f"warehouse-shift-n{n}-k{args.robots}-s{args.seed}",
    )


def run(inst: Instance, args: argparse.Namespace, label: str) -> dict:
    """``solve`` (auto) with the time limit; the first valid plan's time from the progress."""
    first: list[float] = []

    def progress(ev: ProgressEvent) -> None:
        if ev.objective is not None and not first:
            first.append(ev.elapsed)

    t0 = time.perf_counter()
    own = dict(inst.objective or {"kind": "travel_time"})
    res = solve(
        inst,
        "ca",
        "auto",
        time_limit=args.time_limit,
        seed=args.seed,
        progress=progress,
        objective=own["kind"],
        **({"weights": tuple(own["weights"])} if "weights" in own else {}),
    )
    wall = time.perf_counter() - t0
    problems = ["no plan"] if res.plan is None else [str(v) for v in validate(inst, res.plan, "ca")]
    dropped = () if res.plan is None else res.plan.dropped(inst)
    charging = sum(1 for cs in res.plan.charges if cs) if res.plan is not None and res.plan.charges else 0
    working = 0 if res.plan is None else sum(1 for r in res.plan.routes if r)  # robots that serve a task
    row = {
        "instance": label,
        "solver": res.solver,
        "status": res.status.value,
        "first_plan_s": first[0] if first else None,
        "wall_s": wall,
        "objective_s": res.objective,
        "bound_s": res.bound,
        "gap": res.gap,
        "dropped": len(dropped),
        "robots_charging": charging,
        "robots_working": working,
        "charges": 0 if res.plan is None else sum(map(len, res.plan.charges)),
        "valid": not problems,
        "message": res.message,
    }
    obj = "—" if res.objective is None else f"{res.objective:.1f}"
    gap = "—" if res.gap is None else f"{100 * res.gap:.1f} %"
    fp = "—" if not first else f"{first[0]:.2f}"
    print(
        f"| {label} | {res.solver} | {res.status.value} | {fp} | {wall:.1f} | {obj} | {gap} | {len(dropped)} | "
        f"{row['charges']} ({charging} of {working} working robots) | {'yes' if not problems else problems[0]} |"
    )
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--aisles", type=int, default=20)
    ap.add_argument("--slots", type=int, default=20)
    ap.add_argument("--tasks", type=int, default=200)
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--dock-tasks", type=int, default=6)
    ap.add_argument("--station-tasks", type=int, default=5)
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--optional", type=int, default=20)
    ap.add_argument("--horizon", type=float, default=3600.0)
    ap.add_argument(
        "--balance",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the floor default objective: travel + K x makespan (--no-balance: travel time)",
    )
    ap.add_argument("--chargers", type=int, default=3)
    ap.add_argument("--charge-rate-w", type=float, default=500.0)
    ap.add_argument("--battery-wh", type=float, default=30.0)
    ap.add_argument("--initial-wh", type=float, default=None, help="energy at the start of the shift (default: full)")
    ap.add_argument("--wh-per-m", type=float, default=0.05)
    ap.add_argument("--wh-per-service-s", type=float, default=0.02)
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    load = os.getloadavg()
    print(f"python {platform.python_version()}, {os.cpu_count()} cpus, load {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    inst = shift_instance(args)
    print(inst.summary())
    print(
        "\n| instance | solver | status | first plan (s) | wall (s) | objective (s) | gap | dropped | charges | valid |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = [run(inst, args, "shift rules")]
    plain = inst.replace(resources=(), pickup_delivery=(), penalty=None, batteries=None)
    rows.append(run(plain, args, "baseline: no rules"))
    if rows[0]["objective_s"] and rows[1]["objective_s"]:
        print(f"\nratio shift rules / baseline: {rows[0]['objective_s'] / rows[1]['objective_s']:.4f}")
    print(f"load after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "rows": rows}, indent=1, default=float))


if __name__ == "__main__":
    main()
