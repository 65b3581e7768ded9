"""Radio maps: a per-BS path-gain grid (:class:`RadioMap`, e.g. a Sionna RT radio map) that replaces
the analytic path loss, and the map as a channel model (:class:`RadioMapChannel`).

Re-exported by :mod:`beamroute.channel` (which draws the fading on top of a map's gains); reading
a map from a file is :mod:`beamroute.formats.radio_map`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .errors import BeamrouteError
from .network import Network

if TYPE_CHECKING:  # typing only: channel imports this module
    from .channel import ChannelParams

__all__ = ["RadioMap", "RadioMapChannel", "RadioMapError"]


class RadioMapError(BeamrouteError, ValueError):
    """A radio map file or array that cannot be used (the field is named)."""


@dataclass(frozen=True, eq=False)
class RadioMap:
    """A per-BS path-gain grid: the mean path gain from each BS over a regular grid of
    points, e.g. a Sionna RT radio map (its axes: ``cell_centers`` ``[ny, nx, 2]`` metres,
    ``path_gain`` ``[num_bs, ny, nx]`` linear). Where given it replaces the analytic LoS / NLoS
    path loss: the gain of a link BS b → point p is the grid's, interpolated linearly in dB
    between the four surrounding cell centres (:class:`scipy.interpolate.RegularGridInterpolator`).

    Attributes:
        cell_centers: ``[ny, nx, 2]``, metres; ``x`` along axis 1, ``y`` along axis 0, each
            strictly monotone and the same in every row / column.
        path_gain: ``[num_bs, ny, nx]``, linear, > 0 (zeros — no coverage — are floored at 1e-30).
        source: the file it was read from (:func:`beamroute.formats.read_radio_map`; ``""`` for arrays given
            in memory), what a solution file records to reproduce a ``rate_aware`` objective with this map.
    """

    cell_centers: np.ndarray
    path_gain: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        cc = np.asarray(self.cell_centers, dtype=float)
        pg = np.asarray(self.path_gain, dtype=float)
        if cc.ndim != 3 or cc.shape[2] != 2 or min(cc.shape[:2]) < 2:
            raise RadioMapError(
                f"radio map field 'cell_centers': expected shape [ny, nx, 2] with ny, nx >= 2, got {list(cc.shape)}"
            )
        if pg.ndim != 3 or pg.shape[1:] != cc.shape[:2] or pg.shape[0] < 1:
            raise RadioMapError(
                f"radio map field 'path_gain': expected shape [num_bs, {cc.shape[0]}, "
                f"{cc.shape[1]}], got {list(pg.shape)}"
            )
        if not (np.all(np.isfinite(cc)) and np.all(np.isfinite(pg))) or np.any(pg < 0):
            raise RadioMapError("radio map: 'cell_centers' and 'path_gain' must be finite, the gains >= 0 (linear)")
        if np.any(pg > 1):
            raise RadioMapError(
                f"radio map field 'path_gain': a linear path gain is at most 1 (a passive channel "
                f"adds no power), got {float(pg.max()):.6g}; give gains in [0, 1], not dB"
            )
        if np.any(np.abs(cc) > 1e15):
            raise RadioMapError("radio map field 'cell_centers': coordinates beyond ±1e15 m; give metres on the floor")
        x, y = cc[0, :, 0], cc[:, 0, 1]
        if not (np.allclose(cc[..., 0], x[None, :]) and np.allclose(cc[..., 1], y[:, None])):
            raise RadioMapError(
                "radio map field 'cell_centers': not a regular grid (x must vary along axis 1 "
                "only, y along axis 0 only)"
            )
        for name, v in (("x", x), ("y", y)):
            if not (np.all(np.diff(v) > 0) or np.all(np.diff(v) < 0)):
                raise RadioMapError(f"radio map field 'cell_centers': the {name} coordinates must be strictly monotone")
        object.__setattr__(self, "cell_centers", cc)
        object.__setattr__(self, "path_gain", np.maximum(pg, 1e-30))

    @property
    def num_bs(self) -> int:
        return int(self.path_gain.shape[0])

    def gain(self, xy: ArrayLike, network: Network | None = None) -> np.ndarray:
        """``[num_bs, n]`` linear: the path gain from every BS to the points ``xy`` (``[n, 2]`` m).

        Raises:
            RadioMapError: a point outside the grid, or ``network`` with another number of BSs.
        """
        from scipy.interpolate import RegularGridInterpolator  # lazy: scipy only with a radio map

        if network is not None and network.n_bs != self.num_bs:
            raise RadioMapError(f"radio map: {self.num_bs} BS layer(s) but the network has {network.n_bs} BSs")
        pts = np.atleast_2d(np.asarray(xy, dtype=float)).reshape(-1, 2)
        x, y = self.cell_centers[0, :, 0], self.cell_centers[:, 0, 1]
        xs, ys = (x, slice(None)) if x[1] > x[0] else (x[::-1], slice(None, None, -1))
        yv, ysl = (y, slice(None)) if y[1] > y[0] else (y[::-1], slice(None, None, -1))
        grid = np.log10(self.path_gain)[:, ysl, :][:, :, ys]
        out = np.empty((self.num_bs, len(pts)))
        inside = (
            (pts[:, 0] >= xs[0] - 1e-9)
            & (pts[:, 0] <= xs[-1] + 1e-9)
            & (pts[:, 1] >= yv[0] - 1e-9)
            & (pts[:, 1] <= yv[-1] + 1e-9)
        )
        if not np.all(inside):
            k = int(np.flatnonzero(~inside)[0])
            raise RadioMapError(
                f"radio map: point {pts[k].tolist()} (node {k + 1}) lies outside the map's grid "
                f"x [{xs[0]:g}, {xs[-1]:g}] m, y [{yv[0]:g}, {yv[-1]:g}] m; extend the map"
            )
        q = np.stack([np.clip(pts[:, 1], yv[0], yv[-1]), np.clip(pts[:, 0], xs[0], xs[-1])], axis=1)
        for b in range(self.num_bs):
            out[b] = RegularGridInterpolator((yv, xs), grid[b], method="linear")(q)
        return np.power(10.0, out)


@dataclass(frozen=True, eq=False)
class RadioMapChannel:
    """A radio map as a channel model (:class:`~beamroute.channel_models.ChannelModel`): the
    link gains are the map's (:meth:`RadioMap.gain`), which already hold blockage, so every link
    counts as LoS (Nakagami m of LoS, no shadowing). It draws as ``evaluate(radio_map=…)`` does
    (one uniform per link, unused, then the fading: the same stream), so both give the same
    numbers. ``path_loss_db`` and ``p_los`` of a distance have no meaning for a map: the loss
    depends on where, not how far (:meth:`mean_gains`)."""

    radio_map: RadioMap
    name: str = "radio-map"

    def _gain(self, bs_xy: np.ndarray, xy: np.ndarray) -> np.ndarray:
        if len(bs_xy) != self.radio_map.num_bs:
            raise RadioMapError(f"radio map: {self.radio_map.num_bs} BS layer(s) but the network has {len(bs_xy)} BSs")
        return self.radio_map.gain(xy)

    def path_loss_db(self, d3d_m: ArrayLike, los: ArrayLike) -> np.ndarray:
        raise RadioMapError("radio map: the path loss depends on the position, not the distance; use mean_gains")

    def p_los(self, d2d_m: ArrayLike) -> np.ndarray:
        return np.ones(np.shape(d2d_m))

    def shadow_sigma_db(self, los: ArrayLike) -> np.ndarray:
        return np.zeros(np.shape(los))

    def fading_m(self, los: ArrayLike, params: ChannelParams) -> np.ndarray:
        return np.full(np.shape(los), params.nakagami_los)

    def mean_gains(self, bs_xy: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        g = self._gain(bs_xy, xy)
        return np.ones_like(g), g, g

    def draw_links(self, bs_xy: np.ndarray, xy: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        g = self._gain(bs_xy, xy)
        rng.random(g.shape)  # the LoS uniforms of the analytic model: the same stream as radio_map=
        return np.ones(g.shape, dtype=bool), g
