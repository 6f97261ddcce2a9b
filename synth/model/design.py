"""A finger design: phalanges, transmission, springs and actuation torque, evaluated with numpy."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import CannotAssemble, InputError
from .finger import Arcs, Finger, check_count, in_arcs, intersect_arcs
from .statics import contact_forces, joint_torques, spring_torque
from .transmissions import Linkage, Tendon
from .transmissions.linkage import describe_arcs


@dataclass(frozen=True, init=False)
class Spring:
    """Torsion springs: ``stiffness`` ks_i ≥ 0 [N·m/rad] and ``neutral_angle`` θ_i0 [rad] at joints 2..n, and
    ``base_stiffness``, ``base_neutral_angle`` at joint 1 (palm to phalanx 1; only then does θ1 enter the forces).

    ``Spring(ks, theta2_0)`` is the 2-phalanx finger's spring at joint 2; ``Spring()`` none;
    ``Spring(stiffness=[...], neutral_angle=[...])`` one per joint 2..n.

    Examples:
        >>> s = synth.Spring(0.02, -0.0873)                 # ks [N·m/rad], neutral angle θ2₀ [rad]
        >>> s.ks
        0.02
    """

    stiffness: tuple[float, ...]
    neutral_angle: tuple[float, ...]
    base_stiffness: float
    base_neutral_angle: float

    def __init__(self, ks=None, theta2_0=None, *, stiffness=None, neutral_angle=None, base_stiffness=0.0,
                 base_neutral_angle=0.0):
        if stiffness is None and neutral_angle is None:
            pair = ks is not None or theta2_0 is not None
            ks, theta2_0 = (0.0 if ks is None else ks), (0.0 if theta2_0 is None else theta2_0)
            if not math.isfinite(ks) or ks < 0:
                raise InputError("spring.stiffness", ks, "must be >= 0 and finite", "give a stiffness like \"10 N*mm/rad\"")
            if not math.isfinite(theta2_0):
                raise InputError("spring.neutral_angle", theta2_0, "must be finite")
            stiffness, neutral_angle = ((ks,), (theta2_0,)) if pair else ((), ())
        else:
            if ks is not None or theta2_0 is not None:
                raise TypeError("give either ks, theta2_0 or stiffness=[...], not both")
            stiffness = tuple(stiffness if stiffness is not None else [0.0] * len(neutral_angle))
            neutral_angle = tuple(neutral_angle if neutral_angle is not None else [0.0] * len(stiffness))
            check_count("springs.neutral_angle", neutral_angle, len(stiffness), "springs")
            for i, (k, t) in enumerate(zip(stiffness, neutral_angle)):
                if not (math.isfinite(k) and k >= 0):
                    raise InputError(f"springs.stiffness[{i}]", k, "must be >= 0 and finite")
                if not math.isfinite(t):
                    raise InputError(f"springs.neutral_angle[{i}]", t, "must be finite")
        if not (math.isfinite(base_stiffness) and base_stiffness >= 0):
            raise InputError("springs.stiffness (joint 1)", base_stiffness, "must be >= 0 and finite")
        if not math.isfinite(base_neutral_angle):
            raise InputError("springs.neutral_angle (joint 1)", base_neutral_angle, "must be finite")
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(self, "neutral_angle", neutral_angle)
        object.__setattr__(self, "base_stiffness", float(base_stiffness))
        object.__setattr__(self, "base_neutral_angle", float(base_neutral_angle))

    @classmethod
    def none(cls, n: int) -> "Spring":
        """No spring at any joint of an n-phalanx finger."""
        return cls(stiffness=(0.0,) * (n - 1))

    @property
    def ks(self) -> float:
        """Stiffness ks [N·m/rad] of the spring at joint 2 (0 without)."""
        return self.stiffness[0] if self.stiffness else 0.0

    @property
    def theta2_0(self) -> float:
        """Neutral angle θ2₀ [rad] of the spring at joint 2."""
        return self.neutral_angle[0] if self.neutral_angle else 0.0

    @property
    def at_base(self) -> bool:
        """Whether there is a spring at joint 1 (then θ1 enters the forces)."""
        return self.base_stiffness > 0

    def torque(self, theta2):
        """T2 = −ks (θ2 − θ2₀) [N·m] at joint 2's angle(s) θ2 [rad], positive in the direction of θ2."""
        return spring_torque(np.asarray(theta2, dtype=float), self.ks, self.theta2_0)

    def torques(self, theta) -> np.ndarray:
        """T_i = −ks_i (θ_i − θ_i0) for joints 1..n [N·m] from joint angles θ (..., n) [rad]: (..., n)."""
        theta = np.asarray(theta, float)
        base = spring_torque(theta[..., :1], self.base_stiffness, self.base_neutral_angle)
        rest = spring_torque(theta[..., 1:], np.asarray(self.stiffness), np.asarray(self.neutral_angle))
        return np.concatenate([base, rest], axis=-1)


@dataclass(frozen=True)
class Design:
    """A finger of n ≥ 2 phalanges and everything its statics need: the finger, its transmission (a Tendon with a
    radius per joint, or a Linkage with a four-bar per joint 2..n), the springs and the actuation torque Ta > 0
    [N·m] at joint 1.

    Examples:
        >>> import math
        >>> d = synth.Design(synth.Finger(0.06, 0.04), synth.Tendon(0.009, 0.003), torque=0.5)   # m, N·m
        >>> f1, f2 = d.forces(0.03, 0.02, math.radians(45))   # eq. (2): f2 = (r2/r1) Ta / k2
        >>> round(float(f2), 3)                               # N: (1/3 × 0.5 N·m) / 0.02 m
        8.333
    """

    finger: Finger
    transmission: Tendon | Linkage
    spring: Spring = field(default_factory=Spring)
    torque: float = 1.0

    def __post_init__(self):
        if not math.isfinite(self.torque) or self.torque <= 0:
            raise InputError("actuation.torque", self.torque, "must be > 0", "give a torque like \"0.1 N*m\"")
        self.transmission.check(self.finger)
        if not self.spring.stiffness:
            object.__setattr__(self, "spring", Spring(stiffness=(0.0,) * (self.n - 1),
                                                      base_stiffness=self.spring.base_stiffness,
                                                      base_neutral_angle=self.spring.base_neutral_angle))
        check_count("springs.stiffness", self.spring.stiffness, self.n - 1, "joints 2..n")
        if self.n == 2:
            arcs = self.allowed_arcs()
            if arcs is not None and not arcs:
                raise CannotAssemble(
                    "transmission", self.transmission.kind,
                    f"the linkage cannot assemble anywhere in the range {describe_arcs(self.finger.limit_arcs())}"
                    f" (it closes only on {describe_arcs(self.transmission.arcs(self.finger.l1))})",
                    "change a, b, c or psi so that |a - b| <= |OB| <= a + b, or move the joint limits")

    @property
    def n(self) -> int:
        """Number of phalanges n."""
        return self.finger.n

    @property
    def l1(self) -> float:
        """Length l1 of phalanx 1 [m]."""
        return self.finger.l1

    @property
    def l2(self) -> float:
        """Length l2 of phalanx 2 [m]."""
        return self.finger.l2

    # -- any n ----------------------------------------------------------------------------------
    def coefficients(self, theta) -> np.ndarray:
        """c = (1, c_2, …, c_n), T's first row, at joint angles θ (..., n) [rad]; CannotAssemble where a four-bar
        does not close."""
        return self.transmission.coefficients(self.finger, theta)

    def joint_torques(self, theta) -> np.ndarray:
        """τ = Tᵀ t [N·m] at joint angles θ (..., n) [rad]: τ_i = c_i Ta + T_i."""
        theta = np.asarray(theta, float)
        return self.coefficients(theta) * self.torque + self.spring.torques(theta)

    def contact_forces(self, k, theta) -> np.ndarray:
        """f = J⁻ᵀ τ [N] at contacts k (..., n) [m] and joint angles θ (..., n) [rad]: (..., n)."""
        k, theta = np.broadcast_arrays(np.asarray(k, float), np.asarray(theta, float))
        tau = self.joint_torques(theta)
        f = contact_forces(list(np.moveaxis(k, -1, 0)), list(np.moveaxis(theta, -1, 0)), self.finger.lengths,
                           list(np.moveaxis(tau, -1, 0)))
        return np.stack(np.broadcast_arrays(*f), axis=-1)

    # -- two phalanges (joint 2 alone) ----------------------------------------------------------
    def allowed_arcs(self) -> Arcs:
        """θ2 arcs the finger can reach: joint 2's limits ∩ where its four-bar assembles (2 phalanges)."""
        return intersect_arcs(self.transmission.arcs(self.l1), self.finger.limit_arcs())

    def allowed(self, theta2):
        """Boolean mask: θ2 [rad] lies in ``allowed_arcs()`` (modulo 2π)."""
        return in_arcs(theta2, self.allowed_arcs())

    def R(self, theta2):
        """Transmission ratio R(θ2) (eq. 3, dimensionless) at θ2 [rad] of a 2-phalanx finger; a linkage raises
        CannotAssemble where its loop does not close."""
        return self.transmission.R(theta2, self.l1)

    def T2(self, theta2):
        """Spring torque T2(θ2) = −ks (θ2 − θ2₀) [N·m] at joint 2, θ2 [rad]."""
        return self.spring.torque(theta2)

    def forces(self, k1, k2, theta2):
        """(f1, f2) [N] of a 2-phalanx finger at contact situations (k1, k2, θ2), broadcast (eq. 2)."""
        if self.n != 2:
            raise TypeError(f"forces(k1, k2, theta2) is for 2 phalanges; this finger has {self.n}: use "
                            "contact_forces(k, theta)")
        k1, k2, theta2 = np.broadcast_arrays(np.asarray(k1, float), np.asarray(k2, float), np.asarray(theta2, float))
        R = self.R(theta2)
        tau = joint_torques([1.0, -R], self.torque, [0.0, self.T2(theta2)])
        f1, f2 = contact_forces([k1, k2], [0.0, theta2], self.finger.lengths, tau)
        return f1, f2

    def scaled(self, s: float) -> "Design":
        """All lengths times s; torques and stiffness unchanged."""
        return Design(self.finger.scaled(s), self.transmission.scaled(s), self.spring, self.torque)
