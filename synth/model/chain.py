"""Interim constructors of the n-phalanx names over the one model (removed with their last users)."""
from __future__ import annotations

import itertools

import numpy as np

from .design import Design, Spring
from .finger import FREE_RANGE, Finger, cylinder_situation  # noqa: F401
from .transmissions.linkage import FourBar, Linkage, cascade
from .transmissions.tendon import Tendon


def Chain(lengths, limits=None, base_limits=None) -> Finger:
    return Finger(lengths=tuple(lengths), limits=limits, base_limits=base_limits)


def ChainTendon(radii) -> Tendon:
    return Tendon(radii=tuple(radii))


def ChainLinkage(stages) -> Linkage:
    return Linkage(stages=tuple(s if isinstance(s, FourBar) else FourBar(s.a, s.b, s.c, s.psi, s.mode) for s in stages))


def ChainSprings(stiffness, neutral, base_stiffness=0.0, base_neutral=0.0) -> Spring:
    return Spring(stiffness=tuple(stiffness), neutral_angle=tuple(neutral), base_stiffness=base_stiffness,
                  base_neutral_angle=base_neutral)


def ChainDesign(chain, transmission, springs=None, torque=1.0) -> Design:
    return Design(chain, transmission, springs if springs is not None else Spring(), torque)


cascade_symbolic = cascade


def range_grid(chain: Chain, points: int) -> np.ndarray:
    """Joint angles θ (m, n) [rad] on a grid of ``points`` values per joint 2..n over its limits (or FREE_RANGE),
    θ_1 = 0 (no stage depends on it)."""
    axes = [np.linspace(*(chain.joint_limits(j) or FREE_RANGE), points) for j in range(2, chain.n + 1)]
    g = np.array(list(itertools.product(*axes)))
    return np.column_stack([np.zeros(len(g)), g])


def contact_jacobian(k, theta, lengths) -> np.ndarray:
    """J (..., n, n), lower-triangular: J_ij = k_i + Σ_{m=j}^{i−1} l_m cos(θ_{m+1} + … + θ_i) for j ≤ i (θ1 drops
    out: only relative angles enter)."""
    k, theta = np.broadcast_arrays(np.asarray(k, float), np.asarray(theta, float))
    n = k.shape[-1]
    J = np.zeros(k.shape + (n,))
    for i in range(n):
        J[..., i, i] = k[..., i]
        acc = k[..., i]
        rel = np.zeros(k.shape[:-1])  # θ_{m+1} + … + θ_i, growing as m goes down
        for m in range(i - 1, -1, -1):
            rel = rel + theta[..., m + 1]
            acc = acc + lengths[m] * np.cos(rel)
            J[..., i, m] = acc
    return J


def solve_upper(J, tau) -> np.ndarray:
    """f with Jᵀ f = τ, J lower-triangular (..., n, n), by back-substitution from the tip."""
    n = tau.shape[-1]
    f = np.zeros(np.broadcast_shapes(J.shape[:-1], tau.shape))
    for i in range(n - 1, -1, -1):
        s = tau[..., i] - np.einsum("...j,...j->...", J[..., i + 1:, i], f[..., i + 1:])
        f[..., i] = s / J[..., i, i]
    return f


