import dataclasses
import json
import math
import re

import pytest

from synth.files.requirements_file import load_requirements
from synth.synthesis.requirements import Fixed
from synth.synthesis.synthesize import synthesize
from tests.test_cli import REQUIREMENTS, ROOT, run

EXPECT = {"design_infeasible.toml": 1}
COMPARE = {">=": lambda a, b: a >= b, ">": lambda a, b: a > b, "<=": lambda a, b: a <= b, "<": lambda a, b: a < b,
           "==": lambda a, b: a == b}


def no_empty_blocks(obj, where="result"):
    if isinstance(obj, dict):
        assert obj, f"{where} is an empty block"
        for k, v in obj.items():
            no_empty_blocks(v, f"{where}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            no_empty_blocks(v, f"{where}[{i}]")


def check_requirements_schema(reqs: dict):
    """Each requirement: value and required are numbers (SI) with a unit, the comparison apart, and
    `met` is that comparison (to a relative 1e-9) for every hard one with a value."""
    for name, q in reqs.items():
        assert isinstance(q["met"], bool), name
        if "comparison" not in q:
            assert not q["met"] and q.get("message"), name  # e.g. an unbuildable design
            continue
        assert q["comparison"] in COMPARE and q["unit"] in ("", "N", "m", "rad", "N*m"), name
        assert isinstance(q["required"], float), name
        assert q["value"] is None or isinstance(q["value"], float), name
        if q.get("hard", True) and q["value"] is not None:
            v, r = q["value"], q["required"]
            tol = 1e-9 * max(abs(r), 1.0)
            assert q["met"] == (COMPARE[q["comparison"]](v, r) or (q["comparison"] != "==" and abs(v - r) <= tol
                                                                   and "=" in q["comparison"])), name


@pytest.mark.parametrize("path", REQUIREMENTS, ids=lambda p: p.name)
def test_golden_design(path, tmp_path, capsys):
    rc, out, err = run(capsys, "design", path, "--json", "--out", tmp_path)
    res = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert rc == EXPECT.get(path.name, 0), err
    assert res["success"] == (rc == 0)
    assert json.loads((tmp_path / "design.json").read_text()) == res
    no_empty_blocks(res)
    check_requirements_schema(res["requirements"])
    if rc == 0:
        # eq. (2) by an independent solve of Jᵀ f = τ at each target, and the file's force bounds
        from synth.files.finger_file import load_analysis
        from tests.test_cli import forces_by_jacobian

        d = load_analysis(tmp_path / "design.toml").design
        req = load_requirements(path)
        for t in res["verification"]["targets"]:
            f1, f2 = forces_by_jacobian(d, t["k1"], t["k2"], t["theta2"])
            # abs: a force at the floor (8e-6 N) keeps only ~1e-6 of its digits through design.toml's 12
            assert t["f1"] == pytest.approx(f1, rel=1e-9, abs=1e-9) and t["f2"] == pytest.approx(f2, rel=1e-9, abs=1e-9)
            assert min(f1, f2) >= (req.force_min or 0.0) - 1e-9
            assert req.force_max is None or max(f1, f2) <= req.force_max + 1e-9
        # the design file is accepted as it is, and gives the same forces at the targets
        rc2, out2, err2 = run(capsys, "analyze", tmp_path / "design.toml", "--json")
        assert rc2 == 0, err2
        for c, t in zip(json.loads(out2)["contacts"], res["verification"]["targets"]):
            assert c["f1"] == pytest.approx(t["f1"], rel=1e-9, abs=1e-9) and c["f2"] == pytest.approx(t["f2"], rel=1e-9, abs=1e-9)
    else:
        assert "forces.min" in err and "best achievable" in err and err.count("\n") == 1


def test_iop_examples_are_exact(capsys):
    for name, solver in (("design_tendon_iop.toml", "closed-form eq. (6)"),
                         ("design_linkage_iop.toml", "closed-form eq. (9)")):
        res = json.loads(run(capsys, "design", ROOT / "problems" / name, "--json")[1])
        assert res["solver"].startswith(solver)
        t = res["verification"]["targets"][0]
        assert t["f1"] == pytest.approx(t["f2"], rel=1e-10)
    res = json.loads(run(capsys, "design", ROOT / "problems/design_tendon_iop.toml", "--json")[1])
    d = res["design"]
    a = d["pulley_ratio"]
    assert d["distal_length"] > a * d["proximal_length"] / (1 - a)  # the two-step rule


def test_exact_isotropy_out_of_bounds_falls_back(tmp_path, capsys):
    text = (ROOT / "problems/design_tendon_iop.toml").read_text().replace("max = 0.95", "max = 0.21")
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, out, _ = run(capsys, "design", p, "--json")
    res = json.loads(out)
    assert rc == 0 and res["isotropy"]["exact"] is False
    assert "pulley_ratio at its upper bound" in res["isotropy"]["reason"]
    assert res["requirements"]["objective.isotropy"]["met"] is False
    assert res["verification"]["mu_star"] >= 0.99


BASE = (ROOT / "problems/design_linkage_iop.toml").read_text()
BAD = [
    ('crank_length = { min = "5 mm", max = "200 mm" }', 'crank_length = { min = "50 mm", max = "20 mm" }',
     "parameters.crank_length.min"),
    ('output_length = "10 mm"', 'output_length = "0 mm"', "parameters.output_length"),
    ('output_length = "10 mm"', 'output_lenght = "10 mm"', "parameters.output_lenght"),
    ('output_length = "10 mm"', 'output_length = "10 deg"', "parameters.output_length"),
    ('output_angle = "90 deg"', 'output_angle = "90"', "parameters.output_angle"),
    ('coupler_length = { same_as = "crank_length" }', 'coupler_length = { same_as = "crank" }',
     "parameters.coupler_length.same_as"),
    ('coupler_length = { same_as = "crank_length" }', 'coupler_length = { same_as = "output_angle" }',
     "parameters.coupler_length.same_as"),
    ('output_length = "10 mm"', 'output_length = "10 mm"\nproximal_pulley_radius = "5 mm"',
     "parameters.proximal_pulley_radius"),
    ('k2 = "17 mm"', 'k2 = "70 mm"', "targets[0].k2"),
    ('theta2 = "30 deg"', 'theta2 = "120 deg"', "targets[0].theta2"),
    ('theta2_max = "90 deg"', 'theta2_max = "-10 deg"', "finger.theta2_min"),
    ('type = "isotropy"', 'type = "exact"', "objective.type"),
    ('assembly_mode = "right"', 'assembly_mode = "up"', "transmission.assembly_mode"),
    ('[[targets]]\nk1 = "25 mm"\nk2 = "17 mm"\ntheta2 = "30 deg"',
     '[[targets]]\ndiameter = "20 mm"\ncenter = ["70 mm", "20 mm"]', "targets[0]"),
    ('[[targets]]\nk1 = "25 mm"\nk2 = "17 mm"\ntheta2 = "30 deg"',
     '[[targets]]\ndiameter = "20 mm"\ncenter = ["5 mm", "5 mm"]', "targets[0].center"),
    ('[[targets]]\nk1 = "25 mm"\nk2 = "17 mm"\ntheta2 = "30 deg"',
     '[palm]\nheight = "10 mm"\n[[targets]]\ndiameter = "20 mm"\ncenter = ["30 mm", "15 mm"]', "targets[0].center"),
    ('[[targets]]\nk1 = "25 mm"\nk2 = "17 mm"\ntheta2 = "30 deg"',
     '[[targets]]\ndiameter = "100 mm"\ncenter = ["10 mm", "51 mm"]', "targets[0]"),
    ('[objective]', '[forces]\nmin = "5 N"\nmax = "2 N"\n[objective]', "forces.min"),
    ('[objective]', '[stability]\nmin_mu_star = 1.5\n[objective]', "stability.min_mu_star"),
]


@pytest.mark.parametrize("old,new,field", BAD, ids=[b[2] for b in BAD])
def test_bad_requirements_exit_2(tmp_path, capsys, old, new, field):
    assert old in BASE
    p = tmp_path / "r.toml"
    p.write_text(BASE.replace(old, new, 1))
    rc, out, err = run(capsys, "design", p)
    assert rc == 2 and out == "" and err.count("\n") == 1 and field in err, err


def test_returned_designs_are_isotropic_linkages(tmp_path):
    """For 15 seeded targets of the linkage IOP (a = b, ψ = π/2), every design synth returns makes
    f1 = f2 at its target by an independent solve of Jᵀ f = τ (R from h of eq. 4); most succeed."""
    import math

    import numpy as np

    from tests.test_cli import forces_by_jacobian

    rng = np.random.default_rng(5)
    ok = 0
    for _ in range(15):
        k1, k2, th = rng.uniform(8, 45), rng.uniform(6, 33), rng.uniform(5, 85)
        text = BASE.replace('k1 = "25 mm"', f'k1 = "{k1} mm"').replace('k2 = "17 mm"', f'k2 = "{k2} mm"') \
            .replace('theta2 = "30 deg"', f'theta2 = "{th} deg"')
        p = tmp_path / "r.toml"
        p.write_text(text)
        out = synthesize(load_requirements(p))
        if out.success:
            d = out.req.design(out.result.x)
            assert d.transmission.a == d.transmission.b and d.transmission.psi == pytest.approx(math.pi / 2)
            f1, f2 = forces_by_jacobian(d, k1 * 1e-3, k2 * 1e-3, math.radians(th))
            assert min(f1, f2) > 0 and abs(f1 - f2) == pytest.approx(out.verification.isotropy_error, abs=1e-9)
            ok += out.isotropy.exact  # exact: f1 = f2; else the reported best error is the true one
            if out.isotropy.exact:
                assert f1 == pytest.approx(f2, rel=1e-7)
    assert ok >= 5


def test_max_mu_star_beats_a_brute_force_grid(tmp_path):
    """The surrogate optimum, re-checked with the exact μ*, is at least as good as a 15×15 grid search."""
    import numpy as np

    from synth.analysis.stability import mu_star

    text = (ROOT / "problems/design_tendon_iop.toml").read_text().replace('type = "isotropy"', 'type = "max_mu_star"') \
        .replace('theta2_min = "0 deg"', 'theta2_min = "-180 deg"').replace('theta2_max = "90 deg"',
                                                                          'theta2_max = "180 deg"')
    p = tmp_path / "r.toml"
    p.write_text(text)
    req = load_requirements(p)
    out = synthesize(req)
    assert out.success
    lo, hi = req.bounds()
    best = 0.0
    for u in np.linspace(0, 1, 15):
        for w in np.linspace(0, 1, 15):
            x = lo + (hi - lo) * np.array([u, w])
            if verify_ok(req, x):
                best = max(best, mu_star(req.design(x), 60).mu_star)
    assert out.verification.mu_star >= best - 0.01


def verify_ok(req, x):
    from synth.synthesis.verify import verify

    return verify(req, x).ok


@pytest.mark.slow
def test_min_mu_star_is_met_by_the_exact_mu_star(tmp_path, capsys):
    """A tendon finger over the full circle, μ* ≥ 0.4 required (the paper's Fig. 7 reaches ~0.46)."""
    from synth.analysis.stability import mu_star

    text = (ROOT / "problems/design_tendon_iop.toml").read_text() \
        .replace('theta2_min = "0 deg"\n', "").replace('theta2_max = "90 deg"\n', "").replace("[finger]\n", "") \
        .replace("[stability]\nclosing_ejection_free = true", "[stability]\nmin_mu_star = 0.4") \
        .replace('type = "isotropy"', 'type = "best_isotropy"')
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, out, err = run(capsys, "design", p, "--json")
    res = json.loads(out)
    assert rc == 0, err
    assert res["requirements"]["stability.min_mu_star"]["met"]
    d = load_requirements(p).design([res["design"]["distal_length"], res["design"]["pulley_ratio"]])
    assert mu_star(d, 300).mu_star >= 0.4 - 0.002  # a finer grid than the verification's
    p.write_text(text.replace("min_mu_star = 0.4", "min_mu_star = 0.9"))
    rc, _, err = run(capsys, "design", p)
    assert rc == 1 and "stability.min_mu_star" in err and err.count("\n") == 1


def test_exact_isotropy_by_the_nlp(tmp_path, capsys):
    """Not a closed-form case (ψ and a free, b and c fixed): IPOPT meets f1 = f2 exactly."""
    from tests.test_cli import forces_by_jacobian

    text = BASE.replace('coupler_length = { same_as = "crank_length" }', 'coupler_length = "45 mm"') \
        .replace('output_angle = "90 deg"', 'output_angle = { min = "60 deg", max = "150 deg" }')
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, out, err = run(capsys, "design", p, "--json")
    res = json.loads(out)
    assert rc == 0, err
    assert res["solver"].startswith("casadi-ipopt") and res["isotropy"]["exact"]
    from synth.files.finger_file import load_analysis

    run(capsys, "design", p, "--out", tmp_path)
    d = load_analysis(tmp_path / "design.toml").design
    f1, f2 = forces_by_jacobian(d, 0.025, 0.017, math.radians(30))
    assert f1 == pytest.approx(f2, rel=1e-8)


def test_text_output_reports_the_json_numbers(capsys):
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_linkage_iop.toml", "--json")
    res = json.loads(out)
    rc, text, _ = run(capsys, "design", ROOT / "problems/design_linkage_iop.toml")
    assert rc == 0 and text.startswith("DESIGN MEETS EVERY HARD REQUIREMENT")
    d, t = res["design"], res["verification"]["targets"][0]
    assert f"a = {1e3 * d['crank_length']:.4g} mm" in text
    assert f"f1 = {t['f1']:.5g} N, f2 = {t['f2']:.5g} N" in text
    assert "mu* = " + f"{res['verification']['mu_star']:.4f}" in text


def test_catalogue_with_no_part_that_works(tmp_path, capsys):
    """Continuous r2 in [2, 9] mm can meet 2 N; the two parts (r2/r1 = 0.2 or 0.9) cannot: exit 1."""
    (tmp_path / "p1.csv").write_text("part,radius [mm]\nP10,10\n")
    (tmp_path / "p2.csv").write_text("part,radius [mm]\nD2,2\nD9,9\n")
    text = (ROOT / "problems/design_catalogue_tendon.toml").read_text() \
        .replace('{ catalogue = "gt2_pulleys" }', '{ catalogue = "p1.csv" }', 1) \
        .replace('{ catalogue = "gt2_pulleys" }', '{ catalogue = "p2.csv" }') \
        .replace('min = "0.5 N"', 'min = "2 N"')
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, out, err = run(capsys, "design", p, "--json")
    res = json.loads(out)
    assert rc == 1 and "no choice of parts meets every hard requirement" in err and err.count("\n") == 1
    assert res["success"] is False and "forces.min" in res["catalogue"]["nearest_parts"]["failed"]
    p.write_text(text.replace('{ catalogue = "p2.csv" }', '{ catalogue = "p2.csv", min = "50 mm" }'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "no part within" in err


def test_isotropy_at_targets_that_conflict_says_so_and_reports_the_true_best(tmp_path, capsys):
    """Two targets that need different r2/r1 for f1 = f2: not a silent success. The best achievable
    max |f1 - f2| is checked against a dense scan of r2/r1 with Jᵀ f = τ solved by hand
    (tendon, no spring: f2 = α Ta / k2, f1 = (Ta − (k2 + l1 cos θ2) f2) / k1)."""
    import numpy as np

    text = (ROOT / "problems/design_tendon_iop.toml").read_text().replace(
        "[stability]", '[[targets]]\nk1 = "25 mm"\nk2 = "20 mm"\ntheta2 = "60 deg"\n\n[stability]')
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, out, _ = run(capsys, "design", p, "--json")
    res = json.loads(out)
    iso = res["isotropy"]
    assert rc == 0 and iso["exact"] is False and iso["outcome"] in ("fallback", "best_isotropy")
    assert "cannot all be isotropic at once" in iso["reason"] and iso["unit"] == "N"
    l1, Ta = 0.06, 0.5
    alpha = np.linspace(0.05, 0.95, 200001)
    worst = np.zeros_like(alpha)
    for k1, k2, th in ((0.03, 0.02, math.radians(45)), (0.025, 0.02, math.radians(60))):
        f2 = alpha * Ta / k2
        f1 = (Ta - (k2 + l1 * math.cos(th)) * f2) / k1
        worst = np.maximum(worst, np.abs(f1 - f2))
    assert iso["best_error"] == pytest.approx(worst.min(), rel=1e-4)
    assert res["verification"]["isotropy_error"] <= 1.05 * iso["best_error"] + 1e-3 * Ta / l1
    rc, text_out, _ = run(capsys, "design", p)
    assert rc == 0 and "NOT met exactly" in text_out.splitlines()[0] and "chosen:" in text_out


CONFLICT = """
[transmission]
type = "tendon"

[parameters]
proximal_length = "50 mm"
distal_length = "10 mm"
proximal_pulley_radius = "20 mm"
pulley_ratio = { min = 0.05, max = 0.95 }
actuation_torque = "0.5 N*m"

[finger]
theta2_min = "0 deg"
theta2_max = "90 deg"

[[targets]]
k1 = "10 mm"
k2 = "9 mm"
theta2 = "60 deg"

[forces]
min = "10 N"

[stability]
closing_ejection_free = true

[objective]
type = "best_isotropy"
"""


def test_infeasible_pair_is_named_with_each_best_value(tmp_path, capsys):
    """Forces >= 10 N need r2/r1 >= 10 N k2/Ta = 0.18; closing-ejection freedom needs r2/r1 < l2/(l1 + l2)
    = 1/6 (eq. 19). Each alone can be met, not both: both are named, and the best smallest force with
    closing-ejection freedom kept is f2 at r2/r1 = 1/6, i.e. (1/6) Ta/k2 = 9.26 N (closed form)."""
    p = tmp_path / "r.toml"
    p.write_text(CONFLICT)
    rc, out, err = run(capsys, "design", p)
    assert rc == 1
    assert "forces.min" in err and "stability.closing_ejection_free" in err and "together" in err
    best = float(re.search(r"best achievable smallest force is ([0-9.]+) N", err).group(1))
    assert best == pytest.approx((1 / 6) * 0.5 / 0.009, rel=1e-3)
    for drop in ("[forces]\nmin = \"10 N\"\n", "[stability]\nclosing_ejection_free = true\n"):
        p.write_text(CONFLICT.replace(drop, ""))
        assert run(capsys, "design", p)[0] == 0  # each alone can be met


COMPACT = (ROOT / "tests/data/compact_tendon.toml")


@pytest.mark.parametrize("r2", [("2 mm", "8 mm"), ("3.5 mm", "5 mm")])  # the second: targets at 60, 70, 75 deg
def test_the_most_compact_of_equally_good_tendon_designs(r2, tmp_path):
    """A tendon finger's forces do not depend on l2, so every l2 that keeps the targets on the phalanx and
    the finger free of closing-ejection is equally good: the shortest is max(its lower bound, the targets'
    k2, (α + TIP_MARGIN) l1/(1 − α)), the fingertip condition at θ2 = 0 (problem.TIP_MARGIN). With
    r2 ≥ 3.5 mm the fingertip bound wins (α ≥ 0.35: 32 mm > 25 mm); with r2 free from 2 mm the targets' k2."""
    from synth.synthesis.blocks import TIP_MARGIN

    p = tmp_path / "r.toml"
    text = COMPACT.read_text().replace('{ min = "2 mm", max = "8 mm" }', f'{{ min = "{r2[0]}", max = "{r2[1]}" }}')
    if r2[0] != "2 mm":  # f1 > 0 needs k2 > α l1 cos θ2/(1 − α): steeper targets for the larger α
        text = text.replace('theta2 = "45 deg"', 'theta2 = "60 deg"').replace('theta2 = "30 deg"', 'theta2 = "75 deg"')
    p.write_text(text)
    req = load_requirements(p)
    out = synthesize(req)
    d = out.req.design(out.result.x)
    a, l1 = d.transmission.alpha, d.l1
    expect = max(0.015, 0.025, (a + TIP_MARGIN) * l1 / (1 - a))
    assert out.success and d.l2 == pytest.approx(expect, rel=1e-6), (d.l2, expect)
    long = synthesize(dataclasses.replace(req, params={**req.params, "distal_length": Fixed(0.07)}))
    assert out.verification.isotropy_error == pytest.approx(long.verification.isotropy_error, rel=1e-6)
