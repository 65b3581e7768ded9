"""Forged solution files through the CLI: bad input exit 2 in one line, a forged plan
or claim exit 1 naming every violation, ``evaluate``/``animate`` refusing an invalid plan."""

from __future__ import annotations

import json

import pytest

from beamroute import generate, solve
from beamroute.cli import main
from beamroute.evaluate import evaluate
from beamroute.formats import write_solution


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A solution file of an optimal MP-CA plan (8 nodes, 2 robots) as ``beamroute solve`` writes it."""
    inst = generate("A", 8, 2, seed=1)
    result = solve(inst, "ca", "cpsat", time_limit=30, seed=0)
    assert result.status.value == "optimal" and result.plan is not None
    path = tmp_path_factory.mktemp("forged") / "good.json"
    write_solution(path, inst, result, evaluate(inst, result.plan, seed=0))
    return path


def _write(tmp_path, good, edit=None, text_edit=None):
    doc = json.loads(good.read_text())
    if edit is not None:
        edit(doc)
    text = json.dumps(doc)
    if text_edit is not None:
        text = text_edit(text, doc)
    path = tmp_path / "forged.json"
    path.write_text(text)
    return path


def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def test_the_good_file_validates(good, capsys):
    code, out, _ = _run(["validate", str(good)], capsys)
    assert code == 0 and out.startswith("valid:") and "stated numbers match" in out


def _set_node(value):
    return lambda d: d["routes"][0]["nodes"].__setitem__(0, value)


def _drift(d):
    r = d["routes"][0]
    r["arrival_s"] = [t + 0.9e-6 * (q + 1) for q, t in enumerate(r["arrival_s"])]
    r["return_s"] += 0.9e-6 * (len(r["arrival_s"]) + 1)


@pytest.mark.parametrize(
    "name, edit, words",
    [
        ("drifting times", _drift, "off by 1.8e-06 s, tolerance 1e-06 s"),
        ("objective 1.0", lambda d: d.update(objective_s=1.0), "objective_s is 1 but the plan's travel_time is 43.54"),
        (
            "optimal with a gap",
            lambda d: d.update(bound_s=30.0, gap=(d["objective_s"] - 30.0) / d["objective_s"]),
            "status 'optimal' needs a gap of at most 1e-06",
        ),
        ("bound above objective", lambda d: d.update(bound_s=d["objective_s"] + 1.0), "a lower bound cannot be"),
        ("gap that does not follow", lambda d: d.update(gap=0.25), "gap is 0.25 but"),
        ("status infeasible with routes", lambda d: d.update(status="infeasible"), "says there is no plan"),
        ("travel time", lambda d: d.update(travel_time_s=1.0), "travel_time_s is 1 but"),
        ("makespan", lambda d: d.update(makespan_s=1.0), "makespan_s is 1 but"),
        (
            "collisions hidden",
            lambda d: d.update(collisions=[{"nodes": [1, 2], "robots": [1, 2], "overlap_s": 1.0}]),
            "collisions lists 1 collision(s) (1–2) but the plan has 0",
        ),
        (
            "node served twice",
            lambda d: d["routes"][0]["nodes"].__setitem__(0, d["routes"][1]["nodes"][0]),
            "coverage: node",
        ),
    ],
)
def test_forged_plans_and_claims_are_violations_exit_1(tmp_path, good, capsys, name, edit, words):
    code, out, err = _run(["validate", str(_write(tmp_path, good, edit))], capsys)
    assert code == 1 and err == "", name
    assert words in out and out.strip().splitlines()[-1].endswith("violation(s)"), out


def test_every_violation_is_listed(tmp_path, good, capsys):
    def many(d):
        d.update(objective_s=1.0, bound_s=2.0, gap=0.5, makespan_s=3.0)
        _drift(d)

    code, out, _ = _run(["validate", str(_write(tmp_path, good, many))], capsys)
    lines = out.strip().splitlines()
    assert code == 1 and sum(ln.startswith("claim:") for ln in lines) == 4
    assert sum(ln.startswith("timing:") for ln in lines) >= 2 and lines[-1] == f"{len(lines) - 1} violation(s)"


def _nan_time(text, doc):
    return text.replace(json.dumps(doc["routes"][0]["arrival_s"][1]), "NaN", 1)


def _huge(text, doc):
    return text.replace('"robots": 2', '"robots": 2' + "0" * 400, 1)


def _deep(text, doc):
    return text[:-1] + ', "note": ' + "[" * 5000 + "]" * 5000 + "}"


@pytest.mark.parametrize(
    "name, edit, text_edit, field",
    [
        ("NaN time", None, _nan_time, "routes[0].arrival_s[1]"),
        (
            "Infinity return",
            None,
            lambda t, d: t.replace(json.dumps(d["routes"][1]["return_s"]), "Infinity", 1),
            "routes[1].return_s",
        ),
        ("float node", _set_node(1.9), None, "routes[0].nodes[0]"),
        ("integral float node", _set_node(2.0), None, "routes[0].nodes[0]"),
        ("string node", _set_node("6"), None, "routes[0].nodes[0]"),
        ("bool node", _set_node(True), None, "routes[0].nodes[0]"),
        ("node out of range", _set_node(9), None, "routes[0].nodes[0]"),
        ("depot as a node", _set_node(0), None, "routes[0].nodes[0]"),
        ("robot out of range", lambda d: d["routes"][0].update(robot=7), None, "routes[0].robot"),
        ("robot twice", lambda d: d["routes"][1].update(robot=1), None, "routes[1].robot"),
        ("time as a string", lambda d: d["routes"][0].update(return_s="27.9"), None, "routes[0].return_s"),
        ("objective as a string", lambda d: d.update(objective_s="43"), None, "objective_s"),
        ("unknown status", lambda d: d.update(status="great"), None, "status"),
        ("huge integer", None, _huge, "instance.robots"),
        ("deep nesting", None, _deep, "<file>"),
        (
            "NaN in the instance",
            None,
            lambda t, d: t.replace('"speed_mps": 5.0', '"speed_mps": NaN', 1),
            "instance.speed_mps",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, good, capsys, name, edit, text_edit, field):
    path = _write(tmp_path, good, edit, text_edit)
    for command in ("validate", "evaluate"):
        code, out, err = _run([command, str(path)], capsys)
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, (name, command, err)
        assert lines[0].startswith(f"error: instance field '{field}'"), (name, lines[0])


def test_evaluate_and_animate_refuse_an_invalid_plan_with_the_validators_words(tmp_path, good, capsys):
    path = _write(tmp_path, good, lambda d: d.update(objective_s=1.0))
    gif = tmp_path / "x.gif"
    for argv in (
        ["evaluate", str(path)],
        ["animate", str(path), "-o", str(gif)],
        ["animate", str(good), "--compare", str(path), "-o", str(gif)],
    ):
        code, out, err = _run(argv, capsys)
        lines = err.strip().splitlines()
        assert code == 1 and len(lines) == 1, (argv, err)
        assert "cannot" in lines[0] and "invalid plan" in lines[0] and "objective_s is 1 but" in lines[0]
    assert not gif.exists()
    code, out, _ = _run(["evaluate", str(good)], capsys)
    assert code == 0 and out.startswith("collisions 0")
