"""The static traces of the plan figure (:mod:`.page`), one plan at a time: its map (row 1:
cells, the collision area, the interfering beam pairs, beam boundaries, base stations, a
floor's lanes, each robot's route, the visit nodes, chargers, depot and collisions) and its
Gantt chart (row 2: service intervals, charging stops, collisions), with their hover texts.

Split from :mod:`.page` (which re-exports :data:`CHARGING_NAME`): :mod:`.page` adds the traces
its frames change and the slider.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..instance import Instance
from ..network import Network
from ..plan import Collision, Plan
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
    robot_color,
)
from .lanes import LANE_COLOR, route_polyline
from .motion import drawable_charges
from .page_data import PlanView, _node_hover, _node_label, _route_hover, task_rows

if TYPE_CHECKING:  # typing only: plotly loads when a page is made
    import plotly.graph_objects as go

__all__ = ["CHARGING_NAME"]

#: robots with a legend entry each (more: hover a route for its robot)
MAX_LEGEND_ROBOTS = 8
#: the name of the Gantt charts' trace of charging stops (and its legend entry)
CHARGING_NAME = "charging"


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
