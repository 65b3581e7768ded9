"""Stopping: does every engine honour ``--time-limit`` and Ctrl-C?

For each engine on a seeded scenario-A instance (n = 300, K = 3, horizon 5000 s; ``brute`` at
n = 7, K = 2, default windows), MP-CA, ``threads=1``:

* **time limit** — ``solve(..., time_limit=L)`` in a fresh process for each L of
  ``--limits``: the wall time of the call, the engine's reported build time (model build, numba loading),
  and the overrun ratio ``(wall − build) / L`` (goal ≤ 1.10);
* **Ctrl-C** — ``python -m beamroute solve FILE --solver E --time-limit 600 --json OUT`` in a
  subprocess, SIGINT after ``--sigint-after`` seconds, the seconds from the signal to the
  process's exit (goal ≤ 2 s), its exit code, and whether the solution file was written and
  the status printed.

The baseline is the limit itself. Usage (pin it: other work shares the
machine)::

    taskset -c 1 python benchmarks/stopping.py --limits 5,15 --sigint-after 20
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from beamroute import generate, solve
from beamroute.formats import write_instance

ENGINES = ("milp", "cpsat", "heuristic", "brute")


def _instance(engine: str, n: int, seed: int):
    if engine == "brute":
        return generate("A", 7, 2, seed=seed)
    return generate("A", n, 3, seed=seed, window_s=(0.0, 5000.0), depot_window_s=(0.0, 5000.0))


_CHILD = """
import json, sys, time
from beamroute import solve
from beamroute.formats import read_instance
from beamroute.solvers.registry import engine
inst = read_instance(sys.argv[1])
t_import = time.perf_counter()
engine(sys.argv[2]).load()  # the engine's solver library (HiGHS, OR-Tools, numba): process start-up, not solve time
t0 = time.perf_counter()
r = solve(inst, "ca", sys.argv[2], time_limit=float(sys.argv[3]), seed=int(sys.argv[4]), threads=1)
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "import": t0 - t_import, "build": r.build_time, "status": str(r.status),
                  "termination": str(r.termination), "objective": r.objective}))
"""


def _time_limit_row(engine: str, inst, limit: float, seed: int, workdir: Path) -> dict:
    """One ``solve`` with ``time_limit=limit`` in a fresh process (a solver thread a previous
    run left behind must not share the core with this one); its wall time is measured there,
    around the ``solve`` call only."""
    f = workdir / f"{engine}-limit.json"
    write_instance(f, inst)
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(f), engine, str(limit), str(seed)],
        capture_output=True,
        text=True,
        timeout=10 * limit + 120,
        check=True,
    )
    row = json.loads(out.stdout.strip().splitlines()[-1])
    return {"engine": engine, "n": inst.n, "limit": limit, **row, "ratio": (row["wall"] - row["build"]) / limit}


def _sigint_default() -> None:
    """In the child: SIGINT at its default, so Python installs its KeyboardInterrupt handler
    (a benchmark started as a background job inherits SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _sigint_row(engine: str, inst, after: float, seed: int, workdir: Path) -> dict:
    f, out = workdir / f"{engine}.json", workdir / f"{engine}-sol.json"
    write_instance(f, inst)
    out.unlink(missing_ok=True)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "beamroute",
            "solve",
            str(f),
            "--solver",
            engine,
            "--seed",
            str(seed),
            "--time-limit",
            "600",
            "--json",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_sigint_default,
    )
    time.sleep(after)
    early = proc.poll() is not None
    t_sig = time.perf_counter()
    if not early:
        proc.send_signal(signal.SIGINT)
    try:
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            stdout, stderr = proc.communicate()
    latency = time.perf_counter() - t_sig
    first = stdout.splitlines()[0] if stdout.splitlines() else ""
    return {
        "engine": engine,
        "n": inst.n,
        "after": after,
        "latency": None if early else latency,
        "exit": proc.returncode,
        "written": out.exists(),
        "printed": first.startswith("status"),
        "status": json.loads(out.read_text())["status"] if out.exists() else None,
        "traceback": "Traceback" in stderr,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", default=",".join(ENGINES))
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--limits", default="5,15", help="comma-separated time limits, seconds (empty: none)")
    ap.add_argument(
        "--sigint-after",
        type=float,
        default=20.0,
        help="seconds from the start of the process to the SIGINT (brute: an eighth of it)",
    )
    ap.add_argument("--json", action="store_true", help="print the rows as JSON too")
    args = ap.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    limits = [float(x) for x in args.limits.split(",") if x]
    print(
        f"# python {platform.python_version()}, nproc {os.cpu_count()}, load {os.getloadavg()}, "
        f"affinity {sorted(os.sched_getaffinity(0))}",
        flush=True,
    )
    solve(generate("A", 5, 2, seed=0), "ca", "heuristic", params={"iterations": 5})  # numba: fill its disk cache
    rows_t, rows_c = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for engine in engines:
            inst = _instance(engine, args.n, args.seed)
            for limit in limits:
                row = _time_limit_row(engine, inst, limit, args.seed, Path(tmp))
                rows_t.append(row)
                print(
                    f"{engine:9s} n={row['n']:3d} limit {limit:5.1f} s: import {row['import']:4.2f} s, wall "
                    f"{row['wall']:6.2f} s, build "
                    f"{row['build']:5.2f} s, ratio {row['ratio']:.3f}, {row['status']} / {row['termination']}",
                    flush=True,
                )
            after = args.sigint_after / 8 if engine == "brute" else args.sigint_after  # brute ends in ~3 s
            row = _sigint_row(engine, inst, after, args.seed, Path(tmp))
            rows_c.append(row)
            lat = "solved first" if row["latency"] is None else f"{row['latency']:.2f} s"
            print(
                f"{engine:9s} n={row['n']:3d} SIGINT after {after:g} s: exit after {lat}, code "
                f"{row['exit']}, file {row['written']} ({row['status']}), printed {row['printed']}",
                flush=True,
            )
    print("\n| engine | n | limit s | wall s | build s | (wall − build) / limit | status |")
    print("|---|---:|---:|---:|---:|---:|---|")
    for r in rows_t:
        print(
            f"| {r['engine']} | {r['n']} | {r['limit']:g} | {r['wall']:.2f} | {r['build']:.2f} | {r['ratio']:.3f} "
            f"| {r['status']} |"
        )
    print("\n| engine | n | SIGINT after s | exit after s | exit code | solution file | printed |")
    print("|---|---:|---:|---:|---:|---|---|")
    for r in rows_c:
        lat = "—" if r["latency"] is None else f"{r['latency']:.2f}"
        print(
            f"| {r['engine']} | {r['n']} | {r['after']:g} | {lat} | {r['exit']} | {r['status'] or 'none'} "
            f"| {r['printed']} |"
        )
    if args.json:
        print(json.dumps({"time_limit": rows_t, "sigint": rows_c}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
