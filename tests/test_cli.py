import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth.app.cli import main
from synth.files.finger_file import load_analysis

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))
CHAINS = [p for p in PROBLEMS if "lengths = [" in p.read_text()]  # n phalanges: tests/chain
ANALYSIS = [p for p in PROBLEMS if "[parameters]" not in p.read_text() and p not in CHAINS]
REQUIREMENTS = [p for p in PROBLEMS if "[parameters]" in p.read_text() and p not in CHAINS]

BASE = """
[finger]
proximal_length = "50 mm"
distal_length = "35 mm"
theta2_min = "0 deg"
theta2_max = "100 deg"

[transmission]
type = "tendon"
proximal_pulley_radius = "10 mm"
distal_pulley_radius = "4 mm"

[[contacts]]
k1 = "25 mm"
k2 = "17 mm"
theta2 = "30 deg"
"""

LINKAGE = """
[finger]
proximal_length = "50 mm"
distal_length = "35 mm"

[transmission]
type = "linkage"
crank_length = "1 mm"
coupler_length = "1 mm"
output_length = "10 mm"
output_angle = "90 deg"
assembly_mode = "left"
"""


def forces_by_jacobian(d, k1, k2, th):
    """(f1, f2) from numpy's solve of Jᵀ f = τ, with R from h of eq. (4) for a linkage (not the code's
    closed form of eq. (2), nor its R)."""
    import numpy as np

    from synth.model.transmissions.linkage import closure, h_eq4

    t = d.transmission
    if t.kind == "tendon":
        R = -t.r2 / t.r1
    else:
        h = float(h_eq4(closure(th, d.l1, t.a, t.b, t.c, t.psi, t.sigma), th, t.c, t.psi))
        R = -h / (h + d.l1)
    T2 = -d.spring.ks * (th - d.spring.theta2_0)
    JT = np.array([[k1, k2 + d.l1 * math.cos(th)], [0.0, k2]])
    return np.linalg.solve(JT, [d.torque, -R * d.torque + T2])


def run(capsys, *args):
    rc = main(list(map(str, args)))
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_golden_analyze_json(path, capsys):
    rc, out, err = run(capsys, "analyze", path, "--json")
    assert rc == 0, err
    r = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} is not JSON"))
    d = load_analysis(path).design
    for c in r["contacts"]:  # eq. (2) against an independent linear solve
        f1, f2 = forces_by_jacobian(d, c["k1"], c["k2"], c["theta2"])
        assert c["f1"] == pytest.approx(f1, rel=1e-9) and c["f2"] == pytest.approx(f2, rel=1e-9)
    # closing-ejection freedom against the sign of f1 at the fingertip on a fine grid, by hand
    th = np.linspace(*d.finger.span(), 20001)
    th = th[d.allowed(th)]
    tip = np.array([forces_by_jacobian(d, d.l1 / 2, d.l2, t)[0] for t in th[::20]])
    assert r["closing_ejection_free"] == bool((tip >= -1e-9).all())
    assert 0 <= r["mu_star"] <= 1
    rc, text, _ = run(capsys, "analyze", path)
    assert rc == 0 and f"mu*      {r['mu_star']:.4f}" in text


def test_fig5_numbers_by_hand(capsys):
    """Tendon, α = 1/3, Ta = 0.5 N·m: f2 = α Ta/k2, f1 = Ta (k2(1 − α) − α l1 cos θ2)/(k1 k2)."""
    r = json.loads(run(capsys, "analyze", ROOT / "problems/fig5_tendon.toml", "--json")[1])
    c = r["contacts"][0]
    k1, k2, th, a, Ta, l1 = 0.03, 0.02, math.radians(45), 1 / 3, 0.5, 0.06
    assert c["f2"] == pytest.approx(a * Ta / k2, rel=1e-9)
    assert c["f1"] == pytest.approx(Ta * (k2 * (1 - a) - a * l1 * math.cos(th)) / (k1 * k2), rel=1e-9)
    assert r["kappa"]["max"] == pytest.approx(3.0, rel=1e-9)
    assert r["closing_ejection_free"] is True and r["equilibrium_curve_max"] == pytest.approx(0.03, rel=1e-6)


def test_soft_gripper_file_reproduces_paper(capsys):
    r = json.loads(run(capsys, "analyze", ROOT / "problems/soft_gripper.toml", "--json")[1])
    assert r["mu_star"] == pytest.approx(0.28, abs=0.01)


def test_ten_phalanx_soft_gripper_is_analysed_from_a_sample_with_its_radii_near_the_cosine_law(capsys):
    """problems/soft_gripper_10.toml: its 7^19-point box is sampled (2^17 Sobol points, seed 0), and its radii are
    within the 0.01 mm rounding of the isotropic ones the analysis reports, which for equal links and equal joint
    angles φ follow r_i = r1 (1 + cos((i − 1) φ)) / 2 to 0.01 r1 (a check by hand, not by the package)."""
    rc, out, _ = run(capsys, "analyze", ROOT / "problems/soft_gripper_10.toml", "--json")
    r = json.loads(out)
    assert rc == 0 and r["box"]["grid_points"] == 7 ** 19 and r["box"]["samples"] == 2 ** 17 and r["box"]["seed"] == 0
    lo, hi = r["box"]["ci95"]["all_positive"]
    assert lo <= r["box"]["all_positive"] <= hi
    radii = r["design"]["pulley_radii"]
    iso = r["contacts"][0]["isotropic_pulley_radii"]
    assert all(abs(a - b) <= 0.005e-3 + 1e-12 for a, b in zip(radii, iso))
    cos_law = [radii[0] * (1 + math.cos(i * math.radians(18))) / 2 for i in range(10)]
    assert all(abs(a - b) <= 0.01 * radii[0] for a, b in zip(iso, cos_law))
    assert all(f > 0 for f in r["contacts"][0]["forces"])


BAD = [
    # (replace this, with this, field named in the message)
    ('proximal_length = "50 mm"', 'proximal_length = "0 mm"', "finger.proximal_length"),
    ('distal_length = "35 mm"', 'distal_length = "-20 mm"', "finger.distal_length"),
    ('distal_length = "35 mm"', 'distal_lenght = "35 mm"', "finger.distal_lenght"),
    ('proximal_length = "50 mm"', 'proximal_length = "50"', "finger.proximal_length"),
    ('proximal_length = "50 mm"', 'proximal_length = "50 deg"', "finger.proximal_length"),
    ('theta2_max = "100 deg"', 'theta2_max = "100 mm"', "finger.theta2_max"),
    ('proximal_length = "50 mm"', 'proximal_length = "nan mm"', "finger.proximal_length"),
    ('distal_length = "35 mm"', 'distal_length = "inf mm"', "finger.distal_length"),
    ('proximal_length = "50 mm"', "proximal_length = 50", "finger.proximal_length"),
    ('theta2_min = "0 deg"', 'theta2_min = "120 deg"', "finger.theta2_min"),
    ('theta2_min = "0 deg"\n', "", "finger.theta2_min"),
    ('k2 = "17 mm"', 'k2 = "80 mm"', "contacts[0].k2"),
    ('k1 = "25 mm"', 'k1 = "-1 mm"', "contacts[0].k1"),
    ('theta2 = "30 deg"', 'theta2 = "150 deg"', "contacts[0].theta2"),
    ('type = "tendon"', 'type = "belt"', "transmission.type"),
    ('distal_pulley_radius = "4 mm"', 'distal_pulley_radius = "0 mm"', "transmission.distal_pulley_radius"),
    ('[[contacts]]', '[spring]\nstiffness = "-3 N*mm/rad"\n[[contacts]]', "spring.stiffness"),
    ('[[contacts]]', '[spring]\nstiffness = "3 mm"\n[[contacts]]', "spring.stiffness"),
    ('[[contacts]]', '[actuation]\ntorque = "0 N*m"\n[[contacts]]', "actuation.torque"),
    ('[[contacts]]', '[kappa_box]\nk1 = ["30 mm", "10 mm"]\n[[contacts]]', "kappa_box.k1"),
    ('[[contacts]]', '[mu_star]\nresolution = 3\n[[contacts]]', "mu_star.resolution"),
    ('[[contacts]]', 'colour = "red"\n[[contacts]]', "colour"),
    ('[finger]', '[finger', "FILE"),
]


@pytest.mark.parametrize("old,new,field", BAD, ids=[b[2] + ":" + b[1][:20] for b in BAD])
def test_bad_input_exit_2_names_field(tmp_path, capsys, old, new, field):
    assert old in BASE
    p = tmp_path / "f.toml"
    p.write_text(BASE.replace(old, new, 1))
    rc, out, err = run(capsys, "analyze", p)
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and field in err, err
    assert "Traceback" not in err


def test_linkage_that_cannot_assemble(tmp_path, capsys):
    p = tmp_path / "l.toml"
    p.write_text(LINKAGE)
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and "cannot assemble anywhere" in err and err.count("\n") == 1


def test_missing_file(capsys):
    rc, _, err = run(capsys, "analyze", "no/such/file.toml")
    assert rc == 2 and "cannot be read" in err


def test_python_m_and_console_script():
    """Both entry points print the same JSON as the library's analysis of the file."""
    import synth

    f = ROOT / "problems/soft_gripper.toml"
    expected = json.loads(json.dumps(synth.analyze(f).to_dict()))
    for cmd in ([sys.executable, "-m", "synth"], [str(Path(sys.executable).with_name("synth"))]):
        r = subprocess.run(cmd + ["analyze", str(f), "--json"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout) == expected
