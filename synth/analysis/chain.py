"""Analysis of an n-phalanx finger (the direct problem): every phalanx force, isotropy, κ over a box, which
phalanx loses contact where, sensitivities, and the isotropic tendon radii (the inverse problem, closed form).

  isotropy error  max_i f_i − min_i f_i [N] (0: all forces equal)
  κ               (max_i f_i − min_i f_i) / f_n: for n = 2 this is eq. (14), |f2 − f1|/f2
  force ratio     max_i f_i / min_i f_i (∞ where some f_i ≤ 0)
  sensitivity     ∂f_i/∂c_j = Ta (J⁻ᵀ)_ij: how each force moves with each transmission coefficient c_j
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..model.chain import Chain, ChainDesign, ChainSprings, contact_jacobian, solve_upper
from ..model.errors import InputError
from ..model.parameters import design_dict

NOT_COVERED = (
    "mu* and the grasp-state plane of the whole finger (with the object on the distal phalanx only, n - 1 joints "
    "are free: no one-degree-of-freedom path); given instead for the distal pair with phalanges 1..n-2 held "
    "(distal_pair), for tendon fingers without a spring at joint n-1",
    "closing- and opening-ejection rules (paper section 4.2) of the whole finger; given for the distal pair "
    "(e(theta_n) where f_(n-1) = 0)",
    "robust synthesis (synth design with [tolerances]); synth robust gives no mu* of the distal pair",
    "fates (synth simulate --fates) for the distal pair only (on the whole chain, phalanges 1..n-2 fixed); "
    "no --video",
)


def isotropy_error(f) -> np.ndarray:
    """max_i f_i − min_i f_i [N] over the last axis."""
    f = np.asarray(f, float)
    return f.max(axis=-1) - f.min(axis=-1)


def kappa(f) -> np.ndarray:
    """(max_i f_i − min_i f_i) / f_n: eq. (14) for n = 2."""
    f = np.asarray(f, float)
    return isotropy_error(f) / f[..., -1]


def force_ratio(f) -> np.ndarray:
    """max_i f_i / min_i f_i, ∞ where some force is ≤ 0."""
    f = np.asarray(f, float)
    lo = f.min(axis=-1)
    with np.errstate(divide="ignore"):
        return np.where(lo > 0, f.max(axis=-1) / np.where(lo > 0, lo, 1.0), np.inf)


@dataclass(frozen=True)
class ChainBox:
    """Contact situations on a grid: k_i in [lo, hi] [m] per phalanx, θ_i in [lo, hi] [rad] per joint 2..n, and θ_1
    in ``theta1`` [rad] when a spring at joint 1 makes the forces depend on it (else θ_1 = 0); ``points`` values on
    each axis (faces included)."""

    k: tuple[tuple[float, float], ...]
    theta: tuple[tuple[float, float], ...]
    points: int = 7
    theta1: tuple[float, float] | None = None

    @classmethod
    def paper(cls, chain: Chain, points: int = 7, springs: ChainSprings | None = None) -> "ChainBox":
        """Box (15) for n phalanges: l_i/4 ≤ k_i ≤ 3 l_i/4, 0 ≤ θ_i ≤ π/2; with a spring at joint 1, θ_1 over its
        limits (or 0..π/2)."""
        t1 = None
        if springs is not None and springs.at_base:
            t1 = chain.base_limits or (0.0, math.pi / 2)
        return cls(tuple((L / 4, 3 * L / 4) for L in chain.lengths), ((0.0, math.pi / 2),) * (chain.n - 1), points,
                   t1)

    @property
    def axes(self) -> int:
        """Number of grid axes: 2n − 1, or 2n with θ_1."""
        return len(self.k) + len(self.theta) + (self.theta1 is not None)

    def grid(self):
        """(k, θ) arrays (m, n) over every grid point."""
        t1 = () if self.theta1 is None else (self.theta1,)
        axes = [np.linspace(a, b, self.points) for a, b in self.k + t1 + self.theta]
        pts = np.array(list(itertools.product(*axes)))
        n = len(self.k)
        if self.theta1 is None:
            return pts[:, :n], np.column_stack([np.zeros(len(pts)), pts[:, n:]])
        return pts[:, :n], pts[:, n:]


@dataclass(frozen=True)
class ContactResult:
    """One contact situation: forces f [N], isotropy error [N], κ, force ratio, the phalanges that lose contact."""

    k: tuple[float, ...]
    theta: tuple[float, ...]
    forces: tuple[float, ...]
    isotropy_error: float
    kappa: float
    force_ratio: float
    loses_contact: tuple[int, ...]  # phalanges (1-based) whose force is ≤ 0
    sensitivity: tuple[tuple[float, ...], ...]  # ∂f_i/∂c_j [N], j = 2..n


@dataclass(frozen=True)
class BoxStats:
    """Over the box: κ and the force ratio where every force is positive, and for each phalanx the share of the box
    where its force is ≤ 0 and where it is the first (nearest the palm) to lose contact."""

    points: int
    kappa_max: float
    kappa_min: float
    kappa_mean: float
    ratio_median: float
    all_positive: float  # share of the box where every phalanx pushes
    loses_contact: tuple[float, ...]  # share where f_i ≤ 0, per phalanx
    first_to_lose: tuple[float, ...]  # share where phalanx i is the lowest one with f_i ≤ 0
    closes: float = 1.0  # share of the box's grid where every four-bar stage closes (the shares above are of those)


@dataclass(frozen=True)
class DistalPair:
    """The last two phalanges as a 2-phalanx finger: phalanges 1..n−2 held where they are by their contacts, the
    object on phalanx n only. Joint n−1 is its base, tension F = Ta/r_1 its actuation (Ta' = F r_{n−1}), so the
    grasp-state plane and μ* of synth.analysis.stability apply (eq. 2 is exactly the chain's statics there)."""

    design: object  # synth.model.design.Design
    mu_star: float
    closing_ejection: float
    opening_ejection: float
    never_settles: float
    ejection: object = None  # synth.analysis.ejection.EjectionReport: the rules of paper section 4.2 for the pair

    def to_dict(self) -> dict:
        d = self.design
        return {"assumes": "phalanges 1..n-2 held in place (their contacts keep pushing); the object on phalanx n only",
                "proximal_length": d.l1, "distal_length": d.l2, "proximal_pulley_radius": d.transmission.r1,
                "distal_pulley_radius": d.transmission.r2, "actuation_torque": d.torque,
                "theta_limits": None if not d.finger.limited else [d.finger.theta2_min, d.finger.theta2_max],
                "mu_star": self.mu_star, "mu_star_parts": {"stable": self.mu_star,
                                                           "closing_ejection": self.closing_ejection,
                                                           "opening_ejection": self.opening_ejection,
                                                           "never_settles": self.never_settles},
                "closing_ejection_free": self.ejection.closing_ejection_free,
                "equilibrium_curve_max": self.ejection.equilibrium_curve_max,
                "equilibrium_curve_max_theta": self.ejection.equilibrium_curve_max_theta2,
                "opening_ejection_prevented_by_limit": self.ejection.opening_ejection_prevented_by_limit}


def held_phalanges(n: int) -> str:
    """Phalanges 1..n−2, which the distal pair holds, in words."""
    return "phalanx 1" if n == 3 else f"phalanges 1..{n - 2}"


def distal_pair_design(design: ChainDesign):
    """The 2-phalanx Design of the distal pair (:class:`DistalPair`), or None with the reason: n ≥ 3, a tendon, no
    spring at joint n−1 (its torque would change along the path, which a 2-phalanx Ta cannot)."""
    from ..model.design import Design, Spring
    from ..model.finger import Finger
    from ..model.transmissions import Tendon

    n = design.n
    if n < 3:
        return None, "n = 2: the finger's own grasp-state plane (synth analyze on a 2-phalanx file)"
    if design.transmission.kind != "tendon":
        return None, "a four-bar cascade: stage n-1's ratio depends on joint n as well"
    if n >= 3 and design.spring.stiffness[n - 3] > 0:
        return None, f"a spring at joint {n - 1}: its torque changes along the path"
    r = design.transmission.radii
    lim = design.finger.limits[n - 2] if design.finger.limits is not None else None
    finger = Finger(design.finger.lengths[n - 2], design.finger.lengths[n - 1], *(lim or (None, None)))
    spring = Spring(design.spring.stiffness[n - 2], design.spring.neutral_angle[n - 2])
    return Design(finger, Tendon(r[n - 2], r[n - 1]), spring, design.torque * r[n - 2] / r[0]), ""


def distal_pair(design: ChainDesign) -> tuple[DistalPair | None, str]:
    """μ* of the distal pair by the circle quadrature, or None and why it is not defined."""
    from .ejection import ejection_report
    from .stability import mu_star_shares

    d, why = distal_pair_design(design)
    if d is None:
        return None, why
    if not d.finger.limited and d.spring.ks > 0:
        return None, f"a spring at joint {design.n} needs that joint's limits"
    m = mu_star_shares(d)
    return DistalPair(d, m.mu_star, m.closing_ejection, m.opening_ejection, m.never_settles, ejection_report(d)), ""


@dataclass(frozen=True)
class ChainAnalysis:
    """The analysis of an n-phalanx finger file (`synth analyze`); ``to_dict`` is its JSON (SI)."""

    design: ChainDesign
    contacts: tuple[ContactResult, ...]
    box: BoxStats | None
    isotropic_radii: tuple[tuple[float, ...] | None, ...]  # per contact, tendon only: radii making it isotropic
    distal_pair: DistalPair | None = None
    distal_pair_why_not: str = ""

    def to_dict(self) -> dict:
        out = {"design": design_dict(self.design), "contacts": [], "not_covered": list(NOT_COVERED),
               "distal_pair": self.distal_pair.to_dict() if self.distal_pair is not None
               else {"not_defined": self.distal_pair_why_not}}
        for c, radii in zip(self.contacts, self.isotropic_radii):
            out["contacts"].append({"k": list(c.k), "theta": list(c.theta), "forces": list(c.forces),
                                    "isotropy_error": c.isotropy_error, "kappa": _num(c.kappa),
                                    "force_ratio": _num(c.force_ratio), "loses_contact": list(c.loses_contact),
                                    "sensitivity": [list(r) for r in c.sensitivity],
                                    "isotropic_pulley_radii": None if radii is None else list(radii)})
        if self.box is not None:
            b = self.box
            out["box"] = {"points": b.points, "kappa_max": _num(b.kappa_max), "kappa_min": _num(b.kappa_min),
                          "kappa_mean": _num(b.kappa_mean), "force_ratio_median": _num(b.ratio_median),
                          "all_positive": b.all_positive, "loses_contact": list(b.loses_contact),
                          "first_to_lose": list(b.first_to_lose), "closes": b.closes}
        return out


def _num(x: float):
    return float(x) if math.isfinite(x) else None


def contact_result(design: ChainDesign, k, theta) -> ContactResult:
    """Forces and the criteria at one contact situation (k (n,) [m], θ (n,) [rad], θ_1 free)."""
    k, theta = np.asarray(k, float), np.asarray(theta, float)
    f = design.contact_forces(k, theta)
    J = contact_jacobian(k, theta, design.finger.lengths)
    S = np.column_stack([solve_upper(J, e * design.torque) for e in np.eye(design.n)[1:]])
    return ContactResult(tuple(k), tuple(theta), tuple(f), float(isotropy_error(f)), float(kappa(f)),
                         float(force_ratio(f)), tuple(int(i) + 1 for i in np.flatnonzero(f <= 0)),
                         tuple(tuple(r) for r in S))


def box_stats(design: ChainDesign, box: ChainBox) -> BoxStats:
    """κ, the force ratio and loss of contact over every point of the box (vectorised). A four-bar cascade's box
    keeps only the points where every stage closes (``closes``: their share); InputError if none does."""
    k, theta = box.grid()
    closes = 1.0
    if design.transmission.kind == "linkage":
        ok = np.all([st.assembles for st in design.transmission.states(design.finger, theta)], axis=0)
        closes = float(ok.mean())
        if not ok.any():
            raise InputError("kappa_box", "box (15)" if box == ChainBox.paper(design.finger, box.points, design.spring) else "given",
                             "lies where some four-bar stage cannot close",
                             "give a [kappa_box] theta range where every stage closes")
        k, theta = k[ok], theta[ok]
    f = design.contact_forces(k, theta)
    pos = (f > 0).all(axis=1)
    kap = kappa(f[pos]) if pos.any() else np.array([np.nan])
    lost = f <= 0
    first = np.where(lost.any(axis=1), lost.argmax(axis=1), -1)
    m = len(f)
    return BoxStats(m, float(np.max(kap)), float(np.min(kap)), float(np.mean(kap)),
                    float(np.median(force_ratio(f[pos]))) if pos.any() else math.inf, float(pos.mean()),
                    tuple(float(x) for x in lost.mean(axis=0)),
                    tuple(float((first == i).sum() / m) for i in range(design.n)), closes)


def isotropic_coefficients(chain: Chain, k, theta, springs: ChainSprings | None = None, torque: float = 1.0):
    """The transmission coefficients c (c_1 = 1) and the force f [N] that make every phalanx force equal at (k, θ):
    Jᵀ (f 1) = τ, so f = (Ta + T_1) / Σ_j J_j1 and c_i = (f Σ_{j≥i} J_ji − T_i) / Ta, joint by joint."""
    k, theta = np.asarray(k, float), np.asarray(theta, float)
    J = contact_jacobian(k, theta, chain.lengths)
    col = J.sum(axis=-2)  # Σ_j J_ji, per joint i
    T = np.zeros(theta.shape) if springs is None else springs.torques(theta)
    f = (torque + T[..., 0]) / col[..., 0]
    return (f[..., None] * col - T) / torque, f


def isotropic_radii(chain: Chain, k, theta, r1: float, springs: ChainSprings | None = None,
                    torque: float = 1.0) -> tuple[float, ...]:
    """Pulley radii r_i = c_i r_1 [m] of a tendon finger isotropic at (k, θ) (closed form, joint by joint); InputError
    when some radius would be ≤ 0 (no tendon finger is isotropic there)."""
    c, _ = isotropic_coefficients(chain, k, theta, springs, torque)
    if np.any(c <= 0):
        j = int(np.argmax(c <= 0))
        raise InputError(f"contacts.theta[{j}]", list(np.asarray(theta, float)),
                         f"needs a pulley radius ratio r{j + 1}/r1 = {c[j]:.4g} <= 0 for equal forces",
                         "no tendon finger is isotropic there; move the contact or use springs")
    return tuple(float(x) for x in c * r1)


def analyze_chain(design: ChainDesign, contacts, box: ChainBox | None = None) -> ChainAnalysis:
    """Forces and criteria at each contact (k, θ) and over the box (default: box (15) for n phalanges)."""
    box = ChainBox.paper(design.finger, springs=design.spring) if box is None else box
    results, radii = [], []
    for k, theta in contacts:
        results.append(contact_result(design, k, theta))
        r = None
        if design.transmission.kind == "tendon":
            try:
                r = isotropic_radii(design.finger, k, theta, design.transmission.radii[0], design.spring, design.torque)
            except InputError:
                r = None
        radii.append(r)
    pair, why = distal_pair(design)
    return ChainAnalysis(design, tuple(results), box_stats(design, box), tuple(radii), pair, why)
