"""The simulated shift: reproducible, common random numbers across schemes, exact when nothing
varies (tests/operations/helpers.py by hand)."""

from __future__ import annotations

import pytest

from beamroute import generate
from beamroute.cli import main
from beamroute.formats import write_instance
from beamroute.operations.residual import ReplanError
from beamroute.operations.simulate import Arrival, SimParams, simulate, summary
from beamroute.solvers import SolveOptions

from .helpers import small, small_plan


def test_nothing_varies_the_shift_is_the_plan():
    inst = small(pairs=())
    out = simulate(inst, SimParams(travel_cv=0, service_cv=0, solver="brute", shift_s=1000), seed=0)
    plan = small_plan(inst)  # brute's optimum: robot 1 serves 1 then 2, robot 2 serves 3
    got = {r["node"]: (r["robot"], r["start_s"], r["end_s"]) for r in out.services}
    assert got == {1: (1, 10.0, 15.0), 2: (1, 25.0, 30.0), 3: (2, 10.0, 15.0)}
    assert [tr.stops[-1].arrive for tr in out.tracks] == list(plan.returns)
    s = summary(out)
    assert s["served"] == 3 and s["on_time_pct"] == 100.0 and s["replans"] == 0
    # busy: robot 1 drives 40 s and serves 10 s, robot 2 drives 20 s and serves 5 s, of 2 x 1000 s
    assert s["utilisation_pct"] == pytest.approx(100 * 75 / 2000)


def test_an_arrival_is_served_by_the_robot_that_is_free():
    inst = small(pairs=())
    arr = (Arrival(20.0, xy=(0.0, 12.0), service=2.0),)
    out = simulate(inst, SimParams(travel_cv=0, service_cv=0, solver="brute", arrivals=arr, shift_s=1000), seed=0)
    got = {r["node"]: (r["robot"], r["start_s"]) for r in out.services}
    # robot 2 left node 3 (0, 10) at 15 for home; at 20 it is at (0, 5): 7 m to the new task
    assert got[4] == (2, pytest.approx(27.0))
    assert summary(out)["replans"] == 1


@pytest.fixture(scope="module")
def inst_a():
    return generate("A", 8, 3, seed=2, window_s=(0, 900), depot_window_s=(0, 900))


@pytest.mark.slow
def test_ca_realises_no_collision_when_times_do_not_vary(inst_a):
    p = SimParams(
        arrival_rate_per_h=120,
        arrival_area="collision",
        travel_cv=0,
        service_cv=0,
        params={"iterations": 100},
        options=SolveOptions(time_limit=5),
    )
    ca = simulate(inst_a, p, seed=4)
    assert ca.collisions == [] and ca.replans > 0
    cua = simulate(inst_a, SimParams(**{**p.__dict__, "scheme": "cua"}), seed=4)
    assert cua.instance.n == ca.instance.n  # the same arrivals (common random numbers)
    assert (cua.instance.xy == ca.instance.xy).all()


@pytest.mark.slow
def test_same_seed_same_files(inst_a, tmp_path):
    f = tmp_path / "i.json"
    write_instance(f, inst_a)
    args = [
        "simulate",
        str(f),
        "--seed",
        "5",
        "--compare",
        "ca,cua",
        "--seeds",
        "1",
        "--rate-per-h",
        "60",
        "--failures-per-h",
        "2",
        "--repair-s",
        "100",
        "--iterations",
        "100",
        "--time-limit",
        "5",
        "--no-figures",
        "--executor",
        "serial",
    ]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert "services_ca.csv" in names and "summary.md" in names and "timeline_cua.csv" in names
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert main([*args[:3], "6", *args[4:], "--out", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "services_ca.csv").read_bytes() != (tmp_path / "a" / "services_ca.csv").read_bytes()


def test_bad_options_exit_2(inst_a, tmp_path, capsys):
    f = tmp_path / "i.json"
    write_instance(f, inst_a)
    assert main(["simulate", str(f), "--out", str(tmp_path / "o"), "--compare", "ca,xyz"]) == 2
    assert "--compare" in capsys.readouterr().err
    bad = tmp_path / "arr.csv"
    bad.write_text("at_s,x_m\n1,2\n")
    assert main(["simulate", str(f), "--out", str(tmp_path / "o"), "--arrivals", str(bad)]) == 2
    assert "--arrivals row 2" in capsys.readouterr().err


def test_a_shift_on_a_lane_graph():
    from pathlib import Path

    from beamroute.formats import read_instance

    inst = read_instance(Path(__file__).resolve().parents[2] / "docs" / "examples" / "travel_graph.json")
    p = SimParams(arrival_rate_per_h=60, solver="brute", shift_s=300, task_window_s=250, failures_per_h=2, repair_s=30)
    a, b = simulate(inst, p, seed=1), simulate(inst, p, seed=1)
    assert a.services == b.services and a.replans > 0
    served = {r["node"] for r in a.services}
    assert served | set(a.rejected) <= set(range(1, a.instance.n + 1))
    names = a.instance.travel_model.graph.names
    assert all(names[int(v)] in names for v in a.instance.travel_model.node_vertex)  # every task on a vertex


def test_hostile_arrival_csvs_exit_2_one_line(tmp_path, capsys):
    """Acceptance: a negative time, a binary file and an arrival outside every cell are
    bad input (exit 2, one line) — the last used to crash inside SimPy (exit 1, TypeError)."""
    f = tmp_path / "i.json"
    write_instance(f, generate("A", 4, 2, seed=1, window_s=(0, 300), depot_window_s=(0, 300)))
    cases = [
        (b"at_s,x_m,y_m\n-5,-14,-12\n", "at_s must be >= 0"),
        (b"\xff\xfe\x00garbage\n", "not UTF-8 text"),
        (b"at_s,x_m,y_m\n5,1e9,1e9\n", "outside every cell"),
    ]
    for k, (data, want) in enumerate(cases):
        bad = tmp_path / f"a{k}.csv"
        bad.write_bytes(data)
        code = main(
            [
                "simulate",
                str(f),
                "--out",
                str(tmp_path / "o"),
                "--arrivals",
                str(bad),
                "--no-figures",
                "--shift-s",
                "60",
                "--iterations",
                "50",
            ]
        )
        err = capsys.readouterr().err.strip()
        assert code == 2, err
        assert want in err and len(err.splitlines()) == 1, err


def test_an_arrival_outside_every_cell_is_bad_input_in_the_api():
    inst = generate("A", 4, 2, seed=1, window_s=(0, 300), depot_window_s=(0, 300))
    with pytest.raises(ReplanError, match="outside every cell") as info:
        simulate(
            inst, SimParams(arrivals=(Arrival(5.0, xy=(1e9, 1e9)),), shift_s=60, params={"iterations": 50}), seed=1
        )
    assert info.value.bad_input
    with pytest.raises(ReplanError, match=r"arrivals\[0\]\.at") as info:
        simulate(inst, SimParams(arrivals=(Arrival(-1.0, xy=(1.0, 1.0)),), shift_s=60), seed=1)
    assert info.value.bad_input


def test_more_arrivals_than_an_instance_holds_is_bad_input(tmp_path, capsys, monkeypatch):
    """A huge --arrivals file or Poisson rate is refused before the shift (it ran for ever)."""
    import beamroute.cli.arrivals as cli_arrivals
    import beamroute.operations.simulate as op_sim

    monkeypatch.setattr(cli_arrivals, "MAX_NODES", 10)
    monkeypatch.setattr(op_sim, "MAX_NODES", 10)
    inst = generate("A", 4, 2, seed=1, window_s=(0, 300), depot_window_s=(0, 300))
    f = tmp_path / "i.json"
    write_instance(f, inst)
    big = tmp_path / "big.csv"
    big.write_text("at_s,x_m,y_m\n" + "".join(f"{i},-14,-12\n" for i in range(7)))
    assert main(["simulate", str(f), "--out", str(tmp_path / "o"), "--arrivals", str(big), "--no-figures"]) == 2
    err = capsys.readouterr().err.strip()
    assert "more than 6 rows" in err and len(err.splitlines()) == 1
    with pytest.raises(ReplanError, match="arrival_rate_per_h") as info:
        simulate(inst, SimParams(arrival_rate_per_h=1e9, shift_s=60), seed=1)
    assert info.value.bad_input
    with pytest.raises(ReplanError, match="10 tasks") as info:
        simulate(inst, SimParams(arrivals=tuple(Arrival(float(i), xy=(-14.0, -12.0)) for i in range(7))), seed=1)
    assert info.value.bad_input
