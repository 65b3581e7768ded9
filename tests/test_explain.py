"""``beamroute.explain`` (layer 9): a small infeasible core, found by re-solving sub-instances
with any exact engine of the registry (here the tests' enumerator, ``tests/fake_engine.py``)."""

from __future__ import annotations

import numpy as np
import pytest

import fake_engine
from beamroute import generate
from beamroute.explain import Explanation, explain
from beamroute.feasibility import precheck, subinstance
from conftest import line_instance


@pytest.fixture(autouse=True)
def fake(monkeypatch):
    return fake_engine.register(monkeypatch)


def test_two_tight_windows():
    # one robot; nodes at −10 m and +10 m must both be served by t = 10.5 s: each alone is fine
    inst = line_instance([-10.0, 10.0, 3.0], robots=1, window=(0.0, 1000.0))
    w = inst.windows.copy()
    w[0] = w[1] = [0.0, 10.5]
    inst = inst.replace(windows=w)
    assert precheck(inst) == []
    ex = explain(inst, "cua", "fake")
    assert not ex.feasible and ex.nodes == (1, 2) and ex.pairs == () and set(ex.windows) == {1, 2}
    assert ex.complete and ex.solves > 3
    assert ex.lines()[0] == "nodes [1, 2] cannot all be served on their own"


def test_a_conflict_pair_is_the_cause():
    inst = line_instance([5.0, -5.0, 8.0, -8.0], robots=2, pairs=[(1, 2), (3, 4)], window=(0.0, 1000.0))
    w = inst.windows.copy()
    w[0] = w[1] = [5.0, 5.2]
    inst = inst.replace(windows=w)
    ex = explain(inst, "ca", "fake")
    assert ex.nodes == (1, 2) and ex.pairs == ((1, 2),)
    assert "without serving conflict pairs [[1, 2]] at once" in ex.lines()[0]
    assert explain(inst, "cua", "fake").feasible
    assert explain(generate("A", 5, 2, seed=0), "ca", "fake").feasible


def test_precheck_causes_need_no_solve():
    inst = line_instance([3.0, 5.0], robots=1, window=(0.0, 100.0))
    w = inst.windows.copy()
    w[0] = [0.0, 1.0]
    ex = explain(inst.replace(windows=w), "ca", "fake")
    assert ex.causes and ex.solves == 0 and not fake_engine.CALLS
    assert ex == Explanation(False, ex.causes)


def test_subinstance_keeps_the_model_only_with_the_instances_own_pairs():
    inst = generate("B", 8, 2, seed=4, conflicts="main_lobe")
    sub = subinstance(inst, [2, 5, 7])
    assert sub.n == 3 and sub.robots == 2 and sub.conflict_spec == {"model": "main_lobe"}
    np.testing.assert_array_equal(sub.xy, inst.xy[[1, 4, 6]])
    explicit = subinstance(inst, [2, 5, 7], pairs=np.array([[2, 7]]))
    assert explicit.conflict_spec == {} and explicit.conflicts.tolist() == [[1, 3]]


def test_a_solve_that_times_out_without_a_plan_is_undecided_not_feasible(monkeypatch, tmp_path, capsys):
    """The first solve hitting its limit with no plan once printed "the instance is feasible"
    (exit 0) for a 1,000-node instance nobody had solved."""
    import beamroute.explain as ex_mod
    from beamroute.cli import main
    from beamroute.formats import write_instance
    from beamroute.solvers.result import Result, Status, Termination

    def timed_out(instance, scheme, solver, **kw):
        return Result(
            status=Status.TIME_LIMIT_NO_SOLUTION,
            termination=Termination.TIME_LIMIT,
            scheme=scheme,
            solver="fake",
            solver_version="1",
            runtime=0.0,
            message="no plan in time",
        )

    monkeypatch.setattr(ex_mod, "solve", timed_out)
    inst = generate("A", 6, 2, seed=1)
    ex = explain(inst)
    assert ex.undecided and "undecided" in ex.lines()[0] and "feasible:" not in ex.lines()[0]
    write_instance(tmp_path / "i.json", inst)
    assert main(["explain", str(tmp_path / "i.json")]) == 1
    assert "undecided" in capsys.readouterr().out
    assert not Explanation(True).undecided
