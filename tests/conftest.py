"""Shared fixtures: tiny hand-made instances and seeded generated ones."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from beamroute import Instance, generate, three_cell  # noqa: E402


def line_instance(xs, robots=1, service=1.0, window=(0.0, 1000.0), depot_window=(0.0, 1000.0),
                  pairs=(), speed=1.0, allow_wait=False) -> Instance:
    """Visit nodes on the x axis at ``xs`` (metres), depot at the origin, no network."""
    n = len(xs)
    return Instance(
        xy=np.stack([np.asarray(xs, float), np.zeros(n)], axis=1),
        service=np.full(n, float(service)),
        windows=np.tile(np.asarray(window, float), (n, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.asarray(depot_window, float),
        robots=robots,
        speed=speed,
        network=None,
        conflict_spec={"pairs": [list(p) for p in pairs]},
        conflicts=np.asarray(pairs, dtype=int).reshape(-1, 2),
        allow_wait=allow_wait,
    )


@pytest.fixture
def paper_net():
    return three_cell()


@pytest.fixture
def inst12():
    return generate("A", 12, 3, seed=1)
