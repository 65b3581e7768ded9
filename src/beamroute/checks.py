"""The edge checks: one definition of each number rule a value from a file or a caller must
pass (finite, positive, whole, within a range, a window in order, a size under a limit), by
field path.

Every reader runs these instead of writing its own: a value that fails raises the reader's own
member of the :class:`~beamroute.errors.BeamrouteError` family (``error``: a callable taking
``(field, reason)``, :class:`~beamroute.errors.FieldError` by default) with the field's path and
a reason that says what was expected and what was given. Booleans and strings are never numbers
(Python counts ``True`` as 1; a file's ``"1e3"`` is text).
"""

from __future__ import annotations

import math
import numbers
import reprlib
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import FieldError

__all__ = ["ErrorFactory", "finite", "number", "positive", "short_repr", "size", "whole", "window", "window_order"]

#: builds the error a failed check raises from ``(field, reason)``
ErrorFactory = Callable[[str, str], Exception]

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxlong, _REPR.maxother = 3, 50, 40, 50
_REPR.maxtuple = _REPR.maxlist = _REPR.maxarray = _REPR.maxdict = _REPR.maxset = _REPR.maxfrozenset = 4


def short_repr(value: Any) -> str:
    """A ``repr`` of ``value`` cut to 60 characters, for error messages: bounded work whatever
    the value (``reprlib``: a few items per level, a few levels — a YAML file's nested aliases
    make a value of billions of items that a plain ``repr`` would build in full)."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a value whose own __repr__ fails: name its type
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 60 else text[:57] + "..."


def _is_real(value: Any) -> bool:
    """``value`` is a real number (a NumPy scalar included), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def number(value: Any, field: str, what: str = "a number", *, error: ErrorFactory = FieldError) -> float:
    """``value`` as a float if it is a real number (finite or not), else ``error(field, "expected
    {what}, got …")``."""
    if not _is_real(value):
        raise error(field, f"expected {what}, got {short_repr(value)}")
    try:
        return float(value)
    except OverflowError:  # an integer beyond ±1.8e308
        return math.inf if value > 0 else -math.inf


def finite(
    value: Any,
    field: str,
    what: str = "a finite number",
    *,
    minimum: float | None = None,
    above: float | None = None,
    error: ErrorFactory = FieldError,
) -> float:
    """``value`` as a finite float, at least ``minimum`` and greater than ``above`` when given.

    Raises (through ``error``): ``expected {what}, got …`` (not a number, NaN, infinite; ``what``:
    ``a finite number of seconds``); ``must be >= {minimum}, got …``; ``must be > {above}, got …``.
    """
    out = number(value, field, what, error=error)
    if not math.isfinite(out):
        raise error(field, f"expected {what}, got {short_repr(value)}")
    if minimum is not None and out < minimum:
        raise error(field, f"must be >= {minimum:g}, got {out:g}")
    if above is not None and not out > above:
        raise error(field, f"must be > {above:g}, got {out:g}")
    return out


def positive(
    value: Any, field: str, what: str = "number", note: str = "", *, error: ErrorFactory = FieldError
) -> float:
    """``value`` as a finite float > 0, else ``error(field, "must be a positive finite {what}{note},
    got …")`` (``what``: ``speed in m/s``, ``number of metres``; ``note``: e.g. `` (omit it for no
    limit)``)."""
    if not (_is_real(value) and _finite_float(value) and value > 0):
        raise error(field, f"must be a positive finite {what}{note}, got {short_repr(value)}")
    return float(value)


def _finite_float(value: Any) -> bool:
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer beyond ±1.8e308
        return False


def _range_words(lo: int | None, hi: int | None) -> str:
    if lo is not None and hi is not None:
        return f" from {lo} to {hi}"
    if lo is not None:
        return f" >= {lo}"
    return f" <= {hi}" if hi is not None else ""


def whole(
    value: Any,
    field: str,
    *,
    lo: int | None = None,
    hi: int | None = None,
    of: str = "",
    integral_floats: bool = False,
    error: ErrorFactory = FieldError,
) -> int:
    """``value`` as an ``int`` in ``lo..hi`` (either end open when ``None``), else ``error(field,
    "must be a whole number{ of <of>}{ range}, got …")``.

    ``integral_floats``: accept a float with a whole value (``3.0``; JSON writers differ), not
    only an integer.
    """
    ok = isinstance(value, (numbers.Integral)) and not isinstance(value, (bool, np.bool_))
    if not ok and integral_floats and _is_real(value):
        ok = _finite_float(value) and float(value).is_integer()
    if ok:
        out = int(value)
        if (lo is None or out >= lo) and (hi is None or out <= hi):
            return out
    of_words = f" of {of}" if of else ""
    raise error(field, f"must be a whole number{of_words}{_range_words(lo, hi)}, got {short_repr(value)}")


def size(count: int, field: str, limit: int, what: str, *, error: ErrorFactory = FieldError) -> int:
    """``count`` if at most ``limit``, else ``error(field, "{count} {what} is more than the {limit}
    beamroute accepts")`` (``what``: ``robots``, ``visit nodes``)."""
    if count > limit:
        raise error(field, f"{count} {what} is more than the {limit} beamroute accepts")
    return count


def window(value: Any, field: str, *, error: ErrorFactory = FieldError) -> tuple[float, float]:
    """``value`` as an ``(open, close)`` pair of finite seconds with open <= close, else ``error``."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise error(field, f"expected [open, close] in seconds, got {short_repr(value)}")
    a, b = (finite(v, field, "a finite number of seconds", error=error) for v in value)
    if a > b:
        raise error(field, f"window opens at {a:g} s after it closes at {b:g} s; give [open, close] with open <= close")
    return a, b


def window_order(windows: np.ndarray, field: str, *, error: ErrorFactory = FieldError) -> None:
    """Every ``[open, close]`` row of ``windows`` (``[m, 2]``, seconds) opens no later than it
    closes, else ``error`` for the first bad row ``k`` (``field`` may hold ``{k}``)."""
    bad = np.flatnonzero(windows[:, 0] > windows[:, 1])
    if len(bad):
        k = int(bad[0])
        raise error(
            field.format(k=k),
            f"window opens at {windows[k, 0]:g} s after it closes at "
            f"{windows[k, 1]:g} s; give [open, close] with open <= close",
        )
