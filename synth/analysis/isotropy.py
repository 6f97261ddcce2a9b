"""Force isotropy: every phalanx force equal (paper §4.1, eqs. 5–8 and 13–16, for n phalanges).

  isotropy error   max_i f_i − min_i f_i [N] (0: all forces equal); for n = 2, |f1 − f2|
  κ                (max_i f_i − min_i f_i) / f_n; for n = 2 this is eq. (14), |f2 − f1|/f2
  force ratio      max_i f_i / min_i f_i (∞ where some f_i ≤ 0)
  G = k1 + l1 cos θ2 + k2; isotropy holds iff −R = k2/G − T2/Ta   (2 phalanges: eq. 6 for a tendon, −R = α;
                                                                   eq. 8 for a linkage, −R = h/(h + l1))
  ∂(f1/f2)/∂(−R) = −k2 / (k1 (−R + T2/Ta)²)                       (eq. 13 with α → −R, Kθ2 → T2/Ta)
  ∂f_i/∂c_j = Ta (J⁻ᵀ)_ij                                          (how each force moves with each coefficient)

The κ statistics cover a box of contact situations: every point of its grid for two phalanges (eq. 16) or where it
has at most GRID_MAX points, else a scrambled Sobol sample of SOBOL_SAMPLES points (fixed seed), with a 95 % interval
on every share.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import CannotAssemble, InputError
from ..model.finger import FREE_RANGE, Finger, in_arcs
from ..model.ops import NUMPY
from ..model.statics import contact_forces, contact_jacobian
from ..model.transmissions.linkage import describe_arcs
from .sobol import sobol

GRID_MAX = 250_000  # situations a box evaluates on its full grid (box (15) of 2 phalanges at 61 points: 226,981)
SOBOL_SAMPLES = 2 ** 17  # situations sampled from a larger box
SOBOL_SEED = 0
Z95 = 1.959963984540054  # the 95 % quantile of the standard normal


def isotropic_ratio(k1, k2, theta2, l1, T2, Ta, ops=NUMPY):
    """The −R that makes f1 = f2 at (k1, k2, θ2): k2/G − T2/Ta (eqs. 6, 8, 12's C)."""
    return k2 / (k1 + l1 * ops.cos(theta2) + k2) - T2 / Ta


def isotropic_k1(k2, theta2, l1, R, T2, Ta, ops=NUMPY):
    """The k1 at which f1 = f2 for given (k2, θ2): the isotropic surface as a graph k1(k2, θ2) [m]."""
    q = T2 / Ta - R
    return (k2 * (1 - q) - l1 * ops.cos(theta2) * q) / q


def kappa(f1, f2):
    """κ = |f2 − f1| / f2 (eq. 14)."""
    return np.abs(f2 - f1) / f2


def isotropy_error(f) -> np.ndarray:
    """max_i f_i − min_i f_i [N] over the last axis."""
    f = np.asarray(f, float)
    return f.max(axis=-1) - f.min(axis=-1)


def kappa_n(f) -> np.ndarray:
    """(max_i f_i − min_i f_i) / f_n: eq. (14) for n = 2."""
    f = np.asarray(f, float)
    return isotropy_error(f) / f[..., -1]


def force_ratio(f) -> np.ndarray:
    """max_i f_i / min_i f_i, ∞ where some force is ≤ 0."""
    f = np.asarray(f, float)
    lo = f.min(axis=-1)
    with np.errstate(divide="ignore"):
        return np.where(lo > 0, f.max(axis=-1) / np.where(lo > 0, lo, 1.0), np.inf)


def sensitivity(k1, k2, R, T2, Ta):
    """∂(f1/f2)/∂(−R) (eq. 13): with a tendon −R = α; with a linkage −R = h/(h+l1)."""
    return -k2 / (k1 * (T2 / Ta - R) ** 2)


def force_sensitivity(design, k, theta) -> np.ndarray:
    """∂f_i/∂c_j [N] at one contact situation (k (n,) [m], θ (n,) [rad]): (n, n − 1), j = 2..n; f is affine in c
    (f = J⁻ᵀ (c Ta + T)), so each column is the forces of τ = Ta e_j alone."""
    n = design.n
    cols = [contact_forces(list(k), list(theta), design.finger.lengths, list(design.torque * e)) for e in np.eye(n)[1:]]
    return np.array(cols, float).T


def isotropic_coefficients(finger: Finger, k, theta, spring=None, torque: float = 1.0):
    """The transmission coefficients c (c_1 = 1) and the force f [N] that make every phalanx force equal at (k, θ):
    Jᵀ (f 1) = τ, so f = (Ta + T_1) / Σ_j J_j1 and c_i = (f Σ_{j≥i} J_ji − T_i) / Ta, joint by joint."""
    k, theta = np.asarray(k, float), np.asarray(theta, float)
    J = contact_jacobian(list(k), list(theta), finger.lengths)
    n = len(k)
    col = np.array([sum(J[j][i] for j in range(i, n)) for i in range(n)])  # Σ_j J_ji, per joint i
    T = np.zeros(theta.shape) if spring is None else spring.torques(theta)
    f = (torque + T[..., 0]) / col[..., 0]
    return (f[..., None] * col - T) / torque, f


def isotropic_radii(finger: Finger, k, theta, r1: float, spring=None, torque: float = 1.0) -> tuple[float, ...]:
    """Pulley radii r_i = c_i r_1 [m] of a tendon finger isotropic at (k, θ) (closed form, joint by joint; eq. 6 at
    n = 2); InputError when some radius would be ≤ 0 (no tendon finger is isotropic there)."""
    c, _ = isotropic_coefficients(finger, k, theta, spring, torque)
    if np.any(c <= 0):
        j = int(np.argmax(c <= 0))
        raise InputError(f"contacts.theta[{j}]", list(np.asarray(theta, float)),
                         f"needs a pulley radius ratio r{j + 1}/r1 = {c[j]:.4g} <= 0 for equal forces",
                         "no tendon finger is isotropic there; move the contact or use springs")
    return tuple(float(x) for x in c * r1)


@dataclass(frozen=True, init=False)
class Box:
    """A closed box of contact situations: ``k`` a [lo, hi] range [m] per phalanx, ``theta`` one [rad] per joint
    2..n, and ``theta1`` [rad] when a spring at joint 1 makes the forces depend on θ1 (else θ1 = 0); ``points``
    values on each axis, the faces included (so max κ reaches a box's supremum at its corners, as for box (15)).

    ``Box(k1, k2, theta2, n)`` is a 2-phalanx box (eq. 15's form); ``Box(k=[...], theta=[...], points=7)`` any n.
    """

    k: tuple[tuple[float, float], ...]
    theta: tuple[tuple[float, float], ...]
    points: int
    theta1: tuple[float, float] | None

    def __init__(self, k1=None, k2=None, theta2=None, n: int = 61, *, k=None, theta=None, points=None, theta1=None):
        if k is None:
            k, theta, points = (tuple(k1), tuple(k2)), (tuple(theta2),), n if points is None else points
        elif k1 is not None or k2 is not None or theta2 is not None:
            raise TypeError("give either k1, k2, theta2 or k=[...], theta=[...], not both")
        object.__setattr__(self, "k", tuple(tuple(float(x) for x in r) for r in k))
        object.__setattr__(self, "theta", tuple(tuple(float(x) for x in r) for r in theta))
        object.__setattr__(self, "points", int(7 if points is None else points))
        object.__setattr__(self, "theta1", None if theta1 is None else tuple(float(x) for x in theta1))

    @classmethod
    def paper(cls, finger, l2=None, n: int | None = None, spring=None) -> "Box":
        """Box (15): l_i/4 ≤ k_i ≤ 3 l_i/4, 0 ≤ θ_i ≤ π/2, with ``n`` points per axis (default 61 for 2 phalanges, 7
        for more); with a spring at joint 1, θ1 over its limits (or 0..π/2). ``Box.paper(l1, l2, n)`` for 2
        phalanges."""
        if not isinstance(finger, Finger):
            finger = Finger(finger, l2)
        points = n if n is not None else 61 if finger.n == 2 else 7
        t1 = None
        if spring is not None and spring.at_base:
            t1 = finger.base_limits or FREE_RANGE
        return cls(k=tuple((L / 4, 3 * L / 4) for L in finger.lengths), theta=((0.0, math.pi / 2),) * (finger.n - 1),
                   points=points, theta1=t1)

    @property
    def n(self) -> int:
        """Points per axis (the 2-phalanx box's name for ``points``)."""
        return self.points

    @property
    def k1(self) -> tuple[float, float]:
        return self.k[0]

    @property
    def k2(self) -> tuple[float, float]:
        return self.k[1]

    @property
    def theta2(self) -> tuple[float, float]:
        return self.theta[0]

    @property
    def axes_count(self) -> int:
        """Number of axes: 2n − 1, or 2n with θ1."""
        return len(self.k) + len(self.theta) + (self.theta1 is not None)

    @property
    def situations(self) -> int:
        """Points of the full grid: ``points`` ** axes."""
        return self.points ** self.axes_count

    def axes(self):
        """The grid axes of a 2-phalanx box (k1 [m], k2 [m], θ2 [rad]): ``points`` evenly spaced values each."""
        return tuple(np.linspace(lo, hi, self.points) for lo, hi in (self.k1, self.k2, self.theta2))

    def sample(self, samples: int = SOBOL_SAMPLES, seed: int = SOBOL_SEED) -> tuple[list, list, str]:
        """(k, θ, method): lists of n arrays that broadcast together, over the full grid (method "grid", axes ordered
        θ_n … θ_2 [θ1] k_n … k_1, as a 2-phalanx box's (θ2, k2, k1)) for two phalanges or at most GRID_MAX points, else
        ``samples`` points of a scrambled Sobol sequence (method "sobol")."""
        n = len(self.k)
        ranges = list(reversed(self.theta)) + ([self.theta1] if self.theta1 is not None else []) + \
            list(reversed(self.k))
        if self.situations <= GRID_MAX or n == 2:  # two phalanges: always the paper's grid (eq. 16)
            method = "grid"
            axes = [np.linspace(lo, hi, self.points) for lo, hi in ranges]
            m = len(axes)
            cols = [ax.reshape((1,) * i + (-1,) + (1,) * (m - i - 1)) for i, ax in enumerate(axes)]
        else:
            method = "sobol"
            u = sobol(len(ranges), samples, seed)
            cols = [lo + (hi - lo) * u[:, j] for j, (lo, hi) in enumerate(ranges)]
        th = list(reversed(cols[:n - 1]))
        t1 = cols[n - 1] if self.theta1 is not None else 0.0 * cols[0]
        k = list(reversed(cols[len(cols) - n:]))
        return k, [t1] + th, method


@dataclass(frozen=True)
class BoxStats:
    """κ, the force ratio and loss of contact over a box's situations (paper eqs. 15–16 for n = 2).

    κ and the force ratio are taken where every force is positive; ``loses_contact[i]`` is the share where
    f_{i+1} ≤ 0 and ``first_to_lose[i]`` where phalanx i + 1 is the lowest one with f ≤ 0; ``tolerance_band_fraction``
    the share with every |f_i / f_n − 1| ≤ ``tolerance``. A four-bar cascade's statistics cover the situations where
    every stage closes (``closes``: their share). ``method`` is "grid" (every point of ``box``) or "sobol"
    (``situations`` points of a scrambled Sobol sequence with ``seed``); then ``ci95`` gives each share's 95 %
    Wilson interval and the extremes of κ are those of the sample.
    """

    box: Box
    method: str
    situations: int
    seed: int | None
    kappa_max: float | None
    kappa_min: float | None
    kappa_mean: float | None
    ratio_median: float
    all_positive: float
    loses_contact: tuple[float, ...]
    first_to_lose: tuple[float, ...]
    tolerance: float
    tolerance_band_fraction: float
    closes: float = 1.0
    ci95: dict | None = None

    @property
    def negative_force_fraction(self) -> float:
        """Share of the box with some force ≤ 0."""
        return 1.0 - self.all_positive

    # the 2-phalanx names
    max = property(lambda self: self.kappa_max, doc="Largest κ where every force is positive (None: nowhere).")
    min = property(lambda self: self.kappa_min, doc="Smallest κ where every force is positive.")
    mean = property(lambda self: self.kappa_mean, doc="Mean κ where every force is positive.")


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    c = Z95 * Z95 / n
    mid = (p + c / 2) / (1 + c)
    half = Z95 * math.sqrt(p * (1 - p) / n + c / (4 * n)) / (1 + c)
    return (0.0 if k == 0 else max(0.0, mid - half), 1.0 if k == n else min(1.0, mid + half))


def _check_box_closes(design, box: Box) -> None:
    """A 2-phalanx four-bar: InputError unless the loop closes at every θ2 of the box."""
    th = np.linspace(*box.theta2, box.points)
    ok = in_arcs(th, design.transmission.arcs(design.l1))
    if not ok.all():
        raise CannotAssemble("kappa_box.theta2", f"{math.degrees(th[~ok][0]):.4g} deg",
                             "is where the linkage cannot assemble",
                             f"keep the box within {describe_arcs(design.transmission.arcs(design.l1))}")


def box_forces(design, box: Box):
    """(f, method, closes share): the forces [N] over the box's situations, an array (..., n) (the grid's axes, or
    one axis of samples), and for a cascade only where every stage closes (a flat array of those situations)."""
    if design.n == 2 and design.transmission.kind == "linkage":
        _check_box_closes(design, box)
    k, theta, method = box.sample()
    th = np.stack(np.broadcast_arrays(*theta), axis=-1)  # (θ axes..., n): the coefficients depend on θ alone
    closes = 1.0
    if design.n > 2 and design.transmission.kind == "linkage":
        ok = np.all([st.assembles for st in design.transmission.states(design.finger, th)], axis=0)
        ok = np.broadcast_to(ok, np.broadcast_shapes(*(np.shape(x) for x in k + theta)))
        closes = float(ok.mean())
        if not ok.any():
            raise InputError("kappa_box", "box (15)" if box == Box.paper(design.finger, None, box.points, design.spring)
                             else "given", "lies where some four-bar stage cannot close",
                             "give a [kappa_box] theta range where every stage closes")
        shape = ok.shape
        k = [np.broadcast_to(x, shape)[ok] for x in k]
        theta = [np.broadcast_to(x, shape)[ok] for x in theta]
        th = np.stack(theta, axis=-1)
    tau = design.joint_torques(th)
    f = contact_forces(k, theta, design.finger.lengths, list(np.moveaxis(tau, -1, 0)))
    return np.stack(np.broadcast_arrays(*f), axis=-1), method, closes


def box_stats(design, box: Box, tolerance: float = 0.1) -> BoxStats:
    """κ (eq. 14), the force ratio, loss of contact and the tolerance band over the box (vectorised; module
    docstring for grid or sample)."""
    f, method, closes = box_forces(design, box)
    f = f.reshape(-1, design.n)
    m = len(f)
    pos = (f > 0).all(axis=1)
    fn = f[:, -1]
    band = (fn > 0) & (np.abs(f / np.where(fn > 0, fn, 1.0)[:, None] - 1) <= tolerance).all(axis=1)
    kap = kappa_n(f[pos])
    lost = f <= 0
    first = np.where(lost.any(axis=1), lost.argmax(axis=1), -1)
    shares = {"all_positive": int(pos.sum()), "tolerance_band_fraction": int(band.sum())}
    shares |= {f"loses_contact[{i}]": int(lost[:, i].sum()) for i in range(design.n)}
    shares |= {f"first_to_lose[{i}]": int((first == i).sum()) for i in range(design.n)}
    ci = {k: wilson(v, m) for k, v in shares.items()} if method == "sobol" else None
    return BoxStats(box, method, m, SOBOL_SEED if method == "sobol" else None,
                    float(kap.max()) if kap.size else None, float(kap.min()) if kap.size else None,
                    float(kap.mean()) if kap.size else None,
                    float(np.median(force_ratio(f[pos]))) if pos.any() else math.inf, float(pos.mean()),
                    tuple(float(x) for x in lost.mean(axis=0)), tuple(float((first == i).sum() / m) for i in range(design.n)),
                    tolerance, float(band.mean()), closes, ci)


def kappa_stats(design, box: Box, tolerance: float = 0.1) -> BoxStats:
    """`box_stats` (the paper's κ statistics, eqs. 15–16)."""
    return box_stats(design, box, tolerance)


@dataclass(frozen=True)
class IsotropicSurface:
    """f1 = f2 as k1(k2, θ2) on a grid (paper Fig. 5). ``on_phalanx`` masks 0 < k1 ≤ l1, f2 > 0."""

    k2: np.ndarray
    theta2: np.ndarray
    k1: np.ndarray  # shape (n_θ2, n_k2); 0 where not on_phalanx
    on_phalanx: np.ndarray


def isotropic_surface(design, box: Box) -> IsotropicSurface:
    """The isotropic surface f1 = f2 of a 2-phalanx finger (paper Fig. 5): k1 [m] as a function of (k2 [m], θ2 [rad])
    over the box."""
    if design.transmission.kind == "linkage":
        _check_box_closes(design, box)
    _, k2, th = box.axes()
    R, T2 = design.R(th)[:, None], design.T2(th)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        k1 = isotropic_k1(k2[None, :], th[:, None], design.l1, R, T2, design.torque)
    ok = np.isfinite(k1) & (k1 > 1e-9 * design.l1) & (k1 <= design.l1) & ((T2 / design.torque - R) > 0)  # k1 ~ 0: at O
    return IsotropicSurface(k2, th, np.where(ok, k1, 0.0), ok)
