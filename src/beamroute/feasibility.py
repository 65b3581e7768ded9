"""Why an instance has no plan, without solving: cheap checks before a solve, and the
sub-instances that :mod:`beamroute.explain` re-solves after one.

:func:`precheck` runs in microseconds and names causes that make any plan impossible:

* ``unreachable`` — node k cannot be reached inside its window even straight from the depot
  (``e_0 + T*_0k > l_k``);
* ``no_return`` — a robot serving k (starting no earlier than it can arrive and than the
  window opens) cannot be back at the depot by ``l_0``;
* ``fleet`` — a mixed fleet (``docs/fleet.md``): a node no robot may serve, or none of those
  that may can reach it in its window and return in time, or robots that cannot each serve a
  node of their own (p1);
* ``horizon`` — the K robots' time ``K·(l_0 − e_0)`` cannot hold all service plus the least
  travel into every node.

``T*`` is the shortest travel over any chain of legs
(:meth:`~beamroute.instance.Instance.shortest_travel`): the travel itself unless a travel
matrix without closure breaks the triangle inequality (then a detour can be faster).

:func:`subinstance` restricts an instance to some of its nodes (and conflict pairs); the
search for a small infeasible core (:func:`beamroute.explain.explain`) is built on it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .instance import Instance
from .shift_rules import restricted_rules

__all__ = ["Cause", "precheck", "subinstance", "travel_range"]


@dataclass(frozen=True)
class Cause:
    """A reason an instance has no plan: ``kind``, the visit nodes involved, a sentence."""

    kind: str
    nodes: tuple[int, ...]
    message: str

    def __str__(self) -> str:
        return self.message


def travel_range(instance: Instance, shortest: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)``, each ``[n + 2, n + 2]`` seconds: the least and the most time any robot
    that may serve both ends takes on arc i → j (row 0: from that robot's start); ``inf`` /
    ``-inf`` where no robot may use the arc. With ``shortest``, of the robots' shortest travel
    (:meth:`Instance.shortest_travel`: also driving past other nodes). A homogeneous fleet
    returns the instance's own matrix twice (``travel`` or ``shortest_travel()``)."""
    if instance.is_homogeneous:
        T0 = instance.shortest_travel() if shortest else instance.travel
        return T0, T0
    n2 = instance.n + 2
    lo, hi = np.full((n2, n2), np.inf), np.full((n2, n2), -np.inf)
    allowed = instance.allowed
    for k in range(instance.robots):
        T = _robot_shortest(instance, k) if shortest else instance.robot_travel(k)
        if allowed is None:
            np.minimum(lo, T, out=lo)
            np.maximum(hi, T, out=hi)
            continue
        ok = allowed[k][:, None] & allowed[k][None, :]
        lo = np.where(ok, np.minimum(lo, T), lo)
        hi = np.where(ok, np.maximum(hi, T), hi)
    return lo, hi


def _robot_shortest(instance: Instance, k: int) -> np.ndarray:
    """Robot k's shortest travel: the instance's (:meth:`Instance.shortest_travel`) when it drives
    the shared matrix, else its own (euclidean or lane-graph travel: metric already)."""
    T = instance.robot_travel(k)
    return instance.shortest_travel() if T is instance.travel else T


def _capable(instance: Instance) -> np.ndarray:
    """``bool [K, n]``: robot k may serve node v (index v − 1) and, straight from its start at
    its shortest travel, reaches v before its window closes and is back by ``l_0`` after it."""
    n, w, win = instance.n, instance.all_service, instance.all_windows
    e0, l0 = (float(v) for v in instance.depot_window)
    V = np.arange(1, n + 1)
    out = np.zeros((instance.robots, n), dtype=bool)
    for k in range(instance.robots):
        T = _robot_shortest(instance, k)
        arrive = e0 + T[0, V]
        back = np.maximum(arrive, win[V, 0]) + w[V] + T[V, n + 1]
        out[k] = (arrive <= win[V, 1] + 1e-9) & (back <= l0 + 1e-9)
    if instance.allowed is not None:
        out &= instance.allowed[:, 1 : n + 1]
    return out


def _fleet_causes(instance: Instance, named: set[int]) -> list[Cause]:
    """A mixed fleet's causes: a node no robot may serve; a node (not in ``named``, the nodes
    other causes name) that no robot allowed to serve it can reach in its window and leave in
    time; robots that cannot each get a node of their own (p1) among those they can serve."""
    if instance.is_homogeneous:
        return []
    out: list[Cause] = []
    n = instance.n
    allowed = instance.allowed
    for v in np.flatnonzero(~allowed[:, 1 : n + 1].any(axis=0)) + 1 if allowed is not None else []:
        named.add(int(v))
        out.append(
            Cause(
                "fleet",
                (int(v),),
                f"node {v} cannot be served: no robot of the fleet may serve it (add it to some robot's tasks)",
            )
        )
    capable = _capable(instance)
    for v in np.flatnonzero(~capable.any(axis=0)) + 1:
        if int(v) not in named:
            out.append(
                Cause(
                    "fleet",
                    (int(v),),
                    f"node {v} cannot be served: no robot that may serve it reaches it "
                    "inside its window and is back at the depot by l_0",
                )
            )
    if instance.robots_may_idle:
        return out  # a robot without a node of its own stays at the depot
    from scipy.sparse import csr_matrix  # lazy: scipy's sparse graphs only for a mixed fleet
    from scipy.sparse.csgraph import maximum_bipartite_matching  # lazy: as above

    match = maximum_bipartite_matching(csr_matrix(capable.astype(np.int8)), perm_type="column")
    idle = [int(k) + 1 for k in np.flatnonzero(match < 0)]
    if idle:
        out.append(
            Cause(
                "fleet",
                (),
                f"robot(s) {idle} cannot each serve a node of their own (every robot must "
                "serve one, p1): their task lists, speeds and starts leave too few nodes they "
                "can serve in time",
            )
        )
    return out


def precheck(instance: Instance) -> list[Cause]:
    """Causes that make every plan impossible, found without solving (empty: none found); an
    optional task (``Instance.penalty``) is no cause: it can be dropped.
    With a mixed fleet (``docs/fleet.md``) each node is judged by the robots that may serve it,
    and ``fleet`` names a node no robot may serve."""
    out: list[Cause] = []
    T, Ts, w = travel_range(instance)[0], travel_range(instance, shortest=True)[0], instance.all_service
    win = instance.all_windows
    e0, l0 = (float(v) for v in instance.depot_window)
    n = instance.n
    V = np.arange(1, n + 1)
    served = np.isfinite(Ts[0, V])
    arrive = e0 + Ts[0, V]
    who = "the depot the robot" if instance.is_homogeneous else "its start the quickest robot that may serve it"
    for k in V[served & (arrive > win[V, 1] + 1e-9)]:
        out.append(
            Cause(
                "unreachable",
                (int(k),),
                (
                    f"node {k} cannot be reached inside its window: straight from {who} arrives at "
                    f"{arrive[k - 1]:.3f} s but the window closes at {win[k, 1]:g} s"
                ),
            )
        )
    back = _earliest_back(instance, e0, win)
    for k in V[served & (back > l0 + 1e-9) & (arrive <= win[V, 1] + 1e-9)]:
        start = max(arrive[k - 1], win[k, 0])
        out.append(
            Cause(
                "no_return",
                (int(k),),
                (
                    f"node {k} cannot be served and left in time: service starts at {start:.3f} s at the "
                    f"earliest, so the robot is back at {back[k - 1]:.3f} s, after the depot closes at {l0:g} s"
                ),
            )
        )
    out += _fleet_causes(instance, {v for c in out for v in c.nodes})
    if n >= 1 and served.all():
        Tin = T[: n + 1, 1 : n + 1].copy()  # arcs from depot or a visit node into each visit node
        Tin[np.arange(1, n + 1), np.arange(n)] = np.inf  # no self-arcs
        must = ~instance.optional[1:]  # optional tasks may be dropped: only the mandatory ones must fit
        need = float(w[V][must].sum() + Tin.min(axis=0)[must].sum())
        have = instance.robots * (l0 - e0)
        if need > have + 1e-9:
            out.append(
                Cause(
                    "horizon",
                    tuple(int(v) for v in V[must]),
                    (
                        f"the horizon cannot hold all service: {instance.robots} robots have {have:g} s between them, "
                        f"but service alone plus the shortest way into every node needs {need:.3f} s"
                    ),
                )
            )
    optional = instance.optional
    return [c for c in out if c.kind == "horizon" or not c.nodes or not all(optional[v] for v in c.nodes)]


def _earliest_back(instance: Instance, e0: float, win: np.ndarray) -> np.ndarray:
    """``[n]`` seconds: the earliest return to the depot of a robot that goes straight to node
    v (starting service no earlier than it arrives and than the window opens) and back — the
    least over the robots that may serve v (``inf`` if none)."""
    n, w = instance.n, instance.all_service
    V = np.arange(1, n + 1)
    best = np.full(n, np.inf)
    for k in range(instance.robots if not instance.is_homogeneous else 1):
        T = _robot_shortest(instance, k)
        back = np.maximum(e0 + T[0, V], win[V, 0]) + w[V] + T[V, n + 1]
        if instance.allowed is not None:
            back = np.where(instance.allowed[k, 1 : n + 1], back, np.inf)
        best = np.minimum(best, back)
    return best


def subinstance(
    instance: Instance, nodes: list[int], pairs: np.ndarray | None = None, windows: np.ndarray | None = None
) -> Instance:
    """The instance restricted to visit nodes ``nodes`` (1-based, in order), renumbered 1..m.

    Conflict pairs among the kept nodes are kept, with the instance's conflict model as
    metadata (or ``pairs`` in the original numbering, without a model); the number of robots
    becomes ``min(K, m)`` (every robot must serve a node; K when robots may idle).
    """
    keep = np.asarray(nodes, dtype=int)
    new_id = np.zeros(instance.n + 1, dtype=int)
    new_id[keep] = np.arange(1, len(keep) + 1)
    src = instance.conflicts if pairs is None else np.asarray(pairs, dtype=int).reshape(-1, 2)
    mask = (new_id[src[:, 0]] > 0) & (new_id[src[:, 1]] > 0) if len(src) else np.zeros(0, bool)
    sub_pairs = new_id[src[mask]] if len(src) else np.zeros((0, 2), int)
    win = instance.windows if windows is None else windows
    robots = instance.robots if instance.robots_may_idle else min(instance.robots, len(keep))
    fleet = None
    if instance.fleet is not None:  # the first ``robots`` robots, their tasks renumbered
        fleet = tuple(
            replace(rob, tasks=None if rob.tasks is None else tuple(int(new_id[v]) for v in rob.tasks if new_id[v] > 0))
            for rob in instance.fleet[:robots]
        )
    return Instance(
        xy=instance.xy[keep - 1],
        service=instance.service[keep - 1],
        windows=win[keep - 1],
        depot_xy=instance.depot_xy,
        depot_window=instance.depot_window,
        robots=robots,
        speed=instance.speed,
        network=instance.network,
        conflict_spec=instance.conflict_spec if pairs is None else {},
        conflicts=sub_pairs,
        allow_wait=instance.allow_wait,
        name=instance.name,
        fleet=fleet,
        travel_model=None if instance.travel_model is None else instance.travel_model.restrict(keep),
        task_names=None if instance.task_names is None else tuple(instance.task_names[v - 1] for v in keep),
        robots_may_idle=instance.robots_may_idle,
        **restricted_rules(instance.resources, instance.pickup_delivery, instance.penalty, keep.tolist()),
    )
