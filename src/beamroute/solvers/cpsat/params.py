"""The CP-SAT engine's knobs, one frozen dataclass (:class:`CPSATParams`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from ..options import EngineParams, SolveError

__all__ = ["CPSATParams"]


@dataclass(frozen=True, kw_only=True)
class CPSATParams(EngineParams):
    """Knobs of the CP-SAT cut loop (``docs/design/cpsat.md``).

    Attributes:
        lazy: add collision pairs only when violated (``True``), all at once after the routing
            round (``False``), or ``"auto"``: all at once if at most ``eager_max_pairs`` pairs
            can collide.
        lb_tree_search, linearization_level: CP-SAT parameters of the routing rounds.
        routing_first: solve the routing relaxation (no times) before the model with times.
        reversal: try each route reversed when a plan breaks a window or collides.
        repair: repair a round's colliding plan by local moves before adding cuts.
        horizon_cuts: cut sets of nodes that one route cannot serve within the horizon.
        max_rounds: most rounds of the cut loop.
        verbose: print CP-SAT's log.
        cpsat_params: extra CP-SAT parameters by name (e.g. ``{"symmetry_level": 2}``).
        warm_start: when a round with times would start without any plan, get one from the
            heuristic first (from ``warm_min_n`` visit nodes and ``warm_min_left`` seconds left).
        eager_max_pairs: with ``lazy="auto"``, up to this many collidable pairs enter at once.
        set_cut_time: seconds at most for one "can one route serve S?" proof (horizon cuts).
        max_set_cut_rounds: routing rounds with new horizon cuts before moving on to times.
        warm_min_n, warm_min_left: the warm start's smallest instance and least time left, s.
        warm_iterations, warm_max_s, warm_frac: the warm start's budget: iterations, and the
            smaller of these seconds and this share of the time left.
    """

    engine: ClassVar[str] = "cpsat"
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
    max_set_cut_rounds: int = 25
    warm_min_n: int = 10
    warm_min_left: float = 5.0
    warm_iterations: int = 500
    warm_max_s: float = 2.0
    warm_frac: float = 0.1

    def check(self) -> None:
        if not (isinstance(self.lazy, bool) or self.lazy == "auto"):
            raise SolveError(f"cpsat: lazy must be true, false or 'auto', got {self.lazy!r}")
        if self.max_rounds < 1:
            raise SolveError(f"cpsat: max_rounds must be a whole number >= 1, got {self.max_rounds!r}")
        if self.linearization_level not in (0, 1, 2):
            raise SolveError(f"cpsat: linearization_level must be 0, 1 or 2, got {self.linearization_level!r}")
