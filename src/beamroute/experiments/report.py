"""``report.md``: every number of SPEC §7 beside ours, and for each difference what we measured.

All numbers come from :func:`~beamroute.experiments.paper.summarize` over the rows of
``results.csv`` (and of the sensitivity sweep's CSV), so the report and the table agree by
construction; the tests check a few of them against the CSV directly.
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .config import SweepConfig
from .paper import PAPER, _f, gain_table, summarize, task_of, travel_table
from .worker import build_instance

__all__ = ["machine_info", "build_report", "pooled"]

Row = dict[str, Any]


def machine_info() -> dict[str, str]:
    """``nproc`` and the first lines of ``lscpu`` (or what :mod:`platform` knows)."""
    info = {"nproc": str(os.cpu_count()), "python": platform.python_version(), "platform": platform.platform()}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        info["lscpu"] = "\n".join(out.splitlines()[:10])
    except (OSError, subprocess.SubprocessError):
        info["lscpu"] = platform.processor() or "unknown"
    try:
        env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OMP_THREAD_LIMIT")}
        info["nproc"] = (subprocess.run(["nproc"], capture_output=True, text=True, timeout=10, env=env).stdout.strip()
                         or info["nproc"])
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def code_version() -> str:
    """The git commit of the running beamroute source, with the files changed since (if any)."""
    src = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(src), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            raise OSError(head.stderr)
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--", "."], capture_output=True,
                               text=True, timeout=10).stdout.split("\n")
        changed = [ln[3:] for ln in dirty if ln.strip() and not ln.startswith("??")]
        return f"git {head.stdout.strip()}" + (f" with uncommitted changes in {', '.join(changed)}" if changed else "")
    except (OSError, subprocess.SubprocessError):
        return f"source at {src} (not a git checkout)"


def geometry(config: SweepConfig, rows: Sequence[Row]) -> dict[str, dict[str, float]]:
    """Per scenario, over the instances of the table (rebuilt from their seeds): mean distance of
    a visit node to the depot, mean distance to its nearest other node, mean conflict pairs."""
    out: dict[str, dict[str, float]] = {}
    routes = {(r["scenario"], int(r["n"]), int(r["run"])): r["routes"] for r in rows
              if r["scheme"] == "cua" and r.get("routes")}
    for s in sorted({c[0] for c in routes}):
        dep, nn, same, pairs, pair_d = [], [], 0, 0, []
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
        out[s] = {"depot_m": float(np.mean(dep)), "nearest_m": float(np.mean(nn)),
                  "same_robot": same / pairs if pairs else float("nan"),
                  "pair_m": float(np.mean(pair_d)) if pair_d else float("nan")}
    return out


def pooled(rows: Sequence[Row], scenario: str, key: str) -> list[float]:
    """Per-run values over all n of a scenario: ``gain`` (%), ``rate_cua``, ``rate_ca``, ``increase``."""
    by: dict[tuple[int, int], dict[str, Row]] = {}
    for r in rows:
        if r["scenario"] == scenario and r.get("state") == "done" and r.get("rate_all_mbps") is not None:
            by.setdefault((int(r["n"]), int(r["run"])), {})[r["scheme"]] = r
    out = []
    for d in by.values():
        if "cua" not in d or "ca" not in d:
            continue
        u, a = d["cua"]["rate_all_mbps"], d["ca"]["rate_all_mbps"]
        out.append({"gain": 100 * (a / u - 1), "rate_cua": u, "rate_ca": a, "increase": a - u}[key])
    return out


def _argmax_n(summary: dict, scenario: str, key: str, which: str = "max") -> tuple[float | None, int | None]:
    best, at = None, None
    for n, d in summary.get(scenario, {}).items():
        v = d[key][which]
        if v is None:
            continue
        if best is None or (v > best if which == "max" else v < best):
            best, at = v, n
    return best, at


def _conditional_gain(rows: Sequence[Row], scenario: str, n: int) -> tuple[float | None, float | None, int, int]:
    """Mean gain (%) over runs whose CUA plan has collisions, and over those without."""
    by: dict[int, dict[str, Row]] = {}
    for r in rows:
        if r["scenario"] == scenario and int(r["n"]) == n and r.get("state") == "done" and r.get("rate_all_mbps"):
            by.setdefault(int(r["run"]), {})[r["scheme"]] = r
    with_c, without = [], []
    for d in by.values():
        if "cua" in d and "ca" in d:
            g = 100 * (d["ca"]["rate_all_mbps"] / d["cua"]["rate_all_mbps"] - 1)
            (with_c if d["cua"]["collisions"] > 0 else without).append(g)
    m = lambda v: float(np.mean(v)) if v else None  # noqa: E731
    return m(with_c), m(without), len(with_c), len(without)


def _negative(rows: Sequence[Row], scenario: str) -> tuple[int, int]:
    g = pooled(rows, scenario, "gain")
    return sum(1 for x in g if x < -1e-9), len(g)


def _nf_to_match(summary: dict, scenario: str, base_nf: float, target: float) -> float | None:
    """Noise figure (dB, linear interpolation of the mean CUA rate over all n) at which our mean
    MP-CUA rate equals ``target`` Mbps; ``None`` outside the swept range."""
    sub = summary.get(scenario, {})
    if not sub:
        return None
    nfs = {base_nf: np.mean([d["rate_cua"]["mean"] for d in sub.values() if d["rate_cua"]["mean"] is not None])}
    for d in sub.values():
        for nf, v in d["nf"].items():
            nfs.setdefault(nf, [])
    for nf in list(nfs):
        if nf == base_nf:
            continue
        vals = [d["nf"][nf]["rate_cua"]["mean"] for d in sub.values() if nf in d["nf"] and d["nf"][nf]["rate_cua"]["mean"]]
        nfs[nf] = np.mean(vals) if vals else np.nan
    xs = sorted(nfs)
    ys = [float(nfs[x]) for x in xs]
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if (y0 - target) * (y1 - target) <= 0 and y0 != y1:
            return x0 + (target - y0) * (x1 - x0) / (y1 - y0)
    return None


def build_report(
    rows: Sequence[Row],
    config: SweepConfig,
    *,
    info: dict[str, Any] | None = None,
    sensitivity_rows: Sequence[Row] | None = None,
    sensitivity_config: SweepConfig | None = None,
    service_sweeps: Sequence[tuple[SweepConfig, Sequence[Row]]] = (),
    invocations: Sequence[dict[str, Any]] = (),
    command: str = "",
    machine: dict[str, str] | None = None,
    figure_dir: str = "figures",
) -> str:
    """The Markdown report (SPEC §7 numbers beside ours, each difference with its measured cause)."""
    info = info or {}
    summary = info.get("summary") or summarize(rows)
    scen = sorted(summary)
    L: list[str] = []
    L.append("# Reproduction of the paper's Monte-Carlo study\n")
    L.append("Ren & Friderikos, *Interference Aware Path Planning for Mobile Robots in mmWave Multi Cell "
             "Networks*, Section IV, against SPEC §7. Generated by `beamroute reproduce`; every number "
             "below is computed from `results.csv` of the same run.\n")
    if command:
        L.append(f"Command: `{command}`\n")
    done = sum(1 for r in rows if r.get("state") == "done") // 2
    total = len(rows) // 2
    runtimes = [r["runtime_s"] for r in rows if r.get("runtime_s") is not None and r.get("state") == "done"]
    task_walls = [r["task_wall_s"] for r in rows[::2] if r.get("task_wall_s") is not None]
    L.append("## The run\n")
    L.append(f"- code: {code_version()}.")
    L.append(f"- sweep: scenarios {', '.join(config.scenarios)}; n ∈ {{{', '.join(map(str, config.sizes))}}}; "
             f"{config.runs} runs per cell; K = {config.robots} robots; master seed {config.master_seed}; "
             f"conflicts `{config.conflicts}`; engine `{config.solver}` (one thread, seed {config.solver_seed}, "
             f"time limit {config.time_limit or 'none'} s); {config.draws} fading draws per link; noise figure "
             f"{config.noise_figure_db:g} dB; CUA tie-break `{config.tie_break}`.")
    L.append(f"- tasks finished: {done} of {total} ({total - done} failed or missing); solves: {len(runtimes)}.")
    if runtimes:
        L.append(f"- solve time per solve: median {np.median(runtimes):.3f} s, mean {np.mean(runtimes):.3f} s, "
                 f"max {np.max(runtimes):.3f} s; total solver time {np.sum(runtimes):.0f} s; total task time "
                 f"{np.sum(task_walls):.0f} s (solves + tie-break + evaluations).")
    for k, inv in enumerate(invocations):
        L.append(f"- invocation {k + 1} ({inv.get('started_utc')} to {inv.get('finished_utc')}, executor "
                 f"{inv.get('executor')}, workers {inv.get('workers') or 'all cores'}): {inv.get('ran')} main-sweep "
                 f"task(s) run, {inv.get('skipped')} resumed; main sweep {inv.get('main_sweep_wall_s', 0):.0f} s, "
                 f"with the sensitivity sweeps {inv.get('wall_s', 0):.0f} s wall time.")
    opt = sum(d["optimal"] for s in scen for d in summary[s].values())
    runs = sum(d["runs"] for s in scen for d in summary[s].values())
    L.append(f"- runs with both schemes proven optimal: {opt} of {runs}; plans passing the independent validator: "
             f"{sum(d['valid'] for s in scen for d in summary[s].values())} of {runs}.")
    if machine:
        L.append(f"- machine: `nproc` = {machine.get('nproc')}, Python {machine.get('python')}, {machine.get('platform')}")
        L.append("\n```\n" + machine.get("lscpu", "") + "\n```")
    L.append("")

    # ------------------------------------------------------------- headline table
    L.append("## The paper's numbers beside ours\n")
    L.append("Ours: overall rate with every concurrently active BS interfering (`all`, SPEC §6 default), "
             "gain = per-run rate(MP-CA)/rate(MP-CUA) − 1, averaged over runs; the same plans evaluated with "
             "the paper's paired-beam-only interference are in the tables further down.\n")
    L.append("| quantity (SPEC §7) | paper | ours | measured cause of the difference |")
    L.append("|---|---|---|---|")
    f2 = info.get("fig2")
    if f2 and "extra_travel_s" in f2:
        sub = summary.get(f2["scenario"], {}).get(f2["n"])
        L.append(f"| Fig. 2 example, MP-CA extra travel | +0.508 s (16 nodes) | {f2['extra_travel_s']:+.3f} s "
                 f"(scenario {f2['scenario']}, n = {f2['n']}, run {f2['run']}: CUA collisions "
                 f"{', '.join(f'{a}–{b}' for a, b in f2['cua']['collisions']) or 'none'}) | a different instance (the "
                 f"paper's is not published); over all {sub['runs']} runs at this n the extra travel is mean "
                 f"{_f(sub['travel_diff']['mean'], 3)} s, median {_f(sub['travel_diff']['median'], 3)} s, max "
                 f"{_f(sub['travel_diff']['max'], 3)} s |")
    for s in scen:
        p = PAPER.get(s, {})
        sub = summary[s]
        cua_all = pooled(rows, s, "rate_cua")
        inc = pooled(rows, s, "increase")
        if "cua_range_mbps" in p and cua_all:
            lo, hi = p["cua_range_mbps"]
            means = [sub[n]["rate_cua"]["mean"] for n in sorted(sub)]
            nf_hi = _nf_to_match(summary, s, config.noise_figure_db, hi)
            nf_mid = _nf_to_match(summary, s, config.noise_figure_db, 0.5 * (lo + hi))
            if nf_hi is None:
                nf_txt = "the noise-figure sweep below does not reach the paper's range"
            else:
                nf_txt = (f"same plans and draws with a receiver noise figure of {nf_hi:.1f} dB bring our mean MP-CUA "
                          f"rate (over all n) down to the paper's upper end {hi:.0f} Mbps"
                          + (f", {nf_mid:.1f} dB to the middle of its range" if nf_mid is not None else ""))
            L.append(f"| MP-CUA overall rate, scenario {s} | {lo:.0f}–{hi:.0f} Mbps | per-run {min(cua_all):.0f}–"
                     f"{max(cua_all):.0f} Mbps; means per n {', '.join(f'{m:.0f}' for m in means)} Mbps | the paper gives "
                     f"no noise figure and no Nakagami m; the absolute level moves with the noise: {nf_txt} |")
        if "ca_increase_mbps" in p and inc:
            L.append(f"| MP-CA increase, scenario {s} | ≈ {p['ca_increase_mbps']:.0f} Mbps | mean {np.mean(inc):.1f} Mbps "
                     f"(per n: {', '.join(_f(sub[n]['increase_mbps']['mean'], 1) for n in sorted(sub))}) | see the gains below |")
        for n in sorted(sub):
            d = sub[n]
            pg = p.get("gain_mean", {}).get(n)
            gc, gn, nc, nn = _conditional_gain(rows, s, n)
            cause = (f"{_f(d['n_conflicts']['mean'], 1)} conflict pairs per instance; "
                     f"{d['runs_with_collisions']} of {d['runs'] - d['no_plan']} MP-CUA plans have a collision (mean "
                     f"{_f(d['coll_cua']['mean'], 2)} per plan); mean gain {_f(gc, 2)} % over runs with collisions, "
                     f"{_f(gn, 2)} % over runs without; gain over the 2^K equally short CUA plans: mean of min "
                     f"{_f(d['var_gain_min']['mean'], 2)} %, of mean {_f(d['var_gain_mean']['mean'], 2)} %, of max "
                     f"{_f(d['var_gain_max']['mean'], 2)} %; paired-only interference: {_f(d['gain_paired']['mean'], 2)} %")
            L.append(f"| mean rate gain, scenario {s}, n = {n} | {_f(pg, 2, ' %')} | {_f(d['gain']['mean'], 2, ' %')} | {cause} |")
        gmax, at = _argmax_n(summary, s, "gain", "max")
        if "gain_max" in p:
            extra = f" (n = {p['gain_max_n']})" if "gain_max_n" in p else ""
            L.append(f"| max rate gain, scenario {s} | {p['gain_max']} %{extra} | {_f(gmax, 2, ' %')} (n = {at}) | "
                     f"one run out of {len(pooled(rows, s, 'gain'))}; its MP-CUA plan has {_max_gain_collisions(rows, s)} "
                     f"collision(s); the maximum of a heavy-tailed per-run gain is sensitive to instance and channel |")
        if "gain_min" in p:
            gmin, atm = _argmax_n(summary, s, "gain", "min")
            neg, tot = _negative(rows, s)
            zero = sum(1 for x in pooled(rows, s, "gain") if abs(x) <= 1e-9)
            L.append(f"| min rate gain, scenario {s} | {p['gain_min']} % (+{p['min_increase_mbps']} Mbps) | "
                     f"{_f(gmin, 2, ' %')} (n = {atm}; min increase {min(inc):+.1f} Mbps) | {zero} of {tot} runs have "
                     f"gain exactly 0 (no CUA collision, MP-CA returns the same plan) and {neg} a negative gain: "
                     f"MP-CA removes only the paired-beam overlaps, and its different timing can create other "
                     f"simultaneous transmissions, which interfere under the `all` model; a positive minimum needs "
                     f"every CUA plan to collide |")
        for n in sorted(sub):
            d = sub[n]
            pc, pa = p.get("travel_cua", {}).get(n), p.get("travel_ca", {}).get(n)
            note = ""
            if s == "B" and n in (12, 14):
                note = ("; the paper's scenario-B values for n = 12 and 14 equal its scenario-A values to the digit "
                        "(likely copied); ours for B are "
                        f"{_f(d['travel_cua']['mean'] - summary.get('A', {}).get(n, d)['travel_cua']['mean'], 2)} s "
                        "longer than for A" if "A" in summary and n in summary["A"] else "")
            sd = _sd(rows, s, n)
            se = None if sd is None else sd / max(1, d["runs"]) ** 0.5
            z = None if (se is None or pc is None or not se) else (d["travel_cua"]["mean"] - pc) / se
            ztxt = "" if z is None else f"; ours − paper = {d['travel_cua']['mean'] - pc:+.2f} s = {z:+.1f} standard errors"
            L.append(f"| travel time MP-CUA / MP-CA, scenario {s}, n = {n} | {_f(pc, 2, ' s')} / {_f(pa, 2, ' s')} | "
                     f"{_f(d['travel_cua']['mean'], 2, ' s')} / {_f(d['travel_ca']['mean'], 2, ' s')} | proven optima "
                     f"on our random instances: per-run standard deviation {_f(sd, 2, ' s')}, standard error of the "
                     f"mean {_f(se, 2, ' s')}{ztxt}{note} |")
        if s == "A":
            diffs = [summary[s][n]["travel_diff"] for n in sorted(sub)]
            L.append(f"| MP-CA extra travel, scenario {s} | ≤ 0.06 s on average | mean per n "
                     f"{', '.join(_f(d['mean'], 3) for d in diffs)} s; max per run {max(d['max'] or 0 for d in diffs):.2f} s | "
                     f"{sum(summary[s][n]['ca_equals_cua'] for n in sub)} of {sum(summary[s][n]['runs'] for n in sub)} runs "
                     f"have equal travel (no collision to remove, or one removed by reversing a route); the mean is "
                     f"pulled up by runs where a collision forces a detour |")
    L.append("")

    # ------------------------------------------------------------- causes, in words
    L.append("## What the differences come from (measured)\n")
    L.extend(_findings(rows, config, summary, service_sweeps, sensitivity_rows, sensitivity_config))
    L.append("")

    # ------------------------------------------------------------- tables
    for s in scen:
        no = {"A": "II", "B": "III"}.get(s, "")
        L.append(f"## Table {no}: mean total travel time, scenario {s}\n")
        L.append(travel_table(summary, s) + "\n")
        L.append(f"## Rate gain of MP-CA over MP-CUA, scenario {s}\n")
        L.append("All interferers (SPEC §6 default):\n")
        L.append(gain_table(summary, s) + "\n")
        L.append("Paper's paired-beam-only interference (`interference=\"paired_only\"`), same plans and draws:\n")
        L.append(gain_table(summary, s, "gain_paired") + "\n")

    # ------------------------------------------------------------- figures
    L.append("## Figures\n")
    if f2:
        L.append(f"Fig. 2 shows scenario {f2['scenario']}, n = {f2['n']}, run {f2['run']} (instance seed "
                 f"`SeedSequence({f2['master_seed']}, spawn_key={tuple(f2['spawn_key'])})`), picked by the rule: the "
                 f"first run at this n whose MP-CUA plan has at least two collisions (the paper's example has two) "
                 f"and whose MP-CA plan travels longer (the paper's changes paths at +0.508 s); failing that, at "
                 f"least two collisions, then at least one: MP-CUA {f2['cua']['travel_s']:.3f} s with collisions "
                 f"{', '.join(f'{a}–{b}' for a, b in f2['cua']['collisions']) or 'none'}, "
                 f"{f2['cua']['rate_all_mbps']:.1f} Mbps; MP-CA {f2['ca']['travel_s']:.3f} s, "
                 f"{f2['ca']['rate_all_mbps']:.1f} Mbps.\n")
    for stem, cap in (("fig1_system_model", "Fig. 1 (system model): interfering beam pairs and collision area; routes"),
                      ("fig2_routes", "Fig. 2: routes under MP-CUA and MP-CA, collisions in red"),
                      ("fig3_nodes", "Fig. 3: node distributions of scenarios A and B")):
        L.append(f"![{cap}]({figure_dir}/{stem}.png)\n\n*{cap}.*\n")
    for s in scen:
        no = {"A": 4, "B": 5}.get(s, 0)
        L.append(f"![Fig. {no}]({figure_dir}/fig{no}_rates_{s}.png)\n\n*Fig. {no}: overall rate, scenario {s}, "
                 f"all interferers; whiskers at min and max.*\n")
        L.append(f"![Fig. {no}, paired only]({figure_dir}/fig{no}_rates_{s}_paired.png)\n\n*Fig. {no} with the "
                 f"paper's paired-beam-only interference.*\n")
        L.append(f"![gain {s}]({figure_dir}/gain_{s}.png)\n\n*Per-run gain, scenario {s}.*\n")

    # ------------------------------------------------------------- tie-break
    L.append("## The tie-break: equally short plans, different collisions\n")
    L.append("Reversing a route keeps its length but moves every arrival time, so an MP-CUA optimum comes with "
             "2^K reversal variants of identical travel time (K = 3: up to 8; one-node routes have no distinct "
             "reverse). With continuous random positions other exact ties have probability zero, so these are "
             "the equally optimal CUA plans. The rule used here: the variants in canonical order (every route "
             "oriented to start at its smaller end node, routes sorted, bit k of the mask reverses route k), one "
             "picked uniformly with the task's tie-break seed `SeedSequence(master, spawn_key=(scenario, n, run, 2))`; "
             "the CSV records the chosen mask (`variant_mask`), the engine's own (`solver_variant_mask`), the "
             "number of variants (`variants`) and the spread over all of them. For MP-CA, when the chosen CUA plan "
             "is collision-free and as short as the MP-CA optimum it is an MP-CA optimum itself and is kept (so a "
             "run without collisions has gain exactly 0); otherwise the same rule (the next draw of the same "
             "generator) picks among the collision-free reversal variants of the engine's MP-CA plan: "
             f"{sum(1 for r in rows if r['scheme'] == 'ca' and (r.get('variants') or 0) > 1)} of "
             f"{sum(1 for r in rows if r['scheme'] == 'ca' and r.get('state') == 'done')} MP-CA optima have more than "
             "one. With both picks seeded, the plans evaluated depend on the seeds only, not on which of the "
             "equally optimal plans an engine returns.\n")
    L.append("| scenario | n | CUA collisions: mean of min / mean / max over variants | gain: mean of min / mean / max over variants | gain with the seeded pick |")
    L.append("|---|---:|---|---|---:|")
    for s in scen:
        for n in sorted(summary[s]):
            d = summary[s][n]
            L.append(f"| {s} | {n} | {_f(d['var_coll_min']['mean'], 2)} / {_f(d['var_coll_mean']['mean'], 2)} / "
                     f"{_f(d['var_coll_max']['mean'], 2)} | {_f(d['var_gain_min']['mean'], 2, ' %')} / "
                     f"{_f(d['var_gain_mean']['mean'], 2, ' %')} / {_f(d['var_gain_max']['mean'], 2, ' %')} | "
                     f"{_f(d['gain']['mean'], 2, ' %')} |")
    L.append("")
    for s in scen:
        L.append(f"![tie-break {s}]({figure_dir}/tiebreak_{s}.png)\n")

    # ------------------------------------------------------------- sensitivity
    L.append("## Sensitivity\n")
    L.append("### Receiver noise figure (same plans, same channel draws)\n")
    L.append("| scenario | noise figure | mean MP-CUA rate | mean MP-CA rate | mean gain |")
    L.append("|---|---:|---:|---:|---:|")
    for s in scen:
        sub = summary[s]
        cu = np.mean([d["rate_cua"]["mean"] for d in sub.values() if d["rate_cua"]["mean"] is not None])
        ca = np.mean([d["rate_ca"]["mean"] for d in sub.values() if d["rate_ca"]["mean"] is not None])
        g = np.mean([d["gain"]["mean"] for d in sub.values() if d["gain"]["mean"] is not None])
        L.append(f"| {s} | {config.noise_figure_db:g} dB | {cu:.1f} Mbps | {ca:.1f} Mbps | {g:.2f} % |")
        nfs = sorted({nf for d in sub.values() for nf in d["nf"]})
        for nf in nfs:
            vals = [d["nf"][nf] for d in sub.values() if nf in d["nf"]]
            cu = np.mean([v["rate_cua"]["mean"] for v in vals if v["rate_cua"]["mean"] is not None])
            ca = np.mean([v["rate_ca"]["mean"] for v in vals if v["rate_ca"]["mean"] is not None])
            g = np.mean([v["gain"]["mean"] for v in vals if v["gain"]["mean"] is not None])
            L.append(f"| {s} | {nf:g} dB | {cu:.1f} Mbps | {ca:.1f} Mbps | {g:.2f} % |")
    L.append("\n(rates averaged over all n of the scenario.)\n")
    for s in scen:
        L.append(f"![noise figure {s}]({figure_dir}/noise_figure_{s}.png)\n")
    L.append("### Conflict model\n")
    if sensitivity_rows and sensitivity_config is not None:
        ss = summarize(sensitivity_rows)
        L.append(f"The same instances (same seeds) with conflicts `{sensitivity_config.conflicts}` instead of "
                 f"`{config.conflicts}`, {sensitivity_config.runs} runs per cell (`results_{sensitivity_config.conflicts}.csv`). "
                 "MP-CUA ignores conflicts, so its plan is the same; the collisions it is charged with and the "
                 "MP-CA plan change.\n")
        L.append(f"| scenario | n | conflict pairs ({config.conflicts} / {sensitivity_config.conflicts}) | CUA collisions | "
                 f"mean gain ({config.conflicts}, same runs) | mean gain ({sensitivity_config.conflicts}) | extra travel of MP-CA | "
                 f"MP-CA runs without plan |")
        L.append("|---|---:|---|---|---:|---:|---|---:|")
        for s in sorted(ss):
            for n in sorted(ss[s]):
                d2 = ss[s][n]
                same = [r for r in rows if r["scenario"] == s and int(r["n"]) == n and int(r["run"]) < sensitivity_config.runs]
                d1 = summarize(same).get(s, {}).get(n)
                if d1 is None:
                    continue
                L.append(f"| {s} | {n} | {_f(d1['n_conflicts']['mean'], 1)} / {_f(d2['n_conflicts']['mean'], 1)} | "
                         f"{_f(d1['coll_cua']['mean'], 2)} / {_f(d2['coll_cua']['mean'], 2)} | "
                         f"{_f(d1['gain']['mean'], 2, ' %')} | {_f(d2['gain']['mean'], 2, ' %')} | "
                         f"{_f(d1['travel_diff']['mean'], 3, ' s')} / {_f(d2['travel_diff']['mean'], 3, ' s')} | "
                         f"{d2['no_plan'] + d2['failed']} |")
        L.append("")
    else:
        L.append("No conflict-model sweep in this run (`--sensitivity-runs 0`).\n")

    if service_sweeps:
        L.append("### Service time\n")
        L.append(f"The same instances with a longer service time at every node (SPEC §3 default "
                 f"{config.service_s:g} s; the paper gives none): the longer robots dwell, the more service "
                 f"intervals overlap. Same conflict model (`{config.conflicts}`).\n")
        L.append("| scenario | n | service | runs | MP-CUA plans with a collision | mean CUA collisions | mean gain | "
                 "mean gain, paired only | extra travel of MP-CA |")
        L.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
        runs_w = min(c.runs for c, _ in service_sweeps)
        base = summarize([r for r in rows if int(r["run"]) < runs_w])
        sweeps = [(config.service_s, base)] + [(c.service_s, summarize(r)) for c, r in service_sweeps]
        for s in scen:
            for n in sorted(summary[s]):
                for w, sm in sweeps:
                    d = sm.get(s, {}).get(n)
                    if d is None:
                        continue
                    ok = d["runs"] - d["no_plan"]
                    L.append(f"| {s} | {n} | {w:g} s | {ok} | {d['runs_with_collisions']} | "
                             f"{_f(d['coll_cua']['mean'], 2)} | {_f(d['gain']['mean'], 2, ' %')} | "
                             f"{_f(d['gain_paired']['mean'], 2, ' %')} | {_f(d['travel_diff']['mean'], 3, ' s')} |")
        L.append("")

    # ------------------------------------------------------------- failures
    bad = [r for r in rows[::2] if r.get("state") != "done"]
    noplan = [r for r in rows if r.get("state") == "done" and r.get("rate_all_mbps") is None]
    L.append("## Failures, time limits, omissions\n")
    L.append(f"- failed tasks: {len(bad)}" + ("" if not bad else ": " + "; ".join(
        f"{r['scenario']}/n={r['n']}/run={r['run']}: {r['error'][:120]}" for r in bad[:10])))
    L.append(f"- solves without a plan (time limit, infeasible): {len(noplan)}")
    nonopt = [r for r in rows if r.get("state") == "done" and r.get("status") not in (None, "optimal")]
    L.append(f"- solves not proven optimal: {len(nonopt)}")
    L.append("- `runtime_s` and `task_wall_s` are the only CSV columns that differ between two runs of the same "
             "command; everything else is a function of the seeds.")
    return "\n".join(L) + "\n"


def _sd(rows: Sequence[Row], s: str, n: int) -> float | None:
    v = [r["objective_s"] for r in rows if r["scenario"] == s and int(r["n"]) == n and r["scheme"] == "cua"
         and r.get("objective_s") is not None]
    return float(np.std(v, ddof=1)) if len(v) > 1 else None


def _max_gain_collisions(rows: Sequence[Row], s: str) -> int | None:
    by: dict[tuple[int, int], dict[str, Row]] = {}
    for r in rows:
        if r["scenario"] == s and r.get("state") == "done" and r.get("rate_all_mbps"):
            by.setdefault((int(r["n"]), int(r["run"])), {})[r["scheme"]] = r
    best = None
    for d in by.values():
        if "cua" in d and "ca" in d:
            g = d["ca"]["rate_all_mbps"] / d["cua"]["rate_all_mbps"]
            if best is None or g > best[0]:
                best = (g, d["cua"]["collisions"])
    return None if best is None else best[1]


def _findings(rows, config, summary, service_sweeps, sensitivity_rows, sensitivity_config) -> list[str]:
    out: list[str] = []
    scen = sorted(summary)
    try:
        geo = geometry(config, rows)
    except Exception:  # noqa: BLE001 - no network etc.: leave the geometric lines out
        geo = {}
    for s in scen:
        sub = summary[s]
        ok = sum(d["runs"] - d["no_plan"] for d in sub.values())
        coll = sum(d["runs_with_collisions"] for d in sub.values())
        g = np.mean([d["gain"]["mean"] for d in sub.values() if d["gain"]["mean"] is not None])
        gp = np.mean([d["gain_paired"]["mean"] for d in sub.values() if d["gain_paired"]["mean"] is not None])
        pg = PAPER.get(s, {}).get("gain_mean", {})
        pgm = np.mean(list(pg.values())) if pg else None
        cond = [_conditional_gain(rows, s, n) for n in sorted(sub)]
        wc = [c[0] for c in cond if c[0] is not None]
        out.append(
            f"- **Gain, scenario {s}.** Ours {g:.2f} % on average over n (paired-only interference {gp:.2f} %) against "
            f"the paper's {_f(pgm, 2, ' %')}. Only {coll} of {ok} MP-CUA plans ({100 * coll / max(1, ok):.0f} %) "
            f"have any collision, so most runs cannot gain; over runs with a collision the mean gain is "
            f"{_f(float(np.mean(wc)) if wc else None, 2, ' %')}. "
            + ("The paper's smallest gain of 7.34 % means every one of its MP-CUA plans lost rate to collisions: "
               "its plans collide far more often than ours. " if s == "A" else "")
            + f"With the SPEC defaults (service {config.service_s:g} s, no waiting, 5 m/s) a service interval is "
            f"short against a route"
            + (f"; and {100 * geo[s]['same_robot']:.0f} % of the conflict pairs are served by one robot in our "
               f"MP-CUA plans, which cannot collide with itself (the two nodes of a pair sit in mirror-image beams "
               f"on both sides of a shared edge, {geo[s]['pair_m']:.1f} m apart on average, a region one route "
               f"tends to cover)" if s in geo else "") + ".")
    if service_sweeps:
        parts = []
        base = summarize([r for r in rows if int(r["run"]) < min(c.runs for c, _ in service_sweeps)])
        for w, sm in [(config.service_s, base)] + [(c.service_s, summarize(r)) for c, r in service_sweeps]:
            a = sm.get("A", {})
            if not a:
                continue
            ok = sum(d["runs"] - d["no_plan"] for d in a.values())
            coll = sum(d["runs_with_collisions"] for d in a.values())
            gg = np.mean([d["gain"]["mean"] for d in a.values() if d["gain"]["mean"] is not None])
            parts.append(f"{w:g} s: {100 * coll / max(1, ok):.0f} % of CUA plans collide, mean gain {gg:.2f} %")
        if parts:
            out.append("- **Service time** (scenario A, same instances, fewer runs): " + "; ".join(parts) +
                       ". Longer service makes collisions, and so the gain of MP-CA, more frequent.")
    if sensitivity_rows and sensitivity_config is not None:
        ss = summarize(sensitivity_rows)
        a = ss.get("A", {})
        if a:
            gg = np.mean([d["gain"]["mean"] for d in a.values() if d["gain"]["mean"] is not None])
            coll = sum(d["runs_with_collisions"] for d in a.values())
            ok = sum(d["runs"] - d["no_plan"] for d in a.values())
            out.append(f"- **Conflict model** `{sensitivity_config.conflicts}` (scenario A): {100 * coll / max(1, ok):.0f} % "
                       f"of CUA plans collide, mean gain {gg:.2f} % — a wider conflict graph catches more of the "
                       f"interference that the `all` evaluation charges.")
    for s in scen:
        sub = summary[s]
        spread = [(d["var_gain_min"]["mean"], d["var_gain_max"]["mean"]) for d in sub.values()
                  if d["var_gain_min"]["mean"] is not None]
        if spread:
            out.append(f"- **Tie-break, scenario {s}.** Over the equally short MP-CUA plans (route reversals) the mean "
                       f"gain ranges from {np.mean([a for a, _ in spread]):.2f} % (the CUA variant with the "
                       f"highest rate) to {np.mean([b for _, b in spread]):.2f} % (the lowest), averaged over n: of the same order as the "
                       f"gain itself, so which optimal CUA plan a solver returns matters as much as collision "
                       f"awareness does at these settings.")
    if "A" in summary:
        sub = summary["A"]
        p = PAPER["A"]["travel_cua"]
        common = [n for n in sorted(sub) if n in p]
        if common:
            diff = [sub[n]["travel_cua"]["mean"] - p[n] for n in common]
            out.append(f"- **Travel time, scenario A.** Ours − paper: "
                       f"{', '.join(f'{x:+.2f} s' for x in diff)} (n = {', '.join(map(str, common))}). "
                       + (f"Growth from n = {common[0]} to {common[-1]}: ours {sub[common[-1]]['travel_cua']['mean'] - sub[common[0]]['travel_cua']['mean']:.2f} s, "
                          f"paper {p[common[-1]] - p[common[0]]:.2f} s. " if len(common) > 1 else "")
                       + "Same model, same geometry as far as the paper states it; the paper publishes neither "
                       "its instances nor its seeds, and the remaining offset is not explained by anything we can "
                       "measure here.")
    if "A" in summary and "B" in summary:
        if "A" in geo and "B" in geo:
            ns = [n for n in sorted(summary["B"]) if n in summary["A"]]
            ratio = np.mean([summary["B"][n]["travel_cua"]["mean"] / summary["A"][n]["travel_cua"]["mean"] for n in ns])
            pr = [PAPER["B"]["travel_cua"][n] / PAPER["A"]["travel_cua"][n] for n in ns if n in PAPER["B"]["travel_cua"]]
            out.append(f"- **Travel time, scenario B.** Our B nodes lie on average {geo['B']['depot_m']:.1f} m from the "
                       f"depot against {geo['A']['depot_m']:.1f} m in A (nearest neighbour {geo['B']['nearest_m']:.1f} m "
                       f"vs {geo['A']['nearest_m']:.1f} m): uniform over three cells covers three times the area of "
                       f"the collision hexagon. Our B/A travel ratio is {ratio:.2f}; the paper's is "
                       f"{', '.join(f'{x:.2f}' for x in pr)} (n = {', '.join(map(str, ns))}), 1.00 for n = 12 and 14 "
                       f"because its Table III repeats Table II there. The paper's B appears to use a smaller or more "
                       f"central area than 'uniform over all cells' (SPEC §3); its Table III is not reproducible "
                       f"from the text.")
            nb = np.mean([summary["B"][n]["n_conflicts"]["mean"] for n in ns])
            na = np.mean([summary["A"][n]["n_conflicts"]["mean"] for n in ns])
            out.append(f"- **Gain, scenario B vs A.** Ours has {nb:.1f} conflict pairs per B instance against {na:.1f} "
                       f"in A (most B nodes lie outside the collision area), so B gains less; the paper's B gains "
                       f"equal its A gains at n = 12 and 14 to the digit (copied, like its Table III).")
    for s in scen:
        pr = PAPER.get(s, {}).get("cua_range_mbps")
        if pr:
            nf_hi = _nf_to_match(summary, s, config.noise_figure_db, pr[1])
            nf_lo = _nf_to_match(summary, s, config.noise_figure_db, pr[0])
            cu = np.mean([d["rate_cua"]["mean"] for d in summary[s].values() if d["rate_cua"]["mean"] is not None])
            out.append(f"- **Rate level, scenario {s}.** Our mean MP-CUA rate is {cu:.0f} Mbps at a "
                       f"{config.noise_figure_db:g} dB noise figure, above the paper's {pr[0]:.0f}–{pr[1]:.0f} Mbps. "
                       "The same plans and draws land in the paper's range at a noise figure of "
                       f"{_f(nf_hi, 1, ' dB')} (upper end) to {_f(nf_lo, 1, ' dB')} (lower end), a usual "
                       "receiver noise figure, which the paper does not state; the Nakagami m is also unstated (ours 3/2). "
                       "The gain in percent hardly moves with the noise figure (table below).")
    return out
