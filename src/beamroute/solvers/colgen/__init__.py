"""Column generation: a lower bound on the total travel time from the set-partitioning LP of
the capacity-free VRPTW relaxation (``docs/engines.md``, "Lower bounds").

:mod:`.network` the relaxation's arcs and times, :mod:`.pricing` the ng-route labelling,
:mod:`.master` the HiGHS restricted master, :mod:`.bound` the loop and its Lagrangian bound.
"""

from .bound import ColgenStats, colgen_lower_bound, colgen_travel_bound

__all__ = ["ColgenStats", "colgen_lower_bound", "colgen_travel_bound"]
