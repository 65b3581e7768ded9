"""Stop criteria as values: each fires with its termination, they compose in order, and the
share of the budget used drives the annealing."""

from __future__ import annotations

import pytest

from beamroute.solvers import Termination
from beamroute.solvers.stop import FirstOf, MaxIterations, MaxRuntime, NoImprovement, SearchProgress, stop_criteria


def at(iterations: int = 0, since_best: int = 0, elapsed: float = 0.0) -> SearchProgress:
    return SearchProgress(iterations, since_best, elapsed)


def test_each_criterion_fires_with_its_termination():
    assert MaxIterations(10)(at(9)) is None and MaxIterations(10)(at(10)) is Termination.ITERATION_LIMIT
    assert NoImprovement(5)(at(50, 4)) is None and NoImprovement(5)(at(50, 5)) is Termination.NO_IMPROVEMENT
    assert NoImprovement(0)(at(50, 10**6)) is None  # 0: never
    assert MaxRuntime(2.0)(at(elapsed=1.9)) is None and MaxRuntime(2.0)(at(elapsed=2.0)) is Termination.TIME_LIMIT
    assert MaxRuntime(2.0).left(0.5) == 1.5


def test_the_first_in_order_wins_when_two_fire_at_once():
    both = at(iterations=10, since_best=10, elapsed=5.0)
    assert stop_criteria(10, 10, 5.0)(both) is Termination.ITERATION_LIMIT
    assert stop_criteria(None, 10, 5.0)(both) is Termination.NO_IMPROVEMENT
    assert stop_criteria(None, 0, 5.0)(both) is Termination.TIME_LIMIT
    assert stop_criteria()(both) is None and stop_criteria().criteria == ()


def test_the_share_used_is_the_largest_of_the_criteria():
    stop = FirstOf((MaxIterations(100), NoImprovement(7), MaxRuntime(10.0)))
    assert stop.share(at(25, elapsed=5.0)) == pytest.approx(0.5)
    assert stop.share(at(75, elapsed=5.0)) == pytest.approx(0.75)
    assert FirstOf(()).share(at(3)) == 0.0 and MaxIterations(0).share(at(3)) == 0.0
