"""``beamroute serve --executor dask --scheduler ADDR``: solves on an existing Dask cluster (a
local one here, its worker threads in this test process)."""

from __future__ import annotations

import pytest

from beamroute.formats.solution_json import solution_from_dict
from beamroute.verify.files import file_violations

from .conftest import small_instance, start_server, wait_plan


@pytest.mark.slow
def test_solves_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None, protocol="tcp://", host="127.0.0.1"
    ) as cl:
        srv = start_server(tmp_path, extra=("--executor", "dask", "--scheduler", cl.scheduler_address))
        try:
            with srv.client() as c:
                pid = c.post(
                    "/v1/plans", json={"instance": small_instance(10), "scheme": "ca", "time_limit_s": 1}
                ).json()["id"]
                got = wait_plan(c, pid)
                assert got["state"] == "done" and file_violations(solution_from_dict(got["solution"])) == []
                r = c.post(
                    f"/v1/plans/{pid}/events",
                    json={
                        "format": "beamroute.events/1",
                        "events": [{"at_s": 2.0, "type": "delay", "robot": 1, "delay_s": 2}],
                    },
                )  # re-plans stay local
                assert r.status_code == 201 and r.json()["revision"] == 1
        finally:
            srv.kill(15)


def test_dask_needs_a_scheduler(tmp_path):
    from beamroute.service.config import ConfigError, ServiceConfig

    with pytest.raises(ConfigError, match="--scheduler"):
        ServiceConfig(executor="dask").checked()
    with pytest.raises(ConfigError, match="only with --executor dask"):
        ServiceConfig(scheduler="tcp://x:1").checked()
    with pytest.raises(ConfigError, match="--executor"):
        ServiceConfig(executor="ray").checked()
