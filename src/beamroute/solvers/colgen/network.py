"""The routing network the column generation prices on: the capacity-free VRPTW relaxation of
an instance (no collisions, no robot-to-node rules, waiting allowed, least travel times).

Every plan :func:`~beamroute.plan.validate` accepts, under MP-CUA or MP-CA, with or without
waiting, on any fleet, is K routes of this network covering every visit node once:

* each arc a plan uses is one :func:`~beamroute.solvers.bounds.usable_arcs` keeps, and it costs
  at least the least time any robot takes on it (:func:`~beamroute.feasibility.travel_range`);
* timing every route by ``t_j = max(e_j, t_i + w_i + T_ij)`` from ``e_0`` with those least
  times gives, by induction along the route, service starts no later than the plan's (with or
  without waiting: a no-wait plan never arrives before ``e_j``, so its starts are these
  maxima of its own, longer or equal, times), so every latest start
  (:func:`~beamroute.solvers.bounds.latest_starts`) and the depot close still hold. The
  network therefore always lets robots wait: without waiting that relaxes the rule (a
  weaker, still valid bound), and it lets the pricing's dominance compare times by ``≤``
  (an exact-time rule would keep almost every label). The no-wait "arrives too early" arc
  pruning of :func:`~beamroute.solvers.bounds.usable_arcs` stays;
* every comparison gives away the validator's tolerance summed along a route, as the other
  bounds do (``(n + 3)·TIME_TOL`` twice).

Soft windows (``late_weight > 0``) close at their reachable end here; the bound then bounds the
objective without its lateness cost, which is never negative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...feasibility import travel_range
from ...instance import Instance
from ...plan import TIME_TOL
from ..bounds import latest_starts, usable_arcs

__all__ = ["Network", "network"]


@dataclass(frozen=True)
class Network:
    """Arcs, times and windows of the relaxation, indexed like the instance (0 the start depot,
    ``n + 1`` the end depot).

    Attributes:
        n: visit nodes.
        travel: ``[n + 2, n + 2]`` the least travel time of each arc, seconds.
        service: ``[n + 2]`` service times (0 at the depots).
        opens: ``[n + 2]`` window openings.
        latest: ``[n + 2]`` latest service starts with the tolerance given away; the end
            depot's entry is the latest return.
        start: the departure time ``e_0``.
        arc_ok: ``[n + 1, n + 2]`` bool, the usable arcs (visit nodes and ``n + 1``).
    """

    n: int
    travel: np.ndarray
    service: list[float]
    opens: list[float]
    latest: list[float]
    start: float
    arc_ok: np.ndarray

    def route_travel(self, route: tuple[int, ...]) -> float:
        """The travel time of ``0 → route → n + 1``, seconds."""
        path = (0, *route, self.n + 1)
        return float(sum(self.travel[a, b] for a, b in zip(path, path[1:])))

    def serves(self, route: tuple[int, ...]) -> bool:
        """Is ``0 → route → n + 1`` a route of this network (usable arcs, service starts
        ``max(e_j, arrival)`` no later than the latest starts)?"""
        path = (0, *route, self.n + 1)
        if any(not 0 < v <= self.n for v in route):
            return False
        t = self.start
        for a, b in zip(path, path[1:]):
            if not self.arc_ok[a, b]:
                return False
            t = t + self.service[a] + float(self.travel[a, b])
            if b <= self.n:
                t = max(t, self.opens[b])
            if t > self.latest[b]:
                return False
        return True


def network(instance: Instance) -> Network | None:
    """The relaxation's network of ``instance``; ``None`` when the windows leave no plan at all
    (:func:`~beamroute.solvers.bounds.usable_arcs`)."""
    ok = usable_arcs(instance)
    if ok is None:
        return None
    n = instance.n
    T = travel_range(instance)[0]
    ok = ok & np.isfinite(T[: n + 1, :])
    slack = 2 * (n + 3) * TIME_TOL
    e0, l0 = (float(v) for v in instance.depot_window)
    latest = [e0, *(float(v) + slack for v in latest_starts(instance)), l0 + slack]
    opens = [float(v) for v in instance.all_windows[:, 0]]
    return Network(
        n,
        np.where(np.isfinite(T), T, 0.0),
        [float(v) for v in instance.all_service],
        opens,
        latest,
        e0,
        np.ascontiguousarray(ok),
    )
