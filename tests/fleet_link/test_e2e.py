"""The fleet link on a real broker: the virtual fleet alone (the fast smoke test), then broker
+ ``beamroute serve --mqtt`` + ``beamroute fleet-sim`` (slow): the wire recorded and checked —
every message against the official schema, every task served exactly once, no conflicting pair
served at overlapping times, a failure re-planned within a second — and the wire's garbage, a
broker restart and a vehicle that never answers."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest
from tests.fleet_link.conftest import Broker, serve, start_sim, stop
from tests.service.conftest import small_instance

from beamroute.fleet_link.live import conflict_pairs
from beamroute.fleet_link.record import Recorder, check_wire
from beamroute.fleet_link.sim import FleetSim
from beamroute.fleet_link.wire import parse_broker
from beamroute.formats import read_instance


def _instance(tmp: Path, nodes: int = 12, robots: int = 3, seed: int = 7) -> tuple[dict, Path]:
    inst = small_instance(nodes, robots, seed)
    path = tmp / "inst.json"
    path.write_text(json.dumps(inst))
    return inst, path


@pytest.mark.slow  # broker + service + virtual fleet: seconds
def test_smoke_virtual_fleet_serves_an_order(broker: Broker, tmp_path: Path):
    """One vehicle, one exported order: it drives, serves, comes back; every message is valid."""
    inst, path = _instance(tmp_path, nodes=3, robots=1)
    import beamroute as br
    from beamroute.formats.export.vda5050 import vda5050_orders

    instance = read_instance(path)
    result = br.solve(instance, "ca", "heuristic", time_limit=0.5)
    order = vda5050_orders(instance, result.plan, manufacturer="M", serials=["a"])[0]
    rec = Recorder(parse_broker(broker.url), "M").start()
    sim = FleetSim(parse_broker(broker.url), "M", ["a"], instance, speedup=50.0)
    th = threading.Thread(target=sim.run, args=(20.0,), daemon=True)
    th.start()
    assert sim.buses["a"].connected.wait(10)
    time.sleep(0.3)  # its subscriptions are on their way
    rec.bus.publish("uagv/v2/M/a/order", order, qos=1)
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and sim.vehicles["a"].last_seq != order["nodes"][-1]["sequenceId"]:
        time.sleep(0.05)
    sim.stop()
    th.join(10)
    wire = rec.stop()
    report = check_wire(wire, instance.n, [tuple(p) for p in instance.conflicts.tolist()])
    assert report.ok, report.summary()
    assert {t.split("/")[-1] for _, t, _ in wire} >= {"order", "state", "connection", "factsheet"}


def _post_live(client, inst: dict, serials: list[str], limit: float = 1.0) -> str:
    r = client.post(
        "/v1/plans",
        json={
            "instance": inst,
            "scheme": "ca",
            "solver": "heuristic",
            "time_limit_s": limit,
            "fleet": {"manufacturer": "M", "serials": serials},
        },
    )
    assert r.status_code == 202, r.text
    return r.json()["id"]


def _wait_finished(client, plan_id: str, timeout: float) -> dict:
    deadline = time.monotonic() + timeout
    got: dict = {}
    while time.monotonic() < deadline:
        got = client.get(f"/v1/plans/{plan_id}").json()
        if got.get("fleet_state") == "finished":
            return got
        time.sleep(0.25)
    raise AssertionError(f"fleet still {got.get('fleet_state')}: {json.dumps(got.get('fleet'))[:1500]}")


def _live_shift(
    broker: Broker, tmp_path: Path, inst: dict, serials: list[str], *sim_args: str
) -> tuple[dict, list[tuple[float, str, bytes]], Path]:
    """A live plan of ``inst`` on ``serials`` over the real broker: the service with the fleet
    link, the virtual fleet at 10x (``sim_args``: ``--fail b@20``, …) and a recorder of the wire,
    until the plan is finished (60 s at most). Returns the plan's GET, the wire and the fleet's log."""
    path = tmp_path / "inst.json"
    path.write_text(json.dumps(inst))
    srv = serve(tmp_path, broker)
    sim, log = start_sim(tmp_path, broker, serials, path, 10.0, *sim_args)
    rec = Recorder(parse_broker(broker.url), "M").start()
    try:
        with srv.client() as c:
            got = _wait_finished(c, _post_live(c, inst, serials), 60)
    finally:
        wire = rec.stop()
        stop(sim)
        srv.kill()
    return got, wire, log


@pytest.mark.slow
def test_live_plan_with_a_failure(broker: Broker, tmp_path: Path):
    """4 vehicles at 10x real time, one fails: the wire passes every check, the failure is
    re-planned within a second and its tasks go to the others."""
    inst = small_instance(16, 4, 3)
    got, wire, log = _live_shift(broker, tmp_path, inst, ["amr1", "amr2", "amr3", "amr4"], "--fail", "amr2@25")
    fleet = got["fleet"]
    assert got["fleet_state"] == "finished" and fleet["replans"] >= 1
    assert fleet["vehicles"]["amr2"]["status"] == "down"
    assert max(fleet["reaction_by_event_s"]["robot_down"]) < 1.0, fleet["reaction_by_event_s"]
    report = check_wire(wire, len(inst["nodes"]), conflict_pairs(inst))
    assert report.ok, report.summary()
    assert report.reassign_s and max(report.reassign_s) < 3.0
    assert any(r["event"] == "fault" for r in (json.loads(x) for x in log.read_text().splitlines()))


@pytest.mark.slow
def test_garbage_broker_restart_and_a_silent_vehicle(broker: Broker, tmp_path: Path):
    """Malformed and schema-invalid messages are dropped (no re-plan from garbage); the broker
    restarts mid-shift (reconnect, resubscribe, no duplicate orders); a vehicle that never
    answers is taken as down after --vehicle-timeout and its tasks go to the others."""
    inst, path = _instance(tmp_path, nodes=10, robots=3, seed=5)
    srv = serve(tmp_path, broker, "--vehicle-timeout", "3")
    sim, _ = start_sim(tmp_path, broker, ["a", "b"], path, 10.0)  # "c" never answers
    rec = Recorder(parse_broker(broker.url), "M").start()
    try:
        with srv.client() as c:
            plan_id = _post_live(c, inst, ["a", "b", "c"])
            deadline = time.monotonic() + 30
            while c.get(f"/v1/plans/{plan_id}").json().get("fleet_state") is None and time.monotonic() < deadline:
                time.sleep(0.1)
            evil = [
                b"\x00garbage",
                b"{",
                b"[]",
                json.dumps({"headerId": -1}).encode(),
                json.dumps({"connectionState": "OFFLINE"}).encode(),
                b"{" * 50_000,
            ]
            for payload in evil:
                for name in ("state", "connection", "factsheet"):
                    rec.bus.publish(f"uagv/v2/M/a/{name}", payload.decode("latin-1"), qos=1)
                rec.bus.publish("uagv/v2/M/../../state", payload.decode("latin-1"))
            time.sleep(1.0)
            mid = c.get(f"/v1/plans/{plan_id}").json()["fleet"]
            assert mid["dropped_messages"] >= 6 and mid["vehicles"]["a"]["status"] != "down"
            broker.stop()
            time.sleep(1.0)
            broker.start()
            got = _wait_finished(c, plan_id, 60)
            assert c.get("/health").status_code == 200
    finally:
        wire = rec.stop()
        stop(sim)
        srv.kill()
    fleet = got["fleet"]
    assert fleet["vehicles"]["c"]["status"] == "silent"
    assert fleet["vehicles"]["a"]["status"] == "back" and fleet["vehicles"]["b"]["status"] == "back"
    orders = [json.loads(p) for _, t, p in wire if t.endswith("/order")]
    keys = [(o["orderId"], o["orderUpdateId"]) for o in orders]
    assert len(keys) == len(set(keys)), "an order was published twice"
    served = {int(k) for k in fleet["served"]}
    assert served == set(range(1, len(inst["nodes"]) + 1))
    report = check_wire(wire, len(inst["nodes"]), conflict_pairs(inst))
    assert len(report.invalid) == 4 * len(evil), report.invalid[:3]  # only the garbage sent above
    assert not report.overlaps, report.summary()


@pytest.mark.slow
def test_a_fleet_that_starts_late_gets_its_orders(broker: Broker, tmp_path: Path):
    """The vehicles connect after the plan went out (its orders unheard): each gets its order
    again, whole, once its state shows it has none, and the shift completes."""
    inst, path = _instance(tmp_path, nodes=6, robots=2, seed=2)
    srv = serve(tmp_path, broker, "--vehicle-timeout", "30")
    sim = None
    try:
        with srv.client() as c:
            plan_id = _post_live(c, inst, ["a", "b"], limit=0.5)
            deadline = time.monotonic() + 30
            while c.get(f"/v1/plans/{plan_id}").json().get("fleet_state") is None and time.monotonic() < deadline:
                time.sleep(0.1)
            sim, _ = start_sim(tmp_path, broker, ["a", "b"], path, 20.0)
            got = _wait_finished(c, plan_id, 40)
    finally:
        if sim is not None:
            stop(sim)
        srv.kill()
    assert {int(k) for k in got["fleet"]["served"]} == set(range(1, 7))


@pytest.mark.slow
def test_virtual_vehicle_takes_updates_and_cancel_order(broker: Broker, tmp_path: Path):
    """A vehicle stops at its last base node, drives on after an update stitched there, refuses
    an update that does not start at its base's end, and after cancelOrder stops and takes a
    new order."""
    _, path = _instance(tmp_path, nodes=4, robots=1, seed=1)
    import beamroute as br
    from beamroute.fleet_link.release import wire_nodes
    from beamroute.formats.export.vda5050 import vda5050_orders

    instance = read_instance(path)
    full = vda5050_orders(
        instance, br.solve(instance, "ca", "heuristic", time_limit=0.5).plan, manufacturer="M", serials=["a"]
    )[0]
    sim = FleetSim(parse_broker(broker.url), "M", ["a"], instance, speedup=50.0)
    th = threading.Thread(target=sim.run, args=(30.0,), daemon=True)
    th.start()
    rec = Recorder(parse_broker(broker.url), "M").start()
    assert sim.buses["a"].connected.wait(10)
    time.sleep(0.3)
    v = sim.vehicles["a"]

    def send(first: int, released: int, update: int, order_id: str = full["orderId"]) -> None:
        nodes, edges = wire_nodes(full, first, released)
        rec.bus.publish(
            "uagv/v2/M/a/order",
            {**full, "orderId": order_id, "orderUpdateId": update, "nodes": nodes, "edges": edges},
            qos=1,
        )

    def wait(cond, s: float = 10.0) -> None:  # noqa: ANN001
        deadline = time.monotonic() + s
        while not cond() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert cond()

    send(0, 1, 0)
    wait(lambda: v.at == 1 and v.serving is None and not v.driving)  # served node 1, waits there
    send(2, 3, 1)  # does not start at the base's end: refused
    wait(lambda: any(e["errorType"] == "orderUpdateError" for e in v.errors))
    assert v.update_id == 0
    send(1, 2, 2)
    wait(lambda: v.at == 2 and v.serving is None and not v.driving)
    rec.bus.publish(
        "uagv/v2/M/a/instantActions",
        {
            "headerId": 0,
            "timestamp": "2026-01-01T00:00:00.00Z",
            "version": "2.1.0",
            "manufacturer": "M",
            "serialNumber": "a",
            "actions": [{"actionType": "cancelOrder", "actionId": "c1", "blockingType": "HARD"}],
        },
        qos=1,
    )
    wait(lambda: v.actions.get("c1", {}).get("actionStatus") == "FINISHED")
    send(2, len(full["nodes"]) - 1, 0, order_id="second")
    wait(lambda: v.order_id == "second" and v.at == len(v.nodes) - 1 and not v.driving and v.serving is None)
    sim.stop()
    th.join(10)
    report = check_wire(rec.stop(), 0, [])
    assert not report.invalid, report.invalid[:3]
