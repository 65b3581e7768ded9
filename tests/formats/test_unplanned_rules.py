"""Fields of planning rules beamroute does not plan yet are refused, never ignored: a run that
dropped a charger or a battery would report success on a plan that breaks it."""

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import beamroute as br
from beamroute.cli import main
from beamroute.errors import BeamrouteError
from beamroute.formats import instance_from_dict, instance_to_dict
from beamroute.formats.instance_json import UNPLANNED_RULES
from conftest import examples

BASE = instance_to_dict(br.generate("A", nodes=5, robots=2, seed=2))
WHERE = {
    "chargers": "instance",
    "robot_defaults": "instance",
    "battery": "fleet",
}


def _with(key: str, value: object) -> dict:
    doc = json.loads(json.dumps(BASE))
    if WHERE[key] == "instance":
        doc[key] = value
    elif WHERE[key] == "nodes":
        doc["nodes"][3][key] = value
    else:
        doc["fleet"] = [{"speed_mps": 2.0}, {"speed_mps": 2.0, key: value}]
    return doc


def test_every_rule_field_has_a_place():
    assert set(WHERE) == set(UNPLANNED_RULES)


@given(
    key=st.sampled_from(sorted(UNPLANNED_RULES)),
    value=st.one_of(
        st.just(True),
        st.integers(0, 9),
        st.lists(st.integers(1, 5), max_size=3),
        st.fixed_dictionaries({"capacity_wh": st.floats(1, 100)}),
    ),
)
@settings(max_examples=examples(40), deadline=None)
def test_a_rule_field_is_refused_naming_its_path(key, value):
    with pytest.raises(BeamrouteError) as exc:
        instance_from_dict(_with(key, value))
    field = {"instance": key, "nodes": f"nodes[3].{key}", "fleet": f"fleet[1].{key}"}[WHERE[key]]
    assert exc.value.field == field and "remove the field" in str(exc.value)


def test_the_cli_exits_2_on_a_charger_before_solving(tmp_path, capsys):
    f = tmp_path / "chargers.json"
    f.write_text(json.dumps(_with("chargers", [{"at_node": 1, "rate_w": 500, "capacity": 1}])))
    assert main(["solve", str(f), "--solver", "heuristic", "--time-limit", "0.2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'chargers'" in err[0] and "Traceback" not in err[0]
