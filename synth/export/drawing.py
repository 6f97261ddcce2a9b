"""Dimensioned 2-D drawings of a design at one θ2: SVG (``xml.etree``) and DXF (``ezdxf``, mm).

The finger is drawn assembled, θ1 = 0, in the base frame (O at the origin, x along the proximal
phalanx), every length in mm:
  - phalanges: plates from their joint to their end, their contact face on the phalanx line (as in
    the MuJoCo model), a pin hole at each joint;
  - a tendon's pulleys as pitch circles r1 at O and r2 at O1;
  - a four-bar's crank OA, coupler AB and output link O1B as slotted plates around their pins.
DXF layers: ``outline`` (what a laser cuts: plate contours and pin holes), ``centres`` (a POINT and
its name at every pin centre, pitch circles), ``dimensions`` (aligned and radius dimensions).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import Design
from ..errors import InputError
from .mjcf import THICKNESS, pose

PLATE = 0.06  # half-width of a link plate, × l1
HOLE = 0.015  # pin hole radius, × l1
LAYERS = {"outline": 7, "centres": 1, "dimensions": 3}  # DXF colour index per layer


@dataclass(frozen=True)
class Plate:
    """One part: a straight plate from `start` to `end` [m] with pin holes at `pins` (name → point)."""

    name: str
    start: tuple[float, float]
    end: tuple[float, float]
    pins: dict[str, tuple[float, float]]
    phalanx: bool  # a phalanx (rectangle below its contact face) or a link (stadium around its pins)


@dataclass(frozen=True)
class Drawing:
    """Everything drawn, in metres; ``dims`` are (label, p, q) aligned dimensions."""

    plates: list[Plate]
    pitch_circles: list[tuple[str, tuple[float, float], float]]  # (name, centre, radius)
    dims: list[tuple[str, tuple[float, float], tuple[float, float]]]
    theta2: float
    thickness: float
    half_width: float
    hole: float


def geometry(design: Design, theta2: float) -> Drawing:
    """The parts of `design` at θ2 (θ1 = 0): pins, plates, pitch circles and dimensions."""
    l1, l2, t = design.l1, design.l2, design.transmission
    O, O1 = (0.0, 0.0), (l1, 0.0)
    tip = (l1 + l2 * math.cos(theta2), l2 * math.sin(theta2))
    plates = [Plate("proximal", O, O1, {"O": O, "O1": O1}, True),
              Plate("distal", O1, tip, {"O1": O1}, True)]
    circles, dims = [], [("l1", O, O1), ("l2", O1, tip)]
    if t.kind == "tendon":
        circles = [("r1", O, t.r1), ("r2", O1, t.r2)]
    else:
        p = pose(design, theta2)
        A = (t.a * math.cos(p.crank), t.a * math.sin(p.crank))
        B = (l1 + t.c * math.cos(theta2 - t.psi), t.c * math.sin(theta2 - t.psi))
        plates += [Plate("crank", O, A, {"O": O, "A": A}, False), Plate("coupler", A, B, {"A": A, "B": B}, False),
                   Plate("output", O1, B, {"O1": O1, "B": B}, False)]
        dims += [("a", O, A), ("b", A, B), ("c", O1, B)]
    return Drawing(plates, circles, dims, float(theta2), THICKNESS * l1, PLATE * l1, HOLE * l1)


def _normal(p, q):
    d = np.subtract(q, p)
    d = d / np.hypot(*d)
    return np.array([-d[1], d[0]])


def outline(plate: Plate, dr: Drawing) -> list[tuple[float, float, float]]:
    """Closed contour of a plate as (x, y, bulge) vertices [m]; bulge −1 is a clockwise half circle (DXF)."""
    p, q = np.array(plate.start), np.array(plate.end)
    n = _normal(p, q)
    if plate.phalanx:  # the contact face on the phalanx line, the plate behind it
        pts = [p, q, q - dr.thickness * n, p - dr.thickness * n]
        return [(float(x), float(y), 0.0) for x, y in pts]
    w = dr.half_width
    return [(*(p + w * n), 0.0), (*(q + w * n), -1.0), (*(q - w * n), 0.0), (*(p - w * n), -1.0)]


# -- SVG ---------------------------------------------------------------------------------------------
def _mm(x: float) -> str:
    return f"{1e3 * x:.6f}"


def svg(design: Design, theta2: float) -> ET.ElementTree:
    """The drawing as SVG in mm (y up in the design, down in SVG: a group flips it)."""
    dr = geometry(design, theta2)
    pts = np.array([v[:2] for pl in dr.plates for v in outline(pl, dr)] +
                   [(c[0] + sx * r, c[1] + sy * r) for _, c, r in dr.pitch_circles for sx in (-1, 1) for sy in (-1, 1)])
    pad = 0.25 * design.l1
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    size = hi - lo
    root = ET.Element("svg", xmlns="http://www.w3.org/2000/svg", width=f"{1e3 * size[0]:.3f}mm",
                      height=f"{1e3 * size[1]:.3f}mm",
                      viewBox=f"{_mm(lo[0])} {_mm(-hi[1])} {_mm(size[0])} {_mm(size[1])}")
    ET.SubElement(root, "title").text = (f"synth finger at theta2 = {math.degrees(theta2):.4g} deg, lengths in mm")
    g = ET.SubElement(root, "g", id="finger", transform="scale(1,-1)")
    stroke = {"fill": "none", "stroke": "black", "stroke-width": f"{0.004e3 * design.l1:.4f}"}
    lay = {name: ET.SubElement(g, "g", id=name) for name in LAYERS}
    for pl in dr.plates:
        v = outline(pl, dr)
        d = f"M {_mm(v[0][0])} {_mm(v[0][1])} "
        for (_, _, b), (x1, y1, _) in zip(v, v[1:] + v[:1]):
            if b:
                r = _mm(dr.half_width)
                d += f"A {r} {r} 0 0 0 {_mm(x1)} {_mm(y1)} "
            else:
                d += f"L {_mm(x1)} {_mm(y1)} "
        ET.SubElement(lay["outline"], "path", id=pl.name, d=d + "Z", **stroke)
        for name, (x, y) in pl.pins.items():
            ET.SubElement(lay["outline"], "circle", id=f"{pl.name}-hole-{name}", cx=_mm(x), cy=_mm(y),
                          r=_mm(dr.hole), **stroke)
    for name, (x, y) in {k: v for pl in dr.plates for k, v in pl.pins.items()}.items():
        ET.SubElement(lay["centres"], "circle", id=f"pin-{name}", cx=_mm(x), cy=_mm(y), r=_mm(dr.hole / 4),
                      fill="red")
        _svg_text(lay["centres"], f"label-{name}", name, (x, y + 1.5 * dr.hole), design)
    for name, (x, y), r in dr.pitch_circles:
        ET.SubElement(lay["centres"], "circle", id=f"pitch-{name}", cx=_mm(x), cy=_mm(y), r=_mm(r),
                      **(stroke | {"stroke": "blue", "stroke-dasharray": "2 1"}))
        _svg_text(lay["dimensions"], f"dim-{name}", f"{name} = {1e3 * r:.2f} mm", (x + r, y - r), design)
    for name, p, q in dr.dims:
        off = 1.8 * dr.half_width * _normal(p, q)
        a, b = np.add(p, off), np.add(q, off)
        ET.SubElement(lay["dimensions"], "line", id=f"dimline-{name}", x1=_mm(a[0]), y1=_mm(a[1]), x2=_mm(b[0]),
                      y2=_mm(b[1]), **(stroke | {"stroke": "green"}))
        length = math.dist(p, q)
        _svg_text(lay["dimensions"], f"dim-{name}", f"{name} = {1e3 * length:.2f} mm", tuple((a + b) / 2), design)
    ET.indent(root)
    return ET.ElementTree(root)


def _svg_text(parent, id_, text, at, design):
    # text is drawn upright: undo the group's flip around its own anchor
    el = ET.SubElement(parent, "text", id=id_, x=_mm(at[0]), y=_mm(-at[1]), transform="scale(1,-1)",
                       **{"font-size": f"{0.06e3 * design.l1:.3f}", "font-family": "sans-serif"})
    el.text = text


# -- DXF ---------------------------------------------------------------------------------------------
def dxf(design: Design, theta2: float):
    """The drawing as an ezdxf document in mm (``pip install -e '.[dxf]'``)."""
    try:
        import ezdxf
    except ImportError:
        raise InputError("--format", "dxf", "needs ezdxf, which is not installed",
                         "install the extra: pip install -e '.[dxf]'") from None
    dr = geometry(design, theta2)
    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    for name, colour in LAYERS.items():
        doc.layers.add(name, color=colour)
    msp = doc.modelspace()

    def mm(p):
        return (1e3 * p[0], 1e3 * p[1])

    for pl in dr.plates:
        msp.add_lwpolyline([(1e3 * x, 1e3 * y, 0, 0, b) for x, y, b in outline(pl, dr)], format="xyseb",
                           close=True, dxfattribs={"layer": "outline"})
        for x, y in pl.pins.values():
            msp.add_circle(mm((x, y)), 1e3 * dr.hole, dxfattribs={"layer": "outline"})
    text_h = 0.04e3 * design.l1
    for name, p in {k: v for pl in dr.plates for k, v in pl.pins.items()}.items():
        msp.add_point(mm(p), dxfattribs={"layer": "centres"})
        msp.add_text(name, height=text_h, dxfattribs={"layer": "centres", "insert": mm(p)})
    for name, c, r in dr.pitch_circles:
        msp.add_circle(mm(c), 1e3 * r, dxfattribs={"layer": "centres", "linetype": "DASHED"})
        msp.add_radius_dim(center=mm(c), radius=1e3 * r, angle=45, dimstyle="EZ_RADIUS",
                           override={"dimtxt": text_h, "dimpost": f"<> mm ({name})", "dimdec": 2, "dimlfac": 1},
                           dxfattribs={"layer": "dimensions"}).render()
    for name, p, q in dr.dims:
        msp.add_aligned_dim(p1=mm(p), p2=mm(q), distance=1.8e3 * dr.half_width, dimstyle="EZDXF",
                            override={"dimtxt": text_h, "dimpost": f"{name} = <> mm", "dimdec": 2, "dimlfac": 1},
                            dxfattribs={"layer": "dimensions"}).render()
    return doc


def write(design: Design, theta2: float, fmt: str, path: str | Path) -> Path:
    """Write the drawing as ``svg`` or ``dxf`` to path."""
    path = Path(path)
    if fmt == "svg":
        path.write_text(ET.tostring(svg(design, theta2).getroot(), encoding="unicode") + "\n")
    else:
        dxf(design, theta2).saveas(path)
    return path
