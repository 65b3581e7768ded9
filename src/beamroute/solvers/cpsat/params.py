"""The CP-SAT engine's knobs, one frozen dataclass (:class:`CPSATParams`): the switches of the
cut loop and every tuning constant (budgets, margins, thresholds), each measured or reasoned in
``docs/design/cpsat.md``. Scaling constants and tolerances are not knobs: ``scaling.py``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..options import EngineParams, SolveError

__all__ = ["CPSATParams"]

_INF = math.inf


@dataclass(frozen=True, kw_only=True)
class CPSATParams(EngineParams):
    """Knobs of the CP-SAT cut loop (``docs/design/cpsat.md``).

    Switches:
        lazy: add collision pairs only when violated (``True``), all at once after the routing
            round (``False``), or ``"auto"``: all at once if at most ``eager_max_pairs`` pairs
            can collide.
        lb_tree_search: CP-SAT's lower-bound tree search in the rounds with times when only
            collisions bind (the proof, not the incumbent, is the hard part there).
        linearization_level: CP-SAT LP level of the rounds (2: its circuit cuts enter the LP).
        routing_first: for ``travel_time``, solve the routing relaxation (no times) first.
        reversal: try each combination of reversed routes when a round's plan breaks a window
            or collides.
        repair: for ``travel_time``, repair a round's invalid plan by local moves (reversals,
            relocations, a split of a too-long route) for an incumbent and hint.
        horizon_cuts: cut node sets that one route cannot serve within the horizon
            (``x(δ⁺(S)) ≥ 2``) and repeat the routing round.
        max_rounds: most rounds of the cut loop.
        verbose: print CP-SAT's log.
        cpsat_params: extra CP-SAT parameters by name (e.g. ``{"symmetry_level": 2}``),
            applied last.
        warm_start: when a round with times (or a routing round after horizon cuts) would start
            without any plan, get one from the heuristic first (from ``warm_min_n`` visit nodes
            and ``warm_min_left`` seconds left).

    Tuning constants:
        eager_max_pairs: with ``lazy="auto"``, up to this many collidable pairs enter at once
            (n ≈ 18: one time round instead of two or three).
        set_cut_time: seconds at most for one "can one route serve S?" proof (horizon cuts).
        set_cut_min_s: no such proof is tried with less than this many seconds left.
        max_set_cut_rounds: routing rounds with new horizon cuts before moving on to the model
            with times (an infeasible horizon has exponentially many too-long sets).
        warm_min_n: the warm start's smallest instance, visit nodes (smaller ones are solved
            outright faster than the heuristic's kernels load).
        warm_min_left: no warm start with less than this many seconds left.
        warm_iterations: the warm start's most heuristic iterations (deterministic at one
            thread).
        warm_max_s, warm_frac: the warm start's time limit: the smaller of these seconds and
            this share of the time left.
        repair_max_s, repair_frac: each repair step's budget: the smaller of these seconds and
            this share of the time left.
        repair_max_checks: most candidate plans the relocation repair checks per round.
        split_max_dissolve: the split repair dissolves only routes of at most this many nodes.
        round_min_left: no new round starts with this many seconds or fewer left.
        round_margin: a round's CP-SAT limit is the time left minus this many seconds (for
            reading its solution and checking the plan) …
        round_min_time: … but at least this many seconds.
    """

    engine: ClassVar[str] = "cpsat"
    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {
        **dict.fromkeys(("eager_max_pairs", "max_set_cut_rounds", "warm_min_n", "repair_max_checks"), (0, _INF, True)),
        **dict.fromkeys(("max_rounds", "warm_iterations", "split_max_dissolve"), (1, _INF, True)),
        **dict.fromkeys(
            ("set_cut_time", "set_cut_min_s", "warm_min_left", "repair_max_s", "round_min_left", "round_margin"),
            (0.0, _INF, True),
        ),
        **dict.fromkeys(("warm_max_s", "round_min_time"), (0.0, _INF, False)),
        **dict.fromkeys(("warm_frac", "repair_frac"), (0.0, 1.0, False)),
    }
    lazy: bool | str = "auto"
    lb_tree_search: bool = True
    routing_first: bool = True
    reversal: bool = True
    repair: bool = True
    horizon_cuts: bool = True
    linearization_level: int = 2
    max_rounds: int = 1000
    verbose: bool = field(default=False, metadata={"help": "print CP-SAT's log"})
    cpsat_params: dict[str, Any] = field(default_factory=dict)
    warm_start: bool = True
    eager_max_pairs: int = 24
    set_cut_time: float = 2.0
    set_cut_min_s: float = 0.01
    max_set_cut_rounds: int = 25
    warm_min_n: int = 10
    warm_min_left: float = 5.0
    warm_iterations: int = 500
    warm_max_s: float = 2.0
    warm_frac: float = 0.1
    repair_max_s: float = 0.25
    repair_frac: float = 0.1
    repair_max_checks: int = 4000
    split_max_dissolve: int = 5
    round_min_left: float = 0.005
    round_margin: float = 0.01
    round_min_time: float = 0.001

    def check(self) -> None:
        if not (isinstance(self.lazy, bool) or self.lazy == "auto"):
            raise SolveError(f"cpsat: lazy must be true, false or 'auto', got {self.lazy!r}")
        if self.linearization_level not in (0, 1, 2):
            raise SolveError(f"cpsat: linearization_level must be 0, 1 or 2, got {self.linearization_level!r}")
