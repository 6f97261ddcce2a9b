"""MuJoCo against the analysis: static contact forces against eq. (2), fates against the fate map."""
import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.analysis.stability import STABLE, classify
from synth.exports.mjcf import mjcf_string
from synth.files.finger_file import load_analysis
from synth.model.finger import Contact, Cylinder, cylinder_contact
from synth.sim.results import PROXIMAL_ONLY, PULLS_AT_EQUILIBRIUM, RIGID_AT_LIMIT, TWO_CONTACTS
from tests.test_cli import ROOT, run

mujoco = pytest.importorskip("mujoco")
from synth.sim import mujoco as sm

FINGERS = {
    "tendon": (Design(Finger(0.06, 0.04), Tendon(0.009, 0.003), torque=0.5), Contact(0.015, 0.03, math.pi / 2)),
    "tendon+spring": (Design(Finger(0.05, 0.035, 0.0, math.radians(100)), Tendon(0.01, 0.004),
                             Spring(0.01, math.radians(-5)), 0.2), Contact(0.015, 0.03, math.radians(60))),
    "linkage": (Design(Finger(0.05, 0.035, 0.0, math.radians(90)), Linkage(0.04, 0.045, 0.012, math.radians(80), "left"),
                       Spring(), 0.3), Contact(0.03, 0.02, math.radians(50))),
    "linkage+spring": (load_analysis(ROOT / "problems/linkage_spring.toml").design, Contact(0.025, 0.0175, math.radians(30))),
}


@pytest.mark.parametrize("name", FINGERS)
def test_static_forces_match_eq2(name):
    d, c = FINGERS[name]
    f1, f2 = (float(f) for f in d.forces(c.k1, c.k2, c.theta2))
    assert f1 > 0 and f2 > 0
    row = sm.contact_check(sm.build(d, [c]), c)
    assert row.holds and row.agrees
    assert row.f1_sim == pytest.approx(f1, rel=1e-4) and row.f2_sim == pytest.approx(f2, rel=1e-4)


def test_negative_f1_opens_the_proximal_contact():
    d = FINGERS["tendon"][0]
    c = Contact(0.03, 0.02, math.radians(45))  # f1 < 0 by eq. (2): 2 k2 < l1 cos θ2 for α = 1/3
    assert float(d.forces(c.k1, c.k2, c.theta2)[0]) < 0
    row = sm.contact_check(sm.build(d, [c]), c)
    assert not row.holds and row.opens == (1,) and row.agrees
    assert row.f1_sim == 0 and row.gap["proximal"] > 0


def test_exported_model_stands_alone(tmp_path):
    """An outside check: the XML file as written, our own probes (plain cylinders added by editing the
    XML, none of synth.sim), the keyframe, ctrl = Ta, a settle; forces from mj_contactForce."""
    d, c = FINGERS["linkage+spring"]
    root = ET.fromstring(mjcf_string(d, [c]))
    world = root.find("worldbody")
    th = c.theta2
    r = 0.001
    P1 = (c.k1, r)
    P2 = (d.l1 + c.k2 * math.cos(th) - r * math.sin(th), c.k2 * math.sin(th) + r * math.cos(th))
    for name, (x, y) in (("p1", P1), ("p2", P2)):
        ET.SubElement(world, "geom", name=name, type="cylinder", size=f"{r} 0.01", pos=f"{x!r} {y!r} 0",
                      priority="2", condim="1", solref="2e-4 1", solimp="0.9999 0.9999 1e-3")
    f = tmp_path / "outside.xml"
    f.write_text(ET.tostring(root, encoding="unicode"))
    m = mujoco.MjModel.from_xml_path(str(f))
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, m.key("contact_0").id)
    for k in range(500):
        data.ctrl[0] = d.torque * min(1, (k + 1) / 200)
        mujoco.mj_step(m, data)
    got = {"proximal": 0.0, "distal": 0.0}
    f6 = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        mujoco.mj_contactForce(m, data, i, f6)
        for g in (con.geom1, con.geom2):
            if m.geom(g).name in got:
                got[m.geom(g).name] += f6[0]
    f1, f2 = (float(x) for x in d.forces(c.k1, c.k2, c.theta2))
    assert got["proximal"] == pytest.approx(f1, rel=1e-4) and got["distal"] == pytest.approx(f2, rel=1e-4)


def test_fates_agree_with_the_fate_map():
    """Full-range tendon finger of the paper's Fig. 6: all three fates occur."""
    d = load_analysis(ROOT / "problems/fig5_tendon.toml").design
    f = sm.fates_check(d, 40, seed=3)
    seen = {a for a, row in f.confusion.items() if sum(row.values())}
    assert {"stable", "closing_ejection", "opening_ejection"} <= seen
    assert f.agreement >= 0.98 and f.compared + f.boundary_starts == 40


REPRODUCER = ROOT / "tests/data/fourbar_psi156.toml"


def test_fourbar_with_a_large_output_angle_agrees():
    """A four-bar with ψ = 156°: μ* = 1. Every simulated start rests on the equilibrium curve or at a
    limit (the method that damped θ1 1000× sent 57 % away); the few that reach the upper limit with the
    contact near O1 are the named rigid-at-limit case, and nothing else differs."""
    from synth.analysis.stability import mu_star

    d = load_analysis(REPRODUCER).design
    assert mu_star(d).mu_star == 1.0
    f = sm.fates_check(d, 60, seed=1)
    assert f.agreement_rules_hold == 1.0 and f.agreement >= 0.9
    assert all(x.reason == RIGID_AT_LIMIT for x in f.disagreements)


@pytest.mark.parametrize("settings", [pytest.param(sm.FateSettings(damping_ratio=10), marks=pytest.mark.slow),  # 7 s
                                      sm.FateSettings(damping_ratio=0.1),
                                      sm.FateSettings(mass_scale=10), sm.FateSettings(mass_scale=0.1)])
@pytest.mark.parametrize("path", [pytest.param("tests/data/fourbar_psi156.toml", marks=pytest.mark.slow),
                                  "problems/fig5_tendon.toml"])  # the four-bar in CI's slow pass
def test_fates_do_not_depend_on_damping_or_mass(path, settings):
    """The same starts end the same way, at the same place, when the damping of the joints relative to θ1,
    or every mass, changes tenfold: the contact-held path is fixed by the kinematics."""
    d = load_analysis(ROOT / path).design
    k2, th = sm.fate_starts(d, 6, seed=2)
    base, other = sm.fate_model(d), sm.fate_model(d, settings)
    for a, b in zip(k2, th):
        r0, r1 = sm.fate_run(base, a, b), sm.fate_run(other, a, b)
        assert r0[0] == r1[0]
        if r0[0] == sm.STABLE:  # where it rests, and the resting contact force (static: no damping, no mass)
            assert r1[2] == pytest.approx(r0[2], abs=5e-3) and r1[4] == pytest.approx(r0[4], rel=1e-2)


@pytest.mark.slow
@pytest.mark.parametrize("path", ["fig5_tendon.toml", "soft_gripper.toml", "linkage_spring.toml", "tendon_objects.toml"])
def test_fates_agree_at_200_starts(path):
    d = load_analysis(ROOT / "problems" / path).design
    f = sm.fates_check(d, 200, seed=0)
    assert f.agreement_rules_hold >= 0.98, f.disagreements


def test_rigid_finger_at_a_limit_leaves_where_k2_plus_l1_cos_is_negative():
    """A start that runs to θ2 = 100° (its limit) with the contact near O1: k2 + l1 cos θ2 < 0 there, so
    the resting contact would have to pull; its force is Ta/(k2 + l1 cos θ2) from the moment about O."""
    d = FINGERS["linkage+spring"][0]
    th, k2 = math.radians(99.5), 0.002
    assert k2 + d.l1 * math.cos(th) < 0
    fate, _, th_end, k2_end, f2, why = sm.fate_run(sm.fate_model(d), k2, th)
    assert fate == sm.LEFT and why == RIGID_AT_LIMIT and sm.at_limit(d, th_end)
    assert f2 == pytest.approx(d.torque / (k2_end + d.l1 * math.cos(th_end)), rel=1e-3)


def test_rest_on_the_equilibrium_curve_that_needs_a_pull_is_named():
    """A stiff spring past 90°: some starts rest on f1 = 0 where eq. (2) gives f2 = (αTa + T2)/k2 < 0. The
    paper's rule counts them stable; the held contact pulls there with eq. (2)'s force, so they are
    left_the_object, pulls_at_equilibrium, and counted apart."""
    d = Design(Finger(0.05, 0.04, 0.0, math.radians(150)), Tendon(0.01, 0.002), Spring(0.02, 0.0), 0.1)
    k2, th = sm.fate_starts(d, 30, seed=0)
    model = sm.fate_model(d)
    pulls = [(a, b, sm.fate_run(model, a, b)) for a, b in zip(k2, th)]
    pulls = [(a, b, r) for a, b, r in pulls if r[5] == PULLS_AT_EQUILIBRIUM]
    assert pulls
    for _, _, (fate, _, th_end, k2_end, f2, _) in pulls:
        f1_eq, f2_eq = (float(x) for x in d.forces(0.5 * d.l1, k2_end, th_end))
        assert fate == sm.LEFT and not sm.at_limit(d, th_end) and f2_eq < 0
        assert abs(f1_eq) < 0.02 * d.torque / d.l1 and f2 == pytest.approx(f2_eq, rel=1e-2)
    assert set(classify(d, [a for a, _, _ in pulls], [b for _, b, _ in pulls])) == {STABLE}
    f = sm.fates_check(d, 30, seed=0)
    assert f.physics_differs["pulls_at_equilibrium"] >= 1


def test_resting_force_on_the_equilibrium_curve_is_eq2():
    """Where a start settles on f1 = 0, the held contact's force is eq. (2)'s f2 there."""
    d = load_analysis(REPRODUCER).design
    k2, th = sm.fate_starts(d, 20, seed=4)
    rows = [sm.fate_run(sm.fate_model(d), a, b) for a, b in zip(k2, th)]
    inner = [r for r in rows if r[0] == sm.STABLE and not sm.at_limit(d, r[2])]
    assert inner
    for _, _, th_end, k2_end, f2, _ in inner:
        f1_eq, f2_eq = (float(x) for x in d.forces(0.5 * d.l1, k2_end, th_end))
        assert abs(f1_eq) < 0.02 * d.torque / d.l1 and f2 == pytest.approx(f2_eq, rel=1e-2)


def test_simulate_cli(capsys, monkeypatch):
    f = ROOT / "problems/linkage_spring.toml"
    rc, out, err = run(capsys, "simulate", f, "--json", "--fates", "10")
    r = json.loads(out, parse_constant=lambda c: pytest.fail(c))
    assert rc == 0 and r["engine"] == "mujoco" and r["version"] == mujoco.__version__
    assert len(r["contacts"]) == 2 and r["worst_rel_diff"] < 1e-4 and r["fates"]["starts"] == 10
    monkeypatch.setattr(sm, "FORCE_TOL", 1e-15)
    rc, out, err = run(capsys, "simulate", f)
    assert rc == 1 and "contacts[0]" in err and "DISAGREES" in out
    rc, _, err = run(capsys, "simulate", f, "--fates", "-3")
    assert rc == 2 and "--fates" in err


def test_video_without_renderer_is_bad_input(capsys, monkeypatch, tmp_path):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    rc, out, err = run(capsys, "simulate", ROOT / "problems/tendon_objects.toml", "--video", tmp_path / "v.gif")
    assert rc == 2 and "MUJOCO_GL=egl" in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.slow  # > 8 s; .ci/run runs it with -m slow
@pytest.mark.parametrize("path", [ROOT / "problems/tendon_objects.toml", ROOT / "tests/data/three_phalanx_cylinder.toml"],
                         ids=["two", "three"])
def test_video_shows_the_finger_closing(tmp_path, path):
    """A GIF of the closing run, for 2 and 3 phalanges: many frames, a light background, the finger moving between
    them, and the run it shows is the grasp reported (every phalanx touching at rest)."""
    from PIL import Image

    gif = tmp_path / "grasp.gif"
    env = dict(os.environ, MUJOCO_GL="egl")
    r = subprocess.run([sys.executable, "-m", "synth", "simulate", str(path), "--json", "--video", str(gif)],
                       capture_output=True, text=True, env=env)
    if r.returncode == 2 and "renderer did not start" in r.stderr:
        pytest.skip("no EGL renderer on this machine: " + r.stderr.strip())
    assert r.returncode == 0, r.stderr
    js = json.loads(r.stdout)
    assert js["video"] == str(gif)
    g = js["grasps"][0]
    assert g["agrees"] and (g["outcome"] == "two_contacts" if "outcome" in g else g["touching"] == [1, 2, 3])
    im = Image.open(gif)
    assert im.n_frames >= 30
    frames = []
    for i in (0, im.n_frames // 2, im.n_frames - 1):
        im.seek(i)
        frames.append(np.asarray(im.convert("L"), float))
    assert frames[0][-5:, -5:].mean() > 200  # light background in a corner
    assert np.abs(frames[0] - frames[1]).mean() > 0.1 and np.abs(frames[1] - frames[2]).mean() > 0.01
    mp4 = tmp_path / "grasp.mp4"
    r = subprocess.run([sys.executable, "-m", "synth", "simulate", str(path),
                        "--video", str(mp4)], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and mp4.read_bytes()[4:8] == b"ftyp", r.stderr


def test_design_simulate(capsys):
    rc, out, err = run(capsys, "design", ROOT / "problems/design_linkage_iop.toml", "--json", "--simulate")
    r = json.loads(out)
    assert rc == 0, err
    s = r["simulation"]
    assert s["agrees"] and len(s["contacts"]) == 1
    t = r["verification"]["targets"][0]
    assert s["contacts"][0]["f1_sim"] == pytest.approx(t["f1"], rel=1e-4)


def test_core_never_imports_mujoco_or_ezdxf():
    code = ("import sys, synth.app.cli, synth.exports.mjcf, synth.exports.drawing, synth.exports.report, synth.synthesis.synthesize; "
            "print(sorted(m for m in ('mujoco', 'ezdxf') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"


def test_cli_imports_no_solver_or_plotting_library():
    code = "import sys, synth.app.cli; print(sorted(m for m in ('cvxpy', 'casadi', 'matplotlib', 'scipy', 'pint') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "[]"


def _wrapped(design, k1, theta2):
    """The cylinder that both phalanges touch at (k1, l1 - k1, θ2) with θ1 = 0: tangent to the proximal
    line at (k1, 0), so its centre is (k1, ρ) with ρ = k2 / tan(θ2/2)."""
    rho = (design.l1 - k1) / math.tan(theta2 / 2)
    return Cylinder(2 * rho, k1, rho)


GRASPING = FINGERS | {"linkage": (Design(Finger(0.05, 0.035, 0.0, math.radians(90)),
                                         Linkage(0.04, 0.045, 0.012, math.radians(80), "right"), Spring(), 0.3), None)}


@pytest.mark.parametrize("name", GRASPING)
def test_grasp_closes_on_the_cylinder_where_the_closed_form_says(name):
    """The open finger closes on a fixed cylinder and rests where both phalanges are tangent to it (the
    closed form of docs/conventions.md, within 0.5 mm and 0.5 deg), with eq. (2)'s forces there (1e-3)."""
    d = GRASPING[name][0]
    obj = _wrapped(d, 0.6 * d.l1, math.radians(60))
    k1c, k2c, thc, _ = cylinder_contact(obj.x, obj.y, obj.diameter / 2, d.l1)
    assert (k1c, k2c, thc) == pytest.approx((0.6 * d.l1, 0.4 * d.l1, math.radians(60)))
    row, g = sm.grasp_check(d, obj, palm=0.0)
    r = row.rest
    assert row.outcome == TWO_CONTACTS and row.agrees, row
    assert abs(r.k1 - k1c) < 5e-4 and abs(r.k2 - k2c) < 5e-4 and abs(r.theta2 - thc) < math.radians(0.5)
    f1, f2 = (float(x) for x in d.forces(r.k1, r.k2, r.theta2))
    assert r.f1 == pytest.approx(f1, rel=1e-3) and r.f2 == pytest.approx(f2, rel=1e-3)
    assert row.contact_order[0] == "proximal" and len(g.frames) > 10


def test_grasp_where_eq2_gives_a_negative_force_does_not_hold():
    """A tendon finger with α = 1/3 wrapped low on a small cylinder: eq. (2) gives f1 < 0 there, so the
    simulated finger cannot rest with both contacts, and the row says why."""
    d = FINGERS["tendon"][0]
    obj = _wrapped(d, 0.75 * d.l1, math.radians(30))
    assert float(d.forces(0.75 * d.l1, 0.25 * d.l1, math.radians(30))[0]) < 0
    row, _ = sm.grasp_check(d, obj)
    assert row.outcome != TWO_CONTACTS and row.agrees and "cannot hold" in row.reason


def test_grasp_that_stalls_at_the_limit_says_why():
    """A four-bar whose R(0) > 0: with the proximal phalanx stopped by the object, the transmission presses
    the distal phalanx onto its lower limit (-R Ta < 0 there), so it never wraps; reported, with the reason."""
    d = FINGERS["linkage"][0]
    assert float(d.R(0.0)) > 0
    row, _ = sm.grasp_check(d, _wrapped(d, 0.6 * d.l1, math.radians(60)))
    assert row.outcome == PROXIMAL_ONLY and abs(row.rest.theta2) < 1e-3 and row.rest.f2 == 0
    assert row.agrees and "never closes" in row.reason


def test_simulate_grasp_cli(capsys):
    rc, out, err = run(capsys, "simulate", ROOT / "problems/tendon_objects.toml", "--grasp", "--json")
    r = json.loads(out)
    assert rc == 0, err
    assert len(r["grasps"]) == 2
    for g in r["grasps"]:
        assert {"k1", "k2", "theta2", "f1", "f2", "f1_analysis", "f2_analysis", "outcome"} <= set(g)
        assert g["outcome"] == "two_contacts" and g["f1"] == pytest.approx(g["f1_analysis"], rel=1e-3)
    rc, out, err = run(capsys, "simulate", ROOT / "problems/fig5_tendon.toml", "--grasp")
    assert rc == 2 and "[[objects]]" in err


def test_design_simulate_text_and_grasps(capsys):
    """The README's design, closed from open on each of its three cylinders in MuJoCo, holds every one with both
    phalanges, resting on the closed-form wrap: plain-text `synth design --simulate` exits 0 and prints a grasp
    per cylinder target."""
    rc, out, err = run(capsys, "design", ROOT / "problems/design_multi_object.toml", "--simulate")
    assert rc == 0, err
    assert "simulation (MuJoCo): agrees with the design" in out and "worst relative force difference" in out
    grasps = [line for line in out.splitlines() if line.lstrip().startswith("grasp ")]
    assert len(grasps) == 3 and all("two_contacts" in g for g in grasps), grasps


def test_design_simulate_fails_a_design_that_holds_nothing(tmp_path, capsys):
    """With the closing sequence turned off ([closing] drive = targets = false) and no palm, the README's file gives its
    old four-bar, which never closes its distal phalanx (−R Ta + T2 < 0 at theta2 = 0): `synth design
    --simulate` exits 1 and names each target that MuJoCo's closing run does not hold, with the analysis's reason."""
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_multi_object.toml").read_text().replace('[palm]\nheight = "-10 mm"', "")
                 .replace('clearance = "1 mm"', "") + "\n[closing]\ndrive = false\ntargets = false\n")
    rc, out, err = run(capsys, "design", p, "--simulate", "--json")
    js = json.loads(out)
    assert rc == 1 and js["success"], err  # the design meets what the file asks, but holds nothing
    assert [m.split(":")[0] for m in js["simulation"]["unheld"]] == ["targets[0]", "targets[1]", "targets[2]"]
    assert "targets[0]: not held in MuJoCo" in err and "never closes on the object" in err
