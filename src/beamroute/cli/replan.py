"""``beamroute replan``: re-plan a running plan after events (``docs/operations.md``)."""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path

import typer
from rich.console import Console

from ..formats.events import EventError
from ..formats.instance_json import parse_json, read_text_file
from ..instance import InstanceError
from ..operations import ReplanError, Schedule, changes, replan
from ..operations.document import read_events, schedule_to_dict
from ..solvers import SolveError
from ..solvers.registry import engine, resolve_engine
from ..verify.files import document_violations
from .app import EXIT_BAD_INPUT, app, fail
from .common import Output, check_outputs, emit_text, is_stdout
from .engine_flags import add_engine_flags, engine_flags, engine_knobs
from .options import out_option, time_limit_option
from .replan_follow import follow
from .solve_options import anytime_help, params_file_option, resolve_anytime, seed_option, solver_option

__all__ = ["replan_cmd"]


def _replan_cmd(
    solution: Path = typer.Argument(..., help="The running plan: a solution file (or an earlier re-plan)."),
    events: Path = typer.Option(
        ...,
        "--events",
        "-e",
        help="Events file (beamroute.events/1); with --follow JSON Lines, one events document or event per line.",
    ),
    out: Path = out_option(
        "Where to write the re-planned solution file ('-': standard output, the messages then go to standard error)."
    ),
    solver: str = solver_option(anytime_help()),
    time_limit: float = time_limit_option(0.5, "Seconds per re-plan (each event time)."),
    seed: int = seed_option(0, "Seed of the engine."),
    params_file: Path | None = params_file_option(),
    warm: bool = typer.Option(True, "--warm/--no-warm", help="Warm-start from the old order (engines that take it)."),
    follow_: bool = typer.Option(
        False,
        "--follow",
        help="Stay up: read --events as JSON Lines (- for standard input, "
        "or a named pipe) and re-plan and rewrite -o after every line.",
    ),
    engine_flags: dict | None = None,
) -> None:
    """Freeze what was served or started before the events, re-optimise the rest under the plan's
    scheme and objective, and write the stitched plan; events at several times apply in order."""
    clock = time.perf_counter()
    solver = resolve_anytime(solver)
    if follow_ and is_stdout(out):
        raise fail("--follow rewrites -o after every event line; give a file, not -")
    streamed = follow_ and str(events) == "-"
    check_outputs([Output("--out", out)], inputs=[solution, None if streamed else events, params_file])
    try:
        solver, knobs = engine_knobs(solver, engine_flags or {}, params_file)
        data = parse_json(read_text_file(solution, "solution file (beamroute solve --json)"))
        sol, problems, checked = document_violations(data)  # the plan and every stated number, the schedule
        evs = () if follow_ else read_events(events)
    except (ValueError, ReplanError, SolveError) as exc:
        raise fail(exc, EXIT_BAD_INPUT) from None
    if problems:
        more = f" (and {len(problems) - 1} more; see beamroute validate)" if len(problems) > 1 else ""
        raise fail(f"{solution}: the plan to re-plan is not valid: {problems[0]}{more}")
    if checked is None:
        raise fail(str(InstanceError("routes", "a solution to re-plan needs routes (a plan)")))
    schedule = checked
    if not evs and not follow_:
        raise fail(f"{events}: the events file lists no events; nothing to re-plan")
    try:
        # loaded before the re-plan's clock starts (runtime_s: the re-plan), auto's engine too
        engine(resolve_engine(solver)).prepare()
        if follow_:
            raise typer.Exit(follow(schedule, data, events, out, solver, time_limit, seed, warm, knobs))
        new = replan(schedule, evs, solver, time_limit, seed, warm, params=knobs)
    except EventError as exc:
        raise fail(exc) from None
    except ReplanError as exc:
        raise fail(exc) from None
    except SolveError as exc:
        raise fail(exc) from None
    chain = [new]
    while (step := chain[-1].step) is not None and step.previous is not schedule:
        chain.append(step.previous)
    text = json.dumps(schedule_to_dict(new, data), indent=1) + "\n"
    try:
        emit_text(out, text)
    except OSError as exc:
        raise fail(
            f"--out {out}: cannot write the re-planned solution ({exc.strerror or exc}); give a writable path"
        ) from None
    # with -o -, standard output holds the solution file and nothing else
    with contextlib.redirect_stdout(sys.stderr) if is_stdout(out) else contextlib.nullcontext():
        _report(new, chain, out, clock)


#: the command: the options above and the engines' knobs (``--iterations``, …)
replan_cmd = app.command("replan")(add_engine_flags(_replan_cmd, engine_flags()))


def _report(new: Schedule, chain: list[Schedule], out: Path, clock: float) -> None:
    """One line per re-plan (events, tasks re-planned, moves, engine, time) and the shift's objective."""
    console = Console(highlight=False, soft_wrap=True, file=sys.stdout, markup=False)  # paths are text
    for s in reversed(chain):
        step = s.step
        assert step is not None
        moved = [c for c in changes(s) if c.kind == "moved"]
        n_left = step.residual.instance.n - step.residual.instance.robots
        console.print(
            f"re-plan at {step.at:g} s: {len(step.events)} event(s), {n_left} task(s) re-planned, "
            f"{len(moved)} moved between robots, {step.result.solver} "
            f"{step.result.status.value} in {step.runtime:.3f} s"
        )
    where = "standard output" if is_stdout(out) else out
    console.print(
        f"{new.objective} {new.objective_value:.3f} s; wrote {where} (total {time.perf_counter() - clock:.3f} s)"
    )
