"""Durability: ``kill -9`` of the server (and its workers) mid-solve, then a restart on the same
database: every plan, revision and event is there unchanged; the job that was running comes
back ``stopped`` with its best plan, and re-plans on."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest

from beamroute.formats.solution_json import solution_from_dict
from beamroute.verify.files import file_violations

from .conftest import small_instance, start_server, wait_plan


def _alive(pid: int) -> bool:
    """A process that exists and is no zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.slow
def test_kill_9_mid_solve_and_restart(tmp_path):
    srv = start_server(tmp_path, workers=1)
    try:
        with srv.client() as c:
            done = c.post(
                "/v1/plans",
                json={
                    "instance": small_instance(12),
                    "scheme": "ca",
                    "time_limit_s": 1,
                    "fleet": [{"serial": "A1"}, {"serial": "A2"}, {"serial": "A3"}],
                },
            ).json()
            wait_plan(c, done["id"])
            r = c.post(
                f"/v1/plans/{done['id']}/events",
                json={"format": "beamroute.events/1", "events": [{"at_s": 20.0, "type": "robot_down", "robot": "A3"}]},
            )
            assert r.status_code == 201, r.text
            before = c.get(f"/v1/plans/{done['id']}").json()
            before_revs = c.get(f"/v1/plans/{done['id']}/revisions").json()
            orders = c.get(f"/v1/plans/{done['id']}/orders").json()
            running = c.post(
                "/v1/plans",
                json={"instance": small_instance(60, robots=4, seed=5), "scheme": "ca", "time_limit_s": 120},
            ).json()["id"]
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                mid = c.get(f"/v1/plans/{running}").json()
                if mid["state"] == "running" and mid["solution"] is not None:
                    break
                time.sleep(0.1)
            assert mid["state"] == "running" and mid["solution"] is not None
        workers = srv.children()
    finally:
        srv.kill(signal.SIGKILL, group=False)  # kill -9 of the server: no clean-up
    srv = start_server(tmp_path, db=srv.db, workers=1)
    try:
        with srv.client() as c:
            after = c.get(f"/v1/plans/{done['id']}").json()
            assert after == before
            assert c.get(f"/v1/plans/{done['id']}/revisions").json() == before_revs
            assert c.get(f"/v1/plans/{done['id']}/orders").json() == orders
            back = c.get(f"/v1/plans/{running}").json()
            assert back["state"] == "stopped" and back["revision"] == 0 and "best plan" in back["message"]
            assert file_violations(solution_from_dict(back["solution"])) == []
            assert back["solution"]["objective_s"] <= mid["solution"]["objective_s"] + 1e-9
            r = c.post(
                f"/v1/plans/{done['id']}/events",
                json={"format": "beamroute.events/1", "events": [{"at_s": 25.0, "type": "robot_up", "robot": "A3"}]},
            )
            assert r.status_code == 201 and r.json()["revision"] == 2
        deadline = time.monotonic() + 10  # the killed server's workers end themselves
        while time.monotonic() < deadline and any(Path(f"/proc/{p}").exists() for p in workers):
            time.sleep(0.2)
        assert workers and not [p for p in workers if _alive(p)]
    finally:
        srv.kill(signal.SIGTERM)
