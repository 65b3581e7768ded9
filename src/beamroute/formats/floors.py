"""Reading standard floor files: Open-RMF nav graphs, Nav2 route graphs, travel-time matrices.

A floor is what a fleet drives on: vertices with positions in metres and directed
lanes between them (:class:`FloorGraph`, the constructor arguments of
:class:`beamroute.lanes.LaneGraph`), or, for a CSV file, a square matrix of travel seconds
(:class:`FloorMatrix`). :func:`read_floor` recognises the format from the file's extension
and content; every malformed part is a :class:`FloorError` naming it (one line; the CLI exits
2). What each format means, and what is read from it, is in ``docs/floors.md``:

* **Open-RMF nav graph** (YAML, :func:`read_rmf`): ``levels.<L>.vertices`` are
  ``[x, y, {name, is_charger, is_parking_spot, …}]``, ``levels.<L>.lanes`` are
  ``[i, j, {speed_limit, …}]`` with ``i, j`` indices into that level's vertices. Every lane
  entry is one direction (a two-way lane is written twice). ``speed_limit`` > 0 is a limit in
  m/s; 0 or absent is none (as in ``rmf_fleet_adapter``'s ``parse_graph``). One level is read
  (``level=``, default the first in the file); lifts between levels are not followed.
* **Nav2 route graph** (GeoJSON, :func:`read_nav2`): a ``FeatureCollection`` of ``Point``
  nodes (``properties.id``) and ``LineString`` / ``MultiLineString`` edges (``properties``
  ``startid``, ``endid`` — ``start_node``, ``end_node`` in older files — optional ``cost``),
  each edge one direction. An edge without coordinates runs straight between its end nodes;
  one drawn as a polyline becomes a chain of lanes through added *waypoint* vertices (so its
  length and shape are the drawn ones; a waypoint is never a task or the depot). ``cost`` is
  checked (a number ≥ 0) but is not a travel time (it may be 0).
* **Travel-time matrix** (CSV, :func:`read_matrix_csv`): an (m × m) table of seconds, the
  depot first, with or without a header row of names.

Self-loops (a lane from a vertex to itself) are dropped: they never shorten a path. Of two
lanes between the same ordered pair the faster (higher limit) is kept
(:class:`~beamroute.lanes.LaneGraph` does both).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import whole
from ..instance import InstanceError, short_repr
from .floor_data import (
    MAX_COORD_M,
    FloorError,
    FloorGraph,
    FloorMatrix,
    _by_extension,
    _coord,
    _flag,
    _graph,
    _mutex,
    _number,
    _read,
    _unique_names,
)
from .floor_yaml import YamlError, load_yaml
from .instance_json import parse_json

__all__ = [
    "FloorError",
    "FloorGraph",
    "FloorMatrix",
    "read_floor",
    "read_rmf",
    "read_nav2",
    "read_matrix_csv",
    "floor_format",
    "FLOOR_FORMATS",
]

#: The formats :func:`read_floor` recognises, by the name ``floor_format`` returns.
FLOOR_FORMATS = ("rmf", "nav2", "matrix")


# ------------------------------------------------------------------ dispatch
def floor_format(path: str | Path, text: str | None = None) -> str:
    """The format of a floor file (one of :data:`FLOOR_FORMATS`): by extension (``.yaml``/``.yml``:
    rmf, ``.geojson``/``.json``: nav2, ``.csv``: matrix), else by content."""
    path = Path(path)
    fmt = _by_extension(path)
    if fmt == "rmf" and text is not None and text.lstrip().startswith("{") and '"FeatureCollection"' in text[:5000]:
        return "nav2"  # GeoJSON is also YAML: a route graph saved as .yaml
    if fmt is not None:
        return fmt
    text = _read(path) if text is None else text
    head = text.lstrip()[:2000]
    if head.startswith("{"):
        return "nav2"
    if "levels:" in head:
        return "rmf"
    first = head.splitlines()[0] if head else ""
    if "," in first or ";" in first or "\t" in first:
        return "matrix"
    raise FloorError(
        path,
        "<file>",
        "not a floor file this reads: use an Open-RMF nav graph (.yaml), a Nav2 route "
        "graph (.geojson) or a travel-time matrix (.csv)",
    )


def read_floor(path: str | Path, level: str | None = None) -> FloorGraph | FloorMatrix:
    """Read a floor file in any of :data:`FLOOR_FORMATS` (see :func:`floor_format`).

    Args:
        path: the file.
        level: the Open-RMF level to read (default: the first); an error for other formats.

    Raises:
        FloorError: a malformed part, named.
    """
    path = Path(path)
    text = _read(path)
    fmt = floor_format(path, text)
    if level is not None and fmt != "rmf":
        raise FloorError(path, "level", f"only Open-RMF nav graphs have levels; drop the level for a {fmt} file")
    if fmt == "rmf":
        return read_rmf(path, level, text=text)
    if fmt == "nav2":
        return read_nav2(path, text=text)
    return read_matrix_csv(path, text=text)


# ------------------------------------------------------------------ Open-RMF
def read_rmf(path: str | Path, level: str | None = None, *, text: str | None = None) -> FloorGraph:
    """Read one level of an Open-RMF nav graph (see the module docstring).

    Raises:
        FloorError: not YAML, no ``levels``, an unknown ``level``, a vertex without numeric x/y,
            a lane to an unknown vertex, a non-numeric speed limit, a duplicate vertex name, …
    """
    path = Path(path)
    text = _read(path, "yaml") if text is None else text
    try:
        data = load_yaml(text)
    except YamlError as exc:
        raise FloorError(path, exc.part, exc.reason) from None
    if not isinstance(data, dict) or "levels" not in data:
        raise FloorError(path, "levels", "missing; an Open-RMF nav graph has levels.<name>.vertices and .lanes")
    levels = data["levels"]
    if not isinstance(levels, dict) or not levels:
        raise FloorError(path, "levels", "expected a map of level names to {vertices, lanes}")
    names = [str(k) for k in levels]
    if level is None:
        key = next(iter(levels))
    else:
        matches = [k for k in levels if str(k) == level]
        if not matches:
            raise FloorError(path, "level", f"no level {level!r}; the file has {', '.join(names)}")
        key = matches[0]
    lvl = levels[key]
    part = f"levels.{key}"
    if not isinstance(lvl, dict):
        raise FloorError(path, part, "expected a map with 'vertices' and 'lanes'")
    xy, vnames, charger, parking = _rmf_vertices(lvl.get("vertices"), path, f"{part}.vertices")
    lanes, limits = _rmf_lanes(lvl.get("lanes"), len(xy), path, f"{part}.lanes")
    unique = _unique_names(vnames, path, f"{part}.vertices")
    vmutex = [
        _mutex(_options(v, 2, path, f"{part}.vertices[{i}]"), path, f"{part}.vertices[{i}]")
        for i, v in enumerate(lvl["vertices"])
    ]
    lmutex = [
        _mutex(_options(e, 2, path, f"{part}.lanes[{i}]"), path, f"{part}.lanes[{i}]")
        for i, e in enumerate(lvl["lanes"])
    ]
    return _graph(path, "rmf", str(key), xy, lanes, limits, unique, charger, parking, None, vmutex, lmutex)


def _options(entry: list, idx: int, path: Path, part: str) -> dict:
    if len(entry) <= idx or entry[idx] is None:
        return {}
    if not isinstance(entry[idx], dict):
        raise FloorError(path, part, f"the options must be a map like {{name: a}}, got {short_repr(entry[idx])}")
    return entry[idx]


def _rmf_vertices(vertices: Any, path: Path, part: str) -> tuple[list, list[str], list[bool], list[bool]]:
    if not isinstance(vertices, list) or not vertices:
        raise FloorError(path, part, "missing or empty; give [x, y, {name: …}] entries")
    xy, names, charger, parking = [], [], [], []
    for i, v in enumerate(vertices):
        where = f"{part}[{i}]"
        if not isinstance(v, list) or len(v) < 2:
            raise FloorError(path, where, f"expected [x, y, {{options}}], got {short_repr(v)}")
        x = _coord(v[0], path, f"{where}.x", "a finite x in metres")
        y = _coord(v[1], path, f"{where}.y", "a finite y in metres")
        opts = _options(v, 2, path, where)
        name = opts.get("name", "")
        if name is None:
            name = ""
        if isinstance(name, (dict, list)):
            raise FloorError(path, f"{where}.name", f"expected a text, got {short_repr(name)}")
        xy.append((x, y))
        names.append(str(name))
        charger.append(_flag(opts, "is_charger", path, where))
        parking.append(_flag(opts, "is_parking_spot", path, where))
    return xy, names, charger, parking


def _index(value: Any, n: int, path: Path, part: str) -> int:
    def error(field: str, reason: str) -> FloorError:  # the check's rule, this reader's words
        return FloorError(path, field, f"expected a vertex index (a whole number), got {short_repr(value)}")

    i = whole(value, part, integral_floats=True, error=error)
    if not 0 <= i < n:
        raise FloorError(path, part, f"lane to unknown vertex {i}; the level has vertices 0..{n - 1}")
    return i


def _rmf_lanes(lanes: Any, n: int, path: Path, part: str) -> tuple[list[tuple[int, int]], list[float]]:
    if not isinstance(lanes, list) or not lanes:
        raise FloorError(path, part, "missing or empty; give [from, to, {options}] entries (one per direction)")
    out, limits = [], []
    for i, lane in enumerate(lanes):
        where = f"{part}[{i}]"
        if not isinstance(lane, list) or len(lane) < 2:
            raise FloorError(path, where, f"expected [from, to, {{options}}], got {short_repr(lane)}")
        a = _index(lane[0], n, path, f"{where}.from")
        b = _index(lane[1], n, path, f"{where}.to")
        opts = _options(lane, 2, path, where)
        limit = math.inf
        if opts.get("speed_limit") is not None:
            value = _number(opts["speed_limit"], path, f"{where}.speed_limit", "a finite speed limit in m/s")
            limit = value if value > 0 else math.inf  # rmf: a limit <= 0 means none
        out.append((a, b))
        limits.append(limit)
    return out, limits


# ------------------------------------------------------------------ Nav2
def _nav2_features(features: Any, path: Path) -> tuple[list[tuple[int, dict]], list[tuple[int, dict]]]:
    """The ``(index, feature)`` of the Point nodes and of the (Multi)LineString edges."""
    if not isinstance(features, list):
        raise FloorError(path, "features", "missing; a Nav2 route graph lists its nodes and edges under 'features'")
    nodes, edges = [], []
    for i, f in enumerate(features):
        if not isinstance(f, dict) or not isinstance(f.get("geometry"), dict):
            raise FloorError(path, f"features[{i}]", "expected a Feature with a 'geometry'")
        kind = f["geometry"].get("type")
        if kind == "Point":
            nodes.append((i, f))
        elif kind in ("LineString", "MultiLineString"):
            edges.append((i, f))
        # other geometries (regions, …) carry no lanes
    if not nodes:
        raise FloorError(path, "features", "no Point nodes; a route graph needs nodes and edges")
    if not edges:
        raise FloorError(path, "features", "no LineString/MultiLineString edges; a route graph needs edges")
    return nodes, edges


def read_nav2(path: str | Path, *, text: str | None = None) -> FloorGraph:
    """Read a Nav2 route-server graph (GeoJSON; see the module docstring).

    Raises:
        FloorError: not JSON, not a FeatureCollection, a node without ``id`` or coordinates, a
            duplicate node id, an edge naming an unknown node, a non-numeric ``cost``, …
    """
    path = Path(path)
    text = _read(path, "geojson") if text is None else text
    try:
        data = parse_json(text)
    except InstanceError as exc:
        raise FloorError(path, exc.field, exc.reason) from None
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise FloorError(path, "type", "expected a GeoJSON FeatureCollection (a Nav2 route graph)")
    nodes, edges = _nav2_features(data.get("features"), path)
    ids: dict[Any, int] = {}
    xy = []
    for v, (i, f) in enumerate(nodes):
        where = f"features[{i}]"
        nid = _nav2_id(f, "id", path, where)
        if nid in ids:
            raise FloorError(path, f"{where}.properties.id", f"node id {nid!r} is used twice; node ids must be unique")
        ids[nid] = v
        coords = f["geometry"].get("coordinates")
        if not isinstance(coords, list) or len(coords) < 2:
            raise FloorError(path, f"{where}.geometry.coordinates", f"a node needs [x, y], got {short_repr(coords)}")
        xy.append(
            (
                _coord(coords[0], path, f"{where}.geometry.coordinates[0]", "a finite x in metres"),
                _coord(coords[1], path, f"{where}.geometry.coordinates[1]", "a finite y in metres"),
            )
        )
    lanes: list[tuple[int, int]] = []
    raw_names = [str(k) for k in ids]
    waypoint = [False] * len(xy)
    for i, f in edges:
        where = f"features[{i}]"
        a, b = (_nav2_ref(f, key, ids, path, where) for key in ("startid", "endid"))
        cost = f["properties"].get("cost")
        if cost is not None and _number(cost, path, f"{where}.properties.cost") < 0:
            raise FloorError(path, f"{where}.properties.cost", f"must be >= 0, got {cost!r}")
        chain = [a]
        label = f["properties"].get("id", f["properties"].get("edge_id", f"f{i}"))
        for k, p in enumerate(_drawn_points(f["geometry"], xy[a], xy[b], path, f"{where}.geometry")):
            xy.append(p)
            raw_names.append(f"{label}/{k + 1}")
            waypoint.append(True)
            chain.append(len(xy) - 1)
        chain.append(b)
        lanes += list(zip(chain[:-1], chain[1:]))
    names = _unique_names(raw_names, path, "nodes")
    zeros = [False] * len(xy)
    return _graph(path, "nav2", "", xy, lanes, [math.inf] * len(lanes), names, zeros, zeros, waypoint)


def _nav2_id(f: dict, key: str, path: Path, where: str) -> Any:
    props = f.get("properties")
    if not isinstance(props, dict) or key not in props:
        raise FloorError(path, f"{where}.properties.{key}", "missing")
    value = props[key]
    if isinstance(value, bool) or not isinstance(value, (int, str)) or value == "":
        raise FloorError(path, f"{where}.properties.{key}", f"expected a whole-number id, got {short_repr(value)}")
    return value


#: Older route-graph files (e.g. ``turtlebot3_world_graph.geojson`` of nav2_route) name an edge's
#: ends ``start_node`` / ``end_node`` (and its id ``edge_id``).
_OLD_KEYS = {"startid": "start_node", "endid": "end_node"}


def _nav2_ref(f: dict, key: str, ids: dict, path: Path, where: str) -> int:
    props = f.get("properties")
    if isinstance(props, dict) and key not in props and _OLD_KEYS[key] in props:
        key = _OLD_KEYS[key]
    value = _nav2_id(f, key, path, where)
    if value not in ids:
        raise FloorError(path, f"{where}.properties.{key}", f"edge to unknown node {value!r}")
    return ids[value]


def _drawn_points(geom: dict, a: tuple, b: tuple, path: Path, part: str) -> list[tuple[float, float]]:
    """The interior points of an edge drawn as a polyline from node ``a`` to node ``b`` (the
    drawing may or may not repeat the end nodes; repeated points are dropped); ``[]`` for an
    edge without coordinates (a straight lane)."""
    coords = geom.get("coordinates")
    if not coords:
        return []
    lines = coords if geom.get("type") == "MultiLineString" else [coords]
    pts: list[tuple[float, float]] = []
    try:
        for line in lines:
            for p in line:
                if isinstance(p[0], bool) or isinstance(p[1], bool):
                    raise TypeError
                pts.append((float(p[0]), float(p[1])))
    except (TypeError, ValueError, IndexError, KeyError, OverflowError):
        raise FloorError(path, f"{part}.coordinates", "expected [[x, y], …] points in metres") from None
    if not np.all(np.abs(np.array(pts, dtype=float)) <= MAX_COORD_M):  # NaN and infinities too
        raise FloorError(
            path, f"{part}.coordinates", f"coordinates must be finite numbers of metres within ±{MAX_COORD_M:g}"
        )
    out: list[tuple[float, float]] = []
    for p in pts:
        last = out[-1] if out else a
        if math.dist(p, last) > 1e-9 and math.dist(p, b) > 1e-9:
            out.append(p)
    return out


# ------------------------------------------------------------------ CSV matrix
def _cell(text: str) -> float | None:
    """A cell as a number (ASCII only: ``float`` would read ``'١٢'`` and ``'1_0'``), else ``None``."""
    if not text.isascii() or "_" in text:
        return None
    try:
        return float(text)
    except ValueError:
        return None


def _csv_names(rows: list[tuple[int, list[str]]], path: Path) -> tuple[list[str] | None, list[tuple[int, list[str]]]]:
    """The names of a matrix CSV (a header row, a label column, or both; ``None``: neither) and
    its data rows without them."""
    names: list[str] | None = None
    first = rows[0][1]
    # a header names every column: the first cell (a label column's head, or the depot) and at
    # least one more are not numbers ("depot,0,5" is a labelled data row, "0,5,x" a bad one)
    if _cell(first[0]) is None and any(_cell(c) is None for c in first[1:]):
        names = first
        rows = rows[1:]
    labelled = (names is not None and names[0] == "") or (bool(rows) and all(_cell(r[0]) is None for _, r in rows))
    if not labelled:
        return names, rows
    if names is not None and rows and len(names) == len(rows[0][1]):
        names = names[1:]  # the header names the label column too ("", "name", …)
    labels = [r[0] for _, r in rows]
    rows = [(no, r[1:]) for no, r in rows]
    if names is not None and labels != names:
        raise FloorError(
            path,
            "<header>",
            "the first column's names differ from the header's; give the same "
            "names in the same order (or drop the first column)",
        )
    return labels if names is None else names, rows


def _csv_delimiter(text: str) -> str:
    """The delimiter of a matrix CSV, judged on its first line that is neither blank nor a
    ``#`` comment: a tab without commas, a semicolon (what spreadsheets in locales with a
    decimal comma write), else a comma."""
    first = next((ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")), "")
    if "\t" in first and "," not in first:
        return "\t"
    if ";" in first:
        return ";"
    return ","


def _decimal(cell: str, delimiter: str) -> str:
    """A semicolon file's cell with its decimal comma as a point (``"2,5"`` → ``"2.5"``)."""
    return cell.replace(",", ".") if delimiter == ";" and cell.count(",") == 1 and _cell(cell) is None else cell


#: the longest cell of a matrix CSV (the ``csv`` module's own limit): a travel time or a name
MAX_CSV_CELL = 128 * 1024


def _csv_rows(text: str, delimiter: str, path: Path) -> list[tuple[int, list[str]]]:
    """The numbered rows of a matrix CSV that are neither blank nor ``#`` comments, each cell
    stripped (a decimal comma made a point); a cell over :data:`MAX_CSV_CELL` or a CSV syntax
    error is a :class:`FloorError` naming the line."""
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    rows: list[tuple[int, list[str]]] = []
    no = done = 0  # records read; lines read whole (the bad record starts on the next)
    while True:
        try:
            r = next(reader)
        except StopIteration:
            return rows
        except csv.Error as exc:
            line = done + 1
            if "field larger than field limit" in str(exc):
                raise FloorError(
                    path,
                    f"line {line}",
                    f"a cell longer than {MAX_CSV_CELL // 1024} KiB; a cell is a travel time in seconds or a name",
                ) from None
            raise FloorError(path, f"line {line}", f"not valid CSV ({exc}); fix the quoting") from None
        done = reader.line_num
        no += 1
        if any(c.strip() for c in r) and not r[0].lstrip().startswith("#"):
            rows.append((no, [_decimal(c.strip(), delimiter) for c in r]))


def read_matrix_csv(path: str | Path, *, text: str | None = None) -> FloorMatrix:
    """Read a travel-time matrix from CSV: m rows of m seconds, the depot first, optionally a
    header row of m names (and then optionally a first column repeating them). A first row is
    a header when its first cell and at least one other are not numbers.

    Raises:
        FloorError: no rows, a ragged row, a non-numeric, negative or non-finite entry, a
            non-square matrix, a non-zero diagonal entry, duplicate names.
    """
    path = Path(path)
    text = _read(path, "csv") if text is None else text
    text = text[1:] if text.startswith("\ufeff") else text  # a byte-order mark (spreadsheets write one)
    delimiter = _csv_delimiter(text)
    rows = _csv_rows(text, delimiter, path)
    if not rows:
        raise FloorError(path, "<file>", "no rows; give m rows of m travel times in seconds, the depot first")
    names, rows = _csv_names(rows, path)
    m = len(rows)
    if m == 0:
        raise FloorError(path, "<file>", "a header but no rows of travel times")
    matrix = np.zeros((m, m))
    for r, (no, cells) in enumerate(rows):
        if len(cells) != m:
            raise FloorError(
                path, f"line {no}", f"row has {len(cells)} values, expected {m} (a square matrix: one column per row)"
            )
        for c, cell in enumerate(cells):
            value = _cell(cell)
            if value is None or not math.isfinite(value) or value < 0:
                raise FloorError(
                    path, f"line {no} column {c + 1}", f"expected a travel time in seconds >= 0, got {cell!r}"
                )
            matrix[r, c] = value
    k = next((i for i in range(m) if matrix[i, i] != 0), None)
    if k is not None:
        raise FloorError(
            path, f"row {k + 1}", f"the diagonal must be 0 (no travel from a place to itself), got {matrix[k, k]:g}"
        )
    if names is not None and len(names) != m:
        raise FloorError(path, "<header>", f"{len(names)} names for {m} rows; give one name per row")
    final = tuple(names) if names is not None else tuple(str(i) for i in range(m))
    if len(set(final)) != m:
        dup = next(x for x in final if final.count(x) > 1)
        raise FloorError(path, "<header>", f"name {dup!r} appears twice; names must be unique")
    if m < 2:
        raise FloorError(path, "<file>", "a 1×1 matrix has only the depot; give the depot and at least one task")
    return FloorMatrix(matrix=matrix, names=final)
