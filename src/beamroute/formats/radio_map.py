"""Reading a radio map (``docs/formats.md``, "Radio maps"): a NumPy ``.npz`` through the input
guards, member by member.

``np.load`` trusts the file: it opens a FIFO and waits for ever, allocates whatever shape a
7.5 KB header declares (36 GiB) and inflates a deflate bomb before any shape is checked.
:func:`read_radio_map` instead opens the file through
:func:`~beamroute.formats.inputs.open_regular_file` (a regular file, not larger than
:data:`~beamroute.formats.inputs.MAX_INPUT_BYTES`, or refused unread), reads the ``.npy`` header of
``cell_centers`` and ``path_gain`` alone — dtype (real numbers, no objects), shapes
(``[ny, nx, 2]`` and ``[num_bs, ny, nx]``, consistent), the bytes they declare (at most
:data:`MAX_RADIO_MAP_BYTES` together) and the memory to use them — and only then inflates
exactly those bytes. Every error is a :class:`~beamroute.channel.RadioMapError` naming the
array.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.lib import format as npy_format

from ..instance import InstanceError
from ..radio_maps import RadioMap, RadioMapError
from ..resources import MemoryLimitError, require_memory
from .inputs import MAX_INPUT_BYTES, open_regular_file

__all__ = ["read_radio_map", "MAX_RADIO_MAP_BYTES", "RADIO_MAP_COST", "MAX_RADIO_MAP_BS"]

#: the most bytes the two arrays may declare together (the largest input file beamroute reads)
MAX_RADIO_MAP_BYTES = MAX_INPUT_BYTES
#: the most base-station layers (the most base stations an instance may have)
MAX_RADIO_MAP_BS = 5000
#: memory per declared float64 value while the map is built and used (the array, its float
#: copy, the floored gains, their log10 grid): bytes
RADIO_MAP_COST = 4 * 8
_ARRAYS = ("cell_centers", "path_gain")
_KIND = "radio map (.npz with cell_centers and path_gain)"


def _header(zf: zipfile.ZipFile, name: str, path: Path) -> tuple[zipfile.ZipInfo, tuple[int, ...], bool, np.dtype]:
    """The zip entry of array ``name`` and its ``.npy`` header: shape, Fortran order, dtype."""
    try:
        info = zf.getinfo(f"{name}.npy")
    except KeyError:
        missing = [a for a in _ARRAYS if f"{a}.npy" not in zf.namelist()]
        raise RadioMapError(
            f"radio map {path}: missing array(s) {missing}; an .npz needs 'cell_centers' "
            "[ny, nx, 2] and 'path_gain' [num_bs, ny, nx]"
        ) from None
    try:
        with zf.open(info) as fh:
            version = npy_format.read_magic(fh)
            if version == (1, 0):
                shape, fortran, dtype = npy_format.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, fortran, dtype = npy_format.read_array_header_2_0(fh)
            else:
                raise ValueError(f"unsupported .npy version {version}")
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, NotImplementedError, RuntimeError) as exc:
        raise RadioMapError(
            f"radio map field {name!r}: not a NumPy array ({' '.join(str(exc).split())[:100]}); "
            "save it with numpy.savez"
        ) from None
    if dtype.hasobject or dtype.kind not in "fiub":
        raise RadioMapError(f"radio map field {name!r}: an array of {dtype}, expected real numbers (float64)")
    return info, tuple(int(s) for s in shape), bool(fortran), dtype


def _check_shapes(shapes: dict[str, tuple[int, ...]]) -> None:
    cc, pg = shapes["cell_centers"], shapes["path_gain"]
    if len(cc) != 3 or cc[2] != 2 or min(cc[:2]) < 2:
        raise RadioMapError(
            f"radio map field 'cell_centers': expected shape [ny, nx, 2] with ny, nx >= 2, got {list(cc)}"
        )
    if len(pg) != 3 or pg[1:] != cc[:2] or not 1 <= pg[0] <= MAX_RADIO_MAP_BS:
        raise RadioMapError(
            f"radio map field 'path_gain': expected shape [num_bs, {cc[0]}, {cc[1]}] with 1 <= "
            f"num_bs <= {MAX_RADIO_MAP_BS}, got {list(pg)}"
        )


def _read_exactly(fh: IO[bytes], nbytes: int, name: str) -> bytearray:
    """``nbytes`` bytes of ``fh``, inflated no further; fewer is a :class:`RadioMapError`."""
    buf = bytearray(nbytes)
    view = memoryview(buf)
    got = 0
    while got < nbytes:
        n = fh.readinto(view[got : got + (1 << 24)])  # type: ignore[attr-defined]
        if not n:
            raise RadioMapError(
                f"radio map field {name!r}: the array ends early (the file is truncated); save it again"
            )
        got += n
    return buf


def read_radio_map(path: str | Path) -> RadioMap:
    """The :class:`~beamroute.channel.RadioMap` of the ``.npz`` at ``path`` (module docstring).

    Raises:
        RadioMapError: not a regular file, too large, not an ``.npz``, an array missing, of
            the wrong kind or shape, declaring more than the machine can hold, values out of
            range (gains must be in [0, 1]).
    """
    path = Path(path)
    try:
        fh = open_regular_file(path, _KIND)
    except InstanceError as exc:
        raise RadioMapError(f"radio map {path}: {exc.reason}") from None
    with fh:
        try:
            zf = zipfile.ZipFile(fh)
        except (zipfile.BadZipFile, OSError, ValueError, EOFError):
            raise RadioMapError(
                f"radio map {path}: not an .npz file (numpy.savez writes one); give a {_KIND}"
            ) from None
        with zf:
            heads = {name: _header(zf, name, path) for name in _ARRAYS}
            shapes = {name: h[1] for name, h in heads.items()}
            _check_shapes(shapes)
            declared = sum(math.prod(h[1]) * h[3].itemsize for h in heads.values())
            values = sum(math.prod(s) for s in shapes.values())
            if declared > MAX_RADIO_MAP_BYTES:
                raise RadioMapError(
                    f"radio map {path}: its arrays declare {declared / 2**30:.3g} GiB, more than the "
                    f"{MAX_RADIO_MAP_BYTES >> 20} MiB beamroute reads; give a coarser grid"
                )
            try:
                require_memory(values * RADIO_MAP_COST, f"radio map {path} ({values:,} values)", "give a coarser grid")
            except MemoryLimitError as exc:
                raise RadioMapError(str(exc)) from None
            arrays: dict[str, Any] = {}
            for name, (info, shape, fortran, dtype) in heads.items():
                try:
                    with zf.open(info) as member:
                        version = npy_format.read_magic(member)
                        (npy_format.read_array_header_1_0 if version == (1, 0) else npy_format.read_array_header_2_0)(
                            member
                        )
                        raw = _read_exactly(member, math.prod(shape) * dtype.itemsize, name)
                except (OSError, EOFError, zipfile.BadZipFile, ValueError, RuntimeError) as exc:
                    if isinstance(exc, RadioMapError):
                        raise
                    raise RadioMapError(
                        f"radio map field {name!r}: cannot read it ({' '.join(str(exc).split())[:100]}); save it again"
                    ) from None
                arr = np.frombuffer(raw, dtype=dtype).reshape(shape, order="F" if fortran else "C")
                arrays[name] = arr.astype(float)
    return RadioMap(arrays["cell_centers"], arrays["path_gain"], str(path.resolve()))
