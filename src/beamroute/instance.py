"""The problem instance: a frozen, validated description of one planning task (SPEC §3, §8).

Node numbering follows the paper: the depot is node 0 (start) and node n + 1 (end, the
same place), visit nodes are 1..n in file order. Arrays indexed by *all* nodes have length
n + 2; arrays indexed by visit nodes have length n (visit node i at index i − 1).

Defaults the paper does not give (SPEC §3) live in :data:`DEFAULTS`, and nowhere else.

**Conflict pairs are data, the conflict model is metadata.** An :class:`Instance` holds the
conflict pairs it is given (``conflicts``); ``conflict_spec`` names the model (and its
parameters) they came from, or is empty for pairs given without one. Nothing recomputes the
pairs behind the caller's back: :meth:`Instance.replace` keeps them, and
:func:`with_conflict_model` is the one way to compute them from a model (the CLI's
``--conflicts`` override). :func:`pairs_match_model` tells whether the model reproduces them
(the instance file then needs only the model; see ``docs/formats.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .battery import Battery, Charger, check_batteries, check_charger_places, check_chargers
from .checks import size, whole
from .fleet import FleetError, Robot, allowed_mask, check_fleet, robot_travel_matrix, start_vertex, travel_matrix
from .instance_conflicts import CONFLICT_PARAMS, check_conflict_spec, model_pairs
from .instance_fields import (
    LATE_WEIGHT_MAX,
    MAX_NODES,
    MAX_ROBOTS,
    InstanceError,
    InstanceWarning,
    _check_fleet,
    _check_pairs,
    _check_window_order,
    _first,
    _late_weights,
    _read_only,
    _travel,
    check_task_names,
    finite_array,
    short_repr,
)
from .network import Network, three_cell
from .shift_rules import PickupDelivery, Resource, check_penalties, check_pickup_delivery, check_resources
from .travel import GraphTravel, TravelModel

__all__ = [
    "Instance",
    "Robot",
    "Resource",
    "PickupDelivery",
    "InstanceError",
    "InstanceWarning",
    "DEFAULTS",
    "MAX_NODES",
    "MAX_ROBOTS",
    "LATE_WEIGHT_MAX",
    "generate",
    "check_conflict_spec",
    "model_pairs",
    "pairs_match_model",
    "with_conflict_model",
    "CONFLICT_PARAMS",
    "finite_array",
    "short_repr",
    "travel_matrix",
]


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
        robots: number of robots K (each must serve at least one node, paper p1, unless
            ``robots_may_idle``).
        speed: robot speed v, m/s (``T_ij = D_ij / v``).
        network: the mmWave network, or ``None`` for a plain routing instance (no rates).
        conflict_spec: metadata: ``{"model": name, ...params}``, the conflict model the pairs came
            from (``beam_pairs``, ``main_lobe``, ``sinr`` with ``threshold_db``, or ``none``), or
            ``{}`` for pairs given without a model. Never recomputes ``conflicts`` by itself.
        conflicts: ``[P, 2]`` int — the conflict pairs (1-based, i < j, sorted); ``h_ij = 1`` for
            these. They are the data every engine, the validator and the evaluation use.
        allow_wait: robots may wait before service (SPEC §4; the paper: no waiting).
        name: a label for reports.
        travel_model: how travel times arise (SPEC §8 ``travel``): ``None`` — ``euclidean``,
            ``T_ij = D_ij / v`` over the positions (today); a
            :class:`~beamroute.travel.MatrixTravel` (seconds given, optionally closed by
            shortest paths) or a :class:`~beamroute.travel.GraphTravel` (shortest paths over a
            lane graph at ``min(v, lane limit)``; node and depot positions must be their vertices').
        travel: ``[n + 2, n + 2]``, seconds — ``T_ij`` over all nodes (depot at 0 and n + 1), at
            ``speed`` from the depot (the travel of every robot of a homogeneous fleet).
            Asymmetric and (for a matrix with ``closure="none"``) non-metric travel is allowed:
            see :attr:`symmetric` and :meth:`shortest_travel`.
        fleet: ``None`` (K identical robots at ``speed`` from the depot, serving any node) or one
            :class:`Robot` per robot: its speed, start and allowed tasks (``docs/fleet.md``).
            Robot k of the fleet drives route k of a plan.
        late_weight: ``[n]`` cost per second late of soft windows, or ``None`` (all hard).
        task_names: one label per visit node (``""``: unnamed; a floor station or an order line),
            or ``None``: shown by plans, pages, orders and the service (``docs/formats.md``).
        robots_may_idle: lifts the paper's every-robot rule (p1): a robot may serve no node and
            stay at the depot (its route is empty), and K may exceed n (``docs/formats.md``).
        resources: shared resources (:class:`~beamroute.shift_rules.Resource`): at most
            ``capacity`` services of their member nodes overlap at any time (``()``: none).
        pickup_delivery: pairs (:class:`~beamroute.shift_rules.PickupDelivery`) one robot
            serves, the pickup first (``()``: none).
        penalty: ``[n]`` seconds of objective for dropping each visit node (optional tasks),
            ``inf`` for a mandatory one; ``None``: every node mandatory (the paper's p3).
        objective: the instance's own objective, ``{"kind": …, "weights": [a, b]}`` (checked by
            the instance file's reader): what ``beamroute solve`` minimises when no
            ``--objective`` is given (a floor's balancing default); ``None``: the paper's travel
            time. Metadata: :func:`beamroute.solvers.solve` takes its objective from its options.
        batteries: one :class:`~beamroute.battery.Battery` (or ``None``: no energy limit) per
            robot, or ``None``: no robot runs out (the paper).
        chargers: the :class:`~beamroute.battery.Charger`\\ s a route may stop at (``()``: none).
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
    travel_model: TravelModel | None = None
    fleet: tuple[Robot, ...] | None = None
    late_weight: np.ndarray | None = None
    task_names: tuple[str, ...] | None = None
    robots_may_idle: bool = False
    resources: tuple[Resource, ...] = ()
    pickup_delivery: tuple[PickupDelivery, ...] = ()
    penalty: np.ndarray | None = None
    objective: Mapping[str, Any] | None = None
    batteries: tuple[Battery | None, ...] | None = None
    chargers: tuple[Charger, ...] = ()
    travel: np.ndarray = field(init=False, repr=False)
    _derived: dict = field(init=False, repr=False, default_factory=dict)
    _robot_travel: tuple[np.ndarray, ...] = field(init=False, repr=False)
    _allowed: np.ndarray | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        xy = finite_array(self.xy, (None, 2), "nodes")
        n = len(xy)
        if n == 0:
            raise InstanceError("nodes", "an instance needs at least one visit node")
        size(n, "nodes", MAX_NODES, "visit nodes", error=InstanceError)
        service = finite_array(self.service, (n,), "nodes[].service_s")
        k = _first(service <= 0)
        if k is not None:
            raise InstanceError(
                f"nodes[{k}].service_s",
                f"service time must be positive seconds, got {service[k]:g}; give a value > 0",
            )
        windows = finite_array(self.windows, (n, 2), "nodes[].window_s")
        _check_window_order(windows, "nodes[{k}].window_s")
        depot_xy = finite_array(self.depot_xy, (2,), "depot_xy_m")
        dw = finite_array(self.depot_window, (2,), "depot_window_s")
        _check_window_order(dw.reshape(1, 2), "depot_window_s")
        if not isinstance(self.robots_may_idle, (bool, np.bool_)):
            raise InstanceError("robots_may_idle", f"must be true or false, got {short_repr(self.robots_may_idle)}")
        object.__setattr__(self, "robots_may_idle", bool(self.robots_may_idle))
        robots, speed = _check_fleet(self.robots, self.speed, n, self.robots_may_idle)
        if not isinstance(self.allow_wait, (bool, np.bool_)):
            raise InstanceError("allow_wait", f"must be true or false, got {short_repr(self.allow_wait)}")
        if self.network is not None and not isinstance(self.network, Network):
            raise InstanceError("network", f"expected a Network, got {type(self.network).__name__}")
        if self.network is not None:
            k = _first(~self.network.in_cells(xy))
            if k is not None:
                raise InstanceError(
                    f"nodes[{k}].xy_m",
                    f"point {xy[k].tolist()} lies outside every cell of the network; move it inside "
                    "a cell or enlarge the network",
                )
        pairs = _check_pairs(self.conflicts, n, "conflicts.pairs")

        travel = _travel(self.travel_model, xy, depot_xy, speed)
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
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "allow_wait", bool(self.allow_wait))
        object.__setattr__(self, "conflict_spec", check_conflict_spec(self.conflict_spec, self.network))
        try:
            fleet = check_fleet(self.fleet, robots, n)
        except FleetError as exc:
            raise InstanceError(exc.field, exc.reason) from None
        self._set_fleet(fleet)
        object.__setattr__(self, "late_weight", _late_weights(self.late_weight, n))
        object.__setattr__(self, "task_names", check_task_names(self.task_names, n))
        self._set_shift_rules(n)
        self._set_batteries(n)
        if self.objective is not None and not (
            isinstance(self.objective, Mapping) and isinstance(self.objective.get("kind"), str)
        ):
            raise InstanceError("objective", f'expected {{"kind": …}}, got {short_repr(self.objective)}')

    def _set_shift_rules(self, n: int) -> None:
        """Check and store the shift rules (resources, pickup–delivery pairs, drop penalties;
        :mod:`beamroute.shift_rules`): a pair is optional only as a whole."""
        object.__setattr__(self, "resources", check_resources(self.resources, n))
        pairs = check_pickup_delivery(self.pickup_delivery, n)
        object.__setattr__(self, "pickup_delivery", pairs)
        penalty = check_penalties(self.penalty, n)
        object.__setattr__(self, "penalty", penalty)
        if penalty is not None:
            for k, pd in enumerate(pairs):
                opt = [not math.isinf(penalty[v - 1]) for v in (pd.pickup, pd.delivery)]
                if opt[0] != opt[1]:
                    have, lack = (pd.pickup, pd.delivery) if opt[0] else (pd.delivery, pd.pickup)
                    raise InstanceError(
                        f"pickup_delivery[{k}]",
                        f"node {have} is optional (penalty_s) but its partner node {lack} is not; a pair "
                        "is served or dropped as a whole: give both nodes a penalty_s or neither",
                    )

    def _set_batteries(self, n: int) -> None:
        """Check and store the batteries and chargers (:mod:`beamroute.battery`)."""
        object.__setattr__(self, "batteries", check_batteries(self.batteries, self.robots))
        chargers = check_chargers(self.chargers, n)
        check_charger_places(chargers, getattr(self.travel_model, "model", "euclidean"), self.network)
        object.__setattr__(self, "chargers", chargers)

    def _set_fleet(self, fleet: tuple[Robot, ...] | None) -> None:
        """Store the checked ``fleet``, each robot's travel matrix (:meth:`robot_travel`) and the
        allowed mask (:attr:`allowed`)."""
        object.__setattr__(self, "fleet", fleet)
        mats: list[np.ndarray] = []
        cache: dict[tuple, np.ndarray] = {}
        allowed = None
        if fleet is not None:
            for k, rob in enumerate(fleet):
                speed = self.speed if rob.speed is None else rob.speed
                start = rob.start_xy
                key = (speed, start)
                if speed == self.speed and (start is None or np.array_equal(start, self.depot_xy)):
                    mats.append(self.travel)
                    continue
                if key not in cache:
                    cache[key] = _read_only(self._travel_for(speed, start, f"fleet[{k}]"))
                mats.append(cache[key])
            allowed = allowed_mask(fleet, self.n)
        object.__setattr__(self, "_robot_travel", tuple(mats))
        object.__setattr__(self, "_allowed", allowed)

    def _travel_for(self, speed: float, start_xy: ArrayLike | None, field_name: str) -> np.ndarray:
        """Robot travel at ``speed`` m/s from ``start_xy`` (``None``: the depot) under this
        instance's travel model (:func:`beamroute.fleet.robot_travel_matrix`)."""
        try:
            return robot_travel_matrix(
                self.travel_model,
                self.travel,
                self.speed,
                self.xy,
                self.depot_xy,
                speed,
                start_xy,
                field_name,
                lambda v: _travel(self.travel_model, self.xy, self.depot_xy, v),
            )
        except FleetError as exc:
            raise InstanceError(exc.field, exc.reason) from None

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
        """``[n + 2, 2]``, seconds — windows with the depot window at both depot copies; a soft
        window's close (``late_weight > 0``, ``docs/operations.md``) is ``inf`` here: service may
        start late, at a cost in the objective (:mod:`beamroute.objective`)."""
        win = np.vstack([self.depot_window, self.windows, self.depot_window])
        if self.late_weight is not None:
            win[1:-1, 1][self.late_weight > 0] = np.inf
        return win

    @property
    def is_homogeneous(self) -> bool:
        """Every robot drives :attr:`travel` and may serve every node: the robots are
        interchangeable (engines may permute routes and break symmetry)."""
        return self._allowed is None and all(m is self.travel for m in self._robot_travel)

    @property
    def allowed(self) -> np.ndarray | None:
        """``bool [K, n + 2]``: robot k may serve node i (both depot copies ``True``), or
        ``None`` when every robot may serve every node."""
        return self._allowed

    def robot_travel(self, k: int) -> np.ndarray:
        """``[n + 2, n + 2]`` seconds: robot k's travel times, row 0 from its start (the depot
        unless ``fleet[k].start_xy``), at its speed; column n + 1 is the depot it returns to.
        Robots without their own speed or start share :attr:`travel` (the same object)."""
        if not 0 <= k < self.robots:
            raise IndexError(f"robot {k} of an instance with {self.robots} robots")
        return self._robot_travel[k] if self._robot_travel else self.travel

    def robot_start(self, k: int) -> np.ndarray:
        """``[2]`` metres: where robot k is at ``e_0`` (the depot unless ``fleet[k].start_xy``)."""
        if self.fleet is not None and self.fleet[k].start_xy is not None:
            return np.asarray(self.fleet[k].start_xy, dtype=float)
        return self.depot_xy

    def robot_speed(self, k: int) -> float:
        """Robot k's speed, m/s (the instance's unless ``fleet[k].speed``)."""
        own = self.fleet[k].speed if self.fleet is not None else None
        return self.speed if own is None else own

    def robot_path(self, k: int, route: ArrayLike) -> list[int]:
        """Lane graph only: the vertices robot k drives for ``route`` (visit nodes, 1-based) — from
        its start vertex through every node's vertex back to the depot vertex, shortest paths at
        ``min(its speed, lane limit)``. A :class:`ValueError` for other travel models."""
        model = self.travel_model
        if not isinstance(model, GraphTravel):
            raise ValueError("robot_path: only a lane-graph instance has lane paths")
        start = self.robot_start(k)
        sv = model.depot_vertex if start is self.depot_xy else start_vertex(model, start)
        stops = [sv, *(int(model.node_vertex[int(v) - 1]) for v in np.asarray(route).reshape(-1)), model.depot_vertex]
        return model.graph.path_through(stops, float(self.robot_speed(k)))

    def may_serve(self, k: int, v: int) -> bool:
        """Robot k (0-based) may serve visit node v (1-based)."""
        return self._allowed is None or bool(self._allowed[k, v])

    @property
    def travel_kind(self) -> str:
        """The travel model's name: ``euclidean``, ``matrix`` or ``graph``."""
        return "euclidean" if self.travel_model is None else self.travel_model.model

    @property
    def symmetric(self) -> bool:
        """``T_ij == T_ji`` for every pair, to 1e-12 relative (reversing a route keeps its travel
        time; shortest paths over two-way lanes may differ in the last bits each way)."""
        if "symmetric" not in self._derived:
            T = self.travel
            self._derived["symmetric"] = bool(np.all(np.abs(T - T.T) <= 1e-12 * np.maximum(T, T.T)))
        return bool(self._derived["symmetric"])

    def shortest_travel(self) -> np.ndarray:
        """``[n + 2, n + 2]`` seconds — the least travel from i to j over any chain of legs
        (driving past other nodes without serving them): a lower bound on the travel between two
        consecutive services of any route, which bounds and cuts use (``≤ travel``).

        For euclidean and graph travel and a closed matrix, that is :attr:`travel` itself (it
        satisfies the triangle inequality); for a matrix with ``closure="none"`` its
        Floyd–Warshall closure (computed once).
        """
        model = self.travel_model
        if model is None or model.metric_by_construction:
            return self.travel
        if "shortest" not in self._derived:
            closed = model.shortest_times()  # the model caches the closure
            closed.setflags(write=False)
            self._derived["shortest"] = closed
        return np.asarray(self._derived["shortest"])

    @property
    def metric(self) -> bool:
        """The travel times satisfy the triangle inequality (:meth:`shortest_travel` is
        :attr:`travel`; up to float rounding for euclidean and graph travel)."""
        return self.shortest_travel() is self.travel or bool(np.array_equal(self.shortest_travel(), self.travel))

    @property
    def has_shift_rules(self) -> bool:
        """The instance has a resource, a pickup–delivery pair or an optional task."""
        return bool(self.resources or self.pickup_delivery or self.penalty is not None)

    @property
    def has_batteries(self) -> bool:
        """Some robot has a battery model (:attr:`batteries`): routes may need charging stops."""
        return self.batteries is not None

    @property
    def optional(self) -> np.ndarray:
        """``[n + 1]`` bool, read-only: visit node v may be dropped (index 0 unused); computed
        once (the engines, the validator and the bounds ask per node)."""
        if "optional" not in self._derived:
            out = np.zeros(self.n + 1, dtype=bool)
            if self.penalty is not None:
                out[1:] = ~np.isinf(self.penalty)
            self._derived["optional"] = _read_only(out)
        return np.asarray(self._derived["optional"])

    @property
    def horizon(self) -> float:
        """Latest return time ``l_0``, seconds."""
        return float(self.depot_window[1])

    def __repr__(self) -> str:
        net = "none" if self.network is None else f"{self.network.layout}/{self.network.n_bs} cells"
        label = f"{self.name!r}, " if self.name else ""
        return (
            f"Instance({label}n={self.n}, robots={self.robots}, network={net}, "
            f"conflicts={len(self.conflicts)} ({self.conflict_label}), allow_wait={self.allow_wait})"
        )

    @property
    def conflict_label(self) -> str:
        """The conflict model's name (``beam_pairs``, ``main_lobe``, ``sinr``, ``none``), or
        ``explicit`` for pairs given without a model."""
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
        if self.travel_model is not None:
            shape = ("symmetric" if self.symmetric else "asymmetric") + (", metric" if self.metric else ", not metric")
            lines.append(f"  travel: {self.travel_model.describe()} ({shape})")
        lines.append(f"  conflicts: {len(self.conflicts)} pairs h_ij = 1 ({self.conflict_label})")
        for res in self.resources[:6]:
            lines.append(f"  resource {res.name!r}: capacity {res.capacity}, nodes {list(res.nodes)}")
        if len(self.resources) > 6:
            lines.append(f"  … {len(self.resources) - 6} more resources")
        if self.pickup_delivery:
            shown = ", ".join(f"{pd.pickup}→{pd.delivery}" for pd in self.pickup_delivery[:8])
            more = ", …" if len(self.pickup_delivery) > 8 else ""
            lines.append(f"  pickup–delivery pairs: {len(self.pickup_delivery)} ({shown}{more})")
        if self.penalty is not None:
            lines.append(f"  optional tasks: {int(self.optional.sum())} (may be dropped at their penalty_s)")
        if self.fleet is not None:
            for k, rob in enumerate(self.fleet):
                speed = self.speed if rob.speed is None else rob.speed
                start = self.robot_start(k)
                tasks = "all nodes" if rob.tasks is None else f"nodes {list(rob.tasks)}"
                lines.append(
                    f"  robot {k + 1}{' ' + repr(rob.name) if rob.name else ''}: {speed:g} m/s from "
                    f"({start[0]:g}, {start[1]:g}) m, {tasks}"
                )
        return "\n".join(lines)

    def task_label(self, v: int) -> str:
        """The name of visit node ``v`` (1-based) for people: its task name, else its lane-graph
        vertex name, else ``""``."""
        if self.task_names is not None and self.task_names[v - 1]:
            return self.task_names[v - 1]
        if isinstance(self.travel_model, GraphTravel):
            return str(self.travel_model.graph.names[int(self.travel_model.node_vertex[v - 1])])
        return ""

    def replace(self, **changes: Any) -> Instance:
        """A validated copy with some fields changed.

        The conflict pairs are data: they are kept as they are, also when positions, the
        network or ``conflict_spec`` change (use :func:`with_conflict_model` to compute them
        from a model).
        """
        kwargs = {
            name: getattr(self, name)
            for name in (
                "xy",
                "service",
                "windows",
                "depot_xy",
                "depot_window",
                "robots",
                "speed",
                "network",
                "conflict_spec",
                "conflicts",
                "allow_wait",
                "name",
                "travel_model",
                "fleet",
                "late_weight",
                "task_names",
                "robots_may_idle",
                "resources",
                "pickup_delivery",
                "penalty",
                "objective",
                "batteries",
                "chargers",
            )
        }
        unknown = set(changes) - set(kwargs)
        if unknown:
            raise TypeError(f"Instance.replace: unknown field(s) {sorted(unknown)}")
        kwargs.update(changes)
        return Instance(**kwargs)


def pairs_match_model(instance: Instance) -> bool:
    """``True`` when the instance has a conflict model and it gives exactly its conflict pairs."""
    if "model" not in instance.conflict_spec:
        return False
    pairs = model_pairs(instance.conflict_spec, instance.network, instance.xy)
    return bool(np.array_equal(pairs.reshape(-1, 2), instance.conflicts))


def with_conflict_model(instance: Instance, model: str, **params: Any) -> Instance:
    """``instance`` with its conflict pairs computed by ``model`` (``beam_pairs``,
    ``main_lobe``, ``sinr`` with ``threshold_db=``, or ``none``) and that model as its
    ``conflict_spec``.

    Raises:
        InstanceError: an unknown model or parameter, or a model that needs a network the
            instance does not have.
    """
    spec = check_conflict_spec({"model": model, **params}, instance.network)
    return instance.replace(conflict_spec=spec, conflicts=model_pairs(spec, instance.network, instance.xy))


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
    channel: str | None = None,
    robots_may_idle: bool = False,
) -> Instance:
    """A seeded random instance of scenario A or B (SPEC §3).

    Scenario A places visit nodes uniformly in the collision area, scenario B uniformly over
    all cells; the same seed gives the same instance. The network defaults to the paper's
    three cells; the depot to the network's junction. ``channel`` (``sinr`` conflicts only): the
    propagation model of the mean path gain, a spec of
    :func:`~beamroute.channel_models.parse_channel` (default the paper's). ``robots_may_idle``:
    lift the every-robot rule p1 (:class:`Instance`; then ``robots`` may exceed ``nodes``).
    """
    if scenario not in ("A", "B"):
        raise InstanceError("scenario", f"unknown scenario {scenario!r}; use 'A' (collision area) or 'B' (all cells)")
    nodes = whole(nodes, "nodes", lo=1, hi=MAX_NODES, error=InstanceError)
    net = network if network is not None else three_cell(DEFAULTS.cell_side_m, DEFAULTS.beams)
    rng = np.random.default_rng(seed)
    xy = net.sample_collision_area(rng, int(nodes)) if scenario == "A" else net.sample_cells(rng, int(nodes))
    spec: dict[str, Any] = {"model": conflicts}
    if threshold_db is not None:
        spec["threshold_db"] = threshold_db
    if channel is not None:
        spec["channel"] = channel
    spec = check_conflict_spec(spec, net)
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
        conflicts=model_pairs(spec, net, xy),
        allow_wait=allow_wait,
        name=f"{scenario}-n{nodes}-k{robots}-s{seed if isinstance(seed, int) else 'seq'}",
        robots_may_idle=robots_may_idle,
    )
