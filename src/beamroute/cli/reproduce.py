"""``beamroute reproduce``: the paper's Monte-Carlo study, its figures, tables and report.

List options take one comma-separated value: ``--sizes 12,14,16,18``, ``--scenarios A,B``,
``--noise-figures 5,7,10`` (typer options cannot take a variable number of words).
"""

from __future__ import annotations

import json
import math
import os
import shlex
import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import typer

from ..experiments.config import CONFLICT_MODELS, MAX_NF_DB, SweepConfig, sweep_memory
from ..experiments.paper import write_all
from ..experiments.pareto import ParetoSettings
from ..experiments.pareto_sweep import pareto_rows, write_pareto
from ..experiments.regime import regime_section
from ..experiments.report import build_report, machine_info
from ..experiments.report_html import build_report_html
from ..experiments.runner import SweepOutcome, read_csv, run_sweep
from ..experiments.study import Study, StudyError, load_study
from ..formats import atomic_write_text
from ..formats.atomic import atomic_append_text
from ..solvers import SolveError
from .app import EXIT_BAD_INPUT, EXIT_NO_PLAN, EXIT_OK, app, fail
from .common import CHANNEL_HELP, Output, check_memory, check_outputs, parse_channel_option, solver_names
from .engine_flags import add_engine_flags, engine_flags, engine_knobs
from .options import QUIET_ALIASES, aliased, out_option, quiet_option, service_option, time_limit_option
from .progress import TaskBar, live_enabled, spinner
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


def _study_section(name: str, text: str, config: SweepConfig) -> list[str]:
    """## The study: the file as run and every setting of the sweep it made."""
    settings = ", ".join(f"{k} = {v!r}" for k, v in config.to_dict().items())
    return [
        "## The study\n",
        f"Study file `{name}` (copied to `study.toml` beside this report):\n",
        "```toml\n" + text.rstrip() + "\n```\n",
        f"Settings of the sweep (with defaults): {settings}.\n",
    ]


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


def run_reproduce(
    config: SweepConfig,
    out: Path,
    *,
    executor: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    figures: bool = True,
    sensitivity_runs: int = 0,
    sensitivity_conflicts: str | None = None,
    sensitivity_service: tuple[float, ...] = (),
    command: str = "",
    task_timeout: float | None = None,
    pareto: tuple[int, int] | None = None,
    study: tuple[str, str] | None = None,
    regime_service_s: tuple[float, ...] = (),
) -> int:
    """The body of ``beamroute reproduce`` (callable from Python): sweep, figures, report;
    ``pareto = (runs, iterations)``: also the mean travel–throughput fronts; ``study = (file
    name, text)``: the study file in the report; ``regime_service_s``: one sweep per service time
    (``config.realisations`` > 0) and the regime table of them in the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if study is not None:
        atomic_write_text(out / "study.toml", study[1])
    t0 = time.perf_counter()
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    sweep = partial(
        run_sweep,
        out=out,
        executor=executor,
        workers=workers,
        scheduler=scheduler,
        progress=TaskBar.for_sweep(progress),
        task_timeout=task_timeout,
    )
    try:
        outcome = sweep(config)
    except (RuntimeError, OSError) as exc:
        raise fail(exc, EXIT_BAD_INPUT) from None
    main_wall = time.perf_counter() - t0
    failed = outcome.failed
    sens_cfg = sens_rows = None
    if sensitivity_runs > 0:
        other = sensitivity_conflicts or ("beam_pairs" if config.conflicts == "main_lobe" else "main_lobe")
        if other != config.conflicts:
            sens_cfg = replace(config, conflicts=other, runs=min(sensitivity_runs, config.runs))
            s_out = sweep(sens_cfg, csv_name=f"results_{other}.csv", label=f"sensitivity ({other})")
            failed += s_out.failed
            sens_rows = _rows(s_out)
    service_sweeps = []
    for w in sensitivity_service if sensitivity_runs > 0 else ():
        if w == config.service_s:
            continue
        w_cfg = replace(config, service_s=float(w), runs=min(sensitivity_runs, config.runs))
        w_out = sweep(w_cfg, csv_name=f"results_service{w:g}s.csv", label=f"sensitivity (service {w:g} s)")
        failed += w_out.failed
        service_sweeps.append((w_cfg, _rows(w_out)))
    regime = _regime_sweeps(outcome, regime_service_s, sweep)
    failed += sum(o.failed for o in regime if o is not outcome)
    front_rows = None
    if pareto is not None:
        tp = time.perf_counter()
        front_rows = pareto_rows(
            config,
            pareto[0],
            ParetoSettings(iterations=pareto[1], conflict_sweep=(("main_lobe", None), ("cross_cell", None))),
        )
        typer.echo(
            f"pareto: {len(front_rows)} points of {pareto[0]} run(s) per cell in {time.perf_counter() - tp:.1f} s"
        )
    wall = time.perf_counter() - t0
    log = {
        "started_utc": started,
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "wall_s": wall,
        "main_sweep_wall_s": main_wall,
        "ran": outcome.ran,
        "skipped": outcome.skipped,
        "failed": failed,
        "executor": executor,
        "workers": workers,
        "command": command,
        "config": config.to_dict(),
    }
    atomic_append_text(out / "runs.jsonl", json.dumps(log) + "\n")  # one line per invocation (resumed: several)
    rows = _rows(outcome)
    typer.echo(
        f"{outcome.ran} task(s) run, {outcome.skipped} resumed from {out / 'tasks'}, {outcome.failed} failed; "
        f"{main_wall:.1f} s; wrote {outcome.csv_path}"
    )
    if figures and rows:
        with spinner("writing the figures, tables, report.md and report.html", progress and live_enabled(False)):
            files, info = write_all(rows, config, out)
            if front_rows is not None:
                files += write_pareto(front_rows, out)
            machine = machine_info()
            extra = ([_study_section(*study, config)] if study else []) + [
                regime_section([(o.config, o.records) for o in regime], command)
            ]
            text = build_report(
                rows,
                config,
                info=info,
                sensitivity_rows=sens_rows,
                sensitivity_config=sens_cfg,
                service_sweeps=service_sweeps,
                invocations=_invocations(out / "runs.jsonl", config),
                command=command,
                machine=machine,
                pareto=None if front_rows is None or pareto is None else (front_rows, pareto[0]),
                extra_sections=extra,
            )
            atomic_write_text(out / "report.md", text)
            atomic_write_text(out / "report.html", build_report_html(text, rows, config))
        typer.echo(
            f"wrote {len(files)} figure/table files under {out}, {out / 'report.md'} and "
            f"{out / 'report.html'} (interactive figures)"
        )
    return EXIT_NO_PLAN if failed else EXIT_OK


def _regime_sweeps(
    outcome: SweepOutcome, services: tuple[float, ...], sweep: Callable[..., SweepOutcome]
) -> list[SweepOutcome]:
    """The sweeps of the regime table: the main one where its service time is listed, one more
    (``results_regime_service<W>s.csv``) for every other service time."""
    out = []
    for w in services:
        if w == outcome.config.service_s:
            out.append(outcome)
            continue
        out.append(
            sweep(
                replace(outcome.config, service_s=float(w)),
                csv_name=f"results_regime_service{w:g}s.csv",
                label=f"regime (service {w:g} s)",
            )
        )
    return out


def _rows(outcome: SweepOutcome) -> list[dict[str, Any]]:
    """The rows of the CSV a sweep wrote (:func:`run_sweep` always writes one)."""
    assert outcome.csv_path is not None
    return read_csv(outcome.csv_path)


def _invocations(path: Path, config: SweepConfig) -> list[dict]:
    """The invocations of this sweep logged in ``runs.jsonl`` (a resumed sweep has several)."""
    out = []
    try:
        for line in path.read_text().splitlines():
            rec = json.loads(line)
            if rec.get("config") == config.to_dict():
                out.append(rec)
    except (OSError, ValueError):
        return []
    return out


#: the command: the options above and the engines' knobs (per solve of every task)
reproduce_cmd = app.command("reproduce")(aliased(QUIET_ALIASES)(add_engine_flags(_reproduce_cmd, engine_flags())))
