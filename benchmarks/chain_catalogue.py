"""Catalogue lengths for a three-phalanx four-bar cascade: branch and bound against enumerating every choice, in the
same run, with the same leaf solve (synth/synthesis/solvers/catalogue.py).

problems/three_phalanx_catalogue_design.toml with each stage's crank and coupler from R20 narrowed to 5·3·2·4 = 120
choices (the example's 7,700 would take the enumeration long); both must find the same isotropy error.

    python benchmarks/chain_catalogue.py
"""
from __future__ import annotations

import sys
import time
import tomllib
from pathlib import Path

from synth.files.requirements_file import requirements_from
from synth.files.toml import Section
from synth.synthesis.requirements import Requirements
from synth.synthesis.solvers import catalogue as cat
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]
NARROW = (('min = "15 mm", max = "45 mm"', 'min = "16 mm", max = "25 mm"'),
          ('min = "30 mm", max = "70 mm"', 'min = "40 mm", max = "50 mm"'),
          ('min = "10 mm", max = "35 mm"', 'min = "28 mm", max = "32 mm"'),
          ('min = "15 mm", max = "50 mm"', 'min = "20 mm", max = "30 mm"'))


def main() -> int:
    text = (ROOT / "problems/three_phalanx_catalogue_design.toml").read_text()
    for a, b in NARROW:
        text = text.replace(a, b)
    req = requirements_from(Section(tomllib.loads(text), ""), ROOT / "problems")
    relaxed = Requirements("linkage", req.relaxed().params, req.targets, req.modes, force_min=req.force_min,
                           objective="best_isotropy")
    t0 = time.perf_counter()
    x_cont = synthesize(relaxed).result.x
    t_cont = time.perf_counter() - t0
    t0 = time.perf_counter()
    bb = cat.branch_and_bound(req, x_cont)
    t_bb = time.perf_counter() - t0
    print(f"continuous optimum {t_cont:.2f} s; branch and bound: {bb.nodes} nodes, {bb.leaves} leaves, "
          f"objective {bb.best.value:.6g} (scaled), {t_bb:.2f} s")
    t0 = time.perf_counter()
    every = cat.enumerate_all(req, x_cont)
    t_all = time.perf_counter() - t0
    print(f"every choice ({every.leaves}): objective {every.best.value:.6g}, {t_all:.2f} s")
    print(f"ratio {t_all / t_bb:.1f}x; same optimum: {abs(bb.best.value - every.best.value) <= 1e-9}")
    return 0 if abs(bb.best.value - every.best.value) <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
