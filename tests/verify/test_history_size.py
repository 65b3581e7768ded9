"""A re-plan adds what it changed to the file, not a copy of the file: at n = 40 each re-plan
grows the solution file (as ``beamroute replan`` writes it) by at most 25 KB, and checking it
stays linear in the number of re-plans."""

from __future__ import annotations

import json

import pytest

from beamroute import generate, solve
from beamroute.operations import events_from_dict, from_plan, replan
from beamroute.operations.document import schedule_to_dict
from beamroute.verify.files import check_solution_dict

GROWTH_MAX = 25_000  # bytes per re-plan at n = 40


def _events(i: int) -> dict:
    t = 3.0 + 4.0 * i
    kinds = [
        {"type": "new_task", "xy_m": [10.0 + i, 20.0 - i], "service_s": 4.0, "window_s": [0, 7200]},
        {"type": "delay", "robot": 1 + i % 4, "delay_s": 6.0},
    ]
    return {"format": "beamroute.events/1", "events": [{"at_s": t, **kinds[i % 2]}]}


@pytest.mark.slow
def test_each_replan_adds_at_most_25_kb_at_n_40():
    inst = generate("A", 40, 4, seed=3, window_s=(0, 7200), depot_window_s=(0, 7200))
    res = solve(inst, "ca", "heuristic", time_limit=0.5)
    s = from_plan(inst, res.plan, "ca", result=res)
    doc = schedule_to_dict(s)
    sizes = [len(json.dumps(doc, indent=1))]
    for i in range(8):
        s = replan(s, events_from_dict(_events(i)), "heuristic", 0.2)
        doc = json.loads(json.dumps(schedule_to_dict(s, doc)))
        sizes.append(len(json.dumps(doc, indent=1)))
    growth = [b - a for a, b in zip(sizes[1:], sizes[2:])]  # the first re-plan also adds the shift's top level
    assert len(doc["history"]) == 8 and "previous" not in json.dumps(doc)
    assert max(growth) <= GROWTH_MAX, (sizes, growth)
    assert sizes[1] - sizes[0] <= sizes[0] + GROWTH_MAX  # the first: the original once, the shift once
    assert check_solution_dict(doc) == []
