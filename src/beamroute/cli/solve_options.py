"""The shared options that name the library's own things: ``--solver`` (default ``auto`` on
every command, choices from the registry; :func:`resolve_anytime` for the commands that plan many
times under a short budget), ``--seed`` (the engines' range), ``--params``, the objective group
(``--objective``, ``--weights``, ``--rate-weight``) and its one parser
(:func:`objective_from_options`), ``--interference`` and ``--input-format`` (with ``--format``,
its old spelling, as an alias). The options without library names are in :mod:`.options`.
"""

from __future__ import annotations

import math
from typing import Any

import typer

from ..channel import INTERFERENCE_MODES
from ..objective import Objective, ObjectiveError
from ..radio_maps import RadioMap
from ..solvers import registry
from ..solvers.options import MAX_SEED
from .app import fail
from .common import FileFormat, Interference, ObjectiveKind, check_solver
from .options import Alias

__all__ = [
    "AUTO",
    "WEIGHTS_DEFAULT",
    "FORMAT_ALIASES",
    "solver_option",
    "anytime_engine",
    "anytime_help",
    "resolve_anytime",
    "params_file_option",
    "seed_option",
    "objective_option",
    "weights_option",
    "rate_weight_option",
    "objective_from_options",
    "interference_option",
    "input_format_option",
]

#: the one default of ``--solver`` on every command
AUTO = "auto"

#: the default of ``--weights`` (``a,b`` of ``a·travel_time + b·makespan``) on every command
WEIGHTS_DEFAULT = "1,1"


def _check_solver(value: str) -> str:
    return check_solver(value)


def solver_option(auto: str) -> Any:
    """``--solver ENGINE``: ``auto`` (the default; ``auto`` says what it picks on this command)
    or an engine of the registry (checked while the command line is parsed)."""
    return typer.Option(
        AUTO,
        "--solver",
        metavar="ENGINE",
        callback=_check_solver,
        help=f"Engine: auto (default: {auto}) or {', '.join(registry.ENGINES)}.",
    )


def anytime_engine() -> str:
    """The registry's first engine that does not prove optimality: a plan within any time
    budget (the re-plan engine; ``auto`` of ``replan``, ``simulate`` and ``pareto``)."""
    for name, e in registry.ENGINES.items():
        if not e.capabilities.proves_optimality:
            return name
    return AUTO  # no anytime engine registered: the portfolio


def anytime_help() -> str:
    """What ``auto`` means on the commands that plan many times under a short budget (``--help``)."""
    return f"{anytime_engine()}, a plan within every budget (the same plans as naming it)"


def resolve_anytime(solver: str) -> str:
    """``solver``, with ``auto`` as :func:`anytime_engine` (``replan``, ``simulate``, ``pareto``:
    many plans under a short budget each, the same plans as with that engine named)."""
    return anytime_engine() if solver == AUTO else solver


def params_file_option() -> Any:
    """``--params FILE.toml``: engine knobs, one table per engine (:mod:`.engine_flags`)."""
    return typer.Option(
        None,
        "--params",
        metavar="FILE.toml",
        help="Engine knobs from TOML: a table [ENGINE] of knob = value per engine (unknown knobs are "
        "an error); the engine flags below win.",
    )


def _check_seed(value: int) -> int:
    if not 0 <= value <= MAX_SEED:
        raise fail(f"--seed: give a whole number in [0, {MAX_SEED}] (the engines' seed range), got {value}")
    return value


def seed_option(default: int = 0, help: str = "Solver seed.") -> Any:
    """``--seed N``, a whole number in the engines' seed range ``[0, MAX_SEED]`` (checked while
    the command line is parsed; one line naming the range)."""
    return typer.Option(default, "--seed", metavar="N", callback=_check_seed, help=f"{help} [0, {MAX_SEED}]")


def objective_option(from_file: bool = False) -> Any:
    """``--objective KIND``: what every plan minimises (default ``travel_time``, the paper's;
    ``from_file``: default ``None``, the instance file's own objective, else travel time)."""
    return typer.Option(
        None if from_file else ObjectiveKind("travel_time"),
        "--objective",
        help="What to minimise: travel_time (the paper's), makespan, weighted (--weights) or "
        "rate_aware (travel + λ·Mbit lost to interference, --rate-weight)"
        + ("; default the instance's own objective (a floor's: weighted 1,K), else travel_time." if from_file else "."),
    )


def weights_option() -> Any:
    """``--weights a,b`` of ``weighted``."""
    return typer.Option(
        WEIGHTS_DEFAULT,
        "--weights",
        metavar="A,B",
        help="With --objective weighted: a,b for a·travel_time + b·makespan.",
    )


def rate_weight_option() -> Any:
    """``--rate-weight λ`` of ``rate_aware``."""
    return typer.Option(
        None,
        "--rate-weight",
        metavar="λ",
        help="With --objective rate_aware: seconds of travel worth one Mbit of data lost to interference.",
    )


def _weights(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise fail(f"--weights: expected two numbers a,b (e.g. 1,0.5), got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or min(a, b) < 0 or a + b <= 0:
        raise fail(f"--weights: need finite a, b >= 0 and not both 0, got {text!r}")
    return a, b


def objective_from_options(
    kind: ObjectiveKind | str,
    weights: str = WEIGHTS_DEFAULT,
    rate_weight: float | None = None,
    interference: str = "all",
    radio_map: RadioMap | None = None,
) -> Objective:
    """The :class:`~beamroute.objective.Objective` of ``--objective`` / ``--weights`` /
    ``--rate-weight`` (``rate_aware`` also under the ``--interference`` mode and a radio map);
    a wrong combination is one line naming the option, exit 2."""
    kind = kind.value if isinstance(kind, ObjectiveKind) else kind
    if rate_weight is not None and kind != "rate_aware":
        raise fail("--rate-weight: only with --objective rate_aware")
    try:
        if kind == "rate_aware":
            if rate_weight is None:
                raise fail("--objective rate_aware needs --rate-weight λ (seconds of travel per Mbit lost, e.g. 0.001)")
            return Objective("rate_aware", rate_weight=rate_weight, interference=interference, radio_map=radio_map)
        if kind == "weighted":
            return Objective("weighted", _weights(weights))
        return Objective(kind)
    except ObjectiveError as exc:
        option = "--rate-weight" if kind == "rate_aware" else "--objective"
        raise fail(f"{option}: {exc}") from None


def interference_option(help: str = "Interference model of the rates.") -> Any:
    """``--interference all|paired_only`` (choices: the channel's modes; default ``all``)."""
    return typer.Option(Interference(INTERFERENCE_MODES[0]), "--interference", help=help)


def input_format_option() -> Any:
    """``--input-format json|solomon|vrplib``: the format of the instance FILE read."""
    return typer.Option(FileFormat("json"), "--input-format", help="Format of the instance FILE.")


#: ``--input-format``'s old spelling on the commands that read an instance
FORMAT_ALIASES = (Alias("--format", "--input-format", "fmt", FileFormat),)
