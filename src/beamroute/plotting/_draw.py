"""Pieces shared by the map figures: nodes, depot, axes limits."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..instance import Instance
from ._style import network_limits

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["draw_depot", "draw_nodes", "frame_axes"]


def draw_depot(ax: Axes, instance: Instance) -> None:
    x, y = instance.depot_xy
    ax.plot(
        [x],
        [y],
        linestyle="none",
        marker="s",
        markersize=9,
        markerfacecolor="black",
        markeredgecolor="white",
        zorder=8,
        gid="depot",
        label="depot",
    )


def draw_nodes(ax: Axes, instance: Instance, numbers: bool, size: float = 34) -> None:
    ax.scatter(
        instance.xy[:, 0],
        instance.xy[:, 1],
        s=size,
        facecolors="white",
        edgecolors="black",
        linewidths=0.9,
        zorder=6,
        gid="nodes",
        label="visit node",
    )
    if numbers:
        for i, (x, y) in enumerate(instance.xy, start=1):
            ax.annotate(
                str(i), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7, zorder=9, gid="node-label"
            )


def frame_axes(ax: Axes, instance: Instance) -> None:
    chargers = [np.reshape(ch.xy, (1, 2)) for ch in instance.chargers]
    xlim, ylim = network_limits(instance.network, np.vstack([instance.xy, instance.depot_xy, *chargers]))
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
