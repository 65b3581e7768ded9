"""Acceptance review of issue 15's floor readers: files written as independent authors would."""

from __future__ import annotations

import numpy as np
import pytest

from beamroute.io.floors import FloorMatrix, read_floor

M = [[0, 12, 7], [14, 0, 3], [6, 3, 0]]


@pytest.mark.parametrize("raw", [
    b"\xef\xbb\xbfname;dock;s1;s2\r\ndock;0;12;7\r\ns1;14;0;3\r\ns2;6;3;0\r\n\r\n\r\n",   # Excel, decimal-comma locale
    b"dock;s1;s2\n0;12;7\n14;0;3\n6;3;0\n",
    b"# seconds, depot first\n0\t12\t7\n14\t0\t3\n6\t3\t0\n",                            # comment line with a comma
])
def test_csv_semicolons_and_comment_first_line(tmp_path, raw):
    path = tmp_path / "times.csv"
    path.write_bytes(raw)
    floor = read_floor(path)
    assert isinstance(floor, FloorMatrix)
    assert np.array_equal(floor.matrix, np.array(M, dtype=float))


def test_csv_semicolons_with_decimal_commas(tmp_path):
    path = tmp_path / "times.csv"
    path.write_text("a;b\n0;2,5\n1,25;0\n")
    floor = read_floor(path)
    assert isinstance(floor, FloorMatrix)
    assert floor.names == ("a", "b")
    assert np.array_equal(floor.matrix, np.array([[0, 2.5], [1.25, 0]]))
