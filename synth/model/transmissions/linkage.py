"""Four-bar linkage transmission (paper eqs. 3–4), in the proximal frame O = (0,0), O1 = (l1,0).

  a    crank OA, driven by Ta [m]          b    coupler AB [m]
  c    output link O1B, rigid with the distal phalanx, at angle θ2 − ψ [m]
  ψ    angle from the output link to the distal phalanx [rad]
  h    signed distance O1 → I, I = line AB ∩ line OO1, positive beyond O1 [m]
  R    = −h/(h + l1)

Assembly mode: the side of the directed line O→B on which A lies. ``"left"`` (σ = +1) means
cross(B, A) > 0, i.e. A is counter-clockwise of O→B. The mode cannot change inside an
assemblable arc; at an arc's end O, A and B are collinear (a toggle) and R has a pole, so the
arc ends are mechanical stops.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal, NamedTuple

import numpy as np

from ..errors import CannotAssemble, InputError
from ..finger import Arcs, check_positive, merge_arcs
from ..ops import NUMPY

MODES = {"left": 1.0, "right": -1.0}


class Closure(NamedTuple):
    """Loop closure at θ2. ``disc`` = sin²δ ≥ 0 iff the linkage assembles there."""

    Ax: object
    Ay: object
    Bx: object
    By: object
    disc: object


def closure(theta2, l1, a, b, c, psi, sigma, ops=NUMPY, eps=0.0) -> Closure:
    """Solve the loop: B from θ2, then A on |OA| = a, |AB| = b on side σ of O→B.

    δ is the angle at O between OB and OA: cos δ = (a² + |OB|² − b²)/(2a|OB|).
    Where the loop cannot close, disc < 0 and A is computed with sin δ = 0 (finite, not valid).
    ``eps`` > 0 keeps sin δ ≥ eps so that an NLP never divides by zero at a toggle; NLPs require
    disc ≥ 1e-3, where eps = 1e-9 changes sin δ by < 1e-15.
    """
    Bx = l1 + c * ops.cos(theta2 - psi)
    By = c * ops.sin(theta2 - psi)
    dB = ops.sqrt(Bx * Bx + By * By)
    cd = (a * a + dB * dB - b * b) / (2 * a * dB)
    disc = 1 - cd * cd
    sd = ops.sqrt(ops.fmax(disc, 0) + eps * eps)
    Ax = a / dB * (Bx * cd - sigma * By * sd)
    Ay = a / dB * (By * cd + sigma * Bx * sd)
    return Closure(Ax, Ay, Bx, By, disc)


def transmission_cos(theta2, l1, a, b, c, psi, sigma, ops=NUMPY):
    """cos γ of the transmission angle γ at B, between the coupler (B→A) and the output link (B→O1), at θ2 [rad]
    (|cos γ| = 1 at a dead point; 0 is best). The linkage must close there."""
    cl = closure(theta2, l1, a, b, c, psi, sigma, ops)
    return ((cl.Ax - cl.Bx) * (l1 - cl.Bx) - (cl.Ay - cl.By) * cl.By) / (b * c)


def ratio_parts(cl: Closure, l1):
    """(num, den) with R = −1 + num/den: num = l1 (By − Ay), den = Ax·By − Bx·Ay = cross(A, B).

    den = 0 exactly at the toggles (O, A, B collinear), where R has its pole.
    """
    return l1 * (cl.By - cl.Ay), cl.Ax * cl.By - cl.Bx * cl.Ay


def transmission_ratio(cl: Closure, l1):
    """R = −h/(h + l1) (eq. 3) written without h: R = −1 + l1 (By − Ay)/(Ax·By − Bx·Ay).

    Finite wherever the line AB does not pass through O (i.e. away from the toggles).
    """
    num, den = ratio_parts(cl, l1)
    return -1 + num / den


def h_intersection(cl: Closure, l1):
    """h from the intersection I of line AB with line OO1 (y = 0): h = I_x − l1."""
    return (cl.Ax * cl.By - cl.Bx * cl.Ay) / (cl.By - cl.Ay) - l1


def h_eq4(cl: Closure, theta2, c, psi, ops=NUMPY):
    """h = c (cos(θ2−ψ) − sin(θ2−ψ) cot β) (eq. 4), β the angle of line AB from OO1."""
    cot_beta = (cl.Bx - cl.Ax) / (cl.By - cl.Ay)
    return c * (ops.cos(theta2 - psi) - ops.sin(theta2 - psi) * cot_beta)


def assemblable_arcs(l1, a, b, c, psi) -> Arcs:
    """θ2 arcs where |a − b| ≤ |OB| ≤ a + b, with |OB|² = l1² + c² + 2 l1 c cos(θ2 − ψ).

    Returns None if it closes at every θ2, [] if nowhere.
    """
    lo = ((a - b) ** 2 - l1 * l1 - c * c) / (2 * l1 * c)
    hi = ((a + b) ** 2 - l1 * l1 - c * c) / (2 * l1 * c)
    if hi < -1 or lo > 1:
        return []
    if lo <= -1 and hi >= 1:
        return None
    x_lo = math.acos(min(hi, 1.0))  # cos x <= hi  <=>  |x| >= acos(hi)
    x_hi = math.acos(max(lo, -1.0))  # cos x >= lo  <=>  |x| <= acos(lo)
    if hi >= 1:
        return [(psi - x_hi, psi + x_hi)]
    if lo <= -1:
        return [(psi + x_lo, psi + 2 * math.pi - x_lo)]
    return merge_arcs([(psi - x_hi, psi - x_lo), (psi + x_lo, psi + x_hi)])


class LinkageState(NamedTuple):
    """Numpy loop closure at an array of θ2. Where ``assembles`` is False every value is 0."""

    assembles: np.ndarray
    R: np.ndarray
    crank_angle: np.ndarray  # angle of OA in the proximal frame [rad]


@dataclass(frozen=True)
class Linkage:
    """Four-bar transmission: lengths a, b, c [m], angle ψ [rad], assembly mode left/right."""

    a: float
    b: float
    c: float
    psi: float
    mode: str = "left"
    kind: ClassVar[Literal["linkage"]] = "linkage"

    def __post_init__(self):
        check_positive("transmission.crank_length", self.a)
        check_positive("transmission.coupler_length", self.b)
        check_positive("transmission.output_length", self.c)
        if not math.isfinite(self.psi):
            raise InputError("transmission.output_angle", self.psi, "must be finite")
        if self.mode not in MODES:
            raise InputError("transmission.assembly_mode", self.mode, "is not a mode",
                             'use "left" or "right" (the side of line O->B on which A lies)')

    @property
    def sigma(self) -> float:
        """The assembly mode as a sign σ: +1.0 for "left", −1.0 for "right"."""
        return MODES[self.mode]

    def arcs(self, l1) -> Arcs:
        """θ2 arcs [rad] where the loop closes for proximal length l1 [m]: None if everywhere, [] if nowhere."""
        return assemblable_arcs(l1, self.a, self.b, self.c, self.psi)

    def state(self, theta2, l1) -> LinkageState:
        """Loop closure at an array of θ2 [rad], proximal length l1 [m]: ``assembles`` (sin²δ > 1e-14), and there R
        (eq. 3) and the crank angle [rad]; both 0 elsewhere."""
        theta2 = np.asarray(theta2, dtype=float)
        cl = closure(theta2, l1, self.a, self.b, self.c, self.psi, self.sigma)
        ok = cl.disc > 1e-14
        N = np.where(ok, cl.Ax * cl.By - cl.Bx * cl.Ay, 1.0)
        R = np.where(ok, -1 + l1 * (cl.By - cl.Ay) / N, 0.0)
        return LinkageState(ok, R, np.where(ok, np.arctan2(cl.Ay, cl.Ax), 0.0))

    def R(self, theta2, l1):
        """R(θ2); raises :class:`CannotAssemble` at any θ2 where the loop does not close."""
        st = self.state(theta2, l1)
        if not np.all(st.assembles):
            bad = float(np.asarray(theta2, dtype=float)[~st.assembles].flat[0])
            raise CannotAssemble("theta2", f"{math.degrees(bad):.4g} deg", "the linkage cannot assemble there",
                                 f"stay within its assemblable arcs {describe_arcs(self.arcs(l1))}")
        return st.R

    def scaled(self, s: float) -> "Linkage":
        """Lengths a, b, c times s; ψ and the assembly mode unchanged."""
        return Linkage(self.a * s, self.b * s, self.c * s, self.psi, self.mode)


def describe_arcs(arcs: Arcs) -> str:
    """θ2 arcs [rad] as text in degrees, e.g. '[0 deg, 100 deg]'."""
    if arcs is None:
        return "[full circle]"
    if not arcs:
        return "[none]"
    return ", ".join(f"[{math.degrees(lo):.4g}, {math.degrees(hi):.4g}] deg" for lo, hi in arcs)
