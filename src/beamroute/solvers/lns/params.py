"""The LNS heuristic's knobs as data: :class:`LNSParams`, one frozen table per concern — the
budget, the annealing, the penalties, the ruin, the recreate, the local search and the
construction — that loads from and dumps to TOML tables (``docs/engines.md``, "The heuristic's
knobs"). The defaults are the tuned values of ``docs/design/lns.md``.

Every knob also has one flat name, unique over the tables (``iterations``, ``max_string``, …):
``LNSParams(iterations=300)``, ``params={"iterations": 300}`` and the command-line flags use it
(:meth:`LNSParams.knobs`, the flat view).
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..options import EngineParams, SolveError, _unknown

__all__ = [
    "LNSParams",
    "Budget",
    "Annealing",
    "Penalties",
    "Ruin",
    "Recreate",
    "LocalSearch",
    "Construction",
    "RUIN_OPERATORS",
    "GROUPS",
    "DEFAULT_ITERATIONS",
    "DEFAULT_NO_IMPROVEMENT",
]

#: Iterations when neither ``iterations`` nor a time limit is given.
DEFAULT_ITERATIONS = 3000
#: Iterations in a row without a new best feasible plan after which the search stops
#: (``Budget.no_improvement``). Above every fixed budget the tests' golden corpus uses
#: (≤ 300) and above :data:`DEFAULT_ITERATIONS`, so an iteration-limited run is never cut short.
DEFAULT_NO_IMPROVEMENT = 10000

#: The ruin operators by name, in the order the search draws them (the names of
#: ``operators.RUIN_TABLE``): string, related (Shaw), random and route removal, and conflict
#: removal (only while a pair collides, so only in ``Ruin.weights_conflict``).
RUIN_OPERATORS: tuple[str, ...] = ("string", "related", "random", "route", "conflict")

_INF = math.inf


class _Table(EngineParams):
    """One table of :class:`LNSParams` (its knobs, ranges and checks)."""

    engine: ClassVar[str] = "heuristic"


@dataclass(frozen=True, kw_only=True)
class Budget(_Table):
    """When the search stops.

    Attributes:
        iterations: ruin-and-recreate iterations (``None``: :data:`DEFAULT_ITERATIONS` without a
            time limit, else unlimited within it). With an iteration limit and no time limit the
            same seed gives the same plan.
        no_improvement: stop after this many iterations in a row without a new best feasible
            plan (counted from the start until the first one; PyVRP's ``NoImprovement``;
            termination ``no_improvement``; 0: never). The default,
            :data:`DEFAULT_NO_IMPROVEMENT`, is far above the iterations one improvement takes
            (hundreds at n = 300) and above every fixed iteration budget of the golden corpus
            and :data:`DEFAULT_ITERATIONS`, so those runs end exactly as before; what it ends is
            a huge ``--time-limit`` on a small instance (seconds at n = 8).
        bound_time: seconds for a stronger lower bound after the search: the column-generation
            bound, then CP-SAT's routing relaxation with what it leaves (0: only the assignment
            bound); with a time limit they come out of it (at most half of it: the search stops
            that much earlier and the bound gets what is left), unless the search has no plan
            by then: it then keeps searching to the time limit.
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        "iterations": (0, _INF, True),
        "no_improvement": (0, _INF, True),
        "bound_time": (0.0, _INF, True),
    }
    iterations: int | None = field(
        default=None,
        metadata={
            "cli": "--iterations",
            "metavar": "N",
            "help": "stop after N ruin-and-recreate iterations (with --time-limit too: whichever comes first); with an "
            "iteration limit and no time limit the same --seed gives the same plan (default without "
            f"--time-limit: {DEFAULT_ITERATIONS})",
        },
    )
    no_improvement: int = field(
        default=DEFAULT_NO_IMPROVEMENT,
        metadata={
            "cli": "--no-improvement",
            "metavar": "N",
            "help": "stop after N iterations in a row without a new best plan (0: never; default "
            f"{DEFAULT_NO_IMPROVEMENT})",
        },
    )
    bound_time: float = field(
        default=0.0,
        metadata={
            "cli": "--bound-time",
            "metavar": "SECONDS",
            "help": "after the search, spend up to this many seconds on a stronger lower bound (column generation, "
            "then CP-SAT); with --time-limit they are taken from it (at most half) (default 0: only the "
            "assignment bound)",
        },
    )


@dataclass(frozen=True, kw_only=True)
class Annealing(_Table):
    """The acceptance rule.

    Attributes:
        temperature: start and end annealing temperature, fractions of the mean arc cost.
        restart_infeasible: while no plan is known, after this many iterations in a row with
            an infeasible current solution, the penalties go back to their starting values and
            a large ruin (three times the largest) is recreated (0: never). A search on a tight
            fleet otherwise stays where its penalties reached their ceiling, a few seconds of
            window violation from a plan (``docs/design/lns.md``, "Time warp").
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {"restart_infeasible": (0, _INF, True)}
    temperature: tuple[float, float] = (0.5, 0.01)
    restart_infeasible: int = 500

    def check(self) -> None:
        if not (self.temperature[0] > 0 and self.temperature[1] >= 0):
            raise SolveError(f"heuristic: temperature must be (start > 0, end >= 0), got {self.temperature!r}")


@dataclass(frozen=True, kw_only=True)
class Penalties(_Table):
    """The penalised cost (per second of window violation α, of conflict overlap β).

    Attributes:
        alpha_start, beta_start: the starting values.
        alpha_min, beta_min: the floors they shrink to while the solution is feasible.
        penalty_growth, penalty_decay: factors per iteration: up while the current solution
            breaks windows / collides, down while it does not.
        penalty_max: their ceiling.
        makespan_tie_weight: travel weight of the search cost under the ``makespan``
            objective (breaks ties between equal makespans; not in the reported objective).
        time_warp: with waiting allowed, time a late start as starting at its window's close
            and count the lateness as violation (time warp), so that the rest of the route is
            not made late too; off, a late start delays every later start (the validator's
            timing). Plans without violation are timed the same either way.
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        "alpha_start": (0.0, _INF, False),
        "beta_start": (0.0, _INF, False),
        "alpha_min": (0.0, _INF, True),
        "beta_min": (0.0, _INF, True),
        "penalty_growth": (1.0, _INF, True),
        "penalty_decay": (1.0, _INF, True),
        "penalty_max": (0.0, _INF, False),
        "makespan_tie_weight": (0.0, _INF, True),
    }
    alpha_start: float = 10.0
    beta_start: float = 2.0
    alpha_min: float = 0.3
    beta_min: float = 0.5
    penalty_growth: float = 1.05
    penalty_decay: float = 1.02
    penalty_max: float = 1e6
    makespan_tie_weight: float = 1e-3
    time_warp: bool = True


def _weights(owner: str, value: Any, allowed: tuple[str, ...]) -> dict[str, float]:
    """``value`` as ``{operator name: probability}``: names of ``allowed``, numbers >= 0 that sum to 1."""
    if not isinstance(value, Mapping):
        raise SolveError(
            f"heuristic: {owner} must be a table of operator = probability ({', '.join(allowed)}), got {value!r}"
        )
    out: dict[str, float] = {}
    for name, w in value.items():
        if name not in allowed:
            raise _unknown(f"ruin operator in {owner}", str(name), list(allowed))
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w < 0:
            raise SolveError(f"heuristic: {owner}[{name!r}] must be a probability >= 0, got {w!r}")
        out[name] = float(w)
    if not out or abs(sum(out.values()) - 1.0) > 1e-8:
        raise SolveError(f"heuristic: {owner} must be probabilities >= 0 that sum to 1, got {value!r}")
    return out


@dataclass(frozen=True, kw_only=True)
class Ruin(_Table):
    """What one iteration removes.

    Attributes:
        max_remove: most nodes removed per iteration (``None``: ``round(remove_share · n)``
            clipped to ``[remove_min, remove_max]``; never more than n).
        remove_share, remove_min, remove_max: the default ``max_remove``.
        min_remove: fewest nodes removed per iteration (at most ``max_remove``).
        max_string: longest string a string removal cuts (also at most n / K).
        weights: probability of each ruin operator by name (:data:`RUIN_OPERATORS` but
            ``conflict``); a name left out is never drawn.
        weights_conflict: the same, conflict removal included, while a pair collides (MP-CA).
        conflict_successor: probability that conflict removal also takes a node's successor.
        neighbours: nearest visit nodes per node (string removal and the route local search).
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        "max_remove": (1, _INF, True),
        "remove_share": (0.0, _INF, False),
        "remove_min": (1, _INF, True),
        "remove_max": (1, _INF, True),
        "min_remove": (1, _INF, True),
        "max_string": (1, _INF, True),
        "conflict_successor": (0.0, 1.0, True),
        "neighbours": (1, _INF, True),
    }
    max_remove: int | None = None
    remove_share: float = 0.4
    remove_min: int = 8
    remove_max: int = 30
    min_remove: int = 2
    max_string: int = 10
    weights: dict[str, float] = field(
        default_factory=lambda: {"string": 0.45, "related": 0.25, "random": 0.2, "route": 0.1}
    )
    weights_conflict: dict[str, float] = field(
        default_factory=lambda: {"string": 0.3, "related": 0.15, "random": 0.05, "route": 0.1, "conflict": 0.4}
    )
    conflict_successor: float = 0.5
    neighbours: int = 30

    def __hash__(self) -> int:  # the weight tables are dicts
        return hash(tuple((k, v if not isinstance(v, dict) else tuple(v.items())) for k, v in self.as_dict().items()))

    def check(self) -> None:
        if self.remove_max < self.remove_min:
            raise SolveError(
                f"heuristic: remove_max must be >= remove_min, got {self.remove_max!r} < {self.remove_min!r}"
            )
        object.__setattr__(self, "weights", _weights("weights", self.weights, RUIN_OPERATORS[:-1]))
        object.__setattr__(
            self, "weights_conflict", _weights("weights_conflict", self.weights_conflict, RUIN_OPERATORS)
        )

    def draw(self, colliding: bool) -> tuple[tuple[str, ...], tuple[float, ...]]:
        """The operators one ruin draws from and their probabilities, in :data:`RUIN_OPERATORS`
        order (whatever order the table was written in): ``weights_conflict`` while a pair
        collides, else ``weights``."""
        table = self.weights_conflict if colliding else self.weights
        names = tuple(n for n in RUIN_OPERATORS if n in table)
        return names, tuple(table[n] for n in names)


@dataclass(frozen=True, kw_only=True)
class Recreate(_Table):
    """How removed nodes go back.

    Attributes:
        blink: probability of skipping an insertion position (SISR's blinks).
        noise: insertion noise, fraction of the mean arc cost.
        noise_share: share of the iterations with insertion noise.
        max_eval: most insertion positions evaluated with the full cascade per insertion.
        empty_route_candidates: removed nodes (cheapest alone first) considered for a route
            the ruin emptied.
        time_index_min_degree, time_index_max_n: the insertions' time index exists from this
            mean number of conflicts per node on, up to this many nodes (its dense conflict
            matrix takes n² bytes).
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        "blink": (0.0, 1.0, True),
        "noise": (0.0, _INF, True),
        "noise_share": (0.0, 1.0, True),
        "max_eval": (1, _INF, True),
        "empty_route_candidates": (1, _INF, True),
        "time_index_min_degree": (0.0, _INF, True),
        "time_index_max_n": (0, _INF, True),
    }
    blink: float = 0.01
    noise: float = 0.5
    noise_share: float = 0.5
    max_eval: int = 64
    empty_route_candidates: int = 6
    time_index_min_degree: float = 16.0
    time_index_max_n: int = 8000


@dataclass(frozen=True, kw_only=True)
class LocalSearch(_Table):
    """The moves after each recreate, and the kicks.

    Attributes:
        two_opt_moves, two_opt_tries, two_opt_span: per changed route and iteration, at most
            this many 2-opt moves, each the best of this many candidates, reversing at most
            this many nodes (the construction's 2-opt of its long routes has no span limit).
        two_opt_star_tries: candidates of one tail exchange (2-opt*).
        ls_moves, ls_evals, ls_work: the route local search on each changed route: moves
            applied, exact evaluations, and a cap on its work (≈ elementary operations).
        kick: probability that an iteration is a double-bridge kick.
        kick_span: window (positions) of a double-bridge kick.
        kick_min_nodes: shortest route a kick is applied to.
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        "two_opt_moves": (0, _INF, True),
        "two_opt_tries": (1, _INF, True),
        "two_opt_span": (1, _INF, True),
        "two_opt_star_tries": (1, _INF, True),
        "ls_moves": (0, _INF, True),
        "ls_evals": (0, _INF, True),
        "ls_work": (0.0, _INF, False),
        "kick": (0.0, 1.0, True),
        "kick_span": (4, _INF, True),
        "kick_min_nodes": (4, _INF, True),
    }
    two_opt_moves: int = 2
    two_opt_tries: int = 8
    two_opt_span: int = 150
    two_opt_star_tries: int = 12
    ls_moves: int = 5
    ls_evals: int = 50
    ls_work: float = 2e6
    kick: float = 0.2
    kick_span: int = 50
    kick_min_nodes: int = 8


@dataclass(frozen=True, kw_only=True)
class Construction(_Table):
    """The first solution.

    Attributes:
        construction_share: share of the time limit after which the slow construction
            candidates are given up.
        chain_variants: chain constructions tried under conflicts (their singletons from
            different groups of colliding nodes near the depot).
        chain_lookahead: nearest candidates the chain scans for one that collides with no
            singleton.
        max_sweeps: most robots of a parallel sweep.
        sweep_beta: least overlap penalty of the 2-opt after a sweep (it must not trade a
            collision for travel).
        spread_two_opt_moves: 2-opt moves per route after the spread construction.
    """

    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        "construction_share": (0.0, 1.0, True),
        "chain_variants": (1, _INF, True),
        "chain_lookahead": (1, _INF, True),
        "max_sweeps": (1, _INF, True),
        "sweep_beta": (0.0, _INF, True),
        "spread_two_opt_moves": (0, _INF, True),
    }
    construction_share: float = 0.3
    chain_variants: int = 3
    chain_lookahead: int = 64
    max_sweeps: int = 8
    sweep_beta: float = 1e3
    spread_two_opt_moves: int = 3


#: The tables of :class:`LNSParams`, by their TOML name, in the order they are written.
GROUPS: dict[str, type[_Table]] = {
    "budget": Budget,
    "annealing": Annealing,
    "penalties": Penalties,
    "ruin": Ruin,
    "recreate": Recreate,
    "local_search": LocalSearch,
    "construction": Construction,
}
#: every knob's flat name → its table
_TABLE_OF: dict[str, str] = {f.name: g for g, cls in GROUPS.items() for f in dataclasses.fields(cls)}
assert len(_TABLE_OF) == sum(len(dataclasses.fields(c)) for c in GROUPS.values()), "flat knob names must be unique"
#: every range check, by flat name (the union of the tables')
_RANGES: dict[str, tuple[float, float, bool]] = {k: v for cls in GROUPS.values() for k, v in cls.ranges.items()}


@dataclass(frozen=True, kw_only=True, init=False)
class LNSParams(EngineParams):
    """Knobs of the ruin-and-recreate LNS (``docs/design/lns.md``), one table per concern:
    :class:`Budget`, :class:`Annealing`, :class:`Penalties`, :class:`Ruin`, :class:`Recreate`,
    :class:`LocalSearch`, :class:`Construction`.

    ``LNSParams(iterations=300, ruin={"max_string": 5})`` takes tables (instances or mappings)
    by table name and knobs by their flat name (a flat knob wins over the same knob in its
    table); :meth:`from_dict` and :meth:`from_toml` take the same, :meth:`tables` and
    :meth:`to_toml` give the tables back.
    """

    engine: ClassVar[str] = "heuristic"
    budget: Budget = field(default_factory=Budget)
    annealing: Annealing = field(default_factory=Annealing)
    penalties: Penalties = field(default_factory=Penalties)
    ruin: Ruin = field(default_factory=Ruin)
    recreate: Recreate = field(default_factory=Recreate)
    local_search: LocalSearch = field(default_factory=LocalSearch)
    construction: Construction = field(default_factory=Construction)

    def __init__(self, **given: Any) -> None:
        tables: dict[str, dict[str, Any]] = {g: {} for g in GROUPS}
        kept: dict[str, _Table] = {}
        flat = {k: v for k, v in given.items() if k not in GROUPS}
        for key in flat:
            if key not in _TABLE_OF:
                raise _unknown("heuristic parameter", key, [*_TABLE_OF, *GROUPS])
        for g, cls in GROUPS.items():
            table = given.get(g)
            if isinstance(table, cls):
                kept[g] = table
            elif isinstance(table, Mapping):
                tables[g].update(table)
            elif table is not None:
                raise SolveError(f"heuristic: [{g}] must be a table of {cls.__name__} knobs, got {table!r}")
        for key, value in flat.items():
            tables[_TABLE_OF[key]][key] = value
        for g, cls in GROUPS.items():
            if g in kept and not tables[g]:
                value = kept[g]
            else:
                base = kept[g].as_dict() if g in kept else {}
                value = cls.from_dict({**base, **tables[g]})
            object.__setattr__(self, g, value)
        self.__post_init__()

    def __hash__(self) -> int:
        return hash(tuple(getattr(self, g) for g in GROUPS))

    @classmethod
    def knobs(cls) -> dict[str, tuple[type[EngineParams], dataclasses.Field]]:
        """The flat view: every knob by its flat name, with the table class declaring it."""
        return {f.name: (c, f) for c in GROUPS.values() for f in dataclasses.fields(c)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> LNSParams:
        """Params from tables by name and / or knobs by flat name (a TOML ``[heuristic]`` table
        with its sub-tables); an unknown name is a :class:`SolveError` naming the closest."""
        return cls(**dict(data))

    def as_dict(self) -> dict[str, Any]:
        """Every knob by its flat name (the flat view; :meth:`tables` for the grouped form)."""
        return {k: v for g in GROUPS for k, v in getattr(self, g).as_dict().items()}

    def tables(self) -> dict[str, dict[str, Any]]:
        """The knobs by table: ``{"budget": {"iterations": …}, "ruin": {…}, …}``."""
        return {g: getattr(self, g).as_dict() for g in GROUPS}

    def to_toml(self, prefix: str = "heuristic") -> str:
        """The params as TOML tables ``[heuristic.budget]``, … (``prefix=""``: ``[budget]``, …);
        a ``None`` knob (meaning "the default") is left out. :meth:`from_toml` reads it back."""
        lines: list[str] = []
        for g, knobs in self.tables().items():
            lines.append(f"[{prefix + '.' if prefix else ''}{g}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in knobs.items() if v is not None)
            lines.append("")
        return "\n".join(lines)

    @classmethod
    def from_toml(cls, text: str) -> LNSParams:
        """Params from TOML text: either a ``[heuristic]`` table (with its sub-tables, as in a
        ``--params`` file) or the tables at the top level (``[budget]``, ``[ruin]``, …)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SolveError(f"heuristic: not valid TOML ({exc})") from None
        if set(data) == {cls.engine} and isinstance(data[cls.engine], dict):
            data = data[cls.engine]
        return cls.from_dict(data)


def _toml_value(value: Any) -> str:
    """One TOML value: a bool, number, string, list (a tuple) or inline table (a dict)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {value!r}")
