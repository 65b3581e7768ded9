"""What the plan page says of one plan, as data and text (no plotly): the plan to show
(:class:`PlanView`), the rows of its task table (:func:`task_rows`: window, arrival in the
motion model, service start, robot, rate, collision, energy on arrival), each route's energy
timeline (:func:`route_energy`) and the hover texts of nodes and routes built from them.

Split from :mod:`.page` (which re-exports the public names): the figure's traces
(:mod:`.page_traces`) and the page's table (:mod:`.page_html`) read the same rows.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..charging import Timeline, route_timeline, stays, stop_travel
from ..instance import Instance
from ..plan import Plan, robot_travel
from ..plan import collisions as find_collisions
from .motion import drawable_charges

__all__ = ["PlanView", "task_rows", "route_energy"]


@dataclass(frozen=True)
class PlanView:
    """One plan to show: its label (``MP-CA``), the plan, one summary line, and the per-node rates
    in Mbit/s (``[n]``, ``None`` without a network)."""

    label: str
    plan: Plan
    summary: str = ""
    rate_mbps: np.ndarray | None = None


def route_energy(instance: Instance, plan: Plan, k: int) -> Timeline | None:
    """Robot ``k``'s :func:`~beamroute.charging.route_timeline` (its energy and charges) when the
    robot has a battery or charges and the route can be timed; ``None`` otherwise."""
    cs = drawable_charges(instance, plan, k)
    battery = instance.batteries[k] if instance.batteries is not None and k < len(instance.batteries) else None
    route = plan.routes[k]
    if (battery is None and not cs) or k >= instance.robots or not all(1 <= v <= instance.n for v in route):
        return None
    try:
        return route_timeline(instance, k, route, plan.start[k], cs)
    except ValueError:
        return None


def task_rows(instance: Instance, view: PlanView) -> list[dict[str, Any]]:
    """One row per visit node: window (s), arrival (the motion model's: leave the previous stop
    when its service ends — or its charge, when the robot charges on the way — and drive there;
    s) and service start (s), robot (1-based), rate (Mbit/s, ``None`` without a network), whether
    it collides, and the energy on arrival (Wh, ``None`` for a robot without a battery)."""
    colliding = {v for c in find_collisions(instance, view.plan) for v in c.nodes}
    rows: dict[int, dict[str, Any]] = {}
    for k, (route, start) in enumerate(zip(view.plan.routes, view.plan.start)):
        tl = route_energy(instance, view.plan, k)
        energy = [None if tl is None or not np.isfinite(e) else float(e) for e in (tl.energy if tl else route)]
        for v, s, arrive, e in zip(route, start, _arrivals(instance, view.plan, k), energy):
            rows[v] = {
                "node": v,
                "window": tuple(float(t) for t in instance.windows[v - 1]),
                "arrival": min(arrive, float(s)),
                "start": float(s),
                "robot": k + 1,
                "rate_mbps": None if view.rate_mbps is None else float(view.rate_mbps[v - 1]),
                "collides": v in colliding,
                "energy_wh": e,
            }
    return [rows[v] for v in sorted(rows)]


def _arrivals(instance: Instance, plan: Plan, k: int) -> list[float]:
    """When robot ``k`` reaches each node of its route in the motion model (s): it leaves a stop
    when its service (or charge) ends and drives its travel time to the next."""
    cs = drawable_charges(instance, plan, k)
    T = stop_travel(instance, k) if cs else robot_travel(instance, k)  # a mixed fleet: robot k's
    w = instance.all_service
    prev, depart = 0, float(instance.depot_window[0])
    starts = iter(plan.start[k])
    out = []
    for stop, charge in stays(instance, plan.routes[k], cs):
        arrive = depart + float(T[prev, stop])
        if charge is None:
            out.append(arrive)
            depart = float(next(starts)) + float(w[stop])
        else:
            depart = float(charge.end)
        prev = stop
    return out


def _node_label(instance: Instance, v: int) -> str:
    """``node v`` and its task or vertex name (HTML-escaped: hover texts are HTML)."""
    name = instance.task_label(v) if 1 <= v <= instance.n else ""
    return f"node {v}" + (f" · {html.escape(name)}" if name else "")


def _node_hover(instance: Instance, rows: list[dict[str, Any]]) -> list[str]:
    by_node = {r["node"]: r for r in rows}
    out = []
    for v in range(1, instance.n + 1):
        r = by_node.get(v)
        if r is None:
            why = "dropped (optional)" if instance.optional[v] else "not served"
            out.append(f"{_node_label(instance, v)}: {why}")
            continue
        rate = "" if r["rate_mbps"] is None else f"<br>rate {r['rate_mbps']:.1f} Mbit/s"
        energy = "" if r["energy_wh"] is None else f"<br>energy on arrival {r['energy_wh']:.1f} Wh"
        out.append(
            f"{_node_label(instance, v)} (robot {r['robot']})<br>"
            f"window [{r['window'][0]:g}, {r['window'][1]:g}] s<br>"
            f"arrival {r['arrival']:.2f} s, service {r['start']:.2f} s{rate}{energy}"
            + ("<br><b>collides</b>" if r["collides"] else "")
        )
    return out


def _route_hover(instance: Instance, plan: Plan, k: int) -> str | None:
    """A route's hover with its battery: the energy at the start, at its lowest and on return,
    and its charging stops; ``None`` (the route's name only) for a robot without either."""
    tl = route_energy(instance, plan, k)
    if tl is None:
        return None
    lines = [f"robot {k + 1} route"]
    battery = instance.batteries[k] if instance.batteries is not None else None
    if battery is not None and tl.low is not None:
        lines.append(
            f"energy {battery.initial_wh:.1f} Wh at the start, {tl.back_energy:.1f} Wh on return "
            f"(reserve {battery.reserve_wh:g} Wh)"
        )
        lines.append(f"lowest {tl.low[0]:.1f} Wh at {html.escape(tl.low[1])}")
    for c in tl.charges:
        name = html.escape(instance.chargers[c.charger].name)
        lines.append(f"charging at {name}: [{c.start:.2f}, {c.end:.2f}) s, +{c.wh:.1f} Wh")
    return "<br>".join(lines)
