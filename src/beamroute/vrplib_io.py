"""Reading Solomon VRPTW instances and VRPLIB solution files (issue 5).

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

The parsing itself is done by the ``vrplib`` package (``vrplib.read_instance(path,
instance_format="solomon")``). Before that, the text is checked here line by line so that a
malformed file raises :class:`~beamroute.instance.InstanceError` naming the line and what is
wrong, rather than a bare parser error.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .instance import Instance, InstanceError, read_text_file

__all__ = ["read_solomon", "read_vrplib_solution", "SOLOMON_COLUMNS"]

#: Column header words of a Solomon file (spacing varies between files).
SOLOMON_COLUMNS = ("CUST", "NO.", "XCOORD.", "YCOORD.", "DEMAND", "READY", "TIME", "DUE", "DATE", "SERVICE")


def _lines(path: Path) -> list[tuple[int, str]]:
    """Non-empty, stripped, non-comment lines with their 1-based line numbers (as vrplib reads them)."""
    text = read_text_file(path, "Solomon instance file")
    out = []
    for no, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            out.append((no, s))
    return out


def _check_solomon_text(path: Path) -> int:
    """Check the layout of a Solomon file; return the number of data rows (depot + customers)."""
    lines = _lines(path)
    where = f"{path.name}"
    if not lines:
        raise InstanceError("<file>", f"{where} is empty; a Solomon file starts with the instance name")
    expect = [
        (1, lambda s: "VEHICLE" in s, "the line 'VEHICLE'"),
        (2, lambda s: "NUMBER" in s and "CAPACITY" in s, "the line 'NUMBER CAPACITY'"),
        (3, None, "the vehicle count and capacity"),
        (4, lambda s: "CUSTOMER" in s, "the line 'CUSTOMER'"),
        (5, lambda s: all(word in s for word in SOLOMON_COLUMNS),
         "the column header 'CUST NO. XCOORD. YCOORD. DEMAND READY TIME DUE DATE SERVICE TIME'"),
    ]
    for idx, test, what in expect:
        if idx >= len(lines):
            raise InstanceError("<file>", f"{where} ends early: expected {what} after line {lines[-1][0]}")
        no, s = lines[idx]
        if test is None:
            parts = s.split()
            if len(parts) != 2 or not all(p.isdigit() for p in parts):
                raise InstanceError("vehicle", f"{where} line {no}: expected two whole numbers "
                                    f"(vehicle count and capacity), got {s[:60]!r}")
        elif not test(s):
            raise InstanceError("<file>", f"{where} line {no}: expected {what}, got {s[:60]!r}")
    rows = lines[6:]
    if len(rows) < 2:
        raise InstanceError("nodes", f"{where}: needs the depot row (customer 0) and at least one customer row, "
                            f"found {len(rows)} data row(s)")
    for k, (no, s) in enumerate(rows):
        parts = s.split()
        if len(parts) != 7:
            raise InstanceError("nodes", f"{where} line {no}: a customer row has 7 numbers (number, x, y, demand, "
                                f"ready time, due date, service time), got {len(parts)}: {s[:60]!r}")
        for p in parts:
            try:
                int(p)
            except ValueError:
                try:
                    float(p)
                except ValueError:
                    raise InstanceError("nodes", f"{where} line {no}: {p!r} is not a number") from None
                raise InstanceError("nodes", f"{where} line {no}: {p!r} is not a whole number "
                                    "(the Solomon format, as vrplib reads it, holds integers)") from None
        if int(parts[0]) != k:
            raise InstanceError("nodes", f"{where} line {no}: customer number {parts[0]} out of order; rows must "
                                f"number the depot 0 and the customers 1, 2, … in order (expected {k})")
    return len(rows)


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
    import vrplib

    path = Path(path)
    n_rows = _check_solomon_text(path)
    try:
        data = vrplib.read_instance(path, instance_format="solomon", compute_edge_weights=False)
    except (RuntimeError, ValueError, IndexError) as exc:
        raise InstanceError("<file>", f"{path.name}: vrplib cannot read it as a Solomon instance ({exc})") from None
    try:
        xy = np.asarray(data["node_coord"], dtype=float).reshape(n_rows, 2)
        tw = np.asarray(data["time_window"], dtype=float).reshape(n_rows, 2)
        st = np.asarray(data["service_time"], dtype=float).reshape(n_rows)
    except (KeyError, ValueError) as exc:
        raise InstanceError("<file>", f"{path.name}: unexpected data from vrplib ({exc})") from None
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
        raise InstanceError(f"nodes[{k - 1}].service_s",
                            f"{path.name}: customer {k} has service time {st[k]:g}; beamroute needs a positive one")
    n = n_rows - 1
    if isinstance(robots, bool) or not isinstance(robots, (int, np.integer)) or robots < 1:
        raise InstanceError("robots", f"must be a whole number >= 1, got {robots!r}")
    if robots > n:
        raise InstanceError("robots", f"{robots} robots but {path.name} has only {n} customers; every robot "
                            "must serve at least one (paper p1)")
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
        name=str(name if name is not None else data.get("name", path.stem)),
    )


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
    import vrplib

    path = Path(path)
    lines = _lines(path)
    if not any("Route" in s for _, s in lines):
        raise InstanceError("<file>", f"{path.name}: no 'Route #k: …' line; not a VRPLIB solution file")
    for no, s in lines:
        if "Route" in s:
            body = s.split(":", 1)[1] if ":" in s else ""
            for tok in body.split():
                if not tok.isdigit():
                    raise InstanceError("routes", f"{path.name} line {no}: {tok!r} is not a customer number")
    sol = vrplib.read_solution(path)
    routes = [list(map(int, r)) for r in sol.get("routes", [])]
    cost = sol.get("cost")
    try:
        cost = float(cost) if cost is not None else None
    except (TypeError, ValueError):
        raise InstanceError("cost", f"{path.name}: the cost {cost!r} is not a number") from None
    if cost is not None and not math.isfinite(cost):
        raise InstanceError("cost", f"{path.name}: the cost is not a finite number")
    return {"routes": routes, "cost": cost}
