"""The floor's lane graph under a plan, and the polylines robots drive along it.

On an instance with the ``graph`` travel model the route maps and animations draw every lane
faintly (``gid="lanes"``) with its vertices (``gid="lane-vertices"``), and each robot's route
along its lane paths (:func:`route_polyline`, the legs of :mod:`beamroute.formats.legs`); on other
instances nothing is added and routes stay straight from stop to stop.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ..battery import Charge
from ..formats.legs import route_legs
from ..instance import Instance
from ..travel import GraphTravel

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["draw_lanes", "route_polyline", "LANE_COLOR"]

LANE_COLOR = "#3f6e9e"


def draw_lanes(ax: Axes, instance: Instance) -> bool:
    """Draw the lane graph of ``instance`` faintly (lanes, one-way ones with a small arrow head,
    and vertices); ``False`` (nothing drawn) without a graph travel model."""
    from matplotlib.collections import LineCollection  # lazy: matplotlib only when drawing

    model = instance.travel_model
    if not isinstance(model, GraphTravel):
        return False
    g = model.graph
    seg = g.xy[g.lanes]  # [L, 2, 2]
    ax.add_collection(
        LineCollection(seg, colors=LANE_COLOR, linewidths=3.0, alpha=0.22, zorder=1.5, gid="lanes", label="lane")
    )
    pairs = {(int(u), int(v)) for u, v in g.lanes}
    one_way = [k for k, (u, v) in enumerate(g.lanes) if (int(v), int(u)) not in pairs]
    for k in one_way:
        a, b = g.xy[g.lanes[k]]
        ax.annotate(
            "",
            xy=a + 0.6 * (b - a),
            xytext=a + 0.4 * (b - a),
            zorder=1.6,
            gid="lane-one-way",
            arrowprops={
                "arrowstyle": "-|>",
                "color": LANE_COLOR,
                "lw": 0.8,
                "alpha": 0.7,
                "mutation_scale": 7,
                "shrinkA": 0,
                "shrinkB": 0,
            },
        )
    ax.scatter(g.xy[:, 0], g.xy[:, 1], s=6, color=LANE_COLOR, alpha=0.6, zorder=1.7, gid="lane-vertices", linewidths=0)
    return True


def route_polyline(
    instance: Instance,
    route: tuple[int, ...] | list[int],
    robot: int | None = None,
    charges: Sequence[Charge] = (),
) -> np.ndarray:
    """``[P, 2]``, metres: the way a robot drives ``depot → route → depot`` — along its lane paths
    on a graph instance, else straight between the stops (the depot alone for an empty route);
    ``robot`` (0-based) starts at its own start (a mixed fleet); through the chargers of its
    ``charges`` (:func:`~beamroute.formats.legs.route_legs`)."""
    legs = route_legs(instance, route, robot=robot, charges=charges)
    if not legs:
        return np.asarray(instance.depot_xy, dtype=float).reshape(1, 2)
    return np.vstack([legs[0].xy[:1], *(lg.xy[1:] for lg in legs)])
