"""``beamroute replan --follow``: a planner that stays up, one re-plan per JSON line."""

from __future__ import annotations

import io
import json
import os
import threading

import pytest

from beamroute.cli import main

LINES = [
    {"at_s": 30.0, "type": "delay", "robot": 2, "delay_s": 20.0},
    {
        "format": "beamroute.events/1",
        "events": [
            {"at_s": 40.0, "type": "new_task", "xy_m": [12.5, 31.25], "service_s": 5.0, "window_s": [0, 600]},
            {"at_s": 40.0, "type": "robot_down", "robot": 3},
        ],
    },
    {"at_s": 60.0, "type": "robot_up", "robot": 3},
]


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    d = tmp_path_factory.mktemp("follow")
    assert (
        main(
            [
                "generate",
                "--scenario",
                "B",
                "-n",
                "6",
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
    assert main(["solve", str(d / "inst.json"), "--solver", "brute", "--json", str(d / "plan.json")]) == 0
    return d / "plan.json"


def _stdin(monkeypatch, lines: list[str]) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("".join(line + "\n" for line in lines)))


def _chain(doc: dict) -> list[float]:
    return [e["at_s"] for e in doc.get("history", [])]


def test_every_line_is_replanned_and_written_as_one_chain(plan, tmp_path, monkeypatch, capsys):
    _stdin(monkeypatch, [json.dumps(x) for x in LINES])
    out = tmp_path / "live.json"
    assert main(["replan", str(plan), "--events", "-", "--follow", "-o", str(out), "--solver", "brute"]) == 0
    printed = capsys.readouterr().out
    assert [ln.split(":")[0] for ln in printed.splitlines()] == ["ready", "line 1", "line 2", "line 3"]
    doc = json.loads(out.read_text())
    assert _chain(doc) == [30.0, 40.0, 60.0]
    assert main(["validate", str(out)]) == 0

    # the same events one file at a time, each re-plan from the last: the same plan (brute is exact)
    prev = plan
    for i, x in enumerate(LINES):
        ev = tmp_path / f"ev{i}.json"
        ev.write_text(json.dumps(x if "format" in x else {"format": "beamroute.events/1", "events": [x]}))
        nxt = tmp_path / f"step{i}.json"
        assert main(["replan", str(prev), "--events", str(ev), "-o", str(nxt), "--solver", "brute"]) == 0
        prev = nxt
    one_by_one = json.loads(prev.read_text())
    assert [r["nodes"] for r in doc["routes"]] == [r["nodes"] for r in one_by_one["routes"]]
    assert [r["arrival_s"] for r in doc["routes"]] == [r["arrival_s"] for r in one_by_one["routes"]]


def test_a_bad_line_is_reported_and_the_plan_stays(plan, tmp_path, monkeypatch, capsys):
    _stdin(
        monkeypatch,
        [
            json.dumps(LINES[0]),
            "not json",
            json.dumps({"at_s": 10.0, "type": "delay", "robot": 1, "delay_s": 1.0}),
            json.dumps({"at_s": 50.0, "type": "cancel_task", "node": 99}),
            json.dumps(LINES[2]),
        ],
    )
    out = tmp_path / "live.json"
    assert main(["replan", str(plan), "--events", "-", "--follow", "-o", str(out), "--solver", "brute"]) == 2
    err = capsys.readouterr().err.splitlines()
    # line 5 (robot_up of a robot that is not down) is refused too; the file holds line 1's re-plan
    assert [e.split(":")[1].strip() for e in err] == [f"--events line {i}" for i in (2, 3, 4, 5)]
    assert "before the last re-plan at 30 s" in err[1] and "node 99" in err[2] and "is not down" in err[3]
    assert all(e.endswith("the plan stays as it was") for e in err)
    assert _chain(json.loads(out.read_text())) == [30.0]
    assert main(["validate", str(out)]) == 0


def test_a_line_without_a_plan_exits_1_after_the_rest(plan, tmp_path, monkeypatch, capsys):
    down = {
        "format": "beamroute.events/1",
        "events": [{"at_s": 20.0, "type": "robot_down", "robot": r} for r in (1, 2, 3)],
    }
    _stdin(monkeypatch, [json.dumps(down), json.dumps(LINES[0])])
    out = tmp_path / "live.json"
    assert main(["replan", str(plan), "--events", "-", "--follow", "-o", str(out), "--solver", "brute"]) == 1
    assert "line 1" in capsys.readouterr().err
    assert _chain(json.loads(out.read_text())) == [30.0]


def test_a_named_pipe_is_read_as_lines_arrive(plan, tmp_path, capsys):
    fifo = tmp_path / "events.pipe"
    os.mkfifo(fifo)

    def writer():
        with open(fifo, "w") as f:
            for x in LINES:
                f.write(json.dumps(x) + "\n")
                f.flush()

    t = threading.Thread(target=writer)
    t.start()
    out = tmp_path / "live.json"
    assert main(["replan", str(plan), "--events", str(fifo), "--follow", "-o", str(out), "--solver", "brute"]) == 0
    t.join()
    assert _chain(json.loads(out.read_text())) == [30.0, 40.0, 60.0]


@pytest.mark.parametrize(
    "args, words",
    [
        (["--events", "-", "--follow", "-o", "-"], "give a file, not -"),
        (["--events", "/dev/zero", "--follow", "-o", "{tmp}/x.json"], "not a file or a named pipe"),
        (["--events", "{tmp}/missing.jsonl", "--follow", "-o", "{tmp}/x.json"], "missing.jsonl"),
    ],
)
def test_follow_refuses_what_it_cannot_do(plan, tmp_path, capsys, args, words):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["replan", str(plan), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1
    assert not (tmp_path / "x.json").exists()
