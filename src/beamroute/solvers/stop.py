"""Stop criteria as values: a time limit, an iteration limit and a no-improvement limit that
compose (:class:`FirstOf`), each saying which :class:`~.result.Termination` it is. The
heuristic's search loop asks them after every iteration; the portfolio ``auto`` shares the
time limit's arithmetic (``docs/engines.md``, "Stopping")."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from .result import Termination

__all__ = [
    "SearchProgress",
    "StopCriterion",
    "MaxRuntime",
    "MaxIterations",
    "NoImprovement",
    "FirstOf",
    "stop_criteria",
]


@dataclass(frozen=True)
class SearchProgress:
    """Where a search is: ``iterations`` done, ``since_best`` of them without a new best plan
    (all of them before the first), ``elapsed`` seconds."""

    iterations: int
    since_best: int
    elapsed: float


class StopCriterion(Protocol):
    """A stop rule: :meth:`__call__` gives the termination once it fires (``None`` before);
    :meth:`share` how much of its budget is used (0 to 1; the annealing's schedule)."""

    def __call__(self, at: SearchProgress) -> Termination | None: ...

    def share(self, at: SearchProgress) -> float: ...


@dataclass(frozen=True)
class MaxRuntime:
    """Stop after ``seconds`` (termination ``time_limit``)."""

    seconds: float

    def __call__(self, at: SearchProgress) -> Termination | None:
        return Termination.TIME_LIMIT if at.elapsed >= self.seconds else None

    def share(self, at: SearchProgress) -> float:
        return at.elapsed / self.seconds

    def left(self, elapsed: float) -> float:
        """Seconds left after ``elapsed`` (negative past the limit)."""
        return self.seconds - elapsed


@dataclass(frozen=True)
class MaxIterations:
    """Stop after ``limit`` iterations (termination ``iteration_limit``)."""

    limit: int

    def __call__(self, at: SearchProgress) -> Termination | None:
        return Termination.ITERATION_LIMIT if at.iterations >= self.limit else None

    def share(self, at: SearchProgress) -> float:
        return at.iterations / self.limit if self.limit else 0.0


@dataclass(frozen=True)
class NoImprovement:
    """Stop after ``limit`` iterations in a row without a new best plan (0: never;
    termination ``no_improvement``)."""

    limit: int

    def __call__(self, at: SearchProgress) -> Termination | None:
        return Termination.NO_IMPROVEMENT if self.limit and at.since_best >= self.limit else None

    def share(self, at: SearchProgress) -> float:
        return 0.0


@dataclass(frozen=True)
class FirstOf:
    """Stop when the first of ``criteria`` fires, in their order (that one's termination);
    the share used is the largest of theirs."""

    criteria: tuple[StopCriterion, ...]

    def __call__(self, at: SearchProgress) -> Termination | None:
        for c in self.criteria:
            why = c(at)
            if why is not None:
                return why
        return None

    def share(self, at: SearchProgress) -> float:
        return max((c.share(at) for c in self.criteria), default=0.0)


def stop_criteria(iterations: int | None = None, no_improvement: int = 0, time_limit: float | None = None) -> FirstOf:
    """The usual composition: the iteration limit, the no-improvement limit, the time limit
    (those given, in this order: a run that reaches two at once reports the first)."""
    out: list[StopCriterion] = []
    if iterations is not None:
        out.append(MaxIterations(int(iterations)))
    if no_improvement:
        out.append(NoImprovement(int(no_improvement)))
    if time_limit is not None:
        out.append(MaxRuntime(float(time_limit)))
    return FirstOf(tuple(out))
