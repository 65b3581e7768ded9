"""Column generation: a lower bound on the total travel time from the set-partitioning LP of
the capacity-free VRPTW relaxation (``docs/engines.md``, "Lower bounds").

:mod:`.network` the relaxation's arcs and times, :mod:`.pricing` the ng-route labelling,
:mod:`.master` the HiGHS restricted master, :mod:`.bound` the loop and its Lagrangian bound.
"""

from .bound import MAX_COLGEN_NODES, ColgenStats, colgen_lower_bound, colgen_travel_bound, default_ng_size

__all__ = ["MAX_COLGEN_NODES", "ColgenStats", "colgen_lower_bound", "colgen_travel_bound", "default_ng_size"]
