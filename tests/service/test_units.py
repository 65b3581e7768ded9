"""The service's parts that need no server: settings and tokens, the store's transactions and
recovery, names, the models against the file formats, the command line's refusals."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from beamroute.service.config import ConfigError, ServiceConfig, is_loopback, read_tokens
from beamroute.service.names import NameError_, resolve_events, serials_for, task_names
from beamroute.service.store import Store

ROOT = Path(__file__).resolve().parents[2]


def test_tokens_and_loopback(tmp_path):
    f = tmp_path / "t"
    f.write_text("# comment\n\n" + "a" * 20 + "\n" + "b" * 32 + "\n")
    assert read_tokens(f) == ("a" * 20, "b" * 32)
    f.write_text("short\n")
    with pytest.raises(ConfigError, match="token 1 is shorter"):
        read_tokens(f)
    f.write_text("# nothing\n")
    with pytest.raises(ConfigError, match="no token"):
        read_tokens(f)
    with pytest.raises(ConfigError, match="cannot read"):
        read_tokens(tmp_path / "missing")
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.4") and not is_loopback("example.org")
    with pytest.raises(ConfigError, match="--token-file"):
        ServiceConfig(host="0.0.0.0").checked()
    f.write_text("c" * 16 + "\n")
    assert ServiceConfig(host="0.0.0.0", token_file=str(f)).checked().tokens == ("c" * 16,)
    with pytest.raises(ConfigError, match="--workers"):
        ServiceConfig(workers=0).checked()
    cfg = ServiceConfig(db="x.sqlite", workers=3, token_file=str(f))
    assert json.loads(cfg.to_json())["workers"] == 3 and "tokens" not in json.loads(cfg.to_json())


def test_store_transactions_and_recovery(tmp_path):
    db = tmp_path / "s.sqlite"
    s = Store(db)
    s.add_plan("p1", "one", {"instance": {}}, ["r1"], ["a", None])
    s.add_plan("p2", "two", {"instance": {}}, ["r1"], [])
    s.set_state("p1", "running")
    assert s.put_first("p1", '{"a": 1}', "feasible", 10.0, None)
    assert s.put_first("p1", '{"a": 2}', "feasible", 9.0, None)  # a better plan so far replaces it
    s.set_state("p1", "done")
    s.add_revision("p1", 1, '{"b": 1}', "feasible", 8.0, 0.1, '{"events": []}', '{"events": ["x"]}', ["a", None, "c"])
    assert not s.put_first("p1", '{"a": 3}', "feasible", 1.0, None)  # never under a re-plan
    with pytest.raises(sqlite3.IntegrityError):  # the same revision twice: neither row of the second is kept
        s.add_revision("p1", 1, '{"c": 1}', "feasible", 7.0, 0.1, "{}", "{}")
    assert [r["revision"] for r in s.revisions("p1")] == [0, 1]
    assert s.revisions("p1")[1]["events"] == {"events": ["x"]}
    s.set_state("p2", "running")
    s.close()
    s = Store(db)  # a restart
    assert s.recover() == ["p2"]
    assert s.plan("p2").state == "stopped" and "before this plan had a solution" in s.plan("p2").message
    assert s.plan("p1").state == "done" and s.latest("p1").solution == '{"b": 1}'
    assert s.revision("p1", 0).solution == '{"a": 2}' and s.plan_head("p1").tasks == ["a", None, "c"]
    assert s.counts_by_state()["stopped"] == 1 and s.count_plans() == 2
    s.put_orders("p1", 1, ["r1"], '[{"orderId": "x"}]')
    assert s.orders("p1", 1, ["r1"]) == '[{"orderId": "x"}]' and s.orders("p1", 1, ["r2"]) is None
    s.close()


def test_serials_and_names():
    inst = {"robots": 2, "nodes": [{"name": "pick_a1"}, {}, {"name": "dock"}]}
    assert serials_for(inst, None) == ["robot1", "robot2"]
    assert serials_for({**inst, "fleet": [{"name": "AGV-1"}, {"name": "AGV-2"}]}, None) == ["AGV-1", "AGV-2"]
    assert serials_for(inst, [{"serial": "S1"}, {}]) == ["S1", "robot2"]
    with pytest.raises(NameError_, match=r"fleet\[1\].serial.*twice"):
        serials_for(inst, [{"serial": "S1"}, {"serial": "S1"}])
    with pytest.raises(NameError_, match=r"fleet\[0\].serial"):
        serials_for(inst, [{"serial": "a/b"}, {}])
    with pytest.raises(NameError_, match="'fleet'"):
        serials_for(inst, [{}])
    names = task_names(inst)
    assert names == {"pick_a1": 1, "dock": 3}
    doc = {
        "format": "beamroute.events/1",
        "events": [
            {"at_s": 10, "type": "robot_down", "robot": "S2"},
            {"at_s": 10, "type": "new_task", "xy_m": [1, 2], "name": "late_order"},
            {"at_s": 20, "type": "cancel_task", "node": "late_order"},
            {"at_s": 10, "type": "window", "node": "dock", "window_s": [0, 50]},
        ],
    }
    out = resolve_events(doc, ["S1", "S2"], names, 3)
    assert [e.get("robot") for e in out["events"]] == [2, None, None, None]
    assert out["events"][2]["node"] == 4 and out["events"][3]["node"] == 3
    assert doc["events"][0]["robot"] == "S2"  # the posted document is kept as posted
    with pytest.raises(NameError_, match=r"events\[0\].robot.*S9"):
        resolve_events({"events": [{"at_s": 1, "type": "delay", "robot": "S9", "delay_s": 1}]}, ["S1"], {}, 3)
    with pytest.raises(NameError_, match=r"events\[0\].node"):
        resolve_events({"events": [{"at_s": 1, "type": "cancel_task", "node": "nope"}]}, ["S1"], names, 3)
    plain = {"events": [{"at_s": 1, "type": "cancel_task", "node": 2}]}
    assert resolve_events(plain, ["S1"], names, 3) is plain


def test_models_read_the_formats():
    pytest.importorskip("pydantic")
    from beamroute.service.models import EventsDoc, InstanceDoc, SolutionDoc

    instances = [*(ROOT / "docs" / "examples").glob("*.json"), *(ROOT / "examples").glob("*.json")]
    seen = {"instance": 0, "solution": 0, "events": 0}
    for path in instances + sorted((ROOT / "tests" / "golden").rglob("*.json"))[:40]:
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            continue
        fmt = str(data.get("format", ""))
        if fmt == "beamroute.instance/1":
            InstanceDoc.model_validate(data)
            seen["instance"] += 1
        elif fmt == "beamroute.solution/1":
            SolutionDoc.model_validate(data)
            InstanceDoc.model_validate(data["instance"])
            seen["solution"] += 1
        elif fmt == "beamroute.events/1":
            EventsDoc.model_validate(data)
            seen["events"] += 1
    assert seen["instance"] and seen["events"], seen


def test_the_command_line_does_not_import_the_web_stack():
    # loading the serve command (not only the CLI) imports no web stack; pydantic is typer's own
    code = (
        "import sys, beamroute.cli.serve, beamroute.cli; "
        "assert 'serve' in [c.name for c in beamroute.cli.app.registered_commands]; "
        "bad = [m for m in ('fastapi', 'uvicorn', 'starlette') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_serve_refuses_an_open_host_without_tokens(tmp_path):
    got = subprocess.run(
        [sys.executable, "-m", "beamroute", "serve", "--host", "0.0.0.0", "--db", str(tmp_path / "x.sqlite")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert got.returncode == 2 and got.stderr.count("\n") == 1 and "--token-file" in got.stderr
    assert not (tmp_path / "x.sqlite").exists()


def _floor() -> dict:
    from beamroute.formats import instance_to_dict
    from beamroute.formats.floor_instance import floor_instance
    from beamroute.formats.floors import read_floor

    return instance_to_dict(
        floor_instance(read_floor(ROOT / "examples" / "floor_rmf.yaml"), 2, tasks=["pick_a1", "pick_b2", "dock_in"])
    )


TASKS_CSV = """name,station,window_open_s,window_close_s,service_s,penalty_s
order-17 line 1,pick_a2,0,200,20,
order-17 line 2,pick_c1,0,250,15,2
order-18,dock_out,20,280,30,
"""


def test_a_task_list_onto_a_floor():
    from beamroute.formats import instance_from_dict
    from beamroute.service.names import TaskListError, apply_tasks, parse_tasks_csv, task_list

    floor = _floor()
    rows = parse_tasks_csv(TASKS_CSV)
    assert rows[1] == {
        "name": "order-17 line 2",
        "station": "pick_c1",
        "window_s": [0.0, 250.0],
        "service_s": 15.0,
        "penalty_s": 2.0,
    }
    inst = apply_tasks(floor, rows)
    assert task_list(inst) == ["order-17 line 1", "order-17 line 2", "order-18"]
    assert [n["vertex"] for n in inst["nodes"]] == ["pick_a2", "pick_c1", "dock_out"]
    got = instance_from_dict(inst)  # the library reads it as any instance
    assert got.n == 3 and got.late_weight is not None and float(got.late_weight[1]) == 2.0
    with pytest.raises(TaskListError, match=r"tasks_csv\[0\].window_open_s"):
        parse_tasks_csv("name,station,window_open_s,window_close_s,service_s\na,pick_a1,soon,5,1\n")
    with pytest.raises(TaskListError, match="unknown column"):
        parse_tasks_csv("name,where\na,b\n")
    with pytest.raises(TaskListError, match=r"tasks\[1\].name.*twice"):
        apply_tasks(floor, rows[:1] * 2)
    plain = {"nodes": [], "travel": None}
    with pytest.raises(TaskListError, match="lane graph"):
        apply_tasks(plain, rows[:1])
