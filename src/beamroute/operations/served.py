"""Channel evaluation of a plan that serves only some visit nodes (cancelled tasks, a robot
down): :func:`evaluate_served` evaluates the served nodes with :func:`beamroute.evaluate.evaluate`
and reports per visit node (NaN where not served)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..channel import ChannelDraw, ChannelParams
from ..evaluate import RateInterval, channel_for, evaluate, mean_ci95, realisation_seeds
from ..feasibility import subinstance
from ..instance import Instance
from ..plan import Collision, Plan, collisions

__all__ = ["ServedEvaluation", "evaluate_served", "served_subproblem", "expected_served"]


@dataclass(frozen=True)
class ServedEvaluation:
    """Collisions (full numbering), the rate per visit node in bit/s (``[n]``, NaN where not
    served or without a network) and the overall rate (mean over served nodes, Mbps)."""

    collisions: list[Collision]
    rate_bps: np.ndarray | None
    overall_mbps: float | None
    interference: str


def served_subproblem(instance: Instance, plan: Plan) -> tuple[Instance, Plan, list[int]]:
    """The instance of the served nodes only, the plan renumbered on it, and the served nodes
    (1-based, sorted) — what :func:`evaluate_served` evaluates."""
    served = sorted(v for r in plan.routes for v in r)
    sub = subinstance(instance.replace(fleet=None, travel_model=None), served)
    new_id = {v: i + 1 for i, v in enumerate(served)}
    sub_plan = Plan(tuple(tuple(new_id[v] for v in r) for r in plan.routes), plan.start, plan.returns)
    return sub, sub_plan, served


def evaluate_served(
    instance: Instance, plan: Plan, channel: ChannelParams | None = None, seed: int = 0, coordination: bool = False
) -> ServedEvaluation:
    """Collisions and rates of ``plan`` on the nodes it serves (SPEC §6)."""
    params = channel or ChannelParams()
    coll = collisions(instance, plan)
    served = sorted(v for r in plan.routes for v in r)
    if instance.network is None or not served:
        return ServedEvaluation(coll, None, None, params.interference)
    sub, sub_plan, served = served_subproblem(instance, plan)
    ev = evaluate(sub, sub_plan, channel=params, seed=seed, coordination=coordination)
    rate = np.full(instance.n, np.nan)
    assert ev.rate_bps is not None
    rate[np.asarray(served) - 1] = ev.rate_bps
    return ServedEvaluation(coll, rate, ev.overall_mbps, ev.interference)


def expected_served(
    instance: Instance,
    plan: Plan,
    channel: ChannelParams | None = None,
    seed: int = 0,
    realisations: int = 30,
    coordination: bool = False,
) -> RateInterval | None:
    """The expected overall rate of the served nodes of ``plan`` over ``realisations``
    independent channel realisations (:func:`~beamroute.evaluate.realisation_seeds` of
    ``seed``), with its 95 % interval; ``per_node_mbps`` is ``[n]`` in the full numbering (NaN
    where not served). ``None`` without a network or a served node.

    Each visit node keeps **its own channel**: realisation r is drawn over every node of
    ``instance`` and the served ones are taken from it, so two plans of one instance that serve
    different nodes (one rejected a task, a robot was down) meet the same channel at every node
    they share — common random numbers, as :func:`~beamroute.evaluate.expected_rate`.

    Raises:
        ValueError: ``realisations`` < 1.
    """
    if isinstance(realisations, bool) or int(realisations) != realisations or realisations < 1:
        raise ValueError(f"evaluate: 'realisations' must be a whole number >= 1, got {realisations!r}")
    params = channel or ChannelParams()
    if instance.network is None or not any(plan.routes):
        return None
    sub, sub_plan, served = served_subproblem(instance, plan)
    idx = np.asarray(served) - 1
    overall, nodes = [], []
    for rng in realisation_seeds(seed, int(realisations)):
        full = channel_for(instance, params, rng)
        draw = ChannelDraw(full.gain[:, :, idx], full.los[:, idx])
        ev = evaluate(sub, sub_plan, channel=params, draw=draw, coordination=coordination)
        assert ev.rate_bps is not None
        overall.append(float(ev.rate_bps.mean()) / 1e6)
        nodes.append(ev.rate_bps / 1e6)
    per_node = np.full(instance.n, np.nan)
    per_node[idx] = np.mean(nodes, axis=0)
    x = np.asarray(overall)
    mean, ci = mean_ci95(x)
    return RateInterval(mean, ci, x, per_node)
