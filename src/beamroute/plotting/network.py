"""The system-model figure: cells, BSs, beams, collision area, interfering pairs (paper Fig. 1a)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..network import Network
from ._style import (
    AREA_FACE,
    BEAM_LINE,
    CELL_EDGE,
    CELL_FACE,
    PAIR_COLORS,
    beam_boundary_segments,
    beam_polygon,
    get_ax,
    network_limits,
)

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["plot_network"]


def plot_network(
    network: Network,
    ax: Axes | None = None,
    beams: bool = True,
    collision_area: bool = True,
    pairs: bool = True,
    labels: bool = True,
) -> Axes:
    """Draw the mmWave network (SPEC §1).

    Args:
        network: the network to draw.
        ax: Axes to draw on (default: a new figure).
        beams: draw every beam boundary (thin grey lines from each BS to its cell border).
        collision_area: shade the collision area (the triangles ``(BS, P, Q)`` of every shared
            edge ``PQ``; the paper's "coloured hexagon").
        pairs: fill the two beams of every mutually interfering pair in one colour per pair.
        labels: write ``BS b`` next to each BS and ``m<b>,<m>`` (BS, beam; 0-based as in
            :class:`~beamroute.network.Network`) in each paired beam.

    Artists carry a ``gid`` so that they can be found again: ``"cell"`` (one polygon per cell),
    ``"collision-area"`` (one polygon per triangle), ``"pair"`` (two polygons per pair),
    ``"beam-boundaries"`` (one line collection), ``"bs"`` (one marker line).

    Returns:
        The Axes.
    """
    from matplotlib.collections import LineCollection  # lazy: matplotlib only when drawing
    from matplotlib.patches import Polygon  # lazy: matplotlib only when drawing

    ax = get_ax(ax)
    for b in range(network.n_bs):
        ax.add_patch(
            Polygon(
                network.hexagon(b),
                closed=True,
                facecolor=CELL_FACE,
                edgecolor=CELL_EDGE,
                linewidth=1.2,
                zorder=0.5,
                gid="cell",
            )
        )
    if collision_area:
        for k, tri in enumerate(network.collision_triangles):
            ax.add_patch(
                Polygon(
                    tri,
                    closed=True,
                    facecolor=AREA_FACE,
                    edgecolor="none",
                    zorder=0.8,
                    gid="collision-area",
                    label="collision area" if k == 0 else None,
                )
            )
    if pairs:
        for k, pair in enumerate(sorted(network.interfering_pairs)):
            color = PAIR_COLORS[k % len(PAIR_COLORS)]
            for b, m in pair:
                poly = beam_polygon(network, b, m)
                ax.add_patch(
                    Polygon(
                        poly,
                        closed=True,
                        facecolor=color,
                        alpha=0.55,
                        edgecolor=color,
                        linewidth=0.8,
                        zorder=1.0,
                        gid="pair",
                    )
                )
                if labels:
                    cx, cy = poly.mean(axis=0)
                    ax.text(cx, cy, f"m{b},{m}", ha="center", va="center", fontsize=6, zorder=1.1, gid="pair-label")
    if beams:
        ax.add_collection(
            LineCollection(
                list(beam_boundary_segments(network)),
                colors=BEAM_LINE,
                linewidths=0.6,
                zorder=1.2,
                gid="beam-boundaries",
            )
        )
    # cell borders on top of the fills
    for b in range(network.n_bs):
        ax.add_patch(
            Polygon(
                network.hexagon(b),
                closed=True,
                fill=False,
                edgecolor=CELL_EDGE,
                linewidth=1.2,
                zorder=1.4,
                gid="cell-border",
            )
        )
    ax.plot(
        network.bs_xy[:, 0],
        network.bs_xy[:, 1],
        linestyle="none",
        marker="^",
        markersize=9,
        markerfacecolor="black",
        markeredgecolor="white",
        zorder=4,
        gid="bs",
        label="base station",
    )
    if labels:
        for b, (x, y) in enumerate(network.bs_xy):
            ax.annotate(
                f"BS {b}",
                (x, y),
                xytext=(0, -13),
                textcoords="offset points",
                ha="center",
                fontsize=8,
                zorder=4,
                gid="bs-label",
            )
    xlim, ylim = network_limits(network, network.bs_xy)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax
