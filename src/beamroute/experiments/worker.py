"""One task of the sweep, as run by a worker: generate, solve both schemes, evaluate.

:func:`run_task` never raises: whatever goes wrong is returned as a record with
``"state": "failed"`` and the error, so one bad task never stops a sweep.

What a task does (SPEC §7):

1. generate the instance of (scenario, n, run) from its derived seed;
2. solve MP-CUA and MP-CA on it (one thread, fixed solver seed: deterministic);
3. **tie-break** (``tie_break="seeded"``): reversing a route keeps its length but moves every
   arrival time, so the 2^K reversal variants of the CUA plan are all optimal and differ in
   their collisions. They are put in a canonical order (each route in the orientation that
   starts at its smaller end, routes sorted), and one is chosen uniformly with the task's
   tie-break seed — so the chosen CUA plan does not depend on which orientation an engine
   happens to return. The collisions and gains of *every* CUA variant are recorded. For MP-CA:
   if the chosen CUA plan is collision-free and as short as the MP-CA optimum, it *is* an
   MP-CA optimum and is kept (a run without collisions compares a plan with itself); otherwise
   the same rule (next draw of the same generator) picks among the collision-free reversal
   variants of the engine's MP-CA plan, which are equally optimal MP-CA plans;
4. draw the channel once (common random numbers) and evaluate both plans, and every CUA
   variant, under both interference modes (``all``, ``paired_only``), and the two headline
   plans also at the extra noise figures (same plans, same draw).
"""

from __future__ import annotations

import os
import time
import traceback
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ..channel import ChannelParams
from ..evaluate import channel_for, evaluate, realisation_seeds
from ..instance import Instance, generate
from ..objective import RATE_WEIGHT_MAX, Objective, interference_cost
from ..plan import Plan
from ..solvers import solve
from ..verify.plan_checks import validate
from .config import NETWORK_DEFAULTS, Task, channel_seed, instance_seed, realisation_seed, tie_break_seed
from .regime import mean_ci

__all__ = ["run_task", "build_instance", "reversal_variants", "canonical_routes", "limit_threads"]

_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


def limit_threads() -> None:
    """One thread per worker for the numeric libraries (the solvers get ``threads=1``)."""
    for var in _THREAD_VARS:
        os.environ[var] = "1"


def build_instance(task: Task) -> Instance:
    """The instance of a task (same task, same instance, in any process)."""
    cfg = task.config
    paper_net = all(getattr(cfg, k) == v for k, v in NETWORK_DEFAULTS.items())
    sinr_channel = cfg.channel if cfg.conflicts == "sinr" and cfg.channel_model is not None else None
    return generate(
        task.scenario,
        task.n,
        cfg.robots,
        instance_seed(cfg.master_seed, task.scenario, task.n, task.run),
        network=None if paper_net else cfg.network(),
        conflicts=cfg.conflicts,
        service_s=cfg.service_s,
        channel=sinr_channel,
    )


def canonical_routes(routes: Iterable[Sequence[int]]) -> list[tuple[int, ...]]:
    """Each route oriented to start at its smaller end node, the routes sorted."""
    out = [tuple(r) if r[0] <= r[-1] else tuple(reversed(r)) for r in routes if len(r)]
    return sorted(out)


def reversal_variants(routes: Iterable[Sequence[int]]) -> list[tuple[int, list[tuple[int, ...]]]]:
    """The distinct reversal variants of a set of routes, as ``(mask, routes)`` in mask order.

    Bit k of ``mask`` reverses the k-th canonical route; masks that only reverse one-node
    routes (no change) are dropped, so every listed variant is a different plan.
    """
    canon = canonical_routes(routes)
    flippable = [k for k, r in enumerate(canon) if len(r) > 1]
    out = []
    for bits in range(2 ** len(flippable)):
        mask = sum(1 << flippable[q] for q in range(len(flippable)) if bits >> q & 1)
        out.append((mask, [tuple(reversed(r)) if mask >> k & 1 else r for k, r in enumerate(canon)]))
    return out


def _variants(instance, plan, scheme: str):
    """The reversal variants of ``plan`` that are valid for ``scheme`` (for ``ca``: collision-free),
    as ``(mask, Plan)``; all have the plan's travel time."""
    out = []
    for mask, routes in reversal_variants(plan.routes):
        p = Plan.from_routes(instance, routes)
        if not validate(instance, p, scheme):
            out.append((mask, p))
    return out


def _mask_of(routes, variants) -> int | None:
    want = sorted(tuple(r) for r in routes)
    for mask, rs in variants:
        if sorted(rs) == want:
            return mask
    return None


def _num(x: float | None) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def _scheme_record(instance, result, plan, scheme: str) -> dict[str, Any]:
    rec: dict[str, Any] = {
        "status": result.status.value,
        "solver": result.solver,
        "objective_s": _num(result.objective),
        "bound_s": _num(result.bound),
        "gap": _num(result.gap),
        "runtime_s": round(float(result.runtime), 6),
        "message": result.message[:500] if not result.status.has_plan else "",
        "routes": None,
        "valid": False,
    }
    if plan is not None:
        rec["routes"] = [list(r) for r in plan.routes]
        rec["valid"] = not validate(instance, plan, scheme)
        rec["travel_s"] = plan.travel_time(instance)
    return rec


def _rates(instance, plan, params, draw, noise_figures) -> dict[str, Any]:
    ev_all = evaluate(instance, plan, channel=params, draw=draw, interference="all")
    ev_pair = evaluate(instance, plan, channel=params, draw=draw, interference="paired_only")
    out: dict[str, Any] = {
        "collisions": len(ev_all.collisions),
        "collision_pairs": [list(c.nodes) for c in ev_all.collisions],
        "rate_all_mbps": ev_all.overall_mbps,
        "rate_paired_mbps": ev_pair.overall_mbps,
        # the same plan and draw on a network that time-shares its conflict pairs (docs/channels.md)
        "rate_coord_mbps": evaluate(
            instance, plan, channel=params, draw=draw, interference="all", coordination=True
        ).overall_mbps,
        "rate_nf_all_mbps": {},
    }
    for nf in noise_figures:
        ev = evaluate(instance, plan, channel=params.with_(noise_figure_db=nf), draw=draw, interference="all")
        out["rate_nf_all_mbps"][f"{nf:g}"] = ev.overall_mbps
    return out


def _solve_task(task: Task) -> dict[str, Any]:
    cfg = task.config
    inst = build_instance(task)
    rec: dict[str, Any] = {"n_conflicts": int(len(inst.conflicts))}
    results = {}
    for scheme in ("cua", "ca"):
        results[scheme] = solve(inst, scheme, cfg.solver, cfg.options, params=cfg.params)

    # --- tie-break among equally optimal plans (route reversals), one seeded rule for both schemes
    rng = np.random.default_rng(tie_break_seed(cfg.master_seed, task.scenario, task.n, task.run))
    rec["tie_break"] = {"rule": cfg.tie_break}
    plans: dict[str, Any] = {}
    variants: list[tuple[int, Any]] = []  # the CUA variants, evaluated below
    for scheme in ("cua", "ca"):
        plan = results[scheme].plan
        plans[scheme] = plan
        if plan is None:
            continue
        options = _variants(inst, plan, scheme)
        solver_mask = _mask_of(plan.routes, reversal_variants(plan.routes))
        pick = int(rng.integers(len(options))) if options else None
        chosen_mask = solver_mask
        same_as_cua = False
        if cfg.tie_break == "seeded" and pick is not None:
            chosen_mask, plans[scheme] = options[pick]
            cua = plans.get("cua")
            if (
                scheme == "ca"
                and cua is not None
                and results["ca"].objective is not None
                and cua.travel_time(inst) <= results["ca"].objective + 1e-9 * max(1.0, results["ca"].objective)
                and not validate(inst, cua, "ca")
            ):
                # the chosen CUA plan is collision-free and no longer, hence an MP-CA optimum: keep it, so
                # that a run without collisions compares a plan with itself (gain exactly 0)
                plans[scheme] = cua
                chosen_mask = _mask_of(cua.routes, reversal_variants(cua.routes))
                same_as_cua = True
        rec["tie_break"][scheme] = {
            "chosen_mask": chosen_mask,
            "solver_mask": solver_mask,
            "variants": len(options),
            "same_as_cua": same_as_cua,
        }
        if scheme == "cua":
            variants = options

    params = ChannelParams(draws=cfg.draws, noise_figure_db=cfg.noise_figure_db, model=cfg.channel_model)
    draw = channel_for(
        inst, params, np.random.default_rng(channel_seed(cfg.master_seed, task.scenario, task.n, task.run))
    )
    schemes = {}
    for scheme in ("cua", "ca"):
        srec = _scheme_record(inst, results[scheme], plans[scheme], scheme)
        if plans[scheme] is not None:
            srec.update(_rates(inst, plans[scheme], params, draw, cfg.noise_figures_db))
        schemes[scheme] = srec
    rec["schemes"] = schemes

    # --- every equally optimal CUA variant against the CA plan
    ca_all = schemes["ca"].get("rate_all_mbps")
    ca_pair = schemes["ca"].get("rate_paired_mbps")
    var_rows = []
    for mask, p in variants:
        ea = evaluate(inst, p, channel=params, draw=draw, interference="all")
        ep = evaluate(inst, p, channel=params, draw=draw, interference="paired_only")
        var_rows.append(
            {
                "mask": mask,
                "collisions": len(ea.collisions),
                "rate_all_mbps": ea.overall_mbps,
                "rate_paired_mbps": ep.overall_mbps,
                "gain_all": None if ca_all is None else ca_all / ea.overall_mbps - 1.0,
                "gain_paired": None if ca_pair is None else ca_pair / ep.overall_mbps - 1.0,
            }
        )
    rec["variants"] = var_rows
    if cfg.realisations:
        best, rec["best5"] = _best_within(task, inst, plans, params, draw)
        rec["expected"] = _expected(task, inst, {**plans, "best5": best}, params)
    return rec


#: the travel budget of the regime table's best plan, % above MP-CUA's travel
BEST_WITHIN_PCT = 5.0


def _best_within(
    task: Task, inst: Instance, plans: dict[str, Any], params: ChannelParams, draw
) -> tuple[Plan | None, dict[str, Any]]:
    """The highest-rate plan on the task's single ``draw`` among MP-CUA, MP-CA and the rate_aware
    plans of ``config.rate_aware`` whose travel is within :data:`BEST_WITHIN_PCT` % of MP-CUA's
    (scored afterwards on independent realisations, so the pick does not flatter itself)."""
    cfg = task.config
    cua = plans["cua"]
    if cua is None:
        return None, {}
    cands: list[tuple[str, Plan]] = [("MP-CUA", cua)] + ([("MP-CA", plans["ca"])] if plans["ca"] is not None else [])
    lost = interference_cost(inst, cua)
    lam0 = cua.travel_time(inst) / lost if lost > 0 else 0.0
    prev = cua
    for rel in sorted(cfg.rate_aware) if lam0 > 0 else ():
        lam = min(rel * lam0, RATE_WEIGHT_MAX)
        r = solve(
            inst,
            "cua",
            "heuristic",
            objective=Objective("rate_aware", rate_weight=lam),
            seed=cfg.solver_seed,
            threads=1,
            initial=prev.routes,
            params={"iterations": cfg.rate_aware_iterations},
        )
        if r.plan is not None and not validate(inst, r.plan, "cua"):
            cands.append((f"rate_aware λ0×{rel:g}", r.plan))
            prev = r.plan
    limit = cua.travel_time(inst) * (1 + BEST_WITHIN_PCT / 100.0) + 1e-9
    scored = [
        (evaluate(inst, p, channel=params, draw=draw, interference="all").overall_mbps or 0.0, name, p)
        for name, p in cands
        if p.travel_time(inst) <= limit
    ]
    rate, name, plan = max(scored, key=lambda x: x[0])
    return plan, {"label": name, "travel_s": plan.travel_time(inst), "draw_mbps": rate, "candidates": len(cands)}


def _expected(task: Task, inst: Instance, plans: dict[str, Any], params: ChannelParams) -> dict[str, Any]:
    """Expected rates over ``realisations`` independent channels (their own seed stream,
    :func:`~beamroute.evaluate.realisation_seeds`: the realisations of
    :func:`~beamroute.evaluate.expected_rate`, drawn once and shared by every plan): each scheme's
    plan and the best plan within 5 % travel (``all`` interference, at every noise figure), the
    MP-CUA plan on a coordinated network (``cua_coord``), and the ceiling, every node served alone
    (one robot visiting them all: no two served at once, so no interference and the full power),
    which no planner can beat. Each is ``{"mbps", "ci95"}`` (Student t over the realisations),
    under the noise figure's key (``"0"``, ``"7.3"``)."""
    cfg = task.config
    seed = realisation_seed(cfg.master_seed, task.scenario, task.n, task.run)
    draws = [channel_for(inst, params, rng) for rng in realisation_seeds(seed, cfg.realisations)]
    alone = Plan.from_routes(inst, [list(range(1, inst.n + 1))] + [[] for _ in range(inst.robots - 1)])
    scored = (
        ("cua", plans["cua"], False),
        ("ca", plans["ca"], False),
        ("best5", plans.get("best5"), False),
        ("cua_coord", plans["cua"], True),
        ("ceiling", alone, False),
    )
    out: dict[str, Any] = {"realisations": cfg.realisations, "seed": seed}
    for nf in (cfg.noise_figure_db, *cfg.noise_figures_db):
        p = params.with_(noise_figure_db=nf)
        block: dict[str, Any] = {}
        for name, plan, coord in scored:
            if plan is None:
                continue
            x = [
                evaluate(inst, plan, channel=p, draw=d, interference="all", coordination=coord).overall_mbps or 0.0
                for d in draws
            ]
            mean, half = mean_ci(x)
            block[name] = {"mbps": mean, "ci95": [mean - half, mean + half]}
        out[f"{nf:g}"] = block
    return out


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; return its record (``state`` ``done`` or ``failed``), never raise.

    Thread limits are the executor's business (the process pool's initializer calls
    :func:`limit_threads`; Dask's nanny sets the same variables); the engines get ``threads=1``.
    """
    t0 = time.perf_counter()
    seed_args = (task.config.master_seed, task.scenario, task.n, task.run)
    base = {
        "format": task.config.result_params()["format"],
        "key": task.key(),
        "inputs": task.inputs(),
        "seeds": {
            "master": task.config.master_seed,
            "instance_spawn_key": list(task.spawn_key()),
            "channel_spawn_key": list(channel_seed(*seed_args).spawn_key),
            "tie_break_spawn_key": list(tie_break_seed(*seed_args).spawn_key),
        },
    }
    try:
        rec = _solve_task(task)
        rec.update(base, state="done")
    except Exception as exc:  # noqa: BLE001 - a failing task is recorded, never fatal
        rec = {
            **base,
            "state": "failed",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=8),
        }
    rec["task_wall_s"] = round(time.perf_counter() - t0, 6)
    return rec
