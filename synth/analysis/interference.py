"""Where the parts are, and whether they run into the palm or an object; a four-bar's transmission angle.

Frames as in docs/conventions.md: base frame with origin O (joint 1), phalanx i at the angle φ_i = θ_1 + … + θ_i,
joint i + 1 at its end. Parts (`parts`) are segments — the phalanges, and per four-bar stage i (on phalanx
i − 1, driving joint i) its crank from joint i − 1 to A_i, coupler A_i→B_i and output link B_i→joint i — or discs:
a tendon finger's pulley at joint i, of radius r_i plus its printed flange (`flange_of`: tendon_diameter/2 + wall
of the [build] sizes, 1.25 mm by default, as synth.exports.parts makes it).

Clearance (`clearance`), the model a designer can check by hand:

- **Objects**: at an object's wrap (every phalanx tangent), every transmission part — the links of each stage, or
  each pulley's disc — keeps its distance to the cylinder. The phalanges touch it by construction. The tendon wraps each
  pulley (checked, flange included) and between pulleys runs inside the phalanx behind its contact face (the parts
  route it in a channel D/2 deep, synth.exports.parts), where a cylinder tangent to that face cannot reach; the
  figures draw it schematically, as the common tangent of the pulleys.
- **The palm** is the surface y = palm where the objects rest. The parts that turn about joint 1 inside the
  finger's base — a tendon's pulley at joint 1, or the crank of the stage driving joint 2 — sweep a disc of radius
  r1 (or that crank's length a) about O; that disc is the base, and what lies inside it does not cross the palm.
  Every other part (phalanx 1 aside, which starts at O) stays above the palm at each object's wrap and along each
  joint's closing path onto it (analysis/closing.py); without objects, over the range with θ1 = 0.

Distances are signed: negative means crossing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.finger import cylinder_situation
from ..model.ops import NUMPY
from ..model.transmissions import linkage as lk
from ..model.transmissions.linkage import transmission_cos
from .closing import closing_path, drive_grid

RULE = math.radians(40)  # the usual least transmission angle (and 180° − it, the most)
PULLEY_FLANGE = 1.25e-3  # a printed pulley beyond its pitch radius: tendon_diameter/2 + wall at the [build] defaults
RIM = 1e-6  # points within this relative distance of the base's rim belong to the base (the first crank's pin)
PAIR_NAMES = {("phalanx", 1): "proximal phalanx", ("phalanx", 2): "distal phalanx", ("crank", 2): "crank",
              ("coupler", 2): "coupler", ("output", 2): "output link", ("pulley", 1): "proximal pulley",
              ("pulley", 2): "distal pulley"}  # a 2-phalanx finger's parts, as messages name them


def part_name(key: tuple[str, int], n: int) -> str:
    """A part in words: the paper's names for two phalanges; "phalanx 3", "crank of stages[1]" (named as the file's
    list, stages[k] drives joint k + 2), "pulley at joint 3" for n."""
    if n == 2:
        return PAIR_NAMES[key]
    kind, i = key
    if kind == "phalanx":
        return f"phalanx {i}"
    if kind == "pulley":
        return f"pulley at joint {i}"
    return f"{'output link' if kind == 'output' else kind} of stages[{i - 2}]"


def _rot(x, y, a, ops=NUMPY):
    c, s = ops.cos(a), ops.sin(a)
    return c * x - s * y, s * x + c * y


def parts(lengths, theta, kind, radii=None, stages=None, ops=NUMPY, eps: float = 1e-9, flange: float = 0.0) -> dict:
    """(kind, i) → ("segment", P, Q) or ("disc", centre, r) of every part in the base frame [m], at joint angles θ
    (n numbers, arrays or CasADi expressions; θ1 first): phalanx i, and per stage i (2..n) its crank, coupler and
    output link (``stages``: (a, b, c, ψ, σ) each), or pulley i (``radii``, each disc ``flange`` [m] beyond its
    pitch radius); ``eps`` as in `synth.model.transmissions.linkage.closure` (0: the exact loop)."""
    n = len(lengths)
    J, phi, acc = [(0 * theta[0], 0 * theta[0])], [], 0
    for i in range(n):
        acc = acc + theta[i]
        phi.append(acc)
        J.append((J[-1][0] + lengths[i] * ops.cos(acc), J[-1][1] + lengths[i] * ops.sin(acc)))
    out = {("phalanx", i + 1): ("segment", J[i], J[i + 1]) for i in range(n)}
    if kind == "tendon":
        out |= {("pulley", i + 1): ("disc", J[i], radii[i] + flange) for i in range(n)}
        return out
    for i, cl in enumerate(lk.stage_closures(stages, lengths, theta, ops, eps), start=2):
        base, rot = J[i - 2], phi[i - 2]
        A, B = _rot(cl.Ax, cl.Ay, rot, ops), _rot(cl.Bx, cl.By, rot, ops)
        A, B = (base[0] + A[0], base[1] + A[1]), (base[0] + B[0], base[1] + B[1])
        out |= {("crank", i): ("segment", base, A), ("coupler", i): ("segment", A, B),
                ("output", i): ("segment", B, J[i - 1])}
    return out


def flange_of(workshop) -> float:
    """How far [m] a printed pulley reaches beyond its pitch radius: tendon_diameter/2 + wall of ``workshop`` (the
    [build] sizes, `synth.files.workshop.Workshop`), or PULLEY_FLANGE for None."""
    return PULLEY_FLANGE if workshop is None else workshop.tendon_diameter / 2 + workshop.wall


def design_parts(design, theta, flange: float = 0.0) -> dict:
    """`parts` of ``design`` at joint angles θ (..., n) [rad] (numpy), pulleys ``flange`` [m] beyond their radii."""
    theta = np.asarray(theta, float)
    t = design.transmission
    return parts(design.finger.lengths, list(np.moveaxis(theta, -1, 0)), t.kind,
                 radii=getattr(t, "radii", None), stages=t.params() if t.kind == "linkage" else None, eps=0.0, flange=flange)


def base_radius(design) -> float:
    """The radius [m] of the finger's base about O: the pulley at joint 1, or the crank of the stage driving joint
    2 (the parts that turn about joint 1)."""
    t = design.transmission
    return t.radii[0] if t.kind == "tendon" else t.stages[0].a


def link_points(design, theta1, theta2, ops=NUMPY) -> dict:
    """A 2-phalanx finger's parts by the paper's names (the studio's sketch): ``proximal`` (O, O1), ``distal``
    (O1, tip), and ``crank`` (O, A), ``coupler`` (A, B), ``output`` (B, O1), or ``pulley_distal`` (O1, r2)."""
    t = design.transmission
    ps = parts(design.finger.lengths, [theta1, theta2], t.kind, radii=getattr(t, "radii", None),
               stages=t.params() if t.kind == "linkage" else None, ops=ops)
    names = {("phalanx", 1): "proximal", ("phalanx", 2): "distal", ("crank", 2): "crank", ("coupler", 2): "coupler",
             ("output", 2): "output", ("pulley", 2): "pulley_distal"}
    return {names[k]: v[1:] for k, v in ps.items() if k in names}


def transmission_angle(design, theta2):
    """γ(θ2) [rad] of a four-bar: the angle at B between the coupler (B→A) and the output link (B→O1)."""
    t = design.transmission
    return np.arccos(np.clip(transmission_cos(theta2, design.l1, t.a, t.b, t.c, t.psi, t.sigma), -1.0, 1.0))


def transmission_range(design, points: int | None = None) -> tuple[float, float] | None:
    """(min γ, max γ) [rad] over every four-bar stage and the range the finger reaches (drive_grid); None for a
    tendon finger."""
    t = design.transmission
    if t.kind != "linkage":
        return None
    g = drive_grid(design, points)
    if not len(g):
        return None
    gam = t.transmission_angles(design.finger, g)
    if np.all(np.isnan(gam)):
        return None
    return float(np.nanmin(gam)), float(np.nanmax(gam))


@dataclass(frozen=True)
class Clearance:
    """Signed least distances [m] (negative: crossing) of the parts to the palm and to each object, and the part
    that comes closest to each (in words, `part_name`)."""

    palm: float | None  #: least height of a part above the palm (None: no palm)
    palm_link: str | None
    objects: tuple[float, ...]  #: per object, the least distance of a transmission part to it at its wrap
    object_links: tuple[str | None, ...]

    def to_dict(self) -> dict:
        """The JSON ``clearance`` block (SI)."""
        return {"palm": self.palm, "palm_link": self.palm_link, "objects": list(self.objects),
                "object_links": list(self.object_links)}

    @property
    def least(self) -> float | None:
        """The least of all [m] (None: nothing to clear)."""
        vals = [v for v in (self.palm, *self.objects) if v is not None]
        return min(vals) if vals else None

    def failures(self, margin: float = 0.0) -> list[str]:
        """A sentence per crossing (or clearance below ``margin`` [m]), naming the part and the cause."""
        out = []
        if self.palm is not None and self.palm < margin:
            where = (f"goes {-1e3 * self.palm:.3g} mm below the palm" if self.palm < 0 else
                     f"comes within {1e3 * self.palm:.3g} mm of the palm")
            short = f", {1e3 * (margin - self.palm):.3g} mm short of the {1e3 * margin:.3g} mm clearance" if margin > 0 else ""
            out.append(f"the {self.palm_link} {where}{short} at a grasp or on the way to it (the parts turning about "
                       "joint 1 inside the base aside)")
        for i, (d, link) in enumerate(zip(self.objects, self.object_links)):
            if d is not None and d < margin:
                short = f", {1e3 * (margin - d):.3g} mm short of the {1e3 * margin:.3g} mm clearance" if margin > 0 else ""
                out.append(f"object {i}: the {link} " + (f"crosses it by {-1e3 * d:.3g} mm" if d < 0 else
                                                         f"passes {1e3 * d:.3g} mm from it") + short + " at its wrap")
        return out


def _segment_distance(px, py, a, b):
    """Distance [m] from the point (px, py) to the segment a→b (arrays of points broadcast)."""
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    s = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.hypot(ax + s * dx - px, ay + s * dy - py)


def _rim_roots(P, Q, rb, ops=NUMPY):
    """Where the segment P→Q meets the circle |p| = rb: (s1, s2, disc), s1 ≤ s2 along it (real where disc > 0)."""
    dx, dy = Q[0] - P[0], Q[1] - P[1]
    a, b, c = dx * dx + dy * dy + 1e-30, 2 * (P[0] * dx + P[1] * dy), P[0] * P[0] + P[1] * P[1] - rb * rb
    disc = b * b - 4 * a * c
    root = ops.sqrt(ops.fmax(disc, 0.0) + 1e-24)  # finite slope where it vanishes (1e-12 m² against b ~ 1e-4 m²)
    return (-b - root) / (2 * a), (-b + root) / (2 * a), disc / (b * b + 4 * a * abs_(c, ops) + 1e-30)


def abs_(x, ops):
    return ops.fmax(x, -x)


TINY = 1e-6  # a rim crossing this close to an end of a segment is that end (a segment that starts on the rim)


STEP = 0.005  # the NLP looks this share of a segment beyond where it leaves the base (and owes it that much height)


def palm_margins(shape, p, q, rb, height, ops=NUMPY, stiff: float = 1e3) -> list:
    """Margins [m], each ≥ 0 iff that point of a part is clear of the palm line y = ``height`` or inside the base
    (the disc |p| ≤ rb), for an NLP: a disc's lowest point, or a segment's ends and the points STEP of the segment
    before it enters and after it leaves the base (y is linear along it, so these bound the part outside; those two
    owe STEP of its length more height, and count only where the rim crossing exists: ``stiff`` sets how fast)."""
    rim = rb * (1 + RIM)

    def m(x, y):
        return ops.fmax(y - height, rim - ops.sqrt(x * x + y * y + 1e-30))

    if shape == "disc":
        return [m(p[0], p[1] - q)]
    dx, dy = q[0] - p[0], q[1] - p[1]
    owed = STEP * ops.sqrt(dx * dx + dy * dy + 1e-30)
    s1, s2, disc = _rim_roots(p, q, rb, ops)
    clip = lambda s: ops.fmax(-ops.fmax(-s, -1.0), 0.0)  # noqa: E731  (s into [0, 1])
    out = [m(*p), m(*q)]
    for s, exists in ((clip(clip(s1) - STEP), -ops.fmax(-disc, -s1)),  # enters the base: min(disc, s1) > 0
                      (clip(clip(s2) + STEP), -ops.fmax(-disc, s2 - 1))):  # leaves it: min(disc, 1 − s2) > 0
        out.append(ops.fmax(p[1] + s * dy - height - owed, -stiff * rb * exists))
    return out


def _lowest_outside(P, Q, rb):
    """The least y [m] of the segments P→Q (arrays) over their points outside the base |p| > rb (+inf where none):
    y is linear along a segment, so the least is at an end or where it meets the rim."""
    P = tuple(np.asarray(c, float) for c in P)
    Q = tuple(np.asarray(c, float) for c in Q)
    px, py, qx, qy = np.broadcast_arrays(P[0], P[1], Q[0], Q[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        s1, s2, disc = _rim_roots((px, py), (qx, qy), rb * (1 + RIM))  # the rim as `out` draws it
    out = rb * rb * (1 + RIM) ** 2  # on the base's rim (the first crank's pin A) is in the base
    best = np.full(px.shape, np.inf)
    for s, ok in ((0.0, px * px + py * py > out), (1.0, qx * qx + qy * qy > out),
                  (s1, (disc >= -1e-12) & (s1 > TINY) & (s1 <= 1 + TINY)),  # entering the base: outside before it
                  (s2, (disc >= -1e-12) & (s2 >= -TINY) & (s2 < 1 - TINY))):  # leaving it (at the start too)
        y = py + np.where(ok, np.clip(s, 0.0, 1.0), 0.0) * (qy - py)  # a root at 1 + 1 ulp is the end
        best = np.where(ok, np.minimum(best, y), best)
    return best


def palm_poses(design, objects=(), points: int = 361) -> np.ndarray:
    """Joint angles (m, n) [rad] where the palm is checked: each object's wrap and each joint's closing path onto it,
    or (no objects) the range with θ1 = 0."""
    if not objects:
        return drive_grid(design, points)
    out = []
    for o in objects:
        _, th = cylinder_situation(design.finger, o.x, o.y, o.diameter / 2)
        out += [th[None, :]] + [closing_path(design, th, j, 61) for j in range(2, design.n + 1)]
    return np.concatenate(out)


def _palm(design, poses, palm, flange: float):
    """(least height above the palm [m], the part) over ``poses``."""
    rb, n = base_radius(design), design.n
    best, link = math.inf, None
    for key, (shape, p, q) in design_parts(design, poses, flange).items():
        if key in (("phalanx", 1), ("pulley", 1), ("crank", 2)):
            continue  # phalanx 1 starts at O on the palm; the pulley at joint 1 and the first crank are the base
        if shape == "disc":
            low = np.asarray(p[1], float) - q
            inside = np.hypot(np.asarray(p[0], float), low) <= rb * (1 + RIM)
            low = np.where(inside, np.inf, low)
        else:
            low = _lowest_outside(p, q, rb)
        v = float(np.min(low)) - palm if np.size(low) else math.inf
        if v < best:
            best, link = v, part_name(key, n)
    return best if math.isfinite(best) else None, link


def _object(design, o, flange: float):
    """(least distance of a transmission part to cylinder ``o`` at its wrap [m], the part)."""
    _, th = cylinder_situation(design.finger, o.x, o.y, o.diameter / 2)
    best, link = math.inf, None
    for key, (shape, p, q) in design_parts(design, th, flange).items():
        if key[0] == "phalanx":
            continue  # tangent to the object by construction: the contacts
        if shape == "disc":
            d = math.hypot(float(p[0]) - o.x, float(p[1]) - o.y) - float(q) - o.diameter / 2
        else:
            d = float(_segment_distance(o.x, o.y, p, q)) - o.diameter / 2
        if d < best:
            best, link = d, part_name(key, design.n)
    return (best if math.isfinite(best) else None), link


def clearance(design, objects=(), palm: float | None = None, flange: float = PULLEY_FLANGE) -> Clearance | None:
    """The parts' clearance to the palm y = ``palm`` [m] and to each cylinder of ``objects`` (module docstring), a
    pulley's printed flange ``flange`` [m] beyond its pitch radius; None when there is neither."""
    if palm is None and not objects:
        return None
    pal, pal_link = _palm(design, palm_poses(design, objects), palm, flange) if palm is not None else (None, None)
    objs = [_object(design, o, flange) for o in objects]
    return Clearance(pal, pal_link, tuple(d for d, _ in objs), tuple(k for _, k in objs))
