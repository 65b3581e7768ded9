"""Mixed fleets (``docs/fleet.md``): one :class:`Robot` per robot with its own speed, start and
allowed tasks, checked by :func:`check_fleet`, and the allowed mask :func:`allowed_mask`.
:class:`~beamroute.instance.Instance` holds the fleet and computes each robot's travel."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .checks import positive
from .errors import NamedFieldError
from .travel import GraphTravel, MatrixTravel, TravelModel

__all__ = ["Robot", "FleetError", "check_fleet", "allowed_mask", "travel_matrix", "robot_travel_matrix", "start_vertex"]


class FleetError(NamedFieldError):
    """An invalid fleet; ``field`` names the part (``fleet[1].tasks``), ``reason`` says what is
    wrong and the fix (the instance turns it into an ``InstanceError``)."""

    label = "fleet"


@dataclass(frozen=True)
class Robot:
    """One robot of a mixed fleet (the instance file's ``fleet[k]``, ``docs/fleet.md``).

    Attributes:
        speed: m/s, or ``None``: the instance's ``speed``.
        start_xy: ``[2]`` metres where the robot is at ``e_0``, or ``None``: the depot. Every
            robot still returns to the depot.
        tasks: the visit nodes (1-based) it may serve, or ``None``: all of them.
        name: a label for reports.
    """

    speed: float | None = None
    start_xy: tuple[float, float] | None = None
    tasks: tuple[int, ...] | None = None
    name: str = ""


def check_fleet(fleet: Any, robots: int, n: int) -> tuple[Robot, ...] | None:
    """The ``fleet`` checked: ``None`` or one :class:`Robot` per robot (``robots`` of them), each
    with a positive finite speed (or ``None``), a finite start (or ``None``) and distinct visit
    nodes 1..n (or ``None``); normalised (floats, sorted tasks). Raises :class:`FleetError`."""
    if fleet is None:
        return None
    if isinstance(fleet, (str, bytes)) or not hasattr(fleet, "__len__"):
        raise FleetError("fleet", f"expected a list of robots, got {fleet!r:.60}")
    fleet = tuple(fleet)
    if len(fleet) != robots:
        raise FleetError("fleet", f"lists {len(fleet)} robots but 'robots' is {robots}; give one entry per robot")
    out = []
    for k, rob in enumerate(fleet):
        if not isinstance(rob, Robot):
            raise FleetError(f"fleet[{k}]", f"expected a Robot, got {type(rob).__name__}")
        speed = rob.speed
        if speed is not None:
            speed = positive(speed, f"fleet[{k}].speed_mps", "speed in m/s", error=FleetError)
        start = rob.start_xy
        if start is not None:
            start = _point(start, f"fleet[{k}].start_xy_m")
        tasks = rob.tasks
        if tasks is not None:
            tasks = _tasks(tasks, n, f"fleet[{k}].tasks")
        out.append(Robot(speed=speed, start_xy=start, tasks=tasks, name=str(rob.name)))
    return tuple(out)


def _point(value: Any, name: str) -> tuple[float, float]:
    """``[x, y]`` metres, finite."""
    try:
        xy = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise FleetError(name, f"expected [x, y] in metres, got {value!r:.60}") from None
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise FleetError(name, f"expected [x, y] in metres (two finite numbers), got {value!r:.60}")
    return float(xy[0]), float(xy[1])


def _tasks(tasks: Any, n: int, name: str) -> tuple[int, ...]:
    """A robot's allowed visit nodes: distinct whole numbers 1..n, as a sorted tuple."""
    if isinstance(tasks, (str, bytes)) or not hasattr(tasks, "__iter__"):
        raise FleetError(name, f"expected a list of visit node numbers, got {tasks!r:.60}")
    vals = []
    for v in tasks:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise FleetError(name, f"node numbers must be whole numbers, got {v!r:.60}")
        if not 1 <= v <= n:
            raise FleetError(name, f"node {int(v)} is not a visit node (1..{n}, 1-based)")
        vals.append(int(v))
    if len(set(vals)) != len(vals):
        raise FleetError(name, "lists a node more than once; list each node once")
    return tuple(sorted(vals))


def allowed_mask(fleet: tuple[Robot, ...] | None, n: int) -> np.ndarray | None:
    """``bool [K, n + 2]`` read-only: robot k may serve node i (both depot copies ``True``), or
    ``None`` when every robot may serve every node."""
    if fleet is None or all(rob.tasks is None for rob in fleet):
        return None
    allowed = np.ones((len(fleet), n + 2), dtype=bool)
    for k, rob in enumerate(fleet):
        if rob.tasks is not None:
            allowed[k, 1 : n + 1] = False
            allowed[k, list(rob.tasks)] = True
    if allowed.all():
        return None
    allowed.setflags(write=False)
    return allowed


def travel_matrix(
    start_xy: ArrayLike, xy: np.ndarray, depot_xy: ArrayLike, speed: float, field_name: str
) -> np.ndarray:
    """``[n + 2, n + 2]`` seconds: Euclidean travel times ``D_ij / v`` at ``speed`` m/s between a
    robot's start (row / column 0), the visit nodes at ``xy`` (1..n) and the depot (n + 1) — the
    one function behind euclidean :attr:`Instance.travel <beamroute.instance.Instance.travel>`
    (start = depot, the instance's speed) and a robot's own travel. An overflow is a
    :class:`FleetError` naming ``field_name``."""
    pts = np.vstack([np.asarray(start_xy, dtype=float), xy, np.asarray(depot_xy, dtype=float)])
    with np.errstate(over="ignore", invalid="ignore"):
        travel = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1) / float(speed)
    if not np.all(np.isfinite(travel)):
        raise FleetError(field_name, "coordinates are so large that distances overflow; use metres of a real floor")
    return travel


def robot_travel_matrix(
    model: TravelModel | None,
    shared: np.ndarray,
    base_speed: float,
    xy: np.ndarray,
    depot_xy: np.ndarray,
    speed: float,
    start_xy: ArrayLike | None,
    field_name: str,
    at_speed: Callable[[float], np.ndarray],
) -> np.ndarray:
    """``[n + 2, n + 2]`` seconds: the travel of robot ``field_name`` (``fleet[k]``) at ``speed``
    m/s from ``start_xy`` (``None``: the depot) under travel ``model`` (``None``: euclidean;
    ``shared`` is the instance's travel at ``base_speed``, ``at_speed(v)`` the model's travel at
    speed v): euclidean :func:`travel_matrix` from the start; a lane graph's shortest paths at
    ``min(speed, lane limit)`` with row 0 from the vertex at ``start_xy``; a matrix of seconds
    takes neither a speed nor a start of its own (``docs/fleet.md``)."""
    if model is None:
        return travel_matrix(depot_xy if start_xy is None else start_xy, xy, depot_xy, speed, field_name)
    if isinstance(model, MatrixTravel):
        what, own = ("speed_mps", "speed") if speed != base_speed else ("start_xy_m", "start")
        raise FleetError(
            f"{field_name}.{what}",
            f"a travel matrix gives seconds, so a robot cannot have its own {own}; drop {what} (tasks are fine)",
        )
    assert isinstance(model, GraphTravel)
    T = np.array(shared if speed == base_speed else at_speed(speed))
    if start_xy is not None:
        T[0] = _graph_start_row(model, start_xy, speed, field_name)
    return T


def start_vertex(model: GraphTravel, start_xy: ArrayLike, field_name: str = "fleet[].start_xy_m") -> int:
    """The lane-graph vertex at ``start_xy`` (to 1 µm); :class:`FleetError` if there is none."""
    g = model.graph
    hit = np.flatnonzero(np.all(np.abs(g.xy - np.asarray(start_xy)) <= 1e-6 * (1.0 + np.abs(g.xy)), axis=1))
    if len(hit) == 0:
        raise FleetError(
            field_name,
            f"{np.asarray(start_xy).tolist()} is not the position of a vertex of the lane "
            "graph; start the robot on a vertex",
        )
    return int(hit[0])


def _graph_start_row(model: GraphTravel, start_xy: ArrayLike, speed: float, field_name: str) -> np.ndarray:
    """``[n + 2]`` seconds from the vertex at ``start_xy`` to the depot, every node and the
    depot again (0 to itself) at ``min(speed, lane limit)``; :class:`FleetError` if no vertex is
    there or a node cannot be reached from it."""
    g = model.graph
    sv = start_vertex(model, start_xy, f"{field_name}.start_xy_m")
    row = g.times_from([sv], float(speed))[0][model.vertices]
    bad = np.flatnonzero(~np.isfinite(row))
    if len(bad):
        where = "the depot" if bad[0] in (0, len(row) - 1) else f"node {int(bad[0])}"
        raise FleetError(
            f"{field_name}.start_xy_m",
            f"{where} cannot be reached from the start vertex {g.names[sv]!r} along the lanes",
        )
    row[0] = 0.0
    return row
