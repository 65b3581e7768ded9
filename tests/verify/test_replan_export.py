"""``replan`` → ``export``: a re-planned file becomes robot orders. ``export`` and ``report``
judge their input with the validator ``validate`` uses, so the README's own re-plan (which the
plain-plan validator refuses: its cancelled task is served by nobody) exports to orders that
pass the official VDA 5050 2.1.0 order schema."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from beamroute.cli import main
from beamroute.formats import read_solution
from beamroute.verify.files import file_violations
from beamroute.verify.plan_checks import validate

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = next(
    (
        p
        for p in (ROOT.parent / "shared", Path("/work/shared"))
        if (p / "standards" / "vda5050-2.1.0" / "order.schema").exists()
    ),
    ROOT.parent / "shared",
)
jsonschema = pytest.importorskip("jsonschema")


@pytest.fixture(scope="module")
def readme(tmp_path_factory) -> Path:
    """The README's commands: ``generate --scenario A --nodes 16 --robots 3 --seed 7``, ``solve
    --scheme ca``, ``replan plan.json --events examples/events.json -o new.json``."""
    d = tmp_path_factory.mktemp("readme")
    assert (
        main(
            ["generate", "--scenario", "A", "--nodes", "16", "--robots", "3", "--seed", "7", "-o", str(d / "inst.json")]
        )
        == 0
    )
    assert (
        main(["solve", str(d / "inst.json"), "--scheme", "ca", "--time-limit", "60", "--json", str(d / "plan.json")])
        == 0
    )
    assert (
        main(
            [
                "replan",
                str(d / "plan.json"),
                "--events",
                str(ROOT / "examples" / "events.json"),
                "-o",
                str(d / "new.json"),
            ]
        )
        == 0
    )
    return d


def _official():
    path = SCHEMA / "standards" / "vda5050-2.1.0" / "order.schema"
    if not path.exists():
        pytest.skip("../shared/standards/vda5050-2.1.0/order.schema not present")
    schema = json.loads(path.read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema, format_checker=cls.FORMAT_CHECKER)


@pytest.mark.slow
def test_the_readme_replan_exports_to_orders_that_pass_the_official_schema(readme, capsys):
    new = readme / "new.json"
    sol = read_solution(new)
    assert validate(sol.instance, sol.plan, sol.scheme) != []  # a plain plan's validator refuses it ...
    assert file_violations(sol) == []  # ... the one validator judges it as the re-plan it is
    assert main(["validate", str(new)]) == 0
    capsys.readouterr()
    assert main(["export", str(new), "--format", "vda5050", "-o", str(readme / "orders")]) == 0
    assert "wrote 3 VDA 5050 order(s)" in capsys.readouterr().out
    validator = _official()
    orders = sorted((readme / "orders").glob("*.json"))
    assert len(orders) == 3
    served: list[int] = []
    for f in orders:
        order = json.loads(f.read_text())
        errors = sorted(validator.iter_errors(order), key=str)
        assert not errors, f"{f.name}: {errors[0].message}"
        for node in order["nodes"]:
            for action in node["actions"]:
                served += [p["value"] for p in action.get("actionParameters", []) if p["key"] == "node"]
    cancelled = set(sol.data["history"][0]["cancelled"])
    assert cancelled and not cancelled & set(served)  # the cancelled task is nobody's order
    assert sorted(served) == sorted(v for r in sol.plan.routes for v in r)


@pytest.mark.slow
def test_the_readme_replan_exports_as_vrplib_and_shows_as_a_page(readme, capsys):
    new = readme / "new.json"
    assert main(["export", str(new), "--format", "vrplib", "-o", str(readme / "new.sol")]) == 0
    text = (readme / "new.sol").read_text()
    assert text.count("Route #") == 3
    assert main(["report", str(new), "-o", str(readme / "new.html")]) == 0
    assert (readme / "new.html").stat().st_size > 0


@pytest.mark.slow
def test_export_and_report_refuse_a_forged_replan(readme, tmp_path, capsys):
    doc = json.loads((readme / "new.json").read_text())
    route = next(r for r in doc["routes"] if len(r["nodes"]) > 1)
    route["arrival_s"][-1] -= 3.0
    doc["history"][-1]["routes"] = doc["routes"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["export", str(bad), "--format", "vda5050", "-o", str(tmp_path / "orders")]) == 1
    assert "cannot export an invalid plan" in capsys.readouterr().err
    assert not (tmp_path / "orders").exists()
    assert main(["report", str(bad), "-o", str(tmp_path / "bad.html")]) == 1
    assert "cannot show an invalid plan" in capsys.readouterr().err
