"""Study files (``reproduce --study``), the sweep's network and expected-rate fields, the regime table."""

import csv
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import one_line_error, run_cli

from beamroute.channel import ChannelParams
from beamroute.evaluate import expected_rate
from beamroute.experiments.config import SweepConfig, Task, realisation_seed
from beamroute.experiments.regime import mean_ci, regime_cells, regime_section
from beamroute.experiments.study import StudyError, load_study, study_from_dict
from beamroute.experiments.worker import build_instance, run_task
from beamroute.plan import Plan

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "studies"


def test_the_example_studies_load():
    factory = load_study(EXAMPLES / "factory_inf_dh.toml")
    cfg = factory.config
    assert (cfg.beams, cfg.cell_side_m, cfg.channel.split(":")[0], cfg.realisations) == (8, 30.0, "inf-dh", 30)
    assert "clutter_density=0.6" in cfg.channel and factory.regime_service_s == (5.0, 30.0)
    assert cfg.network().beams == 8 and cfg.network().cell_side == 30.0
    regime = load_study(EXAMPLES / "regime.toml")
    assert regime.config.channel == "paper" and regime.config.noise_figures_db == (7.3,)


@pytest.mark.parametrize(
    ("data", "words"),
    [
        ({"studdy": {}}, ["unknown section [studdy]"]),
        ({"network": {"beam": 8}}, ["[network]", "'beam'"]),
        ({"network": {"beams": "eight"}}, ["[network] beams", "whole number"]),
        ({"network": {"beams": 0}}, ["[network] beams"]),
        ({"network": {"layout": "ring"}}, ["[network] layout", "three_cell"]),
        ({"study": {"runs": 0}}, ["[study] runs", ">= 1"]),
        ({"study": {"sizes": 12}}, ["[study] sizes", "list"]),
        ({"study": {"realisations": 1}}, ["[study] realisations"]),
        ({"channel": {"model": "inf-q"}}, ["[channel]", "inf-q"]),
        ({"channel": {"model": "inf-dh", "clutter_density": 3}}, ["[channel]", "clutter_density"]),
        ({"channel": {"model": "inf-dh", "cluter": 1}}, ["[channel]", "cluter"]),
        ({"conflicts": {"model": "nearby"}}, ["[conflicts] model", "nearby"]),
        ({"solver": {"time_limit": -1}}, ["[solver] time_limit"]),
        ({"regime": {"service_s": [5, 30]}}, ["[study] realisations", "regime"]),
        ({"study": {"realisations": 4}, "regime": {"service_s": [0]}}, ["[regime] service_s", "positive"]),
    ],
)
def test_a_bad_study_names_its_key(data, words):
    with pytest.raises(StudyError) as err:
        study_from_dict(data, "s.toml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("s.toml: ")
    for w in words:
        assert w in msg, msg


def test_the_paper_sweep_keeps_its_task_keys_and_a_network_changes_them():
    paper = SweepConfig(runs=1, sizes=(8,), solver="brute")
    assert not {"beams", "cell_side_m", "layout", "rings", "realisations", "rate_aware"} & set(paper.result_params())
    key = Task("A", 8, 0, paper).key()
    assert Task("A", 8, 0, SweepConfig(runs=1, sizes=(8,), solver="brute", beams=12)).key() == key
    assert Task("A", 8, 0, SweepConfig(runs=1, sizes=(8,), solver="brute", beams=8)).key() != key
    assert Task("A", 8, 0, SweepConfig(runs=1, sizes=(8,), solver="brute", realisations=4)).key() != key
    hexes = SweepConfig(runs=1, sizes=(8,), layout="hex_grid", rings=1)
    assert hexes.network().n_bs == 7 and build_instance(Task("B", 8, 0, hexes)).network.n_bs == 7


def test_mean_ci_is_the_student_t_interval():
    mean, half = mean_ci([1.0, 2.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(4.302653 * 1.0 / np.sqrt(3), rel=1e-6)
    assert np.isnan(mean_ci([5.0])[1])


@pytest.mark.slow
def test_expected_rates_are_independent_realisations_and_the_ceiling_bounds_every_plan():
    cfg = SweepConfig(
        runs=1,
        sizes=(6,),
        scenarios=("A",),
        solver="brute",
        realisations=6,
        draws=4,
        noise_figures_db=(7.3,),
        service_s=30.0,
        rate_aware=(1.0,),
        rate_aware_iterations=30,
    )
    task = Task("A", 6, 0, cfg)
    rec = run_task(task)
    assert rec["state"] == "done", rec.get("error")
    inst = build_instance(task)
    cua = Plan.from_routes(inst, rec["schemes"]["cua"]["routes"])
    ri = expected_rate(
        inst,
        cua,
        realisations=6,
        channel=ChannelParams(draws=4, noise_figure_db=7.3),
        seed=realisation_seed(0 + cfg.master_seed, "A", 6, 0),
        interference="all",
    )
    block = rec["expected"]["7.3"]
    assert block["cua"]["mbps"] == pytest.approx(ri.expected_mbps, rel=1e-12)
    low, high = block["cua"]["ci95"]
    assert low < block["cua"]["mbps"] < high
    for name in ("cua", "ca", "best5", "cua_coord"):
        assert block[name]["mbps"] <= block["ceiling"]["mbps"] + 1e-9
    assert rec["expected"]["0"]["cua"]["mbps"] > block["cua"]["mbps"]  # a noise figure costs rate
    assert rec["best5"]["travel_s"] <= 1.05 * rec["schemes"]["cua"]["travel_s"] + 1e-9
    cells = regime_cells([(cfg, [rec])])
    assert [(c["service_s"], c["nf_db"], c["tasks"]) for c in cells] == [(30.0, 0.0, 1), (30.0, 7.3, 1)]
    assert cells[0]["ceiling"][0] >= 0.0
    text = "\n".join(regime_section([(cfg, [rec])], "beamroute reproduce --study s.toml"))
    assert "| 30 s | 7.3 dB | 1 |" in text and "Regenerate: `beamroute reproduce --study s.toml`" in text


STUDY = """\
[study]
runs = 2
sizes = [5]
scenarios = ["A"]
realisations = 3
[network]
beams = 8
cell_side_m = 30
[channel]
model = "inf-dh"
draws = 4
noise_figures_db = []
[solver]
name = "brute"
[regime]
service_s = [5, 30]
"""


@pytest.mark.slow
def test_reproduce_study_records_its_settings(tmp_path, capsys):
    study = tmp_path / "factory.toml"
    study.write_text(STUDY)
    out = tmp_path / "out"
    code, _, err = run_cli(
        [
            "reproduce",
            "--study",
            str(study),
            "--out",
            str(out),
            "--executor",
            "serial",
            "--sensitivity-runs",
            "0",
            "--no-progress",
        ],
        capsys,
    )
    assert code == 0, err
    rows = list(csv.DictReader(open(out / "results.csv")))
    assert len(rows) == 4
    for r in rows:
        assert (r["beams"], r["cell_side_m"], r["channel"], r["layout"], r["realisations"]) == (
            "8",
            "30.0",
            "inf-dh",
            "three_cell",
            "3",
        )
        assert float(r["ci95_low_mbps"]) < float(r["expected_mbps"]) < float(r["ci95_high_mbps"])
    service30 = list(csv.DictReader(open(out / "results_regime_service30s.csv")))
    assert {r["service_s"] for r in service30} == {"30.0"}
    report = (out / "report.md").read_text()
    assert "## The study" in report and 'model = "inf-dh"' in report and "M = 8 beams, 30 m cells" in report
    assert "## Where planning pays: the regime table" in report and "| 30 s | 0 dB | 2 |" in report
    assert (out / "study.toml").read_text() == STUDY


def test_reproduce_study_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[network]\nbeams = 'x'\n")
    one_line_error(
        *run_cli(["reproduce", "--study", str(bad), "--out", str(tmp_path / "o")], capsys)[::2],
        "bad.toml: [network] beams",
    )
    good = tmp_path / "good.toml"
    good.write_text("[study]\nruns = 1\n")
    one_line_error(
        *run_cli(["reproduce", "--study", str(good), "--runs", "3", "--out", str(tmp_path / "o")], capsys)[::2],
        "--runs",
        "[study] runs",
    )
    one_line_error(
        *run_cli(["reproduce", "--study", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")], capsys)[::2],
        "none.toml",
    )
    (tmp_path / "broken.toml").write_text("[study\n")
    one_line_error(
        *run_cli(["reproduce", "--study", str(tmp_path / "broken.toml"), "--out", str(tmp_path / "o")], capsys)[::2],
        "not valid TOML",
    )
    assert not (tmp_path / "o").exists()


def test_the_sweep_holds_solve_options_and_engine_params():
    import json

    from beamroute.solvers import SolveOptions
    from beamroute.solvers.lns.params import LNSParams

    plain = SweepConfig(runs=1, sizes=(6,), scenarios=("A",), solver="heuristic")
    assert plain.options == SolveOptions() and plain.time_limit is None and plain.solver_seed == 0
    timed = SweepConfig.with_solver(time_limit=2.0, seed=3, runs=1, sizes=(6,), scenarios=("A",), solver="heuristic")
    assert (timed.time_limit, timed.solver_seed) == (2.0, 3)
    assert {"time_limit": 2.0, "solver_seed": 3}.items() <= timed.result_params().items()
    knobs = SweepConfig(runs=1, sizes=(6,), scenarios=("A",), solver="heuristic", params=LNSParams(iterations=40))
    assert knobs.result_params()["params"]["budget"]["iterations"] == 40
    assert Task("A", 6, 0, knobs).key() != Task("A", 6, 0, plain).key()
    json.dumps(knobs.to_dict())  # the runs log takes it
    rec = run_task(Task("A", 6, 0, knobs))
    assert rec["state"] == "done", rec.get("error")
    with pytest.raises(ValueError, match="one thread"):
        SweepConfig(options=SolveOptions(threads=2))
    with pytest.raises(ValueError, match="time_limit"):
        SweepConfig.with_solver(time_limit=-1.0)


def test_reproduce_study_with_an_unknown_engine_names_the_key(tmp_path, capsys):
    bad = tmp_path / "engine.toml"
    bad.write_text('[solver]\nname = "gurobi"\n')
    one_line_error(
        *run_cli(["reproduce", "--study", str(bad), "--out", str(tmp_path / "o")], capsys)[::2],
        "engine.toml: [solver] name",
        "gurobi",
    )
