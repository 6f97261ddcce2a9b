"""Every bad n-phalanx file is refused as clearly as a bad 2-phalanx one (exit 2, one line naming the field and the
fix), or answered correctly; a run whose cost would pass a cap of synth.model.limits stops at once with exit 1
naming the cap (issue 30, section 6). Each case here ended with exit 3 ("internal error"), a wrong answer or
unbounded memory before."""
import json
import math
import xml.etree.ElementTree as ET

import pytest

import synth
from synth.model import limits
from tests.test_cli import ROOT, run

TENDON3 = (ROOT / "problems/three_phalanx_tendon.toml").read_text()
LINKAGE3 = (ROOT / "problems/three_phalanx_linkage.toml").read_text()
DESIGN3 = (ROOT / "problems/three_phalanx_design.toml").read_text()
FIG5 = (ROOT / "problems/fig5_tendon.toml").read_text()


def _exit2(capsys, *args, field: str):
    rc, out, err = run(capsys, *args)
    assert rc == 2 and err.count("\n") == 1 and err.startswith(f"synth: error: {field}"), (rc, err)
    assert "Traceback" not in err and "internal error" not in err
    return err


def _write(tmp_path, text, name="f.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _tolerances(text):
    return text + '\n[tolerances]\nlengths = "0.1 mm"\n'


COMMANDS = [("analyze",), ("export", "--format", "svg", "--out", "{tmp}/x.svg"), ("simulate",),
            ("robust", "--samples", "16")]


@pytest.mark.parametrize("value", ["50", "1.5", "true", "1979-05-27"], ids=["int", "float", "bool", "date"])
@pytest.mark.parametrize("cmd", COMMANDS, ids=lambda c: c[0])
def test_contacts_that_is_not_a_list_of_tables(value, cmd, tmp_path, capsys):
    text = f"contacts = {value}\n" + _tolerances(TENDON3.split("[[contacts]]")[0])
    p = _write(tmp_path, text)
    _exit2(capsys, cmd[0], p, *(a.format(tmp=tmp_path) for a in cmd[1:]), field="contacts")


@pytest.mark.parametrize("value", ["50", "2.5", "false"])
def test_targets_that_is_not_a_list_of_tables(value, tmp_path, capsys):
    text = f"targets = {value}\n" + DESIGN3.split("[[targets]]")[0] + '[forces]\nmin = "1 N"\n'
    err = _exit2(capsys, "design", _write(tmp_path, text), field="targets")
    assert "[[targets]]" in err


@pytest.mark.parametrize("at", ["179 deg", "-179 deg", "175 deg"])
def test_a_drawing_of_a_crowded_cascade_always_has_every_dimension(at, tmp_path, capsys):
    """A cascade contact with theta2 near 180 deg folds phalanx 2 onto phalanx 1: every dimension is still drawn
    (at worst with a long leader), and the SVG parses."""
    p = _write(tmp_path, LINKAGE3.replace('theta = ["34.4 deg", "28.6 deg"]', f'theta = ["{at}", "28.6 deg"]'))
    rc, _, err = run(capsys, "export", p, "--format", "svg", "--out", tmp_path / "d.svg")
    assert rc == 0, err
    ids = {e.get("id") for e in ET.parse(tmp_path / "d.svg").iter()}
    for name in ("l1", "l2", "l3", "a2", "b2", "c2", "a3", "b3", "c3"):
        assert f"dim-{name}" in ids, name


def test_text_analyze_of_a_box_with_no_positive_situation(tmp_path, capsys):
    """r2 = r1 (no spring, no limits) makes f1 < 0 wherever cos theta2 > 0: box (15) has no situation with both forces
    positive (eq. 2 by hand: f1 k1 = Ta - f2 (k2 + l1 cos theta2) ... with R = -1, f1 = -Ta l1 cos theta2 / (k1 k2)),
    and the text says so."""
    rc, out, err = run(capsys, "analyze", _write(tmp_path, FIG5.replace('"3 mm"', '"9 mm"')))
    assert rc == 0, err
    assert "no situation in the box has both forces positive" in out
    assert "the equilibrium curve does not cross the distal phalanx" in out


def test_a_pulley_ratio_of_one(tmp_path, capsys):
    """r2 = r1: f1 = -Ta l1 cos(theta2) / (k1 k2) (eq. 2 with R = -1, no spring), so contact 0 (theta2 = 45 deg) has
    f1 = -0.5 * 0.06 * cos 45deg / (0.03 * 0.02) = -35.36 N; the JSON says not closing-ejection free with no curve."""
    p = _write(tmp_path, FIG5.replace('"3 mm"', '"9 mm"'))
    rc, out, err = run(capsys, "analyze", p, "--json")
    assert rc == 0, err
    js = json.loads(out)
    assert js["contacts"][0]["f1"] == pytest.approx(-0.5 * 0.06 * math.cos(math.radians(45)) / (0.03 * 0.02))
    ej = js["ejection"] if "ejection" in js else js
    assert ej["closing_ejection_free"] is False and ej["equilibrium_curve_max"] is None


def test_a_pulley_tied_to_another(tmp_path, capsys):
    """pulley_radii[2] = { same_as = "pulley_radii[1]" }: an answer (a design or infeasible), never exit 3."""
    text = DESIGN3.replace('{ min = "0.5 mm", max = "12 mm" }', '{ same_as = "pulley_radii[1]" }')
    rc, out, err = run(capsys, "design", _write(tmp_path, text), "--json")
    assert rc in (0, 1) and "internal error" not in err, err
    d = json.loads(out)["design"]
    if d is not None:
        assert d["pulley_radii"][1] == pytest.approx(d["pulley_radii"][2], rel=1e-12)


@pytest.mark.parametrize("samples", ["-5", "0", "15", "10000000000"])
@pytest.mark.parametrize("path", ["problems/robust_linkage.toml", "tests/data/three_phalanx_cylinder.toml"],
                         ids=["2", "n"])
def test_robust_samples_out_of_range(samples, path, tmp_path, capsys):
    p = ROOT / path
    if "[tolerances]" not in p.read_text():
        p = _write(tmp_path, _tolerances(p.read_text()))
    err = _exit2(capsys, "robust", p, "--samples", samples, field="--samples")
    assert f"from {limits.MIN_SAMPLES} to {limits.MAX_SAMPLES}" in err


def test_robust_samples_of_the_library_refuse_a_bool():
    with pytest.raises(synth.InputError, match="samples"):
        synth.robust(ROOT / "problems/robust_linkage.toml", True)


@pytest.mark.parametrize("text,field", [
    (DESIGN3.replace('min = "1 N"', 'min = "-5 N"'), "forces.min"),
    ((ROOT / "problems/design_tendon_iop.toml").read_text() + '\n[forces]\nmin = "-5 N"\n', "forces.min"),
], ids=["n", "2"])
def test_a_negative_force_bound(text, field, tmp_path, capsys):
    _exit2(capsys, "design", _write(tmp_path, text), field=field)


@pytest.mark.parametrize("angle,wrapped", [("720 deg", "0"), ("-360 deg", "0"), ("390 deg", "30")])
def test_an_angle_a_turn_outside_the_limits_is_refused_not_wrapped(angle, wrapped, tmp_path, capsys):
    """theta3 = 720 deg with limits 0..90 deg was wrapped into the limits while the joint-3 spring used 4 pi: the forces
    came out for another angle. Now the angle must lie within the limits as written."""
    p = _write(tmp_path, TENDON3.replace('theta = ["40 deg", "30 deg"]', f'theta = ["40 deg", "{angle}"]'))
    err = _exit2(capsys, "analyze", p, field="contacts[0].theta[1]")
    assert f"write {wrapped} deg" in err


def test_a_2_phalanx_angle_a_turn_outside_the_limits(tmp_path, capsys):
    text = FIG5.replace('theta2 = "45 deg"', 'theta2 = "405 deg"').replace(
        'distal_length = "40 mm"', 'distal_length = "40 mm"\ntheta2_min = "0 deg"\ntheta2_max = "100 deg"')
    err = _exit2(capsys, "analyze", _write(tmp_path, text), field="contacts[0].theta2")
    assert "write 45 deg" in err


NEVER = LINKAGE3.split("[[contacts]]")[0].replace('crank_length = "34 mm"\ncoupler_length = "24 mm"',
                                                  'crank_length = "5 mm"\ncoupler_length = "5 mm"')


@pytest.mark.parametrize("cmd", [("analyze",), ("export", "--format", "svg", "--out", "{tmp}/x.svg"),
                                 ("export", "--format", "mjcf", "--out", "{tmp}/x.xml"),
                                 ("robust", "--samples", "16")], ids=lambda c: "-".join(c[:2]))
@pytest.mark.parametrize("contacts", [False, True], ids=["no contacts", "contacts"])
def test_a_stage_that_can_never_close_is_refused_by_every_command(cmd, contacts, tmp_path, capsys):
    """a = b = 5 mm with c = 7 mm: the stage driving joint 3 closes nowhere; no command answers with exit 0."""
    text = NEVER + ('[[contacts]]\nk = ["25 mm", "18 mm", "12 mm"]\ntheta = ["34.4 deg", "28.6 deg"]\n'
                    if contacts else "")
    p = _write(tmp_path, _tolerances(text))
    rc, _, err = run(capsys, cmd[0], p, *(a.format(tmp=tmp_path) for a in cmd[1:]))
    assert rc == 2 and err.count("\n") == 1, err
    assert ("contacts: the file has none" if cmd[0] == "robust" and not contacts else "close") in err


def test_an_integer_of_more_than_4300_digits(tmp_path, capsys):
    p = _write(tmp_path, FIG5.replace("points = 61", "points = " + "6" * 4400))
    err = _exit2(capsys, "analyze", p, field="FILE")
    assert "more than 4300 digits (line" in err


def _chain(n: int, kind: str = "linkage", tolerances: bool = True) -> str:
    """An n-phalanx finger file: phalanges 30 mm to 20 mm, each stage a = 20, b = 18, c = 7 mm, psi = 101 deg."""
    s = ["[finger]", "lengths = [" + ", ".join(f'"{30 - 10 * i / n:.3g} mm"' for i in range(n)) + "]", "",
         "[transmission]", f'type = "{kind}"']
    if kind == "tendon":
        s.append("pulley_radii = [" + ", ".join(f'"{10 * 0.8 ** i:.3g} mm"' for i in range(n)) + "]")
    else:
        for _ in range(n - 1):
            s += ["[[transmission.stages]]", 'crank_length = "20 mm"', 'coupler_length = "18 mm"',
                  'output_length = "7 mm"', 'output_angle = "101 deg"', 'assembly_mode = "right"']
    s += ["[actuation]", 'torque = "0.3 N*m"', "[[contacts]]",
          "k = [" + ", ".join(f'"{10 - 3 * i / n:.3g} mm"' for i in range(n)) + "]",
          "theta = [" + ", ".join(['"20 deg"'] * (n - 1)) + "]"]
    return "\n".join(s) + ('\n[tolerances]\nlengths = "0.1 mm"\n' if tolerances else "\n")


def test_more_phalanges_than_the_model_cap(tmp_path, capsys):
    err = _exit2(capsys, "analyze", _write(tmp_path, _chain(limits.MAX_PHALANGES + 1)), field="finger.lengths")
    assert "MAX_PHALANGES" in err


def test_robust_of_a_long_cascade_stops_at_its_cap_before_any_work(tmp_path, capsys):
    """12 phalanges, 12 toleranced lengths: (16 + 2^12 + 1) samples and corners x 2^11 range configurations x 11
    stages = 92.6 M cells (it allocated 4.5 GB and took 52 s before); exit 1 naming ROBUST_CELLS, at once."""
    rc, _, err = run(capsys, "robust", _write(tmp_path, _chain(12)), "--samples", "16")
    assert rc == 1 and "ROBUST_CELLS" in err and f"{(16 + 2 ** 12 + 1) * 2 ** 11 * 11:,}" in err, err


def test_robust_of_a_short_cascade_is_under_its_cap():
    """4 phalanges: 400 range points over 3 joints is a 7 x 7 x 7 grid; (2000 + 2^4 + 1) x 343 x 3 stages."""
    from synth.app.api import robust_cost

    assert robust_cost(synth.loads(_chain(4)), 2000) == (2000 + 2 ** 4 + 1) * 7 ** 3 * 3 <= limits.ROBUST_CELLS


def _requirements(n: int) -> str:
    s = ["[transmission]", 'type = "linkage"']
    for _ in range(n - 1):
        s += ["[[transmission.stages]]", 'crank_length = { min = "10 mm", max = "35 mm" }',
              'coupler_length = { min = "10 mm", max = "40 mm" }', 'output_length = "7 mm"',
              'output_angle = "101 deg"', 'assembly_mode = "right"']
    s += ["[parameters]", "lengths = [" + ", ".join(f'"{30 - 10 * i / n:.3g} mm"' for i in range(n)) + "]",
          'actuation_torque = "0.3 N*m"']
    s += ["[[targets]]", "k = [" + ", ".join(f'"{10 - 3 * i / n:.3g} mm"' for i in range(n)) + "]",
          "theta = [" + ", ".join(['"20 deg"'] * (n - 1)) + "]", "[forces]", 'min = "0.1 N"']
    return "\n".join(s) + "\n"


def test_a_cascade_nlp_too_large_to_build_stops_at_its_cap():
    """8 phalanges with a palm (the Python API; files of n phalanges have none) and no cylinder target: the palm
    over a 6^7 = 279,936-configuration grid, 9 points a link, 8 links: over 20 M rows (it ran for minutes, and out of
    memory with more phalanges). CapReached naming NLP_ROWS, before anything is built."""
    import dataclasses

    from synth.model.errors import CapReached

    req = dataclasses.replace(synth.loads(_requirements(8)), palm=-0.01)
    with pytest.raises(CapReached, match="NLP_ROWS") as e:
        synth.design(req)
    assert e.value.value > 6 ** 7 * 8 * 9 and "palm" in str(e.value)


def test_a_cascade_nlp_of_three_phalanges_is_under_its_cap():
    from synth.app.api import nlp_rows

    assert 0 < nlp_rows(synth.load(ROOT / "problems/three_phalanx_linkage_design.toml")) < limits.NLP_ROWS


def test_a_catalogue_search_stops_at_its_node_cap(monkeypatch, capsys):
    """The shipped 3-phalanx catalogue design needs more than 3 nodes: with the cap at 3 it stops with exit 1 naming
    CATALOGUE_NODES (not a result, not a hang)."""
    monkeypatch.setattr(limits, "CATALOGUE_NODES", 3)
    rc, _, err = run(capsys, "design", ROOT / "problems/three_phalanx_catalogue_design.toml")
    assert rc == 1 and "CATALOGUE_NODES = 3" in err, err


def test_more_contacts_than_the_cap(tmp_path, capsys):
    one = "[[contacts]]" + TENDON3.split("[[contacts]]")[1]
    err = _exit2(capsys, "analyze", _write(tmp_path, TENDON3 + one * (limits.MAX_CONTACTS - 1)), field="contacts")
    assert "MAX_CONTACTS" in err


@pytest.mark.parametrize("old, new, field", [('k = ["30 mm", "12 mm", "8 mm"]', 'k = ["30 mm", "12 mm", "-8 mm"]',
                                              "targets[1].k[2]"),
                                             ('theta = ["70 deg", "60 deg"]', 'theta = ["70 deg"]', "targets[1].theta")])
def test_an_error_in_a_later_target_names_that_target(old, new, field, tmp_path, capsys):
    """The second [[targets]] of an n-phalanx requirements file is targets[1] in its error (it was targets[0])."""
    assert DESIGN3.count(old) == 1
    _exit2(capsys, "design", _write(tmp_path, DESIGN3.replace(old, new)), field=field)


@pytest.mark.parametrize("table", ['[tolerances]\nlengths = ["0.1 mm", "0.1 mm", "0.1 mm"]', '[palm]\nheight = "-10 mm"',
                                   '[build]\nclearance = "1 mm"', '[stability]\nclosing_ejection_free = true'])
def test_a_two_phalanx_table_in_an_n_phalanx_requirements_file_says_so(table, tmp_path, capsys):
    """[tolerances], [palm], [build] and [stability] are for 2-phalanx requirements files: an n-phalanx one that has
    one is told so (it was "not a known key; did you mean 'forces'?", or a list of keys)."""
    err = _exit2(capsys, "design", _write(tmp_path, DESIGN3 + "\n" + table + "\n"), field=table[1:table.index("]")])
    assert "is for 2-phalanx requirements files" in err and "did you mean" not in err
