"""Shared colours, the ``ax=None`` helper and beam geometry for the plotting package.

Red is reserved for collisions: no other element of any figure is drawn in red, so that a
red pixel in a frame means a collision (the image tests rely on this).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..network import SQRT3, Network

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = [
    "ROBOT_COLORS",
    "PAIR_COLORS",
    "COLLISION_COLOR",
    "CHARGE_COLOR",
    "robot_color",
    "get_ax",
    "beam_polygon",
    "beam_boundary_segments",
]

#: Robot colours (tab10 without its red and grey).
ROBOT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
#: Colours of the mutually interfering beam pairs (no reds).
PAIR_COLORS = (
    "#4c72b0",
    "#55a868",
    "#8172b2",
    "#ccb974",
    "#64b5cd",
    "#937860",
    "#da8bc3",
    "#8c8c8c",
    "#2ca02c",
    "#17becf",
    "#bcbd22",
    "#9467bd",
)
#: The collision colour, used for nothing else.
COLLISION_COLOR = "#e00000"
#: Chargers and charging stops (dark slate: none of the robots' colours, no red).
CHARGE_COLOR = "#2f4f4f"
CELL_FACE = "#f4f4f4"
CELL_EDGE = "#404040"
AREA_FACE = "#fdf0c4"  # the collision area ("coloured hexagon" of the paper)
BEAM_LINE = "#b0b0b0"


def robot_color(k: int) -> str:
    """Colour of robot ``k`` (0-based)."""
    return ROBOT_COLORS[k % len(ROBOT_COLORS)]


def get_ax(ax: Axes | None = None, figsize: tuple[float, float] = (6.4, 5.6)) -> Axes:
    """``ax`` itself, or the Axes of a new pyplot figure (so that notebooks show it)."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _hex_radius(network: Network, angle: np.ndarray) -> np.ndarray:
    """Distance from a BS to its hexagon's border along azimuth ``angle`` (radians)."""
    step = math.pi / 3.0  # edge normals at k·60°
    off = angle - np.round(angle / step) * step
    return network.cell_side * SQRT3 / 2.0 / np.cos(off)


def _border_point(network: Network, b: int, angle: float) -> np.ndarray:
    r = float(_hex_radius(network, np.asarray(angle)))
    return network.bs_xy[b] + r * np.array([math.cos(angle), math.sin(angle)])


def beam_polygon(network: Network, b: int, m: int) -> np.ndarray:
    """``[P, 2]``, metres: the sector of beam ``m`` of BS ``b`` clipped to cell ``b``."""
    width = network.beam_width
    a0, a1 = m * width, (m + 1) * width
    pts = [network.bs_xy[b], _border_point(network, b, a0)]
    # hexagon vertices (azimuth 30° + k·60°) strictly inside the sector
    first = math.ceil((a0 - math.pi / 6.0) / (math.pi / 3.0) + 1e-9)
    k = first
    while True:
        a = math.pi / 6.0 + k * math.pi / 3.0
        if a >= a1 - 1e-9:
            break
        pts.append(network.bs_xy[b] + network.cell_side * np.array([math.cos(a), math.sin(a)]))
        k += 1
    pts.append(_border_point(network, b, a1))
    return np.array(pts)


def beam_boundary_segments(network: Network) -> np.ndarray:
    """``[B·M, 2, 2]``, metres: every beam boundary, from its BS to the cell border."""
    segs = []
    for b in range(network.n_bs):
        for m in range(network.beams):
            segs.append([network.bs_xy[b], _border_point(network, b, m * network.beam_width)])
    return np.array(segs).reshape(-1, 2, 2)


def network_limits(
    network: Network | None, xy: np.ndarray, margin: float = 0.06
) -> tuple[tuple[float, float], tuple[float, float]]:
    """``(xlim, ylim)`` covering every cell (or the given points), with a margin."""
    pts = [np.atleast_2d(xy)]
    if network is not None:
        pts += [network.hexagon(b) for b in range(network.n_bs)]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = margin * max(float((hi - lo).max()), 1.0)
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)
