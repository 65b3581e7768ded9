"""beamroute.formats.atomic: a write is whole or absent, never over a device, modes from the umask
(item 4)."""

import errno
import os
import stat
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamroute.formats import atomic
from beamroute.formats.atomic import (
    NotRegularFileError,
    atomic_append_text,
    atomic_open,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    resolve_target,
)
from conftest import examples
from full_disk import FullDisk


@pytest.fixture
def umask():
    """Set the process umask for one test (restored afterwards)."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda m: os.umask(m)
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _device(tmp_path: Path) -> Path:
    """A character device like /dev/null, made in tmp_path (needs root), so that a failing test
    never writes over the real one."""
    if os.geteuid() != 0:
        pytest.skip("making a device node needs root")
    dev = tmp_path / "null"
    os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    return dev


def test_write_and_replace(tmp_path):
    p = tmp_path / "sub" / "deeper" / "a.json"
    assert atomic_write_text(p, "one") == p  # missing folders are created (docs/formats.md)
    assert p.read_text() == "one"
    atomic_write_bytes(p, b"two")
    assert p.read_bytes() == b"two"
    assert sorted(os.listdir(p.parent)) == ["a.json"]  # no temporary file left


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664), (0o000, 0o666)])
def test_mode_follows_umask(tmp_path, umask, mask, mode):
    umask(mask)
    p = tmp_path / "a.csv"
    atomic_write_text(p, "x")
    assert _mode(p) == mode
    with atomic_path(tmp_path / "b.mp4") as tmp:  # a writer given the path
        tmp.write_bytes(b"y")
    assert _mode(tmp_path / "b.mp4") == mode
    p.chmod(0o600)  # an existing file is replaced: the new one follows the umask again
    atomic_write_text(p, "z")
    assert _mode(p) == mode


def test_temp_file_keeps_suffix_and_folder(tmp_path):
    with atomic_path(tmp_path / "movie.MP4") as tmp:
        assert tmp.parent == tmp_path.resolve()
        assert tmp.suffix == ".MP4" and tmp.name.startswith(".movie.MP4.")
        assert tmp.exists() and tmp.stat().st_size == 0
        tmp.unlink()  # a writer may recreate the file itself
        tmp.write_bytes(b"data")
    assert (tmp_path / "movie.MP4").read_bytes() == b"data"
    assert os.listdir(tmp_path) == ["movie.MP4"]


def test_long_name_fits(tmp_path):
    p = tmp_path / ("n" * 250 + ".json")
    atomic_write_text(p, "x")
    assert p.read_text() == "x"


def test_symlink_is_followed_not_replaced(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


@pytest.mark.parametrize("kind", ["folder", "fifo", "device"])
def test_non_regular_target_refused(tmp_path, kind):
    if kind == "folder":
        target = tmp_path / "d"
        target.mkdir()
    elif kind == "fifo":
        target = tmp_path / "f"
        os.mkfifo(target)
    else:
        target = _device(tmp_path)
    before = os.stat(target)
    with pytest.raises(NotRegularFileError) as info:
        atomic_write_text(target, "x")  # a FIFO would block an open(): it must not be opened
    assert info.value.filename == str(target) and "not a regular file" in info.value.strerror
    after = os.stat(target)
    assert (after.st_ino, after.st_mode, after.st_rdev) == (before.st_ino, before.st_mode, before.st_rdev)
    assert sorted(os.listdir(tmp_path)) == [target.name]
    link = tmp_path / "link"  # also through a symbolic link
    link.symlink_to(target)
    with pytest.raises(NotRegularFileError):
        atomic_write_bytes(link, b"x")


def test_dev_null_is_refused_without_writing():
    # only the check: never a write attempt on the real device
    with pytest.raises(NotRegularFileError, match="a device"):
        resolve_target("/dev/null")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


@pytest.mark.parametrize(
    "error",
    [
        OSError(errno.ENOSPC, "No space left on device"),
        PermissionError(errno.EACCES, "Permission denied"),
        KeyboardInterrupt(),
    ],
    ids=["ENOSPC", "EACCES", "Ctrl-C"],
)
def test_failure_mid_write_leaves_old_file_and_no_temp(tmp_path, monkeypatch, error):
    p = tmp_path / "out.json"
    p.write_text("the old, whole file")
    real_open = open
    monkeypatch.setattr(
        atomic, "open", lambda f, mode, **kw: FullDisk(real_open(f, mode, **kw), 10, error), raising=False
    )
    with pytest.raises(type(error)) as info:
        atomic_write_text(p, "x" * 1000)
    if isinstance(error, OSError):
        assert info.value.errno == error.errno and info.value.filename == str(p)  # names the user's path
    assert p.read_text() == "the old, whole file"
    assert os.listdir(tmp_path) == ["out.json"]


def test_failure_without_old_file_leaves_nothing(tmp_path, monkeypatch):
    p = tmp_path / "new.json"

    def no_sync(fd):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(os, "fsync", no_sync)
    with pytest.raises(OSError) as info:
        atomic_write_text(p, "data")
    assert info.value.errno == errno.EIO and info.value.filename == str(p)
    assert os.listdir(tmp_path) == []


def test_failure_at_rename_leaves_nothing(tmp_path, monkeypatch):
    p = tmp_path / "new.json"

    def no_rename(a, b):
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "replace", no_rename)
    with pytest.raises(PermissionError):
        atomic_write_text(p, "data")
    assert os.listdir(tmp_path) == []


def test_writer_exception_leaves_nothing(tmp_path):
    with pytest.raises(ValueError, match="writer"):
        with atomic_open(tmp_path / "x.txt") as fh:
            fh.write("half")
            raise ValueError("writer failed")
    assert os.listdir(tmp_path) == []


def test_missing_folder_under_a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OSError) as info:
        atomic_write_text(tmp_path / "file" / "a.json", "x")
    assert info.value.filename == str(tmp_path / "file" / "a.json")
    assert (tmp_path / "file").read_text() == "x"


def test_append(tmp_path, umask):
    umask(0o077)
    p = tmp_path / "runs.jsonl"
    atomic_append_text(p, "1\n")
    atomic_append_text(p, "2\n")
    assert p.read_text() == "1\n2\n" and _mode(p) == 0o600


def test_open_mode_checked(tmp_path):
    with pytest.raises(ValueError, match="mode"):
        with atomic_open(tmp_path / "x", "a"):  # type: ignore[arg-type]
            pass


@settings(
    max_examples=examples(60),
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(old=st.binary(max_size=300), new=st.binary(max_size=3000), room=st.integers(0, 3000), fail=st.booleans())
def test_whole_or_absent_property(tmp_path_factory, old, new, room, fail):
    """Whatever the data and wherever a write fails, the target holds the old bytes or the new
    ones, and the folder holds nothing else."""
    folder = tmp_path_factory.mktemp("prop")
    p = folder / "f.bin"
    p.write_bytes(old)
    real_open = open
    fails = fail and room < len(new)
    err = OSError(errno.ENOSPC, "No space left on device")
    with pytest.MonkeyPatch.context() as mp:
        if fails:
            mp.setattr(
                atomic, "open", lambda f, mode, **kw: FullDisk(real_open(f, mode, **kw), room, err), raising=False
            )
        try:
            atomic_write_bytes(p, new)
        except OSError:
            assert fails
    assert p.read_bytes() == (old if fails else new)
    assert os.listdir(folder) == ["f.bin"]


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_file_descriptor_links_refused(tmp_path):
    # a descriptor of a file of our own: a regression would replace it, not a real /dev/stdout
    victim = tmp_path / "victim.txt"
    with open(victim, "w") as fh:
        fh.write("mine")
        fh.flush()
        link = tmp_path / "stdout"
        link.symlink_to(f"/proc/self/fd/{fh.fileno()}")
        for p in (link, f"/proc/self/fd/{fh.fileno()}", f"/dev/fd/{fh.fileno()}"):
            with pytest.raises(NotRegularFileError, match="file descriptor"):
                atomic_write_text(p, "x")
    assert victim.read_text() == "mine" and sorted(os.listdir(tmp_path)) == ["stdout", "victim.txt"]
