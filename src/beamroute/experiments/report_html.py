"""``report.html``: ``report.md`` as one self-contained page whose figures are interactive.

The Markdown of :func:`~beamroute.experiments.report.build_report` is rendered as it is (the
same numbers, by construction); each figure it shows as a PNG that has an interactive form is
replaced by a plotly figure built from the same rows: the rate box plots of Figs. 4 and 5 (MP-CA
beside MP-CUA per n, both interference models), the per-run gain, and Fig. 2 as the plan figure of
``beamroute report`` (:func:`~beamroute.plotting.page.plan_figure`: both plans on one time slider).
The other figures stay images (the PNGs beside the page). plotly.js is inline once: it opens offline.
"""

from __future__ import annotations

import html
import re
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

from ..plotting.page import plan_figure
from ..plotting.page_data import PlanView
from ..plotting.page_html import html_page, plotly_div
from .config import SweepConfig
from .paper import _rebuild, pick_fig2_run
from .report_numbers import Row

__all__ = ["build_report_html", "INTERACTIVE_FIGURES"]

_IMG = re.compile(r'<img src="(?P<src>[^"]*?(?P<stem>[\w-]+)\.png)" alt="(?P<alt>[^"]*)"\s*/?>')
_SCHEMES = (("ca", "MP-CA", "#1f77b4"), ("cua", "MP-CUA", "#ff7f0e"))


def _done(rows: Sequence[Row], scenario: str) -> list[Row]:
    return [r for r in rows if r["scenario"] == scenario and r.get("state") == "done"]


def _rate_figure(rows: Sequence[Row], scenario: str, column: str) -> Any:
    """Box plots of the overall rate per n, MP-CA beside MP-CUA (Figs. 4 / 5)."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    fig = go.Figure()
    done = _done(rows, scenario)
    for scheme, label, color in _SCHEMES:
        pts = [(int(r["n"]), float(r[column])) for r in done if r["scheme"] == scheme and r.get(column) is not None]
        fig.add_trace(
            go.Box(
                x=[p[0] for p in pts],
                y=[p[1] for p in pts],
                name=label,
                marker_color=color,
                boxpoints="all",
                jitter=0.3,
                pointpos=0,
                hovertemplate="n = %{x}: %{y:.1f} Mbit/s",
            )
        )
    mode = "all interferers" if column == "rate_all_mbps" else "paired beam only"
    fig.update_layout(
        boxmode="group",
        template="plotly_white",
        height=420,
        title=f"overall rate, scenario {scenario} ({mode})",
        xaxis_title="visit nodes n",
        yaxis_title="overall rate (Mbit/s)",
    )
    return fig


def _gain_figure(rows: Sequence[Row], scenario: str) -> Any:
    """The per-run rate gain of MP-CA over MP-CUA (all interferers), per n."""
    import plotly.graph_objects as go  # lazy: plotly only when a page is made

    done = _done(rows, scenario)
    by = {(int(r["n"]), int(r["run"]), r["scheme"]): r for r in done}
    xs, ys, text = [], [], []
    for (n, run, scheme), r in sorted(by.items()):
        other = by.get((n, run, "cua"))
        if scheme != "ca" or other is None or not other.get("rate_all_mbps") or r.get("rate_all_mbps") is None:
            continue
        xs.append(n)
        ys.append(100.0 * (float(r["rate_all_mbps"]) / float(other["rate_all_mbps"]) - 1.0))
        text.append(f"run {run}")
    fig = go.Figure(
        go.Box(
            x=xs,
            y=ys,
            text=text,
            boxpoints="all",
            jitter=0.3,
            pointpos=0,
            name="gain",
            marker_color="#2ca02c",
            hovertemplate="n = %{x}, %{text}: %{y:.2f} %",
        )
    )
    fig.update_layout(
        template="plotly_white",
        height=420,
        title=f"per-run gain of MP-CA over MP-CUA, scenario {scenario}",
        xaxis_title="visit nodes n",
        yaxis_title="rate gain (%)",
        showlegend=False,
    )
    return fig


def _fig2(rows: Sequence[Row], config: SweepConfig) -> Any:
    """Fig. 2 as the plan figure: the picked run's MP-CUA and MP-CA plans on one time slider."""
    scenarios = sorted({r["scenario"] for r in rows})
    scenario = "A" if "A" in scenarios else scenarios[0]
    pick = pick_fig2_run(rows, scenario, 16)
    if pick is None:
        return None
    inst, plans = _rebuild(config, rows, scenario, *pick)
    views = [
        PlanView(label, plans[s], f"{label}: {plans[s].travel_time(inst):.3f} s travel")
        for s, label in (("cua", "MP-CUA"), ("ca", "MP-CA"))
        if s in plans
    ]
    return plan_figure(inst, views) if views else None


def _builders(rows: Sequence[Row], config: SweepConfig) -> dict[str, Callable[[], Any]]:
    """PNG stem → the function building its interactive figure."""
    out: dict[str, Callable[[], Any]] = {"fig2_routes": partial(_fig2, rows, config)}
    for s in sorted({r["scenario"] for r in rows}):
        no = {"A": 4, "B": 5}.get(s, 0)
        out[f"fig{no}_rates_{s}"] = partial(_rate_figure, rows, s, "rate_all_mbps")
        out[f"fig{no}_rates_{s}_paired"] = partial(_rate_figure, rows, s, "rate_paired_mbps")
        out[f"gain_{s}"] = partial(_gain_figure, rows, s)
    return out


#: the figures of report.md that report.html shows interactively (stems of their PNGs)
INTERACTIVE_FIGURES = (
    "fig2_routes",
    "fig4_rates_A",
    "fig4_rates_A_paired",
    "gain_A",
    "fig5_rates_B",
    "fig5_rates_B_paired",
    "gain_B",
)


def build_report_html(report_md: str, rows: Sequence[Row], config: SweepConfig) -> str:
    """``report_md`` (the text of ``report.md``) as HTML with the figures of
    :data:`INTERACTIVE_FIGURES` interactive; the others stay ``<img>`` of their PNGs."""
    from markdown_it import MarkdownIt  # lazy: the Markdown renderer (rich's dependency) only for the page

    body = MarkdownIt("commonmark").enable("table").render(report_md)
    builders = _builders(rows, config)
    first = [True]

    def swap(m: re.Match) -> str:
        build = builders.get(m.group("stem"))
        fig = build() if build is not None else None
        if fig is None:
            return m.group(0)
        div = plotly_div(fig, f"fig-{m.group('stem')}", first[0])
        first[0] = False
        return f'<div class="figure" title="{html.escape(m.group("alt"))}">{div}</div>'

    body = _IMG.sub(swap, body)
    return html_page("beamroute: reproduction report", body)
