"""Mixed fleets whose robots each serve one node: the heuristic reaches brute's optimum.

Two cases hypothesis found (n = 3): a robot that may serve only node 1 while another serves
it (the search settled on the state with the first robot idle, which the penalised cost does
not see), and two one-node routes whose robots differ only in where they start (no tail
exchange swaps whole routes of identical robots, so none was tried for different ones)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from beamroute import generate
from beamroute.fleet import Robot
from beamroute.shift_rules import PickupDelivery
from beamroute.solvers import solve
from beamroute.verify.plan_checks import validate


@pytest.mark.parametrize("seed", range(4))
def test_one_node_routes_of_different_robots_are_swapped(seed):
    base = generate("B", nodes=3, robots=3, seed=21293, allow_wait=True)
    inst = base.replace(
        xy=np.array([[70.25, -14.86], [3.83, 48.46], [2.05, 65.11]]),
        windows=np.array([[4.63, 27.13], [12.12, 49.42], [1.63, 41.14]]),
        fleet=(Robot(tasks=(1,)), Robot(), Robot(start_xy=(54.3, 26.6))),
        late_weight=np.array([0.5, 0.0, 0.0]),
    )
    ref = solve(inst, "cua", "brute")
    r = solve(inst, "cua", "heuristic", seed=seed, params={"iterations": 1000})
    # robot 3 starts nearer node 2 than node 3 by less than robot 2 does: robot 2 takes node 2
    assert ref.plan is not None and ref.plan.routes == ((1,), (2,), (3,))
    assert r.plan is not None and r.objective == pytest.approx(ref.objective, rel=1e-9)
    assert validate(inst, r.plan, "cua") == []


@pytest.mark.parametrize("seed", range(4))
def test_a_robot_that_may_serve_one_node_gets_it_back(seed):
    # robot 2 may serve nodes 2 and 3 only; the pair (1, 2) can only go to robot 1: the one
    # plan is robot 1 on the pair and robot 2 on node 3, though dropping is cheaper per node
    inst = generate("A", nodes=3, robots=2, seed=19451, allow_wait=True)
    inst = inst.replace(
        fleet=(Robot(speed=1.5), Robot(tasks=(2, 3))),
        pickup_delivery=(PickupDelivery(1, 2),),
        penalty=np.array([10.5, 10.5, 24.0]),
    )
    ref = solve(inst, "cua", "brute")
    r = solve(inst, "cua", "heuristic", seed=seed, params={"iterations": 300})
    assert ref.plan is not None and r.plan is not None
    assert r.plan.routes[1] == (3,) and set(r.plan.routes[0]) == {1, 2}
    assert r.objective == pytest.approx(ref.objective, rel=1e-9) and math.isfinite(r.objective)
    assert validate(inst, r.plan, "cua") == []
