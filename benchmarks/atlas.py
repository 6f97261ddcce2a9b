"""Atlas speed: the paper's Fig. 7 grid (91 × 86 tendon designs, full θ2 range) against the naive
per-point baseline of benchmarks/mu_star.py (RK4 integration of every start), measured on a
subsample of designs and starts and extrapolated to the whole grid.

    python benchmarks/atlas.py [--workers N]
"""
from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from synth import Design, Finger, Tendon
from synth.atlas import Axis, apply, sweep
from synth.criteria.isotropy import Box
from synth.criteria.stability import OUTSIDE, grasp_state_plane, integrate_fate
from synth.files.finger_file import AnalysisInput


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--designs", type=int, default=4, help="designs in the baseline subsample")
    ap.add_argument("--starts", type=int, default=40, help="starts per design in the baseline subsample")
    args = ap.parse_args()
    inp = AnalysisInput(Design(Finger(1.0, 1.0), Tendon(1.0, 1 / 3)), [], Box.paper(1.0, 1.0))
    axes = [Axis("r2/r1", np.linspace(0.05, 0.95, 91)), Axis("l2/l1", np.linspace(0.3, 2.0, 86))]
    t = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        Z = sweep(inp, axes, "mu_star", executor=ex)
    fast = time.perf_counter() - t
    n = Z.size
    rng = np.random.default_rng(0)
    per_design = []
    for _ in range(args.designs):
        d = apply(apply(inp.design, "r2/r1", rng.choice(axes[0].values)), "l2/l1", rng.choice(axes[1].values))
        p = grasp_state_plane(d)
        starts = np.argwhere(p.fate != OUTSIDE)
        pick = starts[rng.choice(len(starts), args.starts, replace=False)]
        t = time.perf_counter()
        for i, j in pick:
            integrate_fate(d, p.k2[j], p.theta2[i])
        per_design.append((time.perf_counter() - t) / args.starts * len(starts))
    base = float(np.mean(per_design)) * n
    print(f"Fig. 7 grid: {axes[0].values.size} x {axes[1].values.size} = {n} designs, mu* at the default resolution")
    print(f"atlas ({args.workers} worker processes): {fast:.1f} s  (target < 60 s)")
    print(f"naive baseline, extrapolated from {args.designs} designs x {args.starts} starts: {base:.3g} s "
          f"({base / 3600:.1f} h, one process)")
    print(f"ratio baseline/atlas: {base / fast:.0f}x  (target >= 100x); per design {1e3 * fast / n * args.workers:.1f} "
          f"ms of one core vs {np.mean(per_design):.1f} s")


if __name__ == "__main__":
    main()
