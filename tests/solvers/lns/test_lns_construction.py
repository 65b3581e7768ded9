"""The LNS construction: collision-free parallel sweeps, chain variants from other groups."""

from __future__ import annotations

import numpy as np
import pytest

from beamroute.instance import generate
from beamroute.network import hex_grid
from beamroute.objective import Objective
from beamroute.solvers.lns.construction import clash, construct, construct_chain, construct_parallel, pick_singles
from beamroute.solvers.lns.params import LNSParams
from beamroute.solvers.lns.state import SearchState


def _state(inst):
    return SearchState(inst, "ca", Objective(), LNSParams(), np.random.default_rng(0))


def test_parallel_sweep_construction_is_collision_free():
    inst = generate(
        "B", 400, 12, seed=2, network=hex_grid(2), conflicts="sinr", window_s=(0, 1800), depot_window_s=(0, 1800)
    )
    for P in (2, 3, 4):
        S = _state(inst)
        assert construct_parallel(S, P)
        ov = S.components()[3]
        assert ov == 0.0 and bool((S.rlen >= 1).all())
        assert sorted(v for k in range(12) for v in S.route(k)) == list(range(1, 401))
        assert int((S.rlen >= 2).sum()) == P


def test_chain_variants_start_from_other_groups_and_the_cheapest_is_kept():
    # sinr near the depot: nodes of different cells collide, so rank r forces the singletons
    # into another group; construct() keeps the cheapest collision-free-in-windows variant
    inst = generate(
        "B", 200, 10, seed=2, network=hex_grid(1), conflicts="sinr", window_s=(0, 3600), depot_window_s=(0, 3600)
    )
    S = _state(inst)
    firsts, costs = [], []
    for rank in range(S.params.construction.chain_variants):
        singles = pick_singles(S, 9, sets=True, rank=rank)
        assert singles is not None and len(singles) == 9
        firsts.append(singles[0])
        S.reset()
        assert construct_chain(S, rank)
        costs.append(S.penalised(S.components()))
    for a in range(len(firsts)):  # the forced first singletons collide pairwise
        for b in range(a):
            assert clash(S, firsts[a][0], firsts[a][1], [firsts[b]])
    S.reset()
    construct(S)
    assert S.penalised(S.components()) == pytest.approx(min(costs))
