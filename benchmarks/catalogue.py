"""Catalogue design speed, each against exhaustive enumeration in the same run.

1. Linkage: a, b, c each from the 40-value Renard R40 series (64,000 choices), ψ continuous, one
   target, force bounds (problems/design_catalogue_linkage.toml with its catalogues widened to all
   of R40). Branch and bound must find the enumeration's optimum in at most 1/20 of its time.
2. Tendon: 65 GT2 pulleys (4225 pairs) x 20 torsion springs: the MILP must take under 1 s, and
   agree with the vectorised enumeration.

    python benchmarks/catalogue.py [--skip-linkage-enumeration]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from synth.files.requirements_file import load_requirements
from synth.synthesis.requirements import Contact, FromCatalogue
from synth.synthesis.solvers import catalogue as cat
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]


def widened(req, name):
    from synth.files import catalogues

    c = catalogues.load(name)
    col = c.column("length")
    full = FromCatalogue(c.name, c.parts, tuple(float(v) for v in c.columns[col]))
    return replace(req, params={n: full if isinstance(s, FromCatalogue) else s for n, s in req.params.items()})


def progress(i, n):
    if i % 2000 == 0 or i == n:
        print(f"  enumeration {i}/{n}", file=sys.stderr, flush=True)


def linkage(skip_enum: bool):
    req = widened(load_requirements(ROOT / "problems/design_catalogue_linkage.toml"), "r40_lengths")
    sizes = [len(req.params[n].values) for n in req.catalogue_names()]
    t = time.perf_counter()
    cont = synthesize(replace(req.relaxed(), objective="best_isotropy", norm="max"))
    t_cont = time.perf_counter() - t
    bb = cat.branch_and_bound(req, cont.result.x)
    print(f"linkage: a, b, c from R40 ({' x '.join(map(str, sizes))} = {math.prod(sizes)} choices), psi continuous")
    print(f"  continuous optimum: {t_cont:.2f} s")
    print(f"  branch and bound : {bb.wall_time_s:8.2f} s, {bb.nodes} nodes, {bb.leaves} leaves -> "
          f"{list(bb.best.parts.values())}, objective {bb.best.value:.6g}")
    if skip_enum:
        return
    en = cat.enumerate_all(req, cont.result.x, progress=progress)
    same = en.best.parts == bb.best.parts and abs(en.best.value - bb.best.value) <= 1e-12
    print(f"  enumeration      : {en.wall_time_s:8.2f} s, {en.leaves} leaves -> {list(en.best.parts.values())}, "
          f"objective {en.best.value:.6g}")
    print(f"  same optimum: {'yes' if same else 'NO'}; same runners-up: "
          f"{'yes' if [c.parts for c in en.runners_up] == [c.parts for c in bb.runners_up] else 'NO'}; "
          f"time ratio B&B/enumeration = 1/{en.wall_time_s / bb.wall_time_s:.0f} (target <= 1/20)")


def tendon():
    req = load_requirements(ROOT / "problems/design_catalogue_tendon.toml")
    # all 20 springs must be allowed: limit the range of motion to 60 deg from the neutral angle
    req = load_requirements(ROOT / "problems/design_catalogue_tendon.toml")
    base = req
    from synth.files import catalogues

    s = catalogues.load("torsion_springs")
    springs = FromCatalogue(s.name, s.parts, tuple(float(v) for v in s.columns["stiffness"]),
                            tuple(float(v) for v in s.columns["max_deflection"]))
    p = dict(base.params) | {"spring_stiffness": springs}
    p["spring_neutral_angle"] = type(p["spring_neutral_angle"])(0.0)
    req = replace(base, params=p, theta2_limits=(0.0, math.radians(60)),
                  targets=tuple(t for t in base.targets if isinstance(t, Contact) and t.theta2 <= math.radians(60)))
    n_pairs = len(req.params["proximal_pulley_radius"].values) * len(req.params["distal_pulley_radius"].values)
    t = time.perf_counter()
    m = cat.solve_milp(req, k=1)
    t_milp = time.perf_counter() - t
    en = cat.enumerate_parts(req, k=1)
    same = m.best.parts == en.best.parts and abs(m.best.value - en.best.value) <= 1e-9
    print(f"tendon: {n_pairs} GT2 pulley pairs x {len(springs.values)} springs = {n_pairs * len(springs.values)} choices")
    print(f"  MILP (cvxpy + HiGHS, including the model build): {t_milp:.3f} s (target < 1 s) -> "
          f"{list(m.best.parts.values())}, objective {m.best.value:.6g}")
    print(f"  enumeration (numpy, vectorised)               : {en.wall_time_s:.3f} s -> "
          f"{list(en.best.parts.values())}, objective {en.best.value:.6g}")
    print(f"  same optimum: {'yes' if same else 'NO'}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-linkage-enumeration", action="store_true")
    args = ap.parse_args()
    tendon()
    linkage(args.skip_linkage_enumeration)


if __name__ == "__main__":
    main()
