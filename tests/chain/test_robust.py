"""`synth robust` on n-phalanx finger files, through the one tolerance box: the samples' forces against designs built
by hand, the sensitivities against the analysis's own ∂f/∂c, the worst case bounding every sample, and bad
[tolerances]."""
import dataclasses
import json

import numpy as np
import pytest

from synth import Design, Finger, Tendon
from synth.analysis.analysis import contact_results
from synth.files.finger_file import load_analysis
from synth.model.transmissions import Linkage
from synth.synthesis.requirements import Tolerance
from synth.synthesis.robust import robust
from synth.synthesis.tolerance import Toleranced
from tests.test_cli import ROOT, run

TENDON = ROOT / "problems/three_phalanx_tendon.toml"


def test_samples_probabilities_worst_case_and_sensitivities():
    inp = load_analysis(TENDON)
    d, contacts = inp.design, inp.contacts
    tols = [Tolerance("lengths[1]", 0.5e-3), Tolerance("pulley_radii[1]", 0.6e-3),
            Tolerance("pulley_radii[2]", 0.4e-3, "normal")]
    r = robust(dataclasses.replace(inp, tolerances=tols), samples=400, seed=3)
    P = Toleranced.of_file(dataclasses.replace(inp, tolerances=tols)).samples(400, 3)
    ok = 0
    for i, (l2, r2, r3) in enumerate(P):  # each sample as a design built by hand
        by_hand = Design(Finger(lengths=(d.finger.lengths[0], l2, d.finger.lengths[2]), limits=d.finger.limits),
                         Tendon(radii=(d.transmission.radii[0], r2, r3)), d.spring, d.torque)
        f = [by_hand.contact_forces(c.k, c.theta) for c in contacts]
        assert [r.values[f"f{j + 1}[{c}]"][i] for c in range(2) for j in range(3)] == pytest.approx(
            np.ravel(f), rel=1e-12)
        ok += all((x > 0).all() for x in f)
    assert r.probability["forces_positive"].probability == ok / 400 < 1  # the bands are wide enough to lose some
    lo, hi = r.probability["forces_positive"].ci95
    assert lo < ok / 400 < hi
    for name, q in r.quantities.items():
        v = r.values[name]
        assert q.worst_case.lo <= v.min() + 1e-12 and q.worst_case.hi >= v.max() - 1e-12
    for c, res in enumerate(contact_results(d, contacts)):  # f is affine in c_3 = r_3/r_1: the derivative is exact
        dfdc = np.array(res.force_sensitivity)[:, 1]  # ∂f_i/∂c_3
        for j in range(3):
            assert r.quantities[f"f{j + 1}[{c}]"].sensitivity["pulley_radii[2]"] == pytest.approx(
                dfdc[j] * 0.4e-3 / d.transmission.radii[0], rel=1e-6)


def test_robust_from_the_command_line_and_bad_tolerances(tmp_path, capsys):
    text = TENDON.read_text()
    p = tmp_path / "t.toml"
    p.write_text(text + '\n[tolerances]\nlengths = "0.2 mm"\npulley_radii = ["0", "0.02 mm", "0.02 mm"]\n')
    rc, out, err = run(capsys, "robust", p, "--samples", "200", "--json")
    r = json.loads(out)
    assert rc == 0, err
    assert [t["parameter"] for t in r["tolerances"]] == ["lengths[0]", "lengths[1]", "lengths[2]", "pulley_radii[1]",
                                                         "pulley_radii[2]"]
    assert "f3[1]" in r["quantities"] and r["probability"]["forces_positive"]["samples"] == 200
    for bad, field in (('lenghts = "0.2 mm"', "tolerances.lenghts"),
                       ('pulley_radii = ["0.02 mm"]', "tolerances.pulley_radii"),
                       ('lengths = "30 mm"', "tolerances.lengths"),  # reaches zero on the 22 mm phalanx
                       ('crank_length = "0.1 mm"', "tolerances.crank_length")):  # a tendon has no crank
        p.write_text(text + f"\n[tolerances]\n{bad}\n")
        rc, _, err = run(capsys, "robust", p)
        assert rc == 2 and err.startswith(f"synth: error: {field}"), err
    rc, _, err = run(capsys, "robust", TENDON)
    assert rc == 2 and "[tolerances]" in err


def test_a_cascade_sample_equals_its_design_built_by_hand():
    """A four-bar cascade's samples (all rows at once): every force, and the least sin²δ over the joint range, as
    the analysis gives them for each sample's design built by hand."""
    inp = load_analysis(ROOT / "problems/three_phalanx_linkage.toml")
    d, contacts = inp.design, inp.contacts
    tols = [Tolerance("lengths[0]", 0.5e-3), Tolerance("stages[0].crank_length", 0.3e-3),
            Tolerance("stages[1].coupler_length", 0.3e-3), Tolerance("stages[1].output_angle", np.radians(1.0))]
    tol = Toleranced(d, tuple(contacts), tols)
    P = tol.samples(50, 1)
    vals = tol.evaluate(P)
    st = d.transmission.stages
    for i, (l1, a1, b2, psi2) in enumerate(P):
        by_hand = Design(Finger(lengths=(l1, *d.finger.lengths[1:]), limits=d.finger.limits,
                                base_limits=d.finger.base_limits),
                         Linkage(stages=(dataclasses.replace(st[0], a=a1), dataclasses.replace(st[1], b=b2, psi=psi2))),
                         d.spring, d.torque)
        for c, con in enumerate(contacts):
            f = by_hand.contact_forces(con.k, con.theta)
            assert [vals[f"f{j + 1}[{c}]"][i] for j in range(3)] == pytest.approx(f, rel=1e-10)
        margin = by_hand.transmission.closure_margin(by_hand.finger, tol.grid).min()
        assert vals["assembly_margin"][i] == pytest.approx(margin, rel=1e-12, abs=1e-15)
