"""``simulate`` on travel-matrix instances ("on any instance or floor"): every leg takes
the matrix's seconds from the node the robot is at × its gamma factor, a re-plan takes a robot
mid-leg up at the node it drives to when it gets there, arrivals stand ``at_node``. The numbers
of the hand-worked shift come from the asymmetric matrix ``M`` (closure none) below."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute import Instance, generate
from beamroute.cli import main
from beamroute.formats import read_instance, write_instance
from beamroute.objective import Objective
from beamroute.operations import ReplanError
from beamroute.operations.simulate import Arrival, Outcome, SimParams, _Shift, simulate, soft_windows, summary
from beamroute.solvers import SolveOptions
from beamroute.travel import MatrixTravel
from conftest import examples

#: seconds, depot first; asymmetric; with closure "none" 2 → 4 is 40 s although 2 → 3 → 4 is 18 s
M = np.array(
    [[0, 10, 20, 15, 30], [12, 0, 8, 25, 18], [22, 9, 0, 11, 40], [14, 30, 13, 0, 7], [28, 20, 16, 6, 0]], dtype=float
)


def matrix_instance(matrix: np.ndarray = M, horizon: float = 1000.0, robots: int = 2) -> Instance:
    """K robots, service 5 s, windows [0, horizon], nodes 2 and 3 conflict; xy_m for display."""
    n = len(matrix) - 1
    xy = np.array([[10.0 * (i % 3), 10.0 * (i // 3 + 1)] for i in range(n)])
    return Instance(
        xy=xy,
        service=np.full(n, 5.0),
        windows=np.tile([0.0, horizon], (n, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, horizon]),
        robots=robots,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.array([[2, 3]]) if n >= 3 else np.zeros((0, 2)),
        allow_wait=False,
        travel_model=MatrixTravel(matrix, "none"),
    )


def check_shift(out: Outcome, params: SimParams, seed: int, instance: Instance) -> None:
    """Every task served at most once, served + rejected = every task; every realised leg ≥ 0 and
    = the matrix's seconds between the two stops' nodes × a factor the shift drew (a task: its
    own factor); every stop names its node."""
    nodes = [r["node"] for r in out.services]
    assert len(nodes) == len(set(nodes))
    assert set(nodes) | set(out.rejected) == set(range(1, out.instance.n + 1))
    assert not set(nodes) & set(out.rejected)
    f = _Shift(soft_windows(instance, params.late_weight), params, seed).f_travel
    T = out.instance.travel
    for tr in out.tracks:
        for a, b in zip(tr.stops, tr.stops[1:]):
            assert a.place is not None and b.place is not None
            drive = b.arrive - a.leave
            assert drive >= -1e-9 and b.begin >= b.arrive - 1e-9 and b.leave >= b.begin
            secs = float(T[a.place, out.instance.end if b.place == 0 else b.place])
            if b.kind == "task":
                assert b.place == b.node and drive == pytest.approx(secs * f[b.node], abs=1e-9)
            else:  # a resume / down point at the node driven to (or stood at), or the depot
                assert np.isclose(drive, secs * f, rtol=1e-12, atol=1e-9).any(), (a, b)


def test_nothing_varies_the_shift_is_the_matrix_plan_and_a_mid_leg_robot_resumes_at_its_node():
    """Arrival at 12 s at node 4's place (service 2 s). At 12 s robot 1 serves node 1 (10–15 s;
    0 → 1 is 10 s) and robot 2 drives 0 → 3 (15 s): they resume at node 1 and node 3 at 15 s.
    The travel optimum from there (brute): robot 1 home (1 → 0: 12 s, at 27 s); robot 2 serves
    3 (15–20), 4 (+7 s: 27–32), the arrival at 4's place (0 s: 32–34), 2 (4 → 2: 16 s, 50–55), home
    (2 → 0: 22 s, at 77 s) — travel 22 + 60 = 82 s against 90 s with 2 on robot 1."""
    inst = matrix_instance()
    p = SimParams(
        travel_cv=0, service_cv=0, solver="brute", shift_s=1000, arrivals=(Arrival(12.0, at_node=4, service=2.0),)
    )
    out = simulate(inst, p, seed=0)
    got = {r["node"]: (r["robot"], r["start_s"], r["end_s"]) for r in out.services}
    assert got == {1: (1, 10.0, 15.0), 3: (2, 15.0, 20.0), 4: (2, 27.0, 32.0), 5: (2, 32.0, 34.0), 2: (2, 50.0, 55.0)}
    r1, r2 = out.tracks
    assert [(s.kind, s.place, s.arrive) for s in r1.stops] == [
        ("start", 0, 0.0),
        ("task", 1, 10.0),
        ("resume", 1, 15.0),
        ("end", 0, 27.0),
    ]
    assert [(s.kind, s.place, s.arrive) for s in r2.stops[:3]] == [
        ("start", 0, 0.0),
        ("resume", 3, 15.0),
        ("task", 3, 15.0),
    ]
    assert r2.stops[-1].arrive == 77.0
    assert out.instance.travel[5].tolist() == out.instance.travel[4].tolist()  # the arrival takes 4's row
    assert summary(out)["replans"] == 1 and out.collisions == []
    check_shift(out, p, 0, inst)


@pytest.fixture(scope="module")
def shifts():
    """One seed under CA and CUA: Poisson arrivals, failures, varied legs and services."""
    inst = matrix_instance(horizon=900.0)
    base = dict(
        arrival_rate_per_h=90,
        failures_per_h=12,
        repair_s=40,
        shift_s=900,
        task_window_s=400,
        params={"iterations": 60},
        travel_cv=0.3,
        service_cv=0.2,
    )
    return inst, {
        s: (SimParams(**base, scheme=s), simulate(inst, SimParams(**base, scheme=s), seed=3)) for s in ("ca", "cua")
    }


@pytest.mark.slow
def test_a_varied_shift_follows_the_matrix_under_both_schemes(shifts):
    inst, runs = shifts
    for p, out in runs.values():
        check_shift(out, p, 3, inst)
        mid = [
            b
            for tr in out.tracks
            for a, b in zip(tr.stops, tr.stops[1:])
            if b.kind == "resume" and b.arrive - a.leave > 0 and b.place > 0
        ]
        assert mid and out.replans > 5  # robots taken up mid-leg, at the visit node they drove to
    ca, cua = runs["ca"][1], runs["cua"][1]
    # common random numbers: the same arrivals at the same nodes (the same grown matrix)
    assert ca.instance.n == cua.instance.n > inst.n
    assert np.array_equal(ca.instance.travel, cua.instance.travel)


def test_a_robot_down_stops_at_the_node_it_drives_to():
    """Robot failures at a high rate on the hand matrix: every ``down`` point is a node of the
    matrix reached by a matrix leg (check_shift), and a down robot serves nothing after it."""
    inst = matrix_instance()
    p = SimParams(failures_per_h=40, repair_s=1e6, shift_s=400, params={"iterations": 40}, travel_cv=0.2)
    mid_leg = 0
    for seed in range(6):
        out = simulate(inst, p, seed=seed)
        check_shift(out, p, seed, inst)
        for tr in out.tracks:
            if tr.stops[-1].kind == "down":
                before, down = tr.stops[-2:]
                assert down.place in range(inst.n + 1) and math.isinf(down.leave)
                assert all(s.begin <= down.arrive + 1e-9 for s in tr.tasks)
                mid_leg += down.arrive > before.leave and down.place > 0  # failed on its way to a visit node
    assert mid_leg >= 2


def test_soft_windows_and_rate_aware_on_a_matrix_with_cells():
    """A scenario-A instance whose travel is an asymmetric matrix (its xy_m in the cells): the
    realised rates and collisions come from the nodes' xy_m; soft windows plan late, not reject."""
    base = generate("A", 5, 2, seed=2, window_s=(0, 500), depot_window_s=(0, 500))
    T = np.asarray(base.travel)[: base.n + 1, : base.n + 1]
    skew = 1.0 + 0.3 * np.triu(np.ones_like(T), 1)  # i → j slower than j → i above the diagonal
    inst = base.replace(travel_model=MatrixTravel(T * skew, "none"))
    p = SimParams(
        arrival_rate_per_h=40,
        shift_s=500,
        task_window_s=20,
        options=SolveOptions(objective=Objective("rate_aware", rate_weight=0.01)),
        params={"iterations": 60},
        travel_cv=0.2,
    )
    out = simulate(inst, p, seed=1)
    check_shift(out, p, 1, inst)
    assert out.services and all("rate_mbps" in r for r in out.services) and out.overall_mbps is not None
    soft = SimParams(
        arrival_rate_per_h=40, shift_s=500, task_window_s=1, solver="brute", late_weight=1.0, travel_cv=0.2
    )
    late = simulate(inst, soft, seed=1)
    check_shift(late, soft, 1, inst)
    assert late.rejected == [] and any(r["late_s"] > 0 for r in late.services)


@st.composite
def matrix_case(draw):
    n = draw(st.integers(2, 5))
    rng = np.random.default_rng(draw(st.integers(0, 10_000)))
    mat = rng.integers(1, 40, size=(n + 1, n + 1)).astype(float)
    np.fill_diagonal(mat, 0.0)
    return matrix_instance(mat, horizon=600.0), draw(st.integers(0, 1000)), draw(st.sampled_from(["ca", "cua"]))


@pytest.mark.slow
@settings(max_examples=examples(8), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=matrix_case())
def test_random_matrix_shifts_follow_the_matrix(case):
    inst, seed, scheme = case
    p = SimParams(
        arrival_rate_per_h=60,
        failures_per_h=10,
        repair_s=60,
        shift_s=600,
        task_window_s=300,
        params={"iterations": 30},
        scheme=scheme,
        travel_cv=0.3,
    )
    check_shift(simulate(inst, p, seed=seed), p, seed, inst)


# ------------------------------------------------------------------ the API refuses what a matrix cannot take
@pytest.mark.parametrize(
    "arrival, needle",
    [
        (Arrival(5.0, xy=(1.0, 2.0)), "arrivals[0].xy"),
        (Arrival(5.0, vertex=3), "arrivals[0].vertex"),
        (Arrival(5.0, at_node=9), "arrivals[0].at_node"),
        (Arrival(5.0, at_node=-1), "arrivals[0].at_node"),
        (Arrival(5.0, at_node=2.5), "arrivals[0].at_node"),  # type: ignore[arg-type]
        (Arrival(5.0, at_node=True), "arrivals[0].at_node"),
    ],
)
def test_bad_arrivals_are_bad_input(arrival, needle):
    with pytest.raises(ReplanError) as exc:
        simulate(matrix_instance(), SimParams(arrivals=(arrival,), solver="brute"))
    assert exc.value.bad_input and needle in str(exc.value)


# ------------------------------------------------------------------ the CLI
ARGS = [
    "--seed",
    "2",
    "--compare",
    "ca,cua",
    "--seeds",
    "1",
    "--shift-s",
    "600",
    "--task-window-s",
    "300",
    "--failures-per-h",
    "10",
    "--repair-s",
    "50",
    "--iterations",
    "40",
    "--travel-cv",
    "0.3",
]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("matrix")
    write_instance(d / "inst.json", matrix_instance(horizon=600.0))
    (d / "arr.csv").write_text("at_s,at_node,x_m,y_m,service_s\n30,2,,,3\n45,0,,,4\n70, 4 ,,,\n")
    return d


@pytest.mark.slow
def test_cli_same_seed_same_files_with_at_node_arrivals(files, tmp_path):
    args = [
        "simulate",
        str(files / "inst.json"),
        *ARGS,
        "--arrivals",
        str(files / "arr.csv"),
        "--rate-per-h",
        "30",
        "--executor",
        "serial",
    ]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert {"services_ca.csv", "timeline_cua.csv", "gantt_ca.png", "summary.md"} <= set(names)
    for name in names:
        if name.endswith(".png"):
            continue
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    services = (tmp_path / "a" / "services_ca.csv").read_text().splitlines()
    assert len(services) == 1 + 4 + 3  # the given arrivals are nodes 5, 6, 7 (the Poisson rate is ignored)
    timeline = (tmp_path / "a" / "timeline_ca.csv").read_text().splitlines()
    assert timeline[0] == "robot,kind,node,x_m,y_m,at_node,arrive_s,start_s,leave_s"
    inst = read_instance(files / "inst.json")
    grown = np.asarray(inst.travel_model.matrix)[np.ix_([0, 1, 2, 3, 4, 2, 0, 4], [0, 1, 2, 3, 4, 2, 0, 4])]
    rows = [r.split(",") for r in timeline[1:]]
    for a, b in zip(rows, rows[1:]):  # every leg between two stops' nodes is at least 0 and 0 only in place
        if a[0] != b[0]:
            continue
        drive = float(b[6]) - float(a[8])
        assert drive >= -1e-6
        assert (drive > 1e-6) == (grown[int(a[5]), int(b[5])] > 0)


@pytest.mark.slow
def test_cli_pool_writes_what_serial_writes(files, tmp_path):
    args = ["simulate", str(files / "inst.json"), *ARGS, "--rate-per-h", "60", "--seeds", "2", "--no-figures"]
    assert main([*args, "--executor", "serial", "--out", str(tmp_path / "s")]) == 0
    assert main([*args, "--workers", "2", "--out", str(tmp_path / "p")]) == 0
    for f in sorted((tmp_path / "s").iterdir()):
        assert f.read_bytes() == (tmp_path / "p" / f.name).read_bytes(), f.name


@pytest.mark.parametrize(
    "text, needle",
    [
        ("at_s,x_m,y_m\n20,2,3\n", "row 2: at_node is needed"),
        ("at_s,vertex\n20,1\n", "row 2: at_node is needed"),
        ("at_s,at_node\n20,1\n30,\n", "row 3: at_node is needed"),
        ("at_s,at_node\n20,5\n", "row 2: at_node must be a node"),
        ("at_s,at_node\n20,-1\n", "row 2: at_node must be a node"),
        ("at_s,at_node\n20,1.5\n", "row 2: at_node must be a node"),
        ("at_s,at_node\n20,one\n", "row 2: at_node must be a node"),
        ("at_s,at_node\nsoon,1\n", "row 2: at_s 'soon' is not a number"),
    ],
)
def test_cli_hostile_arrivals_exit_2(files, tmp_path, text, needle, capsys):
    (tmp_path / "bad.csv").write_text(text)
    capsys.readouterr()
    rc = main(
        ["simulate", str(files / "inst.json"), "--arrivals", str(tmp_path / "bad.csv"), "--out", str(tmp_path / "o")]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "--arrivals" in err and needle in err and "at_node" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_cli_at_node_on_a_euclidean_instance(tmp_path):
    """``at_node`` works on any instance: the task stands at that node's xy_m."""
    f = tmp_path / "e.json"
    write_instance(f, generate("A", 4, 2, seed=1, window_s=(0, 400), depot_window_s=(0, 400)))
    (tmp_path / "arr.csv").write_text("at_s,at_node\n20,3\n")
    assert (
        main(
            [
                "simulate",
                str(f),
                "--arrivals",
                str(tmp_path / "arr.csv"),
                "--shift-s",
                "400",
                "--iterations",
                "30",
                "--no-figures",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 0
    )
    assert len((tmp_path / "o" / "services_ca.csv").read_text().splitlines()) == 1 + 5


@pytest.mark.slow
def test_cli_a_matrix_floor_from_generate(tmp_path):
    """``beamroute generate --floor times.csv`` (a matrix floor: no positions, xy_m 0) simulated."""
    rows = ["depot,a,b,c,d", "0,12,20,9,30", "14,0,6,25,18", "22,7,0,11,35", "10,28,13,0,8", "31,19,15,6,0"]
    (tmp_path / "times.csv").write_text("\n".join(rows) + "\n")
    inst = tmp_path / "floor.json"
    assert main(["generate", "--floor", str(tmp_path / "times.csv"), "-k", "2", "-o", str(inst)]) == 0
    assert read_instance(inst).travel_kind == "matrix"
    args = [
        "simulate",
        str(inst),
        "--rate-per-h",
        "40",
        "--failures-per-h",
        "6",
        "--repair-s",
        "60",
        "--shift-s",
        "900",
        "--task-window-s",
        "400",
        "--iterations",
        "30",
        "--compare",
        "ca,cua",
        "--seeds",
        "1",
        "--no-figures",
    ]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    for f in sorted((tmp_path / "a").iterdir()):
        assert f.read_bytes() == (tmp_path / "b" / f.name).read_bytes(), f.name
