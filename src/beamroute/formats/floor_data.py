"""The floors as read (:class:`FloorGraph`, a lane graph; :class:`FloorMatrix`, travel seconds),
the error of a floor file (:class:`FloorError`, naming the offending part) and what every floor
reader of :mod:`.floors` shares: the guarded read of the file and the checks of its parts
(coordinates, numbers, flags, unique vertex names, Open-RMF mutex groups).

Split from :mod:`.floors` (which re-exports the public names): the readers stand above the
dataclasses they fill, and :mod:`.floor_instance` and :mod:`.floor_energy` need only these.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import finite
from ..errors import BeamrouteError, FieldError
from ..instance import short_repr
from ..lanes import LaneGraph
from .inputs import PARSE_COST, read_text_file

__all__ = ["FloorError", "FloorGraph", "FloorMatrix", "MAX_COORD_M"]


class FloorError(FieldError):
    """A floor file that cannot be read; ``field`` names the offending part (``levels.L1.lanes[3]``),
    ``file`` the file: ``floor file office.yaml: levels.L1.lanes[3]: …``."""

    def __init__(self, path: str | Path, part: str, message: str) -> None:
        self.file = Path(path).name
        super().__init__(part, message)

    def render(self) -> str:
        return f"floor file {self.file}: {self.field}: {self.reason}"

    @property
    def part(self) -> str:
        """The offending part (the same as ``field``)."""
        return str(self.field)


@dataclass(frozen=True, eq=False)
class FloorGraph:
    """A lane graph as read from a file (the arguments of :class:`beamroute.lanes.LaneGraph`).

    Attributes:
        xy: ``[V, 2]``, metres — vertex positions.
        lanes: ``[L, 2]`` int — directed lanes ``from → to`` (0-based vertex indices).
        speed_limit: ``[L]``, m/s — per-lane limit, ``inf`` for none.
        names: ``[V]`` — unique vertex names (an unnamed vertex is ``#<index>``).
        charger: ``[V]`` bool — charging spots.
        parking: ``[V]`` bool — parking spots.
        waypoint: ``[V]`` bool — vertices added to follow a drawn lane (no task, no depot).
        source: ``"rmf"`` or ``"nav2"``.
        level: the level read (Open-RMF) or ``""``.
        vertex_mutex: ``[V]`` — each vertex's Open-RMF mutex group (``""``: none), or ``()``.
        lane_mutex: ``[L]`` — each lane's Open-RMF mutex group (``""``: none), or ``()``.
    """

    xy: np.ndarray
    lanes: np.ndarray
    speed_limit: np.ndarray
    names: tuple[str, ...]
    charger: np.ndarray
    parking: np.ndarray
    waypoint: np.ndarray
    source: str
    level: str = ""
    vertex_mutex: tuple[str, ...] = ()
    lane_mutex: tuple[str, ...] = ()

    @property
    def n_vertices(self) -> int:
        """Number of vertices ``V``."""
        return int(len(self.xy))

    def index(self, name: str) -> int | None:
        """The index of the vertex called ``name``, or ``None``."""
        try:
            return self.names.index(name)
        except ValueError:
            return None

    def lane_graph(self) -> LaneGraph:
        """The :class:`~beamroute.lanes.LaneGraph` of this floor (flags ``charger``, ``parking``,
        ``waypoint``)."""
        return LaneGraph(
            self.xy,
            self.lanes,
            self.speed_limit,
            self.names,
            {"charger": self.charger, "parking": self.parking, "waypoint": self.waypoint},
        )


@dataclass(frozen=True, eq=False)
class FloorMatrix:
    """A travel-time matrix as read from a CSV file.

    Attributes:
        matrix: ``[m, m]``, seconds — ``matrix[i, j]`` the travel time from row ``i`` to ``j``;
            row 0 is the depot. Finite, ≥ 0, zero diagonal (asymmetric allowed).
        names: ``[m]`` — the header's names, or ``"0"``, ``"1"``, … without a header.
    """

    matrix: np.ndarray
    names: tuple[str, ...]
    source: str = "matrix"

    @property
    def n_vertices(self) -> int:
        """Number of rows ``m`` (depot included)."""
        return int(len(self.matrix))

    def index(self, name: str) -> int | None:
        """The row of ``name``, or ``None``."""
        try:
            return self.names.index(name)
        except ValueError:
            return None


# ------------------------------------------------------------------ the file
def _by_extension(path: Path) -> str | None:
    ext = path.suffix.lower()
    if ext in (".yaml", ".yml"):
        return "rmf"
    if ext in (".geojson", ".json"):
        return "nav2"
    if ext in (".csv", ".tsv", ".txt"):
        return "matrix"
    return None


#: the reader's memory per byte of file (``inputs.PARSE_COST``) of each floor format
_COST = {"yaml": PARSE_COST["yaml"], "geojson": PARSE_COST["geojson"], "csv": PARSE_COST["csv"]}


def _read(path: Path, fmt: str | None = None) -> str:
    """The text of a floor file, its memory checked for format ``fmt`` (by extension when
    ``None``: the costliest when unknown)."""
    if fmt is None:
        fmt = {"rmf": "yaml", "nav2": "geojson", "matrix": "csv"}.get(_by_extension(path) or "", "yaml")
    try:
        return read_text_file(path, "floor file (.yaml, .geojson or .csv)", _COST[fmt])
    except ValueError as exc:
        raise FloorError(path, "<file>", exc.reason if isinstance(exc, BeamrouteError) else str(exc)) from None


# ------------------------------------------------------------------ shared checks
#: the largest coordinate a floor file may give (metres): any real floor is far smaller, and
#: distances and areas of larger ones overflow
MAX_COORD_M = 1e9


def _coord(value: Any, path: Path, part: str, what: str) -> float:
    """A coordinate in metres: finite and within ±:data:`MAX_COORD_M`."""
    out = _number(value, path, part, what)
    if abs(out) > MAX_COORD_M:
        raise FloorError(
            path, part, f"{out:g} m is beyond ±{MAX_COORD_M:g} m; give coordinates in metres of a real floor"
        )
    return out


def _number(value: Any, path: Path, part: str, what: str = "a finite number") -> float:
    """``value`` as a finite float, or a :class:`FloorError` naming ``part`` (``expected {what}``)."""
    return finite(value, part, what, error=lambda field, reason: FloorError(path, field, reason))


def _flag(options: dict, key: str, path: Path, part: str) -> bool:
    value = options.get(key, False)
    if value is None:
        return False
    if not isinstance(value, bool):
        raise FloorError(path, f"{part}.{key}", f"expected true or false, got {short_repr(value)}")
    return value


def _unique_names(raw: list[str], path: Path, part: str) -> tuple[str, ...]:
    """Names made unique: a duplicate real name is an error; an empty name becomes ``#<i>``."""
    seen: dict[str, int] = {}
    for i, name in enumerate(raw):
        if name:
            if name in seen:
                raise FloorError(
                    path,
                    f"{part}[{i}].name",
                    f"{name!r} is also the name of vertex {seen[name]}; vertex names must be unique",
                )
            seen[name] = i
    out = []
    for i, name in enumerate(raw):
        if not name:
            name = f"#{i}"
            while name in seen:
                name += "'"
            seen[name] = i
        out.append(name)
    return tuple(out)


def _graph(
    path: Path,
    source: str,
    level: str,
    xy: list,
    lanes: list,
    limits: list,
    names: tuple[str, ...],
    charger: list,
    parking: list,
    waypoint: list | None = None,
    vertex_mutex: list[str] | None = None,
    lane_mutex: list[str] | None = None,
) -> FloorGraph:
    """A :class:`FloorGraph` of checked parts (self-loops and parallel lanes are left to
    :class:`~beamroute.lanes.LaneGraph`)."""
    n = len(xy)
    return FloorGraph(
        xy=np.array(xy, dtype=float).reshape(-1, 2),
        lanes=np.array(lanes, dtype=np.int64).reshape(-1, 2),
        speed_limit=np.array(limits, dtype=float),
        names=names,
        charger=np.array(charger, dtype=bool),
        parking=np.array(parking, dtype=bool),
        waypoint=np.array(waypoint if waypoint is not None else [False] * n, dtype=bool),
        source=source,
        level=level,
        vertex_mutex=tuple(vertex_mutex) if vertex_mutex and any(vertex_mutex) else (),
        lane_mutex=tuple(lane_mutex) if lane_mutex and any(lane_mutex) else (),
    )


def _mutex(opts: dict, path: Path, where: str) -> str:
    """An Open-RMF ``mutex`` option: the group's name (``""``: none)."""
    group = opts.get("mutex")
    if group is None or group == "":
        return ""
    if isinstance(group, (dict, list, bool)):
        raise FloorError(path, f"{where}.mutex", f"expected a mutex group name, got {short_repr(group)}")
    return str(group)
