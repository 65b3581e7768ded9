"""Why an instance has no plan: cheap checks before a solve, and a small infeasible core after.

:func:`precheck` runs in microseconds and names causes that make any plan impossible:

* ``unreachable`` — node k cannot be reached inside its window even straight from the depot
  (``e_0 + T_0k > l_k``);
* ``no_return`` — a robot serving k (starting no earlier than it can arrive and than the
  window opens) cannot be back at the depot by ``l_0``;
* ``horizon`` — the K robots' time ``K·(l_0 − e_0)`` cannot hold all service plus the least
  travel into every node.

:func:`explain` is for an instance that a solver proved infeasible although it passes the
prechecks: a deletion filter over visit nodes (drop a node; if what is left is still
infeasible, it stays dropped) and then over conflict pairs leaves a small set of nodes and
pairs that is infeasible on its own (irreducible with respect to single deletions), and it
reports which windows, when widened to the depot window, make that core feasible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .instance import Instance

__all__ = ["Cause", "precheck", "Explanation", "explain", "subinstance"]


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
    T, w = instance.travel, instance.all_service
    win = instance.all_windows
    e0, l0 = (float(v) for v in instance.depot_window)
    n = instance.n
    V = np.arange(1, n + 1)
    arrive = e0 + T[0, V]
    for k in V[arrive > win[V, 1] + 1e-9]:
        out.append(Cause("unreachable", (int(k),), (
            f"node {k} cannot be reached inside its window: straight from the depot the robot arrives at "
            f"{arrive[k - 1]:.3f} s but the window closes at {win[k, 1]:g} s")))
    start = np.maximum(arrive, win[V, 0])
    back = start + w[V] + T[V, n + 1]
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
    )


@dataclass(frozen=True)
class Explanation:
    """What :func:`explain` found.

    Attributes:
        feasible: the instance has a plan after all (nothing to explain).
        causes: precheck causes (if any, the core search is skipped).
        nodes: a small set of visit nodes (original numbering) that is infeasible on its own.
        pairs: conflict pairs among ``nodes`` that the core needs (MP-CA); empty if the
            nodes are infeasible even without conflicts.
        windows: nodes of the core whose window, widened to the depot window, makes the core
            feasible.
        solves: how many solves the search took; ``complete``: False if a solve hit its limit
            (the core may then not be minimal).
    """

    feasible: bool
    causes: list[Cause] = field(default_factory=list)
    nodes: tuple[int, ...] = ()
    pairs: tuple[tuple[int, int], ...] = ()
    windows: tuple[int, ...] = ()
    solves: int = 0
    complete: bool = True

    def lines(self) -> list[str]:
        """Readable sentences."""
        if self.feasible:
            return ["the instance is feasible: nothing to explain"]
        if self.causes:
            return [str(c) for c in self.causes]
        out = [f"nodes {list(self.nodes)} cannot all be served on their own"
               + ("" if not self.pairs else f" without serving conflict pairs {[list(p) for p in self.pairs]} at once")]
        if self.windows:
            out.append(f"widening the window of node(s) {list(self.windows)} to the depot window makes them feasible")
        if not self.complete:
            out.append("(some solves hit their time limit: the set may not be minimal)")
        return out


def explain(instance: Instance, scheme: str = "ca", solver: str = "auto", time_limit: float = 10.0) -> Explanation:
    """Find why ``instance`` has no plan (see the module docstring)."""
    from .solvers import solve
    from .solvers.result import Status

    causes = precheck(instance)
    if causes:
        return Explanation(False, causes)
    count = 0
    complete = True

    def infeasible(inst: Instance, sch: str) -> bool:
        nonlocal count, complete
        count += 1
        r = solve(inst, sch, solver, time_limit=time_limit, check=False)
        if r.status is Status.TIME_LIMIT_NO_SOLUTION:
            complete = False
            return False
        return r.status is Status.INFEASIBLE

    if not infeasible(instance, scheme):
        return Explanation(True, solves=count, complete=complete)
    # is it the conflicts? (MP-CA infeasible but MP-CUA feasible)
    use_pairs = scheme == "ca" and len(instance.conflicts) > 0 and not infeasible(instance, "cua")
    sch = "ca" if use_pairs else "cua"
    nodes = list(range(1, instance.n + 1))
    for v in list(nodes):
        trial = [u for u in nodes if u != v]
        if trial and infeasible(subinstance(instance, trial), sch):
            nodes = trial
    pairs = [tuple(int(x) for x in p) for p in instance.conflicts
             if p[0] in nodes and p[1] in nodes] if use_pairs else []
    for p in list(pairs):
        trial_pairs = [q for q in pairs if q != p]
        if infeasible(subinstance(instance, nodes, np.array(trial_pairs, dtype=int).reshape(-1, 2)), sch):
            pairs = trial_pairs
    core_pairs = np.array(pairs, dtype=int).reshape(-1, 2)
    widen = []
    e0, l0 = (float(v) for v in instance.depot_window)
    for v in nodes:
        win = instance.windows.copy()
        win[v - 1] = [e0, l0]
        if not infeasible(subinstance(instance, nodes, core_pairs, windows=win), sch):
            widen.append(v)
    return Explanation(False, [], tuple(nodes), tuple(pairs), tuple(widen), count, complete)
