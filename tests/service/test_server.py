"""``beamroute serve`` for real: uvicorn in a subprocess on a free loopback port, httpx."""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import pytest

from beamroute.formats.solution_json import solution_from_dict
from beamroute.verify.files import file_violations

from .conftest import ROOT, Server, small_instance, start_server, validate_file, wait_plan

#: examples per operation of the schemathesis test (BEAMROUTE_SCHEMA_EXAMPLES=40 for a longer hunt)
EXAMPLES = int(os.environ.get("BEAMROUTE_SCHEMA_EXAMPLES", "6"))
SCHEMA = ROOT.parent / "shared" / "standards" / "vda5050-2.1.0" / "order.schema"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):
    srv = start_server(
        tmp_path_factory.mktemp("serve"),
        workers=2,
        extra=("--max-jobs", "6", "--max-nodes", "300", "--max-body-bytes", str(2 * 2**20), "--max-time-limit", "120"),
    )
    yield srv
    srv.kill(15)


def _valid(solution: dict) -> list:
    return file_violations(solution_from_dict(solution))


@pytest.mark.slow  # a real server: ~15 s of start-up and a solve
def test_smoke_health_token_plan(server: Server):
    """The quick one: health, 401 without a token, a small plan solved and valid."""
    with server.client(token=None) as anon:
        assert anon.get("/health").status_code == 200
        for path in ("/v1/plans", "/v1/plans/x", "/v1/validate"):
            r = anon.get(path) if path != "/v1/validate" else anon.post(path, json={})
            assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
            assert r.json()["message"].startswith("a valid bearer token")
        assert anon.get("/v1/plans", headers={"Authorization": "Bearer wrong-token-0123456789"}).status_code == 401
        assert "/v1/plans/{plan_id}/events" in anon.get("/openapi.json").json()["paths"]
    with server.client() as c:
        r = c.post(
            "/v1/plans", json={"instance": small_instance(10), "scheme": "ca", "time_limit_s": 1, "name": "smoke"}
        )
        assert r.status_code == 202 and r.json()["state"] == "queued"
        got = wait_plan(c, r.json()["id"])
        assert got["state"] == "done" and got["revision"] == 0 and got["name"] == "smoke"
        assert got["solution"]["status"] in ("optimal", "feasible") and _valid(got["solution"]) == []
        assert c.get("/v1/plans/nope").status_code == 404


def _named(n: int) -> dict:
    inst = small_instance(n, robots=3, seed=3)
    for k, node in enumerate(inst["nodes"]):
        node["name"] = f"station_{k + 1}"
    return inst


@pytest.mark.slow
def test_replan_by_names_orders_and_revisions(server: Server, tmp_path: Path):
    jsonschema = pytest.importorskip("jsonschema")
    with server.client() as c:
        r = c.post(
            "/v1/plans",
            json={
                "instance": _named(20),
                "scheme": "ca",
                "solver": "heuristic",
                "time_limit_s": 1,
                "fleet": [{"serial": "AGV-1"}, {"serial": "AGV-2"}, {"serial": "AGV-3"}],
            },
        )
        pid = r.json()["id"]
        first = wait_plan(c, pid)
        assert first["serials"] == ["AGV-1", "AGV-2", "AGV-3"]
        assert validate_file(tmp_path, first["solution"]).returncode == 0
        at = 0.35 * max(rt["return_s"] for rt in first["solution"]["routes"])
        events = {
            "format": "beamroute.events/1",
            "events": [
                {"at_s": at, "type": "robot_down", "robot": "AGV-2"},
                {
                    "at_s": at,
                    "type": "new_task",
                    "xy_m": first["solution"]["instance"]["nodes"][0]["xy_m"],
                    "service_s": 5.0,
                    "name": "rush_order",
                },
            ],
        }
        r = c.post(f"/v1/plans/{pid}/events", json=events)
        assert r.status_code == 201, r.text
        rev = r.json()
        assert rev["revision"] == 1
        sol = rev["solution"]
        assert validate_file(tmp_path, sol).returncode == 0
        for robot in sol["history"][-1]["robots"]:  # the frozen services kept exactly
            k = robot["robot"] - 1
            old = first["solution"]["routes"][k]
            assert (
                sol["routes"][k]["nodes"][: len(robot["frozen"])]
                == robot["frozen"]
                == old["nodes"][: len(robot["frozen"])]
            )
        tasks = c.get(f"/v1/plans/{pid}").json()["tasks"]
        assert tasks[-1] == "rush_order" and tasks[0] == "station_1" and len(tasks) == 21
        # a later event names the new task and a robot
        r = c.post(
            f"/v1/plans/{pid}/events",
            json={
                "format": "beamroute.events/1",
                "events": [
                    {"at_s": at + 1, "type": "delay", "robot": "AGV-1", "delay_s": 3},
                    {"at_s": at + 1, "type": "window", "node": "rush_order", "window_s": [0, 3000]},
                ],
            },
        )
        assert r.status_code == 201 and r.json()["revision"] == 2
        assert c.get(f"/v1/plans/{pid}").json()["revision"] == 2
        revs = c.get(f"/v1/plans/{pid}/revisions").json()["revisions"]
        assert [v["revision"] for v in revs] == [0, 1, 2] and revs[1]["events"]["events"][0]["robot"] == "AGV-2"
        # bad events: 422 naming the field, nothing stored
        for bad, where in (
            ({"at_s": at + 2, "type": "delay", "robot": "AGV-9", "delay_s": 1}, "robot"),
            ({"at_s": at + 2, "type": "cancel_task", "node": "nowhere"}, "node"),
            ({"at_s": at + 2, "type": "delay", "robot": 2}, "delay_s"),
            ({"at_s": 1.0, "type": "delay", "robot": 1, "delay_s": 1}, "at_s"),
        ):
            r = c.post(f"/v1/plans/{pid}/events", json={"format": "beamroute.events/1", "events": [bad]})
            assert r.status_code == 422, r.text
            assert "\n" not in r.json()["message"] and where in json.dumps(r.json()["detail"])
        assert len(c.get(f"/v1/plans/{pid}/revisions").json()["revisions"]) == 3
        # orders: valid VDA 5050, one orderId per robot for every revision, orderUpdateId = revision
        o2 = c.get(f"/v1/plans/{pid}/orders", params={"format": "vda5050"}).json()
        o0 = c.get(f"/v1/plans/{pid}/orders", params={"format": "vda5050", "revision": 0}).json()
        assert o2["revision"] == 2 and [o["serialNumber"] for o in o2["orders"]] == ["AGV-1", "AGV-2", "AGV-3"]
        assert [o["orderId"] for o in o2["orders"]] == [o["orderId"] for o in o0["orders"]]
        assert {o["orderUpdateId"] for o in o2["orders"]} == {2} and {o["orderUpdateId"] for o in o0["orders"]} == {0}
        if SCHEMA.exists():
            schema = json.loads(SCHEMA.read_text())
            for o in o2["orders"] + o0["orders"]:
                jsonschema.validate(o, schema)
        assert c.get(f"/v1/plans/{pid}/orders", params={"serials": "a,b"}).status_code == 422
        assert c.get(f"/v1/plans/{pid}/orders", params={"format": "csv"}).status_code == 422


@pytest.mark.slow
def test_bad_input_is_one_line_naming_the_field_and_stores_nothing(server: Server):
    with server.client() as c:
        before = len(c.get("/v1/plans").json()["plans"])
        inst = small_instance(8)
        cases = []
        reversed_window = json.loads(json.dumps(inst))
        reversed_window["nodes"][3]["window_s"] = [50, 10]
        cases.append(({"instance": reversed_window, "scheme": "ca"}, ["instance", "nodes", 3, "window_s"]))
        no_speed = {k: v for k, v in inst.items() if k != "speed_mps"}
        cases.append(({"instance": no_speed, "scheme": "ca"}, ["instance", "speed_mps"]))
        cases.append(({"instance": inst, "scheme": "xx"}, ["scheme"]))
        cases.append(({"instance": inst, "scheme": "ca", "time_limit_s": 1000}, ["time_limit_s"]))
        cases.append(
            ({"instance": small_instance(8) | {"nodes": inst["nodes"] * 40}, "scheme": "ca"}, ["instance", "nodes"])
        )
        cases.append(({"instance": inst | {"robots": 0}, "scheme": "ca"}, ["instance", "robots"]))
        for body, loc in cases:
            r = c.post("/v1/plans", json=body)
            assert r.status_code == 422, (loc, r.text)
            got = r.json()
            assert "\n" not in got["message"] and "Traceback" not in r.text
            assert got["detail"][0]["loc"][1 : 1 + len(loc)] == loc, (loc, got)
        r = c.post("/v1/plans", content=b"{not json", headers={"content-type": "application/json"})
        assert r.status_code == 422 and "Traceback" not in r.text
        r = c.post("/v1/plans", content=b"x" * (3 * 2**20), headers={"content-type": "application/json"})
        assert r.status_code == 413
        assert len(c.get("/v1/plans").json()["plans"]) == before


@pytest.mark.slow
def test_stop_keeps_the_best_plan_and_a_full_queue_is_429(server: Server):
    with server.client() as c:
        inst = small_instance(60, robots=4, seed=5)
        pid = c.post(
            "/v1/plans", json={"instance": inst, "scheme": "ca", "solver": "auto", "time_limit_s": 100}
        ).json()["id"]
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:  # the best plan so far shows while it runs
            got = c.get(f"/v1/plans/{pid}").json()
            if got["state"] == "running" and got["solution"] is not None:
                break
            time.sleep(0.1)
        assert got["state"] == "running" and got["revision"] == 0 and _valid(got["solution"]) == []
        # an event on a running plan stops its solve and re-plans its best plan so far
        ev = c.post(
            f"/v1/plans/{pid}/events",
            json={"format": "beamroute.events/1", "events": [{"at_s": 1, "type": "delay", "robot": 1, "delay_s": 1}]},
        )
        assert ev.status_code == 201 and ev.json()["revision"] == 1, ev.text
        stopped = c.get(f"/v1/plans/{pid}").json()
        assert stopped["state"] == "stopped" and stopped["revision"] == 1
        assert c.get(f"/v1/plans/{pid}/revisions/0").json()["solution"] == ev.json()["solution"]["original"]
        pid = c.post(
            "/v1/plans", json={"instance": inst, "scheme": "ca", "solver": "auto", "time_limit_s": 100}
        ).json()["id"]
        time.sleep(0.5)
        others = [c.post("/v1/plans", json={"instance": inst, "scheme": "ca", "time_limit_s": 100}) for _ in range(6)]
        assert [r.status_code for r in others[:5]] == [202] * 5
        assert others[5].status_code == 429 and int(others[5].headers["retry-after"]) >= 1
        clock = time.monotonic()
        r = c.delete(f"/v1/plans/{pid}")
        assert r.status_code == 200 and r.json()["state"] in ("stopped", "running")  # running: still winding up
        got = wait_plan(c, pid, timeout=30)
        assert time.monotonic() - clock < 30  # long before its 100 s time limit
        assert got["state"] == "stopped" and got["solution"] is not None and _valid(got["solution"]) == []
        for r in others[:5]:
            assert c.delete(f"/v1/plans/{r.json()['id']}").status_code == 200
        for r in others[:5]:  # a solve interrupted in a phase without stop checks ends a little later
            assert wait_plan(c, r.json()["id"], timeout=30)["state"] == "stopped"
        assert (
            c.post(
                f"/v1/plans/{pid}/events",
                json={
                    "format": "beamroute.events/1",
                    "events": [{"at_s": 1, "type": "delay", "robot": 1, "delay_s": 1}],
                },
            ).status_code
            == 201
        )  # a stopped plan re-plans
        metrics = c.get("/metrics").text
        assert 'beamroute_plans{state="stopped"}' in metrics and "beamroute_replan_seconds_count" in metrics
        assert "beamroute_jobs_rejected_total 1" in metrics


@pytest.mark.slow
def test_stream_pushes_plans_and_revisions(server: Server):
    with server.client() as c:
        pid = c.post("/v1/plans", json={"instance": small_instance(10), "scheme": "cua", "time_limit_s": 1}).json()[
            "id"
        ]
        seen: list[tuple[str, dict]] = []

        def listen() -> None:
            with server.client() as s, s.stream("GET", f"/v1/plans/{pid}/stream", params={"max_events": 30}) as r:
                event = None
                for line in r.iter_lines():
                    if line.startswith("event: "):
                        event = line[7:]
                    elif line.startswith("data: "):
                        seen.append((event or "", json.loads(line[6:])))
                        if event == "revision":
                            return

        t = threading.Thread(target=listen, daemon=True)
        t.start()
        first = wait_plan(c, pid)
        r = c.post(
            f"/v1/plans/{pid}/events",
            json={"format": "beamroute.events/1", "events": [{"at_s": 1.0, "type": "delay", "robot": 1, "delay_s": 2}]},
        )
        assert r.status_code == 201, r.text
        t.join(30)
        kinds = [k for k, _ in seen]
        assert kinds[0] == "plan" and "revision" in kinds, kinds
        assert seen[-1][1]["revision"] == 1 and seen[-1][1]["solution"]["history"][-1]["at_s"] == 1.0
        assert any(k in ("state", "plan") and d.get("state") == "done" for k, d in seen) or first["state"] == "done"


@pytest.mark.slow
def test_twenty_plans_at_once_all_valid(server: Server):
    with server.client() as c:
        clock = time.monotonic()
        ids, errs = [], []

        def post(seed: int) -> None:
            r = c.post(
                "/v1/plans",
                json={
                    "instance": small_instance(10, seed=seed),
                    "scheme": "ca",
                    "solver": "heuristic",
                    "time_limit_s": 0.3,
                },
            )
            (ids if r.status_code == 202 else errs).append(r.json().get("id", r.text))

        # the shared server takes 6 at once (--max-jobs 6): post in waves, as a client told 429 would
        for wave in range(0, 20, 5):
            threads = [threading.Thread(target=post, args=(s,)) for s in range(wave, wave + 5)]
            for th in threads:
                th.start()
            for th in threads:
                th.join()
            for pid in ids[wave:]:
                wait_plan(c, pid)
        assert not errs and len(ids) == 20
        for pid in ids:
            got = c.get(f"/v1/plans/{pid}").json()
            assert got["state"] == "done" and _valid(got["solution"]) == []
        assert time.monotonic() - clock < 60


@pytest.mark.slow
def test_validate_and_explain(server: Server):
    with server.client() as c:
        pid = c.post("/v1/plans", json={"instance": small_instance(8), "scheme": "ca", "time_limit_s": 1}).json()["id"]
        sol = wait_plan(c, pid)["solution"]
        assert c.post("/v1/validate", json=sol).json() == {"valid": True, "violations": [], "message": None}
        sol["objective_s"] += 5
        got = c.post("/v1/validate", json=sol).json()
        assert not got["valid"] and got["violations"][0]["kind"] == "claim"
        r = c.post("/v1/validate", json={"format": "beamroute.solution/1", "instance": {"format": "x"}})
        assert r.status_code == 422
        inst = small_instance(6)
        inst["nodes"][0]["window_s"] = [0.0, 0.001]  # unreachable in time
        got = c.post("/v1/explain", json={"instance": inst, "scheme": "ca", "time_limit_s": 5}).json()
        assert got["feasible"] is False and got["lines"]


@pytest.mark.slow
def test_no_5xx_from_the_openapi_schema(server: Server):
    """Property test: requests generated from /openapi.json never get a 5xx."""
    schemathesis = pytest.importorskip("schemathesis")
    from hypothesis import HealthCheck, given, settings

    with server.client() as c:
        raw = c.get("/openapi.json").json()
    schema = schemathesis.openapi.from_dict(raw)
    headers = {"Authorization": f"Bearer {server.token}"}
    checked = 0
    for result in schema.get_all_operations():
        op = result.ok()
        if op.path.endswith("/stream"):
            continue  # a stream stays open; it is tested above

        @settings(
            max_examples=EXAMPLES,
            deadline=None,
            database=None,
            derandomize=True,
            suppress_health_check=list(HealthCheck),
        )
        @given(case=op.as_strategy())
        def run(case) -> None:
            r = case.call(base_url=server.url, headers=headers, timeout=60)
            assert r.status_code < 500, (case.method, case.formatted_path, r.status_code, r.text[:300])

        run()
        checked += 1
    assert checked >= 10


@pytest.mark.slow
def test_a_task_list_on_a_floor_planned_and_read_back(server: Server, tmp_path: Path):
    from .test_units import TASKS_CSV, _floor

    with server.client() as c:
        r = c.post("/v1/tasks", json={"instance": _floor(), "tasks_csv": TASKS_CSV})
        assert r.status_code == 200 and r.json()["tasks"][2] == "order-18"
        bad = c.post("/v1/tasks", json={"instance": _floor(), "tasks_csv": TASKS_CSV.replace("pick_c1", "nowhere")})
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][:3] == ["body", "instance", "nodes"]
        pid = c.post(
            "/v1/plans",
            json={
                "instance": _floor(),
                "tasks_csv": TASKS_CSV,
                "scheme": "ca",
                "time_limit_s": 1,
                "fleet": [{"serial": "tug-1"}, {"serial": "tug-2"}],
            },
        ).json()["id"]
        got = wait_plan(c, pid)
        assert got["state"] == "done" and got["tasks"] == ["order-17 line 1", "order-17 line 2", "order-18"]
        table = c.get(f"/v1/plans/{pid}/tasks").json()["tasks"]
        assert {t["robot"] for t in table} <= {"tug-1", "tug-2"} and table[1]["vertex"] == "pick_c1"
        orders = c.get(f"/v1/plans/{pid}/orders").json()["orders"]
        named = {
            p["value"]
            for o in orders
            for n in o["nodes"]
            for a in n["actions"]
            for p in a["actionParameters"]
            if p["key"] == "task"
        }
        assert named == set(got["tasks"])
        text = c.get(f"/v1/plans/{pid}/tasks", params={"format": "csv"}).text
        assert text.splitlines()[0].startswith("node,name,vertex") and "order-17 line 2" in text
        r = c.post(
            f"/v1/plans/{pid}/events",
            json={"format": "beamroute.events/1", "events": [{"at_s": 1.0, "type": "cancel_task", "node": "order-18"}]},
        )
        assert r.status_code == 201, r.text
        assert r.json()["solution"]["history"][-1]["cancelled"] == [3]
        assert validate_file(tmp_path, r.json()["solution"]).returncode == 0


@pytest.mark.slow  # a real server
def test_a_plan_takes_the_instances_own_objective_and_its_shift_rules(server: Server):
    """No objective in the request: the instance's own (a floor's weighted 1,K); one in the
    request wins. A dock and an optional task hold in the plan the service returns."""
    inst = small_instance(8, robots=2, seed=5)
    inst["objective"] = {"kind": "weighted", "weights": [1.0, 2.0]}
    inst["resources"] = [{"name": "dock", "capacity": 1, "nodes": [1, 2, 3]}]
    inst["nodes"][7]["penalty_s"] = 0.001  # cheaper to drop than any detour
    with server.client() as c:
        for extra, kind in (({}, "weighted"), ({"objective": "travel_time"}, "travel_time")):
            r = c.post("/v1/plans", json={"instance": inst, "scheme": "ca", "time_limit_s": 2, **extra})
            assert r.status_code == 202, r.text
            got = wait_plan(c, r.json()["id"])
            sol = got["solution"]
            assert got["state"] == "done", got.get("message")
            assert sol["objective_name"] == kind and _valid(sol) == []
            assert sol["dropped"] == [8]


@pytest.mark.slow  # a real server
def test_events_on_a_plan_with_shift_rules_re_plan_and_keep_them(server: Server, tmp_path: Path):
    """A dock, a pickup–delivery pair and an optional task through a delay: the revision keeps
    them (validated from the document alone, by the command line too), lists the dropped task and
    keeps the pair on one robot, pickup first."""
    inst = small_instance(8, robots=2, seed=5)
    inst["allow_wait"] = True
    inst["resources"] = [{"name": "dock", "capacity": 1, "nodes": [1, 2, 3]}]
    inst["pickup_delivery"] = [[4, 5]]
    inst["nodes"][7]["penalty_s"] = 0.001  # cheaper to drop than any detour
    with server.client() as c:
        r = c.post("/v1/plans", json={"instance": inst, "scheme": "ca", "time_limit_s": 2})
        assert r.status_code == 202, r.text
        pid = r.json()["id"]
        first = wait_plan(c, pid)["solution"]
        at = 0.3 * max(rt["return_s"] for rt in first["routes"])
        events = {"format": "beamroute.events/1", "events": [{"at_s": at, "type": "delay", "robot": 1, "delay_s": 30}]}
        r = c.post(f"/v1/plans/{pid}/events", json=events)
        assert r.status_code == 201, r.text
        sol = r.json()["solution"]
    assert _valid(sol) == [] and validate_file(tmp_path, sol).returncode == 0
    assert sol["instance"]["resources"] == [{"name": "dock", "capacity": 1, "nodes": [1, 2, 3]}]
    assert sol["dropped"] == [8]
    (route,) = [rt["nodes"] for rt in sol["routes"] if 4 in rt["nodes"]]
    assert 5 in route and route.index(4) < route.index(5)


@pytest.mark.slow
def test_a_plan_with_batteries_charges_and_validates(server: Server):
    """Batteries too small for the routes and a charger at node 1: the service's plan stops to
    charge, lists the charges and energies, and validates from the solution document alone."""
    inst = small_instance(8, robots=2, seed=5)
    inst["robot_defaults"] = {
        "battery": {"capacity_wh": 8.0, "reserve_wh": 0.5, "wh_per_m": 0.05}
    }  # its longer route needs ~10.6 Wh
    inst["chargers"] = [{"name": "dock", "at_node": 1, "rate_w": 2000.0}]
    inst["allow_wait"] = True
    with server.client() as c:
        r = c.post("/v1/plans", json={"instance": inst, "scheme": "ca", "time_limit_s": 3})
        assert r.status_code == 202, r.text
        got = wait_plan(c, r.json()["id"])
    assert got["state"] == "done", got.get("message")
    sol = got["solution"]
    assert _valid(sol) == []
    charges = [c for route in sol["routes"] for c in route.get("charges", [])]
    assert charges and all(c["charger"] == "dock" and c["wh"] > 0 for c in charges)
    assert all(
        min(route["energy_wh"] + [route["return_energy_wh"]]) >= 0.5 - 1e-6 for route in sol["routes"] if route["nodes"]
    )
