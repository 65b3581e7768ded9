"""The typer application every command registers on, and the exit codes.

Exit codes: 0 a plan was found (optimal or feasible); 1 the instance is valid but no plan
exists (infeasible) or none was found in time; 2 bad input (a malformed file, an unknown
option), always as one line on stderr without a traceback; 3 an internal error (a bug: one
line, and the traceback when ``BEAMROUTE_DEBUG=1``).
"""

from __future__ import annotations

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


def fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``error: message`` as one line on stderr and return the exit to raise."""
    typer.echo(f"error: {' '.join(str(message).split())}", err=True)
    return typer.Exit(code)
