"""Travel models of an instance (SPEC §8 ``travel``, ``docs/formats.md``): how the
travel times ``T_ij`` (seconds) between the depot and the visit nodes arise.

* ``euclidean`` (no model object, ``Instance.travel_model is None``): ``T_ij = D_ij / v``
  over the node positions — today's behaviour, computed in :class:`~beamroute.instance.Instance`.
* :class:`MatrixTravel`: an ``(n + 1) × (n + 1)`` matrix of seconds, depot first; finite,
  ``≥ 0``, zero diagonal, asymmetric allowed. ``closure="shortest_path"`` (the default) replaces
  every entry by the shortest chain of entries (Floyd–Warshall,
  :func:`scipy.sparse.csgraph.floyd_warshall`): a robot may drive past a node without serving
  it, so no trip takes longer than a detour through other nodes. ``closure="none"`` keeps the
  matrix as given, which may break the triangle inequality; every engine copes with that
  (bounds and cuts use :meth:`~beamroute.instance.Instance.shortest_travel`).
* :class:`GraphTravel`: a :class:`~beamroute.lanes.LaneGraph`, the vertex of every visit node
  and of the depot; ``T_ij`` is the shortest-path time at ``min(robot speed, lane limit)``,
  Dijkstra from the depot and task vertices only. Metric, not necessarily symmetric.

Every model gives the ``[n + 2, n + 2]`` matrix over all nodes (depot at 0 and n + 1) with
:meth:`times`, and the same model restricted to some visit nodes with :meth:`restrict`
(:func:`beamroute.feasibility.subinstance`). Errors are :class:`TravelError` naming the
field under ``travel`` (``matrix_s[3][5]``, ``nodes[2].vertex``); the instance reports them as
``travel.…``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import NamedFieldError
from .lanes import LaneGraph

__all__ = ["CLOSURES", "GraphTravel", "MatrixTravel", "TravelError", "TravelModel", "expand", "shortest_closure"]

#: The closures a travel matrix may name; the first is the default.
CLOSURES = ("shortest_path", "none")
#: Largest travel time a matrix entry may give (about 31 years: anything above is a unit error
#: and would overflow the sums along a route).
MAX_TRAVEL_S = 1e9


class TravelError(NamedFieldError):
    """An invalid travel model; ``field`` names the part (``matrix_s[3][5]``; the instance
    prefixes ``travel.``), ``reason`` says what is wrong and the fix."""

    label = "travel"


def expand(M: np.ndarray) -> np.ndarray:
    """``[n + 2, n + 2]`` over all nodes from an ``[n + 1, n + 1]`` matrix with the depot first
    (the end depot n + 1 is the depot again)."""
    n = len(M) - 1
    idx = np.r_[np.arange(n + 1), 0]
    return np.ascontiguousarray(M[np.ix_(idx, idx)], dtype=float)


def shortest_closure(T: np.ndarray) -> np.ndarray:
    """The shortest-path closure of a dense matrix of non-negative seconds: entry ``[i, j]`` is
    the least sum of entries along any chain ``i → … → j`` (Floyd–Warshall). Zero entries off
    the diagonal are legs of zero seconds, not missing ones (a sparse graph keeps them)."""
    import scipy.sparse as sp  # lazy: scipy's graphs only for a travel matrix (0.1-0.3 s of every start)
    from scipy.sparse.csgraph import floyd_warshall  # lazy: as above

    i, j = np.nonzero(~np.eye(len(T), dtype=bool))
    graph = sp.csr_matrix((T[i, j], (i, j)), shape=T.shape)
    return np.minimum(np.asarray(floyd_warshall(graph, directed=True)), T)


@dataclass(frozen=True, eq=False)
class MatrixTravel:
    """Travel seconds given as a matrix (``travel.model = "matrix"``).

    Attributes:
        matrix: ``[n + 1, n + 1]`` seconds as given, depot first (row/column 0); finite,
            ``≥ 0``, zero diagonal; asymmetric allowed. Kept as given (for writing).
        closure: ``"shortest_path"`` (default): travel is the Floyd–Warshall closure of
            ``matrix``; ``"none"``: travel is ``matrix`` itself.
    """

    matrix: np.ndarray
    closure: str = CLOSURES[0]
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        M = _matrix(self.matrix)
        if self.closure not in CLOSURES:
            raise TravelError("closure", f"unknown closure {self.closure!r}; use one of {CLOSURES}")
        M.setflags(write=False)
        object.__setattr__(self, "matrix", M)

    model = "matrix"

    @property
    def n(self) -> int:
        """Visit nodes the matrix is for."""
        return len(self.matrix) - 1

    @property
    def metric_by_construction(self) -> bool:
        """The travel times satisfy the triangle inequality (the closure makes them)."""
        return self.closure == "shortest_path"

    def closed(self) -> np.ndarray:
        """``[n + 1, n + 1]`` — the shortest-path closure of :attr:`matrix` (computed once)."""
        if "closed" not in self._cache:
            closed = shortest_closure(np.asarray(self.matrix, dtype=float))
            closed.setflags(write=False)
            self._cache["closed"] = closed
        return np.asarray(self._cache["closed"])

    def times(self, speed: float | None = None) -> np.ndarray:
        """``[n + 2, n + 2]`` seconds over all nodes (``speed`` is not used: the matrix is seconds)."""
        return expand(self.closed() if self.closure == "shortest_path" else np.asarray(self.matrix, dtype=float))

    def shortest_times(self) -> np.ndarray:
        """``[n + 2, n + 2]`` — the least travel over any chain of legs (the closure's times)."""
        return expand(self.closed())

    def describe(self) -> str:
        """One phrase for :meth:`Instance.summary <beamroute.instance.Instance.summary>`."""
        return f"matrix of seconds, closure {self.closure}"

    def restrict(self, keep: ArrayLike) -> MatrixTravel:
        """The model on visit nodes ``keep`` (1-based, in order; 0: a node at the depot): the
        travel among them as in this model (after the closure, which a restriction keeps)."""
        idx = np.r_[0, np.asarray(keep, dtype=np.int64)]
        M = self.closed() if self.closure == "shortest_path" else self.matrix
        return MatrixTravel(np.array(M)[np.ix_(idx, idx)], self.closure)


def _matrix(value: Any) -> np.ndarray:
    """The ``matrix_s`` value checked: square, finite, ≥ 0, zero diagonal (errors name the entry)."""
    rows: Any = value
    if not isinstance(value, np.ndarray) and (
        not isinstance(value, (list, tuple)) or not all(isinstance(r, (list, tuple, np.ndarray)) for r in value)
    ):
        raise TravelError("matrix_s", "expected a list of rows of travel seconds, depot first")
    m = len(rows)
    if m < 2:
        raise TravelError("matrix_s", f"expected an (n + 1) × (n + 1) matrix with n >= 1, got {m} row(s)")
    for a, row in enumerate(rows):
        if len(row) != m:
            raise TravelError(
                f"matrix_s[{a}]",
                f"row has {len(row)} entries but the matrix has {m} rows; give a "
                "square (n + 1) × (n + 1) matrix, depot first",
            )
        for b, x in enumerate(row):
            if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
                raise TravelError(f"matrix_s[{a}][{b}]", f"expected a number of seconds, got {x!r}")
    M = np.array(rows, dtype=float)
    bad = ~np.isfinite(M) | (M < 0) | (M > MAX_TRAVEL_S)
    if bad.any():
        a, b = (int(v) for v in np.argwhere(bad)[0])
        raise TravelError(
            f"matrix_s[{a}][{b}]", f"travel time must be finite seconds from 0 to {MAX_TRAVEL_S:g}, got {M[a, b]:g}"
        )
    d = np.flatnonzero(np.diag(M) != 0)
    if len(d):
        a = int(d[0])
        raise TravelError(
            f"matrix_s[{a}][{a}]", f"the diagonal must be 0 (no travel from a node to itself), got {M[a, a]:g}"
        )
    return M


@dataclass(frozen=True, eq=False)
class GraphTravel:
    """Travel over a lane graph (``travel.model = "graph"``).

    Attributes:
        graph: the floor's :class:`~beamroute.lanes.LaneGraph`.
        node_vertex: ``[n]`` int — the vertex of every visit node (visit node i at index i − 1).
        depot_vertex: the depot's vertex.
    """

    graph: LaneGraph
    node_vertex: np.ndarray
    depot_vertex: int
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    model = "graph"

    def __post_init__(self) -> None:
        if not isinstance(self.graph, LaneGraph):
            raise TravelError("vertices", f"expected a LaneGraph, got {type(self.graph).__name__}")
        V = self.graph.n_vertices
        nv = np.asarray(self.node_vertex).reshape(-1)
        if nv.dtype.kind not in "iu":
            raise TravelError("nodes[].vertex", "node vertices must be vertex indices")
        nv = nv.astype(np.int64)
        bad = np.flatnonzero((nv < 0) | (nv >= V))
        if len(bad):
            raise TravelError(f"nodes[{int(bad[0])}].vertex", f"vertex index {int(nv[bad[0]])} outside 0..{V - 1}")
        dv = self.depot_vertex
        if isinstance(dv, bool) or not isinstance(dv, (int, np.integer)) or not 0 <= int(dv) < V:
            raise TravelError("depot_vertex", f"expected a vertex index in 0..{V - 1}, got {dv!r}")
        nv.setflags(write=False)
        object.__setattr__(self, "node_vertex", nv)
        object.__setattr__(self, "depot_vertex", int(dv))

    @property
    def n(self) -> int:
        """Visit nodes."""
        return len(self.node_vertex)

    metric_by_construction = True

    @property
    def vertices(self) -> np.ndarray:
        """``[n + 2]`` int — the vertex of every node (depot at 0 and n + 1)."""
        return np.r_[self.depot_vertex, self.node_vertex, self.depot_vertex].astype(np.int64)

    def times(self, speed: float | None = None) -> np.ndarray:
        """``[n + 2, n + 2]`` shortest-path seconds at ``min(speed, lane limit)`` (Dijkstra from the
        depot and task vertices only). A task vertex the depot cannot reach, or that cannot reach
        the depot, is a :class:`TravelError` naming the node and its vertex."""
        if speed is None:
            raise TravelError("model", "the graph model needs the robot speed (speed_mps)")
        key = float(speed)
        if key not in self._cache:  # Instance.replace builds a new instance on the same model
            T = self._times(key)
            T.setflags(write=False)
            self._cache[key] = T
        return np.array(self._cache[key])

    def shortest_times(self, speed: float | None = None) -> np.ndarray:
        """Shortest paths are their own closure: :meth:`times`."""
        return self.times(speed)

    def _times(self, speed: float) -> np.ndarray:
        g = self.graph
        verts = np.r_[self.depot_vertex, self.node_vertex]
        M = g.time_matrix(verts, float(speed))
        name = g.names
        for k in range(1, len(verts)):
            v = int(verts[k])
            if not np.isfinite(M[0, k]):
                raise TravelError(
                    f"nodes[{k - 1}].vertex",
                    f"vertex {name[v]!r} cannot be reached from the depot "
                    f"vertex {name[self.depot_vertex]!r} along the lanes; add a lane or move the node",
                )
            if not np.isfinite(M[k, 0]):
                raise TravelError(
                    f"nodes[{k - 1}].vertex",
                    f"the depot vertex {name[self.depot_vertex]!r} cannot "
                    f"be reached from vertex {name[v]!r} along the lanes; add a lane or move the node",
                )
        return expand(M)

    def describe(self) -> str:
        """One phrase for :meth:`Instance.summary <beamroute.instance.Instance.summary>`."""
        return f"lane graph of {self.graph.n_vertices} vertices and {self.graph.n_lanes} lanes"

    def check_positions(self, xy: np.ndarray, depot_xy: np.ndarray) -> None:
        """Every visit node (``xy``, ``[n, 2]`` m) and the depot stand on their vertices, to 1 µm
        relative; else a :class:`TravelError` naming ``nodes[k].xy_m`` or ``depot_xy_m``."""
        g = self.graph
        at = g.xy[self.node_vertex]
        off = np.flatnonzero(np.any(np.abs(at - xy) > 1e-6 * (1.0 + np.abs(at)), axis=1))
        if len(off):
            k = int(off[0])
            raise TravelError(
                f"nodes[{k}].xy_m",
                f"{np.asarray(xy[k]).tolist()} is not the position {at[k].tolist()} "
                f"of its vertex {g.names[int(self.node_vertex[k])]!r}; omit xy_m (it is filled in) or "
                "give the vertex position",
            )
        dv = self.depot_vertex
        if np.any(np.abs(g.xy[dv] - depot_xy) > 1e-6 * (1.0 + np.abs(g.xy[dv]))):
            raise TravelError(
                "depot_xy_m",
                f"{np.asarray(depot_xy).tolist()} is not the position "
                f"{g.xy[dv].tolist()} of the depot vertex {g.names[dv]!r}; omit depot_xy_m (it is "
                "filled in) or give the vertex position",
            )

    def route_path(self, route: ArrayLike, speed: float) -> list[int]:
        """The vertex sequence a robot drives for ``route`` (visit nodes, 1-based, depot omitted):
        depot vertex, shortest paths through every node's vertex, back to the depot vertex."""
        stops = [
            self.depot_vertex,
            *(int(self.node_vertex[int(v) - 1]) for v in np.asarray(route).reshape(-1)),
            self.depot_vertex,
        ]
        return self.graph.path_through(stops, float(speed))

    def restrict(self, keep: ArrayLike) -> GraphTravel:
        """The model on visit nodes ``keep`` (1-based, in order; 0: a node on the depot's vertex)."""
        keep = np.asarray(keep, dtype=np.int64)
        vertex = np.where(keep > 0, np.asarray(self.node_vertex)[np.maximum(keep, 1) - 1], self.depot_vertex)
        return GraphTravel(self.graph, vertex, self.depot_vertex)


#: A travel model object (``None`` on an instance: euclidean).
TravelModel = MatrixTravel | GraphTravel
