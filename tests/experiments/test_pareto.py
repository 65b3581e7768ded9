"""``beamroute pareto``: the front is non-dominated in expected rate, every plan validates, the
rates are those of an independent re-evaluation (the draw's and the expected ones over the
realisations), the best rate is at least MP-CA's."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute.cli import main
from beamroute.evaluate import evaluate, expected_rate
from beamroute.experiments.pareto import FRONT_COLUMNS, ParetoSettings, non_dominated, pareto, write_front
from beamroute.formats import read_solution, write_instance
from beamroute.instance import generate
from beamroute.verify.claims import solution_violations
from beamroute.verify.plan_checks import validate
from conftest import examples


@given(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)), min_size=1, max_size=25))
@settings(max_examples=examples(60), deadline=None)
def test_non_dominated_against_the_definition(pts):
    travel = np.array([p[0] for p in pts], dtype=float)
    rate = np.array([p[1] for p in pts], dtype=float)
    keep = non_dominated(travel, rate)
    for a in range(len(pts)):
        dominated = any(
            (travel[b] <= travel[a] and rate[b] >= rate[a]) and (travel[b] < travel[a] or rate[b] > rate[a])
            for b in range(len(pts))
        )
        duplicate_before = any(travel[b] == travel[a] and rate[b] == rate[a] for b in range(a))
        assert keep[a] == (not dominated and not duplicate_before)


@pytest.fixture(scope="module")
def front_dir(tmp_path_factory):
    ins = generate("A", 9, 3, seed=5, service_s=30.0)
    front = pareto(
        ins,
        ParetoSettings(iterations=150, rel_lambdas=(0.1, 1.0, 10.0), conflict_sweep=(("main_lobe", None),), draws=16),
    )
    out = tmp_path_factory.mktemp("pareto")
    write_front(front, out)
    return ins, front, out


@pytest.mark.slow
def test_front_is_non_dominated_and_every_plan_validates(front_dir):
    ins, front, out = front_dir
    rows = list(csv.DictReader((out / "front.csv").open()))
    assert rows and set(FRONT_COLUMNS) <= set(rows[0])
    t = [float(r["travel_time_s"]) for r in rows]
    rate = [float(r["expected_rate_mbps"]) for r in rows]  # the front is judged on the expected rates
    for a in range(len(rows)):
        for b in range(len(rows)):
            if a != b:
                assert not (t[b] <= t[a] and rate[b] >= rate[a])  # no point dominates another
    for r in csv.DictReader((out / "points.csv").open()):
        sol = read_solution(out / r["plan"])
        assert validate(sol.instance, sol.plan, sol.scheme) == []
        assert solution_violations(sol) == []  # the stated numbers too (beamroute validate)
        assert validate(ins, sol.plan, "cua") == []
        # the rate recomputed independently from the plan file, same channel seed and draws
        ev = evaluate(ins, sol.plan, channel=front.channel, seed=front.channel_seed)
        assert ev.overall_mbps == pytest.approx(float(r["rate_mbps"]), abs=1e-5)
        # the expected rate: evaluate's own expected_rate on the same seed gives the same interval
        iv = expected_rate(
            ins, sol.plan, realisations=front.realisations, channel=front.channel, seed=front.channel_seed
        )
        assert iv.expected_mbps == pytest.approx(float(r["expected_rate_mbps"]), abs=1e-5)
        assert iv.ci95_mbps == pytest.approx((float(r["ci95_low_mbps"]), float(r["ci95_high_mbps"])), abs=1e-5)
        assert sol.plan.travel_time(ins) == pytest.approx(float(r["travel_time_s"]), abs=1e-5)
    assert (out / "front.png").stat().st_size > 1000


def test_best_rate_at_least_mp_ca_and_mp_cua_is_the_least_travel(front_dir):
    _, front, out = front_dir
    rows = list(csv.DictReader((out / "front.csv").open()))
    best = max(float(r["expected_rate_mbps"]) for r in rows)
    assert front.ca is not None and best >= front.rate(front.ca) - 1e-9
    assert front.realisations == 30 and front.expected is not None
    assert min(float(r["travel_time_s"]) for r in rows) == pytest.approx(front.cua.travel_time_s, abs=1e-6)
    labels = [p.label for p in front.points]
    assert labels[:2] == ["MP-CUA", "MP-CA"]
    assert sum(lab.startswith("rate_aware") and not lab.endswith("(best reversal)") for lab in labels) == 3
    for p in front.points:  # a best reversal: the same routes, some reversed, the same travel, more rate
        if p.label.endswith(" (best reversal)"):
            orig = next(q for q in front.points if q.label == p.label[: -len(" (best reversal)")])
            assert sorted(map(sorted, p.plan.routes)) == sorted(map(sorted, orig.plan.routes))
            assert p.travel_time_s == pytest.approx(orig.travel_time_s, abs=1e-9) and p.rate_mbps > orig.rate_mbps


def test_cli_pareto_writes_the_front(tmp_path, capsys):
    inst = tmp_path / "i.json"
    write_instance(inst, generate("A", 7, 3, seed=1, service_s=30.0))
    code = main(
        [
            "pareto",
            str(inst),
            "--out",
            str(tmp_path / "f"),
            "--iterations",
            "60",
            "--lambdas",
            "0.0005,0.005",
            "--conflict-sweep",
            "none",
            "--draws",
            "8",
        ]
    )
    assert code == 0
    assert (tmp_path / "f" / "front.csv").exists() and "front of" in capsys.readouterr().out
    assert len(list((tmp_path / "f" / "plans").glob("*.json"))) >= 4
    rows = list(csv.DictReader((tmp_path / "f" / "points.csv").open()))
    for r in rows:  # scored on 30 realisations by default: a real interval around the mean
        assert float(r["ci95_low_mbps"]) < float(r["expected_rate_mbps"]) < float(r["ci95_high_mbps"])
    assert float(next(r for r in rows if r["label"] == "MP-CUA")["expected_gain_pct"]) == 0.0
    code = main(
        [
            "pareto",
            str(inst),
            "--out",
            str(tmp_path / "g"),
            "--iterations",
            "60",
            "--lambdas",
            "0.005",
            "--conflict-sweep",
            "none",
            "--draws",
            "8",
            "--realisations",
            "0",
        ]
    )
    assert code == 0 and "one channel draw" in capsys.readouterr().out
    rows = list(csv.DictReader((tmp_path / "g" / "front.csv").open()))
    assert rows and all(r["expected_rate_mbps"] == "" for r in rows)  # the one draw only, as before


@pytest.mark.parametrize(
    "args, field",
    [
        (["--lambdas", "a,b"], "--lambdas"),
        (["--lambdas", "-1"], "--lambdas"),
        (["--lambdas", "1,1e308"], "--lambdas"),  # λ·Mbit overflowed every engine
        (["--conflict-sweep", "sinr:x"], "--conflict-sweep"),
        (["--conflict-sweep", "bogus"], "--conflict-sweep"),
        (["--realisations", "-1"], "--realisations"),
    ],
)
def test_cli_pareto_bad_input_is_one_line(tmp_path, capsys, args, field):
    inst = tmp_path / "i.json"
    write_instance(inst, generate("A", 5, 2, seed=1))
    assert main(["pareto", str(inst), "--out", str(tmp_path / "f"), *args]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_mean_fronts_average_each_key_over_the_runs():
    from beamroute.experiments.pareto_sweep import mean_fronts, pareto_section

    rows = [
        {
            "scenario": "A",
            "n": 8,
            "run": 0,
            "key": "MP-CUA",
            "extra_travel_pct": 0.0,
            "rate_gain_pct": 0.0,
            "on_front": 1,
            "cua_collides": "",
        },
        {
            "scenario": "A",
            "n": 8,
            "run": 0,
            "key": "λ0×1",
            "extra_travel_pct": 4.0,
            "rate_gain_pct": 10.0,
            "on_front": 1,
            "cua_collides": "",
        },
        {
            "scenario": "A",
            "n": 8,
            "run": 1,
            "key": "MP-CUA",
            "extra_travel_pct": 0.0,
            "rate_gain_pct": 0.0,
            "on_front": 1,
            "cua_collides": "",
        },
        {
            "scenario": "A",
            "n": 8,
            "run": 1,
            "key": "λ0×1",
            "extra_travel_pct": 8.0,
            "rate_gain_pct": 2.0,
            "on_front": 0,
            "cua_collides": "",
        },
        {
            "scenario": "A",
            "n": 8,
            "run": 1,
            "key": "MP-CA main_lobe",
            "extra_travel_pct": 9.0,
            "rate_gain_pct": 1.0,
            "on_front": 0,
            "cua_collides": 1,
        },
    ]
    pts = {p.key: p for p in mean_fronts(rows)[("A", 8)]}
    assert (pts["λ0×1"].extra_travel_pct, pts["λ0×1"].rate_gain_pct, pts["λ0×1"].runs) == (6.0, 6.0, 2)
    assert pts["λ0×1"].on_front_share == 0.5 and pts["λ0×1"].on_mean_front
    assert not pts["MP-CA main_lobe"].on_mean_front and pts["MP-CA main_lobe"].cua_collides_share == 1.0
    text = "\n".join(pareto_section(rows, 2))
    assert "Best mean gain within 5 % mean extra travel: **+0.00 %** ± 0.00 % (MP-CUA" in text
    assert pts["λ0×1"].rate_gain_half_pct == pytest.approx(12.706205 * np.std([10.0, 2.0], ddof=1) / np.sqrt(2))


@pytest.mark.slow
def test_reproduce_pareto_writes_the_table_and_the_section(tmp_path):
    code = main(
        [
            "reproduce",
            "--runs",
            "1",
            "--sizes",
            "6",
            "--scenarios",
            "A",
            "--out",
            str(tmp_path),
            "--workers",
            "1",
            "--sensitivity-runs",
            "0",
            "--no-progress",
            "--noise-figures",
            "",
            "--pareto",
            "--pareto-runs",
            "1",
            "--pareto-iterations",
            "30",
            "--service-s",
            "30",
        ]
    )
    assert code == 0
    rows = list(csv.DictReader((tmp_path / "pareto.csv").open()))
    assert {r["key"] for r in rows} >= {"MP-CUA", "MP-CA", "λ0×1", "MP-CA main_lobe", "MP-CA cross_cell"}
    keys = {r["key"] for r in rows}
    assert all(f"{k} (best reversal)" in keys for k in keys if not k.endswith("(best reversal)"))
    assert len(rows) == len(keys)  # one run: every key once
    report = (tmp_path / "report.md").read_text()
    assert "## The travel–throughput front" in report and (tmp_path / "figures" / "pareto_mean.png").exists()


def test_cli_pareto_infeasible_is_exit_1_and_no_network_exit_2(tmp_path, capsys):
    ins = generate("A", 5, 2, seed=1)
    bad = tmp_path / "late.json"
    write_instance(bad, ins.replace(depot_window=[0.0, 1.0]))  # nobody can be back by 1 s
    assert main(["pareto", str(bad), "--out", str(tmp_path / "f"), "--iterations", "20"]) == 1
    assert "no MP-CUA plan" in capsys.readouterr().err
    plain = tmp_path / "plain.json"
    write_instance(plain, ins.replace(network=None, conflict_spec={}, conflicts=np.zeros((0, 2))))
    assert main(["pareto", str(plain), "--out", str(tmp_path / "g")]) == 2
    assert "network" in capsys.readouterr().err


@pytest.mark.slow
def test_reproduce_fronts_use_expected_rates_with_realisations():
    from beamroute.experiments.config import SweepConfig
    from beamroute.experiments.pareto import ParetoSettings
    from beamroute.experiments.pareto_sweep import mean_fronts, pareto_rows, pareto_section

    cfg = SweepConfig(runs=2, sizes=(6,), scenarios=("A",), solver="brute", realisations=3, draws=4, service_s=30.0)
    rows = pareto_rows(cfg, 2, ParetoSettings(iterations=20, conflict_sweep=(("main_lobe", None),)))
    assert {r["realisations"] for r in rows} == {3} and {r["run"] for r in rows} == {0, 1}
    cua = [r for r in rows if r["key"] == "MP-CUA"]
    assert all(r["rate_gain_pct"] == 0.0 for r in cua)
    assert any(r["rate_mbps"] != r["rate_draw_mbps"] for r in cua)  # expected, not the single draw
    pts = {p.key: p for p in mean_fronts(rows)[("A", 6)]}
    assert pts["MP-CUA"].rate_gain_half_pct == 0.0 and pts["MP-CA"].runs == 2
    assert "expected rate over 3 independent channel realisations" in "\n".join(pareto_section(rows, 2))
