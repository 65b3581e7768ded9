"""The ``beamroute`` command line: thin, over the Python API.

Commands load lazily (:data:`~.app.COMMANDS`). They live in :mod:`.solve` (generate, solve; the
floor part in :mod:`.floor`),
:mod:`.verify` (validate, evaluate, explain), :mod:`.animate`, :mod:`.report`, :mod:`.export`,
:mod:`.reproduce` and :mod:`.pareto`, each registering on the one :data:`~.app.app`; :mod:`.common`
holds what they share, :mod:`.engine_flags` the engine knobs built from the engines' declarations,
:mod:`.progress` the live progress on stderr.

Exit codes: 0 a plan was found (optimal or feasible); 1 the instance is valid but no plan
exists (infeasible) or none was found in time; 2 bad input (a malformed file, an unknown
option), always as one line on stderr without a traceback; 3 an internal error (a bug: one
line, and the traceback when ``BEAMROUTE_DEBUG=1``).
"""

from __future__ import annotations

import os
import sys
import threading

import typer
from typer._click import exceptions as _cx  # typer (>= 0.26) carries its own copy of click

from ..errors import BeamrouteError
from .app import COMMANDS, EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_NO_PLAN, EXIT_OK, OUTPUTS_DONE, app, fail
from .errors import exit_code, message

__all__ = ["main", "run", "app", "fail", "COMMANDS", "EXIT_OK", "EXIT_NO_PLAN", "EXIT_BAD_INPUT", "EXIT_INTERNAL"]


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the app, turning usage errors into one line and exit code 2."""
    command = typer.main.get_command(app)
    try:
        rv = command.main(args=argv if argv is not None else sys.argv[1:], prog_name="beamroute", standalone_mode=False)
    except _cx.NoArgsIsHelpError as exc:  # bare `beamroute`: show help
        typer.echo(exc.ctx.get_help() if exc.ctx else "")
        return EXIT_OK
    except _cx.UsageError as exc:
        cmd = exc.ctx.command_path if exc.ctx is not None else "beamroute"
        typer.echo(f"error: {exc.format_message()} (see '{cmd} --help')", err=True)
        return EXIT_BAD_INPUT
    except typer.Exit as exc:
        return int(exc.exit_code)
    except BrokenPipeError:  # output piped into `head` and closed
        return EXIT_OK
    except typer.Abort:
        typer.echo("error: aborted", err=True)
        return 130
    except _cx.ClickException as exc:
        typer.echo(f"error: {exc.format_message()}", err=True)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        typer.echo("error: interrupted", err=True)
        return 130
    except BeamrouteError as exc:  # one no command caught: still one line, the exit by its kind
        typer.echo(f"error: {message(exc)}", err=True)
        return exit_code(exc)
    except Exception as exc:  # a bug, not bad input — unless it is a path the user gave
        if isinstance(exc, OSError) and exc.filename is not None:
            # cannot be read or written (a missing folder, a file where a folder is needed, no
            # permission): bad input, not a bug
            typer.echo(
                f"error: {exc.strerror or exc}: {exc.filename!s}; give a path that can be written (or read)", err=True
            )
            return EXIT_BAD_INPUT
        if os.environ.get("BEAMROUTE_DEBUG"):
            raise
        typer.echo(
            f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())} "
            "(a bug in beamroute; rerun with BEAMROUTE_DEBUG=1 for the traceback)",
            err=True,
        )
        return EXIT_INTERNAL
    return int(rv) if isinstance(rv, int) else EXIT_OK


def run() -> None:
    """The console-script target: :func:`main` with ``sys.argv``, then ``sys.exit``."""
    try:
        code = main()
    except SystemExit as exc:  # rich exits this way on a broken pipe
        code = exc.code if isinstance(exc.code, int) else EXIT_OK
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        pass
    if OUTPUTS_DONE.is_set() or any(t.name.startswith("beamroute-") and t.is_alive() for t in threading.enumerate()):
        # `solve` has written and printed everything, or a solver thread the engine stopped
        # waiting for is still running (HiGHS or CP-SAT inside a phase without stop checks,
        # after a Ctrl-C or the time limit): leave now instead of tearing the interpreter down
        # (a second or more; CP-SAT would abort under a running solve)
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
