"""Dimensioned 2-D drawings of a design at one pose: SVG (``xml.etree``) and DXF (``ezdxf``, mm).

The finger is drawn assembled, θ1 = 0, in the base frame (O at the origin, x along phalanx 1), every length in mm:
  - phalanges: plates from their joint to their end, their contact face on the phalanx line (as in
    the MuJoCo model), a pin hole at each joint;
  - a tendon's pulleys as pitch circles r_i at joint i;
  - each four-bar's crank, coupler and output link as slotted plates around their pins.
Pins and parts keep the paper's names for two phalanges (O, O1, A, B; proximal, distal, crank, coupler, output;
a, b, c), numbered ones for n (J1…Jn, A_i, B_i; phalanx_i, crank_i, …; a_i, b_i, c_i).
DXF layers: ``outline`` (what a laser cuts: plate contours and pin holes), ``centres`` (a POINT and
its name at every pin centre, pitch circles), ``dimensions`` (aligned, radius and angular dimensions), ``springs``
(a torsion spring's coil round its pin, labelled with its ks).
"""
from __future__ import annotations

import contextlib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.design import Design
from ..model.errors import InputError
from .mjcf import THICKNESS, Names, loop_angles, reference_pose
from .sketch import coil, spring_text, springs_of

PLATE = 0.06  # half-width of a link plate, × l1
HOLE = 0.015  # pin hole radius, × l1
LAYERS = {"outline": 7, "centres": 1, "dimensions": 3, "springs": 6}  # DXF colour index per layer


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
    theta2: float  # θ_n [rad], the last joint (the paper's θ2), named in the SVG title
    thickness: float
    half_width: float
    hole: float
    holes: dict | None = None  # pin name → bore radius [m] (the workshop's); None: ``hole`` everywhere
    notes: tuple[str, ...] = ()  # title-block rows: plate thickness, bores
    springs: tuple[tuple[str, str, tuple[float, float]], ...] = ()  # (pin, label "ks = …", centre [m]) per spring

    def hole_at(self, name: str) -> float:
        """The radius [m] of the hole at pin ``name``."""
        return (self.holes or {}).get(name, self.hole)


def _joints(design: Design, theta) -> list[tuple[float, float]]:
    """Joints 1..n and the fingertip [m] at joint angles θ (n,) [rad], drawn with θ1 = 0."""
    phi = np.cumsum(np.r_[0.0, np.asarray(theta, float)[1:]])
    J = [(0.0, 0.0)]
    for length, a in zip(design.finger.lengths, phi):
        J.append((J[-1][0] + length * math.cos(a), J[-1][1] + length * math.sin(a)))
    return J


def geometry(design: Design, theta, lay=None) -> Drawing:
    """The parts of ``design`` at joint angles θ (n,) [rad] (θ1 first, drawn at 0): pins, plates, pitch circles and
    dimensions l_i, r_i (tendon) or, per four-bar stage i, its crank from joint i − 1 to A, coupler A to B and
    output link from joint i to B, with a, b, c. The paper's link plates have a hole at both pins, a cascade's at
    A_i, B_i only. ``lay`` (:func:`synth.exports.parts.layout`): the workshop's sizes, the phalanges as deep as the
    parts, the links as wide, each hole its bore, and the plate thickness and bores in the title block; without it
    the plates are drawn to a schematic scale of l1."""
    theta = np.r_[0.0, np.asarray(theta, float)[1:]]
    L, n, nm, tr = design.finger.lengths, design.n, Names(design.n), design.transmission
    J, phi = _joints(design, theta), np.cumsum(theta)
    pin = [nm.joint(i) for i in range(1, n + 1)]
    plates = [Plate(nm.phalanx(i + 1), J[i], J[i + 1], {pin[i]: J[i]} | ({pin[i + 1]: J[i + 1]} if i < n - 1 else {}),
                    True) for i in range(n)]
    dims = [(f"l{i + 1}", J[i], J[i + 1]) for i in range(n)]
    circles = []
    if tr.kind == "tendon":
        circles = [(f"r{i + 1}", J[i], r) for i, r in enumerate(tr.radii)]
    else:
        loops = loop_angles(design, theta)
        for i, (kappa, _) in loops.items():  # stage i on phalanx i − 1, its output link at joint i
            s, sfx, base, out = tr.stages[i - 2], nm.stage(i), J[i - 2], J[i - 1]
            ahead = loops[i + 1][0] if i < n else 0.0  # the next stage's crank, one body with this output link
            A = (base[0] + s.a * math.cos(phi[i - 2] + kappa), base[1] + s.a * math.sin(phi[i - 2] + kappa))
            ang = phi[i - 2] + theta[i - 1] + ahead - s.psi
            B = (out[0] + s.c * math.cos(ang), out[1] + s.c * math.sin(ang))
            a_, b_ = f"A{sfx}", f"B{sfx}"
            ends = nm.paper  # the paper's plates: a hole at each end
            plates += [Plate(f"crank{sfx}", base, A, ({pin[i - 2]: base} if ends else {}) | {a_: A}, False),
                       Plate(f"coupler{sfx}", A, B, ({a_: A} if ends else {}) | {b_: B}, False),
                       Plate(f"output{sfx}", out, B, {pin[i - 1]: out, b_: B} if ends else {}, False)]
            dims += [(f"a{sfx}", base, A), (f"b{sfx}", A, B), (f"c{sfx}", out, B)]
    springs = tuple((pin[j - 1], spring_text(j, n, ks), J[j - 1]) for j, ks in springs_of(design))
    if lay is None:
        return Drawing(plates, circles, dims, float(theta[-1]), THICKNESS * L[0], PLATE * L[0], HOLE * L[0],
                       springs=springs)
    holes = {q.name: q.bore / 2 for p in lay.parts for q in p.pins}
    links = [c.r for p in lay.parts if p.kind in ("crank", "coupler", "rocker", "output") for c in p.slabs[0].add]
    w = lay.workshop
    by = {}
    for pl in plates:
        for name in pl.pins:
            by.setdefault(round(2e3 * holes.get(name, HOLE * L[0]), 4), []).append(name)
    notes = (f"plates {1e3 * w.thickness:.4g} mm thick; phalanges {1e3 * lay.width:.4g} mm wide, "
             f"{1e3 * lay.depth:.4g} mm deep", *(f"bores {DIA}{d:.2f} mm at {', '.join(dict.fromkeys(ns))}"
                                                 for d, ns in sorted(by.items())))
    return Drawing(plates, circles, dims, float(theta[-1]), lay.depth, max(links) if links else PLATE * L[0],
                   min(holes.values()), holes, notes, springs)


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


CHAR = 0.6  # text width per character, × font size (sans-serif)
LINE_H = 1.25  # text box height, × font size
DIA = "\u00d8"  # the diameter sign before a hole's size (Ø)


@dataclass
class Sheet:
    """The drawing's layout in mm (y up): every line drawn as segments and every text box placed so far,
    so that each new label is put where it touches neither."""

    fs: float  # font size [mm]
    segments: list = None
    boxes: list = None

    dims: list = None  # the dimension lines placed so far
    exts: list = None  # and their extension lines
    faults: dict = None  # name → its placement's fault: 0 clean, 10 per crossing level, 3 for a leader

    def __post_init__(self):
        self.segments, self.boxes, self.dims, self.exts, self.faults = [], [], [], [], {}

    def uncrossed(self, line, exts, pins, level: int = 0) -> bool:
        """A dimension line (between ``pins``) crosses no dimension line placed (levels 0 and 1) nor, at level 0,
        an extension line from another pin, and its extension lines no dimension line of another pin (lines of one
        pin may cross: they meet there)."""
        if level >= 2:
            return True
        if any(_cut(*line, *d) for d, dp in self.dims if not set(pins) & set(dp)):
            return False
        return level == 1 or not (any(_cut(*line, *e) for e, pin in self.exts if pin not in pins) or
                                  any(_cut(*e, *d) for e, pin in zip(exts, pins) for d, dp in self.dims if pin not in dp))

    def dimension(self, line, exts, pins) -> None:
        self.dims.append((line, pins))
        self.exts += list(zip(exts, pins))

    def box(self, text: str, at, fs: float | None = None) -> tuple[float, float, float, float]:
        f = fs or self.fs
        w, h = CHAR * f * len(text), LINE_H * f
        return (at[0] - w / 2, at[1] - h / 2, at[0] + w / 2, at[1] + h / 2)

    def free(self, box, segments=()) -> bool:
        """The box touches no box placed and no segment drawn; the new segments cross no box placed."""
        m = 0.15 * self.fs
        grown = (box[0] - m, box[1] - m, box[2] + m, box[3] + m)
        if any(_overlap(grown, b) for b in self.boxes):
            return False
        if any(_crosses(p, q, grown) for p, q in (*self.segments, *segments)):
            return False
        return not any(_crosses(p, q, (b[0] - m, b[1] - m, b[2] + m, b[3] + m)) for p, q in segments for b in self.boxes)

    def clear(self, segments) -> bool:
        """The segments cross no box placed."""
        m = 0.15 * self.fs
        return not any(_crosses(p, q, (b[0] - m, b[1] - m, b[2] + m, b[3] + m)) for p, q in segments for b in self.boxes)

    def line(self, p, q):
        self.segments.append((tuple(map(float, p)), tuple(map(float, q))))

    def polyline(self, pts):
        for p, q in zip(pts, pts[1:]):
            self.line(p, q)


def _overlap(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _cut(p, q, a, b) -> bool:
    """The segments p→q and a→b cross at a point inside both (touching ends do not count)."""
    def side(u, v, w):
        return (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
    d1, d2, d3, d4 = side(a, b, p), side(a, b, q), side(p, q, a), side(p, q, b)
    return d1 * d2 < 0 and d3 * d4 < 0


def _crosses(p, q, box) -> bool:
    """The segment p→q enters the box (Liang–Barsky clipping)."""
    x0, y0, x1, y1 = box
    dx, dy = q[0] - p[0], q[1] - p[1]
    lo, hi = 0.0, 1.0
    for d, e in ((-dx, p[0] - x0), (dx, x1 - p[0]), (-dy, p[1] - y0), (dy, y1 - p[1])):
        if d == 0:
            if e < 0:
                return False
        else:
            t = e / d
            if d < 0:
                lo = max(lo, t)
            else:
                hi = min(hi, t)
            if lo > hi:
                return False
    return True


def _arc(c, r, a0, a1, n=24):
    return [(c[0] + r * math.cos(a), c[1] + r * math.sin(a)) for a in np.linspace(a0, a1, n)]


def svg(design: Design, theta, title: dict | None = None, lay=None) -> ET.ElementTree:
    """The drawing at joint angles θ (n,) [rad] as SVG in mm (y up in the design, down in SVG): outlines, pins,
    pitch circles, aligned dimensions with extension lines and arrowheads, radius leaders, the joint angle (and
    the paper's ψ) dimensions and a title block (``title``: file, date, version), no text touching another text
    or a line; with ``lay`` (:func:`synth.exports.parts.layout`) at the workshop's sizes, each hole's diameter
    beside it."""
    dr = geometry(design, theta, lay)
    return _svg_of(dr, design.l1, angle_specs(design, theta, True), _title_rows(design, theta, title or {}) +
                   list(dr.notes))


def angle_specs(design: Design, theta, labelled: bool) -> list[tuple]:
    """The angle dimensions at joint angles θ (n,) [rad]: θ_i at joint i from phalanx i − 1 to phalanx i (with
    ``labelled``, the SVG's, only where |θ_i| ≥ 2°: there is no arc to draw, and the title block gives θ), and the
    paper's ψ at O1 from the output link to the distal phalanx. Each (name, text, centre [m], from, to [rad],
    radius [m]) with ``labelled``, else (symbol, centre, from, to, radius) for ezdxf."""
    theta = np.r_[0.0, np.asarray(theta, float)[1:]]
    L, phi, J = design.finger.lengths, np.cumsum(theta), _joints(design, theta)
    out = []
    for i in range(1, design.n):
        if labelled and abs(theta[i]) < math.radians(2):
            continue
        sym = f"θ{i + 1}"
        head = (f"theta{i + 1}", f"{sym} = {math.degrees(theta[i]):.4g}°") if labelled else (sym,)
        out.append((*head, J[i], float(phi[i - 1]), float(phi[i]), 0.45 * L[i]))
    t, nm = design.transmission, Names(design.n)
    if t.kind == "linkage":  # stage i's ψ at joint i, from its output link to the body it is fixed to (as geometry)
        loops = loop_angles(design, theta)
        for i in range(2, design.n + 1):
            s, sfx = t.stages[i - 2], nm.stage(i)
            ref = float(phi[i - 1]) + (loops[i + 1][0] if i < design.n else 0.0)  # the phalanx, or the next crank
            head = (f"psi{sfx}", f"ψ{sfx} = {math.degrees(s.psi):.4g}°") if labelled else (f"ψ{sfx}",)
            out.append((*head, J[i - 1], ref - s.psi, ref, 0.7 * s.c))
    return out


def _svg_of(dr: Drawing, l_ref: float, angle_specs, rows: list[str]) -> ET.ElementTree:
    """The SVG of a Drawing: ``l_ref`` [m] sets the font and the strokes; ``angle_specs`` (name, text, centre [m],
    from [rad], to [rad], radius [m]) are drawn first, then the aligned dimensions (the longest first), the leaders
    and the pin labels; ``rows`` fill the title block. Where a dimension crosses another, or a label needs a
    leader, the one at fault is tried first (the label placed before it may take the spot its lines need), as long
    as that places the drawing better (:attr:`Sheet.faults`)."""
    order = [("angle", a) for a in angle_specs] + [("dim", d) for d in sorted(
        dr.dims, key=lambda d: -math.dist(d[1], d[2]))]  # the longest first: the most constrained
    best = _place(dr, l_ref, order)
    for _ in range(len(order)):
        cost = sum(best[0].faults.values())
        if not cost:
            break
        tries = [[it for it in order if it[1][0] == name] + [it for it in order if it[1][0] != name]
                 for name, f in best[0].faults.items() if f]
        placed = min(((_place(dr, l_ref, o), o) for o in tries), key=lambda t: sum(t[0][0].faults.values()))
        if sum(placed[0][0].faults.values()) >= cost:
            break
        best, order = placed
    return _svg_tree(l_ref, rows, dr, *best)


def _place(dr: Drawing, l_ref: float, order):
    """Every line and label of a Drawing placed on a Sheet [mm]: the outlines, the pitch circles, the angles and
    aligned dimensions in ``order`` (("angle", spec) or ("dim", (name, p, q))), the radius leaders, the pin
    labels."""
    sh = Sheet(fs=0.045 * 1e3 * l_ref)
    P = lambda pt: (1e3 * pt[0], 1e3 * pt[1])  # noqa: E731  metres → mm
    items = []  # (kind, attributes) in drawing order, mm, y up
    for pl in dr.plates:
        v = [(1e3 * x, 1e3 * y, b) for x, y, b in outline(pl, dr)]
        pts = []
        for (x0, y0, bulge), (x1, y1, _) in zip(v, v[1:] + v[:1]):
            if bulge:  # a half circle around the pin between these two corners
                c = ((x0 + x1) / 2, (y0 + y1) / 2)
                a0 = math.atan2(y0 - c[1], x0 - c[0])
                pts += _arc(c, math.hypot(x0 - c[0], y0 - c[1]), a0, a0 - math.pi, 12)
            else:
                pts += [(x0, y0), (x1, y1)]
        sh.polyline(pts)
        items.append(("outline", pl.name, v))
    pins = {k: P(v) for pl in dr.plates for k, v in pl.pins.items()}
    for _, c, r in dr.pitch_circles:
        sh.polyline(_arc(P(c), 1e3 * r, 0, 2 * math.pi, 48))
    coils = []  # a torsion spring: a coil round its pin, outside its hole
    for name, text, c in dr.springs:
        r0 = 1.5 * 1e3 * dr.hole_at(name)
        coils.append((name, text, coil(P(c), r0, r0 + 0.6 * sh.fs)))
        sh.polyline(coils[-1][2])
    centroid = np.mean([p for _, _, v in items for p in [(x, y) for x, y, _ in v]], axis=0)
    dims, angles = [], []
    for kind, it in order:
        if kind == "angle":
            name, text, c, a0, a1, r = it
            angles.append(_angle(sh, name, text, P(c), a0, a1, 1e3 * r))
        else:
            name, p, q = it
            dims.append(_aligned(sh, name, P(p), P(q), 1e3 * dr.half_width, centroid))
    leaders = [_leader(sh, name, P(c), 1e3 * r) for name, c, r in dr.pitch_circles]
    springs = [(name, pts, _beside(sh, text, pts[0], math.dist(pts[0], pts[-1]))) for name, text, pts in coils]
    # each pin's name, and with the workshop's sizes its hole's diameter beside it ("J2 Ø3.20")
    pin_labels = [_pin_label(sh, name if dr.holes is None else f"{name} {DIA}{2e3 * dr.hole_at(name):.2f}", at,
                             1e3 * dr.hole_at(name)) for name, at in pins.items()]
    return sh, items, pins, dims, leaders, angles, pin_labels, springs


def _aligned(sh: Sheet, name, p, q, w, centroid):
    """An aligned dimension of p→q: its offset, extension lines and label, placed on the free side first."""
    pins = (tuple(np.round(p, 6)), tuple(np.round(q, 6)))  # [mm]
    p, q = np.array(p), np.array(q)
    n = _normal(p, q)
    out = 1.0 if np.dot((p + q) / 2 - centroid, n) >= 0 else -1.0
    text = f"{name} = {math.dist(p, q):.2f} mm"
    fits = None
    for level, k, side in [(lv, k, side) for lv in (0, 1, 2) for k in (1.8, 3.0, 4.4, 6.0, 8.0, 10.0, 13.0, 17.0)
                           for side in (out, -out)]:  # offsets that cross no dimension first, then no dimension line
        off = side * k * w * n
        a, b = p + off, q + off
        g = 0.25 * w * side * n  # extension lines: a gap from the part, an overshoot past the dimension line
        ext = [(p + g, a + 1.2 * g), (q + g, b + 1.2 * g)]
        line, exts = (tuple(a), tuple(b)), [tuple(map(tuple, e)) for e in ext]
        if not sh.uncrossed(line, exts, pins, level):
            continue  # it would cross a dimension placed before
        if fits is None and sh.clear([line, *exts]):
            fits = (a, b, ext, level)
        for t in (0.5, 0.3, 0.7):
            mid = a + t * (b - a)
            box0 = sh.box(text, (0, 0))
            reach = abs((box0[2] - box0[0]) / 2 * n[0]) + abs((box0[3] - box0[1]) / 2 * n[1]) + 0.4 * sh.fs
            at = mid + side * reach * n
            box = sh.box(text, at)
            if sh.free(box, [(tuple(a), tuple(b))] + ext):
                sh.boxes.append(box)
                sh.line(a, b)
                for e in ext:
                    sh.line(*e)
                sh.dimension(line, exts, pins)
                sh.faults[name] = 10 * level
                return name, tuple(a), tuple(b), ext, text, tuple(at), None
    if fits is None:  # every offset crosses a label: the farthest one, whose lines cross it
        a, b = p + out * k * w * n, q + out * k * w * n
        g = 0.25 * w * out * n
        fits = (a, b, [(p + g, a + 1.2 * g), (q + g, b + 1.2 * g)], 2)
    a, b, ext, level = fits  # crowded: the label on the nearest free spot, with a leader to the dimension line
    mid = tuple((a + b) / 2)
    at, box, lead = _free_spot(sh, text, mid, [(tuple(a), tuple(b)), *ext])
    sh.boxes.append(box)
    for seg in ((tuple(a), tuple(b)), *ext, lead):
        sh.line(*seg)
    sh.dimension((tuple(a), tuple(b)), [tuple(map(tuple, e)) for e in ext], pins)
    sh.faults[name] = 10 * level + 3
    return name, tuple(a), tuple(b), ext, text, tuple(at), lead


def _leader_to(sh: Sheet, m, box):
    """A leader from m to the edge of a label's box, stopping short of it."""
    g = 0.4 * sh.fs
    return (tuple(m), (min(max(m[0], box[0] - g), box[2] + g), min(max(m[1], box[1] - g), box[3] + g)))


def _free_spot(sh: Sheet, text, m, segments=()):
    """(at, box, leader) of a label for the point m where nothing else is: the nearest free spot of a spiral around
    m, else beyond everything drawn (a crowded drawing gets a long leader, never a failure)."""
    for at in _spiral(m, sh.fs):
        box = sh.box(text, at)
        lead = _leader_to(sh, m, box)
        if sh.free(box, [*segments, lead]):
            return at, box, lead
    xs = [x for s in sh.segments for x, _ in s] + [b[2] for b in sh.boxes] + [m[0]]
    ys = [y for s in sh.segments for _, y in s] + [b[3] for b in sh.boxes] + [m[1]]
    w = CHAR * sh.fs * len(text)
    at = (max(xs) + w / 2 + sh.fs, max(ys) + LINE_H * sh.fs)  # above and right of every line and label
    box = sh.box(text, at)
    return at, box, _leader_to(sh, m, box)


def _leader(sh: Sheet, name, c, r):
    """A radius leader: an arrow from outside onto the circle at some angle, a shoulder, the label."""
    text = f"{name} = {r:.2f} mm"
    for length in (1.0, 1.8, 2.8, 4.0):
        for deg in (45, 135, -45, -135, 90, -90, 0, 180, 22, 158, -22, -158):
            u = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
            tip = np.array(c) + r * u
            knee = tip + length * 2 * sh.fs * u
            shoulder = knee + np.array([math.copysign(1.5 * sh.fs, u[0] or 1), 0.0])
            w = CHAR * sh.fs * len(text)
            at = shoulder + np.array([math.copysign(w / 2 + 0.3 * sh.fs, u[0] or 1), 0.0])
            box = sh.box(text, at)
            segs = [(tuple(knee), tuple(tip)), (tuple(knee), tuple(shoulder))]
            if sh.free(box, segs):
                sh.boxes.append(box)
                for s in segs:
                    sh.line(*s)
                return name, tuple(tip), tuple(knee), tuple(shoulder), text, tuple(at)
    u = np.array([math.sqrt(0.5), math.sqrt(0.5)])  # crowded: from 45 deg to the nearest free spot
    tip = np.array(c) + r * u
    knee = tip + 2 * sh.fs * u
    at, box, lead = _free_spot(sh, text, tuple(knee), [(tuple(knee), tuple(tip))])
    sh.boxes.append(box)
    sh.line(tuple(knee), tuple(tip))
    sh.line(*lead)
    return name, tuple(tip), tuple(knee), lead[1], text, tuple(at)


def _angle(sh: Sheet, name, text, c, a0, a1, r):
    """An angle dimension at c from direction a0 to a1 [rad]: reference lines, an arc with arrowheads, the
    label beyond its middle (or, where that is crowded, on the nearest free spot with a leader to the arc)."""
    lo, hi = min(a0, a1), max(a0, a1)
    mid = (lo + hi) / 2
    w = CHAR * sh.fs * len(text)
    fits = None
    for k in (1.0, 1.3, 1.7, 2.2, 3.0, 0.75, 4.0, 0.5, 5.5):
        rr = k * r
        arc = _arc(c, rr, lo, hi, 24)
        ref = [(tuple(c), (c[0] + 1.15 * rr * math.cos(a), c[1] + 1.15 * rr * math.sin(a))) for a in (a0, a1)]
        segs = list(zip(arc, arc[1:])) + ref
        if fits is None and sh.clear(segs):
            fits = (arc, ref, segs)
        for extra in (1.0, 1.6, 2.4, 3.5):
            d = rr + extra * sh.fs + abs(w / 2 * math.cos(mid))
            at = (c[0] + d * math.cos(mid), c[1] + d * math.sin(mid))
            box = sh.box(text, at)
            if sh.free(box, segs):
                sh.boxes.append(box)
                sh.polyline(arc)
                for s in ref:
                    sh.line(*s)
                sh.faults[name] = 0
                return name, arc, ref, text, at, None
    arc, ref, segs = fits or (_arc(c, r, lo, hi, 24), [], [])
    m = arc[len(arc) // 2]
    at, box, lead = _free_spot(sh, text, m, segs)  # the leader stops short of the label
    sh.boxes.append(box)
    sh.polyline(arc)
    for s in ref + [lead]:
        sh.line(*s)
    sh.faults[name] = 3
    return name, arc, ref, text, at, lead


def _spiral(c, step, turns: int = 400):
    """Points on a spiral around c, outwards: candidate spots for a label where the usual ones are taken."""
    for i in range(1, turns):
        a, rr = 0.5 * i, step * (1.0 + 0.12 * i)
        yield (c[0] + rr * math.cos(a), c[1] + rr * math.sin(a))


def _beside(sh: Sheet, text, c, r):
    """A label just outside the circle of radius r round c, on the first free side; else on the nearest free spot
    with a leader (:func:`_free_spot`): (text, at, leader or None)."""
    w, h = CHAR * sh.fs * len(text), LINE_H * sh.fs

    def spots():
        for extra in (0.4, 1.2, 2.4):
            for deg in (-45, -135, 45, 135, -90, 90, 0, 180, -22, -158, 22, 158):
                u = (math.cos(math.radians(deg)), math.sin(math.radians(deg)))
                d = r + extra * sh.fs + abs(u[0]) * w / 2 + abs(u[1]) * h / 2
                yield (c[0] + d * u[0], c[1] + d * u[1])
    return _first_free(sh, text, spots(), c)


def _pin_label(sh: Sheet, name, at, hole):
    """A pin's name beside it, on the first free spot of a growing ring around it; farther out, with a leader."""
    w = CHAR * sh.fs * len(name)

    def spots():
        for ring in (1.0, 1.8, 2.8):
            for deg in (45, 135, -45, -135, 90, -90, 0, 180):
                u = (math.cos(math.radians(deg)), math.sin(math.radians(deg)))
                yield (at[0] + u[0] * (hole + ring * (w / 2 + 0.4 * sh.fs)), at[1] + u[1] * (hole + ring * 0.9 * sh.fs))
    return _first_free(sh, name, spots(), at)


def _first_free(sh: Sheet, text, spots, near):
    """The label at the first of ``spots`` where it overlaps nothing drawn, else on the free spot nearest ``near``
    with a leader: (text, at, leader or None); its box is taken."""
    for at in spots:
        box = sh.box(text, at)
        if sh.free(box):
            sh.boxes.append(box)
            return text, at, None
    at, box, lead = _free_spot(sh, text, near)
    sh.boxes.append(box)
    sh.line(*lead)
    return text, at, lead


def _svg_tree(l_ref, rows, dr, sh, items, pins, dims, leaders, angles, pin_labels, springs):
    fs = sh.fs
    ys = [y for s in sh.segments for _, y in s] + [b[1] for b in sh.boxes] + [b[3] for b in sh.boxes]
    xs = [x for s in sh.segments for x, _ in s] + [b[0] for b in sh.boxes] + [b[2] for b in sh.boxes]
    tw = max(CHAR * fs * len(r) for r in rows) + 2 * fs
    th_ = 1.35 * fs * len(rows) + fs
    x1, y0 = max(xs), min(ys) - 2 * fs  # below the drawing, flush right
    tb = (x1 - tw, y0 - th_, x1, y0)
    lo = (min(min(xs), tb[0]) - 2 * fs, tb[1] - 2 * fs)
    hi = (max(xs) + 2 * fs, max(ys) + 2 * fs)
    size = (hi[0] - lo[0], hi[1] - lo[1])
    root = ET.Element("svg", xmlns="http://www.w3.org/2000/svg", width=f"{size[0]:.3f}mm", height=f"{size[1]:.3f}mm",
                      viewBox=f"{lo[0]:.4f} {-hi[1]:.4f} {size[0]:.4f} {size[1]:.4f}")
    ET.SubElement(root, "title").text = f"synth finger at theta2 = {math.degrees(dr.theta2):.4g} deg, lengths in mm"
    defs = ET.SubElement(root, "defs")
    mk = ET.SubElement(defs, "marker", id="arrow", viewBox="0 0 10 10", refX="10", refY="5",
                       markerWidth=f"{0.9 * fs:.4f}", markerHeight=f"{0.9 * fs:.4f}", markerUnits="userSpaceOnUse",
                       orient="auto-start-reverse")
    ET.SubElement(mk, "path", d="M0,1 L10,5 L0,9 z", fill="green")
    g = ET.SubElement(root, "g", id="finger", transform="scale(1,-1)")
    sw = f"{0.004 * 1e3 * l_ref:.4f}"
    stroke = {"fill": "none", "stroke": "black", "stroke-width": sw}
    thin = stroke | {"stroke": "green", "stroke-width": f"{0.5 * float(sw):.4f}"}
    lay = {name: ET.SubElement(g, "g", id=name) for name in (*LAYERS, "title")}
    for _, name, v in items:
        d = f"M {v[0][0]:.6f} {v[0][1]:.6f} "
        for (_, _, b), (x, y, _) in zip(v, v[1:] + v[:1]):
            r = f"{1e3 * dr.half_width:.6f}"
            d += f"A {r} {r} 0 0 0 {x:.6f} {y:.6f} " if b else f"L {x:.6f} {y:.6f} "
        ET.SubElement(lay["outline"], "path", id=name, d=d + "Z", **stroke)
    for pl in dr.plates:
        for name, (x, y) in pl.pins.items():
            ET.SubElement(lay["outline"], "circle", id=f"{pl.name}-hole-{name}", cx=_mm(x), cy=_mm(y),
                          r=_mm(dr.hole_at(name)),
                          **stroke)
    for name, (x, y) in pins.items():
        ET.SubElement(lay["centres"], "circle", id=f"pin-{name}", cx=f"{x:.6f}", cy=f"{y:.6f}",
                      r=f"{1e3 * dr.hole / 4:.6f}", fill="red")
    for name, at, lead in pin_labels:
        _svg_text(lay["centres"], f"label-{name.split()[0]}", name, at, fs)
        if lead is not None:
            (p, q) = lead
            ET.SubElement(lay["centres"], "line", id=f"label-{name.split()[0]}-leader", x1=f"{p[0]:.6f}", y1=f"{p[1]:.6f}",
                          x2=f"{q[0]:.6f}", y2=f"{q[1]:.6f}", **(thin | {"stroke": "red"}))
    for name, (x, y), r in dr.pitch_circles:
        ET.SubElement(lay["centres"], "circle", id=f"pitch-{name}", cx=_mm(x), cy=_mm(y), r=_mm(r),
                      **(stroke | {"stroke": "blue", "stroke-dasharray": "2 1"}))
    for _, pts, (text, at, lead) in springs:
        key = text.split()[0]
        ET.SubElement(lay["springs"], "polyline", id=f"spring-{key}", points=" ".join(f"{x:.6f},{y:.6f}" for x, y in pts),
                      **(stroke | {"stroke": "#c2185b", "stroke-width": thin["stroke-width"]}))
        _svg_text(lay["springs"], f"spring-{key}-label", text, at, fs)
        if lead is not None:
            ET.SubElement(lay["springs"], "line", id=f"spring-{key}-leader", x1=f"{lead[0][0]:.6f}",
                          y1=f"{lead[0][1]:.6f}", x2=f"{lead[1][0]:.6f}", y2=f"{lead[1][1]:.6f}",
                          **(thin | {"stroke": "#c2185b"}))
    for name, a, b, ext, text, at, lead in dims:
        ET.SubElement(lay["dimensions"], "line", id=f"dimline-{name}", x1=f"{a[0]:.6f}", y1=f"{a[1]:.6f}",
                      x2=f"{b[0]:.6f}", y2=f"{b[1]:.6f}", **thin, **{"marker-start": "url(#arrow)",
                                                                   "marker-end": "url(#arrow)"})
        for i, (p, q) in enumerate(ext + ([lead] if lead else [])):
            ET.SubElement(lay["dimensions"], "line", id=f"ext-{name}-{i}" if i < 2 else f"leader-{name}",
                          x1=f"{p[0]:.6f}", y1=f"{p[1]:.6f}", x2=f"{q[0]:.6f}", y2=f"{q[1]:.6f}", **thin)
        _svg_text(lay["dimensions"], f"dim-{name}", text, at, fs)
    for name, tip, knee, shoulder, text, at in leaders:
        ET.SubElement(lay["dimensions"], "polyline", id=f"leader-{name}",
                      points=" ".join(f"{x:.6f},{y:.6f}" for x, y in (shoulder, knee, tip)),
                      **thin, **{"marker-end": "url(#arrow)"})
        _svg_text(lay["dimensions"], f"dim-{name}", text, at, fs)
    for name, arc, ref, text, at, lead in angles:
        ET.SubElement(lay["dimensions"], "polyline", id=f"angle-{name}",
                      points=" ".join(f"{x:.6f},{y:.6f}" for x, y in arc),
                      **thin, **{"marker-start": "url(#arrow)", "marker-end": "url(#arrow)"})
        for i, (p, q) in enumerate(ref):
            ET.SubElement(lay["dimensions"], "line", id=f"angle-{name}-ref-{i}", x1=f"{p[0]:.6f}", y1=f"{p[1]:.6f}",
                          x2=f"{q[0]:.6f}", y2=f"{q[1]:.6f}", **(thin | {"stroke-dasharray": "3 1.5"}))
        if lead is not None:
            (p, q) = lead
            ET.SubElement(lay["dimensions"], "line", id=f"angle-{name}-leader", x1=f"{p[0]:.6f}", y1=f"{p[1]:.6f}",
                          x2=f"{q[0]:.6f}", y2=f"{q[1]:.6f}", **thin)
        _svg_text(lay["dimensions"], f"dim-{name}", text, at, fs)
    ET.SubElement(lay["title"], "rect", id="title-block", x=f"{tb[0]:.4f}", y=f"{tb[1]:.4f}", width=f"{tw:.4f}",
                  height=f"{th_:.4f}", **stroke)
    for i, row in enumerate(rows):
        y = tb[3] - (i + 0.5) * 1.35 * fs - 0.5 * fs
        _svg_text(lay["title"], f"title-{i}", row, (tb[0] + fs, y), fs, anchor="start")
    ET.indent(root)
    return ET.ElementTree(root)


def _svg_text(parent, id_, text, at, fs, anchor="middle"):
    """Text centred on ``at`` [mm, y up] (or starting there), upright (the group's flip undone around it)."""
    el = ET.SubElement(parent, "text", id=id_, x=f"{at[0]:.4f}", y=f"{-at[1] + 0.35 * fs:.4f}", transform="scale(1,-1)",
                       **{"font-size": f"{fs:.4f}", "font-family": "sans-serif", "text-anchor": anchor})
    el.text = text


# -- DXF ---------------------------------------------------------------------------------------------
def dxf(design: Design, theta, title: dict | None = None, lay=None):
    """The drawing at joint angles θ (n,) [rad] as an ezdxf document in mm (``pip install -e '.[dxf]'``): aligned and
    radius dimensions (ezdxf draws their extension lines, arrows and leaders), angular dimensions of every joint
    angle (and the paper's ψ), and a title block on its own layer; with ``lay`` at the workshop's sizes, each
    hole's diameter on the layer ``holes``."""
    dr = geometry(design, theta, lay)
    return _dxf_of(dr, design.l1, angle_specs(design, theta, False), _title_rows(design, theta, title or {}) +
                   list(dr.notes))


def _dxf_of(dr: Drawing, l_ref: float, angle_specs, rows: list[str]):
    """The ezdxf document of a Drawing: ``angle_specs`` (symbol, centre [m], from, to [rad], radius [m]); ``rows``
    fill the title block."""
    try:
        import ezdxf
        from ezdxf import bbox
    except ImportError:
        raise InputError("--format", "dxf", "needs ezdxf, which is not installed",
                         "install the extra: pip install -e '.[dxf]'") from None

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
        for name, (x, y) in pl.pins.items():
            msp.add_circle(mm((x, y)), 1e3 * dr.hole_at(name), dxfattribs={"layer": "outline"})
    text_h = 0.04e3 * l_ref
    if dr.holes is not None:
        doc.layers.add("holes", color=3)
        for name, p in {k: v for pl in dr.plates for k, v in pl.pins.items()}.items():
            r = dr.hole_at(name)
            msp.add_text(f"%%c{2e3 * r:.2f}", height=0.6 * text_h,
                         dxfattribs={"layer": "holes", "insert": (1e3 * (p[0] + r) + 0.3 * text_h, 1e3 * (p[1] - r)
                                                                  - 0.9 * text_h)})
    for name, p in {k: v for pl in dr.plates for k, v in pl.pins.items()}.items():
        msp.add_point(mm(p), dxfattribs={"layer": "centres"})
        msp.add_text(name, height=text_h, dxfattribs={"layer": "centres", "insert": mm(p)})
    for name, c, r in dr.pitch_circles:
        msp.add_circle(mm(c), 1e3 * r, dxfattribs={"layer": "centres", "linetype": "DASHED"})
        msp.add_radius_dim(center=mm(c), radius=1e3 * r, angle=45, dimstyle="EZ_RADIUS",
                           override={"dimtxt": text_h, "dimpost": f"<> mm ({name})", "dimdec": 2, "dimlfac": 1},
                           dxfattribs={"layer": "dimensions"}).render()
    for name, text, c in dr.springs:  # a coil round the pin, its ks beside it
        r0 = 1.5 * 1e3 * dr.hole_at(name)
        msp.add_lwpolyline(coil(mm(c), r0, r0 + 0.6 * text_h), dxfattribs={"layer": "springs"})
        msp.add_text(text, height=0.8 * text_h, dxfattribs={"layer": "springs", "insert": (
            mm(c)[0] + r0 + 0.9 * text_h, mm(c)[1] - r0 - 1.6 * text_h)})
    for i, (name, p, q) in enumerate(dr.dims):
        msp.add_aligned_dim(p1=mm(p), p2=mm(q), distance=(1.8 + 1.2 * (i % 2)) * 1e3 * dr.half_width, dimstyle="EZDXF",
                            override={"dimtxt": text_h, "dimpost": f"{name} = <> mm", "dimdec": 2, "dimlfac": 1},
                            dxfattribs={"layer": "dimensions"}).render()
    for symbol, c, a0, a1, r in angle_specs:
        lo, hi = sorted((a0, a1))
        msp.add_angular_dim_cra(center=mm(c), radius=1e3 * r, start_angle=math.degrees(lo),
                                end_angle=math.degrees(hi), distance=0.2 * 1e3 * r, dimstyle="EZ_CURVED",
                                override={"dimtxt": text_h, "dimpost": f"{symbol} = <>",  # ezdxf writes the ° itself
                                          "dimadec": 1}, dxfattribs={"layer": "dimensions"}).render()

    doc.layers.add("title", color=7)
    ext = bbox.extents(msp)
    w = max(len(r) for r in rows) * 0.75 * text_h + 2 * text_h
    x0, top = ext.extmax.x - w, ext.extmin.y - 2 * text_h
    h = (1.6 * len(rows) + 1) * text_h
    msp.add_lwpolyline([(x0, top), (x0 + w, top), (x0 + w, top - h), (x0, top - h)], close=True,
                       dxfattribs={"layer": "title"})
    for i, row in enumerate(rows):
        msp.add_text(row, height=text_h, dxfattribs={"layer": "title", "insert": (x0 + text_h, top - 1.6 * (i + 1) * text_h)})
    return doc


def _title_rows(design: Design, theta, title: dict) -> list[str]:
    """The title block: file, date, version, units and scale, the pose."""
    th = np.asarray(theta, float)[1:]
    kind = design.transmission.kind
    pose = (f"theta2 = {math.degrees(th[0]):.4g} deg, theta1 = 0; {kind}" if Names(design.n).paper else
            f"{design.n} phalanges, {kind}; theta2..n = {', '.join(f'{math.degrees(t):.4g}' for t in th)} deg, theta1 = 0")
    return ["synth: finger drawing", f"file: {title.get('file', '-')}", f"date: {title.get('date', '-')}",
            f"synth {title.get('version', '')}".rstrip(), "units: mm, deg", "scale 1:1", pose]


def drawn_pose(design: Design, contacts=(), theta2: float | None = None) -> np.ndarray:
    """The joint angles θ (n,) [rad] a finger is drawn at: (0, θ2) when ``theta2`` [rad] is given (two phalanges
    only: it does not give the pose of n), else the first contact's, else the reference pose
    (:func:`synth.exports.mjcf.reference_pose`)."""
    if theta2 is None:
        return reference_pose(design, contacts[:1])
    if design.n > 2:
        raise InputError("--theta2", f"{math.degrees(theta2):.4g} deg", "does not give the pose of n phalanges",
                         "the drawing shows the first contact (or the straight finger)")
    if not design.allowed(theta2):
        lim = design.finger
        where = (f"outside the joint limits {math.degrees(lim.theta2_min):.4g} .. {math.degrees(lim.theta2_max):.4g} deg"
                 if lim.limited and not lim.theta2_min <= theta2 <= lim.theta2_max else "where the linkage cannot close")
        raise InputError("--theta2", f"{math.degrees(theta2):.4g} deg", f"is {where}", "give a theta2 the finger reaches")
    return np.array([0.0, float(theta2)])


def write(design: Design, theta, fmt: str, path: str | Path, title: dict | None = None, lay=None) -> Path:
    """Write the drawing at joint angles θ (n,) [rad] (θ1 first; drawn at 0) as ``svg``, ``dxf`` or ``pdf`` to path;
    ``title``: the title block's file, date and version; ``lay``: the workshop's sizes
    (:func:`synth.exports.parts.layout`)."""
    path = Path(path)
    if fmt == "svg":
        path.write_text(ET.tostring(svg(design, theta, title, lay).getroot(), encoding="unicode") + "\n")
    elif fmt == "pdf":
        pdf_of_svg(svg(design, theta, title, lay), path)
    else:
        dxf(design, theta, title, lay).saveas(path)
    return path


# -- PDF ---------------------------------------------------------------------------------------------
PT = 72 / 25.4  # points per mm


def pdf_of_svg(tree: ET.ElementTree, path: str | Path) -> Path:
    """The SVG drawings this module writes, drawn again with matplotlib into a vector PDF at 1:1 (mm): paths of
    lines and half circles, circles, lines, polylines with arrowheads, the title block and the text."""
    from matplotlib.figure import Figure  # a Figure of its own: the user's backend is left alone
    from matplotlib.patches import Circle as MCircle
    from matplotlib.patches import Polygon as MPolygon
    from matplotlib.patches import Rectangle

    root = tree.getroot()
    x0, ny1, w, h = (float(v) for v in root.get("viewBox").split())
    y1 = -ny1
    fig = Figure(figsize=(w / 25.4, h / 25.4))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(x0, x0 + w)
    ax.set_ylim(y1 - h, y1)
    ax.set_aspect("equal")
    ax.axis("off")
    arrow = None
    for el in root.iter():
        if el.tag.endswith("marker"):
            arrow = float(el.get("markerWidth"))
    defs = {id(e) for d in root.iter() if d.tag.endswith("defs") for e in d.iter()}  # the arrowhead: drawn below

    def style(el):
        lw = float(el.get("stroke-width", "0.2")) * PT
        dash = el.get("stroke-dasharray")
        ls = (0, tuple(float(x) * PT / lw for x in dash.split())) if dash else "-"
        return {"color": el.get("stroke", "black"), "lw": lw, "ls": ls}

    def heads(el, pts):
        if arrow is None:
            return
        for end, which in ((0, "marker-start"), (-1, "marker-end")):
            if el.get(which) and len(pts) > 1:
                tip, prev = np.array(pts[end]), np.array(pts[1 if end == 0 else -2])
                u = tip - prev
                u = u / (np.hypot(*u) or 1.0)
                nrm = np.array([-u[1], u[0]])
                base = tip - arrow * u
                ax.add_patch(MPolygon([tip, base + 0.4 * arrow * nrm, base - 0.4 * arrow * nrm], closed=True,
                                      color=el.get("stroke", "green"), lw=0))

    for el in root.iter():
        tag = el.tag.rsplit("}", 1)[-1]
        if id(el) in defs:
            continue
        if tag == "path":
            tok = el.get("d").replace(",", " ").split()
            pts, k, cur = [], 0, None
            while k < len(tok):
                c = tok[k]
                if c in "ML":
                    cur = (float(tok[k + 1]), float(tok[k + 2]))
                    pts.append(cur)
                    k += 3
                elif c == "A":
                    r, sweep = float(tok[k + 1]), tok[k + 5]
                    end = (float(tok[k + 6]), float(tok[k + 7]))
                    mid = ((cur[0] + end[0]) / 2, (cur[1] + end[1]) / 2)  # half circles: the chord is a diameter
                    a0 = math.atan2(cur[1] - mid[1], cur[0] - mid[0])
                    pts += _arc(mid, r, a0, a0 + (math.pi if sweep == "1" else -math.pi), 16)[1:]
                    cur = end
                    k += 8
                else:  # Z
                    pts.append(pts[0])
                    k += 1
            xs, ys = zip(*pts)
            ax.plot(xs, ys, **style(el))
        elif tag == "circle":
            cx, cy, r = float(el.get("cx")), float(el.get("cy")), float(el.get("r"))
            if el.get("fill") not in (None, "none"):
                ax.add_patch(MCircle((cx, cy), r, color=el.get("fill"), lw=0))
            else:
                st = style(el)
                ax.add_patch(MCircle((cx, cy), r, fill=False, edgecolor=st["color"], lw=st["lw"], ls=st["ls"]))
        elif tag in ("line", "polyline"):
            if tag == "line":
                pts = [(float(el.get("x1")), float(el.get("y1"))), (float(el.get("x2")), float(el.get("y2")))]
            else:
                pts = [tuple(float(v) for v in p.split(",")) for p in el.get("points").split()]
            xs, ys = zip(*pts)
            ax.plot(xs, ys, **style(el))
            heads(el, pts)
        elif tag == "rect":
            st = style(el)
            ax.add_patch(Rectangle((float(el.get("x")), float(el.get("y"))), float(el.get("width")),
                                   float(el.get("height")), fill=False, edgecolor=st["color"], lw=st["lw"]))
        elif tag == "text":
            fs = float(el.get("font-size"))
            ax.text(float(el.get("x")), -float(el.get("y")), el.text, fontsize=fs * PT,
                    ha="center" if el.get("text-anchor") == "middle" else "left", va="baseline",
                    family="sans-serif")
    fig.savefig(str(path), format="pdf")
    return Path(path)


# -- part drawings -------------------------------------------------------------------------------------
def _inside(shape, x, y) -> np.ndarray:
    """Whether the points (x, y) [m] (arrays) lie inside a profile of :mod:`synth.exports.parts`."""
    kind = type(shape).__name__
    if kind == "Circle":
        return np.hypot(x - shape.c[0], y - shape.c[1]) < shape.r
    if kind == "Rect":
        return (x > shape.x0) & (x < shape.x1) & (y > shape.y0) & (y < shape.y1)
    if kind == "Capsule":
        p, q = np.array(shape.p), np.array(shape.q)
        d = q - p
        L2 = float(d @ d) or 1.0
        t = np.clip(((x - p[0]) * d[0] + (y - p[1]) * d[1]) / L2, 0, 1)
        return np.hypot(x - p[0] - t * d[0], y - p[1] - t * d[1]) < shape.r
    if kind in ("Sector", "ArcSlot"):
        r = np.hypot(x - shape.c[0], y - shape.c[1])
        a = np.arctan2(y - shape.c[1], x - shape.c[0])
        a = shape.a0 + np.mod(a - shape.a0, 2 * math.pi)
        within = a < shape.a1
        if kind == "Sector":
            return within & (r > shape.r0) & (r < shape.r1)
        band = within & (np.abs(r - shape.rho) < shape.w / 2)
        ends = [np.hypot(x - shape.c[0] - shape.rho * math.cos(b), y - shape.c[1] - shape.rho * math.sin(b)) < shape.w / 2
                for b in (shape.a0, shape.a1)]
        return band | ends[0] | ends[1]
    raise TypeError(shape)


def _boundary(shape, step: float):
    """Points along a profile's boundary [m] with their outward normals, as runs (one per closed or open curve)."""
    kind = type(shape).__name__

    def circle(c, r, a0=0.0, a1=2 * math.pi):
        k = max(8, int(abs(a1 - a0) * r / step))
        a = np.linspace(a0, a1, k + 1)
        return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)]), np.column_stack([np.cos(a), np.sin(a)])

    def line(p, q):
        p, q = np.array(p, float), np.array(q, float)
        k = max(2, int(np.hypot(*(q - p)) / step))
        d = (q - p) / (np.hypot(*(q - p)) or 1.0)
        pts = p + np.linspace(0, 1, k + 1)[:, None] * (q - p)
        return pts, np.repeat([[d[1], -d[0]]], len(pts), axis=0)

    if kind == "Circle":
        return [circle(shape.c, shape.r)]
    if kind == "Rect":
        c = [(shape.x0, shape.y0), (shape.x1, shape.y0), (shape.x1, shape.y1), (shape.x0, shape.y1)]
        return [line(c[i], c[(i + 1) % 4]) for i in range(4)]
    if kind == "Capsule":
        p, q = np.array(shape.p), np.array(shape.q)
        d = q - p
        L = np.hypot(*d)
        if L < 1e-12:
            return [circle(p, shape.r)]
        a = math.atan2(d[1], d[0])
        nrm = np.array([-d[1], d[0]]) / L
        return [line(q + shape.r * nrm, p + shape.r * nrm), line(p - shape.r * nrm, q - shape.r * nrm),
                circle(p, shape.r, a + math.pi / 2, a + 3 * math.pi / 2), circle(q, shape.r, a - math.pi / 2,
                                                                                 a + math.pi / 2)]
    if kind == "Sector":
        out = [circle(shape.c, shape.r1, shape.a0, shape.a1)]
        if shape.r0 > 0:
            pts, nr = circle(shape.c, shape.r0, shape.a0, shape.a1)
            out.append((pts, -nr))
        for a, sgn in ((shape.a0, -1), (shape.a1, 1)):
            u = np.array([math.cos(a), math.sin(a)])
            pts, _ = line(np.array(shape.c) + shape.r0 * u, np.array(shape.c) + shape.r1 * u)
            out.append((pts, np.repeat([sgn * np.array([-u[1], u[0]])], len(pts), axis=0)))
        return out
    if kind == "ArcSlot":
        out = [circle(shape.c, shape.rho + shape.w / 2, shape.a0, shape.a1)]
        pts, nr = circle(shape.c, shape.rho - shape.w / 2, shape.a0, shape.a1)
        out.append((pts, -nr))
        for a in (shape.a0, shape.a1):
            e = (shape.c[0] + shape.rho * math.cos(a), shape.c[1] + shape.rho * math.sin(a))
            out.append(circle(e, shape.w / 2))
        return out
    raise TypeError(shape)


def part_lines(part, step: float = 0.1e-3) -> tuple[list, list]:
    """A printed part seen along its pins (+z): its outline (edges where material of some layer meets none, holes
    through it included) and its hidden edges (cuts of some layers only: slots, counterbores, the middle layer's
    pulley pockets), each a list of polylines [m]."""
    def material(x, y):
        out = np.zeros(x.shape, bool)
        for sl in part.slabs:
            m = np.zeros(x.shape, bool)
            for a in sl.add:
                m |= _inside(a, x, y)
            for c in sl.cut:
                m &= ~_inside(c, x, y)
            out |= m
        return out

    eps = 0.02e-3
    shapes = {(id(a), a) for sl in part.slabs for a in sl.add + sl.cut}
    seen_cuts = {id(c) for sl in part.slabs for c in sl.cut}
    outline, hidden = [], []
    for key, shp in shapes:
        for pts, nrm in _boundary(shp, step):
            out_m = material(pts[:, 0] + eps * nrm[:, 0], pts[:, 1] + eps * nrm[:, 1])
            in_m = material(pts[:, 0] - eps * nrm[:, 0], pts[:, 1] - eps * nrm[:, 1])
            edge = out_m != in_m
            hid = np.zeros(len(pts), bool)
            if key in seen_cuts:
                hid = out_m & in_m & np.any([_inside(shp, pts[:, 0] - eps * nrm[:, 0], pts[:, 1] - eps * nrm[:, 1])
                                            for _ in (0,)], axis=0)
            for flags, into in ((edge, outline), (hid, hidden)):
                run = []
                for k in range(len(pts)):
                    if flags[k]:
                        run.append((float(pts[k, 0]), float(pts[k, 1])))
                    elif run:
                        if len(run) > 1:
                            into.append(run)
                        run = []
                if len(run) > 1:
                    into.append(run)
    return outline, hidden


def _label_anywhere(sh: Sheet, text, at, hole):
    """A pin label as :func:`_pin_label` places it; where every spot touches a line, the first spot of the spiral
    that touches no other text, with a leader (a part's outline is dense: a label may then cross it)."""
    try:
        return _pin_label(sh, text, at, hole)
    except RuntimeError:
        g = 0.4 * sh.fs
        for c in _spiral(at, sh.fs):
            box = sh.box(text, c)
            if not any(_overlap(box, b) for b in sh.boxes):
                sh.boxes.append(box)
                lead = ((at[0], at[1]), (min(max(at[0], box[0] - g), box[2] + g), min(max(at[1], box[1] - g),
                                                                                       box[3] + g)))
                sh.line(*lead)
                return text, c, lead
        raise


def part_svg(part, workshop, title: dict | None = None) -> ET.ElementTree:
    """A printed part's drawing in its own frame (mm, 1:1): its outline and hidden edges, every bore with its
    diameter, the distance from its first pin to each other pin, its overall length and depth, and a title block
    (the part, its layers along z, the plate thickness, the fit)."""
    outline, hidden = part_lines(part)
    pts = np.array([p for run in outline for p in run])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = float(max(hi - lo))
    sh = Sheet(fs=max(0.04 * 1e3 * size, 2.0))
    P = lambda q: (1e3 * q[0], 1e3 * q[1])  # noqa: E731
    for run in outline + hidden:
        sh.polyline([P(q) for q in run])
    centroid = np.array(P((lo + hi) / 2))
    w = 0.04 * 1e3 * size
    pins = [(q.name, (q.at[0], q.at[1]), q.bore / 2) for q in part.pins]
    labels = [_label_anywhere(sh, f"{name} {DIA}{2e3 * r:.2f}", P(at), 1e3 * r) for name, at, r in pins]
    dims = []
    first = pins[0]
    for name, at, _ in pins[1:]:  # first pin to each other pin where there is room: the hole table has them all
        if math.dist(first[1], at) > 1e-6:
            with contextlib.suppress(RuntimeError):
                dims.append(_aligned(sh, f"{first[0]}-{name}", P(first[1]), P(at), w, centroid))
    for name, p, q in (("length", (lo[0], lo[1]), (hi[0], lo[1])), ("depth", (hi[0], lo[1]), (hi[0], hi[1]))):
        with contextlib.suppress(RuntimeError):
            dims.append(_aligned(sh, name, P(p), P(q), w, centroid))
    z0, z1 = min(s.z0 for s in part.slabs), max(s.z1 for s in part.slabs)
    t = title or {}
    rows = [f"synth: part {part.name}", part.what, f"file: {t.get('file', '-')}", f"date: {t.get('date', '-')}",
            f"synth {t.get('version', '')}".rstrip(), "units: mm; scale 1:1; seen from +z (along the pins)",
            f"outline {1e3 * (hi[0] - lo[0]):.2f} x {1e3 * (hi[1] - lo[1]):.2f}, x = {1e3 * lo[0]:.2f} .. "
            f"{1e3 * hi[0]:.2f}, y = {1e3 * lo[1]:.2f} .. {1e3 * hi[1]:.2f}",
            f"layers of {1e3 * workshop.thickness:.4g} mm, z = {1e3 * z0:.4g} .. {1e3 * z1:.4g} mm "
            f"({len({(s.z0, s.z1) for s in part.slabs})} slabs)",
            f"bores = pin + {1e3 * workshop.fit_clearance:.3g} mm; dashed: features of some layers only",
            "holes (centre x, y; bore; pin):",
            *(f"  {q.name}: {1e3 * q.at[0]:.2f}, {1e3 * q.at[1]:.2f}; {DIA}{1e3 * q.bore:.2f}; pin {DIA}"
              f"{1e3 * q.diameter:.2f}" for q in part.pins)]
    fs = sh.fs
    ys = [y for sg in sh.segments for _, y in sg] + [b[1] for b in sh.boxes] + [b[3] for b in sh.boxes]
    xs = [x for sg in sh.segments for x, _ in sg] + [b[0] for b in sh.boxes] + [b[2] for b in sh.boxes]
    tw = max(CHAR * fs * len(r) for r in rows) + 2 * fs
    th_ = 1.35 * fs * len(rows) + fs
    tb = (max(xs) - tw, min(ys) - 2 * fs - th_, max(xs), min(ys) - 2 * fs)
    lo_v = (min(min(xs), tb[0]) - 2 * fs, tb[1] - 2 * fs)
    hi_v = (max(xs) + 2 * fs, max(ys) + 2 * fs)
    W, H = hi_v[0] - lo_v[0], hi_v[1] - lo_v[1]
    root = ET.Element("svg", xmlns="http://www.w3.org/2000/svg", width=f"{W:.3f}mm", height=f"{H:.3f}mm",
                      viewBox=f"{lo_v[0]:.4f} {-hi_v[1]:.4f} {W:.4f} {H:.4f}")
    ET.SubElement(root, "title").text = f"synth part {part.name}, lengths in mm"
    defs = ET.SubElement(root, "defs")
    mk = ET.SubElement(defs, "marker", id="arrow", viewBox="0 0 10 10", refX="10", refY="5",
                       markerWidth=f"{0.9 * fs:.4f}", markerHeight=f"{0.9 * fs:.4f}", markerUnits="userSpaceOnUse",
                       orient="auto-start-reverse")
    ET.SubElement(mk, "path", d="M0,1 L10,5 L0,9 z", fill="green")
    g = ET.SubElement(root, "g", id="part", transform="scale(1,-1)")
    sw = f"{max(0.1 * fs, 0.05):.4f}"
    stroke = {"fill": "none", "stroke": "black", "stroke-width": sw}
    thin = stroke | {"stroke": "green", "stroke-width": f"{0.5 * float(sw):.4f}"}
    lay = {name: ET.SubElement(g, "g", id=name) for name in ("outline", "hidden", "centres", "dimensions", "title")}
    for i, run in enumerate(outline):
        ET.SubElement(lay["outline"], "polyline", id=f"outline-{i}", points=" ".join(f"{x:.4f},{y:.4f}" for x, y in
                                                                                    (P(q) for q in run)), **stroke)
    for i, run in enumerate(hidden):
        ET.SubElement(lay["hidden"], "polyline", id=f"hidden-{i}", points=" ".join(f"{x:.4f},{y:.4f}" for x, y in
                                                                                  (P(q) for q in run)),
                      **(stroke | {"stroke-dasharray": f"{fs / 2:.3f} {fs / 4:.3f}", "stroke": "gray"}))
    for name, at, r in pins:
        ET.SubElement(lay["centres"], "circle", id=f"pin-{name}", cx=_mm(at[0]), cy=_mm(at[1]), r=_mm(r / 4),
                      fill="red")
    for text, at, lead in labels:
        _svg_text(lay["centres"], f"label-{text.split()[0]}", text, at, fs)
        if lead is not None:
            (p, q) = lead
            ET.SubElement(lay["centres"], "line", x1=f"{p[0]:.4f}", y1=f"{p[1]:.4f}", x2=f"{q[0]:.4f}",
                          y2=f"{q[1]:.4f}", **(thin | {"stroke": "red"}))
    for name, a, b, ext, text, at, lead in dims:
        ET.SubElement(lay["dimensions"], "line", id=f"dimline-{name}", x1=f"{a[0]:.4f}", y1=f"{a[1]:.4f}",
                      x2=f"{b[0]:.4f}", y2=f"{b[1]:.4f}", **thin, **{"marker-start": "url(#arrow)",
                                                                   "marker-end": "url(#arrow)"})
        for p, q in ext + ([lead] if lead else []):
            ET.SubElement(lay["dimensions"], "line", x1=f"{p[0]:.4f}", y1=f"{p[1]:.4f}", x2=f"{q[0]:.4f}",
                          y2=f"{q[1]:.4f}", **thin)
        _svg_text(lay["dimensions"], f"dim-{name}", text, at, fs)
    ET.SubElement(lay["title"], "rect", id="title-block", x=f"{tb[0]:.4f}", y=f"{tb[1]:.4f}", width=f"{tw:.4f}",
                  height=f"{th_:.4f}", **stroke)
    for i, row in enumerate(rows):
        _svg_text(lay["title"], f"title-{i}", row, (tb[0] + fs, tb[3] - (i + 0.5) * 1.35 * fs - 0.5 * fs), fs,
                  anchor="start")
    ET.indent(root)
    return ET.ElementTree(root)


def part_dxf(part, workshop, title: dict | None = None):
    """A printed part's drawing as an ezdxf document (mm): ``outline`` (what a laser or a slicer's contour is),
    ``hidden`` (DASHED), ``centres`` (a POINT and its name at each pin), ``holes`` (each bore's diameter),
    ``dimensions`` (first pin to each other pin)."""
    try:
        import ezdxf
    except ImportError:
        raise InputError("--format", "dxf", "needs ezdxf, which is not installed",
                         "install the extra: pip install -e '.[dxf]'") from None
    outline, hidden = part_lines(part)
    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    for name, colour in (("outline", 7), ("hidden", 8), ("centres", 1), ("holes", 3), ("dimensions", 3),
                         ("title", 7)):
        doc.layers.add(name, color=colour)
    msp = doc.modelspace()
    for run in outline:
        msp.add_lwpolyline([(1e3 * x, 1e3 * y) for x, y in run], dxfattribs={"layer": "outline"})
    for run in hidden:
        msp.add_lwpolyline([(1e3 * x, 1e3 * y) for x, y in run], dxfattribs={"layer": "hidden", "linetype": "DASHED"})
    pts = np.array([p for run in outline for p in run])
    text_h = max(0.03 * 1e3 * float(max(pts.max(axis=0) - pts.min(axis=0))), 1.5)
    first = part.pins[0]
    for q in part.pins:
        at = (1e3 * q.at[0], 1e3 * q.at[1])
        msp.add_point(at, dxfattribs={"layer": "centres"})
        msp.add_text(q.name, height=text_h, dxfattribs={"layer": "centres", "insert": at})
        msp.add_text(f"%%c{1e3 * q.bore:.2f}", height=0.6 * text_h,
                     dxfattribs={"layer": "holes", "insert": (at[0] + 1e3 * q.bore / 2, at[1] - 1e3 * q.bore / 2 - text_h)})
        if q is not first and math.dist(q.at[:2], first.at[:2]) > 1e-6:
            msp.add_aligned_dim(p1=(1e3 * first.at[0], 1e3 * first.at[1]), p2=at, distance=2 * text_h,
                                dimstyle="EZDXF", override={"dimtxt": text_h, "dimdec": 2, "dimlfac": 1},
                                dxfattribs={"layer": "dimensions"}).render()
    t = title or {}
    rows = [f"synth: part {part.name}", f"file: {t.get('file', '-')}", f"date: {t.get('date', '-')}", "units: mm",
            f"plates {1e3 * workshop.thickness:.4g} mm; bores = pin + {1e3 * workshop.fit_clearance:.3g} mm",
            f"outline {float(np.ptp(pts[:, 0])) * 1e3:.2f} x {float(np.ptp(pts[:, 1])) * 1e3:.2f}",
            *(f"{q.name}: {1e3 * q.at[0]:.2f}, {1e3 * q.at[1]:.2f}; %%c{1e3 * q.bore:.2f}; pin %%c{1e3 * q.diameter:.2f}"
              for q in part.pins)]
    y = 1e3 * float(pts[:, 1].min()) - 3 * text_h
    for i, row in enumerate(rows):
        msp.add_text(row, height=text_h, dxfattribs={"layer": "title", "insert": (1e3 * float(pts[:, 0].min()),
                                                                                  y - 1.6 * i * text_h)})
    return doc


def write_part_drawings(lay, fmt: str, directory: str | Path, title: dict | None = None) -> Path:
    """A drawing of every printed part of a layout (:func:`synth.exports.parts.layout`) into ``directory`` as
    ``<part>.svg``, ``.dxf`` or ``.pdf``, and the assembly beside them as ``assembly.<fmt>``; returns the
    directory."""
    from ..files.output import atomic

    d = Path(directory)
    for p in lay.parts:
        if fmt == "dxf":
            atomic(d / f"{p.name}.dxf", lambda tmp, p=p: part_dxf(p, lay.workshop, title).saveas(tmp))
        elif fmt == "pdf":
            atomic(d / f"{p.name}.pdf", lambda tmp, p=p: pdf_of_svg(part_svg(p, lay.workshop, title), tmp))
        else:
            atomic(d / f"{p.name}.svg", lambda tmp, p=p: Path(tmp).write_text(
                ET.tostring(part_svg(p, lay.workshop, title).getroot(), encoding="unicode") + "\n"))
    theta = np.asarray(lay.reference, float)
    atomic(d / f"assembly.{fmt}", lambda tmp: write(lay.design, theta, fmt, tmp, title, lay))
    return d
