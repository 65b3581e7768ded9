"""Chargers and batteries on a floor instance (``beamroute generate --floor … --chargers N
--battery-wh C``; ``docs/floors.md``, "Chargers and batteries").

:func:`floor_chargers` places the chargers of a lane-graph floor at vertices: the floor's own
charging spots first (Open-RMF's ``is_charger``), then the vertices nearest the depot that hold
no task; :func:`matrix_chargers` puts those of a travel-time matrix at task nodes (a matrix has
no other places). :func:`fleet_batteries` gives every robot the same :class:`Battery`. The
numbers are checked here; an error is a :class:`~beamroute.formats.floor_instance.FloorOptionError`
naming the argument (the CLI prints its flag).

*Nearest* is the round trip depot → vertex → depot at the robot's speed (lane limits and
one-way lanes count), ties broken by the lower vertex index — so the same floor, depot and
tasks always give the same chargers. A candidate must be reachable from the depot and back,
not a drawn-lane waypoint, and inside a cell of the network (a charge is served like a long
stay there); a flagged charging spot that is not is skipped.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..battery import Battery, Charger
from ..checks import finite, positive, whole
from ..lanes import LaneGraph
from ..network import Network
from .floor_data import FloorGraph, FloorMatrix

__all__ = [
    "CHARGE_RATE_W",
    "CHARGER_CAPACITY",
    "WH_PER_M",
    "WH_PER_SERVICE_S",
    "RESERVE_SHARE",
    "charger_options",
    "floor_chargers",
    "matrix_chargers",
    "fleet_batteries",
]

#: Default charging power, watts: a small AMR's docking charger (a 24 V pack at about 20 A).
CHARGE_RATE_W = 500.0
#: Default robots charging at once at one charger.
CHARGER_CAPACITY = 1
#: Default consumption, Wh per metre driven: a ~100 kg AMR drawing ~150 W at ~1 m/s
#: (150 W / 3600 s·Wh⁻¹ ≈ 0.04 Wh/m), rounded up.
WH_PER_M = 0.05
#: Default consumption, Wh per second of service: a robot standing to be served draws no
#: motor power (its electronics are small beside driving).
WH_PER_SERVICE_S = 0.0
#: Default reserve, a share of the capacity: the robot never plans below a tenth of its battery.
RESERVE_SHARE = 0.10

Error = Callable[[str, str], Exception]


def charger_options(count: Any, rate_w: Any, capacity: Any, *, error: Error) -> tuple[int, float, int]:
    """``(count, rate_w, capacity)`` checked, the defaults for ``None``; ``rate_w`` or
    ``capacity`` given with no chargers is an error (it would silently do nothing)."""
    n = 0 if count is None else whole(count, "chargers", lo=0, error=error)
    if n == 0:
        for field, value in (("charge_rate_w", rate_w), ("charger_capacity", capacity)):
            if value is not None:
                raise error(field, "sets the chargers, and none are asked for; ask for chargers or drop it")
    rate = CHARGE_RATE_W if rate_w is None else positive(rate_w, "charge_rate_w", "power in watts", error=error)
    cap = CHARGER_CAPACITY if capacity is None else whole(capacity, "charger_capacity", lo=1, error=error)
    return n, rate, cap


def fleet_batteries(
    robots: int,
    battery_wh: Any,
    *,
    initial_wh: Any = None,
    reserve_wh: Any = None,
    wh_per_m: Any = None,
    wh_per_service_s: Any = None,
    error: Error,
) -> tuple[Battery, ...] | None:
    """One :class:`Battery` of ``battery_wh`` per robot, or ``None`` without a capacity.

    Defaults: ``initial_wh`` the capacity (a full battery at the start of the shift),
    ``reserve_wh`` :data:`RESERVE_SHARE` of it, ``wh_per_m`` :data:`WH_PER_M`,
    ``wh_per_service_s`` :data:`WH_PER_SERVICE_S`. A consumption or level given without a
    capacity is an error.
    """
    rest = {
        "initial_wh": initial_wh,
        "reserve_wh": reserve_wh,
        "wh_per_m": wh_per_m,
        "wh_per_service_s": wh_per_service_s,
    }
    if battery_wh is None:
        for field, value in rest.items():
            if value is not None:
                raise error(field, "sets the batteries, and none are given; give their capacity or drop it")
        return None
    cap = positive(battery_wh, "battery_wh", "energy in Wh", error=error)

    def amount(field: str, value: Any, default: float) -> float:
        return default if value is None else finite(value, field, "a finite number of Wh", minimum=0.0, error=error)

    reserve = amount("reserve_wh", reserve_wh, round(RESERVE_SHARE * cap, 9))  # 0.3, not 0.30000000000000004
    init = amount("initial_wh", initial_wh, cap)
    if init > cap:
        raise error("initial_wh", f"{init:g} Wh is more than the battery's capacity of {cap:g} Wh")
    if reserve >= cap:
        raise error("reserve_wh", f"{reserve:g} Wh leaves nothing of the battery's capacity of {cap:g} Wh")
    if init < reserve:
        field = "initial_wh" if initial_wh is not None else "reserve_wh"
        by = "" if reserve_wh is not None else f" (by default {RESERVE_SHARE:.0%} of the capacity)"
        raise error(field, f"the shift would start at {init:g} Wh, below the reserve of {reserve:g} Wh{by}")
    per_m = (
        WH_PER_M
        if wh_per_m is None
        else finite(wh_per_m, "wh_per_m", "a finite number of Wh", minimum=0.0, error=error)
    )
    per_s = (
        WH_PER_SERVICE_S
        if wh_per_service_s is None
        else finite(wh_per_service_s, "wh_per_service_s", "a finite number of Wh", minimum=0.0, error=error)
    )
    return (Battery(cap, init, reserve, per_m, per_s),) * robots


def _nearest(round_trip: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """``candidates`` by round trip, then index."""
    candidates = np.asarray(candidates, dtype=np.int64)
    return candidates[np.lexsort((candidates, round_trip[candidates]))]


def floor_chargers(
    floor: FloorGraph,
    graph: LaneGraph,
    depot: int,
    tasks: np.ndarray,
    count: int,
    rate_w: float,
    capacity: int,
    speed: float,
    network: Network | None,
    *,
    error: Error,
) -> tuple[Charger, ...]:
    """``count`` chargers at vertices of ``graph``: the floor's charging spots nearest the depot
    first, then the nearest vertices that hold no task (the depot among them). Each is
    ``Charger(f"charger {vertex name}", its position, rate_w, capacity, vertex=v)``, in that order."""
    if count == 0:
        return ()
    trip = graph.times_from([depot], speed)[0] + graph.times_to([depot], speed)[0]
    ok = np.isfinite(trip) & ~floor.waypoint
    if network is not None:
        ok &= np.asarray(network.in_cells(graph.xy), dtype=bool)
    spots = _nearest(trip, np.flatnonzero(ok & floor.charger))
    free = np.ones(len(graph.xy), dtype=bool)
    free[np.asarray(tasks, dtype=np.int64)] = False
    rest = _nearest(trip, np.flatnonzero(ok & free & ~floor.charger))
    chosen = np.r_[spots, rest][:count]
    if len(chosen) < count:
        raise error(
            "chargers",
            f"{count} chargers but the floor has only {len(chosen)} places for them "
            f"({len(spots)} charging spots, {len(rest)} other vertices without a task that the depot "
            "reaches and is reached from, inside the cells); ask for fewer",
        )
    return tuple(
        Charger(
            name=f"charger {graph.names[v]}",
            xy=(float(graph.xy[v, 0]), float(graph.xy[v, 1])),
            rate_w=rate_w,
            capacity=capacity,
            vertex=int(v),
        )
        for v in chosen.tolist()
    )


def matrix_chargers(
    floor: FloorMatrix, depot: int, rows: np.ndarray, count: int, rate_w: float, capacity: int, *, error: Error
) -> tuple[Charger, ...]:
    """``count`` chargers at the task nodes of a matrix floor (its only places: a matrix has no
    times to anywhere else), at the distinct task rows nearest the depot (round trip, ties by
    visit node); each ``at_node`` the first task on its row, named ``charger <row name>``."""
    if count == 0:
        return ()
    first: dict[int, int] = {}
    for k, r in enumerate(np.asarray(rows, dtype=np.int64).tolist()):
        first.setdefault(r, k + 1)
    if count > len(first):
        raise error(
            "chargers",
            f"{count} chargers but a travel-time matrix has only its {len(first)} task rows to put them at; "
            "ask for fewer",
        )
    m = floor.matrix
    order = sorted(first, key=lambda r: (float(m[depot, r] + m[r, depot]), first[r]))[:count]
    return tuple(
        Charger(name=f"charger {floor.names[r]}", xy=(0.0, 0.0), rate_w=rate_w, capacity=capacity, node=first[r])
        for r in order
    )
