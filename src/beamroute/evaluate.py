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

from dataclasses import dataclass, field

import numpy as np

from .channel import ChannelDraw, ChannelParams, RadioMap, draw_channel, main_lobe_gain
from .instance import Instance
from .objective import Objective
from .plan import Collision, Plan, collisions

__all__ = ["Evaluation", "evaluate", "channel_for", "evaluation_memory"]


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
        """Overall rate: the mean of the per-node rates, bit/s."""
        return None if self.rate_bps is None else float(self.rate_bps.mean())

    @property
    def overall_mbps(self) -> float | None:
        """Overall rate in Mbit/s (``None`` without a network)."""
        bps = self.overall_bps
        return None if bps is None else bps / 1e6


def channel_for(instance: Instance, params: ChannelParams, seed: int | np.random.Generator,
                radio_map: RadioMap | None = None) -> ChannelDraw:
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
) -> Evaluation:
    """Collisions, per-node SINR and rate, and the overall rate of ``plan``.

    Args:
        channel: channel parameters (defaults: paper Table I, SPEC §6).
        seed: seed (or Generator) of the channel draw; ignored when ``draw`` is given.
        draw: a channel draw to reuse (e.g. for both schemes and both interference modes).
        interference: overrides ``channel.interference`` (``"all"`` or ``"paired_only"``).
        objective: if given and ``rate_aware``, its parts for this plan go to ``objective_parts``.
        radio_map: per-BS path gains replacing the analytic path loss (ignored with ``draw``).
    """
    if draw is None and radio_map is not None and instance.network is not None:
        draw = channel_for(instance, (channel or ChannelParams()), seed, radio_map)
    ev = _evaluate(instance, plan, channel, seed, draw, interference)
    if objective is not None and objective.kind == "rate_aware":
        ev = Evaluation(ev.collisions, ev.rate_bps, ev.sinr_db, ev.interference, objective.parts(instance, plan))
    return ev


def _evaluate(instance: Instance, plan: Plan, channel: ChannelParams | None, seed: int | np.random.Generator,
              draw: ChannelDraw | None, interference: str | None) -> Evaluation:
    """:func:`evaluate` without the objective's parts."""
    params = channel or ChannelParams()
    if interference is not None:
        params = params.with_(interference=interference)
    coll = collisions(instance, plan)
    net = instance.network
    if net is None:
        return Evaluation(coll, None, None, params.interference)
    if draw is None:
        draw = channel_for(instance, params, seed)
    n = instance.n
    t = plan.service_start(n)[1:]
    if np.any(np.isnan(t)):
        raise ValueError("evaluate: the plan does not visit every node; validate it first")
    if not np.all(np.isfinite(t)):
        raise ValueError("evaluate: the plan has a start time that is not a finite number; validate it first")
    w = instance.service
    bs, beam = net.serve(instance.xy)
    gm = main_lobe_gain(net.beams, params.side_gain)
    gs = params.side_gain
    # in_sector[i, j]: node i lies in the sector of the beam serving node j
    beam_from = net.beams_seen_from_all(instance.xy)  # [n, B]
    paired_only = params.interference == "paired_only"
    p_w, noise, bw = params.power_w, params.noise_w, params.bandwidth_hz

    edges = np.unique(np.concatenate([t, t + w]))
    start_order = np.argsort(t, kind="stable")
    rate_acc = np.zeros(n)
    sinr_acc = np.zeros(n)
    worst = params.overlap_rule == "worst"
    rate_min = np.full(n, np.inf)
    sinr_min = np.full(n, np.inf)
    active: set[int] = set()
    s_ptr = 0
    for a, b in zip(edges[:-1], edges[1:]):
        # nodes whose interval covers [a, b)
        while s_ptr < n and t[start_order[s_ptr]] <= a + 1e-12:
            active.add(int(start_order[s_ptr]))
            s_ptr += 1
        active = {i for i in active if t[i] + w[i] > a + 1e-12}
        if not active or b - a <= 0:
            continue
        S = np.fromiter(active, dtype=int)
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
        frac = (b - a) / w[S]
        rate_acc[S] += frac * (bw * np.log2(1.0 + sinr)).mean(axis=0)
        sinr_acc[S] += frac * sinr.mean(axis=0)
        if worst:  # overlap_rule "worst": the worst piece counts for the whole interval
            rate_min[S] = np.minimum(rate_min[S], (bw * np.log2(1.0 + sinr)).mean(axis=0))
            sinr_min[S] = np.minimum(sinr_min[S], sinr.mean(axis=0))
    if worst:
        return Evaluation(coll, rate_min, 10.0 * np.log10(sinr_min), params.interference)
    return Evaluation(coll, rate_acc, 10.0 * np.log10(sinr_acc), params.interference)
