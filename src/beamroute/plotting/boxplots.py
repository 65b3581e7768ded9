"""Figures of the Monte-Carlo results table (the paper's Fig. 4 and Fig. 5, and sensitivity).

Every function takes the rows of ``results.csv`` as read by
:func:`beamroute.experiments.runner.read_csv` (one dict per (scenario, n, run, scheme)) and
``ax=None``, so a figure can be redrawn from the table without solving anything again.
Red stays reserved for collisions (see :mod:`beamroute.plotting._style`): MP-CUA is drawn in
orange, MP-CA in blue.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # typing only: matplotlib loads when drawing
    from matplotlib.axes import Axes

__all__ = ["rate_boxplot", "gain_boxplot", "variant_gain_plot", "noise_figure_plot", "SCHEME_COLORS", "SCHEME_LABELS"]

SCHEME_COLORS = {"cua": "#ff7f0e", "ca": "#1f77b4"}
SCHEME_LABELS = {"cua": "MP-CUA", "ca": "MP-CA"}

Row = dict[str, Any]


def _ax(ax: Axes | None, figsize: tuple[float, float] = (6.4, 4.2)) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt  # lazy: matplotlib only when drawing

    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _ok(rows: Iterable[Row], scenario: str, column: str) -> list[Row]:
    return [r for r in rows if r["scenario"] == scenario and r.get("state") == "done" and r.get(column) is not None]


def _sizes(rows: Sequence[Row], sizes: Sequence[int] | None) -> list[int]:
    return sorted({int(r["n"]) for r in rows}) if sizes is None else [int(s) for s in sizes]


def paired_gains(rows: Iterable[Row], scenario: str, column: str = "rate_all_mbps") -> dict[int, list[float]]:
    """Per n, the per-run gain ``rate(CA) / rate(CUA) − 1`` (runs where both have a rate)."""
    by: dict[tuple[int, int], dict[str, float]] = {}
    for r in _ok(rows, scenario, column):
        by.setdefault((int(r["n"]), int(r["run"])), {})[r["scheme"]] = float(r[column])
    out: dict[int, list[float]] = {}
    for (n, _run), d in sorted(by.items()):
        if "ca" in d and "cua" in d and d["cua"] > 0:
            out.setdefault(n, []).append(d["ca"] / d["cua"] - 1.0)
    return out


def rate_boxplot(
    rows: Sequence[Row],
    scenario: str = "A",
    ax: Axes | None = None,
    column: str = "rate_all_mbps",
    sizes: Sequence[int] | None = None,
    title: str | None = None,
) -> Axes:
    """Box plots of the overall rate, MP-CUA beside MP-CA, per n (paper Fig. 4 / Fig. 5).

    Whiskers at the minimum and maximum (as the paper's), box at the quartiles, line at the
    median, a white diamond at the mean.

    Args:
        column: ``rate_all_mbps`` (all interferers), ``rate_paired_mbps`` (the paper's
            paired-beam-only interference) or a noise-figure column ``rate_nf<x>db_all_mbps``.
    """
    ax = _ax(ax)
    data = _ok(rows, scenario, column)
    ns = _sizes(data, sizes)
    width = 0.34
    handles = []
    for q, scheme in enumerate(("cua", "ca")):
        vals = [[float(r[column]) for r in data if int(r["n"]) == n and r["scheme"] == scheme] for n in ns]
        pos = np.arange(len(ns)) + (q - 0.5) * (width + 0.04)
        keep = [k for k, v in enumerate(vals) if v]
        if not keep:
            continue
        bp = ax.boxplot(
            [vals[k] for k in keep],
            positions=pos[keep],
            widths=width,
            whis=(0, 100),
            patch_artist=True,
            showmeans=True,
            manage_ticks=False,
            meanprops={"marker": "D", "markerfacecolor": "white", "markeredgecolor": "black", "markersize": 4},
            medianprops={"color": "black"},
        )
        for box in bp["boxes"]:
            box.set_facecolor(SCHEME_COLORS[scheme])
            box.set_alpha(0.75)
            box.set_gid(f"box-{scheme}")
        handles.append(bp["boxes"][0])
    ax.set_xticks(np.arange(len(ns)), [str(n) for n in ns])
    ax.set_xlabel("number of visit nodes n")
    ax.set_ylabel("overall rate (Mbps)")
    ax.grid(axis="y", alpha=0.3)
    if handles:
        ax.legend(handles, [SCHEME_LABELS["cua"], SCHEME_LABELS["ca"]][: len(handles)], loc="lower right")
    ax.set_title(title if title is not None else f"Overall rate, scenario {scenario} (whiskers: min/max)")
    return ax


def gain_boxplot(
    rows: Sequence[Row],
    scenario: str = "A",
    ax: Axes | None = None,
    column: str = "rate_all_mbps",
    sizes: Sequence[int] | None = None,
    title: str | None = None,
) -> Axes:
    """Box plots of the per-run rate gain of MP-CA over MP-CUA (%), per n; whiskers min/max."""
    ax = _ax(ax)
    gains = paired_gains(rows, scenario, column)
    ns = [n for n in _sizes([{"n": n} for n in gains], sizes) if n in gains]
    if ns:
        bp = ax.boxplot(
            [100 * np.asarray(gains[n]) for n in ns],
            positions=np.arange(len(ns)),
            whis=(0, 100),
            patch_artist=True,
            showmeans=True,
            widths=0.5,
            meanprops={"marker": "D", "markerfacecolor": "white", "markeredgecolor": "black", "markersize": 4},
            medianprops={"color": "black"},
        )
        for box in bp["boxes"]:
            box.set_facecolor(SCHEME_COLORS["ca"])
            box.set_alpha(0.6)
        ax.set_xticks(np.arange(len(ns)), [str(n) for n in ns])
    ax.axhline(0.0, color="grey", linewidth=0.8)
    ax.set_xlabel("number of visit nodes n")
    ax.set_ylabel("rate gain of MP-CA over MP-CUA (%)")
    ax.grid(axis="y", alpha=0.3)
    ax.set_title(title if title is not None else f"Per-run rate gain, scenario {scenario}")
    return ax


def variant_gain_plot(
    rows: Sequence[Row], scenario: str = "A", ax: Axes | None = None, kind: str = "all", title: str | None = None
) -> Axes:
    """How the gain depends on which equally short MP-CUA plan is taken (route reversals).

    Per n: the mean over runs of the smallest, mean and largest gain over the 2^K reversal
    variants of the CUA plan (bars from min to max, dot at the mean), beside the gain of the
    variant the seeded tie-break picked.
    """
    ax = _ax(ax)
    data = [
        r
        for r in rows
        if r["scenario"] == scenario
        and r["scheme"] == "cua"
        and r.get("state") == "done"
        and r.get(f"var_gain_{kind}_min") is not None
    ]
    ns = sorted({int(r["n"]) for r in data})
    col = "rate_all_mbps" if kind == "all" else "rate_paired_mbps"
    chosen = paired_gains(rows, scenario, col)
    for k, n in enumerate(ns):
        sub = [r for r in data if int(r["n"]) == n]
        lo = 100 * np.mean([r[f"var_gain_{kind}_min"] for r in sub])
        mid = 100 * np.mean([r[f"var_gain_{kind}_mean"] for r in sub])
        hi = 100 * np.mean([r[f"var_gain_{kind}_max"] for r in sub])
        ax.plot(
            [k, k],
            [lo, hi],
            color=SCHEME_COLORS["cua"],
            linewidth=6,
            alpha=0.6,
            label="mean of min..max over variants" if k == 0 else None,
        )
        ax.plot([k], [mid], "o", color="black", label="mean over variants" if k == 0 else None)
        if n in chosen:
            ax.plot(
                [k + 0.15],
                [100 * np.mean(chosen[n])],
                "D",
                color=SCHEME_COLORS["ca"],
                label="seeded tie-break (reported)" if k == 0 else None,
            )
    ax.set_xticks(np.arange(len(ns)), [str(n) for n in ns])
    ax.set_xlabel("number of visit nodes n")
    ax.set_ylabel("mean rate gain (%)")
    ax.grid(axis="y", alpha=0.3)
    if ns:
        ax.legend(fontsize=8)
    ax.set_title(title if title is not None else f"Gain across equally short MP-CUA plans, scenario {scenario}")
    return ax


def noise_figure_plot(
    rows: Sequence[Row],
    scenario: str = "A",
    ax: Axes | None = None,
    paper_range: tuple[float, float] | None = (595.0, 685.0),
    base_nf_db: float = 0.0,
    title: str | None = None,
) -> Axes:
    """Mean overall rate against the receiver noise figure, per scheme (same plans, same draws).

    The shaded band is the paper's MP-CUA range; ``base_nf_db`` is the noise figure of the
    ``rate_all_mbps`` column (the sweep's ``noise_figure_db``).
    """
    ax = _ax(ax)
    cols = {float(base_nf_db): "rate_all_mbps"}
    for r in rows[:1]:
        for k in r:
            if k.startswith("rate_nf") and k.endswith("db_all_mbps"):
                cols[float(k[len("rate_nf") : -len("db_all_mbps")])] = k
    nfs = sorted(cols)
    data = [r for r in rows if r["scenario"] == scenario and r.get("state") == "done"]
    if paper_range is not None:
        ax.axhspan(*paper_range, color="#dddddd", alpha=0.6, label="paper: MP-CUA range")
    for scheme in ("cua", "ca"):
        means: list[float] = []
        for nf in nfs:
            v = [float(r[cols[nf]]) for r in data if r["scheme"] == scheme and r.get(cols[nf]) is not None]
            means.append(float(np.mean(v)) if v else np.nan)
        ax.plot(nfs, means, "o-", color=SCHEME_COLORS[scheme], label=SCHEME_LABELS[scheme])
    ax.set_xlabel("receiver noise figure (dB)")
    ax.set_ylabel("mean overall rate (Mbps)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title if title is not None else f"Rate level vs noise figure, scenario {scenario}")
    return ax
