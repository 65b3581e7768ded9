"""The golden corpus: plans, objectives and bounds of every engine at fixed seeds / iterations.

``python tests/golden/record.py`` writes ``tests/golden/corpus.json`` (run it only when a change
of behaviour is intended, and say so in the commit); ``tests/test_golden.py`` re-solves every
case and asserts the same routes, start times, objective, bound and status, bit for bit.

Each case is an instance (stored in the corpus as its SPEC §8 dict, so the corpus does not
depend on the generators staying the same) and a list of runs: engine, scheme, objective and
the engine's knobs. Engines run deterministically: one thread, fixed seeds, the heuristic with
an iteration limit and no time limit, the exact engines without a time limit on instances
they prove in well under a second or two.

The corpus in the repository was recorded at commit 9d5fe19, before the architecture change,
by this script's version of that commit (the old API); this version records through the new
API (``tests/test_golden.py``'s ``run_case``), for a deliberate re-recording.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # test_golden, conftest
CORPUS = HERE / "corpus.json"


def _instances() -> list[tuple[str, Any]]:
    from beamroute import generate

    out: list[tuple[str, Any]] = []
    for scen, n, k, seed, conf, wait in [
        ("A", 5, 2, 0, "beam_pairs", False),
        ("A", 6, 3, 1, "beam_pairs", False),
        ("B", 6, 2, 2, "main_lobe", False),
        ("A", 7, 3, 3, "sinr", False),
        ("B", 7, 2, 4, "beam_pairs", True),
        ("A", 7, 2, 5, "main_lobe", True),
        ("A", 8, 3, 6, "beam_pairs", False),
        ("B", 8, 3, 7, "sinr", False),
        ("A", 10, 3, 8, "beam_pairs", False),
        ("B", 10, 3, 9, "main_lobe", True),
        ("A", 12, 3, 1, "beam_pairs", False),
        ("B", 12, 4, 10, "sinr", False),
        ("A", 14, 3, 11, "main_lobe", False),
        ("B", 14, 3, 12, "beam_pairs", True),
        ("A", 16, 3, 7, "beam_pairs", False),
        ("B", 16, 4, 13, "sinr", True),
        ("A", 20, 4, 14, "beam_pairs", False),
        ("B", 20, 5, 15, "sinr", False),
        ("A", 25, 4, 16, "main_lobe", False),
        ("B", 30, 5, 17, "sinr", False),
        ("B", 50, 6, 18, "beam_pairs", False),
        ("B", 60, 8, 19, "sinr", True),
    ]:
        out.append(
            (
                f"{scen}-n{n}-k{k}-s{seed}-{conf}{'-wait' if wait else ''}",
                generate(scen, n, k, seed=seed, conflicts=conf, allow_wait=wait),
            )
        )
    # binding windows
    rng = np.random.default_rng(42)
    for n, k, seed, wait in [(6, 2, 20, False), (8, 3, 21, True), (10, 3, 22, False), (12, 4, 23, True)]:
        inst = generate("A", n, k, seed=seed, allow_wait=wait)
        lo = rng.uniform(0, 40, n)
        out.append(
            (
                f"tw-A-n{n}-k{k}-s{seed}{'-wait' if wait else ''}",
                inst.replace(windows=np.stack([lo, lo + rng.uniform(20, 80, n)], 1)),
            )
        )
    # a tight depot window (the horizon binds)
    inst = generate("B", 12, 2, seed=24)
    out.append(("horizon-B-n12-k2-s24", inst.replace(depot_window=[0.0, 230.0])))
    # explicit pairs, no network
    inst = generate("A", 9, 3, seed=25)
    pairs = [[1, 2], [2, 5], [3, 7], [4, 8], [6, 9], [1, 9]]
    out.append(("pairs-A-n9-k3-s25", inst.replace(conflict_spec={}, conflicts=np.array(pairs))))
    # an infeasible window (the precheck names it)
    inst = generate("A", 6, 2, seed=26)
    w = inst.windows.copy()
    w[2] = [0.0, 0.5]
    out.append(("infeasible-A-n6-k2-s26", inst.replace(windows=w)))
    return out


def _runs(name: str, n: int) -> list[dict]:
    """The engine runs of one case."""
    runs: list[dict] = []
    objectives = ["travel_time", "makespan", "weighted"]
    for scheme in ("ca", "cua"):
        if n <= 7:
            runs.append(dict(engine="brute", scheme=scheme, objective="travel_time"))
        if n <= 10:
            runs.append(dict(engine="milp", scheme=scheme, objective="travel_time"))
        if n <= 6:
            runs.append(dict(engine="milp", scheme=scheme, objective="makespan"))
        if n <= 16:
            runs.append(dict(engine="cpsat", scheme=scheme, objective="travel_time"))
        if n <= 8:
            runs.append(dict(engine="cpsat", scheme=scheme, objective="weighted", weights=[1.0, 0.5]))
        runs.append(dict(engine="heuristic", scheme=scheme, objective="travel_time", iterations=300, seed=3))
        runs.append(
            dict(
                engine="heuristic",
                scheme=scheme,
                objective=objectives[len(name) % 3],
                weights=[1.0, 0.25],
                iterations=150,
                seed=1,
            )
        )
    if n <= 12:
        runs.append(dict(engine="cpsat", scheme="ca", objective="travel_time", max_route_duration=200.0))
    runs.append(
        dict(engine="heuristic", scheme="ca", objective="travel_time", iterations=100, seed=0, max_route_duration=250.0)
    )
    return runs


def run_case(inst: Any, run: dict) -> dict:
    """Solve one run (through :func:`test_golden.run_case`, the API the test checks) and reduce
    the result to comparable data; a refused request is ``{"error": ...}``."""
    from beamroute.solvers import SolveError
    from test_golden import run_case as solve_run

    try:
        return solve_run(inst, run)
    except SolveError:
        return {"error": "ValueError"}


def bounds_case(inst: Any) -> dict:
    from beamroute.solvers.bounds import quick_lower_bound

    out = {f"quick_{o}": quick_lower_bound(inst, o).bound for o in ("travel_time", "makespan")}
    if inst.n <= 20:
        from beamroute.solvers.cpsat.relaxation import lower_bound

        lb = lower_bound(inst, "ca", time_limit=None, seed=0, threads=1)
        out["cpsat_lb"] = [lb.bound, lb.proven, lb.routes]
    return out


def instance_dict(inst: Any) -> dict:
    from beamroute.formats import instance_to_dict

    return instance_to_dict(inst)


def record() -> dict:
    from test_golden import _clean as clean

    corpus: dict[str, Any] = {}
    for name, inst in _instances():
        t0 = time.perf_counter()
        case = {"instance": instance_dict(inst), "runs": []}
        for run in _runs(name, inst.n):
            t1 = time.perf_counter()
            case["runs"].append({"run": run, "expect": clean(run_case(inst, run))})
            if time.perf_counter() - t1 > 3:
                print(f"  slow: {run} {time.perf_counter() - t1:.1f} s", file=sys.stderr, flush=True)
        case["bounds"] = clean(bounds_case(inst))
        corpus[name] = case
        print(name, len(case["runs"]), "runs", f"{time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    return corpus


if __name__ == "__main__":
    data = record()
    CORPUS.write_text(json.dumps(data, indent=None, separators=(",", ":")) + "\n")
    print(f"wrote {CORPUS} ({len(data)} cases, {sum(len(c['runs']) for c in data.values())} runs)")
