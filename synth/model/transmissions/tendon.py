"""Tendon-pulley transmission: R = −r2/r1 (paper eq. 3), α = r2/r1."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from ..finger import Arcs, check_positive


def ratio(r1, r2):
    """R = −r2/r1 (eq. 3). r1, r2: proximal / distal pulley radius [m]."""
    return -r2 / r1


@dataclass(frozen=True)
class Tendon:
    """Pulley radii r1 (proximal), r2 (distal) [m]."""

    r1: float
    r2: float
    kind: ClassVar[Literal["tendon"]] = "tendon"

    def __post_init__(self):
        check_positive("transmission.proximal_pulley_radius", self.r1)
        check_positive("transmission.distal_pulley_radius", self.r2)

    @property
    def alpha(self) -> float:
        """Pulley ratio α = r2/r1 (dimensionless)."""
        return self.r2 / self.r1

    def R(self, theta2, l1):
        """R = −r2/r1 (eq. 3), the same at every θ2, in the shape of θ2; l1 is unused."""
        return ratio(self.r1, self.r2) + np.zeros_like(np.asarray(theta2, dtype=float))

    def arcs(self, l1) -> Arcs:
        """A tendon works at every θ2."""
        return None

    def scaled(self, s: float) -> "Tendon":
        """Both pulley radii times s."""
        return Tendon(self.r1 * s, self.r2 * s)
