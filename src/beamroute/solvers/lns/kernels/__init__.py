"""The LNS heuristic's numba kernels (``cache=True``; compiled or loaded once per process by
:func:`~beamroute.solvers.lns.search.warm_up`).

The *entry* kernels, those called from Python, take the static :class:`~.bundle.Problem` and
the mutable :class:`~.bundle.State` of one search plus the few scalars of the call (declared
with :func:`~.bundle.entry`); they unpack the bundles once and call their helpers with plain
arrays. A search calls them through :class:`~.binding.Kernels`, bound once to its two bundles
(see :mod:`.bundle` for why). :func:`~.core.eval_route` takes the :class:`~.bundle.Timing`. The
design is in ``docs/design/lns.md``.
"""

from . import _cache  # noqa: F401  (first: drops numba caches that a change to a sibling file made stale)
from .binding import Kernels
from .bundle import NO_MATRIX, Problem, State, Timing, entry
from .core import (
    EPS,
    apply_route,
    colliding,
    cross,
    eval_route,
    insert_at,
    late,
    late_cost,
    node_cross,
    node_cross_t,
    node_overlaps,
    node_rate,
    node_rates,
    overlap,
    seed_kernels,
    seq_cross,
    seq_rate,
    seq_ride,
    total_overlap,
    total_rate,
    viol,
)
from .insertion import alone_costs, best_insert, insert, time_index
from .local_search import route_cost, route_ls, two_opt, two_opt_star
from .pairs import best_insert_pair

__all__ = [
    "Kernels",
    "NO_MATRIX",
    "Problem",
    "State",
    "Timing",
    "entry",
    "EPS",
    "apply_route",
    "colliding",
    "cross",
    "eval_route",
    "late",
    "late_cost",
    "node_cross",
    "node_cross_t",
    "node_overlaps",
    "overlap",
    "seed_kernels",
    "seq_cross",
    "total_overlap",
    "viol",
    "time_index",
    "best_insert",
    "insert",
    "alone_costs",
    "route_cost",
    "route_ls",
    "two_opt",
    "two_opt_star",
    "node_rate",
    "node_rates",
    "seq_rate",
    "total_rate",
    "seq_ride",
    "best_insert_pair",
    "insert_at",
]
