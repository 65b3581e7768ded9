"""Sections of ``report.md`` on what the paper leaves open: the choices of our channel
model with the effect of each measured, the engine's own tie choice beside the seeded rule, and
the reading of the paper's minimum gain.

Everything is recomputed from ``results.csv``: the instances from their seeds, the evaluated
plans from the ``routes`` column, the channel from the run's channel seed (the same draw as the
sweep), so the plans are the ones the headline numbers are about.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..channel import ChannelParams
from ..evaluate import channel_for, evaluate
from ..plan import Plan, collisions
from .config import channel_seed
from .paper import PAPER, _routes, task_of
from .report_numbers import ReportData, Row
from .worker import build_instance, reversal_variants

__all__ = ["OPEN_CHOICES", "open_choices_section", "engine_tie_section", "whisker_reading", "choice_gains"]

#: The choices the paper leaves open, each as (what, channel changes), ours first.
OPEN_CHOICES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("ours: power split, time-weighted partial overlaps, Nakagami m = 3 / 2, noise figure 0 dB", {}),
    ("no power split: every robot of a BS gets the full power", {"power_split": False}),
    ("partial overlaps count in full (worst piece for the whole interval)", {"overlap_rule": "worst"}),
    ("Nakagami m = 1 / 1 (Rayleigh)", {"nakagami_los": 1.0, "nakagami_nlos": 1.0}),
    ("Nakagami m = 5 / 3", {"nakagami_los": 5.0, "nakagami_nlos": 3.0}),
    ("noise figure 7 dB", {"noise_figure_db": 7.0}),
)


def _pairs_of(rows: Sequence[Row], scenario: str, n: int, runs: int) -> list[tuple[int, Row, Row]]:
    """(run, CUA row, CA row) of the first ``runs`` runs of a cell that have both plans."""
    by: dict[int, dict[str, Row]] = {}
    for r in rows:
        if r["scenario"] == scenario and int(r["n"]) == n and int(r["run"]) < runs and r.get("routes"):
            by.setdefault(int(r["run"]), {})[r["scheme"]] = r
    return [(run, d["cua"], d["ca"]) for run, d in sorted(by.items()) if "cua" in d and "ca" in d]


def choice_gains(data: ReportData, scenario: str, n: int, runs: int) -> list[dict[str, float]]:
    """Per :data:`OPEN_CHOICES` entry: the mean MP-CUA rate (Mbit/s) and the mean per-run gain (%)
    of MP-CA over MP-CUA under ``paired_only`` and ``all``, over the first ``runs`` runs of the cell
    (the same plans and the same fading as the sweep: the draw is made once, with our m, and only
    its fading shape changes with m — the LoS states and the uniforms behind them stay)."""
    cfg = data.config
    out = []
    cases = []
    for run, cua, ca in _pairs_of(data.rows, scenario, n, runs):
        inst = build_instance(task_of(cfg, scenario, n, run))
        cases.append(
            (inst, run, Plan.from_routes(inst, _routes(cua["routes"])), Plan.from_routes(inst, _routes(ca["routes"])))
        )
    for _, changes in OPEN_CHOICES:
        params = ChannelParams(draws=cfg.draws, noise_figure_db=cfg.noise_figure_db, model=cfg.channel_model).with_(
            **changes
        )
        res: dict[str, list[float]] = {"cua_all": [], "gain_all": [], "gain_paired": []}
        for inst, run, p_cua, p_ca in cases:
            draw = channel_for(inst, params, np.random.default_rng(channel_seed(cfg.master_seed, scenario, n, run)))
            for mode in ("all", "paired_only"):
                u = evaluate(inst, p_cua, channel=params, draw=draw, interference=mode).overall_mbps
                a = evaluate(inst, p_ca, channel=params, draw=draw, interference=mode).overall_mbps
                assert u is not None and a is not None
                res["gain_all" if mode == "all" else "gain_paired"].append(100 * (a / u - 1))
                if mode == "all":
                    res["cua_all"].append(u)
        out.append({k: float(np.mean(v)) if v else float("nan") for k, v in res.items()})
    return out


def open_choices_section(data: ReportData, runs: int = 20) -> list[str]:
    """### The choices the paper leaves open: each one's effect on the rates and the gain."""
    runs = min(runs, data.config.runs)
    L = [
        "### Choices the paper leaves open (same plans, same channel seeds)\n",
        f"Each row changes one of our choices and re-evaluates the MP-CUA and MP-CA plans of the first {runs} "
        "runs of every cell (the plans of `results.csv`, the run's channel seed). The paper's gain is the "
        "`paired_only` column; `all` is the physical model.\n",
        "| scenario | n | choice | mean MP-CUA rate (all) | mean gain, paired_only | mean gain, all |",
        "|---|---:|---|---:|---:|---:|",
    ]
    for s in data.scenarios:
        for n in sorted(data.summary[s]):
            for (what, _), g in zip(OPEN_CHOICES, choice_gains(data, s, n, runs)):
                L.append(
                    f"| {s} | {n} | {what} | {g['cua_all']:.1f} Mbps | {g['gain_paired']:.2f} % | "
                    f"{g['gain_all']:.2f} % |"
                )
    L.append("")
    return L


def _engine_variant(inst, routes: list[list[int]], mask: int | None) -> Plan | None:
    """The reversal variant of ``routes`` that the engine returned (``mask`` in canonical order)."""
    for m, rs in reversal_variants(routes):
        if m == mask:
            return Plan.from_routes(inst, [list(r) for r in rs])
    return None


def engine_tie_section(data: ReportData) -> list[str]:
    """### The engine's own tie choice beside the seeded rule: how often each CUA plan collides
    and the gain MP-CA has over it."""
    cfg = data.config
    L = [
        "### The engine's own tie choice beside the seeded rule\n",
        f"Among the equally short MP-CUA plans (route reversals) the study evaluates the one the seeded rule "
        f"picks; the engine (`{cfg.solver}`) returned one of its own (`solver_variant_mask`). The paper's "
        "numbers come from its MILP's own choice. Same instances, same channel seeds:\n",
        "| scenario | n | MP-CUA plans with a collision: seeded rule | engine's own choice | mean gain over "
        "the seeded CUA plan (paired_only / all) | over the engine's own (paired_only / all) |",
        "|---|---:|---:|---:|---|---|",
    ]
    params = ChannelParams(draws=cfg.draws, noise_figure_db=cfg.noise_figure_db, model=cfg.channel_model)
    for s in data.scenarios:
        for n in sorted(data.summary[s]):
            seeded = own = total = 0
            g_seed: dict[str, list[float]] = {"all": [], "paired_only": []}
            g_own: dict[str, list[float]] = {"all": [], "paired_only": []}
            for run, cua, ca in _pairs_of(data.rows, s, n, cfg.runs):
                inst = build_instance(task_of(cfg, s, n, run))
                chosen = Plan.from_routes(inst, _routes(cua["routes"]))
                mine = _engine_variant(inst, _routes(cua["routes"]), cua.get("solver_variant_mask"))
                if mine is None:
                    continue
                total += 1
                seeded += bool(collisions(inst, chosen))
                own += bool(collisions(inst, mine))
                draw = channel_for(inst, params, np.random.default_rng(channel_seed(cfg.master_seed, s, n, run)))
                p_ca = Plan.from_routes(inst, _routes(ca["routes"]))
                for mode in ("all", "paired_only"):
                    a = evaluate(inst, p_ca, channel=params, draw=draw, interference=mode).overall_mbps
                    for plan, acc in ((chosen, g_seed), (mine, g_own)):
                        u = evaluate(inst, plan, channel=params, draw=draw, interference=mode).overall_mbps
                        assert u is not None and a is not None
                        acc[mode].append(100 * (a / u - 1))
            if not total:
                continue
            L.append(
                f"| {s} | {n} | {seeded}/{total} | {own}/{total} | "
                f"{np.mean(g_seed['paired_only']):.2f} % / {np.mean(g_seed['all']):.2f} % | "
                f"{np.mean(g_own['paired_only']):.2f} % / {np.mean(g_own['all']):.2f} % |"
            )
    L.append("")
    return L


def whisker_reading(data: ReportData, s: str) -> str:
    """The paper's minimum gain read as a whisker-to-whisker comparison, and ours read the same way."""
    p = PAPER.get(s, {})
    if "gain_min" not in p or "min_increase_mbps" not in p:
        return ""
    base = p["min_increase_mbps"] / (p["gain_min"] / 100)
    ours = []
    for n in sorted(data.summary[s]):
        pairs = _pairs_of(data.rows, s, n, data.config.runs)
        if not pairs:
            continue
        for col in ("rate_paired_mbps", "rate_all_mbps"):
            u = [float(c[col]) for _, c, _ in pairs if c.get(col) is not None]
            a = [float(r[col]) for _, _, r in pairs if r.get(col) is not None]
            if u and a:
                ours.append((col, n, 100 * (max(a) / max(u) - 1), max(a) - max(u)))
    text = (
        f"whisker-to-whisker reading: {p['min_increase_mbps']} / {p['gain_min'] / 100:.4f} = {base:.1f} Mbps, "
        f"the top of the paper's MP-CUA range — so its 7.34 % compares the top whiskers (largest MP-CA rate over "
        f"largest MP-CUA rate at one n), not a per-run minimum"
    )
    for col, label in (("rate_paired_mbps", "paired_only"), ("rate_all_mbps", "all")):
        vals = [o for o in ours if o[0] == col]
        if vals:
            low = min(vals, key=lambda o: o[2])
            text += (
                f"; ours read so ({label}): smallest over n {low[2]:.2f} % ({low[3]:+.1f} Mbps, n = {low[1]}), "
                f"largest {max(o[2] for o in vals):.2f} %"
            )
    return text
