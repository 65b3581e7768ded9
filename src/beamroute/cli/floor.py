"""The floor part of ``beamroute generate`` (``--floor FILE``).

The floor file is read by :func:`beamroute.formats.floors.read_floor` (format from the file) and the
instance built by :func:`beamroute.formats.floor_instance.floor_instance`; here the command line's
options are checked against each other and every error becomes one line, exit 2.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import typer

from ..formats.floor_instance import floor_instance
from ..formats.floors import read_floor
from ..instance import Instance
from ..instance_fields import InstanceWarning
from .app import fail
from .common import parse_xy

__all__ = ["generate_on_floor", "FLOOR_ONLY", "NOT_WITH_FLOOR", "ENERGY_OPTIONS"]

#: The charger and battery options of ``generate --floor`` and the argument of
#: :func:`~beamroute.formats.floor_instance.floor_instance` each sets (``docs/floors.md``,
#: "Chargers and batteries"); ``None`` (not given) leaves the builder's default.
ENERGY_OPTIONS = {
    "--chargers": "chargers",
    "--charge-rate-w": "charge_rate_w",
    "--charger-capacity": "charger_capacity",
    "--battery-wh": "battery_wh",
    "--initial-wh": "initial_wh",
    "--reserve-wh": "reserve_wh",
    "--wh-per-m": "wh_per_m",
    "--wh-per-service-s": "wh_per_service_s",
}
#: Options that only mean something with ``--floor``.
FLOOR_ONLY = ("--tasks", "--random-tasks", "--level", "--station-capacity", "--mutex", "--balance", *ENERGY_OPTIONS)
#: ``generate`` options a floor replaces.
NOT_WITH_FLOOR = ("--scenario", "--nodes", "--layout", "--rings")


def generate_on_floor(
    floor: Path,
    robots: int,
    *,
    tasks: str | None,
    random_tasks: int | None,
    level: str | None,
    depot: str | None,
    bs: str | None,
    cell_side: float | None,
    seed: int,
    given: dict[str, Any],
    **params: Any,
) -> Instance:
    """The instance of ``generate --floor``; ``given`` holds the :data:`NOT_WITH_FLOOR` options
    that were set (each an exit-2 error), ``params`` the instance parameters (service, speed,
    windows, conflicts, beams, allow_wait, and the :data:`ENERGY_OPTIONS` given)."""
    for option, value in given.items():
        if value is not None:
            raise fail(f"{option} does not apply with --floor (the floor's vertices are the nodes); drop it")
    if tasks is None and random_tasks is None and Path(floor).suffix.lower() not in (".csv", ".tsv", ".txt"):
        raise fail("--floor needs its tasks: --tasks NAME,NAME,… (vertex names) or --random-tasks N")
    names = None if tasks is None else [t for t in tasks.split(",")]
    if names is not None and any(not t.strip() for t in names):
        raise fail(f"--tasks: an empty name in {tasks!r}; give vertex names separated by commas")
    fl = read_floor(floor, level=level)
    bs_xy = None if bs is None else parse_xy(bs, "--bs")
    with warnings.catch_warnings(record=True) as caught:  # batteries but no chargers: one line on stderr
        warnings.simplefilter("always", InstanceWarning)
        inst = floor_instance(
            fl,
            robots,
            tasks=names,
            random_tasks=random_tasks,
            depot=depot,
            seed=seed,
            bs_xy=bs_xy,
            cell_side=cell_side,
            name=f"{Path(floor).stem}-k{robots}-s{seed}",
            **params,
        )
    for w in caught:  # as the CLI shows any warning (app.py): one line, numpy's RuntimeWarnings not
        if not issubclass(w.category, RuntimeWarning):
            typer.echo(f"warning: {' '.join(str(w.message).split())}", err=True)
    return inst
