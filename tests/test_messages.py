"""Messages that help: the wrong kind of file, unit slips, missing units, buildable bounds."""
import json
import math
import re
import sys

import pytest

from synth.app.cli import main
from synth.files.requirements_file import load_requirements
from tests.test_cli import ANALYSIS, REQUIREMENTS, ROOT, run

FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()
IOP = (ROOT / "problems/design_tendon_iop.toml").read_text()


@pytest.mark.parametrize("command,path", [("analyze", REQUIREMENTS[0]), ("atlas", REQUIREMENTS[1]),
                                          ("design", ANALYSIS[0]), ("design", ROOT / "problems/tendon_objects.toml")],
                         ids=lambda v: getattr(v, "name", v))
def test_the_wrong_kind_of_file_says_which_command(command, path, capsys, tmp_path):
    extra = ["--vary", "l2/l1=0.5:1:3", "--out", str(tmp_path)] if command == "atlas" else []
    rc, _, err = run(capsys, command, path, *extra)
    assert rc == 2 and err.count("\n") == 1
    if command == "design":
        assert "is a finger file" in err and "synth analyze" in err
    else:
        assert "is a requirements file" in err and "synth design" in err and "robust" in err  # it takes one too


def test_force_bounds_in_the_wrong_order_give_both_with_their_unit(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(IOP + '\n[forces]\nmin = "5 N"\nmax = "3 N"\n')
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "forces.min = '5 N': is not below forces.max = 3 N" in err, err


def test_an_unmet_closing_ejection_check_is_not_worded_as_met():
    """Its line said "free of closing-ejection: ... below the fingertip" beside [NO ] when the curve reached l2."""
    from synth.exports.report import check_text
    from synth.synthesis.verify import Check

    detail = {"value_is": "max e(theta2) on the phalanx"}
    yes = check_text("stability.closing_ejection_free", Check(True, 0.0109, "<", 0.035, "m", detail=detail))
    no = check_text("stability.closing_ejection_free", Check(False, 0.015, "<", 0.015, "m", detail=detail))
    assert yes.startswith("free of closing-ejection") and "below the fingertip" in yes
    assert no.startswith("not free of closing-ejection") and "not below the fingertip at l2 = 15 mm" in no


@pytest.mark.parametrize("text,field,hint", [
    (FIG5.replace('proximal_length = "60 mm"', 'proximal_length = "60 m"'), "finger.proximal_length", "60 mm"),
    (FIG5.replace('distal_length = "40 mm"', 'distal_length = "0.04 mm"'), "finger.distal_length", "0.04 m"),
    (FIG5.replace('proximal_pulley_radius = "9 mm"', 'proximal_pulley_radius = "9 m"'),
     "transmission.proximal_pulley_radius", "9 mm"),
])
def test_a_unit_slip_in_a_finger_file_gets_a_hint(text, field, hint, tmp_path, capsys):
    p = tmp_path / "f.toml"
    p.write_text(text)
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and field in err and f"did you mean {hint}?" in err and err.count("\n") == 1


def test_a_unit_slip_in_a_requirements_file_gets_a_hint(tmp_path, capsys):
    p = tmp_path / "r.toml"
    p.write_text(IOP.replace('k1 = "30 mm"', 'k1 = "30 m"'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "targets[0].k1" in err and "did you mean 30 mm?" in err


def test_lengths_within_the_slip_factor_pass(tmp_path, capsys):
    """A 3 mm pulley on a 300 mm phalanx (100x) is a real design, not a slip: it is analysed as written, and its
    forces are eq. (2)'s with R = -r2/r1 = -1/3 and l1 = 300 mm (computed here by hand)."""
    p = tmp_path / "f.toml"
    p.write_text(FIG5.replace('proximal_length = "60 mm"', 'proximal_length = "300 mm"')
                 .replace('proximal_pulley_radius = "9 mm"', 'proximal_pulley_radius = "3 mm"')
                 .replace('distal_pulley_radius = "3 mm"', 'distal_pulley_radius = "1 mm"'))
    rc, out, _ = run(capsys, "analyze", p, "--json")
    assert rc == 0
    js = json.loads(out)
    d = js["design"]
    assert d["proximal_length"] == pytest.approx(0.3) and d["proximal_pulley_radius"] == pytest.approx(3e-3)
    R, l1, Ta = -1 / 3, 0.3, d["actuation_torque"]
    for c in js["contacts"]:
        k1, k2, t2 = c["k1"], c["k2"], c["theta2"]
        T2 = -d["spring_stiffness"] * (t2 - d["spring_neutral_angle"])
        f1 = ((k2 * (1 + R) + R * l1 * math.cos(t2)) * Ta - (k2 + l1 * math.cos(t2)) * T2) / (k1 * k2)
        f2 = (-R * Ta + T2) / k2
        assert (c["f1"], c["f2"]) == pytest.approx((f1, f2), rel=1e-9)


def test_vary_without_a_unit_says_the_unit_is_missing(capsys, tmp_path):
    rc, _, err = run(capsys, "atlas", ROOT / "problems/soft_gripper.toml", "--vary", "distal_length=20:60:11",
                     "--out", tmp_path)
    assert rc == 2 and "has no unit" in err and "bad number" not in err


def test_free_lengths_default_to_a_buildable_3_mm(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text(IOP.replace('distal_length = { min = "20 mm", max = "80 mm" }', 'distal_length = "free"'))
    assert load_requirements(p).params["distal_length"].lo == pytest.approx(3e-3)
    p.write_text(IOP.replace('distal_length = { min = "20 mm", max = "80 mm" }', 'distal_length = { max = "80 mm" }'))
    assert load_requirements(p).params["distal_length"].lo == pytest.approx(3e-3)
    p.write_text(IOP.replace('distal_length = { min = "20 mm", max = "80 mm" }', 'distal_length = { min = "1 mm", max = "80 mm" }'))
    assert load_requirements(p).params["distal_length"].lo == pytest.approx(1e-3)  # an explicit min overrides
    p.write_text(IOP.replace('distal_length = { min = "20 mm", max = "80 mm" }', 'distal_length = "free"')
                 + '\n[build]\nmin_length = "5 mm"\n')
    assert load_requirements(p).params["distal_length"].lo == pytest.approx(5e-3)


def test_a_free_pulley_ratio_keeps_r2_buildable(tmp_path, capsys):
    """r1 = 10 mm: r2 = ratio x r1 >= 3 mm means ratio >= 0.3; the design says so, and sits on it."""
    p = tmp_path / "r.toml"
    p.write_text(IOP.replace('proximal_pulley_radius = "15 mm"', 'proximal_pulley_radius = "10 mm"')
                 .replace('type = "isotropy"', 'type = "best_isotropy"'))
    req = load_requirements(p)
    assert req.params["pulley_ratio"].lo == pytest.approx(0.3) and any("r2 >= 3 mm" in n for n in req.notes)
    rc, out, err = run(capsys, "design", p, "--json")
    res = json.loads(out)
    # the paper's target wants r2/r1 = 0.2164 (eq. 6): the best buildable ratio is the bound
    assert rc == 0, err
    assert res["design"]["distal_pulley_radius"] == pytest.approx(3e-3, rel=1e-6)
    assert {"parameter": "pulley_ratio", "bound": "min", "value": pytest.approx(0.3), "unit": ""} in res["active_bounds"]
    assert any("r2 >= 3 mm" in n for n in res["notes"])
    rc, text, _ = run(capsys, "design", p)
    assert "at a bound: pulley_ratio = 0.3 (its min" in text
    p.write_text(IOP.replace('proximal_pulley_radius = "15 mm"', 'proximal_pulley_radius = "10 mm"')
                 .replace("max = 0.95", "max = 0.25"))
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and "parameters.pulley_ratio" in err and "[build] min_length" in err


@pytest.mark.parametrize("command,path", [("robust", ROOT / "problems/robust_linkage.toml"),
                                          ("simulate", ROOT / "problems/soft_gripper.toml")])
@pytest.mark.parametrize("seed", ["-1", "4294967296"])
def test_a_seed_numpy_refuses_is_bad_input(command, path, seed, capsys):
    """numpy and scipy take seeds from 0 to 2^32 - 1; outside that they raised an internal error (exit 3)."""
    with pytest.raises(SystemExit) as e:  # argparse's own exit, 2
        main([command, str(path), f"--seed={seed}"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "--seed" in err and "0 to 4294967295" in err


@pytest.mark.parametrize("args,done", [
    pytest.param(["robust", ROOT / "problems/robust_linkage.toml", "--samples", "500"], "500/500", marks=pytest.mark.slow),
    (["pareto", ROOT / "problems/pareto_tendon.toml", "--objectives", "isotropy_error,length", "--points", "4"], "4/4"),
])
def test_long_jobs_show_progress_on_a_terminal_only(args, done, capsys, monkeypatch):
    """A bar on a terminal's stderr (μ* samples, ε points); none with --json or off a terminal."""
    rc, _, err = run(capsys, *args)
    assert rc == 0 and err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    rc, _, err = run(capsys, *args)
    assert rc == 0 and done in err
    rc, _, err = run(capsys, *args, "--json")
    assert rc == 0 and err == ""


def test_files_of_other_kinds_given_as_toml_are_named(tmp_path, capsys):
    rc, _, _ = run(capsys, "design", ROOT / "problems/design_tendon_iop.toml", "--out", tmp_path)
    for path, what in ((tmp_path / "design.json", "is JSON"), (ROOT / "docs/studio.png", "is a PNG image")):
        rc, _, err = run(capsys, "analyze", path)
        assert rc == 2 and what in err and err.count("\n") == 1, err
    pdf = tmp_path / "r.toml"
    pdf.write_bytes(b"%PDF-1.4\n...")
    rc, _, err = run(capsys, "design", pdf)
    assert rc == 2 and "is a PDF document" in err


def test_a_torque_of_the_wrong_unit_is_caught(tmp_path, capsys):
    p = tmp_path / "f.toml"
    p.write_text((ROOT / "problems/fig5_tendon.toml").read_text().replace('"0.5 N*m"', '"500 N*m"'))
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and "actuation.torque" in err and "did you mean 500 N*mm?" in err
    p.write_text((ROOT / "problems/fig5_tendon.toml").read_text().replace('"0.5 N*m"', '"0.5 N*mm"'))
    rc, _, err = run(capsys, "analyze", p)
    assert rc == 2 and "did you mean 0.5 N*m?" in err


def test_export_refuses_a_theta2_the_finger_does_not_reach_and_a_contradicting_format(tmp_path, capsys):
    f = ROOT / "problems/tendon_objects.toml"  # theta2 limits 0 .. 110 deg
    rc, _, err = run(capsys, "export", f, "--format", "svg", "--out", tmp_path / "t.svg", "--theta2", "150 deg")
    assert rc == 2 and "outside the joint limits 0 .. 110 deg" in err and not (tmp_path / "t.svg").exists()
    rc, _, err = run(capsys, "export", f, "--format", "svg", "--out", tmp_path / "t.dxf")
    assert rc == 2 and "use --format dxf" in err and not (tmp_path / "t.dxf").exists()


def test_checks_read_as_sentences_and_the_objective_is_in_si(capsys):
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_multi_object.toml")
    assert "[ok ] contact: 3 target contacts, all on the phalanges" in out
    assert "[ok ] linkage.assembly: the linkage closes over the whole range" in out
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_multi_object.toml", "--json")
    res = json.loads(out)
    assert res["objective"] == {"name": "max |f1 - f2| over the targets",
                                "value": res["verification"]["isotropy_error"], "unit": "N"}
    assert "objective_si" not in res and all("objective" not in a for a in res["attempts"])


def test_the_worst_violation_says_in_newtons_which_requirement_it_is(capsys):
    """design_infeasible.toml asks 5 N of every force from Ta = 0.05 N·m: the best design's least force falls short
    of it by 5 N - min f, in N, in the text and the JSON; a feasible design reads 0."""
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_infeasible.toml", "--json")
    assert rc == 1
    ver = json.loads(out)["verification"]
    least = min(min(t["f1"], t["f2"]) for t in ver["targets"])
    w = ver["worst_violation"]
    assert w["requirement"] == "forces.min" and w["unit"] == "N" and w["value"] == pytest.approx(5.0 - least)
    assert "max_violation" not in ver
    rc, out, err = run(capsys, "design", ROOT / "problems/design_infeasible.toml")
    assert f"worst constraint violation {5.0 - least:.4g} N (forces.min)" in out
    # the bounds named are those of the design printed, which the message says it is
    assert "the design shown (closest on forces.min) has pulley_ratio at its min 0.3" in err
    assert "pulley_ratio = 0.3 (its min" in out
    rc, out, _ = run(capsys, "design", ROOT / "problems/design_tendon_iop.toml")
    assert rc == 0 and "worst constraint violation 0\n" in out


@pytest.mark.slow
def test_a_spring_at_zero_is_not_told_to_go_lower_and_forces_name_the_torque(tmp_path, capsys):
    # r2/r1 = 0.18 is below the spring-free isotropic ratio at this contact (0.2165), so isotropy would need a
    # negative spring: the best design sits at ks = 0, and the advice must not ask for a softer one.
    p = tmp_path / "r.toml"
    p.write_text(IOP.replace("pulley_ratio = { min = 0.05, max = 0.95 }", "pulley_ratio = 0.18")
                 .replace('actuation_torque = "0.5 N*m"', 'actuation_torque = "0.5 N*m"\n'
                          'spring_stiffness = { min = "0 N*mm/rad", max = "100 N*mm/rad" }\n'
                          'spring_neutral_angle = "0 deg"')
                 .replace('type = "isotropy"', 'type = "best_isotropy"'))
    rc, out, _ = run(capsys, "design", p)
    line = next(x for x in out.splitlines() if x.startswith("at a bound: spring_stiffness"))
    assert rc == 0 and "its min" in line and "cannot go lower" in line and "lower its min" not in line
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_multi_object.toml").read_text().replace('min = "1 N"', 'min = "50 N"')
                 .replace('max = "15 N"', 'max = "150 N"'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 1 and "scales with the actuation torque" in err and "actuation_torque" in err


@pytest.mark.slow
def test_no_torque_advice_when_both_force_bounds_conflict(tmp_path, capsys):
    """forces.min and forces.max in one conflict: a torque change scales every force alike, so the message says so
    instead of advising a larger torque for one bound and a smaller one for the other (it gave 847.8 N·mm and
    177.1 N·mm against 200 N·mm in one line)."""
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_multi_object.toml").read_text().replace('min = "1 N"', 'min = "2 N"')
                 .replace('max = "15 N"', 'max = "4 N"'))
    rc, _, err = run(capsys, "design", p)
    assert rc == 1 and "forces.min" in err and "forces.max" in err, err
    assert "instead of" not in err and "cannot meet forces.min and forces.max together" in err, err


THREE = (ROOT / "problems/three_phalanx_design.toml").read_text()
THREE_LINKAGE = (ROOT / "problems/three_phalanx_linkage_design.toml").read_text()
OBJECTS = (ROOT / "problems/design_multi_object.toml").read_text()


@pytest.mark.parametrize("command,text,field,meant", [
    # the paper's key misspelt beside distal_length: not read as an n-phalanx file (no "did you mean 'lengths'")
    ("analyze", FIG5.replace("proximal_length =", "proximal_lenght ="), "finger.proximal_lenght", "proximal_length"),
    ("design", IOP.replace("proximal_length =", "proximal_lenght ="), "parameters.proximal_lenght", "proximal_length"),
    # a key of the table's other form: a cylinder target's diameter, not "k1 is missing"
    ("design", OBJECTS.replace("diameter =", "diameetr =", 1), "targets[0].diameetr", "diameter"),
    # a table read with a default only: the key it knows, not an empty "known keys:"
    ("design", OBJECTS.replace("height =", "heihgt =", 1), "palm.heihgt", "height"),
    # an n-phalanx requirements file: its own table's key, not an error somewhere else in the file
    ("design", THREE.replace("lengths =", "lenghts =", 1), "parameters.lenghts", "lengths"),
    ("design", THREE_LINKAGE.replace("lengths =", "lenghts =", 1), "parameters.lenghts", "lengths"),
], ids=["finger", "requirements", "cylinder", "palm", "n-tendon", "n-linkage"])
def test_a_typo_gets_the_nearest_key_of_its_own_table(command, text, field, meant, tmp_path, capsys):
    p = tmp_path / "f.toml"
    p.write_text(text)
    rc, _, err = run(capsys, command, p)
    assert rc == 2 and err.count("\n") == 1
    assert f"{field} = " in err and f"did you mean {meant!r}?" in err, err


def test_a_clearance_at_round_off_reads_0_mm():
    """A clearance the solver left at −4.2e-12 m (met: verification allows 1e-9 l1) reads "0 mm", not
    "-4.237e-09 mm"; a real one keeps its digits."""
    from synth.exports.report import check_text
    from synth.synthesis.verify import Check

    noise = Check(True, -4.237e-12, ">=", 0.0, "m")
    assert check_text("clearance.objects", noise).endswith("the least distance is 0 mm")
    assert check_text("clearance.palm", Check(True, 1.054e-3, ">=", 0.0, "m")).endswith("is 1.054 mm")


def test_the_worst_violation_counts_the_tolerance_box(tmp_path, capsys):
    """A robust design that fails over the box: the worst violation is the failed robust check's shortfall, in N (it
    said 0, the nominal design's own, beside [NO ] robust.forces.min)."""
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_robust_tendon.toml").read_text()
                 .replace('distal_pulley_radius = "0.15 mm"', 'distal_pulley_radius = "0.5 mm"'))
    rc, out, _ = run(capsys, "design", p, "--json")
    res = json.loads(out)
    least = res["requirements"]["robust.forces.min"]
    w = res["verification"]["worst_violation"]
    assert rc == 1 and not least["met"] and w["requirement"] == "robust.forces.min" and w["unit"] == "N"
    assert w["value"] == pytest.approx(least["required"] - least["value"])


@pytest.mark.slow  # two designs, 3 s
def test_a_palm_that_no_design_clears_says_how_much_lower_would(tmp_path, capsys):
    """clearance.palm cannot be met: the message says how much lower a palm would be cleared by the design closest on
    it (the analysis's own shortfall, rounded up to 0.01 mm), and a palm that much lower gives a design."""
    text = IOP + '\n[palm]\nheight = "0 mm"\n\n[build]\nclearance = "2 mm"\n\n[forces]\nmin = "3 N"\nmax = "6 N"\n'
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, _, err = run(capsys, "design", p)
    m = re.search(r"the palm ([0-9.]+) mm lower \(\[palm\] height = -([0-9.]+) mm\) would clear it", err)
    assert rc == 1 and err.startswith("synth: infeasible: clearance.palm") and m and m[1] == m[2], err
    # the best achievable is the analysis's, as the sentence after it (it was the NLP rows', 0.02 mm apart)
    b = re.search(r"the best achievable is -([0-9.]+) mm \(the [a-z ]+ goes ([0-9.]+) mm below the palm", err)
    assert b and float(b[1]) == pytest.approx(float(b[2]), abs=0.005), err  # 4 digits against 3
    p.write_text(text.replace('height = "0 mm"', f'height = "-{m[1]} mm"'))
    rc, out, _ = run(capsys, "design", p)
    assert rc == 0 and "[ok ] clearance.palm" in out
