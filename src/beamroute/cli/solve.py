"""``beamroute generate``, ``solve``, ``validate`` and ``evaluate``."""

from __future__ import annotations

import json
import math
import warnings
from enum import Enum
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from ..channel import ChannelParams
from ..evaluate import evaluate
from ..explain import explain
from ..instance import DEFAULTS, Instance, InstanceWarning, generate, with_conflict_model
from ..io import read_instance, read_solomon, read_solution, read_vrplib, write_instance, write_solution
from ..io.solution_json import evaluation_to_dict
from ..network import from_positions, hex_grid, three_cell
from ..plan import validate
from ..plotting import plot_plan, save_figure
from ..plotting.save import FIGURE_SUFFIXES
from ..solvers import ENGINES, solve, with_max_route_duration
from ..solvers.result import Result, Status
from .app import EXIT_NO_PLAN, EXIT_OK, app, fail

console = Console(highlight=False, soft_wrap=True)


class Scheme(str, Enum):
    ca = "ca"
    cua = "cua"


class Scenario(str, Enum):
    A = "A"
    B = "B"


class FileFormat(str, Enum):
    json = "json"
    solomon = "solomon"
    vrplib = "vrplib"


class ConflictModel(str, Enum):
    beam_pairs = "beam_pairs"
    main_lobe = "main_lobe"
    sinr = "sinr"
    none = "none"


class Objective(str, Enum):
    travel_time = "travel_time"
    makespan = "makespan"
    weighted = "weighted"


class Interference(str, Enum):
    all = "all"
    paired_only = "paired_only"


def _solver_names() -> list[str]:
    return ["auto", *ENGINES]


def load_instance(path: Path, fmt: FileFormat = FileFormat.json, robots: int | None = None) -> Instance:
    """Read an instance file in the given format (warnings for ignored fields go to stderr)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InstanceWarning)
        if fmt is not FileFormat.json:
            if robots is None:
                raise fail(f"--format {fmt.value} needs --robots K ({fmt.value} files do not fix the fleet for this "
                           "problem)")
            inst = (read_solomon if fmt is FileFormat.solomon else read_vrplib)(path, robots)
        else:
            inst = read_instance(path)
    for w in caught:
        typer.echo(f"warning: {w.message}", err=True)
    return inst


def _pairs(text: str, option: str, count: int | None = None) -> list[tuple[float, float]]:
    """``"x,y;x,y;…"`` → [(x, y), …]; a one-line error naming ``option`` otherwise."""
    out = []
    for part in text.split(";"):
        try:
            x, y = (float(v) for v in part.split(","))
        except ValueError:
            what = "x,y in metres (e.g. 10,-5)" if count == 1 else "x,y pairs in metres separated by ';' (e.g. 0,0;86.6,0)"
            raise fail(f"{option}: expected {what}, got {part.strip()!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise fail(f"{option}: coordinates must be finite numbers, got {part.strip()!r}")
        out.append((x, y))
    if count is not None and len(out) != count:
        raise fail(f"{option}: expected {count} x,y pair(s), got {len(out)}")
    return out


def _network(layout: str, rings: int, cell_side: float = DEFAULTS.cell_side_m, beams: int = DEFAULTS.beams,
             bs: str | None = None):
    if bs is not None:
        if layout != "three_cell":
            raise fail(f"--bs gives the base stations itself; drop --layout {layout} (or drop --bs)")
        return from_positions(_pairs(bs, "--bs"), cell_side, beams)
    if layout == "three_cell":
        return three_cell(cell_side, beams)
    if layout == "hex_grid":
        return hex_grid(rings, cell_side, beams)
    raise fail(f"unknown --layout {layout!r}; use three_cell or hex_grid (or --bs for explicit positions)")


@app.command("generate")
def generate_cmd(
    scenario: Scenario = typer.Option(Scenario.A, "--scenario", help="A: nodes in the collision area; B: all cells."),
    nodes: int = typer.Option(16, "--nodes", "-n", min=1, help="Number of visit nodes."),
    robots: int = typer.Option(3, "--robots", "-k", min=1, help="Number of robots."),
    seed: int = typer.Option(0, "--seed", help="Random seed (same seed, same instance)."),
    layout: str = typer.Option("three_cell", "--layout", help="three_cell (paper) or hex_grid."),
    rings: int = typer.Option(1, "--rings", min=0, help="Rings of the hex_grid layout (1: 7 cells)."),
    bs: str | None = typer.Option(None, "--bs", metavar="X,Y;X,Y;...",
                                  help="Explicit BS positions (m) instead of --layout; neighbours sqrt(3)·side apart."),
    beams: int = typer.Option(DEFAULTS.beams, "--beams", min=1, help="Beams M per BS."),
    cell_side: float = typer.Option(DEFAULTS.cell_side_m, "--cell-side", min=1e-9, help="Hexagon side l, metres."),
    depot: str | None = typer.Option(None, "--depot", metavar="X,Y",
                                     help="Depot position (m); default the layout's junction of three cells."),
    service: float = typer.Option(DEFAULTS.service_s, "--service", min=1e-9, help="Service time w_i, seconds."),
    speed: float = typer.Option(DEFAULTS.speed_mps, "--speed", min=1e-9, help="Robot speed v, m/s."),
    conflicts: ConflictModel = typer.Option(ConflictModel.beam_pairs, "--conflicts", help="Conflict model."),
    threshold_db: float | None = typer.Option(None, "--threshold-db",
                                              help="With --conflicts sinr: the SINR drop that makes a conflict, dB "
                                                   "(default 3)."),
    horizon: Optional[float] = typer.Option(None, "--horizon", min=1e-9, help="Window and depot window [0, H] s (default 300)."),
    allow_wait: bool = typer.Option(False, "--allow-wait/--no-wait", help="Let robots wait before service."),
    out: Path = typer.Option(..., "--out", "-o", help="Instance file to write (JSON)."),
) -> None:
    """Generate a seeded scenario-A or -B instance and write it as JSON (SPEC §8)."""
    try:
        kwargs: dict = {}
        if horizon is not None:
            kwargs = {"window_s": (0.0, horizon), "depot_window_s": (0.0, horizon)}
        if depot is not None:
            kwargs["depot_xy"] = _pairs(depot, "--depot", 1)[0]
        if threshold_db is not None:
            if conflicts is not ConflictModel.sinr:
                raise fail(f"--threshold-db is a parameter of --conflicts sinr, not {conflicts.value}; "
                           "drop it or use --conflicts sinr")
            kwargs["threshold_db"] = threshold_db
        inst = generate(scenario.value, nodes, robots, seed, network=_network(layout, rings, cell_side, beams, bs),
                        conflicts=conflicts.value, allow_wait=allow_wait, service_s=service, speed_mps=speed,
                        **kwargs)
        write_instance(out, inst)
    except ValueError as exc:
        raise fail(str(exc)) from None
    console.print(f"wrote {out}: {inst!r}")


def _print_result(inst: Instance, result: Result, ev) -> None:
    engine = f"{result.solver} {result.solver_version}".strip()
    console.print(f"[bold]status[/bold]     {result.status.value}   ({engine})")
    if result.message:
        console.print(f"message    {result.message}")
    obj = "—" if result.objective is None else f"{result.objective:.4f} s"
    bound = "—" if result.bound is None else f"{result.bound:.4f} s"
    gap = "—" if result.gap is None else f"{100 * result.gap:.4f} %"
    console.print(f"objective  {obj} ({result.objective_name})   bound {bound}   gap {gap}")
    console.print(f"runtime    {result.runtime:.3f} s solve + {result.build_time:.3f} s build")
    if result.plan is None:
        return
    console.print(f"travel     {result.plan.travel_time(inst):.4f} s total, makespan {result.plan.makespan():.4f} s")
    table = Table(title=None, show_edge=False, pad_edge=False)
    table.add_column("robot", justify="right")
    table.add_column("route (node@start s)")
    table.add_column("back at", justify="right")
    for k, (r, s, ret) in enumerate(zip(result.plan.routes, result.plan.start, result.plan.returns)):
        table.add_row(str(k + 1), " → ".join(f"{v}@{t:.2f}" for v, t in zip(r, s)), f"{ret:.2f}")
    console.print(table)
    if ev is not None:
        if ev.collisions:
            text = ", ".join(f"{c.nodes[0]}–{c.nodes[1]} ({c.overlap:.2f} s)" for c in ev.collisions)
            console.print(f"collisions {len(ev.collisions)}: {text}")
        else:
            console.print("collisions 0")
        if ev.overall_mbps is not None:
            console.print(f"rate       {ev.overall_mbps:.1f} Mbps overall ({ev.interference} interference)")


@app.command("solve")
def solve_cmd(
    file: Optional[Path] = typer.Argument(None, help="Instance file (omit to generate one with --scenario)."),
    scheme: Scheme = typer.Option(Scheme.ca, "--scheme", help="ca: MP-CA (collision-aware); cua: MP-CUA."),
    solver: str = typer.Option("auto", "--solver", help="Engine: auto (fastest exact), milp, cpsat, heuristic, brute."),
    time_limit: Optional[float] = typer.Option(None, "--time-limit", min=1e-9, help="Solver time limit, seconds."),
    bound_time: float | None = typer.Option(
        None, "--bound-time", min=0.0, metavar="SECONDS",
        help="With --solver heuristic: after the search, spend up to this many seconds of CP-SAT on a stronger "
             "lower bound (default 0: only the assignment bound)."),
    iterations: int | None = typer.Option(
        None, "--iterations", min=0, metavar="N",
        help="With --solver heuristic: stop after N ruin-and-recreate iterations (with --time-limit too: whichever "
             "comes first). With an iteration limit and no time limit the same --seed gives the same plan "
             "(default without --time-limit: 3000, the heuristic's DEFAULT_ITERATIONS)."),
    seed: int = typer.Option(0, "--seed", help="Solver seed; with --scenario also the instance seed."),
    threads: int = typer.Option(1, "--threads", min=1, help="Solver threads (1: deterministic)."),
    fmt: FileFormat = typer.Option(FileFormat.json, "--format", help="Input format of FILE."),
    scenario: Optional[Scenario] = typer.Option(None, "--scenario", help="Generate the instance instead of reading FILE."),
    nodes: int = typer.Option(16, "--nodes", "-n", min=1, help="With --scenario: number of visit nodes."),
    robots: Optional[int] = typer.Option(None, "--robots", "-k", min=1, help="Number of robots (overrides the file)."),
    allow_wait: Optional[bool] = typer.Option(None, "--allow-wait/--no-wait", help="Override the file's waiting rule."),
    conflicts: Optional[ConflictModel] = typer.Option(None, "--conflicts", help="Override the conflict model."),
    objective: Objective = typer.Option(Objective.travel_time, "--objective", help="What to minimise."),
    weights: str = typer.Option("1,0", "--weights", help="With --objective weighted: a,b for a·travel_time + b·makespan."),
    max_route_duration: Optional[float] = typer.Option(None, "--max-route-duration", min=1e-9,
                                                       help="Cap on each robot's time away, seconds."),
    interference: Interference = typer.Option(Interference.all, "--interference", help="Interference model of the rates."),
    channel_seed: int = typer.Option(0, "--channel-seed", help="Seed of the fading draws of the rate evaluation."),
    json_out: Optional[Path] = typer.Option(None, "--json", help="Write the solution file (SPEC §8) here."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="Draw cells, beams, nodes, routes, collisions (PNG/PDF)."),
) -> None:
    """Solve MP-CA or MP-CUA on an instance file or a generated scenario and print the plan."""
    try:
        if solver not in _solver_names():
            raise fail(f"unknown --solver {solver!r}; use one of {', '.join(_solver_names())}")
        if (file is None) == (scenario is None):
            raise fail("give an instance FILE or --scenario A|B (not both)")
        if plot is not None:
            if plot.suffix.lower() not in FIGURE_SUFFIXES:  # say so before a long solve, not after
                raise fail(f"--plot {plot}: give a file name ending in {', '.join(FIGURE_SUFFIXES)}")
        if iterations is not None and solver != "heuristic":
            raise fail(f"--iterations is only for --solver heuristic (--solver {solver} is limited by --time-limit); "
                       "drop --iterations or use --solver heuristic")
        if bound_time is not None:
            if solver != "heuristic":
                raise fail(f"--bound-time is only for --solver heuristic (--solver {solver} reports its own bound); "
                           "drop --bound-time or use --solver heuristic")
            if not math.isfinite(bound_time):
                raise fail(f"--bound-time: expected a finite number of seconds >= 0, got {bound_time!r}")
        if scenario is not None:
            inst = generate(scenario.value, nodes, robots or 3, seed)
        else:
            inst = load_instance(file, fmt, robots)
        changes: dict = {}
        if robots is not None and robots != inst.robots:
            changes["robots"] = robots
        if allow_wait is not None and allow_wait != inst.allow_wait:
            changes["allow_wait"] = allow_wait
        if changes:
            inst = inst.replace(**changes)
        if conflicts is not None:
            inst = with_conflict_model(inst, conflicts.value)
        if max_route_duration is not None:  # the problem solved: what is printed, explained and saved
            inst = with_max_route_duration(inst, max_route_duration)
        extra = {}
        if objective is Objective.weighted:
            try:
                a, b = (float(v) for v in weights.split(","))
            except ValueError:
                raise fail(f"--weights: expected two numbers a,b (e.g. 1,0.5), got {weights!r}") from None
            if min(a, b) < 0 or a + b <= 0:
                raise fail(f"--weights: need a, b >= 0 and not both 0, got {weights!r}")
            extra["weights"] = (a, b)
        if bound_time is not None:
            extra["bound_time"] = bound_time
        if iterations is not None:
            extra["iterations"] = iterations
        result = solve(inst, scheme.value, solver, time_limit=time_limit, seed=seed, threads=threads,
                       objective=objective.value, **extra)
    except ValueError as exc:
        raise fail(str(exc)) from None
    ev = None
    if result.plan is not None:
        ev = evaluate(inst, result.plan, seed=channel_seed, interference=interference.value)
    # the files first: a closed stdout (`| head`) must not lose the computed plan
    written, unwritable = [], []
    if json_out is not None:
        try:
            write_solution(json_out, inst, result, ev)
            written.append(json_out)
        except OSError as exc:
            unwritable.append(f"--json {json_out} ({exc.strerror or exc})")
    if plot is not None and result.plan is not None:
        ax = plot_plan(inst, result.plan, collisions=None if ev is None else ev.collisions,
                       title=f"{'MP-CA' if scheme is Scheme.ca else 'MP-CUA'}: {result.objective:.3f} s")
        try:
            save_figure(ax.figure, plot)
            written.append(plot)
        except OSError as exc:
            unwritable.append(f"--plot {plot} ({exc.strerror or exc})")
    _print_result(inst, result, ev)
    for path in written:
        console.print(f"wrote {path}")
    if unwritable:
        raise fail(f"cannot write {' and '.join(unwritable)}; give a writable path (the plan is printed above)")
    if result.status is Status.INFEASIBLE:
        if not result.solver.endswith("/precheck"):  # the precheck's message already is the cause
            _print_cause(inst, scheme.value, file, fmt, max_route_duration)
        raise typer.Exit(EXIT_NO_PLAN)
    if not result.status.has_plan:
        raise typer.Exit(EXIT_NO_PLAN)
    raise typer.Exit(EXIT_OK)


#: ``solve`` names the cause of a proven infeasibility itself up to this many visit nodes
#: (:func:`beamroute.explain.explain`, a deletion filter of ~n solves); above it, it
#: points to ``beamroute explain``.
EXPLAIN_MAX_N = 25


def _print_cause(inst: Instance, scheme: str, file: Path | None, fmt: FileFormat = FileFormat.json,
                 max_route_duration: float | None = None) -> None:
    """After a solver proved an instance infeasible: name a minimal cause (small instances)."""
    if inst.n <= EXPLAIN_MAX_N:
        ex = explain(inst, scheme, "auto", time_limit=2.0)
        if not ex.feasible:
            for line in ex.lines():
                console.print(f"cause      {line}")
            return
    where = str(file) if file is not None else "FILE (write the instance with beamroute generate -o FILE)"
    if fmt is not FileFormat.json:
        where += f" --format {fmt.value} --robots {inst.robots}"
    if max_route_duration is not None:
        where += f" --max-route-duration {max_route_duration:g}"
    console.print(f"cause      not analysed here (n = {inst.n}); run: beamroute explain {where} --scheme {scheme}")


@app.command("validate")
def validate_cmd(
    solution: Path = typer.Argument(..., help="Solution file (SPEC §8) with its embedded instance."),
    scheme: Optional[Scheme] = typer.Option(None, "--scheme", help="Check as this scheme (default: the file's)."),
) -> None:
    """Check a solution file with the independent validator; exit 1 if it has violations."""
    try:
        sol = read_solution(solution)
    except ValueError as exc:
        raise fail(str(exc)) from None
    if sol.plan is None:
        raise fail("the solution file has no routes to validate", EXIT_NO_PLAN)
    problems = validate(sol.instance, sol.plan, (scheme.value if scheme else sol.scheme))
    if problems:
        for p in problems:
            console.print(str(p))
        console.print(f"{len(problems)} violation(s)")
        raise typer.Exit(EXIT_NO_PLAN)
    console.print("valid: every node once, every robot used, times consistent"
                  + (", no collisions" if (scheme.value if scheme else sol.scheme) == "ca" else ""))


@app.command("evaluate")
def evaluate_cmd(
    solution: Path = typer.Argument(..., help="Solution file (SPEC §8)."),
    channel_seed: int = typer.Option(0, "--channel-seed", help="Seed of the fading draws."),
    draws: int = typer.Option(64, "--draws", min=1, help="Fading draws per link."),
    noise_figure_db: float = typer.Option(0.0, "--noise-figure-db", help="Receiver noise figure, dB."),
    interference: Interference = typer.Option(Interference.all, "--interference"),
    as_json: bool = typer.Option(False, "--json", help="Print the evaluation as JSON."),
) -> None:
    """Re-evaluate the collisions and rates of a solution file under the channel model."""
    try:
        sol = read_solution(solution)
        if sol.plan is None:
            raise fail("the solution file has no routes to evaluate", EXIT_NO_PLAN)
        params = ChannelParams(draws=draws, noise_figure_db=noise_figure_db, interference=interference.value)
        ev = evaluate(sol.instance, sol.plan, channel=params, seed=channel_seed)
    except ValueError as exc:
        raise fail(str(exc)) from None
    if as_json:
        typer.echo(json.dumps(evaluation_to_dict(ev), indent=1))
        return
    console.print(f"collisions {len(ev.collisions)}")
    if ev.overall_mbps is not None:
        console.print(f"rate       {ev.overall_mbps:.1f} Mbps overall ({ev.interference} interference)")


@app.command("explain")
def explain_cmd(
    file: Path = typer.Argument(..., help="Instance file (or a solution file: its embedded instance)."),
    scheme: Scheme = typer.Option(Scheme.ca, "--scheme", help="The problem that has no plan."),
    solver: str = typer.Option("auto", "--solver", help="Exact engine for the sub-solves."),
    time_limit: float = typer.Option(10.0, "--time-limit", min=1e-9, help="Limit per sub-solve, seconds."),
    fmt: FileFormat = typer.Option(FileFormat.json, "--format", help="Input format of FILE."),
    robots: Optional[int] = typer.Option(None, "--robots", "-k", min=1, help="Number of robots (Solomon files)."),
    max_route_duration: float | None = typer.Option(None, "--max-route-duration", min=1e-9,
                                                    help="Cap on each robot's time away, seconds (as in solve)."),
) -> None:
    """Say why an instance has no plan: precheck causes, or a small infeasible set of nodes and pairs.

    Exit 0 if the instance turns out feasible, 1 when an explanation of its infeasibility is printed.
    """
    try:
        if solver not in _solver_names():
            raise fail(f"unknown --solver {solver!r}; use one of {', '.join(_solver_names())}")
        try:
            inst = load_instance(file, fmt, robots)
        except ValueError as exc:
            if "solution file" not in str(exc):
                raise
            inst = read_solution(file).instance
        if max_route_duration is not None:
            inst = with_max_route_duration(inst, max_route_duration)
        ex = explain(inst, scheme.value, solver, time_limit)
    except ValueError as exc:
        raise fail(str(exc)) from None
    for line in ex.lines():
        console.print(line)
    console.print(f"({ex.solves} solves)")
    raise typer.Exit(EXIT_OK if ex.feasible else EXIT_NO_PLAN)
