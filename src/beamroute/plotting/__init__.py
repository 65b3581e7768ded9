"""Figures and animations of networks, instances and plans (matplotlib).

One function per figure kind; each takes ``ax=None`` (a new figure when omitted) and returns
the Axes. Importing :mod:`beamroute` does not import this package or matplotlib.

* :func:`plot_network` — cells, BSs, beams, collision area, interfering pairs (paper Fig. 1a);
* :func:`plot_plan` — one coloured route per robot, collisions in red (paper Fig. 2);
* :func:`plot_result` — the plan of a solve, titled with its scheme, objective and status;
* :func:`plot_timeline` — a Gantt chart of the service intervals, collisions marked;
* :func:`plot_nodes` — the node distribution of an instance (paper Fig. 3);
* :func:`save_figure` — PNG/PDF/SVG by suffix;
* :func:`animate` / :func:`save_animation` — robots moving, beams lit, collisions flashing.

Red is reserved for collisions.
"""

from .animation import AnimationInfo, PlanAnimator, animate, frame_times, mp4_available, save_animation
from .network import plot_network
from .nodes import plot_nodes
from .routes import plot_plan, plot_result
from .save import save_figure
from .timeline import plot_timeline

__all__ = [
    "plot_network",
    "plot_plan",
    "plot_result",
    "plot_nodes",
    "plot_timeline",
    "save_figure",
    "animate",
    "save_animation",
    "frame_times",
    "mp4_available",
    "PlanAnimator",
    "AnimationInfo",
]
