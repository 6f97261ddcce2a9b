"""The finger as a sketch: where each part is, in mm in the base frame, at one contact situation.

One type, `Sketch`, and one builder, `finger_sketch`, for a finger of any n ≥ 2 phalanges:
`synth.plots.figures.draw_finger` (``synth analyze --plot``, the PDF report) draws a 2-phalanx sketch with
matplotlib, and `Sketch.svg` writes any as plain SVG for the studio (``synth serve``), fast enough to redraw as
a slider moves. The forces are drawn as each n's figures draw them (`finger_sketch`), in one colour rule
(`force_colour`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from html import escape

import numpy as np

from ..model.transmissions.linkage import closure
from .mjcf import THICKNESS

MM = 1e3
ARROW_SHARE = 0.4  # 2 phalanges: the larger force is drawn 0.4 l1 long (the paper's figures, draw_finger)
FINGER_ARROW_SHARE = 0.22  # n ≥ 3: the largest 0.22 of the finger's length (the n-phalanx figures)
RED, BLUE = "#d62728", "#1f77b4"  # matplotlib's tab:red and tab:blue
STAGE_COLOURS = ("#9467bd", "#5b3a8c")  # successive four-bar stages, alternating
CHANNEL = THICKNESS / 2  # the tendon's channel behind the contact face, × l1: half the phalanx's depth (as built)


def force_colour(force: float, on: str) -> str:
    """The colour of a contact force f [N] (> 0 pushes) drawn as acting ``on`` the "object" (2 phalanges, the
    paper's figures: red where f ≥ 0, blue where it pulls) or on the "phalanx" (n ≥ 3: blue where f > 0, red where it
    would pull); every drawing of a force takes its colour from here."""
    return RED if (force >= 0 if on == "object" else not force > 0) else BLUE


@dataclass(frozen=True)
class Arrow:
    """A contact force f_i drawn to scale along phalanx i's normal, from ``start`` to ``end``: ``on`` "object", the
    phalanx's force on the object, from the contact; ``on`` "phalanx", the object's force on the phalanx, its head at
    the contact. ``label_at`` is where its name goes, off the phalanx."""

    name: str  #: "f1" .. "fn"
    start: tuple[float, float]  #: [mm]
    end: tuple[float, float]  #: [mm]
    force: float  #: f_i [N], > 0 pushes
    label_at: tuple[float, float]  #: [mm]
    on: str  #: "object" or "phalanx"

    @property
    def contact(self) -> tuple[float, float]:
        """The contact point [mm]."""
        return self.start if self.on == "object" else self.end

    @property
    def colour(self) -> str:
        """`force_colour` of this arrow."""
        return force_colour(self.force, self.on)


@dataclass(frozen=True)
class Sketch:
    """A finger of n ≥ 2 phalanges at one contact situation, every part in the base frame [mm] (origin O at joint 1,
    x along phalanx 1 at θ1 = 0). Parts are numbered as the paper numbers them: phalanx i and force f_i from 1 at
    the palm, joint i at the proximal end of phalanx i, the four-bar stage j driving joint j (2..n). ``O``, ``O1``,
    ``tip``, ``theta1`` and ``theta2`` name them as the paper does for 2 phalanges."""

    theta: tuple[float, ...]  #: joint angles θ1..θn [rad], θ1 the angle of phalanx 1 in the base frame
    joints: tuple[tuple[float, float], ...]  #: joints 1..n, then the tip: n + 1 points
    kind: str  #: "tendon" or "linkage"
    pulleys: tuple[tuple[tuple[float, float], float], ...]  #: (centre, pitch radius) at joints 1..n (tendon)
    tendon: tuple[tuple[float, float], ...]  #: the tendon's path as built: over the pulleys, inside the phalanges
    stages: tuple[tuple[tuple[float, float], ...], ...]  #: per stage 2..n: crank pivot, A, B, output pivot (linkage)
    limits: tuple[tuple[int, float, float, float], ...]  #: (joint j, radius [mm], lo, hi [rad] from phalanx j − 1)
    obj: tuple[tuple[float, float], float] | None  #: a cylinder's centre and radius [mm]
    palm: float | None  #: palm line y [mm]
    forces: tuple[Arrow, ...]  #: f1..fn
    scale: float | None  #: arrows [mm per N]
    contact: tuple[tuple[float, ...], tuple[float, ...]] | None  #: (k [m], θ [rad]) of the contact situation
    bounds: tuple[float, float, float, float]  #: (x_min, y_min, x_max, y_max) of everything, padded [mm]
    springs: tuple[tuple[int, tuple[tuple[float, float], ...], float, tuple[float, float]], ...] = ()
    #: per torsion spring (ks > 0): (joint j, its coil round joint j [mm], ks_j [N·m/rad], where its label goes [mm])

    @property
    def n(self) -> int:
        """Number of phalanges."""
        return len(self.joints) - 1

    @property
    def theta1(self) -> float:
        """θ1 [rad]: phalanx 1 in the base frame, the rotation of the whole finger."""
        return self.theta[0]

    @property
    def theta2(self) -> float:
        """θ2 [rad]: joint 2."""
        return self.theta[1]

    @property
    def O(self) -> tuple[float, float]:
        """Joint 1, the origin [mm]."""
        return self.joints[0]

    @property
    def O1(self) -> tuple[float, float]:
        """Joint 2 [mm] (the distal joint of 2 phalanges)."""
        return self.joints[1]

    @property
    def tip(self) -> tuple[float, float]:
        """The tip of phalanx n [mm]."""
        return self.joints[-1]

    def svg(self, width: int = 560) -> str:
        """The sketch as a standalone SVG (y up, in mm; ``width`` px), each part with an ``id`` (`part_id`):
        ``phalanx_1`` .., ``pulley_1`` .., ``tendon``, ``stage_2`` .., ``joint_limits_2`` .., ``force_f1`` ..,
        ``object``, ``palm``, ``spring_2`` .. (a coil, and its ks in ``spring_2_label``); for 2 phalanges
        ``proximal_phalanx``, ``pulley_distal``, ``linkage``, ``joint_limits``, ``spring``."""
        pair = self.n == 2  # drawn as the 2-phalanx studio always drew it (its tests and screenshots)
        x0, y0, x1, y1 = self.bounds
        w, h = x1 - x0, y1 - y0
        lw = 0.006 * max(w, h)
        flip = f'transform="matrix(1 0 0 -1 0 {y0 + y1:.6g})"'  # y up
        pt = lambda p: f"{p[0]:.4f},{p[1]:.4f}"  # noqa: E731
        label = f"finger at theta2 = {math.degrees(self.theta2):.4g}" if pair else \
            f"{self.n}-phalanx finger at joint angles {', '.join(f'{math.degrees(t):.4g}' for t in self.theta[1:])}"
        out = [f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{x0:.4f} {y0:.4f} {w:.4f} {h:.4f}" width="{width}" '
               f'height="{width * h / w:.0f}" data-testid="finger-drawing" role="img" font-family="sans-serif" '
               f'aria-label="the {label} deg">',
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
            out.append(f'<circle id="{part_id("pulley", j, self.n)}" cx="{cx:.4f}" cy="{cy:.4f}" r="{r:.4f}" '
                       f'fill="none" stroke="#808000" stroke-dasharray="{3 * lw:.4f}" stroke-width="{lw:.4f}"/>')
        for j, pts in enumerate(self.stages, start=2):
            if pts:
                out.append(f'<polyline id="{part_id("stage", j, self.n)}" points="{" ".join(map(pt, pts))}" '
                           f'fill="none" stroke="{STAGE_COLOURS[j % 2]}" stroke-width="{1.5 * lw:.4f}"/>')
                out += [] if pair else [f'<circle cx="{p[0]:.4f}" cy="{p[1]:.4f}" r="{1.4 * lw:.4f}" '
                                        f'fill="{STAGE_COLOURS[j % 2]}"/>' for p in pts[1:3]]
        for i in range(1, self.n + 1):
            a, b = self.joints[i - 1], self.joints[i]
            out.append(f'<line id="{part_id("phalanx", i, self.n)}" x1="{a[0]:.4f}" y1="{a[1]:.4f}" x2="{b[0]:.4f}" '
                       f'y2="{b[1]:.4f}" stroke="{_grey(i, self.n)}" stroke-width="{7 * lw:.4f}" '
                       f'stroke-linecap="round"/>')
        if self.tendon:  # over the phalanges: it runs inside them
            out.append(f'<polyline id="tendon" points="{" ".join(map(pt, self.tendon))}" fill="none" stroke="#808000" '
                       f'stroke-width="{1.3 * lw:.4f}"/>')
        for p in self.joints[:-1]:
            out.append(f'<circle cx="{p[0]:.4f}" cy="{p[1]:.4f}" r="{2.5 * lw:.4f}" fill="#000"/>')
        for j, pts, _, _ in self.springs:
            out.append(f'<polyline id="{part_id("spring", j, self.n)}" points="{" ".join(map(pt, pts))}" fill="none" '
                       f'stroke="#e377c2" stroke-width="{0.8 * lw:.4f}"/>')
        for j, rr, lo, hi in self.limits:
            c, base = self.joints[j - 1], sum(self.theta[:j - 1])
            p = (c[0] + rr * math.cos(base + lo), c[1] + rr * math.sin(base + lo))
            q = (c[0] + rr * math.cos(base + hi), c[1] + rr * math.sin(base + hi))
            out.append(f'<path id="{part_id("joint_limits", j, self.n)}" d="M{pt(p)} A{rr:.4f},{rr:.4f} 0 '
                       f'{1 if hi - lo > math.pi else 0} 1 {pt(q)}" fill="none" stroke="#17becf" '
                       f'stroke-dasharray="{4 * lw:.4f} {1.5 * lw:.4f}" stroke-width="{lw:.4f}"/>')
        for f in self.forces:
            out.append(f'<line id="force_{f.name}" x1="{f.start[0]:.4f}" y1="{f.start[1]:.4f}" x2="{f.end[0]:.4f}" '
                       f'y2="{f.end[1]:.4f}" stroke="{f.colour}" stroke-width="{2 * lw:.4f}" marker-end="url(#head)"/>')
            out.append(f'<circle cx="{f.contact[0]:.4f}" cy="{f.contact[1]:.4f}" r="{1.8 * lw:.4f}" fill="#000"/>')
        out.append("</g>")
        fs = 0.045 * max(w, h)
        halo = "" if pair else f' stroke="#fff" stroke-width="{0.2 * fs:.4f}" stroke-linejoin="round" paint-order="stroke"'
        for f in self.forces:  # text outside the flipped group, so that it reads upright
            out.append(f'<text x="{f.label_at[0]:.4f}" y="{y0 + y1 - f.label_at[1]:.4f}" font-size="{fs:.4f}" '
                       f'fill="{f.colour}" text-anchor="middle" dominant-baseline="middle"{halo}>{escape(f.name)}</text>')
        for j, _, ks, at in self.springs:
            out.append(f'<text id="{part_id("spring", j, self.n)}_label" x="{at[0]:.4f}" y="{y0 + y1 - at[1]:.4f}" '
                       f'font-size="{0.8 * fs:.4f}" fill="#a8447f" text-anchor="middle" dominant-baseline="middle"'
                       f'{halo}>{escape(spring_text(j, self.n, ks))}</text>')
        if self.scale is not None:
            vals = ", ".join(f"{f.name} = {f.force:.4g} N" for f in self.forces)
            if pair:  # one line
                lines, small = [f"{vals}; arrows {self.scale:.3g} mm/N"], 0.8 * fs
                ys = [y0 + 0.06 * h]
            else:  # two, each within the width
                lines = [vals, f"arrows {self.scale:.3g} mm/N"]
                small = min(0.8 * fs, 0.96 * w / (0.56 * max(len(s) for s in lines)))
                ys = [y0 + 0.02 * h + (k + 1) * 1.25 * small for k in range(2)]
            for s, y in zip(lines, ys):
                out.append(f'<text x="{x0 + 0.02 * w:.4f}" y="{y:.4f}" font-size="{small:.4f}" fill="#444">'
                           f'{escape(s)}</text>')
        out.append("</svg>")
        return "".join(out)


def coil(c, r0: float, r1: float, turns: float = 2.5, k: int = 60) -> list[tuple[float, float]]:
    """A torsion spring's symbol round the point c: a spiral of ``turns`` from radius r0 to r1 (any length unit)."""
    a = np.linspace(0.0, 2 * math.pi * turns, k)
    rr = np.linspace(r0, r1, k)
    return [(float(c[0] + x * math.cos(t)), float(c[1] + x * math.sin(t))) for x, t in zip(rr, a)]


def spring_name(j: int, n: int) -> str:
    """The name of joint j's spring stiffness: ``ks`` for a 2-phalanx finger's at joint 2, else ``ks<j>``."""
    return "ks" if n == 2 and j == 2 else f"ks{j}"


def spring_text(j: int, n: int, ks: float) -> str:
    """A spring's label: its name and ks [N·m/rad] in N·mm/rad, e.g. "ks = 20 N·mm/rad"."""
    return f"{spring_name(j, n)} = {1e3 * ks:.4g} N·mm/rad"


def springs_of(design) -> list[tuple[int, float]]:
    """(joint j, ks_j [N·m/rad]) of every torsion spring of a design with ks > 0, joint 1 (the palm's) first."""
    sp = design.spring
    out = [(1, sp.base_stiffness)] if sp.base_stiffness > 0 else []
    return out + [(j, k) for j, k in enumerate(sp.stiffness, start=2) if k > 0]


def part_id(part: str, i: int, n: int) -> str:
    """The SVG id of part i (1-based) of an n-phalanx finger: ``phalanx``, ``pulley``, ``stage`` or ``joint_limits``
    and its number, e.g. ``phalanx_3``; a 2-phalanx finger's parts keep their names, e.g. ``proximal_phalanx``,
    ``pulley_distal``, ``linkage``, ``joint_limits``."""
    if n != 2:
        return f"{part}_{i}"
    name = ("proximal", "distal")[i - 1]
    return {"phalanx": f"{name}_phalanx", "pulley": f"pulley_{name}", "stage": "linkage",
            "spring": "spring" if i == 2 else "spring_1"}.get(part, part)


def _grey(i: int, n: int) -> str:
    """Phalanx i's colour: from #555 at the palm to #999 at the tip."""
    if n == 2:
        return ("#555", "#999")[i - 1]
    g = round(0x55 + (0x99 - 0x55) * (i - 1) / (n - 1))
    return f"#{g:02x}{g:02x}{g:02x}"


def _tuple(p) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _turned(x, y, a):
    """(x, y) turned by a [rad]."""
    c, s = np.cos(a), np.sin(a)
    return c * x - s * y, s * x + c * y


def finger_sketch(design, contact=None, theta1: float | None = None, obj=None, palm: float | None = None) -> Sketch:
    """A finger of n ≥ 2 phalanges at one contact situation (a `synth.model.finger.Contact`; every joint at
    0 without one), phalanx 1 at θ1 = ``theta1`` [rad] in the base frame (None: the contact's own θ1), with the
    cylinder ``obj`` it wraps (x, y, diameter [m]) and the palm line y = ``palm`` [m]: the phalanges, the pulleys and
    the tendon, or each stage's crank, coupler and output link (the loop closure of
    `synth.model.transmissions.linkage`), the joint limits, each torsion spring (a coil at its joint), and every
    force f_i to scale along phalanx i's
    normal, drawn as each n's figures draw it (`Arrow`)."""
    n = design.n
    lengths = np.asarray(design.finger.lengths, float)  # [m]
    L = lengths * MM
    own = contact.theta if contact is not None else (0.0,) * n
    theta = np.array([own[0] if theta1 is None else theta1, *own[1:]], float)
    phi = np.cumsum(theta)
    e = np.column_stack([np.cos(phi), np.sin(phi)])  # along each phalanx
    nrm = np.column_stack([-e[:, 1], e[:, 0]])  # its normal, towards the object
    psi = np.concatenate([[0.0], np.cumsum(theta[1:])])  # each phalanx's angle to phalanx 1
    local = np.cumsum(lengths[:, None] * np.column_stack([np.cos(psi), np.sin(psi)]), axis=0)  # in its frame [m]
    J = np.vstack([[0.0, 0.0], MM * np.column_stack(_turned(local[:, 0], local[:, 1], theta[0]))])  # joints, tip [mm]
    pts = list(J)
    t = design.transmission
    pulleys, tendon, stages = (), (), ()
    if t.kind == "tendon":
        r = np.asarray(t.radii, float) * MM
        pulleys = tuple((_tuple(J[i]), float(r[i])) for i in range(n))
        # as the parts route it (synth.exports.parts): up the base at x = −r1, over each pulley's top (π − θ_i of its
        # circle), down into phalanx i behind its contact face, along it and up to the next pulley; knotted in the last
        d = CHANNEL * L[0]
        path = [np.array([-r[0], -4 * d]), np.array([-r[0], 0.0])]
        a = math.pi  # where the tendon meets pulley i: behind it along the body before (the base's x axis first)
        for i in range(n):
            arc = np.linspace(a, a - (math.pi - theta[i]), 30)  # over the top, to along phalanx i
            path += list(J[i] + r[i] * np.column_stack([np.cos(arc), np.sin(arc)]))
            end = L[i] - r[i + 1] if i < n - 1 else L[i] - 2 * d  # the next pulley's back, or the knot
            path += [J[i] + r[i] * e[i] - d * nrm[i], J[i] + end * e[i] - d * nrm[i]]
            if i < n - 1:
                path.append(J[i] + end * e[i])
            a = phi[i] + math.pi
        tendon = tuple(_tuple(p) for p in path)
        pts += list(path) + [J[i] + r[i] * np.array(v) for i in range(n) for v in ((1, 1), (-1, -1))]
    else:
        states = t.states(design.finger, theta)
        drawn = []
        for j in range(2, n + 1):  # stage j on phalanx j − 1: crank at joint j − 1, output link at joint j
            s = t.stages[j - 2]
            ahead = states[j - 1].crank_angle if j < n else 0.0  # the next stage's crank, in phalanx j − 1's frame
            if not states[j - 2].assembles:
                drawn.append(())
                continue
            cl = closure(theta[j - 1] + ahead, lengths[j - 2], s.a, s.b, s.c, s.psi, s.sigma)
            A, B = (J[j - 2] + MM * np.array(_turned(px, py, phi[j - 2]), float)
                    for px, py in ((cl.Ax, cl.Ay), (cl.Bx, cl.By)))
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
    coils = [(j, ks, coil(J[j - 1], 0.02 * L.sum(), 0.045 * L.sum())) for j, ks in springs_of(design)]
    pts += [np.array(p) for _, _, c in coils for p in c]
    cyl = None
    if obj is not None:
        c, rho = np.array([obj.x, obj.y]) * MM, obj.diameter / 2 * MM
        cyl = (_tuple(c), float(rho))
        pts += [c - rho, c + rho]
    arrows, scale = (), None
    if contact is not None:
        arrows, scale, more = _arrows(design, contact, J, e, nrm, L)
        pts += more
    P = np.array(pts)
    lo_, hi_ = P.min(axis=0), P.max(axis=0)
    springs = []
    fs = 0.8 * 0.045 * 1.2 * float(max(hi_ - lo_))  # about the SVG's label size [mm]
    lines = [J] + [np.array(st) for st in stages if st] + ([np.array(tendon)] if tendon else [])
    drawn = np.vstack([a + (b - a) * w for pl in lines for a, b in zip(pl, pl[1:]) for w in np.linspace(0, 1, 25)[:, None]])
    for j, ks, c in coils:  # the label behind the joint (away from the object), clear of the coil and the parts
        back = -(nrm[j - 1] + (nrm[j - 2] if j > 1 else 0.0))
        hw, hh = 0.3 * fs * len(spring_text(j, n, ks)), 0.63 * fs
        for turn in (0, 35, -35, 70, -70, 110, -110, 180):
            u = np.array(_turned(*back, math.radians(turn)))
            u = u / (np.linalg.norm(u) or 1.0)
            at = J[j - 1] + (0.045 * L.sum() + abs(u[0]) * hw + abs(u[1]) * hh + 0.5 * fs) * u
            if not np.any((np.abs(drawn[:, 0] - at[0]) < hw) & (np.abs(drawn[:, 1] - at[1]) < hh)):
                break
        springs.append((j, tuple(c), float(ks), _tuple(at)))
        lo_, hi_ = np.minimum(lo_, at - (hw, hh)), np.maximum(hi_, at + (hw, hh))
    if palm is not None:
        lo_[1], hi_[1] = min(lo_[1], palm * MM), max(hi_[1], palm * MM)
    pad = 0.1 * max(hi_ - lo_)
    return Sketch(tuple(float(x) for x in theta), tuple(_tuple(p) for p in J), t.kind, pulleys, tendon, stages,
                  tuple(limits), cyl, None if palm is None else palm * MM, arrows, scale,
                  None if contact is None else (tuple(contact.k), tuple(contact.theta)),
                  (float(lo_[0] - pad), float(lo_[1] - pad), float(hi_[0] + pad), float(hi_[1] + pad)), tuple(springs))


def _arrows(design, contact, J, e, nrm, L):
    """The contact forces f = J⁻ᵀ τ [N] at the contact as arrows to one scale, the scale [mm/N] and the points they
    reach, as each n's figures draw them: for 2 phalanges the phalanx's force on the object, from the contact, the
    larger ARROW_SHARE l1 long; for n ≥ 3 the object's force on the phalanx, its head at the contact, the largest
    FINGER_ARROW_SHARE of the finger's length."""
    F = np.asarray(design.contact_forces(np.asarray(contact.k, float), np.asarray(contact.theta, float)), float)
    pair = design.n == 2
    scale = (ARROW_SHARE * L[0] if pair else FINGER_ARROW_SHARE * float(L.sum())) / max(float(np.abs(F).max()), 1e-12)
    arrows, pts = [], []
    for i, f in enumerate(float(x) for x in F):
        P = J[i] + contact.k[i] * MM * e[i]
        far = P + scale * f * nrm[i]
        if pair:
            at = P + math.copysign(max(0.55 * scale * abs(f), 0.08 * L[0]), f) * nrm[i] + 0.07 * L[0] * e[i]
            arrows.append(Arrow(f"f{i + 1}", _tuple(P), _tuple(far), f, _tuple(at), "object"))
        else:
            at = far + math.copysign(0.06 * L.sum(), f) * nrm[i]
            arrows.append(Arrow(f"f{i + 1}", _tuple(far), _tuple(P), f, _tuple(at), "phalanx"))
        pts += [far, at]
    return tuple(arrows), float(scale), pts
