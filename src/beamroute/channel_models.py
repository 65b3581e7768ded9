"""Channel models as a plug-in: the paper's and 3GPP TR 38.901 V17.0.0 Indoor Factory (InF).

A :class:`ChannelModel` is the propagation part of the channel: path loss, LoS probability,
shadow fading, the small-scale fading's Nakagami m, and the link gains it implies. The radio
part (power, bandwidth, noise, beam gains, interference rule) stays in
:class:`~beamroute.channel.ChannelParams`. :func:`channel_model` builds one by name:

* ``paper`` — the paper's model (and the default everywhere): path gain ``κ D^−α`` with
  ``κ = (c/4πf_c)²``, α = 2 (LoS) / 4 (NLoS), LoS with probability ``exp(−D/141.4 m)``, no
  shadowing; distances on the floor (2-D).
* ``inf-sl``, ``inf-dl``, ``inf-sh``, ``inf-dh`` — TR 38.901 V17.0.0 (2022-03) InF sub-scenarios
  (sparse / dense clutter, low / high BS): the path loss and shadow fading of Table 7.4.1-1,
  the LoS probability of Table 7.4.2-1 (with the clutter density r, clutter size d_clutter,
  clutter height h_c and the BS and robot heights), the defaults of Table 7.8-7, and the LoS
  state and shadow fading spatially consistent (§7.6.3.1: a Gaussian field over the visit
  nodes, exponential correlation over their distance, per BS) so that nearby stops along a
  route see the same blockage. See ``docs/channels.md`` for the table values.

This module knows positions and numbers, never a network or a plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .errors import BeamrouteError
from .units import SPEED_OF_LIGHT_MPS

if TYPE_CHECKING:  # typing only: channel imports this module
    from .channel import ChannelParams

__all__ = [
    "ChannelModel",
    "ChannelModelError",
    "PaperChannel",
    "InFChannel",
    "CHANNEL_MODELS",
    "INF_DEFAULTS",
    "channel_model",
    "parse_channel",
]

#: The names :func:`channel_model` knows, in the order the CLI lists them.
CHANNEL_MODELS: tuple[str, ...] = ("paper", "inf-sl", "inf-dl", "inf-sh", "inf-dh")


class ChannelModelError(BeamrouteError, ValueError):
    """An unknown channel model or a bad parameter of one (the field is named)."""


@runtime_checkable
class ChannelModel(Protocol):
    """What the evaluation, the weights of ``rate_aware`` and the ``sinr`` conflicts need of a
    propagation model. Arrays broadcast; distances in metres, losses in dB, gains linear."""

    @property
    def name(self) -> str:
        """The model's name (``paper``, ``inf-sl``, …)."""
        ...

    def path_loss_db(self, d3d_m: ArrayLike, los: ArrayLike) -> np.ndarray:
        """Path loss (dB, ≥ 0 for a passive channel) at 3-D distance ``d3d_m`` in LoS state ``los``."""
        ...

    def p_los(self, d2d_m: ArrayLike) -> np.ndarray:
        """LoS probability at 2-D (floor) distance ``d2d_m``."""
        ...

    def shadow_sigma_db(self, los: ArrayLike) -> np.ndarray:
        """Standard deviation of the log-normal shadow fading, dB (0: none)."""
        ...

    def fading_m(self, los: ArrayLike, params: ChannelParams) -> np.ndarray:
        """Nakagami m of the small-scale fading (fading power Gamma(m, 1/m), unit mean)."""
        ...

    def mean_gains(self, bs_xy: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p_los, gain_los, gain_nlos)``, each ``[B, n]``: LoS probability and the linear path
        gain (median: shadowing not applied) of every link from BS b to node i in each state."""
        ...

    def draw_links(self, bs_xy: np.ndarray, xy: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(los, gain)``, each ``[B, n]``: one realisation of every link's LoS state and its
        linear path gain (shadowing included), drawn from ``rng``."""
        ...


def _floor_distance(bs_xy: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """``[B, n]`` metres between every BS and every node on the floor."""
    return np.linalg.norm(np.asarray(bs_xy, dtype=float)[:, None, :] - np.asarray(xy, dtype=float)[None, :, :], axis=-1)


@dataclass(frozen=True)
class PaperChannel:
    """The paper's propagation (SPEC §6): ``κ D^−α``, LoS with probability ``exp(−D/los_scale_m)``.

    Built from a :class:`~beamroute.channel.ChannelParams` (its ``carrier_hz``, ``los_scale_m``,
    ``alpha_los``, ``alpha_nlos``) when no model is given, so the default evaluation is the one
    of before the plug-in, bit for bit.
    """

    carrier_hz: float = 28e9
    los_scale_m: float = 141.4
    alpha_los: float = 2.0
    alpha_nlos: float = 4.0
    name: str = "paper"

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "name":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ChannelModelError(f"channel 'paper' field '{f.name}': must be a finite number, got {v!r}")
        for name in ("carrier_hz", "los_scale_m", "alpha_los", "alpha_nlos"):
            if getattr(self, name) <= 0:
                raise ChannelModelError(
                    f"channel 'paper' field '{name}': must be positive, got {getattr(self, name)!r}"
                )

    @property
    def kappa(self) -> float:
        """Reference path gain at 1 m, ``(c / (4π f_c))²``."""
        return (SPEED_OF_LIGHT_MPS / (4.0 * math.pi * self.carrier_hz)) ** 2

    def path_gain(self, d_m: ArrayLike, los: ArrayLike) -> np.ndarray:
        """Linear path gain ``κ D^−α`` (distances below 1 m clamped to 1 m)."""
        d = np.maximum(np.asarray(d_m, dtype=float), 1.0)
        alpha = np.where(np.asarray(los, dtype=bool), self.alpha_los, self.alpha_nlos)
        return self.kappa * d ** (-alpha)

    def path_loss_db(self, d3d_m: ArrayLike, los: ArrayLike) -> np.ndarray:
        return -10.0 * np.log10(self.path_gain(d3d_m, los))

    def p_los(self, d2d_m: ArrayLike) -> np.ndarray:
        return np.exp(-np.asarray(d2d_m, dtype=float) / self.los_scale_m)

    def shadow_sigma_db(self, los: ArrayLike) -> np.ndarray:
        return np.zeros(np.shape(los))

    def fading_m(self, los: ArrayLike, params: ChannelParams) -> np.ndarray:
        return np.where(np.asarray(los, dtype=bool), params.nakagami_los, params.nakagami_nlos)

    def mean_gains(self, bs_xy: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d = _floor_distance(bs_xy, xy)
        return self.p_los(d), self.path_gain(d, True), self.path_gain(d, False)

    def draw_links(self, bs_xy: np.ndarray, xy: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        d = _floor_distance(bs_xy, xy)
        los = rng.random(d.shape) < self.p_los(d)  # one uniform per link, as before the plug-in
        return los, self.path_gain(d, los)


#: TR 38.901 V17.0.0 Table 7.8-7 (InF calibration): per sub-scenario, the clutter density r,
#: clutter size d_clutter (m), clutter height h_c (m) and BS height (m); robot (UT) height 1.5 m,
#: carrier 28 GHz (the table's mmWave carrier, the paper's).
INF_DEFAULTS: dict[str, dict[str, float]] = {
    "inf-sl": {"clutter_density": 0.2, "clutter_size_m": 10.0, "clutter_height_m": 2.0, "bs_height_m": 1.5},
    "inf-dl": {"clutter_density": 0.6, "clutter_size_m": 2.0, "clutter_height_m": 6.0, "bs_height_m": 1.5},
    "inf-sh": {"clutter_density": 0.2, "clutter_size_m": 10.0, "clutter_height_m": 2.0, "bs_height_m": 8.0},
    "inf-dh": {"clutter_density": 0.6, "clutter_size_m": 2.0, "clutter_height_m": 6.0, "bs_height_m": 8.0},
}

#: Table 7.4.1-1: NLOS path loss ``PL' = a + b·log10(d3D) + c·log10(fc)`` and σ_SF (dB) per
#: sub-scenario; LOS ``31.84 + 21.50·log10(d3D) + 19.00·log10(fc)``, σ_SF 4.3 dB.
_INF_NLOS: dict[str, tuple[float, float, float, float]] = {
    "inf-sl": (33.0, 25.5, 20.0, 5.7),
    "inf-dl": (18.6, 35.7, 20.0, 7.2),
    "inf-sh": (32.4, 23.0, 20.0, 5.9),
    "inf-dh": (33.63, 21.9, 20.0, 4.0),
}
_INF_LOS = (31.84, 21.50, 19.00, 4.3)
#: §7.6.3.1, Table 7.6.3.1-2 (InF): LoS state correlation distance d_clutter / 2; Table 7.5-6
#: Part-3 (InF): shadow fading correlation distance 10 m (LOS and NLOS).
_INF_SF_CORR_M = 10.0


@dataclass(frozen=True)
class InFChannel:
    """A TR 38.901 V17.0.0 Indoor Factory sub-scenario (``inf-sl``, ``inf-dl``, ``inf-sh``, ``inf-dh``).

    Attributes:
        name: the sub-scenario.
        carrier_ghz: carrier f_c, GHz (the standard covers 0.5–100 GHz).
        clutter_density: r, the fraction of the floor covered by clutter, in (0, 1).
        clutter_size_m: d_clutter, metres.
        clutter_height_m: h_c, metres.
        bs_height_m, robot_height_m: antenna heights, metres (robot = the standard's UT).
        spatially_consistent: LoS state and shadow fading correlated over the nodes'
            distances (§7.6.3.1); ``False``: independent per link.
    """

    name: str
    carrier_ghz: float = 28.0
    clutter_density: float = 0.2
    clutter_size_m: float = 10.0
    clutter_height_m: float = 2.0
    bs_height_m: float = 1.5
    robot_height_m: float = 1.5
    spatially_consistent: bool = True

    def __post_init__(self) -> None:
        if self.name not in _INF_NLOS:
            raise ChannelModelError(
                f"channel: unknown InF sub-scenario {self.name!r}; use one of {', '.join(_INF_NLOS)}"
            )
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("name", "spatially_consistent"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ChannelModelError(
                    f"channel '{self.name}' parameter '{f.name}': must be a finite number, got {v!r}"
                )
        if not 0.5 <= self.carrier_ghz <= 100:
            raise ChannelModelError(
                f"channel '{self.name}' parameter 'carrier_ghz': TR 38.901 covers 0.5 to 100 "
                f"GHz, got {self.carrier_ghz!r}"
            )
        if not 0 < self.clutter_density < 1:
            raise ChannelModelError(
                f"channel '{self.name}' parameter 'clutter_density': must be in (0, 1) (a "
                f"fraction of the floor), got {self.clutter_density!r}"
            )
        for key in ("clutter_size_m", "clutter_height_m", "bs_height_m", "robot_height_m"):
            if getattr(self, key) <= 0:
                raise ChannelModelError(
                    f"channel '{self.name}' parameter '{key}': must be positive metres, got {getattr(self, key)!r}"
                )
        high = self.name in ("inf-sh", "inf-dh")
        if high and not self.robot_height_m < self.clutter_height_m < self.bs_height_m:
            raise ChannelModelError(
                f"channel '{self.name}' parameters: a high-BS sub-scenario needs robot_height_m < "
                f"clutter_height_m < bs_height_m (Table 7.4.2-1), got {self.robot_height_m:g} / "
                f"{self.clutter_height_m:g} / {self.bs_height_m:g} m; lower the clutter or use "
                f"{'inf-sl' if self.name == 'inf-sh' else 'inf-dl'}"
            )
        if not high and self.bs_height_m > self.clutter_height_m:
            raise ChannelModelError(
                f"channel '{self.name}' parameter 'bs_height_m': a low-BS sub-scenario has the BS below the "
                f"clutter height ({self.clutter_height_m:g} m), got {self.bs_height_m:g} m; use "
                f"{'inf-sh' if self.name == 'inf-sl' else 'inf-dh'} for a BS above the clutter"
            )

    @property
    def k_subsce_m(self) -> float:
        """Table 7.4.2-1: ``k = −d_clutter / ln(1 − r)`` (SL, DL), times ``(h_BS − h_UT)/(h_c − h_UT)``
        for SH, DH."""
        k = -self.clutter_size_m / math.log(1.0 - self.clutter_density)
        if self.name in ("inf-sh", "inf-dh"):
            k *= (self.bs_height_m - self.robot_height_m) / (self.clutter_height_m - self.robot_height_m)
        return k

    def _pl_los(self, d: np.ndarray) -> np.ndarray:
        a, b, c, _ = _INF_LOS
        return a + b * np.log10(d) + c * math.log10(self.carrier_ghz)

    def _pl_prime(self, name: str, d: np.ndarray) -> np.ndarray:
        a, b, c, _ = _INF_NLOS[name]
        return a + b * np.log10(d) + c * math.log10(self.carrier_ghz)

    def path_loss_db(self, d3d_m: ArrayLike, los: ArrayLike) -> np.ndarray:
        """Table 7.4.1-1. LOS: ``31.84 + 21.50 log10(d3D) + 19.00 log10(fc)``; NLOS:
        ``max(PL_LOS, PL')`` with PL' of the sub-scenario (DL: also ``max`` with PL'_SL).
        ``d3D`` below 1 m is taken as 1 m (the table holds for 1 ≤ d3D ≤ 600 m; beyond it the
        formula is extrapolated)."""
        d = np.maximum(np.asarray(d3d_m, dtype=float), 1.0)
        pl_los = self._pl_los(d)
        nlos = np.maximum(pl_los, self._pl_prime(self.name, d))
        if self.name == "inf-dl":
            nlos = np.maximum(nlos, self._pl_prime("inf-sl", d))
        return np.where(np.asarray(los, dtype=bool), pl_los, nlos)

    def p_los(self, d2d_m: ArrayLike) -> np.ndarray:
        """Table 7.4.2-1: ``exp(−d2D / k_subsce)``."""
        return np.exp(-np.asarray(d2d_m, dtype=float) / self.k_subsce_m)

    def shadow_sigma_db(self, los: ArrayLike) -> np.ndarray:
        return np.where(np.asarray(los, dtype=bool), _INF_LOS[3], _INF_NLOS[self.name][3])

    def fading_m(self, los: ArrayLike, params: ChannelParams) -> np.ndarray:
        return np.where(np.asarray(los, dtype=bool), params.nakagami_los, params.nakagami_nlos)

    def d3d(self, d2d_m: ArrayLike) -> np.ndarray:
        """``sqrt(d2D² + (h_BS − h_UT)²)``."""
        return np.hypot(np.asarray(d2d_m, dtype=float), self.bs_height_m - self.robot_height_m)

    def mean_gains(self, bs_xy: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        d2 = _floor_distance(bs_xy, xy)
        d3 = self.d3d(d2)
        return (
            self.p_los(d2),
            np.power(10.0, -self.path_loss_db(d3, True) / 10.0),
            np.power(10.0, -self.path_loss_db(d3, False) / 10.0),
        )

    def _field(self, xy: np.ndarray, corr_m: float, rng: np.random.Generator, count: int) -> np.ndarray:
        """``[count, n]`` standard normal, correlated ``exp(−Δd / corr_m)`` over the nodes (one
        independent field per row), or independent without spatial consistency."""
        n = len(xy)
        z = rng.standard_normal((count, n))
        if not self.spatially_consistent or n < 2:
            return z
        return z @ _correlation_root(xy, corr_m).T

    def draw_links(self, bs_xy: np.ndarray, xy: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """LoS: a spatially consistent uniform (Φ of a correlated Gaussian field, correlation
        distance d_clutter/2) below ``p_los``; shadow fading: a correlated Gaussian field
        (10 m) times σ_SF of the link's state, added to the path loss."""
        from scipy.special import ndtr  # lazy: scipy.special only for a TR 38.901 channel

        xy = np.asarray(xy, dtype=float)
        d2 = _floor_distance(bs_xy, xy)
        b = d2.shape[0]
        u = ndtr(self._field(xy, self.clutter_size_m / 2.0, rng, b))
        los = u < self.p_los(d2)
        sf = self._field(xy, _INF_SF_CORR_M, rng, b) * self.shadow_sigma_db(los)
        gain = np.power(10.0, -(self.path_loss_db(self.d3d(d2), los) + sf) / 10.0)
        return los, np.minimum(gain, 1.0)


#: :func:`_correlation_root`'s last few results (the same nodes are drawn once per realisation).
_ROOTS: dict[tuple[bytes, float], np.ndarray] = {}


def _correlation_root(xy: np.ndarray, corr_m: float) -> np.ndarray:
    """``R`` with ``R Rᵀ = C``, ``C_ij = exp(−|x_i − x_j| / corr_m)`` (an eigen-decomposition: ``C`` is
    only positive semi-definite when nodes coincide), cached for the last node set (its two distances)."""
    key = (np.ascontiguousarray(xy).tobytes(), float(corr_m))
    root = _ROOTS.get(key)
    if root is None:
        dd = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
        w, v = np.linalg.eigh(np.exp(-dd / corr_m))
        root = v * np.sqrt(np.clip(w, 0.0, None))[None, :]
        if len(_ROOTS) >= 2:
            _ROOTS.pop(next(iter(_ROOTS)))
        _ROOTS[key] = root
    return root


def channel_model(name: str, **params: Any) -> ChannelModel:
    """The channel model ``name`` (:data:`CHANNEL_MODELS`) with its parameters.

    ``paper``: ``carrier_ghz`` (28), ``los_scale_m`` (141.4), ``alpha_los`` (2), ``alpha_nlos``
    (4). InF: ``carrier_ghz`` (28), ``clutter_density``, ``clutter_size_m``, ``clutter_height_m``,
    ``bs_height_m`` (defaults: Table 7.8-7 of the sub-scenario, :data:`INF_DEFAULTS`),
    ``robot_height_m`` (1.5), ``spatially_consistent`` (true).

    Raises:
        ChannelModelError: an unknown name or parameter, or a value out of range.
    """
    key = str(name).lower()
    if key == "paper":
        allowed = {"carrier_ghz", "los_scale_m", "alpha_los", "alpha_nlos"}
        bad = sorted(set(params) - allowed)
        if bad:
            raise ChannelModelError(f"channel 'paper': unknown parameter {bad[0]!r}; use {', '.join(sorted(allowed))}")
        kw = dict(params)
        if "carrier_ghz" in kw:
            ghz = kw.pop("carrier_ghz")
            if isinstance(ghz, bool) or not isinstance(ghz, (int, float)):
                raise ChannelModelError(f"channel 'paper' parameter 'carrier_ghz': must be a number, got {ghz!r}")
            kw["carrier_hz"] = float(ghz) * 1e9
        return PaperChannel(**kw)
    if key in INF_DEFAULTS:
        allowed = {f.name for f in fields(InFChannel)} - {"name"}
        bad = sorted(set(params) - allowed)
        if bad:
            raise ChannelModelError(f"channel '{key}': unknown parameter {bad[0]!r}; use {', '.join(sorted(allowed))}")
        sc = params.get("spatially_consistent", True)
        if not isinstance(sc, (bool, np.bool_)):
            raise ChannelModelError(
                f"channel '{key}' parameter 'spatially_consistent': must be true or false, got {sc!r}"
            )
        return InFChannel(name=key, **{**INF_DEFAULTS[key], **params})
    raise ChannelModelError(f"channel: unknown model {name!r}; use one of {', '.join(CHANNEL_MODELS)}")


def _value(text: str) -> Any:
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    try:
        return float(text)
    except ValueError:
        return text.strip()


def parse_channel(spec: str) -> ChannelModel:
    """A model from ``NAME[:key=value,key=value…]`` (the CLI's ``--channel``), e.g.
    ``inf-dh:clutter_density=0.4,carrier_ghz=60``.

    Raises:
        ChannelModelError: a malformed spec, or what :func:`channel_model` refuses.
    """
    name, _, rest = str(spec).partition(":")
    kw: dict[str, Any] = {}
    for part in filter(None, (p.strip() for p in rest.split(","))):
        k, eq, v = part.partition("=")
        if not eq or not k.strip() or not v.strip():
            raise ChannelModelError(f"channel {spec!r}: expected NAME[:key=value,...], got the part {part!r}")
        kw[k.strip()] = _value(v)
    return channel_model(name.strip(), **kw)
