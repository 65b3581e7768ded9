"""The entry kernels bound to a search's bundles (kernels.Kernels): the compiled overloads'
entry points, the same results as the dispatchers, and entry() declarations checked."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from numba import typeof

from beamroute.instance import generate
from beamroute.network import hex_grid
from beamroute.objective import Objective
from beamroute.solvers import solve
from beamroute.solvers.lns import kernels as kn
from beamroute.solvers.lns import state as state_mod
from beamroute.solvers.lns.params import LNSParams
from beamroute.solvers.lns.state import SearchState


def _state(inst):
    return SearchState(inst, "ca", Objective(), LNSParams(), np.random.default_rng(0))


def test_bound_kernels_skip_the_dispatcher():
    S = _state(generate("A", 10, 3, seed=0))
    for name in kn.Kernels.__slots__:
        bound = getattr(S.kern, name)
        dispatcher = getattr(kn, name)
        assert isinstance(bound, functools.partial) and bound.func is not dispatcher
        bundles = {kn.Problem: S.prob, kn.State: S.st}
        assert bound.args == tuple(bundles[a] for a in dispatcher.entry_args[: len(bound.args)])
        # the overload bound is the one of the declared scalar types
        sig = next(s for s in dispatcher.signatures if dispatcher.overloads[s].entry_point is bound.func)
        assert tuple(sig[len(bound.args) :]) == dispatcher.entry_args[len(bound.args) :]


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["A", "B"])
def test_bound_search_is_the_dispatcher_search(scenario, monkeypatch):
    """Fixed iterations: the same routes, iterations and objective through the entry points
    as through the dispatchers."""
    inst = generate(
        scenario,
        40,
        4,
        seed=3,
        network=hex_grid(1),
        conflicts="sinr",
        window_s=(0, 1800),
        depot_window_s=(0, 1800),
        allow_wait=scenario == "B",
    )
    direct = solve(inst, "ca", "heuristic", params={"iterations": 120}, seed=1)
    monkeypatch.setattr(state_mod, "Kernels", functools.partial(kn.Kernels, direct=False))
    S = _state(inst)
    assert all(getattr(S.kern, name).func is getattr(kn, name) for name in kn.Kernels.__slots__)
    dispatched = solve(inst, "ca", "heuristic", params={"iterations": 120}, seed=1)
    assert direct.plan.routes == dispatched.plan.routes and direct.objective == dispatched.objective
    assert direct.stats.accepted == dispatched.stats.accepted


def test_every_instance_gives_the_problem_one_type():
    """Read-only Problem arrays: no instance (none, one or many conflict pairs, a time index or
    not, waiting or not, soft windows or not) needs another compiled overload than warm_up's tiny instance."""
    insts = [
        generate("A", 4, 2, seed=0),
        generate("A", 3, 2, seed=1),
        generate("A", 30, 3, seed=1, allow_wait=True),
        generate("B", 60, 4, seed=5, network=hex_grid(1), conflicts="sinr", window_s=(0, 1800)),
        generate("A", 8, 2, seed=2).replace(late_weight=[0.0, 1.0] * 4),
    ]  # soft windows
    kinds = {
        str(typeof(SearchState(i, scheme, Objective(), LNSParams(), np.random.default_rng(0)).prob))
        for i in insts
        for scheme in ("ca", "cua")
    }
    assert len(kinds) == 1


def test_scalars_are_converted_as_declared():
    S = _state(generate("A", 10, 3, seed=0))
    assert S.kern.apply_route(np.int64(0)) is None and S.kern.apply_route(True) is None
    with pytest.raises(TypeError):
        S.kern.apply_route(None)


def test_entry_declarations_are_checked():
    def three(P, S, k):
        return k

    class _Kernel:  # what entry() reads of a dispatcher
        py_func = three

    with pytest.raises(TypeError, match="bundle classes first"):
        kn.entry(kn.State, kn.Problem, kn.bundle.int64)
    with pytest.raises(TypeError, match="bundle classes first"):
        kn.entry(kn.Problem, kn.State, kn.bundle.types.int64[::1])  # no arrays after the bundles
    with pytest.raises(TypeError, match="3 arguments, 2 declared"):
        kn.entry(kn.Problem, kn.State)(_Kernel())
    assert kn.entry(kn.Problem, kn.State, kn.bundle.int64)(_Kernel()).entry_args[2] is kn.bundle.int64
