"""Throughput of a plan under the channel model (SPEC §6; paper eqs. sinr and rate).

A robot at visit node i is served by the BS of its cell through the beam whose sector
holds i, during ``[t_i, t_i + w_i)``. Over that interval the set of concurrently served
robots may change; :func:`evaluate` cuts the time line at every service start and end, and
on each piece computes for every served node

    SINR_i = p_b Gm |h|² L(D_ib) / (N0 W + Σ_{b' ≠ b active} p_b' G_ib' |h'|² L(D_ib'))

where ``p_b`` is the BS power split equally over the robots the BS serves at that moment
and ``G_ib'`` is Gm if i lies in the sector of the beam b' is using, Gs otherwise
(``interference="all"``). With ``interference="paired_only"`` (the paper's simplification)
only a BS whose active beam is the mutually interfering partner of i's beam counts, with Gm.

The rate ``W log2(1 + SINR)`` is averaged over the fading draws and, weighted by duration,
over the service interval. The overall rate of a plan is the mean over visit nodes.
The channel draw depends only on the instance and the seed, so two plans evaluated with the
same seed meet the same channel (common random numbers).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .channel import ChannelDraw, ChannelParams, draw_channel, main_lobe_gain
from .instance import Instance
from .objective import Objective
from .plan import Collision, Plan, collisions
from .radio_maps import RadioMap

__all__ = [
    "Evaluation",
    "evaluate",
    "channel_for",
    "evaluation_memory",
    "RateInterval",
    "expected_rate",
    "realisation_seeds",
    "mean_ci95",
]


@dataclass(frozen=True)
class Evaluation:
    """The collisions and rates of one plan.

    Attributes:
        collisions: communication collisions (SPEC §6).
        rate_bps: ``[n]`` bit/s — mean rate at visit node i (index i − 1); ``None`` when the
            instance has no network.
        sinr_db: ``[n]`` dB — the SINR averaged (linearly) over draws and the service
            interval, at visit node i; ``None`` without a network.
        interference: the interference mode used.
        objective_parts: the parts of a ``rate_aware`` objective asked for
            (``evaluate(objective=…)``, :meth:`~beamroute.objective.Objective.parts`):
            ``travel_time_s``, ``interference_mbit`` and ``interference_cost_s``; empty otherwise
            (so solution files of the other objectives are unchanged).
    """

    collisions: list[Collision]
    rate_bps: np.ndarray | None
    sinr_db: np.ndarray | None
    interference: str
    objective_parts: dict[str, float] = field(default_factory=dict)

    @property
    def overall_bps(self) -> float | None:
        """Overall rate: the mean of the per-node rates, bit/s (over the served nodes: a dropped
        optional task's rate is NaN)."""
        if self.rate_bps is None:
            return None
        served = self.rate_bps[~np.isnan(self.rate_bps)]
        return float(served.mean()) if len(served) else None

    @property
    def overall_mbps(self) -> float | None:
        """Overall rate in Mbit/s (``None`` without a network)."""
        bps = self.overall_bps
        return None if bps is None else bps / 1e6


def channel_for(
    instance: Instance, params: ChannelParams, seed: int | np.random.Generator, radio_map: RadioMap | None = None
) -> ChannelDraw:
    """The channel draw of an instance for a seed (``None`` network: error); with a radio map
    its path gains replace the analytic path loss (:func:`~beamroute.channel.draw_channel`)."""
    if instance.network is None:
        raise ValueError("evaluate: the instance has no network, so there is no channel to draw")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return draw_channel(instance.network, instance.xy, params, rng, radio_map)


def evaluation_memory(n: int, n_bs: int, robots: int, draws: int) -> int:
    """Bytes :func:`evaluate` of an ``n``-node plan needs at its peak, estimated from the array
    shapes (float64, 8 bytes), so that a caller can refuse too many ``draws`` before allocating.

    The channel draw holds ``[draws, B, n]`` gains (and, while drawn, the fading and a product of
    the same shape: 3×); each piece of the time line holds a few ``[draws, s, s]`` arrays with
    ``s`` ≤ min(n, robots) nodes served at once (a robot serves one node at a time): 6×.
    """
    s = min(int(n), int(robots))
    return 8 * int(draws) * (3 * int(n_bs) * int(n) + 6 * s * s + 4 * s)


def evaluate(
    instance: Instance,
    plan: Plan,
    *,
    channel: ChannelParams | None = None,
    seed: int | np.random.Generator = 0,
    draw: ChannelDraw | None = None,
    interference: str | None = None,
    objective: Objective | None = None,
    radio_map: RadioMap | None = None,
    coordination: bool = False,
) -> Evaluation:
    """Collisions, per-node SINR and rate, and the overall rate of ``plan``.

    Args:
        channel: channel parameters (defaults: paper Table I, SPEC §6).
        seed: seed (or Generator) of the channel draw; ignored when ``draw`` is given.
        draw: a channel draw to reuse (e.g. for both schemes and both interference modes).
        interference: overrides ``channel.interference`` (``"all"`` or ``"paired_only"``).
        objective: if given and ``rate_aware``, its parts for this plan go to ``objective_parts``.
        radio_map: per-BS path gains replacing the analytic path loss (ignored with ``draw``).
        coordination: the base stations schedule their own beams (:func:`_coordinated`): in a
            piece of time where robots of a conflict pair are served at once, the piece is
            time-shared between conflict-free groups when that delivers more in sum.
    """
    if draw is None and radio_map is not None and instance.network is not None:
        draw = channel_for(instance, (channel or ChannelParams()), seed, radio_map)
    ev = _evaluate(instance, plan, channel, seed, draw, interference, coordination)
    if objective is not None and objective.kind == "rate_aware":
        ev = Evaluation(ev.collisions, ev.rate_bps, ev.sinr_db, ev.interference, objective.parts(instance, plan))
    return ev


def _evaluate(
    instance: Instance,
    plan: Plan,
    channel: ChannelParams | None,
    seed: int | np.random.Generator,
    draw: ChannelDraw | None,
    interference: str | None,
    coordination: bool = False,
) -> Evaluation:
    """:func:`evaluate` without the objective's parts."""
    params = channel or ChannelParams()
    if interference is not None:
        params = params.with_(interference=interference)
    coll = collisions(instance, plan)
    net = instance.network
    if net is None:
        return Evaluation(coll, None, None, params.interference)
    assert net is not None
    if draw is None:
        draw = channel_for(instance, params, seed)
    n = instance.n
    t = plan.service_start(n)[1:]
    missing = np.isnan(t)  # a dropped optional task (Instance.penalty) has no rate: NaN
    if np.any(missing & ~instance.optional[1:]):
        raise ValueError("evaluate: the plan does not visit every node; validate it first")
    served = np.flatnonzero(~missing)
    if not np.all(np.isfinite(t[served])):
        raise ValueError("evaluate: the plan has a start time that is not a finite number; validate it first")
    w = instance.service
    bs, beam = net.serve(instance.xy)
    gm = main_lobe_gain(net.beams, params.side_gain)
    gs = params.side_gain
    # in_sector[i, j]: node i lies in the sector of the beam serving node j
    beam_from = net.beams_seen_from_all(instance.xy)  # [n, B]
    paired_only = params.interference == "paired_only"
    p_w, noise, bw = params.power_w, params.noise_w, params.bandwidth_hz

    edges = np.unique(np.concatenate([t[served], t[served] + w[served]]))
    start_order = served[np.argsort(t[served], kind="stable")]
    rate_acc = np.zeros(n)
    sinr_acc = np.zeros(n)
    worst = params.overlap_rule == "worst"
    rate_min = np.full(n, np.inf)
    sinr_min = np.full(n, np.inf)
    conflict = np.zeros((n, n), dtype=bool)
    if coordination and len(instance.conflicts):
        cp = np.asarray(instance.conflicts) - 1
        conflict[cp[:, 0], cp[:, 1]] = conflict[cp[:, 1], cp[:, 0]] = True

    def piece(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(rate [draws, s], sinr [draws, s])`` of the nodes ``S`` served at once."""
        bS = bs[S]
        counts = np.bincount(bS, minlength=net.n_bs) if params.power_split else np.ones(net.n_bs, dtype=int)
        power = p_w / counts[bS]  # [s] power on each active beam
        signal = power[None, :] * gm * draw.gain[:, bS, S]  # [draws, s]
        # interference at S[u] from the beam serving S[v]: [draws, u, v]
        if paired_only:
            code = net.beam_code(bS, beam[S])
            mask = net.pair_table[code[:, None], code[None, :]]
            g = np.full(mask.shape, gm)
        else:
            g = np.where(beam_from[S][:, bS] == beam[S][None, :], gm, gs)
            mask = bS[:, None] != bS[None, :]
        link = draw.gain[:, bS[None, :], S[:, None]]  # [draws, u, v]: BS of v → node u
        interf = (power[None, None, :] * g[None] * link * mask[None]).sum(axis=2)
        sinr = signal / (noise + interf)
        return bw * np.log2(1.0 + sinr), sinr

    active: set[int] = set()
    s_ptr = 0
    for a, b in zip(edges[:-1], edges[1:]):
        # nodes whose interval covers [a, b)
        while s_ptr < len(start_order) and t[start_order[s_ptr]] <= a + 1e-12:
            active.add(int(start_order[s_ptr]))
            s_ptr += 1
        active = {i for i in active if t[i] + w[i] > a + 1e-12}
        if not active or b - a <= 0:
            continue
        S = np.fromiter(active, dtype=int)
        r_draws, sinr = piece(S)
        rate, sinr_m = r_draws.mean(axis=0), sinr.mean(axis=0)
        if coordination and conflict[np.ix_(S, S)].any():
            rate, sinr_m = _coordinated(S, conflict, piece, rate, sinr_m)
        frac = (b - a) / w[S]
        rate_acc[S] += frac * rate
        sinr_acc[S] += frac * sinr_m
        if worst:  # overlap_rule "worst": the worst piece counts for the whole interval
            rate_min[S] = np.minimum(rate_min[S], rate)
            sinr_min[S] = np.minimum(sinr_min[S], sinr_m)
    rate, sinr_lin = (rate_min, sinr_min) if worst else (rate_acc, sinr_acc)
    rate[missing] = sinr_lin[missing] = np.nan
    return Evaluation(coll, rate, 10.0 * np.log10(sinr_lin), params.interference)


def _coordinated(
    S: np.ndarray,
    conflict: np.ndarray,
    piece: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    rate: np.ndarray,
    sinr: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """BS coordination on one piece of time (``evaluate(coordination=True)``).

    The rule: colour the conflict graph (the instance's conflict pairs, the pairs MP-CA keeps
    apart) among the served nodes ``S`` greedily — nodes in increasing index, each the smallest
    group with no conflict partner in it; the piece is then cut into equal slots, one per group,
    and in its slot a group is served alone (the others wait: the BSs pick who they serve). A
    node gets ``rate_in_its_slot / groups``. The network takes this time-sharing only if it
    delivers more in sum over ``S`` (mean over the fading draws) than serving everyone at once
    (``rate``, ``sinr``); else the piece stays as it is. The SINR reported is the one while served.
    """
    groups: list[list[int]] = []
    for u in np.argsort(S, kind="stable"):
        for grp in groups:
            if not conflict[S[u], S[grp]].any():
                grp.append(int(u))
                break
        else:
            groups.append([int(u)])
    shared = np.empty(len(S))
    shared_sinr = np.empty(len(S))
    for grp in groups:
        idx = np.asarray(sorted(grp))
        r, q = piece(S[idx])
        shared[idx] = r.mean(axis=0) / len(groups)
        shared_sinr[idx] = q.mean(axis=0)
    if shared.sum() > rate.sum():
        return shared, shared_sinr
    return rate, sinr


@dataclass(frozen=True)
class RateInterval:
    """The overall rate over independent channel realisations (:func:`expected_rate`).

    Attributes:
        expected_mbps: the mean over realisations of the overall rate, Mbit/s.
        ci95_mbps: ``(low, high)``, the 95 % confidence interval of that mean (Student t,
            ``R − 1`` degrees of freedom); ``(mean, mean)`` for one realisation.
        realisations_mbps: ``[R]`` the overall rate of each realisation.
        per_node_mbps: ``[n]`` the mean over realisations of each node's rate.
    """

    expected_mbps: float
    ci95_mbps: tuple[float, float]
    realisations_mbps: np.ndarray
    per_node_mbps: np.ndarray


def realisation_seeds(seed: int, realisations: int) -> list[np.random.Generator]:
    """One independent generator per realisation, spawned from ``seed`` (``SeedSequence.spawn``):
    none of them is the single draw's ``default_rng(seed)``, so the realisations never repeat it."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(int(realisations))]


def expected_rate(
    instance: Instance,
    plan: Plan,
    *,
    realisations: int = 30,
    channel: ChannelParams | None = None,
    seed: int = 0,
    interference: str | None = None,
    radio_map: RadioMap | None = None,
    coordination: bool = False,
) -> RateInterval:
    """The overall rate averaged over ``realisations`` independent channel realisations (each a
    new LoS / shadowing draw and new fading draws, :func:`realisation_seeds`), with a 95 %
    confidence interval. Realisation r is the same for every plan of the instance (common random
    numbers), so two plans' expected rates are compared on the same channels.

    Raises:
        ValueError: ``realisations`` < 1, or what :func:`evaluate` raises.
    """
    if isinstance(realisations, bool) or int(realisations) != realisations or realisations < 1:
        raise ValueError(f"evaluate: 'realisations' must be a whole number >= 1, got {realisations!r}")
    params = channel or ChannelParams()
    overall = []
    nodes = []
    for rng in realisation_seeds(seed, int(realisations)):
        draw = channel_for(instance, params, rng, radio_map) if instance.network is not None else None
        ev = _evaluate(instance, plan, params, rng, draw, interference, coordination)
        if ev.rate_bps is None:
            raise ValueError("evaluate: the instance has no network, so there is no rate to average")
        overall.append(ev.overall_mbps)  # over the served nodes (a dropped optional task has none)
        nodes.append(ev.rate_bps / 1e6)
    x = np.asarray(overall, dtype=float)
    mean, ci = mean_ci95(x)
    return RateInterval(mean, ci, x, np.mean(nodes, axis=0))


def mean_ci95(x: ArrayLike) -> tuple[float, tuple[float, float]]:
    """The mean of ``x`` and its 95 % confidence interval ``(low, high)`` (Student t, ``len − 1``
    degrees of freedom); ``(mean, mean)`` for one value."""
    x = np.asarray(x, dtype=float)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, (mean, mean)
    from scipy.stats import t as student_t  # lazy: scipy.stats only for an interval

    half = float(student_t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return mean, (mean - half, mean + half)
