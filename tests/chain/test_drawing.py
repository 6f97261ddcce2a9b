"""Drawings of n-phalanx fingers read back (XML, ezdxf): pins measure the lengths, no text touches another."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from synth import parts_layout
from synth.exports.drawing import drawn_pose, write
from synth.files.finger_file import load_analysis
from synth.model.errors import InputError
from tests.export.test_drawing import seg_in_box, svg_geometry
from tests.test_cli import CHAINS, PROBLEMS, ROOT, run

ezdxf = pytest.importorskip("ezdxf")


def lengths(design):
    L = design.finger.lengths
    out = {(f"J{i + 1}", f"J{i + 2}"): L[i] for i in range(design.n - 1)}
    if design.transmission.kind == "linkage":
        for i, s in enumerate(design.transmission.stages, start=2):
            out |= {(f"J{i - 1}", f"A{i}"): s.a, (f"A{i}", f"B{i}"): s.b, (f"J{i}", f"B{i}"): s.c}
    return out


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if "soft_gripper_10" in p.name else p
                                  for p in CHAINS if "[[contacts]]" in p.read_text()], ids=lambda p: p.name)
def test_svg_and_dxf_pins_measure_the_design(path, tmp_path):
    inp = load_analysis(path)
    th = np.array(inp.contacts[0].theta)
    root = ET.parse(write(inp.design, th, "svg", tmp_path / "f.svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    pins = {c.get("id")[4:]: np.array([float(c.get("cx")), float(c.get("cy"))]) * 1e-3
            for c in root.iterfind(".//s:circle", ns) if c.get("id", "").startswith("pin-")}
    for (p, q), length in lengths(inp.design).items():
        assert math.dist(pins[p], pins[q]) == pytest.approx(length, abs=1e-9), (p, q)
    boxes, segs = svg_geometry(root)
    for i, (a, ba) in enumerate(boxes):
        for b, bb in boxes[i + 1:]:
            assert not (ba[0] < bb[2] and bb[0] < ba[2] and ba[1] < bb[3] and bb[1] < ba[3]), (a, b)
        assert not [s for s in segs if seg_in_box(*s, ba)], a
    doc = ezdxf.readfile(write(inp.design, th, "dxf", tmp_path / "f.dxf"))
    msp = doc.modelspace()
    dims = list(msp.query("DIMENSION[layer=='dimensions']"))
    angular = sorted(float(d.get_measurement()) for d in dims if d.dimtype in (2, 5))
    psi = [s.psi for s in inp.design.transmission.stages] if inp.design.transmission.kind == "linkage" else []
    want = sorted(np.degrees(np.r_[th[1:], psi]))  # every joint angle and every stage's ψ
    assert angular == pytest.approx(want, abs=1e-6) or angular == pytest.approx(sorted(np.r_[th[1:], psi]), abs=1e-9)
    shown = sorted(d.get_measurement() * 1e-3 for d in dims if d.dimtype not in (2, 5))
    want = list(inp.design.finger.lengths) + [v for (p, q), v in lengths(inp.design).items() if not p.startswith("J")
                                             or not q.startswith("J")]
    if inp.design.transmission.kind == "tendon":
        want += list(inp.design.transmission.radii)
    assert shown == pytest.approx(sorted(want), abs=1e-9)


def test_export_svg_from_the_command_line(tmp_path, capsys):

    rc, _, err = run(capsys, "export", ROOT / "problems/three_phalanx_linkage.toml", "--format", "svg", "--out",
                     tmp_path / "f.svg")
    assert rc == 0 and "theta2 = 34.4 deg, theta3 = 28.6 deg" in err, err  # each joint named, with its unit
    rc, _, err = run(capsys, "export", ROOT / "problems/three_phalanx_linkage.toml", "--format", "svg", "--out",
                     tmp_path / "f.svg", "--theta2", "10 deg")
    assert rc == 2 and err.startswith("synth: error: --theta2")


def test_export_from_python(tmp_path):
    """`synth.export` takes an n-phalanx file as it takes a 2-phalanx one: the MJCF has a hinge per joint, the SVG
    draws the first contact, and θ2 alone is refused: it is no pose of n phalanges."""
    import synth
    from synth.model.errors import InputError

    path = ROOT / "problems/three_phalanx_tendon.toml"
    xml = ET.parse(synth.export(path, tmp_path / "f.xml")).getroot()
    assert [j.get("name") for j in xml.iter("joint") if j.get("type") == "hinge"] == ["theta1", "theta2", "theta3"]
    svg = ET.parse(synth.export(path, tmp_path / "f.svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    texts = {t.get("id"): t.text for t in svg.iterfind(".//s:text", ns)}
    assert texts["dim-theta2"] == "θ2 = 40°" and texts["dim-theta3"] == "θ3 = 30°"
    with pytest.raises(InputError, match="does not give the pose of n phalanges"):
        synth.export(path, tmp_path / "g.svg", theta2=0.3)
    assert not (tmp_path / "g.svg").exists()



def _cut(p, q, a, b):
    """Segments p→q and a→b cross at a point inside both (an independent orientation test)."""
    o = lambda u, v, w: np.sign((v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0]))  # noqa: E731
    return o(a, b, p) * o(a, b, q) < 0 and o(p, q, a) * o(p, q, b) < 0


FINGERS = [p for p in PROBLEMS if "[parameters]" not in p.read_text()]  # every finger file of problems/


@pytest.mark.parametrize("workshop", [False, True], ids=["schematic", "workshop"])
@pytest.mark.parametrize("path", FINGERS, ids=lambda p: p.name)
def test_no_dimension_line_crosses_another_and_every_angle_is_dimensioned(path, workshop, tmp_path):
    """Read from the SVG, drawn schematic and at the workshop's sizes (as ``synth export`` draws it): no two
    dimension lines cross, and no dimension line crosses an extension line or another dimension's extension line
    crosses it, unless both come from one pin; every joint angle θ_i (≥ 2°) and every stage's ψ has its dimension,
    its text the file's value, its label within a few font sizes of its arc or joined to it by a leader."""
    inp = load_analysis(path)
    th = drawn_pose(inp.design, inp.contacts)
    lay = None
    if workshop:
        try:
            lay = parts_layout(path)
        except InputError:  # its [build] cannot be made (soft_gripper_10: pins too big for its pulleys)
            pytest.skip("no workshop layout")
    root = ET.parse(write(inp.design, th, "svg", tmp_path / "f.svg", None, lay)).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    line = lambda e: ((float(e.get("x1")), float(e.get("y1"))), (float(e.get("x2")), float(e.get("y2"))))  # noqa: E731
    lines = {e.get("id"): line(e) for e in root.iterfind(".//s:line", ns)}
    pins = {c.get("id"): (float(c.get("cx")), float(c.get("cy")))
            for c in root.iterfind(".//s:circle", ns) if c.get("id", "").startswith("pin-")}
    pin_of = lambda pt: min(pins, key=lambda k: math.dist(pins[k], pt))  # noqa: E731  an extension line's pin
    dims = {k[8:]: v for k, v in lines.items() if k.startswith("dimline-")}
    exts = {k: (v, pin_of(v[0])) for k, v in lines.items() if k.startswith("ext-")}
    measures = {a: {pin for k, (_, pin) in exts.items() if k.rsplit("-", 1)[0] == f"ext-{a}"} for a in dims}
    assert len(dims) == len(inp.design.finger.lengths) + 3 * (inp.design.transmission.kind == "linkage") * (
        inp.design.n - 1)
    ends = {a: [pins[q] for q in sorted(m)] for a, m in measures.items()}  # the pins each dimension measures
    names, crossed, over_ext = sorted(dims), [], []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            # two links that cross in the drawing (they lie in different layers) may have crossing dimensions
            if not measures[a] & measures[b] and _cut(*dims[a], *dims[b]) and not _cut(*ends[a], *ends[b]):
                crossed.append((a, b))
        over_ext += [(a, k) for k, (e, pin) in exts.items() if pin not in measures[a] and _cut(*dims[a], *e)
                     and not _cut(*ends[a], *ends[k.rsplit("-", 1)[0][4:]])]
    assert crossed == [], crossed
    assert over_ext == [], over_ext
    texts = {t.get("id")[4:]: t for t in root.iterfind(".//s:text", ns) if t.get("id", "").startswith("dim-")}
    want = {f"theta{i + 1}": th[i] for i in range(1, inp.design.n) if abs(th[i]) >= math.radians(2)}
    if inp.design.transmission.kind == "linkage":
        for i, s in enumerate(inp.design.transmission.stages, start=2):
            want[f"psi{i}" if inp.design.n > 2 else "psi"] = s.psi
    for name, value in want.items():
        assert name in texts, name
        assert texts[name].text.split(" = ")[1] == f"{math.degrees(value):.4g}°"
        arc = [tuple(map(float, p.split(","))) for p in
               root.find(f".//s:polyline[@id='angle-{name}']", ns).get("points").split()]
        fs = float(texts[name].get("font-size"))
        at = (float(texts[name].get("x")), -float(texts[name].get("y")))
        near = min(math.dist(at, p) for p in arc)
        assert near < 4 * fs + 0.35 * fs * len(texts[name].text) or \
            root.find(f".//s:line[@id='angle-{name}-leader']", ns) is not None, (name, near / fs)
