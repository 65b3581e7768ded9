"""``beamroute generate`` and ``beamroute solve``.

``solve`` runs :func:`beamroute.solvers.solve`; the engines' own knobs are options built from
their declarations (:mod:`.engine_flags`) or a ``--params FILE.toml``, and ``--solver`` takes
the engines of the registry, so no engine is named here (``auto`` aside).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from ..channel_models import CHANNEL_MODELS
from ..conflicts import CONFLICT_MODELS
from ..evaluate import Evaluation, evaluate
from ..experiments.config import SCENARIOS
from ..explain import explain
from ..formats import instance_to_json, read_radio_map
from ..formats.solution_json import solution_to_json
from ..instance import DEFAULTS, Instance, generate, with_conflict_model
from ..objective import Objective, drop_cost
from ..plotting import plot_plan, save_figure
from ..plotting.save import FIGURE_SUFFIXES
from ..radio_maps import RadioMap
from ..solvers import SolveError, solve, with_max_route_duration
from ..solvers.api import AUTO_DEFAULT_TIME_LIMIT, bound_source
from ..solvers.load import engines_named, no_plan_advice
from ..solvers.registry import SCHEMES
from ..solvers.result import Result, Status
from .app import EXIT_NO_PLAN, EXIT_OK, OUTPUTS_DONE, app, fail
from .common import (
    ConflictModel,
    FileFormat,
    Interference,
    ObjectiveKind,
    Output,
    Scenario,
    Scheme,
    build_network,
    check_outputs,
    emit_text,
    is_stdout,
    load_instance,
    parse_channel_option,
    parse_xy,
)
from .engine_flags import add_engine_flags, engine_flags, engine_knobs
from .floor import ENERGY_OPTIONS, FLOOR_ONLY, generate_on_floor
from .options import SERVICE_ALIASES, add_aliases, out_option, quiet_option, service_option, time_limit_option
from .progress import SolveProgress, live_enabled
from .solve_options import (
    FORMAT_ALIASES,
    WEIGHTS_DEFAULT,
    input_format_option,
    interference_option,
    objective_from_options,
    objective_option,
    params_file_option,
    rate_weight_option,
    seed_option,
    solver_option,
    weights_option,
)

__all__ = ["generate_cmd", "solve_cmd", "EXPLAIN_MAX_N"]

console = Console(highlight=False, soft_wrap=True, markup=False)  # paths and names are text, never markup
_stderr = Console(highlight=False, soft_wrap=True, stderr=True, markup=False)

#: ``solve`` names the cause of a proven infeasibility itself up to this many visit nodes
#: (:func:`beamroute.explain.explain`, a deletion filter of ~n solves); above it, it
#: points to ``beamroute explain``.
EXPLAIN_MAX_N = 25


def _generate_cmd(
    scenario: Scenario | None = typer.Option(
        None, "--scenario", help="A: nodes in the collision area (default); B: all cells."
    ),
    nodes: int | None = typer.Option(None, "--nodes", "-n", min=1, help="Number of visit nodes (default 16)."),
    robots: int = typer.Option(3, "--robots", "-k", min=1, help="Number of robots."),
    seed: int = seed_option(0, "Random seed (same seed, same instance)."),
    layout: str | None = typer.Option(None, "--layout", help="three_cell (paper, default) or hex_grid."),
    rings: int | None = typer.Option(None, "--rings", min=0, help="Rings of the hex_grid layout (default 1: 7 cells)."),
    bs: str | None = typer.Option(
        None,
        "--bs",
        metavar="X,Y;X,Y;...",
        help="Explicit BS positions (m) instead of --layout; neighbours sqrt(3)·side apart.",
    ),
    beams: int = typer.Option(DEFAULTS.beams, "--beams", min=1, help="Beams M per BS."),
    cell_side: float | None = typer.Option(
        None,
        "--cell-side",
        min=1e-9,
        help=f"Hexagon side l, metres (default {DEFAULTS.cell_side_m:g}; with "
        "--floor a quarter of the floor's longer side, 2-50 m).",
    ),
    depot: str | None = typer.Option(
        None,
        "--depot",
        metavar="X,Y|NAME",
        help="Depot position (m); default the layout's junction of three cells. With "
        "--floor: a vertex name (default a charger, else a parking spot, else "
        "the first vertex).",
    ),
    floor: Path | None = typer.Option(
        None,
        "--floor",
        metavar="FILE",
        help="Build the instance on a floor: an Open-RMF nav graph (.yaml), a Nav2 "
        "route graph (.geojson) or a travel-time matrix (.csv); docs/floors.md.",
    ),
    tasks: str | None = typer.Option(
        None, "--tasks", metavar="NAME,NAME,...", help="With --floor: the task vertices (names, or 0-based indices)."
    ),
    random_tasks: int | None = typer.Option(
        None, "--random-tasks", min=1, metavar="N", help="With --floor: N task vertices drawn with --seed."
    ),
    level: str | None = typer.Option(None, "--level", help="With an Open-RMF --floor: the level (default the first)."),
    service_s: float = service_option(DEFAULTS.service_s, "Service time w_i of every visit node, seconds."),
    speed: float = typer.Option(DEFAULTS.speed_mps, "--speed", min=1e-9, help="Robot speed v, m/s."),
    conflicts: ConflictModel = typer.Option(ConflictModel(CONFLICT_MODELS[0]), "--conflicts", help="Conflict model."),
    threshold_db: float | None = typer.Option(
        None, "--threshold-db", help="With --conflicts sinr: the SINR drop that makes a conflict, dB (default 3)."
    ),
    horizon: float | None = typer.Option(
        None, "--horizon", min=1e-9, help="Window and depot window [0, H] s (default 300)."
    ),
    allow_wait: bool = typer.Option(False, "--allow-wait/--no-wait", help="Let robots wait before service."),
    allow_idle: bool | None = typer.Option(
        None,
        "--allow-idle/--no-idle",
        help="Let robots serve nothing and stay at the depot (lifts the paper's "
        "every-robot rule; more robots than tasks). Default: on with --floor, off for the paper's scenarios.",
    ),
    station_capacity: int | None = typer.Option(
        None,
        "--station-capacity",
        min=0,
        metavar="K",
        help="With --floor: tasks on one vertex share it, at most K served at once (default 1; 0: no limit).",
    ),
    balance: bool | None = typer.Option(
        None,
        "--balance/--no-balance",
        help="With --floor: give the instance the objective weighted 1,K (travel + K·makespan) so "
        "work spreads over the fleet (default on; solve --objective overrides it).",
    ),
    mutex: str | None = typer.Option(
        None,
        "--mutex",
        metavar="refuse|services",
        help="With --floor: Open-RMF mutex groups — refuse the floor (default) or plan each group over "
        "the services at its vertices (driving through is not planned).",
    ),
    chargers: int | None = typer.Option(
        None,
        "--chargers",
        metavar="N",
        help="With --floor: N chargers at vertices — the floor's charging spots first, then the vertices "
        "nearest the depot without a task; on a matrix at task nodes (default 0).",
    ),
    charge_rate_w: float | None = typer.Option(
        None, "--charge-rate-w", metavar="W", help="With --chargers: their power, watts (default 500)."
    ),
    charger_capacity: int | None = typer.Option(
        None, "--charger-capacity", metavar="K", help="With --chargers: robots charging at once at each (default 1)."
    ),
    battery_wh: float | None = typer.Option(
        None,
        "--battery-wh",
        metavar="C",
        help="With --floor: every robot has a battery of C Wh (default none: no energy limit).",
    ),
    initial_wh: float | None = typer.Option(
        None, "--initial-wh", metavar="WH", help="With --battery-wh: the energy at the start (default full)."
    ),
    reserve_wh: float | None = typer.Option(
        None, "--reserve-wh", metavar="WH", help="With --battery-wh: never below this (default 10% of C)."
    ),
    wh_per_m: float | None = typer.Option(
        None, "--wh-per-m", metavar="WH", help="With --battery-wh: energy per metre driven (default 0.05)."
    ),
    wh_per_service_s: float | None = typer.Option(
        None, "--wh-per-service-s", metavar="WH", help="With --battery-wh: energy per second of service (default 0)."
    ),
    out: Path = out_option("Instance file to write (JSON; - for standard output)."),
    channel: str | None = typer.Option(
        None,
        "--channel",
        metavar="NAME[:k=v,...]",
        help="With --conflicts sinr: the channel model of the mean path gain "
        f"({', '.join(CHANNEL_MODELS)}; docs/channels.md).",
    ),
) -> None:
    """Generate a seeded scenario-A or -B instance, or one on a floor (--floor), and write it as
    JSON (SPEC §8)."""
    check_outputs([Output("--out", out)], inputs=[floor])
    try:
        kwargs: dict = {}
        if horizon is not None:
            kwargs = {"window_s": (0.0, horizon), "depot_window_s": (0.0, horizon)}
        if threshold_db is not None:
            if conflicts.value != "sinr":
                raise fail(
                    f"--threshold-db is a parameter of --conflicts sinr, not {conflicts.value}; "
                    "drop it or use --conflicts sinr"
                )
            kwargs["threshold_db"] = threshold_db
        if channel is not None:
            if conflicts.value != "sinr":
                raise fail(
                    f"--channel is a parameter of --conflicts sinr (its mean path gain), not "
                    f"{conflicts.value}; drop it or use --conflicts sinr"
                )
            parse_channel_option(channel)  # a bad spec: one line naming --channel
            kwargs["channel"] = channel
        params = {
            "conflicts": conflicts.value,
            "allow_wait": allow_wait,
            "service_s": service_s,
            "speed_mps": speed,
            "robots_may_idle": floor is not None if allow_idle is None else allow_idle,
            **kwargs,
        }
        energy = {
            "chargers": chargers,
            "charge_rate_w": charge_rate_w,
            "charger_capacity": charger_capacity,
            "battery_wh": battery_wh,
            "initial_wh": initial_wh,
            "reserve_wh": reserve_wh,
            "wh_per_m": wh_per_m,
            "wh_per_service_s": wh_per_service_s,
        }
        if floor is not None:
            params["station_capacity"] = 1 if station_capacity is None else station_capacity
            params["mutex"] = "refuse" if mutex is None else mutex
            params["balance"] = True if balance is None else balance
            params.update({arg: value for arg, value in energy.items() if value is not None})
            given = {"--scenario": scenario, "--nodes": nodes, "--layout": layout, "--rings": rings}
            inst = generate_on_floor(
                floor,
                robots,
                tasks=tasks,
                random_tasks=random_tasks,
                level=level,
                depot=depot,
                bs=bs,
                cell_side=cell_side,
                seed=seed,
                given=given,
                beams=beams,
                **params,
            )
        else:
            floor_only = (tasks, random_tasks, level, station_capacity, mutex, balance)
            for option, value in zip(FLOOR_ONLY, (*floor_only, *(energy[a] for a in ENERGY_OPTIONS.values()))):
                if value is not None:
                    raise fail(
                        f"{option} needs --floor FILE (a floor's vertices to put tasks on); add it or drop {option}"
                    )
            if depot is not None:
                params["depot_xy"] = parse_xy(depot, "--depot", 1)[0]
            net = build_network(
                layout or "three_cell",
                1 if rings is None else rings,
                DEFAULTS.cell_side_m if cell_side is None else cell_side,
                beams,
                bs,
            )
            which = scenario.value if scenario is not None else SCENARIOS[0]
            inst = generate(which, 16 if nodes is None else nodes, robots, seed, network=net, **params)
        emit_text(out, instance_to_json(inst) + "\n")
    except ValueError as exc:
        raise fail(exc) from None
    (_stderr if is_stdout(out) else console).print(f"wrote {'standard output' if is_stdout(out) else out}: {inst!r}")


#: the command: its options and the old spelling of --service-s
generate_cmd = app.command("generate")(add_aliases(_generate_cmd, SERVICE_ALIASES[:1]))


def no_plan_hint(ran: str, result: Result, n: int) -> str:
    """The hint after a run of ``--solver ran`` ended with no plan in its time
    (:func:`~beamroute.solvers.load.no_plan_advice`): a longer time limit and the engines that
    would bring something new, never ``ran`` nor an engine the portfolio already ran."""
    done = {ran, *engines_named(result.solver), *(ph.engine for ph in getattr(result.stats, "phases", ()))}
    advice = no_plan_advice(done, n)
    text = "no plan in the time given: raise --time-limit"
    if advice.engines:
        text += ", or use " + " or ".join(f"--solver {name}" for name in advice.engines)
    elif advice.beyond:
        text += (
            " (no exact engine reaches n = "
            + f"{n}: "
            + ", ".join(f"{name} up to {reach}" for name, reach in advice.beyond)
            + ")"
        )
    if not advice.exact_ran:
        text += f"; {' / '.join(advice.ran)} proves no infeasibility: no plan found is not a proof there is none"
    return text


def _print_result(inst: Instance, result: Result, ev: Evaluation | None, ran: str = "auto") -> None:
    engine = f"{result.solver} {result.solver_version}".strip()
    console.print(f"status     {result.status.value}   ({engine})")
    if result.message:
        console.print(f"message    {result.message}")
    obj = "—" if result.objective is None else f"{result.objective:.4f} s"
    source = bound_source(result)
    bound = "—" if result.bound is None else f"{result.bound:.4f} s" + (f" ({source})" if source else "")
    gap = "—" if result.gap is None else f"{100 * result.gap:.4f} %"
    console.print(f"objective  {obj} ({result.objective_name})   bound {bound}   gap {gap}")
    console.print(f"runtime    {result.runtime:.3f} s solve + {result.build_time:.3f} s build")
    if result.plan is None:
        if result.status is Status.TIME_LIMIT_NO_SOLUTION:
            console.print(f"hint       {no_plan_hint(ran, result, inst.n)}")
        return
    console.print(f"travel     {result.plan.travel_time(inst):.4f} s total, makespan {result.plan.makespan():.4f} s")
    table = Table(title=None, show_edge=False, pad_edge=False)
    table.add_column("robot", justify="right")
    table.add_column("route (node@start s)")
    table.add_column("back at", justify="right")
    for k, (r, s, ret) in enumerate(zip(result.plan.routes, result.plan.start, result.plan.returns)):
        table.add_row(str(k + 1), " → ".join(f"{v}@{t:.2f}" for v, t in zip(r, s)), f"{ret:.2f}")
    console.print(table)
    if inst.penalty is not None:
        dropped = result.plan.dropped(inst)
        cost = drop_cost(inst, result.plan)
        console.print(f"dropped    {len(dropped)} optional task(s) {list(dropped)}, {cost:.4f} s of penalty")
    if ev is not None:
        if ev.collisions:
            text = ", ".join(f"{c.nodes[0]}–{c.nodes[1]} ({c.overlap:.2f} s)" for c in ev.collisions)
            console.print(f"collisions {len(ev.collisions)}: {text}")
        else:
            console.print("collisions 0")
        if ev.overall_mbps is not None:
            console.print(f"rate       {ev.overall_mbps:.1f} Mbps overall ({ev.interference} interference)")
        if "interference_mbit" in ev.objective_parts:
            parts = ev.objective_parts
            console.print(
                f"objective  = {parts['travel_time_s']:.4f} s travel + {parts['interference_cost_s']:.4f} s "
                f"for {parts['interference_mbit']:.1f} Mbit lost to interference"
            )


def _goal(
    inst: Instance,
    objective: ObjectiveKind | None,
    weights: str,
    rate_weight: float | None,
    interference: str,
    rmap: RadioMap | None,
) -> Objective:
    """The objective of ``solve``: ``--objective`` (and its options), else the instance's own
    (``Instance.objective``, a floor's balancing default), else the paper's travel time."""
    if objective is None and inst.objective is not None:
        if weights != WEIGHTS_DEFAULT or rate_weight is not None:
            raise fail("--weights / --rate-weight need --objective (the instance's own objective has its weights)")
        spec = inst.objective
        return Objective(str(spec["kind"]), tuple(spec.get("weights", (1.0, 0.0))))
    return objective_from_options(objective or "travel_time", weights, rate_weight, interference, rmap)


def _problem(
    file: Path | None,
    fmt: FileFormat,
    scenario: Scenario | None,
    nodes: int,
    seed: int,
    robots: int | None,
    allow_wait: bool | None,
    conflicts: ConflictModel | None,
    max_route_duration: float | None,
    allow_idle: bool | None = None,
) -> Instance:
    """The instance solved: read or generated, with the command line's overrides applied (so the
    solution file embeds exactly the problem solved)."""
    if scenario is not None:
        inst = generate(scenario.value, nodes, robots or DEFAULTS.robots, seed, robots_may_idle=bool(allow_idle))
    else:
        assert file is not None  # _solve_cmd asks for FILE or --scenario
        inst = load_instance(file, fmt, robots)
    changes: dict[str, Any] = {}
    if allow_idle is not None and allow_idle != inst.robots_may_idle:
        changes["robots_may_idle"] = allow_idle
    if robots is not None and robots != inst.robots:
        changes["robots"] = robots
    if allow_wait is not None and allow_wait != inst.allow_wait:
        changes["allow_wait"] = allow_wait
    if changes:
        inst = inst.replace(**changes)
    if conflicts is not None:
        inst = with_conflict_model(inst, conflicts.value)
    if max_route_duration is not None:
        inst = with_max_route_duration(inst, max_route_duration)
    return inst


def _write_outputs(
    inst: Instance, result: Result, ev: Evaluation | None, scheme: Scheme, json_out: Path | None, plot: Path | None
) -> tuple[list[Path], list[str]]:
    """Write ``--json`` and ``--plot``; returns (paths written, what could not be written)."""
    written, unwritable = [], []
    if json_out is not None:
        try:
            emit_text(json_out, solution_to_json(inst, result, ev))
            if not is_stdout(json_out):
                written.append(json_out)
        except OSError as exc:
            unwritable.append(f"--json {json_out} ({exc.strerror or exc})")
    if plot is not None and result.plan is not None:
        ax = plot_plan(
            inst,
            result.plan,
            collisions=None if ev is None else ev.collisions,
            title=f"{'MP-CA' if scheme.value == 'ca' else 'MP-CUA'}: {result.objective:.3f} s",
        )
        fig = ax.get_figure(root=True)
        assert fig is not None  # plot_plan draws on a figure of its own
        try:
            save_figure(fig, plot)
            written.append(plot)
        except OSError as exc:
            unwritable.append(f"--plot {plot} ({exc.strerror or exc})")
    return written, unwritable


def _solve_cmd(
    file: Path | None = typer.Argument(None, help="Instance file (omit to generate one with --scenario)."),
    scheme: Scheme = typer.Option(Scheme(SCHEMES[0]), "--scheme", help="ca: MP-CA (collision-aware); cua: MP-CUA."),
    solver: str = solver_option(
        "a first plan at once, then an exact proof where it is within reach, else the best plan in the time"
    ),
    time_limit: float | None = time_limit_option(
        None,
        "Solver time limit, seconds (default: none; with --solver auto on an instance no exact engine can "
        f"prove, {AUTO_DEFAULT_TIME_LIMIT:g} s).",
    ),
    seed: int = seed_option(0, "Solver seed; with --scenario also the instance seed."),
    threads: int = typer.Option(1, "--threads", min=1, help="Solver threads (1: deterministic)."),
    params_file: Path | None = params_file_option(),
    fmt: FileFormat = input_format_option(),
    scenario: Scenario | None = typer.Option(None, "--scenario", help="Generate the instance instead of reading FILE."),
    nodes: int = typer.Option(16, "--nodes", "-n", min=1, help="With --scenario: number of visit nodes."),
    robots: int | None = typer.Option(None, "--robots", "-k", min=1, help="Number of robots (overrides the file)."),
    allow_wait: bool | None = typer.Option(None, "--allow-wait/--no-wait", help="Override the file's waiting rule."),
    allow_idle: bool | None = typer.Option(
        None,
        "--allow-idle/--no-idle",
        help="Override the file's idle rule: robots may serve nothing and stay at the depot (robots_may_idle).",
    ),
    conflicts: ConflictModel | None = typer.Option(
        None, "--conflicts", help="Recompute the conflict pairs with this model."
    ),
    objective: ObjectiveKind | None = objective_option(from_file=True),
    weights: str = weights_option(),
    rate_weight: float | None = rate_weight_option(),
    max_route_duration: float | None = typer.Option(
        None, "--max-route-duration", min=1e-9, help="Cap on each robot's time away, seconds."
    ),
    interference: Interference = interference_option(),
    channel_seed: int = typer.Option(
        0, "--channel-seed", min=0, help="Seed of the fading draws of the rate evaluation."
    ),
    radio_map_file: Path | None = typer.Option(
        None,
        "--radio-map",
        metavar="MAP.npz",
        help="Per-BS path-gain grid for the rates and the rate_aware weights (instead of the analytic path loss).",
    ),
    json_out: Path | None = typer.Option(
        None,
        "--json",
        help="Write the solution file (SPEC §8) here (- for standard output; the "
        "plan table then goes to standard error).",
    ),
    plot: Path | None = typer.Option(None, "--plot", help="Draw cells, beams, nodes, routes, collisions (PNG/PDF)."),
    quiet: bool = quiet_option("live progress line"),
    engine_flags: dict | None = None,
) -> None:
    """Solve MP-CA or MP-CUA on an instance file or a generated scenario and print the plan."""
    try:
        if (file is None) == (scenario is None):
            raise fail("give an instance FILE or --scenario A|B (not both)")
        # before a long solve, not after
        check_outputs(
            [Output("--json", json_out), Output("--plot", plot, "binary", FIGURE_SUFFIXES)],
            inputs=[file, params_file, radio_map_file],
        )
        engine, knobs = engine_knobs(solver, engine_flags or {}, params_file)
        inst = _problem(file, fmt, scenario, nodes, seed, robots, allow_wait, conflicts, max_route_duration, allow_idle)
        rmap = None if radio_map_file is None else read_radio_map(radio_map_file)
        goal = _goal(inst, objective, weights, rate_weight, interference.value, rmap)
        with SolveProgress(live_enabled(quiet)) as live:
            result = solve(
                inst,
                scheme.value,
                engine,
                params=knobs,
                time_limit=time_limit,
                seed=seed,
                threads=threads,
                progress=live.callback,
                objective=goal,
            )
    except ValueError as exc:  # InstanceError, SolveError, …: bad input
        raise fail(exc) from None
    ev = (
        None
        if result.plan is None
        else evaluate(
            inst,
            result.plan,
            seed=channel_seed,
            interference=interference.value,
            objective=result.objective_spec,
            radio_map=rmap,
        )
    )
    # the files first: a closed stdout (`| head`) must not lose the computed plan
    written, unwritable = _write_outputs(inst, result, ev, scheme, json_out, plot)
    # with --json -, standard output holds the solution file and nothing else
    with contextlib.redirect_stdout(sys.stderr) if is_stdout(json_out) else contextlib.nullcontext():
        _print_result(inst, result, ev, engine)
        for path in written:
            console.print(f"wrote {path}")
        OUTPUTS_DONE.set()
        if unwritable:
            raise fail(f"cannot write {' and '.join(unwritable)}; give a writable path (the plan is printed above)")
        if result.status is Status.INFEASIBLE:
            if not result.solver.endswith("/precheck"):  # the precheck's message already is the cause
                _print_cause(inst, scheme.value, file, fmt, max_route_duration)
            raise typer.Exit(EXIT_NO_PLAN)
    raise typer.Exit(EXIT_OK if result.status.has_plan else EXIT_NO_PLAN)


#: the command: the options above and one per engine knob the engines declare for the CLI
solve_cmd = app.command("solve")(add_aliases(add_engine_flags(_solve_cmd, engine_flags()), FORMAT_ALIASES))


def _print_cause(
    inst: Instance,
    scheme: str,
    file: Path | None,
    fmt: FileFormat | None = None,
    max_route_duration: float | None = None,
) -> None:
    """After a solver proved an instance infeasible: name a minimal cause (small instances)."""
    if inst.n <= EXPLAIN_MAX_N:
        try:
            ex = explain(inst, scheme, "auto", time_limit=2.0)
        except SolveError:  # no exact engine for the sub-solves here: point to `explain` instead
            ex = None
        if ex is not None and not ex.feasible:
            for line in ex.lines():
                console.print(f"cause      {line}")
            return
    where = str(file) if file is not None else "FILE (write the instance with beamroute generate -o FILE)"
    if fmt is not None and fmt.value != "json":
        where += f" --input-format {fmt.value} --robots {inst.robots}"
    if max_route_duration is not None:
        where += f" --max-route-duration {max_route_duration:g}"
    console.print(f"cause      not analysed here (n = {inst.n}); run: beamroute explain {where} --scheme {scheme}")
