"""Where the links are, and whether they run into the palm or an object; a four-bar's transmission angle.

Frames as in docs/conventions.md: base frame with origin O, the proximal phalanx at angle θ1, the distal
one at θ1 + θ2. Links are segments: the phalanges O→O1 and O1→tip, and for a four-bar the crank O→A,
the coupler A→B and the output link B→O1; a tendon finger's pulleys are circles at O and O1.

- :func:`transmission_angle`: γ at B between the coupler and the output link, γ = acos((B→A · B→O1)/(b c)),
  the classic measure of a four-bar's quality (best at 90°; 40°–140° the usual rule).
- :func:`clearance`: the signed least distance [m] of the links to the palm line y = palm over the closing
  range (θ1 = 0, every allowed θ2) and at each object's wrap, and to each object (a cylinder) at its wrap.
  Negative means crossing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.finger import cylinder_contact, in_arcs
from ..model.ops import NUMPY
from ..model.transmissions.linkage import closure, transmission_cos

RULE = math.radians(40)  # the usual least transmission angle (and 180° − it, the most)
LINK_NAMES = {"proximal": "proximal phalanx", "distal": "distal phalanx", "crank": "crank", "coupler": "coupler",
              "output": "output link", "pulley_distal": "distal pulley"}  # for messages


def _rot(x, y, a, ops=NUMPY):
    c, s = ops.cos(a), ops.sin(a)
    return c * x - s * y, s * x + c * y


def link_points(design, theta1, theta2, ops=NUMPY) -> dict:
    """Name → the points of each link in the base frame [m], (x, y) pairs of arrays broadcast over θ1, θ2:
    ``proximal`` (O, O1), ``distal`` (O1, tip), and for a four-bar ``crank`` (O, A), ``coupler`` (A, B),
    ``output`` (B, O1). For a tendon finger ``pulley_distal`` is (O1, r2) (centre, radius)."""
    l1, l2 = design.l1, design.l2
    O = (0 * theta1, 0 * theta1)
    O1 = _rot(l1, 0.0, theta1, ops)
    tip = _rot(l1 + l2 * ops.cos(theta2), l2 * ops.sin(theta2), theta1, ops)
    out = {"proximal": (O, O1), "distal": (O1, tip)}
    t = design.transmission
    if t.kind == "linkage":
        cl = closure(theta2, l1, t.a, t.b, t.c, t.psi, t.sigma, ops)
        A, B = _rot(cl.Ax, cl.Ay, theta1, ops), _rot(cl.Bx, cl.By, theta1, ops)
        out |= {"crank": (O, A), "coupler": (A, B), "output": (B, O1)}
    else:
        out["pulley_distal"] = (O1, t.r2)
    return out


def transmission_angle(design, theta2):
    """γ(θ2) [rad] of a four-bar: the angle at B between the coupler (B→A) and the output link (B→O1)."""
    t = design.transmission
    return np.arccos(np.clip(transmission_cos(theta2, design.l1, t.a, t.b, t.c, t.psi, t.sigma), -1.0, 1.0))


def transmission_range(design, n: int = 721) -> tuple[float, float] | None:
    """(min γ, max γ) [rad] over the θ2 the four-bar reaches (None for a tendon finger)."""
    if design.transmission.kind != "linkage":
        return None
    lo, hi = design.finger.span()
    th = np.linspace(lo, hi, n)
    th = th[in_arcs(th, design.allowed_arcs())]
    if not th.size:
        return None
    g = transmission_angle(design, th)
    return float(g.min()), float(g.max())


@dataclass(frozen=True)
class Clearance:
    """Signed least distances [m] (negative: crossing) of the links to the palm line and to each object,
    and the link that comes closest to each."""

    palm: float | None  #: least height of a link above the palm line over the closing range (None: no palm)
    palm_link: str | None
    objects: tuple[float, ...]  #: per object, the least distance of a transmission link to it at its wrap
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


def _segment_distance(px, py, a, b):
    """Distance [m] from the point (px, py) to the segment a→b (arrays of points broadcast)."""
    ax, ay = a
    bx, by = b
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    s = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.hypot(ax + s * dx - px, ay + s * dy - py)


def _poses(design, objects, n: int):
    """(θ1, θ2) of the closing range: θ1 = 0 over the allowed θ2, and each object's wrap."""
    lo, hi = design.finger.span()
    th = np.linspace(lo, hi, n)
    th = th[in_arcs(th, design.allowed_arcs())]
    t1 = [np.zeros_like(th)]
    t2 = [th]
    for o in objects:
        k1, k2, th2, th1 = cylinder_contact(o.x, o.y, o.diameter / 2, design.l1)
        t1.append(np.array([float(th1)]))
        t2.append(np.array([float(th2)]))
    return np.concatenate(t1), np.concatenate(t2)


def clearance(design, objects=(), palm: float | None = None, n: int = 361) -> Clearance | None:
    """The links' clearance to the palm line y = ``palm`` [m] and to each cylinder of ``objects`` (x, y,
    diameter [m]); None when there is neither."""
    if palm is None and not objects:
        return None
    pal, pal_link = None, None
    if palm is not None:
        t1, t2 = _poses(design, objects, n)
        for name, (p, q) in link_points(design, t1, t2).items():
            if name == "proximal":
                continue  # its base O is the palm's joint; the proximal phalanx starts on the palm line
            if name.startswith("pulley"):
                low = np.asarray(p[1]) - q
            else:
                low = np.minimum(np.asarray(p[1], float), np.asarray(q[1], float))
            v = float(np.nanmin(low)) - palm if np.size(low) else math.inf
            if pal is None or v < pal:
                pal, pal_link = v, name
    objs, obj_links = [], []
    for o in objects:
        k1, k2, th2, th1 = cylinder_contact(o.x, o.y, o.diameter / 2, design.l1)
        best, link = math.inf, None
        for name, (p, q) in link_points(design, float(th1), float(th2)).items():
            if name in ("proximal", "distal"):
                continue  # tangent to the object by construction: the contacts
            if name.startswith("pulley"):
                d = math.hypot(float(p[0]) - o.x, float(p[1]) - o.y) - q - o.diameter / 2
            else:
                d = float(_segment_distance(o.x, o.y, p, q)) - o.diameter / 2
            if d < best:
                best, link = d, name
        objs.append(best if math.isfinite(best) else None)
        obj_links.append(link)
    return Clearance(pal, pal_link, tuple(objs), tuple(obj_links))
