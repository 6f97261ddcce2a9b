"""The finger as a sketch: where each part is, in mm in the base frame, at one contact situation.

One home for the drawing's geometry: :func:`synth.plots.figures.draw_finger` (``synth analyze --plot``, the PDF
report) draws a :class:`Sketch` with matplotlib, and :meth:`Sketch.svg` writes the same sketch as plain SVG
for the studio (``synth serve``), fast enough to redraw as a slider moves. A finger of n ≥ 3 phalanges is a
:class:`ChainSketch` (:func:`chain_sketch`), its forces coloured as the n-phalanx figures colour them;
:func:`sketch_of` chooses by n.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from html import escape

import numpy as np

from ..analysis.interference import link_points
from ..model.transmissions.linkage import closure

MM = 1e3
ARROW_SHARE = 0.4  # the larger contact force is drawn 0.4 l1 long


@dataclass(frozen=True)
class Arrow:
    """A contact force drawn to scale: from its contact point along the phalanx normal, ``force`` [N]
    (> 0 pushes on the object); ``label_at`` is where its name goes, off the phalanx."""

    name: str  #: "f1" or "f2"
    start: tuple[float, float]  #: [mm]
    end: tuple[float, float]  #: [mm]
    force: float  #: [N]
    label_at: tuple[float, float]  #: [mm]


@dataclass(frozen=True)
class Sketch:
    """Every part of the finger in the base frame [mm] (origin O, x along the proximal phalanx at θ1 = 0)."""

    theta1: float  #: rotation of the whole finger [rad]
    theta2: float  #: distal joint angle [rad]
    O: tuple[float, float]
    O1: tuple[float, float]  #: the distal joint
    tip: tuple[float, float]
    kind: str  #: "tendon" or "linkage"
    pulleys: tuple[tuple[tuple[float, float], float], ...]  #: (center, pitch radius) at O and O1 (tendon)
    tendon: tuple[tuple[float, float], ...]  #: the tendon's path (tendon)
    linkage: tuple[tuple[float, float], ...]  #: O, A, B, O1 (linkage)
    limits: tuple[float, float, float] | None  #: (radius [mm], θ2_min, θ2_max [rad]) drawn at O1
    obj: tuple[tuple[float, float], float] | None  #: a cylinder's center and radius [mm]
    palm: float | None  #: palm line y [mm]
    forces: tuple[Arrow, ...]
    scale: float | None  #: arrows [mm per N]
    contact: tuple[float, float, float] | None  #: (k1, k2 [m], θ2 [rad])
    bounds: tuple[float, float, float, float]  #: (x_min, y_min, x_max, y_max) of everything, padded [mm]

    def svg(self, width: int = 560) -> str:
        """The sketch as a standalone SVG (y up, in mm; ``width`` px), each part with an ``id``, e.g.
        ``proximal_phalanx``, ``pulley_distal``, ``tendon``, ``linkage``, ``force_f1``, ``object``, ``palm``."""
        x0, y0, x1, y1 = self.bounds
        w, h = x1 - x0, y1 - y0
        lw = 0.006 * max(w, h)
        flip = f'transform="matrix(1 0 0 -1 0 {y0 + y1:.6g})"'  # y up
        pt = lambda p: f"{p[0]:.4f},{p[1]:.4f}"  # noqa: E731
        out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{x0:.4f} {y0:.4f} {w:.4f} {h:.4f}" width="{width}" '
               f'height="{width * h / w:.0f}" data-testid="finger-drawing" role="img" font-family="sans-serif" '
               f'aria-label="the finger at theta2 = {math.degrees(self.theta2):.4g} deg">',
               '<defs><marker id="head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="3" markerHeight="3" '
               'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="context-stroke"/></marker></defs>',
               f'<g {flip}>']
        if self.palm is not None:
            out.append(f'<rect x="{x0:.4f}" y="{y0:.4f}" width="{w:.4f}" height="{max(self.palm - y0, 0):.4f}" '
                       f'fill="#e4e4e4"/><line id="palm" x1="{x0:.4f}" y1="{self.palm:.4f}" x2="{x1:.4f}" '
                       f'y2="{self.palm:.4f}" stroke="#222" stroke-width="{2 * lw:.4f}"/>')
        if self.obj is not None:
            (cx, cy), r = self.obj
            out.append(f'<circle id="object" cx="{cx:.4f}" cy="{cy:.4f}" r="{r:.4f}" fill="#f2dca0" stroke="#b08a2e" '
                       f'stroke-width="{lw:.4f}"/>')
        for ((cx, cy), r), gid in zip(self.pulleys, ("pulley_proximal", "pulley_distal")):
            out.append(f'<circle id="{gid}" cx="{cx:.4f}" cy="{cy:.4f}" r="{r:.4f}" fill="none" stroke="#808000" '
                       f'stroke-dasharray="{3 * lw:.4f}" stroke-width="{lw:.4f}"/>')
        if self.tendon:
            out.append(f'<polyline id="tendon" points="{" ".join(map(pt, self.tendon))}" fill="none" stroke="#808000" '
                       f'stroke-width="{1.3 * lw:.4f}"/>')
        if self.linkage:
            out.append(f'<polyline id="linkage" points="{" ".join(map(pt, self.linkage))}" fill="none" '
                       f'stroke="#9467bd" stroke-width="{1.5 * lw:.4f}"/>')
        for a, b, gid, col in ((self.O, self.O1, "proximal_phalanx", "#555"), (self.O1, self.tip, "distal_phalanx", "#999")):
            out.append(f'<line id="{gid}" x1="{a[0]:.4f}" y1="{a[1]:.4f}" x2="{b[0]:.4f}" y2="{b[1]:.4f}" stroke="{col}" '
                       f'stroke-width="{7 * lw:.4f}" stroke-linecap="round"/>')
        for p in (self.O, self.O1):
            out.append(f'<circle cx="{p[0]:.4f}" cy="{p[1]:.4f}" r="{2.5 * lw:.4f}" fill="#000"/>')
        if self.limits is not None:
            rr, lo, hi = self.limits
            a, b = self.theta1 + lo, self.theta1 + hi
            p, q = (self.O1[0] + rr * math.cos(a), self.O1[1] + rr * math.sin(a)), \
                (self.O1[0] + rr * math.cos(b), self.O1[1] + rr * math.sin(b))
            large = 1 if hi - lo > math.pi else 0
            out.append(f'<path id="joint_limits" d="M{pt(p)} A{rr:.4f},{rr:.4f} 0 {large} 1 {pt(q)}" fill="none" '
                       f'stroke="#17becf" stroke-dasharray="{4 * lw:.4f} {1.5 * lw:.4f}" stroke-width="{lw:.4f}"/>')
        for f in self.forces:
            col = "#d62728" if f.force >= 0 else "#1f77b4"
            out.append(f'<line id="force_{f.name}" x1="{f.start[0]:.4f}" y1="{f.start[1]:.4f}" x2="{f.end[0]:.4f}" '
                       f'y2="{f.end[1]:.4f}" stroke="{col}" stroke-width="{2 * lw:.4f}" marker-end="url(#head)"/>')
            out.append(f'<circle cx="{f.start[0]:.4f}" cy="{f.start[1]:.4f}" r="{1.8 * lw:.4f}" fill="#000"/>')
        out.append("</g>")
        fs = 0.045 * max(w, h)
        for f in self.forces:  # text outside the flipped group, so that it reads upright
            col = "#d62728" if f.force >= 0 else "#1f77b4"
            out.append(f'<text x="{f.label_at[0]:.4f}" y="{y0 + y1 - f.label_at[1]:.4f}" font-size="{fs:.4f}" '
                       f'fill="{col}" text-anchor="middle" dominant-baseline="middle">{escape(f.name)}</text>')
        if self.scale is not None:
            vals = ", ".join(f"{f.name} = {f.force:.4g} N" for f in self.forces)
            out.append(f'<text x="{x0 + 0.02 * w:.4f}" y="{y0 + 0.06 * h:.4f}" font-size="{0.8 * fs:.4f}" fill="#444">'
                       f'{vals}; arrows {self.scale:.3g} mm/N</text>')
        out.append("</svg>")
        return "".join(out)


def _tuple(p) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def finger_sketch(design, contact=None, theta1: float = 0.0, obj=None, palm: float | None = None) -> Sketch:
    """The finger at one contact situation (an object with k1, k2 [m], theta2 [rad]; θ2 = 0 without one),
    rotated by θ1 [rad], with a cylinder ``obj`` (x, y, diameter [m]) and the palm line y = ``palm`` [m]."""
    l1, l2 = design.l1 * MM, design.l2 * MM
    th2 = contact.theta2 if contact is not None else 0.0
    e1 = np.array([math.cos(theta1), math.sin(theta1)])
    e2 = np.array([math.cos(theta1 + th2), math.sin(theta1 + th2)])
    links = {k: (MM * np.array(p, float), MM * np.array(q, float) if not k.startswith("pulley") else q)
             for k, (p, q) in link_points(design, theta1, th2).items()}  # where each link is, in mm
    O, O1 = links["proximal"]
    tip = links["distal"][1]
    pts = [O, O1, tip]
    t = design.transmission
    pulleys, tendon, linkage = (), (), ()
    if t.kind == "tendon":
        r1, r2 = t.r1 * MM, t.r2 * MM
        pulleys = ((_tuple(O), r1), (_tuple(O1), r2))
        # the tendon: the common tangent on the flexion side, from the actuator round both pulleys
        n1 = np.array([-e1[1], e1[0]])
        cphi = np.clip((r1 - r2) / l1, -1, 1)
        m = cphi * e1 + math.sqrt(1 - cphi * cphi) * n1
        ang_m = math.atan2(m[1], m[0])
        arc1 = np.linspace(theta1 + math.pi, ang_m, 30)  # round the back of pulley 1
        arc2 = np.linspace(ang_m, theta1 + th2 + math.pi / 2, 30)  # to the anchor on pulley 2
        path = np.vstack([O - r1 * e1 - 0.25 * l1 * n1, O + r1 * np.c_[np.cos(arc1), np.sin(arc1)],
                          O1 + r2 * np.c_[np.cos(arc2), np.sin(arc2)]])
        tendon = tuple(_tuple(p) for p in path)
        pts += list(path) + [O + r1 * np.array(v) for v in ((1, 1), (-1, -1))] + \
            [O1 + r2 * np.array(v) for v in ((1, 1), (-1, -1))]
    else:
        A, B = links["coupler"]
        linkage = tuple(_tuple(p) for p in (O, A, B, O1))
        pts += [A, B]
    limits = None
    if design.finger.limited:
        lo, hi = design.finger.theta2_min, design.finger.theta2_max
        limits = (0.35 * l2, lo, hi)
        pts += [O1 + 0.35 * l2 * np.array([math.cos(theta1 + a), math.sin(theta1 + a)])
                for a in np.r_[lo, hi, np.linspace(lo, hi, 9)]]
    cyl = None
    if obj is not None:
        c, r = np.array([obj.x, obj.y]) * MM, obj.diameter / 2 * MM
        cyl = (_tuple(c), float(r))
        pts += [c - r, c + r]
    arrows, scale = (), None
    if contact is not None:
        arrows, scale, more = _arrows(design, contact, e1, e2, O1, l1)
        pts += more
    P = np.array(pts)
    lo_, hi_ = P.min(axis=0), P.max(axis=0)
    if palm is not None:
        lo_[1], hi_[1] = min(lo_[1], palm * MM), max(hi_[1], palm * MM)
    pad = 0.1 * max(hi_ - lo_)
    return Sketch(theta1, th2, _tuple(O), _tuple(O1), _tuple(tip), t.kind, pulleys, tendon, linkage, limits, cyl,
                  None if palm is None else palm * MM, arrows, scale,
                  None if contact is None else (contact.k1, contact.k2, contact.theta2),
                  (float(lo_[0] - pad), float(lo_[1] - pad), float(hi_[0] + pad), float(hi_[1] + pad)))


def _arrows(design, contact, e1, e2, O1, l1):
    """The contact forces of eq. (2) as arrows, the scale [mm/N] and the points they reach."""
    f1, f2 = (float(f) for f in design.forces(contact.k1, contact.k2, contact.theta2))
    scale = ARROW_SHARE * l1 / max(abs(f1), abs(f2), 1e-12)
    n1, n2 = np.array([-e1[1], e1[0]]), np.array([-e2[1], e2[0]])
    arrows, pts = [], []
    for P, e, n, f, name in ((contact.k1 * MM * e1, e1, n1, f1, "f1"), (O1 + contact.k2 * MM * e2, e2, n2, f2, "f2")):
        end = P + scale * f * n
        at = P + math.copysign(max(0.55 * scale * abs(f), 0.08 * l1), f) * n + 0.07 * l1 * e
        arrows.append(Arrow(name, _tuple(P), _tuple(end), f, _tuple(at)))
        pts += [end, at]
    return tuple(arrows), scale, pts


# -- n phalanges ------------------------------------------------------------------------------------
CHAIN_ARROW_SHARE = 0.22  # the largest force is drawn 0.22 of the finger's length long (as the n-phalanx figures)
PUSHES, PULLS = "#1f77b4", "#d62728"  # as synth.plots.figures.draw_phalanges: blue pushes, red would pull
STAGE_COLOURS = ("#9467bd", "#5b3a8c")  # successive four-bar stages, alternating


@dataclass(frozen=True)
class ChainSketch:
    """A finger of n ≥ 3 phalanges at one contact situation, every part in the base frame [mm] (origin O at joint 1,
    x along phalanx 1 at θ1 = 0). Parts are numbered as the paper numbers them: phalanx i and force f_i from 1 at
    the palm, joint i at the proximal end of phalanx i, the four-bar stage j driving joint j (2..n)."""

    theta: tuple[float, ...]  #: joint angles θ1..θn [rad], θ1 the angle of phalanx 1 in the base frame
    joints: tuple[tuple[float, float], ...]  #: joints 1..n, then the tip: n + 1 points
    kind: str  #: "tendon" or "linkage"
    pulleys: tuple[tuple[tuple[float, float], float], ...]  #: (centre, pitch radius) at joints 1..n (tendon)
    tendon: tuple[tuple[float, float], ...]  #: the tendon's path over the pulleys (tendon)
    stages: tuple[tuple[tuple[float, float], ...], ...]  #: per stage 2..n: crank pivot, A, B, output pivot (linkage)
    limits: tuple[tuple[int, float, float, float], ...]  #: (joint j, radius [mm], lo, hi [rad] from phalanx j − 1)
    obj: tuple[tuple[float, float], float] | None  #: a cylinder's centre and radius [mm]
    palm: float | None  #: palm line y [mm]
    forces: tuple[Arrow, ...]  #: f1..fn, each the object's force on its phalanx, head at the contact
    scale: float | None  #: arrows [mm per N]
    contact: tuple[tuple[float, ...], tuple[float, ...]] | None  #: (k [m], θ [rad]) of the situation drawn
    bounds: tuple[float, float, float, float]  #: (x_min, y_min, x_max, y_max) of everything, padded [mm]

    @property
    def n(self) -> int:
        """Number of phalanges."""
        return len(self.joints) - 1

    def svg(self, width: int = 560) -> str:
        """The sketch as a standalone SVG (y up, in mm; ``width`` px), each part with an ``id``: ``phalanx_1`` ..
        ``phalanx_n``, ``pulley_1`` .., ``tendon``, ``stage_2`` .. ``stage_n``, ``joint_limits_2`` .., ``force_f1``
        .., ``object``, ``palm``."""
        x0, y0, x1, y1 = self.bounds
        w, h = x1 - x0, y1 - y0
        lw = 0.006 * max(w, h)
        flip = f'transform="matrix(1 0 0 -1 0 {y0 + y1:.6g})"'  # y up
        pt = lambda p: f"{p[0]:.4f},{p[1]:.4f}"  # noqa: E731
        shown = ", ".join(f"{math.degrees(t):.4g}" for t in self.theta[1:])
        out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{x0:.4f} {y0:.4f} {w:.4f} {h:.4f}" width="{width}" '
               f'height="{width * h / w:.0f}" data-testid="finger-drawing" role="img" font-family="sans-serif" '
               f'aria-label="the {self.n}-phalanx finger at joint angles {shown} deg">',
               '<defs><marker id="head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="3" markerHeight="3" '
               'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="context-stroke"/></marker></defs>',
               f'<g {flip}>']
        if self.palm is not None:
            out.append(f'<rect x="{x0:.4f}" y="{y0:.4f}" width="{w:.4f}" height="{max(self.palm - y0, 0):.4f}" '
                       f'fill="#e4e4e4"/><line id="palm" x1="{x0:.4f}" y1="{self.palm:.4f}" x2="{x1:.4f}" '
                       f'y2="{self.palm:.4f}" stroke="#222" stroke-width="{2 * lw:.4f}"/>')
        if self.obj is not None:
            (cx, cy), r = self.obj
            out.append(f'<circle id="object" cx="{cx:.4f}" cy="{cy:.4f}" r="{r:.4f}" fill="#f2dca0" stroke="#b08a2e" '
                       f'stroke-width="{lw:.4f}"/>')
        for j, ((cx, cy), r) in enumerate(self.pulleys, start=1):
            out.append(f'<circle id="pulley_{j}" cx="{cx:.4f}" cy="{cy:.4f}" r="{r:.4f}" fill="none" stroke="#808000" '
                       f'stroke-dasharray="{3 * lw:.4f}" stroke-width="{lw:.4f}"/>')
        if self.tendon:
            out.append(f'<polyline id="tendon" points="{" ".join(map(pt, self.tendon))}" fill="none" stroke="#808000" '
                       f'stroke-width="{1.3 * lw:.4f}"/>')
        for j, pts in enumerate(self.stages, start=2):
            if pts:
                out.append(f'<polyline id="stage_{j}" points="{" ".join(map(pt, pts))}" fill="none" '
                           f'stroke="{STAGE_COLOURS[j % 2]}" stroke-width="{1.5 * lw:.4f}"/>')
                out += [f'<circle cx="{p[0]:.4f}" cy="{p[1]:.4f}" r="{1.4 * lw:.4f}" fill="{STAGE_COLOURS[j % 2]}"/>'
                        for p in pts[1:3]]
        for i in range(self.n):
            a, b = self.joints[i], self.joints[i + 1]
            grey = round(0x55 + (0x99 - 0x55) * i / (self.n - 1))
            out.append(f'<line id="phalanx_{i + 1}" x1="{a[0]:.4f}" y1="{a[1]:.4f}" x2="{b[0]:.4f}" y2="{b[1]:.4f}" '
                       f'stroke="#{grey:02x}{grey:02x}{grey:02x}" stroke-width="{7 * lw:.4f}" stroke-linecap="round"/>')
        for p in self.joints[:-1]:
            out.append(f'<circle cx="{p[0]:.4f}" cy="{p[1]:.4f}" r="{2.5 * lw:.4f}" fill="#000"/>')
        for j, rr, lo, hi in self.limits:
            c, base = self.joints[j - 1], sum(self.theta[:j - 1])
            p = (c[0] + rr * math.cos(base + lo), c[1] + rr * math.sin(base + lo))
            q = (c[0] + rr * math.cos(base + hi), c[1] + rr * math.sin(base + hi))
            out.append(f'<path id="joint_limits_{j}" d="M{pt(p)} A{rr:.4f},{rr:.4f} 0 {1 if hi - lo > math.pi else 0} 1 '
                       f'{pt(q)}" fill="none" stroke="#17becf" stroke-dasharray="{4 * lw:.4f} {1.5 * lw:.4f}" '
                       f'stroke-width="{lw:.4f}"/>')
        for f in self.forces:
            col = PUSHES if f.force > 0 else PULLS
            out.append(f'<line id="force_{f.name}" x1="{f.start[0]:.4f}" y1="{f.start[1]:.4f}" x2="{f.end[0]:.4f}" '
                       f'y2="{f.end[1]:.4f}" stroke="{col}" stroke-width="{2 * lw:.4f}" marker-end="url(#head)"/>')
            out.append(f'<circle cx="{f.end[0]:.4f}" cy="{f.end[1]:.4f}" r="{1.8 * lw:.4f}" fill="#000"/>')
        out.append("</g>")
        fs = 0.045 * max(w, h)
        for f in self.forces:  # text outside the flipped group, so that it reads upright
            out.append(f'<text x="{f.label_at[0]:.4f}" y="{y0 + y1 - f.label_at[1]:.4f}" font-size="{fs:.4f}" '
                       f'fill="{PUSHES if f.force > 0 else PULLS}" text-anchor="middle" dominant-baseline="middle" '
                       f'stroke="#fff" stroke-width="{0.2 * fs:.4f}" stroke-linejoin="round" paint-order="stroke">'
                       f'{escape(f.name)}</text>')
        if self.scale is not None:
            lines = [", ".join(f"{f.name} = {f.force:.4g} N" for f in self.forces), f"arrows {self.scale:.3g} mm/N"]
            small = min(0.8 * fs, 0.96 * w / (0.56 * max(len(s) for s in lines)))  # each line within the width
            for k, s in enumerate(lines):
                out.append(f'<text x="{x0 + 0.02 * w:.4f}" y="{y0 + 0.02 * h + (k + 1) * 1.25 * small:.4f}" '
                           f'font-size="{small:.4f}" fill="#444">{escape(s)}</text>')
        out.append("</svg>")
        return "".join(out)


def _wrapped(a: float, to: float) -> float:
    """The angle equal to ``to`` modulo 2π within π of ``a`` [rad]."""
    return a + (to - a + math.pi) % (2 * math.pi) - math.pi


def chain_sketch(design, contact=None, obj=None, palm: float | None = None) -> ChainSketch:
    """An n-phalanx finger at one contact situation (a :class:`synth.model.finger.Contact` of n, θ1 first; every
    joint at 0 without one), with the cylinder ``obj`` it wraps (x, y, diameter [m]) and the palm line y = ``palm``
    [m]: the phalanges, the pulleys and the tendon, or each stage's crank, coupler and output link (the loop closure
    of :mod:`synth.model.transmissions.linkage`), the joint limits, and every force f_i to scale along phalanx i's
    normal."""
    n = design.n
    L = np.asarray(design.finger.lengths, float) * MM
    theta = np.asarray(contact.theta if contact is not None else (0.0,) * n, float)
    phi = np.cumsum(theta)
    e = np.column_stack([np.cos(phi), np.sin(phi)])  # along each phalanx
    nrm = np.column_stack([-e[:, 1], e[:, 0]])  # its normal, towards the object
    J = np.vstack([[0.0, 0.0], np.cumsum(L[:, None] * e, axis=0)])  # joints 1..n and the tip [mm]
    pts = list(J)
    t = design.transmission
    pulleys, tendon, stages = (), (), ()
    if t.kind == "tendon":
        r = np.asarray(t.radii, float) * MM
        pulleys = tuple((_tuple(J[i]), float(r[i])) for i in range(n))
        # along each phalanx the common tangent on the flexion side, from the actuator round every pulley
        out = [J[0] - r[0] * e[0] - 0.25 * L[0] * nrm[0]]
        a = phi[0] + math.pi
        for i in range(n):
            if i < n - 1:
                c = float(np.clip((r[i] - r[i + 1]) / L[i], -1, 1))
                m = c * e[i] + math.sqrt(1 - c * c) * nrm[i]
                b = _wrapped(a, math.atan2(m[1], m[0]))
            else:
                b = _wrapped(a, phi[i] + math.pi / 2)  # the anchor on the last pulley
            arc = np.linspace(a, b, 30)
            out += list(J[i] + r[i] * np.column_stack([np.cos(arc), np.sin(arc)]))
            a = b
        tendon = tuple(_tuple(p) for p in out)
        pts += list(out) + [J[i] + r[i] * np.array(v) for i in range(n) for v in ((1, 1), (-1, -1))]
    else:
        states = t.states(design.finger, theta)
        drawn = []
        for j in range(2, n + 1):  # stage j on phalanx j − 1: crank at joint j − 1, output link at joint j
            s = t.stages[j - 2]
            ahead = states[j - 1].crank_angle if j < n else 0.0  # the next stage's crank, in phalanx j − 1's frame
            if not states[j - 2].assembles:
                drawn.append(())
                continue
            cl = closure(theta[j - 1] + ahead, L[j - 2] / MM, s.a, s.b, s.c, s.psi, s.sigma)
            rot = np.array([[math.cos(phi[j - 2]), -math.sin(phi[j - 2])], [math.sin(phi[j - 2]), math.cos(phi[j - 2])]])
            A, B = (J[j - 2] + MM * rot @ np.array([x, y], float) for x, y in ((cl.Ax, cl.Ay), (cl.Bx, cl.By)))
            drawn.append(tuple(_tuple(p) for p in (J[j - 2], A, B, J[j - 1])))
            pts += [A, B]
        stages = tuple(drawn)
    limits = []
    for j in range(2, n + 1):
        lim = design.finger.joint_limits(j)
        if lim is not None:
            rr = 0.35 * L[j - 1]
            limits.append((j, float(rr), float(lim[0]), float(lim[1])))
            pts += [J[j - 1] + rr * np.array([math.cos(phi[j - 2] + x), math.sin(phi[j - 2] + x)])
                    for x in np.linspace(lim[0], lim[1], 9)]
    cyl = None
    if obj is not None:
        c, rho = np.array([obj.x, obj.y]) * MM, obj.diameter / 2 * MM
        cyl = (_tuple(c), float(rho))
        pts += [c - rho, c + rho]
    arrows, scale = (), None
    if contact is not None:
        F = np.asarray(design.contact_forces(np.asarray(contact.k, float), theta), float)
        scale = CHAIN_ARROW_SHARE * float(L.sum()) / max(float(np.abs(F).max()), 1e-12)
        made = []
        for i in range(n):
            P = J[i] + contact.k[i] * MM * e[i]
            tail = P + scale * F[i] * nrm[i]  # the object's force −f_i n on the phalanx, its head at P
            at = tail + math.copysign(0.06 * L.sum(), F[i]) * nrm[i]
            made.append(Arrow(f"f{i + 1}", _tuple(tail), _tuple(P), float(F[i]), _tuple(at)))
            pts += [tail, at]
        arrows = tuple(made)
    P = np.array(pts)
    lo_, hi_ = P.min(axis=0), P.max(axis=0)
    if palm is not None:
        lo_[1], hi_[1] = min(lo_[1], palm * MM), max(hi_[1], palm * MM)
    pad = 0.1 * max(hi_ - lo_)
    return ChainSketch(tuple(float(x) for x in theta), tuple(_tuple(p) for p in J), t.kind, pulleys, tendon, stages,
                       tuple(limits), cyl, None if palm is None else palm * MM, arrows, scale,
                       None if contact is None else (tuple(contact.k), tuple(contact.theta)),
                       (float(lo_[0] - pad), float(lo_[1] - pad), float(hi_[0] + pad), float(hi_[1] + pad)))


def sketch_of(design, contact=None, theta1: float = 0.0, obj=None, palm: float | None = None) -> Sketch | ChainSketch:
    """The studio's drawing of a finger of any n at one contact situation: :func:`finger_sketch` for 2 phalanges
    (rotated by θ1 [rad]), :func:`chain_sketch` for more (θ1 is the contact's own)."""
    if design.n == 2:
        return finger_sketch(design, contact, theta1, obj, palm)
    return chain_sketch(design, contact, obj, palm)
