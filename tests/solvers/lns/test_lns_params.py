"""LNSParams: a misspelt knob is refused with the right name, every field is range-checked."""

from __future__ import annotations

import dataclasses

import pytest

from beamroute.instance import generate
from beamroute.solvers import SolveError, solve
from beamroute.solvers.lns.params import _RANGES, LNSParams


def test_misspelt_param_names_the_known_one():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match="'iterations'"):
        solve(inst, "ca", "heuristic", params={"iteration": 5})
    with pytest.raises(SolveError, match="'kick_span'"):
        LNSParams.from_dict({"kick_spam": 5})


def test_every_field_but_the_table_ones_is_checked_by_type():
    names = {f.name for f in dataclasses.fields(LNSParams)}
    assert set(_RANGES) <= names
    assert names - set(_RANGES) == {"temperature", "ruin_weights", "ruin_weights_conflict"}


@pytest.mark.parametrize("name", sorted(_RANGES))
def test_range_check(name):
    lo, hi, closed = _RANGES[name]
    default = getattr(LNSParams(), name)
    whole = isinstance(default, int) or name in ("iterations", "max_remove")
    below = lo - 1 if whole else (lo - 0.5 if closed else lo)
    other = {"remove_min": 1} if name == "remove_max" else {}  # remove_max >= remove_min
    with pytest.raises(SolveError, match=name):
        LNSParams(**other, **{name: int(below) if whole else float(below)})
    lowest = int(lo) if whole and closed else (int(lo) + 1 if whole else (lo if closed else lo + 0.5))
    assert getattr(LNSParams(**other, **{name: lowest}), name) == lowest
    if hi != float("inf"):
        with pytest.raises(SolveError, match=name):
            LNSParams(**{name: hi + 0.5})


def test_cross_field_checks():
    with pytest.raises(SolveError, match="remove_max"):
        LNSParams(remove_min=40)
    with pytest.raises(SolveError, match="ruin_weights"):
        LNSParams(ruin_weights=(0.5, 0.5, 0.5, 0.5))
    with pytest.raises(SolveError, match="ruin_weights_conflict"):
        LNSParams(ruin_weights_conflict=(1.0, 0.0, 0.0, 0.0, -0.1))
    with pytest.raises(SolveError, match="temperature"):
        LNSParams(temperature=(0.0, 0.1))
    with pytest.raises(SolveError, match="must be a whole number"):
        LNSParams(kick_span=10.5)
