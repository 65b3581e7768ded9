"""A Gantt chart of every robot's service intervals, with colliding conflict pairs marked and
charging stops drawn."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..instance import Instance
from ..plan import Collision, Plan
from ..plan import collisions as find_collisions
from ._style import CHARGE_COLOR, COLLISION_COLOR, get_ax, robot_color
from .motion import drawable_charges

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["plot_timeline"]


def plot_timeline(
    instance: Instance,
    plan: Plan,
    ax: Axes | None = None,
    collisions: Sequence[Collision] | None = None,
    title: str | None = None,
    labels: bool = True,
) -> Axes:
    """Service intervals ``[t_i, t_i + w_i)`` of every robot on one time axis.

    Robot ``k`` is row ``k`` (robot 1 on top); a thin line spans its time away from the depot.
    Every collision (a conflict pair whose intervals overlap) gets a red box over the overlap,
    spanning the two robots' rows, and the pair's node numbers. A charging stop is a hatched dark
    bar on its robot's row, labelled ``charging`` in the legend.

    Args:
        collisions: as in :func:`plot_plan` (``None``: computed, ``[]``: none marked).
        labels: write the node number in each service bar.

    Artists (by ``gid``): ``"service"`` one bar collection per robot (one bar per node),
    ``"away"`` one line per robot, ``"collision"`` one rectangle per collision, ``"charging"``
    one bar collection per robot that charges (one bar per charge).

    Returns:
        The Axes.
    """
    from matplotlib.patches import Rectangle  # lazy: matplotlib only when drawing

    ax = get_ax(ax, figsize=(8.0, 1.2 + 0.55 * max(plan.n_robots, 1)))
    if collisions is None:
        collisions = find_collisions(instance, plan)
    w = instance.all_service
    e0 = float(instance.depot_window[0])
    for k, (route, start, ret) in enumerate(zip(plan.routes, plan.start, plan.returns)):
        y = k + 1
        color = robot_color(k)
        ax.plot([e0, ret], [y, y], color=color, linewidth=1.0, alpha=0.7, zorder=1, gid="away")
        bars = [(s, w[v]) for v, s in zip(route, start)]
        ax.broken_barh(
            bars,
            (y - 0.32, 0.64),
            facecolors=color,
            edgecolors="black",
            linewidth=0.6,
            alpha=0.85,
            zorder=2,
            gid="service",
        )
        if labels:
            for v, s in zip(route, start):
                ax.text(
                    s + w[v] / 2.0,
                    y,
                    str(v),
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="white",
                    zorder=3,
                    gid="service-label",
                )
    labelled = False
    for k in range(plan.n_robots):
        charges = drawable_charges(instance, plan, k)
        if not charges:
            continue
        ax.broken_barh(
            [(c.start, c.end - c.start) for c in charges],
            (k + 1 - 0.32, 0.64),
            facecolors=CHARGE_COLOR,
            edgecolors="white",
            hatch="///",
            linewidth=0.6,
            alpha=0.85,
            zorder=2,
            gid="charging",
            label=None if labelled else "charging",
        )
        labelled = True
    for c in collisions:
        rows = sorted(c.robots)
        y0 = rows[0] - 0.45
        ax.add_patch(
            Rectangle(
                (c.start, y0),
                c.overlap,
                rows[1] - rows[0] + 0.9,
                facecolor=COLLISION_COLOR,
                alpha=0.3,
                edgecolor=COLLISION_COLOR,
                linewidth=1.4,
                zorder=4,
                gid="collision",
            )
        )
        ax.text(
            c.start + c.overlap / 2.0,
            y0 - 0.05,
            f"{c.nodes[0]}–{c.nodes[1]}",
            ha="center",
            va="top",
            fontsize=7,
            color=COLLISION_COLOR,
            zorder=5,
            gid="collision-label",
        )
    ax.set_yticks(range(1, plan.n_robots + 1), [f"robot {k}" for k in range(1, plan.n_robots + 1)])
    ax.set_ylim(plan.n_robots + 0.8, 0.2)
    ax.set_xlim(e0, max(plan.makespan(), e0 + 1e-9) * 1.01 + 0.5)
    ax.set_xlabel("time (s)")
    ax.grid(axis="x", alpha=0.3)
    if labelled:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    if title is None:
        title = f"service intervals, {len(collisions)} collision(s)"
    ax.set_title(title)
    return ax
