"""``results.csv`` of a sweep: task records → rows (two per task, one per scheme), written
atomically, read back with types.

The rows come in the order of the records given (:func:`~beamroute.experiments.runner.run_sweep`
passes them in the sweep's fixed task order); the columns are :data:`CSV_COLUMNS`, then the
rates at the extra noise figures. :data:`TIMING_COLUMNS` are the only ones that differ between
two runs of the same sweep.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..formats.atomic import atomic_write_text
from .config import NETWORK_DEFAULTS

__all__ = ["records_to_rows", "write_csv", "read_csv", "CSV_COLUMNS", "TIMING_COLUMNS", "SETTING_COLUMNS"]

Record = dict[str, Any]


# ------------------------------------------------------------------ the table
TIMING_COLUMNS = ("runtime_s", "task_wall_s")
#: the settings recorded on every row: a task input, or its default when the key left it out
SETTING_COLUMNS = (
    "service_s",
    "robots",
    "beams",
    "cell_side_m",
    "layout",
    "rings",
    "channel",
    "noise_figure_db",
    "draws",
    "realisations",
)
_SETTING_DEFAULTS: dict[str, Any] = {**NETWORK_DEFAULTS, "channel": "paper", "realisations": 0}


def _settings(inp: dict[str, Any]) -> dict[str, Any]:
    return {k: inp.get(k, _SETTING_DEFAULTS.get(k)) for k in SETTING_COLUMNS}


def _expected_columns(rec: Record, scheme: str, nf_cols: list[str]) -> dict[str, Any]:
    """The expected-rate columns of one scheme's row (empty without realisations)."""
    exp = rec.get("expected")
    if not exp:
        return {}
    head = exp.get(f"{rec['inputs'].get('noise_figure_db', 0.0):g}", {})
    mine = head.get(scheme, {})
    out: dict[str, Any] = {
        "expected_mbps": mine.get("mbps"),
        "ci95_low_mbps": (mine.get("ci95") or [None, None])[0],
        "ci95_high_mbps": (mine.get("ci95") or [None, None])[1],
        "expected_coord_mbps": head.get("cua_coord", {}).get("mbps") if scheme == "cua" else None,
        "expected_ceiling_mbps": head.get("ceiling", {}).get("mbps"),
    }
    for col in nf_cols:
        key = col[len("rate_nf") : -len("db_all_mbps")]
        out[f"expected_nf{key}db_mbps"] = exp.get(key, {}).get(scheme, {}).get("mbps")
    return out


def _nf_columns(records: Iterable[Record]) -> list[str]:
    nfs: list[str] = []
    for rec in records:
        for s in rec.get("schemes", {}).values():
            for k in s.get("rate_nf_all_mbps", {}):
                if k not in nfs:
                    nfs.append(k)
    return [f"rate_nf{k}db_all_mbps" for k in sorted(nfs, key=float)]


CSV_COLUMNS = [
    "scenario",
    "n",
    "run",
    "scheme",
    "state",
    "status",
    "solver",
    "objective_s",
    "bound_s",
    "gap",
    "runtime_s",
    "travel_s",
    "collisions",
    "rate_all_mbps",
    "rate_paired_mbps",
    "valid",
    "n_conflicts",
    "conflicts",
    "master_seed",
    "instance_spawn_key",
    "channel_spawn_key",
    "tie_break",
    "variant_mask",
    "solver_variant_mask",
    "variants",
    "same_as_cua",
    "var_collisions_min",
    "var_collisions_mean",
    "var_collisions_max",
    "var_gain_all_min",
    "var_gain_all_mean",
    "var_gain_all_max",
    "var_gain_paired_min",
    "var_gain_paired_mean",
    "var_gain_paired_max",
    "routes",
    "collision_pairs",
    "task_wall_s",
    "error",
    "task_key",
    "rate_coord_mbps",
    # the study's settings (every row names the network, channel and service it was run with)
    *SETTING_COLUMNS,
    # expected rates over independent realisations (``realisations`` > 0), at the headline noise figure
    "expected_mbps",
    "ci95_low_mbps",
    "ci95_high_mbps",
    "expected_coord_mbps",
    "expected_ceiling_mbps",
]


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    return str(v)


def _routes_text(routes) -> str:
    return "" if not routes else "|".join("-".join(str(v) for v in r) for r in routes)


def _stats(values: list[float]) -> tuple[Any, Any, Any]:
    vals = [v for v in values if v is not None]
    if not vals:
        return None, None, None
    return float(min(vals)), float(sum(vals) / len(vals)), float(max(vals))


def records_to_rows(records: list[Record]) -> list[dict[str, str]]:
    """Task records → CSV rows (two per task: MP-CUA then MP-CA; one ``failed`` row per scheme)."""
    nf_cols = _nf_columns(records)
    exp_cols = [f"expected_nf{c[len('rate_nf') : -len('db_all_mbps')]}db_mbps" for c in nf_cols]
    rows = []
    for rec in records:
        inp = rec["inputs"]
        seeds = rec.get("seeds", {})
        tb = rec.get("tie_break", {})
        var = rec.get("variants", [])
        vc = _stats([float(v["collisions"]) for v in var])
        vga = _stats([v["gain_all"] for v in var])
        vgp = _stats([v["gain_paired"] for v in var])
        for scheme in ("cua", "ca"):
            s = rec.get("schemes", {}).get(scheme, {})
            row = {
                "scenario": inp["scenario"],
                "n": inp["n"],
                "run": inp["run"],
                "scheme": scheme,
                "state": rec.get("state"),
                "status": s.get("status"),
                "solver": s.get("solver", inp.get("solver")),
                "objective_s": s.get("objective_s"),
                "bound_s": s.get("bound_s"),
                "gap": s.get("gap"),
                "runtime_s": s.get("runtime_s"),
                "travel_s": s.get("travel_s"),
                "collisions": s.get("collisions"),
                "rate_all_mbps": s.get("rate_all_mbps"),
                "rate_paired_mbps": s.get("rate_paired_mbps"),
                "valid": s.get("valid") if s else None,
                "n_conflicts": rec.get("n_conflicts"),
                "conflicts": inp.get("conflicts"),
                "master_seed": inp.get("master_seed"),
                "instance_spawn_key": "/".join(map(str, seeds.get("instance_spawn_key", []))),
                "channel_spawn_key": "/".join(map(str, seeds.get("channel_spawn_key", []))),
                "tie_break": tb.get("rule"),
                "variant_mask": tb.get(scheme, {}).get("chosen_mask"),
                "solver_variant_mask": tb.get(scheme, {}).get("solver_mask"),
                "variants": tb.get(scheme, {}).get("variants"),
                "same_as_cua": tb.get(scheme, {}).get("same_as_cua") if scheme == "ca" else None,
                "routes": _routes_text(s.get("routes")),
                "collision_pairs": " ".join(f"{a}-{b}" for a, b in s.get("collision_pairs", [])),
                "task_wall_s": rec.get("task_wall_s"),
                "error": (rec.get("error") or s.get("message") or "").replace("\n", " ")[:300],
                "task_key": rec.get("key"),
                "rate_coord_mbps": s.get("rate_coord_mbps"),
            }
            if scheme == "cua":
                row.update(zip(("var_collisions_min", "var_collisions_mean", "var_collisions_max"), vc))
                row.update(zip(("var_gain_all_min", "var_gain_all_mean", "var_gain_all_max"), vga))
                row.update(zip(("var_gain_paired_min", "var_gain_paired_mean", "var_gain_paired_max"), vgp))
            nf = s.get("rate_nf_all_mbps", {})
            for col in nf_cols:
                key = col[len("rate_nf") : -len("db_all_mbps")]
                row[col] = nf.get(key)
            row.update(_settings(inp))
            row.update(_expected_columns(rec, scheme, nf_cols))
            rows.append({k: _fmt(row.get(k)) for k in CSV_COLUMNS + nf_cols + exp_cols})
    return rows


def write_csv(path: str | Path, rows: list[dict[str, str]]) -> None:
    """Write rows atomically (header from the first row, or the fixed columns when empty)."""
    cols = list(rows[0]) if rows else CSV_COLUMNS
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


_INT = {
    "n",
    "run",
    "collisions",
    "n_conflicts",
    "master_seed",
    "variant_mask",
    "solver_variant_mask",
    "variants",
    "robots",
    "beams",
    "rings",
    "draws",
    "realisations",
}
_STR = {
    "scenario",
    "scheme",
    "state",
    "status",
    "solver",
    "conflicts",
    "instance_spawn_key",
    "channel_spawn_key",
    "tie_break",
    "routes",
    "collision_pairs",
    "error",
    "task_key",
    "layout",
    "channel",
}


def read_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read ``results.csv`` back with types: ints, floats (``None`` where empty), bools, strings."""
    out = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            typed: dict[str, Any] = {}
            for k, v in row.items():
                if k in _STR:
                    typed[k] = v
                elif k in ("valid", "same_as_cua"):
                    typed[k] = v == "true" if v else None
                elif v == "":
                    typed[k] = None
                elif k in _INT:
                    typed[k] = int(v)
                else:
                    typed[k] = float(v)
            out.append(typed)
    return out
