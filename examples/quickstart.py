"""beamroute quickstart: plan, compare, evaluate and draw one seeded instance.

Runs top to bottom in well under a minute:

    python examples/quickstart.py            # writes into ./quickstart_out/
    python examples/quickstart.py --out DIR

Steps: generate a scenario-A instance (16 nodes in the collision area, 3 robots, seed 7);
solve it collision-unaware (MP-CUA) and collision-aware (MP-CA) with the fastest exact engine
(CP-SAT when OR-Tools imports, else the paper's MILP on HiGHS);
evaluate both plans' rates on the same channel draw; save a network figure, the two route
maps, the two timelines and a side-by-side GIF.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; in a notebook leave the backend alone

import matplotlib.pyplot as plt  # noqa: E402

from beamroute import generate, solve  # noqa: E402
from beamroute.evaluate import evaluate  # noqa: E402
from beamroute.plotting import plot_network, plot_result, plot_timeline, save_animation, save_figure  # noqa: E402

NAMES = {"cua": "MP-CUA", "ca": "MP-CA"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("quickstart_out"), help="folder for the figures and GIF")
    parser.add_argument("--seed", type=int, default=7, help="instance seed (7: MP-CUA has a 4 s collision)")
    args = parser.parse_args()
    started = time.perf_counter()

    # data: a seeded instance of the paper's scenario A
    inst = generate("A", nodes=16, robots=3, seed=args.seed)
    print(inst.summary(), end="\n\n")

    # solve: both schemes, fastest exact engine ("milp" forces the paper's formulation)
    results = {scheme: solve(inst, scheme, "auto", seed=0) for scheme in ("cua", "ca")}
    for scheme, res in results.items():
        print(NAMES[scheme])
        print(res.summary(inst), end="\n\n")

    # evaluate: the same channel draw (seed) for both plans — common random numbers
    rates = {s: evaluate(inst, r.plan, seed=0).overall_mbps for s, r in results.items()}
    gain = 100.0 * (rates["ca"] / rates["cua"] - 1.0)
    extra = results["ca"].objective - results["cua"].objective
    print(
        f"overall rate: MP-CUA {rates['cua']:.1f} Mbps, MP-CA {rates['ca']:.1f} Mbps ({gain:+.2f} %); "
        f"MP-CA travels {extra:+.3f} s more"
    )

    # figures: the network, the two route maps side by side, the two timelines
    out = args.out
    save_figure(plot_network(inst.network).figure, out / "network.png")
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6), layout="constrained")
    for ax, (scheme, res) in zip(axes, results.items()):
        plot_result(inst, res, ax=ax, title=f"{NAMES[scheme]}: travel {res.objective:.3f} s")
    save_figure(fig, out / "routes.png")
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), layout="constrained", sharex=True)
    for ax, (scheme, res) in zip(axes, results.items()):
        plot_timeline(inst, res.plan, ax=ax, title=NAMES[scheme])
    save_figure(fig, out / "timeline.png")

    # animation: both plans on one clock; collisions flash red
    info = save_animation(
        out / "plans.gif",
        inst,
        results["cua"].plan,
        compare=results["ca"].plan,
        labels=[NAMES["cua"], NAMES["ca"]],
        fps=8,
        duration=8.0,
        dpi=64,
    )
    print(
        f"wrote {out}/network.png, routes.png, timeline.png and plans.gif ({info.frames} frames, "
        f"{info.path.stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - started:.1f} s"
    )


if __name__ == "__main__":
    main()
