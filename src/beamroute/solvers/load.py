"""Honest refusals: what an engine is asked for against what it can handle, before it runs,
and what else to try after a run that found no plan (``docs/engines.md``, "Refusals").

:func:`check_load` runs before anything is built: a request beyond an engine's measured
``reach`` or above :data:`WARN_MEMORY_SHARE` of the available memory (its ``Engine.need``,
:mod:`.footprint`) gives a :class:`LoadWarning` with the memory it will need, the memory the
machine has and the engines that fit; one whose memory *floor* is above
:data:`~beamroute.resources.MEMORY_SHARE` of it is refused. :func:`fallbacks` names what to try
after engines found no plan. Neither ever names the engine that just ran, and neither names a
command-line flag (the CLI does: ``cli/solve.py``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from ..instance import Instance
from ..resources import MEMORY_SHARE, available_memory
from .footprint import Need
from .options import SolveError, SolveOptions
from .registry import ENGINES, check_request, engine

__all__ = [
    "LoadWarning",
    "check_load",
    "fallbacks",
    "NoPlanAdvice",
    "no_plan_advice",
    "engines_named",
    "WARN_MEMORY_SHARE",
    "AUTO",
]

#: above this share of the available memory a run is warned about before it starts (a floor
#: above :data:`~beamroute.resources.MEMORY_SHARE` of it is refused)
WARN_MEMORY_SHARE = 0.25
#: the portfolio's name among the engines a hint may name
AUTO = "auto"


class LoadWarning(UserWarning):
    """An engine was asked for more than it is expected to handle: ``engine``, the visit nodes
    ``n``, the estimated ``need_bytes`` (``None``: memory is not its limit), the machine's
    ``available_bytes`` (``None`` when unknown) and the engines that ``fit`` (never ``engine``)."""

    def __init__(
        self,
        message: str,
        engine: str,
        n: int,
        need_bytes: float | None,
        available_bytes: int | None,
        fit: tuple[str, ...],
    ) -> None:
        super().__init__(message)
        self.engine, self.n, self.need_bytes = engine, n, need_bytes
        self.available_bytes, self.fit = available_bytes, fit


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def _within(name: str, instance: Instance, scheme: str, options: SolveOptions, avail: int | None) -> bool:
    """Engine ``name`` serves this request within its reach and its memory estimate."""
    e = ENGINES[name]
    if e.capabilities.reach is not None and instance.n > e.capabilities.reach:
        return False
    try:
        check_request(name, instance, scheme, options)
    except SolveError:
        return False
    return (
        e.need is None
        or avail is None
        or e.need(instance, scheme, options.objective).bytes <= WARN_MEMORY_SHARE * avail
    )


def _fitting(name: str, instance: Instance, scheme: str, options: SolveOptions, avail: int | None) -> tuple[str, ...]:
    """The engines other than ``name`` that serve this request within their reach and memory,
    then ``auto`` (the portfolio picks for itself)."""
    return (*(o for o in ENGINES if o != name and _within(o, instance, scheme, options, avail)), AUTO)


def check_load(name: str, instance: Instance, scheme: str, options: SolveOptions) -> LoadWarning | None:
    """Before engine ``name`` starts: a :class:`LoadWarning` when the request is beyond its
    ``reach`` or its memory estimate (``Engine.need``) is above :data:`WARN_MEMORY_SHARE` of the
    available memory, ``None`` when it is within both. The warning says the memory it will need,
    the memory this machine has and the engines that fit (never ``name``). Costs a closed-form
    count (:func:`~.footprint.milp_size`), not a model.

    Raises:
        SolveError: (field ``solver``) the memory floor is above
            :data:`~beamroute.resources.MEMORY_SHARE` of the available memory: it cannot fit.
    """
    e = engine(name)
    reach, n = e.capabilities.reach, instance.n
    need: Need | None = None if e.need is None else e.need(instance, scheme, options.objective)
    avail = available_memory() if need is not None else None
    heavy = need is not None and avail is not None and need.bytes > WARN_MEMORY_SHARE * avail
    far = reach is not None and n > reach
    if not (heavy or far):
        return None
    fit = _fitting(name, instance, scheme, options, avail)
    parts = [f"{name} at n = {n} ({instance.robots} robot(s))"]
    if need is not None:
        has = "unknown" if avail is None else f"{_gib(avail)} available"
        parts.append(
            f"{need.what}: it needs at least {_gib(need.floor)} of memory to start and up to about "
            f"{_gib(need.bytes)} within a minute (this machine: {has})"
        )
    if far:
        parts.append(f"beyond n = {reach} it is not expected to finish in a short run")
    text = "; ".join(parts) + f"; use {' or '.join(fit)}"
    if need is not None and avail is not None and need.floor > MEMORY_SHARE * avail:
        raise SolveError(
            f"{text} (it cannot fit: its floor is more than {MEMORY_SHARE:.0%} of the available memory)", field="solver"
        )
    return LoadWarning(text, name, n, None if need is None else need.bytes, avail, fit)


def engines_named(label: str) -> set[str]:
    """The engines (and ``auto``) a result's solver label names: ``auto(heuristic)`` →
    ``{auto, heuristic}``, ``milp/precheck`` → ``{milp}``."""
    return {w for w in re.split(r"[^a-z_]+", label) if w in ENGINES or w == AUTO}


def fallbacks(ran: Iterable[str], n: int) -> list[str]:
    """What else to try after the engines ``ran`` found no plan on ``n`` visit nodes: the other
    anytime engines within their ``reach`` and ``max_nodes``, then ``auto`` when it did not run
    and one of those is exact (it would bring a proof, not the same search again). Never an
    engine of ``ran``."""
    done = set(ran)
    out = [
        name
        for name, e in ENGINES.items()
        if name not in done
        and e.capabilities.anytime
        and all(limit is None or n <= limit for limit in (e.capabilities.reach, e.capabilities.max_nodes))
    ]
    if AUTO not in done and any(ENGINES[name].capabilities.proves_optimality for name in out):
        out.append(AUTO)
    return out


@dataclass(frozen=True)
class NoPlanAdvice:
    """What to say after a run found no plan in its time: ``engines`` to try instead
    (:func:`fallbacks`), ``exact_ran`` whether an engine that can prove infeasibility ran (if
    none did, no plan found is not a proof there is none), ``ran`` the engines that ran, and
    ``beyond`` the exact engines that did not run, each with the reach ``n`` is beyond."""

    engines: tuple[str, ...]
    exact_ran: bool
    ran: tuple[str, ...]
    beyond: tuple[tuple[str, int], ...]


def no_plan_advice(ran: Iterable[str], n: int) -> NoPlanAdvice:
    """The :class:`NoPlanAdvice` after the engines ``ran`` found no plan on ``n`` visit nodes."""
    done = set(ran)
    beyond = tuple(
        (name, e.capabilities.reach)
        for name, e in ENGINES.items()
        if name not in done
        and e.capabilities.proves_optimality
        and e.capabilities.reach is not None
        and n > e.capabilities.reach
    )
    exact_ran = any(ENGINES[name].capabilities.proves_optimality for name in done if name in ENGINES)
    return NoPlanAdvice(tuple(fallbacks(done, n)), exact_ran, tuple(sorted(done)), beyond)
