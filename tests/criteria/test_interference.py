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
    """Tendon finger, limits 0..90 deg, palm at y = −10 mm, one cylinder: at its wrap θ1 = atan2(cy, cx) −
    atan2(ρ, k1), k1 = √(D² − ρ²); the distal phalanx closes from θ2 = 0 with θ1 held, so O1 stays at height
    l1 sin θ1 and the distal pulley's bottom, l1 sin θ1 − r2, is the lowest part (the tip rises as θ2 grows; the
    pulley at O is the base). To the object: |O1C|² = (l1 − k1)² + ρ². A pulley reaches its printed flange F =
    tendon_diameter/2 + wall (the [build] defaults) beyond r."""
    from synth.files.workshop import DEFAULTS

    F = DEFAULTS["tendon_diameter"] / 2 + DEFAULTS["wall"]
    d = synth.Design(synth.Finger(0.05, 0.035, 0.0, math.pi / 2), synth.Tendon(0.01, 0.004), synth.Spring(0, 0), 0.2)
    o = Cylinder(0.03, 0.03, 0.022)
    c = clearance(d, [o], -0.01)
    rho, D = 0.015, math.hypot(0.03, 0.022)
    k1 = math.sqrt(D * D - rho * rho)
    th1 = math.atan2(0.022, 0.03) - math.atan2(rho, k1)
    assert c.palm == pytest.approx(0.05 * math.sin(th1) - 0.004 - F + 0.01, abs=1e-12) and c.palm_link == "distal pulley"
    assert c.objects[0] == pytest.approx(math.hypot(0.05 - k1, rho) - 0.004 - F - rho, abs=1e-12)
    # without an object the palm is checked over the range with θ1 = 0: the distal pulley's bottom at −(r2 + F)
    assert clearance(d, [], -0.01).palm == pytest.approx(0.01 - 0.004 - F, abs=1e-12)


def test_build_clearance_and_transmission_angle_are_enforced_and_verified():
    """[build] clearance = 2 mm and min_transmission_angle = 35 deg: the design keeps both, and its verification
    reports the analysis's least distances, palm and objects apart."""
    req = load_requirements(CLEAR)
    out = synthesize(req)
    assert out.success, out.message
    d = out.req.design(out.result.x)
    cyl = [t for t in req.targets if isinstance(t, Cylinder)]
    c = clearance(d, cyl, req.palm)
    lo, hi = transmission_range(d)
    assert c.least >= 0.002 - 1e-6 and min(lo, math.pi - hi) >= math.radians(35) - 1e-6
    reqs = out.verification.requirements
    assert reqs["clearance.palm"].value == pytest.approx(c.palm) and reqs["clearance.palm"].required == 0.002
    assert reqs["clearance.objects"].value == pytest.approx(min(c.objects))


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


def test_the_pulleys_clearance_is_the_printed_pulleys():
    """A tendon pulley counts with its printed flange (tendon_diameter/2 + wall beyond r): the clearance model and
    the parts layout, which builds the idler pulley, find the same crossing of a cylinder at its wrap."""
    import re

    from synth.analysis.interference import PULLEY_FLANGE, clearance, flange_of
    from synth.exports.parts import layout
    from synth.files.workshop import DEFAULTS, Workshop
    from synth.model.errors import InputError
    from synth.model.finger import cylinder_situation

    Design, Finger, Tendon = synth.Design, synth.Finger, synth.Tendon
    assert PULLEY_FLANGE == DEFAULTS["tendon_diameter"] / 2 + DEFAULTS["wall"] == flange_of(Workshop())
    d = Design(Finger(0.050, 0.04694), Tendon(0.015, 0.003), torque=0.3)
    cyl = Cylinder(0.040, 0.030, 0.030)
    c = clearance(d, [cyl])
    # by hand: joint 2 is l1 - k1 from the contact along phalanx 1, the cylinder's centre ρ off it
    k, _ = cylinder_situation(d.finger, cyl.x, cyl.y, cyl.diameter / 2)
    gap = math.hypot(d.l1 - k[0], cyl.diameter / 2) - cyl.diameter / 2 - 0.003
    assert c.objects[0] == pytest.approx(gap - PULLEY_FLANGE, abs=1e-12) and c.object_links[0] == "distal pulley"
    with pytest.raises(InputError) as e:
        layout(d, Workshop(), (), [cyl], None)
    depth = float(re.search(r"reaching ([0-9.]+) mm into", str(e.value)).group(1)) * 1e-3
    assert -c.objects[0] == pytest.approx(depth, abs=1e-7)
    assert clearance(d, [cyl], flange=0.0).objects[0] == pytest.approx(gap, abs=1e-12)  # the pitch circle alone



@pytest.mark.parametrize("palm, margin, says", [
    (-1.26e-3, 1e-3, "the coupler goes 1.26 mm below the palm, 2.26 mm short of the 1 mm clearance at"),
    (-1.26e-3, 0.0, "the coupler goes 1.26 mm below the palm at"),
    (0.4e-3, 1e-3, "the coupler comes within 0.4 mm of the palm, 0.6 mm short of the 1 mm clearance at"),
])
def test_a_palm_failure_gives_the_depth_and_the_shortfall_apart(palm, margin, says):
    """The sentence names how far the part goes below the palm (−palm) and, with [build] clearance, how far that is
    short of it: before, the shortfall (margin − palm) was printed as the depth below the palm."""
    from synth.analysis.interference import Clearance

    got = Clearance(palm, "coupler", (0.25e-3,), ("output link",)).failures(margin)
    assert got[0].startswith(says), got
    # the object 0.25 mm away fails only a clearance above that
    assert got[1:] == (["object 0: the output link passes 0.25 mm from it, 0.75 mm short of the 1 mm clearance at its "
                        "wrap"] if margin else []), got
