"""Building an instance on a lane graph (issue 15, item 6): a warehouse-like grid of aisles and
cross aisles (V vertices, ~4·V lanes, both ways, some lanes speed-limited), n task vertices
drawn with a seed; times the shortest paths (Dijkstra from the depot and task vertices only)
and the whole ``Instance`` build, beside the Euclidean build of the same nodes (the baseline,
in the same process).

    python benchmarks/floor_build.py --rows 50 --cols 100 --tasks 1000 --seed 0 --repeat 3
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from beamroute.instance import Instance
from beamroute.lanes import LaneGraph
from beamroute.travel import GraphTravel


def warehouse(rows: int, cols: int, seed: int) -> LaneGraph:
    """Aisles 2 m apart along x, cross aisles 3 m apart along y, every lane both ways; a fifth of
    the lanes limited to 1 m/s."""
    xs, ys = np.meshgrid(np.arange(cols) * 2.0, np.arange(rows) * 3.0)
    xy = np.stack([xs.ravel(), ys.ravel()], 1)
    idx = np.arange(rows * cols).reshape(rows, cols)
    h = np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1)
    v = np.stack([idx[:-1, :].ravel(), idx[1:, :].ravel()], 1)
    lanes = np.vstack([h, h[:, ::-1], v, v[:, ::-1]])
    rng = np.random.default_rng(seed)
    return LaneGraph(xy, lanes, np.where(rng.random(len(lanes)) < 0.2, 1.0, np.inf))


def build(g: LaneGraph | None, xy: np.ndarray, depot: np.ndarray, verts: np.ndarray) -> Instance:
    n = len(xy)
    return Instance(xy=xy, service=np.full(n, 5.0), windows=np.tile([0.0, 3600.0], (n, 1)), depot_xy=depot,
                    depot_window=[0.0, 3600.0], robots=10, speed=2.0, network=None, conflict_spec={},
                    conflicts=np.zeros((0, 2), int), travel_model=None if g is None else GraphTravel(g, verts, 0))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=50)
    ap.add_argument("--cols", type=int, default=100)
    ap.add_argument("--tasks", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    t0 = time.perf_counter()
    g = warehouse(a.rows, a.cols, a.seed)
    t_graph = time.perf_counter() - t0
    verts = np.random.default_rng(a.seed).choice(np.arange(1, g.n_vertices), a.tasks, replace=False)
    print(f"floor: {g.n_vertices} vertices, {g.n_lanes} lanes (built and validated in {t_graph:.3f} s); "
          f"{a.tasks} tasks")
    for r in range(a.repeat):
        t0 = time.perf_counter()
        build(None, g.xy[verts], g.xy[0], verts)
        t_euc = time.perf_counter() - t0
        t0 = time.perf_counter()
        build(g, g.xy[verts], g.xy[0], verts)
        t_lane = time.perf_counter() - t0
        print(f"run {r}: graph instance {t_lane:.3f} s, euclidean instance {t_euc:.3f} s "
              f"(ratio {t_lane / max(t_euc, 1e-9):.1f})")


if __name__ == "__main__":
    main()
