"""A floor as a graph of lanes: vertices with positions, directed lanes with speed limits
(the ``graph`` travel model of SPEC §8, ``docs/formats.md``).

This is how Open-RMF nav graphs, Nav2 route graphs, openTCS plant models and the VDMA LIF
describe a factory floor. A robot drives a lane ``u → v`` (length ``‖xy_v − xy_u‖``, metres)
at ``min(robot speed, lane limit)``; the travel time between two vertices is the shortest
path in those seconds (Dijkstra, :func:`scipy.sparse.csgraph.dijkstra`, from the vertices
asked about only). A shortest-path time satisfies the triangle inequality, but need not be
symmetric (one-way lanes, different limits each way).

:class:`LaneGraph` is frozen and validated: positions finite, lane ends in range, limits
positive (``inf``: no limit); a self-loop lane is dropped and of parallel lanes (the same
``u → v``) the fastest is kept, so ``lanes`` may be shorter than what was given, in the order
of first occurrence. Errors are :class:`LaneError`, naming the field (``lanes[3]``, …).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .checks import positive
from .errors import FieldError

__all__ = ["LaneGraph", "LaneError"]


#: Sources per Dijkstra call in :meth:`LaneGraph.time_matrix` (keeps the [chunk, V] block small).
_CHUNK = 32


class LaneError(FieldError):
    """An invalid lane graph or query; ``field`` names the offending part (``lanes[3]``,
    ``xy``, ``vertex 'A7'``) and ``reason`` says what is wrong and the fix."""

    field: str

    def __init__(self, field_name: str, reason: str) -> None:
        super().__init__(field_name, reason)

    def render(self) -> str:
        return f"lane graph {self.field}: {self.reason}"


def _first(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if len(hits) else None


@dataclass(frozen=True, eq=False)
class LaneGraph:
    """A validated lane graph.

    Attributes:
        xy: ``[V, 2]`` float, metres — vertex positions.
        lanes: ``[L, 2]`` int — directed lanes ``u → v`` (0-based vertex indices); no self-loops,
            no parallel lanes (after validation).
        speed_limit: ``[L]`` float, m/s — per-lane limit (``inf``: none).
        names: ``V`` unique vertex names; a vertex given ``""`` is named ``str(index)``.
        flags: per-vertex boolean arrays ``[V]`` by flag name (``"charger"``, ``"parking"``, …).
    """

    xy: np.ndarray
    lanes: np.ndarray
    speed_limit: np.ndarray
    names: tuple[str, ...] = ()
    flags: Mapping[str, np.ndarray] = field(default_factory=dict)
    _index: dict[str, int] = field(init=False, repr=False, compare=False)
    _lane_of: dict[tuple[int, int], int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        xy = _float_array(self.xy, "xy")
        if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
            raise LaneError("xy", f"expected [V, 2] vertex positions with V >= 1, got shape {list(xy.shape)}")
        if not np.all(np.isfinite(xy)):
            k = _first(~np.all(np.isfinite(xy), axis=1))
            raise LaneError(f"xy[{k}]", "vertex position must be finite metres (no NaN or infinity)")
        V = len(xy)
        lanes, limit = self._checked_lanes(V)
        names = self._checked_names(V)
        flags = self._checked_flags(V)
        with np.errstate(over="ignore", invalid="ignore"):
            d = xy[lanes[:, 1]] - xy[lanes[:, 0]]
            k = _first(~np.isfinite(np.hypot(d[:, 0], d[:, 1])))
        if k is not None:
            raise LaneError(f"lanes[{k}]", "the lane is so long that its length overflows; use metres of a real floor")
        keep_l, keep_s = _dedupe(lanes, limit)
        for name, value in (("xy", xy), ("lanes", keep_l), ("speed_limit", keep_s)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "flags", flags)
        object.__setattr__(self, "_index", {s: i for i, s in enumerate(names)})
        object.__setattr__(self, "_lane_of", {(int(u), int(v)): i for i, (u, v) in enumerate(keep_l)})

    def _checked_lanes(self, V: int) -> tuple[np.ndarray, np.ndarray]:
        raw = np.asarray(self.lanes if len(self.lanes) else np.zeros((0, 2)))
        if raw.ndim != 2 or raw.shape[1] != 2:
            raise LaneError("lanes", f"expected [L, 2] vertex index pairs, got shape {list(raw.shape)}")
        try:
            as_float = raw.astype(float)
        except (TypeError, ValueError):
            raise LaneError("lanes", "lane ends must be whole vertex indices") from None
        k = _first(~np.all(np.isfinite(as_float) & (as_float == np.round(as_float)), axis=1))
        if k is not None:
            raise LaneError(f"lanes[{k}]", f"lane ends must be whole vertex indices, got {raw[k].tolist()}")
        lanes = as_float.astype(np.int64)
        k = _first(np.any((lanes < 0) | (lanes >= V), axis=1))
        if k is not None:
            raise LaneError(f"lanes[{k}]", f"lane {lanes[k].tolist()} names a vertex outside 0..{V - 1}")
        limit = _float_array(self.speed_limit if len(lanes) else np.zeros(0), "speed_limit")
        if limit.shape != (len(lanes),):
            raise LaneError("speed_limit", f"expected one limit per lane ({len(lanes)}), got shape {list(limit.shape)}")
        k = _first(~(limit > 0))  # NaN fails too
        if k is not None:
            raise LaneError(
                f"speed_limit[{k}]", f"a lane's speed limit must be positive m/s (inf: none), got {limit[k]!r}"
            )
        return lanes, limit

    def _checked_names(self, V: int) -> tuple[str, ...]:
        given = tuple(self.names) if self.names is not None else ()
        if not given:
            given = ("",) * V
        if len(given) != V:
            raise LaneError("names", f"expected {V} vertex names (one per vertex), got {len(given)}")
        names = []
        for i, s in enumerate(given):
            if not isinstance(s, str):
                raise LaneError(f"names[{i}]", f"a vertex name must be text, got {s!r}")
            names.append(s if s else str(i))
        seen: dict[str, int] = {}
        for i, s in enumerate(names):
            if s in seen:
                raise LaneError(f"names[{i}]", f"vertex name {s!r} is also vertex {seen[s]}'s; names must be unique")
            seen[s] = i
        return tuple(names)

    def _checked_flags(self, V: int) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for key, value in dict(self.flags or {}).items():
            arr = np.asarray(value)
            if arr.shape != (V,) or arr.dtype.kind not in "bi":
                raise LaneError(f"flags[{key!r}]", f"expected {V} true/false values (one per vertex)")
            flag = arr.astype(bool)
            flag.setflags(write=False)
            out[str(key)] = flag
        return out

    # ------------------------------------------------------------ accessors
    @property
    def n_vertices(self) -> int:
        """Number of vertices V."""
        return int(len(self.xy))

    @property
    def n_lanes(self) -> int:
        """Number of lanes L (after dropping self-loops and parallel duplicates)."""
        return int(len(self.lanes))

    def lane_length(self, lane: int) -> float:
        """Euclidean length of lane ``lane``, metres."""
        u, v = self.lanes[lane]
        return float(np.hypot(*(self.xy[v] - self.xy[u])))

    def lane_lengths(self) -> np.ndarray:
        """``[L]`` Euclidean lane lengths, metres."""
        d = self.xy[self.lanes[:, 1]] - self.xy[self.lanes[:, 0]]
        return np.hypot(d[:, 0], d[:, 1])

    def lane_index(self, u: int, v: int) -> int:
        """The index of lane ``u → v`` (a :class:`LaneError` if there is none)."""
        try:
            return self._lane_of[(int(u), int(v))]
        except KeyError:
            raise LaneError(f"lane {self.names[u]!r} -> {self.names[v]!r}", "no such lane") from None

    def vertex(self, ref: str | int) -> int:
        """The index of a vertex given by name (names first) or by 0-based index (an ``int``, or
        a string of digits that is no vertex's name); a :class:`LaneError` naming it if unknown."""
        if isinstance(ref, str):
            if ref in self._index:
                return self._index[ref]
            if ref.strip().isascii() and ref.strip().isdigit():  # not "²": int() would refuse it
                ref = int(ref.strip())
            else:
                raise LaneError(f"vertex {ref!r}", f"no vertex has this name; {self._known()}")
        if isinstance(ref, bool) or not isinstance(ref, (int, np.integer)):
            raise LaneError(f"vertex {ref!r}", "give a vertex name or a 0-based vertex index")
        if not 0 <= int(ref) < self.n_vertices:
            raise LaneError(f"vertex {int(ref)}", f"vertex index outside 0..{self.n_vertices - 1}; {self._known()}")
        return int(ref)

    def _known(self) -> str:
        shown = ", ".join(repr(s) for s in self.names[:5])
        more = f", … ({self.n_vertices} in all)" if self.n_vertices > 5 else ""
        return f"known vertices: {shown}{more}"

    # ------------------------------------------------------------ shortest paths
    def lane_times(self, speed: float) -> np.ndarray:
        """``[L]`` seconds to drive each lane at ``min(speed, limit)``."""
        speed = positive(speed, "speed", "speed in m/s", error=LaneError)
        return self.lane_lengths() / np.minimum(speed, self.speed_limit)

    def _matrix(self, speed: float, reverse: bool = False) -> Any:
        """The lanes as a ``scipy.sparse.csr_matrix`` of seconds (``reverse``: every lane turned)."""
        import scipy.sparse as sp  # lazy: scipy's graphs only for a lane graph (0.1-0.3 s of every start)

        u, v = self.lanes[:, 0], self.lanes[:, 1]
        if reverse:
            u, v = v, u
        V = self.n_vertices
        # no duplicate (u, v) after validation, so nothing is summed; explicit zeros stay edges
        return sp.csr_matrix((self.lane_times(speed), (u, v)), shape=(V, V))

    def _sources(self, sources: ArrayLike) -> np.ndarray:
        idx = np.asarray(sources, dtype=np.int64).reshape(-1)
        k = _first((idx < 0) | (idx >= self.n_vertices))
        if k is not None:
            raise LaneError(f"vertex {int(idx[k])}", f"vertex index outside 0..{self.n_vertices - 1}")
        return idx

    def times_from(self, sources: ArrayLike, speed: float) -> np.ndarray:
        """``[len(sources), V]`` seconds: shortest-path time from each source vertex to every
        vertex at ``min(speed, lane limit)`` per lane (``inf``: unreachable). Dijkstra runs from
        the given sources only."""
        idx = self._sources(sources)
        if len(idx) == 0:
            return np.zeros((0, self.n_vertices))
        return np.asarray(_dijkstra(self._matrix(speed), indices=idx)).reshape(len(idx), -1)

    def times_to(self, targets: ArrayLike, speed: float) -> np.ndarray:
        """``[len(targets), V]`` seconds: row ``i``, column ``u`` is the shortest-path time from
        ``u`` *to* ``targets[i]`` (Dijkstra on the reversed graph; ``inf``: unreachable)."""
        idx = self._sources(targets)
        if len(idx) == 0:
            return np.zeros((0, self.n_vertices))
        return np.asarray(_dijkstra(self._matrix(speed, reverse=True), indices=idx)).reshape(len(idx), -1)

    def time_matrix(self, vertices: ArrayLike, speed: float) -> np.ndarray:
        """``[m, m]`` seconds: entry ``[a, b]`` is the shortest-path time from ``vertices[a]`` to
        ``vertices[b]`` (``inf``: unreachable; a repeated vertex is fine)."""
        idx = self._sources(vertices)
        uniq, inv = np.unique(idx, return_inverse=True)
        graph = self._matrix(speed)
        out = np.empty((len(uniq), len(idx)))
        for lo in range(0, len(uniq), _CHUNK):  # a few sources at a time: small, cache-warm rows
            rows = _dijkstra(graph, uniq[lo : lo + _CHUNK])
            out[lo : lo + _CHUNK] = np.asarray(rows).reshape(-1, self.n_vertices)[:, idx]
        return out[inv]

    def path(self, u: int, v: int, speed: float) -> list[int]:
        """The vertex sequence ``[u, …, v]`` of a shortest path from ``u`` to ``v`` at ``speed``
        (``[u]`` when ``u == v``); a :class:`LaneError` if ``v`` cannot be reached from ``u``."""
        src, dst = (int(x) for x in self._sources([u, v]))
        if src == dst:
            return [src]
        _, pred = _dijkstra(self._matrix(speed), src, return_predecessors=True)
        if pred[dst] < 0:
            raise LaneError(f"vertex {self.names[dst]!r}", f"cannot be reached from vertex {self.names[src]!r}")
        out = [dst]
        while out[-1] != src:
            out.append(int(pred[out[-1]]))
        return out[::-1]

    def path_through(self, stops: Sequence[int], speed: float) -> list[int]:
        """The vertex sequence of shortest paths joining ``stops`` in order (each stop once where
        two legs meet); ``[]`` for no stops."""
        out: list[int] = []
        for a, b in zip(stops, stops[1:]):
            leg = self.path(a, b, speed)
            out += leg if not out else leg[1:]
        return out if out or not stops else [int(stops[0])]


def _float_array(value: Any, name: str) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise LaneError(name, "expected numbers") from None


def _dedupe(lanes: np.ndarray, limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop self-loops; of parallel lanes keep the fastest (the highest limit), at the place of
    the first occurrence."""
    keep = lanes[:, 0] != lanes[:, 1]
    lanes, limit = lanes[keep], limit[keep]
    if len(lanes) == 0:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0)
    key = lanes[:, 0] * (int(lanes.max()) + 1) + lanes[:, 1]
    uniq, first, inv = np.unique(key, return_index=True, return_inverse=True)
    best = np.full(len(uniq), -np.inf)
    np.maximum.at(best, inv, limit)
    order = np.argsort(first, kind="stable")
    return np.ascontiguousarray(lanes[first[order]]), best[order]


def _dijkstra(graph: Any, indices: Any, **options: Any) -> Any:
    """:func:`scipy.sparse.csgraph.dijkstra` on a directed graph from ``indices``."""
    from scipy.sparse.csgraph import dijkstra  # lazy: as in LaneGraph._matrix

    return dijkstra(graph, directed=True, indices=indices, **options)
