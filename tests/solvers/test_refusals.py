"""Honest refusals (``docs/engines.md``, "Refusals"): the MILP's size counted without building
it, a warning before a request beyond an engine's reach or memory, a refusal when it cannot fit,
and hints that never name the engine that just ran."""

from __future__ import annotations

import dataclasses
import importlib
import re
import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from beamroute import generate, solve
from beamroute.cli.app import EXIT_NO_PLAN
from beamroute.fleet import Robot
from beamroute.solvers import SolveError, registry
from beamroute.solvers.api import AutoPhase, AutoStats
from beamroute.solvers.footprint import MILP_BASE_BYTES, milp_need, milp_size
from beamroute.solvers.load import AUTO, LoadWarning, check_load, engines_named, fallbacks
from beamroute.solvers.milp_model import build_milp
from beamroute.solvers.options import SolveOptions
from beamroute.solvers.result import Result, Status, Termination
from conftest import examples, line_instance, one_line_error, run_cli

GIB = 2**30
#: the label each engine puts on its results
LABELS = {"milp": "milp-highs", "cpsat": "cpsat", "heuristic": "heuristic-lns", "brute": "brute"}


# ------------------------------------------------------------------ the MILP's size, not built
@pytest.mark.parametrize(
    "scenario, n, robots, wait",
    [("A", 4, 1, False), ("B", 7, 2, True), ("A", 9, 3, False), ("B", 6, 3, True), ("B", 12, 2, False)],
)
@pytest.mark.parametrize("scheme", ["ca", "cua"])
@pytest.mark.parametrize("objective", ["travel_time", "makespan", "weighted"])
def test_milp_size_is_the_built_models_shape(scenario, n, robots, wait, scheme, objective):
    inst = generate(scenario, n, robots, seed=n, allow_wait=wait)
    model = build_milp(inst, scheme, objective)
    size = milp_size(inst, scheme, objective)
    assert (size.rows, size.cols, size.nonzeros) == (*model.A.shape, model.A.nnz)
    assert size.rows == sum(count for _, count in model.row_names)


@pytest.mark.parametrize("fleet", [(Robot(speed=1.0), Robot(speed=2.5)), (Robot(tasks=(1, 2, 5)), Robot())])
@pytest.mark.parametrize("wait", [False, True])
@pytest.mark.parametrize("objective", ["travel_time", "makespan"])
def test_milp_size_on_mixed_fleets_and_soft_windows(fleet, wait, objective):
    inst = generate("B", 6, 2, seed=3, allow_wait=wait).replace(fleet=fleet, late_weight=[0, 2, 0, 0, 1, 0])
    for scheme in ("ca", "cua"):
        model = build_milp(inst, scheme, objective)
        size = milp_size(inst, scheme, objective)
        assert (size.rows, size.cols, size.nonzeros) == (*model.A.shape, model.A.nnz)


def test_milp_need_grows_with_the_model_and_floor_is_below_the_estimate():
    small, large = (milp_need(line_instance([float(x) for x in range(1, n + 1)], robots=3), "ca") for n in (20, 200))
    for need in (small, large):
        assert MILP_BASE_BYTES < need.floor < need.bytes
        assert "nonzeros" in need.what
    assert large.floor > 50 * (small.floor - MILP_BASE_BYTES)


# ------------------------------------------------------------------ before the run: warn or refuse
def _line(n: int, robots: int = 3):
    return line_instance([float(x) for x in range(1, n + 1)], robots=robots)


def test_milp_at_500_nodes_warns_with_its_memory_and_the_engines_that_fit(monkeypatch):
    monkeypatch.setattr("beamroute.solvers.load.available_memory", lambda: 16 * GIB)
    warning = check_load("milp", _line(500), "ca", SolveOptions.build(None))
    assert isinstance(warning, LoadWarning)
    text = str(warning)
    need = milp_need(_line(500), "ca")
    assert re.search(r"at least \d+(\.\d+)? GiB of memory to start", text), text
    assert f"{need.floor / GIB:.3g} GiB" in text and f"{need.bytes / GIB:.3g} GiB" in text
    assert "16 GiB available" in text
    assert warning.fit == ("heuristic", AUTO)  # cpsat's reach is 50, brute's 7 nodes
    assert text.endswith("; use heuristic or auto")
    assert warning.need_bytes == need.bytes and warning.available_bytes == 16 * GIB


def test_within_reach_and_memory_no_warning(monkeypatch):
    monkeypatch.setattr("beamroute.solvers.load.available_memory", lambda: 16 * GIB)
    opts = SolveOptions.build(None)
    assert check_load("milp", _line(20), "ca", opts) is None
    assert check_load("heuristic", _line(2000), "ca", opts) is None  # no reach, no memory model


def test_a_floor_beyond_the_machine_is_refused_naming_the_engines_that_fit(monkeypatch):
    inst = _line(40)
    floor = milp_need(inst, "ca").floor
    monkeypatch.setattr("beamroute.solvers.load.available_memory", lambda: int(floor))  # 80 % of it is usable
    with pytest.raises(SolveError, match="cannot fit") as info:
        check_load("milp", inst, "ca", SolveOptions.build(None))
    assert info.value.field == "solver"
    assert "use cpsat or heuristic or auto" in str(info.value)
    with pytest.raises(SolveError, match="cannot fit"):
        solve(inst, "ca", "milp", time_limit=1)


@settings(max_examples=examples(40), deadline=None)
@given(
    name=st.sampled_from(sorted(registry.ENGINES)),
    n=st.integers(1, 800),
    avail=st.sampled_from([None, GIB // 4, 4 * GIB, 64 * GIB]),
)
def test_a_load_warning_never_names_the_engine_asked_for(name, n, avail):
    import beamroute.solvers.load as load

    inst = _line(n, robots=min(3, n))
    saved = load.available_memory
    load.available_memory = lambda: avail  # hypothesis and function-scoped fixtures do not mix
    try:
        warning = check_load(name, inst, "cua", SolveOptions.build(None))
    except SolveError as exc:
        warning = None
        assert avail is not None and n > 30 and name == "milp", exc
        named = str(exc).split("; use ")[-1].split(" (")[0].split(" or ")
        assert name not in named
    finally:
        load.available_memory = saved
    if warning is not None:
        assert name not in warning.fit and warning.fit[-1] == AUTO
        assert str(warning).endswith("; use " + " or ".join(warning.fit))
        for other in warning.fit[:-1]:
            reach = registry.ENGINES[other].capabilities.reach
            assert reach is None or n <= reach


def _no_run(instance, scheme, options, params) -> Result:
    """An engine entry that records it ran and finds no plan (the MILP is not built)."""
    warnings.warn("engine started", UserWarning, stacklevel=1)
    return Result(
        status=Status.TIME_LIMIT_NO_SOLUTION,
        termination=Termination.TIME_LIMIT,
        scheme=scheme,
        solver="milp-highs",
        runtime=0.01,
    )


def test_solve_milp_on_500_nodes_warns_on_stderr_before_the_run(monkeypatch, capsys, tmp_path):
    f = tmp_path / "n500.json"
    assert run_cli(["generate", "--scenario", "B", "-n", "500", "--horizon", "20000", "--out", str(f)], capsys)[0] == 0
    cli_app = importlib.import_module("beamroute.cli.app")
    monkeypatch.setitem(
        registry.ENGINES, "milp", dataclasses.replace(registry.ENGINES["milp"], entry=f"{__name__}:_no_run")
    )
    monkeypatch.setattr("beamroute.solvers.load.available_memory", lambda: 16 * GIB)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = cli_app._one_line_warning
        code, out, err = run_cli(["solve", str(f), "--solver", "milp", "--time-limit", "1", "--quiet"], capsys)
    assert code == EXIT_NO_PLAN, err
    lines = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert lines[1] == "warning: engine started", err  # the load warning came first
    first = lines[0]
    assert "milp at n = 500" in first and re.search(r"\d GiB of memory", first), first
    assert first.endswith("use heuristic or auto"), first
    hint = next(ln for ln in out.splitlines() if ln.startswith("hint"))
    assert "--solver heuristic" in hint and "--solver milp" not in hint, hint


def test_solve_refuses_what_cannot_fit_with_exit_2(monkeypatch, capsys):
    monkeypatch.setattr("beamroute.solvers.load.available_memory", lambda: 32 * 2**20)
    code, _, err = run_cli(["solve", "--scenario", "A", "-n", "40", "--solver", "milp", "--quiet"], capsys)
    one_line_error(code, err, "--solver", "milp", "GiB", "cannot fit", "use cpsat or heuristic or auto")


# ------------------------------------------------------------------ after no plan: the hint
def _hint(ran: str, label: str, n: int, phases: tuple[str, ...] = ()) -> str:
    from beamroute.cli.solve import no_plan_hint

    stats = (
        AutoStats("test", [AutoPhase(p, 1.0, "time_limit_no_solution", None, None) for p in phases]) if phases else None
    )
    result = Result(
        status=Status.TIME_LIMIT_NO_SOLUTION, termination=Termination.TIME_LIMIT, scheme="ca", solver=label, stats=stats
    )
    return no_plan_hint(ran, result, n)


def _named(hint: str) -> set[str]:
    return set(re.findall(r"--solver (\w+)", hint))


def test_heuristic_with_no_plan_at_500_never_names_itself():
    hint = _hint("heuristic", "heuristic-lns", 500)
    assert _named(hint) == set(), hint  # no engine within reach brings anything new
    assert "raise --time-limit" in hint and "cpsat up to 50" in hint and "milp up to 30" in hint
    assert "heuristic proves no infeasibility" in hint


def test_auto_that_ran_the_heuristic_names_neither():
    hint = _hint("auto", "auto(heuristic)", 500, ("heuristic",))
    assert not _named(hint) & {"auto", "heuristic"}, hint
    small = _hint("auto", "auto(cpsat)", 20, ("heuristic", "cpsat"))
    assert _named(small) == {"milp"}, small


@settings(max_examples=examples(60), deadline=None)
@given(
    ran=st.sampled_from([*sorted(registry.ENGINES), AUTO]),
    n=st.integers(1, 1000),
    phases=st.lists(st.sampled_from(sorted(registry.ENGINES)), max_size=2, unique=True),
)
def test_the_no_plan_hint_never_names_an_engine_that_ran(ran, n, phases):
    phases = phases if ran == AUTO else []
    label = LABELS.get(ran, f"auto({phases[-1]})" if phases else "auto")
    ran_all = {ran, *phases, *engines_named(label)}
    hint = _hint(ran, label, n, tuple(phases))
    named = _named(hint)
    assert not named & ran_all, hint
    assert named == set(fallbacks(ran_all, n))
    for other in named - {AUTO}:
        caps = registry.ENGINES[other].capabilities
        assert all(limit is None or n <= limit for limit in (caps.reach, caps.max_nodes))


def test_engines_named_reads_result_labels():
    assert engines_named("auto(heuristic)") == {"auto", "heuristic"}
    assert engines_named("milp/precheck") == {"milp"}
    assert engines_named("milp-highs") == {"milp"}
    assert engines_named("heuristic-lns") == {"heuristic"}


def test_report_on_a_file_without_routes_names_other_engines(tmp_path, capsys):
    from beamroute.formats import write_instance

    inst = write_instance(tmp_path / "two.json", line_instance([10.0, -10.0], robots=1, window=(10.0, 11.0)))
    sol = tmp_path / "sol.json"
    code, out, err = run_cli(
        ["solve", str(inst), "--solver", "heuristic", "--time-limit", "0.3", "--quiet", "--json", str(sol)], capsys
    )
    assert code == EXIT_NO_PLAN and "--solver heuristic" not in out, out
    code, _, err = run_cli(["report", str(sol)], capsys)
    one_line_error(code, err, "no routes", "--solver cpsat")
    assert "--solver heuristic" not in err
