"""What a request will cost an engine before it starts: the MILP's size and memory.

:func:`milp_size` counts the rows, columns and nonzeros of the paper's MILP
(:mod:`.milp_model`) in closed form, from ``n``, ``K``, the conflict pairs and the objective,
without building it (at n = 500 the model alone is millions of nonzeros); the tests check it
equal to the built model's shape. :func:`milp_need` turns that into two memory figures,
measured on this project's 2-core machine (HiGHS 1.x, one thread, resident memory above the
process after import, scenario B, 3 robots, MP-CA; ``docs/engines.md``, "Refusals"):

====================  =========  ====================  =====================================
 instance             nonzeros   model + first LP      later
====================  =========  ====================  =====================================
 n = 120, no wait       332 930   145–195 MiB (4 s)     515 MiB (12 s)
 n = 300, waiting     1 626 790   0.65 GB (4–14 s)      1.76 GB (30 s)
 n = 500, waiting     4 514 970   1.1 GB (4–12 s)       1.71 GB (60 s)
 n = 500, no wait     5 765 470   —                     4.4 GB (46 s, measured for the issue)
 n = 500, no wait     5 765 470   1.27 GiB (8 s)        1.68 GiB (48 s; horizon 20 000 s)
====================  =========  ====================  =====================================

* the *floor* (:data:`MILP_FLOOR_BYTES_PER_NONZERO`, the lowest early rate above): what the
  model and its first LP take before any search, so a request whose floor cannot fit is refused;
* the *estimate* (:data:`MILP_BYTES_PER_NONZERO`, the highest rate seen within a minute):
  HiGHS's memory grows with its search tree, so this is what a run of a minute or so takes,
  not a ceiling for a long run.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..instance import Instance
from ..objective import Objective

__all__ = [
    "MilpSize",
    "Need",
    "milp_size",
    "milp_need",
    "MILP_BYTES_PER_NONZERO",
    "MILP_FLOOR_BYTES_PER_NONZERO",
    "MILP_BASE_BYTES",
]

#: bytes of HiGHS's memory per nonzero within its first minute (n = 120 after 12 s: (515 − 75)
#: MiB / 333 k nonzeros ≈ 1.4 kB, the highest rate measured; module docstring)
MILP_BYTES_PER_NONZERO = 1400
#: bytes per nonzero the model and its first LP take before any search (n = 500 with waiting:
#: (1.26 − 0.17) GB / 4.5 M nonzeros ≈ 240 B, the lowest rate measured; module docstring)
MILP_FLOOR_BYTES_PER_NONZERO = 240
#: bytes HiGHS takes for any model (n = 20: 75 MiB)
MILP_BASE_BYTES = 75 * 2**20


@dataclass(frozen=True)
class Need:
    """What a request will take of an engine before it runs: ``floor`` bytes it cannot start
    without, ``bytes`` it is estimated to hold in a run of a minute or so, and ``what`` in words
    (the model's size)."""

    floor: float
    bytes: float
    what: str


@dataclass(frozen=True)
class MilpSize:
    """The paper's MILP's size: ``rows`` × ``cols`` with ``nonzeros`` matrix entries."""

    rows: int
    cols: int
    nonzeros: int

    def __str__(self) -> str:
        return f"{self.rows:,} rows × {self.cols:,} columns, {self.nonzeros:,} nonzeros"


def milp_size(instance: Instance, scheme: str = "ca", objective: Objective | str = "travel_time") -> MilpSize:
    """The size :func:`~beamroute.solvers.milp_model.build_milp` gives this request, counted
    family by family (p1–p4, tw1–tw3, tw_arriv1–2 without waiting, col1–col3 on MP-CA with
    conflicts, the makespan rows, the lateness rows of soft windows) without building it."""
    kind = objective.kind if isinstance(objective, Objective) else Objective(objective).kind
    n, K = instance.n, instance.robots
    het = not instance.is_homogeneous
    arcs = n * n + n  # (0, j), (i, j) i ≠ j, (i, n+1)
    inner = n * (n - 1)
    pairs = len(instance.conflicts) if scheme == "ca" else 0
    late = 0 if instance.late_weight is None else int((instance.late_weight > 0).sum())
    makespan = kind in ("makespan", "weighted")
    cols = K * arcs + n + 2 * pairs + int(makespan) + late
    # routing p1, p2, p3, p4, then time tw1, tw2, tw3
    rows = 2 * K + n + n * K + n * K + inner * K + n * K
    nnz = 2 * K * n + K * n * n + 2 * K * n * n + 2 * K * n + 3 * K * inner + 2 * K * n
    if not instance.allow_wait:  # tw_arriv1, tw_arriv2 (one row per robot on a mixed fleet)
        rows += n * K + (inner * K if het else inner)
        nnz += 2 * K * n + (3 * K * inner if het else (2 + K) * inner)
    if pairs:  # col1, col2, col3
        rows += 1 + pairs + 2 * pairs
        nnz += 2 * pairs + 2 * pairs + 6 * pairs
    if makespan:
        rows += K * n if het else n
        nnz += 3 * K * n if het else (2 + K) * n
    rows += late
    nnz += 2 * late
    return MilpSize(rows, cols, nnz)


def milp_need(instance: Instance, scheme: str, objective: Objective | str = "travel_time") -> Need:
    """The memory the MILP engine will take for this request (module docstring), from
    :func:`milp_size` alone: nothing is built."""
    size = milp_size(instance, scheme, objective)
    return Need(
        MILP_BASE_BYTES + MILP_FLOOR_BYTES_PER_NONZERO * size.nonzeros,
        MILP_BASE_BYTES + MILP_BYTES_PER_NONZERO * size.nonzeros,
        f"the MILP has {size}",
    )
