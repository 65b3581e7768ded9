"""``beamroute replan``: re-plan a running plan after events (``docs/operations.md``)."""

from __future__ import annotations

import time
from pathlib import Path

import typer
from rich.console import Console

from ..io.instance_json import parse_json, read_text_file
from ..io.operations_json import check_solution_dict, read_events, schedule_from_dict, write_schedule
from ..operations import ReplanError, changes, replan
from ..operations.events import EventError
from ..solvers import SolveError
from .app import EXIT_NO_PLAN, app, fail
from .common import check_solver

__all__ = ["replan_cmd"]

console = Console(highlight=False, soft_wrap=True)


@app.command("replan")
def replan_cmd(
    solution: Path = typer.Argument(..., help="The running plan: a solution file (or an earlier re-plan)."),
    events: Path = typer.Option(..., "--events", "-e", help="Events file (beamroute.events/1)."),
    out: Path = typer.Option(..., "--out", "-o", help="Where to write the re-planned solution file."),
    solver: str = typer.Option("heuristic", "--solver", help="Engine for the remaining tasks."),
    time_limit: float = typer.Option(0.5, "--time-limit", min=1e-9, help="Seconds per re-plan (each event time)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the engine."),
    warm: bool = typer.Option(True, "--warm/--no-warm", help="Warm-start from the old order (engines that take it)."),
) -> None:
    """Freeze what was served or started before the events, re-optimise the rest under the plan's
    scheme and objective, and write the stitched plan; events at several times apply in order."""
    clock = time.perf_counter()
    check_solver(solver)
    try:
        data = parse_json(read_text_file(solution, "solution file (beamroute solve --json)"))
        schedule = schedule_from_dict(data)
        problems = check_solution_dict(data)
        evs = read_events(events)
    except (ValueError, ReplanError) as exc:
        raise fail(str(exc)) from None
    if problems:
        more = f" (and {len(problems) - 1} more; see beamroute validate)" if len(problems) > 1 else ""
        raise fail(f"{solution}: the plan to re-plan is not valid: {problems[0]}{more}")
    if not evs:
        raise fail(f"{events}: the events file lists no events; nothing to re-plan")
    try:
        new = replan(schedule, evs, solver, time_limit, seed, warm)
    except EventError as exc:
        raise fail(str(exc)) from None
    except ReplanError as exc:
        raise fail(str(exc), 2 if exc.bad_input else EXIT_NO_PLAN) from None
    except SolveError as exc:
        raise fail(str(exc)) from None
    chain = [new]
    while (step := chain[-1].step) is not None and step.previous is not schedule:
        chain.append(step.previous)
    write_schedule(out, new, {id(schedule): data})
    for s in reversed(chain):
        step = s.step
        assert step is not None
        moved = [c for c in changes(s) if c.kind == "moved"]
        n_left = step.residual.instance.n - step.residual.instance.robots
        console.print(f"re-plan at {step.at:g} s: {len(step.events)} event(s), {n_left} task(s) re-planned, "
                      f"{len(moved)} moved between robots, {step.result.solver} "
                      f"{step.result.status.value} in {step.runtime:.3f} s")
    console.print(f"{new.objective.kind} {new.objective_value:.3f} s; wrote {out} "
                  f"(total {time.perf_counter() - clock:.3f} s)")

