"""The options every command shares, declared once: one spelling, one default, one help.

``--solver`` (default ``auto`` everywhere, choices from the registry), ``--time-limit``,
``--seed``, the objective group (``--objective``, ``--weights``, ``--rate-weight``) and its one
parser (:func:`objective_from_options`), ``--service-s``, ``-o/--out``, ``-q/--quiet`` and the
input format (``--input-format``). A command declares its options with these factories and
passes only what differs in meaning (what ``auto`` picks there, what the time limit limits).

Old spellings stay accepted as hidden, deprecated aliases (:class:`Alias`,
:func:`add_aliases`): ``--service`` and ``--task-service-s`` for ``--service-s``,
``--format`` for ``--input-format`` on the commands that read an instance, ``--no-progress``
for ``--quiet``; each prints one ``warning:`` line naming the new spelling.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import typer
from typer._click.core import ParameterSource
from typer._click.globals import get_current_context

from ..channel import INTERFERENCE_MODES, RadioMap
from ..objective import Objective, ObjectiveError
from ..solvers import registry
from ..solvers.options import MAX_SEED
from .app import fail
from .common import FileFormat, Interference, ObjectiveKind, check_solver

__all__ = ["AUTO", "anytime_help", "aliased", "interference_option", "Alias", "add_aliases", "anytime_engine",
           "resolve_anytime", "solver_option",
           "time_limit_option", "seed_option", "objective_option", "weights_option", "rate_weight_option",
           "objective_from_options", "service_option", "out_option", "quiet_option", "input_format_option",
           "params_file_option", "SERVICE_ALIASES", "QUIET_ALIASES", "FORMAT_ALIASES", "WEIGHTS_DEFAULT"]

#: the one default of ``--solver`` on every command
AUTO = "auto"

#: the default of ``--weights`` (``a,b`` of ``a·travel_time + b·makespan``) on every command
WEIGHTS_DEFAULT = "1,1"


def _check_solver(value: str) -> str:
    return check_solver(value)


def solver_option(auto: str) -> Any:
    """``--solver ENGINE``: ``auto`` (the default; ``auto`` says what it picks on this command)
    or an engine of the registry (checked while the command line is parsed)."""
    return typer.Option(AUTO, "--solver", metavar="ENGINE", callback=_check_solver,
                        help=f"Engine: auto (default: {auto}) or {', '.join(registry.ENGINES)}.")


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
    return typer.Option(None, "--params", metavar="FILE.toml",
                        help="Engine knobs from TOML: a table [ENGINE] of knob = value per engine (unknown knobs are "
                             "an error); the engine flags below win.")


def time_limit_option(default: float | None, help: str) -> Any:
    """``--time-limit SECONDS`` (> 0) with the command's default and its meaning there."""
    return typer.Option(default, "--time-limit", min=1e-9, metavar="SECONDS", help=help)


def _check_seed(value: int) -> int:
    if not 0 <= value <= MAX_SEED:
        raise fail(f"--seed: give a whole number in [0, {MAX_SEED}] (the engines' seed range), got {value}")
    return value


def seed_option(default: int = 0, help: str = "Solver seed.") -> Any:
    """``--seed N``, a whole number in the engines' seed range ``[0, MAX_SEED]`` (checked while
    the command line is parsed; one line naming the range)."""
    return typer.Option(default, "--seed", metavar="N", callback=_check_seed, help=f"{help} [0, {MAX_SEED}]")


def objective_option() -> Any:
    """``--objective KIND``: what every plan minimises (default ``travel_time``, the paper's)."""
    return typer.Option(ObjectiveKind("travel_time"), "--objective",
                        help="What to minimise: travel_time (the paper's), makespan, weighted (--weights) or "
                             "rate_aware (travel + λ·Mbit lost to interference, --rate-weight).")


def weights_option() -> Any:
    """``--weights a,b`` of ``weighted``."""
    return typer.Option(WEIGHTS_DEFAULT, "--weights", metavar="A,B",
                        help="With --objective weighted: a,b for a·travel_time + b·makespan.")


def rate_weight_option() -> Any:
    """``--rate-weight λ`` of ``rate_aware``."""
    return typer.Option(None, "--rate-weight", metavar="λ",
                        help="With --objective rate_aware: seconds of travel worth one Mbit of data lost to "
                             "interference.")


def _weights(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise fail(f"--weights: expected two numbers a,b (e.g. 1,0.5), got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or min(a, b) < 0 or a + b <= 0:
        raise fail(f"--weights: need finite a, b >= 0 and not both 0, got {text!r}")
    return a, b


def objective_from_options(kind: ObjectiveKind | str, weights: str = WEIGHTS_DEFAULT,
                           rate_weight: float | None = None, interference: str = "all",
                           radio_map: RadioMap | None = None) -> Objective:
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


def service_option(default: float, help: str) -> Any:
    """``--service-s SECONDS`` (> 0): a task's service time."""
    return typer.Option(default, "--service-s", min=1e-9, metavar="SECONDS", help=help)


def out_option(help: str, default: Any = ...) -> Any:
    """``-o/--out PATH``: the command's output (required unless ``default`` is given)."""
    return typer.Option(default, "--out", "-o", help=help)


def quiet_option(what: str = "live progress") -> Any:
    """``-q/--quiet``: no progress on stderr (it is drawn on a terminal only)."""
    return typer.Option(False, "--quiet", "-q", help=f"No {what} on stderr (shown on a terminal only).")


def interference_option(help: str = "Interference model of the rates.") -> Any:
    """``--interference all|paired_only`` (choices: the channel's modes; default ``all``)."""
    return typer.Option(Interference(INTERFERENCE_MODES[0]), "--interference", help=help)


def input_format_option() -> Any:
    """``--input-format json|solomon|vrplib``: the format of the instance FILE read."""
    return typer.Option(FileFormat("json"), "--input-format", help="Format of the instance FILE.")


# --- deprecated spellings -------------------------------------------------------------------------

@dataclass(frozen=True)
class Alias:
    """An old spelling of an option: hidden, accepted, with a one-line deprecation notice.

    Attributes:
        old: the old option (``--task-service-s``).
        new: the option it stands for (``--service-s``).
        param: the command parameter of ``new`` (``service_s``).
        type: the value's type (``bool`` for a flag).
        value: for a flag, the value ``param`` takes when the flag is given (``--no-progress``:
            ``quiet=True``).
    """

    old: str
    new: str
    param: str
    type: Any = float
    value: Any = None

    @property
    def key(self) -> str:
        """The alias's parameter name in the command's signature."""
        return "alias_" + self.old.lstrip("-").replace("-", "_")


#: ``--service-s``'s old spellings (``generate``, ``simulate``)
SERVICE_ALIASES = (Alias("--service", "--service-s", "service_s"),
                   Alias("--task-service-s", "--service-s", "service_s"))
#: ``--quiet``'s old spellings (``reproduce``: ``--progress/--no-progress``)
QUIET_ALIASES = (Alias("--no-progress", "--quiet", "quiet", bool, True),
                 Alias("--progress", "--quiet", "quiet", bool, False))
#: ``--input-format``'s old spelling on the commands that read an instance
FORMAT_ALIASES = (Alias("--format", "--input-format", "fmt", FileFormat),)


def _alias_option(alias: Alias) -> Any:
    if alias.type is bool:
        return typer.Option(False, alias.old, hidden=True)
    return typer.Option(None, alias.old, hidden=True)


def add_aliases(func: Callable[..., Any], aliases: Sequence[Alias]) -> Callable[..., Any]:
    """``func`` (a typer command) that also takes each alias's old spelling, hidden from
    ``--help``: given, it prints ``warning: OLD is deprecated; use NEW`` and sets NEW's parameter
    (both given: one-line error, exit 2)."""
    sig = inspect.signature(func, eval_str=True)
    params = list(sig.parameters.values())
    names = {p.name for p in params}
    for a in aliases:
        if a.param not in names:
            raise TypeError(f"alias {a.old}: the command has no parameter {a.param!r}")
    extra = [inspect.Parameter(a.key, inspect.Parameter.POSITIONAL_OR_KEYWORD,
                               default=_alias_option(a), annotation=bool if a.type is bool else a.type | None)
             for a in aliases]

    @functools.wraps(func)
    def command(**kwargs: Any) -> Any:
        ctx = get_current_context(silent=True)
        for a in aliases:
            given = kwargs.pop(a.key)
            if given is None or given is False:
                continue
            if ctx is not None and ctx.get_parameter_source(a.param) is ParameterSource.COMMANDLINE:
                raise fail(f"{a.old} and {a.new} are one option; give {a.new} only")
            typer.echo(f"warning: {a.old} is deprecated; use {a.new}", err=True)
            kwargs[a.param] = a.value if a.type is bool else given
        return func(**kwargs)

    command.__signature__ = sig.replace(parameters=params + extra)  # type: ignore[attr-defined]
    command.__annotations__ = {p.name: p.annotation for p in params + extra}
    return command


def aliased(aliases: Sequence[Alias]) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """:func:`add_aliases` as a decorator, under ``@app.command(...)``."""
    return lambda func: add_aliases(func, aliases)
