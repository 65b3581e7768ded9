"""The node distribution of an instance (the paper's Fig. 3)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..instance import Instance
from ._draw import draw_depot, draw_nodes, frame_axes
from ._style import get_ax
from .network import plot_network

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["plot_nodes"]


def plot_nodes(instance: Instance, ax: Axes | None = None, numbers: bool = False, title: str | None = None) -> Axes:
    """The node distribution of an instance (the paper's Fig. 3): cells, collision area, nodes, depot.

    Artists (by ``gid``): ``"nodes"`` (one scatter of all visit nodes), ``"depot"``, and those of
    :func:`plot_network` (without beams or pairs).

    Returns:
        The Axes.
    """
    ax = get_ax(ax)
    if instance.network is not None:
        plot_network(instance.network, ax=ax, beams=False, collision_area=True, pairs=False)
    draw_nodes(ax, instance, numbers, size=22)
    draw_depot(ax, instance)
    frame_axes(ax, instance)
    ax.set_title(title if title is not None else f"{instance.n} visit nodes")
    return ax
