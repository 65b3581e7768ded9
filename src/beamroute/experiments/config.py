"""A Monte-Carlo sweep described as data; every seed derived from one master seed.

A :class:`SweepConfig` names what the paper's study varies (scenarios, numbers of visit
nodes, runs) and everything that changes a result (solver, time limit, robots, conflict
model, channel parameters). It expands into :class:`Task` s, one per (scenario, n, run).

Seeds are *derived*, never stored: the instance of (scenario, n, run) is generated from
``SeedSequence(master, spawn_key=(scenario_index, n, run))``; its channel draw from the same
spawn key extended by ``CHANNEL_STREAM`` and the CUA tie-break from the key extended by
``TIE_BREAK_STREAM``. The scenario index is the position of the scenario in
:data:`SCENARIOS` (A = 0, B = 1), not in the user's list, so ``--scenarios B`` alone gives
the same B instances as ``--scenarios A B``.

A task is identified by :meth:`Task.key`, a hash over its inputs: scenario, n, run, master
seed, solver, and every parameter that changes its result. Progress display, worker count
and executor are not part of it.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..channel_models import ChannelModel, ChannelModelError, parse_channel
from ..conflicts import CONFLICT_MODELS
from ..evaluate import evaluation_memory
from ..instance import DEFAULTS, MAX_NODES
from ..network import Network, NetworkError, hex_grid, three_cell
from ..solvers import SolveError, SolveOptions, resolve_engine
from ..solvers.options import EngineParams

__all__ = [
    "SCENARIOS",
    "CONFLICT_MODELS",
    "SweepConfig",
    "Task",
    "instance_seed",
    "channel_seed",
    "tie_break_seed",
    "CHANNEL_STREAM",
    "TIE_BREAK_STREAM",
    "REALISATION_STREAM",
    "realisation_seed",
    "LAYOUTS",
    "NETWORK_DEFAULTS",
    "TASK_FORMAT",
    "MAX_SEEDED_ROBOTS",
    "MAX_NF_DB",
    "sweep_memory",
]

#: scenario name → index in the spawn key (fixed, independent of the user's selection).
SCENARIOS = ("A", "B")
#: last spawn-key element of the channel draw and of the tie-break rule.
CHANNEL_STREAM = 1
TIE_BREAK_STREAM = 2
#: last spawn-key element of the independent realisations of the expected rates
REALISATION_STREAM = 3
#: ``layout``: the networks a sweep can build (:func:`~beamroute.network.three_cell`,
#: :func:`~beamroute.network.hex_grid`)
LAYOUTS = ("three_cell", "hex_grid")
#: the network fields of a sweep and their defaults (a default is left out of a task's key, so
#: the keys of the paper's network are those of earlier versions)
NETWORK_DEFAULTS: dict[str, Any] = {
    "beams": DEFAULTS.beams,
    "cell_side_m": DEFAULTS.cell_side_m,
    "layout": "three_cell",
    "rings": 1,
}
#: version of the task record; bump it when the worker computes something different.
TASK_FORMAT = "beamroute.task/3"
#: receiver noise figures beyond ±this many dB are refused (the noise power would overflow)
MAX_NF_DB = 100.0
#: ``tie_break="seeded"`` enumerates the 2^K reversal variants of a plan: at most this many robots
MAX_SEEDED_ROBOTS = 12
#: resident memory of one worker process before its first task (Python, numpy, numba, the
#: engines), bytes (measured ≈ 400 MB)
WORKER_BASE_BYTES = 400 * 2**20
#: memory the runner keeps per task (the task, its record, its CSV row), bytes
TASK_BYTES = 16 * 2**10
#: bytes per entry of the ``(n + 2)²`` dense matrices of one solve (the instance's travel times
#: and conflicts and the engine's own copies: eight float64 matrices)
DENSE_BYTES = 64


def _key(scenario: str, n: int, run: int) -> tuple[int, int, int]:
    return (SCENARIOS.index(scenario), int(n), int(run))


def instance_seed(master: int, scenario: str, n: int, run: int) -> np.random.SeedSequence:
    """The seed of the instance of (scenario, n, run)."""
    return np.random.SeedSequence(int(master), spawn_key=_key(scenario, n, run))


def channel_seed(master: int, scenario: str, n: int, run: int) -> np.random.SeedSequence:
    """The seed of the channel draw shared by both schemes (common random numbers)."""
    return np.random.SeedSequence(int(master), spawn_key=(*_key(scenario, n, run), CHANNEL_STREAM))


def tie_break_seed(master: int, scenario: str, n: int, run: int) -> np.random.SeedSequence:
    """The seed of the rule that picks one of the equally short MP-CUA plans."""
    return np.random.SeedSequence(int(master), spawn_key=(*_key(scenario, n, run), TIE_BREAK_STREAM))


def realisation_seed(master: int, scenario: str, n: int, run: int) -> int:
    """The seed of the independent channel realisations of a task's expected rates
    (:func:`~beamroute.evaluate.expected_rate`): its own stream, so no realisation is the
    single draw of :func:`channel_seed` nor anything a plan was chosen on."""
    seq = np.random.SeedSequence(int(master), spawn_key=(*_key(scenario, n, run), REALISATION_STREAM))
    return int(seq.generate_state(1, dtype=np.uint32)[0])


@dataclass(frozen=True)
class SweepConfig:
    """The study: what varies and what is held fixed.

    Attributes:
        runs: Monte-Carlo runs per (scenario, n) (paper: 100).
        sizes: numbers of visit nodes n (paper: 12, 14, 16, 18).
        scenarios: ``"A"`` (collision area) and/or ``"B"`` (all cells).
        robots: K (paper: 3).
        master_seed: the one seed every instance, channel and tie-break seed derives from.
        solver: engine name; ``"auto"`` is resolved to a concrete engine *before* hashing
            (see :meth:`resolved`), so a task's key names the engine that solved it.
        options: the engines' common options (:class:`~beamroute.solvers.SolveOptions`): time
            limit per solve, seed, objective, max route duration. One thread (a sweep is
            deterministic); no starting routes or progress callback. :attr:`time_limit` and
            :attr:`solver_seed` read it.
        params: the engine's own knobs (its :class:`~beamroute.solvers.options.EngineParams`
            subclass, e.g. ``LNSParams(iterations=2000)``), or ``None`` for its defaults.
        conflicts: conflict model of the instances (SPEC §2).
        draws: fading draws per link (``ChannelParams.draws``).
        noise_figure_db: receiver noise figure of the headline rates (paper: none, 0 dB).
        noise_figures_db: extra noise figures at which the *same* plans and draws are also
            evaluated (sensitivity of the absolute rate level).
        tie_break: ``"seeded"`` — among the 2^K reversal variants of the MP-CUA plan (all of
            identical travel time) pick one uniformly with the task's tie-break seed; for MP-CA keep
            that plan when it is collision-free and as short, else pick likewise among the
            collision-free reversal variants of the MP-CA plan; ``"solver"`` — keep
            the orientations the engine returned.
        service_s: service time ``w_i`` of every visit node, seconds (SPEC §3 default 5; the
            paper gives none) — longer service means more overlapping service intervals.
        channel: the propagation model of the rates, a spec of
            :func:`~beamroute.channel_models.parse_channel` (``paper``, ``inf-sl``, …; default
            ``paper``, which leaves every task key as before).
        beams: beams per base station M (paper: 12).
        cell_side_m: side of the hexagonal cells, metres (paper: 50).
        layout: ``three_cell`` (the paper's) or ``hex_grid`` (``rings`` rings of cells around a
            central one).
        rings: rings of ``hex_grid`` (ignored by ``three_cell``).
        realisations: independent channel realisations of the expected rates of each task's
            plans (0: none, only the single draw's rates). With R > 0 every plan of the task is
            also scored by :func:`~beamroute.evaluate.expected_rate` over R realisations of its
            own seed stream (:func:`realisation_seed`), with a 95 % interval, together with the
            ceiling (every node served alone) and the coordinated network.
        rate_aware: λ values of rate_aware plans (``travel + λ·Mbit lost``), in units of
            ``λ₀ = travel(CUA) / Mbit lost(CUA)``, solved by the heuristic warm-started from the
            MP-CUA plan (``realisations`` > 0 only): candidates of the best plan within 5 % travel.
        rate_aware_iterations: the heuristic's iterations per rate_aware plan.
    """

    runs: int = 100
    sizes: tuple[int, ...] = (12, 14, 16, 18)
    scenarios: tuple[str, ...] = ("A", "B")
    robots: int = 3
    master_seed: int = 2024
    solver: str = "auto"
    options: SolveOptions = field(default_factory=SolveOptions)
    params: EngineParams | None = None
    conflicts: str = "beam_pairs"
    draws: int = 64
    noise_figure_db: float = 0.0
    noise_figures_db: tuple[float, ...] = (5.0, 7.0, 10.0)
    tie_break: str = "seeded"
    service_s: float = 5.0
    channel: str = "paper"
    beams: int = DEFAULTS.beams
    cell_side_m: float = DEFAULTS.cell_side_m
    layout: str = "three_cell"
    rings: int = 1
    realisations: int = 0
    rate_aware: tuple[float, ...] = ()
    rate_aware_iterations: int = 300

    @property
    def time_limit(self) -> float | None:
        """Seconds per solve (``options.time_limit``; ``None``: none)."""
        return self.options.time_limit

    @property
    def solver_seed(self) -> int:
        """The engines' random seed (``options.seed``)."""
        return self.options.seed

    def network(self) -> Network:
        """The network every instance of the sweep lies in."""
        if self.layout == "hex_grid":
            return hex_grid(self.rings, self.cell_side_m, self.beams)
        return three_cell(self.cell_side_m, self.beams)

    @property
    def channel_model(self) -> ChannelModel | None:
        """The model of :attr:`channel` (``None`` for the paper's: ``ChannelParams``' own fields)."""
        return None if self.channel.strip().lower() == "paper" else parse_channel(self.channel)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sizes", tuple(int(s) for s in self.sizes))
        object.__setattr__(self, "scenarios", tuple(str(s) for s in self.scenarios))
        object.__setattr__(self, "noise_figures_db", tuple(float(x) for x in self.noise_figures_db))
        object.__setattr__(self, "rate_aware", tuple(float(x) for x in self.rate_aware))
        if self.runs < 1:
            raise ValueError(f"sweep: runs must be >= 1, got {self.runs}")
        if not self.sizes or any(not 1 <= s <= MAX_NODES for s in self.sizes):
            raise ValueError(
                f"sweep: sizes must be numbers of visit nodes from 1 to {MAX_NODES}, got {list(self.sizes)}"
            )
        if any(s < self.robots for s in self.sizes):
            raise ValueError(f"sweep: every size must be >= robots ({self.robots}): each robot serves one node (p1)")
        bad = [s for s in self.scenarios if s not in SCENARIOS]
        if bad or not self.scenarios:
            raise ValueError(f"sweep: unknown scenario(s) {bad}; use A and/or B")
        if self.conflicts not in CONFLICT_MODELS:
            raise ValueError(f"sweep: unknown conflict model {self.conflicts!r}; use one of {CONFLICT_MODELS}")
        if self.tie_break not in ("seeded", "solver"):
            raise ValueError(f"sweep: tie_break must be 'seeded' or 'solver', got {self.tie_break!r}")
        self._check_solver()
        if not 0 < self.service_s < math.inf:
            raise ValueError(f"sweep: service_s must be positive finite seconds, got {self.service_s}")
        if self.draws < 1:
            raise ValueError(f"sweep: draws must be >= 1, got {self.draws}")
        if not isinstance(self.channel, str):
            raise ValueError(f"sweep: channel must be a channel spec like 'inf-sl', got {self.channel!r}")
        try:
            parse_channel(self.channel)
        except ChannelModelError as exc:
            raise ValueError(f"sweep: {exc}") from None
        self._check_study()
        nfs = (self.noise_figure_db, *self.noise_figures_db)
        if not all(math.isfinite(x) and abs(x) <= MAX_NF_DB for x in nfs):
            raise ValueError(f"sweep: noise figures must be finite dB within ±{MAX_NF_DB:g}, got {list(nfs)}")
        if self.tie_break == "seeded" and self.robots > MAX_SEEDED_ROBOTS:
            raise ValueError(
                f"sweep: tie_break 'seeded' enumerates 2^{self.robots} reversal variants of every plan; "
                f"use at most {MAX_SEEDED_ROBOTS} robots or tie_break 'solver'"
            )

    def _check_solver(self) -> None:
        """``options`` and ``params``: what a deterministic, resumable sweep can take."""
        if not isinstance(self.options, SolveOptions):
            raise ValueError(f"sweep: options must be a SolveOptions, got {self.options!r}")
        if self.options.threads != 1 or self.options.initial is not None or self.options.progress is not None:
            raise ValueError(
                "sweep: options must run one thread, with no initial routes and no progress callback "
                "(every task is deterministic and runs in its own process)"
            )
        if self.time_limit is not None and not math.isfinite(self.time_limit):
            raise ValueError(f"sweep: time_limit must be positive finite seconds (or none), got {self.time_limit}")
        if self.params is not None and not isinstance(self.params, EngineParams):
            raise ValueError(
                f"sweep: params must be an engine's params dataclass (e.g. LNSParams), got {self.params!r}"
            )

    def _check_study(self) -> None:
        """The network and realisation fields (a one-line ``ValueError`` naming the field)."""
        if self.layout not in LAYOUTS:
            raise ValueError(f"sweep: layout must be one of {', '.join(LAYOUTS)}, got {self.layout!r}")
        if isinstance(self.realisations, bool) or not isinstance(self.realisations, int) or self.realisations < 0:
            raise ValueError(f"sweep: realisations must be a whole number >= 0, got {self.realisations!r}")
        if self.realisations == 1:
            raise ValueError("sweep: realisations must be 0 (none) or at least 2 (an interval needs two)")
        if not all(math.isfinite(x) and x > 0 for x in self.rate_aware):
            raise ValueError(f"sweep: rate_aware must be positive λ/λ₀ values, got {list(self.rate_aware)}")
        if self.rate_aware_iterations < 1:
            raise ValueError(f"sweep: rate_aware_iterations must be >= 1, got {self.rate_aware_iterations}")
        try:
            self.network()
        except (NetworkError, TypeError) as exc:
            raise ValueError(f"sweep: {exc}") from None

    # ------------------------------------------------------------ derived
    def resolved(self) -> SweepConfig:
        """The same sweep with ``solver="auto"`` replaced by the engine it picks here."""
        if self.solver != "auto":
            return self
        return replace(self, solver=resolve_engine("auto"))

    def result_params(self) -> dict[str, Any]:
        """Every parameter that changes a task's result (hashed into its key)."""
        return {
            "format": TASK_FORMAT,
            "robots": self.robots,
            "master_seed": self.master_seed,
            "solver": self.solver,
            "time_limit": self.time_limit,
            "solver_seed": self.solver_seed,
            "conflicts": self.conflicts,
            "draws": self.draws,
            "noise_figure_db": self.noise_figure_db,
            "noise_figures_db": list(self.noise_figures_db),
            "tie_break": self.tie_break,
            "service_s": self.service_s,
            **({} if self.channel.strip().lower() == "paper" else {"channel": self.channel}),
            **{k: getattr(self, k) for k, v in NETWORK_DEFAULTS.items() if getattr(self, k) != v},
            **({"realisations": self.realisations} if self.realisations else {}),
            **self._solver_extras(),
            **(
                {"rate_aware": list(self.rate_aware), "rate_aware_iterations": self.rate_aware_iterations}
                if self.rate_aware and self.realisations
                else {}
            ),
        }

    def _solver_extras(self) -> dict[str, Any]:
        """The options and params beyond time limit and seed that change a result (none by default)."""
        out: dict[str, Any] = {}
        o = self.options
        if o.objective != SolveOptions().objective:
            out["objective"] = {
                "kind": o.objective.kind,
                **{
                    k: v
                    for k, v in asdict(o.objective).items()
                    if k != "kind" and isinstance(v, (int, float, str, tuple, type(None)))
                },
            }
        if o.max_route_duration is not None:
            out["max_route_duration"] = o.max_route_duration
        if not o.check:
            out["check"] = False
        if self.params is not None:
            out["params"] = {"engine": self.params.engine, **asdict(self.params)}
        return out

    def tasks(self) -> list[Task]:
        """One task per (scenario, n, run), in a fixed order (scenario, n, run)."""
        return [Task(s, n, r, self) for s in self.scenarios for n in self.sizes for r in range(self.runs)]

    def to_dict(self) -> dict[str, Any]:
        """The sweep as JSON-able data (the runs log and the report): its fields, with ``options``
        and ``params`` as their hashed values."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("options", "params")}
        d["time_limit"] = self.time_limit
        d["solver_seed"] = self.solver_seed
        d.update(self._solver_extras())
        d["sizes"] = list(self.sizes)
        d["scenarios"] = list(self.scenarios)
        d["noise_figures_db"] = list(self.noise_figures_db)
        d["rate_aware"] = list(self.rate_aware)
        return d

    @classmethod
    def with_solver(cls, *, time_limit: float | None = None, seed: int = 0, **fields: Any) -> SweepConfig:
        """A sweep whose ``options`` have this time limit and seed (one thread); ``fields``: the others.

        Raises:
            ValueError: a bad time limit or seed (a :class:`~beamroute.solvers.SolveError`), or field.
        """
        try:
            options = SolveOptions(time_limit=time_limit, seed=seed)
        except SolveError as exc:
            raise ValueError(f"sweep: {str(exc).removeprefix('solve: ')}") from None
        return cls(options=options, **fields)


@dataclass(frozen=True)
class Task:
    """One cell of the sweep: the instance of (scenario, n, run), solved by both schemes."""

    scenario: str
    n: int
    run: int
    config: SweepConfig = field(repr=False)

    def inputs(self) -> dict[str, Any]:
        """What the task's result depends on (the hashed inputs)."""
        return {"scenario": self.scenario, "n": self.n, "run": self.run, **self.config.result_params()}

    def key(self) -> str:
        """A stable hash of :meth:`inputs` (the task file name)."""
        text = json.dumps(self.inputs(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    @property
    def label(self) -> str:
        return f"{self.scenario}/n={self.n}/run={self.run}"

    def spawn_key(self) -> tuple[int, int, int]:
        return _key(self.scenario, self.n, self.run)


def iter_grid(config: SweepConfig) -> Iterator[tuple[str, int]]:
    """The (scenario, n) cells of the sweep, in order."""
    for s in config.scenarios:
        for n in config.sizes:
            yield s, n


def sweep_memory(config: SweepConfig, workers: int, n_bs: int | None = None) -> int:
    """Bytes a sweep needs at its peak, estimated from array shapes, to refuse one that cannot fit
    before it starts: ``workers`` processes each at the largest task (:data:`WORKER_BASE_BYTES`,
    :data:`DENSE_BYTES` × (n + 2)², and :func:`~beamroute.evaluate.evaluation_memory` with the
    sweep's ``draws``), plus :data:`TASK_BYTES` per task kept by the runner. ``n_bs``: base
    stations of the layout (default: the sweep's network's). An engine's model beyond its dense
    matrices is not counted."""
    n = max(config.sizes)
    n_bs = config.network().n_bs if n_bs is None else n_bs
    per_task = DENSE_BYTES * (n + 2) ** 2 + evaluation_memory(n, n_bs, config.robots, config.draws)
    n_tasks = config.runs * len(config.sizes) * len(config.scenarios)
    return max(1, min(int(workers), n_tasks)) * (WORKER_BASE_BYTES + per_task) + TASK_BYTES * n_tasks
