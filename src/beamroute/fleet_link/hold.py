"""The rule for a vehicle lost by its connection (``docs/fleet_link.md``, "A vehicle lost on
the wire").

A vehicle whose connection broke (a standing CONNECTIONBROKEN, OFFLINE) or that fell silent may
still be driving: it keeps the base it was given. Its services in that base that the wire has
not seen end are **held**: they stay with it, not handed to anyone else, so no task is served
twice. Everything beyond its base (never released: it cannot drive there) goes to the others at
once, by the re-plan of its ``robot_down``. A held service is resolved

* when the vehicle is heard again: its action FINISHED — served by it, done; FAILED, gone from
  its order, or still WAITING once the vehicle holds no base (its order done or cancelled) —
  handed on; RUNNING or WAITING in a base it still drives — still held;
* after the hold timeout (``serve --hold-timeout``) without a word: handed on. This is the one
  case where a task could be served twice — a vehicle that drives on without a connection for
  that long — and the link logs it.

A service that conflicts with a held one is not released to another vehicle while the hold
stands (the held one may be running), so MP-CA holds on the floor as well.
"""

from __future__ import annotations

from typing import Any

from .live import Live, Vehicle

__all__ = ["LOST", "hold_services", "to_hand_on", "expired", "blocks"]

#: the reasons of a robot_down that leave a vehicle possibly driving on
LOST = ("connection OFFLINE", "connection CONNECTIONBROKEN", "silent")
_ENDED = ("FINISHED", "FAILED")


def hold_services(live: Live, v: Vehicle) -> list[int]:
    """Hold ``v``'s released services that the wire has not seen end (only for a vehicle whose
    state has shown the link's order: one that never did cannot be serving it); the nodes held."""
    if not v.acked or v.order is None:
        return []
    out = []
    for s in v.services:
        if s.index > v.released:
            break
        got = live.served.get(s.node)
        if v.actions.get(s.action_id) in _ENDED or (got is not None and "end_s" in got):
            continue
        live.held[s.node] = (v.serial, s.action_id, s.duration_s)
        out.append(s.node)
    if out:
        v.hold_order = v.order_id
    return out


def to_hand_on(live: Live, v: Vehicle, doc: dict[str, Any]) -> list[tuple[int, float]]:
    """``v`` spoke (``doc``, a valid state): its held nodes resolved now — served ones dropped
    from the hold, the ones it will not serve returned with their durations (the caller hands
    them on)."""
    mine = [(node, aid, d) for node, (serial, aid, d) in live.held.items() if serial == v.serial]
    if not mine:
        return []
    same = doc["orderId"] == v.hold_order
    status = {a["actionId"]: a["actionStatus"] for a in doc["actionStates"]} if same else {}
    holds_base = same and any(n.get("released") for n in doc["nodeStates"])
    out = []
    for node, aid, duration in mine:
        got = live.served.get(node)
        st = status.get(aid)
        if got is not None and "end_s" in got and st == "FINISHED":
            del live.held[node]  # served by the lost vehicle: done
        elif st is None or st == "FAILED" or (st == "WAITING" and not holds_base and not doc["driving"]):
            del live.held[node]
            out.append((node, duration))
    if not any(h[0] == v.serial for h in live.held.values()):
        v.hold_until = None
    return out


def expired(live: Live, v: Vehicle, now: float) -> list[tuple[int, float]]:
    """``v``'s held nodes and their durations once its hold timeout has passed (removed from
    the hold)."""
    if v.hold_until is None or now < v.hold_until:
        return []
    out = [(node, h[2]) for node, h in live.held.items() if h[0] == v.serial]
    for node, _ in out:
        del live.held[node]
    v.hold_until = None
    return out


def blocks(live: Live, serial: str, node: int) -> bool:
    """A service at ``node`` of ``serial`` waits: it conflicts with a service held by another vehicle."""
    return any(u in live.held and live.held[u][0] != serial for u in live.conflicts.get(node, ()))
