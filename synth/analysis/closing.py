"""The closing sequence of the paper's Fig. 1 as checks: a finger that holds an object must first get there.

- **Drive**: with phalanges 1..j−1 held, the transmission turns joint j in flexion anywhere in the joint range:
  c_j(θ) > 0 (τ_j = c_j Ta + T_j; for two phalanges c_2 = −R(θ2), eq. 3). A tendon does by construction
  (c_j = r_j/r_1). A four-bar's R changes sign where its coupler line passes through the joint (γ = 0 or 180°, a
  dead point), so each stage's transmission angle γ must also stay within [γ_min, 180° − γ_min].
- **Closing**: once phalanges 1..j−1 touch the object (at the wrap θʷ), phalanx j turns from its lower limit (0
  without limits) to θʷ_j, the phalanges beyond it at their lower limits: τ_j = c_j Ta + T_j(θ_j) > 0 all along
  (for two phalanges −R Ta + T2 > 0 over [θ2_min, θʷ_2]). The least τ_j [N·m] and where it occurs are reported.

Both use the model's τ = Tᵀ t (`synth.model.design.Design.joint_torques`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import CannotAssemble
from ..model.finger import in_arcs, range_grid

MIN_TRANSMISSION_ANGLE = math.radians(20)  # the default band of γ: [20°, 160°]
DRIVE_POINTS = 20_000  # joint configurations of an n-phalanx range where the drive is checked
PAIR_POINTS = 721  # values of θ2 where a 2-phalanx finger's drive is checked
SWEEP = 181  # angles along each joint's closing path


@dataclass(frozen=True)
class JointDrive:
    """How the transmission turns joint ``joint`` (2..n) with the phalanges before it held: the least c_j (τ_j per
    unit Ta) over the range and the joint angles θ (n) [rad] where, and the stage's least and greatest
    transmission angle γ [rad] (None for a tendon)."""

    joint: int
    least: float
    at: tuple[float, ...]
    gamma: tuple[float, float] | None = None
    gamma_at: tuple[tuple[float, ...], tuple[float, ...]] | None = None

    def to_dict(self) -> dict:
        """JSON (SI)."""
        out = {"joint": self.joint, "least_coefficient": self.least, "at": list(self.at)}
        if self.gamma is not None:
            out |= {"transmission_angle_min": self.gamma[0], "transmission_angle_max": self.gamma[1],
                    "transmission_angle_min_at": list(self.gamma_at[0]),
                    "transmission_angle_max_at": list(self.gamma_at[1])}
        return out


@dataclass(frozen=True)
class Drive:
    """The drive of every joint 2..n over the joint range (``points`` configurations), with the band of γ."""

    joints: tuple[JointDrive, ...]
    min_transmission_angle: float  #: γ_min [rad]: γ must stay in [γ_min, π − γ_min]
    points: int

    def failures(self) -> list[str]:
        """A sentence per joint that is not driven, or whose stage leaves the band of γ; empty when it drives."""
        out, g = [], self.min_transmission_angle
        for j in self.joints:
            at = _angles(j.at)
            if not j.least > 0:
                out.append(f"joint {j.joint}: the transmission stops turning it in flexion (c{j.joint} = "
                           f"{j.least:.3g} at {at}): a dead point inside the range")
            if j.gamma is not None and (j.gamma[0] < g - 1e-12 or j.gamma[1] > math.pi - g + 1e-12):
                worst = 0 if j.gamma[0] < g - 1e-12 else 1
                out.append(f"joint {j.joint}: the four-bar's transmission angle reaches "
                           f"{math.degrees(j.gamma[worst]):.1f} deg at {_angles(j.gamma_at[worst])}, outside "
                           f"{math.degrees(g):.0f}..{180 - math.degrees(g):.0f} deg (near a dead point)")
        return out

    @property
    def ok(self) -> bool:
        """Every joint driven in flexion over the whole range, every γ within the band."""
        return not self.failures()

    def to_dict(self) -> dict:
        """JSON (SI)."""
        return {"ok": self.ok, "min_transmission_angle": self.min_transmission_angle, "points": self.points,
                "joints": [j.to_dict() for j in self.joints], "failures": self.failures()}


@dataclass(frozen=True)
class JointClosing:
    """Joint ``joint`` turning from ``start`` to the wrap's ``end`` [rad] with the phalanges before it on the object:
    the least torque τ_j [N·m] on the way and the angle θ_j [rad] where it occurs (``reason`` when it cannot)."""

    joint: int
    start: float
    end: float
    least: float
    at: float
    reason: str | None = None

    def to_dict(self) -> dict:
        """JSON (SI)."""
        return {"joint": self.joint, "from": self.start, "to": self.end, "least_torque": self.least, "at": self.at,
                "reason": self.reason}


@dataclass(frozen=True)
class Closing:
    """The closing onto one grasp (its wrap θʷ), joint by joint."""

    theta: tuple[float, ...]  #: the wrap's joint angles [rad]
    joints: tuple[JointClosing, ...]

    @property
    def least(self) -> float:
        """The least closing torque over every joint [N·m]."""
        return min(j.least for j in self.joints)

    def failures(self) -> list[str]:
        """A sentence per joint that does not close onto the object."""
        out = []
        for j in self.joints:
            if j.reason:
                out.append(f"joint {j.joint}: {j.reason}")
            elif not j.least > 0:
                out.append(f"joint {j.joint} does not close: the transmission and springs give it "
                           f"{1e3 * j.least:.4g} N·mm <= 0 at theta{j.joint} = {math.degrees(j.at):.4g} deg, on the "
                           f"way from {math.degrees(j.start):.4g} to {math.degrees(j.end):.4g} deg")
        return out

    @property
    def ok(self) -> bool:
        """Every joint closes onto the object: τ_j > 0 all along its path."""
        return not self.failures()

    def to_dict(self) -> dict:
        """JSON (SI)."""
        return {"ok": self.ok, "least_torque": self.least, "joints": [j.to_dict() for j in self.joints],
                "failures": self.failures()}


def _angles(theta) -> str:
    """Joints 2..n by name, each with its unit: "theta2 = 14.14 deg, theta3 = 9 deg"."""
    return ", ".join(f"theta{j} = {math.degrees(t):.4g} deg" for j, t in enumerate(theta[1:], 2))


def drive_grid(design, points: int | None = None) -> np.ndarray:
    """The joint configurations θ (m, n) [rad] where the drive is checked: θ2 over the reachable range (joint 2's
    limits ∩ where the four-bar closes; the full circle without limits) for two phalanges, else a grid over each
    joint's limits (0..90° without)."""
    f = design.finger
    if design.n == 2:
        lo, hi = f.span()
        th = np.linspace(lo, hi, points or PAIR_POINTS)
        th = th[in_arcs(th, design.allowed_arcs())]
        return np.column_stack([np.zeros_like(th), th])
    return range_grid(f.limits, points or DRIVE_POINTS)


def drive(design, min_transmission_angle: float = MIN_TRANSMISSION_ANGLE, points: int | None = None) -> Drive:
    """`Drive` of ``design`` over `drive_grid`; configurations where a four-bar does not close are left
    out (the assembly check reports them)."""
    g = drive_grid(design, points)
    t = design.transmission
    gam = None
    if t.kind == "linkage":
        ok = np.all(np.array([s.assembles for s in t.states(design.finger, g)]).reshape(design.n - 1, -1), axis=0)
        g = g[ok]
        gam = t.transmission_angles(design.finger, g)
    joints = []
    if not len(g):
        return Drive((), min_transmission_angle, 0)
    c = design.coefficients(g)
    for j in range(2, design.n + 1):
        i = int(np.argmin(c[:, j - 1]))
        gj = gj_at = None
        if gam is not None:
            lo, hi = int(np.nanargmin(gam[j - 2])), int(np.nanargmax(gam[j - 2]))
            gj, gj_at = (float(gam[j - 2][lo]), float(gam[j - 2][hi])), (tuple(map(float, g[lo])),
                                                                          tuple(map(float, g[hi])))
        joints.append(JointDrive(j, float(c[i, j - 1]), tuple(map(float, g[i])), gj, gj_at))
    return Drive(tuple(joints), min_transmission_angle, len(g))


def closing_start(design, j: int) -> float:
    """Where joint j starts closing [rad]: its lower limit, or 0 (straight) without limits."""
    lim = design.finger.joint_limits(j)
    return lim[0] if lim is not None else 0.0


def closing_path(design, theta, j: int, sweep: int = SWEEP) -> np.ndarray:
    """Joint angles (sweep, n) [rad] of joint j's closing onto the grasp θ (n): joints 1..j−1 at θ, joint j from
    `closing_start` to θ_j, the joints beyond at their starts (empty where θ_j is below its start)."""
    theta = np.asarray(theta, float)
    n, start = design.n, closing_start(design, j)
    if theta[j - 1] < start - 1e-12:
        return np.zeros((0, n))
    rest = [closing_start(design, i) for i in range(j + 1, n + 1)]
    cfg = np.broadcast_to(np.r_[theta[: j - 1], 0.0, rest], (sweep, n)).copy()
    cfg[:, j - 1] = np.linspace(start, theta[j - 1], sweep)
    return cfg


def closing(design, theta, sweep: int = SWEEP) -> Closing:
    """`Closing` onto the grasp at joint angles θ (n) [rad] (a wrap, or a contact situation's angles)."""
    theta = np.asarray(theta, float)
    joints = []
    for j in range(2, design.n + 1):
        start, end = closing_start(design, j), float(theta[j - 1])
        cfg = closing_path(design, theta, j, sweep)
        if not len(cfg):
            joints.append(JointClosing(j, start, end, math.nan, end, f"the grasp puts it at {math.degrees(end):.4g} "
                                       f"deg, below where it starts closing ({math.degrees(start):.4g} deg)"))
            continue
        try:
            tau = design.joint_torques(cfg)[:, j - 1]
        except CannotAssemble:
            joints.append(JointClosing(j, start, end, math.nan, end, "a four-bar stage does not close on the way"))
            continue
        i = int(np.argmin(tau))
        joints.append(JointClosing(j, start, end, float(tau[i]), float(cfg[i, j - 1])))
    return Closing(tuple(map(float, theta)), tuple(joints))
