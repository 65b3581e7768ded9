"""The one guarded entry every input file goes through (``docs/formats.md``, "Reading").

:func:`read_input_bytes` opens a path without waiting (a FIFO nobody writes to does not hang),
refuses what is not a regular file or a pipe (a folder, a device such as ``/dev/zero``, a
socket), refuses a file larger than :data:`MAX_INPUT_BYTES`, and refuses one whose parse would
need more than the available memory — the estimate is the file's size times the cost of its
format (:data:`PARSE_COST`, bytes of memory per byte of file, measured for each reader, not
assumed). A pipe is read to its end, at most :data:`MAX_INPUT_BYTES`, and its memory is checked
once its size is known, before it is parsed. :func:`read_text_file` decodes UTF-8 (a byte-order
mark is dropped). :func:`open_regular_file` is the same entry for a binary reader that needs a
seekable file (a radio map's ``.npz``): a pipe is refused there.

Every error is an :class:`~beamroute.instance.InstanceError` of field ``<file>`` naming the path
and what was expected (``kind``).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO

from ..instance import InstanceError
from ..resources import MemoryLimitError, require_memory
from .atomic import file_kind

__all__ = [
    "MAX_INPUT_BYTES",
    "PARSE_COST",
    "read_input_bytes",
    "read_text_file",
    "open_regular_file",
    "check_parse_memory",
]

#: Largest input file beamroute reads (bytes): a 10,000-node instance with its conflict pairs is
#: tens of MB; more is refused before it is read, and a pipe is read no further than this.
MAX_INPUT_BYTES = 1 << 30

#: Peak memory of each reader per byte of its file, bytes (``benchmarks/reader_memory.py``: peak
#: RSS above the baseline / file size, worst layout measured, with a margin): JSON — 9 for lists
#: of numbers, 28 at worst (lists of empty lists); a Nav2 GeoJSON the same plus its graph; an
#: Open-RMF YAML nav graph through the C loader — 82 to 123 in block style, 263 in compact
#: flow style (a YAML node with its marks, then a Python object, per scalar); a CSV matrix — 9
#: to 29 (the audit measured 54 with the old reader); Solomon / VRPLIB text; a radio map's
#: ``.npz`` — ``zipfile`` holds its whole central directory (about 10 bytes of ``ZipInfo`` per
#: byte of a directory of tiny members); its arrays are checked member by member
#: (``beamroute.formats.radio_map``).
PARSE_COST: dict[str, int] = {"json": 40, "geojson": 48, "yaml": 300, "csv": 75, "text": 30, "npz": 12}


def _fail(path: Path, message: str) -> InstanceError:
    return InstanceError("<file>", message.replace("{path}", repr(str(path))))


def check_parse_memory(size: int, path: str | Path, cost: int, kind: str) -> None:
    """Refuse (``InstanceError``) a file of ``size`` bytes whose reader needs ``cost`` bytes per
    byte when that is more than the machine can give (:func:`~beamroute.resources.require_memory`)."""
    try:
        require_memory(
            cost * size,
            f"reading {str(path)!r} ({size / 2**20:.3g} MiB, about {cost} bytes of memory "
            "per byte of this kind of file)",
            f"give a smaller {kind}",
        )
    except MemoryLimitError as exc:
        raise InstanceError("<file>", str(exc)) from None


def _open(path: Path, kind: str) -> int:
    try:
        return os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise _fail(path, f"no such file {{path}}; give the path of a {kind}") from None
    except OSError as exc:
        raise _fail(path, f"cannot open {{path}} ({exc.strerror}); give a {kind}") from None


def _check_kind(st: os.stat_result, path: Path, kind: str, pipes: bool) -> None:
    if stat.S_ISDIR(st.st_mode):
        raise _fail(path, f"{{path}} is a directory, not a {kind}")
    if stat.S_ISREG(st.st_mode) or (pipes and stat.S_ISFIFO(st.st_mode)):
        return
    raise _fail(path, f"{{path}} is {file_kind(st.st_mode)}, not a regular file; give a {kind}")


def _too_big(path: Path, kind: str) -> InstanceError:
    return _fail(path, f"{{path}} is larger than {MAX_INPUT_BYTES >> 20} MiB, the most beamroute reads; give a {kind}")


def read_input_bytes(path: str | Path, kind: str, cost: int = PARSE_COST["json"]) -> bytes:
    """The bytes of the input file ``path`` through every guard (module docstring); ``cost`` is
    the reader's memory per byte of file (:data:`PARSE_COST`), ``kind`` what was expected.

    Raises:
        InstanceError: field ``<file>``: missing, a folder, a device or socket, too large, too
            large for the memory, a pipe that gave no data, a read error.
    """
    path = Path(path)
    fd = _open(path, kind)
    try:
        st = os.fstat(fd)
        _check_kind(st, path, kind, pipes=True)
        if stat.S_ISREG(st.st_mode):
            if st.st_size > MAX_INPUT_BYTES:
                raise _too_big(path, kind)
            check_parse_memory(st.st_size, path, cost, kind)
        os.set_blocking(fd, True)
        chunks: list[bytes] = []
        size = 0
        while size <= MAX_INPUT_BYTES:
            try:
                chunk = os.read(fd, 1 << 20)
            except OSError as exc:
                raise _fail(path, f"cannot read {{path}} ({exc.strerror}); give a {kind}") from None
            if not chunk:
                if not size and stat.S_ISFIFO(st.st_mode):
                    raise _fail(path, f"{{path}} is a pipe that gave no data (nothing writes to it); give a {kind}")
                if not stat.S_ISREG(st.st_mode):
                    check_parse_memory(size, path, cost, kind)
                return b"".join(chunks)
            chunks.append(chunk)
            size += len(chunk)
        raise _too_big(path, kind)
    finally:
        os.close(fd)


def read_text_file(path: str | Path, kind: str = "JSON instance file", cost: int = PARSE_COST["json"]) -> str:
    """The UTF-8 text of the input file ``path`` (:func:`read_input_bytes`; a leading byte-order
    mark is dropped), or an :class:`InstanceError` naming the problem and what was expected."""
    raw = read_input_bytes(path, kind, cost)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise _fail(
            Path(path), f"{{path}} is not UTF-8 text (byte {exc.start + 1}, line {line}); give a {kind} saved as UTF-8"
        ) from None
    return text[1:] if text.startswith("\ufeff") else text


def open_regular_file(path: str | Path, kind: str, cost: int = PARSE_COST["npz"]) -> BinaryIO:
    """A binary file object of the regular file ``path`` (a seekable reader's entry: pipes,
    FIFOs, devices and folders are refused without waiting), its size capped and its memory
    checked as :func:`read_input_bytes` does."""
    path = Path(path)
    fd = _open(path, kind)
    try:
        st = os.fstat(fd)
        _check_kind(st, path, kind, pipes=False)
        if st.st_size > MAX_INPUT_BYTES:
            raise _too_big(path, kind)
        check_parse_memory(st.st_size, path, cost, kind)
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
