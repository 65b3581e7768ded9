"""The engines, and what each one can do.

Each :class:`Engine` declares its :class:`Capabilities` and its params class; its code is
loaded on first use from ``entry`` (``"module:function"``) — lazy loading of the heavy
solver libraries (OR-Tools, HiGHS, numba), so ``import beamroute`` and the CLI's ``--help``
stay fast. Every entry has the signature ``(instance, scheme, options, params) -> Result``.
:func:`check_request` turns a request an engine cannot serve into a :class:`SolveError`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..instance import Instance
from ..objective import OBJECTIVES, RATE_AWARE_MAX_NODES, Objective
from .cpsat.params import CPSATParams
from .footprint import Need, milp_need
from .lns.params import LNSParams
from .options import EngineParams, SolveError, SolveOptions
from .params import BruteParams, MILPParams
from .shift import SHIFT_RULE_WORDS, rules_of

if TYPE_CHECKING:
    from .result import LowerBound, Result

__all__ = [
    "Capabilities",
    "Engine",
    "ENGINES",
    "SCHEMES",
    "AUTO_ORDER",
    "engine",
    "check_request",
    "params_for",
    "available_engines",
    "resolve_engine",
    "engines_with",
    "on_a_fleet",
    "routing_relaxation",
    "HEURISTIC",
    "offers",
]

SCHEMES: tuple[str, ...] = ("ca", "cua")
#: the most threads (CP-SAT workers, HiGHS threads, the heuristic's CP-SAT bound) an engine is
#: given; beyond it a request is refused (a typo such as ``--threads 10000`` would otherwise
#: start that many workers).
MAX_THREADS = 64
_ALL = frozenset(OBJECTIVES)


@dataclass(frozen=True)
class Capabilities:
    """What an engine can be asked for.

    Attributes:
        schemes: ``ca`` (MP-CA) and / or ``cua`` (MP-CUA).
        objectives: the objective kinds it optimises.
        waiting: the schemes it solves with ``allow_wait`` (SPEC §4).
        max_route_duration: honours a cap on each route's duration.
        initial: takes starting routes (``SolveOptions.initial``).
        anytime: returns its best plan so far at a time limit or Ctrl-C.
        proves_optimality: can prove a plan optimal (an exact engine).
        max_nodes: the most visit nodes it accepts (``None``: no limit).
        max_threads: the most threads it accepts (``None``: as many as asked); more is a
            :class:`SolveError` naming the limit, not a request to start thousands of workers.
        waiting_objectives: the objectives it solves with ``allow_wait`` (brute's earliest-start
            timing is not optimal for ``rate_aware`` when a wait could shift an overlap).
        heterogeneous_fleet: solves mixed fleets (per-robot speed, start, allowed tasks;
            ``docs/fleet.md``) with route k as robot k's. It is all a re-plan needs
            (``docs/operations.md``: the residual problem is a mixed fleet whose anchors carry the
            ready times and the running services' conflicts, so frozen intervals stay in the
            collision check of every engine that has it).
        fleet_objectives: the objectives it optimises on a mixed fleet (every engine: all of
            its objectives; CP-SAT's per-robot model has the ``rate_aware`` overlap
            term); a re-plan's residual problem is a mixed fleet, so this also limits the
            objectives a re-plan can use on the engine.
        soft_windows: optimises soft windows (``Instance.late_weight``: lateness cost in the
            objective).
        negative_times: takes instances whose times open before 0 (a re-plan's residual
            problem before ``2 · MIN_LEAD`` s; the paper's MILP has ``t >= 0``).
        iteration_limit: its params have ``iterations``, a budget that gives the same plan on
            every machine (a re-plan or a sweep uses it instead of the clock).
        warm_start: calls ``SolveOptions.warm_start`` (a short heuristic run, injected by
            :func:`~beamroute.solvers.api.solve`) when it has no plan and finding one is hard.
        shift_rules: the shift rules (:mod:`beamroute.shift_rules`) it plans itself:
            ``resources`` (capacity above 1; a capacity-1 resource is conflict pairs, which every
            engine plans, :mod:`.shift`), ``pickup_delivery``, ``optional`` (tasks dropped at a
            penalty). A rule outside them is refused (:func:`check_request`), never ignored.
        reach: the most visit nodes it is expected to finish on in a short run (measured, see
            ``docs/engines.md``, "Refusals"); beyond it :func:`~.load.check_load` warns before
            the run and names the engines that fit (``None``: no such limit).
    """

    schemes: frozenset[str] = frozenset(SCHEMES)
    objectives: frozenset[str] = _ALL
    waiting: frozenset[str] = frozenset(SCHEMES)
    max_route_duration: bool = True
    initial: bool = False
    anytime: bool = True
    proves_optimality: bool = True
    max_nodes: int | None = None
    max_threads: int | None = None
    waiting_objectives: frozenset[str] = _ALL
    heterogeneous_fleet: bool = True
    fleet_objectives: frozenset[str] = _ALL
    soft_windows: bool = False
    negative_times: bool = True
    iteration_limit: bool = False
    warm_start: bool = False
    shift_rules: frozenset[str] = frozenset()
    reach: int | None = None


@dataclass(frozen=True)
class Engine:
    """An engine: its name, one line on what it is, capabilities, params class and entry;
    ``need``: its memory for a request, computed before anything is built (:mod:`.footprint`;
    ``None``: the engine's memory is not the limit)."""

    name: str
    summary: str
    capabilities: Capabilities
    params: type[EngineParams]
    entry: str
    need: Callable[[Instance, str, Objective], Need] | None = None

    def load(self) -> Callable[[Instance, str, SolveOptions, Any], Result]:
        """The engine's solve function (imports the engine module and its solver library)."""
        module, _, func = self.entry.partition(":")
        return getattr(importlib.import_module(module), func)  # lazy: heavy solver libraries

    def prepare(self) -> None:
        """Load the engine once per process before it is timed: its module and solver library
        and, when the module has a ``warm_up`` (the heuristic's numba kernels, from their on-disk
        cache: ≈ 0.7 s in a cold process), that too. A planner that stays up pays this once; a
        re-plan's ``runtime_s`` (``docs/operations.md``) is measured after it."""
        self.load()
        warm = getattr(importlib.import_module(self.entry.partition(":")[0]), "warm_up", None)
        if callable(warm):
            warm()


ENGINES: dict[str, Engine] = {
    e.name: e
    for e in (
        Engine(
            "cpsat",
            "exact: CP-SAT cut loop (routing first, horizon and lazy collision cuts)",
            Capabilities(
                initial=True,
                max_threads=MAX_THREADS,
                soft_windows=True,
                warm_start=True,
                reach=50,
                shift_rules=frozenset({"resources", "pickup_delivery", "optional"}),
            ),
            CPSATParams,
            "beamroute.solvers.cpsat.engine:solve_cpsat",
        ),
        Engine(
            "milp",
            "exact: the paper's MILP on HiGHS",
            Capabilities(
                objectives=_ALL - {"rate_aware"},
                max_threads=MAX_THREADS,
                soft_windows=True,
                negative_times=False,
                reach=30,
            ),
            MILPParams,
            "beamroute.solvers.milp:solve_milp",
            milp_need,
        ),
        Engine(
            "heuristic",
            "ruin-and-recreate LNS with exact timing and conflict overlaps",
            Capabilities(
                initial=True,
                proves_optimality=False,
                max_threads=MAX_THREADS,
                soft_windows=True,
                iteration_limit=True,
                shift_rules=frozenset({"pickup_delivery", "optional"}),
            ),
            LNSParams,
            "beamroute.solvers.lns.search:solve_lns",
        ),
        Engine(
            "brute",
            "enumeration of every plan, n <= 7: the independent cross-check",
            Capabilities(
                waiting=frozenset({"cua"}),
                max_nodes=7,
                max_threads=1,
                waiting_objectives=_ALL - {"rate_aware"},
                soft_windows=True,
                shift_rules=frozenset({"resources", "pickup_delivery", "optional"}),
            ),
            BruteParams,
            "beamroute.solvers.brute:solve_brute",
        ),
    )
}


def routing_relaxation() -> Callable[..., LowerBound]:
    """CP-SAT's routing relaxation (:func:`beamroute.solvers.cpsat.relaxation.lower_bound`, the
    heuristic's ``bound_time`` bound), loaded on first use like an engine: OR-Tools (and the
    pandas it imports) load only in a run that asks for that bound, not in every heuristic run."""
    return importlib.import_module("beamroute.solvers.cpsat.relaxation").lower_bound  # lazy: OR-Tools


#: what ``solver="auto"`` tries, fastest exact engine first.
AUTO_ORDER: tuple[str, ...] = ("cpsat", "milp")
#: the engine of ``auto``'s first plan (and its whole run beyond exact reach) and of the warm
#: start :func:`~beamroute.solvers.api.solve` gives the engines with ``Capabilities.warm_start``.
HEURISTIC = "heuristic"


def offers(solver: str, test: Callable[[Capabilities], bool]) -> bool:
    """Does engine ``solver`` pass ``test`` on its capabilities? ``auto`` (the portfolio, no one
    engine) passes none; an unknown name is a :class:`SolveError`."""
    return solver != "auto" and test(engine(solver).capabilities)


def engine(name: str) -> Engine:
    """The engine called ``name``; a :class:`SolveError` naming the known ones otherwise."""
    if name not in ENGINES:
        raise SolveError(f"solve: unknown solver {name!r}; use one of {['auto', *ENGINES]}")
    return ENGINES[name]


def available_engines() -> list[str]:
    """Engine names whose libraries import on this machine."""
    out = []
    for name, e in ENGINES.items():
        try:
            e.load()
        except ImportError:
            continue
        out.append(name)
    return out


def resolve_engine(solver: str) -> str:
    """The engine ``solver`` names (``auto`` → the fastest exact engine available)."""
    if solver == "auto":
        for name in AUTO_ORDER:  # load only until one imports (not every engine's library)
            try:
                ENGINES[name].load()
            except ImportError:
                continue
            return name
        raise SolveError("solve: no exact engine is available; install ortools or highspy")
    return engine(solver).name


def on_a_fleet(kind: str) -> Callable[[Capabilities], bool]:
    """The test "optimises objective ``kind`` on a mixed fleet" (a re-plan's residual problem)."""
    return lambda c: c.heterogeneous_fleet and kind in c.objectives & c.fleet_objectives


def engines_with(test: Callable[[Capabilities], bool], ran: str | None = None) -> str:
    """The engines whose capabilities pass ``test``, as a list for a message (``none`` if none);
    never ``ran``, the engine whose run the message is about."""
    names = [n for n, e in ENGINES.items() if n != ran and test(e.capabilities)]
    return ", ".join(names) if names else "none"


def _ride_limits(instance: Instance) -> bool:
    return any(pd.max_ride_s is not None for pd in instance.pickup_delivery)


def _check_shift_rules(name: str, caps: Capabilities, instance: Instance) -> None:
    """:func:`check_request` of the shift rules (:mod:`.shift`): each one the engine plans, and
    with waiting none that a later start could keep, unless it plans collisions with waiting."""
    missing = rules_of(instance) - caps.shift_rules
    if not caps.proves_optimality:  # a heuristic plans a capacity above 1 as 1: stricter, still kept (.shift)
        missing -= {"resources"}
    if missing:
        words = ", ".join(SHIFT_RULE_WORDS[m] for m in sorted(missing))
        raise SolveError(
            f"solver {name!r} does not plan {words}; use {engines_with(lambda c: missing <= c.shift_rules, ran=name)}"
        )
    if instance.allow_wait and (instance.resources or _ride_limits(instance)) and "ca" not in caps.waiting:
        raise SolveError(  # a resource is a collision rule; a ride limit is one a later start can meet
            f"solver {name!r} does not plan resources or max_ride_s with waiting (allow_wait), where "
            f"a later start can keep them; use {engines_with(lambda c: 'ca' in c.waiting, ran=name)}"
        )


def check_request(name: str, instance: Instance, scheme: str, options: SolveOptions) -> None:
    """Raise :class:`SolveError` if engine ``name`` cannot serve this request, naming the
    engines that can."""
    caps = engine(name).capabilities
    if scheme not in SCHEMES:
        raise SolveError(f"solve: unknown scheme {scheme!r}; use 'ca' (MP-CA) or 'cua' (MP-CUA)")
    if scheme not in caps.schemes:
        raise SolveError(
            f"solver {name!r} does not solve scheme {scheme!r}; use {engines_with(lambda c: scheme in c.schemes)}"
        )
    kind = options.objective.kind
    if kind not in caps.objectives:
        raise SolveError(
            f"solver {name!r} does not optimise objective {kind!r}; use {engines_with(lambda c: kind in c.objectives)}"
        )
    if kind == "rate_aware" and instance.network is None:
        raise SolveError(
            "objective 'rate_aware' needs an instance with a network (its weights come from the "
            "channel model); use travel_time"
        )
    if kind == "rate_aware" and instance.n > RATE_AWARE_MAX_NODES:
        raise SolveError(
            f"objective 'rate_aware' weighs every pair of nodes; it takes at most {RATE_AWARE_MAX_NODES} "
            f"visit nodes, got {instance.n}; use travel_time with a wider conflict graph (sinr)"
        )
    if instance.allow_wait and kind not in caps.waiting_objectives:
        raise SolveError(
            f"solver {name!r} does not optimise {kind!r} with waiting (allow_wait); "
            f"use {engines_with(lambda c: kind in c.waiting_objectives and c.max_nodes is None)}"
        )
    if instance.allow_wait and scheme not in caps.waiting:
        raise SolveError(
            f"solver {name!r} does not solve {scheme!r} with waiting (allow_wait); "
            f"use {engines_with(lambda c: scheme in c.waiting)}"
        )
    if options.max_route_duration is not None and not caps.max_route_duration:
        raise SolveError(
            f"solver {name!r} does not honour max_route_duration; use {engines_with(lambda c: c.max_route_duration)}"
        )
    if options.initial is not None and not caps.initial:
        raise SolveError(f"solver {name!r} does not take initial routes; use {engines_with(lambda c: c.initial)}")
    if caps.max_nodes is not None and instance.n > caps.max_nodes:
        raise SolveError(
            f"solver {name!r} takes at most {caps.max_nodes} visit nodes, got {instance.n}; "
            f"use {engines_with(lambda c: c.max_nodes is None)}"
        )
    if not instance.is_homogeneous and not caps.heterogeneous_fleet:
        raise SolveError(
            f"solver {name!r} does not solve mixed fleets (per-robot speed, start or tasks); "
            f"use {engines_with(lambda c: c.heterogeneous_fleet)}"
        )
    if instance.late_weight is not None and not caps.soft_windows:
        raise SolveError(
            f"solver {name!r} does not optimise soft windows (nodes' late_weight); "
            f"use {engines_with(lambda c: c.soft_windows)}"
        )
    if not instance.is_homogeneous and kind not in caps.fleet_objectives:
        raise SolveError(
            f"solver {name!r} does not optimise {kind!r} on a mixed fleet; use {engines_with(on_a_fleet(kind))}"
        )
    _check_shift_rules(name, caps, instance)
    if caps.max_threads is not None and options.threads > caps.max_threads:
        more = [
            n
            for n, e in ENGINES.items()
            if e.capabilities.max_threads is None or e.capabilities.max_threads >= options.threads
        ]
        raise SolveError(
            f"must be 1..{caps.max_threads}: solver {name!r} runs on at most {caps.max_threads} "
            f"thread(s), got {options.threads}" + (f"; or use {', '.join(more)}" if more else ""),
            field="threads",
        )


def params_for(name: str, params: EngineParams | Mapping[str, Any] | None) -> EngineParams:
    """Engine ``name``'s params: the defaults, a mapping checked against its params class, or
    an instance of that class (an instance of another engine's class is a :class:`SolveError`)."""
    cls = engine(name).params
    if params is None:
        return cls()
    if isinstance(params, EngineParams):
        if type(params) is not cls:
            raise SolveError(f"solve: solver {name!r} takes {cls.__name__}, got {type(params).__name__}")
        return params
    if isinstance(params, Mapping):
        return cls.from_dict(params)
    raise SolveError(f"solve: params must be a {cls.__name__} or a mapping, got {type(params).__name__}")
