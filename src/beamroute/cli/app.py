"""The typer application every command registers on, and the exit codes.

Exit codes: 0 a plan was found (optimal or feasible); 1 the instance is valid but no plan
exists (infeasible) or none was found in time; 2 bad input (a malformed file, an unknown
option), always as one line on stderr without a traceback; 3 an internal error (a bug: one
line, and the traceback when ``BEAMROUTE_DEBUG=1``).

Commands load lazily: :data:`COMMANDS` names each command's module and its one-line summary, so
``beamroute --help`` and ``beamroute --version`` import no numpy, engine or plotting library, and
``beamroute replan`` imports only what ``replan`` uses (``docs/design/architecture.md``,
"Imports").
"""

from __future__ import annotations

import importlib
import threading
import warnings
from typing import Any, NamedTuple

import typer
from typer.core import TyperGroup

from .._version import __version__
from .errors import exit_code, message

__all__ = ["app", "fail", "COMMANDS", "OUTPUTS_DONE", "EXIT_OK", "EXIT_NO_PLAN", "EXIT_BAD_INPUT", "EXIT_INTERNAL"]

EXIT_OK, EXIT_NO_PLAN, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3

#: set once ``solve`` has written and printed everything: the console script
#: (:func:`beamroute.cli.run`) then leaves with ``os._exit`` — tearing numba, OR-Tools and HiGHS
#: down takes a second or more on a loaded machine, which a user pressing Ctrl-C waits for.
OUTPUTS_DONE = threading.Event()


class Command(NamedTuple):
    """Where a command lives (a module of :mod:`beamroute.cli`) and what ``--help`` says of it."""

    module: str
    summary: str


#: Every command, in the order ``beamroute --help`` lists them. A command's module registers it
#: on :data:`app` when it is imported, which happens only when that command is asked for.
COMMANDS: dict[str, Command] = {
    "generate": Command("solve", "Generate a seeded scenario-A or -B instance, or one on a floor."),
    "solve": Command("solve", "Solve MP-CA or MP-CUA on an instance file or a generated scenario."),
    "validate": Command("verify", "Check a solution file with the independent validator."),
    "evaluate": Command("verify", "Re-evaluate the collisions and rates of a solution file."),
    "explain": Command("verify", "Say why an instance has no plan."),
    "animate": Command("animate", "Animate a plan: robots moving, serving beams lit, collisions red."),
    "report": Command("report", "Write one self-contained interactive page of a plan."),
    "export": Command("export", "Write a plan as VDA 5050 2.1.0 orders or a VRPLIB .sol file."),
    "reproduce": Command("reproduce", "Run the paper's Monte-Carlo study."),
    "replan": Command("replan", "Re-plan a running plan after events."),
    "simulate": Command("simulate", "Simulate a shift: tasks arrive, times vary, robots fail."),
    "pareto": Command("pareto", "The travel vs throughput front."),
    "serve": Command("serve", "Run the planner as an HTTP service (docs/service.md)."),
    "fleet-sim": Command("fleet_sim", "Virtual AGVs speaking VDA 5050 over MQTT (docs/fleet_link.md)."),
    "warmup": Command("warmup", "Compile the heuristic's kernels ahead of time (images, CI)."),
}


class _LazyGroup(TyperGroup):
    """The ``beamroute`` group: lists :data:`COMMANDS` without importing them and imports a
    command's module the first time that command is looked up."""

    def list_commands(self, ctx: Any) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name not in self.commands and cmd_name in COMMANDS:
            importlib.import_module(f"{__package__}.{COMMANDS[cmd_name].module}")  # lazy: the command's libraries
            loaded = typer.main.get_command(app)
            for name, command in getattr(loaded, "commands", {}).items():
                if name in COMMANDS and not command.short_help:
                    command.short_help = COMMANDS[name].summary
                self.commands.setdefault(name, command)
        return self.commands.get(cmd_name)

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        with formatter.section("Commands"):
            formatter.write_dl([(name, c.summary) for name, c in COMMANDS.items()])


app = typer.Typer(
    name="beamroute",
    cls=_LazyGroup,
    help="Interference-aware path planning for mobile robots in mmWave multi-cell networks.",
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    no_args_is_help=True,
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"beamroute {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", is_eager=True, callback=_print_version, help="Print beamroute's version and exit."
    ),
) -> None:
    """Interference-aware path planning for mobile robots in mmWave multi-cell networks."""


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: object = None,
    line: str | None = None,
) -> None:
    """Warnings on the command line: never Python's two-line form with a source line. A
    ``RuntimeWarning`` (numpy's overflow or invalid value at the edge of a bad input, which the
    checks then refuse in their own one line) is not shown; any other is one ``warning:`` line."""
    if issubclass(category, RuntimeWarning):
        return
    typer.echo(f"warning: {' '.join(str(message).split())}", err=True)


warnings.showwarning = _one_line_warning


def fail(error: str | BaseException, code: int | None = None) -> typer.Exit:
    """Print ``error: …`` as one line on stderr and return the exit to raise: ``error`` is a
    message, or an exception printed by :func:`.errors.message` (an argument's field as its
    flag); ``code`` defaults to the error's kind (:func:`.errors.exit_code`: 2 bad input, 1 no
    plan)."""
    typer.echo(f"error: {message(error)}", err=True)
    return typer.Exit(exit_code(error) if code is None else code)
