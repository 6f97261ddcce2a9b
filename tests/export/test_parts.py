"""The parts' layout and the workshop drawings, without build123d: the [build] sizes, input errors that name the
part, every printed part drawn with its holes, and the layout's pins at the design's lengths for every example."""
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import synth
from synth.files.workshop import DEFAULTS, Workshop
from synth.model.errors import InputError
from tests.test_cli import PROBLEMS, ROOT, run

LINKAGE2 = ROOT / "problems/linkage_spring.toml"
TENDON3 = ROOT / "problems/three_phalanx_tendon.toml"


def with_build(tmp_path, path, lines: str):
    """The finger file at ``path`` with its [build] table replaced by ``lines``."""
    text = re.sub(r"\n\[build\].*?(?=\n\[|\Z)", "\n", path.read_text(), flags=re.S)
    p = tmp_path / path.name
    p.write_text(text + "\n[build]\n" + lines + "\n")
    return p


def test_workshop_defaults_are_the_documented_ones():
    """docs/parts.md gives each [build] key's default as Workshop() has it."""
    doc = (ROOT / "docs/parts.md").read_text()
    w = Workshop()
    for key in DEFAULTS:
        v = getattr(w, key)
        shown = f"{v:g} kg/m^3" if key == "density" else f"{v * 1e3:g} mm"
        assert f'{key} = "{shown}"' in doc, key


@pytest.mark.parametrize("build, field, words", [
    ('pin_diameter = "12 mm"', "build.pin_diameter", "the output"),  # c = 10 mm: two 12.2 mm bores overlap
    ('fit_clearance = "1.9 mm"\npin_diameter = "1 mm"', "build.fit_clearance", "the pin"),
    ('pin_diameter = ["3 mm", "3 mm", "3 mm"]', "build.pin_diameter", "3 pins for 2 joints"),
    ('thickness = "0.1 mm"', "build.thickness", "outside"),
    ('wall = "9 mm"\nthickness = "10 mm"', "build.pin_diameter", "phalanx 1"),  # the joints' cheeks leave phalanx 1 no room
    ('thickness = "1 mm"\nwall = "2 mm"', "build.thickness", "dowel"),  # a blind hole needs plate below it
])
def test_sizes_a_part_cannot_be_made_at_are_input_errors(tmp_path, capsys, build, field, words):
    """A pin, a wall or a plate that the four-bar finger cannot be made with: exit 2, one line naming the [build]
    key, its value and the part, before build123d is loaded."""
    rc, _, err = run(capsys, "export", with_build(tmp_path, LINKAGE2, build), "--format", "stl", "--out",
                     tmp_path / "out")
    assert rc == 2, err
    line = [x for x in err.splitlines() if x.startswith("synth: error:")]
    assert len(line) == 1 and field in line[0] and words in line[0], err
    assert "loading build123d" not in err


def test_a_pulley_too_small_for_its_pin_names_the_joint_and_the_fix(tmp_path, capsys):
    """r3 = 1.02 mm round a 3 mm pin: exit 2 naming joint 3 and a pin diameter on which the tendon runs instead; that
    fix, taken as given, lays the finger out with the tendon on the pin (its centre at r3)."""
    p = with_build(tmp_path, TENDON3, "")
    rc, _, err = run(capsys, "export", p, "--format", "stl", "--out", tmp_path / "out")
    assert rc == 2 and "joint 3" in err and "pulley_radii[2]" in err
    fix = re.search(r"pin_diameter = (\[.*\])", err).group(1)
    lay = synth.parts_layout(with_build(tmp_path, TENDON3, f"pin_diameter = {fix}"))
    d3 = lay.workshop.pins(3)[2]
    assert d3 / 2 + lay.workshop.tendon_diameter / 2 == pytest.approx(1.02e-3, abs=1e-5)
    assert "pulley3" not in [q.name for q in lay.parts]



def test_every_pulley_too_small_for_its_pin_is_named_at_once(tmp_path, capsys):
    """r2 = 1.2 mm and r3 = 0.3 mm round 3 mm pins: one error naming both joints. Joint 2 gets a pin the tendon runs
    on (applied, the finger lays out with no pulley there); joint 3's radius is below what even the least pin (0.5 mm)
    allows with a 0.5 mm tendon (0.5 mm), and the error says so."""
    text = re.sub(r"pulley_radii = \[.*?\]", 'pulley_radii = ["6 mm", "1.2 mm", "0.3 mm"]', TENDON3.read_text())
    src = tmp_path / "src.toml"
    src.write_text(text)
    rc, _, err = run(capsys, "export", with_build(tmp_path, src, ""), "--format", "stl", "--out", tmp_path / "out")
    assert rc == 2 and "joints 2, 3" in err and "pulley_radii[1]" in err and "pulley_radii[2]" in err, err
    assert "give joint 3 a pulley radius of at least 0.5 mm" in err, err
    fix = re.search(r"pin_diameter = (\[.*?\])", err).group(1)
    assert json.loads(fix)[1] == "1.9 mm" and json.loads(fix)[2] == "3 mm"  # 2 (r2 − tendon/2); joint 3 as it was
    good = re.sub(r"pulley_radii = \[.*?\]", 'pulley_radii = ["6 mm", "1.2 mm", "1.02 mm"]', TENDON3.read_text())
    src.write_text(good)
    rc, _, err = run(capsys, "export", with_build(tmp_path, src, ""), "--format", "stl", "--out", tmp_path / "out")
    assert rc == 2 and "joints 2, 3" in err and "give joint" not in err, err
    fix = re.search(r"pin_diameter = (\[.*?\])", err).group(1)
    lay = synth.parts_layout(with_build(tmp_path, src, f"pin_diameter = {fix}"))
    assert not {"pulley2", "pulley3"} & {q.name for q in lay.parts}

EXAMPLES = [p for p in PROBLEMS if "[parameters]" not in p.read_text() and "[[targets]]" not in p.read_text()]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_lays_out_or_says_why(path):
    """Each finger file of problems/ either lays out, with each phalanx's joint bores l_i apart and every bore of its
    pin + fit clearance, or is refused with an input error naming a [build] key (never another exception)."""
    f = synth.load(path)
    try:
        lay = synth.parts_layout(f)
    except InputError as e:
        assert str(e).startswith("build."), e
        return
    L, g = f.design.finger.lengths, lay.workshop.fit_clearance
    phal = [p for p in lay.parts if p.kind == "phalanx"]
    assert len(phal) == f.design.n
    for i, p in enumerate(phal[:-1]):
        a, b = [q.at for q in p.pins if not q.name.startswith(("stop", "dowel"))]
        assert math.dist(a, b) == pytest.approx(L[i], abs=1e-5)
    for p in lay.parts:
        for q in p.pins:
            if not q.name.startswith("mount"):  # the base's mounting holes are screw clearances
                assert q.bore == pytest.approx(q.diameter + g, abs=1e-12), (p.name, q.name)


def test_build_sizes_round_trip_through_the_finger_file(tmp_path):
    """[build] read from a finger file is written back by to_toml and reads again the same."""
    p = with_build(tmp_path, LINKAGE2, 'thickness = "4 mm"\nwall = "1.5 mm"\npin_diameter = "2.5 mm"')
    f = synth.load(p)
    assert f.workshop.thickness == pytest.approx(4e-3) and f.workshop.wall == pytest.approx(1.5e-3)
    again = synth.loads(synth.to_toml(f))
    assert again.workshop == f.workshop


def test_requirements_build_sizes_reach_the_design(tmp_path):
    """A requirements file's [build] thickness and pin_diameter are the workshop of the finger its design writes."""
    from synth.files.requirements_file import requirements_from
    from synth.files.toml import read_toml

    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_multi_object.toml").read_text().replace(
        '[build]\n', '[build]\nthickness = "4 mm"\npin_diameter = "2 mm"\n'))
    req = requirements_from(read_toml(p), p.parent)
    assert req.build.workshop.thickness == pytest.approx(4e-3)
    assert req.build.workshop.pin_diameter == pytest.approx(2e-3)
    assert req.build.clearance == pytest.approx(1e-3)


# -- drawings ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["svg", "dxf", pytest.param("pdf", marks=pytest.mark.slow)])  # pdf: 3.5 s
def test_a_drawing_per_printed_part(tmp_path, capsys, fmt):
    """--parts: one drawing per printed part and the assembly; each part's drawing gives every bore's diameter
    (the pin's plus the fit clearance, computed here) and the plate thickness."""
    if fmt == "dxf":
        pytest.importorskip("ezdxf")
    out = tmp_path / "drawings"
    rc, _, err = run(capsys, "export", LINKAGE2, "--format", fmt, "--parts", "--out", out)
    assert rc == 0, err
    f = synth.load(LINKAGE2)
    lay = synth.parts_layout(f)
    w = f.workshop
    assert sorted(x.name for x in out.iterdir()) == sorted([f"{p.name}.{fmt}" for p in lay.parts] + [f"assembly.{fmt}"])
    if fmt == "pdf":
        assert all(x.read_bytes()[:5] == b"%PDF-" for x in out.iterdir())
        return
    for p in lay.parts:
        if fmt == "svg":
            text = " ".join(t.strip() for t in re.findall(r">([^<]+)</text>", (out / f"{p.name}.svg").read_text()))
            dia = "\u00d8"
        else:
            import ezdxf

            doc = ezdxf.readfile(out / f"{p.name}.dxf")
            text = " ".join(e.dxf.text for e in doc.modelspace().query("TEXT"))
            dia = "%%c"
        assert f"{w.thickness * 1e3:g} mm" in text, p.name
        for q in p.pins:
            if q.name.startswith("mount"):
                continue
            assert f"{dia}{(q.diameter + w.fit_clearance) * 1e3:.2f}" in text, (p.name, q.name)


def test_the_finger_drawing_gives_holes_and_thickness(tmp_path, capsys):
    """The assembly drawing (SVG): every joint hole drawn at the pin + fit clearance, and its diameter and the plate
    thickness written."""
    out = tmp_path / "finger.svg"
    rc, _, err = run(capsys, "export", LINKAGE2, "--format", "svg", "--out", out)
    assert rc == 0, err
    svg = out.read_text()
    w = synth.load(LINKAGE2).workshop
    r = (w.pin_diameter + w.fit_clearance) / 2 * 1e3
    holes = [float(x) for x in re.findall(r'id="[a-z]+-hole-[A-Za-z0-9]+" cx="[-0-9.]+" cy="[-0-9.]+" r="([0-9.]+)"',
                                          svg)]
    assert holes and np.allclose(holes, r, atol=1e-6)
    assert f"\u00d8{2 * r:.2f}" in svg and f"plates {w.thickness * 1e3:g} mm thick" in svg


@settings(max_examples=40, deadline=None)
@given(t=st.sampled_from([0.5, 1, 2, 3, 6, 12]), wall=st.sampled_from([0.2, 0.5, 1, 3]),
       g=st.sampled_from([0, 0.05, 0.2, 1]), pin=st.sampled_from([0.5, 1, 2, 3, 6]),
       tendon=st.sampled_from([0.1, 0.5, 2]), path=st.sampled_from([LINKAGE2, TENDON3, ROOT / "problems/fig5_tendon.toml",
                                                                  ROOT / "problems/three_phalanx_linkage.toml"]))
def test_any_sizes_lay_out_or_are_an_input_error(t, wall, g, pin, tendon, path):
    """Whatever the [build] sizes, the layout is made or refused with an input error naming a [build] key (the CLI's
    exit 2), never another exception."""
    text = re.sub(r"\n\[build\].*?(?=\n\[|\Z)", "\n", path.read_text(), flags=re.S)
    f = synth.loads(text + f'\n[build]\nthickness = "{t} mm"\nwall = "{wall} mm"\nfit_clearance = "{g} mm"\n'
                    f'pin_diameter = "{pin} mm"\ntendon_diameter = "{tendon} mm"\n')
    try:
        lay = synth.parts_layout(f)
    except InputError as e:
        assert str(e).startswith("build."), e
        return
    assert all(h.z1 > h.z0 for h in lay.hardware)  # every pin, spacer and spring has a length


@pytest.mark.parametrize("args, words", [
    (("--format", "stl", "--out", "finger.stl"), "go into a directory"),
    (("--format", "step", "--out", "finger.stl"), "use --format stl, or --out finger.step"),
    (("--format", "svg", "--pose", "open", "--out", "f.svg"), "use it with --format step"),
    (("--format", "step", "--pose", "contact 7", "--out", "f.step"), 'give "contact 0" to "contact 1"'),
    (("--format", "mjcf", "--meshes", "nothing", "--out", "f.xml"), "has no parts.json"),
    (("--format", "dxf", "--parts", "--out", "f.dxf"), "go into a directory"),
])
def test_export_options_that_do_not_fit_are_input_errors(tmp_path, capsys, monkeypatch, args, words):
    """Options that contradict each other or the path: exit 2 with the fix, before any solid is built."""
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(capsys, "export", LINKAGE2, *args)
    assert rc == 2 and words in err and "loading build123d" not in err, err
