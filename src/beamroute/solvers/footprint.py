"""What a request will cost an engine before it starts: the MILP's size and memory.

:func:`milp_size` counts the rows, columns and nonzeros of the paper's MILP
(:mod:`.milp_model`) in closed form, from ``n``, ``K``, the conflict pairs and the objective,
without building it (at n = 500 the model alone is millions of nonzeros). :func:`milp_memory`
turns that into bytes, calibrated on this project's machine: peak resident memory of
``--solver milp`` (HiGHS 1.x) above the process after import, scenario B, 3 robots, MP-CA —

====  =========  ==========  ==================
 n    nonzeros   after 4 s   after 12 s
====  =========  ==========  ==================
 20      9 430     75 MiB     (proven in < 4 s)
 40     37 270    145 MiB
 80    148 210    195 MiB
120    332 930    213 MiB     515 MiB
====  =========  ==========  ==================

HiGHS's memory grows with its search tree, so the estimate is the 12-s rate
(:data:`MILP_BYTES_PER_NONZERO` above :data:`MILP_BASE_BYTES`): the memory the model and its
first seconds of search take, a floor for a long run, not a ceiling.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..instance import Instance
from ..objective import Objective

__all__ = ["MilpSize", "milp_size", "milp_memory", "MILP_BYTES_PER_NONZERO", "MILP_BASE_BYTES"]

#: bytes of HiGHS's peak memory per nonzero of the MILP (n = 120 after 12 s: (515 − 75) MiB /
#: 333 k nonzeros ≈ 1.4 kB; module docstring)
MILP_BYTES_PER_NONZERO = 1400
#: bytes HiGHS takes for any model (n = 20: 75 MiB)
MILP_BASE_BYTES = 75 * 2 ** 20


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


def milp_memory(size: MilpSize) -> float:
    """Bytes HiGHS is estimated to hold for a model of ``size`` (module docstring)."""
    return MILP_BASE_BYTES + MILP_BYTES_PER_NONZERO * size.nonzeros
