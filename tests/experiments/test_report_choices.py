"""The report's sections on the paper's open choices: recomputed from results.csv,
the unchanged choice gives the CSV's own numbers, and each alternative changes the evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from beamroute.channel import ChannelParams
from beamroute.evaluate import evaluate
from beamroute.experiments.config import SweepConfig
from beamroute.experiments.paper import PAPER, summarize
from beamroute.experiments.report_choices import OPEN_CHOICES, choice_gains, engine_tie_section, whisker_reading
from beamroute.experiments.report_numbers import ReportData
from beamroute.experiments.runner import read_csv, run_sweep
from beamroute.instance import generate
from beamroute.plan import Plan


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    cfg = SweepConfig(
        runs=3,
        sizes=(8,),
        scenarios=("A",),
        robots=3,
        master_seed=7,
        solver="cpsat",
        draws=16,
        service_s=30.0,
        noise_figures_db=(),
    ).resolved()
    out = tmp_path_factory.mktemp("sweep")
    run_sweep(cfg, out, executor="serial", progress=False)
    rows = read_csv(out / "results.csv")
    return ReportData(rows, cfg, summarize(rows), {})


def test_our_choice_reproduces_the_csv_and_the_others_differ(data):
    gains = choice_gains(data, "A", 8, 3)
    per_run = {"rate_all_mbps": [], "rate_paired_mbps": []}
    cua_rates = []
    for run in range(3):
        u, a = ([r for r in data.rows if (r["run"], r["scheme"]) == (run, s)][0] for s in ("cua", "ca"))
        for col in per_run:
            per_run[col].append(100 * (a[col] / u[col] - 1))
        cua_rates.append(u["rate_all_mbps"])
    assert gains[0]["gain_all"] == pytest.approx(np.mean(per_run["rate_all_mbps"]), abs=1e-9)
    assert gains[0]["gain_paired"] == pytest.approx(np.mean(per_run["rate_paired_mbps"]), abs=1e-9)
    assert gains[0]["cua_all"] == pytest.approx(np.mean(cua_rates), rel=1e-12)
    names = [w for w, _ in OPEN_CHOICES]
    nf = gains[names.index("noise figure 7 dB")]
    assert nf["cua_all"] < gains[0]["cua_all"]  # more noise, less rate
    worst = gains[[k for k, w in enumerate(names) if w.startswith("partial")][0]]
    assert worst["cua_all"] <= gains[0]["cua_all"] + 1e-9  # the worst piece never beats the mean


def test_worst_piece_and_power_split_in_the_evaluator():
    ins = generate("A", 6, 3, seed=0, service_s=30.0)
    plan = Plan.from_routes(ins, [[1, 2], [3, 4], [5, 6]])
    base = evaluate(ins, plan, channel=ChannelParams(draws=8))
    worst = evaluate(ins, plan, channel=ChannelParams(draws=8, overlap_rule="worst"))
    assert np.all(worst.rate_bps <= base.rate_bps + 1e-6)
    # two robots at one point of one cell, served at the same time: with the split each gets half
    # the power; without it, each gets the rate it would have alone
    two = generate("A", 2, 2, seed=0, conflicts="none")
    two = two.replace(xy=[two.xy[0], two.xy[0]])
    both = Plan.from_routes(two, [[1], [2]])
    one = two.replace(robots=1)
    alone = evaluate(one, Plan.from_routes(one, [[1, 2]]), channel=ChannelParams(draws=8)).rate_bps
    no_split = evaluate(two, both, channel=ChannelParams(draws=8, power_split=False)).rate_bps
    split = evaluate(two, both, channel=ChannelParams(draws=8)).rate_bps
    assert no_split == pytest.approx(alone, rel=1e-12) and np.all(split < no_split)
    with pytest.raises(ValueError, match="overlap_rule"):
        ChannelParams(overlap_rule="max")
    with pytest.raises(ValueError, match="power_split"):
        ChannelParams(power_split=1)


def test_engine_tie_section_and_whisker_reading(data):
    text = "\n".join(engine_tie_section(data))
    assert "| A | 8 |" in text and "/3 |" in text
    w = whisker_reading(data, "A")
    base = PAPER["A"]["min_increase_mbps"] / (PAPER["A"]["gain_min"] / 100)
    assert f"{base:.1f} Mbps" in w and "686.6" in w and "paired_only" in w
