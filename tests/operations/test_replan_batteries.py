"""Re-planning plans batteries: each robot goes on with the energy it has at its resume point,
charges begun before are kept, a robot charging at the re-plan finishes its charge, and the new
part charges where it must — on hand-timed lines with hand-checked energies, then the validator
against forged re-plans, the re-planned file, the command line and random shifts, each judged
by an energy walk written here from the positions alone."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.battery import Battery, Charge, Charger
from beamroute.charging import route_timeline
from beamroute.cli import main
from beamroute.formats import solution_to_dict
from beamroute.instance import Instance, generate
from beamroute.operations import ReplanError, events_from_dict, from_plan, replan
from beamroute.operations.document import schedule_to_dict
from beamroute.operations.replan import split_replan
from beamroute.plan import Plan
from beamroute.solvers import solve
from beamroute.verify.files import check_solution_dict
from beamroute.verify.plan_checks import validate
from beamroute.verify.replan import check_replan
from conftest import examples
from test_batteries import battery_instances
from test_batteries import line as battery_line


def ev(*events):
    return events_from_dict({"format": "beamroute.events/1", "events": list(events)})


def line(capacity_wh: float = 10.0, robots: int = 1) -> Instance:
    """``test_batteries.line`` with waiting allowed: nodes at x = 10 and 20 m from the depot at 0
    (robot 2's at y = 1), 1 m/s, 1 s services; 0.25 Wh per metre, a 1 Wh reserve, a battery of
    ``capacity_wh``; a 3600 W charger (1 Wh/s) at node 1."""
    inst = battery_line(wait=True, robots=robots)
    return inst.replace(batteries=(Battery(capacity_wh, capacity_wh, 1.0, 0.25),) * robots)


def charged(inst: Instance, routes, charges) -> Plan:
    """``routes`` with ``charges`` (on arrival), timed and charged as the validator does."""
    tls = [route_timeline(inst, k, r, [0.0] * len(r), charges[k]) for k, r in enumerate(routes)]
    plan = Plan(tuple(map(tuple, routes)), tuple(t.starts for t in tls), tuple(t.back for t in tls))
    plan = plan.with_charges([t.charges for t in tls])
    assert validate(inst, plan, "ca") == []
    return plan


@pytest.fixture
def at_the_dock():
    """Robot 1: node 1 at 10..11 s (7.5 Wh left of 10), a 4 s stay at the dock at 11..15 s (full
    after 2.5 s: 2.5 Wh gained), node 2 at 25..26 s, home at 46 s with 2.5 Wh left."""
    inst = line()
    return from_plan(inst, charged(inst, [[1, 2]], [[Charge(0, 1, 0.0, 4.0, 0.0)]]), "ca")


def energy_walk(schedule, seconds: bool = False) -> list[float]:
    """Every robot's energy after each leg, service and charge of its stitched track, from the
    stops' positions (euclidean metres; ``seconds``: from the seconds driven × the speed, as
    the simulator's realised legs cost) alone: a second implementation of the battery rule."""
    inst = schedule.instance
    out = []
    for tr in schedule.tracks:
        bat = inst.batteries[tr.robot]
        E = bat.initial_wh
        for a, b in zip(tr.stops, tr.stops[1:]):
            if not math.isfinite(b.arrive):
                continue
            E -= bat.wh_per_m * ((b.arrive - a.leave) * inst.speed if seconds else math.dist(a.xy, b.xy))
            out.append(E)
            if b.kind == "task":
                E -= bat.wh_per_service_s * (b.leave - b.begin)
            if b.kind == "charge":
                E += min(inst.chargers[b.charger].rate_w * (b.leave - b.begin) / 3600.0, bat.capacity_wh - E)
            out.append(E)
    return out


def test_a_robot_charging_at_the_replan_finishes_its_charge(at_the_dock):
    s = at_the_dock
    (c,) = s.plan.route_charges(0)
    assert (c.start, c.end, c.wh) == pytest.approx((11.0, 15.0, 2.5))
    new = replan(s, ev({"at_s": 12.0, "type": "delay", "robot": 1, "delay_s": 3.0}), "cpsat", 10)
    rs = new.step.residual.resumes[0]
    assert rs.carries_charge == 0 and rs.energy_wh == pytest.approx(10.0)  # the charge is done (full)
    assert rs.stop.leave == pytest.approx(c.end + 3.0)
    assert new.plan.route_charges(0)[0] == c  # kept as it was
    assert new.plan.routes == ((1, 2),) and new.plan.start[0][1] == pytest.approx(c.end + 3.0 + 10.0)
    assert check_replan(s, 12.0, new.step.events, new.plan, "ca") == []
    assert min(energy_walk(new)) >= 1.0 - 1e-9
    doc = schedule_to_dict(new)
    assert doc["history"][0]["robots"][0]["charging"] == "dock"
    assert check_solution_dict(doc) == []


def test_energy_at_a_resume_point_mid_leg_is_hand_checked():
    inst = line(capacity_wh=12.0)
    s = from_plan(inst, _timed(inst), "ca")
    new = replan(s, ev({"at_s": 5.0, "type": "delay", "robot": 1, "delay_s": 2.0}), "cpsat", 10)
    rs = new.step.residual.resumes[0]
    assert rs.stop.xy == pytest.approx((5.0, 0.0)) and rs.energy_wh == pytest.approx(12.0 - 0.25 * 5.0)
    # the residual battery starts higher by its anchor's service (no service energy here: the same)
    assert new.step.residual.instance.batteries[0].initial_wh == pytest.approx(10.75)
    assert check_replan(s, 5.0, new.step.events, new.plan, "ca") == []
    assert schedule_to_dict(new)["history"][0]["robots"][0]["energy_wh"] == pytest.approx(10.75)


def _timed(inst: Instance) -> Plan:
    tl = route_timeline(inst, 0, [1, 2], [0.0, 0.0])
    return Plan(((1, 2),), (tl.starts,), (tl.back,))


def test_a_new_task_makes_a_charge_necessary():
    # 12 Wh: 1, 2 and home is 40 m = 10 Wh (2 left, above the 1 Wh reserve): no charge; a task
    # at 30 m makes it 60 m = 15 Wh: the robot must charge
    inst = line(capacity_wh=12.0)
    s = from_plan(inst, _timed(inst), "ca")
    assert s.plan.charges == ()
    new = replan(s, ev({"at_s": 5.0, "type": "new_task", "xy_m": [30.0, 0.0], "service_s": 1.0}), "heuristic", 1)
    assert sorted(new.plan.routes[0]) == [1, 2, 3] and len(new.plan.route_charges(0)) >= 1
    assert check_replan(s, 5.0, new.step.events, new.plan, "ca") == []
    assert min(energy_walk(new)) >= 1.0 - 1e-9
    bare = new.plan.with_charges([()])
    found = check_replan(s, 5.0, new.step.events, bare, "ca")
    assert "energy" in {v.kind for v in found}


def test_a_charge_begun_before_the_replan_is_frozen(at_the_dock):
    s = at_the_dock
    events = ev({"at_s": 20.0, "type": "delay", "robot": 1, "delay_s": 1.0})
    new = replan(s, events, "cpsat", 10)
    (c,) = s.plan.route_charges(0)
    assert new.step.residual.resumes[0].frozen_charges == (c,)
    assert check_replan(s, 20.0, events, new.plan, "ca") == []
    moved = new.plan.with_charges([(Charge(0, 1, c.start + 1.0, c.end + 1.0, c.wh),)])
    _, sub, problems = split_replan(s, 20.0, events, moved)
    assert sub is None and [p.kind for p in problems] == ["frozen"] and "charges begun by 20 s" in problems[0].message


def test_a_running_charge_keeps_its_charger_from_other_robots():
    # robot 1 stays at the dock (node 1) 11..41 s; robot 2 queues there after node 3 and charges
    # 41..44 s; re-planned at 12 s, it must still wait until robot 1's charge ends
    inst = line(robots=2)
    plan = charged(inst, [[1, 2], [3, 4]], [[Charge(0, 1, 0.0, 30.0, 0.0)], [Charge(0, 1, 41.0, 44.0, 0.0)]])
    s = from_plan(inst, plan, "ca")
    events = ev({"at_s": 12.0, "type": "delay", "robot": 2, "delay_s": 1.0})
    new = replan(s, events, "cpsat", 10)
    res = new.step.residual.instance
    assert res.chargers[0].conflicts == (1,)  # robot 1's anchor: its charge runs on
    assert check_replan(s, 12.0, events, new.plan, "ca") == []
    end = s.plan.route_charges(0)[0].end
    for c in new.plan.route_charges(1):
        assert c.start >= end - 1e-6 or c.charger != 0


def test_replan_on_the_command_line_plans_the_charge_and_validate_checks_it(tmp_path):
    inst = line(capacity_wh=12.0)
    (tmp_path / "plan.json").write_text(json.dumps(solution_to_dict(inst, solve(inst, "ca", "cpsat", time_limit=5))))
    events = {"format": "beamroute.events/1", "events": [{"at_s": 5.0, "type": "new_task", "xy_m": [30, 0]}]}
    (tmp_path / "ev.json").write_text(json.dumps(events))
    out = tmp_path / "new.json"
    assert main(["replan", str(tmp_path / "plan.json"), "-e", str(tmp_path / "ev.json"), "-o", str(out)]) == 0
    assert main(["validate", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["routes"][0]["charges"] and doc["history"][0]["robots"][0]["energy_wh"] == pytest.approx(10.75)
    forged = json.loads(out.read_text())
    forged["history"][0]["robots"][0]["energy_wh"] = 11.5
    assert any(v.kind == "claim" and "energy_wh" in v.message for v in check_solution_dict(forged))
    del forged["history"][0]["robots"][0]["energy_wh"]
    assert any("robots[0].energy_wh is missing" in v.message for v in check_solution_dict(forged))
    stripped = json.loads(out.read_text())
    for doc_routes in (stripped["routes"], stripped["history"][0]["routes"]):
        doc_routes[0]["charges"] = []
    assert {v.kind for v in check_solution_dict(stripped)} & {"energy"}


def energy_walk_tracks(inst: Instance, tracks, seconds: bool = False) -> list[float]:
    """:func:`energy_walk` of bare tracks (the simulator's outcome)."""
    return energy_walk(type("S", (), {"instance": inst, "tracks": tracks})(), seconds)


def test_a_simulated_shift_without_noise_charges_as_planned():
    from beamroute.operations.simulate import SimParams, simulate, summary

    inst = line()  # robot 1 must charge once: 1, 2 and home is 40 m = 10 Wh of its 10 Wh
    out = simulate(inst, SimParams(travel_cv=0, service_cv=0, solver="cpsat", shift_s=1000), seed=0)
    (tr,) = out.tracks
    assert [s.kind for s in tr.stops].count("charge") == 1 == out.charges
    row = summary(out)
    assert row["charges"] == 1 and row["energy_shortfalls"] == 0 and out.shortfalls == []
    assert min(energy_walk_tracks(inst, out.tracks)) >= 1.0 - 1e-9
    assert "charges" not in summary(simulate(line().replace(batteries=None, chargers=()), SimParams(solver="cpsat")))


def test_slow_legs_cost_energy_and_shortfalls_are_reported():
    from beamroute.operations.simulate import SimParams, simulate, summary

    inst = line()
    found = []
    for seed in range(6):  # legs × a gamma factor of cv 0.8: some shifts drive longer than planned
        out = simulate(inst, SimParams(travel_cv=0.8, service_cv=0, solver="cpsat", shift_s=1000), seed=seed)
        assert min(energy_walk_tracks(inst, out.tracks)) >= 1.0 - 1e-9  # by metres: as planned
        by_seconds = min(energy_walk_tracks(inst, out.tracks, seconds=True))
        assert summary(out)["energy_shortfalls"] == len(out.shortfalls)
        if by_seconds < 1.0 - 1e-6:
            (f,) = out.shortfalls
            assert f["robot"] == 1 and f["lowest_wh"] == pytest.approx(by_seconds) and f["reserve_wh"] == 1.0
        else:
            assert out.shortfalls == []
        found.append(bool(out.shortfalls))
        # a leg costing its planned seconds (leg_energy="planned"): the plan's energy, no shortfall
        p = SimParams(travel_cv=0.8, service_cv=0, solver="cpsat", shift_s=1000, leg_energy="planned")
        planned = simulate(inst, p, seed=seed)
        assert planned.shortfalls == [] and summary(planned)["energy_shortfalls"] == 0
    assert any(found) and not all(found)
    with pytest.raises(ValueError, match="leg_energy must be one of driven, planned"):
        SimParams(leg_energy="metres")


def test_simulate_on_the_command_line_writes_the_charges(tmp_path):
    from beamroute.formats import instance_to_dict

    f = tmp_path / "line.json"
    f.write_text(json.dumps(instance_to_dict(line())))
    args = ["simulate", str(f), "--out", str(tmp_path / "o"), "--solver", "cpsat", "--travel-cv", "0"]
    assert main([*args, "--service-cv", "0", "--no-figures", "--executor", "serial"]) == 0
    timeline = (tmp_path / "o" / "timeline_ca.csv").read_text().splitlines()
    assert timeline[0].endswith(",charger,wh") and any(",charge," in r and ",dock," in r for r in timeline)
    charging = json.loads((tmp_path / "o" / "charging_ca.json").read_text())
    assert charging == {"shortfalls": [], "charger_overruns": [], "collisions": [], "stranded": []}
    assert "charges" in (tmp_path / "o" / "summary.csv").read_text().splitlines()[0]
    assert main([*args, "--leg-energy", "metres"]) == 2


@pytest.mark.slow
@settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    frac=st.floats(0.05, 0.95),
    kind=st.sampled_from(["delay", "new_task", "robot_down"]),
)
def test_random_replans_with_batteries_validate_and_keep_the_reserve(seed, frac, kind):
    inst = generate("A", nodes=8, robots=2, seed=seed, allow_wait=bool(seed % 2))
    bat = Battery(capacity_wh=40.0, initial_wh=40.0, reserve_wh=4.0, wh_per_m=0.2, wh_per_service_s=0.01)
    dock = (float(inst.depot_xy[0]) + 5.0, float(inst.depot_xy[1]) + 5.0)
    inst = inst.replace(batteries=(bat, bat), chargers=(Charger("c0", dock, rate_w=7200.0),))
    res = solve(inst, "ca", "heuristic", time_limit=0.5, seed=seed)
    if res.plan is None:
        return
    s = from_plan(inst, res.plan, "ca")
    t = frac * res.plan.makespan()
    raw = {
        "delay": {"at_s": t, "type": "delay", "robot": 1, "delay_s": 20.0},
        "new_task": {"at_s": t, "type": "new_task", "xy_m": [-20.0, 20.0], "service_s": 5.0},
        "robot_down": {"at_s": t, "type": "robot_down", "robot": 2},
    }[kind]
    try:
        new = replan(s, ev(raw), "heuristic", 0.5, seed=seed)
    except ReplanError as exc:  # no plan within the windows or the energy: said so
        assert "no plan" in str(exc)
        return
    assert check_replan(s, t, new.step.events, new.plan, "ca") == []
    assert check_solution_dict(schedule_to_dict(new)) == []
    assert min(energy_walk(new)) >= bat.reserve_wh - 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_a_simulated_shift_with_arrivals_and_failures_follows_the_energy(seed):
    from beamroute.operations.simulate import SimParams, simulate, summary

    inst = generate("A", nodes=12, robots=2, seed=3, allow_wait=True)
    bat = Battery(capacity_wh=40.0, initial_wh=40.0, reserve_wh=4.0, wh_per_m=0.2, wh_per_service_s=0.01)
    dock = (float(inst.depot_xy[0]) + 5.0, float(inst.depot_xy[1]) + 5.0)
    inst = inst.replace(batteries=(bat, bat), chargers=(Charger("c0", dock, rate_w=7200.0),))
    p = SimParams(service_cv=0.3, travel_cv=0.3, arrival_rate_per_h=60, failures_per_h=5.0, repair_s=30.0)
    out = simulate(inst, p, seed=seed)
    row = summary(out)
    assert out.replans >= 1 and row["charges"] == out.charges >= 1
    for tr in out.tracks:
        for s in tr.stops:
            if s.kind == "charge":  # a realised charge gains at most the charger's power for its stay
                assert 0.0 <= s.wh <= 7200.0 * (s.leave - s.begin) / 3600.0 + 1e-9
    low = {f["robot"]: f["lowest_wh"] for f in out.shortfalls}
    for tr in out.tracks:
        walk = energy_walk_tracks(out.instance, (tr,), seconds=True)
        if min(walk) < bat.reserve_wh - 1e-6:
            assert low[tr.robot + 1] == pytest.approx(min(walk))
        else:
            assert tr.robot + 1 not in low


def test_realised_charges_over_capacity_or_interfering_are_counted():
    from beamroute.operations.outcome import _charging
    from beamroute.operations.state import Stop, Track

    inst = battery_line(wait=True, robots=2).replace(conflicts=np.array([[1, 3]]))  # the dock (node 1) and node 3
    home = Stop("start", (0.0, 0.0), None, None, 0.0, 0.0, 0.0)
    dock = ((10.0, 0.0), None)
    t1 = Track(0, (home, Stop("charge", *dock, None, 10.0, 11.0, 41.0, None, 0, 5.0)))
    t2 = Track(
        1,
        (
            home,
            Stop("task", (10.0, 1.0), None, 3, 14.0, 15.0, 16.0),  # served during robot 1's charge
            Stop("charge", *dock, None, 17.0, 20.0, 30.0, None, 0, 5.0),  # while robot 1 charges: capacity 1
        ),
    )
    t = np.array([np.nan, np.nan, np.nan, 15.0, np.nan])
    rob = np.array([0, 0, 0, 2, 0])
    overruns, hits = _charging(inst, (t1, t2), t, np.ones(4), rob)
    assert overruns == [{"charger": "dock", "robot": 2, "at_s": 20.0, "running": 1}]
    assert hits == [{"charger": "dock", "robots": [1, 2], "node": 3, "overlap_s": 1.0, "at_s": 15.0}]
    # one after the other, and the service outside the charge: nothing
    t2b = Track(
        1,
        (
            home,
            Stop("task", (10.0, 1.0), None, 3, 4.0, 5.0, 6.0),
            Stop("charge", *dock, None, 41.0, 41.0, 50.0, None, 0, 5.0),
        ),
    )
    assert _charging(inst, (t1, t2b), np.array([np.nan, np.nan, np.nan, 5.0, np.nan]), np.ones(4), rob) == ([], [])


@settings(max_examples=examples(6), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=battery_instances())
def test_a_track_follows_the_energy_the_validator_does(inst):
    """track_energy (the re-plan's and the simulator's) and route_timeline (the validator's)
    give every robot the same energy on arrival at every node and at the end of each service,
    on the plans the heuristic makes with charges."""
    from beamroute.operations.state import track_energy

    res = solve(inst, "ca", "heuristic", time_limit=0.3, seed=0)
    if res.plan is None:
        return
    s = from_plan(inst, res.plan, "ca")
    for k, tr in enumerate(s.tracks):
        tl = route_timeline(inst, k, res.plan.routes[k], res.plan.start[k], res.plan.route_charges(k))
        tasks = [i for i, st in enumerate(tr.stops) if st.kind == "task"]
        assert len(tasks) == len(tl.energy)
        for i, on_arrival, after in zip(tasks, tl.energy, tl.served_energy):
            assert track_energy(inst, tr, i, tr.stops[i].arrive) == pytest.approx(on_arrival, abs=1e-9)
            assert track_energy(inst, tr, i + 1, tr.stops[i].leave) == pytest.approx(after, abs=1e-9)
        end = len(tr.stops) - 1
        assert track_energy(inst, tr, end, tr.stops[end].arrive) == pytest.approx(tl.back_energy, abs=1e-9)


def test_a_robot_whose_realised_battery_runs_empty_is_stranded():
    """A realised shift (hand-made tracks) where robot 1's first leg took 60 s instead of 10:
    at 80 s it is on its way home with −9.25 Wh. The simulator's re-plan strands it (down for
    good, listed) and re-plans without it instead of failing."""
    from beamroute.objective import Objective
    from beamroute.operations.events import Event
    from beamroute.operations.outcome import Outcome
    from beamroute.operations.simulate import SimParams, _replan_stranding, _schedule
    from beamroute.operations.state import Stop, Track

    inst = line(robots=2)
    home = Stop("start", (0.0, 0.0), None, None, 0.0, 0.0, 0.0)
    t1 = Track(
        0,
        (
            home,
            Stop("task", (10.0, 0.0), None, 1, 60.0, 60.0, 61.0),
            Stop("task", (20.0, 0.0), None, 2, 71.0, 71.0, 72.0),
            Stop("task", (20.0, 1.0), None, 4, 73.0, 73.0, 74.0),
            Stop("end", (0.0, 0.0), None, None, 94.03, 94.03, math.inf),
        ),
    )
    t2 = Track(
        1,
        (
            home,
            Stop("task", (10.0, 1.0), None, 3, 10.05, 10.05, 11.05),
            Stop("end", (0.0, 0.0), None, None, 21.1, 21.1, math.inf),
        ),
    )
    sched = _schedule(inst, (t1, t2), "ca", frozenset(), frozenset(), Objective())
    out = Outcome(inst, sched.tracks, "ca")
    events = [Event(at=80.0, type="delay", robot=2, delay=1.0)]
    new = _replan_stranding(sched, 80.0, events, SimParams(solver="cpsat"), 0, out)
    assert [s["robot"] for s in out.stranded] == [1] and out.stranded[0]["energy_wh"] < 0
    assert new.down == frozenset({0}) and new.step is not None
    assert out.stranded[0]["energy_wh"] == pytest.approx(10.0 - 0.25 * (60.0 + 10.0 + 1.0 + 6.0))
