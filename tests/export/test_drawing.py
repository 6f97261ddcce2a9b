"""Drawings read back by ezdxf and by an XML parser: the pin distances are the design's lengths."""
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from synth.exports.drawing import write
from synth.files.finger_file import load_analysis
from tests.test_cli import ANALYSIS, ROOT, run

ezdxf = pytest.importorskip("ezdxf")
SLOW_DRAWINGS = {"fourbar_psi156.toml", "linkage_spring.toml", "robust_linkage.toml"}  # > 3 s each: CI's slow pass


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
    f = write(inp.design, inp.contacts[0].theta, "dxf", tmp_path / "finger.dxf")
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
    dims = list(msp.query("DIMENSION[layer=='dimensions']"))
    angular = [d for d in dims if d.dimtype in (2, 5)]  # 2-line and 3-point angular dimensions
    shown = sorted(d.get_measurement() * 1e-3 for d in dims if d not in angular)
    want_angles = [th] + ([inp.design.transmission.psi] if inp.design.transmission.kind == "linkage" else [])
    got = sorted(float(d.get_measurement()) for d in angular)  # degrees, or radians: compare both ways
    assert got == pytest.approx(sorted(math.degrees(a) for a in want_angles), abs=1e-6) or \
        got == pytest.approx(sorted(want_angles), abs=1e-9)
    rendered = [e.plain_text() if e.dxftype() == "MTEXT" else e.dxf.text  # the dimensions' text, as drawn
                for b in doc.blocks for e in b if e.dxftype() in ("TEXT", "MTEXT")]
    angle_texts = [t for t in rendered if t.startswith(("θ", "ψ"))]
    assert len(angle_texts) == len(want_angles) and all(t.count("°") == 1 and t.endswith("°") for t in angle_texts)
    titles = " ".join(e.dxf.text for e in msp.query("TEXT[layer=='title']"))
    assert "units: mm, deg" in titles and "scale 1:1" in titles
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
    f = write(inp.design, inp.contacts[0].theta, "svg", tmp_path / "finger.svg")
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
    doc = ezdxf.readfile(write(d, (0.0, th), "dxf", tmp_path / "f.dxf"))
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


def svg_geometry(root):
    """(text boxes, line segments) of a drawing, read from the SVG itself [mm, y up]: a text box is
    0.6 × font size per character wide and 1.25 × font size high, centred (or starting) at its anchor."""
    ns = "{http://www.w3.org/2000/svg}"
    boxes, segs = [], []
    for t in root.iter(ns + "text"):
        fs = float(t.get("font-size"))
        x, y = float(t.get("x")), -float(t.get("y")) + 0.35 * fs
        w, h = 0.6 * fs * len(t.text), 1.25 * fs
        x0 = x if t.get("text-anchor") == "start" else x - w / 2
        boxes.append((t.get("id"), (x0, y - h / 2, x0 + w, y + h / 2)))
    for el in root.iter():
        tag = el.tag.replace(ns, "")
        if tag == "line":
            segs.append(((float(el.get("x1")), float(el.get("y1"))), (float(el.get("x2")), float(el.get("y2")))))
        elif tag == "polyline":
            pts = [tuple(map(float, p.split(","))) for p in el.get("points").split()]
            segs += list(zip(pts, pts[1:]))
        elif tag == "path" and el.get("d", "").startswith("M "):  # the plates (not the arrowhead marker)
            tok = el.get("d").replace("Z", "").split()
            pts, i = [(float(tok[1]), float(tok[2]))], 3
            while i < len(tok):
                if tok[i] == "L":
                    pts.append((float(tok[i + 1]), float(tok[i + 2])))
                    i += 3
                else:  # "A r r 0 0 0 x y": a half circle; sampled
                    r, end = float(tok[i + 1]), (float(tok[i + 6]), float(tok[i + 7]))
                    c = np.add(pts[-1], end) / 2
                    a0 = math.atan2(pts[-1][1] - c[1], pts[-1][0] - c[0])
                    pts += [(c[0] + r * math.cos(a), c[1] + r * math.sin(a)) for a in np.linspace(a0, a0 - math.pi, 13)[1:]]
                    i += 8
            segs += list(zip(pts, pts[1:] + pts[:1]))
        elif tag == "circle" and el.get("id", "").startswith("pitch-"):
            cx, cy, r = float(el.get("cx")), float(el.get("cy")), float(el.get("r"))
            pts = [(cx + r * math.cos(a), cy + r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 49)]
            segs += list(zip(pts, pts[1:]))
    return boxes, segs


def seg_in_box(p, q, b):
    """Does the segment p→q pass through the open box b? (sampled finely: an independent test)"""
    for s in np.linspace(0, 1, 200):
        x, y = p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1])
        if b[0] < x < b[2] and b[1] < y < b[3]:
            return True
    return False


@pytest.mark.parametrize("path", [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_DRAWINGS else p
                                  for p in ANALYSIS + [ROOT / "tests/data/fourbar_psi156.toml"]], ids=lambda p: p.name)
def test_no_text_touches_another_text_or_a_line(path, tmp_path):
    inp = load_analysis(path)
    lo, hi = inp.design.finger.span()
    for th in [c.theta2 for c in inp.contacts] + list(np.linspace(lo, hi, 7)[1:-1]):
        if not inp.design.allowed(th):
            continue
        root = ET.parse(write(inp.design, (0.0, th), "svg", tmp_path / "f.svg",
                              {"file": path.name, "date": "2026-12-15", "version": "0.1.0"})).getroot()
        boxes, segs = svg_geometry(root)
        for i, (a, ba) in enumerate(boxes):
            for b, bb in boxes[i + 1:]:
                assert not (ba[0] < bb[2] and bb[0] < ba[2] and ba[1] < bb[3] and bb[1] < ba[3]), (a, b, th)
            crossing = [s for s in segs if seg_in_box(*s, ba)]
            assert not crossing, (a, th, crossing[:2])


def test_the_drawing_has_arrows_extension_lines_angles_leaders_and_a_title_block(tmp_path):
    ns = {"s": "http://www.w3.org/2000/svg"}
    link = load_analysis(ROOT / "problems/linkage_spring.toml")
    root = ET.parse(write(link.design, (0.0, math.radians(45)), "svg", tmp_path / "l.svg",
                          {"file": "linkage_spring.toml", "date": "2026-12-15", "version": "0.1.0"})).getroot()
    ids = {e.get("id"): e for e in root.iter() if e.get("id")}
    for name in ("l1", "l2", "a", "b", "c"):
        line = ids[f"dimline-{name}"]
        assert line.get("marker-start") == line.get("marker-end") == "url(#arrow)"
        assert f"ext-{name}-0" in ids and f"ext-{name}-1" in ids
    texts = {t.get("id"): t.text for t in root.iterfind(".//s:text", ns)}
    assert texts["dim-theta2"] == "θ2 = 45°" and texts["dim-psi"] == f"ψ = {math.degrees(link.design.transmission.psi):.4g}°"
    title = " ".join(v for k, v in texts.items() if k.startswith("title-"))
    assert "linkage_spring.toml" in title and "2026-12-15" in title and "0.1.0" in title and "scale 1:1" in title
    tendon = load_analysis(ROOT / "problems/fig5_tendon.toml")
    root = ET.parse(write(tendon.design, (0.0, 0.7), "svg", tmp_path / "t.svg")).getroot()
    ids = {e.get("id"): e for e in root.iter() if e.get("id")}
    assert ids["leader-r1"].get("marker-end") == "url(#arrow)" and "leader-r2" in ids
    texts = {t.get("id"): t.text for t in root.iterfind(".//s:text", ns)}
    assert texts["dim-r1"] == "r1 = 9.00 mm" and texts["dim-r2"] == "r2 = 3.00 mm"


@pytest.mark.parametrize("name,springs", [("linkage_spring.toml", {"ks": ("O1", "ks = 20 N·mm/rad")}),
                                          ("three_phalanx_tendon.toml", {"ks3": ("J3", "ks3 = 2 N·mm/rad")}),
                                          ("fig5_tendon.toml", {})])
def test_a_torsion_spring_is_drawn_as_a_coil_at_its_joint_labelled_with_ks(name, springs, tmp_path):
    """The SVG draws each spring of the file (its ks as the file gives it) as a coil round its pin, outside the
    hole, its label within a few font sizes of it or joined to it by a leader; the DXF has both on ``springs``."""
    inp = load_analysis(ROOT / "problems" / name)
    th = np.array(inp.contacts[0].theta)
    root = ET.parse(write(inp.design, th, "svg", tmp_path / "f.svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    pins = {c.get("id")[4:]: (float(c.get("cx")), float(c.get("cy")))
            for c in root.iterfind(".//s:circle", ns) if c.get("id", "").startswith("pin-")}
    coils = {e.get("id")[7:]: [tuple(map(float, p.split(","))) for p in e.get("points").split()]
             for e in root.iterfind(".//s:polyline", ns) if e.get("id", "").startswith("spring-")}
    texts = {t.get("id"): t for t in root.iterfind(".//s:text", ns)}
    assert set(coils) == set(springs)
    for key, (pin, text) in springs.items():
        r = [math.dist(p, pins[pin]) for p in coils[key]]
        assert min(r) > 1e3 * 0.015 * inp.design.l1 and max(r) < 1e3 * 0.2 * inp.design.l1  # round the pin
        t = texts[f"spring-{key}-label"]
        assert t.text == text
        fs, at = float(t.get("font-size")), (float(t.get("x")), -float(t.get("y")))
        near = min(math.dist(at, p) for p in coils[key])
        assert near < 3 * fs + 0.35 * fs * len(text) or root.find(f".//s:line[@id='spring-{key}-leader']", ns) \
            is not None, near / fs
    boxes, segs = svg_geometry(root)  # no text touches another or a line, the coils included
    for i, (a, ba) in enumerate(boxes):
        for b, bb in boxes[i + 1:]:
            assert not (ba[0] < bb[2] and bb[0] < ba[2] and ba[1] < bb[3] and bb[1] < ba[3]), (a, b)
        assert not [s for s in segs if seg_in_box(*s, ba)], a
    msp = ezdxf.readfile(write(inp.design, th, "dxf", tmp_path / "f.dxf")).modelspace()
    assert sorted(e.dxf.text for e in msp.query("TEXT[layer=='springs']")) == sorted(t for _, t in springs.values())
    assert len(msp.query("LWPOLYLINE[layer=='springs']")) == len(springs)
