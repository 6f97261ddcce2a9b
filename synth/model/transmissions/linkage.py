"""Four-bar linkage transmission (paper eqs. 3–4): one four-bar per joint 2..n, a cascade for n ≥ 3.

One stage (`FourBar`), in the frame of its ground phalanx, O = (0,0) its crank pivot, O1 = (l1,0):

  a    crank OA, driven by Ta [m]          b    coupler AB [m]
  c    output link O1B, rigid with the distal phalanx, at angle θ2 − ψ [m]
  ψ    angle from the output link to the distal phalanx [rad]
  h    signed distance O1 → I, I = line AB ∩ line OO1, positive beyond O1 [m]
  R    = −h/(h + l1)

Assembly mode: the side of the directed line O→B on which A lies. ``"left"`` (σ = +1) means
cross(B, A) > 0, i.e. A is counter-clockwise of O→B. The mode cannot change inside an
assemblable arc; at an arc's end O, A and B are collinear (a toggle) and R has a pole, so the
arc ends are mechanical stops.

A cascade (`Linkage` with n − 1 stages): stage i (i = 2..n) sits on phalanx i−1, its crank at joint i−1
and its output link at joint i. The last stage's output link is fixed to phalanx n at ψ_n; an earlier stage's
output link is one body with the next stage's crank, at the angle ψ_i behind it. With R_i the ratio of stage i
(eq. 3) at θ_eff,i = θ_i + (crank angle of stage i+1, in phalanx i's frame; 0 for i = n), virtual work gives
the coefficients of τ = Tᵀ t: c_1 = 1, c_i = (−1)^{i−1} R_2 ⋯ R_i. For n = 2, c_2 = −R.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal, NamedTuple

import numpy as np

from ..errors import CannotAssemble, InputError
from ..finger import Arcs, check_count, check_positive, merge_arcs
from ..ops import NUMPY

MODES = {"left": 1.0, "right": -1.0}


class Closure(NamedTuple):
    """Loop closure at θ2. ``disc`` = sin²δ ≥ 0 iff the linkage assembles there."""

    Ax: object
    Ay: object
    Bx: object
    By: object
    disc: object


def closure(theta2, l1, a, b, c, psi, sigma, ops=NUMPY, eps=0.0, trig=None) -> Closure:
    """Solve the loop: B from θ2, then A on |OA| = a, |AB| = b on side σ of O→B.

    δ is the angle at O between OB and OA: cos δ = (a² + |OB|² − b²)/(2a|OB|).
    Where the loop cannot close, disc < 0 and A is computed with sin δ = 0 (finite, not valid).
    ``eps`` > 0 keeps sin δ ≥ eps so that an NLP never divides by zero at a toggle; NLPs require
    disc ≥ 1e-3, where eps = 1e-9 changes sin δ by < 1e-15.
    ``trig``: (cos θ2, sin θ2) when known (numpy; a θ2 grid shared by many four-bars): B then comes from
    cos(θ2 − ψ) = cos θ2 cos ψ + sin θ2 sin ψ, sin(θ2 − ψ) = sin θ2 cos ψ − cos θ2 sin ψ, without trig on
    every four-bar's array.
    """
    if trig is None:
        Bx = l1 + c * ops.cos(theta2 - psi)
        By = c * ops.sin(theta2 - psi)
    else:
        (ct, st), cp, sp = trig, ops.cos(psi), ops.sin(psi)
        Bx = l1 + c * (ct * cp + st * sp)
        By = c * (st * cp - ct * sp)
    dB = ops.sqrt(Bx * Bx + By * By)
    cd = (a * a + dB * dB - b * b) / (2 * a * dB)
    disc = 1 - cd * cd
    sd = ops.sqrt(ops.fmax(disc, 0) + eps * eps)
    f = a / dB
    Ax = f * (Bx * cd - sigma * By * sd)
    Ay = f * (By * cd + sigma * Bx * sd)
    return Closure(Ax, Ay, Bx, By, disc)


def transmission_cos(theta2, l1, a, b, c, psi, sigma, ops=NUMPY):
    """cos γ of the transmission angle γ at B, between the coupler (B→A) and the output link (B→O1), at θ2 [rad]
    (|cos γ| = 1 at a dead point; 0 is best). The linkage must close there."""
    return closure_cos(closure(theta2, l1, a, b, c, psi, sigma, ops), l1, b, c)


def closure_cos(cl: Closure, l1, b, c):
    """cos γ at B of a solved loop (`transmission_cos`)."""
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


def linkage_state(theta2, l1, a, b, c, psi, sigma, trig=None, crank: bool = True) -> LinkageState:
    """Numpy loop closure of one four-bar or of many at once (every argument an array, broadcast together): at θ2
    [rad], ``assembles`` where sin²δ > 1e-14, and there R (eq. 3, `transmission_ratio`) and the crank angle [rad];
    both 0 elsewhere. `FourBar.state` is this with its own a, b, c, ψ, σ. ``trig`` as in `closure`; without
    ``crank`` the crank angle is left None."""
    cl = closure(np.asarray(theta2, dtype=float), l1, a, b, c, psi, sigma, trig=trig)
    ok = cl.disc > 1e-14
    with np.errstate(divide="ignore", invalid="ignore"):
        R = np.asarray(-1 + l1 * (cl.By - cl.Ay) / (cl.Ax * cl.By - cl.Bx * cl.Ay))
    R[~ok] = 0.0
    return LinkageState(ok, R, np.where(ok, np.arctan2(cl.Ay, cl.Ax), 0.0) if crank else None)


@dataclass(frozen=True)
class FourBar:
    """One four-bar: crank a, coupler b, output link c [m], angle ψ [rad], assembly mode left/right."""

    a: float
    b: float
    c: float
    psi: float
    mode: str = "left"

    def __post_init__(self):
        self.check("transmission")

    def check(self, where: str) -> None:
        """InputError naming ``where``.crank_length etc. unless the lengths are > 0, ψ finite and the mode known."""
        check_positive(f"{where}.crank_length", self.a)
        check_positive(f"{where}.coupler_length", self.b)
        check_positive(f"{where}.output_length", self.c)
        if not math.isfinite(self.psi):
            raise InputError(f"{where}.output_angle", self.psi, "must be finite")
        if self.mode not in MODES:
            raise InputError(f"{where}.assembly_mode", self.mode, "is not a mode",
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
        return linkage_state(theta2, l1, self.a, self.b, self.c, self.psi, self.sigma)

    def R(self, theta2, l1):
        """R(θ2); raises `CannotAssemble` at any θ2 where the loop does not close."""
        st = self.state(theta2, l1)
        if not np.all(st.assembles):
            bad = float(np.asarray(theta2, dtype=float)[~st.assembles].flat[0])
            raise CannotAssemble("theta2", f"{math.degrees(bad):.4g} deg", "the linkage cannot assemble there",
                                 f"stay within its assemblable arcs {describe_arcs(self.arcs(l1))}")
        return st.R

    def scaled(self, s: float) -> "FourBar":
        """Lengths a, b, c times s; ψ and the assembly mode unchanged."""
        return FourBar(self.a * s, self.b * s, self.c * s, self.psi, self.mode)


def stage_closures(stages, lengths, theta, ops=NUMPY, eps: float = 1e-9) -> list[Closure]:
    """Each stage's loop closure at the joint angles θ (n numbers or arrays), stage i = 2..n at index i − 2, in the
    frame of its ground phalanx i − 1; solved from the tip down, stage i at θ_i + the crank angle of stage i + 1
    (module docstring). Stage parameters (a, b, c, ψ, σ) numbers or CasADi symbols; ``eps`` as in `closure`."""
    n = len(lengths)
    out, ahead = [None] * (n - 1), 0.0
    for i in range(n, 1, -1):
        a, b, c, psi, sigma = stages[i - 2]
        cl = closure(theta[i - 1] + ahead, lengths[i - 2], a, b, c, psi, sigma, ops, eps)
        out[i - 2], ahead = cl, ops.atan2(cl.Ay, cl.Ax)
    return out


def cascade(stages, lengths, theta, ops=NUMPY, eps: float = 1e-9):
    """The coefficients c = (1, c_2, …, c_n) of a cascade and each stage's closure discriminant sin²δ at the joint
    angles θ (`stage_closures`). disc_i > 0 where stage i closes."""
    cls = stage_closures(stages, lengths, theta, ops, eps)
    coef, prod = [1.0], 1.0
    for cl, l in zip(cls, lengths):
        prod = -prod * transmission_ratio(cl, l)
        coef.append(prod)
    return coef, [cl.disc for cl in cls]


@dataclass(frozen=True, init=False)
class Linkage:
    """Four-bar transmission: ``stages[i]`` drives joint i + 2. ``Linkage(a, b, c, psi, mode)`` is the 2-phalanx
    finger's one four-bar; ``Linkage(stages=[FourBar(...), ...])`` a cascade for any n.

    Examples:
        >>> import math
        >>> k = synth.Linkage(0.03, 0.05, 0.01, math.radians(120), "right")   # a, b, c [m], ψ [rad], assembly mode
        >>> k.kind
        'linkage'
    """

    stages: tuple[FourBar, ...]
    kind: ClassVar[Literal["linkage"]] = "linkage"

    def __init__(self, a=None, b=None, c=None, psi=None, mode="left", *, stages=None):
        if stages is None:
            stages = (FourBar(a, b, c, psi, mode),)
        else:
            if not (a is None and b is None and c is None and psi is None):
                raise TypeError("give either a, b, c, psi (and mode) or stages=[...], not both")
            stages = tuple(stages)
            for i, s in enumerate(stages):
                if not isinstance(s, FourBar):
                    raise InputError(f"transmission.stages[{i}]", s, "is not a four-bar", "give FourBar(a, b, c, psi, mode)")
        object.__setattr__(self, "stages", stages)

    def _one(self) -> FourBar:
        return self.stages[0]

    a = property(lambda self: self._one().a, doc="Crank length a [m] of the stage driving joint 2.")
    b = property(lambda self: self._one().b, doc="Coupler length b [m] of the stage driving joint 2.")
    c = property(lambda self: self._one().c, doc="Output link length c [m] of the stage driving joint 2.")
    psi = property(lambda self: self._one().psi, doc="Output angle ψ [rad] of the stage driving joint 2.")
    mode = property(lambda self: self._one().mode, doc="Assembly mode of the stage driving joint 2.")
    sigma = property(lambda self: self._one().sigma, doc="The assembly mode of the stage driving joint 2 as σ = ±1.")

    def _pair(self, what: str) -> FourBar:
        if len(self.stages) != 1:
            raise TypeError(f"{what} is a function of theta2 alone only for one four-bar (2 phalanges); "
                            "a cascade's stages depend on the joints above them")
        return self.stages[0]

    def check(self, finger) -> None:
        """InputError unless there is one stage per joint 2..n of ``finger``."""
        check_count("transmission.stages", self.stages, finger.n - 1, "joints 2..n")

    def params(self) -> list[tuple]:
        """(a, b, c, ψ, σ) of each stage, as `cascade` takes them."""
        return [(s.a, s.b, s.c, s.psi, s.sigma) for s in self.stages]

    def states(self, finger, theta) -> list[LinkageState]:
        """Per stage i = 2..n: its `LinkageState` at joint angles θ (..., n) [rad], from the tip down."""
        theta = np.asarray(theta, float)
        n = finger.n
        out = [None] * (n - 1)
        ahead = np.zeros(theta.shape[:-1])  # crank angle of the stage above, in this stage's output frame
        for i in range(n, 1, -1):
            st = self.stages[i - 2].state(theta[..., i - 1] + ahead, finger.lengths[i - 2])
            out[i - 2] = st
            ahead = st.crank_angle
        return out

    def transmission_angles(self, finger, theta) -> np.ndarray:
        """γ of each stage at joint angles θ (..., n) [rad]: (n − 1, ...), the angle at B between the coupler and the
        output link (`closure_cos`); NaN where the stage does not close."""
        theta = np.asarray(theta, float)
        cls = stage_closures(self.params(), finger.lengths, list(np.moveaxis(theta, -1, 0)), NUMPY, 0.0)
        out = []
        for cl, s, l in zip(cls, self.stages, finger.lengths):
            g = np.arccos(np.clip(closure_cos(cl, l, s.b, s.c), -1.0, 1.0))
            out.append(np.where(np.asarray(cl.disc) > 1e-14, g, np.nan))
        return np.array(np.broadcast_arrays(*out))

    def closure_margin(self, finger, theta) -> np.ndarray:
        """sin²δ of each stage at joint angles θ (m, n) [rad]: (n − 1, m); > 0 where the stage closes."""
        return np.array(cascade(self.params(), finger.lengths, list(np.asarray(theta, float).T), NUMPY)[1])

    def coefficients(self, finger, theta) -> np.ndarray:
        """c = (1, c_2, …, c_n) at joint angles θ (..., n) [rad]; CannotAssemble where a stage does not close."""
        theta = np.asarray(theta, float)
        sts = self.states(finger, theta)
        for i, st in enumerate(sts):
            if not np.all(st.assembles):
                if len(self.stages) == 1:
                    bad = float(theta[..., 1][~st.assembles].flat[0])
                    raise CannotAssemble("theta2", f"{math.degrees(bad):.4g} deg", "the linkage cannot assemble there",
                                         f"stay within its assemblable arcs {describe_arcs(self.arcs(finger.l1))}")
                raise CannotAssemble(f"transmission.stages[{i}]", "four-bar",
                                     f"the stage driving joint {i + 2} does not close at a configuration asked for",
                                     "change its a, b, c or psi, or the joint angles")
        c = np.ones(theta.shape)
        prod = np.ones(theta.shape[:-1])
        for i in range(2, finger.n + 1):
            prod = -prod * sts[i - 2].R
            c[..., i - 1] = prod
        return c

    def state(self, theta2, l1) -> LinkageState:
        """The one four-bar's closure at θ2 [rad] (2 phalanges): `FourBar.state`."""
        return self._pair("the linkage state").state(theta2, l1)

    def arcs(self, l1) -> Arcs:
        """θ2 arcs [rad] where the one four-bar closes (2 phalanges): None if everywhere, [] if nowhere."""
        return self._pair("the assemblable arc").arcs(l1)

    def R(self, theta2, l1):
        """R(θ2) of the one four-bar (2 phalanges); raises CannotAssemble at any θ2 where the loop does not close."""
        return self._pair("R").R(theta2, l1)

    def scaled(self, s: float) -> "Linkage":
        """Every stage's lengths times s; angles and modes unchanged."""
        return Linkage(stages=tuple(st.scaled(s) for st in self.stages))



def describe_arcs(arcs: Arcs) -> str:
    """θ2 arcs [rad] as text in degrees, e.g. '[0 deg, 100 deg]'."""
    if arcs is None:
        return "[full circle]"
    if not arcs:
        return "[none]"
    return ", ".join(f"[{math.degrees(lo):.4g}, {math.degrees(hi):.4g}] deg" for lo, hi in arcs)
