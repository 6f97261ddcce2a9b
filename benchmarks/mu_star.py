"""μ* speed: the event method of synth.criteria.stability against step-by-step integration.

The baseline classifies the same grid of starts by RK4 integration of each start's contact
trajectory (`integrate_fate`, step 0.002·l1). It is timed on a random subsample of the grid and
extrapolated to the whole grid; the fates of the subsample are compared for agreement.

    python benchmarks/mu_star.py [--sample N] [--repeat N]
"""
from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.criteria.stability import DEFAULT_RESOLUTION, OUTSIDE, integrate_fate, mu_star

DESIGNS = {
    "tendon, full range (Fig. 6)": Design(Finger(0.06, 0.04), Tendon(0.009, 0.003)),
    "tendon + spring, limits": Design(Finger(0.05, 0.035, math.radians(-20), math.radians(110)),
                                      Tendon(0.01, 0.004), Spring(0.02, 0.2), 0.1),
    "linkage, full range": Design(Finger(0.05, 0.035), Linkage(0.03, 0.05, 0.01, math.radians(120), "right")),
    "linkage + spring, limits": Design(Finger(0.05, 0.035, 0.0, math.radians(100)),
                                       Linkage(0.03, 0.05, 0.01, math.radians(120), "right"),
                                       Spring(0.02, math.radians(-5)), 0.2),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", type=int, default=300, help="baseline starts per design")
    ap.add_argument("--repeat", type=int, default=30, help="timed runs of the event method")
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    print(f"resolution {DEFAULT_RESOLUTION} k2 cells; baseline timed on {args.sample} starts and extrapolated\n")
    print(f"{'design':30s} {'starts':>7s} {'mu*':>7s} {'ms/design':>10s} {'baseline s':>11s} {'ratio':>8s} {'agree':>7s}")
    worst = 0.0
    for name, d in DESIGNS.items():
        mu_star(d)  # warm-up
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            m = mu_star(d)
            times.append(time.perf_counter() - t)
        fast = statistics.median(times)
        worst = max(worst, fast)
        p = m.plane
        starts = np.argwhere(p.fate != OUTSIDE)
        pick = starts[rng.choice(len(starts), size=min(args.sample, len(starts)), replace=False)]
        t = time.perf_counter()
        fates = [integrate_fate(d, p.k2[j], p.theta2[i]) for i, j in pick]
        per_start = (time.perf_counter() - t) / len(pick)
        base = per_start * len(starts)
        agree = np.mean([f == p.fate[i, j] for f, (i, j) in zip(fates, pick)])
        print(f"{name:30s} {len(starts):7d} {m.mu_star:7.4f} {fast * 1e3:10.2f} {base:11.1f} {base / fast:8.0f} "
              f"{100 * agree:6.1f}%")
    print(f"\nslowest design: {worst * 1e3:.2f} ms (target <= 20 ms)")


if __name__ == "__main__":
    main()
