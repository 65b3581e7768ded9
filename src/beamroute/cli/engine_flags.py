"""Engine knobs on the command line, built from the engines' own declarations.

Every field of an engine's :class:`~beamroute.solvers.options.EngineParams` dataclass with
``metadata["cli"]`` (e.g. the heuristic's ``iterations`` → ``--iterations``) becomes an
option of every command that runs an engine (``solve``, ``replan``, ``simulate``, ``pareto``,
``reproduce``); :func:`add_engine_flags` adds them to a typer command's signature, so no
engine name is written in the CLI. A flag given with an engine that does not
declare it is a one-line error naming the engines that do; ``--params FILE.toml`` gives any
knob, one table per engine (:func:`~beamroute.solvers.options.load_params_toml`), and the
flags override the file.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer

from ..solvers import registry
from ..solvers.options import EngineParams, SolveError, load_params_toml
from ..solvers.registry import Engine

__all__ = [
    "EngineFlag",
    "cli_fields",
    "engine_flags",
    "declaring",
    "add_engine_flags",
    "engine_knobs",
    "load_params_file",
]

_SCALARS = (bool, int, float, str)


@dataclass(frozen=True)
class EngineFlag:
    """One command-line flag of engine knobs: its name (``--iterations``), value type, help
    and metavar, and ``param``, its parameter name in the command's signature."""

    name: str
    type: type
    help: str
    metavar: str | None
    param: str


def _scalar(cls: type[EngineParams], name: str) -> type:
    """The command-line type of field ``name`` of params class ``cls`` (``int | None`` → ``int``)."""
    hint = typing.get_type_hints(cls.knobs()[name][0])[name]  # the declaring class (a table of grouped params)
    args = (
        [a for a in typing.get_args(hint) if a is not type(None)]
        if typing.get_origin(hint) in (typing.Union, types.UnionType)
        else [hint]
    )
    if len(args) != 1 or args[0] not in _SCALARS:
        raise TypeError(
            f"{cls.__name__}.{name} has metadata 'cli' but type {hint}; a command-line knob must be "
            "a bool, int, float or str (or Optional of one)"
        )
    return args[0]


def cli_fields(params: type[EngineParams]) -> dict[str, dataclasses.Field]:
    """The fields of a params class offered on the command line, by flag (``--iterations``)."""
    out = {}
    for _, f in params.knobs().values():
        flag = f.metadata.get("cli")
        if flag is None:
            continue
        if not (isinstance(flag, str) and flag.startswith("--") and len(flag) > 2):
            raise TypeError(f"{params.__name__}.{f.name}: metadata 'cli' must be a flag like '--name', got {flag!r}")
        out[flag] = f
    return out


def declaring(flag: str, engines: Mapping[str, Engine] | None = None) -> list[str]:
    """The engines whose params declare ``flag``, in registry order."""
    engines = registry.ENGINES if engines is None else engines
    return [name for name, e in engines.items() if flag in cli_fields(e.params)]


def engine_flags(
    engines: Mapping[str, Engine] | None = None, notes: Mapping[str, str] | None = None
) -> list[EngineFlag]:
    """One flag per distinct ``metadata["cli"]`` over the engines' params classes; ``notes``
    adds a command's own words to a flag's help (``{"--iterations": "Here: per re-plan, …"}``).

    Raises:
        TypeError: a declaration that is not a scalar knob, or one flag declared with two types.
    """
    engines = registry.ENGINES if engines is None else engines
    found: dict[str, EngineFlag] = {}
    for e in engines.values():
        for flag, f in cli_fields(e.params).items():
            kind = _scalar(e.params, f.name)
            if flag in found:
                if found[flag].type is not kind:
                    raise TypeError(f"{flag} is declared as {found[flag].type.__name__} and as {kind.__name__}")
                continue
            names = " / ".join(declaring(flag, engines))
            text = str(f.metadata.get("help", f.name.replace("_", " ")))
            note = f" {notes[flag]}" if notes and flag in notes else ""
            found[flag] = EngineFlag(
                flag,
                kind,
                f"With --solver {names}: {text}.{note}",
                f.metadata.get("metavar"),
                "engine_" + flag[2:].replace("-", "_"),
            )
    return sorted(found.values(), key=lambda x: x.name)


def _option(flag: EngineFlag) -> Any:
    decls = [f"{flag.name}/--no-{flag.name[2:]}"] if flag.type is bool else [flag.name]
    return typer.Option(None, *decls, help=flag.help, metavar=flag.metavar)


def _declared_options(sig: inspect.Signature) -> set[str]:
    out: set[str] = set()
    for p in sig.parameters.values():
        for decl in getattr(p.default, "param_decls", None) or ():
            out.update(part for part in decl.split("/") if part.startswith("-"))
    return out


def add_engine_flags(func: Callable[..., Any], flags: list[EngineFlag]) -> Callable[..., Any]:
    """``func`` (a typer command taking ``engine_flags: dict``) with one option per flag.

    The returned command calls ``func`` with the other options as given and
    ``engine_flags={flag name: value}`` for the flags given on the command line.
    """
    sig = inspect.signature(func, eval_str=True)
    base = [p for p in sig.parameters.values() if p.name != "engine_flags"]
    taken = _declared_options(sig)
    for flag in flags:
        if flag.name in taken:
            raise TypeError(f"engine flag {flag.name} clashes with an option of the command")
    extra = [
        inspect.Parameter(
            f.param, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=_option(f), annotation=f.type | None
        )
        for f in flags
    ]

    @functools.wraps(func)
    def command(**kwargs: Any) -> Any:
        given = {f.name: kwargs.pop(f.param) for f in flags}
        return func(**kwargs, engine_flags={k: v for k, v in given.items() if v is not None})

    command.__signature__ = sig.replace(parameters=base + extra)  # type: ignore[attr-defined]
    command.__annotations__ = {p.name: p.annotation for p in base + extra}
    return command


def load_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """The tables of a ``--params`` file, each checked against its engine's params class.

    Raises:
        SolveError: unreadable or invalid TOML, a table that names no engine, an unknown knob
            or a bad value (one line, naming the file).
    """
    tables = load_params_toml(path)
    for name, table in tables.items():
        if name not in registry.ENGINES:
            raise SolveError(
                f"--params {path}: [{name}] is not an engine; give tables named after engines: "
                f"{', '.join(registry.ENGINES)}"
            )
        try:
            registry.ENGINES[name].params.from_dict(table)
        except SolveError as exc:
            raise SolveError(f"--params {path}: [{name}] {exc}") from None
    return tables


def engine_knobs(
    solver: str,
    flags: Mapping[str, Any],
    params_file: str | Path | None = None,
    defaults: Mapping[str, Any] | None = None,
) -> tuple[str, EngineParams | None]:
    """The engine to run and its params from the flags given and the ``--params`` file.

    ``solver="auto"`` is resolved only when knobs are given (they must fit the engine it
    picks). ``defaults``: a command's own defaults of flags (``{"--iterations": 1500}``), for
    an engine that declares them, below the file and the flags. Returns ``(engine name or
    "auto", params or None for the engine's defaults)``.

    Raises:
        SolveError: a flag the engine does not declare ("--iterations is only for --solver
            heuristic"), a bad params file, or a bad value.
    """
    tables = load_params_file(params_file) if params_file is not None else {}
    if not flags and not tables and not defaults:
        return solver, None
    name = registry.resolve_engine(solver)
    fields = cli_fields(registry.ENGINES[name].params)
    base = {fields[flag].name: value for flag, value in (defaults or {}).items() if flag in fields}
    for flag in flags:
        if flag not in fields:
            owners = declaring(flag)
            picked = f" (auto picks {name})" if solver == "auto" else ""
            raise SolveError(
                f"{flag} is only for --solver {' or '.join(owners)}{picked}; drop {flag} or use --solver {owners[0]}"
            )
    knobs = {**base, **tables.get(name, {}), **{fields[flag].name: value for flag, value in flags.items()}}
    if not knobs:
        return name, None
    return name, registry.ENGINES[name].params.from_dict(knobs)
