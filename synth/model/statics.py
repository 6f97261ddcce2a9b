"""Statics of a finger of n phalanges: f = J⁻ᵀ τ, τ = Tᵀ t (Birglen and Gosselin's kinetostatic model; paper eq. 2
for n = 2).

J is the lower-triangular contact Jacobian
    J_ii = k_i,   J_ij = k_i + Σ_{m=j}^{i−1} l_m cos(θ_{m+1} + … + θ_i)   (j < i),
and τ_i = c_i Ta + T_i the joint torques: c = (1, c_2, …, c_n) from the transmission, Ta the actuation torque
at joint 1, T_i = −ks_i (θ_i − θ_i0) the spring at joint i. Jᵀ f = τ is solved by back-substitution from the
tip. For n = 2, J = [[k1, 0], [k2 + l1 cos θ2, k2]] and c_2 = −R: that is eq. (2), which the tests hold it to.
Forces are normal to their phalanx, positive when they push on the object.

Every function takes lists of per-phalanx values (numbers, numpy arrays that broadcast, or CasADi symbols)
and an ``ops`` namespace, so the numpy sweeps and the CasADi NLPs share one source.
"""
from __future__ import annotations

from .ops import NUMPY


def spring_torque(theta, ks, theta0):
    """T = −ks (θ − θ₀) [N·m], positive in the direction of θ.

    Departs from the paper (T2 = K θ2 Ta): a real spring resists flexion, so K = −ks/Ta
    (docs/conventions.md "Spring sign"; tests/test_statics.py::test_spring_sign_matches_paper_K).
    """
    return -ks * (theta - theta0)


def contact_jacobian(k, theta, lengths, ops=NUMPY) -> list[list]:
    """J as rows: J[i][j] for j ≤ i (lower-triangular), from contacts k_i [m], joint angles θ_i [rad] and lengths
    l_i [m] (lists of n; θ_1 and l_n do not enter)."""
    n = len(k)
    J = []
    for i in range(n):
        row = [None] * (i + 1)
        row[i] = k[i]
        acc, rel = k[i], 0.0
        for m in range(i - 1, -1, -1):
            rel = rel + theta[m + 1]  # θ_{m+1} + … + θ_i
            acc = acc + lengths[m] * ops.cos(rel)
            row[m] = acc
        J.append(row)
    return J


def joint_torques(c, Ta, T) -> list:
    """τ_i = c_i Ta + T_i [N·m] (lists of n)."""
    return [ci * Ta + Ti for ci, Ti in zip(c, T)]


def contact_forces(k, theta, lengths, tau, ops=NUMPY) -> list:
    """f = J⁻ᵀ τ [N]: the normal force on each phalanx (lists of n), by back-substitution from the tip,
    f_i = (τ_i − Σ_{j>i} J_ji f_j) / k_i."""
    J = contact_jacobian(k, theta, lengths, ops)
    n = len(k)
    f = [None] * n
    for i in range(n - 1, -1, -1):
        s = tau[i]
        for j in range(i + 1, n):
            s = s - J[j][i] * f[j]
        f[i] = s / J[i][i]
    return f


def proximal_moment(k2, theta2, l1, R, T2, Ta, ops=NUMPY):
    """k1·k2·f1 [N·m²] of a 2-phalanx finger: k2 τ1 − J21 τ2, eq. (2)'s numerator (back-substitution with k1 k2
    multiplied out), with τ = (Ta, −R Ta + T2). Its sign is the sign of f1 for any k1 > 0."""
    J = contact_jacobian([1.0, k2], [0.0, theta2], [l1, None], ops)
    tau1, tau2 = joint_torques([1.0, -R], Ta, [0.0, T2])
    return k2 * tau1 - J[1][0] * tau2


def distal_torque(R, T2, Ta):
    """τ2 = −R·Ta + T2 [N·m]: the torque the transmission and the spring put on joint 2 of a 2-phalanx finger."""
    return joint_torques([1.0, -R], Ta, [0.0, T2])[1]


def pair_forces(k1, k2, theta2, l1, R, T2, Ta, ops=NUMPY):
    """(f1, f2) [N] of a 2-phalanx finger: `contact_forces` with c = (1, −R), T = (0, T2)."""
    f1, f2 = contact_forces([k1, k2], [0.0, theta2], [l1, None], joint_torques([1.0, -R], Ta, [0.0, T2]), ops)
    return f1, f2
