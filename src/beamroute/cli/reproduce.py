"""``beamroute reproduce``: the paper's Monte-Carlo study, its figures, tables and report.

List options take one comma-separated value: ``--sizes 12,14,16,18``, ``--scenarios A,B``,
``--noise-figures 5,7,10`` (typer options cannot take a variable number of words).
"""

from __future__ import annotations

import math
import os
import shlex
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import typer

from ..experiments.config import CONFLICT_MODELS, MAX_NF_DB, SweepConfig, sweep_memory
from ..experiments.study import Study, StudyError, load_study
from ..solvers import SolveError
from .app import app, fail
from .common import CHANNEL_HELP, Output, check_memory, check_outputs, parse_channel_option, solver_names
from .engine_flags import add_engine_flags, engine_flags, engine_knobs
from .options import QUIET_ALIASES, aliased, out_option, quiet_option, service_option, time_limit_option
from .reproduce_run import run_reproduce
from .solve_options import params_file_option, seed_option, solver_option

#: ``--executor``: the executors :func:`~beamroute.experiments.runner.make_executor` makes.
EXECUTORS = ("local", "dask", "serial")
#: ``--tie-break``: the rules :class:`~beamroute.experiments.config.SweepConfig` takes.
TIE_BREAKS = ("seeded", "solver")

# The choices of --conflicts / --sensitivity-conflicts are the sweep's own CONFLICT_MODELS, so
# they cannot drift from what SweepConfig accepts. The library names its executors and tie-break
# rules in code only (make_executor, SweepConfig), so they are listed once above, and
# tests/cli/test_reproduce_choices.py checks them against the library. typer shows and checks a
# Literal's values as it does an Enum's; a type checker cannot read a Literal built from a tuple
# and sees str.
if TYPE_CHECKING:
    ConflictName = str
    ExecutorName = str
    TieBreakName = str
else:
    ConflictName = Literal[CONFLICT_MODELS]
    ExecutorName = Literal[EXECUTORS]
    TieBreakName = Literal[TIE_BREAKS]


def _list(text: str, kind: Callable[[str], Any], name: str, *, allow_empty: bool = False) -> tuple:
    """``--NAME a,b,c`` as a tuple of ``kind``; a one-line exit-2 error otherwise."""
    try:
        vals = tuple(kind(v.strip()) for v in text.replace(" ", ",").split(",") if v.strip())
    except ValueError:
        raise fail(f"--{name}: expected a comma-separated list, e.g. --{name} 12,14,16,18; got {text!r}") from None
    if not vals and not allow_empty:
        raise fail(f"--{name}: give at least one value")
    return vals


#: the options a study file sets (``--study`` refuses them beside it): option name → its section and key
STUDY_OPTIONS = {
    "runs": "[study] runs",
    "sizes": "[study] sizes",
    "scenarios": "[study] scenarios",
    "robots": "[study] robots",
    "solver": "[solver] name",
    "seed": "[study] seed",
    "time_limit": "[solver] time_limit",
    "noise_figure_db": "[channel] noise_figure_db",
    "noise_figures": "[channel] noise_figures_db",
    "conflicts": "[conflicts] model",
    "draws": "[channel] draws",
    "tie_break": "[study] tie_break",
    "service_s": "[study] service_s",
    "channel": "[channel] model",
}


def _reproduce_cmd(
    ctx: typer.Context,
    runs: int = typer.Option(100, "--runs", min=1, help="Monte-Carlo runs per (scenario, n)."),
    sizes: str = typer.Option("12,14,16,18", "--sizes", help="Numbers of visit nodes, comma-separated: 12,14,16,18."),
    scenarios: str = typer.Option("A,B", "--scenarios", help="Scenarios, comma-separated: A,B."),
    robots: int = typer.Option(3, "--robots", "-k", min=1, help="Number of robots K."),
    solver: str = solver_option("the fastest exact engine available"),
    seed: int = seed_option(2024, "Master seed; every instance, channel and tie-break seed derives from it."),
    workers: int | None = typer.Option(None, "--workers", min=1, help="Worker processes (default: all cores)."),
    out: Path = out_option("Output folder (resumes if it holds finished tasks).", Path("reproduction")),
    executor: ExecutorName = typer.Option(
        "local", "--executor", help="local: process pool; dask: Dask distributed; serial: this process."
    ),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Address of a running Dask scheduler (--executor dask)."
    ),
    time_limit: float | None = time_limit_option(None, "Time limit per solve, seconds."),
    task_timeout: float | None = typer.Option(
        None,
        "--task-timeout",
        min=1e-9,
        help="A task running longer is taken to hang: recorded failed, its "
        "worker killed (default 6×time-limit+300 s; none without a "
        "limit).",
    ),
    noise_figure_db: float = typer.Option(
        0.0, "--noise-figure-db", min=-MAX_NF_DB, max=MAX_NF_DB, help="Receiver noise figure of the headline rates, dB."
    ),
    noise_figures: str = typer.Option(
        "5,7,10", "--noise-figures", help="Extra noise figures (dB) at which the same plans are evaluated; '' for none."
    ),
    conflicts: ConflictName = typer.Option("beam_pairs", "--conflicts", help="Conflict model of the instances."),
    draws: int = typer.Option(64, "--draws", min=1, help="Fading draws per link."),
    tie_break: TieBreakName = typer.Option(
        "seeded",
        "--tie-break",
        help="seeded: pick one of the 2^K equally short CUA reversal variants by seed; solver: keep the engine's.",
    ),
    sensitivity_runs: int = typer.Option(
        20,
        "--sensitivity-runs",
        min=0,
        help="Runs per cell of the extra sweep with the other conflict model (0: none).",
    ),
    sensitivity_conflicts: ConflictName | None = typer.Option(
        None,
        "--sensitivity-conflicts",
        help="Conflict model of that sweep (default: main_lobe, or beam_pairs when --conflicts main_lobe).",
    ),
    sensitivity_service: str = typer.Option(
        "",
        "--sensitivity-service",
        help="Service times (s), comma-separated, of extra sweeps of "
        "--sensitivity-runs runs each (e.g. 15,30); '' for none.",
    ),
    service_s: float = service_option(5.0, "Service time of every visit node, seconds."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Draw the figures and write the report."),
    quiet: bool = quiet_option("progress (a bar on a terminal, else a line every 30 s)"),
    pareto: bool = typer.Option(
        False,
        "--pareto/--no-pareto",
        help="Also the travel–throughput front of the first --pareto-runs runs of every "
        "cell (beamroute pareto, heuristic), its mean in the report.",
    ),
    pareto_runs: int = typer.Option(
        20, "--pareto-runs", min=1, help="Runs per cell of --pareto (20: enough for an interval)."
    ),
    pareto_iterations: int = typer.Option(
        500, "--pareto-iterations", min=1, help="Heuristic iterations per plan of --pareto."
    ),
    channel: str = typer.Option("paper", "--channel", metavar="NAME[:k=v,...]", help=CHANNEL_HELP),
    study: Path | None = typer.Option(
        None,
        "--study",
        metavar="FILE.toml",
        help="A study file (network, channel, conflicts, solver, runs; a [regime] "
        "section adds the regime table); it replaces the sweep options above "
        "(docs/reproduction.md).",
    ),
    params_file: Path | None = params_file_option(),
    engine_flags: dict | None = None,
) -> None:
    """Run the paper's Monte-Carlo study into OUT: results.csv, figures, tables.md, report.md.

    Every finished task is written at once to OUT/tasks/<hash>.json; running the same command
    again skips them, so an interrupted run resumes. Exit code 1 if some task failed.
    """
    if study is not None:
        # by name: typer's click and an imported click may be two copies of ParameterSource
        given = [
            name
            for name in STUDY_OPTIONS
            if getattr(ctx.get_parameter_source(name), "name", "DEFAULT") not in ("DEFAULT", "DEFAULT_MAP")
        ]
        if engine_flags or params_file is not None:
            given = [*(engine_flags or {}), "--params"][:1]
            raise fail(
                f"{given[0]}: beside --study the engine's knobs are the study's ([solver]); give them without --study"
            )
        if given:
            raise fail(
                f"--{given[0].replace('_', '-')}: set it in the study file ({STUDY_OPTIONS[given[0]]}), not "
                "beside --study"
            )
        _reproduce_study(
            study,
            out=out,
            executor=executor,
            workers=workers,
            scheduler=scheduler,
            progress=not quiet,
            figures=figures,
            sensitivity_runs=sensitivity_runs,
            sensitivity_conflicts=sensitivity_conflicts,
            sensitivity_service=sensitivity_service,
            task_timeout=task_timeout,
            pareto=(pareto_runs, pareto_iterations) if pareto else None,
        )
        return
    check_outputs([Output("--out", out, "folder")], inputs=[params_file])
    parse_channel_option(channel)  # a bad spec: one line naming --channel
    try:
        solver, knobs = engine_knobs(solver, engine_flags or {}, params_file)
        config = SweepConfig.with_solver(
            time_limit=time_limit,
            runs=runs,
            sizes=_list(sizes, int, "sizes"),
            scenarios=_list(scenarios, str.upper, "scenarios"),
            robots=robots,
            master_seed=seed,
            solver=solver,
            conflicts=conflicts,
            draws=draws,
            noise_figure_db=noise_figure_db,
            noise_figures_db=_list(noise_figures, float, "noise-figures", allow_empty=True),
            tie_break=tie_break,
            service_s=service_s,
            channel=channel,
            params=knobs,
        ).resolved()
        services = _list(sensitivity_service, float, "sensitivity-service", allow_empty=True)
        if not all(math.isfinite(w) and w > 0 for w in services):  # not only after the main sweep
            raise ValueError(
                f"--sensitivity-service: service times must be positive finite seconds, got {sensitivity_service!r}"
            )
    except (ValueError, SolveError) as exc:
        raise fail(exc) from None
    local = (workers or os.cpu_count() or 1) if executor == "local" else 1
    check_memory(
        sweep_memory(config, local),
        f"a sweep of {config.runs} run(s) × {len(config.sizes)} size(s) × "
        f"{len(config.scenarios)} scenario(s) up to n = {max(config.sizes)} with {config.draws} draws on "
        f"{local} worker(s)",
        "lower --sizes, --runs, --draws or --workers",
    )
    code = run_reproduce(
        config,
        out,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        progress=not quiet,
        figures=figures,
        sensitivity_runs=sensitivity_runs,
        sensitivity_conflicts=sensitivity_conflicts,
        sensitivity_service=services,
        task_timeout=task_timeout,
        pareto=(pareto_runs, pareto_iterations) if pareto else None,
        command=_command(
            runs,
            sizes,
            scenarios,
            robots,
            config.solver,
            seed,
            workers,
            out,
            executor,
            scheduler,
            time_limit,
            noise_figure_db,
            noise_figures,
            conflicts,
            draws,
            tie_break,
            sensitivity_runs,
            sensitivity_conflicts,
            sensitivity_service,
            service_s,
        )
        + (f" --pareto --pareto-runs {pareto_runs} --pareto-iterations {pareto_iterations}" if pareto else "")
        + ("" if config.channel_model is None else f" --channel {channel}")
        + "".join(f" {flag} {shlex.quote(str(value))}" for flag, value in (engine_flags or {}).items())
        + ("" if params_file is None else f" --params {shlex.quote(str(params_file))}"),
    )
    raise typer.Exit(code)


def _reproduce_study(
    path: Path,
    *,
    out: Path,
    executor: str,
    workers: int | None,
    scheduler: str | None,
    progress: bool,
    figures: bool,
    sensitivity_runs: int,
    sensitivity_conflicts: str | None,
    sensitivity_service: str,
    task_timeout: float | None,
    pareto: tuple[int, int] | None,
) -> None:
    """``reproduce --study FILE``: the sweep of a study file, its settings in the report."""
    try:
        st = load_study(path)
    except StudyError as exc:
        raise fail(str(exc)) from None
    try:
        if st.config.solver not in solver_names():
            raise SolveError(f"unknown engine {st.config.solver!r}")
        st = Study(st.config.resolved(), st.regime_service_s, st.source)
    except SolveError as exc:
        raise fail(
            f"{st.source}: [solver] name: {str(exc).removeprefix('solve: ')}; use one of {', '.join(solver_names())}"
        ) from None
    services = _list(sensitivity_service, float, "sensitivity-service", allow_empty=True)
    check_outputs([Output("--out", out, "folder")])
    config = st.config
    local = (workers or os.cpu_count() or 1) if executor == "local" else 1
    check_memory(
        sweep_memory(config, local),
        f"the study {path.name} ({config.runs} run(s) × {len(config.sizes)} "
        f"size(s) × {len(config.scenarios)} scenario(s) up to n = {max(config.sizes)}) on {local} worker(s)",
        "lower runs, sizes or draws in the study file, or --workers",
    )
    parts = [
        "beamroute",
        "reproduce",
        "--study",
        str(path),
        "--out",
        str(out),
        "--executor",
        executor,
        "--sensitivity-runs",
        str(sensitivity_runs),
    ]
    if workers:
        parts += ["--workers", str(workers)]
    if sensitivity_service:
        parts += ["--sensitivity-service", sensitivity_service]
    if pareto:
        parts += ["--pareto", "--pareto-runs", str(pareto[0]), "--pareto-iterations", str(pareto[1])]
    text = path.read_text(encoding="utf-8", errors="replace")
    code = run_reproduce(
        config,
        out,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        figures=figures,
        sensitivity_runs=sensitivity_runs,
        sensitivity_conflicts=sensitivity_conflicts,
        sensitivity_service=services,
        task_timeout=task_timeout,
        pareto=pareto,
        command=" ".join(shlex.quote(p) for p in parts),
        study=(path.name, text),
        regime_service_s=st.regime_service_s,
    )
    raise typer.Exit(code)


def _command(
    runs,
    sizes,
    scenarios,
    robots,
    solver,
    seed,
    workers,
    out,
    executor,
    scheduler,
    time_limit,
    noise_figure_db,
    noise_figures,
    conflicts,
    draws,
    tie_break,
    sensitivity_runs,
    sensitivity_conflicts,
    sensitivity_service,
    service_s,
) -> str:
    """The command line that reproduces this run (options spelled out, ``auto`` resolved)."""
    parts = [
        "beamroute",
        "reproduce",
        "--runs",
        str(runs),
        "--sizes",
        sizes,
        "--scenarios",
        scenarios,
        "--robots",
        str(robots),
        "--solver",
        solver,
        "--seed",
        str(seed),
    ]
    if workers:
        parts += ["--workers", str(workers)]
    parts += ["--out", str(out), "--executor", executor]
    if scheduler:
        parts += ["--scheduler", scheduler]
    if time_limit:
        parts += ["--time-limit", f"{time_limit:g}"]
    parts += [
        "--noise-figure-db",
        f"{noise_figure_db:g}",
        "--noise-figures",
        noise_figures,
        "--conflicts",
        conflicts,
        "--draws",
        str(draws),
        "--tie-break",
        tie_break,
        "--service-s",
        f"{service_s:g}",
        "--sensitivity-runs",
        str(sensitivity_runs),
    ]
    if sensitivity_conflicts is not None:
        parts += ["--sensitivity-conflicts", sensitivity_conflicts]
    if sensitivity_service:
        parts += ["--sensitivity-service", sensitivity_service]
    return " ".join(shlex.quote(p) for p in parts)


#: the command: the options above and the engines' knobs (per solve of every task)
reproduce_cmd = app.command("reproduce")(aliased(QUIET_ALIASES)(add_engine_flags(_reproduce_cmd, engine_flags())))
