"""Peak memory and time of each reader per byte of its file: the numbers behind
``beamroute.formats.inputs.PARSE_COST`` (``docs/formats.md``, "Reading").

Each case writes a large file of one format, reads it in a fresh process and reports the peak
RSS above the process's baseline (imports done; Linux: ``VmHWM`` reset through
``/proc/self/clear_refs``) divided by the file size, and the seconds.
``python benchmarks/reader_memory.py [scale]`` (scale 1: files of 5–60 MB, a few minutes).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

READ = """
import sys, time, warnings
from beamroute.formats.floors import read_floor
from beamroute.formats import read_instance, read_solution
import yaml
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
with open("/proc/self/clear_refs", "w") as fh:  # resets the peak (VmHWM) to the current RSS
    fh.write("5")
base = status("VmRSS:")
t = time.perf_counter()
kind, path = sys.argv[1], sys.argv[2]
warnings.simplefilter("ignore")
try:
    {"floor": read_floor, "instance": read_instance, "solution": read_solution}[kind](path)
    ok = "read"
except ValueError as exc:
    ok = "refused: " + str(exc)[:200]
print(time.perf_counter() - t, status("VmHWM:") - base, ok)
"""


def rmf(path: Path, n: int) -> None:
    lines = ["levels:", "  L1:", "    vertices:"]
    lines += [
        f"    - [{i % 1000 * 1.5:.3f}, {i // 1000 * 1.5:.3f}, {{name: v{i}, is_charger: false}}]" for i in range(n)
    ]
    lines.append("    lanes:")
    for i in range(n - 1):
        lines += [f"    - [{i}, {i + 1}, {{speed_limit: 1.0}}]", f"    - [{i + 1}, {i}, {{}}]"]
    path.write_text("\n".join(lines) + "\n")


def nav2(path: Path, n: int) -> None:
    feats = [
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [i % 1000 * 1.5, i // 1000 * 1.5]},
            "properties": {"id": i, "frame": "map"},
        }
        for i in range(n)
    ]
    feats += [
        {
            "type": "Feature",
            "geometry": {"type": "MultiLineString", "coordinates": []},
            "properties": {"id": n + i, "startid": i, "endid": i + 1, "cost": 1.0},
        }
        for i in range(n - 1)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}, indent=1))


def csv(path: Path, m: int) -> None:
    rng = np.random.default_rng(0)
    a = np.round(rng.uniform(1, 999, (m, m)), 1)
    np.fill_diagonal(a, 0)
    np.savetxt(path, a, fmt="%.1f", delimiter=",")


def instance(path: Path, n: int) -> None:
    from beamroute import generate
    from beamroute.formats import write_instance

    write_instance(path, generate("B", n, 10, seed=0))


def main(scale: float = 1.0) -> None:
    cases = [
        ("floor", "rmf.yaml", rmf, int(150_000 * scale)),
        ("floor", "nav2.geojson", nav2, int(100_000 * scale)),
        ("floor", "matrix.csv", csv, int(2000 * scale**0.5)),
        ("instance", "inst.json", instance, int(3000 * scale**0.5)),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for kind, name, make, size in cases:
            path = Path(tmp) / name
            make(path, size)
            mb = path.stat().st_size
            out = subprocess.run(
                [sys.executable, "-c", READ, kind, str(path)], capture_output=True, text=True, check=False
            ).stdout.split(maxsplit=2)
            seconds, peak, verdict = float(out[0]), int(out[1]), out[2].strip()
            print(
                f"{name:14s} {mb / 2**20:7.1f} MiB  {seconds:6.1f} s  peak {peak / 2**20:7.0f} MiB  "
                f"{peak / mb:5.1f} B/B  {verdict}"
            )


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 1.0)
