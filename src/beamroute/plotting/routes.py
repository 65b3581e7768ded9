"""Route maps: the network, depot, numbered nodes, one coloured route per robot (through its
charging stops), the chargers, collisions."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..instance import Instance
from ..plan import Collision, Plan
from ..plan import collisions as find_collisions
from ..solvers.result import Result
from ._draw import draw_depot, draw_nodes, frame_axes
from ._style import CHARGE_COLOR, COLLISION_COLOR, get_ax, robot_color
from .lanes import draw_lanes, route_polyline
from .motion import drawable_charges
from .network import plot_network
from .nodes import plot_nodes  # noqa: F401  (also importable from here)

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["plot_plan", "plot_result", "plot_nodes"]

_SCHEME_NAMES = {"ca": "MP-CA", "cua": "MP-CUA"}


def plot_plan(
    instance: Instance,
    plan: Plan,
    ax: Axes | None = None,
    collisions: Sequence[Collision] | None = None,
    title: str | None = None,
    numbers: bool = True,
    legend: bool = True,
) -> Axes:
    """Draw a plan on its network (the paper's Fig. 2).

    Args:
        instance: the instance the plan serves; without a network only nodes and routes
            are drawn.
        plan: routes and service times.
        ax: Axes to draw on (default: a new figure).
        collisions: collisions to mark; ``None`` computes them with
            :func:`beamroute.plan.collisions`, ``[]`` marks none.
        title: Axes title (default: travel time and number of collisions).
        numbers: write each visit node's number next to it.
        legend: add a legend (robots, depot, collisions).

    On a lane-graph instance the lanes are drawn faintly and each route follows its lane paths
    (:mod:`.lanes`).

    Artists (by ``gid``): ``"route"`` one line per robot (through its chargers when it
    charges), ``"route-arrow"`` direction arrows, ``"nodes"`` the visit nodes, ``"depot"``,
    ``"chargers"`` the chargers (stars; an instance with chargers), ``"collision"`` one red dashed line with a ring
    at both nodes per collision, ``"lanes"``, ``"lane-vertices"``, ``"lane-one-way"`` on a
    lane-graph instance, plus those of :func:`plot_network`.

    Returns:
        The Axes.
    """
    ax = get_ax(ax)
    if instance.network is not None:
        plot_network(instance.network, ax=ax, beams=True, collision_area=True, pairs=False)
    if collisions is None:
        collisions = find_collisions(instance, plan)
    pts_all = np.vstack([instance.depot_xy, instance.xy])  # node i at row i, depot at row 0
    extent = max(float(np.ptp(pts_all, axis=0).max()), 1e-9)
    draw_lanes(ax, instance)
    for k, route in enumerate(plan.routes):
        color = robot_color(k)
        pts = route_polyline(instance, route, k, drawable_charges(instance, plan, k))
        if k < instance.robots and not np.array_equal(instance.robot_start(k), instance.depot_xy):
            # a mixed fleet: robot k starts at its start position
            ax.plot(
                [pts[0, 0]],
                [pts[0, 1]],
                linestyle="none",
                marker="D",
                markersize=7,
                color=color,
                markeredgecolor="black",
                zorder=7,
                gid="robot-start",
            )
        ax.plot(
            pts[:, 0],
            pts[:, 1],
            color=color,
            linewidth=1.8,
            zorder=5,
            gid="route",
            label=f"robot {k + 1} ({len(route)} node{'' if len(route) == 1 else 's'})",
        )
        for a, b in zip(pts[:-1], pts[1:]):
            d = b - a
            if np.hypot(*d) < 0.04 * extent:
                continue
            mid = a + 0.55 * d
            ax.annotate(
                "",
                xy=mid,
                xytext=a + 0.45 * d,
                zorder=5,
                gid="route-arrow",
                arrowprops={
                    "arrowstyle": "-|>",
                    "color": color,
                    "lw": 1.2,
                    "mutation_scale": 10,
                    "shrinkA": 0,
                    "shrinkB": 0,
                },
            )
    draw_nodes(ax, instance, numbers)
    draw_depot(ax, instance)
    if instance.chargers:
        xy = np.array([ch.xy for ch in instance.chargers], dtype=float).reshape(-1, 2)
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            linestyle="none",
            marker="*",
            markersize=13,
            color=CHARGE_COLOR,
            markeredgecolor="white",
            zorder=8,
            gid="chargers",
            label="charger",
        )
    for k, c in enumerate(collisions):
        i, j = c.nodes
        xy = pts_all[[i, j]]
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            color=COLLISION_COLOR,
            linestyle="--",
            linewidth=1.6,
            marker="o",
            markersize=12,
            markerfacecolor="none",
            markeredgewidth=2.0,
            zorder=7,
            gid="collision",
            label=f"collision ({len(collisions)})" if k == 0 else None,
        )
    frame_axes(ax, instance)
    if title is None:
        title = f"travel {plan.travel_time(instance):.2f} s, {len(collisions)} collision(s)"
    ax.set_title(title)
    if legend:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    return ax


def plot_result(instance: Instance, result: Result, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """Draw a solve's plan with :func:`plot_plan`, titled with the scheme, objective, engine and
    status (``"MP-CA: 61.466 s (cpsat, optimal)"``) unless ``title=`` is given.

    Raises:
        ValueError: the result has no plan.

    Returns:
        The Axes.
    """
    if result.plan is None:
        raise ValueError(f"plot_result: no plan to draw (status {result.status.value})")
    name = _SCHEME_NAMES.get(result.scheme, result.scheme)
    obj = "" if result.objective is None else f": {result.objective:.3f} s"
    kwargs.setdefault("title", f"{name}{obj} ({result.solver}, {result.status.value})")
    return plot_plan(instance, result.plan, ax=ax, **kwargs)
