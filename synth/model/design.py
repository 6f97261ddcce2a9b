"""A finger design: phalanges, transmission, spring and actuation torque, evaluated with numpy."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import CannotAssemble, InputError
from .finger import Arcs, Finger, in_arcs, intersect_arcs
from .statics import contact_forces, spring_torque
from .transmissions import Linkage, Tendon
from .transmissions.linkage import describe_arcs


@dataclass(frozen=True)
class Spring:
    """Torsion spring at joint 2: stiffness ks ≥ 0 [N·m/rad], neutral angle θ2₀ [rad]."""

    ks: float = 0.0
    theta2_0: float = 0.0

    def __post_init__(self):
        if not math.isfinite(self.ks) or self.ks < 0:
            raise InputError("spring.stiffness", self.ks, "must be >= 0 and finite", "give a stiffness like \"10 N*mm/rad\"")
        if not math.isfinite(self.theta2_0):
            raise InputError("spring.neutral_angle", self.theta2_0, "must be finite")

    def torque(self, theta2):
        """T2 = −ks (θ2 − θ2₀) [N·m] at distal angle(s) θ2 [rad], positive in the direction of θ2."""
        return spring_torque(np.asarray(theta2, dtype=float), self.ks, self.theta2_0)


@dataclass(frozen=True)
class Design:
    """Everything eq. (2) needs. ``torque`` is the actuation torque Ta > 0 [N·m]."""

    finger: Finger
    transmission: Tendon | Linkage
    spring: Spring = field(default_factory=Spring)
    torque: float = 1.0

    def __post_init__(self):
        if not math.isfinite(self.torque) or self.torque <= 0:
            raise InputError("actuation.torque", self.torque, "must be > 0", "give a torque like \"0.1 N*m\"")
        arcs = self.allowed_arcs()
        if arcs is not None and not arcs:
            raise CannotAssemble(
                "transmission", self.transmission.kind,
                f"the linkage cannot assemble anywhere in the range {describe_arcs(self.finger.limit_arcs())}"
                f" (it closes only on {describe_arcs(self.transmission.arcs(self.finger.l1))})",
                "change a, b, c or psi so that |a - b| <= |OB| <= a + b, or move the joint limits")

    @property
    def l1(self) -> float:
        """Proximal phalanx length l1 [m] (of ``finger``)."""
        return self.finger.l1

    @property
    def l2(self) -> float:
        """Distal phalanx length l2 [m] (of ``finger``)."""
        return self.finger.l2

    def allowed_arcs(self) -> Arcs:
        """θ2 arcs the finger can reach: joint limits ∩ where the transmission assembles."""
        return intersect_arcs(self.transmission.arcs(self.l1), self.finger.limit_arcs())

    def allowed(self, theta2):
        """Boolean mask: θ2 [rad] lies in ``allowed_arcs()`` (modulo 2π)."""
        return in_arcs(theta2, self.allowed_arcs())

    def R(self, theta2):
        """Transmission ratio R(θ2) (eq. 3, dimensionless) at θ2 [rad]; a linkage raises CannotAssemble where its loop
        does not close."""
        return self.transmission.R(theta2, self.l1)

    def T2(self, theta2):
        """Spring torque T2(θ2) = −ks (θ2 − θ2₀) [N·m] at the distal joint, θ2 [rad]."""
        return self.spring.torque(theta2)

    def forces(self, k1, k2, theta2):
        """(f1, f2) [N] at contact situations (k1, k2, θ2), broadcast (eq. 2)."""
        theta2 = np.asarray(theta2, dtype=float)
        return contact_forces(np.asarray(k1, float), np.asarray(k2, float), theta2, self.l1,
                              self.R(theta2), self.T2(theta2), self.torque)

    def scaled(self, s: float) -> "Design":
        """All lengths times s; torques and stiffness unchanged."""
        f = self.finger
        lim = (None, None) if not f.limited else (f.theta2_min, f.theta2_max)
        return Design(Finger(f.l1 * s, f.l2 * s, *lim), self.transmission.scaled(s), self.spring, self.torque)
