"""MuJoCo against the n-phalanx model: forces within 1e-4, and a phalanx whose force is ≤ 0 comes away."""
import math

import numpy as np
import pytest

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.model.errors import SynthError
from synth.model.finger import Contact, Cylinder
from synth.model.transmissions import FourBar

pytest.importorskip("mujoco")
from synth.sim import mujoco as sm


def check(design, k, theta):
    """:func:`synth.sim.mujoco.contact_check` of one contact situation on the design's exported model."""
    c = Contact(k=tuple(k), theta=tuple(theta))
    return sm.contact_check(sm.build(design, [c]), c)


def test_four_phalanx_tendon_with_springs_and_limits():
    """Four phalanges, springs, joint limits; radii within 10 % of the isotropic ones at each sampled contact so that
    every phalanx pushes: MuJoCo's forces equal the model's within 1e-4."""
    from synth.analysis.isotropy import isotropic_radii

    finger = Finger(lengths=(0.04, 0.03, 0.025, 0.02), limits=((-0.2, 1.6),) * 3)
    springs = Spring(stiffness=(0.002, 0.001, 0.001), neutral_angle=(0.0, 0.1, 0.0))
    rng = np.random.default_rng(4)
    held = 0
    for _ in range(20):
        k = np.array(finger.lengths) * rng.uniform(0.3, 0.8, 4)
        th = np.r_[0.0, rng.uniform(0.1, 0.8, 3)]
        try:
            radii = np.array(isotropic_radii(finger, k, th, 0.012, springs, 0.3)) * rng.uniform(0.9, 1.1, 4)
        except SynthError:
            continue
        d = Design(finger, Tendon(radii=tuple(radii)), springs, 0.3)
        r = check(d, k, th)
        assert r.agrees, r
        held += r.holds
        if held == 3:
            break
    assert held == 3


def test_cascade_of_three_four_bars():
    """A 4-phalanx cascade: MuJoCo's forces equal the model's (c_i = (−1)^(i−1) R_2 ⋯ R_i) within 1e-4."""
    rng = np.random.default_rng(7)
    L = (0.05, 0.04, 0.03, 0.025)
    checked = 0
    while checked < 3:
        stages = tuple(FourBar(rng.uniform(0.4, 0.9) * L[i], rng.uniform(0.6, 1.2) * L[i],
                               rng.uniform(0.15, 0.3) * L[i], math.radians(rng.uniform(100, 150)), "right")
                       for i in range(3))
        d = Design(Finger(lengths=L), Linkage(stages=stages), torque=0.3)
        th = np.r_[0.0, rng.uniform(0.2, 0.9, 3)]
        k = np.array(L) * rng.uniform(0.3, 0.8, 4)
        try:
            f = d.contact_forces(k, th)
        except SynthError:
            continue
        if not np.all(f > 0):
            continue
        r = check(d, k, th)
        assert r.holds and r.rel_diff < 1e-4, r
        checked += 1


def test_a_pulling_phalanx_comes_away():
    """Radii far from isotropic: the model gives f2 < 0, and in MuJoCo phalanx 2 leaves its probe."""
    d = Design(Finger(lengths=(0.045, 0.03, 0.022)), Tendon(radii=(0.012, 0.004, 0.006)), torque=0.3)
    k, th = np.array([0.022, 0.015, 0.01]), np.array([0.0, 0.7, 0.5])
    f = d.contact_forces(k, th)
    assert f[1] < 0
    r = check(d, k, th)
    assert not r.holds and 2 in r.opens and r.agrees and r.gaps[1] > 0


def test_distal_pair_fates_in_mujoco(tmp_path, capsys):
    """A full-circle three-phalanx tendon finger: its distal pair has three fates; MuJoCo, on the whole chain with
    phalanges 1..n−2 fixed as the palm and the distal contact held, reaches the fate map's fate on ≥ 98 % of 40
    starts."""
    import json

    from tests.test_cli import run

    p = tmp_path / "f.toml"
    p.write_text('[finger]\nlengths = ["45 mm", "30 mm", "22 mm"]\n[transmission]\ntype = "tendon"\n'
                 'pulley_radii = ["12 mm", "6 mm", "2 mm"]\n[actuation]\ntorque = "0.3 N*m"\n')
    rc, out, err = run(capsys, "analyze", p, "--json")
    pair = json.loads(out)["distal_pair"]
    assert rc == 0 and 0.05 < pair["mu_star"] < 0.95 and pair["mu_star_parts"]["opening_ejection"] > 0.05
    rc, out, err = run(capsys, "simulate", p, "--fates", "40", "--json")
    r = json.loads(out)
    assert rc == 0, err
    f = r["distal_pair_fates"]
    assert f["compared"] >= 30 and f["agreement_rules_hold"] >= 0.98


def test_distal_pair_fates_do_not_depend_on_the_arbitrary_settings():
    """The chain's fates against the pair's map, for n = 3 and 4: the same fate of every start (away from the map's
    boundaries) whatever the held phalanges' angles, the damping ratio (×0.5) and the masses (×4), and the same as
    the pair's own 2-phalanx model; every fate that occurs is reached."""
    from synth.analysis.analysis import stability_design

    for d, at in ((Design(Finger(lengths=(0.045, 0.03, 0.022)), Tendon(radii=(0.012, 0.006, 0.002)), torque=0.3),
                   [0.7, 0.9, 0.0]),
                  (Design(Finger(lengths=(0.05, 0.04, 0.03, 0.022)), Tendon(radii=(0.012, 0.01, 0.006, 0.002)),
                          torque=0.3), [0.3, 0.5, 0.6, 0.0])):
        pair, _ = stability_design(d)
        runs = [sm.fates_check(d, 24, 0, settings=st, at=a)
                for a, st in ((None, sm.FateSettings()), (at, sm.FateSettings()), (None, sm.FateSettings(0.5, 1.0)),
                              (None, sm.FateSettings(1.0, 4.0)))]
        runs.append(sm.fates_check(pair, 24, 0))
        seen = [r.to_dict()["confusion"] for r in runs]
        assert all(c == seen[0] for c in seen), seen
        assert all(r.agreement_rules_hold == 1.0 for r in runs)
        reached = {a for a, row in seen[0].items() if row[a]}
        assert {"stable", "closing_ejection", "opening_ejection"} <= reached


def test_fates_without_a_distal_pair_are_refused(capsys):
    """A cascade has no distal pair (stage n−1's ratio depends on joint n): --fates exits 2 with that reason, and
    the library refuses it the same way."""
    from tests.test_cli import ROOT, run

    path = ROOT / "problems/three_phalanx_linkage.toml"
    rc, out, err = run(capsys, "simulate", path, "--fates", "5")
    assert rc == 2 and err.startswith("synth: error: --fates = 5: needs the distal pair's") and "cascade" in err, err
    from synth.files.finger_file import load_analysis

    with pytest.raises(SynthError, match="distal pair"):
        sm.fates_check(load_analysis(path).design, 5)


def test_grasps_of_cylinders_rest_on_the_closed_form_wrap(tmp_path, capsys):
    """`synth simulate --grasp`: a tendon and a cascade finger closed from open on fixed cylinders rest with every
    phalanx tangent where the closed form puts it, with the model's forces there; the rest does not move with the
    damping (×0.5, ×2) or the masses (×4). A tendon whose wrap would need a pulling phalanx ends off it."""
    import json

    from synth.files.finger_file import load_analysis
    from synth.model.finger import cylinder_situation
    from tests.test_cli import ROOT, run

    p = tmp_path / "g.toml"
    p.write_text('[finger]\nlengths = ["45 mm", "30 mm", "22 mm"]\nlimits = [["0 deg", "90 deg"], ["0 deg", "90 deg"]]\n'
                 '[transmission]\ntype = "tendon"\npulley_radii = ["12 mm", "4.98 mm", "1.02 mm"]\n[actuation]\n'
                 'torque = "0.3 N*m"\n[[contacts]]\ndiameter = "40 mm"\ncenter = ["28 mm", "20 mm"]\n')
    rc, out, err = run(capsys, "simulate", p, "--grasp", "--json")
    (g,) = json.loads(out)["grasps"]
    assert rc == 0 and g["agrees"] and g["holds"] and g["touching"] == [1, 2, 3], err
    k, th = cylinder_situation(load_analysis(p).design.finger, 0.028, 0.02, 0.02)
    assert g["k_sim"] == pytest.approx(k, abs=5e-4) and g["theta_sim"] == pytest.approx(th, abs=np.radians(0.5))
    assert g["forces_sim"] == pytest.approx(g["forces"], rel=1e-3)
    cascade = load_analysis(ROOT / "problems/three_phalanx_linkage.toml").design
    obj = Cylinder(0.044, 0.027, 0.023)
    rests = [sm.grasp_check(cascade, obj, None, *s)[0] for s in ((1.0, 1.0), (0.5, 1.0), (2.0, 1.0), (1.0, 4.0))]
    assert all(r.agrees and r.touching == (1, 2, 3) for r in rests)
    for r in rests[1:]:  # the same rest; MuJoCo's forces carry the residual creep's damping (≤ 3.4e-4 seen)
        assert r.k_sim == pytest.approx(rests[0].k_sim, abs=1e-8)
        assert r.theta_sim == pytest.approx(rests[0].theta_sim, abs=1e-7)
        assert r.forces_sim == pytest.approx(rests[0].forces_sim, rel=1e-3)  # GRASP_FORCE_TOL
    pull = Design(Finger(lengths=(0.045, 0.03, 0.022)), Tendon(radii=(0.012, 0.002, 0.006)), torque=0.3)
    r, _ = sm.grasp_check(pull, Cylinder(0.04, 0.028, 0.02))
    assert not r.holds and min(r.forces) <= 0 and r.agrees and len(r.touching) < 3 and "<= 0" in r.reason


def test_a_disagreement_exits_1_naming_the_contact(capsys, monkeypatch):
    """With a force tolerance no simulation meets, `synth simulate` on an n-phalanx file says which contact
    disagrees (stderr), its JSON says agrees = false, and it exits 1; `synth.simulate` gives the same result."""
    import json

    import synth
    from tests.test_cli import ROOT, run

    path = ROOT / "problems/three_phalanx_tendon.toml"
    ok = synth.simulate(path)
    assert ok.agrees and [c["agrees"] for c in ok.to_dict()["contacts"]] == [True, True]
    monkeypatch.setattr(sm, "FORCE_TOL", 1e-15)
    rc, out, err = run(capsys, "simulate", path, "--json")
    r = json.loads(out)
    assert rc == 1 and r["agrees"] is False and not r["contacts"][0]["agrees"]
    assert "synth: simulation disagrees: contacts[0]: simulated f1 = " in err and "against the model's" in err
    assert synth.simulate(path).failures()[0].startswith("contacts[0]: simulated f1 = ")


def test_a_four_phalanx_finger_rests_on_its_wrap_whatever_the_damping_and_masses():
    """Four phalanges, radii the isotropic ones of the wrap (each force 4.06 N): closed from open on the cylinder,
    the run comes to rest (every joint < 1e-6 rad/s) with every phalanx tangent where the closed form puts it and
    MuJoCo's forces within 1e-3 of the model's; halving the damping or quadrupling the masses moves neither."""
    from synth.analysis.isotropy import isotropic_radii
    from synth.model.finger import cylinder_situation

    f = Finger(lengths=(0.04, 0.03, 0.025, 0.02), limits=((0, 1.6),) * 3)
    k, th = cylinder_situation(f, 0.025, 0.032, 0.024)
    sp = Spring(stiffness=(0.0, 0.0, 0.0), neutral_angle=(0.0, 0.0, 0.0))
    d = Design(f, Tendon(radii=[round(x, 6) for x in isotropic_radii(f, k, th, 0.012, sp, 0.3)]), sp, 0.3)
    forces = d.contact_forces(k, th)
    assert np.ptp(forces) < 0.01 * forces.min() and forces.min() > 0
    rests = [sm.grasp_check(d, Cylinder(0.048, 0.025, 0.032), None, *s)[0] for s in ((1.0, 1.0), (0.5, 1.0), (1.0, 4.0))]
    for r in rests:
        assert r.agrees and r.touching == (1, 2, 3, 4) and r.residual_speed < 1e-6
        assert r.k_sim == pytest.approx(k, abs=5e-4) and r.theta_sim[1:] == pytest.approx(th[1:], abs=np.radians(0.5))
        assert r.forces_sim == pytest.approx(forces, rel=1e-3)
        assert r.k_sim == pytest.approx(rests[0].k_sim, abs=1e-7)
        assert r.forces_sim == pytest.approx(rests[0].forces_sim, rel=1e-4)  # 4e-6 seen: the residual creep
