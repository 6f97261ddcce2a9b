"""The closing sequence (analysis/closing.py) and the palm/object clearance (analysis/interference.py) against
computations by hand: the tendon's closed forms, the four-bar from a circle intersection (tests/oracle.py), and
brute-force sampling of the parts; and as requirements of `synth design`."""
import json
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import synth
from synth import Design, Finger, Linkage, Spring, Tendon
from synth.analysis.closing import closing, drive
from synth.analysis.interference import _lowest_outside, palm_margins
from synth.model.ops import CASADI
from tests.oracle import coupler_point, ratio
from tests.test_cli import ROOT, run


@settings(max_examples=60, deadline=None)
@given(a=st.floats(0.1, 0.9), ks=st.floats(0.0, 0.02), t0=st.floats(-0.3, 0.3), th=st.floats(0.05, 1.5),
       lo=st.floats(0.0, 0.04))
def test_tendon_closing_torque_is_the_closed_form(a, ks, t0, th, lo):
    """τ2(θ) = (r2/r1) Ta − ks (θ − θ0) falls as θ grows: the least is at the wrap, a Ta − ks (θʷ − θ0)."""
    d = Design(Finger(0.05, 0.035, lo, 1.6), Tendon(0.01, 0.01 * a), Spring(ks, t0), 0.3)
    c = closing(d, [0.2, th])
    want = a * 0.3 - ks * (th - t0)
    if th < lo:
        assert not c.ok and "below where it starts closing" in c.failures()[0]
        return
    (j,) = c.joints
    assert j.least == pytest.approx(want, rel=1e-9, abs=1e-12) and (ks < 1e-9 or j.at == pytest.approx(th))
    assert c.ok == (want > 0) and drive(d).ok  # a tendon drives by construction


def test_four_bar_drive_and_closing_by_hand():
    """A right-mode four-bar with a spring: c2 = −R(θ2) with R from the circle intersection (tests/oracle.py) over
    0..100 deg, and τ2 = −R Ta − ks (θ − θ0) along 0..θʷ; γ from cos γ = (A − B)·(O1 − B)/(b c)."""
    d = Design(Finger(0.05, 0.035, 0.0, math.radians(100)), Linkage(0.033, 0.03, 0.008, math.radians(122.8), "right"),
               Spring(0.01, math.radians(-5)), 0.2)
    js = {"transmission": "linkage", "proximal_length": 0.05, "crank_length": 0.033, "coupler_length": 0.03,
          "output_length": 0.008, "output_angle": math.radians(122.8), "assembly_mode": "right"}
    th = np.radians(np.linspace(0, 100, 721))
    c2 = np.array([-ratio(js, t) for t in th])
    dr = drive(d)
    assert dr.joints[0].least == pytest.approx(c2.min(), rel=1e-9)
    gam = []
    for t in th:
        A = coupler_point(js, t)
        B = (0.05 + 0.008 * math.cos(t - js["output_angle"]), 0.008 * math.sin(t - js["output_angle"]))
        u, w = (A[0] - B[0], A[1] - B[1]), (0.05 - B[0], -B[1])
        gam.append(math.acos((u[0] * w[0] + u[1] * w[1]) / (0.03 * 0.008)))
    assert dr.joints[0].gamma == pytest.approx((min(gam), max(gam)), abs=1e-9)
    assert dr.ok == (c2.min() > 0 and min(gam) >= math.radians(20) and max(gam) <= math.radians(160))
    wrap = math.radians(70)
    path = np.linspace(0, wrap, 181)
    tau = [-ratio(js, t) * 0.2 - 0.01 * (t + math.radians(5)) for t in path]
    assert closing(d, [0.3, wrap]).least == pytest.approx(min(tau), rel=1e-9)


def test_three_phalanx_tendon_closes_joint_by_joint():
    """n = 3: joint 2 closes with phalanx 1 held, τ2 = (r2/r1) Ta − ks2 θ2, least at its wrap angle; joint 3 with
    phalanges 1, 2 held, τ3 = (r3/r1) Ta − ks3 θ3."""
    d = Design(Finger(lengths=(0.045, 0.03, 0.022), limits=((0, 1.6), (0, 1.6))), Tendon(radii=(0.012, 0.005, 0.002)),
               Spring(stiffness=(0.004, 0.002), neutral_angle=(0.0, 0.0)), 0.3)
    c = closing(d, [0.1, 0.7, 0.5])
    assert [j.joint for j in c.joints] == [2, 3]
    assert c.joints[0].least == pytest.approx(0.005 / 0.012 * 0.3 - 0.004 * 0.7, rel=1e-12)
    assert c.joints[1].least == pytest.approx(0.002 / 0.012 * 0.3 - 0.002 * 0.5, rel=1e-12)


@settings(max_examples=200, deadline=None)
@example(px=0.0, py=0.05523268917520799, qx=0.0, qy=0.03125, rb=0.03125)  # ends on the rim (root 1 + 1 ulp)
@example(px=0.03125, py=0.03125, qx=0.03125, qy=1e-7, rb=0.03125)  # tangent to the rim, ending inside its band
@given(px=st.floats(-0.06, 0.06), py=st.floats(-0.06, 0.06), qx=st.floats(-0.06, 0.06), qy=st.floats(-0.06, 0.06),
       rb=st.floats(0.005, 0.05))
def test_lowest_point_outside_the_base_is_the_brute_force_one(px, py, qx, qy, rb):
    """The least y of a segment's points outside the base disc |p| > rb, against 20001 points along it; and the
    NLP's margins (numpy and CasADi) are all ≥ 0 exactly when that least y is above the palm (away from ties)."""
    s = np.linspace(0, 1, 20001)
    x, y = px + s * (qx - px), py + s * (qy - py)
    out = np.hypot(x, y) > rb * (1 + 1e-6) ** 1
    brute = y[out].min() if out.any() else math.inf
    got = float(_lowest_outside((px, py), (qx, qy), rb))
    step = math.hypot(qx - px, qy - py) / 20000
    if math.isfinite(brute):  # the exact one may sit on the rim, which the sampled band |p| ≤ rb (1 + 1e-6) hides
        assert got <= brute + 1e-12 and got >= brute - step - 1.5e-3 * rb
    height = -0.01
    if abs(got - height) < 2e-3 * max(math.hypot(qx - px, qy - py), 1e-3) or not math.isfinite(got):
        return  # within the NLP's STEP of the palm, or no part outside: the margins may go either way
    m = [float(v) for v in palm_margins("segment", (px, py), (qx, qy), rb, height)]
    assert (min(m) >= 0) == (got >= height), (m, got)
    import casadi as ca

    z = ca.SX.sym("z", 4)
    mc = ca.Function("m", [z], [ca.vertcat(*palm_margins("segment", (z[0], z[1]), (z[2], z[3]), rb, height, CASADI))])
    assert np.allclose(np.array(mc([px, py, qx, qy])).ravel(), m, atol=1e-12)


def _req(tmp_path, extra=""):
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_multi_object.toml").read_text() + extra)
    return p


@pytest.mark.slow  # 7-14 s: keeps the default run under 5 minutes
def test_the_closing_sequence_and_clearance_are_requirements_by_default(tmp_path, capsys):
    """With cylinder targets and a palm, the verification holds closing.drive, closing.targets, clearance.objects and
    clearance.palm, each met, and the design's analysis agrees; [closing] turns the first two off."""
    rc, out, err = run(capsys, "design", _req(tmp_path), "--json")
    js = json.loads(out)
    assert rc == 0, err
    reqs = js["requirements"]
    assert {"closing.drive", "closing.targets", "clearance.objects", "clearance.palm"} <= set(reqs)
    assert all(reqs[k]["met"] for k in reqs if reqs[k].get("hard", True))
    assert reqs["clearance.palm"]["value"] >= 1e-3 - 1e-9 and reqs["clearance.objects"]["value"] >= 1e-3 - 1e-9
    # the design's own analysis: every target closes, the drive holds
    d = synth.Design(synth.Finger(js["design"]["proximal_length"], js["design"]["distal_length"], 0.0,
                                  math.radians(100)),
                     synth.Linkage(js["design"]["crank_length"], js["design"]["coupler_length"],
                                   js["design"]["output_length"], js["design"]["output_angle"], "right"),
                     synth.Spring(js["design"]["spring_stiffness"], js["design"]["spring_neutral_angle"]), 0.2)
    assert drive(d).ok
    for t in js["verification"]["targets"]:
        assert closing(d, [t["theta1"], t["theta2"]]).ok
    rc, out, err = run(capsys, "design", _req(tmp_path, "\n[closing]\ndrive = false\ntargets = false\n"), "--json")
    assert rc == 0, err
    assert not {"closing.drive", "closing.targets"} & set(json.loads(out)["requirements"])


@pytest.mark.parametrize("value", ['"yes"', "1", '["true"]'])
def test_a_closing_switch_must_be_true_or_false(tmp_path, capsys, value):
    rc, _, err = run(capsys, "design", _req(tmp_path, f"\n[closing]\ndrive = {value}\n"))
    assert rc == 2 and "closing.drive" in err and "true or false" in err and err.count("\n") == 1


def test_a_spring_too_strong_to_close_is_infeasible_with_the_best_torque(tmp_path, capsys):
    """A tendon finger whose spring (2 N·m/rad) beats the tendon at any pulley ratio in 0.1..0.5 before the wrap
    (θʷ = 87.8 deg): exit 1, naming closing.targets and the best achievable least closing torque, which is what
    the closed form gives at the ratio's max: 0.5 Ta − ks (θʷ − 0) (by hand)."""
    p = tmp_path / "r.toml"
    p.write_text('''[transmission]
type = "tendon"
[parameters]
proximal_length = "50 mm"
distal_length = "35 mm"
proximal_pulley_radius = "10 mm"
pulley_ratio = { min = 0.1, max = 0.5 }
spring_stiffness = "2000 N*mm/rad"
spring_neutral_angle = "0 deg"
actuation_torque = "0.5 N*m"
[finger]
theta2_min = "0 deg"
theta2_max = "110 deg"
[[targets]]
diameter = "30 mm"
center = ["30 mm", "22 mm"]
[objective]
type = "best_isotropy"
''')
    rc, _, err = run(capsys, "design", p)
    _, th = synth.model.finger.cylinder_situation(Finger(0.05, 0.035), 0.03, 0.022, 0.015)
    best = 0.5 * 0.5 - 2.0 * th[1]  # N·m
    assert rc == 1 and "closing.targets" in err and best < 0, err
    import re

    got = re.search(r"best achievable least closing torque is (-?[\d.]+(?:e[-+]?\d+)?) (N·mm|N·m)", err)
    assert got, err
    value = float(got.group(1)) * (1e-3 if got.group(2) == "N·mm" else 1.0)
    assert value == pytest.approx(best, rel=2e-2), (err, best)


@pytest.mark.slow  # 7-14 s: keeps the default run under 5 minutes
def test_atlas_robust_and_pareto_see_the_closing_margin(tmp_path, capsys):
    """The closing margin as a chart, a tolerance verdict and an objective, each against the tendon's closed form
    (r2/r1) Ta − ks (θ2 − θ0) at the contact's θ2: the atlas over r2/r1, the robust share of samples above 0 (the
    ks band chosen to put the margin's zero inside it), and every Pareto point's value."""
    f = tmp_path / "f.toml"
    f.write_text("""[finger]
proximal_length = "60 mm"
distal_length = "40 mm"
theta2_min = "0 deg"
theta2_max = "90 deg"
[transmission]
type = "tendon"
proximal_pulley_radius = "9 mm"
distal_pulley_radius = "3 mm"
[spring]
stiffness = "100 N*mm/rad"
neutral_angle = "0 deg"
[actuation]
torque = "0.5 N*m"
[[contacts]]
k1 = "30 mm"
k2 = "20 mm"
theta2 = "45 deg"
[[contacts]]
k1 = "15 mm"
k2 = "30 mm"
theta2 = "90 deg"
""")
    rc, out, err = run(capsys, "atlas", f, "--vary", "r2/r1=0.2:0.6:5", "--metric", "closing_margin", "--out",
                       tmp_path / "a", "--json")
    assert rc == 0, err
    Z = np.load(tmp_path / "a/atlas.npz")["values"].ravel()
    th = math.radians(45)  # the first contact
    np.testing.assert_allclose(Z, [a * 0.5 - 0.1 * th for a in np.linspace(0.2, 0.6, 5)], rtol=1e-9)
    # robust: ks ± 60 % around 0.1 N·m/rad; the margin r Ta − ks θ2 at the second contact (θ2 = 90 deg) is
    # (1/3)(0.5) − ks (π/2) > 0 iff ks < 0.1061: a uniform band gives P = (0.1061 − 0.04)/0.12
    f.write_text(f.read_text() + '\n[tolerances]\nspring_stiffness = "60 %"\n')
    rc, out, err = run(capsys, "robust", f, "--json", "--samples", "4096")
    js = json.loads(out)
    assert rc == 0, err
    p = js["probability"]["closes_onto_every_target"]
    want = (0.5 / 3 / (math.pi / 2) - 0.04) / 0.12
    assert p["ci95"][0] <= want <= p["ci95"][1] and abs(p["probability"] - want) < 0.02
    rc, out, err = run(capsys, "pareto", ROOT / "problems/pareto_tendon.toml", "--objectives",
                       "isotropy_error,closing_margin", "--points", "3", "--json")
    js = json.loads(out)
    assert rc == 0, err
    for pt in js["points"]:
        d = pt["design"]
        a = d["distal_pulley_radius"] / d["proximal_pulley_radius"]
        want = min(a * d["actuation_torque"] - d["spring_stiffness"] * (t - d["spring_neutral_angle"])
                   for t in (math.radians(80), math.radians(60)))  # the file's two targets, no spring: a Ta
        assert pt["objectives"]["closing_margin"] == pytest.approx(want, rel=1e-9)
