"""Clearance of the links to the palm and the objects, and a four-bar's transmission angle, against
independent geometry; [build] clearance and min_transmission_angle as design requirements."""
import math

import numpy as np
import pytest

import synth
from synth.analysis.interference import clearance, link_points, transmission_angle, transmission_range
from synth.files.requirements_file import load_requirements
from synth.synthesis.requirements import Cylinder
from synth.synthesis.synthesize import synthesize
from tests.test_cli import ROOT, run

CLEAR = ROOT / "tests/data/clearance_linkage.toml"


@pytest.mark.parametrize("path", ["problems/linkage_spring.toml", "tests/data/fourbar_psi156.toml"])
def test_transmission_angle_is_the_law_of_cosines(path):
    """γ at B from |AO1|² = b² + c² − 2bc cos γ, with A and O1 from the link points."""
    d = synth.load(ROOT / path).design
    th = np.linspace(*d.finger.span(), 50)[1:-1]
    pts = link_points(d, 0 * th, th)
    A, O1 = pts["coupler"][0], pts["output"][1]
    t = d.transmission
    AO1 = np.hypot(A[0] - O1[0], A[1] - O1[1])
    np.testing.assert_allclose(transmission_angle(d, th), np.arccos((t.b ** 2 + t.c ** 2 - AO1 ** 2) / (2 * t.b * t.c)),
                               atol=1e-9)
    lo, hi = transmission_range(d)
    assert lo <= transmission_angle(d, th).min() + 1e-12 and transmission_angle(d, th).max() <= hi + 1e-12


def test_tendon_clearance_is_the_tangent_geometry():
    """Tendon finger, limits 0..90 deg, palm at y = −10 mm: the distal pulley is the lowest part, 10 mm − r2
    above the palm at θ1 = 0. At a cylinder's wrap |O1C|² = (l1 − k1)² + ρ² with k1 = √(D² − ρ²)."""
    d = synth.Design(synth.Finger(0.05, 0.035, 0.0, math.pi / 2), synth.Tendon(0.01, 0.004), synth.Spring(0, 0), 0.2)
    o = Cylinder(0.03, 0.03, 0.022)
    c = clearance(d, [o], -0.01)
    assert c.palm == pytest.approx(0.01 - 0.004, abs=1e-12) and c.palm_link == "pulley_distal"
    rho, D = 0.015, math.hypot(0.03, 0.022)
    k1 = math.sqrt(D * D - rho * rho)
    assert c.objects[0] == pytest.approx(math.hypot(0.05 - k1, rho) - 0.004 - rho, abs=1e-12)


def test_the_readme_finger_s_crank_goes_into_the_palm(capsys):
    """problems/design_multi_object.toml (palm at 0): the crank hangs below the palm line; analyze says so."""
    res = synth.design(ROOT / "problems/design_multi_object.toml")
    a = synth.analyze(res)
    assert a.clearance.palm < 0 and a.clearance.palm_link == "crank"
    A = link_points(res.design, 0.0, np.linspace(0, math.radians(100), 1001))["crank"][1]
    assert a.clearance.palm == pytest.approx(A[1].min(), abs=2e-5)  # the crank pin's lowest point, finer grid
    assert any("below the palm line" in w for w in a.warnings)
    js = a.to_dict()
    assert js["clearance"]["palm"] == a.clearance.palm and js["transmission_angle"]["min"] > 0


def test_build_clearance_and_transmission_angle_are_enforced_and_verified():
    req = load_requirements(CLEAR)
    out = synthesize(req)
    assert out.success
    d = out.req.design(out.result.x)
    cyl = [t for t in req.targets if isinstance(t, Cylinder)]
    least = clearance(d, cyl, req.palm).least
    lo, hi = transmission_range(d)
    assert least >= 0.002 - 1e-6 and min(lo, math.pi - hi) >= math.radians(35) - 1e-6
    assert out.verification.requirements["build.clearance"].value == pytest.approx(least)
    import dataclasses

    free = synthesize(dataclasses.replace(req, build=synth.synthesis.requirements.Build()))  # the same without [build]
    fd = free.req.design(free.result.x)
    flo, fhi = transmission_range(fd)
    assert clearance(fd, cyl, req.palm).least < 0.002 or min(flo, math.pi - fhi) < math.radians(35)


TENDON = """
[transmission]
type = "tendon"
[parameters]
proximal_length = "50 mm"
distal_length = "35 mm"
distal_pulley_radius = { min = "2 mm", max = "8 mm" }
[build]
BUILD
[[targets]]
k1 = "25 mm"
k2 = "18 mm"
theta2 = "40 deg"
"""


@pytest.mark.parametrize("build,message", [('min_transmission_angle = "40 deg"', "this finger has a tendon"),
                                           ('clearance = "2 mm"', "has nothing to clear")])
def test_build_requirements_that_cannot_apply_are_refused(build, message, tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(TENDON.replace("BUILD", build))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and f"build.{build.split()[0]}" in err and message in err, err
