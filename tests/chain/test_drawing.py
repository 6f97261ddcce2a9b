"""Drawings of n-phalanx fingers read back (XML, ezdxf): pins measure the lengths, no text touches another."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from synth.exports.drawing import write
from synth.files.finger_file import load_analysis
from tests.export.test_drawing import seg_in_box, svg_geometry
from tests.test_cli import CHAINS, run

ezdxf = pytest.importorskip("ezdxf")


def lengths(design):
    L = design.finger.lengths
    out = {(f"J{i + 1}", f"J{i + 2}"): L[i] for i in range(design.n - 1)}
    if design.transmission.kind == "linkage":
        for i, s in enumerate(design.transmission.stages, start=2):
            out |= {(f"J{i - 1}", f"A{i}"): s.a, (f"A{i}", f"B{i}"): s.b, (f"J{i}", f"B{i}"): s.c}
    return out


@pytest.mark.parametrize("path", [p for p in CHAINS if "[[contacts]]" in p.read_text()], ids=lambda p: p.name)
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
    want = sorted(np.degrees(th[1:]))
    assert angular == pytest.approx(want, abs=1e-6) or angular == pytest.approx(sorted(th[1:]), abs=1e-9)
    shown = sorted(d.get_measurement() * 1e-3 for d in dims if d.dimtype not in (2, 5))
    want = list(inp.design.finger.lengths) + [v for (p, q), v in lengths(inp.design).items() if not p.startswith("J")
                                             or not q.startswith("J")]
    if inp.design.transmission.kind == "tendon":
        want += list(inp.design.transmission.radii)
    assert shown == pytest.approx(sorted(want), abs=1e-9)


def test_export_svg_from_the_command_line(tmp_path, capsys):
    from tests.test_cli import ROOT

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
    from tests.test_cli import ROOT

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
