"""The numbers ``report.md`` quotes beyond :func:`~beamroute.experiments.paper.summarize`.

:class:`ReportData` bundles what the report is built from; the functions compute, from the
results rows or the summary, what its sections and findings quote: per-run values pooled over
n, gains conditional on collisions, the instances' geometry, the noise figure at which our
rates meet the paper's.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import SweepConfig
from .paper import summarize, task_of
from .worker import build_instance

__all__ = ["Row", "Summary", "ReportData", "pooled", "geometry", "mean_of_means", "collided", "service_summaries"]

Row = dict[str, Any]
#: :func:`~beamroute.experiments.paper.summarize`'s result: scenario → n → numbers.
Summary = dict[str, dict[int, dict[str, Any]]]


@dataclass(frozen=True)
class ReportData:
    """What the report is built from: the main sweep, its summary, the extra sweeps."""

    rows: Sequence[Row]
    config: SweepConfig
    summary: Summary
    info: dict[str, Any]
    sensitivity_rows: Sequence[Row] | None = None
    sensitivity_config: SweepConfig | None = None
    service_sweeps: Sequence[tuple[SweepConfig, Sequence[Row]]] = ()
    figure_dir: str = "figures"

    @property
    def scenarios(self) -> list[str]:
        """The scenarios of the summary, sorted."""
        return sorted(self.summary)


def mean_of_means(cells: Iterable[dict[str, Any]], key: str) -> Any:
    """The mean over ``cells`` (one per n) of ``cell[key]["mean"]``, cells without one left out."""
    return np.mean([d[key]["mean"] for d in cells if d[key]["mean"] is not None])


def collided(cells: Iterable[dict[str, Any]]) -> tuple[int, int]:
    """(MP-CUA plans with a collision, runs with a plan) over ``cells`` (one per n)."""
    cells = list(cells)
    return sum(d["runs_with_collisions"] for d in cells), sum(d["runs"] - d["no_plan"] for d in cells)


def service_summaries(data: ReportData) -> list[tuple[float, Summary]]:
    """(service time, summary) of the main sweep cut to the runs of the service sweeps, then of
    each service sweep."""
    runs = min(c.runs for c, _ in data.service_sweeps)
    base = summarize([r for r in data.rows if int(r["run"]) < runs])
    return [(data.config.service_s, base)] + [(c.service_s, summarize(r)) for c, r in data.service_sweeps]


def geometry(config: SweepConfig, rows: Sequence[Row]) -> dict[str, dict[str, float]]:
    """Per scenario, over the instances of the table (rebuilt from their seeds): mean distance of
    a visit node to the depot, mean distance to its nearest other node, mean conflict pairs."""
    out: dict[str, dict[str, float]] = {}
    routes = {
        (r["scenario"], int(r["n"]), int(r["run"])): r["routes"]
        for r in rows
        if r["scheme"] == "cua" and r.get("routes")
    }
    for s in sorted({c[0] for c in routes}):
        dep, nn, pair_d = [], [], []
        same, pairs = 0, 0
        for _, n, run in (c for c in sorted(routes) if c[0] == s):
            inst = build_instance(task_of(config, s, n, run))
            dep.append(float(np.linalg.norm(inst.xy - inst.depot_xy, axis=1).mean()))
            d = np.linalg.norm(inst.xy[:, None] - inst.xy[None], axis=-1)
            np.fill_diagonal(d, np.inf)
            nn.append(float(d.min(axis=1).mean()))
            robot = {}
            for k, part in enumerate(routes[(s, n, run)].split("|")):
                for v in part.split("-"):
                    robot[int(v)] = k
            for i, j in inst.conflicts:
                pairs += 1
                same += robot[int(i)] == robot[int(j)]
                pair_d.append(float(d[i - 1, j - 1]))
        out[s] = {
            "depot_m": float(np.mean(dep)),
            "nearest_m": float(np.mean(nn)),
            "same_robot": same / pairs if pairs else float("nan"),
            "pair_m": float(np.mean(pair_d)) if pair_d else float("nan"),
        }
    return out


def _by_run(
    rows: Sequence[Row], scenario: str, n: int | None = None, *, zero_rate: bool = False
) -> dict[tuple[int, int], dict[str, Row]]:
    """(n, run) → scheme → row, over the done rows of ``scenario`` (and ``n``) that have a rate
    (``zero_rate``: a rate of 0 counts as one)."""
    by: dict[tuple[int, int], dict[str, Row]] = {}
    for r in rows:
        rate = r.get("rate_all_mbps")
        if (
            r["scenario"] == scenario
            and (n is None or int(r["n"]) == n)
            and r.get("state") == "done"
            and (rate is not None if zero_rate else bool(rate))
        ):
            by.setdefault((int(r["n"]), int(r["run"])), {})[r["scheme"]] = r
    return by


def _both(
    rows: Sequence[Row], scenario: str, n: int | None = None, *, zero_rate: bool = False
) -> list[tuple[Row, Row]]:
    """(MP-CUA row, MP-CA row) of every run of :func:`_by_run` that has both."""
    return [
        (d["cua"], d["ca"])
        for d in _by_run(rows, scenario, n, zero_rate=zero_rate).values()
        if "cua" in d and "ca" in d
    ]


def pooled(rows: Sequence[Row], scenario: str, key: str) -> list[float]:
    """Per-run values over all n of a scenario: ``gain`` (%), ``rate_cua``, ``rate_ca``, ``increase``."""
    out = []
    for cua, ca in _both(rows, scenario, zero_rate=True):
        u, a = cua["rate_all_mbps"], ca["rate_all_mbps"]
        out.append({"gain": 100 * (a / u - 1), "rate_cua": u, "rate_ca": a, "increase": a - u}[key])
    return out


def conditional_gain(rows: Sequence[Row], scenario: str, n: int) -> tuple[float | None, float | None, int, int]:
    """Mean gain (%) over runs whose CUA plan has collisions, and over those without."""
    with_c: list[float] = []
    without: list[float] = []
    for cua, ca in _both(rows, scenario, n):
        g = 100 * (ca["rate_all_mbps"] / cua["rate_all_mbps"] - 1)
        (with_c if cua["collisions"] > 0 else without).append(g)
    return _mean_or_none(with_c), _mean_or_none(without), len(with_c), len(without)


def _mean_or_none(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if values else None


def max_gain_collisions(rows: Sequence[Row], s: str) -> int | None:
    """The MP-CUA collisions of the run of scenario ``s`` with the largest gain."""
    best = None
    for cua, ca in _both(rows, s):
        g = ca["rate_all_mbps"] / cua["rate_all_mbps"]
        if best is None or g > best[0]:
            best = (g, cua["collisions"])
    return None if best is None else best[1]


def negative(rows: Sequence[Row], scenario: str) -> tuple[int, int]:
    """(runs with a negative gain, runs) of a scenario."""
    g = pooled(rows, scenario, "gain")
    return sum(1 for x in g if x < -1e-9), len(g)


def travel_sd(rows: Sequence[Row], s: str, n: int) -> float | None:
    """Per-run standard deviation of the MP-CUA travel time of (``s``, ``n``)."""
    v = [
        r["objective_s"]
        for r in rows
        if r["scenario"] == s and int(r["n"]) == n and r["scheme"] == "cua" and r.get("objective_s") is not None
    ]
    return float(np.std(v, ddof=1)) if len(v) > 1 else None


def argmax_n(summary: Summary, scenario: str, key: str, which: str = "max") -> tuple[float | None, int | None]:
    """The largest (``which="max"``) or smallest per-run ``key`` over the n of a scenario, and its n."""
    best, at = None, None
    for n, d in summary.get(scenario, {}).items():
        v = d[key][which]
        if v is None:
            continue
        if best is None or (v > best if which == "max" else v < best):
            best, at = v, n
    return best, at


def nf_to_match(summary: Summary, scenario: str, base_nf: float, target: float) -> float | None:
    """Noise figure (dB, linear interpolation of the mean CUA rate over all n) at which our mean
    MP-CUA rate equals ``target`` Mbps; ``None`` outside the swept range."""
    sub = summary.get(scenario, {})
    if not sub:
        return None
    nfs = {base_nf: mean_of_means(sub.values(), "rate_cua")}
    for d in sub.values():
        for nf in d["nf"]:
            nfs.setdefault(nf, [])
    for nf in list(nfs):
        if nf == base_nf:
            continue
        vals = [
            d["nf"][nf]["rate_cua"]["mean"] for d in sub.values() if nf in d["nf"] and d["nf"][nf]["rate_cua"]["mean"]
        ]
        nfs[nf] = np.mean(vals) if vals else np.nan
    xs = sorted(nfs)
    ys = [float(nfs[x]) for x in xs]
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if (y0 - target) * (y1 - target) <= 0 and y0 != y1:
            return x0 + (target - y0) * (x1 - x0) / (y1 - y0)
    return None
