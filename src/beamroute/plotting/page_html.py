"""The plan page: one self-contained HTML file (plotly.js inline: it opens offline, no server)
with the interactive figure of :mod:`.page`, a summary per plan and the task table
(window, arrival, service start, robot, rate; the energy on arrival when robots have batteries)
— ``beamroute report``.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..formats.atomic import atomic_write_text
from ..instance import Instance
from ..plan import collisions as find_collisions
from .motion import drawable_charges
from .page import DEFAULT_FRAMES, FIGURE_ID, plan_figure
from .page_data import PlanView, route_energy, task_rows

__all__ = ["plan_page", "write_plan_page", "html_page", "plotly_div"]

_CSS = """
body { font-family: system-ui, -apple-system, Segoe UI, Roboto, sans-serif; margin: 1.2em 2em; color: #222; }
h1 { font-size: 1.35em; margin-bottom: .2em; } h2 { font-size: 1.1em; margin-top: 1.6em; }
p.sub { color: #555; margin-top: 0; }
.tables { display: flex; gap: 2em; flex-wrap: wrap; align-items: flex-start; }
table { border-collapse: collapse; font-size: .85em; }
th, td { padding: .2em .6em; border-bottom: 1px solid #ddd; text-align: right; }
th { background: #f4f4f4; position: sticky; top: 0; }
td.collides { color: #e00000; font-weight: bold; }
.scroll { max-height: 32em; overflow-y: auto; }
dl.summary { display: grid; grid-template-columns: max-content auto; gap: .1em 1em; font-size: .9em; }
dl.summary dt { color: #555; } dl.summary dd { margin: 0; }
img { max-width: 100%; } pre { background: #f6f6f6; padding: .6em; overflow-x: auto; }
"""


#: plotly rejects the promise of an animation that the next one interrupts (pause, or the slider
#: during play) with ``undefined``: expected, so not an error on the console
_QUIET_INTERRUPTS = """<script>
window.addEventListener("unhandledrejection", function (e) { if (e.reason === undefined) { e.preventDefault(); } });
</script>"""


def html_page(title: str, body: str) -> str:
    """A complete HTML document around ``body`` (UTF-8, the page's styles)."""
    return (
        f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n"
        f'<meta name="viewport" content="width=device-width, initial-scale=1">\n<style>{_CSS}</style>\n'
        f"{_QUIET_INTERRUPTS}\n</head>\n<body>\n{body}\n</body>\n</html>\n"
    )


def plotly_div(fig, div_id: str, include_plotlyjs: bool) -> str:
    """``fig`` as an HTML ``<div>``; ``include_plotlyjs``: plotly.js inline before it (once per page)."""
    return fig.to_html(
        full_html=False,
        include_plotlyjs=bool(include_plotlyjs),
        div_id=div_id,
        auto_play=False,
        config={"responsive": True, "displaylogo": False},
    )


def _task_table(instance: Instance, view: PlanView) -> str:
    rows = task_rows(instance, view)
    rate = view.rate_mbps is not None
    named = any(instance.task_label(v) for v in range(1, instance.n + 1))  # a task column only then
    energy = instance.has_batteries
    head = (
        "<tr><th>node</th>"
        + ("<th>task</th>" if named else "")
        + "<th>window (s)</th><th>arrival (s)</th><th>service start (s)</th><th>robot</th>"
        + ("<th>rate (Mbit/s)</th>" if rate else "")
        + ("<th>energy (Wh)</th>" if energy else "")
        + "<th>collision</th></tr>"
    )
    body = []
    for r in rows:
        cls = ' class="collides"' if r["collides"] else ""
        task = f"<td>{html.escape(instance.task_label(r['node']))}</td>" if named else ""
        body.append(
            f"<tr><td>{r['node']}</td>{task}<td>[{r['window'][0]:g}, {r['window'][1]:g}]</td>"
            f"<td>{r['arrival']:.2f}</td><td>{r['start']:.2f}</td><td>{r['robot']}</td>"
            + (f"<td>{r['rate_mbps']:.1f}</td>" if rate else "")
            + (f"<td>{'' if r['energy_wh'] is None else format(r['energy_wh'], '.1f')}</td>" if energy else "")
            + f"<td{cls}>{'yes' if r['collides'] else ''}</td></tr>"
        )
    span = 5 + bool(named) + bool(rate) + bool(energy)
    for v in view.plan.dropped(instance):  # optional tasks left out, at their penalty
        assert instance.penalty is not None
        body.append(
            f'<tr class="dropped"><td>{v}</td><td colspan="{span}">dropped (optional, penalty '
            f"{float(instance.penalty[v - 1]):g} s)</td></tr>"
        )
    return (
        f'<div><h2>{html.escape(view.label)}: tasks</h2><div class="scroll"><table class="tasks" '
        f'data-plan="{html.escape(view.label)}">\n<thead>{head}</thead>\n<tbody>\n'
        + "\n".join(body)
        + "\n</tbody></table></div></div>"
    )


def _summary(instance: Instance, view: PlanView, details: dict[str, str] | None) -> str:
    plan = view.plan
    items = {
        "travel": f"{plan.travel_time(instance):.3f} s",
        "makespan": f"{plan.makespan():.3f} s",
        "collisions": str(len(find_collisions(instance, plan))),
    }
    if instance.penalty is not None:
        dropped = plan.dropped(instance)
        items["dropped"] = f"{len(dropped)} optional task(s)" + (f": {list(dropped)}" if dropped else "")
    if instance.resources:
        items["resources"] = ", ".join(f"{res.name} (capacity {res.capacity})" for res in instance.resources)
    if instance.pickup_delivery:
        items["pickup–delivery pairs"] = str(len(instance.pickup_delivery))
    if instance.chargers or plan.charges:
        stops = [c for k in range(plan.n_robots) for c in drawable_charges(instance, plan, k)]
        items["charging"] = f"{len(stops)} stop(s), {sum(c.end - c.start for c in stops):.1f} s" + (
            f", {sum(c.wh for c in stops):.1f} Wh" if instance.has_batteries else ""
        )
    lows = [(*tl.low, k) for k in range(plan.n_robots) if (tl := route_energy(instance, plan, k)) and tl.low]
    if lows and instance.batteries is not None:
        wh, where, k = min(lows)
        battery = instance.batteries[k]
        below = battery is not None and wh < battery.reserve_wh
        items["lowest energy"] = f"{wh:.1f} Wh, robot {k + 1} at {where}" + (
            f": below its reserve {battery.reserve_wh:g} Wh" if below and battery is not None else ""
        )
    if view.rate_mbps is not None and len(view.rate_mbps):
        items["overall rate"] = f"{float(np.nanmean(view.rate_mbps)):.1f} Mbit/s"  # NaN: a cancelled task
    items.update(details or {})
    dl = "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(v)}</dd>" for k, v in items.items())
    return f'<div><h2>{html.escape(view.label)}</h2><dl class="summary">{dl}</dl></div>'


def plan_page(
    instance: Instance,
    views: Sequence[PlanView],
    *,
    title: str | None = None,
    details: Sequence[dict[str, str]] | None = None,
    frames: int = DEFAULT_FRAMES,
) -> str:
    """The page's HTML: heading, a summary per plan (``details``: extra lines per plan, e.g.
    status, engine, bound), the figure of :func:`~.page.plan_figure` and the task tables."""
    title = title or " vs ".join(v.label for v in views)
    fig = plan_figure(instance, views, frames=frames)
    sub = (
        f"{html.escape(instance.name or 'instance')}: n = {instance.n} visit nodes, {instance.robots} robots, "
        f"{len(instance.conflicts)} conflict pairs. Drag the slider or press play: robots move, the beam serving "
        "each robot is lit gold, a collision turns both beams red. Hover for nodes, windows and times."
        + (
            f" {len(instance.chargers)} charger(s) (stars); charging stops are the striped bars, the energy "
            "on arrival is in the hovers."
            if instance.chargers
            else ""
        )
    )
    extra: list[dict[str, str] | None] = list(details) if details is not None else [None] * len(views)
    summaries = "".join(_summary(instance, v, extra[k]) for k, v in enumerate(views))
    body = (
        f'<h1>{html.escape(title)}</h1>\n<p class="sub">{sub}</p>\n'
        + plotly_div(fig, FIGURE_ID, True)
        + f'\n<div class="tables">{summaries}</div>\n<div class="tables">'
        + "".join(_task_table(instance, v) for v in views)
        + "</div>"
    )
    return html_page(title, body)


def write_plan_page(path: str | Path, instance: Instance, views: Sequence[PlanView], **kwargs) -> Path:
    """Write :func:`plan_page` to ``path`` atomically (:func:`~beamroute.formats.atomic.atomic_write_text`)."""
    return atomic_write_text(path, plan_page(instance, views, **kwargs))
