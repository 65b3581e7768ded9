"""The rate-aware objective: the channel's pair weights, the objective's value and
parts, the engines against brute force, the λ → ∞ limit, and the solution-file extension."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute.channel import (
    ChannelParams,
    RadioMap,
    RadioMapError,
    interference_weights,
    main_lobe_gain,
    mean_path_loss,
    path_loss,
)
from beamroute.evaluate import evaluate
from beamroute.formats.radio_map import read_radio_map
from beamroute.formats.solution_json import objective_from_dict, read_solution, write_solution
from beamroute.instance import InstanceError, generate
from beamroute.objective import Objective, ObjectiveError, interference_cost, rate_pairs
from beamroute.plan import Plan, collisions
from beamroute.solvers import SolveError, solve
from beamroute.timing import overlap
from conftest import examples


def _small(seed: int):
    """n = 6, three robots, 30 s service: overlaps are common, MP-CA is feasible."""
    return generate("A", 6, 3, seed=seed, service_s=30.0)


# ------------------------------------------------------------------ weights
def test_weight_of_one_pair_by_hand():
    """ΔR_i(j) + ΔR_j(i), each averaged over the LoS states of the serving and the interfering link."""
    ins = generate("A", 8, 3, seed=4)
    net, xy = ins.network, ins.xy
    w = interference_weights(net, xy, fading="mean")  # the mean channel: the weights before 0.8.0
    bs, beam = net.serve(xy)
    k = next(q for q, (a, c) in enumerate(w.pairs) if bs[a - 1] != bs[c - 1])
    i, j = (int(v) - 1 for v in w.pairs[k])
    gm, gs, kappa = main_lobe_gain(12, 0.1), 0.1, (299_792_458.0 / (4 * math.pi * 28e9)) ** 2
    noise = 10 ** (-174 / 10) * 1e-3 * 100e6

    def states(node, b):  # [(probability, path gain)] of the link BS b → node
        d = float(np.linalg.norm(xy[node] - net.bs_xy[b]))
        p = math.exp(-d / 141.4)
        return [(p, kappa * d**-2), (1 - p, kappa * d**-4)]

    def drop(a, c):  # Mbit/s lost at node a while node c is served by its BS
        seen = int(net.beams_seen_from_all(xy[a][None])[0, bs[c]])
        g = gm if seen == beam[c] else gs
        total = 0.0
        for ps, ls in states(a, bs[a]):
            s = 0.1 * gm * ls
            for pq, lq in states(a, bs[c]):
                total += ps * pq * 100.0 * (math.log2(1 + s / noise) - math.log2(1 + s / (noise + 0.1 * g * lq)))
        return total

    assert w.weights_mbps[k] == pytest.approx(drop(i, j) + drop(j, i), rel=1e-9)


def test_quadrature_weights_average_the_fading_like_monte_carlo():
    """The default weights average the rates over the Gamma fading powers of both links: the same
    numbers as a large Monte-Carlo average of the drop, and below the mean channel's (Jensen)."""
    from beamroute.channel import gamma_quadrature

    for m in (2.0, 3.0):
        x, wq = gamma_quadrature(m)
        assert wq.sum() == pytest.approx(1.0, rel=1e-12)
        assert np.dot(wq, x) == pytest.approx(1.0, rel=1e-12) and np.dot(wq, x * x) == pytest.approx(1 + 1 / m)
    ins = generate("A", 8, 3, seed=4)
    net, xy = ins.network, ins.xy
    quad = interference_weights(net, xy)
    mean = interference_weights(net, xy, fading="mean")
    assert np.array_equal(quad.pairs, mean.pairs) or len(quad.pairs) <= len(mean.pairs)
    bs, beam = net.serve(xy)
    k = next(q for q, (a, c) in enumerate(quad.pairs) if bs[a - 1] != bs[c - 1])
    i, j = (int(v) - 1 for v in quad.pairs[k])
    gm, kappa = main_lobe_gain(12, 0.1), (299_792_458.0 / (4 * math.pi * 28e9)) ** 2
    noise = 10 ** (-174 / 10) * 1e-3 * 100e6
    rng = np.random.default_rng(0)
    N = 400_000

    def drop(a, c):
        seen = int(net.beams_seen_from_all(xy[a][None])[0, bs[c]])
        g = gm if seen == beam[c] else 0.1
        total = 0.0
        for los_s, m_s in ((True, 3.0), (False, 2.0)):
            d = float(np.linalg.norm(xy[a] - net.bs_xy[bs[a]]))
            p = math.exp(-d / 141.4) if los_s else 1 - math.exp(-d / 141.4)
            s = 0.1 * gm * kappa * d ** (-2 if los_s else -4) * rng.gamma(m_s, 1 / m_s, N)
            for los_q, m_q in ((True, 3.0), (False, 2.0)):
                dq = float(np.linalg.norm(xy[a] - net.bs_xy[bs[c]]))
                q = math.exp(-dq / 141.4) if los_q else 1 - math.exp(-dq / 141.4)
                i_pow = 0.1 * g * kappa * dq ** (-2 if los_q else -4) * rng.gamma(m_q, 1 / m_q, N)
                total += p * q * 100.0 * float(np.mean(np.log2(1 + s / noise) - np.log2(1 + s / (noise + i_pow))))
        return total

    assert quad.weights_mbps[k] == pytest.approx(drop(i, j) + drop(j, i), rel=5e-3)
    both = np.isin(mean.pairs, quad.pairs).all(axis=1)
    assert quad.weights_mbps.sum() < mean.weights_mbps[both].sum()


def test_same_cell_pairs_cost_the_power_split():
    ins = generate("A", 8, 3, seed=4)
    net, xy = ins.network, ins.xy
    bs, _ = net.serve(xy)
    w = interference_weights(net, xy, fading="mean")  # by hand on the mean channel
    k = next(q for q, (a, c) in enumerate(w.pairs) if bs[a - 1] == bs[c - 1])
    kappa = (299_792_458.0 / (4 * math.pi * 28e9)) ** 2
    noise = 10 ** (-174 / 10) * 1e-3 * 100e6

    def split(a):
        d = float(np.linalg.norm(xy[a] - net.bs_xy[bs[a]]))
        p = math.exp(-d / 141.4)
        return sum(
            q * 100.0 * (math.log2(1 + s / noise) - math.log2(1 + s / 2 / noise))
            for q, s in (
                (p, 0.1 * main_lobe_gain(12) * kappa * d**-2),
                (1 - p, 0.1 * main_lobe_gain(12) * kappa * d**-4),
            )
        )

    a, c = (int(v) - 1 for v in w.pairs[k])
    assert w.weights_mbps[k] == pytest.approx(split(a) + split(c), rel=1e-9)


def test_weights_cover_every_pair_and_paired_only_is_the_beam_pairs():
    ins = generate("A", 18, 3, seed=1)
    w = interference_weights(ins.network, ins.xy)
    assert len(w.pairs) == len(list(itertools.combinations(range(18), 2))) and np.all(w.weights_mbps > 0)
    paired = interference_weights(ins.network, ins.xy, ChannelParams(interference="paired_only"))
    assert np.array_equal(paired.pairs, ins.conflicts)  # the beam_pairs conflict graph
    assert rate_pairs(ins) is rate_pairs(ins)  # cached on the instance


def test_a_certain_gain_per_link_gives_the_plain_rate_drop():
    """mean_gain (e.g. a radio map): one state per link, ΔR from that gain alone."""
    ins = generate("B", 10, 3, seed=2, conflicts="none")
    net, xy = ins.network, ins.xy
    dist = np.linalg.norm(net.bs_xy[:, None, :] - xy[None, :, :], axis=-1)
    g = mean_path_loss(dist, ChannelParams())
    w = interference_weights(net, xy, ChannelParams(interference="paired_only"), mean_gain=g)
    ins2 = generate("B", 10, 3, seed=2)
    bs, _ = net.serve(xy)
    gm, noise = main_lobe_gain(12), 10 ** (-174 / 10) * 1e-3 * 100e6
    for (a, c), got in zip(ins2.conflicts - 1, w.weights_mbps):

        def drop(u, v):
            s = 0.1 * gm * g[bs[u], u]
            return 100.0 * (math.log2(1 + s / noise) - math.log2(1 + s / (noise + 0.1 * gm * g[bs[v], u])))

        assert got == pytest.approx(drop(a, c) + drop(c, a), rel=1e-9)


# ------------------------------------------------------------------ objective
def test_objective_checks_its_fields():
    with pytest.raises(ObjectiveError, match="rate_weight"):
        Objective("rate_aware", rate_weight=-1.0)
    with pytest.raises(ObjectiveError, match="rate_weight"):
        Objective("rate_aware", rate_weight=math.inf)
    with pytest.raises(ObjectiveError, match="rate_weight"):  # λ·Mbit overflowed: brute "infeasible", cpsat exit 3
        Objective("rate_aware", rate_weight=1e308)
    assert Objective("rate_aware", rate_weight=1e6).rate_weight == 1e6
    assert math.copysign(1.0, Objective("rate_aware", rate_weight=-0.0).rate_weight) == 1.0  # printed "+ -0.0000 s"
    with pytest.raises(ObjectiveError, match="rate_aware"):
        Objective("travel_time", rate_weight=1.0)
    with pytest.raises(ObjectiveError, match="interference"):
        Objective("rate_aware", rate_weight=1.0, interference="some")
    assert Objective("rate_aware", rate_weight=2).coefficients == (1.0, 0.0)


def test_value_is_travel_plus_lambda_times_weighted_overlap():
    ins = _small(0)
    plan = solve(ins, "cua", "brute").plan
    rp = rate_pairs(ins)
    t = plan.service_start(ins.n)
    w = ins.all_service
    mbit = sum(float(c) * max(0.0, overlap(t[i], w[i], t[j], w[j])) for (i, j), c in zip(rp.pairs, rp.weights_mbps))
    assert mbit > 0  # the travel-optimal plan overlaps
    assert interference_cost(ins, plan) == pytest.approx(mbit, rel=1e-12)
    ob = Objective("rate_aware", rate_weight=0.002)
    assert ob.value(ins, plan) == pytest.approx(plan.travel_time(ins) + 0.002 * mbit, rel=1e-12)
    assert Objective("rate_aware", rate_weight=0.0).value(ins, plan) == plan.travel_time(ins)
    parts = ob.parts(ins, plan)
    assert parts["interference_cost_s"] == pytest.approx(0.002 * parts["interference_mbit"])
    assert evaluate(ins, plan, objective=ob).objective_parts == parts
    assert evaluate(ins, plan).objective_parts == {}


@settings(max_examples=examples(15), deadline=None)
@given(seed=st.integers(0, 10_000), lam=st.floats(0.0, 1.0))
def test_value_is_monotone_in_lambda_and_never_below_travel(seed, lam):
    ins = generate("A", 7, 3, seed=seed, service_s=20.0)
    rng = np.random.default_rng(seed)
    perm = (rng.permutation(7) + 1).tolist()
    plan = Plan.from_routes(ins, [perm[:2], perm[2:4], perm[4:]])
    lo = Objective("rate_aware", rate_weight=lam).value(ins, plan)
    hi = Objective("rate_aware", rate_weight=lam + 0.5).value(ins, plan)
    assert plan.travel_time(ins) <= lo <= hi


# ------------------------------------------------------------------ engines
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("lam", [1e-4, 1e-3])
def test_heuristic_and_cpsat_meet_brute(seed, lam):
    ins = _small(seed)
    ob = Objective("rate_aware", rate_weight=lam)
    ref = solve(ins, "cua", "brute", objective=ob)
    heur = solve(ins, "cua", "heuristic", objective=ob, params={"iterations": 300})
    exact = solve(ins, "cua", "cpsat", objective=ob, time_limit=30)
    assert ref.status.value == "optimal"
    assert heur.objective == pytest.approx(ref.objective, rel=1e-9)
    assert exact.objective == pytest.approx(ref.objective, rel=1e-9)
    assert exact.bound <= ref.objective + 1e-9


def test_rate_aware_under_ca_keeps_the_hard_pairs_apart():
    ins = _small(1)
    ob = Objective("rate_aware", rate_weight=1e-4)
    ref = solve(ins, "ca", "brute", objective=ob)
    exact = solve(ins, "ca", "cpsat", objective=ob, time_limit=30)
    assert collisions(ins, exact.plan) == []
    assert exact.objective == pytest.approx(ref.objective, rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_large_lambda_on_the_beam_pairs_is_hard_mp_ca(seed):
    """λ → ∞ with the paper's pairs (paired_only weights = beam pairs): no overlap on a beam
    pair, and the travel of the MP-CA optimum."""
    ins = _small(seed)
    ca = solve(ins, "ca", "brute")
    ob = Objective("rate_aware", rate_weight=10.0, interference="paired_only")
    for engine in ("brute", "cpsat"):
        r = solve(ins, "cua", engine, objective=ob, time_limit=30)
        assert collisions(ins, r.plan) == []
        assert r.plan.travel_time(ins) == pytest.approx(ca.objective, rel=1e-9)


def test_engines_that_cannot_refuse():
    ins = _small(0)
    ob = Objective("rate_aware", rate_weight=1e-3)
    with pytest.raises(SolveError, match="milp"):
        solve(ins, "cua", "milp", objective=ob)
    with pytest.raises(SolveError, match="waiting"):
        solve(ins.replace(allow_wait=True), "cua", "brute", objective=ob)
    plain = ins.replace(network=None, conflict_spec={}, conflicts=np.zeros((0, 2)))
    with pytest.raises(SolveError, match="network"):
        solve(plain, "cua", "heuristic", objective=ob)


# ------------------------------------------------------------------ solution file
def test_solution_file_carries_lambda_and_the_parts(tmp_path):
    ins = _small(2)
    ob = Objective("rate_aware", rate_weight=1e-4)
    r = solve(ins, "cua", "brute", objective=ob)
    path = write_solution(tmp_path / "s.json", ins, r, evaluate(ins, r.plan, objective=ob))
    data = json.loads(path.read_text())
    assert data["objective_spec"] == {
        "kind": "rate_aware",
        "rate_weight_s_per_mbit": 1e-4,
        "interference": "all",
        "weights_fading": "quadrature",
    }
    parts = data["objective_parts"]
    assert parts["travel_time_s"] + parts["interference_cost_s"] == pytest.approx(data["objective_s"], rel=1e-9)
    sol = read_solution(path)
    assert sol.objective_spec == ob
    plain = json.loads(write_solution(tmp_path / "t.json", ins, solve(ins, "cua", "brute")).read_text())
    assert "objective_spec" not in plain and "objective_parts" not in plain  # old files unchanged


def test_bad_objective_spec_names_the_field():
    with pytest.raises(InstanceError, match="objective_spec"):
        objective_from_dict({"kind": "rate_aware", "rate_weight_s_per_mbit": -2})
    with pytest.raises(InstanceError, match="objective_spec"):
        objective_from_dict({"kind": "rate_aware", "lambda": 2})
    with pytest.raises(InstanceError, match="objective_spec"):
        objective_from_dict([1, 2])


# ------------------------------------------------------------------ radio maps
def _analytic_map(ins, params, step=2.0):
    """A grid whose gains are the analytic path loss with every link LoS (p_L = 1)."""
    xs = np.arange(-60.0, 130.0 + step, step)
    ys = np.arange(-80.0, 130.0 + step, step)
    gx, gy = np.meshgrid(xs, ys)
    centers = np.stack([gx, gy], axis=-1)
    d = np.linalg.norm(centers[None] - ins.network.bs_xy[:, None, None, :], axis=-1)
    return RadioMap(centers, path_loss(d, True, params))


def test_a_radio_map_equal_to_the_analytic_model_gives_the_same_rates(tmp_path, capsys):
    params = ChannelParams(los_scale_m=1e15, draws=16)  # p_L = 1: the analytic gain is κD^-2 on every link
    ins = generate("A", 8, 3, seed=3, service_s=20.0)
    step = 2.0
    ins = ins.replace(xy=np.round(ins.xy / step) * step)  # nodes on grid points: interpolation is exact
    rmap = _analytic_map(ins, params, step)
    np.savez(tmp_path / "map.npz", cell_centers=rmap.cell_centers, path_gain=rmap.path_gain)
    loaded = read_radio_map(tmp_path / "map.npz")
    plan = solve(ins, "cua", "heuristic", params={"iterations": 50}).plan
    a = evaluate(ins, plan, channel=params, seed=5)
    b = evaluate(ins, plan, channel=params, seed=5, radio_map=loaded)
    assert np.allclose(a.rate_bps, b.rate_bps, rtol=1e-9)
    # and the rate_aware weights, with the analytic mean gain (p_L = 1) as the map
    gain = loaded.gain(ins.xy, ins.network)
    dist = np.linalg.norm(ins.network.bs_xy[:, None, :] - ins.xy[None], axis=-1)
    assert np.allclose(gain, (299_792_458.0 / (4 * math.pi * 28e9)) ** 2 / dist**2, rtol=1e-9)
    ob = Objective("rate_aware", rate_weight=1e-3, radio_map=loaded)
    assert ob.value(ins, plan) >= plan.travel_time(ins)
    # the map as one more channel model: the same numbers as radio_map=, bit for bit
    from beamroute.channel import RadioMapChannel
    from beamroute.channel_models import ChannelModel

    model = RadioMapChannel(loaded)
    assert isinstance(model, ChannelModel)
    c = evaluate(ins, plan, channel=params.with_(model=model), seed=5)
    assert np.array_equal(b.rate_bps, c.rate_bps) and np.array_equal(b.sinr_db, c.sinr_db)
    with pytest.raises(ValueError, match="position"):
        model.path_loss_db(10.0, True)
    f = tmp_path / "p.json"
    from beamroute.formats import write_solution

    write_solution(f, ins, solve(ins, "cua", "heuristic", params={"iterations": 50}))
    from beamroute.cli import main

    capsys.readouterr()
    assert main(["evaluate", str(f), "--json", "--realisations", "0", "--radio-map", str(tmp_path / "map.npz")]) == 0
    by_option = json.loads(capsys.readouterr().out)["rate"]
    assert (
        main(
            ["evaluate", str(f), "--json", "--realisations", "0", "--channel", f"radio-map:path={tmp_path / 'map.npz'}"]
        )
        == 0
    )
    by_model = json.loads(capsys.readouterr().out)["rate"]
    assert by_model.pop("channel") == "radio-map" and by_model == by_option
    assert main(["evaluate", str(f), "--channel", "radio-map:file=x"]) == 2


def test_radio_map_errors_name_the_field(tmp_path):
    with pytest.raises(RadioMapError, match="cell_centers"):
        RadioMap(np.zeros((3, 3)), np.ones((1, 3, 3)))
    with pytest.raises(RadioMapError, match="path_gain"):
        RadioMap(np.zeros((3, 3, 2)), np.ones((1, 2, 3)))
    np.savez(tmp_path / "bad.npz", gains=np.ones(3))
    with pytest.raises(RadioMapError, match="missing"):
        read_radio_map(tmp_path / "bad.npz")
    ins = generate("A", 4, 2, seed=0)
    small = _analytic_map(ins, ChannelParams())
    small = RadioMap(small.cell_centers[:5, :5], small.path_gain[:, :5, :5])
    with pytest.raises(RadioMapError, match="outside"):
        small.gain(ins.xy)


def test_sinr_conflicts_from_a_radio_map_of_the_mean_path_loss():
    from beamroute.conflicts import conflict_pairs

    ins = generate("A", 12, 3, seed=6)
    step = 2.0
    ins = ins.replace(xy=np.round(ins.xy / step) * step)
    xs, ys = np.arange(-60.0, 132.0, step), np.arange(-80.0, 132.0, step)
    gx, gy = np.meshgrid(xs, ys)
    centers = np.stack([gx, gy], axis=-1)
    d = np.linalg.norm(centers[None] - ins.network.bs_xy[:, None, None, :], axis=-1)
    rmap = RadioMap(centers, mean_path_loss(d, ChannelParams()))
    for thr in (3.0, 10.0, 20.0):
        a = conflict_pairs(ins.network, ins.xy, "sinr", threshold_db=thr)
        b = conflict_pairs(ins.network, ins.xy, "sinr", threshold_db=thr, radio_map=rmap)
        assert np.array_equal(a, b)


def test_rate_aware_with_waiting_heuristic_and_cpsat_agree():
    """With waiting (windows that open late) the times are the engines' own; CP-SAT's model
    times are exact, the heuristic's earliest ones are a valid upper bound."""
    ins = _small(1)
    win = np.tile([0.0, 300.0], (ins.n, 1))
    win[0] = [40.0, 300.0]
    ins = ins.replace(allow_wait=True, windows=win)
    ob = Objective("rate_aware", rate_weight=1e-4)
    heur = solve(ins, "cua", "heuristic", objective=ob, params={"iterations": 300})
    exact = solve(ins, "cua", "cpsat", objective=ob, time_limit=30)
    for r in (heur, exact):
        assert r.plan is not None and r.objective == pytest.approx(ob.value(ins, r.plan), rel=1e-9)
    assert exact.objective <= heur.objective + 1e-6


def test_cli_solve_and_evaluate_with_a_radio_map(tmp_path, capsys):
    from beamroute.cli import main
    from beamroute.formats import write_instance

    ins = _small(0)
    rmap = _analytic_map(ins, ChannelParams())
    np.savez(tmp_path / "m.npz", cell_centers=rmap.cell_centers, path_gain=rmap.path_gain)
    write_instance(tmp_path / "i.json", ins)
    assert (
        main(
            [
                "solve",
                str(tmp_path / "i.json"),
                "--scheme",
                "cua",
                "--solver",
                "brute",
                "--objective",
                "rate_aware",
                "--rate-weight",
                "0.001",
                "--radio-map",
                str(tmp_path / "m.npz"),
                "--json",
                str(tmp_path / "s.json"),
            ]
        )
        == 0
    )
    assert main(["evaluate", str(tmp_path / "s.json"), "--radio-map", str(tmp_path / "m.npz")]) == 0
    assert "Mbit lost to interference" in capsys.readouterr().out
    np.savez(tmp_path / "bad.npz", x=np.ones(2))
    assert main(["evaluate", str(tmp_path / "s.json"), "--radio-map", str(tmp_path / "bad.npz")]) == 2
    assert "missing" in capsys.readouterr().err


def test_rate_aware_refuses_more_nodes_than_it_can_weigh():
    from beamroute.network import hex_grid
    from beamroute.objective import RATE_AWARE_MAX_NODES

    ins = generate("B", RATE_AWARE_MAX_NODES + 1, 3, seed=0, network=hex_grid(1), conflicts="none")
    with pytest.raises(SolveError, match="at most"):
        solve(ins, "cua", "heuristic", objective=Objective("rate_aware", rate_weight=1e-3))


@pytest.mark.parametrize("solver", ["brute", "cpsat", "heuristic", "auto"])
def test_cli_a_lambda_that_overflows_is_bad_input_on_every_engine(tmp_path, capsys, solver):
    """λ = 1e308 made λ·Mbit infinite: brute said "infeasible", cpsat crashed (exit 3), the
    heuristic found "no plan" on an instance with plans; now exit 2 naming --rate-weight."""
    from beamroute.cli import main
    from beamroute.formats import write_instance

    write_instance(tmp_path / "i.json", _small(0))
    assert (
        main(
            [
                "solve",
                str(tmp_path / "i.json"),
                "--scheme",
                "cua",
                "--solver",
                solver,
                "--objective",
                "rate_aware",
                "--rate-weight",
                "1e308",
                "--time-limit",
                "2",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert "--rate-weight" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


# ------------------------------------------------------------------ multi-way overlaps
def test_joint_loss_factor_is_one_for_one_interferer_and_about_0_8_for_two():
    from beamroute.channel import joint_loss_factor

    ins = generate("A", 12, 3, seed=1)
    net, xy = ins.network, ins.xy
    bs, _ = net.serve(xy)
    seen = []
    for i in range(ins.n):
        others = [j for j in range(ins.n) if bs[j] != bs[i]]
        a = next(j for j in others if bs[j] == min(bs[others]))
        c = next(j for j in others if bs[j] == max(bs[others]))
        assert joint_loss_factor(net, xy, i, [a]) == 1.0
        f = joint_loss_factor(net, xy, i, [a, c])
        assert 0 < f <= 1
        seen.append(f)
    assert 0.7 < float(np.median(seen)) < 0.9  # the audit's 0.82


def test_once_equals_pairs_without_multiway_overlaps_and_is_lower_with_them():
    from beamroute.objective import interference_cost

    ins = generate("A", 9, 3, seed=2, service_s=30.0)
    r = solve(ins, "cua", "cpsat", time_limit=5, threads=1)
    obj = Objective("rate_aware", rate_weight=1e-3)
    pairs, once = (interference_cost(ins, r.plan, obj, overlaps=o) for o in ("pairs", "once"))
    assert 0 < once < pairs
    # the same nodes, two robots: at most two served at once, so nothing to charge once
    ins2 = generate("A", 6, 2, seed=2, service_s=30.0)
    r2 = solve(ins2, "cua", "cpsat", time_limit=5, threads=1)
    assert interference_cost(ins2, r2.plan, obj, overlaps="once") == pytest.approx(
        interference_cost(ins2, r2.plan, obj), rel=1e-12
    )
    with pytest.raises(ValueError, match="overlaps"):
        interference_cost(ins, r.plan, obj, overlaps="twice")
