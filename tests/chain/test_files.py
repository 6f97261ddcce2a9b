"""n-phalanx finger files through `synth analyze`, `export` and `simulate`, and their bad input (exit 2)."""
import importlib.util
import json

import numpy as np
import pytest

from tests.chain.test_model import moment_matrix, torques_by_virtual_work
from tests.test_cli import ROOT, run

TENDON = ROOT / "problems/three_phalanx_tendon.toml"
LINKAGE = ROOT / "problems/three_phalanx_linkage.toml"


@pytest.mark.parametrize("path", [TENDON, LINKAGE], ids=["tendon", "linkage"])
def test_analyze_json_forces_balance_the_phalanges(path, capsys):
    """Every contact's forces in the JSON solve the moment balance of each sub-chain (cross products) with the
    torques of virtual work (pulley law, or the cascade's loops solved by brentq): an independent computation."""
    from synth.files.finger_file import load_analysis as load_chain

    rc, out, err = run(capsys, "analyze", path, "--json")
    assert rc == 0, err
    r = json.loads(out)
    design = load_chain(path).design
    assert r["design"]["phalanges"] == 3 and len(r["contacts"]) == 2
    for c in r["contacts"]:
        tau = torques_by_virtual_work(design, np.array(c["theta"]))
        ref = np.linalg.solve(moment_matrix(np.array(c["k"]), np.array(c["theta"]), r["design"]["lengths"]), tau)
        assert c["forces"] == pytest.approx(ref, rel=1e-6)
    assert r["not_covered"] and r["box"]["points"] == 7 ** 5
    rc, out, _ = run(capsys, "analyze", path)
    assert rc == 0 and "f3 = " in out and "not covered for n phalanges" in out


def test_tendon_example_is_near_isotropic_at_its_first_contact(capsys):
    rc, out, _ = run(capsys, "analyze", TENDON, "--json")
    c = json.loads(out)["contacts"][0]
    assert c["kappa"] < 0.05 and c["isotropic_pulley_radii"] == pytest.approx([0.012, 0.005, 0.001], abs=5e-5)


BASE = """[finger]
lengths = ["45 mm", "30 mm", "22 mm"]
[transmission]
type = "tendon"
pulley_radii = ["12 mm", "5 mm", "1 mm"]
[[contacts]]
k = ["22 mm", "15 mm", "10 mm"]
theta = ["40 deg", "30 deg"]
"""


@pytest.mark.parametrize("old,new,field", [
    ('lengths = ["45 mm", "30 mm", "22 mm"]', 'lengths = ["45 mm"]', "finger.lengths"),
    ('lengths = ["45 mm", "30 mm", "22 mm"]', 'lengths = ["45 mm", "-30 mm", "22 mm"]', "finger.lengths[1]"),
    ('pulley_radii = ["12 mm", "5 mm", "1 mm"]', 'pulley_radii = ["12 mm", "5 mm"]', "transmission.pulley_radii"),
    ('k = ["22 mm", "15 mm", "10 mm"]', 'k = ["22 mm", "15 mm"]', "contacts[0].k"),
    ('k = ["22 mm", "15 mm", "10 mm"]', 'k = ["22 mm", "15 mm", "30 mm"]', "contacts[0].k[2]"),
    ('theta = ["40 deg", "30 deg"]', 'theta = ["40 deg"]', "contacts[0].theta"),
    ('theta = ["40 deg", "30 deg"]', 'theta = ["40 mm", "30 deg"]', "contacts[0].theta[0]"),
    ('lengths = ["45 mm", "30 mm", "22 mm"]', 'lengths = ["45 mm", "30 mm", "22 mm"]\nlimits = [["0 deg", "90 deg"]]',
     "finger.limits"),
    ('lengths = ["45 mm", "30 mm", "22 mm"]',
     'lengths = ["45 mm", "30 mm", "22 mm"]\nlimits = [["0 deg", "30 deg"], ["0 deg", "90 deg"]]', "contacts[0].theta[0]"),
    ('type = "tendon"', 'type = "tendon"\npuley_radii = 1', "transmission.puley_radii"),
    ('pulley_radii = [', 'pully_radii = [', "transmission.pully_radii"),  # a typo of a required key
    ('pulley_radii = ["12 mm", "5 mm", "1 mm"]', '', "transmission.pulley_radii"),  # missing
    ('theta = ["40 deg", "30 deg"]', 'thetas = ["40 deg", "30 deg"]', "contacts[0].thetas"),
    ('lengths = ["45 mm", "30 mm", "22 mm"]', 'length = ["45 mm", "30 mm", "22 mm"]', "finger.length"),
    ('[[contacts]]', '[springs]\nstiffness = ["1 N*mm/rad"]\n[[contacts]]', "springs.stiffness"),
    ('[[contacts]]', '[springs]\nstiffness = ["1 N*mm/rad", "0 N*mm/rad", "1 N*mm/rad"]\nneutral_angle = ["0 deg", '
     '"0 deg"]\n[[contacts]]', "springs.neutral_angle"),
])
def test_bad_input_exits_2_naming_the_field(tmp_path, capsys, old, new, field):
    p = tmp_path / "f.toml"
    p.write_text(BASE.replace(old, new, 1))
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and err.startswith(f"synth: error: {field}"), err
    assert len(err.strip().splitlines()) == 1


JOINT1 = BASE.replace('lengths = ["45 mm", "30 mm", "22 mm"]', 'lengths = ["45 mm", "30 mm", "22 mm"]\n'
                      'limits = [["-10 deg", "80 deg"], ["0 deg", "90 deg"], ["0 deg", "90 deg"]]').replace(
    "[[contacts]]", '[springs]\nstiffness = ["40 N*mm/rad", "0 N*mm/rad", "2 N*mm/rad"]\n'
    'neutral_angle = ["-10 deg", "0 deg", "0 deg"]\n[[contacts]]').replace(
    'theta = ["40 deg", "30 deg"]', 'theta = ["35 deg", "40 deg", "30 deg"]')


def test_a_spring_and_limits_at_joint_1(tmp_path, capsys):
    """Three stiffnesses and three limit pairs put the first at joint 1: θ_1 then enters τ_1 (virtual work on the
    springs' energy, independent of the model), the box gains a θ_1 axis, MuJoCo's joint-1 spring agrees; two
    angles, or θ_1 outside joint 1's limits, exit 2 naming the field."""
    from synth.files.finger_file import load_analysis as load_chain

    p = tmp_path / "f.toml"
    p.write_text(JOINT1)
    rc, out, err = run(capsys, "analyze", p, "--json")
    assert rc == 0, err
    r = json.loads(out)
    assert r["design"]["joint1"]["spring_stiffness"] == pytest.approx(0.04)
    assert r["design"]["joint1"]["limits"] == pytest.approx(np.radians([-10, 80]).tolist())
    c = r["contacts"][0]
    assert c["theta"][0] == pytest.approx(np.radians(35))
    design = load_chain(p).design
    tau = torques_by_virtual_work(design, np.array(c["theta"]))
    assert tau[0] == pytest.approx(design.torque - 0.04 * np.radians(45), rel=1e-6)
    ref = np.linalg.solve(moment_matrix(np.array(c["k"]), np.array(c["theta"]), r["design"]["lengths"]), tau)
    assert c["forces"] == pytest.approx(ref, rel=1e-6)
    assert r["box"]["points"] == 7 ** 6
    if importlib.util.find_spec("mujoco"):
        rc, out, err = run(capsys, "simulate", p, "--json")
        assert rc == 0, err
        (sim,) = json.loads(out)["contacts"]
        assert sim["holds"] and sim["rel_diff"] < 1e-4
    for old, new, field, says in (('"35 deg", ', "", "contacts[0].theta", "theta1"),
                                  ('"35 deg"', '"85 deg"', "contacts[0].theta[0]", "joint 1's limits")):
        p.write_text(JOINT1.replace(old, new))
        rc, _, err = run(capsys, "analyze", p)
        assert rc == 2 and err.startswith(f"synth: error: {field}") and says in err, err


def test_a_stage_that_cannot_close_and_a_wrong_stage_count(tmp_path, capsys):
    text = LINKAGE.read_text()
    p = tmp_path / "f.toml"
    p.write_text(text.replace('coupler_length = "52 mm"', 'coupler_length = "90 mm"'))  # |a - b| > |OB| at 34.4 deg
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and err.startswith("synth: error: contacts[0].theta") and "does not close" in err
    a, b = text.index("[[transmission.stages]]    # drives joint 3"), text.index("[actuation]")
    p.write_text(text[:a] + text[b:])
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and err.startswith("synth: error: transmission.stages"), err


def test_commands_on_n_phalanges_vary_indexed_parameters_or_say_why_not(capsys, tmp_path):
    """`synth atlas` sweeps an indexed parameter of a 3-phalanx file: each point's isotropy error is the one of the
    design built by hand; μ* of the whole finger does not exist, and is refused with the reason."""
    from synth.files.finger_file import load_analysis
    from synth.model.parameters import lookup

    rc, out, err = run(capsys, "atlas", TENDON, "--vary", "lengths[1]=25mm:35mm:3", "--metric", "isotropy_error",
                       "--out", tmp_path / "at", "--json")
    assert rc == 0, err
    rows = (tmp_path / "at" / "atlas.csv").read_text().splitlines()
    assert rows[0] == "lengths[1] [m],isotropy_error [N]" and len(rows) == 4
    f = load_analysis(TENDON)
    c = f.contacts[0]
    for row in rows[1:]:
        l2, err_ = (float(x) for x in row.split(","))
        d = lookup("lengths[1]", 3, "tendon").set(f.design, l2)
        forces = d.contact_forces(c.k, c.theta)
        assert err_ == pytest.approx(forces.max() - forces.min(), rel=1e-9)
    rc, _, err = run(capsys, "atlas", TENDON, "--vary", "lengths[1]=25mm:35mm:3", "--out", tmp_path / "at2")
    assert rc == 2 and "--metric" in err and "2 phalanges" in err, err
    rc, _, err = run(capsys, "atlas", TENDON, "--vary", "distal_length=25mm:35mm:3", "--out", tmp_path / "at3")
    assert rc == 2 and "lengths[1]" in err, err  # the indexed names are offered
    rc, _, err = run(capsys, "simulate", TENDON, "--grasp")
    assert rc == 2 and err.startswith("synth: error: --grasp") and "diameter" in err


def test_export_mjcf_and_simulate(capsys, tmp_path):
    """The exported model loads in MuJoCo with one keyframe per contact; `synth simulate` checks every contact's
    forces against the model to FORCE_TOL (exit 0)."""
    mujoco = pytest.importorskip("mujoco")
    out = tmp_path / "f.xml"
    rc, _, err = run(capsys, "export", LINKAGE, "--format", "mjcf", "--out", out)
    assert rc == 0, err
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nkey == 2 and m.neq == 2 and m.njnt == 3 + 2 * 2
    rc, out, err = run(capsys, "simulate", TENDON, "--json")
    assert rc == 0, err
    r = json.loads(out)
    assert r["agrees"] and all(c["rel_diff"] < 1e-4 for c in r["contacts"])


def test_a_cylinder_contact_and_target(tmp_path, capsys):
    """A [[contacts]] or [[targets]] table with diameter and center wraps the finger round the cylinder (every
    phalanx tangent): analyze and simulate use that situation, and design holds its forces."""
    mujoco = pytest.importorskip("mujoco")  # noqa: F841
    from synth import Design, Finger, Spring, Tendon
    from synth.model.finger import cylinder_situation

    p = tmp_path / "f.toml"
    head = TENDON.read_text().split("[[contacts]]")[0]
    p.write_text(head + '[[contacts]]\ndiameter = "10 mm"\ncenter = ["100 mm", "10 mm"]\n')
    rc, out, err = run(capsys, "analyze", p, "--json")
    assert rc == 2 and err.startswith("synth: error: contacts[0].center") and "phalanx 1" in err, err
    p.write_text(head + '[[contacts]]\ndiameter = "60 mm"\ncenter = ["25 mm", "34 mm"]\n')
    rc, out, err = run(capsys, "analyze", p, "--json")
    assert rc == 0, err
    c = json.loads(out)["contacts"][0]
    k, th = cylinder_situation(Finger(lengths=(0.045, 0.03, 0.022)), 0.025, 0.034, 0.03)
    assert c["k"] == pytest.approx(list(k)) and c["theta"] == pytest.approx(list(th))
    rc, out, err = run(capsys, "simulate", p, "--json")
    assert rc == 0 and json.loads(out)["agrees"], err
    req = (ROOT / "problems/three_phalanx_design.toml").read_text().replace(
        'k = ["22 mm", "15 mm", "10 mm"]\ntheta = ["40 deg", "30 deg"]', 'diameter = "50 mm"\ncenter = ["25 mm", "30 mm"]')
    p.write_text(req)  # (a 60 mm cylinder at (25, 34) mm would meet the printed pulley at joint 1)
    rc, out, err = run(capsys, "design", p, "--json")
    r = json.loads(out)
    assert rc == 0 and r["success"], err
    d = Design(Finger(lengths=(0.045, 0.03, 0.022), limits=((0.0, np.pi / 2),) * 2),
               Tendon(radii=r["design"]["pulley_radii"]), Spring(stiffness=(0.002, 0.002)), 0.3)
    k, th = cylinder_situation(d.finger, 0.025, 0.030, 0.025)
    assert r["verification"]["targets"][0]["forces"] == pytest.approx(list(d.contact_forces(k, th)), rel=1e-12)


def test_a_pareto_front_of_n_phalanges(capsys):
    """`synth pareto` on a 3-phalanx requirements file: every point's objectives are those of its design's forces
    computed here, no point dominates another, and μ* is refused with the reason."""
    from synth.files.requirements_file import load_requirements
    from synth.synthesis.pareto import front

    path = ROOT / "problems/three_phalanx_design.toml"
    req = load_requirements(path)
    r = front(req, ["isotropy_error", "min_force"], 4)
    assert r.success and len(r.points) >= 2
    for p in r.points:
        F = np.array([p.design.contact_forces(t.k, t.theta) for t in req.targets])
        assert p.objectives["min_force"] == pytest.approx(F.min(), rel=1e-9)
        assert p.objectives["isotropy_error"] == pytest.approx((F.max(axis=1) - F.min(axis=1)).max(), rel=1e-9)
    pts = [(p.objectives["isotropy_error"], -p.objectives["min_force"]) for p in r.points]
    assert not any(a[0] <= b[0] and a[1] <= b[1] and a != b for a in pts for b in pts)
    rc, _, err = run(capsys, "pareto", path, "--objectives", "isotropy_error,mu_star")
    assert rc == 2 and "2 phalanges" in err, err


def test_a_design_review_report_of_n_phalanges(tmp_path, capsys):
    """`synth analyze --report` on a 3-phalanx file: A4 pages with the key numbers (each contact's forces as in the
    JSON), the checks, what is not covered, the chain at each contact, the box and the distal pair's plane; no run
    of text over another. A phalanx that would pull fails its check."""
    from tests.test_plots import _overlapping, _pdf_text

    rc, out, err = run(capsys, "analyze", TENDON, "--report", tmp_path / "r.pdf", "--json")
    assert rc == 0, err
    r = json.loads(out)
    pages = _pdf_text(tmp_path / "r.pdf")
    assert len(pages) == 2  # the figures flow on from the summary: no page left mostly empty
    first = pages[0][0]
    assert "three_phalanx_tendon.toml" not in first  # titled by the problem, not its file name
    for word in ("three_phalanx_tendon", "pulley radii r1..rn", "distal pair mu*", "checks",
                 "contact 0: every force > 0", "distal pair closing-ejection free", "not covered for n phalanges"):
        assert word in first, word
    assert ", ".join(f"{f:.4g}" for f in r["contacts"][1]["forces"]) + " N" in first
    everything = "".join(t for t, _ in pages)
    assert "contact 1: f1 = " in everything and "distal pair: phalanges 2 and 3, phalanx 1 held" in everything
    assert not _overlapping(pages[0][1]), _overlapping(pages[0][1])[:3]
    p = tmp_path / "pull.toml"
    p.write_text(BASE.replace('pulley_radii = ["12 mm", "5 mm", "1 mm"]', 'pulley_radii = ["12 mm", "4 mm", "6 mm"]'))
    rc, out, err = run(capsys, "analyze", p, "--report", tmp_path / "p.pdf", "--json")
    r = json.loads(out)
    assert rc == 0 and min(r["contacts"][0]["forces"]) <= 0
    assert "contact 0: every force > 0 NO" in _pdf_text(tmp_path / "p.pdf")[0][0].replace("\r\n", " ")


def test_design_report_of_n_phalanges(tmp_path, capsys):
    from tests.test_plots import _pdf_text

    rc, out, err = run(capsys, "design", ROOT / "problems/three_phalanx_design.toml", "--report", tmp_path / "d.pdf",
                       "--json")
    r = json.loads(out)
    assert rc == 0 and r["report"] == str(tmp_path / "d.pdf"), err
    first = _pdf_text(tmp_path / "d.pdf")[0][0]
    assert "the design found" in first and "meets every hard requirement" in first
    assert all(k in first for k in r["requirements"])


def test_a_finger_file_written_reads_back_to_the_same_forces(tmp_path):
    """finger_toml then the reader: the same forces at every contact, for a tendon with a spring and limits at joint 1
    (θ_1 written) and for a cascade."""
    import tomllib

    from synth import Design, Finger, Spring, Tendon
    from synth.files.finger_file import finger_from, finger_toml, load_analysis
    from synth.files.toml import Section
    from synth.model.finger import Contact

    tendon = Design(Finger(lengths=(0.045, 0.03, 0.022), limits=((0.0, 1.5), None), base_limits=(-0.2, 1.4)),
                    Tendon(radii=(0.012, 0.005, 0.001)),
                    Spring(stiffness=(0.0, 0.002), neutral_angle=(0.0, 0.1), base_stiffness=0.04,
                           base_neutral_angle=-0.17), 0.3)
    cascade = load_analysis(LINKAGE)
    for d, contacts in ((tendon, [Contact(k=(0.022, 0.015, 0.01), theta=tuple(np.radians([35.0, 40.0, 30.0])))]),
                        (cascade.design, cascade.contacts)):
        back = finger_from(Section(tomllib.loads(finger_toml(d, contacts)), ""))
        assert len(back.contacts) == len(contacts)
        for c, c2 in zip(contacts, back.contacts):
            assert back.design.contact_forces(c2.k, c2.theta) == pytest.approx(d.contact_forces(c.k, c.theta),
                                                                               rel=1e-10)


RICH = """
[finger]
lengths = ["45 mm", "30 mm", "22 mm"]
limits = [["-10 deg", "80 deg"], ["0 deg", "90 deg"], ["0 deg", "90 deg"]]

[transmission]
type = "tendon"
pulley_radii = ["12 mm", "4.98 mm", "1.02 mm"]

[springs]
stiffness = ["40 N*mm/rad", "0 N*mm/rad", "2 N*mm/rad"]
neutral_angle = ["-5 deg", "0 deg", "0 deg"]

[actuation]
torque = "0.3 N*m"

[palm]
height = "-2 mm"

[[contacts]]
diameter = "40 mm"
center = ["25 mm", "30 mm"]

[[contacts]]
k = ["22 mm", "15 mm", "10 mm"]
theta = ["10 deg", "40 deg", "30 deg"]

[kappa_box]
k = [["10 mm", "30 mm"], ["5 mm", "20 mm"], ["5 mm", "15 mm"]]
theta = [["0 deg", "30 deg"], ["0 deg", "80 deg"], ["0 deg", "80 deg"]]
points = 4
tolerance = 0.2

[mu_star]
resolution = 60

[tolerances]
lengths = "0.1 mm"
pulley_radii = ["0", "2 %", { band = "0.05 mm", distribution = "normal" }]
spring_stiffness = ["0", "10 %"]
"""


def test_an_n_phalanx_finger_file_written_keeps_its_tables_and_contact_order():
    """synth.to_toml and with_parameters of an n-phalanx file keep the palm, the kappa box (theta1 first, for the
    spring at joint 1), the mu* resolution, the tolerances, and the contacts in the file's order (a cylinder first)."""
    import synth
    from synth.app.api import with_parameters

    f = synth.loads(RICH)
    back = synth.loads(synth.to_toml(f))
    for name in ("design", "contacts", "objects", "palm", "box", "tolerance", "resolution", "tolerances"):
        assert getattr(back, name) == getattr(f, name), name
    assert f.object_at(f.contacts[0]) is not None and f.object_at(f.contacts[1]) is None  # the file's order
    g = with_parameters(f, {"pulley_radii[1]": 0.005})
    assert g.design.transmission.radii[1] == 0.005 and (g.palm, g.box, g.tolerances) == (f.palm, f.box, f.tolerances)
    cascade = synth.loads(LINKAGE.read_text() + '\n[tolerances]\ncrank_length = ["0.05 mm", "0"]\noutput_angle = "0.5 deg"\n')
    again = synth.loads(synth.to_toml(cascade))
    assert again.tolerances == cascade.tolerances and [t.name for t in again.tolerances] == [
        "stages[0].crank_length", "stages[0].output_angle", "stages[1].output_angle"]
