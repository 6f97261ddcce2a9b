"""Catalogue lengths for a three-phalanx four-bar cascade: branch and bound against enumerating every choice, in the
same run, with the same leaf solve (synth/chain/synthesis.py).

problems/three_phalanx_catalogue_design.toml with each stage's crank and coupler from R20 narrowed to 5·3·2·4 = 120
choices (the example's 7,700 would take the enumeration about an hour); both must find the same isotropy error.

    python benchmarks/chain_catalogue.py
"""
from __future__ import annotations

import itertools
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from synth.files.chain_file import chain_requirements_from
from synth.files.toml import Section
from synth.synthesis import chain as S

ROOT = Path(__file__).resolve().parents[1]
NARROW = (('min = "15 mm", max = "45 mm"', 'min = "16 mm", max = "25 mm"'),
          ('min = "30 mm", max = "70 mm"', 'min = "40 mm", max = "50 mm"'),
          ('min = "10 mm", max = "35 mm"', 'min = "28 mm", max = "32 mm"'),
          ('min = "15 mm", max = "50 mm"', 'min = "20 mm", max = "30 mm"'))


def main() -> int:
    text = (ROOT / "problems/three_phalanx_catalogue_design.toml").read_text()
    for a, b in NARROW:
        text = text.replace(a, b)
    req = chain_requirements_from(Section(tomllib.loads(text), ""), ROOT / "problems")
    t0 = time.perf_counter()
    out = S.synthesize_cascade(req)
    t_bb = time.perf_counter() - t0
    print(f"branch and bound: {out.solver}; isotropy error {out.isotropy_error:.6g} N; {t_bb:.2f} s")
    t0 = time.perf_counter()
    nlp = S._CascadeNLP(req)
    cats, free = nlp.catalogued(), req.free()
    values = [req.spec(*free[m]).values for m in cats]
    x_cont = S._starts(nlp, verify=False)[1][1]
    best, total = np.inf, int(np.prod([len(v) for v in values]))
    for i, combo in enumerate(itertools.product(*values)):
        lo, hi = nlp.lo.copy(), nlp.hi.copy()
        lo[cats], hi[cats] = combo, combo
        res = nlp.verified(nlp.solve_box(lo, hi, [x_cont])[1])
        if res is not None:
            best = min(best, res[2])
        if (i + 1) % 20 == 0:
            print(f"  enumeration {i + 1}/{total}", file=sys.stderr, flush=True)
    t_en = time.perf_counter() - t0
    print(f"enumeration: {total} choices, {nlp.solves} IPOPT solves; isotropy error {best:.6g} N; {t_en:.2f} s")
    same = abs(best - out.isotropy_error) <= 1e-9 * max(1.0, best)
    print(f"same optimum: {same}; enumeration / branch and bound time: {t_en / t_bb:.1f}x")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
