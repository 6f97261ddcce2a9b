"""MuJoCo against the analysis: 20 contact situations and 200 fate starts on each of four fingers.

The fingers are problems/ examples and designs that `synth design` returns, one of each kind:
tendon, tendon + spring, linkage, linkage + spring. The reference is the analysis core in the same
run (eq. (2) for the forces, the fate map for the fates), timed beside the simulation.

    python benchmarks/simulation.py [--fates N] [--seed S]     (pip install -e '.[sim]')
"""
from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np

from synth.criteria.stability import classify
from synth.files.finger_file import Contact, load_analysis
from synth.files.requirements_file import load_requirements
from synth.sim import mujoco as sm
from synth.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]


def designed(name: str):
    req = load_requirements(ROOT / "problems" / name)
    out = synthesize(req)
    assert out.success, out.message
    return (out.req or req).design(out.result.x)


def fingers():
    return {
        "tendon (fig5_tendon.toml, full range)": load_analysis(ROOT / "problems/fig5_tendon.toml").design,
        "tendon + spring (synth design design_catalogue_tendon.toml)": designed("design_catalogue_tendon.toml"),
        "linkage (synth design design_linkage_iop.toml)": designed("design_linkage_iop.toml"),
        "linkage + spring (linkage_spring.toml)": load_analysis(ROOT / "problems/linkage_spring.toml").design,
    }


def situations(design, n: int, rng) -> list[Contact]:
    """n seeded contact situations on the phalanges where eq. (2) gives f1, f2 > 0."""
    lo, hi = design.finger.span()
    out = []
    while len(out) < n:
        k1, k2 = rng.uniform(0.15, 0.9) * design.l1, rng.uniform(0.15, 0.9) * design.l2
        th = rng.uniform(max(lo, 0.0), min(hi, math.radians(100)))
        if not design.allowed(th):
            continue
        f1, f2 = design.forces(k1, k2, th)
        if f1 > 0.05 * design.torque / design.l1 and f2 > 0:
            out.append(Contact(k1, k2, th))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fates", type=int, default=200, help="fate starts per finger")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    diffs, compared, agreeing, explained, t_sim, t_ana = [], 0, 0, 0, 0.0, 0.0
    print(f"{'finger':62s} {'worst rel.':>10s} {'fates':>14s} {'sim s':>7s} {'analysis s':>10s}")
    for name, d in fingers().items():
        cs = situations(d, 5, rng)
        t0 = time.perf_counter()
        sim = sm.build(d, cs)
        rows = [sm.contact_check(sim, c) for c in cs]
        f = sm.fates_check(d, args.fates, args.seed)
        t_sim += (ts := time.perf_counter() - t0)
        t0 = time.perf_counter()
        for c in cs:
            d.forces(c.k1, c.k2, c.theta2)
        classify(d, *sm.fate_starts(d, args.fates, args.seed))
        t_ana += (ta := time.perf_counter() - t0)
        worst = max(max(r["rel_diff_f1"], r["rel_diff_f2"]) for r in rows)
        diffs += [max(r["rel_diff_f1"], r["rel_diff_f2"]) for r in rows]
        compared, agreeing, explained = (compared + f["compared"], agreeing + f["agreeing"],
                                         explained + f["rigid_at_limit_leaves"])
        print(f"{name:62s} {worst:10.2g} {f['agreeing']:5d}/{f['compared']:<3d} "
              f"({f['boundary_starts']} edge) {ts:7.1f} {ta:10.3f}")
        for x in f["disagreements"]:
            print(f"    differs: k2 = {1e3 * x['k2']:.3g} mm, theta2 = {math.degrees(x['theta2']):.4g} deg: "
                  f"analysis {x['analysis']}, simulation {x['simulation']}")
    print(f"\n{len(diffs)} contact situations: worst relative force difference {max(diffs):.2g}, "
          f"median {statistics.median(diffs):.2g} (aim 1e-4)")
    print(f"fates: {agreeing}/{compared} = {100 * agreeing / compared:.2f} % agree away from fate boundaries "
          f"(aim 98 %); {explained} more leave a rigid finger at a joint limit where k2 + l1 cos theta2 <= 0 "
          f"(with them {100 * (agreeing + explained) / compared:.2f} %)")
    print(f"wall time: simulation {t_sim:.1f} s, analysis of the same situations and starts {t_ana:.3f} s "
          f"(ratio {t_sim / t_ana:.0f})")


if __name__ == "__main__":
    main()
