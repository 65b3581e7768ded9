"""The section "What the differences come from (measured)" of ``report.md``: one bullet per
finding, each from the numbers of :mod:`.report_numbers`."""

from __future__ import annotations

import numpy as np

from .paper import PAPER, _f, summarize
from .report_numbers import (
    ReportData,
    collided,
    conditional_gain,
    geometry,
    mean_of_means,
    nf_to_match,
    service_summaries,
)

__all__ = ["findings"]

Geometry = dict[str, dict[str, float]]


def findings(data: ReportData) -> list[str]:
    """The bullets of the section, in order: gain per scenario, service time, conflict model,
    tie-break per scenario, travel time of A, travel time and gain of B against A, rate level."""
    try:
        geo = geometry(data.config, data.rows)
    except Exception:  # noqa: BLE001 - no network etc.: leave the geometric lines out
        geo = {}
    out = [_gain_finding(data, s, geo) for s in data.scenarios]
    out += _service_finding(data) + _conflict_model_finding(data)
    out += [line for s in data.scenarios for line in _tie_break_finding(data, s)]
    out += _travel_a_finding(data) + _scenario_b_findings(data, geo)
    out += [line for s in data.scenarios for line in _rate_level_finding(data, s)]
    return out


def _gain_finding(data: ReportData, s: str, geo: Geometry) -> str:
    """Our gain against the paper's, and why most of our runs cannot gain."""
    sub = data.summary[s]
    coll, ok = collided(sub.values())
    g = mean_of_means(sub.values(), "gain")
    gp = mean_of_means(sub.values(), "gain_paired")
    pg = PAPER.get(s, {}).get("gain_mean", {})
    pgm = np.mean(list(pg.values())) if pg else None
    cond = [conditional_gain(data.rows, s, n) for n in sorted(sub)]
    wc = [c[0] for c in cond if c[0] is not None]
    return (
        f"- **Gain, scenario {s}.** Ours {gp:.2f} % on average over n under the paper's interference model "
        f"(`paired_only`), {g:.2f} % under `all`, against the paper's {_f(pgm, 2, ' %')}. Only {coll} of {ok} "
        f"MP-CUA plans ({100 * coll / max(1, ok):.0f} %) "
        f"have any collision, so most runs cannot gain; over runs with a collision the mean gain is "
        f"{_f(float(np.mean(wc)) if wc else None, 2, ' %')}. "
        + (
            "The paper's smallest gain, 7.34 % (+50.4 Mbps), is not a per-run minimum: 50.4 / 0.0734 = 686.6 "
            "Mbps, the top of its MP-CUA range, so it compares the top whiskers of its box plots. "
            if s == "A"
            else ""
        )
        + f"With the SPEC defaults (service {data.config.service_s:g} s, no waiting, 5 m/s) a service interval is "
        f"short against a route"
        + (
            f"; and {100 * geo[s]['same_robot']:.0f} % of the conflict pairs are served by one robot in our "
            f"MP-CUA plans, which cannot collide with itself (the two nodes of a pair sit in mirror-image beams "
            f"on both sides of a shared edge, {geo[s]['pair_m']:.1f} m apart on average, a region one route "
            f"tends to cover)"
            if s in geo
            else ""
        )
        + "."
    )


def _service_finding(data: ReportData) -> list[str]:
    """Collisions and gain of scenario A at each service time of the sweeps."""
    if not data.service_sweeps:
        return []
    parts = []
    for w, sm in service_summaries(data):
        a = sm.get("A", {})
        if not a:
            continue
        coll, ok = collided(a.values())
        gg = mean_of_means(a.values(), "gain")
        parts.append(f"{w:g} s: {100 * coll / max(1, ok):.0f} % of CUA plans collide, mean gain {gg:.2f} %")
    if not parts:
        return []
    return [
        "- **Service time** (scenario A, same instances, fewer runs): "
        + "; ".join(parts)
        + ". Longer service makes collisions, and so the gain of MP-CA, more frequent."
    ]


def _conflict_model_finding(data: ReportData) -> list[str]:
    """Collisions and gain of scenario A under the other conflict model."""
    if not data.sensitivity_rows or data.sensitivity_config is None:
        return []
    a = summarize(data.sensitivity_rows).get("A", {})
    if not a:
        return []
    gg = mean_of_means(a.values(), "gain")
    coll, ok = collided(a.values())
    return [
        f"- **Conflict model** `{data.sensitivity_config.conflicts}` (scenario A): {100 * coll / max(1, ok):.0f} % "
        f"of CUA plans collide, mean gain {gg:.2f} % — a wider conflict graph catches more of the "
        f"interference that the `all` evaluation charges."
    ]


def _tie_break_finding(data: ReportData, s: str) -> list[str]:
    """How far the gain moves over the equally short MP-CUA plans."""
    spread = [
        (d["var_gain_min"]["mean"], d["var_gain_max"]["mean"])
        for d in data.summary[s].values()
        if d["var_gain_min"]["mean"] is not None
    ]
    if not spread:
        return []
    return [
        f"- **Tie-break, scenario {s}.** Over the equally short MP-CUA plans (route reversals) the mean "
        f"gain ranges from {np.mean([a for a, _ in spread]):.2f} % (the CUA variant with the "
        f"highest rate) to {np.mean([b for _, b in spread]):.2f} % (the lowest), averaged over n: of the same "
        f"order as the gain itself, so which optimal CUA plan a solver returns matters as much as collision "
        f"awareness does at these settings."
    ]


def _travel_a_finding(data: ReportData) -> list[str]:
    """Our scenario-A travel times against the paper's Table II."""
    if "A" not in data.summary:
        return []
    sub = data.summary["A"]
    p = PAPER["A"]["travel_cua"]
    common = [n for n in sorted(sub) if n in p]
    if not common:
        return []
    diff = [sub[n]["travel_cua"]["mean"] - p[n] for n in common]
    growth = sub[common[-1]]["travel_cua"]["mean"] - sub[common[0]]["travel_cua"]["mean"]
    return [
        f"- **Travel time, scenario A.** Ours − paper: "
        f"{', '.join(f'{x:+.2f} s' for x in diff)} (n = {', '.join(map(str, common))}). "
        + (
            f"Growth from n = {common[0]} to {common[-1]}: ours {growth:.2f} s, "
            f"paper {p[common[-1]] - p[common[0]]:.2f} s. "
            if len(common) > 1
            else ""
        )
        + "Same model, same geometry as far as the paper states it; the paper publishes neither "
        "its instances nor its seeds, and the remaining offset is not explained by anything we can "
        "measure here."
    ]


def _scenario_b_findings(data: ReportData, geo: Geometry) -> list[str]:
    """Scenario B against A: where the nodes lie, travel ratio, conflict pairs."""
    summary = data.summary
    if not ("A" in summary and "B" in summary and "A" in geo and "B" in geo):
        return []
    ns = [n for n in sorted(summary["B"]) if n in summary["A"]]
    ratio = np.mean([summary["B"][n]["travel_cua"]["mean"] / summary["A"][n]["travel_cua"]["mean"] for n in ns])
    pr = [PAPER["B"]["travel_cua"][n] / PAPER["A"]["travel_cua"][n] for n in ns if n in PAPER["B"]["travel_cua"]]
    nb = np.mean([summary["B"][n]["n_conflicts"]["mean"] for n in ns])
    na = np.mean([summary["A"][n]["n_conflicts"]["mean"] for n in ns])
    return [
        f"- **Travel time, scenario B.** Our B nodes lie on average {geo['B']['depot_m']:.1f} m from the "
        f"depot against {geo['A']['depot_m']:.1f} m in A (nearest neighbour {geo['B']['nearest_m']:.1f} m "
        f"vs {geo['A']['nearest_m']:.1f} m): uniform over three cells covers three times the area of "
        f"the collision hexagon. Our B/A travel ratio is {ratio:.2f}; the paper's is "
        f"{', '.join(f'{x:.2f}' for x in pr)} (n = {', '.join(map(str, ns))}), 1.00 for n = 12 and 14 "
        f"because its Table III repeats Table II there. The paper's B appears to use a smaller or more "
        f"central area than 'uniform over all cells' (SPEC §3); its Table III is not reproducible "
        f"from the text.",
        f"- **Gain, scenario B vs A.** Ours has {nb:.1f} conflict pairs per B instance against {na:.1f} "
        f"in A (most B nodes lie outside the collision area), so B gains less; the paper's B gains "
        f"equal its A gains at n = 12 and 14 to the digit (copied, like its Table III).",
    ]


def _rate_level_finding(data: ReportData, s: str) -> list[str]:
    """Our absolute MP-CUA rate against the paper's range, and the noise figure that meets it."""
    pr = PAPER.get(s, {}).get("cua_range_mbps")
    if not pr:
        return []
    nf_hi = nf_to_match(data.summary, s, data.config.noise_figure_db, pr[1])
    nf_lo = nf_to_match(data.summary, s, data.config.noise_figure_db, pr[0])
    cu = mean_of_means(data.summary[s].values(), "rate_cua")
    return [
        f"- **Rate level, scenario {s}.** Our mean MP-CUA rate is {cu:.0f} Mbps at a "
        f"{data.config.noise_figure_db:g} dB noise figure, above the paper's {pr[0]:.0f}–{pr[1]:.0f} Mbps. "
        "The same plans and draws land in the paper's range at a noise figure of "
        f"{_f(nf_hi, 1, ' dB')} (upper end) to {_f(nf_lo, 1, ' dB')} (lower end), a usual "
        "receiver noise figure, which the paper does not state; the Nakagami m is also unstated "
        "(ours 3/2). The gain in percent hardly moves with the noise figure (table below)."
    ]
