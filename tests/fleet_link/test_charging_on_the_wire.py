"""Charging on the wire: the virtual fleet stands at the charger for a ``startCharging``'s
planned stay, a live shift with batteries over a real broker carries out every planned charge
and serves every task, and a failure in it is re-planned with the energy each robot has — the
re-plan may hand the failed robot's tasks to one already back at the depot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest


def _battery_instance() -> dict:
    """Eight tasks, two robots, 6 Wh batteries (1 Wh reserve, 0.05 Wh/m): a route of more than
    ~100 m must charge, at the 3600 W dock at node 1."""
    from tests.service.conftest import small_instance

    inst = small_instance(8, 2, 4)
    inst["allow_wait"] = True
    inst["robot_defaults"] = {"battery": {"capacity_wh": 6, "wh_per_m": 0.05, "reserve_wh": 1}}
    inst["chargers"] = [{"name": "dock", "at_node": 1, "rate_w": 3600}]
    return inst


def _live_shift(broker, tmp_path: Path, *fail: str) -> tuple[dict, object, list[dict]]:
    from tests.fleet_link.conftest import read_log
    from tests.fleet_link.test_e2e import _live_shift as live_shift

    got, wire, log = live_shift(broker, tmp_path, _battery_instance(), ["a", "b"], *fail)
    return got, wire, read_log(log)


@pytest.mark.slow  # broker + service + virtual fleet
def test_a_live_shift_carries_out_every_planned_charge(broker, tmp_path: Path):
    from beamroute.fleet_link.live import conflict_pairs, instance_rules
    from beamroute.fleet_link.record import charger_rules, check_wire
    from beamroute.fleet_link.wire import parse_stamp

    got, wire, log = _live_shift(broker, tmp_path)
    inst = _battery_instance()
    assert got["fleet_state"] == "finished" and got["fleet"]["replans"] == 0
    planned = [c for r in got["solution"]["routes"] for c in r.get("charges", [])]
    assert planned, "the instance is meant to need a charge"
    charges = [e for e in log if e["event"] == "charge"]
    assert sorted(e["duration_s"] for e in charges) == pytest.approx(sorted(c["end_s"] - c["start_s"] for c in planned))
    assert {e["charger"] for e in charges} == {"dock"}
    assert len([e for e in log if e["event"] == "charged"]) == len(planned)
    # no charge begins before its startTime (the charger is planned free from then)
    start_of = {}
    for _, topic, payload in wire:
        if topic.endswith("/order"):
            for n in json.loads(payload)["nodes"]:
                for a in n.get("actions", []):
                    if a["actionType"] == "startCharging":
                        params = {p["key"]: p["value"] for p in a["actionParameters"]}
                        start_of[a["actionId"]] = parse_stamp(params["startTime"])
    for e in charges:
        assert parse_stamp(e["t"]) >= start_of[e["actionId"]] - 0.05, e
    report = check_wire(
        wire, len(inst["nodes"]), conflict_pairs(inst), instance_rules(inst)[1], chargers=charger_rules(inst)
    )
    assert report.ok and report.missing == [] and report.charger_overloads == [], report.summary()
    assert sum(map(len, report.charges.values())) == len(planned)  # the vehicles' own reports: every charge


@pytest.mark.slow  # broker + service + virtual fleet
def test_a_failure_in_a_shift_with_batteries_is_re_planned_and_every_task_served(broker, tmp_path: Path):
    from beamroute.fleet_link.live import conflict_pairs, instance_rules
    from beamroute.fleet_link.record import check_wire

    got, wire, log = _live_shift(broker, tmp_path, "--fail", "b@30")
    inst = _battery_instance()
    assert got["fleet_state"] == "finished" and got["fleet"]["replans"] >= 1
    fault = next(i for i, e in enumerate(log) if e["event"] == "fault")
    handed = [e for e in log[fault:] if e.get("serial") == "a" and e["event"] in ("order", "order_update")]
    assert handed, "b's tasks go to a after the fault (a may be back at the depot by then)"
    report = check_wire(wire, len(inst["nodes"]), conflict_pairs(inst), instance_rules(inst)[1])
    assert report.ok and report.missing == [], report.summary()


def test_the_wire_check_counts_a_charge_begun_at_a_full_charger():
    from beamroute.fleet_link.record import charger_rules, check_wire

    def order(serial: str, aid: str) -> tuple[float, str, bytes]:
        action = {
            "actionType": "startCharging",
            "actionId": aid,
            "blockingType": "HARD",
            "actionParameters": [{"key": "charger", "value": "dock"}],
        }
        node = {"nodeId": "n", "sequenceId": 0, "released": True, "actions": [action]}
        doc = {**_header(serial, "order"), "orderId": "o", "orderUpdateId": 0, "nodes": [node], "edges": []}
        return 0.0, f"uagv/v2/M/{serial}/order", json.dumps(doc).encode()

    def state(serial: str, aid: str, status: str, t: float) -> tuple[float, str, bytes]:
        doc = {
            **_header(serial, "state", t),
            "orderId": "o",
            "orderUpdateId": 0,
            "lastNodeId": "n",
            "lastNodeSequenceId": 0,
            "nodeStates": [],
            "edgeStates": [],
            "driving": False,
            "actionStates": [{"actionId": aid, "actionType": "startCharging", "actionStatus": status}],
            "batteryState": {"batteryCharge": 100.0, "charging": status == "RUNNING"},
            "operatingMode": "AUTOMATIC",
            "errors": [],
            "safetyState": {"eStop": "NONE", "fieldViolation": False},
        }
        return t, f"uagv/v2/M/{serial}/state", json.dumps(doc).encode()

    wire = [order("a", "a-c1"), order("b", "b-c1")]
    wire += [state("a", "a-c1", "RUNNING", 10.0), state("b", "b-c1", "RUNNING", 15.0)]
    wire += [state("a", "a-c1", "FINISHED", 20.0), state("b", "b-c1", "FINISHED", 25.0)]
    rules = charger_rules({**_instance_doc(), "chargers": [{"name": "dock", "at_node": 1, "rate_w": 500}]})
    assert rules == [("dock", 1)]
    report = check_wire(wire, 0, [], chargers=rules)
    assert report.invalid == [] and report.charges["dock"] == [("a", 10.0, 20.0), ("b", 15.0, 25.0)]
    assert report.charger_overloads == [("dock", 15.0)] and not report.ok
    assert check_wire(wire, 0, [], chargers=[("dock", 2)]).charger_overloads == []


def _header(serial: str, kind: str, t: float = 0.0) -> dict:
    from beamroute.fleet_link.wire import stamp

    return {"headerId": 0, "timestamp": stamp(t), "version": "2.1.0", "manufacturer": "M", "serialNumber": serial}


def _instance_doc() -> dict:
    from tests.service.conftest import small_instance

    return small_instance(3, 1, 0)
