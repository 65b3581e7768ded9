"""Property tests at volume: random valid problems across layouts, conflict
models, waiting, objectives and route caps, solved by every engine, every plan checked by the
validator; and each valid solution file corrupted field by field, each corruption rejected
(bad input or a violation) or, when it is harmless, accepted (``tests/fuzz_cases.py`` says
which is which).

Seeded (``derandomize=True``) and bounded: the fast tier runs a few examples; the ``slow``
profile many more. ``benchmarks/fuzz_long.py`` is the long run of the same checks.
"""

from __future__ import annotations

import copy
from collections import Counter

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.solvers import available_engines
from conftest import examples
from fuzz_cases import (
    CAPS,
    LAYOUTS,
    MODELS,
    OBJECTIVE_KINDS,
    Case,
    build_case,
    corruption_mismatches,
    corruptions,
    judge,
    plan_problems,
    run_engine,
    solution_doc,
)

ENGINES = [e for e in ("brute", "milp", "cpsat", "heuristic") if e in available_engines()]
FAST = settings(
    max_examples=examples(12),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
# the slow profile: 25 cases (the 10,000-instance run is benchmarks/fuzz_long.py); the suite stays under 10 min
LONG = settings(
    max_examples=examples(25),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@st.composite
def cases(draw, n_max: int = 5) -> Case:
    n = draw(st.integers(3, n_max))
    layout = draw(st.sampled_from(LAYOUTS))
    model = "none" if layout == "none" else draw(st.sampled_from(MODELS))
    return build_case(
        layout,
        n,
        draw(st.integers(1, min(3, n))),
        model,
        draw(st.booleans()),
        draw(st.booleans()),
        draw(st.sampled_from(["ca", "cua"])),
        draw(st.sampled_from(OBJECTIVE_KINDS)),
        draw(st.sampled_from(CAPS)),
        draw(st.integers(0, 2**31 - 1)),
    )


def _check_case(case: Case, pick: int) -> None:
    """Every engine's result validates; the solution file of one of them (``pick``) survives
    no corruption it should not."""
    plans = []
    for engine in ENGINES:
        result = run_engine(case, engine)
        if result is None:  # the engine does not take this request (e.g. brute, MP-CA with waiting)
            continue
        assert plan_problems(case, result) == [], (case.label(), engine, result)
        if result.plan is not None:
            plans.append(result)
    if plans:
        doc = solution_doc(case, plans[pick % len(plans)])
        checked, rejected, bad = corruption_mismatches(doc, case.problem)
        assert bad == [], (case.label(), bad[:10])
        assert checked > rejected > 0


@pytest.mark.slow
@FAST
@given(case=cases(), pick=st.integers(0, 3))
def test_every_engine_plan_validates_and_every_corruption_is_judged_right(case, pick):
    _check_case(case, pick)


@pytest.mark.slow
@LONG
@given(case=cases(n_max=6), pick=st.integers(0, 3))
def test_fuzz_long_profile(case, pick):
    _check_case(case, pick)


def test_corruptions_cover_every_route_field_and_claim():
    case = build_case("three_cell", 5, 2, "beam_pairs", False, False, "ca", "travel_time", None, 7)
    result = run_engine(case, ENGINES[-1])
    assert result is not None and result.plan is not None
    doc = solution_doc(case, result)
    names = [name for name, _, _ in corruptions(doc, case.problem)]
    kinds = Counter(kind for _, _, kind in corruptions(doc, case.problem))
    for k in range(len(doc["routes"])):
        for field in ("nodes", "arrival_s", "return_s", "robot"):
            assert any(name.startswith(f"routes[{k}].{field}") for name in names), (k, field)
    for claim in ("objective_s", "bound_s", "gap", "status", "travel_time_s", "makespan_s", "collisions"):
        assert any(claim in name for name in names), claim
    assert set(kinds) == {"input", "violation", "ok"} and min(kinds.values()) >= 10


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=6,
)


def _paths(value, prefix=()):
    """Every path into a JSON document (the embedded instance's nodes kept to the first one)."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value[:2]):
            yield from _paths(v, (*prefix, i))


@pytest.fixture(scope="module")
def valid_doc():
    case = build_case("three_cell", 5, 2, "beam_pairs", True, True, "ca", "weighted", 150.0, 3)
    result = run_engine(case, "cpsat" if "cpsat" in ENGINES else ENGINES[0])
    assert result is not None and result.plan is not None
    return solution_doc(case, result)


@pytest.mark.slow
@settings(
    max_examples=examples(150),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(data=st.data())
def test_any_value_anywhere_is_judged_never_a_crash(valid_doc, data):
    """Whatever JSON value replaces whatever field: bad input, a violation or valid — never
    another exception (exit 3 on the CLI)."""
    paths = list(_paths(valid_doc))
    path = data.draw(st.sampled_from(paths[1:]))
    doc = copy.deepcopy(valid_doc)
    target = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = data.draw(JSON_VALUES)
    kind, _ = judge(doc)
    assert kind in ("input", "violation", "ok")
