"""Start-up costs of a ``beamroute`` process: what a user waits for before and around the work.

Each figure is a fresh process, timed from outside (wall clock), ``--repeat`` times, reported
as p50 / p95, beside the baseline of the same process that only starts Python and imports
numpy (``python -c "import numpy"``), measured in the same run:

* ``beamroute --help`` and ``--version`` (the CLI loads no numpy, engine or plotting library);
* a one-event ``beamroute replan`` at n = ``--n``, K = ``--k`` (scenario B, 7 cells, the
  heuristic with ``--replan-time`` s), against the ``runtime_s`` it writes (the re-plan alone);
* ``--cold`` times ``beamroute warmup`` with an empty ``NUMBA_CACHE_DIR`` (the first run of a
  checkout or an install: the heuristic's kernels compile), then once more with that cache
  (they load).

    taskset -c 0,1 python benchmarks/startup.py --repeat 10 --cold
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from beamroute import generate, hex_grid, solve
from beamroute.formats import write_solution

BEAMROUTE = [sys.executable, "-m", "beamroute"]


def _wall(cmd: list[str], env: dict[str, str] | None = None) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t


def _row(label: str, walls: list[float], base: float) -> None:
    p50, p95 = float(np.median(walls)), float(np.percentile(walls, 95))
    print(f"| {label} | {p50:.3f} | {p95:.3f} | {p50 / base:.1f}× |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--k", type=int, default=10)
    ap.add_argument("--replan-time", type=float, default=0.3)
    ap.add_argument("--plan-time", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cold", action="store_true", help="also time a cold kernel compile (an empty numba cache)")
    args = ap.parse_args()
    base = [_wall([sys.executable, "-c", "import numpy"]) for _ in range(args.repeat)]
    b50 = float(np.median(base))
    print(f"baseline `python -c 'import numpy'`: p50 {b50:.3f} s\n")
    print("| process | wall p50 s | p95 s | vs baseline |\n|---|---|---|---|")
    _row("`beamroute --help`", [_wall([*BEAMROUTE, "--help"]) for _ in range(args.repeat)], b50)
    _row("`beamroute --version`", [_wall([*BEAMROUTE, "--version"]) for _ in range(args.repeat)], b50)
    inst = generate(
        "B", args.n, args.k, seed=args.seed, network=hex_grid(1), window_s=(0, 3600), depot_window_s=(0, 3600)
    )
    res = solve(inst, "ca", "heuristic", time_limit=args.plan_time, seed=args.seed)
    assert res.plan is not None, res.message
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        plan = Path(tmp) / "plan.json"
        write_solution(plan, inst, res)
        walls, runtimes = [], []
        for i in range(args.repeat):
            ev = Path(tmp) / f"ev{i}.json"
            ev.write_text(
                json.dumps(
                    {
                        "format": "beamroute.events/1",
                        "events": [
                            {
                                "at_s": float(rng.uniform(0.05, 0.6) * res.plan.makespan()),
                                "type": "delay",
                                "robot": int(rng.integers(1, args.k + 1)),
                                "delay_s": 20.0,
                            }
                        ],
                    }
                )
            )
            out = Path(tmp) / f"new{i}.json"
            walls.append(
                _wall(
                    [
                        *BEAMROUTE,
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
                    ]
                )
            )
            runtimes.append(json.loads(out.read_text())["runtime_s"])
        _row(f"`beamroute replan` (one delay, n = {args.n}, K = {args.k}, {args.replan_time:g} s)", walls, b50)
        print(
            f"\nreplan runtime_s (the re-plan alone): p50 {np.median(runtimes):.3f} s; the process's rest "
            f"p50 {np.median(walls) - np.median(runtimes):.3f} s"
        )
        if args.cold:
            env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
            cold = _wall([*BEAMROUTE, "warmup"], env)
            warm = _wall([*BEAMROUTE, "warmup"], env)
            print(f"\n`beamroute warmup`, empty kernel cache: {cold:.1f} s wall; with that cache: {warm:.2f} s")


if __name__ == "__main__":
    main()
