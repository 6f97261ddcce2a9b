"""Atlas speed: the paper's Fig. 7 grid (91 × 86 = 7826 tendon designs, full θ2 range).

1. Our atlas (`synth.synthesis.atlas.sweep`, μ* by the circle quadrature, batched) on the whole grid, on a
   local process pool, and the same grid on a local dask cluster: identical results required.
2. The baseline a competent engineer would write instead, run in full, not extrapolated: for every
   design, every start of a 20-cell grid of W integrated together by numpy RK4 (`integrate_fates`),
   on a coarser atlas of the same axes (10 × 10 designs) that it finishes in about a minute, and
   ours on the same designs. Both on the same pool, so the wall-time ratio is the per-core ratio.
3. scipy's solve_ivp with events (benchmarks/mu_star.py) on a sample of starts, per start.

    python benchmarks/atlas.py [--workers N] [--coarse N] [--no-dask]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from synth import Design, Finger, Tendon
from synth.analysis.isotropy import Box
from synth.analysis.stability import OUTSIDE, STABLE, grasp_state_plane, integrate_fates
from synth.files.finger_file import FingerFile
from synth.synthesis.atlas import Axis, apply, sweep, worker_init

sys.path.insert(0, str(Path(__file__).parent))
from mu_star import ivp_fate  # noqa: E402

BASE_CELLS = 20  # k2 cells of the baseline's grid of starts (1600 starts on the full range)


def rk4_mu_star(d: Design) -> float:
    p = grasp_state_plane(d, BASE_CELLS)  # only the grid of starts; their fates come from RK4
    cells = np.argwhere(p.fate != OUTSIDE)
    return float(np.mean(integrate_fates(d, p.k2[cells[:, 1]], p.theta2[cells[:, 0]]) == STABLE))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--coarse", type=int, default=10, help="designs per axis of the baseline's atlas")
    ap.add_argument("--ivp", type=int, default=200, help="starts solved by solve_ivp")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    inp = FingerFile(Design(Finger(1.0, 1.0), Tendon(1.0, 1 / 3)), [], Box.paper(1.0, 1.0))
    axes = [Axis("r2/r1", np.linspace(0.05, 0.95, 91)), Axis("l2/l1", np.linspace(0.3, 2.0, 86))]
    t = time.perf_counter()
    Z = sweep(inp, axes, "mu_star")
    fast = time.perf_counter() - t
    n = Z.size
    print(f"Fig. 7 grid: {n} designs, mu* by circle quadrature, {os.cpu_count()} worker processes: {fast:.2f} s "
          f"(aim <= 5 s); {1e3 * fast * os.cpu_count() / n:.2f} ms of one core per design")
    if not args.no_dask:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            t = time.perf_counter()
            Zd = sweep(inp, axes, "mu_star", executor=client.get_executor())
            wd = time.perf_counter() - t
        print(f"same grid on a local dask cluster ({args.workers} workers): {wd:.2f} s, identical: "
              f"{np.array_equal(Z, Zd, equal_nan=True)}")

    coarse = [Axis(a.name, np.linspace(a.values[0], a.values[-1], args.coarse)) for a in axes]
    designs = [apply(apply(inp.design, "r2/r1", x), "l2/l1", y) for y in coarse[1].values for x in coarse[0].values]
    t = time.perf_counter()
    ours = sweep(inp, coarse, "mu_star").ravel()
    t_ours = time.perf_counter() - t
    t = time.perf_counter()
    with ProcessPoolExecutor(args.workers, initializer=worker_init) as ex:
        base = np.array(list(ex.map(rk4_mu_star, designs)))
    t_base = time.perf_counter() - t
    print(f"\ncoarse atlas, {len(designs)} designs, {args.workers} processes each:")
    print(f"  ours (circles):                       {t_ours:8.2f} s")
    print(f"  vectorised RK4, {BASE_CELLS}-cell grid of starts:  {t_base:8.2f} s   ratio {t_base / t_ours:.0f}x "
          f"(same pool)")
    per_base = 1e3 * t_base * args.workers / len(designs)
    print(f"  per design, one core: RK4 {per_base:.0f} ms, ours on the full grid {1e3 * fast * os.cpu_count() / n:.2f} ms: "
          f"{per_base / (1e3 * fast * os.cpu_count() / n):.0f}x")
    print(f"  |mu* ours - RK4|: max {np.abs(ours - base).max():.4f}, median {np.median(np.abs(ours - base)):.4f} "
          f"(the RK4 grid of {BASE_CELLS} cells carries ~1/{BASE_CELLS} resolution error)")

    rng = np.random.default_rng(0)
    picks = [designs[i] for i in rng.choice(len(designs), 10, replace=False)]
    per = []
    for d in picks:
        p = grasp_state_plane(d, BASE_CELLS)
        cells = np.argwhere(p.fate != OUTSIDE)
        sel = cells[rng.choice(len(cells), args.ivp // len(picks), replace=False)]
        t = time.perf_counter()
        for i, j in sel:
            ivp_fate(d, float(p.k2[j]), float(p.theta2[i]))
        per.append((time.perf_counter() - t) / len(sel))
    ms = 1e3 * float(np.mean(per))
    print(f"  solve_ivp with events, {args.ivp} starts of 10 designs: {ms:.2f} ms per start, so "
          f"{ms * 1600 / 1e3:.1f} s per design at {BASE_CELLS} cells (sample, one core)")


if __name__ == "__main__":
    main()
