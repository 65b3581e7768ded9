import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import conflict_pairs, count_pairs, hex_grid, three_cell
from beamroute.conflicts import ConflictError
from conftest import examples


def _point(net, bs, azimuth_deg, dist):
    a = np.deg2rad(azimuth_deg)
    return net.bs_xy[bs] + dist * np.array([np.cos(a), np.sin(a)])


def test_beam_pairs_hand_placed(paper_net):
    net = paper_net
    # node 1 in beam 9 of BS0 (azimuth 280°), node 2 in beam 4 of BS2 (azimuth 140°): a pair;
    # node 3 in beam 10 of BS0 (310°): pairs with beam 3 of BS2, not with node 2.
    xy = np.array([_point(net, 0, 280, 20), _point(net, 2, 140, 20), _point(net, 0, 310, 20), _point(net, 2, 100, 20)])
    bs, beam = net.serve(xy)
    assert list(zip(bs, beam)) == [(0, 9), (2, 4), (0, 10), (2, 3)]
    pairs = conflict_pairs(net, xy, "beam_pairs")
    assert pairs.tolist() == [[1, 2], [3, 4]]


def test_same_cell_never_conflicts(paper_net):
    xy = np.array([_point(paper_net, 0, 280, 10), _point(paper_net, 0, 285, 30)])
    for model in ("beam_pairs", "main_lobe", "sinr"):
        assert len(conflict_pairs(paper_net, xy, model)) == 0


def test_main_lobe_definition(paper_net):
    net = paper_net
    rng = np.random.default_rng(2)
    xy = net.sample_collision_area(rng, 30)
    pairs = {tuple(p) for p in conflict_pairs(net, xy, "main_lobe").tolist()}
    bs, beam = net.serve(xy)
    for i in range(30):
        for j in range(i + 1, 30):
            hit = bs[i] != bs[j] and (
                net.beam_at(net.azimuth(bs[j], xy[i]))[0] == beam[j]
                or net.beam_at(net.azimuth(bs[i], xy[j]))[0] == beam[i]
            )
            assert ((i + 1, j + 1) in pairs) == hit


def test_pairs_sorted_unique(inst12):
    p = inst12.conflicts
    assert np.all(p[:, 0] < p[:, 1])
    assert len({tuple(r) for r in p.tolist()}) == len(p)
    assert p.tolist() == sorted(p.tolist())


@settings(max_examples=examples(15), deadline=None)
@given(seed=st.integers(0, 10_000), lo=st.floats(0.0, 10.0), hi=st.floats(0.0, 10.0))
def test_sinr_threshold_monotone(seed, lo, hi):
    lo, hi = min(lo, hi), max(lo, hi)
    net = three_cell()
    xy = net.sample_cells(np.random.default_rng(seed), 25)
    a = {tuple(p) for p in conflict_pairs(net, xy, "sinr", threshold_db=lo).tolist()}
    b = {tuple(p) for p in conflict_pairs(net, xy, "sinr", threshold_db=hi).tolist()}
    assert b <= a  # a higher threshold can only remove pairs


def test_count_and_errors(paper_net):
    xy = paper_net.sample_collision_area(np.random.default_rng(0), 16)
    counts = count_pairs(paper_net, xy)
    assert set(counts) == {"beam_pairs", "main_lobe", "sinr"}
    with pytest.raises(ConflictError, match="unknown model"):
        conflict_pairs(paper_net, xy, "nope")
    with pytest.raises(ConflictError, match="threshold_db"):
        conflict_pairs(paper_net, xy, "sinr", threshold_db=-1)


def test_large_grid_vectorised():
    g = hex_grid(2)
    xy = g.sample_cells(np.random.default_rng(0), 1000)
    for model in ("beam_pairs", "main_lobe", "sinr"):
        p = conflict_pairs(g, xy, model)
        assert p.shape[1] == 2 and len(p) > 0
