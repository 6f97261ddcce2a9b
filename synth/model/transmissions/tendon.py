"""Tendon-pulley transmission: one tendon over a pulley of radius r_i at each joint i.

Its joint torques are τ = Tᵀ t with T's first row c = (1, r_2/r_1, …, r_n/r_1): c_i = r_i/r_1. For two phalanges
c_2 = −R with R = −r2/r1 (paper eq. 3), α = r2/r1.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ..finger import Arcs, check_count, check_positive


def ratio(r1, r2):
    """R = −r2/r1 (eq. 3). r1, r2: proximal / distal pulley radius [m]."""
    return -r2 / r1


def coefficients(radii) -> list:
    """c = (1, r_2/r_1, …, r_n/r_1), numbers or CasADi symbols (T's first row)."""
    return [1.0] + [r / radii[0] for r in radii[1:]]


@dataclass(frozen=True, init=False)
class Tendon:
    """Pulley radii r_1..r_n [m], joint 1 first. ``Tendon(r1, r2)`` is the 2-phalanx finger's pair;
    ``Tendon(radii=[...])`` any n.

    Examples:
        >>> t = synth.Tendon(0.01, 0.004)                   # r1, r2 [m]
        >>> t.alpha                                           # r2/r1: R = −alpha
        0.4
    """

    radii: tuple[float, ...]
    kind: ClassVar[Literal["tendon"]] = "tendon"

    def __init__(self, r1=None, r2=None, *, radii=None):
        if radii is None:
            check_positive("transmission.proximal_pulley_radius", r1)
            check_positive("transmission.distal_pulley_radius", r2)
            radii = (r1, r2)
        else:
            if r1 is not None or r2 is not None:
                raise TypeError("give either r1, r2 or radii=[...], not both")
            radii = tuple(radii)
            for i, r in enumerate(radii):
                check_positive(f"transmission.pulley_radii[{i}]", r)
        object.__setattr__(self, "radii", tuple(radii))

    @property
    def r1(self) -> float:
        """Radius r1 of the pulley at joint 1 [m]."""
        return self.radii[0]

    @property
    def r2(self) -> float:
        """Radius r2 of the pulley at joint 2 [m]."""
        return self.radii[1]

    @property
    def alpha(self) -> float:
        """Pulley ratio α = r2/r1 (dimensionless)."""
        return self.r2 / self.r1

    def check(self, finger) -> None:
        """InputError unless there is one radius per joint of ``finger``."""
        check_count("transmission.pulley_radii", self.radii, finger.n, "joints")

    def coefficients(self, finger, theta) -> np.ndarray:
        """c = (1, c_2, …, c_n) at joint angles θ (..., n) [rad]: (..., n), the same everywhere."""
        theta = np.asarray(theta, float)
        return np.broadcast_to(np.asarray(coefficients(self.radii)), theta.shape).copy()

    def R(self, theta2, l1):
        """R = −r2/r1 (eq. 3), the same at every θ2, in the shape of θ2; l1 is unused."""
        return ratio(self.r1, self.r2) + np.zeros_like(np.asarray(theta2, dtype=float))

    def arcs(self, l1) -> Arcs:
        """A tendon works at every θ2."""
        return None

    def scaled(self, s: float) -> "Tendon":
        """Every pulley radius times s."""
        return Tendon(radii=tuple(r * s for r in self.radii))
