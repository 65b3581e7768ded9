"""The problem instance: a frozen, validated description of one planning task (SPEC §3, §8).

Node numbering follows the paper: the depot is node 0 (start) and node n + 1 (end, the
same place), visit nodes are 1..n in file order. Arrays indexed by *all* nodes have length
n + 2; arrays indexed by visit nodes have length n (visit node i at index i − 1).

Defaults the paper does not give (SPEC §3) live in :data:`DEFAULTS`, and nowhere else.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike

from .conflicts import CONFLICT_MODELS, ConflictError, conflict_pairs
from .network import Network, NetworkError, from_positions, hex_grid, three_cell

__all__ = [
    "Instance",
    "InstanceError",
    "InstanceWarning",
    "DEFAULTS",
    "generate",
    "network_from_dict",
    "INSTANCE_FORMAT",
]

INSTANCE_FORMAT = "beamroute.instance/1"
#: Largest instance accepted from a file (visit nodes), to refuse absurd sizes early.
MAX_NODES = 10_000  # the dense travel matrix is then 0.8 GB
MAX_ROBOTS = 10_000


@dataclass(frozen=True)
class Defaults:
    """Our defaults for what the paper leaves open (SPEC §3)."""

    cell_side_m: float = 50.0
    beams: int = 12
    robots: int = 3
    speed_mps: float = 5.0
    service_s: float = 5.0
    window_s: tuple[float, float] = (0.0, 300.0)
    depot_window_s: tuple[float, float] = (0.0, 300.0)
    conflicts: str = "beam_pairs"


DEFAULTS = Defaults()


class InstanceError(ValueError):
    """An invalid instance; ``field`` names the offending field (as in the JSON file)."""

    def __init__(self, field_name: str, message: str) -> None:
        self.field = field_name
        super().__init__(f"instance field '{field_name}': {message}")


class InstanceWarning(UserWarning):
    """Something in an instance file that is accepted but probably not meant (extra fields)."""


def _finite_array(value: Any, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InstanceError(name, f"expected numbers, got {_short(value)}") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        want = "[" + ", ".join("N" if s is None else str(s) for s in shape) + "]"
        raise InstanceError(name, f"expected an array of shape {want}, got shape {list(arr.shape)}")
    if not np.all(np.isfinite(arr)):
        raise InstanceError(name, "values must be finite numbers (no NaN or infinity)")
    return arr


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Instance:
    """A frozen, validated instance.

    Attributes:
        xy: ``[n, 2]``, metres — visit-node positions (visit node i at row i − 1).
        service: ``[n]``, seconds — service time ``w_i`` (> 0).
        windows: ``[n, 2]``, seconds — time window ``[e_i, l_i]`` for the start of service.
        depot_xy: ``[2]``, metres.
        depot_window: ``[2]``, seconds — ``[e_0, l_0]``: all robots leave at ``e_0`` and must be
            back by ``l_0``.
        robots: number of robots K (each must serve at least one node, paper p1).
        speed: robot speed v, m/s (``T_ij = D_ij / v``).
        network: the mmWave network, or ``None`` for a plain routing instance (no rates).
        conflict_spec: ``{"model": name, ...params}`` or ``{"pairs": [...]}`` — how ``conflicts``
            was obtained; written back to files.
        conflicts: ``[P, 2]`` int — conflict pairs (1-based, i < j); ``h_ij = 1`` for these.
        allow_wait: robots may wait before service (SPEC §4; the paper: no waiting).
        name: a label for reports.
        travel: ``[n + 2, n + 2]``, seconds — ``T_ij`` over all nodes (depot at 0 and n + 1).
    """

    xy: np.ndarray
    service: np.ndarray
    windows: np.ndarray
    depot_xy: np.ndarray
    depot_window: np.ndarray
    robots: int
    speed: float
    network: Network | None
    conflict_spec: Mapping[str, Any]
    conflicts: np.ndarray
    allow_wait: bool = False
    name: str = ""
    travel: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        xy = _finite_array(self.xy, (None, 2), "nodes")
        n = len(xy)
        if n == 0:
            raise InstanceError("nodes", "an instance needs at least one visit node")
        if n > MAX_NODES:
            raise InstanceError("nodes", f"{n} visit nodes is more than the {MAX_NODES} beamroute accepts")
        service = _finite_array(self.service, (n,), "nodes[].service_s")
        bad = np.flatnonzero(service <= 0)
        if len(bad):
            k = int(bad[0])
            raise InstanceError(
                f"nodes[{k}].service_s",
                f"service time must be positive seconds, got {service[k]:g}; give a value > 0",
            )
        windows = _finite_array(self.windows, (n, 2), "nodes[].window_s")
        bad = np.flatnonzero(windows[:, 0] > windows[:, 1])
        if len(bad):
            k = int(bad[0])
            raise InstanceError(
                f"nodes[{k}].window_s",
                f"window opens at {windows[k, 0]:g} s after it closes at {windows[k, 1]:g} s; "
                "give [open, close] with open <= close",
            )
        depot_xy = _finite_array(self.depot_xy, (2,), "depot_xy_m")
        dw = _finite_array(self.depot_window, (2,), "depot_window_s")
        if dw[0] > dw[1]:
            raise InstanceError(
                "depot_window_s",
                f"window opens at {dw[0]:g} s after it closes at {dw[1]:g} s; give [open, close] with open <= close",
            )
        robots = self.robots
        if isinstance(robots, bool) or not isinstance(robots, (int, np.integer)) or robots < 1:
            raise InstanceError("robots", f"must be a whole number >= 1, got {_short(robots)}")
        if robots > MAX_ROBOTS:
            raise InstanceError("robots", f"{robots} robots is more than the {MAX_ROBOTS} beamroute accepts")
        if robots > n:
            raise InstanceError(
                "robots",
                f"{robots} robots but only {n} visit nodes; every robot must serve at least one node "
                "(paper p1), so use at most as many robots as nodes",
            )
        speed = self.speed
        if isinstance(speed, bool) or not isinstance(speed, (int, float, np.floating, np.integer)) or not (
            math.isfinite(speed) and speed > 0
        ):
            raise InstanceError("speed_mps", f"must be a positive finite speed in m/s, got {_short(speed)}")
        if not isinstance(self.allow_wait, (bool, np.bool_)):
            raise InstanceError("allow_wait", f"must be true or false, got {_short(self.allow_wait)}")
        if self.network is not None and not isinstance(self.network, Network):
            raise InstanceError("network", f"expected a Network, got {type(self.network).__name__}")
        if self.network is not None:
            outside = np.flatnonzero(~self.network.in_cells(xy))
            if len(outside):
                k = int(outside[0])
                raise InstanceError(
                    f"nodes[{k}].xy_m",
                    f"point {xy[k].tolist()} lies outside every cell of the network; move it inside "
                    "a cell or enlarge the network",
                )
        pairs = _check_pairs(self.conflicts, n, "conflicts.pairs")

        pts = np.vstack([depot_xy, xy, depot_xy])
        with np.errstate(over="ignore", invalid="ignore"):
            travel = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1) / float(speed)
        if not np.all(np.isfinite(travel)):
            raise InstanceError("nodes", "coordinates are so large that distances overflow; use metres of a real floor")
        for name, value in (
            ("xy", xy),
            ("service", service),
            ("windows", windows),
            ("depot_xy", depot_xy),
            ("depot_window", dw),
            ("conflicts", pairs),
            ("travel", travel),
        ):
            object.__setattr__(self, name, _read_only(value))
        object.__setattr__(self, "robots", int(robots))
        object.__setattr__(self, "speed", float(speed))
        object.__setattr__(self, "allow_wait", bool(self.allow_wait))
        object.__setattr__(self, "conflict_spec", dict(self.conflict_spec))

    # ------------------------------------------------------------ accessors
    @property
    def n(self) -> int:
        """Number of visit nodes."""
        return int(len(self.xy))

    @property
    def end(self) -> int:
        """Index of the end depot, ``n + 1``."""
        return self.n + 1

    @property
    def all_service(self) -> np.ndarray:
        """``[n + 2]``, seconds — service time with 0 at both depot copies."""
        return np.concatenate([[0.0], self.service, [0.0]])

    @property
    def all_windows(self) -> np.ndarray:
        """``[n + 2, 2]``, seconds — windows with the depot window at both depot copies."""
        return np.vstack([self.depot_window, self.windows, self.depot_window])

    @property
    def horizon(self) -> float:
        """Latest return time ``l_0``, seconds."""
        return float(self.depot_window[1])

    def conflict_matrix(self) -> np.ndarray:
        """``[n + 2, n + 2]`` bool — the paper's ``h_ij`` over all nodes (depots never conflict)."""
        h = np.zeros((self.n + 2, self.n + 2), dtype=bool)
        if len(self.conflicts):
            h[self.conflicts[:, 0], self.conflicts[:, 1]] = True
            h[self.conflicts[:, 1], self.conflicts[:, 0]] = True
        return h

    def __repr__(self) -> str:
        net = "none" if self.network is None else f"{self.network.layout}/{self.network.n_bs} cells"
        label = f"{self.name!r}, " if self.name else ""
        return (
            f"Instance({label}n={self.n}, robots={self.robots}, network={net}, "
            f"conflicts={len(self.conflicts)} ({self.conflict_label}), allow_wait={self.allow_wait})"
        )

    @property
    def conflict_label(self) -> str:
        """``beam_pairs``, ``main_lobe``, ``sinr``, ``none`` or ``explicit``."""
        return str(self.conflict_spec.get("model", "explicit"))

    def summary(self) -> str:
        """A few readable lines describing the instance."""
        def span(values: np.ndarray) -> str:
            lo, hi = float(values.min()), float(values.max())
            return f"{lo:g}" if lo == hi else f"{lo:g}–{hi:g}"

        lines = [repr(self)]
        if self.network is not None:
            net = self.network
            lines.append(
                f"  network: {net.n_bs} cells of side {net.cell_side:g} m, {net.beams} beams per BS, "
                f"{len(net.interfering_pairs)} interfering beam pairs"
            )
        lines.append(
            f"  robots: {self.robots} at {self.speed:g} m/s from the depot at "
            f"({self.depot_xy[0]:g}, {self.depot_xy[1]:g}) m, window "
            f"[{self.depot_window[0]:g}, {self.depot_window[1]:g}] s"
            + (", may wait" if self.allow_wait else ", no waiting")
        )
        if np.all(self.windows == self.windows[0]):
            windows = f"window [{self.windows[0, 0]:g}, {self.windows[0, 1]:g}] s at every node"
        else:
            windows = f"windows open {span(self.windows[:, 0])} s, close {span(self.windows[:, 1])} s"
        lines.append(f"  nodes: {self.n}, service {span(self.service)} s, {windows}")
        lines.append(f"  conflicts: {len(self.conflicts)} pairs h_ij = 1 ({self.conflict_label})")
        return "\n".join(lines)

    def replace(self, **changes: Any) -> "Instance":
        """A validated copy with some fields changed.

        When positions or the network change and the conflicts came from a model, the
        conflict pairs are recomputed with the same model.
        """
        kwargs = {
            name: getattr(self, name)
            for name in (
                "xy", "service", "windows", "depot_xy", "depot_window", "robots", "speed",
                "network", "conflict_spec", "conflicts", "allow_wait", "name",
            )
        }
        unknown = set(changes) - set(kwargs)
        if unknown:
            raise TypeError(f"Instance.replace: unknown field(s) {sorted(unknown)}")
        kwargs.update(changes)
        spec = kwargs["conflict_spec"]
        if "conflicts" not in changes and ({"xy", "network", "conflict_spec"} & set(changes)):
            kwargs["conflicts"] = _pairs_from_spec(spec, kwargs["network"], np.asarray(kwargs["xy"], float))
        return Instance(**kwargs)

    # ----------------------------------------------------------------- I/O
    def to_dict(self) -> dict:
        """The instance in the file format of SPEC §8."""
        return {
            "format": INSTANCE_FORMAT,
            **({"name": self.name} if self.name else {}),
            "network": None if self.network is None else self.network.to_dict(),
            "depot_xy_m": self.depot_xy.tolist(),
            "robots": self.robots,
            "speed_mps": self.speed,
            "depot_window_s": self.depot_window.tolist(),
            "nodes": [
                {"xy_m": self.xy[k].tolist(), "service_s": float(self.service[k]), "window_s": self.windows[k].tolist()}
                for k in range(self.n)
            ],
            "conflicts": _spec_to_json(self.conflict_spec, self.conflicts),
            "allow_wait": self.allow_wait,
        }

    def to_json(self, path: str | Path | None = None) -> str:
        """Serialise to JSON text; also write it to ``path`` when given."""
        text = json.dumps(self.to_dict(), indent=1)
        if path is not None:
            Path(path).write_text(text + "\n")
        return text

    @classmethod
    def from_dict(cls, data: Any) -> "Instance":
        """Build and validate an instance from the SPEC §8 dictionary."""
        return _from_dict(data)

    @classmethod
    def from_json(cls, source: str | Path) -> "Instance":
        """Read an instance file (a path) or JSON text."""
        text = _read_text(source)
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InstanceError("<file>", f"not valid JSON ({exc.msg} at line {exc.lineno}); fix the syntax") from None
        return _from_dict(data)


def read_text_file(path: str | Path, kind: str = "JSON instance file") -> str:
    """The UTF-8 text of a file, or an :class:`InstanceError` naming the problem (missing file,
    a directory, not text) and what was expected (``kind``)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InstanceError("<file>", f"no such file {str(path)!r}; give the path of a {kind}") from None
    except IsADirectoryError:
        raise InstanceError("<file>", f"{str(path)!r} is a directory, not a {kind}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InstanceError("<file>", f"{str(path)!r} is not UTF-8 text; give a {kind}") from None


def _read_text(source: str | Path, kind: str = "JSON instance file") -> str:
    """A file's text, or ``source`` itself when it is JSON text already."""
    if isinstance(source, Path) or (isinstance(source, str) and not source.lstrip().startswith("{")):
        return read_text_file(source, kind)
    return str(source)


def _check_pairs(value: Any, n: int, name: str) -> np.ndarray:
    try:
        raw = np.array(value if len(value) else np.zeros((0, 2)), dtype=float)
    except (TypeError, ValueError):
        raise InstanceError(name, f"expected a list of [i, j] node pairs, got {_short(value)}") from None
    raw = raw.reshape(-1, 2) if raw.size == 0 else raw
    if raw.ndim != 2 or raw.shape[1] != 2:
        raise InstanceError(name, "expected a list of [i, j] node pairs")
    if not np.all(np.isfinite(raw)) or not np.all(raw == np.round(raw)):
        raise InstanceError(name, "node indices must be whole numbers")
    pairs = raw.astype(np.int64)
    bad = np.flatnonzero((pairs < 1).any(axis=1) | (pairs > n).any(axis=1))
    if len(bad):
        k = int(bad[0])
        raise InstanceError(
            f"{name}[{k}]", f"pair {pairs[k].tolist()} names a node outside 1..{n} (visit nodes are 1-based)"
        )
    bad = np.flatnonzero(pairs[:, 0] == pairs[:, 1])
    if len(bad):
        k = int(bad[0])
        raise InstanceError(f"{name}[{k}]", f"pair {pairs[k].tolist()} pairs a node with itself; remove it")
    pairs = np.sort(pairs, axis=1)
    _, first, counts = np.unique(pairs, axis=0, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = pairs[first[np.argmax(counts > 1)]]
        raise InstanceError(name, f"pair {dup.tolist()} is listed more than once; list each pair once")
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    return pairs[order].reshape(-1, 2)


def _pairs_from_spec(spec: Mapping[str, Any], network: Network | None, xy: np.ndarray) -> np.ndarray:
    if "pairs" in spec:
        return np.asarray(spec["pairs"], dtype=np.int64).reshape(-1, 2)
    model = spec.get("model")
    if model == "none":
        return np.zeros((0, 2), dtype=np.int64)
    if network is None:
        raise InstanceError(
            "conflicts.model",
            f"model {model!r} needs a network; give a 'network' or use explicit 'pairs' or model 'none'",
        )
    params = {k: v for k, v in spec.items() if k != "model"}
    unknown = set(params) - {"threshold_db"}
    if unknown:
        raise InstanceError(
            "conflicts", f"unknown parameter(s) {sorted(unknown)} for model {model!r}; allowed: threshold_db"
        )
    if "threshold_db" in params and model != "sinr":
        raise InstanceError("conflicts.threshold_db", f"only the 'sinr' model takes a threshold, not {model!r}")
    try:
        return conflict_pairs(network, xy, model, **params)
    except ConflictError as exc:
        raise InstanceError("conflicts.model", str(exc).split(": ", 1)[-1]) from None
    except TypeError:
        raise InstanceError("conflicts.threshold_db", "must be a number of dB") from None


def _spec_to_json(spec: Mapping[str, Any], pairs: np.ndarray) -> dict:
    if "model" in spec:
        return dict(spec)
    return {"pairs": pairs.tolist()}


def network_from_dict(data: Any) -> Network | None:
    """Build the network of an instance file's ``network`` object (SPEC §8)."""
    if data is None:
        return None
    if not isinstance(data, Mapping):
        raise InstanceError("network", f"expected an object, got {_short(data)}")
    known = {"layout", "rings", "cell_side_m", "beams", "base_stations_xy_m", "depot_xy_m"}
    _warn_extra(data, known, "network")
    side = data.get("cell_side_m", DEFAULTS.cell_side_m)
    beams = data.get("beams", DEFAULTS.beams)
    if isinstance(side, bool) or not isinstance(side, (int, float)) or not math.isfinite(side) or side <= 0:
        raise InstanceError("network.cell_side_m", f"must be a positive number of metres, got {_short(side)}")
    if isinstance(beams, bool) or not isinstance(beams, int) or not 1 <= beams <= 3600:
        raise InstanceError("network.beams", f"must be a whole number of beams from 1 to 3600, got {_short(beams)}")
    try:
        if "base_stations_xy_m" in data:
            if "layout" in data and data["layout"] not in (None, "explicit"):
                raise InstanceError(
                    "network", "give either a named 'layout' or explicit 'base_stations_xy_m', not both"
                )
            bs = _finite_array(data["base_stations_xy_m"], (None, 2), "network.base_stations_xy_m")
            if len(bs) == 0 or len(bs) > 5000:
                raise InstanceError("network.base_stations_xy_m", "give between 1 and 5000 base stations")
            return from_positions(bs, float(side), beams)
        layout = data.get("layout")
        if layout == "three_cell":
            return three_cell(float(side), beams)
        if layout == "hex_grid":
            rings = data.get("rings")
            if rings is None:
                raise InstanceError("network.rings", "layout 'hex_grid' needs 'rings' (1 gives 7 cells, 2 gives 19)")
            if isinstance(rings, bool) or not isinstance(rings, int) or not 0 <= rings <= 30:
                raise InstanceError("network.rings", f"must be a whole number from 0 to 30, got {_short(rings)}")
            return hex_grid(rings, float(side), beams)
        if layout is None:
            raise InstanceError(
                "network.layout", "missing; give 'three_cell', 'hex_grid' (with 'rings') or 'base_stations_xy_m'"
            )
        raise InstanceError(
            "network.layout", f"unknown layout {_short(layout)}; use 'three_cell' or 'hex_grid', or give 'base_stations_xy_m'"
        )
    except NetworkError as exc:
        field_name, _, msg = str(exc).partition(": ")
        raise InstanceError(field_name.replace("network field ", "network.").strip("'").replace("'", ""), msg) from None


def _warn_extra(data: Mapping, known: set[str], where: str) -> None:
    extra = sorted(set(data) - known)
    if extra:
        warnings.warn(f"{where}: ignoring unknown field(s) {extra}", InstanceWarning, stacklevel=3)


def _require(data: Mapping, key: str) -> Any:
    if key not in data:
        raise InstanceError(key, f"missing required field; add \"{key}\" (see the instance format, SPEC §8)")
    return data[key]


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InstanceError(name, f"expected a number, got {_short(value)}")
    return float(value)


def _from_dict(data: Any) -> Instance:
    if not isinstance(data, Mapping):
        raise InstanceError("<file>", f"expected a JSON object at the top level, got {type(data).__name__}")
    fmt = data.get("format")
    if fmt is None:
        raise InstanceError("format", f"missing; an instance file starts with \"format\": \"{INSTANCE_FORMAT}\"")
    if fmt != INSTANCE_FORMAT:
        hint = " (this is a solution file; its instance is under 'instance')" if str(fmt).startswith("beamroute.solution") else ""
        raise InstanceError("format", f"expected {INSTANCE_FORMAT!r}, got {_short(fmt)}{hint}")
    known = {"format", "name", "network", "depot_xy_m", "robots", "speed_mps", "depot_window_s", "nodes",
             "conflicts", "allow_wait"}
    _warn_extra(data, known, "instance")
    network = network_from_dict(_require(data, "network"))
    nodes = _require(data, "nodes")
    if not isinstance(nodes, list):
        raise InstanceError("nodes", f"expected a list of node objects, got {_short(nodes)}")
    if len(nodes) > MAX_NODES:
        raise InstanceError("nodes", f"{len(nodes)} visit nodes is more than the {MAX_NODES} beamroute accepts")
    xy, service, windows = [], [], []
    for k, node in enumerate(nodes):
        if not isinstance(node, Mapping):
            raise InstanceError(f"nodes[{k}]", f"expected an object with xy_m, service_s, window_s; got {_short(node)}")
        _warn_extra(node, {"xy_m", "service_s", "window_s", "name"}, f"nodes[{k}]")
        xy.append(_finite_array(_require_node(node, k, "xy_m"), (2,), f"nodes[{k}].xy_m"))
        service.append(_number(_require_node(node, k, "service_s"), f"nodes[{k}].service_s"))
        windows.append(_finite_array(_require_node(node, k, "window_s"), (2,), f"nodes[{k}].window_s"))
    xy_arr = np.array(xy, dtype=float).reshape(-1, 2)
    robots = _require(data, "robots")
    if isinstance(robots, float) and robots.is_integer():
        robots = int(robots)
    speed = _require(data, "speed_mps")
    if isinstance(speed, bool) or not isinstance(speed, (int, float)):
        raise InstanceError("speed_mps", f"must be a positive finite speed in m/s, got {_short(speed)}")
    depot_window = _require(data, "depot_window_s")
    depot_xy = _require(data, "depot_xy_m")
    allow_wait = data.get("allow_wait", False)
    spec = data.get("conflicts", {"model": DEFAULTS.conflicts})
    spec = _check_spec(spec)
    if len(xy_arr) == 0:
        raise InstanceError("nodes", "an instance needs at least one visit node")
    pairs = _pairs_from_spec(spec, network, xy_arr) if "pairs" not in spec else spec["pairs"]
    return Instance(
        xy=xy_arr,
        service=np.array(service),
        windows=np.array(windows).reshape(-1, 2),
        depot_xy=depot_xy,
        depot_window=depot_window,
        robots=robots,
        speed=speed,
        network=network,
        conflict_spec=spec,
        conflicts=pairs,
        allow_wait=allow_wait,
        name=str(data.get("name", "")),
    )


def _require_node(node: Mapping, k: int, key: str) -> Any:
    if key not in node:
        raise InstanceError(f"nodes[{k}].{key}", f"missing required field; every node needs \"{key}\"")
    return node[key]


def _check_spec(spec: Any) -> dict:
    if not isinstance(spec, Mapping):
        raise InstanceError("conflicts", f"expected an object like {{\"model\": \"beam_pairs\"}}, got {_short(spec)}")
    if "pairs" in spec and "model" in spec:
        raise InstanceError("conflicts", "give either 'model' or 'pairs', not both")
    if "pairs" in spec:
        _warn_extra(spec, {"pairs"}, "conflicts")
        if not isinstance(spec["pairs"], list):
            raise InstanceError("conflicts.pairs", f"expected a list of [i, j] node pairs, got {_short(spec['pairs'])}")
        return {"pairs": spec["pairs"]}
    model = spec.get("model")
    if model is None:
        raise InstanceError("conflicts.model", f"missing; use one of {CONFLICT_MODELS + ('none',)} or give 'pairs'")
    if model not in CONFLICT_MODELS + ("none",):
        raise InstanceError("conflicts.model", f"unknown model {_short(model)}; use one of {CONFLICT_MODELS + ('none',)}")
    return dict(spec)


def generate(
    scenario: str = "A",
    nodes: int = 16,
    robots: int = DEFAULTS.robots,
    seed: int | np.random.SeedSequence | None = 0,
    *,
    network: Network | None = None,
    conflicts: str = DEFAULTS.conflicts,
    threshold_db: float | None = None,
    service_s: float = DEFAULTS.service_s,
    window_s: tuple[float, float] = DEFAULTS.window_s,
    depot_window_s: tuple[float, float] = DEFAULTS.depot_window_s,
    speed_mps: float = DEFAULTS.speed_mps,
    depot_xy: ArrayLike | None = None,
    allow_wait: bool = False,
) -> Instance:
    """A seeded random instance of scenario A or B (SPEC §3).

    Scenario A places visit nodes uniformly in the collision area, scenario B uniformly over
    all cells; the same seed gives the same instance. The network defaults to the paper's
    three cells; the depot to the network's junction.
    """
    if scenario not in ("A", "B"):
        raise InstanceError("scenario", f"unknown scenario {scenario!r}; use 'A' (collision area) or 'B' (all cells)")
    if isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or not 1 <= nodes <= MAX_NODES:
        raise InstanceError("nodes", f"number of nodes must be a whole number from 1 to {MAX_NODES}, got {nodes!r}")
    net = network if network is not None else three_cell(DEFAULTS.cell_side_m, DEFAULTS.beams)
    rng = np.random.default_rng(seed)
    xy = net.sample_collision_area(rng, int(nodes)) if scenario == "A" else net.sample_cells(rng, int(nodes))
    spec: dict[str, Any] = {"model": conflicts}
    if threshold_db is not None:
        spec["threshold_db"] = float(threshold_db)
    spec = _check_spec(spec)
    return Instance(
        xy=xy,
        service=np.full(int(nodes), float(service_s)),
        windows=np.tile(np.asarray(window_s, dtype=float), (int(nodes), 1)),
        depot_xy=net.junction if depot_xy is None else np.asarray(depot_xy, dtype=float),
        depot_window=np.asarray(depot_window_s, dtype=float),
        robots=robots,
        speed=speed_mps,
        network=net,
        conflict_spec=spec,
        conflicts=_pairs_from_spec(spec, net, xy),
        allow_wait=allow_wait,
        name=f"{scenario}-n{nodes}-k{robots}-s{seed if isinstance(seed, int) else 'seq'}",
    )
