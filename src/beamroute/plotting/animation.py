"""Animating plans: robots moving, beams lit while serving, collisions flashing red.

:func:`animate` returns a :class:`matplotlib.animation.FuncAnimation` (for notebooks and
``anim.save``); :func:`save_animation` renders the frames itself and writes a GIF (Pillow) or
an MP4 (``imageio-ffmpeg``, the optional extra ``video``).

Time line: frames are spread evenly over ``[e_0, latest return]`` so that the video lasts
``duration`` seconds (or runs ``speedup`` simulated seconds per video second). Every collision
gets at least one frame inside its overlap, held for ``hold`` video seconds, so that even a
short collision is seen; while a collision is on, its two nodes, both beams and a line
between the nodes flash red (red is used for nothing else).
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import TYPE_CHECKING, TypedDict, Unpack

import numpy as np

from ..evaluate import evaluate
from ..formats.atomic import atomic_path, atomic_write_bytes, resolve_target
from ..instance import Instance
from ..plan import Collision, Plan
from ..resources import require_memory
from .animation_panel import _Panel

if TYPE_CHECKING:
    from matplotlib.animation import FuncAnimation

__all__ = [
    "animate",
    "save_animation",
    "frame_times",
    "PlanAnimator",
    "AnimationInfo",
    "AnimationOptions",
    "VIDEO_SUFFIXES",
    "DEFAULT_FPS",
    "DEFAULT_DURATION",
    "DEFAULT_HOLD",
]

DEFAULT_FPS = 10
#: Video length (seconds) when neither ``duration`` nor ``speedup`` is given.
DEFAULT_DURATION = 12.0
#: Video seconds each collision is held on screen.
DEFAULT_HOLD = 0.6
#: Video seconds the last frame stays on screen.
END_HOLD = 1.5
MAX_FRAMES = 1500
VIDEO_SUFFIXES = (".gif", ".mp4")


def _check_timing(fps: float, duration: float | None, speedup: float | None, hold: float) -> None:
    """The timing options of :func:`frame_times` are numbers it can use (a ValueError otherwise)."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= 120):
        raise ValueError(f"animate: fps must be a number in (0, 120], got {fps!r}")
    if duration is not None and speedup is not None:
        raise ValueError("animate: give a duration or a speed-up, not both")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"animate: duration must be a positive number of seconds, got {duration!r}")
    if speedup is not None and not (math.isfinite(speedup) and speedup > 0):
        raise ValueError(f"animate: speed-up must be a positive number, got {speedup!r}")
    if not (math.isfinite(hold) and hold >= 0):
        raise ValueError(f"animate: hold must be zero or more seconds, got {hold!r}")
    if hold * fps > MAX_FRAMES:
        raise ValueError(
            f"animate: a hold of {hold:.4g} s at {fps:g} fps is more than {MAX_FRAMES} frames; lower the hold"
        )


def frame_times(
    t0: float,
    t1: float,
    collisions: Sequence[Collision] = (),
    *,
    fps: float = DEFAULT_FPS,
    duration: float | None = None,
    speedup: float | None = None,
    hold: float = DEFAULT_HOLD,
) -> np.ndarray:
    """``[F]``, seconds: the simulated time shown in each frame.

    ``duration`` (video seconds) and ``speedup`` (simulated seconds per video second) are
    alternatives; with neither, the video lasts :data:`DEFAULT_DURATION` seconds. Each
    collision without a frame inside its overlap gets one at the overlap's middle; the first
    frame inside each collision is repeated so that it shows for ``hold`` video seconds.
    """
    _check_timing(fps, duration, speedup, hold)
    span = max(float(t1) - float(t0), 1e-6)
    if speedup is not None:
        duration = span / speedup
    elif duration is None:
        duration = DEFAULT_DURATION
    frames = duration * fps + 1  # a float first: a huge duration or a tiny speed-up is no overflow
    if not frames <= MAX_FRAMES:
        raise ValueError(
            f"animate: {frames:.4g} frames would be needed ({duration:.4g} s at {fps:g} fps), more than "
            f"{MAX_FRAMES}; lower the fps, shorten the duration or raise the speed-up"
        )
    n = int(round(frames))
    times = list(np.linspace(t0, t0 + span, max(n, 2)))
    for c in collisions:
        lo, hi = c.start, c.start + c.overlap
        if not any(lo <= t < hi for t in times):
            times.append((lo + hi) / 2.0)
    times.sort()
    repeat = int(round(hold * fps))
    out: list[float] = []
    held: set[int] = set()
    for t in times:
        out.append(t)
        for k, c in enumerate(collisions):
            if k not in held and c.start <= t < c.start + c.overlap:
                held.add(k)
                out += [t] * repeat
    if len(out) > MAX_FRAMES:
        raise ValueError(f"animate: {len(out)} frames with the collision holds, more than {MAX_FRAMES}; lower the hold")
    return np.array(out)


def _check_same_instance(instance: Instance, plans: Sequence[Plan]) -> None:
    for p in plans:
        if p.n_robots != instance.robots or sorted(v for r in p.routes for v in r) != list(range(1, instance.n + 1)):
            raise ValueError(
                f"animate: a plan does not fit the instance ({p.n_robots} routes for {instance.robots} robots, "
                f"or not every node 1..{instance.n} exactly once)"
            )


class PlanAnimator:
    """The figure and per-frame update of one plan, or two plans side by side.

    Args:
        instance: the instance all plans serve.
        plans: one or two plans (two: side by side on one clock, e.g. MP-CUA and MP-CA).
        labels: a title per plan (default ``"plan 1"``, ``"plan 2"``).
        fig: a Figure to draw on (default: a new pyplot figure).
        fps, duration, speedup, hold: see :func:`frame_times`.
        channel_seed: seed of the fading draw for the running mean rate (same for all plans).
        dpi: figure resolution, pixels per inch.
    """

    def __init__(
        self,
        instance: Instance,
        plans: Sequence[Plan],
        labels: Sequence[str] | None = None,
        *,
        fig=None,
        fps: float = DEFAULT_FPS,
        duration: float | None = None,
        speedup: float | None = None,
        hold: float = DEFAULT_HOLD,
        channel_seed: int = 0,
        dpi: float = 80,
    ):
        plans = list(plans)
        if not 1 <= len(plans) <= 2:
            raise ValueError("animate: give one plan, or two to compare side by side")
        _check_same_instance(instance, plans)
        labels = list(labels) if labels is not None else [f"plan {k + 1}" for k in range(len(plans))]
        if len(labels) != len(plans):
            raise ValueError("animate: give one label per plan")
        self.fps = float(fps)
        width = 6.4 if len(plans) == 1 else 11.6
        if fig is None:
            import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

            fig = plt.figure(figsize=(width, 5.6), dpi=dpi)
        else:
            fig.set_size_inches(width, 5.6)
            fig.set_dpi(dpi)
        self.fig = fig
        fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.88, wspace=0.04)
        axes = [fig.add_subplot(1, len(plans), k + 1) for k in range(len(plans))]
        self.panels = []
        for ax, plan, label in zip(axes, plans, labels):
            rate_bps = None if instance.network is None else evaluate(instance, plan, seed=channel_seed).rate_bps
            self.panels.append(_Panel(ax, instance, plan, label, None if rate_bps is None else rate_bps / 1e6))
        t0 = float(instance.depot_window[0])
        t1 = max(max(p.tracks[k].t[-1] for k in range(p.plan.n_robots)) for p in self.panels)
        every = [c for p in self.panels for c in p.collisions]
        self.times = frame_times(t0, t1, every, fps=fps, duration=duration, speedup=speedup, hold=hold)
        step = (t1 - t0) / max(len(self.times) - 1, 1)
        self._decimals = max(1, min(3, int(math.ceil(-math.log10(max(step, 1e-3)))) + 1))
        self.speedup = (t1 - t0) / max((len(self.times) - 1) / self.fps, 1e-9)
        self.clock = fig.text(0.5, 0.985, "", ha="center", va="top", fontsize=11, family="monospace")
        self.update(0)

    @property
    def n_frames(self) -> int:
        return len(self.times)

    def update(self, i: int):
        """Draw frame ``i`` (returns the changed artists, for FuncAnimation)."""
        t = float(self.times[i])
        phase = i % 2
        for p in self.panels:
            p.update(t, phase)
        self.clock.set_text(f"t = {t:7.{self._decimals}f} s   (×{self.speedup:.3g})")
        return []

    def rgb(self, i: int) -> np.ndarray:
        """``[H, W, 3]`` uint8: frame ``i`` rendered."""
        self.update(i)
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()


class AnimationOptions(TypedDict, total=False):
    """The keyword options :func:`animate` and :func:`save_animation` pass on to
    :class:`PlanAnimator` (defaults and meaning there: ``fps``, ``duration``, ``speedup``,
    ``hold`` as in :func:`frame_times`; ``channel_seed``; ``dpi``)."""

    fps: float
    duration: float | None
    speedup: float | None
    hold: float
    channel_seed: int
    dpi: float


def _animator(
    instance: Instance,
    plan: Plan,
    compare: Plan | None,
    labels: Sequence[str] | None,
    options: AnimationOptions,
    fig=None,
) -> PlanAnimator:
    """The :class:`PlanAnimator` of ``plan``, and of ``compare`` beside it."""
    plans = [plan] if compare is None else [plan, compare]
    return PlanAnimator(instance, plans, labels, fig=fig, **options)


@functools.cache
def _plan_animation_type() -> Callable[[PlanAnimator], FuncAnimation]:
    """:class:`~matplotlib.animation.FuncAnimation` that keeps its :class:`PlanAnimator`
    (made on first use: matplotlib is imported only when drawing)."""
    from matplotlib.animation import FuncAnimation  # lazy: matplotlib only when drawing

    class PlanAnimation(FuncAnimation):
        """A FuncAnimation of a :class:`PlanAnimator`, reachable as ``.animator`` (frame times, panels)."""

        def __init__(self, animator: PlanAnimator) -> None:
            super().__init__(
                animator.fig,
                animator.update,
                frames=animator.n_frames,
                interval=1000.0 / animator.fps,
                blit=False,
                repeat=True,
            )
            self.animator = animator

    return PlanAnimation


def animate(
    instance: Instance,
    plan: Plan,
    *,
    compare: Plan | None = None,
    labels: Sequence[str] | None = None,
    **options: Unpack[AnimationOptions],
) -> FuncAnimation:
    """A :class:`~matplotlib.animation.FuncAnimation` of ``plan`` (and ``compare`` beside it).

    In a notebook: ``HTML(animate(inst, plan).to_jshtml())``; to a file: ``anim.save("p.gif",
    writer="pillow")`` or, faster and with MP4 through imageio-ffmpeg, :func:`save_animation`.
    ``labels`` and the :class:`AnimationOptions` are those of :class:`PlanAnimator`; the
    animation's ``animator`` is that :class:`PlanAnimator`.
    """
    return _plan_animation_type()(_animator(instance, plan, compare, labels, options))


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`save_animation` wrote: the file, its frame count, video length (seconds),
    speed-up, the collisions of each plan, and the simulated time of every frame."""

    path: Path
    frames: int
    seconds: float
    speedup: float
    collisions: tuple[int, ...]
    times: tuple[float, ...] = ()


def mp4_available() -> bool:
    """``imageio-ffmpeg`` is importable and has an ffmpeg binary."""
    try:
        import imageio_ffmpeg  # lazy: imageio-ffmpeg is an optional extra (beamroute[video])

        imageio_ffmpeg.get_ffmpeg_exe()
    except Exception:  # ImportError, or RuntimeError when no binary is found
        return False
    return True


def save_animation(
    path: str | Path,
    instance: Instance,
    plan: Plan,
    *,
    compare: Plan | None = None,
    labels: Sequence[str] | None = None,
    on_frame: Callable[[int, int], None] | None = None,
    **options: Unpack[AnimationOptions],
) -> AnimationInfo:
    """Render the animation and write it as ``.gif`` (Pillow) or ``.mp4`` (imageio-ffmpeg).

    ``compare``, ``labels`` and the :class:`AnimationOptions` are those of :func:`animate`;
    ``on_frame(done, total)`` is called after each frame is rendered (a progress bar).
    The figure is drawn off screen (Agg) and closed afterwards; the file is written atomically
    (:mod:`beamroute.formats.atomic`: the folder is created, a failure leaves nothing behind).

    Raises:
        ValueError: an unknown suffix, MP4 without imageio-ffmpeg, or bad timing options.
        OSError: ``path`` exists and is not a regular file (checked before drawing), or cannot
            be written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # lazy: matplotlib only when drawing
    from matplotlib.figure import Figure  # lazy: matplotlib only when drawing

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(f"animate: cannot write {path.name!r}; give a file name ending in .gif or .mp4")
    if suffix == ".mp4" and not mp4_available():
        raise ValueError("animate: writing .mp4 needs imageio-ffmpeg (pip install 'beamroute[video]'); or write a .gif")
    resolve_target(path)  # a folder, a device or a FIFO is refused before drawing
    fig = Figure()
    FigureCanvasAgg(fig)
    animator = _animator(instance, plan, compare, labels, options, fig=fig)
    n, fps = animator.n_frames, animator.fps
    _check_memory(fig, n, suffix)

    def frames() -> Iterable[np.ndarray]:
        for i in range(n):
            yield animator.rgb(i)
            if on_frame is not None:
                on_frame(i + 1, n)

    if suffix == ".gif":
        palette = _palette([animator.rgb(i) for i in _palette_frames(animator)])
        _write_gif(path, frames(), n, fps, palette)
    else:
        _write_mp4(path, frames(), fps)
    counts = tuple(len(p.collisions) for p in animator.panels)
    return AnimationInfo(
        path, n, n / fps + END_HOLD, float(animator.speedup), counts, tuple(float(t) for t in animator.times)
    )


def _check_memory(fig, n: int, suffix: str) -> None:
    """Refuse a video whose frames cannot fit in memory, before drawing them (MemoryLimitError, a
    ValueError): a GIF's frames are all held (1 byte a pixel, twice) with its palette frames (3 bytes
    a pixel, 12 frames, twice); an MP4 streams a few RGB frames at a time."""
    w, h = (int(round(v)) for v in fig.get_size_inches() * fig.dpi)
    need = w * h * ((2 * n + 72) if suffix == ".gif" else 16)
    require_memory(
        need,
        f"animate: {n} frames of {w}×{h} pixels as {suffix[1:].upper()}",
        "lower --dpi, --fps or --duration (or write .mp4)",
    )


def _palette_frames(animator: PlanAnimator, count: int = 6) -> list[int]:
    """Frames to build the GIF palette from: a few spread over the video and a few collisions."""
    n = animator.n_frames
    every = [c for p in animator.panels for c in p.collisions]
    hot = [k for k, t in enumerate(animator.times) if any(c.start <= t < c.start + c.overlap for c in every)]
    picks = set(np.linspace(0, n - 1, min(count, n)).astype(int).tolist())
    if hot:
        picks |= {hot[int(k)] for k in np.linspace(0, len(hot) - 1, min(count, len(hot))).astype(int)}
    return sorted(picks)


def _palette(frames: list[np.ndarray]):
    """One 256-colour palette for the whole GIF (so that frames store only what changed)."""
    from PIL import Image  # lazy: Pillow (matplotlib's image library) only when writing a GIF

    return Image.fromarray(np.vstack(frames)).quantize(
        colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
    )


def _write_gif(path: Path, frames, n: int, fps: float, palette) -> None:
    from PIL import Image  # lazy: Pillow (matplotlib's image library) only when writing a GIF

    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    ms = int(round(1000.0 / fps))
    durations = [ms] * n
    durations[-1] = ms + int(round(1000 * END_HOLD))
    buf = BytesIO()
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0, disposal=1)
    atomic_write_bytes(path, buf.getvalue())


def _even_size(frame: np.ndarray) -> np.ndarray:
    """``frame`` with its last row / column repeated to even height and width (yuv420p wants them)."""
    h, w = frame.shape[:2]
    return np.pad(frame, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def _write_mp4(path: Path, frames: Iterable[np.ndarray], fps: float) -> None:
    import imageio_ffmpeg  # lazy: imageio-ffmpeg is an optional extra (beamroute[video])

    sized = (_even_size(f) for f in frames)  # one at a time: a video's frames need not fit in memory
    last = next(sized)
    with atomic_path(path) as tmp:  # ffmpeg writes the temporary .mp4 itself
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (last.shape[1], last.shape[0]),
            fps=fps,
            codec="libx264",
            macro_block_size=1,
            ffmpeg_log_level="error",
        )
        try:
            writer.send(None)
            for f in itertools.chain([last], sized):
                writer.send(np.ascontiguousarray(f).tobytes())
                last = f
            for _ in range(int(round(END_HOLD * fps))):
                writer.send(np.ascontiguousarray(last).tobytes())
        finally:
            writer.close()
