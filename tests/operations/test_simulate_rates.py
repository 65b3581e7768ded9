"""Simulated rates: expected over channel realisations, each node with its own channel, and the
paired test of a comparison over seeds."""

import numpy as np
import pytest
from scipy import stats

import beamroute as br
from beamroute.cli import main
from beamroute.cli.simulate import paired_test
from beamroute.evaluate import expected_rate
from beamroute.formats import write_instance
from beamroute.operations.served import expected_served
from beamroute.operations.simulate import SimParams
from beamroute.plan import Plan


@pytest.fixture(scope="module")
def lone_robot():
    """Scenario B, 6 nodes, one robot: nobody else is served at the same time, so a node's rate
    is its own channel's alone."""
    return br.generate("B", nodes=6, robots=1, seed=1)


def test_a_node_keeps_its_channel_whichever_nodes_are_served(lone_robot):
    inst = lone_robot
    every = Plan(((1, 2, 3, 4),), ((0.0, 10.0, 20.0, 30.0),), (40.0,))
    fewer = Plan(((2, 4),), ((10.0, 30.0),), (40.0,))
    a = expected_served(inst, every, seed=9, realisations=8)
    b = expected_served(inst, fewer, seed=9, realisations=8)
    assert a is not None and b is not None
    assert np.isnan(b.per_node_mbps[[0, 2, 4, 5]]).all() and np.isnan(a.per_node_mbps[[4, 5]]).all()
    # nodes 2 and 4 meet the same channel in both plans (common random numbers per node) ...
    np.testing.assert_allclose(b.per_node_mbps[[1, 3]], a.per_node_mbps[[1, 3]], rtol=1e-12)
    # ... and different nodes meet different channels
    assert a.per_node_mbps[0] != a.per_node_mbps[1]


def test_serving_every_node_is_the_expected_rate_of_the_plan(lone_robot):
    inst = lone_robot
    plan = Plan(((1, 2, 3, 4, 5, 6),), ((0.0, 10.0, 20.0, 30.0, 40.0, 50.0),), (60.0,))
    got = expected_served(inst, plan, seed=4, realisations=12)
    want = expected_rate(inst, plan, seed=4, realisations=12)
    assert got is not None
    assert got.expected_mbps == pytest.approx(want.expected_mbps, rel=1e-12)
    np.testing.assert_allclose(got.realisations_mbps, want.realisations_mbps, rtol=1e-12)
    lo, hi = got.ci95_mbps
    assert lo < got.expected_mbps < hi


def test_expected_served_refuses_no_realisations_and_has_nothing_without_a_plan(lone_robot):
    with pytest.raises(ValueError, match="realisations"):
        expected_served(lone_robot, Plan(((1,),), ((0.0,),), (5.0,)), realisations=0)
    assert expected_served(lone_robot, Plan(((),), ((),), (0.0,))) is None
    for bad in (-1, True, 2.5):
        with pytest.raises(ValueError, match="realisations"):
            SimParams(realisations=bad)


def test_the_paired_test_is_student_t_on_the_differences():
    d = np.array([4.1, -1.0, 6.3, 2.2, 5.0, 0.4])
    mean, half, p = paired_test(d)
    assert mean == pytest.approx(d.mean())
    assert half == pytest.approx(stats.t.ppf(0.975, 5) * d.std(ddof=1) / np.sqrt(6))
    assert p == pytest.approx(stats.ttest_rel(d, np.zeros(6)).pvalue)
    assert paired_test(np.array([3.0]))[2] is None  # one seed: no test
    assert paired_test(np.full(5, 2.0)) == (2.0, 0.0, None)  # no spread: nothing to test


def test_simulate_reports_an_interval_and_refuses_negative_realisations(tmp_path, capsys):
    inst = br.generate("A", nodes=6, robots=2, seed=3)
    f = tmp_path / "i.json"
    write_instance(f, inst)
    base = [
        "simulate",
        str(f),
        "--rate-per-h",
        "20",
        "--shift-s",
        "300",
        "--iterations",
        "20",
        "--no-figures",
        "--executor",
        "serial",
    ]
    assert main([*base, "--realisations", "-1", "--out", str(tmp_path / "x")]) == 2
    assert "--realisations" in capsys.readouterr().err
    assert main([*base, "--realisations", "6", "--out", str(tmp_path / "a")]) == 0
    row = (tmp_path / "a" / "summary.csv").read_text().splitlines()
    head, values = row[0].split(","), row[1].split(",")
    got = dict(zip(head, values, strict=True))
    assert float(got["rate_ci95_low_mbps"]) < float(got["mean_rate_mbps"]) < float(got["rate_ci95_high_mbps"])
    assert main([*base, "--realisations", "0", "--out", str(tmp_path / "b")]) == 0  # one draw: no interval
    row = (tmp_path / "b" / "summary.csv").read_text().splitlines()
    got = dict(zip(row[0].split(","), row[1].split(","), strict=True))
    assert got["rate_ci95_low_mbps"] == "" and float(got["mean_rate_mbps"]) > 0
