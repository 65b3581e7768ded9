"""A plan as VDA 5050 2.1.0 orders, one per robot (issue 15; ``beamroute export --format vda5050``).

VDA 5050 is the interface between a fleet's master control and its AGVs (VDA/VDMA); an
``order`` is a base of released nodes and the edges between them (the official schema is
``../shared/standards/vda5050-2.1.0/order.schema``). Robot ``k``'s order is its route from the
depot back to the depot:

* **nodes** are the stops and, on a lane-graph instance, every lane vertex passed between them
  (the shortest lane path of :mod:`beamroute.io.legs`, the same the plan was timed with);
  ``nodeId`` is the vertex name (euclidean: ``depot`` or ``node<i>``), ``nodePosition`` its
  ``x``, ``y`` (metres) on ``map_id`` (a matrix instance has no positions: no
  ``nodePosition``). A vertex passed twice appears twice, with another ``sequenceId``.
* **edges** join consecutive nodes: ``edgeId`` ``<from>-><to>``, ``length`` (metres) and
  ``maxSpeed`` = min(robot speed, lane limit) (m/s), the speed the plan assumes.
* ``sequenceId`` runs over the nodes (0, 2, 4, …) and edges (1, 3, 5, …) in driving order;
  everything is ``released`` (the whole route is the base; no horizon).
* **service** is an action on the task's node: ``actionType`` :data:`SERVE_ACTION`, blocking
  ``SOFT`` (the robot stands still while served; other actions may run), parameters
  ``duration`` (``w_i``, s), ``startTime`` (the planned start of service ``t_i``, ISO 8601;
  with waiting allowed the robot waits at the node until then), ``node`` (the visit node).
  VDA 5050's predefined actions (``pick``, ``drop``, …) handle loads; serving a node of the
  mmWave plan is none of them, so it is a manufacturer-specific action as §6.8 allows.
  Stops at the same vertex share one node (nodes and edges must alternate).

The message header is deterministic: ``headerId`` (default 0), ``timestamp`` = ``start`` (the
wall-clock time of the plan's t = 0, default ``1970-01-01T00:00:00Z``) + the depot's opening
``e_0``, ``version`` ``2.1.0``, ``manufacturer`` and ``serialNumber`` (default
``<serial_prefix><k>``). ``orderId`` is ``<order_prefix>-<serialNumber>``, ``orderUpdateId`` 0.
"""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from ...instance import Instance
from ...plan import Plan
from ...travel import GraphTravel
from ..atomic import atomic_write_text
from ..legs import route_legs

__all__ = ["VDA5050_VERSION", "SERVE_ACTION", "DEFAULT_START", "vda5050_orders", "write_vda5050", "parse_start"]

VDA5050_VERSION = "2.1.0"
#: The node action that serves a visit node (manufacturer-specific: VDA 5050 §6.8).
SERVE_ACTION = "beamroute:serve"
#: The wall-clock time of the plan's t = 0 unless given.
DEFAULT_START = "1970-01-01T00:00:00Z"


def parse_start(text: str) -> datetime:
    """An ISO 8601 date-time (``Z`` or an offset; naive means UTC), or a ``ValueError`` saying so."""
    try:
        when = datetime.fromisoformat(text.strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except ValueError:
        raise ValueError(f"--start: expected an ISO 8601 time like 2026-01-31T08:00:00Z, got {text!r}") from None
    return when if when.tzinfo is not None else when.replace(tzinfo=UTC)


def _stamp(start: datetime, seconds: float) -> str:
    """``YYYY-MM-DDTHH:MM:SS.ffZ`` (VDA 5050's form) at ``start + seconds``, in UTC, to the
    nearest hundredth of a second."""
    cs = round((start.timestamp() + float(seconds)) * 100)  # to the nearest 1/100 s
    t = datetime(1970, 1, 1, tzinfo=UTC) + timedelta(seconds=cs // 100)
    return t.strftime("%Y-%m-%dT%H:%M:%S.") + f"{cs % 100:02d}Z"


def _names(instance: Instance) -> list[str]:
    """The nodeId of every node 0..n + 1 without a lane graph."""
    return ["depot", *(f"node{i}" for i in range(1, instance.n + 1)), "depot"]


def _serve(order_id: str, v: int, instance: Instance, start: datetime, t: float) -> dict[str, Any]:
    return {
        "actionType": SERVE_ACTION,
        "actionId": f"{order_id}-serve-{v}",
        "actionDescription": f"serve visit node {v} for {float(instance.service[v - 1]):g} s",
        "blockingType": "SOFT",
        "actionParameters": [
            {"key": "duration", "value": float(instance.service[v - 1])},
            {"key": "startTime", "value": _stamp(start, t)},
            {"key": "node", "value": int(v)},
        ],
    }


def _stops(instance: Instance, k: int, route: tuple[int, ...], times: tuple[float, ...]) -> list[dict[str, Any]]:
    """Robot ``k``'s driving sequence: points ``{name, xy, serve: [(node, t_i)], edge: (length m,
    max speed m/s)}`` (the first point, its start — the depot unless a mixed fleet's
    ``start_xy_m`` — has no edge). Stops on the vertex already reached add no point."""
    model = instance.travel_model
    speed = float(instance.robot_speed(k)) if k < instance.robots else float(instance.speed)
    names = _names(instance)
    legs = route_legs(instance, route, robot=k)
    if isinstance(model, GraphTravel):
        g = model.graph
        d = int(legs[0].vertices[0]) if legs and legs[0].vertices else int(model.vertices[0])
        pts: list[dict[str, Any]] = [{"name": g.names[d], "xy": g.xy[d], "serve": []}]
    else:
        first = instance.robot_start(k) if k < instance.robots else instance.depot_xy
        name = names[0] if first is instance.depot_xy else f"start{k + 1}"
        pts = [{"name": name, "xy": first, "serve": []}]
    start_of = dict(zip(route, times))
    for lg in legs:
        if isinstance(model, GraphTravel):
            assert lg.vertices is not None
            for u, w in zip(lg.vertices[:-1], lg.vertices[1:]):
                lane = g.lane_index(u, w)
                pts.append({"name": g.names[w], "xy": g.xy[w], "serve": [],
                            "edge": (g.lane_length(lane), min(speed, float(g.speed_limit[lane])))})
        else:
            pts.append({"name": names[lg.b], "xy": lg.xy[-1], "serve": [],
                        "edge": (float(math.dist(lg.xy[0], lg.xy[-1])), speed)})
        if lg.b != instance.end:
            pts[-1]["serve"].append((lg.b, start_of[lg.b]))
    return pts


def _order(instance: Instance, plan: Plan, k: int, *, serial: str, manufacturer: str, map_id: str,
           start: datetime, header_id: int, order_prefix: str) -> dict[str, Any]:
    order_id = f"{order_prefix}-{serial}"
    pts = _stops(instance, k, plan.routes[k], plan.start[k])
    positions = instance.travel_kind != "matrix"
    nodes, edges = [], []
    for i, p in enumerate(pts):
        node: dict[str, Any] = {"nodeId": p["name"], "sequenceId": 2 * i, "released": True,
                                "actions": [_serve(order_id, v, instance, start, t) for v, t in p["serve"]]}
        if positions:
            node["nodePosition"] = {"x": float(p["xy"][0]), "y": float(p["xy"][1]), "mapId": map_id}
        nodes.append(node)
        if i:
            prev = pts[i - 1]
            length, max_speed = p["edge"]
            edge: dict[str, Any] = {"edgeId": f"{prev['name']}->{p['name']}", "sequenceId": 2 * i - 1, "released": True,
                                    "startNodeId": prev["name"], "endNodeId": p["name"], "maxSpeed": float(max_speed),
                                    "actions": []}
            if positions:
                edge["length"] = float(length)
            edges.append(edge)
    return {
        "headerId": int(header_id),
        "timestamp": _stamp(start, float(instance.depot_window[0])),
        "version": VDA5050_VERSION,
        "manufacturer": manufacturer,
        "serialNumber": serial,
        "orderId": order_id,
        "orderUpdateId": 0,
        "nodes": nodes,
        "edges": edges,
    }


def vda5050_orders(instance: Instance, plan: Plan, *, manufacturer: str = "beamroute", serial_prefix: str = "robot",
                   serials: list[str] | None = None, map_id: str = "map", start: str | datetime = DEFAULT_START,
                   header_id: int = 0, order_prefix: str | None = None) -> list[dict[str, Any]]:
    """One VDA 5050 2.1.0 ``order`` per robot of ``plan`` (see the module docstring).

    Args:
        serials: the robots' serial numbers (default ``<serial_prefix>1`` …).
        start: the wall-clock time of the plan's t = 0 (ISO 8601 or a datetime).
        order_prefix: default the instance's name (or ``beamroute``).

    Raises:
        ValueError: ``serials`` of the wrong length or with a duplicate; a bad ``start``.
    """
    K = plan.n_robots
    names = list(serials) if serials is not None else [f"{serial_prefix}{k + 1}" for k in range(K)]
    if len(names) != K or len(set(names)) != K or any(not s for s in names):
        raise ValueError(f"--serials: give {K} distinct serial numbers (one per robot), got {len(names)}")
    when = parse_start(start) if isinstance(start, str) else start
    prefix = order_prefix if order_prefix is not None else (instance.name or "beamroute")
    return [_order(instance, plan, k, serial=names[k], manufacturer=manufacturer, map_id=map_id, start=when,
                   header_id=header_id, order_prefix=prefix) for k in range(K)]


def write_vda5050(folder: str | Path, instance: Instance, plan: Plan, **options: Any) -> list[Path]:
    """Write :func:`vda5050_orders` as ``folder/<serialNumber>.json`` (atomically; the folder is
    created); returns the paths, robot by robot."""
    folder = Path(folder)
    out = []
    for order in vda5050_orders(instance, plan, **options):
        out.append(atomic_write_text(folder / f"{order['serialNumber']}.json", json.dumps(order, indent=1) + "\n"))
    return out
