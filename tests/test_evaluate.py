"""Rates and SINR against an independent NumPy reference, and channel properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import ChannelParams, Instance, Plan, solve, three_cell
from beamroute.channel import draw_channel, los_probability, path_gain_ref, path_loss
from beamroute.evaluate import channel_for, evaluate
from beamroute.formats.solution_json import evaluation_to_dict
from beamroute.units import db_to_lin, dbm_to_watt
from conftest import examples


def two_node_instance(xy, allow_wait=True):
    net = three_cell()
    return Instance(
        xy=np.asarray(xy, float),
        service=np.full(len(xy), 5.0),
        windows=np.tile([0.0, 300.0], (len(xy), 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 300.0]),
        robots=len(xy),
        speed=5.0,
        network=net,
        conflict_spec={"model": "beam_pairs"},
        conflicts=np.zeros((0, 2), int),
        allow_wait=allow_wait,
    )


def manual_plan(inst, starts):
    T, w = inst.travel, inst.all_service
    return Plan(
        tuple((i + 1,) for i in range(inst.n)),
        tuple((s,) for s in starts),
        tuple(s + w[i + 1] + T[i + 1, inst.n + 1] for i, s in enumerate(starts)),
    )


def test_constants():
    p = ChannelParams()
    assert p.power_w == pytest.approx(0.1)
    assert p.noise_w == pytest.approx(dbm_to_watt(-174) * 1e8)
    assert 10 * np.log10(p.noise_w) + 30 == pytest.approx(-94.0)
    assert path_gain_ref(p) == pytest.approx((299792458 / (4 * np.pi * 28e9)) ** 2)
    assert los_probability(141.4, p) == pytest.approx(np.exp(-1))
    assert path_loss(10.0, True, p) == pytest.approx(path_gain_ref(p) / 100)
    assert path_loss(10.0, False, p) == pytest.approx(path_gain_ref(p) / 1e4)
    assert ChannelParams(noise_figure_db=7).noise_w == pytest.approx(p.noise_w * db_to_lin(7))
    with pytest.raises(ValueError, match="interference"):
        ChannelParams(interference="some")


def test_fading_unit_mean_and_los_rate():
    net = three_cell()
    xy = np.array([[0.0, 20.0]])
    d = draw_channel(net, np.repeat(xy, 2000, 0), ChannelParams(draws=50), np.random.default_rng(0))
    dist = np.hypot(*(net.bs_xy[0] - xy[0]))
    # LoS frequency follows exp(-D/141.4)
    assert d.los[0].mean() == pytest.approx(np.exp(-dist / 141.4), abs=0.03)
    # fading power has unit mean: gain / path loss averages to 1
    pl = path_loss(dist, d.los[0], ChannelParams())
    assert (d.gain[:, 0, :] / pl).mean() == pytest.approx(1.0, abs=0.02)


def test_rate_alone_matches_reference():
    inst = two_node_instance([[5.0, 30.0], [-20.0, -20.0]])
    p = ChannelParams(draws=32)
    draw = channel_for(inst, p, 3)
    plan = manual_plan(inst, [10.0, 100.0])  # never served together
    ev = evaluate(inst, plan, channel=p, draw=draw)
    bs, _ = inst.network.serve(inst.xy)
    for i in range(2):
        snr = p.power_w * 10.9 * draw.gain[:, bs[i], i] / p.noise_w
        ref = (p.bandwidth_hz * np.log2(1 + snr)).mean()
        assert ev.rate_bps[i] == pytest.approx(ref, rel=1e-12)
    assert ev.overall_bps == pytest.approx(ev.rate_bps.mean())


def test_rate_with_interferer_matches_reference():
    net = three_cell()
    # node 1 in beam 9 of BS0, node 2 in beam 4 of BS2: a mutually interfering pair
    a = np.deg2rad([280.0, 140.0])
    xy = np.array(
        [
            net.bs_xy[0] + 30 * np.array([np.cos(a[0]), np.sin(a[0])]),
            net.bs_xy[2] + 30 * np.array([np.cos(a[1]), np.sin(a[1])]),
        ]
    )
    inst = two_node_instance(xy)
    p = ChannelParams(draws=16)
    draw = channel_for(inst, p, 0)
    plan = manual_plan(inst, [10.0, 12.0])  # overlap [12, 15) of node 1's [10, 15)
    ev = evaluate(inst, plan, channel=p, draw=draw)
    ev_po = evaluate(inst, plan, channel=p, draw=draw, interference="paired_only")
    g = draw.gain
    gm, gs = 10.9, 0.1
    # is node 1 inside BS2's active beam (beam 4) sector? and node 2 inside BS0 beam 9?
    g12 = gm if net.beam_at(net.azimuth(2, xy[0]))[0] == 4 else gs
    alone = p.bandwidth_hz * np.log2(1 + p.power_w * gm * g[:, 0, 0] / p.noise_w)
    hit = p.bandwidth_hz * np.log2(1 + p.power_w * gm * g[:, 0, 0] / (p.noise_w + p.power_w * g12 * g[:, 2, 0]))
    assert ev.rate_bps[0] == pytest.approx((2 / 5) * alone.mean() + (3 / 5) * hit.mean(), rel=1e-12)
    hit_po = p.bandwidth_hz * np.log2(1 + p.power_w * gm * g[:, 0, 0] / (p.noise_w + p.power_w * gm * g[:, 2, 0]))
    assert ev_po.rate_bps[0] == pytest.approx((2 / 5) * alone.mean() + (3 / 5) * hit_po.mean(), rel=1e-12)


@settings(max_examples=examples(20), deadline=None)
@given(seed=st.integers(0, 100_000), shift=st.floats(0.0, 4.9))
def test_an_interferer_never_raises_a_rate(seed, shift):
    net = three_cell()
    xy = net.sample_cells(np.random.default_rng(seed), 2)
    inst = two_node_instance(xy)
    p = ChannelParams(draws=8)
    draw = channel_for(inst, p, seed)
    apart = evaluate(inst, manual_plan(inst, [10.0, 50.0]), channel=p, draw=draw)
    together = evaluate(inst, manual_plan(inst, [10.0, 10.0 + shift]), channel=p, draw=draw)
    for mode in ("all", "paired_only"):
        a = evaluate(inst, manual_plan(inst, [10.0, 50.0]), channel=p, draw=draw, interference=mode)
        b = evaluate(inst, manual_plan(inst, [10.0, 10.0 + shift]), channel=p, draw=draw, interference=mode)
        assert np.all(b.rate_bps <= a.rate_bps * (1 + 1e-12))
    assert np.all(together.sinr_db <= apart.sinr_db + 1e-9)


@pytest.mark.slow
def test_same_seed_same_numbers_and_crn(inst12):
    r = solve(inst12, "cua", "milp")
    a = evaluate(inst12, r.plan, seed=11)
    b = evaluate(inst12, r.plan, seed=11)
    np.testing.assert_array_equal(a.rate_bps, b.rate_bps)
    c = evaluate(inst12, r.plan, seed=12)
    assert not np.array_equal(a.rate_bps, c.rate_bps)
    d = evaluate(inst12, r.plan, draw=channel_for(inst12, ChannelParams(), 11))
    np.testing.assert_array_equal(a.rate_bps, d.rate_bps)


def test_no_network_no_rates():
    from conftest import line_instance

    inst = line_instance([1.0, 2.0], robots=1)
    ev = evaluate(inst, Plan.from_routes(inst, [[1, 2]]))
    assert ev.rate_bps is None and ev.overall_mbps is None and "rate" not in evaluation_to_dict(ev)


@pytest.mark.slow
def test_noise_figure_lowers_rate(inst12):
    r = solve(inst12, "ca", "milp")
    base = evaluate(inst12, r.plan, seed=1).overall_mbps
    noisy = evaluate(inst12, r.plan, seed=1, channel=ChannelParams(noise_figure_db=7)).overall_mbps
    assert noisy < base
