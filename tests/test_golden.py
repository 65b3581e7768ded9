"""The golden corpus (``tests/golden/corpus.json``, written by ``tests/golden/record.py`` before
the architecture change): every engine must give the same routes, start times, objective, bound,
gap and status, bit for bit, on 29 instances × their runs (288 in all)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from beamroute import solve
from beamroute.formats import instance_from_dict
from beamroute.solvers import SolveError
from beamroute.solvers.bounds import quick_lower_bound
from beamroute.solvers.cpsat.relaxation import lower_bound

CORPUS = json.loads((Path(__file__).parent / "golden" / "corpus.json").read_text())

pytestmark = pytest.mark.slow

#: runs whose recorded behaviour was a bug fixed on purpose (not compared): brute ignored the
#: objective and reported the travel-time optimum as the makespan / weighted optimum.
_FIXED = {"brute": lambda run: run.get("objective", "travel_time") != "travel_time"}


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def run_case(inst: Any, run: dict) -> dict:
    """One run through the public API (the new typed options)."""
    kw = dict(run)
    engine, scheme = kw.pop("engine"), kw.pop("scheme")
    params = {"iterations": kw.pop("iterations")} if "iterations" in kw else None
    if engine == "heuristic":
        # recorded before time warp (penalties.time_warp, a change of the search's dynamics on
        # purpose): the heuristic's runs replay the timing they were recorded with
        params = {**(params or {}), "time_warp": False}
    if "weights" in kw:
        kw["weights"] = tuple(kw["weights"])
    r = solve(inst, scheme, engine, threads=1, params=params, **kw)
    out: dict[str, Any] = {"status": r.status.value, "objective": r.objective, "bound": r.bound, "gap": r.gap}
    if r.plan is not None:
        out["routes"] = [list(x) for x in r.plan.routes]
        out["start"] = [list(x) for x in r.plan.start]
        out["returns"] = list(r.plan.returns)
    return _clean(out)


CASES = [
    (name, i)
    for name, case in CORPUS.items()
    for i, run in enumerate(case["runs"])
    if not _FIXED.get(run["run"]["engine"], lambda r: False)(run["run"])
]


def _id(c: tuple[str, int]) -> str:
    run = CORPUS[c[0]]["runs"][c[1]]["run"]
    return f"{c[0]}-{run['engine']}-{run['scheme']}-{c[1]}"


@pytest.mark.parametrize("case", CASES, ids=[_id(c) for c in CASES])
def test_golden_run(case: tuple[str, int]) -> None:
    name, i = case
    inst = instance_from_dict(CORPUS[name]["instance"])
    entry = CORPUS[name]["runs"][i]
    if "error" in entry["expect"]:  # refused before (ValueError), refused now (SolveError)
        with pytest.raises(SolveError):
            run_case(inst, entry["run"])
        return
    assert run_case(inst, entry["run"]) == entry["expect"]


@pytest.mark.parametrize("name", list(CORPUS))
def test_golden_bounds(name: str) -> None:
    inst = instance_from_dict(CORPUS[name]["instance"])
    want = CORPUS[name]["bounds"]
    for o in ("travel_time", "makespan"):
        assert _clean(quick_lower_bound(inst, o).bound) == want[f"quick_{o}"]
    if "cpsat_lb" in want:
        lb = lower_bound(inst, "ca", time_limit=None, seed=0, threads=1)
        assert _clean([lb.bound, lb.proven, lb.routes]) == want["cpsat_lb"]


def test_instance_round_trip_is_identity() -> None:
    """Every corpus instance reads and writes back to the same dict."""
    from beamroute.formats import instance_to_dict

    for case in CORPUS.values():
        assert instance_to_dict(instance_from_dict(case["instance"])) == case["instance"]
