"""Task names: kept by the instance format, through re-plans, and shown to people.

A name is a label (``nodes[k].name``): the data stay node numbers, so two tasks may share one,
and a name reaches every place a person reads a plan — the solution's ``route_names``, the plan
page, the VDA 5050 orders — escaped where it is HTML.
"""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import generate
from beamroute.cli import main
from beamroute.feasibility import subinstance
from beamroute.formats import instance_from_dict, instance_to_dict, read_solution, write_solution
from beamroute.formats.export import vda5050_orders
from beamroute.instance import InstanceError
from beamroute.operations.events import EventError, apply_to_instance, events_from_dict
from beamroute.plotting.page import PlanView
from beamroute.plotting.page_html import plan_page
from beamroute.solvers import solve

NAMES = ("press-2 <b>", "", "dock A")


def _named(names=NAMES, seed=1):
    inst = generate("A", len(names), 2, seed=seed)
    return inst.replace(task_names=tuple(names))


def test_names_round_trip_through_the_instance_file():
    inst = _named()
    doc = instance_to_dict(inst)
    assert [node.get("name") for node in doc["nodes"]] == ["press-2 <b>", None, "dock A"]  # "" is not written
    back = instance_from_dict(json.loads(json.dumps(doc)))
    assert back.task_names == NAMES
    assert [back.task_label(v) for v in (1, 2, 3)] == ["press-2 <b>", "", "dock A"]
    assert "name" not in instance_to_dict(generate("A", 3, 2, seed=1))["nodes"][0]  # unnamed: as before
    assert _named(("", "", "")).task_names is None


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.text(
            alphabet=st.characters(min_codepoint=32, max_codepoint=0x2FFF, blacklist_categories=("Cs",)).filter(
                lambda c: not 127 <= ord(c) < 160
            ),
            max_size=12,
        ),
        min_size=3,
        max_size=3,
    )
)
def test_any_printable_names_survive_the_file(names):
    inst = _named(tuple(names))
    back = instance_from_dict(json.loads(json.dumps(instance_to_dict(inst))))
    assert (back.task_names or ("",) * 3) == tuple(names)


@pytest.mark.parametrize(
    ("name", "field", "words"),
    [
        (7, "nodes[1].name", "expected a string"),
        ("a\nb", "nodes[1].name", "control character"),
        ("x" * 201, "nodes[1].name", "at most 200"),
    ],
)
def test_bad_names_are_bad_input_naming_the_node(tmp_path, capsys, name, field, words):
    doc = instance_to_dict(generate("A", 3, 2, seed=1))
    doc["nodes"][1]["name"] = name
    with pytest.raises(InstanceError) as err:
        instance_from_dict(doc)
    assert err.value.field == field and words in err.value.reason
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    assert main(["solve", str(path), "--solver", "brute", "-q"]) == 2
    out = capsys.readouterr().err
    assert field in out and words in out and "Traceback" not in out and out.count("\n") == 1


def test_a_sub_instance_keeps_the_names_of_its_nodes():
    sub = subinstance(_named(), [3, 1])
    assert sub.task_names == ("dock A", "press-2 <b>")


def test_a_new_task_event_names_the_new_node_and_a_bad_name_is_refused():
    inst = _named()
    events = events_from_dict(
        {
            "format": "beamroute.events/1",
            "events": [{"at_s": 3, "type": "new_task", "at_node": 1, "name": "rush order 7"}],
        }
    )
    grown = apply_to_instance(inst, events)
    assert grown.task_names == (*NAMES, "rush order 7")
    with pytest.raises(EventError) as err:
        events_from_dict(
            {"format": "beamroute.events/1", "events": [{"at_s": 3, "type": "new_task", "at_node": 1, "name": ["x"]}]}
        )
    assert err.value.field == "events[0].name"


def test_solution_page_and_orders_show_the_names(tmp_path):
    inst = _named()
    res = solve(inst, "ca", "brute")
    path = write_solution(tmp_path / "s.json", inst, res)
    doc = json.loads(path.read_text())
    labels = {v: inst.task_label(v) for v in (1, 2, 3)}
    assert doc["route_names"] == [[labels[v] for v in r["nodes"]] for r in doc["routes"]]
    assert read_solution(path).instance.task_names == NAMES
    assert "route_names" not in json.loads(
        write_solution(tmp_path / "u.json", generate("A", 3, 2, seed=1), res).read_text()
    )
    page = plan_page(inst, [PlanView("MP-CA", res.plan)])
    assert "press-2 &lt;b&gt;" in page and "press-2 <b>" not in page  # escaped: hover texts and table are HTML
    assert "<th>task</th>" in page and "dock A" in page
    actions = {
        int(next(p["value"] for p in a["actionParameters"] if p["key"] == "node")): a
        for o in vda5050_orders(inst, res.plan)
        for node in o["nodes"]
        for a in node["actions"]
    }
    assert {v: {p["key"]: p["value"] for p in a["actionParameters"]}.get("task") for v, a in actions.items()} == {
        1: "press-2 <b>",
        2: None,
        3: "dock A",
    }
    assert "(dock A)" in actions[3]["actionDescription"]


def test_replan_keeps_the_names_and_names_the_new_task(tmp_path):
    inst = _named()
    sol = write_solution(tmp_path / "s.json", inst, solve(inst, "ca", "brute"))
    events = tmp_path / "e.json"
    events.write_text(
        json.dumps(
            {
                "format": "beamroute.events/1",
                "events": [{"at_s": 3, "type": "new_task", "at_node": 2, "service_s": 4, "name": "rush order 7"}],
            }
        )
    )
    out = tmp_path / "r.json"
    assert main(["replan", str(sol), "-e", str(events), "-o", str(out), "--solver", "brute"]) == 0
    doc = json.loads(out.read_text())
    assert [node.get("name", "") for node in doc["instance"]["nodes"]] == [*NAMES, "rush order 7"]
    served = sorted(name for route in doc["route_names"] for name in route)
    assert served == sorted(["press-2 <b>", "", "dock A", "rush order 7"])
    assert main(["validate", str(out)]) == 0


def test_a_matrix_floor_with_a_header_names_its_tasks(tmp_path):
    csv = tmp_path / "m.csv"
    csv.write_text(",dock,press,oven\ndock,0,5,7\npress,5,0,3\noven,7,3,0\n")
    out = tmp_path / "i.json"
    assert main(["generate", "--floor", str(csv), "--tasks", "press,oven", "--robots", "1", "-o", str(out)]) == 0
    inst = instance_from_dict(json.loads(out.read_text()))
    assert inst.task_names == ("press", "oven")
    plain = tmp_path / "p.csv"
    plain.write_text("0,5,7\n5,0,3\n7,3,0\n")
    assert main(["generate", "--floor", str(plain), "--tasks", "1,2", "--robots", "1", "-o", str(out)]) == 0
    assert instance_from_dict(json.loads(out.read_text())).task_names is None  # rows 0, 1, 2: no names
