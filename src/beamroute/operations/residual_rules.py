"""The shift rules of a residual problem (``docs/operations.md``, "Shift rules in a re-plan").

A re-plan keeps every rule of the shift (``docs/formats.md``, "Shift rules") across the frozen
and the new part:

* **Resources.** A remaining member node stays a member. A robot in service at ``t`` on a
  member node holds the resource until it is ready: its anchor (whose service lasts until then)
  becomes a member, as it carries the node's conflict pairs.
* **Pickup–delivery pairs.** A pair with both nodes remaining stays a pair. A pair whose pickup
  was served (or started) by ``t`` has its load on that robot: the delivery becomes mandatory,
  only that robot may serve it, and with ``max_ride_s`` its window closes at most that long
  after the pickup's service ends. Cancelling one node of a pair whose other node is still to
  serve is refused (a pair is served or dropped whole); cancelling a delivery whose pickup was
  served is allowed (the load is taken off by hand).
* **Optional tasks.** A remaining optional task keeps its penalty (one the old plan dropped may
  now be served); anchors are mandatory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..instance import Instance
from ..shift_rules import PickupDelivery, Resource
from .events import Event, EventError
from .replan_error import ReplanError

__all__ = ["ResidualRules", "check_pair_cancels", "residual_rules"]


@dataclass(frozen=True)
class ResidualRules:
    """The shift rules of a residual problem, in residual numbering, and what they do to its
    remaining tasks (full numbering).

    Attributes:
        resources, pickup_delivery, penalty: :class:`~beamroute.instance.Instance` fields.
        owner: full visit node → the full robot (0-based) that must serve it (a delivery whose
            pickup it made).
        closes: full visit node → the latest start of its service, seconds (a delivery's
            ``max_ride_s`` after its pickup's end), when that is before its window's close.
    """

    resources: tuple[Resource, ...] = ()
    pickup_delivery: tuple[PickupDelivery, ...] = ()
    penalty: np.ndarray | None = None
    owner: Mapping[int, int] = field(default_factory=dict)
    closes: Mapping[int, float] = field(default_factory=dict)


def check_pair_cancels(
    full: Instance, events: Sequence[Event], cancelled: set[int], done: Mapping[int, tuple[int, float]]
) -> None:
    """An :class:`EventError` when the events cancel one node of a pickup–delivery pair whose
    other node is neither served nor cancelled (``done``: served or started node → its robot
    and start)."""
    for pd in full.pickup_delivery:
        for v, other in ((pd.pickup, pd.delivery), (pd.delivery, pd.pickup)):
            if v in cancelled and other not in cancelled and other not in done:
                where = next((e.where for e in events if e.type == "cancel_task" and e.node == v), "events")
                role = "pickup" if v == pd.pickup else "delivery"
                raise EventError(
                    f"{where}.node",
                    f"node {v} is the {role} of the pickup–delivery pair [{pd.pickup}, {pd.delivery}]: "
                    f"cancel node {other} too (a pair is served or dropped whole)",
                )


def residual_rules(
    full: Instance,
    live: Sequence[int],
    remaining: Sequence[int],
    index: Mapping[int, int],
    carried: Mapping[int, int],
    done: Mapping[int, tuple[int, float]],
) -> ResidualRules:
    """The residual problem's shift rules.

    Args:
        full: the whole instance after the events.
        live: the full robots (0-based) in service, residual robot r = ``live[r]``.
        remaining: the full visit nodes still to serve (residual nodes ``L + 1 …`` in order).
        index: full visit node → residual node, for ``remaining``.
        carried: full visit node in service at ``t`` → the residual anchor of its robot.
        done: full visit node served or started by ``t`` → (full robot, start of service, s).

    Raises:
        ReplanError: a delivery whose load is on a robot that is down, or whose ``max_ride_s``
            has run out before its window opens.
    """
    if not full.has_shift_rules:
        return ResidualRules()
    resources = []
    for res in full.resources:
        members = sorted({index[v] for v in res.nodes if v in index} | {carried[v] for v in res.nodes if v in carried})
        if members:
            resources.append(Resource(res.name, res.capacity, tuple(members)))
    pairs, owner, closes = [], {}, {}
    w = full.service
    for pd in full.pickup_delivery:
        p, d = pd.pickup, pd.delivery
        if p in index and d in index:
            pairs.append(PickupDelivery(index[p], index[d], pd.max_ride_s))
        elif p in done and d in index:
            k, start = done[p]
            if k not in live:
                raise ReplanError(
                    f"robot {k + 1} is down with the load of pickup {p} on board: nobody else can serve its "
                    f"delivery {d}; cancel node {d} or bring robot {k + 1} up"
                )
            owner[d] = k
            if pd.max_ride_s is not None:
                close = start + float(w[p - 1]) + pd.max_ride_s
                if close < float(full.windows[d - 1, 0]):
                    raise ReplanError(
                        f"the delivery {d} of pickup {p} (served at {start:g} s) cannot start within its "
                        f"max_ride_s {pd.max_ride_s:g} s: its window opens at {float(full.windows[d - 1, 0]):g} s"
                    )
                if close < float(full.windows[d - 1, 1]):
                    closes[d] = close
    penalty = None
    if full.penalty is not None:
        pen = [math.inf] * len(live) + [math.inf if v in owner else float(full.penalty[v - 1]) for v in remaining]
        penalty = None if all(math.isinf(x) for x in pen) else np.asarray(pen)
    return ResidualRules(tuple(resources), tuple(pairs), penalty, owner, closes)
