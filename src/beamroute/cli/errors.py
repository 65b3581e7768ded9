"""The CLI's one error printer: a library error as one line, its field as the flag that sets it.

The library names fields, never flags (``errors.py``). An error whose field is an argument of
the call (:attr:`~beamroute.errors.BeamrouteError.argument`: ``random_tasks``, ``seed``,
``solver``) prints with the command-line flag in its place (``--random-tasks: must be …``);
every other error prints as the library renders it. The exit code follows the error's kind:
2 for bad input, 1 for no plan.
"""

from __future__ import annotations

from ..errors import BeamrouteError, ErrorKind

__all__ = ["FLAGS", "exit_code", "flag_of", "message"]

#: argument → flag where the flag is not ``--`` + the argument with ``-`` for ``_``
FLAGS: dict[str, str] = {
    "bs_xy": "--bs",
    "service_s": "--service",
}

#: exit code of each kind (an internal error never reaches the printer: it is a bug)
_CODES = {ErrorKind.BAD_INPUT: 2, ErrorKind.NO_PLAN: 1, ErrorKind.VIOLATION: 1, ErrorKind.INTERNAL: 3}


def flag_of(field: str) -> str:
    """The command-line flag that sets argument ``field`` (``random_tasks`` → ``--random-tasks``)."""
    return FLAGS.get(field, "--" + field.replace("_", "-"))


def message(exc: BaseException | str) -> str:
    """``exc`` as one line (no ``error:`` prefix): an argument's field as its flag."""
    if isinstance(exc, BeamrouteError) and exc.argument and exc.field:
        text = f"{flag_of(exc.field)}: {exc.reason}"
    else:
        text = str(exc)
    return " ".join(text.split())


def exit_code(exc: BaseException | str, default: int = 2) -> int:
    """The exit code for ``exc``: by its kind for a family member, ``default`` otherwise."""
    return _CODES[exc.kind] if isinstance(exc, BeamrouteError) else default
