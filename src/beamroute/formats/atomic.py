"""Atomic file writes: a reader sees the old file or the new one, never half of either.

Every file beamroute writes (instance and solution JSON, CSV, Markdown, figures, GIF/MP4,
sweep task files) goes through :func:`atomic_path`:

1. the target is resolved through symbolic links (a link keeps pointing at the new file) — but
   not through one another user planted in a sticky world-writable folder such as ``/tmp``
   (:class:`PlantedLinkError`, the kernel's ``protected_symlinks`` rule) — and, when it
   exists, must be a regular file — a folder, a device (``/dev/null``), a FIFO or a
   socket is refused with :class:`NotRegularFileError` before anything is written;
2. the missing folders above it are created;
3. the bytes go to a new temporary file in the target's folder (same file system), named
   ``.NAME.XXXXXXXX.tmp.SUFFIX`` (the suffix kept so that writers that pick a format by the
   file name, as matplotlib and ffmpeg do, recognise it), created with mode ``0o666`` so that
   the process umask decides the permissions (``0o644`` under umask 022, ``0o600`` under 077),
   as for any file the user creates;
4. the file is flushed and ``fsync``-ed, then renamed over the target with ``os.replace``, and
   the folder is ``fsync``-ed (best effort);
5. on any failure (disk full, no permission, an exception of the writer, Ctrl-C) the temporary
   file is removed and the target is left as it was. An :class:`OSError` is re-raised with
   ``filename`` set to the target, so that the command line names it in its one-line error.

:func:`atomic_write_bytes` / :func:`atomic_write_text` write data in memory;
:func:`atomic_open` gives a file object; :func:`atomic_path` gives the temporary path to a writer
that opens the file itself (``imageio``); :func:`atomic_append_text` adds to a small log.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Literal

__all__ = [
    "atomic_path",
    "atomic_open",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_append_text",
    "resolve_target",
    "NotRegularFileError",
    "PlantedLinkError",
    "file_kind",
    "is_fd_link",
    "planted_link",
]

#: characters of the target's name kept in the temporary name (NAME_MAX is 255 bytes)
_NAME_KEEP = 80
#: attempts at a fresh temporary name before giving up (a clash of 8 random bytes is unheard of)
_ATTEMPTS = 100


class NotRegularFileError(OSError):
    """The target exists and is not a regular file (a folder, a device, a FIFO, a socket)."""


class PlantedLinkError(OSError):
    """The path leads through a symbolic link another user planted in a sticky world-writable
    folder (``/tmp``): it is not followed, as the kernel's ``protected_symlinks`` rule refuses."""


def file_kind(mode: int) -> str:
    """What an ``st_mode`` is, in words: ``"a folder"``, ``"a device"``, ``"a FIFO"``, …"""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISREG(mode):
        return "a regular file"
    return "not a regular file"


_FD_LINK = re.compile(r"^/(proc/(self|thread-self|\d+)|dev)/fd/\d+$")


def is_fd_link(path: str | os.PathLike[str]) -> bool:
    """``path`` is, or leads through symbolic links to, a process's file descriptor
    (``/dev/stdout``, ``/dev/fd/N``, ``/proc/self/fd/N``): replacing it would replace whatever
    file the descriptor has open, not write to the descriptor."""
    cur = os.path.abspath(os.fspath(path))
    for _ in range(40):  # the kernel's own limit on links followed
        if _FD_LINK.match(cur):
            return True
        if not os.path.islink(cur):
            return False
        cur = os.path.normpath(os.path.join(os.path.dirname(cur), os.readlink(cur)))
    return False


def planted_link(path: str | os.PathLike[str]) -> str | None:
    """The first symbolic link on the way to ``path`` that the kernel's ``protected_symlinks``
    rule would not follow — one in a sticky, world-writable folder (``/tmp``) owned neither by
    this user nor by the folder's owner — or ``None``. ``atomic_path`` resolves the link itself
    before its rename, so without this check the kernel's rule would never apply to it."""
    cur = os.path.abspath(os.fspath(path))
    todo = list(Path(cur).parts[1:])
    cur = Path(cur).anchor or "/"
    hops = 0
    while todo:
        name = todo.pop(0)
        if name in ("", "."):
            continue
        if name == "..":
            cur = os.path.dirname(cur)
            continue
        nxt = os.path.join(cur, name)
        try:
            st = os.lstat(nxt)
        except OSError:  # missing (created by the write) or not searchable: nothing to follow
            cur = nxt
            continue
        if not stat.S_ISLNK(st.st_mode):
            cur = nxt
            continue
        hops += 1
        try:
            folder = os.stat(cur)
            target = os.readlink(nxt)
        except OSError:
            return None
        if (
            folder.st_mode & stat.S_ISVTX
            and folder.st_mode & stat.S_IWOTH
            and st.st_uid != os.geteuid()
            and st.st_uid != folder.st_uid
        ):
            return nxt
        if hops > 40:  # a loop: the write itself reports it
            return None
        if os.path.isabs(target):
            cur = "/"
        todo[:0] = [p for p in Path(target).parts if p != "/"]
    return None


def resolve_target(path: str | os.PathLike[str]) -> Path:
    """The file a write to ``path`` replaces: ``path`` through its symbolic links, made absolute.

    Raises:
        NotRegularFileError: it exists and is not a regular file (``filename`` is ``path``).
        PlantedLinkError: it leads through a link another user planted in ``/tmp`` or a folder
            like it (:func:`planted_link`).
    """
    if is_fd_link(path):
        raise NotRegularFileError(
            errno.EEXIST,
            "is a file descriptor link (as /dev/stdout), not a file; nothing was written to it",
            os.fspath(path),
        )
    planted = planted_link(path)
    if planted is not None:
        raise PlantedLinkError(
            errno.EACCES,
            f"leads through {planted}, a symbolic link of another user in a sticky "
            "world-writable folder; it is not followed (the kernel's protected_symlinks rule) and "
            "nothing was written",
            os.fspath(path),
        )
    target = Path(os.path.realpath(os.fspath(path)))
    try:  # the path itself, so that the kernel follows /proc's links (/dev/stdout → a pipe)
        st = os.stat(path)
    except FileNotFoundError:
        return target
    except NotADirectoryError:  # a file where a folder is needed: the write names it
        return target
    if not stat.S_ISREG(st.st_mode):
        raise NotRegularFileError(
            errno.EISDIR if stat.S_ISDIR(st.st_mode) else errno.EEXIST,
            f"exists and is {file_kind(st.st_mode)}, not a regular file (nothing was written to it)",
            os.fspath(path),
        )
    return target


def _new_temp(target: Path) -> Path:
    """Create an empty temporary file next to ``target`` (mode 0o666 less the umask)."""
    stem, suffix = target.name, target.suffix if len(target.suffix) <= 16 else ""
    for _ in range(_ATTEMPTS):
        tmp = target.with_name(f".{stem[:_NAME_KEEP]}.{secrets.token_hex(4)}.tmp{suffix}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(errno.EEXIST, "no free temporary file name", os.fspath(target))


def _fsync_path(path: Path, directory: bool = False) -> None:
    """``fsync`` a file (its data) or a folder (a rename in it); a folder's is best effort."""
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:
        if directory:
            return
        raise
    try:
        os.fsync(fd)
    except OSError:
        if not directory:
            raise
    finally:
        os.close(fd)


def _named(exc: OSError, path: str | os.PathLike[str]) -> OSError:
    """``exc`` with ``filename`` set to the user's ``path`` (the same ``OSError`` subclass)."""
    if exc.filename is not None and os.fspath(exc.filename) == os.fspath(path):
        return exc
    code = exc.errno if exc.errno is not None else errno.EIO
    return OSError(code, exc.strerror or str(exc) or os.strerror(code), os.fspath(path))


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write; on a clean exit it replaces ``path`` (module docstring).

    The temporary file exists (empty) when the body starts; the writer may open it, truncate it
    or recreate it. On an exception in the body, or while flushing and renaming, it is removed
    and the exception re-raised (an :class:`OSError` naming ``path``).

    Raises:
        NotRegularFileError: ``path`` exists and is a folder, a device, a FIFO or a socket.
        OSError: the folder cannot be created or written, the disk is full, … (``filename`` is
            ``path``).
    """
    target = resolve_target(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = _new_temp(target)
    except OSError as exc:
        raise _named(exc, path) from exc
    try:
        yield tmp
        _fsync_path(tmp)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, path) from exc
        raise
    _fsync_path(target.parent, directory=True)


@contextlib.contextmanager
def atomic_open(
    path: str | os.PathLike[str], mode: Literal["w", "wb"] = "w", encoding: str = "utf-8", newline: str | None = None
) -> Iterator[IO]:
    """Open a file object that replaces ``path`` when the ``with`` block ends without an error.

    ``mode`` is ``"w"`` (text, ``encoding``, ``newline``) or ``"wb"``; see :func:`atomic_path`.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open: mode must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path) as tmp:
        if mode == "wb":
            with open(tmp, "wb") as fh:
                yield fh
        else:
            with open(tmp, "w", encoding=encoding, newline=newline) as fh:
                yield fh


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring); returns ``Path(path)``.

    Raises:
        NotRegularFileError: ``path`` exists and is not a regular file.
        OSError: the folder cannot be created or written (``filename`` names the path).
    """
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically, encoded as ``encoding``; returns ``Path(path)``."""
    return atomic_write_bytes(path, text.encode(encoding))


def atomic_append_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Append ``text`` to ``path`` (a small log such as ``runs.jsonl``) by rewriting it atomically:
    a failure leaves the old content whole, never a half line. Returns ``Path(path)``."""
    try:
        with open(resolve_target(path), "rb") as fh:
            old = fh.read()
    except FileNotFoundError:
        old = b""
    return atomic_write_bytes(path, old + text.encode(encoding))
