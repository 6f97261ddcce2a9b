import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from synth.io import load_requirements
from synth.synthesize import synthesize
from tests.test_cli import REQUIREMENTS, ROOT, run

EXPECT = {"design_infeasible.toml": 1}


@pytest.mark.parametrize("path", REQUIREMENTS, ids=lambda p: p.name)
def test_golden_design(path, tmp_path, capsys):
    rc, out, err = run(capsys, "design", path, "--json", "--out", tmp_path)
    res = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    assert rc == EXPECT.get(path.name, 0), err
    assert res["success"] == (rc == 0)
    for key in ("design", "solver", "status", "iterations", "wall_time_s", "objective", "verification",
                "requirements"):
        assert key in res
    assert json.loads((tmp_path / "design.json").read_text()) == res
    if rc == 0:
        assert all(r["met"] for r in res["requirements"].values() if r.get("hard", True))
        # the design file is accepted as it is, and gives the same forces at the targets
        rc2, out2, err2 = run(capsys, "analyze", tmp_path / "design.toml", "--json")
        assert rc2 == 0, err2
        for c, t in zip(json.loads(out2)["contacts"], res["verification"]["targets"]):
            assert c["f1"] == pytest.approx(t["f1"], rel=1e-9) and c["f2"] == pytest.approx(t["f2"], rel=1e-9)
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
    text = (ROOT / "problems/design_tendon_iop.toml").read_text().replace("max = 0.95", "max = 0.15")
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


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k1=st.floats(8, 45), k2=st.floats(6, 33), th=st.floats(5, 85))
def test_every_returned_design_meets_its_requirements(tmp_path, k1, k2, th):
    text = BASE.replace('k1 = "25 mm"', f'k1 = "{k1} mm"').replace('k2 = "17 mm"', f'k2 = "{k2} mm"') \
        .replace('theta2 = "30 deg"', f'theta2 = "{th} deg"')
    p = tmp_path / "r.toml"
    p.write_text(text)
    out = synthesize(load_requirements(p))
    if out.success:
        assert out.verification["ok"]
        for r in out.verification["requirements"].values():
            assert r["met"] or not r.get("hard", True)


def test_max_mu_star_beats_a_brute_force_grid(tmp_path):
    """The surrogate optimum, re-checked with the exact μ*, is at least as good as a 15×15 grid search."""
    import numpy as np

    from synth.criteria.stability import mu_star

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
            if out.verification and verify_ok(req, x):
                best = max(best, mu_star(req.design(x), 60).mu_star)
    assert out.verification["mu_star"] >= best - 0.01


def verify_ok(req, x):
    from synth.verify import verify

    return verify(req, x)["ok"]
