"""A small hand-made instance for the operations tests."""

from __future__ import annotations

import numpy as np

from beamroute import Instance, Plan


def small(pairs=((1, 3),), allow_wait=False, window=(0.0, 1000.0)) -> Instance:
    """Depot at the origin, speed 1 m/s, service 5 s; node 1 at (10, 0), 2 at (20, 0), 3 at (0, 10)."""
    xy = np.array([[10.0, 0.0], [20.0, 0.0], [0.0, 10.0]])
    return Instance(
        xy=xy,
        service=np.full(3, 5.0),
        windows=np.tile(window, (3, 1)),
        depot_xy=np.zeros(2),
        depot_window=np.array([0.0, 1000.0]),
        robots=2,
        speed=1.0,
        network=None,
        conflict_spec={},
        conflicts=np.asarray(pairs, dtype=int).reshape(-1, 2),
        allow_wait=allow_wait,
    )


def small_plan(inst: Instance) -> Plan:
    """Robot 1: 1 then 2 (starts 10, 25, back 50); robot 2: 3 (start 10, back 25)."""
    return Plan.from_routes(inst, [[1, 2], [3]])
