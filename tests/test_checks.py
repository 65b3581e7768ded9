"""The edge checks by property: whatever bad value comes in (NaN, infinity, negative, not whole,
huge, a bool, text), the check raises the reader's own error naming the field, never lets it
through and never crashes; good values come back as plain floats and ints."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from beamroute.checks import finite, number, positive, short_repr, size, whole, window, window_order
from beamroute.errors import BeamrouteError, ErrorKind, FieldError
from beamroute.instance import InstanceError

FIELD = "nodes[3].window_s"

not_numbers = st.one_of(
    st.booleans(), st.text(max_size=5), st.none(), st.lists(st.integers(), max_size=3), st.just(np.bool_(True))
)
non_finite_floats = st.sampled_from([math.nan, math.inf, -math.inf])
non_finite = non_finite_floats | st.sampled_from([10**400, -(10**400)])  # integers beyond a float
huge = st.integers(min_value=2**1024, max_value=2**1100)


def _raises(check, value, **kw) -> BeamrouteError:
    with pytest.raises(InstanceError) as err:
        check(value, FIELD, error=InstanceError, **kw)
    exc = err.value
    assert exc.field == FIELD and exc.kind is ErrorKind.BAD_INPUT and str(exc).startswith(f"instance field '{FIELD}'")
    assert exc.reason and "\n" not in exc.reason
    return exc


@given(st.one_of(not_numbers, non_finite, huge))
def test_finite_refuses_everything_but_finite_numbers(value):
    assert _raises(finite, value).reason.startswith("expected a finite number, got ")


@given(st.floats(allow_nan=False, allow_infinity=False) | st.integers(-(2**60), 2**60))
def test_finite_returns_a_float_of_every_finite_number(value):
    out = finite(value, FIELD)
    assert type(out) is float and out == float(value)
    assert finite(np.float32(1.5), FIELD) == 1.5 and finite(np.int64(3), FIELD) == 3.0


@given(st.floats(allow_nan=False, allow_infinity=False), st.floats(allow_nan=False, allow_infinity=False))
def test_finite_bounds(value, bound):
    if value < bound:
        assert _raises(finite, value, minimum=bound).reason == f"must be >= {bound:g}, got {value:g}"
    else:
        assert finite(value, FIELD, minimum=bound) == value
    if value <= bound:
        assert _raises(finite, value, above=bound).reason.startswith(f"must be > {bound:g}")
    else:
        assert finite(value, FIELD, above=bound) == value


@given(st.one_of(not_numbers, non_finite, huge, st.floats(max_value=0.0), st.integers(max_value=0)))
def test_positive_refuses_zero_negative_and_non_numbers(value):
    reason = _raises(positive, value, what="speed in m/s").reason
    assert reason.startswith("must be a positive finite speed in m/s, got ")


@given(st.floats(min_value=1e-300, allow_infinity=False))
def test_positive_keeps_positive_numbers(value):
    assert positive(value, FIELD) == value


@given(st.one_of(not_numbers, non_finite_floats, st.floats().filter(lambda v: math.isfinite(v) and not v.is_integer())))
def test_whole_refuses_what_is_not_a_whole_number(value):
    assert _raises(whole, value, lo=1).reason.startswith("must be a whole number >= 1, got ")


@given(st.integers(), st.integers(-50, 50), st.integers(0, 100))
def test_whole_range(value, lo, span):
    hi = lo + span
    if lo <= value <= hi:
        assert whole(value, FIELD, lo=lo, hi=hi) == value
    else:
        assert _raises(whole, value, lo=lo, hi=hi).reason == f"must be a whole number from {lo} to {hi}, got {value}"


def test_whole_takes_integral_floats_only_when_asked():
    assert whole(3.0, FIELD, integral_floats=True) == 3 and type(whole(np.int64(3), FIELD)) is int
    _raises(whole, 3.0)
    _raises(whole, 3.5, integral_floats=True)
    _raises(whole, math.inf, integral_floats=True)
    assert whole(7, FIELD, of="beams", lo=1, hi=9) == 7
    assert _raises(whole, 0, of="beams", lo=1, hi=9).reason == "must be a whole number of beams from 1 to 9, got 0"


@given(st.integers(0, 10**6), st.integers(0, 10**6))
def test_size(count, limit):
    if count <= limit:
        assert size(count, FIELD, limit, "robots") == count
    else:
        assert _raises(lambda v, f, error: size(v, f, limit, "robots", error=error), count).reason == (
            f"{count} robots is more than the {limit} beamroute accepts"
        )


@given(st.floats(allow_nan=False, allow_infinity=False), st.floats(allow_nan=False, allow_infinity=False))
def test_window(a, b):
    if a <= b:
        assert window([a, b], FIELD) == (a, b)
        window_order(np.array([[a, b]]), FIELD)
    else:
        assert _raises(window, [a, b]).reason.startswith(f"window opens at {a:g} s after it closes at {b:g} s")
        with pytest.raises(FieldError, match=r"^nodes\[0\]\.window_s: window opens"):
            window_order(np.array([[0.0, 1.0], [a, b]])[::-1], "nodes[{k}].window_s")


@given(
    st.one_of(
        st.booleans(),
        st.text(max_size=5),
        st.none(),
        non_finite,
        st.lists(st.floats(), min_size=3),
        st.tuples(st.floats(), non_finite),
        st.just([1.0, "2"]),
        st.just([True, 2.0]),
    )
)
def test_window_refuses_what_is_not_two_finite_numbers(value):
    reason = _raises(window, value).reason
    assert reason.startswith(("expected [open, close] in seconds", "expected a finite number of seconds"))


def test_the_default_error_and_short_values():
    with pytest.raises(FieldError, match=r"^x: expected a number, got 'abc'$"):
        number("abc", "x")
    assert short_repr(list(range(10**6))) == "[0, 1, 2, 3, ...]" and len(short_repr("a" * 100)) <= 60
