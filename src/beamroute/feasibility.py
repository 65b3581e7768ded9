"""Why an instance has no plan, without solving: cheap checks before a solve, and the
sub-instances that :mod:`beamroute.explain` re-solves after one.

:func:`precheck` runs in microseconds and names causes that make any plan impossible:

* ``unreachable`` — node k cannot be reached inside its window even straight from the depot
  (``e_0 + T*_0k > l_k``);
* ``no_return`` — a robot serving k (starting no earlier than it can arrive and than the
  window opens) cannot be back at the depot by ``l_0``;
* ``horizon`` — the K robots' time ``K·(l_0 − e_0)`` cannot hold all service plus the least
  travel into every node.

``T*`` is the shortest travel over any chain of legs
(:meth:`~beamroute.instance.Instance.shortest_travel`): the travel itself unless a travel
matrix without closure breaks the triangle inequality (then a detour can be faster).

:func:`subinstance` restricts an instance to some of its nodes (and conflict pairs); the
search for a small infeasible core (:func:`beamroute.explain.explain`) is built on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .instance import Instance

__all__ = ["Cause", "precheck", "subinstance"]


@dataclass(frozen=True)
class Cause:
    """A reason an instance has no plan: ``kind``, the visit nodes involved, a sentence."""

    kind: str
    nodes: tuple[int, ...]
    message: str

    def __str__(self) -> str:
        return self.message


def precheck(instance: Instance) -> list[Cause]:
    """Causes that make every plan impossible, found without solving (empty: none found)."""
    out: list[Cause] = []
    T, Ts, w = instance.travel, instance.shortest_travel(), instance.all_service
    win = instance.all_windows
    e0, l0 = (float(v) for v in instance.depot_window)
    n = instance.n
    V = np.arange(1, n + 1)
    arrive = e0 + Ts[0, V]
    for k in V[arrive > win[V, 1] + 1e-9]:
        out.append(Cause("unreachable", (int(k),), (
            f"node {k} cannot be reached inside its window: straight from the depot the robot arrives at "
            f"{arrive[k - 1]:.3f} s but the window closes at {win[k, 1]:g} s")))
    start = np.maximum(arrive, win[V, 0])
    back = start + w[V] + Ts[V, n + 1]
    for k in V[(back > l0 + 1e-9) & (arrive <= win[V, 1] + 1e-9)]:
        out.append(Cause("no_return", (int(k),), (
            f"node {k} cannot be served and left in time: service starts at {start[k - 1]:.3f} s at the "
            f"earliest, so the robot is back at {back[k - 1]:.3f} s, after the depot closes at {l0:g} s")))
    if n >= 1:
        Tin = T[:n + 1, 1:n + 1].copy()  # arcs from depot or a visit node into each visit node
        Tin[np.arange(1, n + 1), np.arange(n)] = np.inf  # no self-arcs
        need = float(w[V].sum() + Tin.min(axis=0).sum())
        have = instance.robots * (l0 - e0)
        if need > have + 1e-9:
            out.append(Cause("horizon", tuple(int(v) for v in V), (
                f"the horizon cannot hold all service: {instance.robots} robots have {have:g} s between them, "
                f"but service alone plus the shortest way into every node needs {need:.3f} s")))
    return out


def subinstance(instance: Instance, nodes: list[int], pairs: np.ndarray | None = None,
                windows: np.ndarray | None = None) -> Instance:
    """The instance restricted to visit nodes ``nodes`` (1-based, in order), renumbered 1..m.

    Conflict pairs among the kept nodes are kept, with the instance's conflict model as
    metadata (or ``pairs`` in the original numbering, without a model); the number of robots
    becomes ``min(K, m)`` (every robot must serve a node).
    """
    keep = np.asarray(nodes, dtype=int)
    new_id = np.zeros(instance.n + 1, dtype=int)
    new_id[keep] = np.arange(1, len(keep) + 1)
    src = instance.conflicts if pairs is None else np.asarray(pairs, dtype=int).reshape(-1, 2)
    mask = (new_id[src[:, 0]] > 0) & (new_id[src[:, 1]] > 0) if len(src) else np.zeros(0, bool)
    sub_pairs = new_id[src[mask]] if len(src) else np.zeros((0, 2), int)
    win = instance.windows if windows is None else windows
    return Instance(
        xy=instance.xy[keep - 1], service=instance.service[keep - 1], windows=win[keep - 1],
        depot_xy=instance.depot_xy, depot_window=instance.depot_window, robots=min(instance.robots, len(keep)),
        speed=instance.speed, network=instance.network, conflict_spec=instance.conflict_spec if pairs is None else {},
        conflicts=sub_pairs, allow_wait=instance.allow_wait, name=instance.name,
        travel_model=None if instance.travel_model is None else instance.travel_model.restrict(keep),
    )
