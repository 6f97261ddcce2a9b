"""The finger as a sketch: where each part is, in mm in the base frame, at one contact situation.

One home for the drawing's geometry: :func:`synth.plots.figures.draw_finger` (``synth analyze --plot``, the PDF
report) draws a :class:`Sketch` with matplotlib, and :meth:`Sketch.svg` writes the same sketch as plain SVG
for the studio (``synth serve``), fast enough to redraw as a slider moves.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from html import escape

import numpy as np

from ..analysis.interference import link_points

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
