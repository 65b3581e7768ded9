"""Numbers at the edge when a file is read: NaN, infinity, huge integers, deep nesting."""

from __future__ import annotations

import pytest

from beamroute import InstanceError
from beamroute.formats.instance_json import parse_json
from beamroute.formats.json_numbers import MAX_JSON_DEPTH, check_json_numbers, json_path


@pytest.mark.parametrize(
    "text, field",
    [
        ('{"routes": [{"arrival_s": [1, 2, 3, NaN]}]}', "routes[0].arrival_s[3]"),
        ('{"a": {"b": [1, Infinity]}}', "a.b[1]"),
        ('{"a": [0, {"b": -Infinity}]}', "a[1].b"),
        ('{"x": 1e400}', "x"),  # a float literal beyond the largest double reads as infinity
        ("NaN", "<file>"),
    ],
)
def test_non_finite_numbers_are_refused_naming_the_field(text, field):
    with pytest.raises(InstanceError) as info:
        parse_json(text)
    assert info.value.field == field and "finite" in str(info.value) and "\n" not in str(info.value)


def test_integers_too_large_for_a_float_are_refused():
    with pytest.raises(InstanceError, match="400 digits is too large") as info:
        parse_json('{"nodes": [{"service_s": 1' + "0" * 399 + "}]}")
    assert info.value.field == "nodes[0].service_s"
    with pytest.raises(InstanceError, match="too large for a float") as info:  # beyond Python's digit limit
        parse_json('{"x": ' + "9" * 5000 + "}")
    assert info.value.field == "<file>"
    assert parse_json('{"x": ' + "9" * 300 + "}")["x"] == int("9" * 300)  # 1e300: a float holds it


def test_deep_nesting_is_refused_without_a_recursion_error():
    with pytest.raises(InstanceError, match="nested too deep"):
        parse_json("[" * 100_000 + "]" * 100_000)  # json's own recursion limit
    with pytest.raises(InstanceError, match=f"deeper than {MAX_JSON_DEPTH}"):
        parse_json("[" * (MAX_JSON_DEPTH + 1) + "]" * (MAX_JSON_DEPTH + 1))
    assert parse_json("[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH) is not None


def test_the_walk_reports_the_first_field_and_accepts_ordinary_documents():
    with pytest.raises(InstanceError) as info:
        check_json_numbers({"a": [float("nan")], "b": float("inf")})
    assert info.value.field == "a[0]"
    check_json_numbers({"a": [1, 2.5, -3, True, None, "NaN", {"b": []}]})  # a string "NaN" is a string
    assert json_path("", "a") == "a" and json_path("a", 3) == "a[3]" and json_path("a[3]", "b") == "a[3].b"
