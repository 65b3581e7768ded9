"""``beamroute validate``, ``evaluate`` and ``explain``: looking at a plan, or at why there is none."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import typer
from rich.console import Console

from ..channel import ChannelParams
from ..evaluate import Evaluation, RateInterval, evaluate, expected_rate
from ..explain import explain
from ..formats import read_radio_map, read_solution
from ..formats.history import is_replanned
from ..formats.solution_json import Solution, collision_to_dict, evaluation_to_dict
from ..instance import Instance
from ..objective import interference_cost, lateness
from ..operations.served import ServedEvaluation, evaluate_served, served_subproblem
from ..plan import Plan
from ..radio_maps import RadioMap
from ..solvers import with_max_route_duration
from ..verify.files import file_violations
from .app import EXIT_NO_PLAN, EXIT_OK, app, fail
from .common import (
    CHANNEL_HELP,
    MAX_NF_DB,
    FileFormat,
    Interference,
    Scheme,
    check_draws_memory,
    check_solver,
    load_instance_or_solution,
    parse_channel_option,
)
from .options import aliased, time_limit_option
from .solve_options import FORMAT_ALIASES, input_format_option, interference_option, solver_option

#: ``evaluate --realisations``: the default number of independent channel realisations, and the most.
REALISATIONS_DEFAULT = 30
REALISATIONS_MAX = 100_000

__all__ = ["validate_cmd", "evaluate_cmd", "explain_cmd", "refuse_invalid"]

console = Console(highlight=False, soft_wrap=True, markup=False)  # paths and names are text, never markup


@app.command("validate")
def validate_cmd(
    solution: Path = typer.Argument(..., help="Solution file (SPEC §8) with its embedded instance."),
    scheme: Scheme | None = typer.Option(None, "--scheme", help="Check as this scheme (default: the file's)."),
) -> None:
    """Check a solution file with the independent validator; exit 1 if it has violations.

    The times are recomputed from the routes, and every stated claim (objective, bound, gap,
    status, travel time, makespan, collisions) is checked against the plan; every violation is
    listed.
    """
    try:
        sol = read_solution(solution)
    except ValueError as exc:
        raise fail(exc) from None
    as_scheme = scheme.value if scheme else sol.scheme
    try:
        problems = file_violations(sol, as_scheme)
    except ValueError as exc:
        raise fail(exc) from None
    if sol.plan is None and not problems:
        raise fail("the solution file has no routes to validate", EXIT_NO_PLAN)
    if problems:
        for p in problems:
            console.print(str(p))
        console.print(f"{len(problems)} violation(s)")
        raise typer.Exit(EXIT_NO_PLAN)
    assert sol.plan is not None
    if is_replanned(sol.data):
        console.print(
            "valid re-plan: frozen prefixes kept, every live task once, times consistent from each "
            "robot's resume point"
            + (", no collisions" if as_scheme == "ca" else "")
            + ", stated numbers match the shift"
        )
    else:
        idle = sum(not r for r in sol.plan.routes)
        robots = f"{idle} robot(s) idle (robots may idle)" if sol.instance.robots_may_idle else "every robot used"
        inst = sol.instance
        dropped = sol.plan.dropped(inst)
        nodes = "every node once"
        if inst.penalty is not None:
            nodes = f"every mandatory node once, {len(dropped)} optional dropped"
        rules = ", resources within capacity" if inst.resources else ""
        rules += ", pairs on one robot in order" if inst.pickup_delivery else ""
        if inst.has_batteries or sol.plan.charges:
            stops = sum(map(len, sol.plan.charges)) if sol.plan.charges else 0
            rules += f", batteries above their reserve ({stops} charging stop{'' if stops == 1 else 's'})"
        console.print(
            f"valid: {nodes}, {robots}, times consistent"
            + (", no collisions" if as_scheme == "ca" else "")
            + rules
            + ", stated numbers match the plan"
        )
        if sol.objective_spec.kind == "rate_aware":
            _print_parts(sol.objective_spec.parts(sol.instance, sol.plan))
    _print_lateness(sol.instance, sol.plan)


def _print_lateness(instance: Instance, plan: Plan) -> None:
    """Soft windows: each late task and how late, seconds."""
    if instance.late_weight is None:
        return
    late = lateness(instance, plan)
    hit = np.flatnonzero(late > 1e-9)
    console.print(
        f"lateness {float(late.sum()):.3f} s over {len(hit)} task(s)"
        + "".join(f"; node {v + 1} {late[v]:.3f} s late" for v in hit)
    )


def _print_parts(parts: dict[str, float]) -> None:
    """The parts of a ``rate_aware`` objective (travel, interference, soft windows' lateness), one line."""
    late = parts.get("lateness_cost_s")
    total = parts["travel_time_s"] + parts["interference_cost_s"] + (late or 0.0)
    console.print(
        f"objective  {total:.4f} s = "
        f"{parts['travel_time_s']:.4f} s travel + {parts['interference_cost_s']:.4f} s for "
        f"{parts['interference_mbit']:.1f} Mbit lost to interference"
        + ("" if late is None else f" + {late:.4f} s lateness cost")
    )


def refuse_invalid(sol: Solution, path: Path, action: str) -> None:
    """Exit 1 with the validator's words (one line) if the solution file at ``path`` has a
    violation (:func:`~beamroute.verify.files.file_violations`: a re-planned file checked
    as a re-plan): ``evaluate``, ``animate``, ``export`` and ``report`` do not work on a plan the validator rejects."""
    try:
        problems = file_violations(sol)
    except ValueError as exc:
        raise fail(exc) from None
    if problems:
        shown = "; ".join(map(str, problems[:3])) + (f"; … {len(problems) - 3} more" if len(problems) > 3 else "")
        raise fail(
            f"{path}: cannot {action} an invalid plan ({len(problems)} violation(s)): {shown} "
            f"(see beamroute validate {path})",
            EXIT_NO_PLAN,
        )


@app.command("evaluate")
def evaluate_cmd(
    solution: Path = typer.Argument(..., help="Solution file (SPEC §8)."),
    channel_seed: int = typer.Option(0, "--channel-seed", min=0, help="Seed of the fading draws."),
    draws: int = typer.Option(64, "--draws", min=1, help="Fading draws per link."),
    noise_figure_db: float = typer.Option(
        0.0, "--noise-figure-db", min=-MAX_NF_DB, max=MAX_NF_DB, help="Receiver noise figure, dB."
    ),
    interference: Interference = interference_option(),
    as_json: bool = typer.Option(False, "--json", help="Print the evaluation as JSON."),
    radio_map: Path | None = typer.Option(
        None, "--radio-map", metavar="MAP.npz", help="Per-BS path-gain grid replacing the analytic path loss."
    ),
    channel: str | None = typer.Option(None, "--channel", metavar="NAME[:k=v,...]", help=CHANNEL_HELP),
    realisations: int = typer.Option(
        REALISATIONS_DEFAULT,
        "--realisations",
        help="Independent LoS + fading realisations for the expected rate and its "
        "95 % interval (0: the single draw only).",
    ),
    bs_coordination: bool = typer.Option(
        False,
        "--bs-coordination",
        help="Also evaluate with the base stations scheduling their own beams "
        "(time-sharing conflict pairs; docs/channels.md).",
    ),
) -> None:
    """Re-evaluate the collisions and rates of a solution file under the channel model.

    The single draw of --channel-seed gives rate.overall_mbps as before; --realisations R adds the
    expected rate over R independent channel realisations with its 95 % confidence interval.
    """
    if not 0 <= realisations <= REALISATIONS_MAX:
        raise fail(
            f"--realisations {realisations}: must be a whole number from 0 to {REALISATIONS_MAX} "
            f"(default {REALISATIONS_DEFAULT}; 0 for the single draw only)"
        )
    model = parse_channel_option(channel)
    if model is not None and radio_map is not None:
        raise fail(
            f"--channel {channel!r} and --radio-map: a radio map replaces the channel model's path loss; "
            "give one of them"
        )
    try:
        sol = read_solution(solution)
        if sol.plan is None:
            raise fail("the solution file has no routes to evaluate", EXIT_NO_PLAN)
        refuse_invalid(sol, solution, "evaluate")
        check_draws_memory(sol.instance, draws)  # before the draw is allocated
        params = ChannelParams(
            draws=draws, noise_figure_db=noise_figure_db, interference=interference.value, model=model
        )
        rmap = None if radio_map is None else read_radio_map(radio_map)
        runs = _RateRuns.of(sol, params, channel_seed, rmap, realisations, bs_coordination)
    except ValueError as exc:
        raise fail(exc) from None
    assert sol.plan is not None
    ev = runs.single
    if as_json:
        typer.echo(json.dumps(runs.to_dict(sol, params), indent=1))
        return
    console.print(f"collisions {len(ev.collisions)}")
    _print_lateness(sol.instance, sol.plan)
    if ev.overall_mbps is not None:
        shown = "" if params.model is None else f", channel {params.model_name}"
        console.print(f"rate       {ev.overall_mbps:.1f} Mbps overall ({ev.interference} interference{shown})")
        if runs.interval is not None:
            console.print(_interval_line("expected", runs.interval))
        if runs.coord is not None and runs.coord.overall_mbps is not None:
            console.print(
                f"coordinated {runs.coord.overall_mbps:.1f} Mbps overall with the BSs scheduling their "
                f"beams ({runs.coord.overall_mbps - ev.overall_mbps:+.1f} Mbps)"
            )
            if runs.coord_interval is not None:
                console.print(_interval_line("coord. exp.", runs.coord_interval))
    if isinstance(ev, Evaluation) and "interference_mbit" in ev.objective_parts:
        _print_parts(ev.objective_parts)


@dataclass(frozen=True)
class _RateRuns:
    """What ``evaluate`` computes: the single draw (as before), with ``--bs-coordination`` the same
    draw with the BSs scheduling their beams, and with ``--realisations`` the expected rates."""

    single: Evaluation | ServedEvaluation
    coord: Evaluation | ServedEvaluation | None
    interval: RateInterval | None
    coord_interval: RateInterval | None

    @staticmethod
    def of(
        sol: Solution, params: ChannelParams, seed: int, rmap: RadioMap | None, realisations: int, coordination: bool
    ) -> _RateRuns:
        assert sol.plan is not None
        the_plan = sol.plan
        full = sorted(v for r in the_plan.routes for v in r) == list(range(1, sol.instance.n + 1))

        def one(coordinated: bool) -> Evaluation | ServedEvaluation:
            if full:
                return evaluate(
                    sol.instance,
                    the_plan,
                    channel=params,
                    seed=seed,
                    radio_map=rmap,
                    objective=None if coordinated else sol.objective_spec,
                    coordination=coordinated,
                )
            return evaluate_served(sol.instance, the_plan, params, seed, coordination=coordinated)  # a re-plan

        single = one(False)
        coord = one(True) if coordination else None
        interval = coord_interval = None
        if realisations and sol.instance.network is not None and sol.plan.routes:
            inst, plan = (sol.instance, sol.plan) if full else served_subproblem(sol.instance, sol.plan)[:2]
            interval = expected_rate(inst, plan, realisations=realisations, channel=params, seed=seed, radio_map=rmap)
            if coordination:
                coord_interval = expected_rate(
                    inst, plan, realisations=realisations, channel=params, seed=seed, radio_map=rmap, coordination=True
                )
        return _RateRuns(single, coord, interval, coord_interval)

    def to_dict(self, sol: Solution, params: ChannelParams) -> dict:
        """The JSON of ``evaluate --json``: the single draw's keys where they were, and beside them in
        ``rate`` the channel (when not the paper's), the interval and ``bs_coordination``."""
        assert sol.plan is not None
        ev = self.single
        doc = evaluation_to_dict(ev) if isinstance(ev, Evaluation) else _served_to_dict(ev)
        if sol.instance.late_weight is not None:  # soft windows: seconds late per visit node
            doc["late_s"] = [round(float(x), 9) for x in lateness(sol.instance, sol.plan)]
        if "interference_mbit" in doc.get("objective_parts", {}):  # rate_aware: multi-way overlaps charged once
            doc["objective_parts"]["interference_mbit_once"] = round(
                interference_cost(sol.instance, sol.plan, sol.objective_spec, overlaps="once"), 9
            )
        if "rate" not in doc:
            return doc
        if params.model is not None:
            doc["rate"]["channel"] = params.model_name
        if self.interval is not None:
            doc["rate"].update(_interval_to_dict(self.interval))
        if self.coord is not None:
            c = self.coord
            cdoc = (evaluation_to_dict(c) if isinstance(c, Evaluation) else _served_to_dict(c))["rate"]
            cdoc.pop("interference", None)
            if self.coord_interval is not None:
                cdoc.update(_interval_to_dict(self.coord_interval))
            doc["rate"]["bs_coordination"] = cdoc
        return doc


def _interval_to_dict(iv: RateInterval) -> dict:
    """``expected_mbps``, ``ci95_mbps`` ([low, high]) and ``realisations`` of the JSON's rate."""
    return {
        "expected_mbps": round(iv.expected_mbps, 6),
        "ci95_mbps": [round(x, 6) for x in iv.ci95_mbps],
        "realisations": len(iv.realisations_mbps),
    }


def _interval_line(label: str, iv: RateInterval) -> str:
    lo, hi = iv.ci95_mbps
    return (
        f"{label:<10} {iv.expected_mbps:.1f} Mbps overall, 95 % CI [{lo:.1f}, {hi:.1f}] over "
        f"{len(iv.realisations_mbps)} channel realisations"
    )


def _served_to_dict(ev: ServedEvaluation) -> dict:
    """The evaluation of a plan that serves some nodes only (``null`` rate where not served)."""
    out: dict = {"collisions": [collision_to_dict(c) for c in ev.collisions]}
    if ev.rate_bps is not None and ev.overall_mbps is not None:
        out["rate"] = {
            "overall_mbps": round(ev.overall_mbps, 6),
            "per_node_mbps": [None if np.isnan(r) else round(float(r) / 1e6, 6) for r in ev.rate_bps],
            "interference": ev.interference,
        }
    return out


@app.command("explain")
@aliased(FORMAT_ALIASES)
def explain_cmd(
    file: Path = typer.Argument(..., help="Instance file (or a solution file: its embedded instance)."),
    scheme: Scheme = typer.Option(Scheme("ca"), "--scheme", help="The problem that has no plan."),
    solver: str = solver_option("the fastest exact engine, for the sub-solves"),
    time_limit: float = time_limit_option(10.0, "Limit per sub-solve, seconds."),
    fmt: FileFormat = input_format_option(),
    robots: int | None = typer.Option(None, "--robots", "-k", min=1, help="Number of robots (Solomon files)."),
    max_route_duration: float | None = typer.Option(
        None, "--max-route-duration", min=1e-9, help="Cap on each robot's time away, seconds (as in solve)."
    ),
) -> None:
    """Say why an instance has no plan: precheck causes, or a small infeasible set of nodes and pairs.

    Exit 0 if the instance turns out feasible, 1 when an explanation of its infeasibility is printed
    or the solve hit --time-limit undecided.
    """
    try:
        check_solver(solver)
        inst = load_instance_or_solution(file, fmt, robots)
        if max_route_duration is not None:
            inst = with_max_route_duration(inst, max_route_duration)
        ex = explain(inst, scheme.value, solver, time_limit)
    except ValueError as exc:
        raise fail(exc) from None
    for line in ex.lines():
        console.print(line)
    console.print(f"({ex.solves} solves)")
    raise typer.Exit(EXIT_OK if ex.feasible and not ex.undecided else EXIT_NO_PLAN)
