"""Statics of the 2-phalanx finger: the contact forces of paper eq. (2) and the spring torque.

τ = Jᵀ f with Jᵀ = [[k1, k2 + l1 cos θ2], [0, k2]] and τ = (Ta, −R·Ta + T2).
Forces are normal to their phalanx, positive when they push on the object.
"""
from __future__ import annotations

from .ops import NUMPY


def spring_torque(theta2, ks, theta2_0):
    """T2 = −ks (θ2 − θ2₀) [N·m], positive in the direction of θ2.

    Departs from the paper (T2 = K θ2 Ta): a real spring resists flexion, so K = −ks/Ta
    (docs/conventions.md "Spring sign"; tests/test_statics.py::test_spring_sign_matches_paper_K).
    """
    return -ks * (theta2 - theta2_0)


def proximal_moment(k2, theta2, l1, R, T2, Ta, ops=NUMPY):
    """k1·k2·f1 = (k2(1+R) + R l1 cos θ2) Ta − (k2 + l1 cos θ2) T2 [N·m²] (numerator of eq. 2).

    Its sign is the sign of f1 for any k1 > 0.
    """
    c = ops.cos(theta2)
    return (k2 * (1 + R) + R * l1 * c) * Ta - (k2 + l1 * c) * T2


def distal_torque(R, T2, Ta):
    """τ2 = −R·Ta + T2 [N·m]: the torque the transmission and the spring put on joint 2 (k2·f2 of eq. 2)."""
    return -R * Ta + T2


def contact_forces(k1, k2, theta2, l1, R, T2, Ta, ops=NUMPY):
    """(f1, f2) [N], eq. (2): f1 = proximal_moment/(k1 k2), f2 = (−R Ta + T2)/k2."""
    f1 = proximal_moment(k2, theta2, l1, R, T2, Ta, ops) / (k1 * k2)
    f2 = distal_torque(R, T2, Ta) / k2
    return f1, f2
