"""Forged re-planned solution files (acceptance): ``beamroute validate`` must reject
every forgery — exit 1 (a violation) or 2 (malformed: one line, no traceback) — and
``beamroute replan`` must refuse a forged plan to re-plan (exit 2).

Honest files are made with ``beamroute replan`` on six instances: euclidean (scenario A, a chain
of 3 re-plans: new task, delay, cancel, robot down, window), soft windows with a mixed fleet
(speeds), the Open-RMF lane graph ``examples/floor_rmf.yaml`` (delay, down, up), a travel
matrix (chain of 3, hand-made ``plan_by_hand``), a weighted objective with fleet task lists and
``rate_aware`` (heuristic). Each forgery edits one field or one meaning; the few edits that
are harmless (unknown fields, a claim left out) must still validate."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from beamroute.cli import main
from beamroute.operations import replan
from beamroute.operations.document import schedule_to_dict

from .test_replan_matrix import ev, plan_by_hand

ROOT = Path(__file__).resolve().parents[2]


def run(capsys, tmp: Path, doc, *argv: str) -> tuple[int, str]:
    p = tmp / "forged.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    capsys.readouterr()
    rc = main([*(argv or ("validate",)), str(p)])  # a traceback would raise here
    out = capsys.readouterr()
    return rc, out.out + out.err


def _write(path: Path, data) -> str:
    path.write_text(json.dumps(data))
    return str(path)


def _instances(d: Path) -> dict[str, tuple[str, list[str], dict, list[str]]]:
    """name -> (instance file, solve options, events, replan options)."""
    assert main(["generate", "--scenario", "A", "-n", "6", "-k", "2", "--seed", "1", "-o", str(d / "euc.json")]) == 0
    assert (
        main(
            [
                "generate",
                "--floor",
                str(ROOT / "examples" / "floor_rmf.yaml"),
                "--random-tasks",
                "5",
                "-k",
                "2",
                "--seed",
                "3",
                "-o",
                str(d / "rmf.json"),
            ]
        )
        == 0
    )
    euc = json.loads((d / "euc.json").read_text())
    soft = copy.deepcopy(euc)
    for k, n in enumerate(soft["nodes"]):
        n["late_weight"] = [0.5, 1.0, 2.0, 0, 1.0, 0][k]
        n["window_s"] = [0, [300, 25, 40, 300, 20, 300][k]]
    soft["fleet"] = [
        {"name": "tug", "speed_mps": euc["speed_mps"] * 1.5},
        {"name": "slow", "speed_mps": euc["speed_mps"] * 0.8},
    ]
    fleet = copy.deepcopy(euc)
    fleet["fleet"] = [{"name": "a"}, {"name": "b", "speed_mps": euc["speed_mps"] * 0.7, "tasks": [1, 4, 5, 6]}]
    chain = [
        {
            "at_s": 10.0,
            "type": "new_task",
            "xy_m": [12.0, 20.0],
            "service_s": 4.0,
            "window_s": [10, 200],
            "late_weight": 1.5,
        },
        {"at_s": 10.0, "type": "delay", "robot": 1, "delay_s": 15.0},
        {"at_s": 20.0, "type": "cancel_task", "node": 1},
        {"at_s": 20.0, "type": "robot_down", "robot": 2},
        {"at_s": 30.0, "type": "window", "node": 3, "window_s": [0, 120]},
    ]
    soft_chain = copy.deepcopy(chain)
    soft_chain[2]["node"], soft_chain[4]["window_s"] = 4, [0, 35]
    short = [
        {"at_s": 10.0, "type": "delay", "robot": 2, "delay_s": 5.0},
        {"at_s": 18.0, "type": "new_task", "xy_m": [5.0, 5.0], "service_s": 3.0},
    ]
    rmf = [
        {"at_s": 5.0, "type": "new_task", "at_node": 2, "service_s": 2.0},
        {"at_s": 5.0, "type": "delay", "robot": 2, "delay_s": 6.0},
        {"at_s": 20.0, "type": "robot_down", "robot": 1},
        {"at_s": 25.0, "type": "robot_up", "robot": 1},
    ]
    cp = ["--solver", "cpsat", "--time-limit", "5"]
    heur = ["--solver", "heuristic", "--time-limit", "0.5"]
    return {
        "euc": (str(d / "euc.json"), cp, chain, cp),
        "soft": (_write(d / "soft.json", soft), cp, soft_chain, cp),
        "rmf": (str(d / "rmf.json"), cp, rmf, cp),
        "wt": (_write(d / "fleet.json", fleet), [*cp, "--objective", "weighted"], short, cp),
        "ra": (str(d / "euc.json"), [*heur, "--objective", "rate_aware", "--rate-weight", "0.01"], short, heur),
    }


@pytest.fixture(scope="module")
def bases(tmp_path_factory) -> dict[str, dict]:
    d = tmp_path_factory.mktemp("forge")
    out = {}
    for name, (inst, solve_opts, events, replan_opts) in _instances(d).items():
        assert main(["solve", inst, *solve_opts, "--json", str(d / f"{name}_plan.json")]) == 0
        evs = _write(d / f"{name}_ev.json", {"format": "beamroute.events/1", "events": events})
        assert (
            main(["replan", str(d / f"{name}_plan.json"), "-e", evs, "-o", str(d / f"{name}_re.json"), *replan_opts])
            == 0
        ), name
        out[name] = json.loads((d / f"{name}_re.json").read_text())
    new = replan(
        plan_by_hand(),
        ev(
            {"at_s": 18.0, "type": "delay", "robot": 1, "delay_s": 4.0},
            {"at_s": 18.0, "type": "new_task", "at_node": 3, "service_s": 2.0},
            {"at_s": 25.0, "type": "cancel_task", "node": 4},
            {"at_s": 30.0, "type": "robot_down", "robot": 1},
        ),
        "cpsat",
        5,
    )
    out["mat"] = json.loads(json.dumps(schedule_to_dict(new)))
    for name, doc in out.items():
        assert main(["validate", _write(d / "check.json", doc)]) == 0, name
    out["plain"] = json.loads((d / "euc_plan.json").read_text())
    return out


# ------------------------------------------------------------------ forgeries
def root(d):
    """The original plan (from scratch)."""
    return d["original"]


def last(d):
    """The last re-plan of the history."""
    return d["history"][-1]


def prev_doc(d):
    """What the last re-plan re-planned: the re-plan before it, or the original plan."""
    return d["history"][-2] if len(d["history"]) > 1 else d["original"]


def live(d):
    """(route index, position) of the first new (not frozen) service of a live robot."""
    frozen = {r["robot"]: len(r["frozen"]) for r in last(d)["robots"]}
    for k, r in enumerate(d["routes"]):
        if r["robot"] not in last(d)["down"] and len(r["nodes"]) > frozen[r["robot"]]:
            return k, frozen[r["robot"]]
    raise LookupError("no live service")


def event(d, kind):
    """The first event of ``kind`` in the history, from the last re-plan back."""
    for entry in reversed(d["history"]):
        found = [e for e in entry["events"] if e["type"] == kind]
        if found:
            return found[0]
    raise LookupError(kind)


def first(xs):
    if not xs:
        raise LookupError("empty")
    return xs[0]


def _move_frozen(d):
    a, b = d["routes"][0], d["routes"][1]
    b["nodes"].insert(0, a["nodes"].pop(0))
    b["arrival_s"].insert(0, a["arrival_s"].pop(0))


def _drop_live(d):
    k, _ = live(d)
    d["routes"][k]["nodes"].pop()
    d["routes"][k]["arrival_s"].pop()


def _dup_live(d):
    k, i = live(d)
    r = d["routes"][k]
    r["nodes"].append(r["nodes"][i])
    r["arrival_s"].append(r["return_s"] - 1e-3)


def _serve(d, v):
    k, _ = live(d)
    r = d["routes"][k]
    r["nodes"].append(v)
    r["arrival_s"].append(r["return_s"])
    r["return_s"] += 60


def _down_serves(d):
    k, _ = live(d)
    r = d["routes"][k]
    v, _t = r["nodes"].pop(), r["arrival_s"].pop()
    rd = d["routes"][first(last(d)["down"]) - 1]
    rd["nodes"].append(v)
    rd["arrival_s"].append(rd["return_s"] + 50)
    rd["return_s"] += 100


def _shift_events(d, dt):
    for e in last(d)["events"]:
        e["at_s"] += dt


def _at(d, t):
    last(d)["at_s"] = t
    for e in last(d)["events"]:
        e["at_s"] = t


def _halve(e, key):
    e[key] /= 2


def _set(obj, **kw):
    if any(k not in obj for k in kw):
        raise LookupError(kw)
    obj.update(kw)


def _windows(inst, w=(0, 5000)):
    for n in inst["nodes"]:
        n["window_s"] = list(w)


def _late_weights(inst):
    soft = [n for n in inst["nodes"] if n.get("late_weight")]
    for n in first(soft) and soft:
        n["late_weight"] = 0.01


def _matrix_row(inst):
    inst["travel"]["matrix_s"][1] = [x * 0.5 for x in inst["travel"]["matrix_s"][1]]


def _faster(inst):
    first(inst.get("fleet"))
    for r in inst["fleet"]:
        r["speed_mps"] = r.get("speed_mps", 1.0) * 3


def _fleet_task(d):
    tasks = d["instance"]["fleet"][1]["tasks"]
    k, i = live(d)
    r = d["routes"][k]
    v = first([v for v in r["nodes"][i:] if v not in tasks])
    j = r["nodes"].index(v)
    r["nodes"].pop(j)
    r["arrival_s"].pop(j)
    o = d["routes"][1 - k]
    o["nodes"].append(v)
    o["arrival_s"].append(o["return_s"] + 20)
    o["return_s"] += 60


def _new_task_place(d):
    e = event(d, "new_task")
    if "at_node" in e:
        e["at_node"] = 1 if e["at_node"] != 1 else 2
    else:
        e["xy_m"] = [e["xy_m"][0] + 30, e["xy_m"][1]]


def _optimal_lie(d):
    d.update(status="optimal", bound_s=d["objective_s"], gap=0.0)
    res = last(d)["residual"]
    if res["bound_s"] is not None:
        res["bound_s"] *= 0.8


def _residual_feasible(d):
    if d["status"] != "optimal":
        raise LookupError("already feasible")
    res = last(d)["residual"]
    res["status"] = "feasible"
    res["bound_s"] *= 0.9


def _prev_replan(d):
    """The re-plan before the last one."""
    if len(d["history"]) < 2:
        raise LookupError("previous is from scratch")
    return d["history"][-2]


FORGERIES = {
    # the plan
    "frozen_start": lambda d: d["routes"][0]["arrival_s"].__setitem__(0, d["routes"][0]["arrival_s"][0] + 0.5),
    "frozen_moved_to_other_robot": _move_frozen,
    "routes_robots_swapped": lambda d: (
        d["routes"].reverse() or [r.update(robot=k + 1) for k, r in enumerate(d["routes"])]
    ),
    "live_task_dropped": _drop_live,
    "live_task_twice": _dup_live,
    "cancelled_task_served": lambda d: _serve(d, first(last(d)["cancelled"])),
    "down_robot_serves": _down_serves,
    "live_start_earlier": lambda d: d["routes"][live(d)[0]]["arrival_s"].__setitem__(
        live(d)[1], d["routes"][live(d)[0]]["arrival_s"][live(d)[1]] - 5
    ),
    "live_return_earlier": lambda d: d["routes"][live(d)[0]].update(return_s=d["routes"][live(d)[0]]["return_s"] - 5),
    "fleet_task_list_broken": _fleet_task,
    "previous_frozen_start": lambda d: prev_doc(d)["routes"][0]["arrival_s"].__setitem__(
        0, prev_doc(d)["routes"][0]["arrival_s"][0] + 0.5
    ),
    # the events and the chain
    "last_event_deleted": lambda d: last(d)["events"].pop(),
    "events_emptied": lambda d: last(d).update(events=[]),
    "event_times_later": lambda d: _shift_events(d, 3.0),
    "replan_at_later": lambda d: last(d).update(at_s=last(d)["at_s"] + 3),
    "replan_at_earlier": lambda d: last(d).update(at_s=last(d)["at_s"] - 3),
    "replan_before_previous_replan": lambda d: _at(d, _prev_replan(d)["at_s"] - 1),
    "replan_at_negative": lambda d: _at(d, -50.0),
    "replan_after_depot_closes": lambda d: _at(d, 1e5),
    "delay_shorter": lambda d: _halve(event(d, "delay"), "delay_s"),
    "down_event_other_robot": lambda d: event(d, "robot_down").update(robot=3 - event(d, "robot_down")["robot"]),
    "cancel_event_other_node": lambda d: event(d, "cancel_task").update(node=event(d, "cancel_task")["node"] % 3 + 2),
    "new_task_elsewhere": _new_task_place,
    "new_task_shorter_service": lambda d: event(d, "new_task").update(service_s=0.5),
    "new_task_late_weight_lower": lambda d: _set(event(d, "new_task"), late_weight=0.01),
    "previous_skipped": lambda d: d["history"].remove(_prev_replan(d)),
    "scheme_cua": lambda d: d.update(scheme="cua"),
    "previous_scheme_cua": lambda d: root(d).update(scheme="cua"),
    # the embedded instances
    "instance_windows_wider": lambda d: _windows(d["instance"]),
    "root_windows_wider": lambda d: _windows(root(d)["instance"]),
    "previous_windows_wider": lambda d: _set(event(d, "window"), window_s=[0, 5000]),
    "root_conflicts_dropped": lambda d: root(d)["instance"].update(conflicts={"model": "none"}),
    "root_late_weights_lower": lambda d: _late_weights(root(d)["instance"]),
    "root_matrix_row_halved": lambda d: _matrix_row(root(d)["instance"]),
    "root_fleet_faster": lambda d: _faster(root(d)["instance"]),
    "instance_fleet_faster": lambda d: _faster(d["instance"]),
    "root_fleet_tasks_dropped": lambda d: (
        [r.pop("tasks") for r in root(d)["instance"]["fleet"] if "tasks" in r] or first([])
    ),
    # the stated numbers
    "objective_lower": lambda d: d.update(objective_s=d["objective_s"] - 1),
    "objective_huge": lambda d: d.update(objective_s=1e308),
    "travel_lower": lambda d: d.update(travel_time_s=d["travel_time_s"] - 1),
    "makespan_lower": lambda d: d.update(makespan_s=d["makespan_s"] - 1),
    "optimal_with_wrong_bound": lambda d: d.update(
        status="optimal", bound_s=d["objective_s"] - 2, gap=0.0, objective_s=d["objective_s"] - 2
    ),
    "bound_above_objective": lambda d: d.update(bound_s=d["objective_s"] * 1.01, gap=None),
    "optimal_and_bound_lie": _optimal_lie,
    "optimal_but_residual_feasible": _residual_feasible,
    "collision_claimed": lambda d: d.update(collisions=[{"nodes": [1, 2], "robots": [1, 2], "overlap_s": 1.0}]),
    "lateness_halved": lambda d: _halve(first(d.get("lateness")), "late_s"),
    "lateness_emptied": lambda d: first(d.get("lateness")) and d.update(lateness=[]),
    "rate_per_node": lambda d: d["rate"]["per_node_mbps"].__setitem__(0, d["rate"]["per_node_mbps"][0] + 100),
    "rate_overall": lambda d: d["rate"].update(overall_mbps=d["rate"]["overall_mbps"] + 100),
    "previous_objective_higher": lambda d: prev_doc(d).update(objective_s=prev_doc(d)["objective_s"] + 1),
    "objective_name_makespan": lambda d: d.update(objective_name="makespan"),
    "objective_weights_changed": lambda d: _set(d, objective_weights=[2.0, 0.5]),
    "rate_weight_zero": lambda d: _set(d["objective_spec"], rate_weight_s_per_mbit=0.0),
    "objective_spec_removed": lambda d: d.pop("objective_spec"),
    # the replan block's fields for people
    "resume_at_node": lambda d: [r.update(at_node=0 if r.get("at_node") else 1) for r in last(d)["robots"]],
    "resume_xy": lambda d: last(d)["robots"][0].update(xy_m=[999.0, 999.0]),
    "resume_ready": lambda d: last(d)["robots"][0].update(ready_s=0.0),
    "resume_frozen": lambda d: last(d)["robots"][0].update(frozen=[]),
    "cancelled_list": lambda d: last(d).update(cancelled=[first(last(d)["cancelled"])] and []),
    "down_list": lambda d: last(d).update(down=[first(last(d)["down"])] and []),
    "changes_of_previous": lambda d: _prev_replan(d).update(changes=[first(_prev_replan(d)["changes"])] and []),
    "resume_of_previous": lambda d: _prev_replan(d)["robots"][0].update(at_s=_prev_replan(d)["robots"][0]["at_s"] + 7),
    "replan_weights": lambda d: last(d).update(weights=[2.0, 1.0]),
    "residual_nodes": lambda d: last(d)["residual"].update(nodes=99),
    "residual_objective_lower": lambda d: last(d)["residual"].update(
        objective_s=last(d)["residual"]["objective_s"] - 1
    ),
    "residual_optimal_bound_high": lambda d: last(d)["residual"].update(
        status="optimal", bound_s=2 * last(d)["residual"]["objective_s"]
    ),
    # malformed
    "replan_removed": lambda d: d.pop("history"),
    "replan_null": lambda d: d.update(history=None),
    "replan_a_list": lambda d: d.update(history={}),
    "previous_an_int": lambda d: d.update(original=5),
    "previous_missing": lambda d: d.pop("original"),
    "history_emptied": lambda d: d.update(history=[]),
    "history_entry_an_int": lambda d: d["history"].__setitem__(0, 5),
    "original_replanned": lambda d: root(d).update(history=copy.deepcopy(d["history"])),
    "events_a_string": lambda d: last(d).update(events="x"),
    "at_s_a_string": lambda d: last(d).update(at_s="10"),
    "at_s_nan": lambda d: last(d).update(at_s=float("nan")),
    "at_s_huge": lambda d: last(d).update(at_s=1e308),
    "arrival_infinite": lambda d: d["routes"][0]["arrival_s"].__setitem__(-1, 1e400),
    "unknown_event_field": lambda d: last(d)["events"][0].update(zzz=1),
    "route_of_a_third_robot": lambda d: d["routes"].append({"robot": 3, "nodes": [], "arrival_s": [], "return_s": 0}),
    "routes_emptied": lambda d: d.update(routes=[]),
    "residual_status_unknown": lambda d: last(d)["residual"].update(status="great"),
}

#: Truly harmless edits: they change nothing the file asserts about the shift, as for a plan
#: from scratch (unknown fields are ignored there too; a claim left out is not checked).
HARMLESS = {
    "unknown_top_field": lambda d: d.update(zzz={"a": 1}),
    "unknown_replan_field": lambda d: last(d).update(zzz=1),
    "lateness_left_out": lambda d: first(d.get("lateness")) and d.pop("lateness"),
    "residual_runtime": lambda d: last(d)["residual"].update(runtime_s=123.0),
}

BASES = ("euc", "soft", "rmf", "mat", "wt", "ra")


def forged(bases, base, fn):
    """``fn`` applied to a copy of a base file; the routes at the top are the last re-plan's, so a
    forged plan is copied there too (``None``: the forgery does not apply)."""
    doc = copy.deepcopy(bases[base])
    try:
        fn(doc)
        if isinstance(doc.get("history"), list) and doc["history"] and isinstance(doc["history"][-1], dict):
            doc["history"][-1]["routes"] = copy.deepcopy(doc["routes"])
    except (LookupError, TypeError, AttributeError):
        return None
    return None if doc == bases[base] else doc


def check_rejected(capsys, tmp_path, doc, name):
    rc, text = run(capsys, tmp_path, doc)
    assert rc in (1, 2), f"{name}: forged file validated:\n{text}"
    assert "Traceback" not in text
    if rc == 2:
        assert len(text.strip().splitlines()) == 1 and text.startswith("error: "), text


CASES = [(b, n) for n in FORGERIES for b in BASES]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FORGERIES))
def test_every_forgery_is_rejected_on_some_instance(bases, capsys, tmp_path, name):
    """Each forgery on the first instance it applies to (the fast tier)."""
    for b in BASES:
        doc = forged(bases, b, FORGERIES[name])
        if doc is not None:
            check_rejected(capsys, tmp_path, doc, f"{b}/{name}")
            return
    pytest.fail(f"{name} applies to no instance")


@pytest.mark.slow
@pytest.mark.parametrize("base, name", CASES)
def test_every_forgery_is_rejected_on_every_instance(bases, capsys, tmp_path, base, name):
    doc = forged(bases, base, FORGERIES[name])
    if doc is None:
        pytest.skip(f"{name} does not apply to {base}")
    check_rejected(capsys, tmp_path, doc, f"{base}/{name}")


@pytest.mark.parametrize("name", sorted(HARMLESS))
def test_harmless_edits_still_validate(bases, capsys, tmp_path, name):
    doc = forged(bases, "soft", HARMLESS[name])
    assert doc is not None
    rc, text = run(capsys, tmp_path, doc)
    assert rc == 0, text


@pytest.mark.slow
def test_specific_verdicts(bases, capsys, tmp_path):
    """A few forgeries and the violation each must produce (the message names the cause)."""
    for base, name, needle in [
        ("euc", "replan_before_previous_replan", "is before the previous re-plan at 20 s"),
        ("rmf", "event_times_later", "history[2].events[0] is at 28 s but the re-plan is at 25 s"),
        ("euc", "scheme_cua", "a re-plan keeps the plan's scheme"),
        ("mat", "resume_at_node", "].robots[0].at_node is 0 but"),
        ("soft", "optimal_but_residual_feasible", "status 'optimal' but the residual solve is 'feasible'"),
        ("euc", "residual_objective_lower", "].residual.objective_s is"),
        ("wt", "fleet_task_list_broken", "fleet: robot 2 serves node"),
        ("euc", "cancelled_task_served", "frozen, cancelled or unknown"),
        ("mat", "root_matrix_row_halved", "timing: original plan:"),
    ]:
        doc = forged(bases, base, FORGERIES[name])
        rc, text = run(capsys, tmp_path, doc)
        assert rc == 1 and needle in text, (name, text)


def test_a_file_without_its_history_is_judged_as_a_plan_from_scratch(bases, capsys, tmp_path):
    """Removing ``history`` and ``original`` leaves a plain file: a cancelled task unserved, a
    robot down mid-shift, a frozen detour — each fails the plain validator."""
    for b in ("euc", "soft", "rmf", "mat"):
        doc = copy.deepcopy(bases[b])
        del doc["history"], doc["original"]
        rc, text = run(capsys, tmp_path, doc)
        assert rc == 1, (b, text)


def test_a_plain_file_posing_as_a_replan(bases, capsys, tmp_path):
    plain = bases["plain"]

    def posing(at):
        return {
            **copy.deepcopy(plain),
            "format": "beamroute.solution/2",
            "original": copy.deepcopy(plain),
            "history": [{"at_s": at, "events": [], "routes": copy.deepcopy(plain["routes"])}],
        }

    assert run(capsys, tmp_path, posing(1000.0))[0] == 1  # after the depot closes
    # a re-plan at 0 s with no events of a valid plan, giving the same plan, is true: it validates
    at0 = posing(0.0)
    assert run(capsys, tmp_path, at0)[0] == 0
    stale = copy.deepcopy(at0)
    stale["original"]["routes"][0]["arrival_s"][0] += 1.0  # its original plan is not valid
    assert run(capsys, tmp_path, stale)[0] == 1


def test_deep_nesting_is_one_line(bases, capsys, tmp_path):
    text = json.dumps(bases["euc"])[:-1] + ', "deep": ' + '{"a":' * 100000 + "1" + "}" * 100000 + "}"
    rc, out = run(capsys, tmp_path, text)
    assert rc == 2 and len(out.strip().splitlines()) == 1 and "nested" in out


@pytest.mark.parametrize(
    "name",
    [
        "frozen_start",
        "objective_lower",
        "scheme_cua",
        "resume_at_node",
        "event_times_later",
        "last_event_deleted",
        "optimal_and_bound_lie",
    ],
)
def test_replan_refuses_a_forged_plan(bases, capsys, tmp_path, name):
    evs = _write(
        tmp_path / "ev.json",
        {"format": "beamroute.events/1", "events": [{"at_s": 40.0, "type": "delay", "robot": 2, "delay_s": 1.0}]},
    )
    doc = forged(bases, "rmf", FORGERIES[name])
    assert doc is not None
    rc, text = run(
        capsys,
        tmp_path,
        doc,
        "replan",
        "-e",
        evs,
        "-o",
        str(tmp_path / "out.json"),
        "--solver",
        "cpsat",
        "--time-limit",
        "1",
    )
    assert rc == 2 and not (tmp_path / "out.json").exists(), text
    assert "Traceback" not in text
