"""Typed solve options: :class:`SolveOptions` (what every engine honours) and
:class:`EngineParams` (the base of each engine's own frozen knobs, loadable from TOML).

A misspelt option is an error, never ignored: :meth:`SolveOptions.build` and
:meth:`EngineParams.from_dict` raise :class:`SolveError` naming the unknown key and the
closest known one.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import stat
import tomllib
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np

from ..errors import BeamrouteError
from ..objective import Objective, ObjectiveError

if TYPE_CHECKING:
    from ..instance import Instance
    from .result import Result

__all__ = [
    "SolveError",
    "SolveOptions",
    "EngineParams",
    "load_params_toml",
    "ProgressEvent",
    "PROGRESS_EVERY_S",
    "MAX_SEED",
    "WarmStart",
]

#: the largest seed every engine takes as it is: HiGHS's ``random_seed`` is in
#: [0, 2147483647], CP-SAT's is an int32, numpy's generators take no negative seed. A seed
#: outside [0, MAX_SEED] is refused, not folded into the range (two seeds would then give the
#: same run without a word).
MAX_SEED = 2**31 - 1

P = TypeVar("P", bound="EngineParams")

#: a warm start (``SolveOptions.warm_start``): ``(instance, scheme, options, iterations) -> Result``
WarmStart = Callable[["Instance", str, "SolveOptions", int], "Result"]


class SolveError(BeamrouteError, ValueError):
    """A bad argument to :func:`~beamroute.solvers.solve` (unknown engine, scheme, option,
    an objective or capability the engine lacks, …). The CLI prints it in one line, exit 2.

    ``SolveError(reason)``, or ``SolveError(reason, field="seed")`` naming the argument at
    fault (rendered ``solve: seed must be …``; the CLI prints ``--seed: must be …``)."""

    argument = True

    def render(self) -> str:
        return f"solve: {self.field} {self.reason}" if self.field else self.reason


def _unknown(kind: str, key: str, known: list[str]) -> SolveError:
    close = difflib.get_close_matches(key, known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    listed = f"known: {', '.join(sorted(known))}" if known else "there are none"
    return SolveError(f"unknown {kind} {key!r}{hint} ({listed})")


#: seconds between two progress reports of an engine's search loop (at most; an engine may
#: report less often, e.g. CP-SAT only when it finds a solution)
PROGRESS_EVERY_S = 0.2


@dataclass(frozen=True)
class ProgressEvent:
    """A snapshot of a running solve, passed to ``SolveOptions.progress``.

    Attributes:
        elapsed: seconds since the solve started (the portfolio's start for ``auto``).
        phase: what runs now: ``heuristic``, ``cpsat round 2 (time)``, ``bound``, ….
        objective: the best valid plan's objective so far (seconds), ``None`` before the first.
        bound: the best proven lower bound so far (seconds), ``None`` when there is none yet.
        iterations: the engine's iterations so far (LNS iterations, CP-SAT solutions), if it counts them.
    """

    elapsed: float
    phase: str
    objective: float | None = None
    bound: float | None = None
    iterations: int | None = None

    @property
    def gap(self) -> float | None:
        """``(objective − bound) / |objective|``, ``None`` without both (as ``Result.gap``)."""
        if self.objective is None or self.bound is None or not math.isfinite(self.objective) or self.objective == 0:
            return None
        return max(0.0, (self.objective - self.bound) / abs(self.objective))


@dataclass(frozen=True, kw_only=True)
class SolveOptions:
    """What every engine honours.

    Attributes:
        time_limit: wall-clock seconds for the engine (``None``: no limit, or the engine's own
            budget, e.g. the heuristic's iterations).
        seed: the engine's random seed (same seed, same plan at one thread), a whole number
            in ``[0, MAX_SEED]``.
        threads: engine threads (1: deterministic); at most the engine's
            ``Capabilities.max_threads`` (checked by :func:`~beamroute.solvers.registry.check_request`).
        objective: what to minimise (:class:`~beamroute.objective.Objective`; a kind name is
            accepted and converted).
        max_route_duration: optional cap on every robot's time away from the depot, seconds:
            the depot window becomes ``[e_0, min(l_0, e_0 + D)]``
            (:func:`~beamroute.solvers.with_max_route_duration`), so every engine gets it.
        check: run the cheap infeasibility checks of :func:`beamroute.feasibility.precheck`
            before solving; a cause found there is returned as ``infeasible``.
        initial: optional starting routes, one list of visit nodes per robot covering every
            visit node once (e.g. an earlier plan's routes), for engines that take them
            (``Capabilities.initial``); they need not be feasible. An engine that plans optional
            tasks (``Capabilities.shift_rules``) accepts routes that leave them out (dropped).
        progress: optional ``callback(ProgressEvent)`` the engines call while they search
            (the heuristic at most every :data:`PROGRESS_EVERY_S` seconds, CP-SAT on each
            solution and round); it must return quickly and may be called from a solver thread.
            It does not change the search (same seed, same plan).
        warm_start: optional ``warm_start(instance, scheme, options, iterations) -> Result``, a
            short heuristic run (``options``: its time limit, seed and objective; at most
            ``iterations`` iterations) that an engine with ``Capabilities.warm_start`` calls when
            it has no plan and finding one is hard. :func:`~beamroute.solvers.api.solve` (and
            the portfolio ``auto``) injects the registry's heuristic, so no engine loads another;
            ``None``: no warm start.
    """

    time_limit: float | None = None
    seed: int = 0
    threads: int = 1
    objective: Objective = field(default_factory=Objective)
    max_route_duration: float | None = None
    check: bool = True
    initial: tuple[tuple[int, ...], ...] | None = None
    progress: Callable[[ProgressEvent], None] | None = field(default=None, compare=False, repr=False)
    warm_start: WarmStart | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        tl = self.time_limit
        if tl is not None and (
            isinstance(tl, bool) or not isinstance(tl, (int, float)) or not (tl > 0 and math.isfinite(tl))
        ):
            raise SolveError(f"solve: time_limit must be a positive number of seconds, got {tl!r}")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or not (0 <= self.seed <= MAX_SEED)
        ):
            raise SolveError(
                f"must be a whole number in [0, {MAX_SEED}] (the engines' 32-bit seed range), got {self.seed!r}",
                field="seed",
            )
        object.__setattr__(self, "seed", int(self.seed))
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) or self.threads < 1:
            raise SolveError(f"solve: threads must be a whole number >= 1, got {self.threads!r}")
        obj = self.objective
        if isinstance(obj, str):
            try:
                obj = Objective(obj)
            except ObjectiveError as exc:
                raise SolveError(f"solve: {exc}") from None
            object.__setattr__(self, "objective", obj)
        if not isinstance(obj, Objective):
            raise SolveError(f"solve: objective must be an Objective or a kind name, got {obj!r}")
        d = self.max_route_duration
        if d is not None and (isinstance(d, bool) or not isinstance(d, (int, float)) or not 0 < d < math.inf):
            raise SolveError(f"must be a positive finite number of seconds, got {d!r}", field="max_route_duration")
        if not isinstance(self.check, bool):
            raise SolveError(f"solve: check must be True or False, got {self.check!r}")
        if self.initial is not None:
            try:
                routes = tuple(tuple(_whole(v) for v in r) for r in self.initial)
            except (TypeError, ValueError):
                raise SolveError("solve: initial must be a list of routes, each a list of visit-node numbers") from None
            object.__setattr__(self, "initial", routes)
        if self.progress is not None and not callable(self.progress):
            raise SolveError(f"solve: progress must be a callable taking a ProgressEvent, got {self.progress!r}")
        if self.warm_start is not None and not callable(self.warm_start):
            raise SolveError(
                f"solve: warm_start must be a callable (instance, scheme, options, iterations) -> "
                f"Result, got {self.warm_start!r}"
            )

    def initial_routes(self, n: int, robots: int, optional: np.ndarray | None = None) -> list[list[int]] | None:
        """``initial`` as lists, checked to give one route per robot covering nodes 1..n once;
        ``optional``: ``[n + 1]`` bool, the visit nodes the routes may leave out (dropped optional
        tasks, ``Instance.optional``; ``None``: none)."""
        if self.initial is None:
            return None
        routes = [list(r) for r in self.initial]
        nodes = [v for r in routes for v in r]
        drop = np.zeros(n + 1, dtype=bool) if optional is None else np.asarray(optional, dtype=bool)
        may_drop = bool(drop.any())
        need = {v for v in range(1, n + 1) if not drop[v]}
        if len(routes) != robots or len(set(nodes)) != len(nodes) or not need <= set(nodes) <= set(range(1, n + 1)):
            raise SolveError(
                "solve: initial must give one route per robot covering every visit node once"
                + (" (optional tasks may be left out)" if may_drop else "")
            )
        return routes

    @classmethod
    def build(cls, base: SolveOptions | None = None, **fields: Any) -> SolveOptions:
        """``base`` (default: the defaults) with ``fields`` replaced; an unknown field is a
        :class:`SolveError`. ``objective`` may be a kind name; ``weights=(a, b)`` is folded into
        it (the one place the old keyword survives)."""
        known = [f.name for f in dataclasses.fields(cls)]
        weights = fields.pop("weights", None)
        for key in fields:
            if key not in known:
                raise _unknown("solve option", key, known + ["weights"])
        opts = dataclasses.replace(base, **fields) if base is not None else cls(**fields)
        if weights is not None:
            try:
                obj = Objective(opts.objective.kind, tuple(weights))
            except (ObjectiveError, TypeError) as exc:
                raise SolveError(f"solve: {exc}") from None
            opts = dataclasses.replace(opts, objective=obj)
        return opts


def _whole(v: Any) -> int:
    """``v`` as an int if it is a whole number (not a bool, float or string)."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise ValueError(v)
    return int(v)


def _check_value(owner: str, name: str, hint: Any, value: Any) -> Any:
    """``value`` converted to the field's annotated type, or a :class:`SolveError`."""
    if hint is Any:
        return value
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return _check_union(owner, name, args, value)
    if origin is tuple:
        return _check_tuple(owner, name, args, value)
    if hint is bool or hint is int or hint is float or hint is str:
        return _check_scalar(owner, name, hint, value)
    if origin is dict or hint is dict:
        if not isinstance(value, Mapping):
            raise SolveError(f"{owner}: {name} must be a table of key = value, got {value!r}")
        return dict(value)
    if origin is list or hint is list:
        if not isinstance(value, (list, tuple)):
            raise SolveError(f"{owner}: {name} must be a list, got {value!r}")
        return [list(map(int, r)) if isinstance(r, (list, tuple)) else r for r in value]
    return value


def _check_union(owner: str, name: str, args: tuple[Any, ...], value: Any) -> Any:
    """``value`` as the first member type of a union (``X | None``) that accepts it; if none
    does, the first member's error."""
    if value is None and type(None) in args:
        return None
    errors = []
    for a in args:
        if a is type(None):
            continue
        try:
            return _check_value(owner, name, a, value)
        except SolveError as exc:
            errors.append(exc)
    raise errors[0]


def _check_tuple(owner: str, name: str, args: tuple[Any, ...], value: Any) -> tuple[Any, ...]:
    """``value`` as a ``tuple[X, ...]`` (any length) or ``tuple[X, Y]`` (that length)."""
    variadic = len(args) == 2 and args[1] is Ellipsis
    if not isinstance(value, (list, tuple)) or not variadic and len(value) != len(args):
        raise SolveError(f"{owner}: {name} must be a list of {len(args)} values, got {value!r}")
    elem = [args[0]] * len(value) if variadic else list(args)
    return tuple(_check_value(owner, name, h, v) for h, v in zip(elem, value))


def _check_scalar(owner: str, name: str, hint: type, value: Any) -> Any:
    """``value`` as a ``bool``, ``int``, ``float`` (finite; an int becomes a float) or ``str``."""
    if hint is bool:
        if not isinstance(value, bool):
            raise SolveError(f"{owner}: {name} must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SolveError(f"{owner}: {name} must be a whole number, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SolveError(f"{owner}: {name} must be a finite number, got {value!r}")
        return float(value)
    if not isinstance(value, str):
        raise SolveError(f"{owner}: {name} must be a string, got {value!r}")
    return value


@dataclass(frozen=True, kw_only=True)
class EngineParams:
    """Base of each engine's own frozen knobs (PyVRP's ``SolveParams`` is the model).

    A subclass lists its knobs as typed fields with defaults; ``field(metadata={"cli": "--name",
    "help": "…"})`` marks the ones the command line offers (:mod:`beamroute.cli.solve` builds its
    flags from them). ``check()`` is the subclass's range check, run on construction.
    """

    #: the engine these params belong to (its name in the registry)
    engine: ClassVar[str] = ""
    #: range checks run on construction: field → (lowest, highest, whether the lowest is
    #: allowed); a ``None`` value (meaning "the default") is not checked
    ranges: ClassVar[Mapping[str, tuple[float, float, bool]]] = {}

    def __post_init__(self) -> None:
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            flag = f.metadata.get("cli")
            label = f"{f.name} ({flag})" if flag else f.name
            object.__setattr__(self, f.name, _check_value(self.engine, label, hints[f.name], value))
        self._check_ranges()
        self.check()

    def _check_ranges(self) -> None:
        flags = {f.name: f.metadata.get("cli") for f in dataclasses.fields(self)}
        for name, (lo, hi, closed) in self.ranges.items():
            value = getattr(self, name)
            if value is None:
                continue
            if not ((value >= lo if closed else value > lo) and value <= hi):
                label = f"{name} ({flags[name]})" if flags[name] else name
                raise SolveError(f"{self.engine}: {label} must be {_describe(lo, hi, closed, value)}, got {value!r}")

    def check(self) -> None:
        """Checks beyond :attr:`ranges` (relations between knobs; raise :class:`SolveError`)."""

    @classmethod
    def knobs(cls) -> dict[str, tuple[type[EngineParams], dataclasses.Field]]:
        """The flat view of the knobs: each by name, with the class that declares it (params
        grouped in tables, like the heuristic's, list their tables' knobs). The command-line
        flags and :func:`~beamroute.solvers.solve`'s checks read this, not the fields."""
        return {f.name: (cls, f) for f in dataclasses.fields(cls)}

    @classmethod
    def from_dict(cls: type[P], data: Mapping[str, Any]) -> P:
        """Params from a mapping (e.g. a TOML table); an unknown key is a :class:`SolveError`."""
        known = [f.name for f in dataclasses.fields(cls)]
        for key in data:
            if key not in known:
                raise _unknown(f"{cls.engine} parameter", key, known)
        return cls(**dict(data))

    def replace(self: P, **changes: Any) -> P:
        """A copy with ``changes`` (checked like :meth:`from_dict`)."""
        return type(self).from_dict({**self.as_dict(), **changes})

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def _describe(lo: float, hi: float, closed: bool, value: object) -> str:
    """The allowed range in words: ``a whole number >= 1``, ``a probability in [0, 1]``, …"""
    what = "a whole number" if isinstance(value, int) else "a number"
    if (lo, hi) == (0.0, 1.0):
        return "a probability in [0, 1]" if closed else "a share in (0, 1]"
    if math.isinf(hi):
        return f"{what} {'>=' if closed else '>'} {lo:g}"
    return f"{what} in {'[' if closed else '('}{lo:g}, {hi:g}]"


def load_params_toml(path: str | Path) -> dict[str, dict[str, Any]]:
    """The tables of a TOML params file: ``{engine name: {knob: value}}``.

    The file has one table per engine, e.g. ``[heuristic]`` with ``iterations = 2000``; the
    tables are checked against each engine's params class by the registry
    (:func:`beamroute.solvers.registry.params_for`).
    """
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):  # a device (/dev/zero) or FIFO would be read for ever
            raise SolveError(f"params file {path}: not a regular file; give a .toml file")
        if os.stat(path).st_size > 1 << 20:
            raise SolveError(f"params file {path}: larger than 1 MiB; a params file is a few lines of TOML")
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SolveError(f"params file {path}: not UTF-8 text") from None
    except OSError as exc:
        raise SolveError(f"params file {path}: cannot read it ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SolveError(f"params file {path}: not valid TOML ({exc})") from None
    for key, table in data.items():
        if not isinstance(table, dict):
            raise SolveError(f"params file {path}: {key!r} must be a table [{key}] of one engine's knobs")
    return data
