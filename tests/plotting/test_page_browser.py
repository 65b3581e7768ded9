"""The plan page in a real browser: the system's headless Chromium driven by Playwright (no
browser download; ``.ci/run`` installs Chromium with apt-get when it is missing).

The page of the MP-CA / MP-CUA pair of ``test_plotting`` (scenario A, n = 16, seed 2: one
MP-CUA collision, nodes 12 and 13) is opened from a file; the test checks that no console error
or page error occurs, drags the slider grip to a step and checks that the robots moved to that
step's positions (as the figure's frames give them, which ``test_page`` checks against the motion
model), then drags it into the collision and checks that MP-CUA's beams turn red there and
MP-CA's do not, and that the play button runs the frames on. Screenshots go to the test's tmp
folder; with ``BEAMROUTE_SCREENSHOTS=1`` also to ``docs/img/plan_page.png`` (the README's picture).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from beamroute import Plan, collisions, generate
from beamroute.plotting.page import FIGURE_ID, PlanView, plan_figure
from beamroute.plotting.page_html import write_plan_page

sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install -e '.[test]')")

CUA_ROUTES = ((3, 4, 14, 16, 8, 5, 9, 10, 7), (13, 15, 1, 6, 11, 2), (12,))
CA_ROUTES = ((12,), (2, 11, 6, 1, 15, 13), (7, 10, 9, 5, 8, 16, 14, 4, 3))
DOCS_IMG = Path(__file__).resolve().parents[2] / "docs" / "img" / "plan_page.png"


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


CHROMIUM = _chromium()
pytestmark = [
    pytest.mark.slow,  # a real browser: ~20 s, the slow tier
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="no system Chromium found (chromium, chromium-browser or "
        "google-chrome on the PATH; .ci/run installs it with apt-get)",
    ),
]


@pytest.fixture(scope="module")
def page_file(tmp_path_factory):
    inst = generate("A", 16, 3, 2)
    ca, cua = Plan.from_routes(inst, CA_ROUTES), Plan.from_routes(inst, CUA_ROUTES)
    assert [c.nodes for c in collisions(inst, cua)] == [(12, 13)] and collisions(inst, ca) == []
    views = [PlanView("MP-CA", ca, "MP-CA: no collision"), PlanView("MP-CUA", cua, "MP-CUA: collision 12–13")]
    path = write_plan_page(tmp_path_factory.mktemp("page") / "plan.html", inst, views)
    fig = plan_figure(inst, views)  # the same figure the page holds (deterministic)
    coll = collisions(inst, cua)[0]
    return path, fig, coll


def _drag_to_step(page, step: int) -> int:
    """Drag the slider grip onto tick ``step``; returns the slider's active step afterwards."""
    page.locator(".slider-rail-rect").first.scroll_into_view_if_needed()
    grip = page.locator(".slider-grip-rect").first.bounding_box()
    tick = page.locator(".slider-tick-rect").nth(step).bounding_box()
    assert grip is not None and tick is not None
    y = grip["y"] + grip["height"] / 2
    page.mouse.move(grip["x"] + grip["width"] / 2, y)
    page.mouse.down()
    page.mouse.move(tick["x"] + tick["width"] / 2, y, steps=12)
    page.mouse.up()
    page.wait_for_timeout(600)
    return int(page.evaluate(f"document.getElementById('{FIGURE_ID}').layout.sliders[0].active"))


def _trace(page, idx: int, axis: str) -> list:
    return page.evaluate(f"Array.from(document.getElementById('{FIGURE_ID}').data[{idx}].{axis})")


def test_page_in_chromium(page_file, tmp_path):
    path, fig, coll = page_file
    robots = list(fig.layout.meta["robot_traces"])
    lit_red = [i - 1 for i in robots]  # the red-beams trace sits just before each panel's robots
    times = [float(f.name) for f in fig.frames]
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            problems: list[str] = []
            page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.goto(path.as_uri())
            page.wait_for_selector(f"#{FIGURE_ID} .main-svg", timeout=60_000)
            start = [(_trace(page, i, "x"), _trace(page, i, "y")) for i in robots]
            # every robot starts at the depot
            assert all(x == [0.0] * 3 and y == [0.0] * 3 for x, y in start), start
            page.screenshot(path=str(tmp_path / "start.png"))

            mid = len(times) // 2
            active = _drag_to_step(page, mid)
            assert abs(active - mid) <= 1, (active, mid)
            moved = [(_trace(page, i, "x"), _trace(page, i, "y")) for i in robots]
            assert moved != start, "the robots did not move with the slider"
            want = fig.frames[active].data
            for k in range(len(robots)):
                frame_trace = want[4 * k + 2]  # each panel's frame data: lit, red, robots, cursor
                assert moved[k][0] == pytest.approx(list(frame_trace.x)) and moved[k][1] == pytest.approx(
                    list(frame_trace.y)
                )
            page.screenshot(path=str(tmp_path / "middle.png"))

            hit = next(k for k, t in enumerate(times) if coll.start <= t < coll.start + coll.overlap)
            active = _drag_to_step(page, hit)
            assert coll.start <= times[active] < coll.start + coll.overlap, (times[active], coll)
            red_ca = [v for v in _trace(page, lit_red[0], "x") if v is not None]
            red_cua = [v for v in _trace(page, lit_red[1], "x") if v is not None]
            assert red_cua and not red_ca, "MP-CUA's collision is not red on the map (or MP-CA shows one)"
            page.screenshot(path=str(tmp_path / "collision.png"))
            # the play button runs the frames on from here
            page.get_by_text("▶ play").click()
            slider = f"document.getElementById('{FIGURE_ID}').layout.sliders[0].active"
            # a loaded machine plays slowly: one step took over 30 s once in CI, beside a cold
            # kernel compile (the software renderer redraws every panel per frame)
            page.wait_for_function(f"{slider} > {active}", timeout=120_000)
            page.get_by_text("❚❚ pause").click()
            played = int(page.evaluate(slider))
            assert played > active, (played, active)
            page.wait_for_timeout(300)
            if os.environ.get("BEAMROUTE_SCREENSHOTS"):
                DOCS_IMG.parent.mkdir(parents=True, exist_ok=True)
                _drag_to_step(page, hit)
                page.screenshot(path=str(DOCS_IMG))
            assert problems == [], problems
        finally:
            browser.close()
    for name in ("start.png", "middle.png", "collision.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_a_two_row_legend_stays_clear_of_the_mode_bar(tmp_path):
    """Eight robots give a legend of two rows; its first row once ran under plotly's mode bar
    (top right), hiding "robot 7 route" and "robot 8 route"."""
    inst = generate("A", 16, 8, 3)
    plan = Plan.from_routes(inst, tuple((2 * k + 1, 2 * k + 2) for k in range(8)))
    path = write_plan_page(tmp_path / "p.html", inst, [PlanView("MP-CA", plan, "eight robots")])
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(path.as_uri())
            page.wait_for_selector(f"#{FIGURE_ID} .main-svg", timeout=60_000)
            page.hover(f"#{FIGURE_ID} .nsewdrag")  # the mode bar shows on hover
            legend = page.locator(f"#{FIGURE_ID} .legend").first.bounding_box()
            bar = page.locator(f"#{FIGURE_ID} .modebar").first.bounding_box()
            assert legend is not None and bar is not None
            assert legend["y"] >= bar["y"] + bar["height"] - 1, (legend, bar)
        finally:
            browser.close()


def test_charging_stops_in_chromium(tmp_path):
    """A plan with charges: the page renders without errors, its Gantt chart holds the
    striped charging bars and the map the chargers, and a robot stands at its charger mid-charge."""
    from charged_plan import charged_instance, charged_plan

    inst = charged_instance()
    plan = charged_plan(inst)
    views = [PlanView("charged", plan, "two charging stops")]
    path = write_plan_page(tmp_path / "charged.html", inst, views, frames=40)
    fig = plan_figure(inst, views, frames=40)
    (c,) = plan.charges[0]
    times = [float(f.name) for f in fig.frames]
    step = next(i for i, t in enumerate(times) if c.start < t < c.end)
    robots = fig.layout.meta["robot_traces"][0]
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            problems: list[str] = []
            page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.goto(path.as_uri())
            page.wait_for_selector(f"#{FIGURE_ID} .main-svg", timeout=60_000)
            names = page.evaluate(f"document.getElementById('{FIGURE_ID}').data.map(t => t.name)")
            assert "charging" in names and "chargers" in names
            # plotly draws the charging bars (one path per bar) and their "charging" labels
            bars = page.locator(f"#{FIGURE_ID} .barlayer .trace").nth(names.index("charging") - names.index("robot 1"))
            assert bars.locator("path").count() == 2
            assert page.locator(f"#{FIGURE_ID} .barlayer text", has_text="charging").count() == 2
            active = _drag_to_step(page, step)
            assert c.start < times[active] < c.end, (times[active], c)
            assert _trace(page, robots, "x")[0] == pytest.approx(10.0)
            assert _trace(page, robots, "y")[0] == pytest.approx(-30.0)
            page.screenshot(path=str(tmp_path / "charged.png"))
            assert problems == [], problems
        finally:
            browser.close()
