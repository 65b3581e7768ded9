"""Expected rates over channel realisations, BS coordination, and ``evaluate --channel``."""

import json

import numpy as np
import pytest

import beamroute as br
from beamroute import ChannelParams
from beamroute.channel_models import channel_model
from beamroute.cli import main
from beamroute.evaluate import evaluate, expected_rate, realisation_seeds
from beamroute.formats import write_solution


@pytest.fixture(scope="module")
def colliding():
    """Scenario B, n = 10, seed 5: the MP-CUA optimum has 2 collisions."""
    inst = br.generate("B", nodes=10, robots=3, seed=5)
    r = br.solve(inst, "cua", "cpsat", time_limit=10, threads=1)
    assert r.plan is not None
    return inst, r


def test_expected_rate_has_an_interval_and_leaves_the_single_draw_alone(colliding):
    inst, r = colliding
    single = evaluate(inst, r.plan, seed=3)
    iv = expected_rate(inst, r.plan, realisations=30, seed=3)
    lo, hi = iv.ci95_mbps
    assert lo < iv.expected_mbps < hi and hi - lo > 0
    assert len(iv.realisations_mbps) == 30 and iv.per_node_mbps.shape == (inst.n,)
    assert iv.expected_mbps == pytest.approx(float(np.mean(iv.realisations_mbps)))
    assert evaluate(inst, r.plan, seed=3).overall_mbps == single.overall_mbps  # nothing shared, nothing moved
    # the realisations are independent of the single draw and reproducible
    assert single.overall_mbps not in set(iv.realisations_mbps.tolist())
    again = expected_rate(inst, r.plan, realisations=30, seed=3)
    assert np.array_equal(again.realisations_mbps, iv.realisations_mbps)
    one = expected_rate(inst, r.plan, realisations=1, seed=3)
    assert one.ci95_mbps == (one.expected_mbps, one.expected_mbps)
    with pytest.raises(ValueError, match="realisations"):
        expected_rate(inst, r.plan, realisations=0)
    assert len({g.random() for g in realisation_seeds(3, 5)}) == 5


def test_coordination_never_loses_and_helps_where_robots_collide(colliding):
    inst, r = colliding
    free = evaluate(inst, r.plan, seed=0)
    coord = evaluate(inst, r.plan, seed=0, coordination=True)
    assert len(free.collisions) == 2
    assert coord.overall_mbps > free.overall_mbps
    # every piece takes the better of the two: the sum can only rise (time-weighted)
    assert coord.rate_bps.sum() >= free.rate_bps.sum() - 1e-6
    ca = br.solve(inst, "ca", "cpsat", time_limit=10, threads=1)
    same = evaluate(inst, ca.plan, seed=0, coordination=True)
    assert np.array_equal(same.rate_bps, evaluate(inst, ca.plan, seed=0).rate_bps)  # no collision: no change


def test_coordination_time_shares_two_colliding_robots_by_hand():
    from tests.test_evaluate import manual_plan, two_node_instance

    net = br.three_cell()
    # two nodes of neighbouring cells under a mutually interfering beam pair
    pairs = np.argwhere(net.pair_table)
    xy = None
    rng = np.random.default_rng(0)
    for _ in range(20000):
        cand = rng.uniform(-60, 60, size=(2, 2))
        bs, beam = net.serve(cand)
        code = net.beam_code(bs, beam)
        if bs[0] != bs[1] and net.pair_table[code[0], code[1]]:
            xy = cand
            break
    assert xy is not None and len(pairs)
    inst = two_node_instance(xy).replace(conflicts=np.array([[1, 2]]))
    plan = manual_plan(inst, [10.0, 10.0])  # fully overlapping
    p = ChannelParams(draws=8)
    together = evaluate(inst, plan, channel=p, seed=1)
    alone = [evaluate(inst, manual_plan(inst, s), channel=p, seed=1).rate_bps for s in ([10.0, 100.0],)]
    coord = evaluate(inst, plan, channel=p, seed=1, coordination=True)
    shared = alone[0] / 2
    want = shared if shared.sum() > together.rate_bps.sum() else together.rate_bps
    assert coord.rate_bps == pytest.approx(want, rel=1e-12)


def test_inf_models_evaluate_with_every_mode(colliding):
    inst, r = colliding
    for name in ("inf-sl", "inf-dl", "inf-sh", "inf-dh"):
        p = ChannelParams(model=channel_model(name), draws=8)
        ev = evaluate(inst, r.plan, channel=p, seed=0)
        assert np.all(np.isfinite(ev.rate_bps)) and ev.overall_mbps > 0
        assert evaluate(inst, r.plan, channel=p, seed=0).overall_mbps == ev.overall_mbps


def test_cli_evaluate_realisations_json_has_a_positive_interval(tmp_path, capsys, colliding):
    inst, r = colliding
    f = tmp_path / "cua.json"
    write_solution(f, inst, r)
    assert main(["evaluate", str(f), "--json"]) == 0
    before = json.loads(capsys.readouterr().out)
    assert main(["evaluate", str(f), "--realisations", "30", "--json", "--bs-coordination", "--channel", "inf-dh"]) == 0
    doc = json.loads(capsys.readouterr().out)["rate"]
    lo, hi = doc["ci95_mbps"]
    assert hi - lo > 0 and lo < doc["expected_mbps"] < hi and doc["realisations"] == 30
    assert doc["channel"] == "inf-dh" and "overall_mbps" in doc["bs_coordination"]
    assert main(["evaluate", str(f), "--json", "--realisations", "0"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "expected_mbps" not in plain["rate"]
    assert plain["rate"]["overall_mbps"] == before["rate"]["overall_mbps"]
    assert before["rate"]["expected_mbps"] > 0  # the default: 30 realisations
    assert main(["evaluate", str(f), "--bs-coordination"]) == 0
    out = capsys.readouterr().out
    assert "expected" in out and "95 % CI" in out and "coordinated" in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--channel", "inf-zz"], "--channel 'inf-zz'"),
        (["--channel", "inf-sl:clutter_density=0"], "clutter_density"),
        (["--realisations", "-2"], "--realisations -2"),
        (["--channel", "inf-sl", "--radio-map", "x.npz"], "give one of them"),
    ],
)
def test_cli_evaluate_bad_options_exit_2_in_one_line(tmp_path, capsys, colliding, args, match):
    inst, r = colliding
    f = tmp_path / "cua.json"
    write_solution(f, inst, r)
    assert main(["evaluate", str(f), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


def test_cli_evaluate_reports_multiway_overlaps_charged_once(tmp_path, capsys):
    from beamroute.objective import Objective

    inst = br.generate("A", 9, 3, seed=2, service_s=30.0)
    r = br.solve(
        inst,
        "cua",
        "heuristic",
        objective=Objective("rate_aware", rate_weight=1e-4),
        seed=0,
        params={"iterations": 200},
    )
    f = tmp_path / "ra.json"
    write_solution(f, inst, r)
    assert main(["evaluate", str(f), "--json", "--realisations", "0"]) == 0
    parts = json.loads(capsys.readouterr().out)["objective_parts"]
    assert 0 < parts["interference_mbit_once"] <= parts["interference_mbit"] + 1e-9
