"""The regime table: where interference-aware planning pays (service time × noise figure).

Each cell pools the tasks of one sweep (one service time) at one noise figure and gives, as
the mean over tasks of the per-task gain over the MP-CUA plan with its 95 % interval (Student
t over tasks), the expected rate (independent realisations, :func:`~.worker.run_task`) of:

* **ceiling**: every node served alone (no two robots ever served at once: no interference,
  full power), which no planner beats;
* **best ≤ 5 % travel**: the highest-rate plan of the task's rate_aware plans, MP-CA and MP-CUA
  whose travel is at most 5 % above MP-CUA's, picked on the task's single draw and scored on
  the independent realisations (so the pick does not flatter itself);
* **MP-CA**: the paper's collision-aware plan;
* **coordination**: the MP-CUA plan on a network that time-shares the conflict pairs its
  beams would collide on (no path change).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .config import SweepConfig

__all__ = ["REGIME_COLUMNS", "regime_cells", "regime_section", "mean_ci"]

#: the plans of a cell, in table order: (key in the task record, column heading)
REGIME_COLUMNS: tuple[tuple[str, str], ...] = (
    ("ceiling", "ceiling"),
    ("best5", "best ≤ 5 % travel"),
    ("ca", "MP-CA"),
    ("cua_coord", "coordination"),
)

Record = dict[str, Any]


def mean_ci(values: Sequence[float]) -> tuple[float, float]:
    """``(mean, half-width of its 95 % Student-t interval)``; half-width NaN for fewer than two."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return float("nan"), float("nan")
    if len(x) < 2:
        return float(x.mean()), float("nan")
    from scipy.stats import t as student_t  # lazy: scipy.stats only for an interval

    return float(x.mean()), float(student_t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))


def regime_cells(sweeps: Sequence[tuple[SweepConfig, Sequence[Record]]]) -> list[dict[str, Any]]:
    """One cell per (service time, noise figure): ``service_s``, ``nf_db``, ``tasks``, ``collide``
    (share of tasks whose MP-CUA plan collides), ``cua_mbps`` (mean expected rate) and, per
    :data:`REGIME_COLUMNS` key, ``(mean gain %, half-width %)`` over the tasks."""
    cells = []
    for config, records in sweeps:
        done = [r for r in records if r.get("state") == "done" and r.get("expected")]
        for nf in (config.noise_figure_db, *config.noise_figures_db):
            key = f"{nf:g}"
            blocks = [r["expected"][key] for r in done if key in r["expected"] and "cua" in r["expected"][key]]
            cell: dict[str, Any] = {
                "service_s": config.service_s,
                "nf_db": nf,
                "tasks": len(blocks),
                "realisations": config.realisations,
                "collide": float(np.mean([r["schemes"]["cua"].get("collisions", 0) > 0 for r in done]))
                if done
                else float("nan"),
                "cua_mbps": float(np.mean([b["cua"]["mbps"] for b in blocks])) if blocks else float("nan"),
            }
            for name, _ in REGIME_COLUMNS:
                gains = [100.0 * (b[name]["mbps"] / b["cua"]["mbps"] - 1.0) for b in blocks if name in b]
                cell[name] = mean_ci(gains) if gains else None
            cells.append(cell)
    return cells


def _pct(v: tuple[float, float] | None) -> str:
    if v is None:
        return "–"
    mean, half = v
    return f"{mean:+.1f} %" if not np.isfinite(half) else f"{mean:+.1f} ± {half:.1f} %"


def regime_table(cells: Sequence[dict[str, Any]]) -> list[str]:
    """The Markdown table of :func:`regime_cells`."""
    L = [
        "| service | noise figure | tasks | MP-CUA collides | MP-CUA rate | "
        + " | ".join(h for _, h in REGIME_COLUMNS)
        + " |",
        "|---:|---:|---:|---:|---:|" + "---:|" * len(REGIME_COLUMNS),
    ]
    for c in cells:
        L.append(
            f"| {c['service_s']:g} s | {c['nf_db']:g} dB | {c['tasks']} | {100 * c['collide']:.0f} % | "
            f"{c['cua_mbps']:.0f} Mbps | " + " | ".join(_pct(c[k]) for k, _ in REGIME_COLUMNS) + " |"
        )
    return L


def regime_section(sweeps: Sequence[tuple[SweepConfig, Sequence[Record]]], command: str = "") -> list[str]:
    """## Where planning pays: the regime table of the sweeps (one per service time)."""
    if not sweeps:
        return []
    cfg = sweeps[0][0]
    cells = regime_cells(sweeps)
    L = [
        "## Where planning pays: the regime table\n",
        f"Gain of each plan's expected rate over the MP-CUA plan's, per task, then the mean over the tasks with its "
        f"95 % interval (Student t over tasks). Expected rates over {cfg.realisations} independent channel "
        f"realisations per task (LoS, shadowing and fading drawn anew; the same realisations for every plan of a "
        f"task), none of them the draw a plan was picked on. **Ceiling**: every node served alone, which no "
        f"planner beats; **best ≤ 5 % travel**: the best of the task's rate_aware plans, MP-CA and MP-CUA within "
        f"5 % of MP-CUA's travel, picked on the task's single draw; **coordination**: the MP-CUA plan with the "
        f"base stations time-sharing the conflict pairs (no path change). Scenarios "
        f"{', '.join(cfg.scenarios)}, n ∈ {{{', '.join(map(str, cfg.sizes))}}}, {cfg.runs} runs per cell, "
        f"channel `{cfg.channel}`, {cfg.beams} beams, {cfg.cell_side_m:g} m cells.\n",
    ]
    L += regime_table(cells)
    if command:
        L.append(f"\nRegenerate: `{command}`")
    L.append("")
    return L
