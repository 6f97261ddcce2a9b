"""`synth design` for fingers of n phalanges, through the one Requirements and its solvers: a tendon's LP against
a brute-force search, the closed form and the enumeration; a cascade's NLP against a random search, over the joint
range, and its catalogue branch and bound against every choice; infeasible bounds (exit 1) and bad input (exit 2)."""
import json

import numpy as np
import pytest

from synth import Design, Finger, Spring, Tendon
from synth.analysis.isotropy import isotropic_radii, isotropy_error
from synth.files.requirements_file import load_requirements
from synth.model.errors import InputError
from synth.model.finger import Contact
from synth.model.transmissions import FourBar
from synth.synthesis.requirements import Fixed, Free, FromCatalogue, Requirements
from synth.synthesis.synthesize import synthesize
from tests.test_cli import ROOT, run

EXAMPLE = ROOT / "problems/three_phalanx_design.toml"


def tendon_req(lengths, radii, spring=None, torque=0.3, targets=(), fmin=None, fmax=None):
    """A tendon finger's requirements: fixed lengths, radius specs, fixed springs."""
    sp = spring or Spring(stiffness=(0.0,) * (len(lengths) - 1))
    params = {f"lengths[{i}]": Fixed(x) for i, x in enumerate(lengths)}
    params |= {f"pulley_radii[{i}]": s for i, s in enumerate(radii)}
    params |= {f"spring_stiffness[{j}]": Fixed(k) for j, k in enumerate(sp.stiffness)}
    params |= {f"spring_neutral_angle[{j}]": Fixed(t) for j, t in enumerate(sp.neutral_angle)}
    params |= {"joint1.spring_stiffness": Fixed(sp.base_stiffness),
               "joint1.spring_neutral_angle": Fixed(sp.base_neutral_angle), "actuation_torque": Fixed(torque)}
    return Requirements("tendon", params, tuple(targets), force_min=fmin, force_max=fmax, objective="best_isotropy")


def forces(req, design, targets=None):
    """The model's forces at each target of ``req`` (contact situations)."""
    return np.array([design.contact_forces(t.k, t.theta) for t in (targets or req.targets)])


def test_lp_beats_a_brute_force_search():
    """The LP's verified design against an 81 × 81 grid of (r2, r3) evaluated with the model's forces: none of the
    grid's designs that meet the bounds is more isotropic, and the best is within the grid's resolution."""
    req = load_requirements(EXAMPLE)
    out = synthesize(req)
    assert out.success and "LP" in out.result.solver and out.verification.ok
    d0 = req.design(out.result.x)
    r2 = np.linspace(0.001, 0.012, 81)
    r3 = np.linspace(0.0005, 0.012, 81)
    best = np.inf
    for a in r2:
        F = np.stack([forces(req, Design(d0.finger, Tendon(radii=(0.012, a, b)), d0.spring, d0.torque)) for b in r3])
        ok = (F >= 1.0).all(axis=(1, 2)) & (F <= 10.0).all(axis=(1, 2))
        if ok.any():
            best = min(best, isotropy_error(F).max(axis=1)[ok].min())
    assert out.verification.isotropy_error <= best + 1e-9
    assert out.verification.isotropy_error >= best - 0.15  # the grid's step is 0.14 mm in r2 and r3


@pytest.mark.parametrize("base", [(0.0, 0.0), (0.05, -0.2)], ids=["springs 2..n", "and at joint 1"])
def test_one_target_without_bounds_is_the_closed_form(base):
    L = (0.045, 0.03, 0.022, 0.018)
    k, th = (0.02, 0.015, 0.01, 0.008), (0.3, 0.5, 0.4, 0.3)
    sp = Spring(stiffness=(0.002, 0.001, 0.001), neutral_angle=(0.0, 0.0, 0.0), base_stiffness=base[0],
                base_neutral_angle=base[1])
    req = tendon_req(L, (Fixed(0.012),) + (Free(1e-4, 0.05),) * 3, sp, targets=(Contact(k=k, theta=th),))
    out = synthesize(req)
    assert out.success and out.verification.isotropy_error < 1e-9
    radii = req.design(out.result.x).transmission.radii
    assert radii == pytest.approx(isotropic_radii(Finger(lengths=L), k, th, 0.012, sp, 0.3), rel=1e-7)
    if base[0]:  # τ_1 = Ta − ks_1 (θ_1 − θ_10): other radii than without the joint-1 spring
        free = isotropic_radii(Finger(lengths=L), k, th, 0.012, Spring(stiffness=sp.stiffness), 0.3)
        assert radii != pytest.approx(free, rel=1e-3)


def test_exact_isotropy_for_n_phalanges_is_the_closed_form():
    """objective isotropy (every force equal) with one target: the closed-form radii, found as exact equalities."""
    L, k, th = (0.045, 0.03, 0.022), (0.022, 0.015, 0.01), (0.0, 0.7, 0.5)
    req = tendon_req(L, (Fixed(0.012), Free(1e-4, 0.05), Free(1e-4, 0.05)), targets=(Contact(k=k, theta=th),))
    req = Requirements("tendon", req.params, req.targets, objective="isotropy")
    out = synthesize(req)
    assert out.success and out.verification.isotropy_exact
    assert req.design(out.result.x).transmission.radii == pytest.approx(
        isotropic_radii(Finger(lengths=L), k, th, 0.012), rel=1e-7)


def test_catalogue_enumeration_equals_a_loop_over_the_choices():
    base = load_requirements(EXAMPLE)
    vals = tuple(np.round(np.linspace(0.0008, 0.009, 12), 6))
    cat = FromCatalogue("t", tuple(f"P{i}" for i in range(12)), vals)
    req = Requirements("tendon", base.params | {"pulley_radii[1]": cat, "pulley_radii[2]": cat}, base.targets,
                       force_min=1.0, force_max=10.0, objective="best_isotropy", limits=base.limits)
    out = synthesize(req)
    d0 = base.design(base.bounds()[0])
    best, arg = np.inf, None
    for i, a in enumerate(vals):
        for j, b in enumerate(vals):
            F = forces(req, Design(d0.finger, Tendon(radii=(0.012, a, b)), d0.spring, d0.torque))
            if (F >= 1.0).all() and (F <= 10.0).all() and isotropy_error(F).max() < best:
                best, arg = isotropy_error(F).max(), (f"P{i}", f"P{j}")
    assert out.success and out.verification.isotropy_error == pytest.approx(best, rel=1e-12)
    assert (out.catalogue.chosen.parts["pulley_radii[1]"], out.catalogue.chosen.parts["pulley_radii[2]"]) == arg
    assert out.catalogue.method == "enumeration"
    lp = synthesize(Requirements("tendon", base.params | {"pulley_radii[1]": Free(0.0008, 0.009),
                                                          "pulley_radii[2]": Free(0.0008, 0.009)}, base.targets,
                                 force_min=1.0, force_max=10.0, objective="best_isotropy", limits=base.limits))
    assert lp.verification.isotropy_error <= out.verification.isotropy_error + 1e-12  # the relaxation bounds it


def test_infeasible_bound_exits_1_with_the_shortfall(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(EXAMPLE.read_text().replace('min = "1 N"', 'min = "3 N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 1 and not r["success"] and r["message"].startswith("forces.min") and "best achievable" in r["message"]
    best = float(r["message"].split("smallest force is ")[1].split(" N")[0])
    p.write_text(EXAMPLE.read_text().replace('min = "1 N"', f'min = "{best - 0.001} N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 0, err  # the reported best is achievable
    assert json.loads(out)["requirements"]["forces.min"]["value"] >= best - 0.001 - 1e-9


@pytest.mark.parametrize("old,new,field", [
    ('pulley_radii = ["12 mm",', 'pulley_radii = [{ min = "5 mm", max = "12 mm" },', "parameters.pulley_radii[0]"),
    ('{ min = "0.5 mm", max = "12 mm" }]', '{ min = "0.5 mm", max = "12 mm" }, "1 mm"]', "parameters.pulley_radii"),
    ('type = "tendon"', 'type = "linkage"', "transmission.stages"),  # a cascade needs its stages
    ('k = ["22 mm", "15 mm", "10 mm"]', 'k = ["22 mm", "15 mm"]', "targets[0].k"),
    ('max = "10 N"', 'max = "0.5 N"', "forces.min"),
    ('min = "1 N"', 'min = "-5 N"', "forces.min"),
    ('lengths = ["45 mm", "30 mm", "22 mm"]', 'lengths = ["45 mm", "30 mm", "22 mm"]\nlenghts = 1', "parameters.lenghts"),
])
def test_bad_requirements_exit_2(tmp_path, capsys, old, new, field):
    p = tmp_path / "r.toml"
    text = EXAMPLE.read_text()
    assert old in text
    p.write_text(text.replace(old, new, 1))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and err.startswith(f"synth: error: {field}"), err


def test_what_n_phalanges_do_not_have_is_refused_with_the_reason():
    base = load_requirements(EXAMPLE)
    for kw, field in (({"closing_ejection_free": True}, "stability.closing_ejection_free"),
                      ({"objective": "max_mu_star"}, "objective.type")):
        with pytest.raises(InputError, match=field) as e:
            Requirements("tendon", base.params, base.targets, **kw)
        assert "n - 1 joints" in str(e.value)


def test_design_text_and_json(capsys):
    rc, out, _ = run(capsys, "design", EXAMPLE)
    assert rc == 0 and "tendon   pulley radii r = 12 mm" in out and "[ok ] forces.min" in out
    with pytest.raises(InputError):
        tendon_req((0.04, 0.03), (Fixed(0.01), Free(0.001, 0.01)))  # no targets


def test_cascade_design_beats_random_search_and_holds_in_mujoco(capsys, tmp_path):
    """problems/three_phalanx_linkage_design.toml: the NLP's cascade is more isotropic than the best of 300 random
    designs in the same bounds (each checked with the analysis model, closing at both targets and meeting the
    bounds), and MuJoCo, driving the exported chain against probes, finds the same forces within 1e-4."""
    from synth.model.errors import SynthError

    path = ROOT / "problems/three_phalanx_linkage_design.toml"
    rc, out, err = run(capsys, "design", path, "--json", "--out", tmp_path / "d")
    r = json.loads(out)
    assert rc == 0 and r["success"], err
    req = load_requirements(path)
    lo, hi = req.bounds()
    rng = np.random.default_rng(1)
    best = np.inf
    for _ in range(300):
        try:
            F = forces(req, req.design(rng.uniform(lo, hi)))
        except SynthError:
            continue
        if (F >= 1.0).all():
            best = min(best, isotropy_error(F).max())
    assert r["verification"]["isotropy_error"] <= best
    pytest.importorskip("mujoco")
    rc, out, err = run(capsys, "simulate", tmp_path / "d" / "design.toml", "--json")
    sim = json.loads(out)
    assert rc == 0 and sim["agrees"], err
    for c, t in zip(sim["contacts"], r["verification"]["targets"], strict=True):
        assert c["rel_diff"] < 1e-4 and c["forces"] == pytest.approx(t["forces"], rel=1e-9)


@pytest.mark.slow  # 25-60 s on 2 cores: keeps the default run under 5 minutes
def test_cascade_bounds_that_cannot_be_met_exit_1(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/three_phalanx_linkage_design.toml").read_text().replace('min = "1 N"', 'min = "50 N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 1 and not json.loads(out)["success"] and "forces.min" in err, err


@pytest.mark.slow  # 7-14 s: keeps the default run under 5 minutes
def test_a_designed_cascade_closes_over_the_joint_range(tmp_path, capsys):
    """With [finger] limits the NLP keeps every stage closed over the joint range, and the design is verified on a
    fine grid. Independently, each loop of the cascade solved with brentq (tests/chain/test_model.py) closes on a
    grid of the range; limits no four-bar in the bounds can cover exit 1."""
    from synth.model.transmissions.linkage import closure
    from tests.chain.test_model import crank_angle

    text = (ROOT / "problems/three_phalanx_linkage_design.toml").read_text()
    p = tmp_path / "r.toml"
    p.write_text(text.replace("[parameters]", '[finger]\nlimits = [["0 deg", "100 deg"], ["-10 deg", "90 deg"]]\n\n'
                              "[parameters]"))
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0, err
    check = r["requirements"]["linkage.assembly"]
    assert check["met"] and check["value"] > 0
    st = tuple(FourBar(s["crank_length"], s["coupler_length"], s["output_length"], s["output_angle"],
                       s["assembly_mode"]) for s in r["design"]["stages"])
    L = r["design"]["lengths"]
    for t2 in np.radians(np.linspace(0, 100, 21)):
        for t3 in np.radians(np.linspace(-10, 90, 21)):
            assert np.isfinite(crank_angle(st, np.array([0.0, t2, t3]), L))  # brentq raises where a loop is open
    fixed = text.replace('crank_length = { min = "15 mm", max = "45 mm", start = "31 mm" }', 'crank_length = "15 mm"')
    fixed = fixed.replace('coupler_length = { min = "30 mm", max = "70 mm", start = "52 mm" }', 'coupler_length = "44 mm"')
    fixed = fixed.replace('output_angle = { min = "60 deg", max = "170 deg", start = "98 deg" }',
                          'output_angle = "165 deg"').replace('min = "1 N"', 'min = "0.01 N"')
    fixed += "\n[closing]\ndrive = false\n"  # this stage 1 has a dead point: the test is about closure alone
    # stage 1 fixed: it closes over joint 2's 0..90 deg, not over -90..179 deg
    disc = [closure(np.radians(np.linspace(lo, hi, 200)), 0.05, 0.015, 0.044, 0.013, np.radians(165), -1.0).disc.min()
            for lo, hi in ((0, 90), (-90, 179))]
    assert disc[0] > 0 > disc[1]
    for joint2, rc_want in (('["0 deg", "90 deg"]', 0), ('["-90 deg", "179 deg"]', 1)):
        p.write_text(fixed.replace("[parameters]", f'[finger]\nlimits = [{joint2}, ["0 deg", "90 deg"]]\n\n[parameters]'))
        rc, out, err = run(capsys, "design", p, "--json")
        assert rc == rc_want and (rc == 0 or "linkage.assembly" in err), err


def _small_catalogue_requirements(tmp_path):
    """The catalogue example narrowed to 5·3·2·4 = 120 choices."""
    text = (ROOT / "problems/three_phalanx_catalogue_design.toml").read_text()
    p = tmp_path / "r.toml"
    p.write_text(text.replace('min = "15 mm", max = "45 mm"', 'min = "16 mm", max = "25 mm"')
                 .replace('min = "30 mm", max = "70 mm"', 'min = "40 mm", max = "50 mm"')
                 .replace('min = "10 mm", max = "35 mm"', 'min = "28 mm", max = "32 mm"')
                 .replace('min = "15 mm", max = "50 mm"', 'min = "20 mm", max = "30 mm"'))
    return p


@pytest.mark.slow  # 25-60 s on 2 cores: keeps the default run under 5 minutes
def test_catalogue_cascade_picks_verified_parts(tmp_path, capsys):
    """Catalogue lengths in a cascade: every picked length is a part of its catalogue (R20, within its min and max),
    named in the output, and the design meets every requirement by the analysis."""
    p = _small_catalogue_requirements(tmp_path)
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0 and r["success"], err
    req = load_requirements(p)
    parts = r["catalogue"]["parts"]
    assert len(parts) == 4
    for name in req.catalogue_names():
        spec = req.params[name]
        i, key = int(name[7]), name.split(".")[1]
        v = r["design"]["stages"][i][key]
        assert v in spec.values and parts[name] == spec.parts[spec.values.index(v)]
    assert all(c["met"] for c in r["requirements"].values())
    rc, text, _ = run(capsys, "design", p)
    assert "stages[0].crank_length = R20-" in text


@pytest.mark.slow
def test_catalogue_cascade_branch_and_bound_equals_every_choice(tmp_path):
    """The branch and bound's pick is at least as good as the best of every choice of parts, each solved as its
    leaves are (ψ continuous, from the same continuous optimum), so its pruning lost nothing."""
    from synth.synthesis.solvers import catalogue as cat

    req = load_requirements(_small_catalogue_requirements(tmp_path))
    relaxed = Requirements("linkage", req.relaxed().params, req.targets, req.modes, force_min=req.force_min,
                           objective="best_isotropy")
    x_cont = synthesize(relaxed).result.x
    bb, every = cat.branch_and_bound(req, x_cont), cat.enumerate_all(req, x_cont)
    assert 100 <= every.leaves <= 200 and every.best is not None and bb.nodes < every.leaves
    assert bb.best.value <= every.best.value + 1e-9 and bb.best.parts == every.best.parts


def test_a_catalogue_angle_exits_2(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/three_phalanx_catalogue_design.toml").read_text().replace(
        'output_angle = { min = "60 deg", max = "170 deg", start = "98 deg" }', 'output_angle = { catalogue = "r20_lengths" }'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "r20_lengths" in err and "has no angle column" in err, err


def test_design_out_writes_a_finger_file_that_reads_back(tmp_path, capsys):
    """`synth design --out DIR` on an n-phalanx requirements file: design.toml is an n-phalanx finger file whose
    analysis gives the verified forces at the targets (written to 12 digits)."""
    rc, out, err = run(capsys, "design", EXAMPLE, "--out", tmp_path / "d", "--json")
    r = json.loads(out)
    assert rc == 0, err
    assert json.loads((tmp_path / "d" / "design.json").read_text())["verification"] == r["verification"]
    rc, out, err = run(capsys, "analyze", tmp_path / "d" / "design.toml", "--json")
    assert rc == 0, err
    a = json.loads(out)
    for c, t in zip(a["contacts"], r["verification"]["targets"], strict=True):
        assert c["forces"] == pytest.approx(t["forces"], rel=1e-9)


def test_a_radius_at_its_bound_is_named_and_widening_it_helps():
    L, k, th = (0.045, 0.03, 0.022), (0.022, 0.015, 0.01), tuple(np.radians([0.0, 40.0, 30.0]))
    r3 = isotropic_radii(Finger(lengths=L), k, th, 0.012, None, 0.3)[2]
    tight = tendon_req(L, (Fixed(0.012), Free(1e-4, 0.05), Free(1.5 * r3, 0.05)), targets=(Contact(k=k, theta=th),))
    out = synthesize(tight)
    assert out.success and [b.parameter for b in tight.at_bounds(out.result.x)] == ["pulley_radii[2]"]
    assert tight.at_bounds(out.result.x)[0].bound == "min"
    wide_req = tendon_req(L, (Fixed(0.012), Free(1e-4, 0.05), Free(1e-4, 0.05)), targets=(Contact(k=k, theta=th),))
    wide = synthesize(wide_req)
    assert wide.verification.isotropy_error < out.verification.isotropy_error - 1e-3
    assert not wide_req.at_bounds(wide.result.x)


@pytest.mark.parametrize("spec,ok", [('{ same_as = "lengths[1]" }', True), ('{ same_as = "lengths[2]" }', False),
                                     ('{ same_as = "lengths[7]" }', False)])
def test_a_tied_length_is_designed_with_its_twin_or_refused_by_name(tmp_path, capsys, spec, ok):
    """lengths[2] = { same_as = "lengths[1]" } gives l3 = l2 = 30 mm in the design (its targets checked on it); a tie
    to itself or to no parameter exits 2 naming the field, not a traceback."""
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/three_phalanx_design.toml").read_text()
                 .replace('lengths = ["45 mm", "30 mm", "22 mm"]', f'lengths = ["45 mm", "30 mm", {spec}]'))
    rc, out, err = run(capsys, "design", p, "--json")
    if not ok:
        assert rc == 2 and "parameters.lengths[2]" in err and err.count("\n") == 1
        return
    js = json.loads(out)
    assert rc == 0 and js["design"]["lengths"] == pytest.approx([0.045, 0.030, 0.030])
    for t in js["verification"]["targets"]:
        assert all(0 < k <= L for k, L in zip(t["k"], js["design"]["lengths"]))
