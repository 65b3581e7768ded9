"""The downlink channel model: antenna gains, path loss, LoS draw, fading, SINR, rate (SPEC §6).

Paper equations: directivity gain (gain_beam), LoS/NLoS path loss (path_loss), SINR (sinr)
and rate (rate). Values the paper leaves open are parameters of :class:`ChannelParams`:
the Nakagami m (3 LoS, 2 NLoS), the receiver noise figure (0 dB) and the interference
mode (``"all"`` physical default, ``"paired_only"`` the paper's simplification).

This module knows the :class:`~beamroute.network.Network` and positions, never a solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .network import Network
from .units import SPEED_OF_LIGHT_MPS, db_to_lin, dbm_to_watt

__all__ = [
    "ChannelParams",
    "ChannelDraw",
    "main_lobe_gain",
    "path_gain_ref",
    "los_probability",
    "path_loss",
    "mean_path_loss",
    "draw_channel",
    "INTERFERENCE_MODES",
]

INTERFERENCE_MODES = ("all", "paired_only")


def main_lobe_gain(beams: int, side_gain: float = 0.1) -> float:
    """Main-lobe gain ``Gm = (2π − (2π − θ)·Gs)/θ`` with ``θ = 2π/M`` (paper eq. gain_beam).

    10.9 for M = 12 and Gs = 0.1 (paper Table I).
    """
    theta = 2.0 * math.pi / beams
    return (2.0 * math.pi - (2.0 * math.pi - theta) * side_gain) / theta


@dataclass(frozen=True)
class ChannelParams:
    """Parameters of the channel model (paper Table I; SPEC §6 for what the paper omits).

    Attributes:
        carrier_hz: carrier frequency f_c, Hz (28 GHz).
        bandwidth_hz: bandwidth W, Hz (100 MHz).
        power_dbm: transmit power per BS, dBm (20), split equally over its active beams.
        noise_dbm_hz: noise power spectral density N0, dBm/Hz (−174).
        noise_figure_db: receiver noise figure, dB (0: the paper gives none).
        side_gain: side-lobe gain Gs (0.1); the main-lobe gain follows from M.
        los_scale_m: 1/β of the LoS probability ``exp(−D/141.4)``, metres.
        alpha_los, alpha_nlos: path-loss exponents (2, 4).
        nakagami_los, nakagami_nlos: Nakagami m (3, 2; ours, the paper gives none).
        draws: number of small-scale fading draws averaged per link.
        interference: ``"all"`` (every concurrently active BS, Gm inside its active beam
            sector and Gs outside) or ``"paired_only"`` (only the BS whose active beam is the
            mutually interfering partner of the serving beam, with gain Gm, as the paper).
    """

    carrier_hz: float = 28e9
    bandwidth_hz: float = 100e6
    power_dbm: float = 20.0
    noise_dbm_hz: float = -174.0
    noise_figure_db: float = 0.0
    side_gain: float = 0.1
    los_scale_m: float = 141.4
    alpha_los: float = 2.0
    alpha_nlos: float = 4.0
    nakagami_los: float = 3.0
    nakagami_nlos: float = 2.0
    draws: int = 64
    interference: str = "all"

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "interference":
                if v not in INTERFERENCE_MODES:
                    raise ValueError(
                        f"channel field 'interference': unknown mode {v!r}; use one of {INTERFERENCE_MODES}"
                    )
            elif not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"channel field '{f.name}': must be a finite number, got {v!r}")
        for name in ("carrier_hz", "bandwidth_hz", "los_scale_m", "nakagami_los", "nakagami_nlos"):
            if getattr(self, name) <= 0:
                raise ValueError(f"channel field '{name}': must be positive, got {getattr(self, name)!r}")
        if not 0 <= self.side_gain < 1:
            raise ValueError(f"channel field 'side_gain': must be in [0, 1), got {self.side_gain!r}")
        if int(self.draws) != self.draws or self.draws < 1:
            raise ValueError(f"channel field 'draws': must be a whole number ≥ 1, got {self.draws!r}")

    def with_(self, **changes: Any) -> ChannelParams:
        """A copy with some fields changed."""
        return replace(self, **changes)

    @property
    def power_w(self) -> float:
        """Transmit power per BS, watts."""
        return float(dbm_to_watt(self.power_dbm))

    @property
    def noise_w(self) -> float:
        """Noise power ``N0·W`` times the noise figure, watts."""
        return float(dbm_to_watt(self.noise_dbm_hz) * self.bandwidth_hz * db_to_lin(self.noise_figure_db))


def path_gain_ref(params: ChannelParams) -> float:
    """Reference path gain at 1 m, ``κ = (c / (4π f_c))²`` (paper Table I)."""
    return (SPEED_OF_LIGHT_MPS / (4.0 * math.pi * params.carrier_hz)) ** 2


def los_probability(distance_m: ArrayLike, params: ChannelParams) -> np.ndarray:
    """LoS probability ``p_L(D) = exp(−D / 141.4 m)`` (paper eq. path_loss)."""
    return np.exp(-np.asarray(distance_m, dtype=float) / params.los_scale_m)


def path_loss(distance_m: ArrayLike, los: ArrayLike, params: ChannelParams) -> np.ndarray:
    """Path gain ``κ D^−α`` (linear, ≤ 1), α = α_L on LoS links and α_N otherwise.

    Distances below 1 m are clamped to 1 m (the reference distance), so the gain never
    exceeds κ.
    """
    d = np.maximum(np.asarray(distance_m, dtype=float), 1.0)
    alpha = np.where(np.asarray(los, dtype=bool), params.alpha_los, params.alpha_nlos)
    return path_gain_ref(params) * d ** (-alpha)


def mean_path_loss(distance_m: ArrayLike, params: ChannelParams) -> np.ndarray:
    """Path gain averaged over the LoS state: ``p_L·κD^−α_L + (1 − p_L)·κD^−α_N``."""
    p = los_probability(distance_m, params)
    return p * path_loss(distance_m, True, params) + (1 - p) * path_loss(distance_m, False, params)


@dataclass(frozen=True)
class ChannelDraw:
    """One Monte-Carlo channel realisation for every BS–node link.

    Attributes:
        gain: ``[draws, B, n]``, linear — path gain times fading power ``κD^−α·|h|²`` of the
            link from BS b to visit node i (index i − 1).
        los: ``[B, n]`` bool — the LoS state, drawn once per link.
    """

    gain: np.ndarray
    los: np.ndarray


def draw_channel(
    network: Network, xy: ArrayLike, params: ChannelParams, rng: np.random.Generator
) -> ChannelDraw:
    """Draw LoS states and Nakagami fading for every BS–node link.

    The LoS state is drawn once per link with probability ``exp(−D/141.4)``; the fading power
    ``|h|²`` is Gamma(m, 1/m) (unit mean) with m = 3 on LoS and 2 on NLoS links, ``draws``
    times per link. The draw depends only on the network, the node positions and ``rng``,
    never on a plan, so two plans of one instance meet the same channel (common random
    numbers).

    Args:
        xy: ``[n, 2]``, metres — visit-node positions.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    dist = np.linalg.norm(network.bs_xy[:, None, :] - xy[None, :, :], axis=-1)  # [B, n]
    los = rng.random(dist.shape) < los_probability(dist, params)
    shape = np.where(los, params.nakagami_los, params.nakagami_nlos)
    fading = rng.gamma(shape, 1.0 / shape, size=(int(params.draws),) + dist.shape)
    gain = path_loss(dist, los, params)[None, :, :] * fading
    return ChannelDraw(gain=gain, los=los)
