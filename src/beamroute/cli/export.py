"""``beamroute export``: a solution file as robot orders (VDA 5050) or a VRPLIB ``.sol``."""

from __future__ import annotations

import os
from enum import Enum
from pathlib import Path

import typer
from rich.console import Console

from ..formats import read_solution
from ..formats.export import write_vda5050
from ..formats.export.vda5050 import MAX_HEADER_ID, check_serials, earlier_orders, order_file_names
from ..formats.export.vrplib_sol import vrplib_solution_text
from .app import EXIT_NO_PLAN, app, fail
from .common import Output, check_outputs, emit_text, is_stdout
from .verify import refuse_invalid

__all__ = ["export_cmd", "ExportFormat"]

console = Console(highlight=False, soft_wrap=True, markup=False)  # paths and names are text, never markup


class ExportFormat(str, Enum):
    vda5050 = "vda5050"
    vrplib = "vrplib"


@app.command("export")
def export_cmd(
    solution: Path = typer.Argument(..., help="Solution file (SPEC §8, beamroute solve --json)."),
    fmt: ExportFormat = typer.Option(..., "--format", help="vda5050: one order per robot in DIR; vrplib: a .sol file."),
    out: Path = typer.Option(
        ...,
        "--out",
        "-o",
        help="vda5050: the folder DIR (DIR/<serial>.json); vrplib: the file (- for standard output).",
    ),
    manufacturer: str = typer.Option("beamroute", "--manufacturer", help="VDA 5050 header: the AGVs' manufacturer."),
    serials: str | None = typer.Option(
        None,
        "--serials",
        metavar="S1,S2,...",
        help="VDA 5050: the robots' serial numbers in robot order (default robot1, …).",
    ),
    map_id: str = typer.Option("map", "--map-id", help="VDA 5050: the mapId of every node position."),
    start: str = typer.Option(
        "1970-01-01T00:00:00Z",
        "--start",
        metavar="ISO-8601",
        help="VDA 5050: the wall-clock time of the plan's t = 0 (timestamps, service starts).",
    ),
    header_id: int = typer.Option(
        0, "--header-id", min=0, max=MAX_HEADER_ID, help="VDA 5050: the headerId of every order (a uint32)."
    ),
) -> None:
    """Write a plan as VDA 5050 2.1.0 orders (one file per robot) or a VRPLIB solution file
    (docs/floors.md). The plan is checked with the validator first; an invalid one is exit 1."""
    vda = fmt is ExportFormat.vda5050
    check_outputs([Output("--out", out, "folder" if vda else "text")], inputs=[solution])
    names = None if serials is None else [s.strip() for s in serials.split(",")]
    earlier: list[Path] = []
    try:
        if vda:  # every file the export writes, against every input, before any work
            if Path(os.path.realpath(solution)).parent == Path(os.path.realpath(out)):
                raise fail(
                    f"--out {out} holds the input file {solution}; the export replaces that folder as a whole, "
                    "so give another folder (nothing was written)"
                )
            if names is not None:
                check_serials(names)
                check_outputs([Output("--out", out / f) for f in order_file_names(names)], inputs=[solution])
            earlier = earlier_orders(out)
        sol = read_solution(solution)
    except ValueError as exc:
        raise fail(exc) from None
    if vda and names is None:
        check_outputs(
            [Output("--out", out / f) for f in order_file_names([f"robot{k + 1}" for k in range(sol.instance.robots)])],
            inputs=[solution],
        )
    if sol.plan is None:
        raise fail("the solution file has no routes to export", EXIT_NO_PLAN)
    refuse_invalid(sol, solution, "export")  # the one validator: a re-planned file is judged as a re-plan
    try:
        if fmt is ExportFormat.vrplib:
            emit_text(out, vrplib_solution_text(sol.instance, sol.plan))  # '-': standard output
            typer.echo(
                f"wrote {'standard output' if is_stdout(out) else out}: "
                f"{sum(1 for r in sol.plan.routes if r)} route(s)",
                err=is_stdout(out),
            )
            return
        paths = write_vda5050(
            out,
            sol.instance,
            sol.plan,
            manufacturer=manufacturer,
            serials=names,
            map_id=map_id,
            start=start,
            header_id=header_id,
        )
    except ValueError as exc:
        raise fail(exc) from None
    except OSError as exc:
        raise fail(
            f"--out {out}: cannot write the orders ({exc.strerror or exc}); nothing was changed there; give a "
            "folder you can write"
        ) from None
    stale = sorted({p.name for p in earlier} - {p.name for p in paths})
    console.print(
        f"wrote {len(paths)} VDA 5050 order(s) to {out}: {', '.join(p.name for p in paths)}"
        + (f"; removed {len(stale)} order(s) of an earlier export: {', '.join(stale)}" if stale else "")
    )
