"""The body of ``beamroute reproduce``, callable from Python (:func:`run_reproduce`): the main
sweep and its sensitivity, service-time, regime and Pareto sweeps, then ``runs.jsonl``, the
figures, tables, ``report.md`` and ``report.html``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import typer

from ..experiments.config import SweepConfig
from ..experiments.paper import write_all
from ..experiments.pareto import ParetoSettings
from ..experiments.pareto_sweep import pareto_rows, write_pareto
from ..experiments.regime import regime_section
from ..experiments.report import build_report, machine_info
from ..experiments.report_html import build_report_html
from ..experiments.results_csv import read_csv
from ..experiments.runner import SweepOutcome, run_sweep
from ..formats import atomic_write_text
from ..formats.atomic import atomic_append_text
from .app import EXIT_BAD_INPUT, EXIT_NO_PLAN, EXIT_OK, fail
from .progress import TaskBar, live_enabled, spinner

__all__ = ["run_reproduce"]


def _study_section(name: str, text: str, config: SweepConfig) -> list[str]:
    """## The study: the file as run and every setting of the sweep it made."""
    settings = ", ".join(f"{k} = {v!r}" for k, v in config.to_dict().items())
    return [
        "## The study\n",
        f"Study file `{name}` (copied to `study.toml` beside this report):\n",
        "```toml\n" + text.rstrip() + "\n```\n",
        f"Settings of the sweep (with defaults): {settings}.\n",
    ]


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
