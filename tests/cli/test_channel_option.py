"""``--channel`` on generate, pareto, simulate and reproduce (evaluate: tests/test_evaluate_expected.py)."""

import json

import numpy as np
import pytest

import beamroute as br
from beamroute.cli import main
from beamroute.experiments.config import SweepConfig
from beamroute.formats import instance_from_dict, instance_to_dict
from beamroute.instance import InstanceError
from beamroute.operations.simulate import SimParams


def test_sinr_conflicts_follow_the_channel_and_round_trip():
    paper = br.generate("B", 30, 3, seed=0, conflicts="sinr")
    inf = br.generate("B", 30, 3, seed=0, conflicts="sinr", channel="inf-dh")
    assert inf.conflict_spec["channel"] == "inf-dh" and "channel" not in paper.conflict_spec
    assert len(inf.conflicts) != len(paper.conflicts)
    back = instance_from_dict(instance_to_dict(inf))
    assert np.array_equal(back.conflicts, inf.conflicts) and back.conflict_spec == inf.conflict_spec
    assert br.generate("B", 30, 3, seed=0, conflicts="sinr", channel="paper").conflict_spec == paper.conflict_spec
    with pytest.raises(InstanceError, match="conflicts.channel"):
        br.generate("B", 5, 3, seed=0, conflicts="sinr", channel="inf-sl:clutter_density=3")
    with pytest.raises(InstanceError, match="unknown parameter"):
        br.generate("B", 5, 3, seed=0, conflicts="main_lobe", channel="inf-sl")


def test_sweep_and_shift_take_a_channel_and_the_paper_keys_stay():
    base = SweepConfig(runs=1, sizes=(8,))
    assert "channel" not in base.result_params() and base.channel_model is None
    inf = SweepConfig(runs=1, sizes=(8,), channel="inf-sl")
    assert inf.result_params()["channel"] == "inf-sl" and inf.channel_model is not None
    with pytest.raises(ValueError, match="sweep: channel"):
        SweepConfig(channel="inf-q")
    assert SimParams(channel="inf-dl").channel == "inf-dl"
    with pytest.raises(ValueError, match="clutter_density"):
        SimParams(channel="inf-dl:clutter_density=0")


@pytest.mark.parametrize(
    "argv",
    [
        ["generate", "-n", "5", "--channel", "inf-sl", "-o", "{tmp}/a.json"],
        ["generate", "-n", "5", "--conflicts", "sinr", "--channel", "inf-sl:size=1", "-o", "{tmp}/a.json"],
        ["pareto", "{inst}", "--out", "{tmp}/f", "--channel", "nope"],
        ["simulate", "{inst}", "--out", "{tmp}/s", "--channel", "inf-dh:bs_height_m=2"],
        ["reproduce", "--runs", "1", "--out", "{tmp}/r", "--channel", "inf-sl:carrier_ghz=500"],
    ],
)
def test_bad_channel_is_one_line_exit_2(tmp_path, capsys, argv):
    inst = tmp_path / "i.json"
    br.write_instance(inst, br.generate("A", 6, 3, seed=1))
    args = [a.format(tmp=tmp_path, inst=inst) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "--channel" in err and len(err.splitlines()) == 1


@pytest.mark.slow
def test_commands_run_under_an_inf_channel(tmp_path, capsys):
    inst = tmp_path / "i.json"
    assert main(["generate", "--scenario", "A", "-n", "8", "--seed", "3", "-o", str(inst)]) == 0
    assert (
        main(
            [
                "pareto",
                str(inst),
                "--out",
                str(tmp_path / "f"),
                "--channel",
                "inf-sl",
                "--iterations",
                "100",
                "--lambdas",
                "0.001",
                "--conflict-sweep",
                "none",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "simulate",
                str(inst),
                "--out",
                str(tmp_path / "s"),
                "--channel",
                "inf-dh",
                "--shift-s",
                "300",
                "--executor",
                "serial",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "reproduce",
                "--runs",
                "1",
                "--sizes",
                "8",
                "--scenarios",
                "A",
                "--sensitivity-runs",
                "0",
                "--no-figures",
                "--out",
                str(tmp_path / "r"),
                "--channel",
                "inf-sh",
                "--executor",
                "serial",
                "--noise-figures",
                "",
            ]
        )
        == 0
    )
    capsys.readouterr()
    import csv

    rows = list(csv.DictReader((tmp_path / "r" / "results.csv").open()))
    assert len(rows) == 2
    for r in rows:  # coordination never lowers the overall rate (equal service times)
        assert float(r["rate_coord_mbps"]) >= float(r["rate_all_mbps"]) - 1e-9
    doc = (
        json.loads((tmp_path / "r" / "manifest.json").read_text())
        if (tmp_path / "r" / "manifest.json").exists()
        else None
    )
    assert doc is None or doc.get("config", {}).get("channel", "inf-sh") == "inf-sh"
