"""The shift simulator's parameters (``docs/operations.md``, "Simulating a shift"): an
:class:`Arrival`, the :class:`SimParams` of a shift and the re-plan budgets
(:data:`REPLAN_ITERATIONS`, :data:`REPLAN_TIME_S`, :data:`SAFETY_CAP_S`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..channel_models import parse_channel
from ..solvers import registry
from ..solvers.options import EngineParams, SolveOptions
from ..solvers.registry import params_for

__all__ = ["Arrival", "SimParams", "LEG_ENERGY", "REPLAN_ITERATIONS", "REPLAN_TIME_S", "SAFETY_CAP_S"]


@dataclass(frozen=True)
class Arrival:
    """A task arriving at ``at`` seconds at ``xy`` (or lane-graph ``vertex``, or ``at_node`` j:
    where node j of the instance is, 0 the depot — on a travel matrix the only way), with its
    service seconds and window (``None``: ``[at, at + SimParams.task_window_s]``)."""

    at: float
    xy: tuple[float, float] | None = None
    vertex: int | None = None
    service: float = 5.0
    window: tuple[float, float] | None = None
    at_node: int | None = None


#: iterations per re-plan of an engine with an iteration knob (the heuristic) by default: the
#: docs' 10-task shifts re-plan in ≈ 0.2 s, the same on every run.
REPLAN_ITERATIONS = 300
#: seconds per re-plan of an engine without an iteration cap (``SimParams.options.time_limit=None``).
REPLAN_TIME_S = 0.3
#: seconds per re-plan of the heuristic with an iteration cap: only a safety cap. 300 iterations
#: take ≈ 0.2 s on the docs' 10-task shifts; the cap leaves a margin of ~50× for a loaded machine
#: or parallel workers, so the same seed gives the same shift.
SAFETY_CAP_S = 10.0


#: what a realised leg's energy is (:attr:`SimParams.leg_energy`)
LEG_ENERGY = ("driven", "planned")


@dataclass(frozen=True)
class SimParams:
    """The shift, and the planner of every (re-)plan as the solve API takes it.

    Attributes:
        shift_s: the shift's length, seconds (``None``: the instance's depot window close).
        arrival_rate_per_h: Poisson arrivals of new tasks per hour (uniform over the cells,
            the lane graph's vertices, or on a travel matrix the instance's visit nodes, each
            arrival ``at_node``), unless ``arrivals`` are given.
        arrivals: given arrivals (e.g. from a CSV).
        task_service_s, task_window_s: a random arrival's service and window length, seconds.
        travel_cv, service_cv: coefficient of variation of the gamma factor on each leg / service.
        failures_per_h: each robot's failure rate per hour; repair_s: mean repair time, seconds.
        scheme, solver: the planner's scheme and engine (a registry name or ``auto``).
        options: the :class:`~beamroute.solvers.SolveOptions` of every plan: ``objective``
            (what each (re-)plan minimises: ``travel_time``, the paper's, happily leaves robots
            idle; ``makespan`` spreads the work; ``weighted``; ``rate_aware``), ``time_limit``
            per re-plan (``None``: :meth:`replan_time`'s rule), ``threads``. Its ``seed`` is
            replaced by each run's seed.
        params: the engine's knobs (its params dataclass or a mapping; ``None``: the re-plan
            defaults, :data:`REPLAN_ITERATIONS` iterations for an engine with an iteration
            knob, else the engine's defaults). The shift is the same on every run, whatever
            the machine's load or the number of workers, only while the time limit never
            binds: the heuristic's cooling follows the larger of its iteration and its time
            fraction.
        late_weight: soft windows: every task, the instance's and every arrival, costs this
            much per second its service starts after its window closes (``0``: hard windows,
            the instance's own ``late_weight`` if it has one).
        arrival_area: ``cells`` (uniform over all cells, scenario B) or ``collision`` (the
            collision area, scenario A) for random arrivals on a network.
        channel: the propagation model of the realised rates, a spec of
            :func:`~beamroute.channel_models.parse_channel` (default ``paper``).
        realisations: the rates are expected rates over this many independent channel
            realisations (seeded by the run's seed, the same for every scheme), each visit
            node with its own channel (:func:`~beamroute.operations.served.expected_served`);
            ``0``: one draw of the served nodes, as 0.8 did.
        leg_energy: with batteries, what a realised leg costs: ``driven`` — its seconds driven
            (× speed × ``wh_per_m``, as a plan counts them), so a leg slower than planned costs
            more (motors running longer, as in congestion); ``planned`` — its planned seconds
            however long it took (a slow leg is no longer one). :data:`LEG_ENERGY`.
    """

    shift_s: float | None = None
    arrival_rate_per_h: float = 0.0
    arrivals: tuple[Arrival, ...] | None = None
    task_service_s: float = 5.0
    task_window_s: float = 1800.0
    travel_cv: float = 0.1
    service_cv: float = 0.1
    failures_per_h: float = 0.0
    repair_s: float = 300.0
    scheme: str = "ca"
    solver: str = "heuristic"
    options: SolveOptions = field(default_factory=SolveOptions)
    params: EngineParams | Mapping[str, Any] | None = None
    arrival_area: str = "cells"
    late_weight: float = 0.0
    channel: str = "paper"
    realisations: int = 30
    leg_energy: str = "driven"

    def __post_init__(self) -> None:
        if self.leg_energy not in LEG_ENERGY:
            raise ValueError(f"leg_energy must be one of {', '.join(LEG_ENERGY)}, got {self.leg_energy!r}")
        r = self.realisations
        if isinstance(r, bool) or not isinstance(r, int) or r < 0:
            raise ValueError(f"realisations must be a whole number >= 0, got {r!r}")
        if not isinstance(self.channel, str):
            raise ValueError(f"channel must be a channel spec like 'inf-sl', got {self.channel!r}")
        parse_channel(self.channel)  # a ChannelModelError (a ValueError) naming the parameter
        lw = self.late_weight
        if isinstance(lw, bool) or not isinstance(lw, (int, float)) or not (math.isfinite(lw) and lw >= 0):
            raise ValueError(f"late_weight must be a finite cost >= 0 per second late, got {lw!r}")
        if not isinstance(self.options, SolveOptions):
            raise ValueError(f"options must be a SolveOptions, got {type(self.options).__name__}")
        if self.params is not None:  # a SolveError for a bad knob, up front (a params object: its type)
            params_for(registry.resolve_engine(self.solver), self.params)

    def engine_params(self) -> EngineParams | Mapping[str, Any] | None:
        """The knobs every (re-)plan passes to ``solve(params=…)``: ``params``, or ``None``'s
        re-plan defaults (see the class)."""
        if self.params is not None:
            return self.params
        solver = registry.resolve_engine(self.solver)
        return {"iterations": REPLAN_ITERATIONS} if registry.offers(solver, lambda c: c.iteration_limit) else None

    @property
    def iterations(self) -> int | None:
        """The engine's iteration cap per re-plan (``None``: none, only the time limit)."""
        knobs = self.engine_params()
        value = knobs.get("iterations") if isinstance(knobs, Mapping) else getattr(knobs, "iterations", None)
        return None if value is None else int(value)

    def replan_time(self) -> float:
        """Seconds per re-plan: ``options.time_limit``, else :data:`SAFETY_CAP_S` for an engine
        with an iteration cap (so the cap, not the clock, ends every search) and
        :data:`REPLAN_TIME_S` otherwise."""
        if self.options.time_limit is not None:
            return float(self.options.time_limit)
        return SAFETY_CAP_S if self.iterations else REPLAN_TIME_S
