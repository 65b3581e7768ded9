"""What several commands share: option choices, reading an instance in any format, the
engine names ``--solver`` takes, parsing ``x,y`` lists, and — for every command that writes a
file — the output preflight (:func:`check_outputs`), the writer that knows ``-`` (:func:`emit_text`)
and the memory check (:func:`check_memory`)."""

from __future__ import annotations

import math
import os
import stat
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Literal, TypeAlias

import typer

from ..channel import INTERFERENCE_MODES
from ..channel_models import CHANNEL_MODELS, ChannelModel, ChannelModelError, parse_channel
from ..conflicts import CONFLICT_MODELS
from ..evaluate import evaluation_memory
from ..experiments.config import MAX_NF_DB, SCENARIOS
from ..formats import atomic_write_text, read_instance, read_radio_map, read_solomon, read_solution, read_vrplib
from ..formats.atomic import file_kind, is_fd_link, planted_link
from ..instance import DEFAULTS, Instance, InstanceError, InstanceWarning
from ..network import Network, from_positions, hex_grid, three_cell
from ..objective import OBJECTIVES
from ..radio_maps import RadioMapChannel
from ..resources import MemoryLimitError, available_memory, require_memory
from ..solvers import registry
from ..solvers.registry import SCHEMES
from .app import fail

__all__ = [
    "Choice",
    "choices",
    "READERS",
    "Scheme",
    "Scenario",
    "FileFormat",
    "ConflictModel",
    "ObjectiveKind",
    "Interference",
    "solver_names",
    "check_solver",
    "load_instance",
    "load_instance_or_solution",
    "parse_xy",
    "build_network",
    "Output",
    "check_outputs",
    "emit_text",
    "is_stdout",
    "check_memory",
    "available_memory",
    "check_draws_memory",
    "MAX_NF_DB",
    "CHANNEL_HELP",
    "parse_channel_option",
]

#: The help of every command's ``--channel``.
CHANNEL_HELP = (
    f"Channel model: {', '.join(CHANNEL_MODELS)} (default paper), parameters as NAME:key=value,... "
    "e.g. inf-dh:clutter_density=0.4; or radio-map:path=MAP.npz (docs/channels.md)."
)


def parse_channel_option(spec: str | None, option: str = "--channel") -> ChannelModel | None:
    """The model of ``--channel SPEC`` (``None`` for the default ``paper`` without parameters: the
    paper's model from :class:`~beamroute.channel.ChannelParams`, bit for bit); a bad spec exits 2
    with one line naming the option and the fix."""
    if spec is None or spec.strip().lower() == "paper":
        return None
    name, _, rest = spec.partition(":")
    if name.strip().lower() == "radio-map":  # a radio map file as one more model
        key, eq, path = rest.partition("=")
        if key.strip() != "path" or not eq or not path.strip():
            raise fail(f"{option} {spec!r}: a radio map model takes its file: {option} radio-map:path=MAP.npz")
        try:
            return RadioMapChannel(read_radio_map(Path(path.strip())))
        except ValueError as exc:
            raise fail(f"{option} {spec!r}: {exc}") from None
    try:
        return parse_channel(spec)
    except ChannelModelError as exc:
        raise fail(f"{option} {spec!r}: {exc} (e.g. {option} inf-sl or {option} inf-dh:clutter_density=0.4)") from None


class Choice(str, Enum):
    """The base of every option's choices: an enum whose members are a core tuple's names
    (:func:`choices`), so a choice cannot drift from the library."""


def choices(name: str, values: Sequence[str]) -> type[Choice]:
    """An option's choices: the :class:`Choice` enum ``name`` with one member per value."""
    return Choice(name, [(v, v) for v in values])  # type: ignore[call-overload]


#: the readers of an instance FILE, by ``--input-format``
READERS = {"json": read_instance, "solomon": read_solomon, "vrplib": read_vrplib}

# typer reads the members; a type checker sees the base (it cannot read members built from a tuple)
if TYPE_CHECKING:
    Scheme: TypeAlias = Choice
    Scenario: TypeAlias = Choice
    FileFormat: TypeAlias = Choice
    ConflictModel: TypeAlias = Choice
    ObjectiveKind: TypeAlias = Choice
    Interference: TypeAlias = Choice
else:
    Scheme = choices("Scheme", SCHEMES)
    Scenario = choices("Scenario", SCENARIOS)
    FileFormat = choices("FileFormat", tuple(READERS))
    ConflictModel = choices("ConflictModel", (*CONFLICT_MODELS, "none"))  # none: no conflict pairs
    ObjectiveKind = choices("ObjectiveKind", OBJECTIVES)
    Interference = choices("Interference", INTERFERENCE_MODES)


def solver_names() -> list[str]:
    """What ``--solver`` accepts: ``auto`` and every engine of the registry."""
    return ["auto", *registry.ENGINES]


def check_solver(solver: str) -> str:
    """``solver`` if the registry knows it (or ``auto``); else a one-line exit-2 error."""
    if solver not in solver_names():
        raise fail(f"unknown --solver {solver!r}; use one of {', '.join(solver_names())}")
    return solver


def load_instance(path: Path, fmt: FileFormat = FileFormat("json"), robots: int | None = None) -> Instance:
    """Read an instance file in the given format (warnings for ignored fields go to stderr)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", InstanceWarning)
        if fmt.value != "json":
            if robots is None:
                raise fail(
                    f"--input-format {fmt.value} needs --robots K ({fmt.value} files do not fix the fleet for "
                    "this problem)"
                )
            inst = READERS[fmt.value](path, robots)  # type: ignore[operator]
        else:
            inst = read_instance(path)
    for w in caught:
        typer.echo(f"warning: {w.message}", err=True)
    return inst


def load_instance_or_solution(path: Path, fmt: FileFormat = FileFormat("json"), robots: int | None = None) -> Instance:
    """An instance file, or the instance embedded in a solution file."""
    try:
        return load_instance(path, fmt, robots)
    except InstanceError as exc:
        if "solution file" not in str(exc):
            raise
    return read_solution(path).instance


def parse_xy(text: str, option: str, count: int | None = None) -> list[tuple[float, float]]:
    """``"x,y;x,y;…"`` → ``[(x, y), …]``; a one-line error naming ``option`` otherwise."""
    out = []
    for part in text.split(";"):
        try:
            x, y = (float(v) for v in part.split(","))
        except ValueError:
            what = (
                "x,y in metres (e.g. 10,-5)" if count == 1 else "x,y pairs in metres separated by ';' (e.g. 0,0;86.6,0)"
            )
            raise fail(f"{option}: expected {what}, got {part.strip()!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise fail(f"{option}: coordinates must be finite numbers, got {part.strip()!r}")
        out.append((x, y))
    if count is not None and len(out) != count:
        raise fail(f"{option}: expected {count} x,y pair(s), got {len(out)}")
    return out


def build_network(
    layout: str, rings: int, cell_side: float = DEFAULTS.cell_side_m, beams: int = DEFAULTS.beams, bs: str | None = None
) -> Network:
    """The network of ``generate``'s ``--layout`` / ``--rings`` / ``--bs`` options."""
    if bs is not None:
        if layout != "three_cell":
            raise fail(f"--bs gives the base stations itself; drop --layout {layout} (or drop --bs)")
        return from_positions(parse_xy(bs, "--bs"), cell_side, beams)
    if layout == "three_cell":
        return three_cell(cell_side, beams)
    if layout == "hex_grid":
        return hex_grid(rings, cell_side, beams)
    raise fail(f"unknown --layout {layout!r}; use three_cell or hex_grid (or --bs for explicit positions)")


# --- outputs: one preflight for every command, before any work ----------------------------------

#: the path that stands for standard output
STDOUT = "-"


def is_stdout(path: str | os.PathLike[str] | None) -> bool:
    """``path`` is ``-``: standard output (where an :class:`Output` allows it)."""
    return path is not None and os.fspath(path) == STDOUT


@dataclass(frozen=True)
class Output:
    """One output a command is asked to write, as :func:`check_outputs` checks it.

    Attributes:
        option: the option that names it, for the messages (``"--json"``, ``"-o"``).
        path: the path given (``None``: not asked for, nothing to check).
        kind: ``"text"`` (JSON, CSV, Markdown: ``-`` writes it to standard output),
            ``"binary"`` (an image or video: ``-`` is refused with a hint) or ``"folder"`` (a
            folder the command fills, as ``reproduce --out``).
        suffixes: the file-name endings accepted (lower case, e.g. ``(".png", ".pdf")``; empty:
            any).
    """

    option: str
    path: Path | None
    kind: Literal["text", "binary", "folder"] = "text"
    suffixes: tuple[str, ...] = ()


def _one_of(words: Sequence[str]) -> str:
    """``a, b or c``."""
    return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} or {words[-1]}"


def _nearest_existing(path: Path) -> Path:
    """``path`` or the nearest of its parents that exists (``lstat``; ``/`` always does)."""
    for p in (path, *path.parents):
        if os.path.lexists(p):
            return p
    return Path(path.anchor or ".")


def _check_folder_can_hold(out: Output, target: Path) -> None:
    """The folder of ``target`` exists and is writable, or can be created (as the write will)."""
    parent = _nearest_existing(target.parent)
    try:
        st = os.stat(parent)
    except OSError as exc:  # a dangling link or no permission to look
        raise fail(
            f"{out.option} {out.path}: cannot use folder {parent} ({exc.strerror}); give a path in a folder "
            "you can write"
        ) from None
    if not stat.S_ISDIR(st.st_mode):
        raise fail(
            f"{out.option} {out.path}: {parent} is {file_kind(st.st_mode)}, not a folder; give a path in a folder"
        ) from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise fail(
            f"{out.option} {out.path}: folder {parent} is not writable; give a path in a folder you can write"
        ) from None


def _check_one(out: Output) -> None:
    """The checks of one output that need no other path (see :func:`check_outputs`)."""
    assert out.path is not None
    if is_stdout(out.path):
        if out.kind != "text":
            what = "a folder" if out.kind == "folder" else "an image or a video"
            ends = f" ending in {_one_of(out.suffixes)}" if out.suffixes else ""
            raise fail(f"{out.option} -: {what} is not written to standard output; give a file name{ends}")
        return
    if is_fd_link(out.path):
        hint = "use - for standard output" if out.kind == "text" else "give a file name"
        raise fail(f"{out.option} {out.path} is a file descriptor link, not a file; {hint}")
    if out.suffixes and out.path.suffix.lower() not in out.suffixes:
        raise fail(f"{out.option} {out.path}: give a file name ending in {_one_of(out.suffixes)}")
    planted = planted_link(out.path)
    if planted is not None:
        raise fail(
            f"{out.option} {out.path}: {planted} is a symbolic link of another user in a sticky world-writable "
            "folder; it is not followed (as the kernel refuses for >); remove it or give another path"
        )
    target = Path(os.path.realpath(out.path))
    try:  # the path itself: the kernel follows /proc's links (/dev/stdout → a pipe or a terminal)
        st: os.stat_result | None = os.stat(out.path)
    except (FileNotFoundError, NotADirectoryError):
        st = None
    except OSError as exc:
        raise fail(f"{out.option} {out.path}: {exc.strerror}; give a path you can write") from None
    if out.kind == "folder":
        if st is not None and not stat.S_ISDIR(st.st_mode):
            raise fail(
                f"{out.option} {out.path} exists and is {file_kind(st.st_mode)}, not a folder; give a folder "
                "(it is created when missing)"
            )
        if st is not None:
            if not os.access(target, os.W_OK | os.X_OK):
                raise fail(f"{out.option} {out.path}: folder is not writable; give a folder you can write")
            return
    elif st is not None and not stat.S_ISREG(st.st_mode):
        hint = " (or - for standard output)" if out.kind == "text" else ""
        raise fail(
            f"{out.option} {out.path} exists and is {file_kind(st.st_mode)}, not a regular file; give a file "
            f"path{hint}; nothing was written"
        )
    _check_folder_can_hold(out, target)


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` are one file: the same inode (links, ``./x`` and ``x``) or, when one is
    missing, the same path once symbolic links are resolved."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def check_outputs(outputs: Sequence[Output], inputs: Sequence[Path | None] = ()) -> None:
    """Refuse, before any work, every output that cannot or must not be written.

    Every command that writes a file calls this once, with all its outputs and inputs, before
    reading, solving, generating or drawing anything. An output is refused (one line, exit 2)
    when it is an input file (also through symbolic or hard links, ``./x`` and ``x``), when it
    exists and is not a regular file (a folder, a device such as ``/dev/null``, a FIFO), when two
    outputs are one file, when its suffix is not one of ``Output.suffixes``, when ``-`` is given
    for a binary output or a folder (or for two outputs), or when its folder is not writable or
    cannot be created (a missing folder is created by the write, as ``docs/formats.md`` says).

    Then write each output with :func:`emit_text` (text, ``-`` included) or the library writers
    (:mod:`beamroute.formats.atomic` underneath).
    """
    given = [o for o in outputs if o.path is not None]
    files = [o for o in given if not is_stdout(o.path)]
    for out in files:  # first: the worst mistake is writing over an input
        assert out.path is not None
        for src in inputs:
            if src is not None and not is_stdout(src) and _same_file(out.path, src):
                raise fail(
                    f"{out.option} {out.path} is the input file {src}; give another output name (nothing was written)"
                )
    for out in given:
        _check_one(out)
    if sum(is_stdout(o.path) for o in given) > 1:
        raise fail(
            f"{' and '.join(o.option for o in given if is_stdout(o.path))} are all '-'; standard output "
            "takes one of them"
        )
    for i, a in enumerate(files):
        for b in files[i + 1 :]:
            assert a.path is not None and b.path is not None
            if _same_file(a.path, b.path):
                raise fail(f"{a.option} {a.path} and {b.option} {b.path} are the same file; give two names")


def emit_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically, or to standard output when ``path`` is ``-``."""
    if is_stdout(path):
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        atomic_write_text(path, text)


# --- memory: refuse before allocating ------------------------------------------------------------


def check_memory(need_bytes: float, what: str, fix: str) -> None:
    """Refuse (one line, exit 2) when ``need_bytes`` (an estimate from array shapes) is more than
    :data:`~beamroute.resources.MEMORY_SHARE` of the available memory; ``what`` says what needs
    it, ``fix`` how to ask for less (:func:`beamroute.resources.require_memory`)."""
    try:
        require_memory(need_bytes, what, fix)
    except MemoryLimitError as exc:
        raise fail(exc) from None


def check_draws_memory(instance: Instance, draws: int, option: str = "--draws") -> None:
    """Refuse ``draws`` fading draws whose evaluation of ``instance`` cannot fit in memory
    (:func:`~beamroute.evaluate.evaluation_memory`), before anything is allocated."""
    n_bs = 0 if instance.network is None else instance.network.n_bs
    need = evaluation_memory(instance.n, n_bs, instance.robots, draws)
    check_memory(need, f"{option} {draws} (n = {instance.n}, {n_bs} base stations)", f"lower {option}")
