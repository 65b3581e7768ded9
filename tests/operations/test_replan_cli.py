"""``beamroute replan`` and ``beamroute validate`` on re-planned files, from the command line."""

from __future__ import annotations

import json

import pytest

from beamroute.cli import main

EVENTS = {
    "format": "beamroute.events/1",
    "events": [
        {"at_s": 30.0, "type": "new_task", "xy_m": [12.5, 31.25], "service_s": 5.0, "window_s": [0, 600]},
        {"at_s": 30.0, "type": "delay", "robot": 2, "delay_s": 20.0},
        {"at_s": 30.0, "type": "robot_down", "robot": 3},
        {"at_s": 60.0, "type": "robot_up", "robot": 3},
    ],
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("replan")
    assert (
        main(
            [
                "generate",
                "--scenario",
                "B",
                "-n",
                "10",
                "-k",
                "3",
                "--seed",
                "1",
                "--horizon",
                "600",
                "-o",
                str(d / "inst.json"),
            ]
        )
        == 0
    )
    assert (
        main(["solve", str(d / "inst.json"), "--solver", "cpsat", "--time-limit", "5", "--json", str(d / "plan.json")])
        == 0
    )
    (d / "ev.json").write_text(json.dumps(EVENTS))
    assert (
        main(
            [
                "replan",
                str(d / "plan.json"),
                "--events",
                str(d / "ev.json"),
                "-o",
                str(d / "new.json"),
                "--solver",
                "cpsat",
                "--time-limit",
                "5",
            ]
        )
        == 0
    )
    return d


def test_replan_file_validates_and_embeds_its_problem(files, capsys):
    assert main(["validate", str(files / "new.json")]) == 0
    doc = json.loads((files / "new.json").read_text())
    block = doc["history"][-1]
    assert block["at_s"] == 60.0 and doc["history"][-2]["at_s"] == 30.0 and "replan" not in doc
    assert len(doc["instance"]["nodes"]) == 11  # the new task is node 11
    assert sorted(v for r in doc["routes"] for v in r["nodes"]) == list(range(1, 12))
    old = json.loads((files / "plan.json").read_text())
    first = doc["history"][-2]["robots"]
    for k, r in enumerate(first):  # frozen prefixes at 30 s: exactly the old plan's
        m = len(r["frozen"])
        assert doc["routes"][k]["nodes"][:m] == old["routes"][k]["nodes"][:m]
        assert doc["routes"][k]["arrival_s"][:m] == old["routes"][k]["arrival_s"][:m]
    assert doc["runtime_s"] > 0 and "changes" in block


@pytest.mark.parametrize("forge", ["time", "frozen", "cancelled_node", "instance"])
def test_forged_replan_files_fail(files, tmp_path, forge, capsys):
    doc = json.loads((files / "new.json").read_text())
    if forge == "time":
        doc["routes"][0]["arrival_s"][-1] -= 2.0
    elif forge == "frozen":
        doc["routes"][0]["arrival_s"][0] += 0.5
    elif forge == "cancelled_node":
        doc["history"][-1]["events"].append(
            {"at_s": 60.0, "type": "cancel_task", "node": doc["routes"][0]["nodes"][-1]}
        )
    else:
        doc["instance"]["nodes"][0]["service_s"] = 9.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["validate", str(bad)]) == 1
    assert "violation" in capsys.readouterr().out


@pytest.mark.parametrize(
    "event, needle",
    [
        ({"at_s": 1.0, "type": "teleport"}, "events[0].type"),
        ({"at_s": 1.0, "type": "delay", "robot": 1}, "events[0].delay_s"),
        ({"at_s": "soon", "type": "robot_down", "robot": 1}, "events[0].at_s"),
        ({"at_s": 1.0, "type": "delay", "robot": 0, "delay_s": 3}, "events[0].robot"),
        ({"at_s": 1.0, "type": "window", "node": 2, "window_s": [5, 1]}, "events[0].window_s"),
        ({"at_s": 1.0, "type": "robot_down", "robot": 9}, "events[0].robot"),
        ({"at_s": 1.0, "type": "new_task", "xy_m": [9000.0, 0.0]}, "new_task node 11"),
    ],
)
def test_bad_events_exit_2_naming_the_field(files, tmp_path, event, needle, capsys):
    f = tmp_path / "ev.json"
    f.write_text(json.dumps({"format": "beamroute.events/1", "events": [event]}))
    assert main(["replan", str(files / "plan.json"), "--events", str(f), "-o", str(tmp_path / "x.json")]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_every_robot_down_is_exit_1(files, tmp_path, capsys):
    f = tmp_path / "ev.json"
    f.write_text(
        json.dumps(
            {
                "format": "beamroute.events/1",
                "events": [{"at_s": 5.0, "type": "robot_down", "robot": k} for k in (1, 2, 3)],
            }
        )
    )
    assert main(["replan", str(files / "plan.json"), "--events", str(f), "-o", str(tmp_path / "x.json")]) == 1
    assert "every robot is down" in capsys.readouterr().err


def test_an_invalid_plan_is_not_replanned(files, tmp_path, capsys):
    doc = json.loads((files / "plan.json").read_text())
    doc["routes"][0]["arrival_s"][0] += 3.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["replan", str(bad), "--events", str(files / "ev.json"), "-o", str(tmp_path / "x.json")]) == 2
    assert "not valid: timing" in capsys.readouterr().err


def test_events_before_the_last_replan_are_refused(files, tmp_path, capsys):
    f = tmp_path / "ev.json"
    f.write_text(
        json.dumps(
            {"format": "beamroute.events/1", "events": [{"at_s": 40.0, "type": "delay", "robot": 1, "delay_s": 3.0}]}
        )
    )
    assert main(["replan", str(files / "new.json"), "--events", str(f), "-o", str(tmp_path / "x.json")]) == 2
    assert "before the last re-plan at 60 s" in capsys.readouterr().err
    f.write_text(
        json.dumps(
            {"format": "beamroute.events/1", "events": [{"at_s": 90.0, "type": "delay", "robot": 1, "delay_s": 3.0}]}
        )
    )
    assert (
        main(
            [
                "replan",
                str(files / "new.json"),
                "--events",
                str(f),
                "-o",
                str(tmp_path / "y.json"),
                "--solver",
                "cpsat",
                "--time-limit",
                "5",
            ]
        )
        == 0
    )
    assert main(["validate", str(tmp_path / "y.json")]) == 0
    doc = json.loads((tmp_path / "y.json").read_text())
    assert doc["history"][-3]["at_s"] == 30.0  # the history, as read


def test_evaluate_a_replan_with_a_cancelled_task(files, tmp_path, capsys):
    f = tmp_path / "ev.json"
    doc = json.loads((files / "plan.json").read_text())
    last = max((r["nodes"][-1], r["arrival_s"][-1]) for r in doc["routes"] if r["nodes"])  # served late in the plan
    f.write_text(
        json.dumps({"format": "beamroute.events/1", "events": [{"at_s": 1.0, "type": "cancel_task", "node": last[0]}]})
    )
    assert (
        main(
            [
                "replan",
                str(files / "plan.json"),
                "--events",
                str(f),
                "-o",
                str(tmp_path / "c.json"),
                "--solver",
                "cpsat",
                "--time-limit",
                "5",
            ]
        )
        == 0
    )
    assert main(["validate", str(tmp_path / "c.json")]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(tmp_path / "c.json"), "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["rate"]["per_node_mbps"][last[0] - 1] is None
    assert sum(r is not None for r in ev["rate"]["per_node_mbps"]) == 9


@pytest.mark.slow
@pytest.mark.parametrize("at", [0.0, 0.05, -3.0])
def test_milp_refuses_a_replan_that_opens_before_zero(files, tmp_path, at, capsys):
    # a re-plan before 0.1 s opens the residual depot before 0; the MILP's times start at 0, so it
    # found "no plan (infeasible)" for a feasible problem: now bad input naming the engines that can
    f = tmp_path / "ev.json"
    f.write_text(
        json.dumps(
            {"format": "beamroute.events/1", "events": [{"at_s": at, "type": "new_task", "xy_m": [12.5, 31.25]}]}
        )
    )
    assert (
        main(
            ["replan", str(files / "plan.json"), "--events", str(f), "-o", str(tmp_path / "x.json"), "--solver", "milp"]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "milp engine cannot re-plan" in err and "may start before 0: cpsat, heuristic" in err
    assert not (tmp_path / "x.json").exists()
    assert (
        main(
            [
                "replan",
                str(files / "plan.json"),
                "--events",
                str(f),
                "-o",
                str(tmp_path / "y.json"),
                "--solver",
                "cpsat",
                "--time-limit",
                "2",
            ]
        )
        == 0
    )
    assert main(["validate", str(tmp_path / "y.json")]) == 0


@pytest.mark.slow
def test_auto_engine_is_loaded_before_the_replan_clock(files, tmp_path, monkeypatch):
    # runtime_s is the re-plan's time: with --solver auto the resolved engine's library used to be
    # imported inside it (0.4-0.5 s of CP-SAT import on a 0.05 s re-plan, when auto was CP-SAT)
    import beamroute.cli.replan as cli_replan
    from beamroute.cli.solve_options import anytime_engine

    prepared: list[str] = []
    real = cli_replan.engine

    def spy(name):
        prepared.append(name)
        return real(name)

    monkeypatch.setattr(cli_replan, "engine", spy)
    assert (
        main(
            [
                "replan",
                str(files / "plan.json"),
                "--events",
                str(files / "ev.json"),
                "-o",
                str(tmp_path / "x.json"),
                "--solver",
                "auto",
                "--time-limit",
                "2",
            ]
        )
        == 0
    )
    assert prepared == [anytime_engine()]  # replan's auto: the anytime engine
