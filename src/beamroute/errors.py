"""The one error model: every error beamroute raises on purpose is a :class:`BeamrouteError`.

An error carries what a program needs to act on it, so that nothing ever parses its text:

* ``field``: where, as a path into the input (``nodes[3].window_s``, ``travel.matrix_s[2][5]``,
  ``robots``, ``<file>`` for the file as a whole), or ``None`` when no single field is at fault;
* ``reason``: what is wrong with it and the fix, in words, without the field;
* ``kind``: an :class:`ErrorKind` — bad input (exit 2), no plan (exit 1), a violation (a plan
  or file that breaks a rule), or an internal error.

Each family member renders its own message (``str(exc)``), the text beamroute has always
printed: ``instance field 'robots': must be a whole number >= 1, got 0``. The library never
names command-line flags: the CLI maps a field to its flag when it prints (``cli/errors.py``).
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any, ClassVar

__all__ = ["ArgumentError", "BeamrouteError", "ErrorKind", "FieldError", "NamedFieldError", "error_kind"]


class ErrorKind(StrEnum):
    """What kind of failure an error is (the service's ``kind``, the CLI's exit code)."""

    BAD_INPUT = "bad_input"
    NO_PLAN = "no_plan"
    VIOLATION = "violation"
    INTERNAL = "internal"


def _rebuild(cls: type[BeamrouteError], args: tuple[Any, ...], state: dict[str, Any]) -> BeamrouteError:
    """Unpickle a family member without calling its ``__init__`` (signatures differ)."""
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


class BeamrouteError(Exception):
    """The base of every error beamroute raises on purpose (see the module docstring).

    Args:
        reason: what is wrong and the fix (without the field).
        field: the path of the offending field, or ``None``.
        kind: overrides the class's :attr:`default_kind`.
    """

    #: the kind of every instance of the class unless given
    default_kind: ClassVar[ErrorKind] = ErrorKind.BAD_INPUT
    #: ``field`` names an argument of the call (``random_tasks``, ``seed``: what a command-line
    #: flag sets), not a place in a file; the CLI prints such a field as its flag
    argument: ClassVar[bool] = False

    def __init__(self, reason: str, *, field: str | None = None, kind: ErrorKind | None = None) -> None:
        self.reason = reason
        self.field = field
        self.kind = self.default_kind if kind is None else ErrorKind(kind)
        super().__init__(self.render())

    def render(self) -> str:
        """The one-line message, ``str(exc)``: ``field: reason``, the reason alone without a
        field (a subclass names its file or format here)."""
        return f"{self.field}: {self.reason}" if self.field else self.reason

    def __reduce__(self) -> tuple[Any, ...]:
        return _rebuild, (type(self), self.args, dict(self.__dict__))


class FieldError(BeamrouteError, ValueError):
    """Bad input at a field, the field first: ``FieldError(field, reason)`` (the edge checks raise
    it unless told which member to raise). Renders as ``field: reason``."""

    def __init__(self, field_name: str | None, reason: str, *, kind: ErrorKind | None = None) -> None:
        super().__init__(reason, field=field_name, kind=kind)


class NamedFieldError(FieldError):
    """Bad input at a field of a named document part: renders as ``{label} field '{field}':
    {reason}`` (``instance field 'robots': …``); a subclass sets :attr:`label`."""

    label: ClassVar[str] = "input"
    field: str

    def __init__(self, field_name: str, reason: str, *, kind: ErrorKind | None = None) -> None:
        super().__init__(field_name, reason, kind=kind)

    def render(self) -> str:
        return f"{self.label} field '{self.field}': {self.reason}"


class ArgumentError(FieldError):
    """A bad argument of a call: ``field`` is the parameter's name (``serials``, ``start``), which
    the CLI prints as its flag (``--serials: …``)."""

    argument = True


def error_kind(exc: BaseException) -> ErrorKind:
    """The kind of any exception: a family member's own, :attr:`ErrorKind.INTERNAL` otherwise."""
    return exc.kind if isinstance(exc, BeamrouteError) else ErrorKind.INTERNAL
