"""[build] precision: free lengths and angles on the workshop's grid, the rounded design verified again."""
import json
import math

import pytest

from synth.files.requirements_file import load_requirements
from synth.model.parameters import BY_NAME
from synth.synthesis.synthesize import synthesize
from tests.oracle import coupler_point, eq2
from tests.test_cli import ROOT, run
from tests.test_design_cli import COMPACT

LINKAGE = ROOT / "tests/data/precision_linkage.toml"


def test_a_linkage_lands_on_the_grid_and_is_verified_again(capsys):
    rc, out, err = run(capsys, "design", LINKAGE, "--json")
    res = json.loads(out)
    assert rc == 0, err
    req = load_requirements(LINKAGE)
    d = res["design"]
    for name in ("crank_length", "coupler_length", "output_length"):
        assert d[name] / 5e-4 == pytest.approx(round(d[name] / 5e-4), abs=1e-9), name
    assert math.degrees(d["output_angle"]) / 0.5 == pytest.approx(round(math.degrees(d["output_angle"]) / 0.5), abs=1e-9)
    # the rounded design, checked by hand: the four-bar closes over 0..100 deg, and eq. (2) at both targets gives
    # forces >= 1 N that agree with the reported ones
    assert all(coupler_point(d, math.radians(t)) is not None for t in range(0, 101))
    gaps = []
    for t, r in zip(req.targets, res["verification"]["targets"]):
        f1, f2 = eq2(d, t.k1, t.k2, t.theta2)
        assert (r["f1"], r["f2"]) == pytest.approx((f1, f2), rel=1e-9) and min(f1, f2) >= 1.0
        gaps.append(abs(f1 - f2))  # the best_isotropy objective: max |f1 − f2|, N
    assert res["success"] and res["verification"]["isotropy_error"] == pytest.approx(max(gaps), rel=1e-9)
    rd = res["rounding"]
    assert rd["met"] and rd["rounded"] == d and rd["continuous"] != d and rd["searched"] >= 1
    assert rd["rounded_isotropy_error"] == pytest.approx(res["verification"]["isotropy_error"])
    for name, m in rd["moved"].items():  # each rounded value is a grid point next to the continuous one
        step = 5e-4 if name != "output_angle" else math.radians(0.5)
        assert abs(m["rounded"] - m["continuous"]) < step + 1e-12


def test_a_free_pulley_ratio_rounds_r2(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text(COMPACT.read_text().replace("[finger]", '[build]\nprecision = "0.25 mm"\n\n[finger]'))
    req = load_requirements(p)
    out = synthesize(req)
    d = out.req.design(out.result.x)
    assert out.success
    for name in req.free_names():  # every free length on the 0.25 mm grid; the ratio through r2
        v = d.transmission.r2 if name == "pulley_ratio" else BY_NAME[name].get(d)
        assert v / 2.5e-4 == pytest.approx(round(v / 2.5e-4), abs=1e-6), name
    assert d.transmission.r2 / 2.5e-4 == pytest.approx(round(d.transmission.r2 / 2.5e-4), abs=1e-9)
    assert out.verification.ok and out.rounding.met


def test_a_grid_too_coarse_is_refused_naming_it(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(LINKAGE.read_text().replace('precision = "0.5 mm"', 'precision = "20 mm"'))
    rc, out, err = run(capsys, "design", p)
    assert rc == 1 and "build.precision" in err and "grid points verified" in err


@pytest.mark.parametrize("line,message", [('precision = "0 mm"', "must be > 0"), ('precision = "-1 mm"', ">= 0"),
                                          ('precison = "1 mm"', "did you mean 'precision'"),
                                          ('angle_precision = "1 mm"', "build.angle_precision"),
                                          ('min_transmission_angle = "95 deg"', "below 90 deg")])
def test_bad_build_keys(line, message, tmp_path, capsys):
    p = tmp_path / "r.toml"
    old = 'angle_precision = "0.5 deg"' if line.startswith("angle") else 'precision = "0.5 mm"'
    p.write_text(LINKAGE.read_text().replace(old, line, 1))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and message in err, err
