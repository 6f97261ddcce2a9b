"""Closed-form solutions of the inverse problem (paper §4.1–4.2).

- Tendon IOP, eq. (6) with the spring: α = k2/G + ks(θ2 − θ2₀)/Ta.
- Linkage IOP with a = b, ψ = π/2 and c given, eq. (9) (misprinted; derived here):
  isotropy needs h/(h + l1) = C (eq. 8), i.e. I = (l1/(1 − C), 0) on line OO1. A lies on line IB
  (so that AB passes through I) and on the perpendicular bisector of OB (so that |OA| = |AB| = a):
  one line–line intersection. Written out it is the paper's formula with its lost grouping restored,
  a = |(l1² + 2 l1 c sin θ2 + c²) √A / (2B)|  (tests/solvers/test_closed_form.py holds both).
- The two-step rule: after α, choose l2 > α l1/(1 − α) (closing-ejection free, eq. 19).
"""
from __future__ import annotations

import math

from ...analysis.isotropy import isotropic_ratio
from ...model.statics import spring_torque


def tendon_alpha(k1, k2, theta2, l1, ks=0.0, theta2_0=0.0, Ta=1.0):
    """α = r2/r1 making (k1, k2, θ2) isotropic (eq. 6)."""
    return isotropic_ratio(k1, k2, theta2, l1, spring_torque(theta2, ks, theta2_0), Ta)


def linkage_a_equals_b(k1, k2, theta2, l1, c, ks=0.0, theta2_0=0.0, Ta=1.0) -> tuple[float, str]:
    """(a = b, assembly mode) making (k1, k2, θ2) isotropic with ψ = π/2 and the given c."""
    C = isotropic_ratio(k1, k2, theta2, l1, spring_torque(theta2, ks, theta2_0), Ta)
    Ix = l1 / (1 - C)
    Bx, By = l1 + c * math.sin(theta2), -c * math.cos(theta2)
    # P = I + t (B − I) with P·B = |B|²/2
    t = ((Bx * Bx + By * By) / 2 - Ix * Bx) / ((Bx - Ix) * Bx + By * By)
    Ax, Ay = Ix + t * (Bx - Ix), t * By
    side = Bx * Ay - By * Ax  # cross(B, A)
    return math.hypot(Ax, Ay), "left" if side > 0 else "right"


def eq9_corrected(k1, k2, theta2, l1, c, ks=0.0, theta2_0=0.0, Ta=1.0) -> float:
    """The paper's eqs. (9)–(12) with the grouping restored: a = |(l1² + 2l1c sinθ2 + c²)√A/(2B)|."""
    C = isotropic_ratio(k1, k2, theta2, l1, spring_torque(theta2, ks, theta2_0), Ta)
    s = math.sin(theta2)
    A = (C - 1) * ((C - 1) * c * c + 2 * c * C * l1 * s) + C * C * l1 * l1
    B = -c * c + C * c * c - l1 * c * s + 2 * C * l1 * c * s + C * l1 * l1
    return abs((2 * l1 * c * s + c * c + l1 * l1) * math.sqrt(A) / (2 * B))


def two_step_distal_length(alpha, l1, margin=0.0) -> float:
    """Shortest closing-ejection-free l2 for a tendon finger without spring: α l1/(1 − α) (+ margin)."""
    return alpha * l1 / (1 - alpha) + margin

