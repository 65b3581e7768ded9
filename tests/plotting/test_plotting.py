"""Figures, animations and the ``animate`` command.

Figures are checked through their artists (found by ``gid``), not by pixels; the animation
test reads the written GIF back and looks for red (the collision colour, used for nothing
else) in the frames. The plans are fixed routes on a seeded instance, so no solver runs here:
scenario A, 16 nodes, 3 robots, seed 2 has one MP-CUA collision (nodes 12 and 13, 0.57 s)
and its MP-CA optimum has none.
"""

from __future__ import annotations

import json
import subprocess
import sys

import matplotlib
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402
from PIL import Image  # noqa: E402

from beamroute import Plan, collisions, generate, hex_grid, three_cell  # noqa: E402
from beamroute.cli import main  # noqa: E402
from beamroute.formats import write_solution  # noqa: E402
from beamroute.plotting import (  # noqa: E402
    animate,
    frame_times,
    mp4_available,
    plot_network,
    plot_nodes,
    plot_plan,
    plot_result,
    plot_timeline,
    save_animation,
    save_figure,
)
from beamroute.plotting.motion import positions, served_by, serving, tracks  # noqa: E402
from beamroute.solvers.result import Result, Status, Termination  # noqa: E402

CUA_ROUTES = ((3, 4, 14, 16, 8, 5, 9, 10, 7), (13, 15, 1, 6, 11, 2), (12,))
CA_ROUTES = ((12,), (2, 11, 6, 1, 15, 13), (7, 10, 9, 5, 8, 16, 14, 4, 3))
#: small, fast animations
FAST = {"fps": 4, "duration": 3.0, "hold": 0.5, "dpi": 40}


@pytest.fixture(scope="module")
def inst():
    return generate("A", 16, 3, 2)


@pytest.fixture(scope="module")
def cua(inst):
    plan = Plan.from_routes(inst, CUA_ROUTES)
    assert [c.nodes for c in collisions(inst, plan)] == [(12, 13)]  # the fixture's premise
    return plan


@pytest.fixture(scope="module")
def ca(inst):
    plan = Plan.from_routes(inst, CA_ROUTES)
    assert collisions(inst, plan) == []
    return plan


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def by_gid(ax, gid, kind=None):
    found = [a for a in ax.get_children() if a.get_gid() == gid]
    for line in ax.get_lines():
        if line.get_gid() == gid and line not in found:
            found.append(line)
    return [a for a in found if kind is None or isinstance(a, kind)]


def red_pixels(rgb: np.ndarray) -> int:
    rgb = rgb.astype(int)
    return int(((rgb[..., 0] > 180) & (rgb[..., 1] < 70) & (rgb[..., 2] < 70)).sum())


def gif_frames(path) -> list[np.ndarray]:
    out = []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
    return out


# ------------------------------------------------------------------ figures
def test_plot_network_three_cell_has_cells_area_pairs_and_beams():
    net = three_cell()
    ax = plot_network(net)
    assert len(by_gid(ax, "cell", Polygon)) == 3
    assert len(by_gid(ax, "collision-area", Polygon)) == 6  # two triangles per shared edge
    assert len(by_gid(ax, "pair", Polygon)) == 2 * 6  # the paper's six pairs, two beams each
    (beams,) = by_gid(ax, "beam-boundaries", LineCollection)
    assert len(beams.get_segments()) == 3 * 12
    (bs,) = by_gid(ax, "bs")
    assert len(bs.get_xdata()) == 3
    assert ax.get_aspect() == 1.0


def test_plot_network_options_and_larger_grid():
    net = hex_grid(1)
    ax = plot_network(net, beams=False, collision_area=False, pairs=False)
    assert len(by_gid(ax, "cell", Polygon)) == 7
    assert by_gid(ax, "collision-area") == by_gid(ax, "pair") == by_gid(ax, "beam-boundaries") == []
    fig, ax2 = plt.subplots()
    assert plot_network(net, ax=ax2) is ax2
    assert len(by_gid(ax2, "pair", Polygon)) == 2 * len(net.interfering_pairs)
    assert len(by_gid(ax2, "collision-area", Polygon)) == len(net.collision_triangles)


def test_plot_plan_draws_one_route_per_robot_and_each_collision(inst, cua, ca):
    ax = plot_plan(inst, cua, title="MP-CUA")
    routes = by_gid(ax, "route")
    assert len(routes) == inst.robots
    for line, route in zip(routes, cua.routes):
        assert len(line.get_xdata()) == len(route) + 2  # depot, nodes, depot
    assert len({line.get_color() for line in routes}) == inst.robots
    coll = by_gid(ax, "collision")
    assert len(coll) == len(collisions(inst, cua)) == 1
    np.testing.assert_allclose(np.c_[coll[0].get_xdata(), coll[0].get_ydata()], inst.xy[[11, 12]])
    (nodes,) = by_gid(ax, "nodes")
    assert len(nodes.get_offsets()) == inst.n
    assert len(by_gid(ax, "node-label")) == inst.n
    assert len(by_gid(ax, "depot")) == 1
    assert len(by_gid(ax, "cell", Polygon)) == 3
    assert ax.get_title() == "MP-CUA"
    assert ax.get_legend() is not None

    ax = plot_plan(inst, ca)
    assert by_gid(ax, "collision") == []
    assert "0 collision" in ax.get_title()
    ax = plot_plan(inst, cua, collisions=[], numbers=False)
    assert by_gid(ax, "collision") == [] and by_gid(ax, "node-label") == []


def test_plot_plan_without_network_draws_nodes_and_routes(inst, cua):
    bare = inst.replace(network=None, conflict_spec={})
    ax = plot_plan(bare, cua)
    assert by_gid(ax, "cell") == []
    assert len(by_gid(ax, "route")) == 3
    assert len(by_gid(ax, "collision")) == 1
    ax = plot_nodes(bare)
    assert len(by_gid(ax, "nodes")[0].get_offsets()) == 16


def test_plot_timeline_bars_per_robot_and_collision_boxes(inst, cua, ca):
    ax = plot_timeline(inst, cua)
    bars = by_gid(ax, "service")
    assert len(bars) == inst.robots
    assert [len(b.get_paths()) for b in bars] == [len(r) for r in cua.routes]
    (box,) = by_gid(ax, "collision", Rectangle)
    c = collisions(inst, cua)[0]
    assert box.get_x() == pytest.approx(c.start) and box.get_width() == pytest.approx(c.overlap)
    assert [t.get_text() for t in ax.get_yticklabels()] == ["robot 1", "robot 2", "robot 3"]
    assert by_gid(plot_timeline(inst, ca), "collision") == []


def test_plot_nodes(inst):
    ax = plot_nodes(inst)
    (nodes,) = by_gid(ax, "nodes")
    np.testing.assert_allclose(nodes.get_offsets(), inst.xy)
    assert len(by_gid(ax, "cell", Polygon)) == 3
    assert len(by_gid(ax, "collision-area", Polygon)) == 6
    assert by_gid(ax, "beam-boundaries") == []


@pytest.mark.slow
def test_save_figure_png_pdf_creates_folder_and_closes(tmp_path, inst, cua):
    for name in ("a/b/plan.png", "plan.pdf"):
        ax = plot_plan(inst, cua)
        num = ax.figure.number
        path = save_figure(ax.figure, tmp_path / name)
        assert path.stat().st_size > 1000
        assert not plt.fignum_exists(num)
    assert (tmp_path / "a/b/plan.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "plan.pdf").read_bytes()[:4] == b"%PDF"
    with pytest.raises(ValueError, match=r"\.png, \.pdf"):
        save_figure(plot_nodes(inst).figure, tmp_path / "plan.jpeg")


# ------------------------------------------------------- notebook-friendly API
def _result(inst, plan, scheme: str, status: Status = Status.OPTIMAL) -> Result:
    obj = None if plan is None else plan.travel_time(inst)  # optimal: the bound meets it (gap 0)
    return Result(
        status=status,
        termination=Termination.OPTIMAL,
        scheme=scheme,
        solver="test",
        objective=obj,
        bound=obj,
        gap=None if obj is None else 0.0,
        plan=plan,
    )


@pytest.mark.slow
def test_plot_result_and_animate_take_the_plan_as_an_argument(tmp_path, inst, cua):
    ax = plot_plan(inst, cua)
    assert len(by_gid(ax, "route")) == 3
    fig, own = plt.subplots()
    assert plot_plan(inst, cua, ax=own) is own
    res = _result(inst, cua, "cua")
    ax = plot_result(inst, res)
    assert ax.get_title() == f"MP-CUA: {cua.travel_time(inst):.3f} s (test, optimal)"
    assert len(by_gid(ax, "route")) == 3 and len(by_gid(ax, "collision")) == 1
    fig, own = plt.subplots()
    assert plot_result(inst, res, ax=own, title="mine").get_title() == "mine"
    with pytest.raises(ValueError, match="no plan"):
        plot_result(inst, _result(inst, None, "ca", Status.INFEASIBLE))
    assert not hasattr(cua, "plot") and not hasattr(cua, "animate") and not hasattr(res, "plot")
    anim = animate(inst, cua, fps=4, duration=1.0, hold=0, dpi=40)
    assert isinstance(anim, FuncAnimation)
    assert anim.animator.n_frames == len(anim.animator.times) in (5, 6)  # 1 s at 4 fps (+ the collision)
    anim.save(tmp_path / "m.gif", writer="pillow", fps=4)  # matplotlib's own writer works too
    with Image.open(tmp_path / "m.gif") as im:
        assert im.n_frames == anim.animator.n_frames
    assert "1 collision: 12–13" in cua.summary(inst)
    assert repr(cua) == "Plan(robots=3, nodes=16 (9+6+1), makespan=79.082 s)"
    assert "0%" in repr(res.with_(bound=res.objective, gap=1e-14))


@pytest.mark.slow
def test_importing_beamroute_does_not_import_matplotlib():
    code = (
        "import sys, beamroute\n"
        "from beamroute import generate, Plan\n"
        "inst = generate('A', 5, 2, 1)\n"
        "plan = Plan.from_routes(inst, [[1, 2], [3, 4, 5]])\n"
        "print(inst.summary(), plan.summary(inst))\n"
        "assert 'matplotlib' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)


# ---------------------------------------------------------------- animation
def test_motion_follows_routes_at_speed(inst, cua):
    trs = tracks(inst, cua)
    e0 = inst.depot_window[0]
    np.testing.assert_allclose(positions(trs, e0), np.tile(inst.depot_xy, (3, 1)))
    for k, (route, start) in enumerate(zip(cua.routes, cua.start)):
        for v, s in zip(route, start):
            np.testing.assert_allclose(trs[k].at(s + 0.5 * inst.service[v - 1]), inst.xy[v - 1])
            assert serving(inst, cua, s + 1e-9)[k] == v
        half = (start[0] - e0) / 2  # halfway to the first node, at speed v
        moved = np.hypot(*(trs[k].at(e0 + half) - inst.depot_xy))
        assert moved == pytest.approx(inst.speed * half)
    np.testing.assert_allclose(positions(trs, cua.makespan() + 1), np.tile(inst.depot_xy, (3, 1)))
    assert served_by(inst, cua, cua.makespan()).all() and not served_by(inst, cua, e0).any()


def test_motion_waits_at_a_node_until_its_window_opens():
    inst = generate("A", 4, 2, 3, allow_wait=True)
    windows = np.array(inst.windows)
    windows[0, 0] = 60.0  # node 1 opens at 60 s
    inst = inst.replace(windows=windows)
    plan = Plan.from_routes(inst, [[1, 2], [3, 4]])
    arrive = inst.travel[0, 1]
    assert plan.start[0][0] == 60.0 > arrive
    (track, _) = tracks(inst, plan)
    for t in (arrive, 30.0, 60.0, 64.9):
        np.testing.assert_allclose(track.at(t), inst.xy[0])
    assert serving(inst, plan, 30.0)[0] == 0 and serving(inst, plan, 61.0)[0] == 1
    assert np.hypot(*(track.at(65.0 + 1.0) - inst.xy[0])) == pytest.approx(inst.speed * 1.0)


@pytest.mark.slow
def test_animation_without_network(tmp_path, inst, cua):
    bare = inst.replace(network=None, conflict_spec={})
    info = save_animation(tmp_path / "bare.gif", bare, cua, **FAST)
    frames = gif_frames(info.path)
    assert len(frames) == info.frames
    (c,) = collisions(bare, cua)
    k = next(k for k, t in enumerate(info.times) if c.start <= t < c.start + c.overlap)
    assert red_pixels(frames[k]) > 20 and red_pixels(frames[0]) == 0


def test_frame_times_give_every_collision_a_held_frame(inst, cua):
    (c,) = collisions(inst, cua)
    times = frame_times(0.0, 100.0, [c], fps=2, duration=5, hold=1.0)
    inside = [t for t in times if c.start <= t < c.start + c.overlap]
    assert len(inside) == 1 + 2  # the inserted frame, held 1 s at 2 fps
    assert len(times) == 11 + 1 + 2
    assert np.all(np.diff(times) >= 0)
    assert len(frame_times(0.0, 100.0, fps=10, speedup=20.0, hold=0)) == 51
    with pytest.raises(ValueError, match="not both"):
        frame_times(0.0, 1.0, fps=1, duration=1, speedup=1)
    with pytest.raises(ValueError, match="frames"):
        frame_times(0.0, 1e6, fps=60, speedup=1.0)


@pytest.mark.slow
def test_gif_frames_show_red_exactly_at_the_collision(tmp_path, inst, cua, ca):
    info = save_animation(tmp_path / "cua.gif", inst, cua, labels=["MP-CUA"], **FAST)
    frames = gif_frames(info.path)
    assert len(frames) == info.frames == len(info.times)
    assert len(frames) in (13 + 2, 13 + 1 + 2)  # 3 s at 4 fps, (a frame put into the collision,) the hold
    (c,) = collisions(inst, cua)
    hot = [k for k, t in enumerate(info.times) if c.start <= t < c.start + c.overlap]
    assert len(hot) == 3
    for k in hot:
        assert red_pixels(frames[k]) > 50
    for k in range(len(frames)):
        if k not in hot:
            assert red_pixels(frames[k]) == 0, f"frame {k} at {info.times[k]:.2f} s has red"

    info = save_animation(tmp_path / "ca.gif", inst, ca, labels=["MP-CA"], **FAST)
    assert info.collisions == (0,)
    assert all(red_pixels(f) == 0 for f in gif_frames(info.path))


@pytest.mark.slow
def test_side_by_side_has_red_only_on_the_colliding_side(tmp_path, inst, cua, ca):
    info = save_animation(tmp_path / "both.gif", inst, cua, compare=ca, labels=["MP-CUA", "MP-CA"], **FAST)
    assert info.collisions == (1, 0)
    frames = gif_frames(info.path)
    (c,) = collisions(inst, cua)
    k = next(k for k, t in enumerate(info.times) if c.start <= t < c.start + c.overlap)
    width = frames[k].shape[1]
    assert red_pixels(frames[k][:, : width // 2]) > 50
    assert red_pixels(frames[k][:, width // 2 :]) == 0


@pytest.mark.slow
@pytest.mark.skipif(not mp4_available(), reason="imageio-ffmpeg is not installed")
def test_mp4(tmp_path, inst, cua):
    info = save_animation(tmp_path / "v.mp4", inst, cua, fps=4, duration=1.0, hold=0, dpi=41)
    data = info.path.read_bytes()
    assert len(data) > 1000 and b"ftyp" in data[:64]


# ---------------------------------------------------------------------- CLI
@pytest.fixture(scope="module")
def solution_files(tmp_path_factory, inst, cua, ca):
    folder = tmp_path_factory.mktemp("solutions")
    paths = []
    for scheme, plan in (("cua", cua), ("ca", ca)):
        res = _result(inst, plan, scheme)
        path = folder / f"{scheme}.json"
        write_solution(path, inst, res)
        paths.append(path)
    return paths


@pytest.mark.slow
def test_cli_animate_gif_and_compare(tmp_path, solution_files, capsys):
    cua_file, ca_file = solution_files
    out = tmp_path / "out" / "plan.gif"
    args = ["--fps", "4", "--duration", "2", "--dpi", "40", "--hold", "0"]
    assert main(["animate", str(cua_file), "-o", str(out), *args]) == 0
    assert out.stat().st_size > 0
    assert "MP-CUA 1" in capsys.readouterr().out
    both = tmp_path / "both.gif"
    assert main(["animate", str(cua_file), "--compare", str(ca_file), "-o", str(both), *args]) == 0
    assert "MP-CUA 1, MP-CA 0" in capsys.readouterr().out
    with Image.open(both) as im:
        assert im.size[0] > 1.5 * im.size[1]


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("error: ")
    return err


def test_cli_animate_bad_input_is_one_line_and_exit_2(tmp_path, solution_files, capsys, monkeypatch):
    cua_file, ca_file = solution_files
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    assert main(["animate", str(bad), "-o", str(tmp_path / "x.gif")]) == 2
    _one_error_line(capsys)
    assert main(["animate", str(tmp_path / "missing.json")]) == 2
    _one_error_line(capsys)
    assert main(["animate", str(cua_file), "-o", str(tmp_path / "x.avi")]) == 2
    assert ".gif or .mp4" in _one_error_line(capsys)
    assert main(["animate", str(cua_file), "--duration", "2", "--speed-up", "3"]) == 2
    assert "not both" in _one_error_line(capsys)

    other = json.loads(ca_file.read_text())
    other["instance"]["speed_mps"] = 2.0
    other_file = tmp_path / "other.json"
    other_file.write_text(json.dumps(other))
    assert main(["animate", str(cua_file), "--compare", str(other_file), "-o", str(tmp_path / "y.gif")]) == 2
    assert "different instances" in _one_error_line(capsys)

    import beamroute.plotting.animation as anim_mod

    monkeypatch.setattr(anim_mod, "mp4_available", lambda: False)
    assert main(["animate", str(cua_file), "-o", str(tmp_path / "v.mp4")]) == 2
    assert "imageio-ffmpeg" in _one_error_line(capsys)
    assert not (tmp_path / "v.mp4").exists()
