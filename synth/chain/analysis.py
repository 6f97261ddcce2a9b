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

from ..errors import InputError
from .model import Chain, ChainDesign, ChainSprings, contact_jacobian, solve_upper

NOT_COVERED = (
    "mu* and the grasp-state plane: defined here for 2 phalanges only (for n >= 3 the object's contact with the "
    "distal phalanx leaves n - 1 joints free, and the paper's plane has no n-phalanx counterpart)",
    "closing- and opening-ejection rules (paper section 4.2)",
    "synthesis by NLP (synth design), catalogues and tolerances",
    "drawings, plots and the design-review report",
    "MuJoCo fates (synth simulate --fates) and grasps of cylinders",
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
    """Contact situations on a grid: k_i in [lo, hi] [m] per phalanx, θ_i in [lo, hi] [rad] per joint 2..n,
    ``points`` values on each of the 2n − 1 axes (faces included)."""

    k: tuple[tuple[float, float], ...]
    theta: tuple[tuple[float, float], ...]
    points: int = 7

    @classmethod
    def paper(cls, chain: Chain, points: int = 7) -> "ChainBox":
        """Box (15) for n phalanges: l_i/4 ≤ k_i ≤ 3 l_i/4, 0 ≤ θ_i ≤ π/2."""
        return cls(tuple((L / 4, 3 * L / 4) for L in chain.lengths), ((0.0, math.pi / 2),) * (chain.n - 1), points)

    def grid(self):
        """(k, θ) arrays (m, n) over every grid point; θ_1 = 0 (it does not enter the forces)."""
        axes = [np.linspace(a, b, self.points) for a, b in self.k + self.theta]
        pts = np.array(list(itertools.product(*axes)))
        n = len(self.k)
        return pts[:, :n], np.column_stack([np.zeros(len(pts)), pts[:, n:]])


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


@dataclass(frozen=True)
class ChainAnalysis:
    """The analysis of an n-phalanx finger file (`synth analyze`); ``to_dict`` is its JSON (SI)."""

    design: ChainDesign
    contacts: tuple[ContactResult, ...]
    box: BoxStats | None
    isotropic_radii: tuple[tuple[float, ...] | None, ...]  # per contact, tendon only: radii making it isotropic

    def to_dict(self) -> dict:
        d = self.design
        tr = d.transmission
        design = {"phalanges": d.n, "lengths": list(d.chain.lengths), "transmission": tr.kind,
                  "limits": None if d.chain.limits is None else [list(x) if x else None for x in d.chain.limits],
                  "spring_stiffness": list(d.springs.stiffness), "spring_neutral_angle": list(d.springs.neutral),
                  "actuation_torque": d.torque}
        if tr.kind == "tendon":
            design["pulley_radii"] = list(tr.radii)
        else:
            design["stages"] = [{"crank_length": s.a, "coupler_length": s.b, "output_length": s.c, "output_angle": s.psi,
                                 "assembly_mode": s.mode} for s in tr.stages]
        out = {"design": design, "contacts": [], "not_covered": list(NOT_COVERED)}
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
                          "first_to_lose": list(b.first_to_lose)}
        return out


def _num(x: float):
    return float(x) if math.isfinite(x) else None


def contact_result(design: ChainDesign, k, theta) -> ContactResult:
    """Forces and the criteria at one contact situation (k (n,) [m], θ (n,) [rad], θ_1 free)."""
    k, theta = np.asarray(k, float), np.asarray(theta, float)
    f = design.forces(k, theta)
    J = contact_jacobian(k, theta, design.chain.lengths)
    S = np.column_stack([solve_upper(J, e * design.torque) for e in np.eye(design.n)[1:]])
    return ContactResult(tuple(k), tuple(theta), tuple(f), float(isotropy_error(f)), float(kappa(f)),
                         float(force_ratio(f)), tuple(int(i) + 1 for i in np.flatnonzero(f <= 0)),
                         tuple(tuple(r) for r in S))


def box_stats(design: ChainDesign, box: ChainBox) -> BoxStats:
    """κ, the force ratio and loss of contact over every point of the box (vectorised)."""
    k, theta = box.grid()
    f = design.forces(k, theta)
    pos = (f > 0).all(axis=1)
    kap = kappa(f[pos]) if pos.any() else np.array([np.nan])
    lost = f <= 0
    first = np.where(lost.any(axis=1), lost.argmax(axis=1), -1)
    m = len(f)
    return BoxStats(m, float(np.max(kap)), float(np.min(kap)), float(np.mean(kap)),
                    float(np.median(force_ratio(f[pos]))) if pos.any() else math.inf, float(pos.mean()),
                    tuple(float(x) for x in lost.mean(axis=0)),
                    tuple(float((first == i).sum() / m) for i in range(design.n)))


def isotropic_coefficients(chain: Chain, k, theta, springs: ChainSprings | None = None, torque: float = 1.0):
    """The transmission coefficients c (c_1 = 1) and the force f [N] that make every phalanx force equal at (k, θ):
    Jᵀ (f 1) = τ, so f = Ta / Σ_j J_j1 and c_i = (f Σ_{j≥i} J_ji − T_i) / Ta, joint by joint."""
    k, theta = np.asarray(k, float), np.asarray(theta, float)
    J = contact_jacobian(k, theta, chain.lengths)
    col = J.sum(axis=-2)  # Σ_j J_ji, per joint i
    f = torque / col[..., 0]
    T = np.zeros(theta.shape)
    if springs is not None:
        T[..., 1:] = springs.torques(theta)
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
    box = ChainBox.paper(design.chain) if box is None else box
    results, radii = [], []
    for k, theta in contacts:
        results.append(contact_result(design, k, theta))
        r = None
        if design.transmission.kind == "tendon":
            try:
                r = isotropic_radii(design.chain, k, theta, design.transmission.radii[0], design.springs, design.torque)
            except InputError:
                r = None
        radii.append(r)
    return ChainAnalysis(design, tuple(results), box_stats(design, box), tuple(radii))
