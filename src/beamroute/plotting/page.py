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

from ..charging import Timeline, route_timeline, stays, stop_travel
from ..instance import Instance
from ..network import Network
from ..plan import Collision, Plan, robot_travel
from ..plan import collisions as find_collisions
from ..travel import GraphTravel
from ._style import (
    AREA_FACE,
    BEAM_LINE,
    CELL_EDGE,
    CELL_FACE,
    CHARGE_COLOR,
    COLLISION_COLOR,
    PAIR_COLORS,
    beam_boundary_segments,
    beam_polygon,
    network_limits,
    robot_color,
)
from .animation import frame_times
from .lanes import LANE_COLOR, route_polyline
from .motion import Track, charging, drawable_charges, positions, serving, tracks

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
#: robots with a legend entry each (more: hover a route for its robot)
MAX_LEGEND_ROBOTS = 8
#: robot rows of a Gantt chart that each get a label
MAX_GANTT_LABELS = 15
#: the HTML id of the figure's div (the browser test finds it by this)
FIGURE_ID = "plan-figure"
#: the name of the Gantt charts' trace of charging stops (and its legend entry)
CHARGING_NAME = "charging"


@dataclass(frozen=True)
class PlanView:
    """One plan to show: its label (``MP-CA``), the plan, one summary line, and the per-node rates
    in Mbit/s (``[n]``, ``None`` without a network)."""

    label: str
    plan: Plan
    summary: str = ""
    rate_mbps: np.ndarray | None = None


@dataclass
class _Panel:
    """What one plan's frames need: its tracks, collisions and each node's serving beam."""

    view: PlanView
    tracks: list[Track]
    collisions: list[Collision]
    node_beam: list[tuple[int, int]] | None  # node v (index v; 0 the depot) -> (BS, beam)
    dynamic: list[int]  # indices of the traces the frames change: lit beams, red beams, robots, cursor


def _polys(polys: Sequence[np.ndarray]) -> tuple[list[float | None], list[float | None]]:
    """Closed polygons as one x / y list separated by ``None`` (one plotly trace)."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    for p in polys:
        q = np.vstack([p, p[:1]])
        xs += [*map(float, q[:, 0]), None]
        ys += [*map(float, q[:, 1]), None]
    return xs, ys


def _segments(segs: Sequence[np.ndarray]) -> tuple[list[float | None], list[float | None]]:
    xs: list[float | None] = []
    ys: list[float | None] = []
    for a, b in segs:
        xs += [float(a[0]), float(b[0]), None]
        ys += [float(a[1]), float(b[1]), None]
    return xs, ys


def _network_traces(net: Network, show_legend: bool) -> list[go.Scatter]:
    """Cells, the collision area, the interfering beam pairs (one colour per pair), beam
    boundaries and base stations."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    hexes = [net.hexagon(b) for b in range(net.n_bs)]
    x, y = _polys(hexes)
    out = [
        go.Scatter(
            x=x,
            y=y,
            mode="lines",
            fill="toself",
            fillcolor=CELL_FACE,
            line={"color": CELL_EDGE, "width": 1.2},
            name="cells",
            hoverinfo="skip",
            legendgroup="cells",
            showlegend=show_legend,
        )
    ]
    x, y = _polys(list(net.collision_triangles))
    out.append(
        go.Scatter(
            x=x,
            y=y,
            mode="lines",
            fill="toself",
            fillcolor=AREA_FACE,
            line={"width": 0},
            name="collision area",
            hoverinfo="skip",
            legendgroup="area",
            showlegend=show_legend,
        )
    )
    groups: dict[int, list] = {}
    for k, pair in enumerate(sorted(net.interfering_pairs)):
        groups.setdefault(k % len(PAIR_COLORS), []).append(pair)
    for g, (ci, pairs) in enumerate(sorted(groups.items())):
        x, y = _polys([beam_polygon(net, b, m) for pair in pairs for b, m in pair])
        text = "interfering beam pairs: " + ", ".join(f"BS{b1} m{m1} – BS{b2} m{m2}" for (b1, m1), (b2, m2) in pairs)
        out.append(
            go.Scatter(
                x=x,
                y=y,
                mode="lines",
                fill="toself",
                fillcolor=PAIR_COLORS[ci],
                opacity=0.4,
                line={"color": PAIR_COLORS[ci], "width": 0.6},
                name="interfering beam pairs",
                hoverinfo="text",
                hoveron="fills",
                text=text,
                legendgroup="pairs",
                showlegend=show_legend and g == 0,
            )
        )
    x, y = _segments(list(beam_boundary_segments(net)))
    out.append(
        go.Scatter(
            x=x,
            y=y,
            mode="lines",
            line={"color": BEAM_LINE, "width": 0.6},
            name="beam boundaries",
            hoverinfo="skip",
            showlegend=False,
        )
    )
    out.append(
        go.Scatter(
            x=net.bs_xy[:, 0],
            y=net.bs_xy[:, 1],
            mode="markers+text",
            name="base stations",
            marker={"symbol": "triangle-up", "size": 11, "color": "black", "line": {"color": "white", "width": 1}},
            text=[f"BS {b}" for b in range(net.n_bs)],
            textposition="bottom center",
            textfont={"size": 9},
            hoverinfo="text",
            legendgroup="bs",
            showlegend=show_legend,
        )
    )
    return out


def route_energy(instance: Instance, plan: Plan, k: int) -> Timeline | None:
    """Robot ``k``'s :func:`~beamroute.charging.route_timeline` (its energy and charges) when the
    robot has a battery or charges and the route can be timed; ``None`` otherwise."""
    cs = drawable_charges(instance, plan, k)
    battery = instance.batteries[k] if instance.batteries is not None and k < len(instance.batteries) else None
    route = plan.routes[k]
    if (battery is None and not cs) or k >= instance.robots or not all(1 <= v <= instance.n for v in route):
        return None
    try:
        return route_timeline(instance, k, route, plan.start[k], cs)
    except ValueError:
        return None


def task_rows(instance: Instance, view: PlanView) -> list[dict[str, Any]]:
    """One row per visit node: window (s), arrival (the motion model's: leave the previous stop
    when its service ends — or its charge, when the robot charges on the way — and drive there;
    s) and service start (s), robot (1-based), rate (Mbit/s, ``None`` without a network), whether
    it collides, and the energy on arrival (Wh, ``None`` for a robot without a battery)."""
    colliding = {v for c in find_collisions(instance, view.plan) for v in c.nodes}
    rows: dict[int, dict[str, Any]] = {}
    for k, (route, start) in enumerate(zip(view.plan.routes, view.plan.start)):
        tl = route_energy(instance, view.plan, k)
        energy = [None if tl is None or not np.isfinite(e) else float(e) for e in (tl.energy if tl else route)]
        for v, s, arrive, e in zip(route, start, _arrivals(instance, view.plan, k), energy):
            rows[v] = {
                "node": v,
                "window": tuple(float(t) for t in instance.windows[v - 1]),
                "arrival": min(arrive, float(s)),
                "start": float(s),
                "robot": k + 1,
                "rate_mbps": None if view.rate_mbps is None else float(view.rate_mbps[v - 1]),
                "collides": v in colliding,
                "energy_wh": e,
            }
    return [rows[v] for v in sorted(rows)]


def _arrivals(instance: Instance, plan: Plan, k: int) -> list[float]:
    """When robot ``k`` reaches each node of its route in the motion model (s): it leaves a stop
    when its service (or charge) ends and drives its travel time to the next."""
    cs = drawable_charges(instance, plan, k)
    T = stop_travel(instance, k) if cs else robot_travel(instance, k)  # a mixed fleet: robot k's
    w = instance.all_service
    prev, depart = 0, float(instance.depot_window[0])
    starts = iter(plan.start[k])
    out = []
    for stop, charge in stays(instance, plan.routes[k], cs):
        arrive = depart + float(T[prev, stop])
        if charge is None:
            out.append(arrive)
            depart = float(next(starts)) + float(w[stop])
        else:
            depart = float(charge.end)
        prev = stop
    return out


def _node_label(instance: Instance, v: int) -> str:
    """``node v`` and its task or vertex name (HTML-escaped: hover texts are HTML)."""
    name = instance.task_label(v) if 1 <= v <= instance.n else ""
    return f"node {v}" + (f" · {html.escape(name)}" if name else "")


def _node_hover(instance: Instance, rows: list[dict[str, Any]]) -> list[str]:
    by_node = {r["node"]: r for r in rows}
    out = []
    for v in range(1, instance.n + 1):
        r = by_node.get(v)
        if r is None:
            why = "dropped (optional)" if instance.optional[v] else "not served"
            out.append(f"{_node_label(instance, v)}: {why}")
            continue
        rate = "" if r["rate_mbps"] is None else f"<br>rate {r['rate_mbps']:.1f} Mbit/s"
        energy = "" if r["energy_wh"] is None else f"<br>energy on arrival {r['energy_wh']:.1f} Wh"
        out.append(
            f"{_node_label(instance, v)} (robot {r['robot']})<br>"
            f"window [{r['window'][0]:g}, {r['window'][1]:g}] s<br>"
            f"arrival {r['arrival']:.2f} s, service {r['start']:.2f} s{rate}{energy}"
            + ("<br><b>collides</b>" if r["collides"] else "")
        )
    return out


def _map_traces(instance: Instance, view: PlanView, collisions: list[Collision], first: bool) -> list[go.Scatter]:
    """The static map of one plan: network, routes, nodes, depot, collisions."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    out: list[go.Scatter] = _network_traces(instance.network, first) if instance.network is not None else []
    model = instance.travel_model
    if isinstance(model, GraphTravel):  # a floor's lanes, faint (as plot_plan draws them)
        x, y = _segments(list(model.graph.xy[model.graph.lanes]))
        out.append(
            go.Scatter(
                x=x,
                y=y,
                mode="lines",
                line={"color": LANE_COLOR, "width": 3},
                opacity=0.25,
                name="lanes",
                hoverinfo="skip",
                showlegend=first,
            )
        )
    pts = np.vstack([instance.depot_xy, instance.xy])
    for k, route in enumerate(view.plan.routes):
        # along the lanes on a floor, else straight from stop to stop; through its chargers
        seq = route_polyline(instance, route, k, drawable_charges(instance, view.plan, k))
        hover = _route_hover(instance, view.plan, k)
        out.append(
            go.Scatter(
                x=seq[:, 0],
                y=seq[:, 1],
                mode="lines",
                line={"color": robot_color(k), "width": 1.6},
                opacity=0.7,
                name=f"robot {k + 1} route",
                legendgroup=f"robot{k}",
                hoverinfo="name" if hover is None else "text",
                hovertext=None if hover is None else [hover] * len(seq),
                showlegend=first and view.plan.n_robots <= MAX_LEGEND_ROBOTS,
            )
        )
    rows = task_rows(instance, view)
    out.append(
        go.Scatter(
            x=instance.xy[:, 0],
            y=instance.xy[:, 1],
            mode="markers",
            name="visit nodes",
            marker={
                "size": 7 if instance.n <= 100 else 5 if instance.n <= 400 else 4,
                "color": "white",
                "line": {"color": "black", "width": 1 if instance.n <= 400 else 0.6},
            },
            hovertext=_node_hover(instance, rows),
            hoverinfo="text",
            showlegend=first,
        )
    )
    if instance.chargers:
        out.append(_charger_trace(instance, view.plan, first))
    out.append(
        go.Scatter(
            x=[instance.depot_xy[0]],
            y=[instance.depot_xy[1]],
            mode="markers",
            name="depot",
            marker={"symbol": "square", "size": 10, "color": "black"},
            hoverinfo="name",
            showlegend=first,
        )
    )
    x, y = _segments([pts[list(c.nodes)] for c in collisions])
    out.append(
        go.Scatter(
            x=x or [None],
            y=y or [None],
            mode="lines+markers",
            name="collision",
            line={"color": COLLISION_COLOR, "width": 1.6, "dash": "dash"},
            marker={"size": 12, "color": "rgba(0,0,0,0)", "line": {"color": COLLISION_COLOR, "width": 2}},
            hoverinfo="name",
            legendgroup="collision",
            showlegend=first,
        )
    )
    return out


def _route_hover(instance: Instance, plan: Plan, k: int) -> str | None:
    """A route's hover with its battery: the energy at the start, at its lowest and on return,
    and its charging stops; ``None`` (the route's name only) for a robot without either."""
    tl = route_energy(instance, plan, k)
    if tl is None:
        return None
    lines = [f"robot {k + 1} route"]
    battery = instance.batteries[k] if instance.batteries is not None else None
    if battery is not None and tl.low is not None:
        lines.append(
            f"energy {battery.initial_wh:.1f} Wh at the start, {tl.back_energy:.1f} Wh on return "
            f"(reserve {battery.reserve_wh:g} Wh)"
        )
        lines.append(f"lowest {tl.low[0]:.1f} Wh at {html.escape(tl.low[1])}")
    for c in tl.charges:
        name = html.escape(instance.chargers[c.charger].name)
        lines.append(f"charging at {name}: [{c.start:.2f}, {c.end:.2f}) s, +{c.wh:.1f} Wh")
    return "<br>".join(lines)


def _charger_trace(instance: Instance, plan: Plan, first: bool) -> go.Scatter:
    """The chargers as stars, their power, capacity and the plan's charges there in the hover."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    text = []
    for c, ch in enumerate(instance.chargers):
        n_charges = sum(x.charger == c for k in range(plan.n_robots) for x in drawable_charges(instance, plan, k))
        text.append(
            f"charger {html.escape(ch.name)}: {ch.rate_w:g} W, {ch.capacity} robot(s) at once<br>"
            f"{n_charges} charging stop(s) in this plan"
        )
    xy = np.array([ch.xy for ch in instance.chargers], dtype=float).reshape(-1, 2)
    return go.Scatter(
        x=xy[:, 0],
        y=xy[:, 1],
        mode="markers",
        name="chargers",
        marker={"symbol": "star", "size": 14, "color": CHARGE_COLOR, "line": {"color": "white", "width": 1}},
        hovertext=text,
        hoverinfo="text",
        legendgroup="chargers",
        showlegend=first,
    )


def _charging_trace(instance: Instance, plan: Plan, first: bool) -> go.Bar | None:
    """One striped bar per charging stop on its robot's row (``None``: the plan has none)."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    ys, base, dur, text = [], [], [], []
    for k in range(plan.n_robots):
        for c in drawable_charges(instance, plan, k):
            ys.append(k + 1)
            base.append(float(c.start))
            dur.append(float(c.end - c.start))
            text.append(
                f"robot {k + 1} charging at {html.escape(instance.chargers[c.charger].name)}: "
                f"[{c.start:.2f}, {c.end:.2f}) s, +{c.wh:.1f} Wh"
            )
    if not ys:
        return None
    return go.Bar(
        orientation="h",
        y=ys,
        base=base,
        x=dur,
        width=0.6,
        marker={"color": CHARGE_COLOR, "pattern": {"shape": "/", "fgcolor": "white", "solidity": 0.3}},
        name=CHARGING_NAME,
        legendgroup="chargers",
        showlegend=first,
        text=[CHARGING_NAME] * len(ys),
        textposition="inside",
        insidetextanchor="middle",
        textfont={"color": "white", "size": 9},
        hovertext=text,
        hoverinfo="text",
    )


def _gantt_traces(instance: Instance, view: PlanView, collisions: list[Collision], first: bool) -> list[go.Bar]:
    """Service bars per robot (row k), collisions as red bars on both robots' rows."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    w = instance.all_service
    out = []
    for k, (route, start) in enumerate(zip(view.plan.routes, view.plan.start)):
        out.append(
            go.Bar(
                orientation="h",
                y=[k + 1] * len(route),
                base=list(map(float, start)),
                x=[float(w[v]) for v in route],
                width=0.6,
                marker={"color": robot_color(k)},
                name=f"robot {k + 1}",
                legendgroup=f"robot{k}",
                showlegend=False,
                hovertext=[
                    f"robot {k + 1}, {_node_label(instance, v)}: [{s:.2f}, {s + w[v]:.2f}) s"
                    for v, s in zip(route, start)
                ],
                hoverinfo="text",
            )
        )
    charging_bars = _charging_trace(instance, view.plan, first)
    if charging_bars is not None:
        out.append(charging_bars)
    ys, base, dur, text = [], [], [], []
    for c in collisions:
        for r in c.robots:
            ys.append(r)
            base.append(c.start)
            dur.append(c.overlap)
            text.append(f"collision {c.nodes[0]}–{c.nodes[1]}: {c.overlap:.2f} s from {c.start:.2f} s")
    out.append(
        go.Bar(
            orientation="h",
            y=ys,
            base=base,
            x=dur,
            width=0.9,
            marker={"color": COLLISION_COLOR},
            opacity=0.75,
            name="collision",
            legendgroup="collision",
            showlegend=False,
            hovertext=text,
            hoverinfo="text",
        )
    )
    return out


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
