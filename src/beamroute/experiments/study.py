"""A study as a TOML file: ``beamroute reproduce --study FILE.toml``.

A study file states one question in the terms of the paper's sweep, section by section
(every key is optional; a missing one keeps the paper's setting)::

    [study]       runs, sizes, scenarios, robots, service_s, seed, realisations, tie_break
    [network]     beams, cell_side_m, layout ("three_cell" | "hex_grid"), rings
    [channel]     model ("paper", "inf-sl", "inf-dl", "inf-sh", "inf-dh"), draws,
                  noise_figure_db, noise_figures_db, and the model's own parameters
                  (carrier_ghz, clutter_density, clutter_size_m, ...)
    [conflicts]   model ("beam_pairs", "main_lobe", ...)
    [solver]      name, time_limit, seed, rate_aware (λ/λ₀ values), rate_aware_iterations
    [regime]      service_s = [5, 30]: the regime table, one sweep per service time

:func:`load_study` reads it into a :class:`Study` (a :class:`~.config.SweepConfig` and the
regime's service times). A misspelt key or a bad value is a :class:`StudyError` whose one-line
message names the file, the section and the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..channel_models import ChannelModelError, parse_channel
from .config import SweepConfig

__all__ = ["Study", "StudyError", "load_study", "study_from_dict", "SECTIONS"]

#: section → {TOML key → SweepConfig field}; ``None``: handled by the loader itself
SECTIONS: dict[str, dict[str, str | None]] = {
    "study": {
        "runs": "runs",
        "sizes": "sizes",
        "scenarios": "scenarios",
        "robots": "robots",
        "service_s": "service_s",
        "seed": "master_seed",
        "realisations": "realisations",
        "tie_break": "tie_break",
    },
    "network": {"beams": "beams", "cell_side_m": "cell_side_m", "layout": "layout", "rings": "rings"},
    "channel": {
        "model": None,
        "draws": "draws",
        "noise_figure_db": "noise_figure_db",
        "noise_figures_db": "noise_figures_db",
    },
    "conflicts": {"model": "conflicts"},
    "solver": {
        "name": "solver",
        "time_limit": "time_limit",
        "seed": "solver_seed",
        "rate_aware": "rate_aware",
        "rate_aware_iterations": "rate_aware_iterations",
    },
    "regime": {"service_s": None},
}
#: the type each field takes from TOML (TOML integers are accepted where floats are)
_KINDS: dict[str, type] = {
    "runs": int,
    "robots": int,
    "master_seed": int,
    "realisations": int,
    "beams": int,
    "rings": int,
    "draws": int,
    "solver_seed": int,
    "service_s": float,
    "cell_side_m": float,
    "noise_figure_db": float,
    "time_limit": float,
    "rate_aware_iterations": int,
    "tie_break": str,
    "layout": str,
    "conflicts": str,
    "solver": str,
}
_LISTS: dict[str, type] = {"sizes": int, "scenarios": str, "noise_figures_db": float, "rate_aware": float}


class StudyError(ValueError):
    """A study file that cannot be run; the message names the file, section and key."""


@dataclass(frozen=True)
class Study:
    """A study read from a file.

    Attributes:
        config: the sweep (network, channel, conflicts, solver, runs; ``solver`` not yet resolved).
        regime_service_s: service times of the regime table (empty: no table). Each is one
            sweep of ``config`` at that service time; the table crosses them with the noise
            figures ``(noise_figure_db, *noise_figures_db)``.
        source: the file it was read from (``""`` for a dict).
    """

    config: SweepConfig
    regime_service_s: tuple[float, ...] = ()
    source: str = ""

    def settings(self) -> dict[str, Any]:
        """The study's settings as recorded in the report (the sweep's fields and the regime)."""
        return {**self.config.to_dict(), "regime_service_s": list(self.regime_service_s)}


def _typed(where: str, value: Any, kind: type) -> Any:
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise StudyError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise StudyError(f"{where}: expected a whole number, got {value!r}")
        return value
    if not isinstance(value, str):
        raise StudyError(f"{where}: expected a string, got {value!r}")
    return value


def _value(where: str, field: str, value: Any) -> Any:
    if field in _LISTS:
        if not isinstance(value, list):
            raise StudyError(f"{where}: expected a list, e.g. [12, 14], got {value!r}")
        vals = tuple(_typed(where, v, _LISTS[field]) for v in value)
        return tuple(v.upper() for v in vals) if field == "scenarios" else vals
    if field == "time_limit" and value in ("none", "None"):
        return None
    return _typed(where, value, _KINDS[field])


def _spec_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def _channel_spec(where: str, section: dict[str, Any]) -> str:
    """``[channel]``'s model and its parameters as one spec of :func:`parse_channel`."""
    model = section.get("model", "paper")
    if not isinstance(model, str) or not model.strip():
        raise StudyError(f'{where} model: expected a model name like "inf-dh", got {model!r}')
    params = {k: v for k, v in section.items() if SECTIONS["channel"].get(k, "") == ""}
    for k, v in params.items():
        if isinstance(v, (list, dict)) or (isinstance(v, str) and ("," in v or "=" in v)):
            raise StudyError(f"{where} {k}: expected a number or a word, got {v!r}")
    spec = model.strip().lower() + (
        ":" + ",".join(f"{k}={_spec_value(v)}" for k, v in params.items()) if params else ""
    )
    try:
        parse_channel(spec)
    except ChannelModelError as exc:
        raise StudyError(f"{where}: {exc}") from None
    return spec


def study_from_dict(data: dict[str, Any], source: str = "study") -> Study:
    """A :class:`Study` from the parsed TOML ``data``; ``source`` prefixes every error."""
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise StudyError(f"{source}: unknown section [{unknown[0]}]; use {', '.join(f'[{s}]' for s in SECTIONS)}")
    kwargs: dict[str, Any] = {}
    where_of: dict[str, str] = {}
    for name, keys in SECTIONS.items():
        section = data.get(name, {})
        if not isinstance(section, dict):
            raise StudyError(f"{source}: {name} must be a section [{name}], got {section!r}")
        for key, value in section.items():
            where = f"{source}: [{name}] {key}"
            if key not in keys and name != "channel":
                raise StudyError(f"{source}: [{name}] unknown key {key!r}; use {', '.join(keys)}")
            field = keys.get(key)
            if field is None:
                continue
            kwargs[field] = _value(where, field, value)
            where_of[field] = where
    kwargs["channel"] = _channel_spec(f"{source}: [channel]", data.get("channel", {}))
    for field, value in kwargs.items():  # each value alone, so its error names its key
        if field != "channel":
            _check_alone(where_of[field], field, value)
    try:
        config = SweepConfig.with_solver(
            time_limit=kwargs.pop("time_limit", None), seed=kwargs.pop("solver_seed", 0), **kwargs
        )
    except ValueError as exc:
        raise StudyError(f"{source}: {exc}") from None
    regime = data.get("regime", {}).get("service_s", [])
    where = f"{source}: [regime] service_s"
    if not isinstance(regime, list):
        raise StudyError(f"{where}: expected a list of service times, e.g. [5, 30], got {regime!r}")
    services = tuple(_typed(where, w, float) for w in regime)
    if not all(math.isfinite(w) and w > 0 for w in services):
        raise StudyError(f"{where}: service times must be positive finite seconds, got {regime!r}")
    if services and config.realisations < 2:
        raise StudyError(
            f"{source}: [study] realisations: the regime table needs expected rates; set "
            f"realisations >= 2 (30 or more for tight intervals), got {config.realisations}"
        )
    return Study(config, tuple(dict.fromkeys(services)), source)


def _check_alone(where: str, field: str, value: Any) -> None:
    """Build the paper's sweep with this one field changed, to name the key a bad value came from."""
    base = SweepConfig()
    if field == "robots":  # robots is checked against sizes: give it sizes it fits
        base = replace(base, sizes=(max(int(value), 1),) if isinstance(value, int) and value >= 1 else base.sizes)
    try:
        if field in ("time_limit", "solver_seed"):  # fields of the engines' SolveOptions
            SweepConfig.with_solver(**{"time_limit" if field == "time_limit" else "seed": value})
        else:
            replace(base, **{field: value})
    except ValueError as exc:
        raise StudyError(f"{where}: {str(exc).removeprefix('sweep: ')}") from None


def load_study(path: str | Path) -> Study:
    """Read a study file (:mod:`beamroute.experiments.study`).

    Raises:
        StudyError: an unreadable file, bad TOML, an unknown section or key, or a bad value;
            the message is one line naming the key.
    """
    name = Path(path).name
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise StudyError(f"{name}: cannot read the study file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{name}: not valid TOML: {exc}") from None
    return study_from_dict(data, name)
