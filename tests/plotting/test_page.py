"""The plan page (``beamroute report``): the plotly figure's frames against the motion model and
hand-checked positions, the task table, the self-contained HTML, the command's errors, and
``reproduce``'s report.html builder. The browser test is ``test_page_browser.py``.

Fixture: scenario A, 16 nodes, 3 robots, seed 2 with fixed routes (as ``test_plotting``): MP-CUA
has one collision (nodes 12 and 13), MP-CA none.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from beamroute import Plan, collisions, generate, write_instance
from beamroute.channel import ChannelParams
from beamroute.cli import main
from beamroute.evaluate import evaluate, expected_rate
from beamroute.formats import read_solomon, write_solution
from beamroute.plotting._style import COLLISION_COLOR, beam_polygon
from beamroute.plotting.page import FIGURE_ID, LIT_COLOR, PlanView, plan_figure, task_rows
from beamroute.plotting.page_html import plan_page
from beamroute.solvers.result import Result, Status, Termination

CUA_ROUTES = ((3, 4, 14, 16, 8, 5, 9, 10, 7), (13, 15, 1, 6, 11, 2), (12,))
CA_ROUTES = ((12,), (2, 11, 6, 1, 15, 13), (7, 10, 9, 5, 8, 16, 14, 4, 3))


@pytest.fixture(scope="module")
def inst():
    return generate("A", 16, 3, 2)


@pytest.fixture(scope="module")
def plans(inst):
    return Plan.from_routes(inst, CA_ROUTES), Plan.from_routes(inst, CUA_ROUTES)


@pytest.fixture(scope="module")
def fig(inst, plans):
    ca, cua = plans
    return plan_figure(inst, [PlanView("MP-CA", ca), PlanView("MP-CUA", cua)], frames=60)


def _xy(trace):
    return [(x, y) for x, y in zip(trace.x, trace.y) if x is not None]


def test_frames_move_robots_as_the_motion_model_says(inst, plans, fig):
    ca, cua = plans
    times = [float(f.name) for f in fig.frames]
    assert times == sorted(times) and times[0] == 0.0 and len(times) >= 60
    assert times[-1] == pytest.approx(max(max(ca.returns), max(cua.returns)), abs=0.01)
    depot = tuple(inst.depot_xy)
    first = fig.frames[0].data
    assert all(p == depot for p in _xy(first[2])) and all(p == depot for p in _xy(first[6]))
    # by hand: robot 1 of MP-CA serves node 12 during [t12, t12 + 5); in the middle of that it is at node 12
    t12 = ca.start[0][0]
    k = int(np.argmin([abs(t - (t12 + 2.5)) for t in times]))
    assert t12 <= times[k] < t12 + 5.0
    x, y = fig.frames[k].data[2].x[0], fig.frames[k].data[2].y[0]
    assert (x, y) == pytest.approx(tuple(inst.xy[11]))
    # and its beam is lit: the sector of node 12's serving beam
    bs, beam = inst.network.serve(inst.xy[11:12])
    poly = beam_polygon(inst.network, int(bs[0]), int(beam[0]))
    lit = fig.frames[k].data[0]
    assert any(np.allclose(poly[0], p) for p in _xy(lit)) and len(_xy(lit)) >= len(poly)


def test_collision_frames_are_red_only_for_the_colliding_plan(inst, plans, fig):
    ca, cua = plans
    (c,) = collisions(inst, cua)
    times = [float(f.name) for f in fig.frames]
    inside = [k for k, t in enumerate(times) if c.start <= t < c.start + c.overlap]
    assert inside, "a collision always gets a frame inside it"
    for k, frame in enumerate(fig.frames):
        red_ca, red_cua = _xy(frame.data[1]), _xy(frame.data[5])
        assert red_ca == []
        assert bool(red_cua) == (k in inside)
    assert fig.data[fig.layout.meta["robot_traces"][1] - 1].fillcolor == COLLISION_COLOR
    assert fig.data[fig.layout.meta["robot_traces"][0] - 2].fillcolor == LIT_COLOR


def test_gantt_bars_are_the_service_intervals(inst, plans, fig):
    ca, _ = plans
    bars = [t for t in fig.data if t.type == "bar" and t.name == "robot 2"]
    assert len(bars) == 2  # one per plan
    b = bars[0]
    assert list(b.base) == pytest.approx(list(ca.start[1])) and list(b.x) == pytest.approx([5.0] * len(CA_ROUTES[1]))
    red = [t for t in fig.data if t.type == "bar" and t.name == "collision"]
    assert len(red[0].base) == 0 and sorted(red[1].y) == [2, 3]  # MP-CUA: nodes 12 (robot 3) and 13 (robot 2)


def test_task_rows(inst, plans):
    ca, _ = plans
    rates = evaluate(inst, ca, seed=0).rate_bps / 1e6
    rows = task_rows(inst, PlanView("MP-CA", ca, rate_mbps=rates))
    assert [r["node"] for r in rows] == list(range(1, 17))
    r12 = rows[11]
    assert r12["robot"] == 1 and r12["start"] == pytest.approx(ca.start[0][0])
    # no waiting: the arrival is the travel time from the depot, e0 = 0
    assert r12["arrival"] == pytest.approx(inst.travel[0, 12]) and r12["arrival"] <= r12["start"] + 1e-9
    assert r12["window"] == tuple(inst.windows[11]) and r12["rate_mbps"] == pytest.approx(rates[11])
    assert not any(r["collides"] for r in rows)


def test_page_is_self_contained(inst, plans):
    ca, cua = plans
    page = plan_page(inst, [PlanView("MP-CA", ca), PlanView("MP-CUA", cua)], frames=10)
    assert page.startswith("<!DOCTYPE html>") and f'id="{FIGURE_ID}"' in page
    assert not re.search(r"<script[^>]+src=", page), "plotly.js must be inline (the page opens offline)"
    assert "plotly.js v" in page or "Plotly" in page
    assert page.count('<table class="tasks"') == 2 and page.count("<tr><td>") == 32


def test_one_or_two_plans(inst, plans):
    with pytest.raises(ValueError, match="one plan or two"):
        plan_figure(inst, [PlanView("a", plans[0])] * 3)


def test_page_without_a_network():
    inst = read_solomon("examples/small_solomon.txt", robots=3)
    plan = Plan.from_routes(inst, [[1, 4, 7, 10], [2, 5, 8, 11], [3, 6, 9, 12]])
    fig = plan_figure(inst, [PlanView("Solomon", plan)], frames=5)
    assert not any(t.name == "cells" for t in fig.data) and len(fig.frames) >= 5


def _solution(tmp_path, inst, plan, scheme, name):
    obj = plan.travel_time(inst)
    result = Result(
        status=Status.OPTIMAL,
        termination=Termination.OPTIMAL,
        scheme=scheme,
        solver="fixed",
        objective=obj,
        bound=obj,
        gap=0.0,
        plan=plan,
    )
    return write_solution(tmp_path / name, inst, result, evaluate(inst, plan))


@pytest.mark.slow
def test_report_command(tmp_path, inst, plans, capsys):
    ca, cua = plans
    a = _solution(tmp_path, inst, ca, "ca", "ca.json")
    b = _solution(tmp_path, inst, cua, "cua", "cua.json")
    out = tmp_path / "page.html"
    assert main(["report", str(a), "-o", str(out), "--compare", str(b), "--frames", "20"]) == 0
    text = out.read_text(encoding="utf-8")
    assert "MP-CA" in text and "MP-CUA" in text and "wrote" in capsys.readouterr().out
    assert main(["report", str(a)]) == 0 and (tmp_path / "ca.html").is_file()  # default: SOLUTION.html
    # the rates are expected over 30 realisations by default, with the interval on the page
    iv = expected_rate(inst, ca, realisations=30, channel=ChannelParams(interference="all"), seed=0)
    lo, hi = iv.ci95_mbps
    page = (tmp_path / "ca.html").read_text(encoding="utf-8")
    assert f"{iv.expected_mbps:.1f} Mbit/s, 95 % interval [{lo:.1f}, {hi:.1f}] over 30 realisations" in page
    assert main(["report", str(a), "-o", str(tmp_path / "one.html"), "--realisations", "0"]) == 0
    assert "realisations" not in (tmp_path / "one.html").read_text(encoding="utf-8")


def test_report_errors_are_one_line(tmp_path, inst, plans, capsys):
    ca, _ = plans
    a = _solution(tmp_path, inst, ca, "ca", "ca.json")
    other = generate("A", 16, 3, 3)
    b = _solution(tmp_path, other, Plan.from_routes(other, CA_ROUTES), "ca", "other.json")
    for argv, words in (
        (["report", str(a), "--compare", str(b)], "different instances"),
        (["report", str(a), "-o", str(tmp_path / "x.png")], "ending in .html"),
        (["report", str(tmp_path / "missing.json")], "missing.json"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and "Traceback" not in err[0], err
    data = json.loads(a.read_text())
    data["routes"] = []
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps(data))
    assert main(["report", str(empty)]) == 2
    assert "no routes" in capsys.readouterr().err
    inst_file = write_instance(tmp_path / "inst.json", inst)
    assert main(["report", str(inst_file)]) == 2  # an instance file, not a solution
    capsys.readouterr()


def test_report_html_of_reproduce(tmp_path):
    from beamroute.experiments.config import SweepConfig
    from beamroute.experiments.report_html import build_report_html

    cfg = SweepConfig(sizes=(12,), runs=1, scenarios=("A",))
    rows = []
    for scheme, routes in (("ca", "1-2-3-4-5-6|7-8-9|10-11-12"), ("cua", "1-2-3-4-5-6|7-8-9|10-11-12")):
        rows.append(
            {
                "scenario": "A",
                "n": 12,
                "run": 0,
                "scheme": scheme,
                "state": "done",
                "routes": routes,
                "collisions": 0,
                "objective_s": 1.0,
                "rate_all_mbps": 900.0,
                "rate_paired_mbps": 950.0,
            }
        )
    md = "# Report\n\n![Fig. 4](figures/fig4_rates_A.png)\n\n![fig1](figures/fig1_system_model.png)\n"
    page = build_report_html(md, rows, cfg)
    assert '<div class="figure"' in page and 'id="fig-fig4_rates_A"' in page
    assert '<img src="figures/fig1_system_model.png"' in page  # no interactive form: stays an image
    assert page.count("<script") >= 2 and not re.search(r"<script[^>]+src=", page)


def test_page_on_a_floor_follows_the_lanes(tmp_path):
    from beamroute.formats import read_instance
    from beamroute.plotting.lanes import route_polyline

    f = tmp_path / "wh.json"
    assert main(["generate", "--floor", "examples/floor_rmf.yaml", "--random-tasks", "6", "-k", "2", "-o", str(f)]) == 0
    inst = read_instance(f)
    plan = Plan.from_routes(inst, [[1, 2, 3], [4, 5, 6]])
    fig = plan_figure(inst, [PlanView("floor", plan)], frames=8)
    assert any(t.name == "lanes" for t in fig.data)
    route = next(t for t in fig.data if t.name == "robot 1 route")
    assert list(route.x) == pytest.approx(list(route_polyline(inst, [1, 2, 3])[:, 0]))
    rows = task_rows(inst, PlanView("floor", plan))
    # node 2 follows node 1 on robot 1: arrival = end of node 1's service + the lane travel time
    assert rows[1]["arrival"] == pytest.approx(
        min(plan.start[0][0] + inst.all_service[1] + inst.travel[1, 2], plan.start[0][1])
    )


# ------------------------------------------------------------------ charging stops
@pytest.fixture(scope="module")
def charged():
    from charged_plan import charged_instance, charged_plan

    inst = charged_instance()
    plan = charged_plan(inst)
    return (
        inst,
        plan,
        plan_figure(
            inst, [PlanView("charged", plan), PlanView("bare", Plan.from_routes(inst, plan.routes))], frames=40
        ),
    )


def test_charging_stops_are_bars_of_their_own(charged):
    from beamroute.plotting._style import CHARGE_COLOR
    from beamroute.plotting.page import CHARGING_NAME

    inst, plan, fig = charged
    (bars,) = [t for t in fig.data if t.type == "bar" and t.name == CHARGING_NAME]  # the bare plan has none
    assert list(bars.y) == [1, 2]
    assert list(bars.base) == pytest.approx([cs[0].start for cs in plan.charges])
    assert list(bars.x) == pytest.approx([cs[0].end - cs[0].start for cs in plan.charges])
    assert bars.marker.color == CHARGE_COLOR and bars.marker.color not in [
        t.marker.color for t in fig.data if t.type == "bar" and t.name.startswith("robot")
    ]
    assert list(bars.text) == ["charging", "charging"] and bars.showlegend
    assert "robot 1 charging at c1" in bars.hovertext[0] and "+40.0 Wh" in bars.hovertext[0]
    assert "service intervals and charging" in [a.text for a in fig.layout.annotations][2]


def test_chargers_on_the_map_and_energy_in_the_hovers(charged):
    inst, plan, fig = charged
    stars = [t for t in fig.data if t.name == "chargers"]
    assert len(stars) == 2 and list(zip(stars[0].x, stars[0].y)) == [(10.0, -30.0), (-42.0, 0.0)]
    assert stars[0].marker.symbol == "star" and "1 charging stop(s)" in stars[0].hovertext[0]
    assert "0 charging stop(s)" in stars[1].hovertext[0]  # the bare plan's panel
    route = next(t for t in fig.data if t.name == "robot 1 route")
    assert (10.0, -30.0) in list(zip(route.x, route.y))  # the route drives to its charger
    assert "charging at c1" in route.hovertext[0] and "Wh on return" in route.hovertext[0]
    nodes = next(t for t in fig.data if t.name == "visit nodes")
    rows = task_rows(inst, PlanView("charged", plan))
    assert f"energy on arrival {rows[1]['energy_wh']:.1f} Wh" in nodes.hovertext[1]
    assert rows[1]["energy_wh"] == pytest.approx(70.83579894967943)
    # node 2 comes after the charge: reached from the charger when the charge ends
    assert rows[1]["arrival"] == pytest.approx(plan.start[0][1])


def test_robots_stand_at_the_charger_while_charging(charged):
    inst, plan, fig = charged
    (c,) = plan.charges[0]
    times = [float(f.name) for f in fig.frames]
    k = next(i for i, t in enumerate(times) if c.start < t < c.end)
    robots = fig.frames[k].data[2]
    assert (robots.x[0], robots.y[0]) == pytest.approx((10.0, -30.0))
    assert "charging at c1" in robots.hovertext[0]


def test_page_with_charges(charged):
    inst, plan, _ = charged
    page = plan_page(inst, [PlanView("charged", plan)], frames=8)
    assert "<th>energy (Wh)</th>" in page and "<dt>charging</dt><dd>2 stop(s), 80.0 s, 80.0 Wh</dd>" in page
    assert "charger(s) (stars)" in page and "lowest energy" in page
    bare = plan_page(inst, [PlanView("bare", Plan.from_routes(inst, plan.routes))], frames=8)
    assert "below its reserve 10 Wh" in bare


def test_matplotlib_figures_draw_charges(charged):
    import matplotlib.pyplot as plt

    from beamroute.plotting import plot_plan, plot_timeline

    inst, plan, _ = charged
    ax = plot_timeline(inst, plan)
    bars = [c for c in ax.collections if c.get_gid() == "charging"]
    assert len(bars) == 2 and bars[0].get_label() == "charging"
    ax2 = plot_plan(inst, plan)
    (stars,) = [ln for ln in ax2.lines if ln.get_gid() == "chargers"]
    assert list(stars.get_xdata()) == [10.0, -42.0]
    route = next(ln for ln in ax2.lines if ln.get_gid() == "route")
    assert 10.0 in list(route.get_xdata())
    plt.close("all")
