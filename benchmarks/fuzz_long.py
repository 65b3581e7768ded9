"""The long fuzz run: many random valid problems, every engine, the validator
on every plan, and every valid solution file corrupted field by field.

Instance ``i`` is drawn from ``numpy.random.default_rng([seed, i])`` by
``tests/fuzz_cases.py:draw_case`` (layouts ``three_cell`` / ``hex_grid`` / ``none``, conflict
models, waiting on or off, random windows, MP-CA or MP-CUA, the three objectives, route caps;
3–``--n-max`` nodes), so a run is reproducible instance by instance and can be resumed. Each
instance is solved by every engine (``brute`` where it applies, ``milp``, ``cpsat``,
``heuristic`` with few iterations); each result is checked (known status, ``optimal`` only with a
closed gap, the plan and its solution file valid); the solution file of one engine's plan
(rotating over the engines) is corrupted in every field and each corruption judged (bad input,
violation, or harmless and accepted — ``tests/fuzz_cases.py`` says which it must be).

One JSON line per instance goes to ``--out`` (flushed as it is written); a rerun with the same
``--out`` skips the instances already there and adds the rest, so an interrupted run resumes.
At the end (or with ``--summary`` alone) the counts per engine are printed: solves, valid
plans, invalid plans, errors (an exception or status ``error``), skipped requests, and the
corruptions checked / rejected / judged wrong.

Usage::

    taskset -c 1 python benchmarks/fuzz_long.py --instances 10000 --out fuzz_long.jsonl
    python benchmarks/fuzz_long.py --out fuzz_long.jsonl --summary

or on two cores, one shard each, counted together::

    taskset -c 0 python benchmarks/fuzz_long.py --shard 0/2 --out fuzz0.jsonl &
    taskset -c 1 python benchmarks/fuzz_long.py --shard 1/2 --out fuzz1.jsonl
    python benchmarks/fuzz_long.py --out fuzz0.jsonl --merge fuzz1.jsonl --summary

Run from the repository root (it imports ``tests/fuzz_cases.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from beamroute.solvers import Status, available_engines  # noqa: E402
from fuzz_cases import (  # noqa: E402  (tests/ is put on the path just above)
    corruption_mismatches,
    draw_case,
    plan_problems,
    run_engine,
    solution_doc,
)

ENGINES = ("brute", "milp", "cpsat", "heuristic")


def run_instance(index: int, seed: int, engines: list[str], n_max: int, time_limit: float) -> dict:
    """The JSON record of instance ``index``: each engine's outcome and the corruption counts."""
    case = draw_case(np.random.default_rng([seed, index]), n_max)
    rec: dict = {"index": index, "case": case.label(), "engines": {}}
    docs = []
    for engine in engines:
        t0 = time.perf_counter()
        try:
            result = run_engine(case, engine, time_limit)
        except Exception as exc:  # a crash is a finding, not the end of the run
            rec["engines"][engine] = {
                "outcome": "error",
                "detail": f"{type(exc).__name__}: {exc}"[:300],
                "trace": traceback.format_exc(limit=3)[-600:],
            }
            continue
        seconds = round(time.perf_counter() - t0, 3)
        if result is None:
            rec["engines"][engine] = {"outcome": "skipped"}
            continue
        problems = plan_problems(case, result)
        if result.status is Status.ERROR:
            outcome = "error"
        elif problems:
            outcome = "invalid"
        else:
            outcome = "valid" if result.plan is not None else "no_plan"
        rec["engines"][engine] = {
            "outcome": outcome,
            "status": result.status.value,
            "seconds": seconds,
            **({"detail": "; ".join(problems)[:300]} if problems else {}),
            **({"message": result.message[:200]} if outcome == "error" else {}),
        }
        if outcome == "valid":
            docs.append((engine, solution_doc(case, result)))
    if docs:
        engine, doc = docs[index % len(docs)]
        checked, rejected, bad = corruption_mismatches(doc, case.problem)
        rec["corruptions"] = {
            "engine": engine,
            "checked": checked,
            "rejected": rejected,
            "wrong": len(bad),
            **({"detail": bad[:5]} if bad else {}),
        }
    return rec


def read_records(path: Path) -> dict[int, dict]:
    """The records already in ``path`` by index (a torn last line from a killed run is skipped)."""
    out: dict[int, dict] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            out[int(rec["index"])] = rec
    return out


def summary(records: dict[int, dict]) -> dict:
    """Counts per engine (outcomes) and of the corruptions."""
    per: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    corr = defaultdict(int)
    for rec in records.values():
        for engine, e in rec["engines"].items():
            per[engine][e["outcome"]] += 1
            per[engine]["solves"] += e["outcome"] != "skipped"
        if "corruptions" in rec:
            c = rec["corruptions"]
            corr["plans"] += 1
            for key in ("checked", "rejected", "wrong"):
                corr[key] += c[key]
            per[c["engine"]]["corrupted_files"] += 1
    return {"instances": len(records), "engines": {k: dict(v) for k, v in per.items()}, "corruptions": dict(corr)}


def print_summary(s: dict) -> None:
    print(f"instances {s['instances']}")
    cols = ("solves", "valid", "no_plan", "invalid", "error", "skipped", "corrupted_files")
    print(f"{'engine':<10}" + "".join(f"{c:>16}" for c in cols))
    for engine, counts in sorted(s["engines"].items()):
        print(f"{engine:<10}" + "".join(f"{counts.get(c, 0):>16}" for c in cols))
    c = s["corruptions"]
    print(
        f"corruptions: {c.get('checked', 0)} checked on {c.get('plans', 0)} solution files, "
        f"{c.get('rejected', 0)} rejected, {c.get('checked', 0) - c.get('rejected', 0)} harmless accepted, "
        f"{c.get('wrong', 0)} judged wrong"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=10_000, help="instances 0 .. N-1")
    ap.add_argument("--seed", type=int, default=0, help="base seed (instance i uses [seed, i])")
    ap.add_argument("--out", type=Path, default=Path("fuzz_long.jsonl"), help="JSON-lines checkpoint / result file")
    ap.add_argument(
        "--shard",
        default="0/1",
        help="I/M: only instances with index %% M == I (one process per core, each with its own --out)",
    )
    ap.add_argument(
        "--merge",
        type=Path,
        action="append",
        default=[],
        help="with --summary: more JSON-lines files to count with --out (the other shards)",
    )
    ap.add_argument("--engines", default=",".join(ENGINES), help="comma-separated engines")
    ap.add_argument("--n-max", type=int, default=6, help="most visit nodes per instance (brute takes <= 7)")
    ap.add_argument("--time-limit", type=float, default=20.0, help="per solve, seconds")
    ap.add_argument("--every", type=int, default=50, help="print progress every N instances")
    ap.add_argument("--summary", action="store_true", help="only print the counts of --out")
    args = ap.parse_args(argv)
    done = read_records(args.out)
    if args.summary:
        for extra in args.merge:
            done.update(read_records(extra))
        print_summary(summary(done))
        return 0
    shard, shards = (int(v) for v in args.shard.split("/"))
    engines = [e for e in args.engines.split(",") if e in available_engines()]
    todo = [i for i in range(args.instances) if i not in done and i % shards == shard]
    print(
        f"fuzz_long: seed {args.seed}, engines {','.join(engines)}, {len(done)} done, {len(todo)} to go -> {args.out}",
        flush=True,
    )
    t0 = time.perf_counter()
    with args.out.open("a") as fh:
        for q, i in enumerate(todo, 1):
            rec = run_instance(i, args.seed, engines, args.n_max, args.time_limit)
            done[i] = rec
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            bad = [f"{e}:{v['outcome']}" for e, v in rec["engines"].items() if v["outcome"] in ("invalid", "error")]
            if bad or rec.get("corruptions", {}).get("wrong"):
                print(
                    f"  instance {i} ({rec['case']}): {' '.join(bad)} {rec.get('corruptions', {}).get('detail', '')}",
                    flush=True,
                )
            if q % args.every == 0 or q == len(todo):
                rate = q / (time.perf_counter() - t0)
                print(
                    f"{len(done)} done (this shard: {q}/{len(todo)}), {rate:.3f} instances/s, "
                    f"eta {(len(todo) - q) / rate / 3600:.2f} h",
                    flush=True,
                )
    s = summary(done)
    print_summary(s)
    wrong = s["corruptions"].get("wrong", 0) + sum(v.get("invalid", 0) for v in s["engines"].values())
    return 1 if wrong else 0


if __name__ == "__main__":
    raise SystemExit(main())
