import math

import numpy as np
import pytest

from beamroute import NetworkError, from_positions, hex_grid, main_lobe_gain, three_cell
from beamroute.network import SQRT3


def test_paper_layout_facts(paper_net):
    net = paper_net
    assert net.n_bs == 3 and net.beams == 12
    # BSs at distance l from J at 90°, 210°, 330°
    np.testing.assert_allclose(np.hypot(*net.bs_xy.T), 50.0)
    ang = np.rad2deg(np.arctan2(net.bs_xy[:, 1], net.bs_xy[:, 0])) % 360
    np.testing.assert_allclose(ang, [90, 210, 330])
    assert len(net.adjacent) == 3
    assert len(net.interfering_pairs) == 6
    # the paper's example {m_{2,4}, m_{1,9}}: BS at 90° beam 9 with BS at 330° beam 4
    assert ((0, 9), (2, 4)) in net.interfering_pairs
    # every shared edge runs from J outwards, length l
    for _, _, p, q in net.adjacent:
        assert math.isclose(np.hypot(*(p - q)), 50.0)
        assert min(np.hypot(*p), np.hypot(*q)) < 1e-9


def test_gains_paper_table():
    assert main_lobe_gain(12, 0.1) == pytest.approx(10.9)
    # energy conservation: Gm·θ + Gs·(2π − θ) = 2π
    for m in (4, 8, 12, 36):
        th = 2 * math.pi / m
        assert main_lobe_gain(m, 0.1) * th + 0.1 * (2 * math.pi - th) == pytest.approx(2 * math.pi)


def test_collision_area_is_hexagon_around_junction(paper_net):
    rng = np.random.default_rng(3)
    pts = rng.uniform(-60, 60, size=(20000, 2))
    ang = np.deg2rad(60 * np.arange(6))
    normals = np.stack([np.cos(ang), np.sin(ang)], 1)
    margin = pts @ normals.T - 50 * SQRT3 / 2
    inside = np.all(margin <= 0, axis=1)
    clear = np.abs(margin).min(axis=1) > 1e-6
    np.testing.assert_array_equal(paper_net.in_collision_area(pts[clear]), inside[clear])
    # area: six triangles of side l = hexagon of side l
    tri = paper_net.collision_triangles
    u, v = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()
    assert area == pytest.approx(3 * SQRT3 / 2 * 50**2)


def test_each_collision_triangle_spans_two_beams(paper_net):
    # M/6 beams per 60° triangle: the triangle's interior points see exactly 2 beams of its BS
    rng = np.random.default_rng(0)
    for tri in paper_net.collision_triangles:
        bs = int(np.argmin(np.hypot(*(paper_net.bs_xy - tri[0]).T)))
        u = rng.random((500, 2))
        u[u.sum(1) > 1] = 1 - u[u.sum(1) > 1]
        pts = tri[0] + u[:, :1] * (tri[1] - tri[0]) + u[:, 1:] * (tri[2] - tri[0])
        served_bs, beam = paper_net.serve(pts)
        assert set(served_bs) == {bs}
        assert len(set(beam)) == 2


def test_serving_beam_of_points(paper_net):
    # a point straight below BS0 (towards J) at azimuth 270°+ε is in beam 9; 270°−ε in beam 8
    p = paper_net.bs_xy[0] + 10 * np.array(
        [
            [math.cos(math.radians(271)), math.sin(math.radians(271))],
            [math.cos(math.radians(269)), math.sin(math.radians(269))],
        ]
    )
    bs, beam = paper_net.serve(p)
    assert bs.tolist() == [0, 0] and beam.tolist() == [9, 8]


def test_beams_other_than_12():
    # M = 24: four beams per triangle, mirrored pairwise → 4 pairs per edge
    assert len(three_cell(beams=24).interfering_pairs) == 12
    # M = 8 (45° beams) is not aligned with the 60° triangles: partial overlaps pair up too
    pairs8 = three_cell(beams=8).interfering_pairs
    assert len(pairs8) >= 6
    for (b1, _), (b2, _) in pairs8:
        assert b1 != b2


@pytest.mark.parametrize("rings, cells, edges", [(0, 1, 0), (1, 7, 12), (2, 19, 42), (3, 37, 90)])
def test_hex_grid_counts(rings, cells, edges):
    g = hex_grid(rings)
    assert g.n_bs == cells == 1 + 3 * rings * (rings + 1)
    assert len(g.adjacent) == edges
    assert len(g.interfering_pairs) == 2 * edges
    assert len(g.collision_triangles) == 2 * edges


def test_hex_grid_cells_tile(paper_net):
    g = hex_grid(2)
    rng = np.random.default_rng(1)
    pts = g.sample_cells(rng, 3000)
    assert g.in_cells(pts).all()
    assert g.in_collision_area(g.sample_collision_area(rng, 500)).all()
    # the depot is a junction of three cells
    d = np.hypot(*(g.bs_xy - g.junction).T)
    assert np.sum(np.isclose(d, 50.0)) == 3


def test_scenario_sampling_stays_in_area(paper_net):
    rng = np.random.default_rng(5)
    a = paper_net.sample_collision_area(rng, 2000)
    assert paper_net.in_collision_area(a).all()
    b = paper_net.sample_cells(rng, 4000)
    assert paper_net.in_cells(b).all()
    # the collision area is 1/3 of... half of the three cells (6 of 18 triangles = 1/3)
    assert paper_net.in_collision_area(b).mean() == pytest.approx(1 / 3, abs=0.03)


def test_explicit_positions_and_errors():
    net = from_positions([[0, 0], [SQRT3 * 50, 0]], 50.0, 12)
    assert len(net.adjacent) == 1 and len(net.interfering_pairs) == 2
    with pytest.raises(NetworkError, match="closer than"):
        from_positions([[0, 0], [10, 0]], 50.0, 12)
    with pytest.raises(NetworkError, match="cell_side_m"):
        from_positions([[0, 0]], -1.0, 12)
    with pytest.raises(NetworkError, match="beams"):
        three_cell(beams=0)
    with pytest.raises(NetworkError, match="rings"):
        hex_grid(-1)
    with pytest.raises(NetworkError, match="collision area"):
        hex_grid(0).sample_collision_area(np.random.default_rng(0), 3)


def test_arrays_read_only(paper_net):
    with pytest.raises(ValueError):
        paper_net.bs_xy[0, 0] = 1.0


def test_rounded_positions_give_the_same_pairs():
    # BS coordinates written to 0.1 m (86.6 for sqrt(3)·50) must not create sliver pairs
    exact = from_positions([[0, 0], [SQRT3 * 50, 0], [SQRT3 * 25, 75]], 50.0, 12)
    rounded = from_positions([[0, 0], [86.6, 0], [43.3, 75]], 50.0, 12)
    assert len(exact.interfering_pairs) == 6
    assert rounded.interfering_pairs == exact.interfering_pairs
