"""Force isotropy f1 = f2 (paper §4.1, eqs. 5–8 and 13–16).

  G = k1 + l1 cos θ2 + k2
  isotropy holds iff  −R = k2/G − T2/Ta      (eq. 6 for a tendon, −R = α; eq. 8 for a linkage,
                                                −R = h/(h + l1); our T2 = −ks(θ2−θ2₀), paper's K θ2 Ta)
  κ = |f2 − f1| / f2                          (eq. 14)
  ∂(f1/f2)/∂(−R) = −k2 / (k1 (−R + T2/Ta)²)   (eq. 13 with α → −R, Kθ2 → T2/Ta)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import CannotAssemble
from ..model.finger import in_arcs
from ..model.ops import NUMPY
from ..model.statics import pair_forces
from ..model.transmissions.linkage import describe_arcs


def isotropic_ratio(k1, k2, theta2, l1, T2, Ta, ops=NUMPY):
    """The −R that makes f1 = f2 at (k1, k2, θ2): k2/G − T2/Ta (eqs. 6, 8, 12's C)."""
    return k2 / (k1 + l1 * ops.cos(theta2) + k2) - T2 / Ta


def isotropic_k1(k2, theta2, l1, R, T2, Ta, ops=NUMPY):
    """The k1 at which f1 = f2 for given (k2, θ2): the isotropic surface as a graph k1(k2, θ2) [m]."""
    q = T2 / Ta - R
    return (k2 * (1 - q) - l1 * ops.cos(theta2) * q) / q


def kappa(f1, f2):
    """κ = |f2 − f1| / f2 (eq. 14)."""
    return np.abs(f2 - f1) / f2


def sensitivity(k1, k2, R, T2, Ta):
    """∂(f1/f2)/∂(−R) (eq. 13): with a tendon −R = α; with a linkage −R = h/(h+l1)."""
    return -k2 / (k1 * (T2 / Ta - R) ** 2)


@dataclass(frozen=True)
class Box:
    """A closed box of contact situations (eq. 15): k1, k2 [m] and θ2 [rad] ranges, n points each.

    The grid includes the faces, so max κ reaches the box's supremum (a corner, for box (15)).
    """

    k1: tuple[float, float]
    k2: tuple[float, float]
    theta2: tuple[float, float]
    n: int = 61

    @classmethod
    def paper(cls, l1: float, l2: float, n: int = 61) -> "Box":
        """Box (15): 0 < θ2 < π/2, l_i/4 < k_i < 3 l_i/4."""
        return cls((l1 / 4, 3 * l1 / 4), (l2 / 4, 3 * l2 / 4), (0.0, math.pi / 2), n)

    def axes(self):
        """The grid axes (k1 [m], k2 [m], θ2 [rad]): ``n`` evenly spaced points each, ends included."""
        return tuple(np.linspace(lo, hi, self.n) for lo, hi in (self.k1, self.k2, self.theta2))


@dataclass(frozen=True)
class KappaStats:
    """eq. (15)–(16): κ over the situations of a box where f1 > 0 and f2 > 0."""

    max: float | None
    min: float | None
    mean: float | None
    negative_force_fraction: float  # fraction of the box with f1 ≤ 0 or f2 ≤ 0
    tolerance: float
    tolerance_band_fraction: float  # fraction of the box with |f1/f2 − 1| ≤ tolerance


def _box_axes(design, box: Box):
    k1, k2, th = box.axes()
    ok = in_arcs(th, design.transmission.arcs(design.l1))
    if not ok.all():
        raise CannotAssemble("kappa_box.theta2", f"{math.degrees(th[~ok][0]):.4g} deg",
                             "is where the linkage cannot assemble",
                             f"keep the box within {describe_arcs(design.transmission.arcs(design.l1))}")
    return k1, k2, th


def box_forces(design, box: Box):
    """f1, f2 on the box grid, shape (n_θ2, n_k2, n_k1) [N]."""
    k1, k2, th = _box_axes(design, box)
    R, T2 = design.R(th)[:, None, None], design.T2(th)[:, None, None]
    f1, f2 = pair_forces(k1[None, None, :], k2[None, :, None], th[:, None, None], design.l1, R, T2, design.torque)
    return np.broadcast_arrays(f1, f2)


def kappa_stats(design, box: Box, tolerance: float = 0.1) -> KappaStats:
    """κ = |f2 − f1|/f2 (eq. 14) over the box where both forces are positive, the fraction with a force ≤ 0, and the
    fraction within |f1/f2 − 1| ≤ tolerance."""
    f1, f2 = box_forces(design, box)
    pos = (f1 > 0) & (f2 > 0)
    band = (f2 > 0) & (np.abs(f1 / np.where(f2 > 0, f2, 1.0) - 1) <= tolerance)
    k = kappa(f1[pos], f2[pos])
    return KappaStats(
        max=float(k.max()) if k.size else None,
        min=float(k.min()) if k.size else None,
        mean=float(k.mean()) if k.size else None,
        negative_force_fraction=float(1 - pos.mean()),
        tolerance=tolerance,
        tolerance_band_fraction=float(band.mean()),
    )


@dataclass(frozen=True)
class IsotropicSurface:
    """f1 = f2 as k1(k2, θ2) on a grid (paper Fig. 5). ``on_phalanx`` masks 0 < k1 ≤ l1, f2 > 0."""

    k2: np.ndarray
    theta2: np.ndarray
    k1: np.ndarray  # shape (n_θ2, n_k2); 0 where not on_phalanx
    on_phalanx: np.ndarray


def isotropic_surface(design, box: Box) -> IsotropicSurface:
    """The isotropic surface f1 = f2 (paper Fig. 5): k1 [m] as a function of (k2 [m], θ2 [rad]) over the box."""
    _, k2, th = _box_axes(design, box)
    R, T2 = design.R(th)[:, None], design.T2(th)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        k1 = isotropic_k1(k2[None, :], th[:, None], design.l1, R, T2, design.torque)
    ok = np.isfinite(k1) & (k1 > 1e-9 * design.l1) & (k1 <= design.l1) & ((T2 / design.torque - R) > 0)  # k1 ~ 0: at O
    return IsotropicSurface(k2, th, np.where(ok, k1, 0.0), ok)
