"""The mmWave network: hexagonal cells, base stations, beams, collision area (SPEC §1).

Geometry conventions (SPEC §1; the paper leaves them open):

* Cells are regular hexagons of side ``l`` (metres) with a base station (BS) at the centre.
  The hexagons are "pointy-topped": their vertices lie at azimuths 30° + k·60° from the BS,
  so neighbouring BSs are ``sqrt(3)·l`` apart in the directions k·60° (k = 0..5).
  A point belongs to the cell of its nearest BS (the hexagon is that BS's Voronoi region).
* Beam ``m`` of a BS covers the azimuths ``[m·360/M, (m+1)·360/M)`` measured at the BS,
  counter-clockwise from the x axis.
* For every pair of adjacent cells ``b, b'`` with shared edge ``PQ`` the *collision area*
  holds the triangles ``(BS_b, P, Q)`` and ``(BS_b', P, Q)``; the beam of ``b`` at angular
  offset δ from ``BS_b→P`` and the beam of ``b'`` at the same offset from ``BS_b'→P`` form a
  *mutually interfering pair* (paper Fig. 1a: mirror images in the shared edge).

Array shapes and units are given as ``[shape], unit`` in the docstrings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from .checks import positive, whole
from .errors import NamedFieldError

__all__ = [
    "Network",
    "NetworkError",
    "three_cell",
    "hex_grid",
    "from_positions",
    "SQRT3",
]

SQRT3 = math.sqrt(3.0)
_TWO_PI = 2.0 * math.pi
#: Relative tolerance used to decide that two BSs are neighbours (distance sqrt(3)·l).
_ADJ_RTOL = 1e-3
#: The most beams per base station and rings of a hexagonal grid a network may have.
MAX_BEAMS = 3600
MAX_RINGS = 30
#: Beam overlaps narrower than this fraction of a beam width are rounding slivers.
_SLIVER = 0.01


class NetworkError(NamedFieldError):
    """An invalid network description: ``field`` names the field (``cell_side_m``), ``reason``
    the problem (``network field 'cell_side_m': …``); with an empty field ``network: reason``."""

    label = "network"

    def render(self) -> str:
        return super().render() if self.field else f"network: {self.reason}"


def _wrap_2pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``[0, 2π)``."""
    return np.mod(a, _TWO_PI)


@dataclass(frozen=True, eq=False)
class Network:
    """A set of hexagonal mmWave cells with one M-beam BS at each centre.

    Build one with :func:`three_cell`, :func:`hex_grid` or :func:`from_positions`.

    Attributes:
        bs_xy: ``[B, 2]``, metres — BS (cell centre) positions.
        cell_side: hexagon side ``l``, metres (also the centre-to-vertex distance).
        beams: number of beams ``M`` per BS.
        layout: ``"three_cell"``, ``"hex_grid"`` or ``"explicit"``.
        rings: the number of rings for ``hex_grid``, else ``None``.
        junction: ``[2]``, metres — the default depot (a cell vertex).
    """

    bs_xy: np.ndarray
    cell_side: float
    beams: int
    layout: str = "explicit"
    rings: int | None = None
    junction: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        bs = np.array(self.bs_xy, dtype=float)
        if bs.ndim != 2 or bs.shape[1] != 2 or bs.shape[0] < 1:
            raise NetworkError("base_stations_xy_m", "expected a non-empty list of [x, y] pairs")
        if not np.all(np.isfinite(bs)):
            raise NetworkError("base_stations_xy_m", "coordinates must be finite numbers")
        l = positive(self.cell_side, "cell_side_m", "number of metres", error=NetworkError)
        whole(self.beams, "beams", lo=1, hi=MAX_BEAMS, of="beams", integral_floats=True, error=NetworkError)
        if len(bs) > 1:
            d = np.linalg.norm(bs[:, None, :] - bs[None, :, :], axis=-1)
            np.fill_diagonal(d, np.inf)
            if d.min() < SQRT3 * l * (1 - _ADJ_RTOL):
                raise NetworkError(
                    "base_stations_xy_m",
                    "two base stations are closer than "
                    f"sqrt(3)·cell_side = {SQRT3 * l:.3f} m, so their hexagonal cells would overlap",
                )
        bs.setflags(write=False)
        junction = np.array(self.junction, dtype=float).reshape(2)
        junction.setflags(write=False)
        object.__setattr__(self, "bs_xy", bs)
        object.__setattr__(self, "cell_side", l)
        object.__setattr__(self, "beams", int(self.beams))
        object.__setattr__(self, "junction", junction)

    # ------------------------------------------------------------------ basics
    def __repr__(self) -> str:
        return (
            f"Network(layout={self.layout!r}, cells={self.n_bs}, cell_side={self.cell_side:g} m, "
            f"beams={self.beams}, interfering_pairs={len(self.interfering_pairs)})"
        )

    @property
    def n_bs(self) -> int:
        """Number of base stations (= cells) ``B``."""
        return int(self.bs_xy.shape[0])

    @property
    def beam_width(self) -> float:
        """Beam width ``θ = 2π/M``, radians."""
        return _TWO_PI / self.beams

    # ------------------------------------------------------------ serving beam
    def azimuth(self, bs: ArrayLike, xy: ArrayLike) -> np.ndarray:
        """Azimuth of points seen from BSs, radians in ``[0, 2π)``.

        Args:
            bs: ``[N]`` BS indices (or a scalar).
            xy: ``[N, 2]``, metres.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        d = xy - self.bs_xy[np.asarray(bs)]
        return _wrap_2pi(np.arctan2(d[..., 1], d[..., 0]))

    def beam_at(self, azimuth: ArrayLike) -> np.ndarray:
        """Index of the beam whose sector holds an azimuth (radians)."""
        az = np.asarray(azimuth, dtype=float)
        # A tiny nudge keeps points that sit exactly on a boundary (computed with rounding
        # error) in the beam the SPEC's half-open interval gives them.
        return np.floor(_wrap_2pi(az) / self.beam_width + 1e-9).astype(int) % self.beams

    def serving_bs(self, xy: ArrayLike) -> np.ndarray:
        """``[N]`` index of the nearest BS (the cell that owns each point)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        d2 = ((xy[:, None, :] - self.bs_xy[None, :, :]) ** 2).sum(-1)
        return np.argmin(d2, axis=1)

    def serve(self, xy: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Serving BS and beam of each point: two ``[N]`` integer arrays."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        bs = self.serving_bs(xy)
        return bs, self.beam_at(self.azimuth(bs, xy))

    # ------------------------------------------------------------------ cells
    def hexagon(self, b: int) -> np.ndarray:
        """``[6, 2]``, metres: the vertices of cell ``b`` (azimuths 30°, 90°, …, 330°)."""
        ang = np.deg2rad(30.0 + 60.0 * np.arange(6))
        return self.bs_xy[b] + self.cell_side * np.stack([np.cos(ang), np.sin(ang)], axis=1)

    def in_cells(self, xy: ArrayLike) -> np.ndarray:
        """``[N]`` bool: the point lies inside (or on the border of) some cell."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        b = self.serving_bs(xy)
        d = xy - self.bs_xy[b]
        ang = np.deg2rad(60.0 * np.arange(6))
        normals = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # edge normals
        apothem = self.cell_side * SQRT3 / 2.0
        return np.all(d @ normals.T <= apothem * (1 + 1e-9), axis=1)

    @cached_property
    def adjacent(self) -> tuple[tuple[int, int, np.ndarray, np.ndarray], ...]:
        """Adjacent cell pairs ``(b, b', P, Q)`` with ``b < b'`` and shared edge ``PQ``."""
        out = []
        l = self.cell_side
        for b in range(self.n_bs):
            for c in range(b + 1, self.n_bs):
                v = self.bs_xy[c] - self.bs_xy[b]
                dist = float(np.hypot(*v))
                if abs(dist - SQRT3 * l) <= _ADJ_RTOL * SQRT3 * l:
                    mid = (self.bs_xy[b] + self.bs_xy[c]) / 2.0
                    perp = np.array([-v[1], v[0]]) / dist
                    p, q = mid + perp * l / 2.0, mid - perp * l / 2.0
                    for arr in (p, q):
                        arr.setflags(write=False)
                    out.append((b, c, p, q))
        return tuple(out)

    @cached_property
    def collision_triangles(self) -> np.ndarray:
        """``[T, 3, 2]``, metres: triangles (BS, P, Q) whose union is the collision area."""
        tris = []
        for b, c, p, q in self.adjacent:
            tris.append([self.bs_xy[b], p, q])
            tris.append([self.bs_xy[c], p, q])
        arr = np.array(tris, dtype=float).reshape(-1, 3, 2)
        arr.setflags(write=False)
        return arr

    def in_collision_area(self, xy: ArrayLike) -> np.ndarray:
        """``[N]`` bool: the point lies in (or on the border of) the collision area."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        tri = self.collision_triangles
        if len(tri) == 0:
            return np.zeros(len(xy), dtype=bool)
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]  # [T, 2]

        def cross(o, u, p):  # z of (u - o) x (p - o), broadcast [N, T]
            return (u[None, :, 0] - o[None, :, 0]) * (p[:, None, 1] - o[None, :, 1]) - (
                u[None, :, 1] - o[None, :, 1]
            ) * (p[:, None, 0] - o[None, :, 0])

        eps = 1e-9 * self.cell_side**2
        d1, d2, d3 = cross(a, b, xy), cross(b, c, xy), cross(c, a, xy)
        has_neg = (d1 < -eps) | (d2 < -eps) | (d3 < -eps)
        has_pos = (d1 > eps) | (d2 > eps) | (d3 > eps)
        return np.any(~(has_neg & has_pos), axis=1)

    # --------------------------------------------------- interfering beam pairs
    @cached_property
    def interfering_pairs(self) -> frozenset[tuple[tuple[int, int], tuple[int, int]]]:
        """Mutually interfering beam pairs ``((b, m), (b', m'))`` with ``b < b'`` (SPEC §1).

        Across the shared edge PQ, the beam of ``b`` at angular offset δ ∈ [0°, 60°] from
        ``BS_b→P`` pairs with the beam of ``b'`` at the same offset from ``BS_b'→P``. The
        offset range is cut at every beam boundary of either BS, so any M works; with
        M = 12 each edge gives exactly 2 pairs (paper: 6 pairs for three cells). Overlaps
        narrower than 1 % of a beam are ignored: they come from BS coordinates given to a few
        decimals (86.6 m for sqrt(3)·50 m), not from the geometry.
        """
        pairs: set[tuple[tuple[int, int], tuple[int, int]]] = set()
        width = self.beam_width
        for b, c, p, q in self.adjacent:
            sides = []
            for s in (b, c):
                a_p = float(self.azimuth(s, p)[0])
                a_q = float(self.azimuth(s, q)[0])
                sweep = (a_q - a_p + math.pi) % _TWO_PI - math.pi  # signed, ±60°
                sides.append((a_p, math.copysign(1.0, sweep), abs(sweep)))
            span = min(sides[0][2], sides[1][2])
            cuts = {0.0, span}
            for a_p, sign, _ in sides:
                # offsets δ where a_p + sign·δ crosses a multiple of the beam width
                k0 = math.floor((a_p - sign * 0.0) / width) - 2
                for k in range(k0, k0 + int(span / width) + 5):
                    delta = sign * (k * width - a_p)
                    if 1e-12 < delta < span - 1e-12:
                        cuts.add(delta)
            cuts_sorted = sorted(cuts)
            for lo, hi in zip(cuts_sorted[:-1], cuts_sorted[1:]):
                if hi - lo <= _SLIVER * width:
                    continue  # a sliver from rounded BS coordinates, not a real beam overlap
                mid = (lo + hi) / 2.0
                m_b = int(self.beam_at(sides[0][0] + sides[0][1] * mid))
                m_c = int(self.beam_at(sides[1][0] + sides[1][1] * mid))
                pairs.add(((b, m_b), (c, m_c)))
        return frozenset(pairs)

    @cached_property
    def pair_table(self) -> np.ndarray:
        """``[B·M, B·M]`` bool: ``True`` where beam codes ``b·M + m`` form an interfering pair.

        Read-only; index it with :meth:`beam_code`.
        """
        size = self.n_bs * self.beams
        table = np.zeros((size, size), dtype=bool)
        for (b1, m1), (b2, m2) in self.interfering_pairs:
            table[b1 * self.beams + m1, b2 * self.beams + m2] = True
            table[b2 * self.beams + m2, b1 * self.beams + m1] = True
        table.setflags(write=False)
        return table

    def beam_code(self, bs: ArrayLike, beam: ArrayLike) -> np.ndarray:
        """One integer per (BS, beam): ``bs·M + beam`` (the index of :attr:`pair_table`)."""
        return np.asarray(bs) * self.beams + np.asarray(beam)

    def beams_seen_from_all(self, xy: ArrayLike) -> np.ndarray:
        """``[N, B]`` int: the beam of every BS whose sector holds each point."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        d = xy[:, None, :] - self.bs_xy[None, :, :]
        return self.beam_at(np.arctan2(d[..., 1], d[..., 0]))

    # ---------------------------------------------------------------- sampling
    def sample_collision_area(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``[n, 2]``, metres: points uniform over the collision area (scenario A)."""
        tri = self.collision_triangles
        if len(tri) == 0:
            raise NetworkError("", "a single cell has no collision area; scenario A needs two or more cells")
        return _uniform_in_triangles(rng, tri, n)

    def sample_cells(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``[n, 2]``, metres: points uniform over all cells (scenario B)."""
        # Each hexagon is six equal triangles (BS, vertex k, vertex k+1).
        tris = []
        for b in range(self.n_bs):
            hexa = self.hexagon(b)
            for k in range(6):
                tris.append([self.bs_xy[b], hexa[k], hexa[(k + 1) % 6]])
        return _uniform_in_triangles(rng, np.array(tris), n)


def _uniform_in_triangles(rng: np.random.Generator, tri: np.ndarray, n: int) -> np.ndarray:
    """Uniform points over a union of equal-area, interior-disjoint triangles ``[T, 3, 2]``."""
    k = rng.integers(0, len(tri), size=n)
    u = rng.random((n, 2))
    flip = u.sum(axis=1) > 1.0
    u[flip] = 1.0 - u[flip]
    a, b, c = tri[k, 0], tri[k, 1], tri[k, 2]
    return a + u[:, :1] * (b - a) + u[:, 1:] * (c - a)


def three_cell(cell_side: float = 50.0, beams: int = 12) -> Network:
    """The paper's layout: three cells sharing the vertex ``J = (0, 0)``.

    BS centres lie at distance ``l`` from ``J`` at azimuths 90°, 210° and 330° (BS 0, 1, 2);
    the shared edges run from ``J`` towards 30°, 150° and 270°. The depot is ``J``.
    """
    ang = np.deg2rad([90.0, 210.0, 330.0])
    bs = cell_side * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return Network(bs, cell_side, beams, layout="three_cell", rings=None, junction=np.zeros(2))


def hex_grid(rings: int, cell_side: float = 50.0, beams: int = 12) -> Network:
    """A hexagonal grid of ``1 + 3R(R+1)`` cells around a central cell at the origin.

    The default depot (``junction``) is the bottom vertex ``(0, -l)`` of the central cell, a
    junction of three cells when ``R ≥ 1``.
    """
    rings = whole(rings, "rings", lo=0, hi=MAX_RINGS, integral_floats=True, error=NetworkError)
    d = SQRT3 * cell_side
    # axial lattice basis: neighbours at azimuths 0° and 60°
    e1 = np.array([d, 0.0])
    e2 = np.array([d / 2.0, d * SQRT3 / 2.0])
    pts = []
    for q in range(-rings, rings + 1):
        for r in range(max(-rings, -q - rings), min(rings, -q + rings) + 1):
            pts.append(q * e1 + r * e2)
    pts.sort(key=lambda p: (round(float(np.hypot(*p)), 6), round(math.atan2(p[1], p[0]) % _TWO_PI, 6)))
    return Network(
        np.array(pts), cell_side, beams, layout="hex_grid", rings=rings, junction=np.array([0.0, -cell_side])
    )


def from_positions(
    bs_xy: ArrayLike, cell_side: float = 50.0, beams: int = 12, junction: ArrayLike | None = None
) -> Network:
    """A network from explicit BS positions ``[B, 2]`` (metres).

    Cells are still regular hexagons of side ``cell_side`` in the orientation of SPEC §1;
    BSs ``sqrt(3)·l`` apart are neighbours. ``junction`` (default: the first BS's bottom
    vertex) is the default depot.
    """
    bs = np.asarray(bs_xy, dtype=float)
    if junction is None:
        if bs.ndim != 2 or bs.shape[-1] != 2 or len(bs) == 0:
            raise NetworkError("base_stations_xy_m", "expected a non-empty list of [x, y] pairs")
        junction = bs[0] + np.array([0.0, -float(cell_side)])
    return Network(bs, cell_side, beams, layout="explicit", rings=None, junction=np.asarray(junction))
