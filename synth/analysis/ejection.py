"""The equilibrium curve e(θ2), where f1 = 0, and freedom from closing-ejection (paper §4.2).

Setting proximal_moment = 0 (eq. 2) and solving for k2:
    e(θ2) = l1 cos θ2 (T2 − R Ta) / ((1 + R) Ta − T2)      [m]
For a tendon without spring this is α l1 cos θ2 / (1 − α) (docs/conventions.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.finger import in_arcs
from ..model.ops import NUMPY
from ..model.statics import proximal_moment


def equilibrium_k2(theta2, l1, R, T2, Ta, ops=NUMPY):
    """e(θ2) [m]: the k2 at which f1 = 0. Infinite where (1 + R) Ta = T2 (f1 then has one sign)."""
    return l1 * ops.cos(theta2) * (T2 - R * Ta) / ((1 + R) * Ta - T2)


def tip_margin(theta2, l1, l2, R, T2, Ta, ops=NUMPY):
    """k1·k2·f1 at the fingertip (k2 = l2) [N·m²]. Closing-ejection free iff ≥ 0 at every allowed θ2.

    For (1 + R) Ta > T2 this is the paper's condition e(θ2) < l2, written without a division
    so that an NLP can use it as a smooth constraint.
    """
    return proximal_moment(l2, theta2, l1, R, T2, Ta, ops)


def tendon_closing_ejection_free(l1, l2, alpha) -> bool:
    """Closed form for a tendon, no spring, θ2 = 0 reachable: l2 > α l1 / (1 − α) (eq. 19)."""
    return alpha < 1 and l2 > alpha * l1 / (1 - alpha)


@dataclass(frozen=True)
class EjectionReport:
    """Closing- and opening-ejection of one design (eqs. 19-20): the equilibrium curve e(θ2) [m] at its maximum, and
    the rules' verdicts."""

    closing_ejection_free: bool
    equilibrium_curve_max: float | None  # max e(θ2) over the allowed range [m], None if e ≤ 0 there
    equilibrium_curve_max_theta2: float | None
    opening_ejection_prevented_by_limit: bool  # θ2_min ≥ 0 (paper §4.2)


def theta2_samples(design, n: int) -> np.ndarray:
    """n θ2 samples over the finger's span, restricted to where the design can be (allowed arcs)."""
    lo, hi = design.finger.span()
    th = np.linspace(lo, hi, n)
    return th[in_arcs(th, design.allowed_arcs())]


def equilibrium_curve(design, n: int = 721):
    """(θ2, e) on the allowed range; e is +inf where f1 has one sign along the whole phalanx."""
    th = theta2_samples(design, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = equilibrium_k2(th, design.l1, design.R(th), design.T2(th), design.torque)
    return th, np.where(np.isfinite(e), e, np.inf)


def ejection_report(design, n: int = 4001) -> EjectionReport:
    """The ejection verdicts of `design` from the equilibrium curve on `n` θ2 samples of its range."""
    th, e = equilibrium_curve(design, n)
    margin = tip_margin(th, design.l1, design.l2, design.R(th), design.T2(th), design.torque)
    i = int(np.argmin(margin))
    pos = np.isfinite(e) & (e > 0)
    j = int(np.argmax(np.where(pos, e, -np.inf))) if pos.any() else None
    f = design.finger
    return EjectionReport(
        closing_ejection_free=bool(margin[i] >= 0),
        equilibrium_curve_max=None if j is None else float(e[j]),
        equilibrium_curve_max_theta2=None if j is None else float(th[j]),
        opening_ejection_prevented_by_limit=bool(f.limited and f.theta2_min >= -1e-12),
    )

