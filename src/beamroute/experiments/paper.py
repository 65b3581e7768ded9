"""The paper's figures and tables as functions of the results table (SPEC §7).

Nothing here solves a model: every number comes from the rows of ``results.csv`` (as read
by :func:`~beamroute.experiments.runner.read_csv`); figures that show an instance rebuild it
from its derived seed and its plans from the routes stored in the table.

* :func:`summarize` — every number the report quotes, per scenario and n;
* :func:`travel_table`, :func:`gain_table` — Tables II/III and the rate-gain table (Markdown);
* :func:`fig1_system_model`, :func:`fig2_routes`, :func:`fig3_nodes`, :func:`fig_rates` — the figures;
* :func:`write_all` — all of them into a folder, PNG and PDF.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import plotting
from ..formats.atomic import atomic_write_text
from ..network import three_cell
from ..plan import Plan, collisions
from ..plotting.boxplots import gain_boxplot, noise_figure_plot, rate_boxplot, variant_gain_plot
from .config import SweepConfig, Task
from .worker import build_instance

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = [
    "PAPER",
    "summarize",
    "travel_table",
    "gain_table",
    "pick_fig2_run",
    "fig1_system_model",
    "fig2_routes",
    "fig3_nodes",
    "fig_rates",
    "write_all",
]

Row = dict[str, Any]

#: The paper's numbers (SPEC §7; paper Section IV, Tables II and III).
PAPER: dict[str, Any] = {
    "sizes": (12, 14, 16, 18),
    "A": {
        "travel_cua": {12: 61.4661, 14: 63.0041, 16: 65.3630, 18: 68.4273},
        "travel_ca": {12: 61.4661, 14: 63.0201, 16: 65.3936, 18: 68.4534},
        "gain_mean": {12: 15.86, 14: 13.73, 16: 14.49, 18: 13.71},
        "gain_max": 31.93,
        "gain_max_n": 16,
        "gain_min": 7.34,
        "min_increase_mbps": 50.4,
        "cua_range_mbps": (595.0, 685.0),
        "ca_increase_mbps": 95.0,
    },
    "B": {
        "travel_cua": {12: 61.4661, 14: 63.0041, 16: 76.5636, 18: 79.1342},
        "travel_ca": {12: 61.4661, 14: 63.0201, 16: 76.6237, 18: 79.1944},
        "gain_mean": {12: 15.86, 14: 13.73, 16: 15.26, 18: 13.79},
        "gain_max": 30.46,
    },
    "fig2_extra_travel_s": 0.508,
}


# ------------------------------------------------------------------ numbers
def _pairs(rows: Sequence[Row], scenario: str, n: int) -> list[tuple[Row, Row]]:
    by: dict[int, dict[str, Row]] = {}
    for r in rows:
        if r["scenario"] == scenario and int(r["n"]) == n and r.get("state") == "done":
            by.setdefault(int(r["run"]), {})[r["scheme"]] = r
    return [(d["cua"], d["ca"]) for _, d in sorted(by.items()) if "cua" in d and "ca" in d]


def _stat(vals: Sequence[float | None]) -> dict[str, float | None]:
    """Mean, min, max, median and count of the finite values of ``vals`` (``None`` skipped)."""
    v = np.asarray([x for x in vals if x is not None and math.isfinite(x)], dtype=float)
    if len(v) == 0:
        return {"mean": None, "min": None, "max": None, "median": None, "count": 0}
    return {
        "mean": float(v.mean()),
        "min": float(v.min()),
        "max": float(v.max()),
        "median": float(np.median(v)),
        "count": int(len(v)),
    }


def _percent(x: float | None) -> float | None:
    """A fraction in per cent (``None`` stays ``None``)."""
    return None if x is None else 100 * x


def summarize(rows: Sequence[Row]) -> dict[str, dict[int, dict[str, Any]]]:
    """Every number of the report, per scenario and n, from the results rows.

    Per (scenario, n): ``runs`` (tasks with both schemes done), ``failed`` (task rows not
    done), ``optimal`` (runs where both schemes are proven optimal), ``travel_cua`` /
    ``travel_ca`` / ``travel_diff`` (s), ``rate_cua`` / ``rate_ca`` (Mbps, all interference),
    ``gain`` (per-run %, all), ``gain_paired`` (per-run %, paired-only), ``increase_mbps``,
    ``ratio_of_means_gain`` (%), ``coll_cua`` / ``coll_ca``, ``runs_with_collisions`` (CUA),
    ``ca_equals_cua`` (runs where MP-CA travels no longer than MP-CUA), the variant spread
    (``var_coll_*``, ``var_gain_*``), noise-figure rates, runtimes.
    """
    out: dict[str, dict[int, dict[str, Any]]] = {}
    scen = sorted({r["scenario"] for r in rows})
    nf_cols = sorted(
        {k for r in rows[:1] for k in r if k.startswith("rate_nf") and k.endswith("db_all_mbps")},
        key=lambda k: float(k[len("rate_nf") : -len("db_all_mbps")]),
    )
    for s in scen:
        out[s] = {}
        for n in sorted({int(r["n"]) for r in rows if r["scenario"] == s}):
            pairs = _pairs(rows, s, n)
            allrows = [r for r in rows if r["scenario"] == s and int(r["n"]) == n]
            ok = [(u, a) for u, a in pairs if u.get("rate_all_mbps") is not None and a.get("rate_all_mbps") is not None]
            d: dict[str, Any] = {
                "runs": len(pairs),
                "failed": sum(1 for r in allrows if r.get("state") != "done") // 2,
                "optimal": sum(1 for u, a in pairs if u["status"] == "optimal" and a["status"] == "optimal"),
                "no_plan": sum(1 for u, a in pairs if u.get("rate_all_mbps") is None or a.get("rate_all_mbps") is None),
                "travel_cua": _stat([u["objective_s"] for u, a in ok]),
                "travel_ca": _stat([a["objective_s"] for u, a in ok]),
                "travel_diff": _stat([a["objective_s"] - u["objective_s"] for u, a in ok]),
                "rate_cua": _stat([u["rate_all_mbps"] for u, a in ok]),
                "rate_ca": _stat([a["rate_all_mbps"] for u, a in ok]),
                "rate_paired_cua": _stat([u["rate_paired_mbps"] for u, a in ok]),
                "rate_paired_ca": _stat([a["rate_paired_mbps"] for u, a in ok]),
                "gain": _stat([100 * (a["rate_all_mbps"] / u["rate_all_mbps"] - 1) for u, a in ok]),
                "gain_paired": _stat([100 * (a["rate_paired_mbps"] / u["rate_paired_mbps"] - 1) for u, a in ok]),
                "increase_mbps": _stat([a["rate_all_mbps"] - u["rate_all_mbps"] for u, a in ok]),
                "coll_cua": _stat([float(u["collisions"]) for u, a in ok]),
                "coll_ca": _stat([float(a["collisions"]) for u, a in ok]),
                "runs_with_collisions": sum(1 for u, a in ok if u["collisions"] > 0),
                "ca_equals_cua": sum(1 for u, a in ok if a["objective_s"] - u["objective_s"] <= 1e-6),
                "n_conflicts": _stat([float(u["n_conflicts"]) for u, a in ok]),
                "var_coll_min": _stat([u["var_collisions_min"] for u, a in ok]),
                "var_coll_mean": _stat([u["var_collisions_mean"] for u, a in ok]),
                "var_coll_max": _stat([u["var_collisions_max"] for u, a in ok]),
                "var_gain_min": _stat([_percent(u["var_gain_all_min"]) for u, a in ok]),
                "var_gain_mean": _stat([_percent(u["var_gain_all_mean"]) for u, a in ok]),
                "var_gain_max": _stat([_percent(u["var_gain_all_max"]) for u, a in ok]),
                "var_gain_paired_mean": _stat([_percent(u["var_gain_paired_mean"]) for u, a in ok]),
                "runtime_cua": _stat([u["runtime_s"] for u, a in pairs]),
                "runtime_ca": _stat([a["runtime_s"] for u, a in pairs]),
                "valid": sum(1 for u, a in pairs if u["valid"] and a["valid"]),
            }
            ru, ra = d["rate_cua"]["mean"], d["rate_ca"]["mean"]
            d["ratio_of_means_gain"] = None if not ru else 100 * (ra / ru - 1)
            d["nf"] = {}
            for col in nf_cols:
                nf = float(col[len("rate_nf") : -len("db_all_mbps")])
                cu = _stat([u[col] for u, a in ok])
                ca = _stat([a[col] for u, a in ok])
                g = _stat([100 * (a[col] / u[col] - 1) for u, a in ok if u[col] and a[col]])
                d["nf"][nf] = {"rate_cua": cu, "rate_ca": ca, "gain": g}
            out[s][n] = d
    return out


def _f(x: float | None, digits: int = 2, suffix: str = "") -> str:
    if x is None:
        return "—"
    text = f"{x:.{digits}f}"
    if text.startswith("-") and float(text) == 0:
        text = text[1:]
    return text + suffix


def travel_table(summary: dict, scenario: str, digits: int = 4) -> str:
    """Table II (A) / III (B): mean total travel time per scheme and n, ours beside the paper's."""
    sub = summary.get(scenario, {})
    ns = sorted(sub)
    paper = PAPER.get(scenario, {})
    head = "| | " + " | ".join(f"n = {n}" for n in ns) + " |"
    sep = "|---|" + "---:|" * len(ns)
    lines = [head, sep]
    for scheme, label in (("cua", "MP-CUA"), ("ca", "MP-CA")):
        lines.append(
            f"| {label} (ours) | " + " | ".join(_f(sub[n][f"travel_{scheme}"]["mean"], digits, " s") for n in ns) + " |"
        )
        lines.append(
            f"| {label} (paper) | "
            + " | ".join(_f(paper.get(f"travel_{scheme}", {}).get(n), 4, " s") for n in ns)
            + " |"
        )
    lines.append(
        "| MP-CA − MP-CUA, mean (ours) | "
        + " | ".join(_f(sub[n]["travel_diff"]["mean"], digits, " s") for n in ns)
        + " |"
    )
    lines.append(
        "| MP-CA − MP-CUA, max (ours) | "
        + " | ".join(_f(sub[n]["travel_diff"]["max"], digits, " s") for n in ns)
        + " |"
    )
    lines.append(
        "| MP-CA − MP-CUA (paper) | "
        + " | ".join(
            _f(None if n not in paper.get("travel_ca", {}) else paper["travel_ca"][n] - paper["travel_cua"][n], 4, " s")
            for n in ns
        )
        + " |"
    )
    lines.append(
        "| runs (both schemes solved) | " + " | ".join(str(sub[n]["runs"] - sub[n]["no_plan"]) for n in ns) + " |"
    )
    return "\n".join(lines)


def gain_table(summary: dict, scenario: str, key: str = "gain") -> str:
    """Rate gain of MP-CA over MP-CUA per n: mean, max, min of the per-run gain (%), beside the paper's."""
    sub = summary.get(scenario, {})
    ns = sorted(sub)
    paper = PAPER.get(scenario, {})
    lines = [
        "| n | mean gain (ours) | mean gain (paper) | max gain (ours) | min gain (ours) | "
        "gain of mean rates (ours) | mean CUA rate (ours) | mean CA rate (ours) | min increase (ours) | "
        "runs with CUA collisions |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in ns:
        d = sub[n]
        g = d[key]
        rc, ra = ("rate_cua", "rate_ca") if key == "gain" else ("rate_paired_cua", "rate_paired_ca")
        lines.append(
            f"| {n} | {_f(g['mean'], 2, ' %')} | {_f(paper.get('gain_mean', {}).get(n), 2, ' %')} | "
            f"{_f(g['max'], 2, ' %')} | {_f(g['min'], 2, ' %')} | "
            f"{_f(d['ratio_of_means_gain'] if key == 'gain' else None, 2, ' %')} | "
            f"{_f(d[rc]['mean'], 1, ' Mbps')} | {_f(d[ra]['mean'], 1, ' Mbps')} | "
            f"{_f(d['increase_mbps']['min'] if key == 'gain' else None, 1, ' Mbps')} | "
            f"{d['runs_with_collisions']}/{d['runs'] - d['no_plan']} |"
        )
    if paper.get("gain_max") is not None:
        extra = (
            f"; min gain {paper['gain_min']} % (min increase {paper['min_increase_mbps']} Mbps)"
            if "gain_min" in paper
            else ""
        )
        lines.append("")
        lines.append(f"Paper, scenario {scenario}: max gain {paper['gain_max']} %{extra}.")
    return "\n".join(lines)


# ------------------------------------------------------------------ instances from the table
def task_of(config: SweepConfig, scenario: str, n: int, run: int) -> Task:
    return Task(scenario, int(n), int(run), config)


def _routes(text: str) -> list[list[int]]:
    return [[int(v) for v in r.split("-")] for r in text.split("|")] if text else []


def pick_fig2_run(rows: Sequence[Row], scenario: str = "A", n: int = 16) -> tuple[int, int] | None:
    """The (n, run) of Fig. 2, at ``n`` (else the size nearest to it), by the first rule some run meets:

    1. its MP-CUA plan has at least two collisions (the paper's example has two) *and* MP-CA
       changes the routes at a travel cost (the paper's example: +0.508 s);
    2. at least two collisions; 3. at least one collision; 4. run 0.

    Runs are tried in increasing order, so the pick is a function of the table (of the seeds).
    """
    done = [r for r in rows if r["scenario"] == scenario and r.get("state") == "done" and r["routes"]]
    sizes = sorted({int(r["n"]) for r in done}, key=lambda m: (abs(m - n), -m))
    if not sizes:
        return None
    m = sizes[0]
    cua = {int(r["run"]): r for r in done if int(r["n"]) == m and r["scheme"] == "cua"}
    ca = {int(r["run"]): r for r in done if int(r["n"]) == m and r["scheme"] == "ca"}
    runs = [k for k in sorted(cua) if k in ca]
    rules = (
        lambda k: (cua[k]["collisions"] or 0) >= 2 and ca[k]["objective_s"] > cua[k]["objective_s"] + 1e-6,
        lambda k: (cua[k]["collisions"] or 0) >= 2,
        lambda k: (cua[k]["collisions"] or 0) >= 1,
    )
    for rule in rules:
        for k in runs:
            if rule(k):
                return m, k
    return (m, runs[0]) if runs else None


def _rebuild(config: SweepConfig, rows: Sequence[Row], scenario: str, n: int, run: int):
    inst = build_instance(task_of(config, scenario, n, run))
    plans = {}
    for r in rows:
        if r["scenario"] == scenario and int(r["n"]) == n and int(r["run"]) == run and r["routes"]:
            plans[r["scheme"]] = Plan.from_routes(inst, _routes(r["routes"]))
    return inst, plans


# ------------------------------------------------------------------ figures
def fig1_system_model(
    config: SweepConfig, rows: Sequence[Row] | None = None, axes: Sequence[Axes] | None = None
) -> Sequence[Axes]:
    """Like the paper's Fig. 1: (a) the three cells, beams, the 6 interfering beam pairs and the
    collision area; (b) robot routes from the depot on one instance (the Fig. 2 instance, MP-CA)."""
    import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(12, 5.4), layout="constrained")
    plotting.plot_network(three_cell(), ax=axes[0], beams=True, collision_area=True, pairs=True, labels=True)
    axes[0].set_title("(a) interfering beam pairs and the collision area")
    pick = pick_fig2_run(rows, "A", 16) if rows else None
    if rows and pick is not None:
        inst, plans = _rebuild(config, rows, "A", *pick)
        if "ca" in plans:
            plotting.plot_plan(
                inst,
                plans["ca"],
                ax=axes[1],
                collisions=[],
                title=f"(b) robot routes from the depot (scenario A, n = {pick[0]}, run {pick[1]}, MP-CA)",
            )
    return axes


def fig2_routes(
    config: SweepConfig, rows: Sequence[Row], scenario: str = "A", n: int = 16, axes: Sequence[Axes] | None = None
) -> tuple[Sequence[Axes] | None, dict[str, Any] | None]:
    """Fig. 2: one instance's routes under MP-CUA and MP-CA with the collisions marked.

    Returns ``(axes, info)`` where ``info`` names the instance (n, run, seeds) and its numbers.
    """
    import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

    pick = pick_fig2_run(rows, scenario, n)
    if pick is None:
        return axes, None
    m, run = pick
    inst, plans = _rebuild(config, rows, scenario, m, run)
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(12, 5.4), layout="constrained")
    info: dict[str, Any] = {
        "scenario": scenario,
        "n": m,
        "run": run,
        "spawn_key": task_of(config, scenario, m, run).spawn_key(),
        "master_seed": config.master_seed,
    }
    by = {r["scheme"]: r for r in rows if r["scenario"] == scenario and int(r["n"]) == m and int(r["run"]) == run}
    for ax, scheme, label in ((axes[0], "cua", "(a) MP-CUA"), (axes[1], "ca", "(b) MP-CA")):
        if scheme not in plans:
            continue
        coll = collisions(inst, plans[scheme])
        r = by[scheme]
        plotting.plot_plan(
            inst,
            plans[scheme],
            ax=ax,
            collisions=coll,
            title=f"{label}: travel {plans[scheme].travel_time(inst):.3f} s, {len(coll)} collision(s), "
            f"{r['rate_all_mbps']:.1f} Mbps",
        )
        info[scheme] = {
            "travel_s": plans[scheme].travel_time(inst),
            "collisions": [c.nodes for c in coll],
            "rate_all_mbps": r["rate_all_mbps"],
            "rate_paired_mbps": r["rate_paired_mbps"],
        }
    if "ca" in info and "cua" in info:
        info["extra_travel_s"] = info["ca"]["travel_s"] - info["cua"]["travel_s"]
    return axes, info


def fig3_nodes(config: SweepConfig, n: int = 16, run: int = 0, axes: Sequence[Axes] | None = None) -> Sequence[Axes]:
    """Fig. 3: node distributions of scenarios A and B (the instances of run ``run`` at ``n``)."""
    import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    for ax, s in zip(axes, ("A", "B")):
        inst = build_instance(task_of(config, s, n, run))
        plotting.plot_nodes(inst, ax=ax, title=f"Scenario {s}: {n} visit nodes (run {run})")
    return axes


def fig_rates(rows: Sequence[Row], scenario: str, ax: Axes | None = None, column: str = "rate_all_mbps") -> Axes:
    """Fig. 4 (scenario A) / Fig. 5 (scenario B): box plots of the overall rate per n."""
    fig_no = {"A": 4, "B": 5}.get(scenario, "")
    mode = "all interferers" if column == "rate_all_mbps" else "paired beam only"
    return rate_boxplot(
        rows,
        scenario,
        ax=ax,
        column=column,
        title=f"Fig. {fig_no}: overall rate, scenario {scenario} ({mode}; whiskers min/max)",
    )


def _save(fig, folder: Path, stem: str, written: list[Path]) -> None:
    for suffix in (".png", ".pdf"):
        path = folder / f"{stem}{suffix}"
        # atomic; the PDF (the last) closes the figure
        plotting.save_figure(fig, path, dpi=110 if suffix == ".png" else 150, close=suffix == ".pdf")
        written.append(path)


def write_all(rows: Sequence[Row], config: SweepConfig, folder: str | Path) -> tuple[list[Path], dict[str, Any]]:
    """Every figure (PNG and PDF) and table (Markdown) into ``folder``; returns (files, info)."""
    import matplotlib  # lazy: matplotlib only when drawing

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

    folder = Path(folder)
    figs = folder / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    info: dict[str, Any] = {}
    scenarios = sorted({r["scenario"] for r in rows})
    sizes = sorted({int(r["n"]) for r in rows})

    axes = fig1_system_model(config, rows)
    _save(axes[0].figure, figs, "fig1_system_model", written)
    axes2, info["fig2"] = fig2_routes(config, rows, "A" if "A" in scenarios else scenarios[0], 16)
    if axes2 is not None:
        _save(axes2[0].figure, figs, "fig2_routes", written)
    n3 = 16 if 16 in sizes else max(sizes)
    axes = fig3_nodes(config, n3, 0)
    _save(axes[0].figure, figs, "fig3_nodes", written)
    for s in scenarios:
        fig_no = {"A": 4, "B": 5}.get(s, 0)
        for column, suffix in (("rate_all_mbps", ""), ("rate_paired_mbps", "_paired")):
            fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
            fig_rates(rows, s, ax=ax, column=column)
            _save(fig, figs, f"fig{fig_no}_rates_{s}{suffix}", written)
        fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
        gain_boxplot(rows, s, ax=ax)
        _save(fig, figs, f"gain_{s}", written)
        fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
        variant_gain_plot(rows, s, ax=ax)
        _save(fig, figs, f"tiebreak_{s}", written)
        fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
        noise_figure_plot(rows, s, ax=ax, base_nf_db=config.noise_figure_db)
        _save(fig, figs, f"noise_figure_{s}", written)

    summary = summarize(rows)
    tables = []
    for s in scenarios:
        no = {"A": "II", "B": "III"}.get(s, "")
        tables.append(f"## Table {no}: mean total travel time, scenario {s}\n\n{travel_table(summary, s)}\n")
        tables.append(
            f"## Rate gain of MP-CA over MP-CUA, scenario {s} (all interferers)\n\n{gain_table(summary, s)}\n"
        )
        tables.append(
            f"## Rate gain, scenario {s}, paper's paired-beam-only interference\n\n"
            f"{gain_table(summary, s, 'gain_paired')}\n"
        )
    path = folder / "tables.md"
    atomic_write_text(path, "\n".join(tables))
    written.append(path)
    info["summary"] = summary
    return written, info
