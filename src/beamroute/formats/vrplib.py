"""Reading Solomon VRPTW and VRPLIB (``.vrp``) instances and VRPLIB solution files.

A Solomon file (e.g. C201–C208) becomes a plain routing :class:`~beamroute.instance.Instance`:

* customers 1..N (file rows after the depot, in order) become visit nodes 1..N: their
  coordinates, ``[READY TIME, DUE DATE]`` as the window for the start of service and
  ``SERVICE TIME`` as the service time;
* row 0 is the depot: its coordinates are the depot position and its window the depot window
  ``[e_0, l_0]`` (robots leave at ``e_0`` and must be back by ``l_0``); its service time is
  ignored;
* ``DEMAND`` and the vehicle ``CAPACITY`` are ignored — dropping a constraint can only lower
  the optimum — and so is the vehicle count: the caller chooses the number of robots;
* speed 1, so the travel time is the Euclidean distance, unrounded (the Solomon/DIMACS
  convention of truncating distances to one decimal is *not* applied);
* no network (``network=None``) and conflict model ``"none"``;
* ``allow_wait=True`` by default: Solomon's rules let a vehicle wait when it is early, which
  is also what makes these instances solvable.

A VRPLIB ``.vrp`` file (:func:`read_vrplib`) becomes the same kind of instance: its one depot,
its other nodes as visit nodes in file order, ``TIME_WINDOW_SECTION`` and service times if it
has them.

The file is read once (``read_text_file``: a device is refused, the size is capped) and the
text parsed by the ``vrplib`` package (``vrplib.parse.parse_solomon``, ``parse_vrplib``,
``parse_solution``). Before that, the text is checked here line by line so that a
malformed file raises :class:`~beamroute.instance.InstanceError` naming the line and what is
wrong, rather than a bare parser error.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from vrplib.parse import parse_solomon, parse_solution, parse_vrplib

from ..checks import whole
from ..instance import Instance, InstanceError
from .inputs import PARSE_COST, read_text_file

__all__ = ["read_solomon", "read_vrplib", "read_vrplib_solution", "SOLOMON_COLUMNS"]

#: Column header words of a Solomon file (spacing varies between files).
SOLOMON_COLUMNS = ("CUST", "NO.", "XCOORD.", "YCOORD.", "DEMAND", "READY", "TIME", "DUE", "DATE", "SERVICE")


#: Largest magnitude of a Solomon number: integers beyond 2**53 have no exact float (and vrplib
#: reads them as C longs).
MAX_SOLOMON_INT = 2**53


def _lines(text: str) -> list[tuple[int, str]]:
    """Non-empty, stripped, non-comment lines with their 1-based line numbers (as vrplib reads them)."""
    out = []
    for no, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            out.append((no, s))
    return out


def _check_solomon_text(path: Path, text: str) -> int:
    """Check the layout of a Solomon file's ``text``; return the number of data rows (depot + customers)."""
    lines = _lines(text)
    where = f"{path.name}"
    if not lines:
        raise InstanceError("<file>", f"{where} is empty; a Solomon file starts with the instance name")
    expect = [
        (1, lambda s: "VEHICLE" in s, "the line 'VEHICLE'"),
        (2, lambda s: "NUMBER" in s and "CAPACITY" in s, "the line 'NUMBER CAPACITY'"),
        (3, None, "the vehicle count and capacity"),
        (4, lambda s: "CUSTOMER" in s, "the line 'CUSTOMER'"),
        (
            5,
            lambda s: all(word in s for word in SOLOMON_COLUMNS),
            "the column header 'CUST NO. XCOORD. YCOORD. DEMAND READY TIME DUE DATE SERVICE TIME'",
        ),
    ]
    for idx, test, what in expect:
        if idx >= len(lines):
            raise InstanceError("<file>", f"{where} ends early: expected {what} after line {lines[-1][0]}")
        no, s = lines[idx]
        if test is None:
            parts = s.split()
            if len(parts) != 2 or not all(p.isascii() and p.isdigit() for p in parts):
                raise InstanceError(
                    "vehicle",
                    f"{where} line {no}: expected two whole numbers (vehicle count and capacity), got {s[:60]!r}",
                )
        elif not test(s):
            raise InstanceError("<file>", f"{where} line {no}: expected {what}, got {s[:60]!r}")
    rows = lines[6:]
    if len(rows) < 2:
        raise InstanceError(
            "nodes",
            f"{where}: needs the depot row (customer 0) and at least one customer row, found {len(rows)} data row(s)",
        )
    for k, (no, s) in enumerate(rows):
        parts = s.split()
        if len(parts) != 7:
            raise InstanceError(
                "nodes",
                f"{where} line {no}: a customer row has 7 numbers (number, x, y, demand, "
                f"ready time, due date, service time), got {len(parts)}: {s[:60]!r}",
            )
        for p in parts:
            _solomon_int(p, f"{where} line {no}")
        if int(parts[0]) != k:
            raise InstanceError(
                "nodes",
                f"{where} line {no}: customer number {parts[0]} out of order; rows must "
                f"number the depot 0 and the customers 1, 2, … in order (expected {k})",
            )
    return len(rows)


def _solomon_int(token: str, where: str) -> int:
    """A number of a Solomon data row: an ASCII integer of at most :data:`MAX_SOLOMON_INT`."""
    shown = repr(token) if len(token) <= 20 else f"{token[:20]!r}… ({len(token)} characters)"
    if token.isascii() and token.lstrip("+-").isdigit():
        if len(token) > 20 or abs(int(token)) > MAX_SOLOMON_INT:
            raise InstanceError(
                "nodes",
                f"{where}: {shown} is too large; numbers of a Solomon file are at most "
                f"{MAX_SOLOMON_INT:.3g} in magnitude",
            )
        return int(token)
    try:
        if not token.isascii():
            raise ValueError(token)
        float(token)
    except ValueError:
        raise InstanceError("nodes", f"{where}: {shown} is not a number") from None
    raise InstanceError(
        "nodes", f"{where}: {shown} is not a whole number (the Solomon format, as vrplib reads it, holds integers)"
    )


def read_solomon(path: str | Path, robots: int, *, allow_wait: bool = True, name: str | None = None) -> Instance:
    """Read a Solomon VRPTW file as a plain routing instance (see the module docstring).

    Args:
        path: the Solomon text file (e.g. ``C201.txt``).
        robots: number of robots K (each must serve at least one customer, paper p1).
        allow_wait: robots may wait before service (Solomon's rule; default ``True``).
        name: instance label (default: the name line of the file).

    Returns:
        An :class:`Instance` with ``n`` = number of customers, speed 1, ``network=None`` and
        conflict model ``"none"``.

    Raises:
        InstanceError: the file is missing or malformed, or its data is inconsistent (a due date
            before a ready time, a non-positive service time, …); the message names the line or
            the customer.
    """
    path = Path(path)
    text = read_text_file(path, "Solomon instance file", PARSE_COST["text"])
    n_rows = _check_solomon_text(path, text)
    try:
        data = parse_solomon(text, compute_edge_weights=False)
    except (RuntimeError, ValueError, IndexError) as exc:
        raise InstanceError("<file>", f"{path.name}: vrplib cannot read it as a Solomon instance ({exc})") from None
    try:
        xy = np.asarray(data["node_coord"], dtype=float).reshape(n_rows, 2)
        tw = np.asarray(data["time_window"], dtype=float).reshape(n_rows, 2)
        st = np.asarray(data["service_time"], dtype=float).reshape(n_rows)
    except (KeyError, ValueError) as exc:
        raise InstanceError("<file>", f"{path.name}: unexpected data from vrplib ({exc})") from None
    return _routing_instance(
        path, xy, tw, st, robots, allow_wait, str(name if name is not None else data.get("name", path.stem))
    )


def _routing_instance(
    path: Path, xy: np.ndarray, tw: np.ndarray, st: np.ndarray, robots: int, allow_wait: bool, name: str
) -> Instance:
    """Rows ``[depot, customer 1, …]`` of coordinates, windows and service times → an Instance
    (speed 1, no network, conflict model ``"none"``), after the checks both readers share."""
    n_rows = len(xy)
    for k in range(n_rows):
        if tw[k, 0] > tw[k, 1]:
            who = "the depot" if k == 0 else f"customer {k}"
            raise InstanceError(
                "nodes" if k else "depot_window_s",
                f"{path.name}: {who} has ready time {tw[k, 0]:g} after its due date {tw[k, 1]:g}",
            )
    bad = np.flatnonzero(st[1:] <= 0)
    if len(bad):
        k = int(bad[0]) + 1
        raise InstanceError(
            f"nodes[{k - 1}].service_s",
            f"{path.name}: customer {k} has service time {st[k]:g}; beamroute needs a positive one",
        )
    n = n_rows - 1
    robots = whole(robots, "robots", lo=1, error=InstanceError)
    if robots > n:
        raise InstanceError(
            "robots",
            f"{robots} robots but {path.name} has only {n} customers; every robot must serve at least one (paper p1)",
        )
    return Instance(
        xy=xy[1:],
        service=st[1:],
        windows=tw[1:],
        depot_xy=xy[0],
        depot_window=tw[0],
        robots=int(robots),
        speed=1.0,
        network=None,
        conflict_spec={"model": "none"},
        conflicts=np.zeros((0, 2), dtype=np.int64),
        allow_wait=bool(allow_wait),
        name=name,
    )


def _numbers(value, section: str, path: Path) -> np.ndarray:
    """``value`` as a float array, or an InstanceError naming the section."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an integer beyond a float
        raise InstanceError(section, f"{path.name}: {section} holds something that is not a number") from None
    if not np.isfinite(arr).all():
        raise InstanceError(section, f"{path.name}: {section} must hold finite numbers")
    return arr


def read_vrplib(path: str | Path, robots: int, *, allow_wait: bool = True, name: str | None = None) -> Instance:
    """Read a VRPLIB (TSPLIB-style ``.vrp``) instance as a plain routing instance.

    What is read, by ``vrplib.parse.parse_vrplib``:

    * ``NODE_COORD_SECTION`` (required: beamroute plans on floor positions, so a file that gives
      only an explicit ``EDGE_WEIGHT_SECTION`` is refused). Travel time = Euclidean distance at
      speed 1, *unrounded*, whatever ``EDGE_WEIGHT_TYPE`` says (TSPLIB's ``EUC_2D`` rounds to
      whole numbers; the Solomon reader does not round either);
    * ``DEPOT_SECTION``: exactly one depot, any node; the other nodes become visit nodes 1, 2, …
      in file order (with the depot first in the file, as usual, VRPLIB node ``i + 1`` is visit
      node ``i``, the numbering of VRPLIB solution files and :func:`read_vrplib_solution`);
    * ``TIME_WINDOW_SECTION`` (optional): the window of the start of service, the depot's row
      the depot window. Without it no window binds: every window is ``[0, H]`` with ``H`` the
      total service time plus (n + 1) × the diagonal of the nodes' bounding box, more than any
      single route can take;
    * ``SERVICE_TIME_SECTION`` or a ``SERVICE_TIME : s`` line (required; a robot communicates
      while it is served, so every customer needs a positive service time);
    * demands and capacity are ignored (as for Solomon files: that can only lower the optimum).

    Args and return as :func:`read_solomon`.

    Raises:
        InstanceError: missing or malformed file, no coordinates, not exactly one depot, no or a
            non-positive service time, a window whose start is after its end; the message names
            the section and the fix.
    """
    path = Path(path)
    text = read_text_file(path, "VRPLIB instance file (.vrp)", PARSE_COST["text"])
    if not text.strip():
        raise InstanceError("<file>", f"{path.name} is empty; a VRPLIB file starts with 'NAME : …' lines")
    try:
        data = parse_vrplib(text, compute_edge_weights=False)
    except (RuntimeError, ValueError, IndexError, KeyError, TypeError, AttributeError) as exc:  # vrplib's kinds
        raise InstanceError(
            "<file>", f"{path.name}: vrplib cannot read it as a VRPLIB instance ({type(exc).__name__}: {str(exc)[:80]})"
        ) from None
    if "node_coord" not in data:
        raise InstanceError(
            "NODE_COORD_SECTION",
            f"{path.name} has no NODE_COORD_SECTION; beamroute needs node "
            "positions (an EDGE_WEIGHT_SECTION alone does not place nodes on the floor)",
        )
    xy_all = _numbers(data["node_coord"], "NODE_COORD_SECTION", path)
    if xy_all.ndim != 2 or xy_all.shape[1] != 2 or len(xy_all) < 2:
        raise InstanceError(
            "NODE_COORD_SECTION",
            f"{path.name}: expected 'id x y' rows for the depot and at least "
            f"one customer, got an array of shape {xy_all.shape}",
        )
    N = len(xy_all)
    dim = data.get("dimension")
    if dim is not None and str(dim) != str(N):
        raise InstanceError("DIMENSION", f"{path.name}: DIMENSION is {dim} but NODE_COORD_SECTION has {N} rows")
    depots = _numbers(data.get("depot", []), "DEPOT_SECTION", path).astype(int).ravel()
    if len(depots) != 1 or not 0 <= depots[0] < N:
        raise InstanceError(
            "DEPOT_SECTION",
            f"{path.name}: needs exactly one depot, a node id from 1 to {N}, in "
            f"DEPOT_SECTION (ended by -1); found {(depots + 1).tolist()}",
        )
    order = np.concatenate([[depots[0]], np.delete(np.arange(N), depots[0])])
    st_raw = data.get("service_time")
    if st_raw is None:
        raise InstanceError(
            "SERVICE_TIME_SECTION",
            f"{path.name} gives no service times; add a "
            "SERVICE_TIME_SECTION or a 'SERVICE_TIME : s' line (seconds per customer)",
        )
    st = _numbers(st_raw, "SERVICE_TIME_SECTION", path)
    st = np.full(N, float(st)) if st.ndim == 0 else st.ravel()
    if len(st) != N:
        raise InstanceError("SERVICE_TIME_SECTION", f"{path.name}: {len(st)} service times for {N} nodes")
    if "time_window" in data:
        tw = _numbers(data["time_window"], "TIME_WINDOW_SECTION", path)
        if tw.shape != (N, 2):
            raise InstanceError(
                "TIME_WINDOW_SECTION",
                f"{path.name}: expected 'id ready due' rows for all {N} nodes, got an array of shape {tw.shape}",
            )
    else:
        span = np.ptp(xy_all, axis=0)
        horizon = float(st.sum() - st[depots[0]] + (N + 1) * math.hypot(*span))
        tw = np.tile([0.0, horizon], (N, 1))
    label = str(name if name is not None else data.get("name", path.stem))
    return _routing_instance(path, xy_all[order], tw[order], st[order], robots, allow_wait, label)


def read_vrplib_solution(path: str | Path) -> dict:
    """Read a VRPLIB solution file (``Route #k: c1 c2 …`` lines and ``Cost x``).

    Returns:
        ``{"routes": [[c1, c2, …], …], "cost": float | None}``; customer numbers are the
        visit-node numbers of the instance read by :func:`read_solomon`, so
        ``Plan.from_routes(instance, sol["routes"])`` times the solution (routes beyond the
        instance's robot count must be dealt with by the caller).

    Raises:
        InstanceError: missing file, no routes, or a route entry that is not a whole number.
    """
    path = Path(path)
    text = read_text_file(path, "VRPLIB solution file", PARSE_COST["text"])
    lines = _lines(text)
    if not any("Route" in s for _, s in lines):
        raise InstanceError("<file>", f"{path.name}: no 'Route #k: …' line; not a VRPLIB solution file")
    for no, s in lines:
        if "Route" in s:
            body = s.split(":", 1)[1] if ":" in s else ""
            for tok in body.split():
                if not (tok.isascii() and tok.isdigit()):
                    raise InstanceError("routes", f"{path.name} line {no}: {tok!r} is not a customer number")
    sol = parse_solution(text)
    routes = [list(map(int, r)) for r in sol.get("routes", [])]
    cost = sol.get("cost")
    try:
        cost = float(cost) if cost is not None else None
    except (TypeError, ValueError):
        raise InstanceError("cost", f"{path.name}: the cost {cost!r} is not a number") from None
    if cost is not None and not math.isfinite(cost):
        raise InstanceError("cost", f"{path.name}: the cost is not a finite number")
    return {"routes": routes, "cost": cost}
