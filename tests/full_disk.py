"""A file object that fails part-way as a full disk or a lost permission does (the atomic-write
tests of tests/formats/test_atomic.py and tests/cli/test_outputs.py)."""

from __future__ import annotations


class FullDisk:
    """Wraps an open file: takes ``room`` bytes, then writes what fits and raises ``error``."""

    def __init__(self, fh, room: int, error: BaseException):
        self.fh, self.room, self.error = fh, room, error

    def write(self, data):
        if len(data) > self.room:
            self.fh.write(data[: self.room])
            self.fh.flush()
            raise self.error
        self.room -= len(data)
        return self.fh.write(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()

    def __getattr__(self, name):
        return getattr(self.fh, name)
