"""The options every command declares alike, spelled once: ``--time-limit SECONDS``,
``--service-s``, ``-o/--out``, ``-q/--quiet``, and the old spellings as hidden, deprecated
aliases (:class:`Alias`, :func:`add_aliases`): ``--service`` and ``--task-service-s`` for
``--service-s``, ``--no-progress`` for ``--quiet``; each prints one ``warning:`` line naming the
new spelling.

Only typer here (``beamroute serve`` reads it before loading the library); the options that
name the library's engines, seeds and objectives are in :mod:`.solve_options`.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import typer
from typer._click.core import ParameterSource
from typer._click.globals import get_current_context

from .app import fail

__all__ = [
    "Alias",
    "add_aliases",
    "aliased",
    "time_limit_option",
    "service_option",
    "out_option",
    "quiet_option",
    "SERVICE_ALIASES",
    "QUIET_ALIASES",
]


def time_limit_option(default: float | None, help: str) -> Any:
    """``--time-limit SECONDS`` (> 0) with the command's default and its meaning there."""
    return typer.Option(default, "--time-limit", min=1e-9, metavar="SECONDS", help=help)


def service_option(default: float, help: str) -> Any:
    """``--service-s SECONDS`` (> 0): a task's service time."""
    return typer.Option(default, "--service-s", min=1e-9, metavar="SECONDS", help=help)


def out_option(help: str, default: Any = ...) -> Any:
    """``-o/--out PATH``: the command's output (required unless ``default`` is given)."""
    return typer.Option(default, "--out", "-o", help=help)


def quiet_option(what: str = "live progress") -> Any:
    """``-q/--quiet``: no progress on stderr (it is drawn on a terminal only)."""
    return typer.Option(False, "--quiet", "-q", help=f"No {what} on stderr (shown on a terminal only).")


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
SERVICE_ALIASES = (
    Alias("--service", "--service-s", "service_s"),
    Alias("--task-service-s", "--service-s", "service_s"),
)
#: ``--quiet``'s old spellings (``reproduce``: ``--progress/--no-progress``)
QUIET_ALIASES = (
    Alias("--no-progress", "--quiet", "quiet", bool, True),
    Alias("--progress", "--quiet", "quiet", bool, False),
)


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
    extra = [
        inspect.Parameter(
            a.key,
            inspect.Parameter.POSITIONAL_OR_KEYWORD,
            default=_alias_option(a),
            annotation=bool if a.type is bool else a.type | None,
        )
        for a in aliases
    ]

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
