"""The fleet link's pieces without a broker: addresses, topics, the schema check of incoming
messages, time stamps, the release rule, the clock."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("jsonschema")

from beamroute.fleet_link.live import Clock  # noqa: E402
from beamroute.fleet_link.release import release_index, same_base, services_of, wire_nodes  # noqa: E402
from beamroute.fleet_link.sim import parse_fail  # noqa: E402
from beamroute.fleet_link.wire import (  # noqa: E402
    WireError,
    decode,
    parse_broker,
    parse_stamp,
    parse_topic,
    redact,
    stamp,
    with_credentials,
)


def test_broker_urls():
    b = parse_broker("mqtt://127.0.0.1:1884")
    assert (b.host, b.port, b.tls) == ("127.0.0.1", 1884, False)
    assert parse_broker("mqtts://u:p%40ss@broker.example").port == 8883
    assert parse_broker("mqtts://u:p%40ss@broker.example").password == "p@ss"
    for bad in ("http://x:1", "mqtt://", "mqtt://h:1/path", "mqtt://h:99999"):
        with pytest.raises(ValueError, match="^mqtt: "):
            parse_broker(bad)


def test_credentials_and_redaction(tmp_path):
    secret = tmp_path / "pw"
    secret.write_text("  from the file \nsecond line\n")
    url = parse_broker("mqtts://alice:in%20url@h:8884")
    assert with_credentials(url, None, None) == url
    got = with_credentials(url, "bob", str(secret))
    assert (got.username, got.password, got.tls, got.port) == ("bob", "from the file", True, 8884)
    assert with_credentials(url, None, str(secret)).username == "alice"
    assert redact("mqtts://alice:in%20url@h:8884") == "mqtts://alice:***@h:8884"
    assert redact("mqtt://h:1883") == "mqtt://h:1883"
    assert "in%20url" not in redact("mqtt://alice:in%20url@h")


def test_topics():
    assert parse_topic("uagv/v2/M/amr-1/state") == ("uagv", "v2", "M", "amr-1", "state")
    for bad in ("uagv/v2/M/amr-1/secrets", "uagv/v2/M/../state", "uagv/v2/M/a/b/state", "uagv/v2/M/.x/state"):
        assert parse_topic(bad) is None


def _state(**over) -> dict:
    doc = {
        "headerId": 1,
        "timestamp": "2026-01-01T00:00:00.000Z",
        "version": "2.1.0",
        "manufacturer": "M",
        "serialNumber": "a",
        "orderId": "",
        "orderUpdateId": 0,
        "lastNodeId": "",
        "lastNodeSequenceId": 0,
        "nodeStates": [],
        "edgeStates": [],
        "driving": False,
        "actionStates": [],
        "batteryState": {"batteryCharge": 100.0, "charging": False},
        "operatingMode": "AUTOMATIC",
        "errors": [],
        "safetyState": {"eStop": "NONE", "fieldViolation": False},
    }
    doc.update(over)
    return doc


def test_decode_takes_valid_messages_only():
    assert decode("state", json.dumps(_state()).encode())["serialNumber"] == "a"
    for payload in (
        b"\xff\xfe",
        b"not json",
        b"[1, 2]",
        b'{"headerId": NaN}',
        json.dumps(_state(driving="yes")).encode(),
        json.dumps({k: v for k, v in _state().items() if k != "errors"}).encode(),
        b"[" * 100_000,
        b" " * (5 * 2**20),
    ):
        with pytest.raises(WireError):
            decode("state", payload)


def test_stamps_round_trip():
    assert stamp(0) == "1970-01-01T00:00:00.000Z"
    assert parse_stamp(stamp(1767225600.25)) == pytest.approx(1767225600.25)
    assert parse_stamp("yesterday") is None and parse_stamp(5) is None


def _order() -> dict:
    def serve(v: int, t: str) -> dict:
        return {
            "actionType": "beamroute:serve",
            "actionId": f"o-serve-{v}",
            "blockingType": "SOFT",
            "actionParameters": [
                {"key": "duration", "value": 5.0},
                {"key": "startTime", "value": t},
                {"key": "node", "value": v},
            ],
        }

    nodes = [
        {"nodeId": "depot", "sequenceId": 0, "released": True, "actions": []},
        {"nodeId": "node1", "sequenceId": 2, "released": True, "actions": [serve(1, "1970-01-01T00:00:10.00Z")]},
        {"nodeId": "node2", "sequenceId": 4, "released": True, "actions": [serve(2, "1970-01-01T00:00:30.00Z")]},
        {"nodeId": "depot", "sequenceId": 6, "released": True, "actions": []},
    ]
    edges = [
        {
            "edgeId": f"{a['nodeId']}->{b['nodeId']}",
            "sequenceId": a["sequenceId"] + 1,
            "released": True,
            "startNodeId": a["nodeId"],
            "endNodeId": b["nodeId"],
            "maxSpeed": 2.0,
            "length": 10.0,
            "actions": [],
        }
        for a, b in zip(nodes, nodes[1:])
    ]
    return {"nodes": nodes, "edges": edges}


def test_release_rule_waits_for_the_planned_start_and_the_conflicts():
    order = _order()
    services = services_of(order)
    assert [(s.node, s.start_s, s.drive_s) for s in services] == [(1, 10.0, 5.0), (2, 30.0, 5.0)]
    always = lambda s: True  # noqa: E731
    assert release_index(order, services, 0.0, always) == 0  # node1 not before 10 - 5 s
    assert release_index(order, services, 5.0, always) == 1
    assert release_index(order, services, 24.9, always) == 1
    assert release_index(order, services, 25.0, always) == 3  # node2, then the depot
    assert release_index(order, services, 25.0, lambda s: s.node != 2) == 1  # a conflicting service still runs
    assert release_index(order, services, 0.0, always, at_least=1) == 1  # a base never shrinks
    assert release_index(order, services, 0.0, always, at_least=2) == 3  # and runs on to the next service


def test_wire_nodes_and_bases():
    order = _order()
    nodes, edges = wire_nodes(order, 1, 2, start_s=1000.0)
    assert [(n["nodeId"], n["released"]) for n in nodes] == [("node1", True), ("node2", True), ("depot", False)]
    assert [e["released"] for e in edges] == [True, False]
    assert nodes[1]["actions"][0]["actionParameters"][1]["value"] == "1970-01-01T00:17:10.000Z"
    other = json.loads(json.dumps(order))
    other["nodes"][2]["actions"][0]["actionId"] = "o2-serve-2"
    assert same_base(order, other, 1) and not same_base(order, other, 2)


def test_clock_follows_a_fast_fleet():
    c = Clock()
    c.seen(1000.0, 0.0)
    c.seen(1040.0, 2.0)
    assert c.rate == pytest.approx(20.0)
    assert c.now(3.0) == pytest.approx(1060.0)
    assert c.now(2.5) == pytest.approx(1060.0)  # never backwards


def test_fail_option():
    assert parse_fail(["b@25"], ["a", "b"]) == {"b": 25.0}
    for bad in ("c@3", "b", "b@-1", "b@x"):
        with pytest.raises(ValueError, match="^fail: "):
            parse_fail([bad], ["a", "b"])


def test_cli_refuses_bad_options(tmp_path):
    from typer.testing import CliRunner

    from beamroute.cli.app import app

    inst = tmp_path / "inst.json"
    inst.write_text("{}")
    runner = CliRunner()
    for args, needle in (
        (
            ["fleet-sim", "--mqtt", "http://x", "--manufacturer", "M", "--serials", "a", "--instance", str(inst)],
            "--mqtt",
        ),
        (
            ["fleet-sim", "--mqtt", "mqtt://h:1", "--manufacturer", "M", "--serials", "a,a", "--instance", str(inst)],
            "--serials",
        ),
        (
            ["fleet-sim", "--mqtt", "mqtt://h:1", "--manufacturer", "M/#", "--serials", "a", "--instance", str(inst)],
            "--manufacturer",
        ),
        (["serve", "--mqtt", "mqtt://h:1", "--major", "v+", "--db", str(tmp_path / "x.sqlite")], "--major"),
    ):
        got = runner.invoke(app, args)
        assert got.exit_code == 2, (args, got.output)
        assert needle in got.output


def _lost_vehicle():
    from beamroute.fleet_link.live import Live, Vehicle

    order = _order()
    v = Vehicle("b", 1, order=order, services=services_of(order), order_id="o-b", update_id=0, released=1, acked=True)
    live = Live("p", "uagv", "M", {"b": v}, conflicts={1: {7}, 7: {1}})
    return live, v


def _b_state(order_id: str, status: str | None, *, base: bool, driving: bool = False) -> dict:
    actions = (
        [] if status is None else [{"actionId": "o-serve-1", "actionType": "beamroute:serve", "actionStatus": status}]
    )
    nodes = [{"nodeId": "node1", "sequenceId": 2, "released": base}]
    return _state(orderId=order_id, actionStates=actions, nodeStates=nodes, driving=driving)


def test_a_lost_vehicle_holds_its_released_services_until_the_wire_says():
    from beamroute.fleet_link.hold import blocks, expired, hold_services, to_hand_on

    live, v = _lost_vehicle()
    assert hold_services(live, v) == [1]  # node1 is released (index 1), node2 is not
    assert blocks(live, "a", 7) and not blocks(live, "b", 7) and not blocks(live, "a", 3)
    assert to_hand_on(live, v, _b_state("o-b", "RUNNING", base=True)) == [] and 1 in live.held
    assert to_hand_on(live, v, _b_state("o-b", "WAITING", base=True)) == [] and 1 in live.held
    live.served[1] = {"serial": "b", "start_s": 1.0, "end_s": 6.0}
    assert to_hand_on(live, v, _b_state("o-b", "FINISHED", base=True)) == [] and not live.held  # served by b
    for doc in (
        _b_state("o-b", "FAILED", base=True),
        _b_state("other", None, base=False),
        _b_state("o-b", "WAITING", base=False),
    ):
        live, v = _lost_vehicle()
        hold_services(live, v)
        assert to_hand_on(live, v, doc) == [(1, 5.0)] and not live.held
    live, v = _lost_vehicle()
    hold_services(live, v)
    v.hold_until = 100.0
    assert expired(live, v, 99.0) == [] and expired(live, v, 100.0) == [(1, 5.0)] and not live.held
    live, v = _lost_vehicle()
    v.acked = False  # it never showed the order: it cannot be serving it
    assert hold_services(live, v) == [] and not live.held
    live, v = _lost_vehicle()
    v.actions["o-serve-1"] = "FINISHED"
    assert hold_services(live, v) == []


def test_drop_option():
    from beamroute.fleet_link.sim import Drop, parse_drop

    assert parse_drop(["b@20", "a@s2+30"], ["a", "b"]) == {"b": Drop(20.0, None, None), "a": Drop(None, 2, 30.0)}
    for bad in ("c@3", "b", "b@-1", "b@s0", "b@sx", "b@3+0", "b@3+x"):
        with pytest.raises(ValueError, match="--drop"):
            parse_drop([bad], ["a", "b"])


def test_link_state_round_trip():
    from beamroute.fleet_link.persist import overlay, restore, snapshot

    live, v = _lost_vehicle()
    live.origin, live.state, live.served = 1000.0, "running", {1: {"serial": "b", "start_s": 1.0}}
    live.redo, live.held, live.late_posted = {13: 1}, {2: ("b", "o-serve-2", 5.0)}, {1}
    v.first = 1
    v.header("order")
    v.header("order")
    v.order["nodes"][1]["nodeId"] = "where-it-stood"  # a new order started where the vehicle was
    got, kept = restore(snapshot(live))
    assert (got.origin, got.state, got.served, got.redo, got.held, got.late_posted) == (
        1000.0,
        "running",
        live.served,
        {13: 1},
        live.held,
        {1},
    )
    assert got.vehicles["b"].order is None  # the orders come from the stored revision
    got.vehicles["b"].order = _order()
    overlay(got, kept)
    w = got.vehicles["b"]
    assert (w.order_id, w.update_id, w.released, w.first, w.acked, w.headers) == ("o-b", 0, 1, 1, True, {"order": 1})
    assert w.order["nodes"][1]["nodeId"] == "where-it-stood" and w.restored and not w.dirty
