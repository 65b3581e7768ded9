"""The travel–throughput front of one instance (``beamroute pareto``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ._style import get_ax

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["plot_front", "plot_mean_fronts"]

_MARKED = {"MP-CUA": ("s", "#1f77b4", (6, -12)), "MP-CA": ("D", "#ff7f0e", (6, 6))}


def plot_front(
    travel: Sequence[float],
    rate: Sequence[float],
    labels: Sequence[str],
    front: Sequence[bool],
    ax: Axes | None = None,
    title: str | None = None,
    interval: Sequence[tuple[float, float]] | None = None,
) -> Axes:
    """Every plan as a point (travel time s, mean rate Mbit/s), the non-dominated ones joined
    as a step line, MP-CUA and MP-CA marked and labelled; ``interval``: per point the 95 %
    interval ``(low, high)`` of its rate, drawn as an error bar."""
    ax = get_ax(ax, figsize=(6.4, 4.4))
    x, y = np.asarray(travel, dtype=float), np.asarray(rate, dtype=float)
    on = np.asarray(front, dtype=bool)
    if interval is not None:
        lo, hi = np.asarray(interval, dtype=float).reshape(-1, 2).T
        ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="none", ecolor="#9a9a9a", elinewidth=0.8, capsize=2, zorder=1)
    ax.scatter(x[~on], y[~on], s=18, color="#b0b0b0", label="dominated", zorder=2)
    order = np.argsort(x[on], kind="stable")
    ax.step(x[on][order], y[on][order], where="post", color="#2ca02c", lw=1.2, zorder=3)
    ax.scatter(x[on], y[on], s=26, color="#2ca02c", label="front", zorder=4)
    for lab, (marker, color, offset) in _MARKED.items():
        hit = [k for k, name in enumerate(labels) if name == lab]
        if hit:
            k = hit[0]
            ax.scatter(
                [x[k]], [y[k]], s=70, marker=marker, facecolor="none", edgecolor=color, lw=1.6, label=lab, zorder=5
            )
            ax.annotate(lab, (x[k], y[k]), textcoords="offset points", xytext=offset, fontsize=8, color=color)
    ax.set_xlabel("travel time (s)")
    ax.set_ylabel("mean rate (Mbit/s)")
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return ax


def plot_mean_fronts(curves: Mapping[str, tuple[Sequence[float], Sequence[float]]], ax: Axes | None = None) -> Axes:
    """One step line per label: mean extra travel (%) against mean rate gain over MP-CUA (%)
    (``reproduce --pareto``)."""
    ax = get_ax(ax, figsize=(6.4, 4.4))
    colors = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
    for k, (label, (x, y)) in enumerate(curves.items()):
        xs, ys = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        order = np.argsort(xs, kind="stable")
        ax.step(
            xs[order], ys[order], where="post", marker="o", ms=3, lw=1.2, color=colors[k % len(colors)], label=label
        )
    ax.set_xlabel("mean extra travel over MP-CUA (%)")
    ax.set_ylabel("mean rate gain over MP-CUA (%)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return ax
