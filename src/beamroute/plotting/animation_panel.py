"""One plan's panel of an animation frame (:class:`~beamroute.plotting.animation.PlanAnimator`):
the static background (network, lanes, routes, nodes, depot) drawn once, and the artists that
change per frame — robots, lit beams and their links, served nodes, collisions flashing red,
the status and alarm lines.
"""

from __future__ import annotations

import numpy as np

from ..instance import Instance
from ..plan import Plan
from ..plan import collisions as find_collisions
from ._style import COLLISION_COLOR, beam_polygon, network_limits, robot_color
from .lanes import draw_lanes, route_polyline
from .motion import positions, served_by, serving, tracks
from .network import plot_network


class _Panel:
    """One plan on one Axes: static background plus the artists that change per frame."""

    def __init__(self, ax, instance: Instance, plan: Plan, label: str, rate_mbps: np.ndarray | None):
        from matplotlib.colors import to_rgba  # lazy: matplotlib only when drawing
        from matplotlib.patches import Polygon  # lazy: matplotlib only when drawing

        self.instance, self.plan, self.label = instance, plan, label
        self.tracks = tracks(instance, plan)
        self.collisions = find_collisions(instance, plan)
        self.rate_mbps = rate_mbps
        net = instance.network
        self.ax = ax
        if net is not None:
            plot_network(net, ax=ax, beams=True, collision_area=True, pairs=False, labels=False)
            bs, beam = net.serve(instance.xy)
            self.node_bs, self.node_beam = np.r_[0, bs], np.r_[0, beam]  # node v at index v
        pts = np.vstack([instance.depot_xy, instance.xy])
        self.pts = pts
        draw_lanes(ax, instance)
        for k, route in enumerate(plan.routes):
            seq = route_polyline(instance, route, k)
            ax.plot(
                seq[:, 0],
                seq[:, 1],
                color=robot_color(k),
                linewidth=1.1,
                alpha=0.45,
                zorder=3,
                gid="route",
                label=f"robot {k + 1}",
            )
        rob = plan.robot_of(instance.n)[1:]
        self.white = np.array(to_rgba("white"))
        self.node_color = np.array([to_rgba(robot_color(r - 1)) if r > 0 else to_rgba("#dddddd") for r in rob])
        self.node_done = 0.45 * self.node_color + 0.55 * self.white
        self.nodes = ax.scatter(
            pts[1:, 0], pts[1:, 1], s=30, facecolors="white", edgecolors="black", linewidths=0.8, zorder=6, gid="nodes"
        )
        for i, (x, y) in enumerate(instance.xy, start=1):
            ax.annotate(str(i), (x, y), xytext=(3, 3), textcoords="offset points", fontsize=6, zorder=6)
        ax.plot(
            [instance.depot_xy[0]],
            [instance.depot_xy[1]],
            linestyle="none",
            marker="s",
            markersize=8,
            markerfacecolor="black",
            markeredgecolor="white",
            zorder=7,
            gid="depot",
        )
        self.wedges, self.links, self.robots = [], [], []
        for k in range(plan.n_robots):
            wedge = Polygon(
                np.zeros((3, 2)),
                closed=True,
                facecolor=robot_color(k),
                alpha=0.55,
                edgecolor=robot_color(k),
                linewidth=1.2,
                zorder=2,
                visible=False,
                gid="beam-lit",
            )
            ax.add_patch(wedge)
            self.wedges.append(wedge)
            (link,) = ax.plot(
                [], [], color=robot_color(k), linewidth=1.0, linestyle=":", zorder=3.5, visible=False, gid="beam-link"
            )
            self.links.append(link)
            (marker,) = ax.plot(
                [],
                [],
                linestyle="none",
                marker="o",
                markersize=9,
                markerfacecolor=robot_color(k),
                markeredgecolor="black",
                markeredgewidth=1.0,
                zorder=10,
                gid="robot",
            )
            self.robots.append(marker)
        self.coll_lines = []
        for c in self.collisions:
            xy = pts[list(c.nodes)]
            (line,) = ax.plot(
                xy[:, 0],
                xy[:, 1],
                color=COLLISION_COLOR,
                linestyle="--",
                linewidth=2.0,
                marker="o",
                markersize=14,
                markerfacecolor="none",
                markeredgewidth=2.2,
                zorder=9,
                visible=False,
                gid="collision",
            )
            self.coll_lines.append(line)
        self.status = ax.text(
            0.01,
            0.99,
            "",
            transform=ax.transAxes,
            ha="left",
            va="top",
            fontsize=8,
            zorder=12,
            family="monospace",
            bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "none", "pad": 2},
        )
        self.alarm = ax.text(
            0.99,
            0.01,
            "",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=9,
            color=COLLISION_COLOR,
            fontweight="bold",
            zorder=12,
        )
        xlim, ylim = network_limits(net, np.vstack([pts, *([net.bs_xy] if net is not None else [])]), 0.03)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(
            f"{label}: travel {plan.travel_time(instance):.2f} s, {len(self.collisions)} collision(s)", fontsize=10
        )
        ax.legend(loc="lower left", fontsize=7, framealpha=0.85, handlelength=1.2)

    def update(self, t: float, phase: int) -> None:
        inst, net = self.instance, self.instance.network
        xy = positions(self.tracks, t)
        served = serving(inst, self.plan, t)
        active = [k for k, c in enumerate(self.collisions) if c.start <= t < c.start + c.overlap]
        hot_nodes = {v for k in active for v in self.collisions[k].nodes}
        for k, marker in enumerate(self.robots):
            marker.set_data([xy[k, 0]], [xy[k, 1]])
            v = int(served[k])
            hot = v in hot_nodes
            marker.set_markeredgecolor(COLLISION_COLOR if hot else "black")
            marker.set_markeredgewidth(2.5 if hot else 1.0)
            wedge, link = self.wedges[k], self.links[k]
            if v and net is not None:
                b, m = int(self.node_bs[v]), int(self.node_beam[v])
                wedge.set_xy(beam_polygon(net, b, m))
                wedge.set_facecolor(COLLISION_COLOR if hot else robot_color(k))
                wedge.set_edgecolor(COLLISION_COLOR if hot else robot_color(k))
                wedge.set_alpha((0.9 if phase == 0 else 0.7) if hot else 0.55)
                wedge.set_visible(True)
                link.set_data([net.bs_xy[b, 0], xy[k, 0]], [net.bs_xy[b, 1], xy[k, 1]])
                link.set_color(COLLISION_COLOR if hot else robot_color(k))
                link.set_linewidth((2.5 if phase == 0 else 1.5) if hot else 1.0)
                link.set_visible(True)
            else:
                wedge.set_visible(False)
                link.set_visible(False)
        done = served_by(inst, self.plan, t)
        face = np.where(done[:, None], self.node_done, self.white)
        edge = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (inst.n, 1))
        size = np.full(inst.n, 30.0)
        for v in served:
            if v:
                face[v - 1] = self.node_color[v - 1]
        from matplotlib.colors import to_rgba  # lazy: matplotlib only when drawing

        red = np.array(to_rgba(COLLISION_COLOR))
        for v in hot_nodes:
            face[v - 1], edge[v - 1] = red, red
            size[v - 1] = 80.0 if phase == 0 else 55.0
        self.nodes.set_facecolors(face)
        self.nodes.set_edgecolors(edge)
        self.nodes.set_sizes(size)
        for k, line in enumerate(self.coll_lines):
            line.set_visible(k in active)
            line.set_linewidth(2.6 if phase == 0 else 1.6)
        so_far = sum(1 for c in self.collisions if c.start <= t)
        text = f"collisions {so_far}/{len(self.collisions)}"
        if self.rate_mbps is not None:
            if done.any():
                text += f"\nmean rate {self.rate_mbps[done].mean():6.1f} Mbps ({int(done.sum())}/{inst.n} served)"
            else:
                text += f"\nmean rate      — Mbps (0/{inst.n} served)"
        self.status.set_text(text)
        self.alarm.set_text(
            "  ".join(f"COLLISION {self.collisions[k].nodes[0]}–{self.collisions[k].nodes[1]}" for k in active)
        )
