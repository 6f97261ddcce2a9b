"""Tolerance analysis speed (`synth robust`), each part against a baseline in the same run.

1. Monte Carlo of forces and closing-ejection on a tendon finger (problems/fig5_tendon.toml with
   r1, r2, l1, l2 toleranced): all samples at once (Toleranced.evaluate) against a loop that builds
   each sample's Design and checks it with the analysis core (forces, ejection_report on 241 θ2).
2. μ* per sample: the batched circle quadrature against the grid method per design.
3. Worst case on the 4-parameter linkage (problems/robust_linkage.toml): corners and 512 samples, then IPOPT, against
   brute force over a 5^4 grid plus 10^5 random points of the box (vectorised), same extremes.
4. μ* of a four-bar's samples (problems/robust_linkage.toml, and the same file with wide bands, where samples close
   on part of the range or nowhere): from the parameter arrays (Toleranced.mu_star) against the per-sample path
   (a Design per sample, its curve tabulated on its own: mu_star_circles), interleaved, best of 3; the largest
   |difference|.

    python benchmarks/robust.py [--samples N]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from synth.analysis.ejection import ejection_report
from synth.analysis.stability import mu_star, mu_star_circles
from synth.files.finger_file import Tolerance, load_analysis
from synth.model.errors import SynthError
from synth.synthesis.tolerance import Toleranced, worst_of

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--loop", type=int, default=2000, help="samples of the per-design loop (run in full)")
    args = ap.parse_args()

    inp = load_analysis(ROOT / "problems/fig5_tendon.toml")
    inp = type(inp)(**{**inp.__dict__, "tolerances": [Tolerance(n, b) for n, b in (
        ("proximal_length", 1e-4), ("distal_length", 1e-4), ("proximal_pulley_radius", 5e-5),
        ("distal_pulley_radius", 5e-5))]})
    tol = Toleranced.of_file(inp)
    P = tol.samples(args.samples)
    t = time.perf_counter()
    vals = tol.evaluate(P)
    fast = time.perf_counter() - t
    Q = P[: args.loop]
    t = time.perf_counter()
    loop = []
    for x in Q:
        d = tol.req.design(x)
        f = [d.forces(c.k1, c.k2, c.theta2) for c in inp.contacts]
        loop.append((f, ejection_report(d, 241).closing_ejection_free))
    slow = time.perf_counter() - t
    agree = np.mean([ok == (m >= 0) for (_, ok), m in zip(loop, vals["closing_ejection_margin"][: args.loop])])
    f_err = max(abs(float(f[0][0]) - vals["f1[0]"][i]) for i, (f, _) in enumerate(loop))
    print(f"1. Monte Carlo, tendon, 4 toleranced parameters, {len(inp.contacts)} contacts, forces + closing-ejection:")
    print(f"   vectorised: {args.samples} samples in {fast:.3f} s = {args.samples / fast:,.0f} samples/s (aim >= 10^4)")
    print(f"   per-design loop with the analysis core: {args.loop} samples in {slow:.2f} s = "
          f"{args.loop / slow:,.0f} samples/s; ratio {args.loop / slow and (args.samples / fast) / (args.loop / slow):.0f}x; "
          f"closing-ejection verdicts agree on {100 * agree:.1f} %, max |f1 difference| {f_err:.1e} N")

    n_mu, n_grid = min(len(P), 5000), 200
    tol.mu_star(P[:250])  # warm-up: scipy.special's import
    t = time.perf_counter()
    tol.mu_star(P[:n_mu])
    fast_mu = time.perf_counter() - t
    t = time.perf_counter()
    for x in P[:n_grid]:
        mu_star(tol.req.design(x))
    slow_mu = time.perf_counter() - t
    print(f"2. mu*: batched circles (closed-form curve, batches of 250), {n_mu} samples: {n_mu / fast_mu:,.0f} samples/s "
          f"(aim >= 10^4); the grid per design, {n_grid} samples: {n_grid / slow_mu:,.0f} samples/s "
          f"({(n_mu / fast_mu) / (n_grid / slow_mu):.0f}x)")

    lk = Toleranced.of_file(load_analysis(ROOT / "problems/robust_linkage.toml"))
    names = lk.names_q()
    t = time.perf_counter()
    C = lk.corners()
    Cv = lk.evaluate(C)
    S = lk.samples(512)
    ours = {q: worst_of(lk, q, S, C, Cv) for q in names}
    t_ours = time.perf_counter() - t
    t = time.perf_counter()
    axes = [np.linspace(a, b, 5) for a, b in zip(lk.lo, lk.hi)]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T
    rand = lk.lo + np.random.default_rng(0).random((100_000, len(axes))) * (lk.hi - lk.lo)
    brute = lk.evaluate(np.vstack([grid, rand]))
    t_brute = time.perf_counter() - t
    print(f"3. worst case, 4-parameter linkage, {len(names)} quantities: ours (corners, 512 samples + IPOPT) {t_ours:.2f} s, brute "
          f"force (5^4 grid + 10^5 random, vectorised) {t_brute:.2f} s: ours/brute = 1/{t_brute / t_ours:.1f} (aim 1/20)")
    for q in names:
        w = ours[q]
        span = abs(w.hi - w.lo) + 1e-300
        print(f"   {q:24s} ours [{w.lo:.9g}, {w.hi:.9g}] ({w.lo_method}/{w.hi_method}); brute [{np.nanmin(brute[q]):.9g}, "
              f"{np.nanmax(brute[q]):.9g}]; same within {max(abs(w.lo - np.nanmin(brute[q])), abs(w.hi - np.nanmax(brute[q]))) / span:.1e} of the span")

    print("4. mu* of four-bar samples: arrays against a Design per sample (best of 3, interleaved):")
    wide = load_analysis(ROOT / "problems/robust_linkage.toml")
    wide = type(wide)(**{**wide.__dict__, "tolerances": [Tolerance("coupler_length", 0.04),
                                                         Tolerance("output_angle", 1.0)]})
    for name, inp in (("robust_linkage.toml", load_analysis(ROOT / "problems/robust_linkage.toml")),
                      ("wide bands (coupler +-40 mm, psi +-1 rad)", wide)):
        fb = Toleranced.of_file(inp)
        S = fb.samples(2000)
        fb.mu_star(S[:50])
        n_slow = 500
        best_fast = best_slow = np.inf
        for _ in range(3):
            t = time.perf_counter()
            new = fb.mu_star(S)
            best_fast = min(best_fast, time.perf_counter() - t)
            t = time.perf_counter()
            old = per_design_mu_star(fb, S[:n_slow])
            best_slow = min(best_slow, time.perf_counter() - t)
        diff = np.nanmax(np.abs(new[:n_slow] - old))
        same_nan = np.array_equal(np.isnan(new[:n_slow]), np.isnan(old))
        print(f"   {name}: arrays {len(S)} samples {len(S) / best_fast:,.0f} samples/s (aim >= 10^4); a Design per "
              f"sample {n_slow / best_slow:,.0f} samples/s; ratio {(len(S) / best_fast) / (n_slow / best_slow):.1f}x; "
              f"max |mu* difference| {diff:.1e}, unbuildable alike: {same_nan} ({int(np.isnan(old).sum())} of {n_slow})")


def per_design_mu_star(tol, P):
    """μ* of the points P a Design at a time, as before the array path: each sample's Design (NaN where it cannot be
    built), its curve tabulated on its own (`mu_star_circles`, the one-design path)."""
    out = np.full(len(P), np.nan)
    for j, x in enumerate(P):
        try:
            out[j] = mu_star_circles(tol.req.design(x))
        except SynthError:
            pass
    return out


if __name__ == "__main__":
    main()
