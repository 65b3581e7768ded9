"""``serve --mqtt`` killed mid-shift and started again on its database: the live plan resumes
with the same orderIds and higher orderUpdateIds (none repeated), and the shift finishes with
every task served once (by the fleet's own log)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from tests.fleet_link.conftest import Broker, read_log, serve, start_sim, stop
from tests.fleet_link.test_e2e import _instance, _post_live, _wait_finished
from tests.fleet_link.test_lost import _served_by_log
from tests.service.conftest import start_server

from beamroute.fleet_link.record import Recorder
from beamroute.fleet_link.wire import parse_broker


@pytest.mark.slow  # broker + two services in turn + virtual fleet
def test_a_restarted_service_resumes_its_live_plan(broker: Broker, tmp_path: Path):
    inst, path = _instance(tmp_path, nodes=10, robots=3, seed=6)
    serials = ["a", "b", "c"]
    srv = serve(tmp_path, broker)
    sim, log_path = start_sim(tmp_path, broker, serials, path, 10.0)
    rec = Recorder(parse_broker(broker.url), "M").start()
    srv2 = None
    try:
        with srv.client() as c:
            plan_id = _post_live(c, inst, serials)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                got = c.get(f"/v1/plans/{plan_id}").json()
                if len((got.get("fleet") or {}).get("served") or {}) >= 2:
                    break
                time.sleep(0.1)
        served_before = set(got["fleet"]["served"])
        assert len(served_before) >= 2 and got["fleet_state"] == "running", got.get("fleet")
        srv.kill()  # SIGKILL, mid-shift
        cut = time.time()
        time.sleep(1.0)
        srv2 = start_server(tmp_path, db=srv.db, token=None, extra=("--mqtt", broker.url))
        with srv2.client() as c:
            got = _wait_finished(c, plan_id, 60)
    finally:
        wire = rec.stop()
        stop(sim)
        srv.kill()
        if srv2 is not None:
            srv2.kill()
    n = len(inst["nodes"])
    assert {int(k) for k in got["fleet"]["served"]} == set(range(1, n + 1))
    counts = _served_by_log(read_log(log_path))
    assert set(counts) == set(range(1, n + 1)) and max(counts.values()) == 1, counts
    orders = [(w, json.loads(p)) for w, t, p in wire if t.endswith("/order")]
    keys = [(o["orderId"], o["orderUpdateId"]) for _, o in orders]
    assert len(keys) == len(set(keys)), "an orderUpdateId was sent twice"
    after = [o for w, o in orders if w > cut]
    assert after, "nothing was released after the restart"
    for o in after:  # carried on: the orderId the vehicle had, a higher orderUpdateId
        last = [p for w, p in orders if w < cut and p["serialNumber"] == o["serialNumber"]][-1]
        assert o["orderId"] == last["orderId"] and o["orderUpdateId"] > last["orderUpdateId"]
        break
    assert "resumed" in srv2.log.read_text()
