"""The entry kernels of one search, bound to its bundles (:class:`Kernels`): ``K.insert(v, …)``
is ``kernels.insert(P, S, v, …)`` without numba's per-call typing of the two bundles (the
calling convention and why: :mod:`.bundle`)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from numba.core.typing.typeof import Purpose, typeof

from . import core, insertion, local_search, pairs
from .bundle import Problem, State

__all__ = ["Kernels"]


def _bind(kernel, bundles: dict, bundle_types: dict, direct: bool) -> Callable[..., Any]:
    """``kernel`` with its leading bundles (its ``entry_args``) bound: the compiled overload's
    entry point for their types (compiled now, or loaded from numba's cache, if it is not yet),
    or with ``direct=False`` the dispatcher (and the plain function under ``NUMBA_DISABLE_JIT``)."""
    decl = kernel.entry_args
    lead = tuple(bundles[a] for a in decl if a in bundles)
    target = kernel
    if direct and hasattr(kernel, "compile"):
        sig = tuple(bundle_types[a] if a in bundles else a for a in decl)
        compiled = kernel.compile(sig)  # numba returns the overload's entry point
        if callable(compiled):
            target = compiled
    return functools.partial(target, *lead)


class Kernels:
    """The entry kernels (:func:`~.bundle.entry`) bound to one search's :class:`~.bundle.Problem`
    and :class:`~.bundle.State`: each attribute is the kernel of that name with those bundles as
    its first arguments (``K.apply_route(k)`` is ``core.apply_route(P, S, k)``), called through
    its compiled overload's entry point. ``direct=False`` binds the dispatchers instead (the same
    results; the tests compare the two)."""

    apply_route: Callable[..., None]
    total_overlap: Callable[..., tuple[float, int]]
    colliding: Callable[..., int]
    time_index: Callable[..., tuple[bool, int]]
    best_insert: Callable[..., tuple[int, int, float, float, float]]
    insert: Callable[..., tuple[int, float]]
    alone_costs: Callable[..., None]
    two_opt: Callable[..., bool]
    two_opt_star: Callable[..., tuple[int, int]]
    route_ls: Callable[..., int]
    total_rate: Callable[..., float]
    best_insert_pair: Callable[..., tuple[int, int, int, float, float]]
    insert_at: Callable[..., None]

    __slots__ = (
        "apply_route",
        "total_overlap",
        "colliding",
        "time_index",
        "best_insert",
        "insert",
        "alone_costs",
        "two_opt",
        "two_opt_star",
        "route_ls",
        "total_rate",
        "best_insert_pair",
        "insert_at",
    )

    _MODULES = (core, insertion, local_search, pairs)

    def __init__(self, prob: Problem, st: State, direct: bool = True):
        bundles = {Problem: prob, State: st}
        bundle_types = {cls: typeof(v, Purpose.argument) for cls, v in bundles.items()} if direct else {}
        for name in self.__slots__:
            kernel = next(getattr(m, name) for m in self._MODULES if hasattr(m, name))
            setattr(self, name, _bind(kernel, bundles, bundle_types, direct))
