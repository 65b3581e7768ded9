"""``beamroute pareto``: the travel–throughput front of one instance."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.console import Console

from ..conflicts import CONFLICT_MODELS
from ..experiments.pareto import REL_LAMBDAS, NoFrontError, ParetoSettings, pareto, write_front
from ..formats import read_radio_map
from ..objective import RATE_WEIGHT_MAX
from .app import EXIT_OK, app, fail
from .common import (
    CHANNEL_HELP,
    FileFormat,
    Output,
    check_draws_memory,
    check_outputs,
    load_instance_or_solution,
    parse_channel_option,
)
from .engine_flags import add_engine_flags, engine_flags, engine_knobs
from .options import add_aliases, out_option, time_limit_option
from .solve_options import (
    FORMAT_ALIASES,
    anytime_help,
    input_format_option,
    params_file_option,
    resolve_anytime,
    seed_option,
    solver_option,
)

__all__ = ["pareto_cmd"]

console = Console(highlight=False, soft_wrap=True, markup=False)  # paths and names are text, never markup


#: the default λ grid relative to λ0, for the help
_REL_LAMBDAS = ", ".join(f"{v:g}" for v in REL_LAMBDAS)


def _numbers(text: str | None, option: str) -> tuple[float, ...] | None:
    """``"a,b,c"`` → finite numbers ≥ 0, or a one-line error naming ``option``."""
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise fail(f"{option}: expected numbers separated by commas (e.g. 0.001,0.01), got {text!r}") from None
    if not vals or any(not (math.isfinite(v) and 0 <= v <= RATE_WEIGHT_MAX) for v in vals):
        raise fail(f"{option}: expected numbers in [0, {RATE_WEIGHT_MAX:g}] separated by commas, got {text!r}")
    return vals


def _conflict_sweep(text: str) -> tuple[tuple[str, float | None], ...]:
    """``"main_lobe,sinr:10"`` → ``(("main_lobe", None), ("sinr", 10.0))``; ``""``/``none``: none."""
    out: list[tuple[str, float | None]] = []
    for part in (p.strip() for p in text.split(",")):
        if not part or part == "none":
            continue
        model, _, thr = part.partition(":")
        if model not in (*CONFLICT_MODELS, CROSS_CELL) or (thr and model != "sinr"):
            raise fail(
                f"--conflict-sweep: {part!r} is not a conflict graph; use "
                f"{', '.join(m for m in CONFLICT_MODELS if m != 'sinr')}, {CROSS_CELL} or sinr:THRESHOLD_DB, "
                "separated by commas (or none)"
            )
        try:
            value = float(thr) if thr else None
        except ValueError:
            raise fail(f"--conflict-sweep: threshold of {part!r} must be a number of dB") from None
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise fail(f"--conflict-sweep: threshold of {part!r} must be a number of dB >= 0")
        out.append((model, 3.0 if model == "sinr" and value is None else value))
    return tuple(out)


def _pareto_cmd(
    file: Path = typer.Argument(..., help="Instance file (or a solution file: its embedded instance)."),
    out: Path = out_option("Folder for front.csv, points.csv, plans/, front.png."),
    lambdas: str | None = typer.Option(
        None,
        "--lambdas",
        metavar="λ,λ,…",
        help="λ values of the rate_aware plans, seconds of travel per Mbit lost (default: "
        f"{_REL_LAMBDAS} × λ0, λ0 = travel / Mbit lost of the MP-CUA plan).",
    ),
    conflict_sweep: str = typer.Option(
        "main_lobe,sinr:20,sinr:10",
        "--conflict-sweep",
        help="Wider conflict graphs for MP-CA points: main_lobe, beam_pairs, sinr:THRESHOLD_DB, cross_cell "
        "(every pair of different cells), or none.",
    ),
    solver: str = solver_option(anytime_help()),
    time_limit: float | None = time_limit_option(
        None,
        "Seconds per plan for engines with a time limit (default: "
        "none; an iteration-capped engine runs its iterations).",
    ),
    seed: int = seed_option(0, "Solver seed."),
    params_file: Path | None = params_file_option(),
    channel_seed: int = typer.Option(
        0,
        "--channel-seed",
        min=0,
        help="Seed of the channel draw every plan meets (the reversals are picked on it); the "
        "realisations the points are scored on come from a stream derived from it.",
    ),
    draws: int = typer.Option(64, "--draws", min=1, help="Fading draws per link of the evaluation."),
    realisations: int = typer.Option(
        30,
        "--realisations",
        min=0,
        max=10_000,
        help="Score every point on R independent channel realisations (expected rate, "
        "95 % interval; the front is judged on them); 0: the one draw only.",
    ),
    fmt: FileFormat = input_format_option(),
    robots: int | None = typer.Option(None, "--robots", "-k", min=1, help="Number of robots (Solomon files)."),
    radio_map: Path | None = typer.Option(
        None,
        "--radio-map",
        metavar="MAP.npz",
        help="Per-BS path-gain grid (cell_centers [ny,nx,2] m, path_gain "
        "[num_bs,ny,nx]) for the rates and the rate_aware weights.",
    ),
    channel: str | None = typer.Option(None, "--channel", metavar="NAME[:k=v,...]", help=CHANNEL_HELP),
    engine_flags: dict | None = None,
) -> None:
    """The travel vs throughput front: MP-CUA, MP-CA, rate_aware plans for a sweep of λ and MP-CA on
    wider conflict graphs, each validated and evaluated under `all` interference with one channel
    draw (reversals are picked on it), then scored on --realisations independent realisations;
    writes the non-dominated points to OUT/front.csv and the figure OUT/front.png."""
    check_outputs([Output("--out", out, "folder")], inputs=[file, radio_map, params_file])  # before the sweep
    model = parse_channel_option(channel)
    if model is not None and radio_map is not None:
        raise fail(
            f"--channel {channel!r} and --radio-map: a radio map replaces the channel model's path loss; "
            "give one of them"
        )
    try:
        solver, knobs = engine_knobs(
            resolve_anytime(solver), engine_flags or {}, params_file, defaults={"--iterations": ITERATIONS}
        )
        iterations = getattr(knobs, "iterations", None)
        settings = ParetoSettings(
            lambdas=_numbers(lambdas, "--lambdas"),
            conflict_sweep=_conflict_sweep(conflict_sweep),
            solver=solver,
            iterations=ITERATIONS if iterations is None else iterations,
            params=knobs,
            time_limit=time_limit,
            seed=seed,
            channel_seed=channel_seed,
            draws=draws,
            radio_map=None if radio_map is None else read_radio_map(radio_map),
            channel_model=model,
            realisations=realisations,
        )
        inst = load_instance_or_solution(file, fmt, robots)
        check_draws_memory(inst, draws)  # before any plan is solved, as evaluate does
        front = pareto(inst, settings)
    except NoFrontError as exc:
        raise fail(exc) from None
    except ValueError as exc:
        raise fail(exc) from None
    written = write_front(front, out)
    cua = front.cua
    console.print(
        f"{len(front.points)} plans in {front.seconds:.1f} s (λ0 = {front.lambda0:.3g} s/Mbit); "
        f"front of {int(front.front.sum())}:"
    )
    how = (
        f"expected over {front.realisations} realisations, 95 % interval"
        if front.expected is not None
        else "one channel draw"
    )
    console.print(f"  rates: {how}")
    for p in front.on_front():
        extra = 100 * (p.travel_time_s / cua.travel_time_s - 1)
        gain = 100 * (front.rate(p) / front.rate(cua) - 1)
        e = front.interval(p)
        ci = "" if e is None else f" [{e[1]:.2f}, {e[2]:.2f}]"
        console.print(
            f"  {p.label:26s} travel {p.travel_time_s:9.3f} s ({extra:+6.2f} %)   "
            f"rate {front.rate(p):8.2f} Mbit/s{ci} ({gain:+6.2f} %)"
        )
    console.print(f"wrote {out / 'front.csv'}, {out / 'front.png'} and {len(written) - 3} plan files")
    raise typer.Exit(EXIT_OK)


#: the heuristic's iterations per plan unless --iterations says otherwise
ITERATIONS = ParetoSettings().iterations
#: the conflict graph of every pair of nodes of different cells (beyond the library's models)
CROSS_CELL = "cross_cell"

#: the command: the options above, the engines' knobs and the old --format
pareto_cmd = app.command("pareto")(
    add_aliases(
        add_engine_flags(_pareto_cmd, engine_flags(notes={"--iterations": f"Here: per plan, default {ITERATIONS}."})),
        FORMAT_ALIASES,
    )
)
