"""The two bundles every kernel takes: :class:`Problem` (the static instance arrays and the
search's cost coefficients) and :class:`State` (the mutable search state and its work buffers),
and :func:`entry`, which declares the kernels Python calls.

Both are ``typing.NamedTuple``\\ s of arrays and scalars, which numba passes as one typed
argument; they are built once per search (:class:`~beamroute.solvers.lns.state.SearchState`),
so a kernel call costs no per-call Python objects. The arrays are shared, not copied: a kernel
that writes ``State.R`` writes the search's routes.

Only the *entry* kernels (those Python calls) take the bundles; they unpack them once and call
their helpers with the arrays those read. numba increments and decrements the reference count
of every array of a bundle on each call that takes it, and passes it as hundreds of flattened
arguments: helpers taking both bundles made the route local search 3–4× slower (measured,
``docs/design/lns.md``).

Python does not call an entry kernel through its numba dispatcher but through
:class:`~.binding.Kernels`: each entry kernel declares its arguments with :func:`entry` (the
bundle classes it takes first, then the numba types of its scalars), and a search binds its two
bundles once to the compiled overload for their types. The dispatcher would type both bundles on
every call, field by field (~4 µs a call: a fifth of an n = 30 iteration); the bound call only
unboxes the arguments (~1.2 µs). So the arguments after the bundles are numbers and booleans
only (converted as their declared types: an int where a float is declared is fine, a float where
an int is declared is truncated — pass ints), never arrays: an array's dtype and layout would not
be checked on that path. The measurements are in ``docs/design/lns.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, TypeVar

import numpy as np
from numba import types

__all__ = ["Timing", "Problem", "State", "NO_MATRIX", "entry", "int64", "float64", "boolean"]

#: The scalar types an entry kernel may declare after its bundles (what numba infers for a
#: Python ``int``, ``float`` and ``bool``).
int64, float64, boolean = types.int64, types.float64, types.boolean

_F = TypeVar("_F")

#: ``Problem.cm`` when there is no time index (numba needs an array of the one type; read-only,
#: as every ``Problem`` array).
NO_MATRIX = np.zeros((1, 1), dtype=np.bool_)
NO_MATRIX.flags.writeable = False


class Timing(NamedTuple):
    """What the forward pass of a route reads (:func:`~.core.eval_route`). Node ``0`` is the
    depot's start, ``end = n + 1`` its end; ``float64`` arrays. A soft window has
    ``l = inf`` (as :attr:`~beamroute.instance.Instance.all_windows`) and its close in ``ls``:
    a start past it is no violation but costs ``lw`` per second
    (:func:`~beamroute.objective.lateness_cost`)."""

    T: np.ndarray  #: ``[n + 2, n + 2]`` travel times, s
    w: np.ndarray  #: ``[n + 2]`` service times, s (0 at the depot)
    e: np.ndarray  #: ``[n + 2]`` window openings, s
    l: np.ndarray  #: ``[n + 2]`` window closings, s
    e0: float  #: depot opening: every robot leaves then, s
    l0: float  #: depot closing: the latest return, s
    wait: bool  #: robots may wait for a window to open (SPEC §4)
    end: int  #: the depot's end node, n + 1
    TK: np.ndarray  #: ``[K, n + 2, n + 2]`` robot k's travel (a mixed fleet), or ``T[None]``: every robot drives ``T``
    soft: bool  #: some node has a soft window (``Instance.late_weight``)
    lw: np.ndarray  #: ``[n + 2]`` cost per second late past ``ls`` (0: a hard window, and the depot)
    ls: np.ndarray  #: ``[n + 2]`` the soft windows' closes, s (``l`` is ``inf`` there: lateness is no violation)
    #: time warp (with ``wait`` only): a start late past its window's close counts the lateness
    #: as violation and the route goes on from the close, so one late node does not make every
    #: later one late too (Vidal et al.'s time warp, as HGS / PyVRP); a route without violation
    #: is timed exactly as without it
    warp: bool


class Problem(NamedTuple):
    """What does not change during a search (arrays ``int64`` unless said otherwise; all
    read-only, so that every instance gives the bundle the same numba type)."""

    tm: Timing  #: the forward pass's arrays
    a: float  #: search cost per second of travel
    b: float  #: search cost per second of makespan
    has_conf: bool  #: there are conflict pairs (MP-CA with a non-empty conflict graph)
    pi: np.ndarray  #: first node of each conflict pair
    pj: np.ndarray  #: second node of each conflict pair
    cptr: np.ndarray  #: ``[n + 3]`` CSR row pointers of the conflict adjacency
    cidx: np.ndarray  #: CSR column indices (the conflicting nodes)
    neigh: np.ndarray  #: ``[n + 2, G]`` nearest visit nodes of each node
    cm: np.ndarray  #: ``bool [n + 2, n + 2]`` dense conflict matrix of the time index, or :data:`NO_MATRIX`
    has_index: bool  #: the insertions may use a time index (``cm`` is the conflict matrix)
    wmax: float  #: the longest service time, s
    wmean: float  #: the mean service time of the visit nodes, s
    degree: float  #: the mean number of conflicts of a visit node
    has_rate: bool  #: objective ``rate_aware`` with λ > 0: weighted pair overlaps cost ``rho`` per Mbit
    rho: float  #: search cost per Mbit lost (λ of ``rate_aware``, s per Mbit)
    ri: np.ndarray  #: first node of each weighted (rate) pair
    rj: np.ndarray  #: second node of each weighted pair
    rw: np.ndarray  #: ``float64`` weight of each weighted pair, Mbit/s
    rptr: np.ndarray  #: ``[n + 3]`` CSR row pointers of the weighted pairs
    ridx: np.ndarray  #: CSR column indices (the other node of each weighted pair)
    rwt: np.ndarray  #: ``float64`` CSR weights, Mbit/s (aligned with ``ridx``)
    restricted: bool  #: some robot may not serve some node (a mixed fleet's task lists)
    allowed: np.ndarray  #: ``bool [K, n + 2]`` robot k may serve node i (read when ``restricted``; else ``[1, 1]``)
    has_pairs: bool  #: there are pickup–delivery pairs (``Instance.pickup_delivery``)
    mate: np.ndarray  #: ``[n + 2]`` the other node of a node's pickup–delivery pair (−1: none)
    pick: np.ndarray  #: ``bool [n + 2]`` the node is a pair's pickup
    rmax: np.ndarray  #: ``float64 [n + 2]`` at a pickup its pair's ``max_ride_s``, s (else ``inf``)


class State(NamedTuple):
    """The search state the kernels read and write (``K`` robots, ``n`` visit nodes), and work
    buffers that hold nothing between kernel calls."""

    R: np.ndarray  #: ``int64 [K, n + 1]`` routes: ``R[k, :rlen[k]]`` are robot k's visit nodes
    rlen: np.ndarray  #: ``int64 [K]`` route lengths
    tstart: np.ndarray  #: ``[n + 2]`` start of service per node (NaN: not served)
    rob: np.ndarray  #: ``int64 [n + 2]`` robot serving each node (-1: none)
    pos: np.ndarray  #: ``int64 [n + 2]`` position of each node in its route
    rtravel: np.ndarray  #: ``[K]`` travel time per route, s
    rtw: np.ndarray  #: ``[K]`` window violation per route, s
    rlc: np.ndarray  #: ``[K]`` lateness cost per route (soft windows: Σ lw·(t − ls)⁺, objective units)
    rret: np.ndarray  #: ``[K]`` return time per route, s (``e0`` when empty)
    ovn: np.ndarray  #: ``[n + 2]`` per-node overlap, refreshed before each insertion
    sfx: np.ndarray  #: ``[K, n + 2]`` suffix penalty bounds of the insertion
    ts: np.ndarray  #: ``[n + 2]`` time index: starts of the assigned nodes, sorted
    tn: np.ndarray  #: ``int64 [n + 2]`` time index: the nodes of ``ts``
    loc: np.ndarray  #: ``int64 [n + 2]`` positions inside one route (route local search)
    coll: np.ndarray  #: ``int64`` indices of the colliding conflict pairs
    buf: np.ndarray  #: ``[n + 2]`` work buffer (start times)
    buf2: np.ndarray  #: ``[n + 2]`` work buffer (start times)
    tmp: np.ndarray  #: ``int64 [n + 2]`` work buffer (a route)
    tmp2: np.ndarray  #: ``int64 [n + 2]`` work buffer (a route)
    dtr: np.ndarray  #: ``[n + K + 2]`` insertion positions: travel deltas
    ck: np.ndarray  #: ``int64 [n + K + 2]`` insertion positions: routes
    cp: np.ndarray  #: ``int64 [n + K + 2]`` insertion positions: positions
    rn: np.ndarray  #: ``[n + 2]`` per-node weighted overlap (Mbit), refreshed before each insertion
    tv: np.ndarray  #: ``[n + 2]`` window violation of each assigned node's start, s (its time warp)
    rrv: np.ndarray  #: ``[K]`` ride violation per route: Σ of rides past ``max_ride_s``, s (0 without pairs)
    pk: np.ndarray  #: ``[n + 2]`` work buffer of :func:`~.core.seq_ride` (NaN between calls)


#: What an entry kernel may take first: the bundle classes, in this order.
BUNDLES = (Problem, State)


def entry(*args) -> Callable[[_F], _F]:
    """Declares an entry kernel's arguments for :class:`~.binding.Kernels`: the bundle classes
    it takes first (``Problem`` and / or ``State``), then the numba types of its scalar
    arguments (:data:`int64`, :data:`float64`, :data:`boolean`), in the order of its parameters.
    Recorded on the dispatcher as ``entry_args``; the dispatcher itself is returned unchanged,
    so tests and helpers may still call it directly."""
    lead = [a for a in args if a in BUNDLES]
    if (
        not lead
        or list(args[: len(lead)]) != lead
        or lead != [b for b in BUNDLES if b in lead]
        or any(a not in (int64, float64, boolean) for a in args[len(lead) :])
    ):
        raise TypeError(f"entry: bundle classes first, then int64 / float64 / boolean, got {args!r}")

    def mark(kernel):
        func = getattr(kernel, "py_func", kernel)  # the function itself under NUMBA_DISABLE_JIT
        nparams = func.__code__.co_argcount
        if nparams != len(args):
            raise TypeError(f"entry: {func.__name__} takes {nparams} arguments, {len(args)} declared")
        kernel.entry_args = args
        return kernel

    return mark
