import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def load():
    spec = importlib.util.spec_from_file_location("reproduce", ROOT / "benchmarks/paper/reproduce.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run(tmp_path, quick):
    mod = load()
    rows = mod.reproduce(quick, tmp_path)
    mod.write(rows, tmp_path / "RESULTS.md", quick, 0.0)
    failed = [r["quantity"] for r in rows if not r["ok"]]
    assert not failed, failed  # self-checks against independent computations
    status = {r["quantity"][:24]: r["status"] for r in rows}
    # set against the paper's printed values, as docs/conventions.md explains
    assert status["Soft Gripper (l1 = l2, r"] == "reproduced" and status["Same lengths, r2/r1 = 0."] == "reproduced"
    assert status["Eq. (16): mean κ over bo"] == "differs" and status["10 % band 0.9 f2 ≤ f1 ≤ "] == "differs"
    assert status["r2/r1 = 0.55, 0 ≤ θ2 ≤ π"] == "differs" and status["Eq. (16): max κ over box"] == "differs"
    assert all(r["reason"] for r in rows if r["status"] == "differs")
    # the n-phalanx Soft Gripper (synth.chain): quadratic radii and "one in two" hold; "one and only one" and
    # Fig. 4's 20 to 1 do not, under the stated assumptions
    assert status["Soft Gripper, n = 10 (as"] == "reproduced" and status["Same, with the integer a"] == "reproduced"
    assert status["Same: isotropic only at "] == "differs" and status["Fig. 4: area under the e"] == "differs"
    text = (tmp_path / "RESULTS.md").read_text()
    assert text.count("\n| ") == len(rows) + 2  # header, rule, one line per row
    for name in ("fig5_isotropic_surface", "fig6_grasp_state_plane", "fig7_mu_star_tendon", "fig8_mu_star_linkage"):
        assert (tmp_path / f"{name}.png").stat().st_size > 5000
    return rows


def test_reproduction_at_low_resolution(tmp_path):
    rows = run(tmp_path, quick=True)
    assert {r["quantity"][:12] for r in rows} >= {"Soft Gripper", "Eq. (16): ma", "Two-step rul"}


@pytest.mark.slow
def test_reproduction_at_full_resolution(tmp_path):
    run(tmp_path, quick=False)
