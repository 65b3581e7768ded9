"""``beamroute fleet-sim --fail`` and ``--drop``: when a virtual vehicle breaks down or loses
its connection (``docs/fleet_link.md``), parsed from ``SERIAL@…`` items."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ArgumentError

__all__ = ["Drop", "parse_fail", "parse_drop"]


def parse_fail(items: list[str], serials: list[str]) -> dict[str, float]:
    """``SERIAL@T`` (simulated seconds after the vehicle's first order) → ``{serial: T}``."""
    out: dict[str, float] = {}
    for item in items:
        serial, sep, t = item.partition("@")
        try:
            when = float(t)
        except ValueError:
            when = math.nan
        if not sep or serial not in serials or not math.isfinite(when) or when < 0:
            raise ArgumentError(
                "fail", f"{item[:60]!r}: expected SERIAL@SECONDS with one of the fleet's serials (e.g. amr2@25)"
            )
        out[serial] = when
    return out


@dataclass(frozen=True)
class Drop:
    """When a vehicle's connection breaks: ``after_s`` simulated seconds after its first order,
    or as its ``at_service``-th service starts; back ``back_s`` later (``None``: for good)."""

    after_s: float | None
    at_service: int | None
    back_s: float | None


def parse_drop(items: list[str], serials: list[str]) -> dict[str, Drop]:
    """``SERIAL@T`` (simulated seconds after the vehicle's first order) or ``SERIAL@sN`` (as its
    N-th service starts), each optionally ``+R`` (back after R simulated seconds) → ``{serial: Drop}``."""
    out: dict[str, Drop] = {}
    for item in items:
        serial, sep, rest = item.partition("@")
        when, plus, back = rest.partition("+")
        t: float | None = None
        k: int | None = None
        try:
            if when.startswith("s"):
                k = int(when[1:])
            else:
                t = float(when)
            r = float(back) if plus else None
        except ValueError:
            t, k, r = math.nan, None, None
        good = (k is not None and k >= 1) or (t is not None and math.isfinite(t) and t >= 0)
        if not sep or serial not in serials or not good or (r is not None and not (math.isfinite(r) and r > 0)):
            raise ValueError(
                f"--drop: {item[:60]!r}: expected SERIAL@SECONDS or SERIAL@sN (its N-th service), "
                "optionally +SECONDS back, with a serial of --serials (e.g. amr2@20, amr2@s2+30)"
            )
        out[serial] = Drop(t, k, r)
    return out
