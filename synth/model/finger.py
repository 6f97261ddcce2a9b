"""Geometry of the 2-phalanx finger (paper Fig. 2) and arcs of the distal angle.

Symbols (SI):
  l1, l2   proximal / distal phalanx length [m]
  theta2   distal angle relative to the proximal phalanx [rad]; flexion > 0, 0 = straight
  k1, k2   contact position from O along phalanx 1 / from O1 along phalanx 2 [m]

Frame: proximal frame, O = (0, 0), O1 = (l1, 0); the distal phalanx points along theta2 from O1.
An *arc* is an interval (lo, hi) of theta2 with hi - lo <= 2π; ``None`` is the full periodic circle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

TWO_PI = 2.0 * math.pi
Arcs = list[tuple[float, float]] | None


def check_positive(field: str, x: float) -> None:
    """InputError unless `x` is a finite number > 0 (``field`` names it)."""
    if not (isinstance(x, (int, float)) and math.isfinite(x)):
        raise InputError(field, x, "must be a finite number")
    if x <= 0:
        raise InputError(field, x, "must be > 0", "give a positive length")


@dataclass(frozen=True)
class Finger:
    """Phalanx lengths l1, l2 [m] and optional distal joint limits [rad] (both or neither)."""

    l1: float
    l2: float
    theta2_min: float | None = None
    theta2_max: float | None = None

    def __post_init__(self):
        check_positive("finger.proximal_length", self.l1)
        check_positive("finger.distal_length", self.l2)
        lo, hi = self.theta2_min, self.theta2_max
        if (lo is None) != (hi is None):
            missing = "finger.theta2_max" if hi is None else "finger.theta2_min"
            raise InputError(missing, None, "is missing", "give both joint limits or neither (neither = full circle)")
        if lo is not None:
            for name, v in (("finger.theta2_min", lo), ("finger.theta2_max", hi)):
                if not math.isfinite(v):
                    raise InputError(name, v, "must be finite")
            if lo >= hi:
                raise InputError("finger.theta2_min", f"{math.degrees(lo):g} deg",
                                 f"must be < finger.theta2_max = {math.degrees(hi):g} deg", "swap or widen the limits")
            if hi - lo > TWO_PI + 1e-12:
                raise InputError("finger.theta2_max", f"{math.degrees(hi):g} deg",
                                 "makes a range wider than 360 deg", "keep theta2_max - theta2_min <= 360 deg")

    @property
    def limited(self) -> bool:
        """True if the finger has distal joint limits (θ2_min, θ2_max); False: the full circle."""
        return self.theta2_min is not None

    def limit_arcs(self) -> Arcs:
        """The joint limits as arcs: [(θ2_min, θ2_max)] [rad], or None (the full circle) without limits."""
        return None if not self.limited else [(self.theta2_min, self.theta2_max)]

    def span(self) -> tuple[float, float]:
        """The theta2 interval a grid covers: the limits, or [-π, π) for the full circle."""
        return (self.theta2_min, self.theta2_max) if self.limited else (-math.pi, math.pi)

    def check_contact(self, k1, k2, field: str = "contacts") -> None:
        """Raise if a contact is off its phalanx: 0 < k1 <= l1, 0 < k2 <= l2."""
        for name, k, l in (("k1", k1, self.l1), ("k2", k2, self.l2)):
            k = np.asarray(k, dtype=float)
            bad = ~((k > 0) & (k <= l * (1 + 1e-12)))
            if np.any(bad):
                v = float(k[bad].flat[0]) if k.ndim else float(k)
                raise InputError(f"{field}.{name}", f"{v * 1e3:g} mm",
                                 f"is off its phalanx (0 < {name} <= {l * 1e3:g} mm)",
                                 "move the contact onto the phalanx")


def intersect_arcs(a: Arcs, b: Arcs) -> Arcs:
    """Intersection of two sets of arcs on the circle, expressed in b's frame (a's if b is None)."""
    if a is None:
        return b
    if b is None:
        return a
    out = []
    for lo_b, hi_b in b:
        for lo_a, hi_a in a:
            for k in range(-2, 3):
                lo, hi = max(lo_a + k * TWO_PI, lo_b), min(hi_a + k * TWO_PI, hi_b)
                if hi > lo + 1e-15:
                    out.append((lo, hi))
    return merge_arcs(out)


def merge_arcs(arcs: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted θ2 arcs [rad] with overlapping or touching ones merged."""
    arcs = sorted(arcs)
    out: list[tuple[float, float]] = []
    for lo, hi in arcs:
        if out and lo <= out[-1][1] + 1e-15:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def in_arcs(theta2, arcs: Arcs):
    """Boolean mask: theta2 lies in one of the arcs (modulo 2π)."""
    theta2 = np.asarray(theta2, dtype=float)
    if arcs is None:
        return np.ones(theta2.shape, bool)
    m = np.zeros(theta2.shape, bool)
    for lo, hi in arcs:
        m |= np.mod(theta2 - lo, TWO_PI) <= (hi - lo) + 1e-12
    return m


def contact_point(k2, theta2, l1, ops=np):
    """P = O1 + k2 (cos θ2, sin θ2) in the proximal frame [m]."""
    return l1 + k2 * ops.cos(theta2), k2 * ops.sin(theta2)


def cylinder_contact(cx, cy, rho, l1, ops=np):
    """Contact situation (k1, k2, θ2) of the finger wrapped around a cylinder, and θ1 [rad].

    The cylinder has radius ρ and centre (cx, cy) in the base frame (origin O). Both phalanges are
    tangent to it, the object on their flexion side: with D = |OC|, k1 = √(D² − ρ²); the two
    tangents from O1 are equally long, so k2 = l1 − k1; and tan(θ2/2) = k2/ρ. θ1 is the angle of
    the proximal phalanx in the base frame. Valid when D > ρ and 0 < k1 < l1.
    """
    D2 = cx * cx + cy * cy
    k1 = ops.sqrt(D2 - rho * rho)
    k2 = l1 - k1
    theta2 = 2 * ops.atan2(k2, rho)
    theta1 = ops.atan2(cy, cx) - ops.atan2(rho, k1)
    return k1, k2, theta2, theta1
