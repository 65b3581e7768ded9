"""The interactive plan figure (plotly): the floor, the routes, robots moving on a time slider,
and a Gantt chart per plan — the figure of ``beamroute report`` (:mod:`.page_html` makes the page).

One figure holds every panel, so one slider and one play button drive them all on one time
axis: row 1 the map of each plan (cells, beam boundaries, the collision area, the interfering
beam pairs, base stations, depot, nodes, each robot's route, the collisions as red dashed lines),
row 2 the service intervals of each plan's robots (collisions as red bars; charging stops as
striped dark bars labelled ``charging``, the chargers as stars on the map, the energy on arrival
in the hovers when robots have batteries). The plotly frames
move the robots (:func:`~.motion.positions`), light the beam each robot is served under while it
is served (:func:`~.motion.serving`, the beam of its node), turn the two beams and the link of a
collision red while it lasts, and move a time cursor over the Gantt charts. The frame times are
:func:`~.animation.frame_times` (every collision gets a frame inside its overlap). Geometry is
that of the matplotlib figures (:func:`~._style.beam_polygon`, :func:`~._style.beam_boundary_segments`,
:func:`~._style.network_limits`); red is used for collisions only.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..instance import Instance
from ..plan import Collision
from ..plan import collisions as find_collisions
from ._style import COLLISION_COLOR, beam_polygon, network_limits, robot_color
from .animation import frame_times
from .motion import Track, charging, positions, serving, tracks
from .page_data import PlanView, _node_label, route_energy, task_rows
from .page_traces import CHARGING_NAME, _gantt_traces, _map_traces, _polys, _segments

if TYPE_CHECKING:  # typing only: plotly loads when a page is made
    import plotly.graph_objects as go

__all__ = [
    "PlanView",
    "plan_figure",
    "task_rows",
    "route_energy",
    "DEFAULT_FRAMES",
    "LIT_COLOR",
    "FIGURE_ID",
    "CHARGING_NAME",
]

#: frames of the time slider (plus one inside every collision)
DEFAULT_FRAMES = 120
#: the fill of a beam in service (gold: no red, which is the collisions')
LIT_COLOR = "#f2b705"
#: robot rows of a Gantt chart that each get a label
MAX_GANTT_LABELS = 15
#: the HTML id of the figure's div (the browser test finds it by this)
FIGURE_ID = "plan-figure"


@dataclass
class _Panel:
    """What one plan's frames need: its tracks, collisions and each node's serving beam."""

    view: PlanView
    tracks: list[Track]
    collisions: list[Collision]
    node_beam: list[tuple[int, int]] | None  # node v (index v; 0 the depot) -> (BS, beam)
    dynamic: list[int]  # indices of the traces the frames change: lit beams, red beams, robots, cursor


def _dynamic(instance: Instance, panel: _Panel, t: float) -> list[dict[str, Any]]:
    """The four changing traces of one panel at time ``t``: lit beams, red beams and links,
    robots, Gantt cursor (as plain dicts: frames stay small)."""
    net, plan = instance.network, panel.view.plan
    xy = positions(panel.tracks, t)
    served = serving(instance, plan, t)
    hot = [c for c in panel.collisions if c.start <= t < c.start + c.overlap]
    hot_nodes = {v for c in hot for v in c.nodes}
    lit: list[np.ndarray] = []
    red: list[np.ndarray] = []
    if net is not None and panel.node_beam is not None:
        for v in served:
            if v > 0:
                b, m = panel.node_beam[int(v)]
                (red if int(v) in hot_nodes else lit).append(beam_polygon(net, b, m))
    lx, ly = _polys(lit)
    rx, ry = _polys(red)
    pts = np.vstack([instance.depot_xy, instance.xy])
    sx, sy = _segments([pts[list(c.nodes)] for c in hot])
    at_charger = charging(instance, plan, t) if instance.chargers else [None] * plan.n_robots
    text = [
        f"robot {k + 1}"
        + (f": serving {_node_label(instance, int(v))}" if v else "")
        + (f": charging at {html.escape(instance.chargers[c].name)}" if c is not None else "")
        for k, (v, c) in enumerate(zip(served, at_charger))
    ]
    edge = [COLLISION_COLOR if int(v) in hot_nodes else "black" for v in served]
    return [
        {"x": lx or [None], "y": ly or [None]},
        {"x": (rx + sx) or [None], "y": (ry + sy) or [None]},
        {
            "x": list(map(float, xy[:, 0])),
            "y": list(map(float, xy[:, 1])),
            "hovertext": text,
            "marker.line.color": edge,
        },
        {"x": [t, t], "y": [0.5, plan.n_robots + 0.5]},
    ]


def _dynamic_traces(instance: Instance, panel: _Panel, t0: float, first: bool) -> list[Any]:
    """The four changing traces at ``t0`` (their frame updates come from :func:`_dynamic`)."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    d = _dynamic(instance, panel, t0)
    K = panel.view.plan.n_robots
    return [
        go.Scatter(
            x=d[0]["x"],
            y=d[0]["y"],
            mode="lines",
            fill="toself",
            fillcolor=LIT_COLOR,
            opacity=0.55,
            line={"color": LIT_COLOR, "width": 1},
            name="beam in service",
            hoverinfo="skip",
            showlegend=first,
        ),
        go.Scatter(
            x=d[1]["x"],
            y=d[1]["y"],
            mode="lines",
            fill="toself",
            fillcolor=COLLISION_COLOR,
            opacity=0.6,
            line={"color": COLLISION_COLOR, "width": 2},
            name="collision now",
            hoverinfo="skip",
            showlegend=first,
        ),
        go.Scatter(
            x=d[2]["x"],
            y=d[2]["y"],
            mode="markers+text",
            text=[str(k + 1) for k in range(K)],
            textfont={"color": "white", "size": 8},
            hovertext=d[2]["hovertext"],
            hoverinfo="text",
            marker={
                "size": 14,
                "color": [robot_color(k) for k in range(K)],
                "line": {"color": d[2]["marker.line.color"], "width": 2},
            },
            name="robots",
            showlegend=first,
        ),
        go.Scatter(
            x=d[3]["x"],
            y=d[3]["y"],
            mode="lines",
            line={"color": "black", "width": 1.5, "dash": "dot"},
            name="now",
            hoverinfo="skip",
            showlegend=False,
        ),
    ]


def plan_figure(instance: Instance, views: Sequence[PlanView], *, frames: int = DEFAULT_FRAMES) -> go.Figure:
    """The figure of the plan page: one column per plan (map above, Gantt chart below), one time
    slider and play button for all (see the module docstring).

    Args:
        views: one or two plans of ``instance`` (e.g. MP-CA and MP-CUA), side by side.
        frames: frames of the slider over ``[e_0, latest return]`` (plus one per collision).

    Returns:
        A :class:`plotly.graph_objects.Figure` with ``frames``; ``figure.layout.meta`` holds, per
        panel, the indices of its robot trace (``robot_traces``) for scripts and tests.
    """
    from plotly.subplots import make_subplots  # lazy: plotly only when a page is made

    if not 1 <= len(views) <= 2:
        raise ValueError(f"report: show one plan or two side by side, got {len(views)}")
    if frames < 2:
        raise ValueError(f"report: frames must be at least 2, got {frames}")
    P = len(views)
    map_px, gantt_px = _heights(max(v.plan.n_robots for v in views))
    fig = make_subplots(
        rows=2,
        cols=P,
        row_heights=[map_px / (map_px + gantt_px), gantt_px / (map_px + gantt_px)],
        vertical_spacing=0.07,
        horizontal_spacing=0.05,
        subplot_titles=[v.summary or v.label for v in views]
        + [f"{v.label}: service intervals" + (" and charging" if v.plan.charges else "") for v in views],
    )
    net = instance.network
    node_beam = None
    if net is not None:
        bs, beam = net.serve(instance.xy)
        node_beam = [(0, 0)] + [(int(b), int(m)) for b, m in zip(bs, beam)]
    e0 = float(instance.depot_window[0])
    panels, all_coll = [], []
    for p, view in enumerate(views):
        coll = find_collisions(instance, view.plan)
        all_coll += coll
        for tr in _map_traces(instance, view, coll, p == 0):
            fig.add_trace(tr, row=1, col=p + 1)
        for tr in _gantt_traces(instance, view, coll, p == 0):
            fig.add_trace(tr, row=2, col=p + 1)
        panel = _Panel(view, tracks(instance, view.plan), coll, node_beam, [])
        for r, tr in enumerate(_dynamic_traces(instance, panel, e0, p == 0)):
            fig.add_trace(tr, row=2 if r == 3 else 1, col=p + 1)
            panel.dynamic.append(len(fig.data) - 1)
        panels.append(panel)
    t_end = max([e0 + 1e-6] + [tr.t[-1] for pn in panels for tr in pn.tracks])
    times = np.unique(frame_times(e0, t_end, all_coll, fps=10.0, duration=(frames - 1) / 10.0, hold=0.0))
    _frames(fig, instance, panels, times)
    _layout(fig, instance, views, panels, e0, t_end)
    return fig


def _frames(fig: go.Figure, instance: Instance, panels: list[_Panel], times: np.ndarray) -> None:
    """One plotly frame per time; the slider and the play / pause buttons."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    frames, steps = [], []
    for t in times:
        name = f"{t:.2f}"
        data, idx = [], []
        for pn in panels:
            data += _dynamic(instance, pn, float(t))
            idx += pn.dynamic
        frames.append(go.Frame(name=name, data=data, traces=idx))
        steps.append(
            {
                "method": "animate",
                "label": f"{t:.1f}",
                "args": [
                    [name],
                    {"mode": "immediate", "frame": {"duration": 0, "redraw": True}, "transition": {"duration": 0}},
                ],
            }
        )
    fig.frames = frames
    play = {"frame": {"duration": 120, "redraw": True}, "fromcurrent": True, "transition": {"duration": 0}}
    pause = {"mode": "immediate", "frame": {"duration": 0, "redraw": False}}
    fig.update_layout(
        updatemenus=[
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.0,
                "y": -0.07,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"r": 10, "t": 10},
                "showactive": False,
                "buttons": [
                    {"label": "▶ play", "method": "animate", "args": [None, play]},
                    {"label": "❚❚ pause", "method": "animate", "args": [[None], pause]},
                ],
            }
        ],
        sliders=[
            {
                "active": 0,
                "x": 0.14,
                "y": -0.07,
                "len": 0.86,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"t": 10},
                "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"size": 13}},
                "steps": steps,
            }
        ],
    )


def _layout(
    fig: go.Figure, instance: Instance, views: Sequence[PlanView], panels: list[_Panel], e0: float, t_end: float
) -> None:
    """Equal-aspect maps without axes clutter, Gantt charts on one time axis, the legend."""
    pts = np.vstack([instance.depot_xy, instance.xy, *(np.reshape(ch.xy, (1, 2)) for ch in instance.chargers)])
    net = instance.network
    xlim, ylim = network_limits(net, np.vstack([pts, *([net.bs_xy] if net is not None else [])]), 0.03)
    for p, view in enumerate(views):
        fig.update_xaxes(range=list(xlim), showgrid=False, zeroline=False, ticksuffix=" m", row=1, col=p + 1)
        fig.update_yaxes(
            range=list(ylim),
            showgrid=False,
            zeroline=False,
            scaleanchor=f"x{'' if p == 0 else p + 1}",
            scaleratio=1,
            ticksuffix=" m",
            row=1,
            col=p + 1,
        )
        K = view.plan.n_robots
        # one time axis: the second Gantt chart's x axis follows the first's (axis number P + 1)
        fig.update_xaxes(
            range=[e0, t_end * 1.01 + 0.5],
            title_text="time (s)",
            row=2,
            col=p + 1,
            matches=f"x{len(views) + 1}" if p > 0 else None,
        )
        every = -(-K // MAX_GANTT_LABELS)  # label every robot, or every 2nd, 3rd … beyond MAX_GANTT_LABELS
        fig.update_yaxes(
            range=[K + 0.7, 0.3],
            tickvals=list(range(1, K + 1, every)),
            ticktext=[f"robot {k}" for k in range(1, K + 1, every)],
            row=2,
            col=p + 1,
        )
    map_px, gantt_px = _heights(max(v.plan.n_robots for v in views))
    height = map_px + gantt_px + 230  # + the legend, titles, slider
    fig.update_layout(
        height=height,
        barmode="overlay",
        template="plotly_white",
        hovermode="closest",
        # t: a legend of two rows (8 robots) stays below the mode bar in the top-right corner
        margin={"l": 60, "r": 20, "t": 120, "b": 110},
        legend={"orientation": "h", "yanchor": "bottom", "y": 1.04, "x": 0.0, "font": {"size": 10}},
        meta={"robot_traces": [pn.dynamic[2] for pn in panels], "frames": len(fig.frames)},
    )


def _heights(robots: int) -> tuple[int, int]:
    """Pixels of the map row and of the Gantt row (about 18 px per robot, at least 180)."""
    return 560, max(180, 18 * robots + 40)
