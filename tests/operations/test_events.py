"""The events file: the documented example, round trip, and what events do to an instance."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from beamroute import conflict_pairs, generate
from beamroute.operations import EventError, events_from_dict, events_to_dict, from_plan, replan
from beamroute.operations.document import read_events
from beamroute.operations.events import apply_to_instance, group_by_time
from beamroute.plan import Plan

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "events.json"


def test_the_documented_example():
    events = read_events(EXAMPLE)
    assert [e.type for e in events] == ["new_task", "cancel_task", "delay", "robot_down", "window", "robot_up"]
    assert [t for t, _ in group_by_time(events)] == [120.0, 300.0]
    new = events[0]
    assert new.xy == (12.5, 31.25) and new.service == 5.0 and new.window == (0.0, 3600.0)

    def plain(evs):  # the position in the file is not part of an event
        return [dataclasses.replace(e, index=0) for e in evs]

    assert plain(events_from_dict(events_to_dict(events))) == plain(events)


def test_the_example_replans_a_slow_plan():
    # 4 robots at 0.5 m/s: at 120 s nothing of node 3 or 7 has started
    inst = generate("B", 10, 4, seed=3, speed_mps=0.5, window_s=(0, 3600), depot_window_s=(0, 3600))
    plan = Plan.from_routes(inst, [[1, 2, 3], [4, 5], [6, 7, 8], [9, 10]])
    new = replan(
        from_plan(inst, plan, "cua"), json.loads(EXAMPLE.read_text()), "heuristic", 10.0, params={"iterations": 300}
    )  # an iteration cap, not the wall clock: the same under load
    assert new.step.at == 300.0 and new.instance.n == 11 and new.cancelled == frozenset({7})
    assert new.plan.service_start(11)[3] <= 200.0 + 1e-6
    assert 7 not in {v for r in new.plan.routes for v in r}


def test_new_tasks_get_the_model_conflicts():
    inst = generate("A", 6, 2, seed=1)
    xy = inst.network.sample_collision_area(np.random.default_rng(0), 1)[0]
    grown = apply_to_instance(
        inst,
        events_from_dict(
            {"format": "beamroute.events/1", "events": [{"at_s": 1.0, "type": "new_task", "xy_m": xy.tolist()}]}
        ),
    )
    assert grown.n == 7 and grown.conflict_spec == {"model": "beam_pairs"}
    assert np.array_equal(grown.conflicts, conflict_pairs(inst.network, np.vstack([inst.xy, xy]), "beam_pairs"))
    assert np.array_equal(grown.conflicts[np.all(grown.conflicts <= 6, axis=1)], inst.conflicts)
    assert grown.windows[-1].tolist() == [1.0, 300.0]  # default window [at_s, l_0]


@pytest.mark.parametrize(
    "doc, field",
    [
        ({"format": "beamroute.events/2", "events": []}, "format"),
        ({"format": "beamroute.events/1"}, "events"),
        ({"format": "beamroute.events/1", "events": [3]}, "events[0]"),
        (
            {"format": "beamroute.events/1", "events": [{"at_s": 1, "type": "delay", "robot": 1, "delay_s": -2}]},
            "events[0].delay_s",
        ),
        (
            {
                "format": "beamroute.events/1",
                "events": [{"at_s": 1, "type": "delay", "robot": 1, "delay_s": 2, "node": 3}],
            },
            "events[0].node",
        ),
        ({"format": "beamroute.events/1", "events": [{"at_s": 1, "type": "new_task"}]}, "events[0].xy_m"),
        (
            {"format": "beamroute.events/1", "events": [{"at_s": 1, "type": "cancel_task", "node": True}]},
            "events[0].node",
        ),
    ],
)
def test_malformed_events_name_the_field(doc, field):
    with pytest.raises(EventError) as exc:
        events_from_dict(doc)
    assert exc.value.field == field and "\n" not in str(exc.value)
