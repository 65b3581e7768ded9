"""``beamroute animate``: a GIF or MP4 of a solution file (or two, side by side)."""

from __future__ import annotations

from pathlib import Path

import typer

from ..formats import instance_to_dict, read_solution
from ..plotting import save_animation
from ..plotting.animation import VIDEO_SUFFIXES
from .app import app, fail
from .common import Output, check_outputs
from .progress import frame_bar, live_enabled
from .verify import refuse_invalid

_SCHEME_LABEL = {"ca": "MP-CA", "cua": "MP-CUA"}


def _label(sol) -> str:
    return _SCHEME_LABEL.get(sol.scheme, sol.scheme)


@app.command("animate")
def animate_cmd(
    solution: Path = typer.Argument(..., help="Solution file (beamroute solve --json) with its instance."),
    out: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        help="Video to write: .gif, or .mp4 (needs imageio-ffmpeg). Default: SOLUTION with suffix .gif.",
    ),
    compare: Path | None = typer.Option(
        None, "--compare", help="A second solution file of the same instance, shown side by side."
    ),
    fps: float = typer.Option(10.0, "--fps", min=0.1, max=60.0, help="Frames per second of the video."),
    duration: float | None = typer.Option(
        None, "--duration", min=1e-3, help="Video length in seconds (default 12; or use --speed-up)."
    ),
    speedup: float | None = typer.Option(
        None, "--speed-up", min=1e-6, help="Simulated seconds per video second (instead of --duration)."
    ),
    hold: float = typer.Option(0.6, "--hold", min=0.0, help="Video seconds each collision is held on screen."),
    dpi: float = typer.Option(80.0, "--dpi", min=20.0, max=400.0, help="Resolution (80: 512×448 pixels per plan)."),
    channel_seed: int = typer.Option(
        0, "--channel-seed", min=0, help="Seed of the fading draws for the running mean rate."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar on stderr (shown on a terminal only)."),
) -> None:
    """Animate a plan: robots moving, serving beams lit, collisions flashing red, a clock,
    the running collision count and mean rate."""
    target = out if out is not None else solution.with_suffix(".gif")
    check_outputs([Output("--out", target, "binary", VIDEO_SUFFIXES)], inputs=[solution, compare])
    try:
        sol = read_solution(solution)
        if sol.plan is None:
            raise fail(f"{solution} has no routes to animate")
        other = None
        if compare is not None:
            other = read_solution(compare)
            if other.plan is None:
                raise fail(f"{compare} has no routes to animate")
            if instance_to_dict(other.instance) != instance_to_dict(sol.instance):
                raise fail(f"{solution} and {compare} hold different instances; --compare needs the same one")
        refuse_invalid(sol, solution, "animate")
        if other is not None and compare is not None:
            refuse_invalid(other, compare, "animate")
        labels = [_label(sol)] + ([_label(other)] if other is not None else [])
        if compare is not None and other is not None and labels[0] == labels[1]:  # other: read from compare
            labels = [f"{labels[0]} ({solution.name})", f"{labels[1]} ({compare.name})"]
        with frame_bar(1, f"rendering {target.name}", live_enabled(quiet)) as advance:
            info = save_animation(
                target,
                sol.instance,
                sol.plan,
                compare=None if other is None else other.plan,
                labels=labels,
                fps=fps,
                duration=duration,
                speedup=speedup,
                hold=hold,
                dpi=dpi,
                channel_seed=channel_seed,
                on_frame=advance,
            )
    except ValueError as exc:
        raise fail(exc) from None
    except OSError as exc:
        raise fail(f"cannot write {target}: {exc.strerror or exc}") from None
    coll = ", ".join(f"{lab} {n}" for lab, n in zip(labels, info.collisions))
    typer.echo(
        f"wrote {info.path}: {info.frames} frames, {info.seconds:.1f} s at ×{info.speedup:.3g}; collisions: {coll}"
    )
