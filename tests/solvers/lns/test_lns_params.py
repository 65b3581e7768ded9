"""LNSParams: a misspelt knob is refused with the right name, every knob is range-checked, the
tables load from and dump to TOML, the ruin operators are drawn by name."""

from __future__ import annotations

from pathlib import Path

import pytest

from beamroute.instance import generate
from beamroute.solvers import SolveError, solve
from beamroute.solvers.lns.params import _RANGES, GROUPS, RUIN_OPERATORS, LNSParams, Ruin
from beamroute.solvers.options import load_params_toml

EXAMPLE = Path(__file__).parents[3] / "examples" / "heuristic_params.toml"


def _knob(p: LNSParams, name: str):
    """A knob's value by its flat name (through its table)."""
    assert name in LNSParams.knobs()
    return p.as_dict()[name]


def test_misspelt_param_names_the_known_one():
    inst = generate("A", 5, 2, seed=0)
    with pytest.raises(SolveError, match="'iterations'"):
        solve(inst, "ca", "heuristic", params={"iteration": 5})
    with pytest.raises(SolveError, match="'kick_span'"):
        LNSParams.from_dict({"kick_spam": 5})


def test_every_field_but_the_table_ones_is_checked_by_type():
    names = set(LNSParams.knobs())
    assert set(_RANGES) <= names
    # tuples, tables and switches have no range: their type is checked
    assert names - set(_RANGES) == {"temperature", "weights", "weights_conflict", "time_warp"}
    with pytest.raises(SolveError, match="time_warp"):
        LNSParams(time_warp=1)


@pytest.mark.parametrize("name", sorted(_RANGES))
def test_range_check(name):
    lo, hi, closed = _RANGES[name]
    default = _knob(LNSParams(), name)
    whole = isinstance(default, int) or name in ("iterations", "max_remove")
    below = lo - 1 if whole else (lo - 0.5 if closed else lo)
    other = {"remove_min": 1} if name == "remove_max" else {}  # remove_max >= remove_min
    with pytest.raises(SolveError, match=name):
        LNSParams(**other, **{name: int(below) if whole else float(below)})
    lowest = int(lo) if whole and closed else (int(lo) + 1 if whole else (lo if closed else lo + 0.5))
    assert _knob(LNSParams(**other, **{name: lowest}), name) == lowest
    if hi != float("inf"):
        with pytest.raises(SolveError, match=name):
            LNSParams(**{name: hi + 0.5})


def test_cross_field_checks():
    with pytest.raises(SolveError, match="remove_max"):
        LNSParams(remove_min=40)
    with pytest.raises(SolveError, match="weights must be probabilities"):
        LNSParams(weights={"string": 0.5, "related": 0.5, "random": 0.5})
    with pytest.raises(SolveError, match=r"weights_conflict\['conflict'\] must be a probability"):
        LNSParams(weights_conflict={"string": 1.0, "conflict": -0.1})
    with pytest.raises(SolveError, match="did you mean 'string'"):
        LNSParams(weights={"strings": 1.0})
    with pytest.raises(SolveError, match="unknown ruin operator in weights 'conflict'"):
        LNSParams(weights={"string": 0.5, "conflict": 0.5})  # conflict removal only while pairs collide
    with pytest.raises(SolveError, match="temperature"):
        LNSParams(temperature=(0.0, 0.1))
    with pytest.raises(SolveError, match="must be a whole number"):
        LNSParams(kick_span=10.5)


def test_tables_group_the_knobs_and_flat_names_reach_them():
    p = LNSParams(iterations=40, ruin={"max_string": 5}, local_search={"kick": 0.1})
    assert p.budget.iterations == 40 and p.ruin.max_string == 5 and p.local_search.kick == 0.1
    assert p.ruin.min_remove == Ruin().min_remove  # the rest of a table keeps its defaults
    assert LNSParams(ruin={"max_string": 5}, max_string=7).ruin.max_string == 7  # the flat knob wins
    assert LNSParams.from_dict({"ruin": {"max_string": 5}}) == LNSParams(max_string=5)
    assert p.replace(kick=0.3).local_search.kick == 0.3 and p.replace(kick=0.3).budget.iterations == 40
    assert set(p.tables()) == set(GROUPS) and p.tables()["budget"]["iterations"] == 40
    with pytest.raises(SolveError, match="did you mean 'max_string'"):
        LNSParams(ruin={"max_strin": 5})
    with pytest.raises(SolveError, match=r"\[ruin\] must be a table"):
        LNSParams(ruin=5)


def test_toml_round_trip_and_the_params_file_form(tmp_path):
    p = LNSParams(iterations=40, bound_time=0.5, weights={"random": 0.5, "string": 0.5}, temperature=(0.4, 0.02))
    text = p.to_toml()
    assert "[heuristic.budget]" in text and "[heuristic.ruin]" in text and "max_remove" not in text  # None: left out
    assert LNSParams.from_toml(text) == p
    assert LNSParams.from_toml(p.to_toml(prefix="")) == p
    f = tmp_path / "p.toml"
    f.write_text(text)
    assert LNSParams.from_dict(load_params_toml(f)["heuristic"]) == p
    with pytest.raises(SolveError, match="not valid TOML"):
        LNSParams.from_toml("[budget\n")


def test_the_example_params_file_loads_and_names_every_table():
    tables = load_params_toml(EXAMPLE)["heuristic"]
    assert set(tables) == set(GROUPS)
    p = LNSParams.from_dict(tables)
    assert p != LNSParams() and p.budget.iterations == 2000


def test_ruin_operators_are_drawn_by_name_in_one_order():
    from beamroute.solvers.lns.operators import RUIN_TABLE

    assert tuple(RUIN_TABLE) == RUIN_OPERATORS
    r = Ruin(weights={"route": 0.1, "random": 0.2, "related": 0.25, "string": 0.45})  # written in another order
    assert r.draw(False) == (("string", "related", "random", "route"), (0.45, 0.25, 0.2, 0.1))
    assert r.draw(True)[0] == RUIN_OPERATORS and r.draw(True)[1] == (0.3, 0.15, 0.05, 0.1, 0.4)
    only = Ruin(weights={"random": 1.0})
    assert only.draw(False) == (("random",), (1.0,))


def test_the_same_weights_written_in_another_order_give_the_same_plan():
    inst = generate("A", 12, 3, seed=4)
    shuffled = {"route": 0.1, "random": 0.2, "related": 0.25, "string": 0.45}
    a = solve(inst, "ca", "heuristic", params={"iterations": 60}, seed=3)
    b = solve(inst, "ca", "heuristic", params={"iterations": 60, "ruin": {"weights": shuffled}}, seed=3)
    c = solve(inst, "ca", "heuristic", params={"iterations": 60, "weights": {"random": 1.0}}, seed=3)
    assert a.plan.routes == b.plan.routes and a.objective == b.objective
    assert c.stats.iterations == 60 and c.plan is not None


@pytest.mark.slow
def test_the_cli_reads_the_tables_and_its_flags_override_them(tmp_path, capsys):
    from beamroute.cli import main
    from beamroute.formats import write_instance

    f = tmp_path / "i.json"
    write_instance(f, generate("A", 6, 2, seed=1))
    assert main(["solve", str(f), "--solver", "heuristic", "--params", str(EXAMPLE), "--iterations", "30"]) == 0
    assert "best of 30 ruin-and-recreate iterations" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text("[heuristic.ruin]\nweights = { string = 0.5, strings = 0.5 }\n")
    assert main(["solve", str(f), "--solver", "heuristic", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "did you mean 'string'" in err
