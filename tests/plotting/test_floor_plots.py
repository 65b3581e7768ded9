"""Plots and animations on a floor: lanes drawn, routes and robots along lane paths."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from beamroute.formats.floor_instance import floor_instance  # noqa: E402
from beamroute.formats.floors import read_floor  # noqa: E402
from beamroute.instance import generate  # noqa: E402
from beamroute.plan import Plan  # noqa: E402
from beamroute.plotting import plot_plan  # noqa: E402
from beamroute.plotting.animation import PlanAnimator  # noqa: E402
from beamroute.plotting.lanes import route_polyline  # noqa: E402
from beamroute.plotting.motion import positions, tracks  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def floor_case():
    floor = read_floor(EXAMPLES / "floor_rmf.yaml")
    inst = floor_instance(
        floor,
        2,
        tasks=["pick_b2", "pick_b1", "dock_in"],
        speed_mps=1.0,
        window_s=(0.0, 900.0),
        depot_window_s=(0.0, 900.0),
    )
    return inst, Plan.from_routes(inst, [[1, 2], [3]])


def _gids(ax) -> set[str]:
    return {a.get_gid() for a in ax.get_children() if a.get_gid()}


def test_route_map_draws_lanes_and_routes_along_them(floor_case):
    inst, plan = floor_case
    ax = plot_plan(inst, plan, collisions=[])
    assert {"lanes", "lane-vertices", "lane-one-way", "route", "nodes", "depot"} <= _gids(ax)
    g = inst.travel_model.graph
    lanes = next(a for a in ax.get_children() if a.get_gid() == "lanes")
    assert len(lanes.get_segments()) == g.n_lanes
    routes = [line for line in ax.get_lines() if line.get_gid() == "route"]
    for line, route in zip(routes, plan.routes):
        xy = np.column_stack(line.get_data())
        np.testing.assert_allclose(xy, route_polyline(inst, route))
        # every corner of a drawn route is a lane vertex, and consecutive corners a lane
        idx = [int(np.argmin(np.hypot(*(g.xy - p).T))) for p in xy]
        np.testing.assert_allclose(g.xy[idx], xy)
        for u, v in zip(idx[:-1], idx[1:]):
            g.lane_index(u, v)
    plt.close(ax.figure)


def test_euclidean_map_unchanged(floor_case):
    inst = generate("A", 5, 2, seed=1)
    plan = Plan.from_routes(inst, [[1, 2, 3], [4, 5]])
    ax = plot_plan(inst, plan, collisions=[])
    assert not {"lanes", "lane-vertices"} & _gids(ax)
    line = next(line for line in ax.get_lines() if line.get_gid() == "route")
    pts = np.vstack([inst.depot_xy, inst.xy])
    np.testing.assert_allclose(np.column_stack(line.get_data()), pts[[0, 1, 2, 3, 0]])
    plt.close(ax.figure)


def test_tracks_follow_lanes_at_the_right_times(floor_case):
    inst, plan = floor_case
    tr = tracks(inst, plan)
    # robot 1: depot (0,0) -> (4,0) -> (10,0) -> pick_b1 (10,4) -> pick_b2 (10,8) at 1 m/s: 18 s
    assert plan.start[0][0] == pytest.approx(18.0)
    np.testing.assert_allclose(tr[0].at(2.0), [2.0, 0.0])  # halfway along the first lane
    np.testing.assert_allclose(tr[0].at(7.0), [7.0, 0.0])
    np.testing.assert_allclose(tr[0].at(12.0), [10.0, 2.0])  # turned north into aisle B
    np.testing.assert_allclose(tr[0].at(18.0), [10.0, 8.0])
    np.testing.assert_allclose(tr[0].at(20.0), [10.0, 8.0])  # served there for 5 s
    # after serving, pick_b2 -> pick_b1 goes round (aisle B is one-way north): never straight down
    t1 = plan.start[0][1]
    assert t1 == pytest.approx(18 + 5 + 32)
    mid = tr[0].at(np.linspace(23.0, t1, 200))
    assert not np.any((np.abs(mid[:, 0] - 10) < 1e-9) & (mid[:, 1] > 4 + 1e-9) & (mid[:, 1] < 8 - 1e-9))
    # every position at every time lies on a lane (or at a vertex)
    g = inst.travel_model.graph
    a, b = g.xy[g.lanes[:, 0]], g.xy[g.lanes[:, 1]]
    for t in np.linspace(0, max(plan.returns), 301):
        for p in positions(tr, float(t)):
            d = b - a
            s = np.clip(((p - a) * d).sum(1) / (d * d).sum(1), 0, 1)
            assert np.min(np.hypot(*(a + s[:, None] * d - p).T)) < 1e-6
    np.testing.assert_allclose(tr[1].at(max(plan.returns) + 1), inst.depot_xy)


def test_animation_frame_renders_on_a_floor(floor_case):
    inst, plan = floor_case
    anim = PlanAnimator(inst, [plan], fps=2, duration=2.0, dpi=40)
    frame = anim.rgb(anim.n_frames // 2)
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0
    ax = anim.fig.axes[0]
    assert {"lanes", "route", "robot"} <= _gids(ax)
    plt.close(anim.fig)
