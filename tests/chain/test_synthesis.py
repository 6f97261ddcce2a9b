"""`synth design` for n-phalanx tendon fingers: the LP against a brute-force search, the closed form and the
enumeration; infeasible bounds (exit 1) and bad input (exit 2)."""
import json

import numpy as np
import pytest

from synth.analysis.chain import isotropic_radii, isotropy_error
from synth.model.chain import Chain, ChainDesign, ChainSprings, ChainTendon
from synth.model.errors import InputError
from synth.synthesis.chain import ChainRequirements, synthesize_chain
from synth.synthesis.problem import Fixed, Free, FromCatalogue
from tests.test_cli import ROOT, run

EXAMPLE = ROOT / "problems/three_phalanx_design.toml"


def test_lp_beats_a_brute_force_search():
    """The LP's verified design against an 81 × 81 grid of (r2, r3) evaluated with the model's forces: none of the
    grid's designs that meet the bounds is more isotropic, and the best is within the grid's resolution."""
    from synth.files.chain_file import load_chain_requirements

    req = load_chain_requirements(EXAMPLE)
    out = synthesize_chain(req)
    assert out.success and all(c.met for c in out.checks.values())
    r2 = np.linspace(0.001, 0.012, 81)
    r3 = np.linspace(0.0005, 0.012, 81)
    best = np.inf
    for a in r2:
        radii = np.column_stack([np.full(len(r3), 0.012), np.full(len(r3), a), r3])
        F = np.stack([ChainDesign(req.chain, ChainTendon(tuple(r)), req.springs, req.torque).contact_forces(k, th)
                      for k, th in req.targets for r in radii]).reshape(len(req.targets), len(r3), 3)
        ok = (F >= 1.0).all(axis=(0, 2)) & (F <= 10.0).all(axis=(0, 2))
        if ok.any():
            best = min(best, isotropy_error(F).max(axis=0)[ok].min())
    assert out.isotropy_error <= best + 1e-9
    assert out.isotropy_error >= best - 0.15  # the grid's step is 0.14 mm in r2 and r3


@pytest.mark.parametrize("base", [(0.0, 0.0), (0.05, -0.2)], ids=["springs 2..n", "and at joint 1"])
def test_one_target_without_bounds_is_the_closed_form(base):
    chain = Chain((0.045, 0.03, 0.022, 0.018))
    k, th = np.array([0.02, 0.015, 0.01, 0.008]), np.array([0.3, 0.5, 0.4, 0.3])
    springs = ChainSprings((0.002, 0.001, 0.001), (0.0, 0.0, 0.0), *base)
    req = ChainRequirements(chain, (Fixed(0.012),) + (Free(1e-4, 0.05),) * 3, springs, 0.3, ((k, th),))
    out = synthesize_chain(req)
    assert out.success and out.isotropy_error < 1e-9
    assert out.design.transmission.radii == pytest.approx(isotropic_radii(chain, k, th, 0.012, springs, 0.3), rel=1e-7)
    if base[0]:  # τ_1 = Ta − ks_1 (θ_1 − θ_10): other radii than without the joint-1 spring
        free = isotropic_radii(chain, k, th, 0.012, ChainSprings(springs.stiffness, springs.neutral_angle), 0.3)
        assert out.design.transmission.radii != pytest.approx(free, rel=1e-3)


def test_catalogue_enumeration_equals_a_loop_over_the_choices():
    from synth.files.chain_file import load_chain_requirements

    req = load_chain_requirements(EXAMPLE)
    vals = tuple(np.round(np.linspace(0.0008, 0.009, 12), 6))
    cat = FromCatalogue("t", tuple(f"P{i}" for i in range(12)), vals)
    req = ChainRequirements(req.chain, (req.radii[0], cat, cat), req.springs, req.torque, req.targets, 1.0, 10.0)
    out = synthesize_chain(req)
    best, arg = np.inf, None
    for i, a in enumerate(vals):
        for j, b in enumerate(vals):
            F = np.array([ChainDesign(req.chain, ChainTendon((0.012, a, b)), req.springs, req.torque).contact_forces(k, th)
                          for k, th in req.targets])
            if (F >= 1.0).all() and (F <= 10.0).all() and isotropy_error(F).max() < best:
                best, arg = isotropy_error(F).max(), (f"P{i}", f"P{j}")
    assert out.success and out.isotropy_error == pytest.approx(best, rel=1e-12)
    assert (out.parts["pulley_radii[1]"], out.parts["pulley_radii[2]"]) == arg
    lp = synthesize_chain(ChainRequirements(req.chain, (req.radii[0], Free(0.0008, 0.009), Free(0.0008, 0.009)),
                                            req.springs, req.torque, req.targets, 1.0, 10.0))
    assert lp.isotropy_error <= out.isotropy_error + 1e-12  # the relaxation bounds the catalogue's best


def test_infeasible_bound_exits_1_with_the_shortfall(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(EXAMPLE.read_text().replace('min = "1 N"', 'min = "3 N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 1 and not r["success"] and "forces.min" in r["message"] and "short by" in r["message"]
    best = float(r["message"].split("allow is ")[1].split(" N")[0])
    p.write_text(EXAMPLE.read_text().replace('min = "1 N"', f'min = "{best - 0.001} N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 0, err  # the reported best is achievable
    assert json.loads(out)["verification"]["requirements"]["forces.min"]["value"] >= best - 0.001 - 1e-9


@pytest.mark.parametrize("old,new,field", [
    ('pulley_radii = ["12 mm",', 'pulley_radii = [{ min = "5 mm", max = "12 mm" },', "parameters.pulley_radii[0]"),
    ('{ min = "0.5 mm", max = "12 mm" }]', '{ min = "0.5 mm", max = "12 mm" }, "1 mm"]', "parameters.pulley_radii"),
    ('type = "tendon"', 'type = "linkage"', "transmission.stages"),  # a cascade needs its stages
    ('{ min = "0.5 mm", max = "12 mm" }]', '{ catalogue = "gt2_pulleys" }]', "parameters.pulley_radii"),
    ('k = ["22 mm", "15 mm", "10 mm"]', 'k = ["22 mm", "15 mm"]', "targets[0].k"),
    ('max = "10 N"', 'max = "0.5 N"', "forces.min"),
    ('lengths = ["45 mm", "30 mm", "22 mm"]', 'lengths = ["45 mm", "30 mm", "22 mm"]\nlenghts = 1', "parameters.lenghts"),
])
def test_bad_requirements_exit_2(tmp_path, capsys, old, new, field):
    p = tmp_path / "r.toml"
    p.write_text(EXAMPLE.read_text().replace(old, new, 1))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and err.startswith(f"synth: error: {field}"), err


def test_design_text_and_json(capsys):
    rc, out, _ = run(capsys, "design", EXAMPLE)
    assert rc == 0 and "pulley radii 12 mm" in out and "met  forces.min" in out
    with pytest.raises(InputError):
        ChainRequirements(Chain((0.04, 0.03)), (Fixed(0.01), Free(0.001, 0.01)), None, 0.3, ())


def test_cascade_design_beats_random_search_and_holds_in_mujoco(capsys):
    """problems/three_phalanx_linkage_design.toml: the NLP's cascade is more isotropic than the best of 300 random
    designs in the same bounds (each checked with the analysis model, closing at both targets and meeting the
    bounds), and MuJoCo, driving the exported chain against probes, finds the same forces within 1e-4."""
    from synth.files.chain_file import load_chain_requirements
    from synth.model.chain import ChainDesign
    from synth.model.errors import SynthError

    path = ROOT / "problems/three_phalanx_linkage_design.toml"
    rc, out, err = run(capsys, "design", path, "--json")
    r = json.loads(out)
    assert rc == 0 and r["success"], err
    req = load_chain_requirements(path)
    lo = np.array([req.stages[i][0][j].lo for i, j in req.free()])
    hi = np.array([req.stages[i][0][j].hi for i, j in req.free()])
    rng = np.random.default_rng(1)
    best = np.inf
    for _ in range(300):
        try:
            d = ChainDesign(req.chain, req.linkage(rng.uniform(lo, hi)), None, req.torque)
            F = np.array([d.contact_forces(k, th) for k, th in req.targets])
        except SynthError:
            continue
        if (F >= 1.0).all():
            best = min(best, isotropy_error(F).max())
    assert r["verification"]["isotropy_error"] <= best
    pytest.importorskip("mujoco")
    from synth.model.chain import ChainLinkage
    from synth.model.transmissions import Linkage
    from synth.sim.chain import chain_contact_check

    st = r["design"]["stages"]
    d = ChainDesign(req.chain, ChainLinkage(tuple(Linkage(s["crank_length"], s["coupler_length"], s["output_length"],
                                                          s["output_angle"], s["assembly_mode"]) for s in st)),
                    None, req.torque)
    for (k, th), f in zip(req.targets, r["verification"]["forces"]):
        sim = chain_contact_check(d, k, th)
        assert sim.holds and sim.rel_diff < 1e-4 and list(sim.forces) == pytest.approx(f, rel=1e-12)


def test_cascade_bounds_that_cannot_be_met_exit_1(tmp_path, capsys, monkeypatch):
    from synth.synthesis import chain as synthesis

    monkeypatch.setattr(synthesis, "STARTS", 2)
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/three_phalanx_linkage_design.toml").read_text().replace('min = "1 N"', 'min = "50 N"'))
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 1 and not json.loads(out)["success"] and "force bound" in err


def test_a_designed_cascade_closes_over_the_joint_range(tmp_path, capsys, monkeypatch):
    """With [finger] limits the NLP keeps every stage closed over the joint range, and the design is verified on a
    fine grid. Independently, each loop of the cascade solved with brentq (tests/chain/test_model.py) closes on a
    grid of the range; limits no four-bar in the bounds can cover exit 1."""
    from synth.model.transmissions import Linkage
    from synth.model.transmissions.linkage import closure
    from synth.synthesis import chain as synthesis
    from tests.chain.test_model import crank_angle

    monkeypatch.setattr(synthesis, "STARTS", 2)
    text = (ROOT / "problems/three_phalanx_linkage_design.toml").read_text()
    p = tmp_path / "r.toml"
    p.write_text(text.replace("[parameters]", '[finger]\nlimits = [["0 deg", "100 deg"], ["-10 deg", "90 deg"]]\n\n'
                              "[parameters]"))
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0, err
    check = r["verification"]["requirements"]["closure.range"]
    assert check["met"] and check["value"] > 0
    st = tuple(Linkage(s["crank_length"], s["coupler_length"], s["output_length"], s["output_angle"],
                       s["assembly_mode"]) for s in r["design"]["stages"])
    L = r["design"]["lengths"]
    for t2 in np.radians(np.linspace(0, 100, 21)):
        for t3 in np.radians(np.linspace(-10, 90, 21)):
            assert np.isfinite(crank_angle(st, np.array([0.0, t2, t3]), L))  # brentq raises where a loop is open
    fixed = text.replace('crank_length = { min = "15 mm", max = "45 mm", start = "31 mm" }', 'crank_length = "15 mm"')
    fixed = fixed.replace('coupler_length = { min = "30 mm", max = "70 mm", start = "52 mm" }', 'coupler_length = "44 mm"')
    fixed = fixed.replace('output_angle = { min = "60 deg", max = "170 deg", start = "98 deg" }',
                          'output_angle = "165 deg"').replace('min = "1 N"', 'min = "0.01 N"')
    # stage 1 fixed: it closes over joint 2's 0..90 deg, not over -90..179 deg
    disc = [closure(np.radians(np.linspace(lo, hi, 200)), 0.05, 0.015, 0.044, 0.013, np.radians(165), -1.0).disc.min()
            for lo, hi in ((0, 90), (-90, 179))]
    assert disc[0] > 0 > disc[1]
    for joint2, rc_want in (('["0 deg", "90 deg"]', 0), ('["-90 deg", "179 deg"]', 1)):
        p.write_text(fixed.replace("[parameters]", f'[finger]\nlimits = [{joint2}, ["0 deg", "90 deg"]]\n\n[parameters]'))
        rc, out, err = run(capsys, "design", p, "--json")
        assert rc == rc_want and (rc == 0 or "joint range" in err), err


def _small_catalogue_design(tmp_path, capsys, monkeypatch):
    """`synth design --json` on the catalogue example narrowed to 5·3·2·4 = 120 choices (2 starts): its JSON and
    requirements."""
    from synth.files.chain_file import load_chain_requirements
    from synth.synthesis import chain as synthesis

    text = (ROOT / "problems/three_phalanx_catalogue_design.toml").read_text()
    p = tmp_path / "r.toml"
    p.write_text(text.replace('min = "15 mm", max = "45 mm"', 'min = "16 mm", max = "25 mm"')
                 .replace('min = "30 mm", max = "70 mm"', 'min = "40 mm", max = "50 mm"')
                 .replace('min = "10 mm", max = "35 mm"', 'min = "28 mm", max = "32 mm"')
                 .replace('min = "15 mm", max = "50 mm"', 'min = "20 mm", max = "30 mm"'))
    monkeypatch.setattr(synthesis, "STARTS", 2)
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0 and r["success"], err
    return r, load_chain_requirements(p)


def test_catalogue_cascade_picks_verified_parts(tmp_path, capsys, monkeypatch):
    """Catalogue lengths in a cascade: every picked length is a part of its catalogue (R20, within its min and max),
    named in the output, and the design meets every requirement by the analysis."""
    from synth.exports.report import chain_design_summary
    from synth.synthesis import chain as synthesis

    r, req = _small_catalogue_design(tmp_path, capsys, monkeypatch)
    free = req.free()
    for m in synthesis._CascadeNLP(req).catalogued():
        i, j = free[m]
        sp = req.spec(i, j)
        v = r["design"]["stages"][i][synthesis.STAGE_NAMES[j]]
        assert v in sp.values and r["parts"][f"transmission.stages[{i}].{synthesis.STAGE_NAMES[j]}"] == \
            sp.parts[sp.values.index(v)]
    assert len(r["parts"]) == 4 and all(c["met"] for c in r["verification"]["requirements"].values())
    assert "parts   stages[0].crank_length R20-" in chain_design_summary(r)


@pytest.mark.slow
def test_catalogue_cascade_branch_and_bound_equals_every_choice(tmp_path, capsys, monkeypatch):
    """The branch and bound's pick is at least as good as the best of every choice of parts, each solved as its
    leaves are (ψ continuous, from the same continuous optimum, the box's middle and random points), so its pruning
    lost nothing."""
    import itertools

    from synth.synthesis import chain as synthesis

    r, req = _small_catalogue_design(tmp_path, capsys, monkeypatch)
    nlp = synthesis._CascadeNLP(req)
    cats, free = nlp.catalogued(), req.free()
    values = [req.spec(*free[m]).values for m in cats]
    assert 100 <= np.prod([len(v) for v in values]) <= 200
    x_cont = synthesis._starts(nlp, verify=False)[1][1]
    best = np.inf
    for combo in itertools.product(*values):
        lo, hi = nlp.lo.copy(), nlp.hi.copy()
        lo[cats], hi[cats] = combo, combo
        res = nlp.verified(nlp.solve_box(lo, hi, [x_cont])[1])
        if res is not None:
            best = min(best, res[2])
    assert np.isfinite(best)
    assert r["verification"]["isotropy_error"] <= best + 1e-9  # its leaves also start from their parent's solution


def test_a_catalogue_angle_exits_2(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/three_phalanx_catalogue_design.toml").read_text().replace(
        'output_angle = { min = "60 deg", max = "170 deg", start = "98 deg" }', 'output_angle = { catalogue = "r20_lengths" }'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "r20_lengths" in err and "has no angle column" in err, err


def test_design_out_writes_a_finger_file_that_reads_back(tmp_path, capsys):
    """`synth design --out DIR --simulate` on an n-phalanx requirements file: design.toml is an n-phalanx finger file
    whose analysis gives the verified forces at the targets (written to 12 digits), and MuJoCo agrees at each."""
    for name in ("three_phalanx_design.toml",):  # a cascade's file: test_a_finger_file_written_reads_back_...
        rc, out, err = run(capsys, "design", ROOT / "problems" / name, "--out", tmp_path / name, "--simulate",
                           "--json")
        r = json.loads(out)
        assert rc == 0 and r["simulation"]["agrees"], err
        assert json.loads((tmp_path / name / "design.json").read_text())["verification"] == r["verification"]
        rc, out, err = run(capsys, "analyze", tmp_path / name / "design.toml", "--json")
        assert rc == 0, err
        a = json.loads(out)
        for c, f in zip(a["contacts"], r["verification"]["forces"], strict=True):
            assert c["forces"] == pytest.approx(f, rel=1e-9)


def test_a_radius_at_its_bound_is_named_and_widening_it_helps():
    chain = Chain((0.045, 0.03, 0.022))
    k, th = np.array([0.022, 0.015, 0.01]), np.radians([0.0, 40.0, 30.0])
    r3 = isotropic_radii(chain, k, th, 0.012, None, 0.3)[2]
    tight = ChainRequirements(chain, (Fixed(0.012), Free(1e-4, 0.05), Free(1.5 * r3, 0.05)), None, 0.3, ((k, th),))
    out = synthesize_chain(tight)
    assert out.success and [b["parameter"] for b in out.to_dict()["active_bounds"]] == ["parameters.pulley_radii[2]"]
    assert out.to_dict()["active_bounds"][0]["bound"] == "min"
    wide = synthesize_chain(ChainRequirements(chain, (Fixed(0.012), Free(1e-4, 0.05), Free(1e-4, 0.05)), None, 0.3,
                                              ((k, th),)))
    assert wide.isotropy_error < out.isotropy_error - 1e-3 and not wide.to_dict()["active_bounds"]
