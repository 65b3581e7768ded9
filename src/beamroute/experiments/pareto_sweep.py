"""``reproduce --pareto``: the travel–throughput front of every Monte-Carlo instance, and its
mean per scenario and n.

Each instance of the study (the same seeds as ``results.csv``) gets :func:`~.pareto.pareto`
with the study's channel seed; every point is recorded as its rate gain over that instance's
MP-CUA plan and its extra travel, both in %. With ``config.realisations`` > 0 every point's rate
is its expected rate over the task's independent realisations (the seed stream of
:func:`~.config.realisation_seed`, the same as ``results.csv``'s expected rates), so the best
route reversals, picked on the front's single draw, are scored on channels they were not picked
on. The *mean front* of a (scenario, n) averages, per point key (``MP-CA``, ``λ0×0.1``,
``MP-CA main_lobe``, …; λ relative to each instance's λ₀ so the keys line up), the gain (with
its 95 % interval over the instances) and the extra travel, and keeps the non-dominated means.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..formats.atomic import atomic_write_text
from ..plotting.front import plot_mean_fronts
from ..plotting.save import save_figure
from .config import SweepConfig, channel_seed, iter_grid, realisation_seed
from .paper import task_of
from .pareto import ParetoSettings, non_dominated, pareto
from .regime import mean_ci
from .worker import build_instance

__all__ = ["PARETO_COLUMNS", "pareto_rows", "mean_fronts", "write_pareto", "pareto_section"]

#: Columns of ``pareto.csv``: one row per point per instance.
PARETO_COLUMNS = (
    "scenario",
    "n",
    "run",
    "key",
    "label",
    "travel_time_s",
    "rate_mbps",
    "extra_travel_pct",
    "rate_gain_pct",
    "on_front",
    "cua_collides",
    "rate_draw_mbps",
    "realisations",
)


def pareto_rows(config: SweepConfig, runs: int, settings: ParetoSettings) -> list[dict[str, Any]]:
    """The front of runs ``0 … runs − 1`` of every (scenario, n) of ``config``, one row per point."""
    rows = []
    for scenario, n in iter_grid(config):
        for run in range(min(runs, config.runs)):
            inst = build_instance(task_of(config, scenario, n, run))
            seed = int(channel_seed(config.master_seed, scenario, n, run).generate_state(1)[0])
            s = ParetoSettings(
                **{
                    **settings.__dict__,
                    "channel_seed": seed,
                    "draws": config.draws,
                    "channel_model": config.channel_model,
                    "realisations": config.realisations,
                    "realisation_seed": realisation_seed(config.master_seed, scenario, n, run),
                }
            )
            front = pareto(inst, s)  # scored on the task's independent realisations, as results.csv
            rate = {id(p): r for p, r in zip(front.points, front.rates())}
            on_front = front.front
            cua = front.cua
            have = {p.key for p in front.points}
            # every key in every run: a plan without a better reversal is its own best reversal
            entries = [(p.key, p, bool(on)) for p, on in zip(front.points, on_front)]
            entries += [
                (f"{p.key} (best reversal)", p, bool(on))
                for p, on in zip(front.points, on_front)
                if not p.key.endswith(" (best reversal)") and f"{p.key} (best reversal)" not in have
            ]
            for key, p, on in entries:
                rows.append(
                    {
                        "scenario": scenario,
                        "n": n,
                        "run": run,
                        "key": key,
                        "label": p.label,
                        "travel_time_s": p.travel_time_s,
                        "rate_mbps": rate[id(p)],
                        "extra_travel_pct": 100 * (p.travel_time_s / cua.travel_time_s - 1),
                        "rate_gain_pct": 100 * (rate[id(p)] / rate[id(cua)] - 1),
                        "on_front": int(on),
                        "cua_collides": "" if p.cua_collides is None else int(p.cua_collides),
                        "rate_draw_mbps": p.rate_mbps,
                        "realisations": config.realisations,
                    }
                )
    return rows


@dataclass(frozen=True)
class MeanPoint:
    """One key's mean over the instances of a (scenario, n)."""

    key: str
    extra_travel_pct: float
    rate_gain_pct: float
    runs: int
    on_front_share: float  # of the instances, how often this key was non-dominated
    cua_collides_share: float | None  # MP-CA keys: how often the MP-CUA plan collides on that graph
    on_mean_front: bool
    rate_gain_half_pct: float = float("nan")  # half-width of the gain's 95 % interval over the instances


def mean_fronts(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, int], list[MeanPoint]]:
    """(scenario, n) → the mean point of every key (in first-seen order), the mean front marked."""
    out: dict[tuple[str, int], list[MeanPoint]] = {}
    cells = sorted({(str(r["scenario"]), int(r["n"])) for r in rows})
    for cell in cells:
        sub = [r for r in rows if (str(r["scenario"]), int(r["n"])) == cell]
        keys = list(dict.fromkeys(str(r["key"]) for r in sub))
        pts = []
        for k in keys:
            kr = [r for r in sub if str(r["key"]) == k]
            coll = [int(r["cua_collides"]) for r in kr if r.get("cua_collides") not in ("", None)]
            pts.append(
                (
                    k,
                    float(np.mean([float(r["extra_travel_pct"]) for r in kr])),
                    float(np.mean([float(r["rate_gain_pct"]) for r in kr])),
                    len(kr),
                    float(np.mean([int(r["on_front"]) for r in kr])),
                    float(np.mean(coll)) if coll else None,
                )
            )
        mask = non_dominated(np.array([p[1] for p in pts]), np.array([p[2] for p in pts]))
        halves = [mean_ci([float(r["rate_gain_pct"]) for r in sub if str(r["key"]) == p[0]])[1] for p in pts]
        out[cell] = [MeanPoint(*p, bool(m), h) for p, m, h in zip(pts, mask, halves)]
    return out


def write_pareto(rows: Sequence[dict[str, Any]], out: str | Path, figure_dir: str = "figures") -> list[Path]:
    """``out/pareto.csv`` and ``out/<figure_dir>/pareto_mean.png``; returns the paths."""
    out = Path(out)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(PARETO_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6f}" if isinstance(v, float) else v) for k, v in r.items()})
    paths = [atomic_write_text(out / "pareto.csv", buf.getvalue())]
    fronts = mean_fronts(rows)
    curves = {
        f"{s}, n = {n}": (
            [p.extra_travel_pct for p in pts if p.on_mean_front],
            [p.rate_gain_pct for p in pts if p.on_mean_front],
        )
        for (s, n), pts in fronts.items()
    }
    ax = plot_mean_fronts(curves)
    fig = ax.get_figure(root=True)
    assert fig is not None
    paths.append(save_figure(fig, out / figure_dir / "pareto_mean.png"))
    return paths


def pareto_section(
    rows: Sequence[dict[str, Any]], runs: int, figure_dir: str = "figures", budget_pct: float = 5.0
) -> list[str]:
    """The report's section on the mean fronts: per (scenario, n) a table of the mean points, the
    best mean gain within ``budget_pct`` % mean extra travel, and the figure."""
    fronts = mean_fronts(rows)
    real = {int(r.get("realisations") or 0) for r in rows}
    rated = (
        f"every plan's expected rate over {max(real)} independent channel realisations (the best "
        "route reversals are picked on the run's single draw, so they do not flatter themselves)"
        if max(real, default=0)
        else "every plan on the run's single channel draw (the best route "
        "reversals picked on that same draw: set realisations in a study for expected rates)"
    )
    L = [
        "## The travel–throughput front (`reproduce --pareto`)\n",
        f"For the first {runs} runs of every (scenario, n), `beamroute pareto` on the same instance (same "
        "seeds as `results.csv`, the run's channel seed): MP-CUA, MP-CA, the `rate_aware` objective at λ = "
        "λ0 × {0.003 … 10} (λ0 = travel / Mbit lost of that instance's MP-CUA plan), and MP-CA on wider "
        f"conflict graphs; every plan evaluated under `all`, {rated}. Below, each point's gain in mean rate over "
        "MP-CUA (± its 95 % interval over the runs) and its extra travel, averaged over the runs (`pareto.csv` "
        "has every point of every run); **bold**: on the front of the means.\n",
    ]
    for (s, n), pts in fronts.items():
        L.append(f"**Scenario {s}, n = {n}**\n")
        L.append(
            "| point | mean extra travel | mean rate gain over MP-CUA | on the run's front | MP-CUA plan "
            "collides on its graph | runs |"
        )
        L.append("|---|---:|---:|---:|---:|---:|")
        for p in pts:
            name = f"**{p.key}**" if p.on_mean_front else p.key
            coll = "" if p.cua_collides_share is None else f"{100 * p.cua_collides_share:.0f} %"
            gain = (
                f"{p.rate_gain_pct:+.2f} %"
                if not np.isfinite(p.rate_gain_half_pct)
                else f"{p.rate_gain_pct:+.2f} ± {p.rate_gain_half_pct:.2f} %"
            )
            L.append(
                f"| {name} | {p.extra_travel_pct:+.2f} % | {gain} | "
                f"{100 * p.on_front_share:.0f} % | {coll} | {p.runs} |"
            )
        within = [p for p in pts if p.extra_travel_pct <= budget_pct + 1e-9]
        best = max(within, key=lambda p: p.rate_gain_pct)
        half = "" if not np.isfinite(best.rate_gain_half_pct) else f" ± {best.rate_gain_half_pct:.2f} %"
        L.append(
            f"\nBest mean gain within {budget_pct:g} % mean extra travel: **{best.rate_gain_pct:+.2f} %**{half} "
            f"({best.key}, {best.extra_travel_pct:+.2f} % travel; picked on these means, so it flatters "
            f"itself a little: the regime table's pick does not); the paper claims ≈ +15 %.\n"
        )
    L.append(
        f"![mean fronts]({figure_dir}/pareto_mean.png)\n\n*Mean front per scenario and n: mean rate gain "
        "over MP-CUA against mean extra travel (non-dominated means only).*\n"
    )
    return L
