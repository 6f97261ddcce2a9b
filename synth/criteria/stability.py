"""Grasp-state plane and the stability index μ* (paper eqs. 17–18, rules in docs/conventions.md).

Once the proximal contact is lost, the object touches the distal phalanx at one point P, fixed in
space. In the proximal frame P = O1 + k2 (cos θ2, sin θ2), and the motion keeps |OP| = d constant,
d² = l1² + k2² + 2 l1 k2 cos θ2. So every contact trajectory is an arc of the circle |OP| = d, run
through at angular rate  λ̇ ∝ −k2 f1  (λ = angle of OP). That is the rule θ̇2 ∝ −(k2 + l1 cos θ2) f1,
k̇2 ∝ −l1 k2 sin θ2 f1 rewritten in polar coordinates about O, and the area element is
dk2 dθ2 = (d/k2) dd dλ.

A start's fate is the first event on its circle in its direction of motion:
  - crossing the equilibrium curve (f1 = 0)             → stable
  - reaching a joint limit or an end of the linkage's assemblable arc → stable
  - reaching k2 = l2                                       → closing-ejection if θ2 increases there,
                                                            opening-ejection if it decreases
  - none, all the way round                                → never settles (not stable)
Each event's position on the circle is known in closed form (exit, limits) or by interpolating the
tabulated equilibrium curve, so no trajectory is integrated. `benchmarks/mu_star.py` compares with
step-by-step integration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..finger import TWO_PI, contact_point, in_arcs
from ..statics import proximal_moment
from .ejection import equilibrium_k2

OUTSIDE, STABLE, CLOSING, OPENING, NEVER = 0, 1, 2, 3, 4
FATE_NAMES = {STABLE: "stable", CLOSING: "closing_ejection", OPENING: "opening_ejection", NEVER: "never_settles"}
DEFAULT_RESOLUTION = 100  # k2 cells; see tests/criteria/test_stability.py::test_converges


@dataclass(frozen=True)
class GraspStatePlane:
    """Fate of every start of a midpoint grid over W (paper Fig. 6).

    ``fate[i, j]`` is the fate of (k2[j], theta2[i]): OUTSIDE, STABLE, CLOSING, OPENING or NEVER.
    ``equilibrium_theta2`` / ``equilibrium_k2`` trace e(θ2) where it lies on the phalanx.
    """

    k2: np.ndarray
    theta2: np.ndarray
    fate: np.ndarray
    equilibrium_theta2: np.ndarray
    equilibrium_k2: np.ndarray


@dataclass(frozen=True)
class MuStar:
    """μ* (eq. 17) and the area fractions of W by fate; the four fractions sum to 1."""

    mu_star: float
    closing_ejection: float
    opening_ejection: float
    never_settles: float
    plane: GraspStatePlane

    @property
    def parts(self) -> dict[str, float]:
        return {"stable": self.mu_star, "closing_ejection": self.closing_ejection,
                "opening_ejection": self.opening_ejection, "never_settles": self.never_settles}


def _check_periodic(design) -> None:
    if not design.finger.limited and design.spring.ks > 0:
        raise InputError("finger.theta2_min", None,
                         "a spring needs joint limits: T2 = -ks (theta2 - theta2_0) is not periodic",
                         "give theta2_min and theta2_max")


def _equilibrium_runs(design, m: int):
    """The equilibrium curve on the phalanx as pieces on which d = |OP| is monotone.

    Returns (theta2, e, runs) with runs a list of (d increasing, λ) arrays for np.interp.
    """
    lo, hi = design.finger.span()
    th = np.linspace(lo, hi, m)
    ok = in_arcs(th, design.allowed_arcs())
    e = np.full(m, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        e[ok] = equilibrium_k2(th[ok], design.l1, design.R(th[ok]), design.T2(th[ok]), design.torque)
    valid = ok & np.isfinite(e) & (e > 0) & (e <= design.l2)
    ev = np.where(valid, e, 0.0)
    px, py = contact_point(ev, th, design.l1)
    D, lam = np.hypot(px, py), np.arctan2(py, px)
    # runs: maximal stretches of segments between valid samples along which d keeps one direction
    key = np.where(valid[:-1] & valid[1:], np.sign(np.diff(D)), 0.0)
    edge = np.flatnonzero(np.diff(np.r_[0.0, key, 0.0]))  # where the direction (or validity) changes
    runs = [(a, b) for a, b in zip(edge[:-1], edge[1:]) if key[a] != 0]  # segments a..b-1 = samples a..b
    out = []
    for i, j in runs:
        d_run, l_run = D[i:j + 1], np.unwrap(lam[i:j + 1])
        if d_run[-1] < d_run[0]:
            d_run, l_run = d_run[::-1], l_run[::-1]
        out.append((d_run, l_run))
    return th[valid], e[valid], out


def _ahead(lam_event, lam0, sigma):
    """Angle to travel from λ0 to an event in direction σ, in [0, 2π] (floor is ~3× np.mod)."""
    x = lam_event - lam0
    x *= sigma
    x -= TWO_PI * np.floor(x * (1 / TWO_PI))
    return x


def grid_span(design) -> tuple[float, float]:
    """The θ2 interval the grid covers: the hull of the allowed arcs (a four-bar may close on a
    sliver only), or the finger's span when it can be anywhere."""
    arcs = design.allowed_arcs()
    return design.finger.span() if arcs is None else (min(a for a, _ in arcs), max(b for _, b in arcs))


def grasp_state_plane(design, resolution: int = DEFAULT_RESOLUTION) -> GraspStatePlane:
    """Classify a midpoint grid of `resolution` k2 cells × proportionally many θ2 cells (at least 8)."""
    _check_periodic(design)
    lo, hi = grid_span(design)
    n_k = int(resolution)
    n_t = max(8, int(round(n_k * (hi - lo) / (math.pi / 2))))
    k2 = (np.arange(n_k) + 0.5) * (design.l2 / n_k)
    th = lo + (np.arange(n_t) + 0.5) * ((hi - lo) / n_t)
    row_ok = in_arcs(th, design.allowed_arcs())
    K2, TH = np.meshgrid(k2, th[row_ok])
    fate = np.zeros((n_t, n_k), dtype=np.int8)
    fate[row_ok], (e_th, e_k2) = _classify(design, K2, TH)
    return GraspStatePlane(k2, th, fate, e_th, e_k2)


def classify(design, k2, theta2) -> np.ndarray:
    """Fate (STABLE, CLOSING, OPENING or NEVER) of starts (k2, θ2) in W; OUTSIDE where θ2 is not allowed."""
    _check_periodic(design)
    k2, theta2 = np.broadcast_arrays(np.asarray(k2, float), np.asarray(theta2, float))
    ok = in_arcs(theta2, design.allowed_arcs()) & (k2 > 0) & (k2 <= design.l2)
    out = np.zeros(k2.shape, dtype=np.int8)
    out[ok] = _classify(design, k2[ok], theta2[ok])[0]
    return out


def _classify(design, K2, TH):
    """Fates of starts (K2, TH), all in W, and the equilibrium curve samples (θ2, e) used."""
    l1, l2, Ta = design.l1, design.l2, design.torque
    arcs = design.allowed_arcs()
    R, T2 = design.R(TH), design.T2(TH)
    sigma = -np.sign(proximal_moment(K2, TH, l1, R, T2, Ta))  # sign of λ̇
    sigma[sigma == 0] = 1.0
    px, py = contact_point(K2, TH, l1)
    d2 = px * px + py * py
    d = np.sqrt(d2)
    lam0 = np.arctan2(py, px)

    INF = np.inf
    best = np.full(K2.shape, INF)
    kind = np.full(K2.shape, NEVER, dtype=np.int8)

    def offer(lam_event, valid, k):
        dist = np.where(valid, _ahead(lam_event, lam0, sigma), INF)
        better = dist < best
        best[better] = dist[better]
        kind[better] = k if np.ndim(k) == 0 else k[better]

    # exit circle k2 = l2: cos λ = (d² + l1² − l2²)/(2 d l1); θ2 rises there iff σ(d² − l1² + l2²) > 0
    cx = (d2 + l1 * l1 - l2 * l2) / (2 * d * l1)
    ok = np.abs(cx) <= 1
    lx = np.arccos(np.clip(cx, -1, 1))
    exit_kind = np.where(sigma * (d2 - l1 * l1 + l2 * l2) > 0, CLOSING, OPENING).astype(np.int8)
    for lam_e in (lx, -lx):
        offer(lam_e, ok, exit_kind)

    # joint limits and ends of assemblable arcs: rays from O1 at θL
    if arcs is not None:
        rays = {round(math.remainder(a, TWO_PI), 12) for arc in arcs for a in arc}
        for tl in rays:
            cl, sl = math.cos(tl), math.sin(tl)
            disc = d2 - (l1 * sl) ** 2
            root = np.sqrt(np.maximum(disc, 0))
            for k in (-l1 * cl + root, -l1 * cl - root):
                offer(np.arctan2(k * sl, l1 + k * cl), (disc >= 0) & (k > 0), STABLE)

    # equilibrium curve crossings
    e_th, e_k2, runs = _equilibrium_runs(design, 4097 if arcs is None else 2049)
    for d_run, l_run in runs:
        offer(np.interp(d, d_run, l_run), (d >= d_run[0]) & (d <= d_run[-1]), STABLE)
    return kind, (e_th, e_k2)


def mu_star(design, resolution: int = DEFAULT_RESOLUTION) -> MuStar:
    """μ* = stable area / area of W (eq. 17) on a midpoint grid; within 0.002 of converged at the default."""
    plane = grasp_state_plane(design, resolution)
    inside = plane.fate != OUTSIDE
    n = inside.sum()
    frac = {k: float((plane.fate == k).sum() / n) for k in (STABLE, CLOSING, OPENING, NEVER)}
    return MuStar(frac[STABLE], frac[CLOSING], frac[OPENING], frac[NEVER], plane)


def integrate_fate(design, k2: float, theta2: float, step: float = 2e-3) -> int:
    """Reference fate of one start by step-by-step RK4 integration of the contact trajectory.

    Slow and independent of the closed-form events above: it integrates the rule of docs/conventions.md
    (θ̇2, k̇2) ∝ −f1 (k2 + l1 cos θ2, l1 k2 sin θ2), scaled to unit speed of P, with ``step`` × l1
    per step, and watches f1's sign, k2 = l2, the allowed range, and one full turn about O.
    Used by the tests and as the baseline in `benchmarks/mu_star.py`.
    """
    _check_periodic(design)
    l1, l2, Ta = design.l1, design.l2, design.torque
    arcs = design.allowed_arcs()
    limited = arcs is not None

    def f1_sign(k, t):
        R, T2 = float(design.R(np.array(t))), float(design.spring.torque(t))
        return math.copysign(1.0, proximal_moment(k, t, l1, R, T2, Ta))

    def rate(k, t, s):  # d(θ2, k2)/ds at unit speed of P, direction −s
        d = math.sqrt(l1 * l1 + k * k + 2 * l1 * k * math.cos(t))
        return -s * (k + l1 * math.cos(t)) / (k * d), -s * l1 * math.sin(t) / d

    d0 = math.sqrt(l1 * l1 + k2 * k2 + 2 * l1 * k2 * math.cos(theta2))
    h = step * l1
    s0 = f1_sign(k2, theta2)
    k, t, travelled = k2, theta2, 0.0
    while travelled < TWO_PI * d0:
        a1 = rate(k, t, s0)
        a2 = rate(k + h / 2 * a1[1], t + h / 2 * a1[0], s0)
        a3 = rate(k + h / 2 * a2[1], t + h / 2 * a2[0], s0)
        a4 = rate(k + h * a3[1], t + h * a3[0], s0)
        t_new = t + h / 6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
        k_new = k + h / 6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
        travelled += h
        if k_new >= l2:
            return CLOSING if t_new > t else OPENING
        if limited and not in_arcs(np.array([t_new]), arcs)[0]:
            return STABLE
        if not limited:
            t_new = math.remainder(t_new, TWO_PI)
        if f1_sign(k_new, t_new) != s0:
            return STABLE
        k, t = k_new, t_new
    return NEVER
