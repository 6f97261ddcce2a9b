"""Fingers of n ≥ 2 phalanges: geometry, transmissions and the kinetostatic model f = J⁻ᵀ Tᵀ t.

Symbols (SI), generalising the 2-phalanx finger (synth/finger.py):
  l_i      length of phalanx i [m], i = 1..n; joint i is at the base of phalanx i (joint 1: the palm)
  θ_i      angle of joint i: θ1 of phalanx 1 in the palm frame, θ_i (i ≥ 2) of phalanx i relative to
           phalanx i−1 [rad]; flexion > 0, 0 = straight
  k_i      contact position on phalanx i from joint i [m]
  f_i      normal contact force on phalanx i [N], positive when it pushes on the object

Statics (the kinetostatic model of Birglen and Gosselin, the seed paper's ref. [16]): τ = Jᵀ f, with J the
lower-triangular contact Jacobian
    J_ii = k_i,   J_ij = k_i + Σ_{m=j}^{i−1} l_m cos(θ_{m+1} + … + θ_i)   (j < i),
and τ = Tᵀ t the joint torques from t = (Ta, T2, …, Tn): the actuation torque Ta at joint 1 and the springs
T_i = −ks_i (θ_i − θ_i0) at joints 2..n. T's first row is (1, c2, …, cn), the rest the identity, so
τ_1 = Ta, τ_i = c_i Ta + T_i. For n = 2, c2 = −R and this is eq. (2). An optional spring at joint 1 (palm to
phalanx 1) adds T_1 = −ks_1 (θ_1 − θ_10) to τ_1; only then does θ_1 enter the forces.
  - tendon: a pulley of radius r_i at joint i, one tendon: c_i = r_i/r_1;
  - linkage: a cascade of four-bars, stage i (i = 2..n) on phalanx i−1 (the ground, length l_{i−1}) as the
    2-phalanx four-bar (synth/transmissions/linkage.py): its crank at joint i−1, its output link at joint i.
    The last stage's output link is fixed to phalanx n at ψ_n; an earlier stage's output link is one body with
    the next stage's crank, at the angle ψ_i behind it. With R_i the ratio of stage i (eq. 3) at
    θ_eff,i = θ_i + (crank angle of stage i+1, in phalanx i's frame; 0 for i = n), virtual work gives
    c_i = (−1)^{i−1} R_2 ⋯ R_i.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np

from .errors import CannotAssemble, InputError
from .finger import TWO_PI, check_positive
from .transmissions.linkage import Linkage

MIN_PHALANGES = 2
FREE_RANGE = (0.0, math.pi / 2)  # the range of a joint without limits: box (15)'s θ range [rad]


def _count(name: str, seq, n: int, what: str) -> None:
    if len(seq) != n:
        raise InputError(name, list(seq), f"has {len(seq)} values for {n} {what}",
                         f"give one value per {what[:-1] if what.endswith('s') else what}")


def _check_limit(name: str, lim) -> None:
    lo, hi = lim
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(name, lim, "must be finite")
    if lo >= hi:
        raise InputError(name, f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg", "has min >= max",
                         "swap or widen the limits")
    if hi - lo > TWO_PI + 1e-12:
        raise InputError(name, f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg", "is wider than 360 deg",
                         "keep max - min <= 360 deg")


@dataclass(frozen=True)
class Chain:
    """Phalanx lengths l_1..l_n [m], optional limits of joints 2..n [rad] (a (lo, hi) pair per joint, or None) and of
    joint 1 (θ_1 of phalanx 1 in the palm frame)."""

    lengths: tuple[float, ...]
    limits: tuple[tuple[float, float] | None, ...] | None = None
    base_limits: tuple[float, float] | None = None

    def __post_init__(self):
        object.__setattr__(self, "lengths", tuple(float(x) if isinstance(x, (int, float)) else x for x in self.lengths))
        if len(self.lengths) < MIN_PHALANGES:
            raise InputError("finger.lengths", list(self.lengths), f"gives {len(self.lengths)} phalanx",
                             "give at least 2 lengths (a finger of one phalanx is not underactuated)")
        for i, x in enumerate(self.lengths):
            check_positive(f"finger.lengths[{i}]", x)
        if self.limits is not None:
            object.__setattr__(self, "limits", tuple(self.limits))
            _count("finger.limits", self.limits, self.n - 1, "joints 2..n")
            for i, lim in enumerate(self.limits):
                if lim is not None:
                    _check_limit(f"finger.limits[{i}]", lim)
        if self.base_limits is not None:
            _check_limit("finger.limits (joint 1)", self.base_limits)

    def joint_limits(self, j: int):
        """The (lo, hi) limits of joint j (1-based) [rad], or None."""
        if j == 1:
            return self.base_limits
        return None if self.limits is None else self.limits[j - 2]

    @property
    def n(self) -> int:
        """Number of phalanges n."""
        return len(self.lengths)

    def check_contact(self, k, field_name: str = "contacts") -> None:
        """InputError unless 0 < k_i ≤ l_i for every phalanx (k: (n,) or (..., n))."""
        k = np.asarray(k, float)
        if k.shape[-1] != self.n:
            raise InputError(f"{field_name}.k", k.tolist(), f"has {k.shape[-1]} values for {self.n} phalanges",
                             "give one contact position per phalanx")
        L = np.asarray(self.lengths)
        bad = ~((k > 0) & (k <= L * (1 + 1e-12)))
        if bad.any():
            i = int(np.argwhere(bad)[0][-1])
            raise InputError(f"{field_name}.k[{i}]", f"{1e3 * float(k[..., i].flat[0]):.4g} mm",
                             f"must lie on phalanx {i + 1}: 0 < k <= {1e3 * self.lengths[i]:.4g} mm", "move the contact")


@dataclass(frozen=True)
class ChainTendon:
    """One tendon over a pulley of radius r_i [m] at each joint i = 1..n: c_i = r_i/r_1."""

    radii: tuple[float, ...]
    kind: ClassVar[Literal["tendon"]] = "tendon"

    def __post_init__(self):
        object.__setattr__(self, "radii", tuple(self.radii))
        for i, r in enumerate(self.radii):
            check_positive(f"transmission.pulley_radii[{i}]", r)

    def check(self, chain: Chain) -> None:
        _count("transmission.pulley_radii", self.radii, chain.n, "joints")

    def coefficients(self, chain: Chain, theta) -> np.ndarray:
        """c = (1, c2, …, cn), T's first row, at joint angles θ (..., n) [rad]: (..., n)."""
        theta = np.asarray(theta, float)
        c = np.asarray(self.radii) / self.radii[0]
        return np.broadcast_to(c, theta.shape).copy()


@dataclass(frozen=True)
class ChainLinkage:
    """A cascade of four-bars, ``stages[i]`` driving joint i + 2 (synth/transmissions/linkage.py's Linkage, ψ as
    described in the module docstring)."""

    stages: tuple[Linkage, ...]
    kind: ClassVar[Literal["linkage"]] = "linkage"

    def __post_init__(self):
        object.__setattr__(self, "stages", tuple(self.stages))

    def check(self, chain: Chain) -> None:
        _count("transmission.stages", self.stages, chain.n - 1, "joints 2..n")

    def states(self, chain: Chain, theta):
        """Per stage i = 2..n, from the tip down: (assembles, R_i, crank angle in phalanx i−1's frame) at θ (..., n)."""
        theta = np.asarray(theta, float)
        n = chain.n
        out = [None] * (n - 1)
        ahead = np.zeros(theta.shape[:-1])  # crank angle of the stage above, in this stage's output frame
        for i in range(n, 1, -1):  # joint i, stage index i − 2
            st = self.stages[i - 2].state(theta[..., i - 1] + ahead, chain.lengths[i - 2])
            out[i - 2] = st
            ahead = st.crank_angle
        return out

    def closure_margin(self, chain: Chain, theta) -> np.ndarray:
        """sin²δ of each stage at θ (m, n): (n − 1, m); > 0 where the stage closes."""
        from .ops import NUMPY

        params = [(s.a, s.b, s.c, s.psi, s.sigma) for s in self.stages]
        return np.array(cascade_symbolic(params, chain.lengths, list(np.asarray(theta, float).T), NUMPY)[1])

    def coefficients(self, chain: Chain, theta) -> np.ndarray:
        """c = (1, c2, …, cn) at θ (..., n); raises CannotAssemble where a stage does not close."""
        theta = np.asarray(theta, float)
        sts = self.states(chain, theta)
        for i, st in enumerate(sts):
            if not np.all(st.assembles):
                raise CannotAssemble(f"transmission.stages[{i}]", "four-bar",
                                     f"the stage driving joint {i + 2} does not close at a configuration asked for",
                                     "change its a, b, c or psi, or the joint angles")
        c = np.ones(theta.shape)
        prod = np.ones(theta.shape[:-1])
        for i in range(2, chain.n + 1):
            prod = -prod * sts[i - 2].R
            c[..., i - 1] = prod
        return c


@dataclass(frozen=True)
class ChainSprings:
    """Torsion springs at joints 2..n: stiffness ks_i ≥ 0 [N·m/rad], neutral angle θ_i0 [rad]; and optionally at
    joint 1, ks_1 (``base_stiffness``) and θ_10 (``base_neutral``)."""

    stiffness: tuple[float, ...]
    neutral: tuple[float, ...]
    base_stiffness: float = 0.0
    base_neutral: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "stiffness", tuple(self.stiffness))
        object.__setattr__(self, "neutral", tuple(self.neutral))
        _count("springs.neutral_angle", self.neutral, len(self.stiffness), "springs")
        for i, (k, t) in enumerate(zip(self.stiffness, self.neutral)):
            if not (math.isfinite(k) and k >= 0):
                raise InputError(f"springs.stiffness[{i}]", k, "must be >= 0 and finite")
            if not math.isfinite(t):
                raise InputError(f"springs.neutral_angle[{i}]", t, "must be finite")
        if not (math.isfinite(self.base_stiffness) and self.base_stiffness >= 0):
            raise InputError("springs.stiffness (joint 1)", self.base_stiffness, "must be >= 0 and finite")
        if not math.isfinite(self.base_neutral):
            raise InputError("springs.neutral_angle (joint 1)", self.base_neutral, "must be finite")

    @property
    def at_base(self) -> bool:
        """Whether there is a spring at joint 1 (then θ_1 enters the forces)."""
        return self.base_stiffness > 0

    def torques(self, theta) -> np.ndarray:
        """T_i = −ks_i (θ_i − θ_i0) for joints 1..n [N·m] (T_1 = 0 without a spring at joint 1), from θ (..., n):
        (..., n)."""
        theta = np.asarray(theta, float)
        base = -self.base_stiffness * (theta[..., :1] - self.base_neutral)
        return np.concatenate([base, -np.asarray(self.stiffness) * (theta[..., 1:] - np.asarray(self.neutral))],
                              axis=-1)


@dataclass(frozen=True)
class ChainDesign:
    """An n-phalanx finger: chain, transmission, springs and actuation torque Ta > 0 [N·m]."""

    chain: Chain
    transmission: ChainTendon | ChainLinkage
    springs: ChainSprings | None = field(default=None)
    torque: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.torque) and self.torque > 0):
            raise InputError("actuation.torque", self.torque, "must be > 0", 'give a torque like "0.1 N*m"')
        self.transmission.check(self.chain)
        if self.springs is None:
            object.__setattr__(self, "springs", ChainSprings((0.0,) * (self.chain.n - 1), (0.0,) * (self.chain.n - 1)))
        _count("springs.stiffness", self.springs.stiffness, self.chain.n - 1, "joints 2..n")

    @property
    def n(self) -> int:
        return self.chain.n

    def joint_torques(self, theta) -> np.ndarray:
        """τ = Tᵀ t [N·m] at joint angles θ (..., n): τ_i = c_i Ta + T_i (c_1 = 1)."""
        theta = np.asarray(theta, float)
        return self.transmission.coefficients(self.chain, theta) * self.torque + self.springs.torques(theta)

    def to_dict(self) -> dict:
        """The design in SI units, as the JSON of `synth analyze` and `synth design` give it."""
        c, sp = self.chain, self.springs
        out = {"phalanges": self.n, "lengths": list(c.lengths), "transmission": self.transmission.kind,
               "limits": None if c.limits is None else [list(x) if x else None for x in c.limits],
               "spring_stiffness": list(sp.stiffness), "spring_neutral_angle": list(sp.neutral),
               "joint1": {"limits": None if c.base_limits is None else list(c.base_limits),
                          "spring_stiffness": sp.base_stiffness, "spring_neutral_angle": sp.base_neutral},
               "actuation_torque": self.torque}
        tr = self.transmission
        if tr.kind == "tendon":
            return out | {"pulley_radii": list(tr.radii)}
        return out | {"stages": [{"crank_length": s.a, "coupler_length": s.b, "output_length": s.c,
                                  "output_angle": s.psi, "assembly_mode": s.mode} for s in tr.stages]}

    def forces(self, k, theta) -> np.ndarray:
        """f = J⁻ᵀ τ [N] at contacts k (..., n) [m] and joint angles θ (..., n) [rad]."""
        k, theta = np.broadcast_arrays(np.asarray(k, float), np.asarray(theta, float))
        return solve_upper(contact_jacobian(k, theta, self.chain.lengths), self.joint_torques(theta))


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


def cylinder_situation(chain: Chain, cx: float, cy: float, rho: float, field: str = "objects"):
    """The contact situation (k (n,) [m], θ (n,) [rad], θ_1 included) of the finger wrapped round a cylinder of
    radius ρ [m] and centre (cx, cy) [m] in the base frame, every phalanx tangent to it.

    The two tangents from a joint to a circle are equally long: k_1 = √(D² − ρ²) from O, then
    k_{i+1} = l_i − k_i and tan(θ_{i+1}/2) = k_{i+1}/ρ; θ_1 = atan2(cy, cx) − atan2(ρ, k_1). InputError unless
    every contact lies on its phalanx (0 < k_i ≤ l_i)."""
    D2 = cx * cx + cy * cy
    if D2 <= rho * rho:
        raise InputError(f"{field}.center", [cx, cy], "puts the finger's base O inside the object",
                         "move the object away from the base")
    k = [math.sqrt(D2 - rho * rho)]
    for i in range(1, chain.n):
        k.append(chain.lengths[i - 1] - k[-1])
    for i, ki in enumerate(k):
        if not 0 < ki <= chain.lengths[i] * (1 + 1e-12):
            raise InputError(f"{field}.center", [cx, cy], f"leaves phalanx {i + 1} off the object: its tangent point "
                             f"is {1e3 * ki:.4g} mm from joint {i + 1}, outside 0..{1e3 * chain.lengths[i]:.4g} mm",
                             "move or resize the object so that it touches every phalanx")
    theta = [math.atan2(cy, cx) - math.atan2(rho, k[0])] + [2 * math.atan2(ki, rho) for ki in k[1:]]
    return np.array(k), np.array(theta)


def cascade_symbolic(stages, lengths, theta, ops, eps: float = 1e-9):
    """A four-bar cascade's coefficients c = (1, c_2, …, c_n) and each stage's closure discriminant at the joint
    angles θ (n numbers), with stage parameters (a, b, c, ψ, σ) numbers or CasADi symbols: the same closure and
    ratio (eq. 3) as ChainLinkage.states, from the tip down, for an NLP. disc_i > 0 where stage i closes."""
    from .transmissions.linkage import closure, transmission_ratio

    n = len(lengths)
    R, disc, ahead = [None] * (n - 1), [None] * (n - 1), 0.0
    for i in range(n, 1, -1):
        a, b, c, psi, sigma = stages[i - 2]
        cl = closure(theta[i - 1] + ahead, lengths[i - 2], a, b, c, psi, sigma, ops, eps)
        R[i - 2], disc[i - 2] = transmission_ratio(cl, lengths[i - 2]), cl.disc
        ahead = ops.atan2(cl.Ay, cl.Ax)
    coef, prod = [1.0], 1.0
    for r in R:
        prod = -prod * r
        coef.append(prod)
    return coef, disc
