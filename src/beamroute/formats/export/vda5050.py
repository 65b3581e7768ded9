"""A plan as VDA 5050 2.1.0 orders, one per robot (``beamroute export --format vda5050``).

VDA 5050 is the interface between a fleet's master control and its AGVs (VDA/VDMA); an
``order`` is a base of released nodes and the edges between them (the official schema is
``../shared/standards/vda5050-2.1.0/order.schema``). Robot ``k``'s order is its route from the
depot back to the depot:

* **nodes** are the stops and, on a lane-graph instance, every lane vertex passed between them
  (the shortest lane path of :mod:`beamroute.formats.legs`, the same the plan was timed with);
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
* **charging stops** (a plan with charges, :mod:`beamroute.battery`) are nodes at the charger's
  place, in driving order: its lane-graph vertex (``nodeId`` the vertex name), its visit node
  (``node<i>``), else its point (``nodeId`` ``charger:<name>``). The node's actions are VDA
  5050's predefined ``startCharging`` and then ``stopCharging`` (§6.8.1: node scope), both
  ``HARD`` (the robot stands and does nothing else while the charging starts and stops),
  parameters ``charger`` (its name) and ``startTime`` — the planned start of the charge for
  ``startCharging`` (with ``duration``, s, and ``energy``, the planned Wh), its planned end for
  ``stopCharging``: the robot charges in between.

The message header is deterministic: ``headerId`` (default 0), ``timestamp`` = ``start`` (the
wall-clock time of the plan's t = 0, default ``1970-01-01T00:00:00Z``) + the depot's opening
``e_0``, ``version`` ``2.1.0``, ``manufacturer`` and ``serialNumber`` (default
``<serial_prefix><k>``). ``orderId`` is ``<order_prefix>-<serialNumber>``, ``orderUpdateId`` 0.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import json
import math
import os
import re
import secrets
import shutil
import stat
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from ...battery import Charge
from ...charging import stays
from ...errors import ArgumentError
from ...instance import Instance
from ...plan import Plan
from ...travel import GraphTravel
from ..atomic import PlantedLinkError, file_kind, planted_link
from ..legs import route_legs

__all__ = [
    "VDA5050_VERSION",
    "SERVE_ACTION",
    "START_CHARGING",
    "STOP_CHARGING",
    "DEFAULT_START",
    "vda5050_orders",
    "write_vda5050",
    "parse_start",
    "earlier_orders",
    "check_serials",
    "MAX_HEADER_ID",
    "order_file_names",
]

#: VDA 5050's ``headerId`` is a uint32
MAX_HEADER_ID = 2**32 - 1

VDA5050_VERSION = "2.1.0"
#: The node action that serves a visit node (manufacturer-specific: VDA 5050 §6.8).
SERVE_ACTION = "beamroute:serve"
#: VDA 5050's predefined actions that start and stop charging (§6.8.1).
START_CHARGING, STOP_CHARGING = "startCharging", "stopCharging"
#: The wall-clock time of the plan's t = 0 unless given.
DEFAULT_START = "1970-01-01T00:00:00Z"


def parse_start(text: str) -> datetime:
    """An ISO 8601 date-time (``Z`` or an offset; naive means UTC), or a ``ValueError`` saying so."""
    try:
        when = datetime.fromisoformat(text.strip().replace("Z", "+00:00").replace("z", "+00:00"))
    except ValueError:
        raise ArgumentError("start", f"expected an ISO 8601 time like 2026-01-31T08:00:00Z, got {text!r}") from None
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
    name = instance.task_names[v - 1] if instance.task_names is not None else ""
    return {
        "actionType": SERVE_ACTION,
        "actionId": f"{order_id}-serve-{v}",
        "actionDescription": f"serve visit node {v}{f' ({name})' if name else ''} for "
        f"{float(instance.service[v - 1]):g} s",
        "blockingType": "SOFT",
        "actionParameters": [
            {"key": "duration", "value": float(instance.service[v - 1])},
            {"key": "startTime", "value": _stamp(start, t)},
            {"key": "node", "value": int(v)},
            *([{"key": "task", "value": name}] if name else []),
        ],
    }


def _charging(order_id: str, instance: Instance, start: datetime, c: Charge, j: int) -> list[dict[str, Any]]:
    """The ``startCharging`` and ``stopCharging`` actions of charge ``j`` of a route."""
    name = instance.chargers[c.charger].name
    return [
        {
            "actionType": START_CHARGING,
            "actionId": f"{order_id}-charge-{j + 1}-start",
            "actionDescription": f"charge at {name} for {c.duration:g} s",
            "blockingType": "HARD",
            "actionParameters": [
                {"key": "charger", "value": name},
                {"key": "startTime", "value": _stamp(start, c.start)},
                {"key": "duration", "value": float(c.duration)},
                {"key": "energy", "value": float(c.wh)},
            ],
        },
        {
            "actionType": STOP_CHARGING,
            "actionId": f"{order_id}-charge-{j + 1}-stop",
            "actionDescription": f"stop charging at {name}",
            "blockingType": "HARD",
            "actionParameters": [
                {"key": "charger", "value": name},
                {"key": "startTime", "value": _stamp(start, c.end)},
            ],
        },
    ]


def _stop_name(instance: Instance, names: list[str], stop: int) -> str:
    """The nodeId of a stop without a lane graph: a visit node's, else charger ``c``'s
    (stop ``n + 2 + c``): its node's when it stands at one, else ``charger:<name>``."""
    if stop <= instance.n + 1:
        return names[stop]
    ch = instance.chargers[stop - instance.n - 2]
    return names[ch.node] if ch.node is not None else f"charger:{ch.name}"


def _stops(
    instance: Instance, k: int, route: tuple[int, ...], times: tuple[float, ...], charges: tuple[Charge, ...] = ()
) -> list[dict[str, Any]]:
    """Robot ``k``'s driving sequence: points ``{name, xy, serve: [(node, t_i) or charge],
    edge: (length m, max speed m/s)}`` (the first point, its start — the depot unless a mixed
    fleet's ``start_xy_m`` — has no edge). Stops on the vertex already reached add no point, nor
    does a charge at the place of the stop before it (its node's), or a stop there after it."""
    model = instance.travel_model
    speed = float(instance.robot_speed(k)) if k < instance.robots else float(instance.speed)
    names = _names(instance)
    legs = route_legs(instance, route, robot=k, charges=charges)
    kinds = [*(c for _, c in stays(instance, route, charges)), None]  # what each leg arrives for
    if isinstance(model, GraphTravel):
        g = model.graph
        d = int(legs[0].vertices[0]) if legs and legs[0].vertices else int(model.vertices[0])
        pts: list[dict[str, Any]] = [{"name": g.names[d], "xy": g.xy[d], "serve": []}]
    else:
        first = instance.robot_start(k) if k < instance.robots else instance.depot_xy
        name = names[0] if first is instance.depot_xy else f"start{k + 1}"
        pts = [{"name": name, "xy": first, "serve": []}]
    start_of = dict(zip(route, times))
    for lg, charge in zip(legs, kinds):
        name = _stop_name(instance, names, lg.b)
        if isinstance(model, GraphTravel):
            assert lg.vertices is not None
            for u, w in zip(lg.vertices[:-1], lg.vertices[1:]):
                lane = g.lane_index(u, w)
                pts.append(
                    {
                        "name": g.names[w],
                        "xy": g.xy[w],
                        "serve": [],
                        "edge": (g.lane_length(lane), min(speed, float(g.speed_limit[lane]))),
                    }
                )
        elif not (name == pts[-1]["name"] and max(lg.a, lg.b) > instance.n + 1):  # a charger at the stop before
            pts.append(
                {
                    "name": name,
                    "xy": lg.xy[-1],
                    "serve": [],
                    "edge": (float(math.dist(lg.xy[0], lg.xy[-1])), speed),
                }
            )
        if charge is not None:
            pts[-1]["serve"].append(charge)
        elif lg.b != instance.end:
            pts[-1]["serve"].append((lg.b, start_of[lg.b]))
    return pts


def _order(
    instance: Instance,
    plan: Plan,
    k: int,
    *,
    serial: str,
    manufacturer: str,
    map_id: str,
    start: datetime,
    header_id: int,
    order_prefix: str,
) -> dict[str, Any]:
    order_id = f"{order_prefix}-{serial}"
    charges = plan.route_charges(k)
    pts = _stops(instance, k, plan.routes[k], plan.start[k], charges)
    positions = instance.travel_kind != "matrix"
    nodes, edges = [], []
    charged = 0  # charges so far, in driving order
    for i, p in enumerate(pts):
        actions: list[dict[str, Any]] = []
        for stay in p["serve"]:
            if isinstance(stay, Charge):
                actions += _charging(order_id, instance, start, stay, charged)
                charged += 1
            else:
                actions.append(_serve(order_id, stay[0], instance, start, stay[1]))
        node: dict[str, Any] = {
            "nodeId": p["name"],
            "sequenceId": 2 * i,
            "released": True,
            "actions": actions,
        }
        if positions:
            node["nodePosition"] = {"x": float(p["xy"][0]), "y": float(p["xy"][1]), "mapId": map_id}
        nodes.append(node)
        if i:
            prev = pts[i - 1]
            length, max_speed = p["edge"]
            edge: dict[str, Any] = {
                "edgeId": f"{prev['name']}->{p['name']}",
                "sequenceId": 2 * i - 1,
                "released": True,
                "startNodeId": prev["name"],
                "endNodeId": p["name"],
                "maxSpeed": float(max_speed),
                "actions": [],
            }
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


#: A serial number: VDA 5050's MQTT topic-level characters (A-Z a-z 0-9 _ . : -); it also names
#: the order's file, so no path separators and no leading dot.
SERIAL_RE = re.compile(r"[A-Za-z0-9_:\-][A-Za-z0-9_.:\-]*")


def check_serials(names: list[str], robots: int | None = None) -> None:
    """Refuse serial numbers that cannot name ``robots`` orders (``None``: any number): a
    :class:`~beamroute.errors.ArgumentError` naming ``serials`` and what is wrong, one thing at a time."""
    if robots is not None and len(names) != robots:
        raise ArgumentError(
            "serials",
            f"the plan has {robots} robot(s) but {len(names)} serial number(s) were given; "
            f"give {robots}, one per robot, in robot order",
        )
    if any(not s for s in names):
        raise ArgumentError("serials", "an empty serial number; give one name per robot, separated by commas")
    dup = next((s for i, s in enumerate(names) if s in names[:i]), None)
    if dup is not None:
        raise ArgumentError("serials", f"{dup!r} is given twice; every robot needs its own serial number")
    bad = next((s for s in names if not SERIAL_RE.fullmatch(s)), None)
    if bad is not None:  # it is the file name DIR/<serial>.json, and an MQTT topic level
        raise ArgumentError(
            "serials",
            f"{bad[:40]!r} has a character VDA 5050 does not allow in a serial number; use "
            "only A-Z a-z 0-9 _ . : - (and no leading '.')",
        )
    if any(len(s) > 200 for s in names):
        raise ArgumentError(
            "serials", "a serial number longer than 200 characters; it names a file, give a shorter one"
        )


def order_file_names(names: list[str]) -> list[str]:
    """The file name of each serial's order in the export folder."""
    return [f"{s}.json" for s in names]


#: the first and last instants a VDA 5050 timestamp (ISO 8601, four-digit year) can state
_FIRST, _LAST = datetime(1, 1, 1, tzinfo=UTC), datetime(9999, 12, 31, 23, 59, 59, tzinfo=UTC)


def _check_charges(instance: Instance, plan: Plan) -> None:
    """Refuse charges the orders cannot say: a charge of a route beyond the fleet, at a charger
    the instance does not have or after a position beyond its route (the validator reports
    these)."""
    C = len(instance.chargers)
    for k, route in enumerate(plan.routes):
        for c in plan.route_charges(k):
            if k >= instance.robots or not 0 <= c.charger < C or not 0 <= c.after <= len(route):
                raise ArgumentError(
                    "plan",
                    f"robot {k + 1} charges at charger {c.charger} after position {c.after}, which the "
                    f"instance ({instance.robots} robots, {C} chargers) and the route ({len(route)} nodes) "
                    "do not have; validate the plan first",
                )


def _check_times(when: datetime, instance: Instance, plan: Plan) -> None:
    """Refuse a ``start`` that puts a timestamp of the orders before year 1 or after 9999."""
    times = [float(instance.depot_window[0])] + [float(t) for ts in plan.start for t in ts]
    times += [float(t) for cs in plan.charges for c in cs for t in (c.start, c.end)]
    lo, hi = min(times), max(times)
    try:
        ok = _FIRST <= when + timedelta(seconds=lo) and when + timedelta(seconds=hi) <= _LAST
    except OverflowError:
        ok = False
    if not ok:
        raise ArgumentError(
            "start",
            f"{when.isoformat()} puts the orders' times (t = {lo:g} … {hi:g} s) outside the "
            "years 1–9999 an ISO 8601 timestamp can state; give a start such as 2026-01-31T08:00:00Z",
        )


def vda5050_orders(
    instance: Instance,
    plan: Plan,
    *,
    manufacturer: str = "beamroute",
    serial_prefix: str = "robot",
    serials: list[str] | None = None,
    map_id: str = "map",
    start: str | datetime = DEFAULT_START,
    header_id: int = 0,
    order_prefix: str | None = None,
) -> list[dict[str, Any]]:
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
    check_serials(names, K)
    if isinstance(header_id, bool) or not isinstance(header_id, int) or not 0 <= header_id <= MAX_HEADER_ID:
        raise ArgumentError("header_id", f"VDA 5050's headerId is a uint32, 0 to {MAX_HEADER_ID}; got {header_id!r}")
    when = parse_start(start) if isinstance(start, str) else start
    _check_charges(instance, plan)
    _check_times(when, instance, plan)
    prefix = order_prefix if order_prefix is not None else (instance.name or "beamroute")
    return [
        _order(
            instance,
            plan,
            k,
            serial=names[k],
            manufacturer=manufacturer,
            map_id=map_id,
            start=when,
            header_id=header_id,
            order_prefix=prefix,
        )
        for k in range(K)
    ]


def _is_order(path: Path) -> bool:
    """``path`` is a regular ``<serial>.json`` file holding a VDA 5050 order (an earlier export)."""
    if not (path.name.endswith(".json") and SERIAL_RE.fullmatch(path.name[:-5])):
        return False
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > 64 * 2**20:
            return False
        with open(path, "rb") as fh:
            doc = json.loads(fh.read())
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(doc, dict) and {"orderId", "serialNumber", "nodes", "edges"} <= set(doc)


def earlier_orders(folder: str | Path) -> list[Path]:
    """The files of an existing export folder, each an order of an earlier export (they are
    replaced with the folder), or a ValueError naming the first that is not — a folder holding
    anything else is refused, never emptied. ``[]``: the folder is missing or empty.

    Raises:
        ValueError: ``folder`` holds something that is not an earlier order, or is not a folder.
    """
    folder = Path(folder)
    try:
        st = os.stat(folder)
    except FileNotFoundError:
        return []
    if not stat.S_ISDIR(st.st_mode):
        raise ArgumentError("out", f"{folder} exists and is {file_kind(st.st_mode)}, not a folder; give a folder")
    if Path(os.path.realpath(folder)).parent == Path(os.path.realpath(folder)):
        raise ArgumentError("out", f"{folder} is the root folder; give a folder of its own for the orders")
    found = []
    for entry in sorted(folder.iterdir()):
        if not _is_order(entry):
            raise ArgumentError(
                "out",
                f"{folder} holds {entry.name[:60]!r}, which is not a VDA 5050 order of an "
                "earlier export; the folder is written as one unit (its old orders replaced), so give "
                "a new or empty folder, or one holding only orders",
            )
        found.append(entry)
    return found


_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one step (Linux ``renameat2(RENAME_EXCHANGE)``); ``False`` when
    the system has no such call (the caller then renames twice)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd = -100
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL):
        return False
    raise OSError(code, os.strerror(code), os.fspath(b))


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_vda5050(folder: str | Path, instance: Instance, plan: Plan, **options: Any) -> list[Path]:
    """Write :func:`vda5050_orders` as ``folder/<serialNumber>.json``, the folder as one unit:
    the orders go to a new folder beside it (``.NAME.XXXXXXXX.tmp``), which then replaces
    ``folder`` in one rename (swapped with an existing one, whose earlier orders are removed —
    :func:`earlier_orders`: a folder holding anything else is refused). A failure leaves
    ``folder`` as it was. Returns the paths, robot by robot.

    Raises:
        ValueError: bad options (:func:`vda5050_orders`) or a folder that is not an export's.
        OSError: the folder cannot be written (``filename`` names it).
    """
    orders = vda5050_orders(instance, plan, **options)
    folder = Path(folder)
    planted = planted_link(folder)
    if planted is not None:
        raise PlantedLinkError(
            errno.EACCES,
            f"leads through {planted}, a symbolic link of another user in a sticky "
            "world-writable folder; it is not followed",
            os.fspath(folder),
        )
    earlier = earlier_orders(folder)
    target = Path(os.path.realpath(folder))
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = target.with_name(f".{target.name[:80]}.{secrets.token_hex(4)}.tmp")
        os.mkdir(stage, 0o777)
    except OSError as exc:
        raise OSError(exc.errno or errno.EIO, exc.strerror or str(exc), os.fspath(folder)) from exc
    try:
        for order in orders:
            fd = os.open(
                stage / f"{order['serialNumber']}.json",
                os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0),
                0o666,
            )
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(json.dumps(order, indent=1) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        _fsync_dir(stage)
        if earlier and _exchange(stage, target):
            shutil.rmtree(stage, ignore_errors=True)  # it now holds the earlier orders
        elif earlier:
            old = target.with_name(f".{target.name[:80]}.{secrets.token_hex(4)}.old")
            os.rename(target, old)
            try:
                os.rename(stage, target)
            except BaseException:
                os.rename(old, target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(stage, target)  # replaces an empty folder
        _fsync_dir(target.parent)
    except BaseException as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OSError(exc.errno or errno.EIO, exc.strerror or str(exc), os.fspath(folder)) from exc
        raise
    return [folder / f"{order['serialNumber']}.json" for order in orders]
