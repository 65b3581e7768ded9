"""``beamroute report``: an interactive HTML page of a solution file (or two side by side)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from ..channel import ChannelParams
from ..evaluate import evaluate
from ..formats import instance_to_dict, read_solution
from ..formats.solution_json import Solution
from ..instance import Instance
from ..operations.served import evaluate_served, expected_served
from ..plan import Plan, collisions
from ..plotting.page import DEFAULT_FRAMES
from ..plotting.page_data import PlanView
from ..plotting.page_html import plan_page
from ..solvers.load import engines_named, fallbacks
from .app import app, fail
from .common import Interference, Output, check_outputs, emit_text, is_stdout
from .solve_options import interference_option
from .verify import refuse_invalid

__all__ = ["report_cmd"]

_SCHEME_LABEL = {"ca": "MP-CA", "cua": "MP-CUA"}


def _details(sol: Solution) -> dict[str, str]:
    """The solve's own numbers, as the solution file records them."""
    out = {"status": sol.status.value, "engine": sol.solver or "—"}
    if sol.objective is not None:
        out["objective"] = f"{sol.objective:.4f} s"
    if sol.bound is not None:
        out["bound"] = f"{sol.bound:.4f} s"
    if sol.gap is not None:
        out["gap"] = f"{100 * sol.gap:.3f} %"
    out["runtime"] = f"{sol.runtime:.2f} s"
    return out


def _rates(
    inst: Instance, plan: Plan, seed: int, interference: str, realisations: int
) -> tuple[np.ndarray | None, int, str | None]:
    """Each node's rate (bit/s; NaN for a node the plan does not serve: a re-plan's cancelled
    task), the number of collisions and, over ``realisations`` > 0, the expected overall rate
    with its 95 % interval in words (the rates are then the expected ones)."""
    if realisations and inst.network is not None and any(plan.routes):
        iv = expected_served(inst, plan, ChannelParams(interference=interference), seed, realisations)
        assert iv is not None
        lo, hi = iv.ci95_mbps
        return (
            iv.per_node_mbps * 1e6,
            len(collisions(inst, plan)),
            f"{iv.expected_mbps:.1f} Mbit/s, 95 % interval [{lo:.1f}, {hi:.1f}] over {realisations} realisations",
        )
    if sorted(v for r in plan.routes for v in r) == list(range(1, inst.n + 1)):
        ev = evaluate(inst, plan, seed=seed, interference=interference)
        return ev.rate_bps, len(ev.collisions), None
    served = evaluate_served(inst, plan, ChannelParams(interference=interference), seed)  # a re-plan
    return served.rate_bps, len(served.collisions), None


def _read(path: Path) -> Solution:
    sol = read_solution(path)
    if sol.plan is None:
        others = "".join(f" or --solver {name}" for name in fallbacks(engines_named(sol.solver), sol.instance.n))
        raise fail(
            f"{path} has no routes to show (status {sol.status.value}); solve it again with a longer "
            f"--time-limit{others}"
        )
    refuse_invalid(sol, path, "show")  # the one validator: a re-planned file is judged as a re-plan
    return sol


@app.command("report")
def report_cmd(
    solution: Path = typer.Argument(..., help="Solution file (beamroute solve --json) with its instance."),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Page to write (.html; - for standard output). Default: SOLUTION with .html."
    ),
    compare: Path | None = typer.Option(
        None, "--compare", help="A second solution file of the same instance, side by side."
    ),
    frames: int = typer.Option(DEFAULT_FRAMES, "--frames", min=2, max=2000, help="Frames of the time slider."),
    interference: Interference = interference_option("Interference model of the rates in the task table."),
    channel_seed: int = typer.Option(0, "--channel-seed", min=0, help="Seed of the fading draws of the rates."),
    realisations: int = typer.Option(
        30,
        "--realisations",
        min=0,
        max=10_000,
        help="Rates expected over R independent channel realisations, with a 95 % "
        "interval (0: one draw of --channel-seed).",
    ),
) -> None:
    """Write one self-contained interactive page (plotly, opens offline): the floor, routes, a
    time slider that moves the robots and lights the beams in service (collisions red), a Gantt
    chart per robot and the task table."""
    target = out if out is not None else solution.with_suffix(".html")
    # before reading or drawing anything
    check_outputs([Output("--out", target, "text", (".html", ".htm"))], inputs=[solution, compare])
    try:
        sols = [_read(solution)] + ([_read(compare)] if compare is not None else [])
        if len(sols) == 2 and instance_to_dict(sols[1].instance) != instance_to_dict(sols[0].instance):
            raise fail(f"{solution} and {compare} hold different instances; --compare needs the same one")
        labels = [_SCHEME_LABEL.get(s.scheme, s.scheme) for s in sols]
        if len(labels) == 2 and labels[0] == labels[1] and compare is not None:
            labels = [f"{labels[0]} ({solution.name})", f"{labels[1]} ({compare.name})"]
        inst = sols[0].instance
        views, details = [], []
        for sol, label in zip(sols, labels):
            assert sol.plan is not None  # _read refuses a file without routes
            rate_bps, n_collisions, expected = _rates(inst, sol.plan, channel_seed, interference.value, realisations)
            rate = None if rate_bps is None else rate_bps / 1e6
            views.append(
                PlanView(
                    label,
                    sol.plan,
                    f"{label}: {sol.plan.travel_time(inst):.2f} s travel, {n_collisions} collision(s)",
                    rate,
                )
            )
            details.append(_details(sol) | ({} if expected is None else {"expected rate": expected}))
        emit_text(target, plan_page(inst, views, details=details, frames=frames))
    except ValueError as exc:
        raise fail(exc) from None
    except OSError as exc:
        raise fail(f"cannot write {target}: {exc.strerror or exc}") from None
    typer.echo(
        f"wrote {'standard output' if is_stdout(target) else target}: {' vs '.join(labels)}, {frames} frames; "
        "open it in a browser (works offline)",
        err=is_stdout(target),
    )
