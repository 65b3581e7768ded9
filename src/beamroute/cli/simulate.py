"""``beamroute simulate``: a seeded discrete-event simulation of a shift (``docs/operations.md``)."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import typer
from rich.console import Console

from ..evaluate import mean_ci95
from ..experiments.config import WORKER_BASE_BYTES
from ..experiments.runner import make_executor
from ..formats.atomic import atomic_write_text
from ..instance import Instance
from ..objective import Objective
from ..operations.simulate import (
    LEG_ENERGY,
    REPLAN_ITERATIONS,
    REPLAN_TIME_S,
    SAFETY_CAP_S,
    Outcome,
    SimJob,
    SimParams,
    objective_of,
    run_job,
    soft_windows,
)
from ..plan import Plan
from ..plotting import plot_timeline, save_figure
from ..solvers import SolveError, registry
from ..solvers.options import MAX_SEED, SolveOptions
from ..solvers.registry import SCHEMES
from .app import EXIT_BAD_INPUT, EXIT_NO_PLAN, app, fail
from .arrivals import read_arrivals
from .common import (
    CHANNEL_HELP,
    ObjectiveKind,
    Output,
    check_memory,
    check_outputs,
    load_instance_or_solution,
    parse_channel_option,
)
from .engine_flags import add_engine_flags, engine_flags, engine_knobs
from .options import SERVICE_ALIASES, add_aliases, out_option, service_option, time_limit_option
from .reproduce import ExecutorName
from .solve_options import (
    anytime_help,
    objective_from_options,
    objective_option,
    params_file_option,
    rate_weight_option,
    resolve_anytime,
    seed_option,
    solver_option,
    weights_option,
)

__all__ = ["simulate_cmd"]

#: the most shifts ``--seeds`` asks for (each a whole simulated shift per scheme).
MAX_RUNS = 100_000

console = Console(highlight=False, soft_wrap=True, markup=False)  # paths and names are text, never markup

_COLUMNS = (
    "scheme",
    "served",
    "rejected",
    "on_time_pct",
    "mean_late_s",
    "max_late_s",
    "utilisation_pct",
    "collisions",
    "resource_overruns",
    "dropped",
    "mean_rate_mbps",
    "rate_ci95_low_mbps",
    "rate_ci95_high_mbps",
)
#: ``--seeds`` by default with ``--compare``: a difference of ~5 Mbps between the schemes needs
#: about 19 paired seeds to show (docs/operations.md); one seed without ``--compare``
COMPARE_SEEDS = 20


def _csv(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{float(v):.6f}" if isinstance(v, (float, np.floating)) else v) for k, v in r.items()})
    return buf.getvalue()


def paired_test(d: np.ndarray) -> tuple[float, float, float | None]:
    """The paired t-test of per-seed differences ``d`` (scheme a − scheme b on the same shift):
    the mean difference, the half-width of its 95 % t-interval and the two-sided p-value of
    "no difference" (``None`` for fewer than two seeds or no spread)."""
    mean, (lo, _) = mean_ci95(d)
    if len(d) < 2 or not np.ptp(d) > 0:
        return mean, mean - lo, None
    from scipy import stats  # lazy: scipy only for a comparison over seeds

    return mean, mean - lo, float(stats.ttest_1samp(d, 0.0).pvalue)


def _simulate_cmd(
    instance: Path = typer.Argument(..., help="Instance file (the tasks known at the start of the shift)."),
    seed: int = seed_option(0, "Seed of arrivals, failures, travel and service times (and of each re-plan)."),
    out: Path = out_option("Folder for the CSVs, summary and figures."),
    scheme: str = typer.Option(
        SCHEMES[0], "--scheme", help=f"{' or '.join(SCHEMES)}; --compare runs several on the same shift."
    ),
    compare: str | None = typer.Option(
        None, "--compare", help=f"Schemes to compare on the same shift, e.g. {','.join(SCHEMES)}."
    ),
    seeds: int | None = typer.Option(
        None,
        "--seeds",
        min=1,
        max=MAX_RUNS,
        show_default=False,
        help=f"Seeds S … S+N−1 (default 1; with --compare {COMPARE_SEEDS}, and a paired t-test over them).",
    ),
    realisations: int = typer.Option(
        30,
        "--realisations",
        min=0,
        max=10_000,
        help="Rates: expected over R channel realisations, each node with its own "
        "channel, with a 95 % interval (0: one draw).",
    ),
    workers: int | None = typer.Option(
        None, "--workers", min=1, help="Worker processes for the runs (default: all cores; capped at the runs)."
    ),
    executor: ExecutorName = typer.Option(
        "local", "--executor", help="local: process pool; dask: Dask distributed; serial: this process."
    ),
    scheduler: str | None = typer.Option(
        None, "--scheduler", help="Address of a running Dask scheduler (--executor dask)."
    ),
    solver: str = solver_option(anytime_help()),
    time_limit: float | None = time_limit_option(
        None,
        f"Seconds per re-plan (default {REPLAN_TIME_S:g}; with an engine's --iterations a {SAFETY_CAP_S:g} s "
        "safety cap, so the iterations end each search and the shift does not depend on the machine's load).",
    ),
    params_file: Path | None = params_file_option(),
    shift: float | None = typer.Option(None, "--shift-s", min=1e-9, help="Shift length, s (default: depot window)."),
    rate: float = typer.Option(0.0, "--rate-per-h", min=0.0, help="Poisson task arrivals per hour."),
    arrivals: Path | None = typer.Option(
        None, "--arrivals", help="CSV of arrivals (at_s, x_m, y_m or vertex or at_node, …)."
    ),
    area: str = typer.Option("cells", "--arrival-area", help="cells or collision: where random tasks arrive."),
    service_s: float = service_option(5.0, "Service time of an arriving task, seconds."),
    task_window: float = typer.Option(1800.0, "--task-window-s", min=1e-9, help="Window length of an arrival, s."),
    travel_cv: float = typer.Option(0.1, "--travel-cv", min=0.0, help="Coefficient of variation of leg times."),
    service_cv: float = typer.Option(0.1, "--service-cv", min=0.0, help="Coefficient of variation of services."),
    failures: float = typer.Option(0.0, "--failures-per-h", min=0.0, help="Each robot's failures per hour."),
    repair: float = typer.Option(300.0, "--repair-s", min=1e-9, help="Mean repair time, s."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Gantt of the shift and rate over time."),
    objective: ObjectiveKind = objective_option(),
    weights: str = weights_option(),
    rate_weight: float | None = rate_weight_option(),
    late_weight: float = typer.Option(
        0.0, "--late-weight", min=0.0, help="Soft windows: cost per second late of every task (0: hard windows)."
    ),
    channel: str = typer.Option("paper", "--channel", metavar="NAME[:k=v,...]", help=CHANNEL_HELP),
    leg_energy: str = typer.Option(
        "driven",
        "--leg-energy",
        metavar="driven|planned",
        help="With batteries: a realised leg costs its seconds driven (a slow leg more) or its planned ones.",
    ),
    engine_flags: dict | None = None,
) -> None:
    """Simulate a shift: tasks arrive, times vary, robots fail; the planner re-plans on every event.

    Writes services_<scheme>.csv, timeline_<scheme>.csv, summary.csv / summary.md and, with
    --compare, the difference between the schemes on the same shift (common random numbers).
    The runs (seeds × schemes) go through the executors of `beamroute reproduce`; the results
    do not depend on --workers or --executor. Exit 1 if a run found no plan (after writing the
    others).
    """
    solver = resolve_anytime(solver)
    seeds = seeds if seeds is not None else COMPARE_SEEDS if compare else 1
    if seed + seeds - 1 > MAX_SEED:
        raise fail(f"--seeds: the last seed {seed + seeds - 1} is past {MAX_SEED}; lower --seed or --seeds")
    check_outputs([Output("--out", out, "folder")], inputs=[instance, arrivals, params_file])  # before any work
    schemes = [s.strip() for s in (compare or scheme).split(",") if s.strip()]
    if not schemes or any(s not in SCHEMES for s in schemes) or len(set(schemes)) < len(schemes):
        raise fail(
            f"--{'compare' if compare else 'scheme'}: use {', '.join(SCHEMES)} or {','.join(SCHEMES)}; got "
            f"{compare or scheme!r}"
        )
    if area not in ("cells", "collision"):
        raise fail(f"--arrival-area: use cells or collision, got {area!r}")
    if leg_energy not in LEG_ENERGY:
        raise fail(f"--leg-energy: use {' or '.join(LEG_ENERGY)}, got {leg_energy!r}")
    goal = objective_from_options(objective, weights, rate_weight)
    _check_late_weight(late_weight)
    parse_channel_option(channel)  # a bad spec: one line naming --channel
    flags = dict(engine_flags or {})
    if flags.get("--iterations") == 0:  # no iteration cap: only the time limit
        flags["--iterations"] = None
    try:
        solver, knobs = engine_knobs(solver, flags, params_file)
        options = SolveOptions(time_limit=time_limit, objective=goal)
        inst = load_instance_or_solution(instance)
    except ValueError as exc:
        raise fail(exc) from None
    given = read_arrivals(arrivals, service_s, inst) if arrivals is not None else None
    base = SimParams(
        shift_s=shift,
        arrival_rate_per_h=rate,
        arrivals=given,
        task_service_s=service_s,
        task_window_s=task_window,
        travel_cv=travel_cv,
        service_cv=service_cv,
        failures_per_h=failures,
        repair_s=repair,
        solver=solver,
        options=options,
        params=knobs,
        arrival_area=area,
        late_weight=late_weight,
        channel=channel,
        realisations=realisations,
        leg_energy=leg_energy,
    )
    _check_engine(soft_windows(inst, late_weight), solver, schemes, objective_of(base), late_weight > 0)
    jobs = [
        SimJob(inst, replace(base, scheme=sch), sd, keep=sd == seed)
        for sd in range(seed, seed + seeds)
        for sch in schemes
    ]
    results = _run(jobs, executor, workers, scheduler)
    rows, outcomes, lat, failed = _collect(jobs, results)
    if rows:
        _write(out, outcomes, rows, schemes, figures)
        _report(rows, schemes, lat)
    if failed:
        # bad input first (exit 2), else the first run that found no plan (exit 1)
        sd, sch, cause, bad = next((f for f in failed if f[3]), failed[0])
        more = len(failed) - 1
        also = "; ".join(
            ([f"{more} more run(s) failed"] if more else [])
            + ([f"the {len(rows)} finished run(s) are in {out}"] if rows else [])
        )
        also = f" ({also})" if also else ""
        raise fail(f"seed {sd} {sch.upper()}: {cause}{also}", EXIT_BAD_INPUT if bad else EXIT_NO_PLAN)


#: the command: the options above, the engines' knobs (``--iterations``: per re-plan, default
#: :data:`~beamroute.operations.simulate.REPLAN_ITERATIONS`) and the old --task-service-s
simulate_cmd = app.command("simulate")(
    add_aliases(
        add_engine_flags(
            _simulate_cmd,
            engine_flags(
                notes={
                    "--iterations": f"Here: per re-plan, default {REPLAN_ITERATIONS}; "
                    "0: only the time limit (not reproducible)."
                }
            ),
        ),
        SERVICE_ALIASES[1:],
    )
)


def _check_late_weight(late_weight: float) -> None:
    """``--late-weight``: a finite cost >= 0 per second late; one-line exit 2."""
    if not (math.isfinite(late_weight) and late_weight >= 0):
        raise fail(f"--late-weight: give a finite cost >= 0 per second late (0: hard windows), got {late_weight!r}")


def _check_engine(inst: Instance, solver: str, schemes: list[str], obj: Objective, soft: bool) -> None:
    """Refuse up front what the engine cannot do in this shift: the first plan's request
    (:func:`~beamroute.solvers.registry.check_request`), and on the mixed fleet of every re-plan
    (``docs/operations.md``) the objective (``Capabilities.fleet_objectives``) and soft windows
    (``soft``: asked for with ``--late-weight``, else the instance's own)."""
    try:
        name = registry.resolve_engine(solver)
        caps = registry.engine(name).capabilities
        kind = obj.kind
        who = repr(name) if name == solver else f"{solver!r} (re-plans with {name})"
        if not registry.on_a_fleet(kind)(caps):
            what = "on the mixed fleet of a re-plan" if kind in caps.objectives else "at all"
            raise fail(
                f"--objective {kind}: solver {who} does not optimise it {what}; "
                f"use {registry.engines_with(registry.on_a_fleet(kind))}"
            )
        if inst.late_weight is not None and not caps.soft_windows:
            where = "--late-weight" if soft else "the instance's nodes[].late_weight"
            raise fail(
                f"{where}: solver {who} does not optimise soft windows; "
                f"use {registry.engines_with(lambda c: c.soft_windows)}"
            )
        for sch in schemes:
            registry.check_request(name, inst, sch, SolveOptions(objective=obj))
    except SolveError as exc:
        raise fail(exc) from None


def _run(jobs: list[SimJob], executor: str, workers: int | None, scheduler: str | None) -> dict[int, Any]:
    """Every job through :func:`~beamroute.experiments.runner.make_executor` (``local``: at most
    one worker process per job; a single run stays in this process): index → :func:`run_job`'s
    record, or the exception the executor reported."""
    kind = "serial" if executor == "local" and len(jobs) == 1 else executor
    n = min(workers or os.cpu_count() or 1, len(jobs))
    if kind == "local" or (kind == "dask" and scheduler is None):
        check_memory(n * WORKER_BASE_BYTES, f"{n} worker process(es) for {len(jobs)} run(s)", "lower --workers")
    try:
        ex = make_executor(kind, n, scheduler)
    except (RuntimeError, ValueError, OSError) as exc:
        raise fail(f"--executor {executor}: {exc}") from None
    index = {id(j): i for i, j in enumerate(jobs)}
    results: dict[int, Any] = {}
    try:
        # the executors are typed for reproduce's tasks; any picklable job with a key() runs
        for job, res in ex.run(cast(Any, run_job), cast(Any, jobs)):
            results[index[id(job)]] = res
    finally:
        ex.close()
    return results


def _collect(
    jobs: list[SimJob], results: dict[int, Any]
) -> tuple[list[dict], dict[str, Outcome], list[float], list[tuple[int, str, str, bool]]]:
    """Summary rows by seed then scheme, the first seed's outcomes, every re-plan latency, and
    the failed runs ``(seed, scheme, cause, bad input)``."""
    rows: list[dict] = []
    outcomes: dict[str, Outcome] = {}
    lat: list[float] = []
    failed: list[tuple[int, str, str, bool]] = []
    for i, job in enumerate(jobs):
        sd, sch = job.seed, job.params.scheme
        res = results.get(i)
        if not isinstance(res, dict):
            failed.append((sd, sch, "not run" if res is None else f"{type(res).__name__}: {res}", False))
        elif "error" in res:
            failed.append((sd, sch, res["error"], bool(res["bad_input"])))
        else:
            rows.append({**res["summary"], "seed": sd})
            lat += res["latency_s"]
            if res["outcome"] is not None:
                outcomes[sch] = res["outcome"]
    return rows, outcomes, lat, failed


def _write(out: Path, outcomes: dict[str, Outcome], rows: list[dict], schemes: list[str], figures: bool) -> None:
    """The CSVs of the first seed, the summary of every run; figures."""
    for sch, o in outcomes.items():
        atomic_write_text(
            out / f"services_{sch}.csv",
            _csv(
                o.services, ["robot", "node", "arrive_s", "start_s", "end_s", "window_close_s", "late_s", "rate_mbps"]
            ),
        )
        stops = [
            {
                "robot": tr.robot + 1,
                "kind": s.kind,
                "node": s.node or "",
                "x_m": s.xy[0],
                "y_m": s.xy[1],
                "at_node": "" if s.place is None else s.place,
                "arrive_s": s.arrive,
                "start_s": s.begin,
                "leave_s": s.leave if math.isfinite(s.leave) else "",
                "charger": "" if s.charger is None else o.instance.chargers[s.charger].name,
                "wh": s.wh if s.kind == "charge" else "",
            }
            for tr in o.tracks
            for s in tr.stops
        ]
        where = ["at_node"] if o.instance.travel_kind == "matrix" else []  # the matrix node of every stop
        energy = ["charger", "wh"] if o.instance.batteries is not None else []  # a charge stop's charger, Wh gained
        atomic_write_text(
            out / f"timeline_{sch}.csv",
            _csv(stops, ["robot", "kind", "node", "x_m", "y_m", *where, "arrive_s", "start_s", "leave_s", *energy]),
        )
        atomic_write_text(out / f"collisions_{sch}.json", json.dumps(o.collisions, indent=1) + "\n")
        if o.instance.resources:  # services that began while their resource was full
            atomic_write_text(out / f"overruns_{sch}.json", json.dumps(o.overruns, indent=1) + "\n")
        if o.instance.batteries is not None:  # energy below the reserve, chargers over capacity, charge collisions
            charging = {
                "shortfalls": o.shortfalls,
                "charger_overruns": o.charger_overruns,
                "collisions": o.charge_collisions,
                "stranded": o.stranded,
            }
            atomic_write_text(out / f"charging_{sch}.json", json.dumps(charging, indent=1) + "\n")
        if figures:
            _figures(out, sch, o)
    cols = ["seed", *_COLUMNS, "tasks", "replans", "failed_replans"]
    counts = ("charges", "energy_shortfalls", "charger_overruns", "charge_collisions", "stranded")
    cols += [c for c in counts if any(c in r for r in rows)]  # batteries
    atomic_write_text(out / "summary.csv", _csv(rows, cols))
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r.get(c)) for c in cols) + " |")
    atomic_write_text(out / "summary.md", "\n".join(lines) + "\n")


def _cell(v: object) -> str:
    if v is None:
        return "–"
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def _figures(out: Path, sch: str, o: Outcome) -> None:
    """Gantt of the realised shift (plotting.timeline) and the rate of each service over time."""
    inst = o.instance
    dur = np.array(inst.service, dtype=float)
    for r in o.services:
        dur[r["node"] - 1] = r["end_s"] - r["start_s"]
    real = inst.replace(service=dur, late_weight=None)
    routes = tuple(tuple(s.node for s in tr.tasks if s.node is not None) for tr in o.tracks)
    plan = Plan(
        routes,
        tuple(tuple(s.begin for s in tr.tasks) for tr in o.tracks),
        tuple(tr.stops[-1].arrive if math.isfinite(tr.stops[-1].arrive) else 0.0 for tr in o.tracks),
    )
    ax = plot_timeline(real, plan, title=f"realised shift ({sch.upper()})", labels=False)
    fig0 = ax.get_figure()
    assert fig0 is not None
    save_figure(fig0, out / f"gantt_{sch}.png")  # type: ignore[arg-type]
    rated = [r for r in o.services if "rate_mbps" in r]
    if rated:
        import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

        fig, ax2 = plt.subplots(figsize=(8, 3))
        ax2.plot([r["start_s"] for r in rated], [r["rate_mbps"] for r in rated], ".", ms=4)
        ax2.set_xlabel("start of service, s")
        ax2.set_ylabel("rate, Mbps")
        ax2.set_title(f"rate of each service ({sch.upper()})")
        save_figure(fig, out / f"rate_{sch}.png")
        plt.close(fig)


def _report(rows: list[dict], schemes: list[str], lat: list[float]) -> None:
    for r in rows:
        rate = "–" if r["mean_rate_mbps"] is None else f"{r['mean_rate_mbps']:.1f} Mbps"
        console.print(
            f"seed {r['seed']} {r['scheme'].upper()}: served {r['served']}/{r['tasks']} "
            f"({r['rejected']} rejected), on time {r['on_time_pct']:.1f} %, lateness mean "
            f"{r['mean_late_s']:.2f} s max {r['max_late_s']:.2f} s, "
            f"utilisation {r['utilisation_pct']:.1f} %, "
            f"realised collisions {r['collisions']}, "
            + (f"resource overruns {r['resource_overruns']}, " if r.get("resource_overruns") else "")
            + (f"{r['dropped']} optional dropped, " if r.get("dropped") else "")
            + (f"{r['charges']} charges, " if "charges" in r else "")
            + (f"{r['energy_shortfalls']} robot(s) below their reserve, " if r.get("energy_shortfalls") else "")
            + (f"charger overruns {r['charger_overruns']}, " if r.get("charger_overruns") else "")
            + (f"charge collisions {r['charge_collisions']}, " if r.get("charge_collisions") else "")
            + (f"{r['stranded']} robot(s) stranded (empty battery), " if r.get("stranded") else "")
            + f"mean rate {rate}"
        )
    if lat:
        p50, p95 = np.percentile(lat, [50, 95])
        console.print(f"re-plan latency p50 {p50:.3f} s, p95 {p95:.3f} s over {len(lat)} re-plans")
    if len(schemes) == 2:
        a, b = schemes
        by = {(r["seed"], r["scheme"]): r for r in rows}
        keys = sorted(s for s in {r["seed"] for r in rows} if (s, a) in by and (s, b) in by)  # both finished
        seeds = len(keys)
        if not seeds:
            return
        for what, unit in (("mean_rate_mbps", "Mbps"), ("on_time_pct", "points"), ("collisions", "")):
            d = np.array([(by[(s, a)][what] or 0.0) - (by[(s, b)][what] or 0.0) for s in keys], dtype=float)
            m, h, pv = paired_test(d)
            test = (
                (
                    f" ± {h:.2f} (95 % CI, paired t-test over {seeds} seeds: "
                    + ("no spread)" if pv is None else f"p = {pv:.3g})")
                )
                if seeds > 1
                else " (one seed; --seeds N for a paired test)"
            )
            note = (
                " (MP-CA plans none, so a difference here is by construction, not a finding)"
                if what == "collisions" and "ca" in schemes
                else ""
            )
            console.print(f"{a.upper()} − {b.upper()} {what}: {m:+.2f}{' ' + unit if unit else ''}{test}{note}")
