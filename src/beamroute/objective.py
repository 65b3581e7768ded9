"""What a plan is judged by: one :class:`Objective` (kind and weights) and its value.

* ``travel_time`` — the paper's objective (eq. 1 of MP-CUA / MP-CA): ``Σ T_ij x_ij`` over the
  used arcs, seconds, service excluded;
* ``makespan`` — the latest return to the depot, seconds;
* ``weighted`` — ``a·travel_time + b·makespan`` for ``weights = (a, b)``, both ≥ 0, not both 0;
* ``rate_aware`` — ``travel_time + λ·Σ w_ij·overlap_ij``: over the node pairs that may
  interfere (served from different BSs, :func:`~beamroute.channel.interference_weights`),
  ``w_ij`` the expected rate lost while both are served (Mbit/s, mean channel, no fading draws)
  times the seconds their service intervals overlap — the Mbit not delivered — weighted by
  ``λ = rate_weight``, **seconds of travel per Mbit lost**. ``λ = 0`` is MP-CUA's objective;
  with ``interference="paired_only"`` the weighted pairs are the beam pairs, and as ``λ → ∞``
  the optimum avoids every overlap on them (hard MP-CA) where MP-CA is feasible.

Soft windows (``Instance.late_weight``): every kind plus ``Σ_i late_weight_i ·
max(0, t_i − l_i)`` (:func:`lateness_cost`); optional tasks (``Instance.penalty``): plus the
penalties of the dropped nodes (:func:`drop_cost`); without them nothing changes.

Every engine reads its cost coefficients from :attr:`Objective.coefficients` and every reported
objective is :meth:`Objective.value` of the returned plan (:func:`beamroute.solvers.solve`
recomputes it), so there is one definition of each.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .channel import (
    INTERFERENCE_MODES,
    WEIGHT_FADING,
    ChannelParams,
    InterferenceWeights,
    interference_weights,
    joint_loss_factor,
)
from .errors import BeamrouteError
from .radio_maps import RadioMap
from .timing import pair_overlaps

if TYPE_CHECKING:  # typing only: plan imports nothing from here
    from .instance import Instance
    from .plan import Plan

__all__ = [
    "OVERLAP_CHARGES",
    "Objective",
    "OBJECTIVES",
    "ObjectiveError",
    "rate_pairs",
    "interference_cost",
    "RATE_AWARE_MAX_NODES",
    "lateness",
    "lateness_cost",
    "drop_cost",
]

#: ``rate_aware`` weighs every pair of visit nodes (n² weights): the most nodes it accepts.
RATE_AWARE_MAX_NODES = 2000

#: The objective kinds, in the order the CLI lists them.
OBJECTIVES: tuple[str, ...] = ("travel_time", "makespan", "weighted", "rate_aware")

#: largest ``rate_weight`` λ (s per Mbit): far past any trade-off (1 s of travel per bit lost), and
#: small enough that λ × the Mbit an instance can lose stays finite in every engine (CP-SAT's int64
#: scaling, the heuristic's and brute's float sums); the hard limit λ → ∞ is ``--scheme ca``.
RATE_WEIGHT_MAX: float = 1e6


class ObjectiveError(BeamrouteError, ValueError):
    """An unknown objective kind or invalid weights."""


@dataclass(frozen=True)
class Objective:
    """An objective kind with its weights.

    Attributes:
        kind: ``travel_time``, ``makespan``, ``weighted`` or ``rate_aware``.
        weights: ``(a, b)`` of ``a·travel_time + b·makespan``; only read for ``weighted``
            (the other kinds keep the default ``(1.0, 0.0)``).
        rate_weight: λ of ``rate_aware``, seconds of travel per Mbit lost to interference
            (≥ 0, finite); 0 for the other kinds.
        interference: the interference mode of ``rate_aware``'s weights (``all``: every
            cross-cell pair, the evaluator's default; ``paired_only``: the beam pairs).
        radio_map: per-BS path gains for ``rate_aware``'s weights instead of the analytic path
            loss (:class:`~beamroute.channel.RadioMap`; not written to solution files).
        weights_fading: how ``rate_aware``'s weights treat the fading
            (:func:`~beamroute.channel.interference_weights`): ``quadrature`` (default, averaged
            over it) or ``mean`` (the mean channel's rates, the weights before 0.8.0; what a
            solution file without the field was solved with).
    """

    kind: str = "travel_time"
    weights: tuple[float, float] = (1.0, 0.0)
    rate_weight: float = 0.0
    interference: str = "all"
    radio_map: RadioMap | None = field(default=None, repr=False)
    weights_fading: str = "quadrature"

    def __post_init__(self) -> None:
        if self.kind not in OBJECTIVES:
            raise ObjectiveError(f"unknown objective {self.kind!r}; use one of {', '.join(OBJECTIVES)}")
        try:
            a, b = (float(v) for v in self.weights)
        except (TypeError, ValueError):
            raise ObjectiveError(f"objective weights must be two numbers (a, b), got {self.weights!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)) or min(a, b) < 0 or a + b <= 0:
            raise ObjectiveError(f"objective weights need finite a, b >= 0, not both 0, got {self.weights!r}")
        object.__setattr__(self, "weights", (a, b))
        lam = self.rate_weight
        if (
            isinstance(lam, bool)
            or not isinstance(lam, (int, float, np.integer, np.floating))
            or not (math.isfinite(lam) and 0 <= lam <= RATE_WEIGHT_MAX)
        ):
            raise ObjectiveError(
                f"rate_weight must be a number in [0, {RATE_WEIGHT_MAX:g}] (s per Mbit; "
                f"for the limit λ → ∞ use scheme 'ca'), got {lam!r}"
            )
        if lam and self.kind != "rate_aware":
            raise ObjectiveError(f"rate_weight is the weight of objective 'rate_aware', not of {self.kind!r}")
        if self.interference not in INTERFERENCE_MODES:
            raise ObjectiveError(f"unknown interference mode {self.interference!r}; use one of {INTERFERENCE_MODES}")
        object.__setattr__(self, "rate_weight", float(lam) + 0.0)  # + 0.0: -0.0 is 0
        if self.weights_fading not in WEIGHT_FADING:
            raise ObjectiveError(f"unknown weights_fading {self.weights_fading!r}; use one of {WEIGHT_FADING}")

    @property
    def coefficients(self) -> tuple[float, float]:
        """``(a, b)`` such that the objective is ``a·travel_time + b·makespan`` (for
        ``rate_aware`` plus the interference term: ``(1, 0)``)."""
        if self.kind in ("travel_time", "rate_aware"):
            return (1.0, 0.0)
        if self.kind == "makespan":
            return (0.0, 1.0)
        return self.weights

    def combine(self, travel_time: float, makespan: float, interference_mbit: float = 0.0) -> float:
        """The objective of a plan with this travel time and makespan (seconds) and, for
        ``rate_aware``, this interference (Mbit, :func:`interference_cost`)."""
        if self.kind == "travel_time":
            return travel_time
        if self.kind == "makespan":
            return makespan
        if self.kind == "rate_aware":
            return travel_time + self.rate_weight * interference_mbit
        a, b = self.weights
        return a * travel_time + b * makespan

    def value(
        self, instance: Instance, plan: Plan, *, travel_time: float | None = None, makespan: float | None = None
    ) -> float:
        """The objective of ``plan`` on ``instance``, seconds (or weighted seconds); with soft
        windows plus their lateness cost :func:`lateness_cost`.

        ``travel_time`` / ``makespan`` (seconds) replace the plan's own when given: a re-planned
        shift drives legs its routes do not show (a detour from mid-leg, a delay), so its
        schedule passes what its robots really drove; the interference and lateness terms are
        always those of the plan's service starts."""
        travel = plan.travel_time(instance) if travel_time is None and self.kind != "makespan" else travel_time
        span = plan.makespan() if makespan is None else makespan
        if self.kind == "rate_aware":
            assert travel is not None
            base = self.combine(travel, span, interference_cost(instance, plan, self))
        else:
            base = self.combine(0.0 if travel is None else travel, span)
        if instance.late_weight is not None:
            base += lateness_cost(instance, plan)
        return base if instance.penalty is None else base + drop_cost(instance, plan)

    def parts(self, instance: Instance, plan: Plan) -> dict[str, float]:
        """The objective's parts: ``travel_time_s`` and, for ``rate_aware``,
        ``interference_mbit`` (Σ w_ij·overlap_ij) and ``interference_cost_s`` (λ times it); with
        soft windows ``lateness_cost_s`` (:func:`lateness_cost`)."""
        out = {"travel_time_s": plan.travel_time(instance)}
        if self.kind == "rate_aware":
            mbit = interference_cost(instance, plan, self)
            out["interference_mbit"] = mbit
            out["interference_cost_s"] = self.rate_weight * mbit
        if instance.late_weight is not None:  # soft windows
            out["lateness_cost_s"] = lateness_cost(instance, plan)
        if instance.penalty is not None:  # optional tasks
            out["drop_cost_s"] = drop_cost(instance, plan)
        return out

    def to_dict(self) -> dict[str, object]:
        """The objective spec of the solution file (``docs/formats.md``)."""
        out: dict[str, object] = {"kind": self.kind}
        if self.kind == "weighted":
            out["weights"] = list(self.weights)
        if self.kind == "rate_aware":
            out["rate_weight_s_per_mbit"] = self.rate_weight
            out["interference"] = self.interference
            out["weights_fading"] = self.weights_fading
            if self.radio_map is not None:
                out["radio_map"] = self.radio_map.source
        return out

    def __str__(self) -> str:
        if self.kind == "weighted":
            return f"weighted({self.weights[0]:g}·travel_time + {self.weights[1]:g}·makespan)"
        if self.kind == "rate_aware":
            return f"rate_aware(travel_time + {self.rate_weight:g} s/Mbit·interference, {self.interference})"
        return self.kind


def drop_cost(instance: Instance, plan: Plan) -> float:
    """Optional tasks: the penalties (seconds) of the visit nodes the plan drops
    (:meth:`~beamroute.plan.Plan.dropped`); added to every objective kind by
    :meth:`Objective.value` (0 without optional tasks)."""
    if instance.penalty is None:
        return 0.0
    return float(sum(instance.penalty[v - 1] for v in plan.dropped(instance)))


def lateness(instance: Instance, plan: Plan) -> np.ndarray:
    """``[n]`` seconds: how late each visit node's service starts after its window closes
    (``max(0, t_i − l_i)``; 0 for unserved nodes), soft and hard windows alike."""
    t = plan.service_start(instance.n)[1:]
    with np.errstate(invalid="ignore"):
        late = np.where(np.isnan(t), 0.0, np.maximum(t - instance.windows[:, 1], 0.0))
    return late


def lateness_cost(instance: Instance, plan: Plan) -> float:
    """Soft windows: ``Σ_i late_weight_i · max(0, t_i − l_i)`` (0 without soft
    windows); added to every objective kind by :meth:`Objective.value`."""
    if instance.late_weight is None:
        return 0.0
    return float(np.dot(instance.late_weight, lateness(instance, plan)))


#: rate_pairs' cache: instance → {interference mode: weights} (instances are immutable).
_PAIRS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def rate_pairs(
    instance: Instance, interference: str = "all", radio_map: RadioMap | None = None, fading: str = "quadrature"
) -> InterferenceWeights:
    """The weighted pairs of ``rate_aware`` for ``instance`` (its network and nodes, the default
    channel, mode ``interference``, the path gains of ``radio_map`` if given, the fading treated
    as ``fading`` says), computed once per instance and cached.

    Raises:
        ObjectiveError: the instance has no network.
    """
    if instance.network is None:
        raise ObjectiveError(
            "objective 'rate_aware' needs an instance with a network (the weights come from "
            "its channel); use travel_time"
        )
    cache = _PAIRS.setdefault(instance, {})
    key = (interference, None if radio_map is None else id(radio_map), fading)
    if key not in cache:
        gain = None if radio_map is None else radio_map.gain(instance.xy, instance.network)
        cache[key] = (
            radio_map,
            interference_weights(instance.network, instance.xy, ChannelParams(interference=interference), gain, fading),
        )
    return cache[key][1]


#: How :func:`interference_cost` charges a moment when three or more robots are served at once.
OVERLAP_CHARGES = ("pairs", "once")


def interference_cost(
    instance: Instance, plan: Plan, objective: Objective | None = None, overlaps: str = "pairs"
) -> float:
    """``Σ w_ij·max(0, overlap_ij)`` over :func:`rate_pairs`, Mbit: the expected data lost to
    overlapping service of pairs served from different BSs (nodes not visited are skipped).

    ``overlaps="pairs"`` (what every engine optimises, and the objective's value) charges a
    moment when a node is interfered by several others as the sum of its pairs. ``"once"``
    charges it once, as one joint interference: on every piece of the time line the node's
    pairwise losses ``Σ_j ΔR_i(j)`` (cross-BS partners served in the piece) are scaled by
    :func:`~beamroute.channel.joint_loss_factor` of that set (≈ 0.8 for two interferers; 1 for
    one, so without multi-way overlaps both give the same Mbit); power-split partners of the
    same BS are charged as they are."""
    if overlaps not in OVERLAP_CHARGES:
        raise ObjectiveError(f"interference_cost: unknown overlaps {overlaps!r}; use one of {OVERLAP_CHARGES}")
    mode = objective.interference if objective is not None else "all"
    rmap = None if objective is None else objective.radio_map
    rp = rate_pairs(instance, mode, rmap, "quadrature" if objective is None else objective.weights_fading)
    if len(rp.pairs) == 0:
        return 0.0
    t = plan.service_start(instance.n)
    if overlaps == "once":
        return _cost_once(instance, t, rp, mode, rmap)
    ov, _ = pair_overlaps(t, instance.all_service, rp.pairs[:, 0], rp.pairs[:, 1])
    with np.errstate(invalid="ignore"):
        ov = np.where(ov > 0, ov, 0.0)
    return float(np.dot(rp.weights_mbps, ov))


def _cost_once(
    instance: Instance, t: np.ndarray, rp: InterferenceWeights, mode: str, radio_map: RadioMap | None
) -> float:
    """:func:`interference_cost` with ``overlaps="once"``: a sweep over the pieces of the time line."""
    assert instance.network is not None and rp.drops_mbps is not None
    net = instance.network
    start = t[1 : instance.n + 1]
    w = instance.service
    served = ~np.isnan(start)
    edges = np.unique(np.concatenate([start[served], start[served] + w[served]]))
    bs, _ = net.serve(instance.xy)
    pi, pj = rp.pairs[:, 0] - 1, rp.pairs[:, 1] - 1
    params = ChannelParams(interference=mode)
    gain = None if radio_map is None else radio_map.gain(instance.xy, net)
    factors: dict[tuple[int, tuple[int, ...]], float] = {}
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a <= 0:
            continue
        with np.errstate(invalid="ignore"):
            on = served & (start <= a + 1e-12) & (start + w > a + 1e-12)
        live = np.flatnonzero(on[pi] & on[pj])
        if not len(live):
            continue
        for node in np.unique(np.concatenate([pi[live], pj[live]])):
            as_i, as_j = live[pi[live] == node], live[pj[live] == node]
            partners = np.concatenate([pj[as_i], pi[as_j]])
            drops = np.concatenate([rp.drops_mbps[as_i, 0], rp.drops_mbps[as_j, 1]])
            cross = bs[partners] != bs[node]
            f = 1.0
            if cross.sum() >= 2:
                key = (int(node), tuple(sorted(int(v) for v in partners[cross])))
                if key not in factors:
                    factors[key] = joint_loss_factor(net, instance.xy, key[0], key[1], params, gain)
                f = factors[key]
            total += (b - a) * (f * float(drops[cross].sum()) + float(drops[~cross].sum()))
    return total
