"""Checking the fields an :class:`~beamroute.instance.Instance` is built from: the errors it
raises (:class:`InstanceError` naming the field as in the JSON file), finite number arrays,
windows in order, node pairs, the fleet, the travel model and the soft windows' weights.

Split from ``instance.py`` (which re-exports the public names): the checks stand below the
frozen dataclass that runs them, and the file formats (``formats/``) use the same ones.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .checks import positive, short_repr, size, whole, window_order
from .errors import NamedFieldError
from .fleet import FleetError, travel_matrix
from .travel import GraphTravel, MatrixTravel, TravelError

__all__ = [
    "InstanceError",
    "InstanceWarning",
    "MAX_NODES",
    "MAX_ROBOTS",
    "LATE_WEIGHT_MAX",
    "TASK_NAME_MAX",
    "finite_array",
    "check_task_names",
    "short_repr",
]

#: Largest instance accepted from a file (visit nodes), to refuse absurd sizes early.
MAX_NODES = 10_000  # the dense travel matrix is then 0.8 GB
MAX_ROBOTS = 10_000


class InstanceError(NamedFieldError):
    """An invalid instance; ``field`` names the offending field (as in the JSON file), ``reason``
    says what is wrong and the fix: ``instance field 'robots': must be …``."""

    label = "instance"


class InstanceWarning(UserWarning):
    """Something in an instance file that is accepted but probably not meant (extra fields)."""


def _check_number_leaves(value: Any, name: str) -> None:
    """Refuse a string or a boolean among the entries of nested lists ``value`` (``np.array``
    would turn ``"1e3"`` into 1000.0 and ``true`` into 1.0 without a word)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "bUS":
            raise InstanceError(name, f"expected numbers, got an array of {value.dtype}")
        if value.dtype.kind != "O":
            return
        value = value.ravel().tolist()
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, (list, tuple)):
            stack.extend(v)
        elif isinstance(v, (bool, np.bool_, str, bytes)):
            raise InstanceError(name, f"expected numbers, got {short_repr(v)} in {short_repr(value)}")


def finite_array(value: Any, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` (``None``: any length) with finite entries, or an
    :class:`InstanceError` naming field ``name`` (strings and booleans are not numbers)."""
    _check_number_leaves(value, name)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InstanceError(name, f"expected numbers, got {short_repr(value)}") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "[" + ", ".join("N" if s is None else str(s) for s in shape) + "]"
        raise InstanceError(name, f"expected an array of shape {want}, got shape {list(arr.shape)}")
    if not np.all(np.isfinite(arr)):
        raise InstanceError(name, "values must be finite numbers (no NaN or infinity)")
    return arr


def _first(mask: ArrayLike) -> int | None:
    """The index of the first ``True`` of ``mask`` (the first offending entry), or ``None``."""
    hits = np.flatnonzero(mask)
    return int(hits[0]) if len(hits) else None


def _check_window_order(windows: np.ndarray, field_name: str) -> None:
    """Every ``[open, close]`` row of ``windows`` (``[m, 2]``, seconds) opens no later than it
    closes; else an :class:`InstanceError` naming ``field_name`` (``{k}``: the first bad row)."""
    window_order(windows, field_name, error=InstanceError)


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


#: the largest soft-window weight (cost per second late; ``docs/formats.md``): a million times a
#: second of travel already makes lateness a last resort, and larger weights overflow the exact
#: engines' integer objectives (CP-SAT) and the float sums (1e308 · seconds is inf).
LATE_WEIGHT_MAX: float = 1e6


def _late_weights(value: Any, n: int) -> np.ndarray | None:
    """Soft windows: ``[n]`` weights per second late (``>= 0``, finite), read-only;
    ``None`` when absent or all 0 (every window hard, as always)."""
    if value is None:
        return None
    w = finite_array(value, (n,), "nodes[].late_weight")
    k = _first((w < 0) | (w > LATE_WEIGHT_MAX))
    if k is not None:
        raise InstanceError(
            f"nodes[{k}].late_weight", f"must be in [0, {LATE_WEIGHT_MAX:g}] (cost per second late), got {w[k]:g}"
        )
    return _read_only(w) if np.any(w > 0) else None


#: the longest task name (characters): a floor station or an order line, not a document
TASK_NAME_MAX = 200


def check_task_names(value: Any, n: int) -> tuple[str, ...] | None:
    """Task names: one string per visit node (``""``: unnamed), at most :data:`TASK_NAME_MAX`
    characters and no control characters (they reach pages, CSV files and orders); ``None``
    when absent or all unnamed. Names are labels: two tasks may share one (an order line twice
    at a station)."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise InstanceError("nodes[].name", f"expected one name per visit node, got {short_repr(value)}")
    if len(value) != n:
        raise InstanceError(
            "nodes[].name", f'{len(value)} task names for {n} visit nodes; give one per node ("" for an unnamed one)'
        )
    for k, name in enumerate(value):
        if not isinstance(name, str):
            raise InstanceError(f"nodes[{k}].name", f"expected a string, got {short_repr(name)}")
        if len(name) > TASK_NAME_MAX:
            raise InstanceError(f"nodes[{k}].name", f"{len(name)} characters; a task name has at most {TASK_NAME_MAX}")
        if any(ord(c) < 32 or 127 <= ord(c) < 160 for c in name):
            raise InstanceError(f"nodes[{k}].name", f"contains a control character ({name!r:.60}); use printable text")
    names = tuple(value)
    return names if any(names) else None


def _travel(model: Any, xy: np.ndarray, depot_xy: np.ndarray, speed: float) -> np.ndarray:
    """``[n + 2, n + 2]`` travel seconds of ``model`` (``None``: euclidean, ``D_ij / v``),
    checked against the nodes (sizes, graph positions); errors name ``travel.…`` fields."""
    n = len(xy)
    if model is None:
        try:
            return travel_matrix(depot_xy, xy, depot_xy, speed, "nodes")
        except FleetError as exc:
            raise InstanceError(exc.field, exc.reason) from None
    if not isinstance(model, (MatrixTravel, GraphTravel)):
        raise InstanceError("travel", f"expected a MatrixTravel or GraphTravel (or None), got {type(model).__name__}")
    if isinstance(model, MatrixTravel) and model.n != n:
        raise InstanceError(
            "travel.matrix_s",
            f"a {model.n + 1} × {model.n + 1} matrix is for {model.n} visit nodes "
            f"but the instance has {n}; give an (n + 1) × (n + 1) matrix, depot first",
        )
    if isinstance(model, GraphTravel) and model.n != n:
        raise InstanceError(
            "nodes[].vertex",
            f"the graph model names {model.n} node vertices but the instance has {n} nodes; give every node its vertex",
        )
    try:
        if isinstance(model, GraphTravel):
            model.check_positions(xy, depot_xy)
        return model.times(speed)
    except TravelError as exc:
        field_name = exc.field if exc.field.startswith(("nodes[", "depot_xy_m")) else f"travel.{exc.field}"
        raise InstanceError(field_name, exc.reason) from None


def _check_fleet(robots: Any, speed: Any, n: int, may_idle: bool = False) -> tuple[int, float]:
    """``(robots, speed)`` checked: 1 ≤ K ≤ n robots (paper p1; any K ≥ 1 when robots may
    idle), a positive finite speed."""
    robots = size(
        whole(robots, "robots", lo=1, error=InstanceError), "robots", MAX_ROBOTS, "robots", error=InstanceError
    )
    if robots > n and not may_idle:
        raise InstanceError(
            "robots",
            f"{robots} robots but only {n} visit nodes; every robot must serve at least one node "
            "(paper p1), so use at most as many robots as nodes, or let robots idle (robots_may_idle: true, "
            "--allow-idle)",
        )
    return robots, positive(speed, "speed_mps", "speed in m/s", error=InstanceError)


def _check_pairs(value: Any, n: int, name: str) -> np.ndarray:
    _check_number_leaves(value, name)
    try:
        raw = np.array(value if len(value) else np.zeros((0, 2)), dtype=float)
    except (TypeError, ValueError):
        raise InstanceError(name, f"expected a list of [i, j] node pairs, got {short_repr(value)}") from None
    raw = raw.reshape(-1, 2) if raw.size == 0 else raw
    if raw.ndim != 2 or raw.shape[1] != 2:
        raise InstanceError(name, "expected a list of [i, j] node pairs")
    if not np.all(np.isfinite(raw)) or not np.all(raw == np.round(raw)):
        raise InstanceError(name, "node indices must be whole numbers")
    pairs = raw.astype(np.int64)
    k = _first((pairs < 1).any(axis=1) | (pairs > n).any(axis=1))
    if k is not None:
        raise InstanceError(
            f"{name}[{k}]", f"pair {pairs[k].tolist()} names a node outside 1..{n} (visit nodes are 1-based)"
        )
    k = _first(pairs[:, 0] == pairs[:, 1])
    if k is not None:
        raise InstanceError(f"{name}[{k}]", f"pair {pairs[k].tolist()} pairs a node with itself; remove it")
    pairs = np.sort(pairs, axis=1)
    _, first, counts = np.unique(pairs, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = pairs[first[np.argmax(counts > 1)]]
        raise InstanceError(name, f"pair {dup.tolist()} is listed more than once; list each pair once")
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order].reshape(-1, 2)
