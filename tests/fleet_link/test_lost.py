"""A vehicle lost by its connection while it serves (``fleet-sim --drop``) over a real broker:
its released services stay with it — nobody else serves them — and the truth of what was
served is the virtual fleet's own log (it serves unheard while cut off)."""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path

import pytest
from tests.fleet_link.conftest import Broker, read_log, serve, start_sim, stop
from tests.fleet_link.test_e2e import _instance, _post_live, _wait_finished

from beamroute.fleet_link.live import conflict_pairs
from beamroute.fleet_link.record import Recorder, check_wire
from beamroute.fleet_link.wire import parse_broker


def _served_by_log(log: list[dict]) -> Counter:
    """node → how many times a vehicle finished serving it (from the fleet's log)."""
    node_of = {(r["serial"], r["actionId"]): r["node"] for r in log if r["event"] == "serve"}
    return Counter(int(node_of[(r["serial"], r["actionId"])]) for r in log if r["event"] == "served")


@pytest.mark.slow  # broker + service + virtual fleet
def test_a_vehicle_cut_off_while_serving_keeps_its_task(broker: Broker, tmp_path: Path):
    """b's connection breaks as its first service starts and comes back 20 simulated seconds
    later: the link takes it as down (its will), holds what b was given, re-plans the rest and,
    once b reports the service finished, counts it b's — every task served once, by the log."""
    inst, _ = _instance(tmp_path, nodes=12, robots=3, seed=4)
    for node in inst["nodes"]:  # services long enough (2 s wall) for the link to act while b serves unheard
        node["service_s"] = 20.0
    path = tmp_path / "inst.json"
    path.write_text(json.dumps(inst))
    srv = serve(tmp_path, broker, "--hold-timeout", "30")
    sim, log_path = start_sim(tmp_path, broker, ["a", "b", "c"], path, 10.0, "--drop", "b@s1+20")
    rec = Recorder(parse_broker(broker.url), "M").start()
    held_seen: dict = {}
    try:
        with srv.client() as c:
            plan_id = _post_live(c, inst, ["a", "b", "c"])
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                got = c.get(f"/v1/plans/{plan_id}").json()
                held_seen.update((got.get("fleet") or {}).get("held") or {})
                if got.get("fleet_state") == "finished":
                    break
                time.sleep(0.05)
            got = _wait_finished(c, plan_id, 5)
    finally:
        wire = rec.stop()
        stop(sim)
        srv.kill()
    log = read_log(log_path)
    events = [r["event"] for r in log if r.get("serial") == "b"]
    assert "connection_lost" in events and "reconnect" in events
    assert held_seen and set(held_seen.values()) == {"b"}, held_seen  # what b was serving was held
    counts = _served_by_log(log)
    n = len(inst["nodes"])
    assert set(counts) == set(range(1, n + 1)) and max(counts.values()) == 1, counts
    fleet = got["fleet"]
    assert fleet["replans"] >= 2 and not fleet["held"]
    assert {int(k) for k in fleet["served"]} == set(range(1, n + 1))
    for node in held_seen:
        assert fleet["served"][node]["serial"] == "b"
    report = check_wire(wire, n, conflict_pairs(inst))
    assert not report.invalid and not report.twice and not report.overlaps, report.summary()
    instant = [json.loads(p) for _, t, p in wire if t.endswith("/b/instantActions")]
    assert any(a["actionType"] == "cancelOrder" for m in instant for a in m["actions"])
    _cancel_then_new_order(wire, "b")


def _cancel_then_new_order(wire: list, serial: str) -> None:
    """Where the link needs a new order (b back with its base): ``cancelOrder`` goes out, no
    order follows until the vehicle's state reports the cancel FINISHED, then a new ``orderId``
    from ``orderUpdateId`` 0 (every message already passed its official schema)."""
    msgs = sorted((w, t.split("/")[-1], json.loads(p)) for w, t, p in wire if f"/M/{serial}/" in t)
    orders = [(w, d) for w, name, d in msgs if name == "order"]
    cancels = [
        (w, a["actionId"])
        for w, name, d in msgs
        if name == "instantActions"
        for a in d["actions"]
        if a["actionType"] == "cancelOrder"
    ]
    done: dict[str, float] = {}
    for w, name, d in msgs:
        if name == "state":
            for a in d["actionStates"]:
                if a["actionStatus"] == "FINISHED":
                    done.setdefault(a["actionId"], w)
    answered = [(w, c) for w, c in cancels if c in done]
    assert answered, (cancels, sorted(done)[:5])
    sent, cancel_id = answered[-1]
    before = [d for w, d in orders if w < sent][-1]
    after = next(d for w, d in orders if w > done[cancel_id])
    assert not [d for w, d in orders if sent < w < done[cancel_id]]  # nothing while the cancel runs
    assert after["orderId"] != before["orderId"] and after["orderUpdateId"] == 0
    assert after["nodes"][0]["released"]


@pytest.mark.slow
def test_a_vehicle_lost_for_good_is_handed_on_after_the_hold_timeout(broker: Broker, tmp_path: Path):
    """b's connection breaks for good as its first service starts: what it held goes to the
    others once --hold-timeout passes (and not before), and the shift finishes without it."""
    inst, _ = _instance(tmp_path, nodes=10, robots=3, seed=4)
    for node in inst["nodes"]:
        node["service_s"] = 20.0
    path = tmp_path / "inst.json"
    path.write_text(json.dumps(inst))
    srv = serve(tmp_path, broker, "--hold-timeout", "4")
    sim, log_path = start_sim(tmp_path, broker, ["a", "b", "c"], path, 10.0, "--drop", "b@s1")
    held_at: dict[str, float] = {}
    released = -1.0
    try:
        with srv.client() as c:
            plan_id = _post_live(c, inst, ["a", "b", "c"])
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                got = c.get(f"/v1/plans/{plan_id}").json()
                for node in (got.get("fleet") or {}).get("held") or {}:
                    held_at.setdefault(node, time.monotonic())
                if held_at and not got["fleet"]["held"]:
                    released = time.monotonic()
                    break
                time.sleep(0.05)
            got = _wait_finished(c, plan_id, 60)
    finally:
        stop(sim)
        srv.kill()
    assert held_at and released > 0, (held_at, released)
    # held for --hold-timeout (4 s), not handed on at once: the hold's start is seen by polling,
    # up to a second late on a loaded 2-core CI (3.35 s seen), so half the timeout is the proof
    assert released - min(held_at.values()) >= 2.0
    fleet = got["fleet"]
    assert fleet["vehicles"]["b"]["status"] == "down" and not fleet["held"]
    n = len(inst["nodes"])
    assert {int(k) for k in fleet["served"]} == set(range(1, n + 1))
    for node in held_at:  # served again by another vehicle: b was never heard to finish it
        assert fleet["served"][node]["serial"] != "b"
    log = read_log(log_path)
    assert any(r["event"] == "connection_lost" and r["serial"] == "b" for r in log)
