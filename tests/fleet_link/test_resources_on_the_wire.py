"""Shared resources on the wire: a service waits while its resource is full of services of
other vehicles planned before it (the release rule's second part, for capacity k), the wire
check counts a service begun on a full resource, and a live shift with a dock and a station
over a real broker serves every task with no resource over its capacity."""

from __future__ import annotations

from pathlib import Path

import pytest

from beamroute.fleet_link.live import Live, Vehicle, instance_rules, resource_full
from beamroute.fleet_link.record import _overloads


def _live(capacity: int) -> Live:
    """Nodes 1, 2, 3 on one resource; 1 on vehicle a (planned at 10 s), 2 on b (20 s), 3 on c (30 s)."""
    vehicles = {s: Vehicle(s, k) for k, s in enumerate("abc")}
    live = Live("p", "uagv", "M", vehicles, resources=[(capacity, {1, 2, 3})])
    live.starts = {1: 10.0, 2: 20.0, 3: 30.0}
    live.robot_of = {1: "a", 2: "b", 3: "c"}
    return live


def test_a_service_waits_for_the_services_planned_before_it_on_a_full_resource():
    live = _live(1)
    assert not resource_full(live, "a", 1, 10.0)  # the first planned waits for nobody
    assert resource_full(live, "b", 2, 20.0)  # a's service has not ended (late, or running)
    live.served[1] = {"serial": "a", "start_s": 12.0}
    assert resource_full(live, "b", 2, 20.0)  # running
    live.served[1]["end_s"] = 25.0
    assert not resource_full(live, "b", 2, 20.0)  # ended
    assert resource_full(live, "c", 3, 30.0)  # b's, planned before c's, has not ended
    live.vehicles["b"].status = "down"
    assert not resource_full(live, "c", 3, 30.0)  # a down vehicle holds nothing


def test_capacity_two_lets_one_more_in_and_a_held_service_counts():
    live = _live(2)
    live.served[1] = {"serial": "a", "start_s": 12.0}
    assert not resource_full(live, "b", 2, 20.0)  # one of two places taken
    assert resource_full(live, "c", 3, 30.0)  # a's and b's, both before it, not ended
    live.served[2] = {"serial": "b", "start_s": 21.0, "end_s": 26.0}
    assert not resource_full(live, "c", 3, 30.0)
    live.held[2] = ("b", "o-serve-2", 5.0)  # b lost on the wire while serving node 2: held
    live.served.pop(2)
    assert resource_full(live, "c", 3, 30.0)
    assert not resource_full(live, "a", 7, 5.0)  # a node of no resource never waits for one


def test_the_wire_check_counts_services_begun_on_a_full_resource():
    served = {1: [("a", 0.0, 10.0)], 2: [("b", 5.0, 12.0)], 3: [("c", 11.0, 15.0)]}
    assert _overloads(served, [(1, {1, 2, 3})]) == [(2, 5.0), (3, 11.0)]
    assert _overloads(served, [(2, {1, 2, 3})]) == []
    assert _overloads(served, [(1, {1, 3})]) == []  # 1 ends at 10, 3 begins at 11


def test_instance_rules_read_the_resources():
    from tests.service.conftest import small_instance

    from beamroute.formats import instance_from_dict

    doc = small_instance(6, 2, 1)
    doc["resources"] = [
        {"name": "dock", "capacity": 1, "nodes": [1, 2]},
        {"name": "station", "capacity": 2, "nodes": [3, 4, 5]},
    ]
    pairs, resources = instance_rules(doc)
    assert resources == [(1, {1, 2}), (2, {3, 4, 5})]
    assert pairs == [(int(i), int(j)) for i, j in instance_from_dict(doc).conflicts.tolist()]


@pytest.mark.slow  # broker + service + virtual fleet
def test_a_live_shift_with_a_dock_a_station_and_an_optional_task(broker, tmp_path: Path):
    """The resources within their capacities on the wire and an optional task (worth 0.5 s) that
    is served at most once — its absence no "missing" task —, through a failure and its re-plan."""
    from tests.fleet_link.test_e2e import _live_shift
    from tests.service.conftest import small_instance

    from beamroute.fleet_link.live import conflict_pairs
    from beamroute.fleet_link.record import check_wire

    inst = small_instance(12, 3, 4)
    inst["allow_wait"] = True
    inst["resources"] = [
        {"name": "dock", "capacity": 1, "nodes": [1, 2, 3, 4]},
        {"name": "station", "capacity": 2, "nodes": [5, 6, 7, 8, 9]},
    ]
    inst["nodes"][11]["penalty_s"] = 0.5
    got, wire, _ = _live_shift(broker, tmp_path, inst, ["a", "b", "c"], "--fail", "b@20")
    assert got["fleet_state"] == "finished" and got["fleet"]["replans"] >= 1  # b's failure re-planned
    report = check_wire(wire, len(inst["nodes"]), conflict_pairs(inst), instance_rules(inst)[1], optional={12})
    assert report.ok, report.summary()
    # worth 0.5 s, node 12 is dropped unless a plan passes it on the way (a re-plan may pick it up)
    if 12 not in report.served:
        assert check_wire(wire, len(inst["nodes"]), []).missing == [12]
