"""The typer application every command registers on, and the exit codes.

Exit codes: 0 a plan was found (optimal or feasible); 1 the instance is valid but no plan
exists (infeasible) or none was found in time; 2 bad input (a malformed file, an unknown
option), always as one line on stderr without a traceback; 3 an internal error (a bug: one
line, and the traceback when ``BEAMROUTE_DEBUG=1``).
"""

from __future__ import annotations

import warnings

import typer

__all__ = ["app", "fail", "EXIT_OK", "EXIT_NO_PLAN", "EXIT_BAD_INPUT", "EXIT_INTERNAL"]

app = typer.Typer(
    name="beamroute",
    help="Interference-aware path planning for mobile robots in mmWave multi-cell networks.",
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    no_args_is_help=True,
)

EXIT_OK, EXIT_NO_PLAN, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                      file: object = None, line: str | None = None) -> None:
    """Warnings on the command line: never Python's two-line form with a source line. A
    ``RuntimeWarning`` (numpy's overflow or invalid value at the edge of a bad input, which the
    checks then refuse in their own one line) is not shown; any other is one ``warning:`` line."""
    if issubclass(category, RuntimeWarning):
        return
    typer.echo(f"warning: {' '.join(str(message).split())}", err=True)


warnings.showwarning = _one_line_warning


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``error: message`` as one line on stderr and return the exit to raise."""
    typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    return typer.Exit(code)
