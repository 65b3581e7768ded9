"""A live plan's link state in the service's database, so that a restarted ``serve --mqtt``
carries on with the same ``orderId`` s and ``orderUpdateId`` s (``docs/fleet_link.md``,
"Restarts").

What is kept is what the wire cannot tell again: the plan clock's origin, what was released to
each vehicle and under which ids, the message header counters, what was served, the tasks
served again and held, the vehicles' statuses. The orders themselves are the latest revision's
(stored by the service); the node a new order started from is kept, as the vehicle was told.
"""

from __future__ import annotations

import json
from typing import Any

from .live import Live, Vehicle

__all__ = ["snapshot", "restore", "overlay"]

_VEHICLE = (
    "status",
    "order_id",
    "update_id",
    "first",
    "released",
    "needs_new_order",
    "cancel_id",
    "headers",
    "online",
    "fatal",
    "down_posted",
    "acked",
    "hold_until",
    "hold_order",
    "actions",
)


def snapshot(live: Live) -> str:
    """The JSON text of ``live``'s link state."""
    vehicles = {}
    for s, v in live.vehicles.items():
        doc: dict[str, Any] = {k: getattr(v, k) for k in _VEHICLE}
        doc["robot"] = v.robot
        if v.order is not None and 0 <= v.first < len(v.order["nodes"]):
            doc["first_node"] = v.order["nodes"][v.first]
        vehicles[s] = doc
    return json.dumps(
        {
            "plan_id": live.plan_id,
            "interface": live.interface,
            "manufacturer": live.manufacturer,
            "origin": live.origin,
            "state": live.state,
            "last_at": live.last_at,
            "replans": live.replans,
            "orders_sent": live.orders_sent,
            "late_posted": sorted(live.late_posted),
            "served": {str(k): x for k, x in live.served.items()},
            "failed": {str(k): x for k, x in live.failed.items()},
            "redo": {str(k): x for k, x in live.redo.items()},
            "held": {str(k): list(x) for k, x in live.held.items()},
            "vehicles": vehicles,
        },
        separators=(",", ":"),
        sort_keys=True,
    )


def restore(text: str) -> tuple[Live, dict[str, dict[str, Any]]]:
    """A :class:`Live` from :func:`snapshot`'s text (its orders still to load) and each vehicle's
    kept fields (for :func:`overlay` once the orders are loaded)."""
    doc = json.loads(text)
    kept = doc["vehicles"]
    vehicles = {s: Vehicle(s, int(v["robot"])) for s, v in sorted(kept.items(), key=lambda kv: kv[1]["robot"])}
    live = Live(
        str(doc["plan_id"]),
        str(doc["interface"]),
        str(doc["manufacturer"]),
        vehicles,
        origin=doc["origin"],
        state=str(doc["state"]),
        last_at=float(doc["last_at"]),
        replans=int(doc["replans"]),
        orders_sent=int(doc["orders_sent"]),
        late_posted={int(x) for x in doc["late_posted"]},
        served={int(k): x for k, x in doc["served"].items()},
        failed={int(k): str(x) for k, x in doc["failed"].items()},
        redo={int(k): int(x) for k, x in doc["redo"].items()},
        held={int(k): (str(x[0]), str(x[1]), float(x[2])) for k, x in doc["held"].items()},
    )
    return live, kept


def overlay(live: Live, kept: dict[str, dict[str, Any]]) -> None:
    """Put the kept vehicle fields back over the freshly loaded orders: the ids, the base, the
    headers; nothing is due to be re-sent until the vehicle is heard."""
    for s, v in live.vehicles.items():
        k = kept[s]
        for name in _VEHICLE:
            setattr(v, name, k[name])
        if v.order is not None and "first_node" in k and 0 <= v.first < len(v.order["nodes"]):
            v.order["nodes"][v.first] = k["first_node"]
        v.dirty, v.restored = False, True
