"""The LNS heuristic's knobs, one frozen dataclass (:class:`LNSParams`): the budget, the annealing,
the ruin and recreate operators, the local search, the penalties and the construction. The
defaults are the tuned values of ``docs/design/lns.md``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

from ..options import EngineParams, SolveError

__all__ = ["LNSParams", "DEFAULT_ITERATIONS", "DEFAULT_NO_IMPROVEMENT"]

#: Iterations when neither ``iterations`` nor a time limit is given.
DEFAULT_ITERATIONS = 3000
#: Iterations in a row without a new best feasible plan after which the search stops
#: (``LNSParams.no_improvement``). Above every fixed budget the tests' golden corpus uses
#: (≤ 300) and above :data:`DEFAULT_ITERATIONS`, so an iteration-limited run is never cut short.
DEFAULT_NO_IMPROVEMENT = 10000

_INF = math.inf

#: Range checks: field → (lowest, highest, whether the lowest is allowed). ``None`` fields are
#: not checked (they mean "default").
_RANGES: dict[str, tuple[float, float, bool]] = {
    "iterations": (0, _INF, True),
    "no_improvement": (0, _INF, True),
    "max_remove": (1, _INF, True),
    "blink": (0.0, 1.0, True),
    "alpha_min": (0.0, _INF, True),
    "noise": (0.0, _INF, True),
    "kick": (0.0, 1.0, True),
    "max_eval": (1, _INF, True),
    "bound_time": (0.0, _INF, True),
    "remove_share": (0.0, _INF, False),
    "remove_min": (1, _INF, True),
    "remove_max": (1, _INF, True),
    "min_remove": (1, _INF, True),
    "max_string": (1, _INF, True),
    "conflict_successor": (0.0, 1.0, True),
    "empty_route_candidates": (1, _INF, True),
    "noise_share": (0.0, 1.0, True),
    "neighbours": (1, _INF, True),
    "alpha_start": (0.0, _INF, False),
    "beta_start": (0.0, _INF, False),
    "beta_min": (0.0, _INF, True),
    "penalty_growth": (1.0, _INF, True),
    "penalty_decay": (1.0, _INF, True),
    "penalty_max": (0.0, _INF, False),
    "makespan_tie_weight": (0.0, _INF, True),
    "two_opt_moves": (0, _INF, True),
    "two_opt_tries": (1, _INF, True),
    "two_opt_span": (1, _INF, True),
    "two_opt_star_tries": (1, _INF, True),
    "ls_moves": (0, _INF, True),
    "ls_evals": (0, _INF, True),
    "ls_work": (0.0, _INF, False),
    "kick_span": (4, _INF, True),
    "kick_min_nodes": (4, _INF, True),
    "construction_share": (0.0, 1.0, True),
    "chain_variants": (1, _INF, True),
    "chain_lookahead": (1, _INF, True),
    "max_sweeps": (1, _INF, True),
    "sweep_beta": (0.0, _INF, True),
    "spread_two_opt_moves": (0, _INF, True),
    "time_index_min_degree": (0.0, _INF, True),
    "time_index_max_n": (0, _INF, True),
}


@dataclass(frozen=True, kw_only=True)
class LNSParams(EngineParams):
    """Knobs of the ruin-and-recreate LNS (``docs/design/lns.md``).

    Budget and annealing:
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
        temperature: start and end annealing temperature, fractions of the mean arc cost.
        bound_time: seconds of CP-SAT for a stronger lower bound after the search (0: only the
            assignment bound); with a time limit they come out of it (at most half of it: the
            search stops that much earlier and the bound gets what is left).

    Ruin:
        max_remove: most nodes removed per iteration (``None``: ``round(remove_share · n)``
            clipped to ``[remove_min, remove_max]``; never more than n).
        remove_share, remove_min, remove_max: the default ``max_remove``.
        min_remove: fewest nodes removed per iteration (at most ``max_remove``).
        max_string: longest string a string removal cuts (also at most n / K).
        ruin_weights: probabilities of string, related (Shaw), random and route removal.
        ruin_weights_conflict: the same and conflict removal, when a pair collides (MP-CA).
        conflict_successor: probability that conflict removal also takes a node's successor.
        neighbours: nearest visit nodes per node (string removal and the route local search).

    Recreate:
        blink: probability of skipping an insertion position (SISR's blinks).
        noise: insertion noise, fraction of the mean arc cost.
        noise_share: share of the iterations with insertion noise.
        max_eval: most insertion positions evaluated with the full cascade per insertion.
        empty_route_candidates: removed nodes (cheapest alone first) considered for a route
            the ruin emptied.
        time_index_min_degree, time_index_max_n: the insertions' time index exists from this
            mean number of conflicts per node on, up to this many nodes (its dense conflict
            matrix takes n² bytes).

    Local search:
        two_opt_moves, two_opt_tries, two_opt_span: per changed route and iteration, at most
            this many 2-opt moves, each the best of this many candidates, reversing at most
            this many nodes (the construction's 2-opt of its long routes has no span limit).
        two_opt_star_tries: candidates of one tail exchange (2-opt*).
        ls_moves, ls_evals, ls_work: the route local search on each changed route: moves
            applied, exact evaluations, and a cap on its work (≈ elementary operations).
        kick: probability that an iteration is a double-bridge kick.
        kick_span: window (positions) of a double-bridge kick.
        kick_min_nodes: shortest route a kick is applied to.

    Penalties (per second of window violation α, of conflict overlap β):
        alpha_start, beta_start: the starting values.
        alpha_min, beta_min: the floors they shrink to while the solution is feasible.
        penalty_growth, penalty_decay: factors per iteration: up while the current solution
            breaks windows / collides, down while it does not.
        penalty_max: their ceiling.
        makespan_tie_weight: travel weight of the search cost under the ``makespan``
            objective (breaks ties between equal makespans; not in the reported objective).

    Construction:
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

    engine: ClassVar[str] = "heuristic"
    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = _RANGES
    iterations: int | None = field(default=None, metadata={
        "cli": "--iterations", "metavar": "N",
        "help": "stop after N ruin-and-recreate iterations (with --time-limit too: whichever comes first); with an "
                "iteration limit and no time limit the same --seed gives the same plan (default without "
                f"--time-limit: {DEFAULT_ITERATIONS})"})
    no_improvement: int = field(default=DEFAULT_NO_IMPROVEMENT, metadata={
        "cli": "--no-improvement", "metavar": "N",
        "help": "stop after N iterations in a row without a new best plan (0: never; default "
                f"{DEFAULT_NO_IMPROVEMENT})"})
    temperature: tuple[float, float] = (0.5, 0.01)
    bound_time: float = field(default=0.0, metadata={
        "cli": "--bound-time", "metavar": "SECONDS",
        "help": "after the search, spend up to this many seconds of CP-SAT on a stronger lower bound; with "
                "--time-limit they are taken from it (at most half) (default 0: only the assignment bound)"})
    # ruin
    max_remove: int | None = None
    remove_share: float = 0.4
    remove_min: int = 8
    remove_max: int = 30
    min_remove: int = 2
    max_string: int = 10
    ruin_weights: tuple[float, float, float, float] = (0.45, 0.25, 0.2, 0.1)
    ruin_weights_conflict: tuple[float, float, float, float, float] = (0.3, 0.15, 0.05, 0.1, 0.4)
    conflict_successor: float = 0.5
    neighbours: int = 30
    # recreate
    blink: float = 0.01
    noise: float = 0.5
    noise_share: float = 0.5
    max_eval: int = 64
    empty_route_candidates: int = 6
    time_index_min_degree: float = 16.0
    time_index_max_n: int = 8000
    # local search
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
    # penalties
    alpha_start: float = 10.0
    beta_start: float = 2.0
    alpha_min: float = 0.3
    beta_min: float = 0.5
    penalty_growth: float = 1.05
    penalty_decay: float = 1.02
    penalty_max: float = 1e6
    makespan_tie_weight: float = 1e-3
    # construction
    construction_share: float = 0.3
    chain_variants: int = 3
    chain_lookahead: int = 64
    max_sweeps: int = 8
    sweep_beta: float = 1e3
    spread_two_opt_moves: int = 3

    def check(self) -> None:
        if not (self.temperature[0] > 0 and self.temperature[1] >= 0):
            raise SolveError(f"heuristic: temperature must be (start > 0, end >= 0), got {self.temperature!r}")
        if self.remove_max < self.remove_min:
            raise SolveError(f"heuristic: remove_max must be >= remove_min, got {self.remove_max!r} < "
                             f"{self.remove_min!r}")
        for name in ("ruin_weights", "ruin_weights_conflict"):
            p = getattr(self, name)
            if min(p) < 0 or abs(sum(p) - 1.0) > 1e-8:
                raise SolveError(f"heuristic: {name} must be probabilities >= 0 that sum to 1, got {p!r}")
