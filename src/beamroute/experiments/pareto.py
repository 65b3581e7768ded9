"""The travel–throughput front of one instance (``beamroute pareto``).

Interference-aware planning trades travel for throughput; the paper's two schemes are two
points of that trade-off. :func:`pareto` computes more of it:

* **MP-CUA** (the travel optimum, no interference constraint) and **MP-CA** on the instance's
  own conflict graph (the paper's point);
* **rate_aware** plans (:class:`~beamroute.objective.Objective`, ``travel + λ·Mbit lost``) for a
  sweep of λ; by default λ is a grid relative to ``λ₀ = travel(CUA) / Mbit lost(CUA)``, the λ at
  which the CUA plan's interference cost equals its travel, so the grid fits every instance;
* **MP-CA on wider conflict graphs** (``main_lobe``, ``sinr`` at several thresholds, and
  ``cross_cell``: every pair of nodes of different cells): other hard ways of buying rate with
  travel.

Each plan also brings its best-rate *route reversal* (the same routes, some run backwards: the
same travel on a symmetric travel matrix, other times, so other overlaps) as a point of its own
when that reversal is valid and has a higher rate — MP-CUA's best reversal is the best of its
equally short plans.

Every plan is validated (:func:`~beamroute.verify.plan_checks.validate`) and evaluated under the ``all``
interference model with one channel draw (common random numbers: every plan meets the same
fading, :func:`~beamroute.evaluate.channel_for`); the reversals are picked on that draw. Then
every point is scored on ``realisations`` independent channel realisations (a seed stream no
plan was chosen on, :func:`~beamroute.evaluate.realisation_seeds`), the same for every point:
its expected rate and 95 % interval. A point is dominated when another has no more travel and
no less rate — the expected rate when there are realisations, else the draw's —, one of them
strictly; :func:`non_dominated` keeps the others.
"""

from __future__ import annotations

import csv
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..channel import ChannelParams
from ..channel_models import ChannelModel
from ..errors import BeamrouteError, ErrorKind
from ..evaluate import Evaluation, channel_for, evaluate, mean_ci95, realisation_seeds
from ..formats import write_solution
from ..formats.atomic import atomic_write_text
from ..instance import Instance, with_conflict_model
from ..objective import RATE_WEIGHT_MAX, Objective, interference_cost
from ..plan import Plan, collisions
from ..plotting.front import plot_front
from ..plotting.save import save_figure
from ..radio_maps import RadioMap
from ..solvers import solve
from ..solvers.options import EngineParams
from ..solvers.registry import offers
from ..solvers.result import Result, Status
from ..timing import reversals
from ..verify.plan_checks import validate

__all__ = [
    "ParetoSettings",
    "FrontPoint",
    "Front",
    "pareto",
    "non_dominated",
    "write_front",
    "REL_LAMBDAS",
    "FRONT_COLUMNS",
    "NoFrontError",
]

#: The default λ grid, in units of λ₀ = travel(CUA) / Mbit lost(CUA) (8 values).
REL_LAMBDAS: tuple[float, ...] = (0.003, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
#: The default wider conflict graphs for MP-CA: (model, threshold_db or None).
CONFLICT_SWEEP: tuple[tuple[str, float | None], ...] = (("main_lobe", None), ("sinr", 20.0), ("sinr", 10.0))
#: Columns of ``front.csv`` (and ``points.csv``, which adds ``dominated``).
FRONT_COLUMNS = (
    "label",
    "travel_time_s",
    "rate_mbps",
    "lambda",
    "plan",
    "scheme",
    "conflicts",
    "collisions",
    "interference_mbit",
    "extra_travel_pct",
    "rate_gain_pct",
    "expected_rate_mbps",
    "ci95_low_mbps",
    "ci95_high_mbps",
    "expected_gain_pct",
)


class NoFrontError(BeamrouteError, RuntimeError):
    """A valid instance without an MP-CUA plan (infeasible, or none found): there is no front."""

    default_kind = ErrorKind.NO_PLAN


@dataclass(frozen=True)
class ParetoSettings:
    """What :func:`pareto` sweeps and how it solves.

    Attributes:
        lambdas: λ values, s of travel per Mbit lost (absolute); ``None``: ``rel_lambdas × λ₀``.
        rel_lambdas: the grid relative to λ₀ used when ``lambdas`` is ``None``.
        conflict_sweep: wider conflict graphs for MP-CA, ``(model, threshold_db)``.
        solver: the engine of every plan (``heuristic``: anytime, any n; ``cpsat`` for small n).
        iterations: the heuristic's iterations per plan (deterministic with ``seed``).
        params: the engine's knobs (``None``: ``iterations`` for the heuristic, else its defaults).
        time_limit: seconds per plan for the other engines (``None``: none).
        seed: solver seed.
        channel_seed: seed of the one channel draw every plan is evaluated with.
        draws: fading draws per link of that evaluation.
        radio_map: per-BS path gains for the evaluation and the rate_aware weights.
        channel_model: the propagation model of the evaluation
            (:func:`~beamroute.channel_models.channel_model`; ``None``: the paper's). The
            rate_aware weights stay on the paper's model.
        realisations: independent channel realisations every point is scored on (its expected
            rate and 95 % interval; the front is judged on the expected rates); ``0``: the one
            draw only.
        realisation_seed: the seed of those realisations (``None``: ``channel_seed``; its
            spawned streams never repeat the one draw).
    """

    lambdas: tuple[float, ...] | None = None
    rel_lambdas: tuple[float, ...] = REL_LAMBDAS
    conflict_sweep: tuple[tuple[str, float | None], ...] = CONFLICT_SWEEP
    solver: str = "heuristic"
    iterations: int = 1500
    params: EngineParams | None = None
    time_limit: float | None = None
    seed: int = 0
    channel_seed: int = 0
    draws: int = 64
    radio_map: RadioMap | None = None
    channel_model: ChannelModel | None = None
    realisations: int = 30
    realisation_seed: int | None = None

    def __post_init__(self) -> None:
        r = self.realisations
        if isinstance(r, bool) or not isinstance(r, int) or r < 0:
            raise ValueError(f"pareto: realisations must be a whole number >= 0, got {r!r}")
        for name in ("lambdas", "rel_lambdas"):
            vals = getattr(self, name)
            if vals is not None and any(not (math.isfinite(v) and v >= 0) for v in vals):
                raise ValueError(f"pareto: {name} must be finite numbers >= 0, got {vals!r}")
        if self.lambdas is not None and any(v > RATE_WEIGHT_MAX for v in self.lambdas):
            raise ValueError(
                f"pareto: lambdas must be at most {RATE_WEIGHT_MAX:g} s per Mbit (MP-CA is the "
                f"limit λ → ∞ and is always on the sweep), got {self.lambdas!r}"
            )
        if self.iterations < 1:
            raise ValueError(f"pareto: iterations must be >= 1, got {self.iterations!r}")


@dataclass(frozen=True)
class FrontPoint:
    """One plan of the sweep, evaluated.

    Attributes:
        label: ``MP-CUA``, ``MP-CA``, ``rate_aware λ=…`` or ``MP-CA main_lobe`` / ``MP-CA sinr 10 dB``.
        scheme: the scheme it was solved as (``cua`` / ``ca``).
        conflicts: the conflict graph of its hard constraints (``none`` for ``cua``).
        lam: λ of a rate_aware plan, s per Mbit (``None`` otherwise).
        travel_time_s: its travel time, s.
        rate_mbps: its mean rate under ``all`` interference and the shared channel draw, Mbit/s.
        collisions: collisions on the instance's own conflict pairs.
        interference_mbit: Σ w_ij·overlap_ij (:func:`~beamroute.objective.interference_cost`).
        plan, result, instance: the plan, its solve result and the instance it was solved on
            (the instance with the wider conflict graph for those points).
    """

    label: str
    scheme: str
    conflicts: str
    lam: float | None
    travel_time_s: float
    rate_mbps: float
    collisions: int
    interference_mbit: float
    plan: Plan = field(repr=False)
    result: Result = field(repr=False)
    instance: Instance = field(repr=False)
    key: str = ""  #: the same point across instances: ``MP-CUA``, ``λ0×0.1``, ``MP-CA main_lobe`` …
    cua_collides: bool | None = None  #: MP-CA points: the MP-CUA plan collides on this conflict graph


@dataclass(frozen=True)
class Front:
    """The evaluated points (in solve order), which are non-dominated, λ₀, and the seconds spent."""

    points: list[FrontPoint]
    front: np.ndarray  # bool, per point
    lambda0: float
    seconds: float
    channel: ChannelParams = field(default_factory=ChannelParams)
    channel_seed: int = 0
    radio_map: RadioMap | None = None
    #: per point, its expected rate and 95 % interval ``(mean, low, high)`` Mbit/s over the
    #: independent realisations (``None``: ``realisations`` 0)
    expected: list[tuple[float, float, float]] | None = None
    realisations: int = 0  #: how many realisations ``expected`` is over

    def rates(self) -> list[float]:
        """Per point, the rate the front is judged on: the expected rate, else the one draw's."""
        return [p.rate_mbps for p in self.points] if self.expected is None else [e[0] for e in self.expected]

    def rate(self, point: FrontPoint) -> float:
        """The rate the front judges ``point`` on (:meth:`rates`), Mbit/s."""
        return self.rates()[next(i for i, q in enumerate(self.points) if q is point)]

    def interval(self, point: FrontPoint) -> tuple[float, float, float] | None:
        """``point``'s expected rate and 95 % interval ``(mean, low, high)`` Mbit/s, if scored."""
        return (
            None if self.expected is None else self.expected[next(i for i, q in enumerate(self.points) if q is point)]
        )

    @property
    def cua(self) -> FrontPoint:
        return next(p for p in self.points if p.label == "MP-CUA")

    @property
    def ca(self) -> FrontPoint | None:
        return next((p for p in self.points if p.label == "MP-CA"), None)

    def on_front(self) -> list[FrontPoint]:
        """The non-dominated points, by increasing travel."""
        pts = [(p, r) for p, f, r in zip(self.points, self.front, self.rates()) if f]
        return [p for p, _ in sorted(pts, key=lambda pr: (pr[0].travel_time_s, -pr[1]))]

    def best_within(self, extra_travel_pct: float) -> FrontPoint:
        """The highest-rate point (:meth:`rates`) whose travel is at most ``extra_travel_pct`` %
        above MP-CUA's."""
        limit = self.cua.travel_time_s * (1 + extra_travel_pct / 100.0) + 1e-9
        return max((pr for pr in zip(self.points, self.rates()) if pr[0].travel_time_s <= limit), key=lambda pr: pr[1])[
            0
        ]


def non_dominated(travel: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """``bool`` mask of the points no other point dominates (less travel is better, more rate is
    better; equal in both: the first is kept)."""
    travel, rate = np.asarray(travel, dtype=float), np.asarray(rate, dtype=float)
    keep = np.ones(len(travel), dtype=bool)
    for a in range(len(travel)):
        for b in range(len(travel)):
            if a == b:
                continue
            no_worse = travel[b] <= travel[a] and rate[b] >= rate[a]
            better = travel[b] < travel[a] or rate[b] > rate[a]
            if no_worse and (better or b < a):
                keep[a] = False
                break
    return keep


def _solve(instance: Instance, scheme: str, objective: Objective, s: ParetoSettings, initial: Plan | None) -> Result:
    """One plan of the sweep (the heuristic warm-started from ``initial``)."""
    kw: dict = {"objective": objective, "seed": s.seed}
    if offers(s.solver, lambda c: c.iteration_limit):
        kw["params"] = s.params if s.params is not None else {"iterations": s.iterations}
        if initial is not None and offers(s.solver, lambda c: c.initial):
            kw["initial"] = initial.routes
    else:
        if s.params is not None:
            kw["params"] = s.params
        if s.time_limit is not None:
            kw["time_limit"] = s.time_limit
    return solve(instance, scheme, s.solver, **kw)


def _point(
    label: str,
    lam: float | None,
    solved_on: Instance,
    base: Instance,
    r: Result,
    params: ChannelParams,
    draw,
    key: str = "",
    cua_plan: Plan | None = None,
) -> FrontPoint | None:
    """The evaluated point of a result (``None`` without a plan); the plan must validate on the
    instance it was solved on and, as MP-CUA, on the base instance."""
    if r.plan is None:
        return None
    problems = validate(solved_on, r.plan, r.scheme) + validate(base, r.plan, "cua")
    if problems:
        raise AssertionError(f"pareto: plan {label!r} fails validation: {problems[0]}")
    ev: Evaluation = evaluate(base, r.plan, channel=params, draw=draw, interference="all")
    assert ev.overall_mbps is not None  # the base instance has a network (checked by pareto)
    conflicts = "none" if r.scheme == "cua" else _conflict_name(solved_on)
    n_coll = len(collisions(base, r.plan))
    hit = None if cua_plan is None else bool(collisions(solved_on, cua_plan))
    return FrontPoint(
        label,
        r.scheme,
        conflicts,
        lam,
        r.plan.travel_time(base),
        ev.overall_mbps,
        n_coll,
        interference_cost(base, r.plan),
        r.plan,
        r,
        solved_on,
        key or label,
        hit,
    )


#: Route reversals are tried only up to this many multi-node routes (2^K variants).
MAX_REVERSAL_ROUTES = 6


def _best_reversal(p: FrontPoint, base: Instance, params: ChannelParams, draw) -> FrontPoint | None:
    """The valid route reversal of ``p``'s plan with the highest rate, as a point, if it beats ``p``
    (none for plans of more than :data:`MAX_REVERSAL_ROUTES` routes of two or more nodes)."""
    if sum(len(r) > 1 for r in p.plan.routes) > MAX_REVERSAL_ROUTES:
        return None
    best: tuple[float, Plan] | None = None
    for routes in list(reversals([list(r) for r in p.plan.routes]))[1:]:
        alt = Plan.from_routes(p.instance, routes)
        if validate(p.instance, alt, p.scheme) or validate(base, alt, "cua"):
            continue
        ev = evaluate(base, alt, channel=params, draw=draw, interference="all")
        assert ev.overall_mbps is not None
        if ev.overall_mbps > p.rate_mbps + 1e-9 and (best is None or ev.overall_mbps > best[0]):
            best = (ev.overall_mbps, alt)
    if best is None:
        return None
    rate, alt = best
    spec = p.result.objective_spec
    res = p.result.with_(
        plan=alt,
        objective=spec.value(p.instance, alt),
        bound=None,
        gap=None,
        status=Status.FEASIBLE,
        message=f"the best-rate route reversal of {p.label}'s plan",
    )
    return FrontPoint(
        f"{p.label} (best reversal)",
        p.scheme,
        p.conflicts,
        p.lam,
        alt.travel_time(base),
        rate,
        len(collisions(base, alt)),
        interference_cost(base, alt),
        alt,
        res,
        p.instance,
        f"{p.key} (best reversal)",
        p.cua_collides,
    )


def _wider(instance: Instance, model: str, threshold_db: float | None) -> Instance:
    """``instance`` with a wider conflict graph: a model of :mod:`beamroute.conflicts`, or
    ``cross_cell`` (every pair of nodes served by different BSs)."""
    if model == "cross_cell":
        assert instance.network is not None
        bs, _ = instance.network.serve(instance.xy)
        i, j = np.nonzero(np.triu(bs[:, None] != bs[None, :], k=1))
        return instance.replace(
            conflicts=np.stack([i + 1, j + 1], axis=1).reshape(-1, 2), conflict_spec={}, name=instance.name
        )
    return with_conflict_model(instance, model, **({} if threshold_db is None else {"threshold_db": threshold_db}))


def _conflict_name(instance: Instance) -> str:
    if not instance.conflict_spec:
        return "cross_cell"
    spec = instance.conflict_spec
    if "threshold_db" in spec:
        return f"{spec['model']} {spec['threshold_db']:g} dB"
    return instance.conflict_label


def pareto(instance: Instance, settings: ParetoSettings | None = None) -> Front:
    """The travel–throughput front of ``instance`` (see the module docstring).

    Raises:
        ValueError: the instance has no network (no rates).
        NoFrontError: no MP-CUA plan (infeasible, or none found by the engine).
    """
    s = settings or ParetoSettings()
    if instance.network is None:
        raise ValueError("pareto: the instance has no network, so there are no rates to trade travel for")
    t0 = time.perf_counter()
    params = ChannelParams(draws=s.draws, interference="all", model=s.channel_model)
    draw = channel_for(instance, params, s.channel_seed, s.radio_map)
    points: list[FrontPoint] = []

    def add(p: FrontPoint | None) -> None:
        if p is not None:
            points.append(p)

    cua_r = _solve(instance, "cua", Objective(), s, None)
    cua = _point("MP-CUA", None, instance, instance, cua_r, params, draw)
    if cua is None:
        raise NoFrontError(f"pareto: no MP-CUA plan, so no front ({cua_r.status.value}: {cua_r.message})")
    add(cua)
    add(_point("MP-CA", None, instance, instance, _solve(instance, "ca", Objective(), s, cua.plan), params, draw))
    lam0 = cua.travel_time_s / cua.interference_mbit if cua.interference_mbit > 0 else 0.0
    lambdas = s.lambdas if s.lambdas is not None else tuple(min(r * lam0, RATE_WEIGHT_MAX) for r in s.rel_lambdas)
    prev = cua.plan
    keys = {lam: f"λ0×{rel:g}" for rel, lam in zip(s.rel_lambdas, lambdas)} if s.lambdas is None else {}
    for lam in sorted(set(lambdas)):
        if lam <= 0:
            continue
        r = _solve(instance, "cua", Objective("rate_aware", rate_weight=lam, radio_map=s.radio_map), s, prev)
        p = _point(f"rate_aware λ={lam:.3g}", lam, instance, instance, r, params, draw, keys.get(lam, ""))
        add(p)
        if p is not None:
            prev = p.plan
    for model, thr in s.conflict_sweep:
        wide = _wider(instance, model, thr)
        add(
            _point(
                f"MP-CA {_conflict_name(wide)}",
                None,
                wide,
                instance,
                _solve(wide, "ca", Objective(), s, cua.plan),
                params,
                draw,
                cua_plan=cua.plan,
            )
        )
    points += [q for q in (_best_reversal(p, instance, params, draw) for p in list(points)) if q is not None]
    expected = None
    if s.realisations:
        seed = s.channel_seed if s.realisation_seed is None else s.realisation_seed
        expected = expected_rates(instance, [p.plan for p in points], params, seed, s.realisations, s.radio_map)
    rates = [p.rate_mbps for p in points] if expected is None else [e[0] for e in expected]
    mask = non_dominated(np.array([p.travel_time_s for p in points]), np.array(rates))
    return Front(
        points,
        mask,
        lam0,
        time.perf_counter() - t0,
        params,
        s.channel_seed,
        s.radio_map,
        expected,
        s.realisations if expected is not None else 0,
    )


def expected_rates(
    instance: Instance,
    plans: list[Plan],
    params: ChannelParams,
    seed: int,
    realisations: int,
    radio_map: RadioMap | None = None,
) -> list[tuple[float, float, float]]:
    """Each plan's expected overall rate under ``all`` interference over ``realisations``
    independent channel realisations of ``seed`` (:func:`~beamroute.evaluate.realisation_seeds`),
    every plan on the same ones, with its 95 % interval: ``(mean, low, high)`` Mbit/s."""
    draws = [channel_for(instance, params, rng, radio_map) for rng in realisation_seeds(seed, realisations)]
    out = []
    for plan in plans:
        x = [evaluate(instance, plan, channel=params, draw=d, interference="all").overall_mbps or 0.0 for d in draws]
        mean, (lo, hi) = mean_ci95(x)
        out.append((mean, lo, hi))
    return out


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "_", label.replace("λ=", "lambda_")).strip("_")


def _row(
    p: FrontPoint,
    cua: FrontPoint,
    plan_file: str,
    e: tuple[float, float, float] | None,
    e_cua: tuple[float, float, float] | None,
) -> dict[str, object]:
    expected: dict[str, object] = {
        "expected_rate_mbps": "",
        "ci95_low_mbps": "",
        "ci95_high_mbps": "",
        "expected_gain_pct": "",
    }
    if e is not None and e_cua is not None:
        expected = {
            "expected_rate_mbps": f"{e[0]:.6f}",
            "ci95_low_mbps": f"{e[1]:.6f}",
            "ci95_high_mbps": f"{e[2]:.6f}",
            "expected_gain_pct": f"{100 * (e[0] / e_cua[0] - 1):.4f}",
        }
    return {
        "label": p.label,
        "travel_time_s": f"{p.travel_time_s:.6f}",
        "rate_mbps": f"{p.rate_mbps:.6f}",
        "lambda": "" if p.lam is None else f"{p.lam:.6g}",
        "plan": plan_file,
        "scheme": p.scheme,
        "conflicts": p.conflicts,
        "collisions": p.collisions,
        "interference_mbit": f"{p.interference_mbit:.3f}",
        "extra_travel_pct": f"{100 * (p.travel_time_s / cua.travel_time_s - 1):.4f}",
        "rate_gain_pct": f"{100 * (p.rate_mbps / cua.rate_mbps - 1):.4f}",
        **expected,
    }


def _csv_text(rows: list[dict[str, object]], columns: tuple[str, ...]) -> str:
    import io  # lazy: only here

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def write_front(front: Front, out: str | Path) -> list[Path]:
    """Write ``out/front.csv`` (the non-dominated points by travel), ``out/points.csv`` (every
    point, with ``dominated``), ``out/plans/*.json`` (a solution file per point, evaluated with
    the shared draw) and ``out/front.png``; returns the paths."""
    out = Path(out)
    cua = front.cua
    files: dict[int, str] = {}
    written: list[Path] = []
    for k, p in enumerate(front.points):
        name = f"plans/{k:02d}_{_slug(p.label)}.json"
        files[id(p)] = name
        ev = evaluate(
            p.instance,
            p.plan,
            channel=front.channel,
            seed=front.channel_seed,
            objective=p.result.objective_spec,
            radio_map=front.radio_map,
        )
        written.append(write_solution(out / name, p.instance, p.result, ev))
    e_cua = front.interval(cua)
    rows = [_row(p, cua, files[id(p)], front.interval(p), e_cua) for p in front.on_front()]
    written.append(atomic_write_text(out / "front.csv", _csv_text(rows, FRONT_COLUMNS)))
    all_rows = [
        {**_row(p, cua, files[id(p)], front.interval(p), e_cua), "dominated": int(not f)}
        for p, f in zip(front.points, front.front)
    ]
    written.append(atomic_write_text(out / "points.csv", _csv_text(all_rows, (*FRONT_COLUMNS, "dominated"))))
    scored = front.expected is not None
    how = f"expected over {front.realisations} realisations, 95 % intervals" if scored else "one channel draw"
    ax = plot_front(
        [p.travel_time_s for p in front.points],
        front.rates(),
        [p.label for p in front.points],
        front.front.tolist(),
        title=f"travel vs rate ({front.channel.interference} interference; {how})",
        interval=None if front.expected is None else [(e[1], e[2]) for e in front.expected],
    )
    fig = ax.get_figure(root=True)
    assert fig is not None
    written.append(save_figure(fig, out / "front.png"))
    return written
