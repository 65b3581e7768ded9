"""An instance on a real floor (``beamroute generate --floor``).

:func:`floor_instance` puts tasks and the depot on the vertices of a floor read by
:func:`beamroute.formats.floors.read_floor` and returns an :class:`~beamroute.instance.Instance`
with the floor's travel model:

* a lane graph (Open-RMF, Nav2) gives the ``graph`` model
  (:class:`~beamroute.travel.GraphTravel`): travel is the shortest path at ``min(robot speed,
  lane limit)``; every task and the depot keep their vertex position as ``xy_m`` (the channel
  model serves them there);
* a matrix (CSV) gives the ``matrix`` model (:class:`~beamroute.travel.MatrixTravel`) on the
  rows of the depot and the tasks; it has no positions, so no network (``conflicts: none``).

Tasks are named vertices, or ``random_tasks`` distinct vertices drawn with ``seed`` from those
the depot can reach and be reached from (never the depot, never a drawn-lane waypoint). The
depot is a named vertex, else the first charger, else the first parking spot, else vertex 0.
The mmWave network is given (``bs_xy``), or a hexagonal grid of cells of side ``cell_side``
covering the floor's bounding box (:func:`hex_cover`; default side :func:`default_cell_side`).
Chargers and batteries (``chargers``, ``battery_wh``, …) are placed and built by
:mod:`beamroute.formats.floor_energy`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..checks import whole
from ..errors import FieldError
from ..instance import DEFAULTS, Instance
from ..instance_conflicts import check_conflict_spec, model_pairs
from ..instance_fields import InstanceWarning
from ..lanes import LaneError, LaneGraph
from ..network import SQRT3, Network, from_positions
from ..shift_rules import Resource
from ..travel import GraphTravel, MatrixTravel
from .floor_data import FloorGraph, FloorMatrix
from .floor_energy import charger_options, fleet_batteries, floor_chargers, matrix_chargers

__all__ = ["floor_instance", "hex_cover", "default_cell_side", "MIN_CELL_SIDE_M", "MAX_HEX_CELLS", "FloorOptionError"]


class FloorOptionError(FieldError):
    """A choice of tasks, depot or cells that does not fit the floor; ``field`` names the argument
    of :func:`floor_instance` (``tasks``, ``depot``, ``random_tasks``, ``bs_xy``, ``cell_side``),
    ``reason`` what is wrong: ``random_tasks: must be …``."""

    argument = True

    @property
    def option(self) -> str:
        """The argument at fault (the same as ``field``)."""
        return str(self.field)


#: The smallest default cell side, metres (a floor a few metres across still gets real cells).
MIN_CELL_SIDE_M = 2.0
#: The most cells :func:`hex_cover` lays out (the network's per-pair geometry is ``[B, B]``):
#: beyond it a ``--cell-side`` far too small for the floor is bad input, not a memory error.
MAX_HEX_CELLS = 2_000


def default_cell_side(xy: ArrayLike) -> float:
    """The default cell side for a floor with vertices ``xy`` (metres): a quarter of the
    bounding box's longer side, between :data:`MIN_CELL_SIDE_M` and the paper's 50 m — so a
    20 m floor gets 5 m cells (about three cells across), a 400 m hall 50 m ones."""
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    extent = float(np.ptp(pts, axis=0).max()) if len(pts) else 0.0
    return float(min(max(extent / 4.0, MIN_CELL_SIDE_M), DEFAULTS.cell_side_m))


def hex_cover(xy: ArrayLike, cell_side: float) -> np.ndarray:
    """``[B, 2]``, metres: base stations of a hexagonal grid (SPEC §1 orientation, neighbours
    ``√3·l`` apart at 0° and 60°) whose cells cover the bounding box of ``xy``.

    The lattice starts at the box's lower-left corner; a cell is kept when its centre is within
    ``l`` (a hexagon's circumradius) of the box, which keeps every hexagon that meets it.
    """
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    side = float(cell_side)
    d = SQRT3 * side
    e1, e2 = np.array([d, 0.0]), np.array([d / 2.0, d * SQRT3 / 2.0])
    with np.errstate(over="ignore", invalid="ignore"):  # an absurd extent is judged, not warned about
        rough = float(((hi[1] - lo[1] + 2 * side) / e2[1] + 3) * ((hi[0] - lo[0] + 2 * side) / d + 3))
    if not rough <= 2 * MAX_HEX_CELLS:  # the lattice points tried, about twice the cells kept (or NaN, inf)
        many = f"{rough / 2:.3g}" if rough < 1e15 or not math.isfinite(rough) else f"{rough / 2:.1e}"
        raise FloorOptionError(
            "cell_side",
            f"{side:g} m cells would need about {many} cells to cover "
            f"the {hi[0] - lo[0]:g} m × {hi[1] - lo[1]:g} m floor (at most {MAX_HEX_CELLS:,}); "
            "give a larger side, or the base stations",
        )
    rows = int(math.ceil((hi[1] - lo[1] + 2 * side) / e2[1])) + 1
    out = []
    for r in range(-1, rows + 1):
        base = lo + r * e2
        shift = int(math.floor((lo[0] - side - base[0]) / d))  # first column left of the box
        cols = int(math.ceil((hi[0] - lo[0] + 2 * side) / d)) + 2
        for q in range(shift, shift + cols + 1):
            c = base + q * e1
            gap = np.maximum(np.maximum(lo - c, c - hi), 0.0)
            if float(np.hypot(*gap)) <= side * (1 + 1e-9):
                out.append(c)
    return np.array(out).reshape(-1, 2)


def _depot_vertex(floor: FloorGraph, graph: LaneGraph, depot: str | None) -> int:
    if depot is not None:
        return _vertex(graph, depot, "depot")
    for flag in (floor.charger, floor.parking):
        hits = np.flatnonzero(flag & ~floor.waypoint)
        if len(hits):
            return int(hits[0])
    return 0


def _vertex(graph: LaneGraph, ref: str, option: str) -> int:
    try:
        return graph.vertex(ref.strip())
    except LaneError as exc:
        raise FloorOptionError(option, f"{exc.field}: {exc.reason}") from None


def _draw_tasks(
    floor: FloorGraph, graph: LaneGraph, depot: int, count: int, seed: int | None, speed: float
) -> np.ndarray:
    """``count`` distinct vertices drawn with ``seed`` among those reachable from and to the depot."""
    there = np.isfinite(graph.times_from([depot], speed)[0])
    back = np.isfinite(graph.times_to([depot], speed)[0])
    ok = np.flatnonzero(there & back & ~floor.waypoint)
    ok = ok[ok != depot]
    if count > len(ok):
        raise FloorOptionError(
            "random_tasks",
            f"{count} tasks but only {len(ok)} vertices other than the depot can "
            "be reached from it and back; ask for fewer (or name the tasks)",
        )
    rng = np.random.default_rng(seed)
    return np.sort(rng.choice(ok, size=count, replace=False)).astype(np.int64)


def _task_vertices(
    floor: FloorGraph | FloorMatrix,
    graph: LaneGraph | None,
    depot: int,
    tasks: Sequence[str] | None,
    random_tasks: int | None,
    seed: int | None,
    speed: float,
) -> np.ndarray:
    if tasks is not None and random_tasks is not None:
        raise FloorOptionError("tasks", "give the tasks by name or a number of random tasks, not both")
    if tasks is not None:
        if not tasks:
            raise FloorOptionError("tasks", "no task named; give vertex names (or indices) separated by commas")
        if graph is not None:
            return np.array([_vertex(graph, t, "tasks") for t in tasks], dtype=np.int64)
        return np.array([_row(floor, t, "tasks") for t in tasks], dtype=np.int64)
    if random_tasks is not None:
        if isinstance(floor, FloorMatrix):
            rows = np.array([i for i in range(floor.n_vertices) if i != depot])
            if random_tasks > len(rows):
                raise FloorOptionError(
                    "random_tasks", f"{random_tasks} tasks but the matrix has {len(rows)} rows besides the depot"
                )
            return np.sort(np.random.default_rng(seed).choice(rows, size=random_tasks, replace=False))
        assert graph is not None and isinstance(floor, FloorGraph)
        return _draw_tasks(floor, graph, depot, random_tasks, seed, speed)
    if isinstance(floor, FloorMatrix):  # every row but the depot
        return np.array([i for i in range(floor.n_vertices) if i != depot], dtype=np.int64)
    raise FloorOptionError("tasks", "a lane-graph floor needs its tasks: name them or ask for a number of random ones")


def _row(floor: FloorGraph | FloorMatrix, ref: str, option: str) -> int:
    ref = ref.strip()
    i = floor.index(ref)
    if i is None and ref.isascii() and ref.isdigit() and int(ref) < floor.n_vertices:
        i = int(ref)
    if i is None:
        shown = ", ".join(repr(s) for s in floor.names[:5])
        raise FloorOptionError(
            option, f"no row named {ref!r} in the matrix; its names: {shown}{', …' if floor.n_vertices > 5 else ''}"
        )
    return i


def floor_instance(
    floor: FloorGraph | FloorMatrix,
    robots: int,
    *,
    tasks: Sequence[str] | None = None,
    random_tasks: int | None = None,
    depot: str | None = None,
    seed: int | None = 0,
    bs_xy: ArrayLike | None = None,
    cell_side: float | None = None,
    beams: int = DEFAULTS.beams,
    conflicts: str = DEFAULTS.conflicts,
    threshold_db: float | None = None,
    service_s: float = DEFAULTS.service_s,
    window_s: tuple[float, float] = DEFAULTS.window_s,
    depot_window_s: tuple[float, float] = DEFAULTS.depot_window_s,
    speed_mps: float = DEFAULTS.speed_mps,
    allow_wait: bool = False,
    name: str | None = None,
    channel: str | None = None,
    robots_may_idle: bool = True,
    station_capacity: int | None = 1,
    mutex: str = "refuse",
    balance: bool = True,
    chargers: int | None = None,
    charge_rate_w: float | None = None,
    charger_capacity: int | None = None,
    battery_wh: float | None = None,
    initial_wh: float | None = None,
    reserve_wh: float | None = None,
    wh_per_m: float | None = None,
    wh_per_service_s: float | None = None,
) -> Instance:
    """An instance on ``floor`` (see the module docstring).

    Args:
        floor: from :func:`beamroute.formats.floors.read_floor`.
        robots: K.
        tasks: vertex names (or 0-based indices as text) of the tasks, in visit-node order.
        random_tasks: draw this many task vertices instead (seeded by ``seed``).
        depot: the depot's vertex name (or index); default charger, parking spot, vertex 0.
        bs_xy: ``[B, 2]`` base stations, metres; default :func:`hex_cover` of the floor.
        cell_side: hexagon side ``l``, metres; default :func:`default_cell_side`.
        beams, conflicts, threshold_db, service_s, window_s, depot_window_s, speed_mps,
        allow_wait, channel: as for :func:`beamroute.instance.generate`.
        robots_may_idle: robots may serve nothing (default true on a floor: a warehouse fleet
            is sized for the busy hour, not for this batch of tasks).
        station_capacity: the tasks on one vertex (or matrix row) share it as a
            :class:`~beamroute.shift_rules.Resource` of this capacity, named after the vertex: by
            default one robot at a station at a time; ``None`` or 0: no station resources.
        mutex: what to do with the floor's Open-RMF mutex groups (a robot at a vertex or on a
            lane of a group holds it; beamroute plans services, not lane traversals): ``refuse``
            (default: a :class:`FloorOptionError` when the floor has any) or ``services`` (the
            tasks at a group's vertices share a resource ``mutex <group>`` of capacity 1; driving
            through a group's vertices or lanes is not planned).
        balance: give the instance the objective ``weighted`` with weights ``(1, K)`` —
            travel time plus K × makespan, the fleet's robot-seconds: one second off the
            longest route is worth K seconds of extra driving, so work spreads over the fleet
            instead of one robot taking most tasks (travel time alone gives the fewest, longest
            routes). ``beamroute solve`` minimises it unless given ``--objective``.
        chargers: place this many chargers (default none): on a lane graph the floor's
            charging spots nearest the depot first, then the vertices nearest the depot that
            hold no task; on a matrix at the task nodes nearest the depot
            (:mod:`beamroute.formats.floor_energy`).
        charge_rate_w: their power, watts (default
            :data:`~beamroute.formats.floor_energy.CHARGE_RATE_W`).
        charger_capacity: robots charging at once at each (default 1).
        battery_wh: give every robot a battery of this capacity (default none: no energy limit;
            with no chargers an :class:`~beamroute.instance_fields.InstanceWarning`).
        initial_wh, reserve_wh, wh_per_m, wh_per_service_s: the battery's level at the start
            (default full), reserve (default 10 % of the capacity) and consumption (default
            0.05 Wh/m, 0 Wh per second of service).

    Raises:
        FloorOptionError: an unknown vertex, too many random tasks, options a matrix floor
            cannot take.
        InstanceError: a task the depot cannot reach (or be reached from), naming the node.
    """
    if random_tasks is not None:
        random_tasks = whole(random_tasks, "random_tasks", lo=1, error=FloorOptionError)
    if station_capacity is not None:
        station_capacity = whole(station_capacity, "station_capacity", lo=0, error=FloorOptionError)
    n_chargers, rate_w, charger_cap = charger_options(chargers, charge_rate_w, charger_capacity, error=FloorOptionError)
    batteries = fleet_batteries(
        robots,
        battery_wh,
        initial_wh=initial_wh,
        reserve_wh=reserve_wh,
        wh_per_m=wh_per_m,
        wh_per_service_s=wh_per_service_s,
        error=FloorOptionError,
    )
    common: dict[str, Any] = {
        "service": None,
        "robots": robots,
        "speed": speed_mps,
        "allow_wait": allow_wait,
        "robots_may_idle": robots_may_idle,
    }
    if isinstance(floor, FloorMatrix):
        if bs_xy is not None or cell_side is not None:
            raise FloorOptionError(
                "bs_xy" if bs_xy is not None else "cell_side",
                "a travel-time matrix has no positions to put cells on; drop the base stations and the cell side",
            )
        d = 0 if depot is None else _row(floor, depot, "depot")
        rows = _task_vertices(floor, None, d, tasks, random_tasks, seed, speed_mps)
        stations = _stations(rows, floor.names, station_capacity)
        placed = matrix_chargers(floor, d, rows, n_chargers, rate_w, charger_cap, error=FloorOptionError)
        idx = np.r_[d, rows]
        n = len(rows)
        common.update(
            network=None,
            conflict_spec={"model": "none"},
            conflicts=np.zeros((0, 2)),
            travel_model=MatrixTravel(floor.matrix[np.ix_(idx, idx)]),
            xy=np.zeros((n, 2)),
            depot_xy=np.zeros(2),
            task_names=None
            if floor.names == tuple(map(str, range(len(floor.names))))
            # no header
            else tuple(floor.names[r] for r in rows),
        )
    else:
        graph = floor.lane_graph()
        d = _depot_vertex(floor, graph, depot)
        verts = _task_vertices(floor, graph, d, tasks, random_tasks, seed, speed_mps)
        stations = _stations(verts, graph.names, station_capacity) + _mutex_groups(floor, verts, mutex)
        n = len(verts)
        side = default_cell_side(graph.xy) if cell_side is None else float(cell_side)
        bs = hex_cover(graph.xy, side) if bs_xy is None else np.asarray(bs_xy, dtype=float)
        net: Network = from_positions(bs, side, beams, junction=graph.xy[d])
        spec: dict = {"model": conflicts}
        if threshold_db is not None:
            spec["threshold_db"] = threshold_db
        if channel is not None:
            spec["channel"] = channel
        spec = check_conflict_spec(spec, net)
        xy = graph.xy[verts]
        placed = floor_chargers(
            floor, graph, d, verts, n_chargers, rate_w, charger_cap, speed_mps, net, error=FloorOptionError
        )
        common.update(
            network=net,
            conflict_spec=spec,
            conflicts=model_pairs(spec, net, xy) if _inside(net, xy) else np.zeros((0, 2)),
            travel_model=GraphTravel(graph, verts, d),
            xy=xy,
            depot_xy=graph.xy[d],
        )
    common.update(
        service=np.full(n, float(service_s)),
        windows=np.tile(np.asarray(window_s, dtype=float), (n, 1)),
        depot_window=np.asarray(depot_window_s, dtype=float),
        name=name if name is not None else f"{floor.source}-n{n}-k{robots}-s{seed}",
        resources=stations,
        objective={"kind": "weighted", "weights": [1.0, float(robots)]} if balance else None,
        batteries=batteries,
        chargers=placed,
    )
    inst = Instance(**common)
    if batteries is not None and not placed:
        warnings.warn(
            "the robots have batteries but the floor instance has no chargers: a shift longer than "
            "a battery lasts cannot be planned (ask for chargers)",
            InstanceWarning,
            stacklevel=2,
        )
    return inst


def _mutex_groups(floor: FloorGraph, verts: np.ndarray, mutex: str) -> tuple[Resource, ...]:
    """The floor's mutex groups as capacity-1 resources over the tasks at their vertices, or
    refused (``mutex``, see :func:`floor_instance`)."""
    if mutex not in ("refuse", "services"):
        raise FloorOptionError("mutex", f"must be 'refuse' or 'services', got {mutex!r}")
    groups = sorted({g for g in (*floor.vertex_mutex, *floor.lane_mutex) if g})
    if groups and mutex == "refuse":
        shown = ", ".join(repr(g) for g in groups[:5]) + (", …" if len(groups) > 5 else "")
        raise FloorOptionError(
            "mutex",
            f"the floor has mutex groups ({shown}): a robot at a vertex or on a lane of a group holds it, "
            "and beamroute plans services, not lane traversals; pass --mutex services to plan each group "
            "over the services at its vertices (driving through is not planned)",
        )
    members: dict[str, list[int]] = {}
    for k, v in enumerate(verts.tolist()):
        group = floor.vertex_mutex[v] if floor.vertex_mutex else ""
        if group:
            members.setdefault(group, []).append(k + 1)
    return tuple(Resource(f"mutex {g}", 1, tuple(m)) for g, m in sorted(members.items()) if len(m) > 1)


def _stations(places: np.ndarray, names: Sequence[str], capacity: int | None) -> tuple[Resource, ...]:
    """A resource of ``capacity`` per vertex (row) that two or more tasks share, named after it
    (``station <vertex>``); ``()`` without a capacity."""
    if not capacity:
        return ()
    out = []
    for place in np.unique(places):
        members = tuple(int(k) + 1 for k in np.flatnonzero(places == place))
        if len(members) > 1:
            label = names[int(place)] if int(place) < len(names) and names[int(place)] else str(int(place))
            out.append(Resource(f"station {label}", capacity, members))
    return tuple(out)


def _inside(net: Network, xy: np.ndarray) -> bool:
    """Every point lies in a cell (else :class:`Instance` names the first one outside)."""
    return bool(np.all(net.in_cells(xy)))
