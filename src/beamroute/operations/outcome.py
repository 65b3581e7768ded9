"""What happened in one simulated shift (``docs/operations.md``, "Simulating a shift"): the
:class:`Outcome` of :func:`~beamroute.operations.simulate.simulate` — each robot's stops, each
realised service interval, the realised collisions of conflict pairs and overruns of shared
resources, the optional tasks left out, the rates under the channel model — and its
:func:`summary` row."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..channel import ChannelParams
from ..channel_models import ChannelModel
from ..charging import charger_conflicts
from ..instance import Instance
from ..plan import TIME_TOL, Plan
from ..timing import pair_overlaps
from .served import evaluate_served, expected_served
from .state import Track, track_energy

__all__ = ["Outcome", "realise", "summary"]


@dataclass
class Outcome:
    """What happened in one simulated shift."""

    instance: Instance
    tracks: tuple[Track, ...]
    scheme: str
    replans: int = 0
    failed_replans: int = 0
    rejected: list[int] = field(default_factory=list)
    latency_s: list[float] = field(default_factory=list)
    services: list[dict] = field(default_factory=list)
    collisions: list[dict] = field(default_factory=list)
    overruns: list[dict] = field(default_factory=list)
    dropped: list[int] = field(default_factory=list)
    charges: int = 0
    shortfalls: list[dict] = field(default_factory=list)
    charger_overruns: list[dict] = field(default_factory=list)
    stranded: list[dict] = field(default_factory=list)  # {robot, at_s, energy_wh}: down with an empty battery
    charge_collisions: list[dict] = field(default_factory=list)
    overall_mbps: float | None = None
    ci95_mbps: tuple[float, float] | None = None
    shift_s: float = 0.0


def realise(out: Outcome, model: ChannelModel | None = None, seed: int = 0, realisations: int = 0) -> None:
    """Services, realised collisions and rates of the shift that happened (rates under ``model``,
    the paper's by default: expected over ``realisations`` seeded by ``seed``, or one draw)."""
    inst = out.instance
    rows = []
    t = np.full(inst.n + 1, np.nan)
    dur = np.array(inst.service, dtype=float)
    rob = np.zeros(inst.n + 1, dtype=int)
    for tr in out.tracks:
        for s in tr.tasks:
            assert s.node is not None
            v = s.node
            t[v], dur[v - 1], rob[v] = s.begin, s.leave - s.begin, tr.robot + 1
            rows.append(
                {
                    "robot": tr.robot + 1,
                    "node": v,
                    "arrive_s": s.arrive,
                    "start_s": s.begin,
                    "end_s": s.leave,
                    "window_close_s": float(inst.windows[v - 1, 1]),
                    "late_s": max(0.0, s.begin - float(inst.windows[v - 1, 1])),
                }
            )
    pairs = np.asarray(inst.conflicts).reshape(-1, 2)
    if len(pairs):
        w = np.r_[0.0, dur, 0.0]
        ov, lo = pair_overlaps(np.r_[t, np.nan], w, pairs[:, 0], pairs[:, 1])
        with np.errstate(invalid="ignore"):
            hit = np.flatnonzero((ov > TIME_TOL) & (rob[pairs[:, 0]] != rob[pairs[:, 1]]))
        out.collisions = [
            {"nodes": [int(pairs[h, 0]), int(pairs[h, 1])], "overlap_s": float(ov[h]), "at_s": float(lo[h])}
            for h in hit
        ]
    out.overruns = _overruns(inst, t, dur)
    out.charges = sum(s.kind == "charge" for tr in out.tracks for s in tr.stops)
    out.shortfalls = _shortfalls(inst, out.tracks)
    out.charger_overruns, out.charge_collisions = _charging(inst, out.tracks, t, dur, rob)
    served = {int(r["node"]) for r in rows}
    out.dropped = [int(v) for v in np.flatnonzero(inst.optional) if v not in served and v not in out.rejected]
    served_inst = inst.replace(service=dur, late_weight=None, fleet=None, travel_model=None)
    routes = tuple(tuple(s.node for s in tr.tasks if s.node is not None) for tr in out.tracks)
    plan = Plan(
        routes,
        tuple(tuple(s.begin for s in tr.tasks) for tr in out.tracks),
        tuple(tr.stops[-1].arrive for tr in out.tracks),
    )
    params = None if model is None else ChannelParams(model=model)
    if realisations:
        rate = expected_served(served_inst, plan, params, seed, realisations)
        per_node = None if rate is None else rate.per_node_mbps * 1e6
        out.overall_mbps, out.ci95_mbps = (None, None) if rate is None else (rate.expected_mbps, rate.ci95_mbps)
    else:
        ev = evaluate_served(served_inst, plan, params)
        per_node, out.overall_mbps = ev.rate_bps, ev.overall_mbps
    if per_node is not None:
        for r in rows:
            r["rate_mbps"] = float(per_node[int(r["node"]) - 1]) / 1e6
    out.services = sorted(rows, key=lambda r: (r["start_s"], r["robot"]))


def _overruns(inst: Instance, t: np.ndarray, dur: np.ndarray) -> list[dict]:
    """The realised services that began while their resource was full (``capacity`` member
    services running already): the shift rule that execution broke, as realised collisions are
    for conflict pairs (``t``: ``[n + 1]`` realised starts, NaN unserved; ``dur``: ``[n]`` s)."""
    out = []
    for res in inst.resources:
        members = sorted((float(t[v]), float(t[v] + dur[v - 1]), v) for v in res.nodes if np.isfinite(t[v]))
        for i, (s, _, v) in enumerate(members):
            running = sum(1 for s2, e2, _ in members[:i] if e2 - TIME_TOL > s)
            if running >= res.capacity:
                out.append({"resource": res.name, "node": int(v), "at_s": s, "running": running})
    return out


def _charging(
    inst: Instance, tracks: tuple[Track, ...], t: np.ndarray, dur: np.ndarray, rob: np.ndarray
) -> tuple[list[dict], list[dict]]:
    """The realised charges that broke a rule the plan kept: a charge begun while its charger
    held ``capacity`` robots already (``{charger, robot, at_s, running}``), and a charge that
    overlapped another robot's service at a conflicting node or its charge at a conflicting
    charger (``{charger, robots, node | other_charger, overlap_s, at_s}``; ``t``, ``dur``,
    ``rob``: the realised starts, service seconds and robots of the nodes, as in :func:`realise`)."""
    stays = [(tr.robot + 1, s.charger, s.begin, s.leave) for tr in tracks for s in tr.stops if s.charger is not None]
    if not stays:
        return [], []
    node_c, char_c = charger_conflicts(inst)
    overruns = []
    for c, ch in enumerate(inst.chargers):
        here = sorted((b, e, k) for k, cc, b, e in stays if cc == c)
        for i, (b, _, k) in enumerate(here):
            running = sum(1 for b2, e2, _ in here[:i] if e2 - TIME_TOL > b)
            if running >= ch.capacity:
                overruns.append({"charger": ch.name, "robot": k, "at_s": b, "running": running})
    hits = []
    for a, (k, c, b, e) in enumerate(stays):
        name = inst.chargers[c].name
        for v in node_c[c]:
            if rob[v] and rob[v] != k and np.isfinite(t[v]):
                lo, hi = max(b, float(t[v])), min(e, float(t[v] + dur[v - 1]))
                if hi - lo > TIME_TOL:
                    hits.append(
                        {"charger": name, "robots": [k, int(rob[v])], "node": v, "overlap_s": hi - lo, "at_s": lo}
                    )
        for q, c2, b2, e2 in stays[a + 1 :]:
            lo, hi = max(b, b2), min(e, e2)
            if q != k and c2 in char_c[c] and hi - lo > TIME_TOL:
                other = inst.chargers[c2].name
                hits.append(
                    {"charger": name, "robots": [k, q], "other_charger": other, "overlap_s": hi - lo, "at_s": lo}
                )
    return overruns, hits


def _shortfalls(inst: Instance, tracks: tuple[Track, ...]) -> list[dict]:
    """Per robot whose realised energy fell below its battery's reserve (slower legs than
    planned cost more energy): the lowest energy, Wh, and when (on arrival somewhere or at the
    end of a service); ``[]`` without batteries."""
    if inst.batteries is None:
        return []
    out = []
    for tr in tracks:
        b = inst.batteries[tr.robot]
        if b is None:
            continue
        low, when = b.initial_wh, float(inst.depot_window[0])
        for i, st in enumerate(tr.stops[1:], start=1):
            if not np.isfinite(st.arrive):
                continue
            for E, at in (
                (track_energy(inst, tr, i, st.arrive), st.arrive),
                (track_energy(inst, tr, i + 1, st.leave), st.leave),
            ):
                if np.isfinite(at) and E < low:
                    low, when = E, at
        if low < b.reserve_wh - 1e-6:
            out.append(
                {"robot": tr.robot + 1, "lowest_wh": float(low), "at_s": float(when), "reserve_wh": b.reserve_wh}
            )
    return out


def summary(out: Outcome) -> dict:
    """The summary table of a shift: tasks served, on time %, mean / max lateness, utilisation,
    realised collisions and resource overruns, optional tasks dropped, mean rate, re-plan
    latency p50 / p95."""
    late = np.array([r["late_s"] for r in out.services]) if out.services else np.zeros(0)
    busy = 0.0
    for tr in out.tracks:
        for a, b in zip(tr.stops, tr.stops[1:]):
            end = min(b.leave if b.kind == "task" else b.arrive, out.shift_s)
            busy += max(0.0, min(b.arrive, out.shift_s) - min(a.leave, out.shift_s))  # driving
            if b.kind == "task":
                busy += max(0.0, end - min(b.begin, out.shift_s))  # serving
    lat = np.array(out.latency_s) if out.latency_s else np.zeros(1)
    row = {
        "scheme": out.scheme,
        "tasks": int(out.instance.n),
        "served": len(out.services),
        "rejected": len(out.rejected),
        "on_time_pct": 100.0 * float(np.mean(late <= TIME_TOL)) if len(late) else 0.0,
        "mean_late_s": float(late.mean()) if len(late) else 0.0,
        "max_late_s": float(late.max()) if len(late) else 0.0,
        "utilisation_pct": float(100.0 * busy / (out.shift_s * out.instance.robots)) if out.shift_s > 0 else 0.0,
        "collisions": len(out.collisions),
        "resource_overruns": len(out.overruns),
        "dropped": len(out.dropped),
        "mean_rate_mbps": out.overall_mbps,
        "rate_ci95_low_mbps": None if out.ci95_mbps is None else out.ci95_mbps[0],
        "rate_ci95_high_mbps": None if out.ci95_mbps is None else out.ci95_mbps[1],
        "replans": out.replans,
        "failed_replans": out.failed_replans,
        "replan_p50_s": float(np.percentile(lat, 50)),
        "replan_p95_s": float(np.percentile(lat, 95)),
    }
    if out.instance.batteries is not None:  # the energy columns: only for a fleet with batteries
        row["charges"] = out.charges
        row["energy_shortfalls"] = len(out.shortfalls)
        row["charger_overruns"] = len(out.charger_overruns)
        row["charge_collisions"] = len(out.charge_collisions)
        row["stranded"] = len(out.stranded)
    return row
