"""Per-design cost of the arm sweep against joint-grid resolution n: table + log-log plot.

Reads the ``arm_sweep`` rows of an ``ojax bench`` JSON file (CPU run: n = 16, 32, 64) and
writes a log-log plot of ms/design against n^3 nodes, with the fitted power law.

    python experiments/plot_arm_sweep_scaling.py experiments/results/bench_cpu.json \\
        --out experiments/results/arm_sweep_scaling.png
"""

from __future__ import annotations

import argparse
import json
import re

import numpy as np

from ojax.viz.common import plt, save_figure


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("json")
    p.add_argument("--out", default="experiments/results/arm_sweep_scaling.png")
    a = p.parse_args(argv)
    rec = json.load(open(a.json))
    rows = [r for r in rec["rows"] if r["benchmark"] == "arm_sweep" and "grid" in r["case"]]
    n = np.array([int(re.search(r"grid (\d+)\^3", r["case"]).group(1)) for r in rows], float)
    ms = np.array([r["ojax"] for r in rows])
    loop = np.array([r["peer_value"] for r in rows])
    slope = np.polyfit(np.log(n**3), np.log(ms), 1)[0] if len(n) > 1 else float("nan")
    fig, ax = plt.subplots(figsize=(6, 4.5), layout="constrained")
    ax.loglog(n**3, ms, "o-", label=f"ojax sweep (slope {slope:.2f} in nodes)")
    ax.loglog(n**3, loop, "s--", label="one design at a time")
    for x, y, k in zip(n**3, ms, n, strict=True):
        ax.annotate(f"n={int(k)}", (x, y), textcoords="offset points", xytext=(5, -12))
    ax.set_xlabel("joint-grid nodes n$^3$")
    ax.set_ylabel("ms per design (workspace + A* gait)")
    ax.set_title(f"arm sweep cost, {rec['machine']['backend']} ({rec['machine']['device']})")
    ax.legend()
    save_figure(fig, a.out)
    print("   n   nodes   ms/design   one-at-a-time")
    for k, y, z in zip(n, ms, loop, strict=True):
        print(f"{int(k):4d} {int(k) ** 3:7d} {y:11.2f} {z:15.2f}")
    print(f"power-law slope in nodes: {slope:.2f}; wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
