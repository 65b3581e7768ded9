"""Mixed fleets on the travel models: on a lane graph a robot drives
at min(its speed, lane limit) from its start vertex, recomputed here independently
(Floyd–Warshall on the lanes); a travel matrix refuses a robot speed or start; and every engine
agrees with brute force on a one-way lane graph with a mixed fleet."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import floyd_warshall
from test_travel_models import ring_floor

from beamroute import Status, generate, solve, validate
from beamroute.formats.instance_json import instance_from_dict, instance_to_dict
from beamroute.instance import InstanceError, Robot
from beamroute.solvers import available_engines
from beamroute.travel import GraphTravel, MatrixTravel
from conftest import examples

ENGINES = [e for e in ("milp", "cpsat", "heuristic") if e in available_engines()]


def _graph_instance(verts, k, seed=0, speed=2.0):
    g = ring_floor()
    inst = generate("A", len(verts), k, seed=seed)
    return g, inst.replace(
        network=None,
        conflict_spec={},
        conflicts=np.zeros((0, 2), int),
        xy=g.xy[verts],
        depot_xy=g.xy[0],
        travel_model=GraphTravel(g, np.asarray(verts), 0),
        speed=speed,
        depot_window=[0.0, 400.0],
    )


def _shortest(g, speed):
    """All-pairs shortest lane times at min(speed, lane limit), computed from the lanes."""
    dense = np.full((g.n_vertices, g.n_vertices), np.inf)
    for (u, v), s in zip(g.lanes, g.speed_limit):
        dense[u, v] = min(dense[u, v], np.hypot(*(g.xy[v] - g.xy[u])) / min(speed, s))
    np.fill_diagonal(dense, 0)
    return floyd_warshall(dense)


def test_graph_robot_travel_is_its_own_speed_from_its_start_vertex():
    verts = [3, 5, 7, 10]
    g, inst = _graph_instance(verts, 2)
    inst = inst.replace(fleet=(Robot(speed=0.5, start_xy=tuple(g.xy[11])), Robot()))
    assert inst.robot_travel(1) is inst.travel
    T = inst.robot_travel(0)
    sp = _shortest(g, 0.5)
    allv = [0, *verts, 0]
    np.testing.assert_allclose(T[1:, 1:], sp[np.ix_(allv[1:], allv[1:])], rtol=1e-12)
    np.testing.assert_allclose(T[0, 1:], sp[11, allv[1:]], rtol=1e-12)  # row 0: from vertex 11
    np.testing.assert_allclose(inst.travel[1:, 1:], _shortest(g, 2.0)[np.ix_(allv[1:], allv[1:])], rtol=1e-12)
    assert T[0, 1] != inst.travel[0, 1]
    back = instance_from_dict(instance_to_dict(inst))
    np.testing.assert_array_equal(back.robot_travel(0), T)


def test_graph_start_off_every_vertex_is_refused():
    g, inst = _graph_instance([3, 5, 7], 1)
    with pytest.raises(InstanceError) as err:
        inst.replace(fleet=(Robot(start_xy=(1.0, 2.0)),))
    assert err.value.field == "fleet[0].start_xy_m"


def test_a_matrix_refuses_a_robot_speed_or_start_but_takes_tasks():
    inst = generate("A", 3, 2, seed=0).replace(
        travel_model=MatrixTravel(np.array([[0, 5, 6, 7], [5, 0, 2, 3], [6, 2, 0, 2], [7, 3, 2, 0]], float))
    )
    for robot, field in ((Robot(speed=9.0), "fleet[0].speed_mps"), (Robot(start_xy=(3.0, 3.0)), "fleet[0].start_xy_m")):
        with pytest.raises(InstanceError) as err:
            inst.replace(fleet=(robot, Robot()))
        assert err.value.field == field
    ok = inst.replace(fleet=(Robot(tasks=(1,)), Robot(speed=inst.speed)))
    assert ok.robot_travel(0) is ok.travel and ok.allowed is not None
    r = solve(ok, "cua", "brute")
    assert r.plan is not None and r.plan.routes[0] == (1,)


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
@settings(max_examples=examples(6), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), wait=st.booleans())
def test_engines_agree_with_brute_on_a_lane_graph_with_a_mixed_fleet(engine, seed, wait):
    rng = np.random.default_rng(seed)
    verts = rng.choice(np.arange(1, 12), size=5, replace=False)
    g, inst = _graph_instance(verts, 2, seed=seed)
    start = int(rng.integers(0, 12))
    tasks = sorted(rng.choice(np.arange(1, 6), size=3, replace=False).tolist())
    inst = inst.replace(allow_wait=wait, fleet=(Robot(speed=0.7, start_xy=tuple(g.xy[start])), Robot(tasks=tasks)))
    ref = solve(inst, "cua", "brute")
    params = {"iterations": 400} if engine == "heuristic" else None
    r = solve(inst, "cua", engine, seed=0, params=params)
    if ref.status is Status.INFEASIBLE:
        assert r.plan is None
        return
    assert r.plan is not None and validate(inst, r.plan, "cua") == []
    assert r.objective == pytest.approx(ref.objective, rel=1e-6)
    assert all(v in tasks for v in r.plan.routes[1])


def test_robot_path_drives_from_the_start_vertex_at_the_robots_speed():
    verts = [3, 5, 7, 10]
    g, inst = _graph_instance(verts, 2)
    inst = inst.replace(fleet=(Robot(speed=0.5, start_xy=tuple(g.xy[11])), Robot()))
    route = [2, 4]
    for k, speed in ((0, 0.5), (1, 2.0)):
        path = inst.robot_path(k, route)
        assert path[0] == (11 if k == 0 else 0) and path[-1] == 0
        first = path.index(verts[1])
        assert verts[3] in path[first:]  # node 2's vertex, then node 4's (driving past others is fine)
        legs = sum(
            np.hypot(*(g.xy[b] - g.xy[a])) / min(speed, g.speed_limit[g.lane_index(a, b)])
            for a, b in zip(path[:-1], path[1:])
        )
        T = inst.robot_travel(k)
        assert legs == pytest.approx(T[0, 2] + T[2, 4] + T[4, 5], rel=1e-9)
    assert inst.robot_speed(0) == 0.5 and inst.robot_speed(1) == 2.0
    with pytest.raises(ValueError):
        generate("A", 3, 1, seed=0).robot_path(0, [1])
