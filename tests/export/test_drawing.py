"""Drawings read back by ezdxf and by an XML parser: the pin distances are the design's lengths."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from synth.export.drawing import write
from synth.files.finger_file import load_analysis
from tests.test_cli import ANALYSIS, ROOT, run

ezdxf = pytest.importorskip("ezdxf")


def lengths(design):
    """Pin pairs and the length each must measure [m]."""
    t = design.transmission
    out = {("O", "O1"): design.l1}
    if t.kind == "linkage":
        out |= {("O", "A"): t.a, ("A", "B"): t.b, ("O1", "B"): t.c}
    return out


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_dxf_pins_measure_the_design(path, tmp_path):
    inp = load_analysis(path)
    th = inp.contacts[0].theta2
    f = write(inp.design, th, "dxf", tmp_path / "finger.dxf")
    doc = ezdxf.readfile(f)
    assert doc.units == ezdxf.units.MM
    assert {"outline", "centres", "dimensions"} <= {la.dxf.name for la in doc.layers}
    msp = doc.modelspace()
    points = [np.array(e.dxf.location)[:2] for e in msp.query("POINT[layer=='centres']")]
    pins = {}
    for e in msp.query("TEXT[layer=='centres']"):
        at = np.array(e.dxf.insert)[:2]
        near = min(points, key=lambda p: np.hypot(*(p - at)))
        assert np.hypot(*(near - at)) < 1e-12  # the label sits on its POINT
        pins[e.dxf.text] = near * 1e-3  # mm -> m
    for (p, q), length in lengths(inp.design).items():
        assert math.dist(pins[p], pins[q]) == pytest.approx(length, abs=1e-9)
    # the dimensions measure every length (and l2, the pulley radii), in mm
    shown = sorted(d.get_measurement() * 1e-3 for d in msp.query("DIMENSION[layer=='dimensions']"))
    want = list(lengths(inp.design).values()) + [inp.design.l2]
    if inp.design.transmission.kind == "tendon":
        t = inp.design.transmission
        want += [t.r1, t.r2]
        radii = sorted(c.dxf.radius * 1e-3 for c in msp.query("CIRCLE[layer=='centres']"))
        assert radii == pytest.approx(sorted([t.r1, t.r2]), abs=1e-12)
    assert shown == pytest.approx(sorted(want), abs=1e-9)
    # every plate is a closed contour a laser can cut
    assert all(p.closed for p in msp.query("LWPOLYLINE[layer=='outline']"))


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_svg_pins_measure_the_design(path, tmp_path):
    inp = load_analysis(path)
    f = write(inp.design, inp.contacts[0].theta2, "svg", tmp_path / "finger.svg")
    root = ET.parse(f).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    pins = {c.get("id")[4:]: np.array([float(c.get("cx")), float(c.get("cy"))]) * 1e-3
            for c in root.iterfind(".//s:circle", ns) if c.get("id", "").startswith("pin-")}
    for (p, q), length in lengths(inp.design).items():
        assert math.dist(pins[p], pins[q]) == pytest.approx(length, abs=1e-9)
    texts = {t.get("id"): t.text for t in root.iterfind(".//s:text", ns)}
    assert texts["dim-l1"] == f"l1 = {1e3 * inp.design.l1:.2f} mm"


def test_linkage_pins_sit_where_the_loop_closes(tmp_path):
    """B is the output link's end at θ2 − ψ from O1, and A on the crank circle: geometry by hand."""
    inp = load_analysis(ROOT / "problems/linkage_spring.toml")
    d, th = inp.design, math.radians(45)
    doc = ezdxf.readfile(write(d, th, "dxf", tmp_path / "f.dxf"))
    pins = {e.dxf.text: np.array(e.dxf.insert)[:2] * 1e-3 for e in doc.modelspace().query("TEXT[layer=='centres']")}
    t = d.transmission
    assert pins["B"] == pytest.approx([d.l1 + t.c * math.cos(th - t.psi), t.c * math.sin(th - t.psi)], abs=1e-12)
    A, B = pins["A"], pins["B"]
    # A lies right of the directed line O -> B (assembly mode "right")
    assert B[0] * A[1] - B[1] * A[0] < 0


def test_export_cli(tmp_path, capsys):
    f = ROOT / "problems/linkage_spring.toml"
    for fmt in ("mjcf", "svg", "dxf"):
        rc, _, err = run(capsys, "export", f, "--format", fmt, "--out", tmp_path / f"x.{fmt}")
        assert rc == 0 and (tmp_path / f"x.{fmt}").stat().st_size > 0, err
    rc, _, err = run(capsys, "export", f, "--format", "svg", "--out", tmp_path / "y.svg", "--theta2", "70 deg")
    assert rc == 0 and "70 deg" in err
    rc, _, err = run(capsys, "export", f, "--format", "svg", "--out", tmp_path / "y.svg", "--theta2", "70")
    assert rc == 2 and "--theta2" in err and err.count("\n") == 1
    rc, _, err = run(capsys, "export", f, "--format", "mjcf", "--out", tmp_path / "no" / "dir" / "x.xml")
    assert rc == 2 and "cannot be written" in err
