"""Re-planning on a lane graph: a robot mid-lane takes up the new plan at the next vertex."""

from __future__ import annotations

from pathlib import Path

import pytest

from beamroute.formats import read_instance
from beamroute.operations import events_from_dict, from_plan, replan, state_at
from beamroute.operations.document import schedule_to_dict
from beamroute.plan import Plan
from beamroute.verify.files import check_solution_dict
from beamroute.verify.replan import check_replan

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "travel_graph.json"


@pytest.fixture
def sched():
    inst = read_instance(EXAMPLE)  # 2 m/s; dock -> B 20 m, B -> C 10 m at 0.5 m/s, C -> D 20 m, D -> dock 10 m
    plan = Plan.from_routes(inst, [[1, 2]])
    assert plan.start == ((10.0, 35.0),) and plan.returns == (55.0,)
    return from_plan(inst, plan, "ca")


def test_state_mid_lane(sched):
    (r,) = state_at(sched.instance, sched.tracks, 20.0)
    assert r.doing == "travelling" and r.node == 2 and r.fraction == pytest.approx(0.25)
    assert r.xy == pytest.approx((20.0, 2.5)) and sched.instance.travel_model.graph.names[r.vertex] == "C"
    assert r.free_at == pytest.approx(35.0) and r.free_xy == (20.0, 10.0)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["cpsat", "heuristic", "brute"])
def test_new_task_on_a_vertex(sched, solver):
    ev = events_from_dict(
        {
            "format": "beamroute.events/1",
            "events": [{"at_s": 20.0, "type": "new_task", "vertex": "D", "service_s": 1.0}],
        }
    )
    new = replan(sched, ev, solver, 2)
    # on to C (reached at 35, served 35..40), D 10 s later (50..51), the dock 5 s after
    assert new.plan.routes == ((1, 2, 3),)
    assert new.plan.start[0] == pytest.approx((10.0, 35.0, 50.0)) and new.plan.returns[0] == pytest.approx(56.0)
    assert new.instance.travel_model.graph.names[int(new.instance.travel_model.node_vertex[2])] == "D"
    assert check_replan(sched, 20.0, ev, new.plan, "ca") == []
    assert check_solution_dict(schedule_to_dict(new)) == []
    assert new.travel_time == pytest.approx(sched.travel_time)  # D was on the way home
