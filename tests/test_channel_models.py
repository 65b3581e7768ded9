"""The channel-model plug-in: the paper's model as before, and TR 38.901 V17.0.0 InF against
the standard's formulas evaluated by hand at given distances."""

import math

import numpy as np
import pytest

from beamroute import ChannelParams, three_cell
from beamroute.channel import draw_channel, interference_weights, los_probability, path_loss
from beamroute.channel_models import (
    CHANNEL_MODELS,
    ChannelModel,
    ChannelModelError,
    InFChannel,
    channel_model,
    parse_channel,
)

LOG28 = math.log10(28.0)  # fc = 28 GHz: 1.4471580313422192


def test_every_name_builds_a_model_of_the_protocol():
    for name in CHANNEL_MODELS:
        m = channel_model(name)
        assert isinstance(m, ChannelModel) and m.name == name


def test_paper_model_is_the_legacy_formulas():
    p = ChannelParams()
    m = channel_model("paper")
    d = np.array([0.5, 1.0, 10.0, 141.4, 400.0])
    assert np.array_equal(m.p_los(d), los_probability(d, p))
    for los in (True, False):
        assert np.array_equal(10 ** (-m.path_loss_db(d, los) / 10), path_loss(d, los, p)) or np.allclose(
            10 ** (-m.path_loss_db(d, los) / 10), path_loss(d, los, p), rtol=1e-12
        )
    # 28 GHz free space at 1 m: 20 log10(4π f / c) = 61.39 dB; NLoS at 10 m: + 40 dB
    fs = 20 * math.log10(4 * math.pi * 28e9 / 299_792_458)
    assert fs == pytest.approx(61.391, abs=1e-3)
    assert m.path_loss_db(1.0, True) == pytest.approx(fs, abs=1e-9)
    assert m.path_loss_db(10.0, False) == pytest.approx(fs + 40, abs=1e-9)
    assert channel_model("paper", carrier_ghz=28).path_loss_db(10.0, True) == m.path_loss_db(10.0, True)


# Table 7.4.1-1 at fc = 28 GHz, by hand: LOS 31.84 + 21.50 log10 d + 19 log10 28,
# SL' 33 + 25.5 log10 d + 20 log10 28, DL' 18.6 + 35.7 …, SH' 32.4 + 23.0 …, DH' 33.63 + 21.9 …
def _los(d):
    return 31.84 + 21.50 * math.log10(d) + 19.00 * LOG28


@pytest.mark.parametrize("d", [1.0, 10.0, 100.0, 600.0])
def test_inf_los_path_loss(d):
    for name in ("inf-sl", "inf-dl", "inf-sh", "inf-dh"):
        assert channel_model(name).path_loss_db(d, True) == pytest.approx(_los(d), abs=1e-9)


@pytest.mark.parametrize(
    ("name", "d", "want"),
    [
        # 1 m: LOS 59.3360, SL' 61.9432 → SL' wins
        ("inf-sl", 1.0, 33.0 + 20 * LOG28),
        ("inf-sl", 10.0, 33.0 + 25.5 + 20 * LOG28),  # 87.4432
        ("inf-sl", 100.0, 33.0 + 51.0 + 20 * LOG28),  # 112.9432
        # DL: max(LOS, SL', DL'); at 1 m SL' (61.94) > DL' (47.54), at 100 m DL' 118.94 > SL' 112.94
        ("inf-dl", 1.0, 33.0 + 20 * LOG28),
        ("inf-dl", 10.0, 33.0 + 25.5 + 20 * LOG28),  # SL' 87.44 > DL' 83.24
        ("inf-dl", 100.0, 18.6 + 71.4 + 20 * LOG28),
        ("inf-sh", 1.0, 32.4 + 20 * LOG28),  # 61.3432 > LOS 59.3360
        ("inf-sh", 100.0, 32.4 + 46.0 + 20 * LOG28),  # 107.3432
        ("inf-dh", 1.0, 33.63 + 20 * LOG28),  # 62.5732
        ("inf-dh", 100.0, 33.63 + 43.8 + 20 * LOG28),  # 106.3732 > LOS 102.336
    ],
)
def test_inf_nlos_path_loss(name, d, want):
    assert channel_model(name).path_loss_db(d, False) == pytest.approx(want, abs=1e-9)


def test_inf_nlos_is_never_below_los_and_distances_under_1_m_clamp():
    d = np.geomspace(1, 600, 50)
    for name in ("inf-sl", "inf-dl", "inf-sh", "inf-dh"):
        m = channel_model(name)
        assert np.all(m.path_loss_db(d, False) >= m.path_loss_db(d, True))
        assert m.path_loss_db(0.2, False) == m.path_loss_db(1.0, False)


@pytest.mark.parametrize(
    ("name", "d", "want"),
    [
        # exp(−d/k), k = −d_clutter/ln(1 − r): p = (1 − r)^(d / d_clutter)
        ("inf-sl", 20.0, 0.8**2),  # r 0.2, d_clutter 10 m
        ("inf-sl", 5.0, 0.8**0.5),
        ("inf-dl", 4.0, 0.4**2),  # r 0.6, d_clutter 2 m
        ("inf-dl", 1.0, 0.4**0.5),
        # SH / DH: k × (h_BS − h_UT)/(h_c − h_UT): SH (8 − 1.5)/(2 − 1.5) = 13, DH 6.5/4.5
        ("inf-sh", 130.0, 0.8),
        ("inf-sh", 260.0, 0.64),
        ("inf-dh", 2.0 * 6.5 / 4.5, 0.4),
        ("inf-dh", 10.0, 0.4 ** (10.0 / (2.0 * 6.5 / 4.5))),
    ],
)
def test_inf_los_probability(name, d, want):
    assert channel_model(name).p_los(d) == pytest.approx(want, rel=1e-12)


def test_inf_keywords_change_the_formulas():
    m = channel_model(
        "inf-dh",
        carrier_ghz=60,
        clutter_density=0.4,
        clutter_size_m=4,
        clutter_height_m=5,
        bs_height_m=10,
        robot_height_m=1,
    )
    k = -4 / math.log(0.6) * (10 - 1) / (5 - 1)
    assert m.p_los(7.0) == pytest.approx(math.exp(-7 / k), rel=1e-12)
    assert m.path_loss_db(50.0, True) == pytest.approx(31.84 + 21.5 * math.log10(50) + 19 * math.log10(60))
    assert m.d3d(12.0) == pytest.approx(15.0)  # 12 m on the floor, 9 m of height


def test_table_7_8_7_defaults():
    sl, dl, sh, dh = (channel_model(n) for n in ("inf-sl", "inf-dl", "inf-sh", "inf-dh"))
    assert isinstance(sl, InFChannel) and isinstance(dh, InFChannel)
    assert (sl.clutter_density, sl.clutter_size_m, sl.clutter_height_m, sl.bs_height_m) == (0.2, 10, 2, 1.5)
    assert isinstance(dl, InFChannel) and (dl.clutter_density, dl.clutter_size_m, dl.clutter_height_m) == (0.6, 2, 6)
    assert isinstance(sh, InFChannel) and sh.bs_height_m == 8 and dh.bs_height_m == 8
    assert sl.robot_height_m == 1.5 and sl.carrier_ghz == 28
    assert sl.shadow_sigma_db(True) == 4.3 and sl.shadow_sigma_db(False) == 5.7
    assert dl.shadow_sigma_db(False) == 7.2 and sh.shadow_sigma_db(False) == 5.9 and dh.shadow_sigma_db(False) == 4.0


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("inf-xx", "unknown model"),
        ("inf-sl:clutter=0.2", "unknown parameter 'clutter'"),
        ("inf-sl:clutter_density=1.2", "clutter_density"),
        ("inf-sl:clutter_density=abc", "clutter_density"),
        ("inf-sl:carrier_ghz=200", "carrier_ghz"),
        ("inf-sl:bs_height_m=5", "bs_height_m"),
        ("inf-dh:clutter_height_m=9", "high-BS"),
        ("inf-sh:robot_height_m=-1", "robot_height_m"),
        ("inf-sl:clutter_size_m", "key=value"),
        ("paper:alpha_los=0", "alpha_los"),
        ("paper:clutter_density=0.2", "unknown parameter"),
    ],
)
def test_bad_parameters_name_the_field(spec, match):
    with pytest.raises(ChannelModelError, match=match):
        parse_channel(spec)


def test_parse_channel_reads_numbers_and_flags():
    m = parse_channel("inf-sh:clutter_density=0.3, spatially_consistent=false")
    assert isinstance(m, InFChannel) and m.clutter_density == 0.3 and not m.spatially_consistent


def _floor(n, seed=0):
    rng = np.random.default_rng(seed)
    return three_cell(), rng.uniform(-40, 40, size=(n, 2))


def test_inf_draw_follows_the_los_probability_and_the_shadowing():
    net, xy = _floor(60)
    m = channel_model("inf-sl", spatially_consistent=False)
    params = ChannelParams(model=m, draws=1)
    los = []
    sf = []
    d2 = np.linalg.norm(net.bs_xy[:, None] - xy[None], axis=-1)
    for s in range(150):
        dr = draw_channel(net, xy, params, np.random.default_rng(s))
        los.append(dr.los)
        lo, g = m.draw_links(net.bs_xy, xy, np.random.default_rng(s))
        sf.append(np.where(lo, -10 * np.log10(g) - m.path_loss_db(m.d3d(d2), True), np.nan))
    freq = np.mean(los, axis=0)
    assert np.abs(freq - m.p_los(d2)).mean() < 0.05
    assert np.nanstd(sf) == pytest.approx(4.3, rel=0.1)


def test_inf_los_is_spatially_consistent_along_a_route():
    net = three_cell()
    xy = np.array([[10.0, 5.0], [10.01, 5.0], [60.0, -30.0], [60.0, -30.0]])  # 1 cm apart; one stop twice
    m = channel_model("inf-sl")
    draws = [m.draw_links(net.bs_xy, xy, np.random.default_rng(s)) for s in range(100)]
    assert all(np.array_equal(lo[:, 2], lo[:, 3]) and np.allclose(g[:, 2], g[:, 3]) for lo, g in draws)
    same = [np.array_equal(lo[:, 0], lo[:, 1]) for lo, _ in draws]
    assert np.mean(same) > 0.85
    free = channel_model("inf-sl", spatially_consistent=False)
    indep = [np.array_equal(*free.draw_links(net.bs_xy, xy, np.random.default_rng(s))[0].T[:2]) for s in range(100)]
    assert np.mean(indep) < 0.9


def test_params_refuse_what_is_not_a_model_and_weights_follow_the_model():
    with pytest.raises(ValueError, match="'model'"):
        ChannelParams(model="inf-sl")  # type: ignore[arg-type]
    net, xy = _floor(8)
    paper = interference_weights(net, xy, ChannelParams())
    inf = interference_weights(net, xy, ChannelParams(model=channel_model("inf-dh")))
    assert paper.weights_mbps.shape != inf.weights_mbps.shape or not np.allclose(paper.weights_mbps, inf.weights_mbps)
