"""The LNS heuristic's knobs, one frozen dataclass (:class:`LNSParams`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from ..options import EngineParams, SolveError

__all__ = ["LNSParams", "DEFAULT_ITERATIONS"]

#: Iterations when neither ``iterations`` nor a time limit is given.
DEFAULT_ITERATIONS = 3000


@dataclass(frozen=True, kw_only=True)
class LNSParams(EngineParams):
    """Knobs of the ruin-and-recreate LNS (``docs/design/lns.md``).

    Attributes:
        iterations: ruin-and-recreate iterations (``None``: :data:`DEFAULT_ITERATIONS` without a
            time limit, else unlimited within it). With an iteration limit and no time limit the
            same seed gives the same plan.
        temperature: start and end annealing temperature, fractions of the mean arc cost.
        max_remove: most nodes removed per iteration (``None``: ``clip(0.4 n, 8, 30)``, ≤ n).
        blink: probability of skipping an insertion position (SISR's blinks).
        alpha_min: floor of the adaptive window-violation penalty, per second of violation.
        noise: insertion noise on half of the iterations, fraction of the mean arc cost.
        kick: probability that an iteration is a double-bridge kick on a route of ≥ 8 nodes.
        max_eval: most insertion positions evaluated with the full cascade per insertion.
        bound_time: seconds of CP-SAT for a stronger lower bound after the search (0: only the
            assignment bound).
    """

    engine: ClassVar[str] = "heuristic"
    iterations: int | None = field(default=None, metadata={
        "cli": "--iterations", "metavar": "N",
        "help": "stop after N ruin-and-recreate iterations (with --time-limit too: whichever comes first); with an "
                "iteration limit and no time limit the same --seed gives the same plan (default without "
                f"--time-limit: {DEFAULT_ITERATIONS})"})
    temperature: tuple[float, float] = (0.5, 0.01)
    max_remove: int | None = None
    blink: float = 0.01
    alpha_min: float = 0.3
    noise: float = 0.5
    kick: float = 0.2
    max_eval: int = 64
    bound_time: float = field(default=0.0, metadata={
        "cli": "--bound-time", "metavar": "SECONDS",
        "help": "after the search, spend up to this many seconds of CP-SAT on a stronger lower bound "
                "(default 0: only the assignment bound)"})

    def check(self) -> None:
        if self.iterations is not None and self.iterations < 0:
            raise SolveError(f"heuristic: iterations must be a whole number >= 0, got {self.iterations!r}")
        if not 0.0 <= self.kick <= 1.0:
            raise SolveError(f"heuristic: kick must be a probability in [0, 1], got {self.kick!r}")
        if not 0.0 <= self.blink <= 1.0:
            raise SolveError(f"heuristic: blink must be a probability in [0, 1], got {self.blink!r}")
        if self.bound_time < 0:
            raise SolveError(f"heuristic: bound_time (--bound-time) must be a finite number of seconds >= 0, "
                             f"got {self.bound_time!r}")
        if self.max_remove is not None and self.max_remove < 1:
            raise SolveError(f"heuristic: max_remove must be a whole number >= 1, got {self.max_remove!r}")
        if self.max_eval < 1:
            raise SolveError(f"heuristic: max_eval must be a whole number >= 1, got {self.max_eval!r}")
        if not (self.temperature[0] > 0 and self.temperature[1] >= 0):
            raise SolveError(f"heuristic: temperature must be (start > 0, end >= 0), got {self.temperature!r}")
