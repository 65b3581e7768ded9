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

from .channel_models import ChannelModel, PaperChannel
from .network import Network
from .radio_maps import RadioMap, RadioMapChannel, RadioMapError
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
    "InterferenceWeights",
    "interference_weights",
    "MIN_WEIGHT_MBPS",
    "WEIGHT_FADING",
    "joint_loss_factor",
    "gamma_quadrature",
    "RadioMap",
    "RadioMapChannel",
    "RadioMapError",
]

INTERFERENCE_MODES = ("all", "paired_only")
#: How a node's rate is averaged over a service interval whose set of concurrent robots changes.
OVERLAP_RULES = ("time_weighted", "worst")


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
        power_split: a BS serving several robots at once splits its power equally between them
            (ours, the paper does not say); ``False``: every robot gets the full power.
        overlap_rule: ``time_weighted`` (ours): a node's rate is the duration-weighted mean over
            the pieces of its interval; ``worst``: the rate of its worst piece for the whole
            interval (a partial overlap counts as a full one).
        model: the propagation model (:func:`~beamroute.channel_models.channel_model`: path loss,
            LoS probability, shadowing); ``None`` (default): the paper's, from ``carrier_hz``,
            ``los_scale_m``, ``alpha_los`` and ``alpha_nlos`` above (which a given model replaces).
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
    power_split: bool = True
    overlap_rule: str = "time_weighted"
    model: ChannelModel | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "model":
                if v is not None and not isinstance(v, ChannelModel):
                    raise ValueError(
                        f"channel field 'model': not a channel model, got {v!r}; use "
                        "beamroute.channel_models.channel_model(name)"
                    )
            elif f.name == "interference":
                if v not in INTERFERENCE_MODES:
                    raise ValueError(
                        f"channel field 'interference': unknown mode {v!r}; use one of {INTERFERENCE_MODES}"
                    )
            elif f.name == "overlap_rule":
                if v not in OVERLAP_RULES:
                    raise ValueError(f"channel field 'overlap_rule': unknown rule {v!r}; use one of {OVERLAP_RULES}")
            elif f.name == "power_split":
                if not isinstance(v, (bool, np.bool_)):
                    raise ValueError(f"channel field 'power_split': must be true or false, got {v!r}")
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
    def propagation(self) -> ChannelModel:
        """The propagation model in force: ``model``, or the paper's from this object's fields."""
        if self.model is not None:
            return self.model
        return PaperChannel(self.carrier_hz, self.los_scale_m, self.alpha_los, self.alpha_nlos)

    @property
    def model_name(self) -> str:
        """The name of the propagation model (``paper`` by default)."""
        return self.propagation.name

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
    network: Network,
    xy: ArrayLike,
    params: ChannelParams,
    rng: np.random.Generator,
    radio_map: RadioMap | None = None,
) -> ChannelDraw:
    """Draw LoS states and Nakagami fading for every BS–node link.

    The propagation is ``params.propagation`` (:mod:`beamroute.channel_models`: the paper's by
    default, as described here; a TR 38.901 InF model draws its LoS states spatially consistent
    and adds shadow fading before the fading draws).
    The LoS state is drawn once per link with probability ``exp(−D/141.4)``; the fading power
    ``|h|²`` is Gamma(m, 1/m) (unit mean) with m = 3 on LoS and 2 on NLoS links, ``draws``
    times per link. The draw depends only on the network, the node positions and ``rng``,
    never on a plan, so two plans of one instance meet the same channel (common random
    numbers).

    With a ``radio_map`` the link's path gain is the map's (:meth:`RadioMap.gain`), which
    already holds blockage: every link takes the LoS fading (m = ``nakagami_los``) and ``los``
    is all ``True``; the random numbers are drawn as without a map (same stream).

    Args:
        xy: ``[n, 2]``, metres — visit-node positions.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    model = params.propagation
    los, mean = model.draw_links(network.bs_xy, xy, rng)  # [B, n]
    if radio_map is not None:
        los = np.ones_like(los)
    shape = model.fading_m(los, params)
    fading = rng.gamma(shape, 1.0 / shape, size=(int(params.draws),) + los.shape)
    if radio_map is not None:
        mean = radio_map.gain(xy, network)
    gain = mean[None, :, :] * fading
    return ChannelDraw(gain=gain, los=los)


#: Pairs whose expected rate loss is below this (Mbit/s) are left out of the weights.
MIN_WEIGHT_MBPS = 1e-3


@dataclass(frozen=True)
class InterferenceWeights:
    """The node pairs that may interfere and what serving both at once costs.

    Attributes:
        pairs: ``[P, 2]`` int — visit nodes ``(i, j)``, 1-based, ``i < j``, sorted, served from
            different BSs, with a weight of at least :data:`MIN_WEIGHT_MBPS`.
        weights_mbps: ``[P]`` — the expected downlink rate lost, Mbit/s, summed over both nodes,
            while both are served at once: ``ΔR_i(j) + ΔR_j(i)`` (see :func:`interference_weights`).
        interference: the interference mode the weights follow (``all`` or ``paired_only``).
    """

    pairs: np.ndarray
    weights_mbps: np.ndarray
    interference: str
    #: ``[P, 2]`` Mbit/s, the two directions of each weight: ``ΔR_i(j)``, ``ΔR_j(i)``.
    drops_mbps: np.ndarray | None = None


def _link_states(
    network: Network, xy: np.ndarray, params: ChannelParams, mean_gain: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """``(prob, gain)``, each ``[S, n, B]``: the states of every link from BS b to node i and their
    probabilities — LoS and NLoS (``p_L``, ``κD^−α``) for the analytic model, or one certain
    state of gain ``mean_gain[b, i]`` (e.g. a radio map)."""
    if mean_gain is not None:
        g = np.asarray(mean_gain, dtype=float).T[None]
        return np.ones_like(g), g
    p_los, g_los, g_nlos = params.propagation.mean_gains(network.bs_xy, xy)  # [B, n] each
    prob = np.stack([p_los.T, 1.0 - p_los.T])
    gain = np.stack([g_los.T, g_nlos.T])
    return prob, gain


#: How :func:`interference_weights` treats the small-scale fading: ``quadrature`` (default) averages
#: the rate over the Gamma fading powers by Gauss–Laguerre quadrature; ``mean`` takes the rate of
#: the mean channel (the weights before 0.8.0, which Jensen's inequality puts 5–8 % high).
WEIGHT_FADING = ("quadrature", "mean")
#: Gauss–Laguerre nodes per fading variable (2-D for a signal and an interferer).
QUADRATURE_NODES = 12


def gamma_quadrature(m: float, nodes: int = QUADRATURE_NODES) -> tuple[np.ndarray, np.ndarray]:
    """``(x, w)``: points and weights with ``Σ w·f(x) ≈ E f(X)`` for ``X ~ Gamma(m, 1/m)`` (unit mean)
    — generalised Gauss–Laguerre with ``α = m − 1`` on ``y = m x``, exact for polynomials of degree
    ``2·nodes − 1``; ``w`` sums to 1."""
    from scipy.special import gammaln, roots_genlaguerre  # lazy: scipy.special only for the weights

    y, w = roots_genlaguerre(int(nodes), float(m) - 1.0)
    return y / float(m), w / math.exp(gammaln(float(m)))


def _fading_points(params: ChannelParams, states: int, fading: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per LoS state (LoS, NLoS; one certain state: LoS's m), the fading power's quadrature points,
    or the single point 1 (``fading="mean"``)."""
    if fading == "mean":
        return [(np.ones(1), np.ones(1))] * states
    ms = [params.nakagami_los, params.nakagami_nlos][:states]
    return [gamma_quadrature(m) for m in ms]


def _expected_drop(
    prob: np.ndarray,
    gain: np.ndarray,
    bs: np.ndarray,
    g_int: np.ndarray,
    params: ChannelParams,
    gm: float,
    fading: str = "quadrature",
) -> np.ndarray:
    """``[n, n]`` Mbit/s: the rate node i loses, averaged over the LoS states of its own link and
    of the interfering link (and, ``fading="quadrature"``, over both links' fading powers), while
    node j is served by its BS with gain ``g_int[i, j]`` towards i."""
    n = len(bs)
    p, noise, bw = params.power_w, params.noise_w, params.bandwidth_hz / 1e6
    pts = _fading_points(params, prob.shape[0], fading)
    drop = np.zeros((n, n))
    for s_sig in range(prob.shape[0]):
        ps = prob[s_sig, np.arange(n), bs]  # [n]
        sig = p * gm * gain[s_sig, np.arange(n), bs]
        for s_int in range(prob.shape[0]):
            pq = prob[s_int][:, bs]  # [n, n]: link from BS(j) to i
            interf = p * g_int * gain[s_int][:, bs]
            acc = np.zeros((n, n))
            for x, wx in zip(*pts[s_sig]):
                alone = np.log2(1.0 + x * sig / noise)
                for y, wy in zip(*pts[s_int]):
                    acc += (wx * wy) * (alone[:, None] - np.log2(1.0 + x * sig[:, None] / (noise + y * interf)))
            drop += (ps[:, None] * pq) * bw * acc
    return drop


def _split_drop(
    prob: np.ndarray, gain: np.ndarray, bs: np.ndarray, params: ChannelParams, gm: float, fading: str = "quadrature"
) -> np.ndarray:
    """``[n]`` Mbit/s: the rate node i loses when its BS splits its power with a second robot
    (half the power each, SPEC §6), averaged over its link's LoS state (and fading)."""
    n = len(bs)
    p, noise, bw = params.power_w, params.noise_w, params.bandwidth_hz / 1e6
    pts = _fading_points(params, prob.shape[0], fading)
    out = np.zeros(n)
    for st in range(prob.shape[0]):
        sig = p * gm * gain[st, np.arange(n), bs]
        acc = np.zeros(n)
        for x, wx in zip(*pts[st]):
            acc += wx * (np.log2(1.0 + x * sig / noise) - np.log2(1.0 + 0.5 * x * sig / noise))
        out += prob[st, np.arange(n), bs] * bw * acc
    return out


def interference_weights(
    network: Network,
    xy: ArrayLike,
    params: ChannelParams | None = None,
    mean_gain: np.ndarray | None = None,
    fading: str = "quadrature",
) -> InterferenceWeights:
    """Expected rate lost (Mbit/s) when two visit nodes are served at once.

    From the channel's statistics — path loss, LoS probability, beam gains and (by quadrature,
    ``fading="quadrature"``) the Nakagami fading, no random draws: node i served alone by its BS
    ``b_i`` gets ``W log2(1 + p Gm L_{i,b_i} / N)`` (paper eqs. sinr, rate); while j is served by
    another BS ``b_j`` it gets ``W log2(1 + p Gm L_{i,b_i} / (N + p G_ij L_{i,b_j}))``, ``G_ij``
    the gain of ``b_j``'s active beam towards i: with
    ``interference="all"`` Gm if i lies in that beam's sector and Gs otherwise, with
    ``"paired_only"`` (the paper) Gm if the two beams form an interfering pair and nothing
    otherwise. ``ΔR_i(j)`` is the difference averaged over the LoS states of both links
    (probability ``exp(−D/141.4)`` each, path gains ``κD^−2`` / ``κD^−4``). Under ``all`` two
    nodes of *one* BS also cost rate: the BS splits its power between them (SPEC §6), so
    ``ΔR_i(j) = W log2(1 + S/N) − W log2(1 + S/(2N))`` averaged likewise; ``paired_only`` keeps the
    paper's pairs only (its weights sit on the beam pairs). The pair's weight is
    ``ΔR_i(j) + ΔR_j(i)``, so ``weight × overlap seconds`` is the data (Mbit) not delivered
    because of the overlap, to first order (with three or more robots at once the losses are
    not additive).

    Args:
        xy: ``[n, 2]`` metres, the visit nodes.
        params: channel parameters (default :class:`ChannelParams`); ``params.interference``
            picks the mode.
        mean_gain: ``[B, n]`` linear path gain from each BS to each node, replacing the
            analytic LoS/NLoS model (one certain state per link; e.g. a radio map).
        fading: ``quadrature`` (default): every rate above is also averaged over the Nakagami
            fading of the serving and the interfering link (Gamma(m, 1/m) powers, m of the
            link's LoS state; Gauss–Laguerre, :data:`QUADRATURE_NODES` points per link);
            ``mean``: the rates of the mean channel (before 0.8.0).
    """
    params = params or ChannelParams()
    if fading not in WEIGHT_FADING:
        raise ValueError(f"interference weights field 'fading': unknown {fading!r}; use one of {WEIGHT_FADING}")
    xy = np.atleast_2d(np.asarray(xy, dtype=float)).reshape(-1, 2)
    bs, beam = network.serve(xy)
    prob, gain = _link_states(network, xy, params, mean_gain)
    gm = main_lobe_gain(network.beams, params.side_gain)
    other = bs[:, None] != bs[None, :]
    if params.interference == "paired_only":
        code = network.beam_code(bs, beam)
        g_int = np.where(network.pair_table[code[:, None], code[None, :]], gm, 0.0)
    else:
        in_sector = network.beams_seen_from_all(xy)[:, bs] == beam[None, :]  # i in the beam serving j
        g_int = np.where(in_sector, gm, params.side_gain)
    drop = np.where(other, _expected_drop(prob, gain, bs, g_int, params, gm, fading), 0.0)
    if params.interference == "all" and params.power_split:
        split = _split_drop(prob, gain, bs, params, gm, fading)
        drop = np.where(other, drop, split[:, None])
    weight = drop + drop.T
    keep = np.triu(weight >= MIN_WEIGHT_MBPS, k=1)
    i, j = np.nonzero(keep)
    pairs = np.stack([i + 1, j + 1], axis=1).astype(np.int64).reshape(-1, 2)
    w = weight[i, j].astype(float)
    d = np.stack([drop[i, j], drop[j, i]], axis=1).astype(float).reshape(-1, 2)
    pairs.setflags(write=False)
    w.setflags(write=False)
    d.setflags(write=False)
    return InterferenceWeights(pairs, w, params.interference, d)


def joint_loss_factor(
    network: Network,
    xy: ArrayLike,
    node: int,
    others: ArrayLike,
    params: ChannelParams | None = None,
    mean_gain: np.ndarray | None = None,
) -> float:
    """How much less node ``node`` loses to the interferers ``others`` at once than the sum of what
    it loses to each alone: ``F(J) / Σ_j F({j})`` ≤ 1 on the mean channel, where
    ``F(J) = E[W log2(1 + S/N) − W log2(1 + S/(N + Σ_{j∈J} I_j))]`` over the LoS states of the
    serving link and of every interfering link (independent), ``I_j`` with the beam gain of the
    weights (:func:`interference_weights`). 1 for one interferer (or none). What a multi-way
    overlap's charge is scaled by so that it is charged once, as one joint interference, rather
    than as the sum of its pairs (:func:`beamroute.objective.interference_cost`).

    Args:
        xy: ``[n, 2]`` the visit nodes; ``node`` and ``others``: 0-based indices into them.
        mean_gain: ``[B, n]`` as for :func:`interference_weights`.
    """
    params = params or ChannelParams()
    js = [int(v) for v in np.atleast_1d(np.asarray(others, dtype=int)) if int(v) != int(node)]
    if len(js) < 2:
        return 1.0
    xy = np.atleast_2d(np.asarray(xy, dtype=float)).reshape(-1, 2)
    idx = np.asarray([int(node), *js])
    sub = xy[idx]
    bs, beam = network.serve(sub)
    gm = main_lobe_gain(network.beams, params.side_gain)
    if params.interference == "paired_only":
        code = network.beam_code(bs, beam)
        g = np.where(network.pair_table[code[0], code[1:]], gm, 0.0)
    else:
        g = np.where(network.beams_seen_from_all(sub[:1])[0, bs[1:]] == beam[1:], gm, params.side_gain)
    g = np.where(bs[1:] != bs[0], g, 0.0)  # a same-BS partner is a power split, not interference
    prob, gain = _link_states(network, sub, params, None if mean_gain is None else np.asarray(mean_gain)[:, idx])
    p, noise = params.power_w, params.noise_w
    S = prob.shape[0]
    k = len(js)
    own_p, own_g = prob[:, 0, bs[0]], gain[:, 0, bs[0]]  # [S]
    int_p = prob[:, 0, :][:, bs[1:]]  # [S, k]: link BS(j) → node
    int_pow = p * g[None, :] * gain[:, 0, :][:, bs[1:]]  # [S, k]
    joint = 0.0
    single = np.zeros(k)
    for s_own in range(S):
        sig = p * gm * own_g[s_own]
        alone = math.log2(1.0 + sig / noise)
        for u in range(k):
            for s_u in range(S):
                single[u] += own_p[s_own] * int_p[s_u, u] * (alone - math.log2(1.0 + sig / (noise + int_pow[s_u, u])))
        for combo in np.ndindex(*([S] * k)):
            pr = own_p[s_own] * float(np.prod([int_p[c, u] for u, c in enumerate(combo)]))
            tot = sum(int_pow[c, u] for u, c in enumerate(combo))
            joint += pr * (alone - math.log2(1.0 + sig / (noise + tot)))
    den = float(single.sum())
    return 1.0 if den <= 0 else min(1.0, joint / den)
