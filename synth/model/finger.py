"""Geometry of a finger of n ≥ 2 phalanges (paper Fig. 2 for n = 2), cylinder wraps, and arcs of a joint angle.

Symbols (SI):
  l_i      length of phalanx i [m], i = 1..n from the palm; l1, l2 for the paper's two
  θ_i      angle of joint i [rad]: θ1 of phalanx 1 in the base frame, θ_i (i ≥ 2) of phalanx i relative to
           phalanx i−1; flexion > 0, 0 = straight. θ2 is the paper's distal angle.
  k_i      contact position on phalanx i from joint i [m] (k1 from O, k2 from O1)

Frame: the base frame has O at the origin; with θ1 = 0 the proximal phalanx lies along +x, O1 = (l1, 0).
An *arc* is an interval (lo, hi) of one joint angle with hi − lo ≤ 2π; ``None`` is the full periodic circle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

TWO_PI = 2.0 * math.pi
Arcs = list[tuple[float, float]] | None
MIN_PHALANGES = 2
FREE_RANGE = (0.0, math.pi / 2)  # the range of a joint without limits where a range must be finite: box (15)'s [rad]


def check_positive(field: str, x: float) -> None:
    """InputError unless `x` is a finite number > 0 (``field`` names it)."""
    if not (isinstance(x, (int, float)) and math.isfinite(x)):
        raise InputError(field, x, "must be a finite number")
    if x <= 0:
        raise InputError(field, x, "must be > 0", "give a positive length")


def check_limit(name: str, lim) -> None:
    """InputError unless ``lim`` = (lo, hi) [rad] is finite with lo < hi and hi − lo ≤ 360°."""
    lo, hi = lim
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(name, lim, "must be finite")
    if lo >= hi:
        raise InputError(name, f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg", "has min >= max",
                         "swap or widen the limits")
    if hi - lo > TWO_PI + 1e-12:
        raise InputError(name, f"[{math.degrees(lo):g}, {math.degrees(hi):g}] deg", "is wider than 360 deg",
                         "keep max - min <= 360 deg")


def check_count(name: str, seq, n: int, what: str) -> None:
    """InputError unless ``seq`` has ``n`` entries, one per ``what`` (e.g. "joints 2..n")."""
    if len(seq) != n:
        raise InputError(name, list(seq), f"has {len(seq)} values for {n} {what}",
                         f"give one value per {what[:-1] if what.endswith('s') else what}")


@dataclass(frozen=True, init=False)
class Finger:
    """Phalanx lengths l_1..l_n [m] and optional joint limits [rad]: ``limits`` one (lo, hi) or None per joint 2..n,
    ``base_limits`` of joint 1 (phalanx 1 in the base frame).

    ``Finger(l1, l2, theta2_min, theta2_max)`` is the paper's 2-phalanx finger (limits both or neither);
    ``Finger(lengths=[...], limits=[...])`` any n ≥ 2.

    Examples:
        >>> f = synth.Finger(0.05, 0.035, 0.0, 1.57)        # l1, l2 [m], θ2 limits [rad]
        >>> f.lengths
        (0.05, 0.035)
        >>> synth.Finger(lengths=(0.045, 0.03, 0.022)).n     # three phalanges
        3
    """

    lengths: tuple[float, ...]
    limits: tuple[tuple[float, float] | None, ...]
    base_limits: tuple[float, float] | None

    def __init__(self, l1=None, l2=None, theta2_min=None, theta2_max=None, *, lengths=None, limits=None,
                 base_limits=None):
        if lengths is None:
            check_positive("finger.proximal_length", l1)
            check_positive("finger.distal_length", l2)
            lengths, limits = (l1, l2), (_pair_limits(theta2_min, theta2_max),)
        else:
            if l1 is not None or l2 is not None or theta2_min is not None or theta2_max is not None:
                raise TypeError("give either l1, l2 (and the theta2 limits) or lengths=[...], not both")
            lengths = tuple(float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else x
                            for x in lengths)
            if len(lengths) < MIN_PHALANGES:
                raise InputError("finger.lengths", list(lengths), f"gives {len(lengths)} phalanx",
                                 "give at least 2 lengths (a finger of one phalanx is not underactuated)")
            for i, x in enumerate(lengths):
                check_positive(f"finger.lengths[{i}]", x)
            if limits is None:
                limits = (None,) * (len(lengths) - 1)
            limits = tuple(None if x is None else tuple(x) for x in limits)
            check_count("finger.limits", limits, len(lengths) - 1, "joints 2..n")
            for i, lim in enumerate(limits):
                if lim is not None:
                    check_limit(f"finger.limits[{i}]", lim)
        if base_limits is not None:
            base_limits = tuple(base_limits)
            check_limit("finger.limits (joint 1)", base_limits)
        object.__setattr__(self, "lengths", tuple(lengths))
        object.__setattr__(self, "limits", tuple(limits))
        object.__setattr__(self, "base_limits", base_limits)

    @property
    def n(self) -> int:
        """Number of phalanges n."""
        return len(self.lengths)

    @property
    def l1(self) -> float:
        """Length l1 of phalanx 1 (the proximal phalanx) [m]."""
        return self.lengths[0]

    @property
    def l2(self) -> float:
        """Length l2 of phalanx 2 [m] (the distal phalanx of a 2-phalanx finger)."""
        return self.lengths[1]

    def joint_limits(self, j: int) -> tuple[float, float] | None:
        """The (lo, hi) limits of joint j (1-based) [rad], or None."""
        return self.base_limits if j == 1 else self.limits[j - 2]

    def joint_range(self, j: int) -> tuple[float, float]:
        """The range of joint j (2..n) where a range must be finite: its limits, or FREE_RANGE [rad]."""
        return self.joint_limits(j) or FREE_RANGE

    @property
    def theta2_min(self) -> float | None:
        """Lower limit of joint 2 (θ2) [rad], or None."""
        return None if self.limits[0] is None else self.limits[0][0]

    @property
    def theta2_max(self) -> float | None:
        """Upper limit of joint 2 (θ2) [rad], or None."""
        return None if self.limits[0] is None else self.limits[0][1]

    @property
    def limited(self) -> bool:
        """True if joint 2 (θ2) has limits; False: the full circle."""
        return self.limits[0] is not None

    def limit_arcs(self) -> Arcs:
        """Joint 2's limits as arcs: a list of one pair (θ2_min, θ2_max), rad; None (the full circle) without limits."""
        return None if not self.limited else [self.limits[0]]

    def span(self) -> tuple[float, float]:
        """The θ2 interval a grid covers: joint 2's limits, or [-π, π) for the full circle."""
        return self.limits[0] if self.limited else (-math.pi, math.pi)

    def check_contact(self, k1, k2, field: str = "contacts") -> None:
        """Raise if a 2-phalanx contact is off its phalanx: 0 < k1 <= l1, 0 < k2 <= l2."""
        for name, k, length in (("k1", k1, self.l1), ("k2", k2, self.l2)):
            k = np.asarray(k, dtype=float)
            bad = ~((k > 0) & (k <= length * (1 + 1e-12)))
            if np.any(bad):
                v = float(k[bad].flat[0]) if k.ndim else float(k)
                raise InputError(f"{field}.{name}", f"{v * 1e3:g} mm",
                                 f"is off its phalanx (0 < {name} <= {length * 1e3:g} mm)",
                                 "move the contact onto the phalanx")

    def check_contacts(self, k, field: str = "contacts") -> None:
        """InputError unless 0 < k_i ≤ l_i for every phalanx (k: (n,) or (..., n) [m])."""
        k = np.asarray(k, float)
        if k.shape[-1] != self.n:
            raise InputError(f"{field}.k", k.tolist(), f"has {k.shape[-1]} values for {self.n} phalanges",
                             "give one contact position per phalanx")
        bad = ~((k > 0) & (k <= np.asarray(self.lengths) * (1 + 1e-12)))
        if bad.any():
            i = int(np.argwhere(bad)[0][-1])
            raise InputError(f"{field}.k[{i}]", f"{1e3 * float(k[..., i].flat[0]):.4g} mm",
                             f"must lie on phalanx {i + 1}: 0 < k <= {1e3 * self.lengths[i]:.4g} mm", "move the contact")

    def scaled(self, s: float) -> "Finger":
        """Every length times s; the limits unchanged."""
        return Finger(lengths=tuple(x * s for x in self.lengths), limits=self.limits, base_limits=self.base_limits)


def _pair_limits(lo, hi) -> tuple[float, float] | None:
    """Joint 2's limits of a 2-phalanx finger, both or neither, with the 2-phalanx field names."""
    if (lo is None) != (hi is None):
        missing = "finger.theta2_max" if hi is None else "finger.theta2_min"
        raise InputError(missing, None, "is missing", "give both joint limits or neither (neither = full circle)")
    if lo is None:
        return None
    for name, v in (("finger.theta2_min", lo), ("finger.theta2_max", hi)):
        if not math.isfinite(v):
            raise InputError(name, v, "must be finite")
    if lo >= hi:
        raise InputError("finger.theta2_min", f"{math.degrees(lo):g} deg",
                         f"must be < finger.theta2_max = {math.degrees(hi):g} deg", "swap or widen the limits")
    if hi - lo > TWO_PI + 1e-12:
        raise InputError("finger.theta2_max", f"{math.degrees(hi):g} deg",
                         "makes a range wider than 360 deg", "keep theta2_max - theta2_min <= 360 deg")
    return (lo, hi)


def intersect_arcs(a: Arcs, b: Arcs) -> Arcs:
    """Intersection of two sets of arcs on the circle, expressed in b's frame (a's if b is None)."""
    if a is None:
        return b
    if b is None:
        return a
    out = []
    for lo_b, hi_b in b:
        for lo_a, hi_a in a:
            for k in range(-2, 3):
                lo, hi = max(lo_a + k * TWO_PI, lo_b), min(hi_a + k * TWO_PI, hi_b)
                if hi > lo + 1e-15:
                    out.append((lo, hi))
    return merge_arcs(out)


def merge_arcs(arcs: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted arcs [rad] with overlapping or touching ones merged."""
    arcs = sorted(arcs)
    out: list[tuple[float, float]] = []
    for lo, hi in arcs:
        if out and lo <= out[-1][1] + 1e-15:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def in_arcs(theta, arcs: Arcs):
    """Boolean mask: θ [rad] lies in one of the arcs (modulo 2π)."""
    theta = np.asarray(theta, dtype=float)
    if arcs is None:
        return np.ones(theta.shape, bool)
    m = np.zeros(theta.shape, bool)
    for lo, hi in arcs:
        m |= np.mod(theta - lo, TWO_PI) <= (hi - lo) + 1e-12
    return m


def range_grid(limits, points: int) -> np.ndarray:
    """Joint angles θ (m, n) [rad] on a grid of about ``points`` configurations over joints 2..n's limits (one
    (lo, hi) or None per joint: FREE_RANGE), θ1 = 0."""
    per = max(2, int(round(points ** (1 / len(limits)))))
    axes = [np.linspace(*(lim or FREE_RANGE), per) for lim in limits]
    # itertools.product's order (the last joint fastest), built by numpy: 100k configurations in 2 ms, not 100 ms
    g = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1).reshape(-1, len(axes))
    return np.column_stack([np.zeros(len(g)), g])


def contact_point(k2, theta2, l1, ops=np):
    """P = O1 + k2 (cos θ2, sin θ2) in the proximal frame [m]."""
    return l1 + k2 * ops.cos(theta2), k2 * ops.sin(theta2)


def cylinder_wrap(cx, cy, rho, lengths, ops=np):
    """The contact situation of a finger wrapped round a cylinder, every phalanx tangent to it: (k, θ), lists of n
    [m] and [rad] (θ[0] = θ1, the angle of phalanx 1 in the base frame).

    The cylinder has radius ρ and centre (cx, cy) in the base frame, the object on the flexion side. The two
    tangents from a joint to a circle are equally long: k_1 = √(|OC|² − ρ²) from O, k_{i+1} = l_i − k_i, and
    tan(θ_{i+1}/2) = k_{i+1}/ρ; θ1 = atan2(cy, cx) − atan2(ρ, k_1). Valid when |OC| > ρ and every 0 < k_i ≤ l_i.
    Only l_1..l_{n−1} enter.
    """
    k = [ops.sqrt(cx * cx + cy * cy - rho * rho)]
    for i in range(1, len(lengths)):
        k.append(lengths[i - 1] - k[-1])
    theta = [ops.atan2(cy, cx) - ops.atan2(rho, k[0])] + [2 * ops.atan2(ki, rho) for ki in k[1:]]
    return k, theta


def cylinder_contact(cx, cy, rho, l1, ops=np):
    """(k1, k2, θ2, θ1) of a 2-phalanx finger wrapped round a cylinder (`cylinder_wrap` with n = 2)."""
    (k1, k2), (theta1, theta2) = cylinder_wrap(cx, cy, rho, (l1, None), ops)
    return k1, k2, theta2, theta1


def cylinder_situation(finger: Finger, cx: float, cy: float, rho: float, field: str = "objects"):
    """The wrap of `cylinder_wrap` as arrays (k (n,) [m], θ (n,) [rad]), InputError unless |OC| > ρ and every
    contact lies on its phalanx (0 < k_i ≤ l_i)."""
    if cx * cx + cy * cy <= rho * rho:
        raise InputError(f"{field}.center", [cx, cy], "puts the finger's base O inside the object",
                         "move the object away from the base")
    k, theta = cylinder_wrap(cx, cy, rho, finger.lengths, np)
    for i, ki in enumerate(k):
        if not 0 < ki <= finger.lengths[i] * (1 + 1e-12):
            raise InputError(f"{field}.center", [cx, cy], f"leaves phalanx {i + 1} off the object: its tangent point "
                             f"is {1e3 * ki:.4g} mm from joint {i + 1}, outside 0..{1e3 * finger.lengths[i]:.4g} mm",
                             "move or resize the object so that it touches every phalanx")
    return np.array(k, float), np.array(theta, float)


@dataclass(frozen=True, init=False)
class Contact:
    """A contact situation: contacts k_1..k_n [m] (k_i from joint i along phalanx i) and joint angles θ_1..θ_n [rad]
    (θ1 enters the forces only through a spring at joint 1).

    ``Contact(k1, k2, theta2)`` is the paper's (k1, k2, θ2) with θ1 = 0; ``Contact(k=[...], theta=[...])`` any n.

    Examples:
        >>> import math
        >>> c = synth.Contact(0.03, 0.02, math.radians(45))   # k1, k2 [m], θ2 [rad]
        >>> c.k, len(c.theta)
        ((0.03, 0.02), 2)
    """

    k: tuple[float, ...]
    theta: tuple[float, ...]

    def __init__(self, k1=None, k2=None, theta2=None, *, k=None, theta=None):
        if k is None:
            k, theta = (k1, k2), (0.0, theta2)
        elif k1 is not None or k2 is not None or theta2 is not None:
            raise TypeError("give either k1, k2, theta2 or k=[...], theta=[...], not both")
        object.__setattr__(self, "k", tuple(float(x) if isinstance(x, (int, np.floating)) else x for x in k))
        object.__setattr__(self, "theta", tuple(float(x) if isinstance(x, (int, np.floating)) else x for x in theta))

    @property
    def n(self) -> int:
        """Number of phalanges."""
        return len(self.k)

    @property
    def k1(self) -> float:
        """Contact on phalanx 1 from O [m]."""
        return self.k[0]

    @property
    def k2(self) -> float:
        """Contact on phalanx 2 from O1 [m]."""
        return self.k[1]

    @property
    def theta1(self) -> float:
        """θ1 [rad], phalanx 1 in the base frame."""
        return self.theta[0]

    @property
    def theta2(self) -> float:
        """θ2 [rad], joint 2."""
        return self.theta[1]

    def data(self):
        """The situation as the solvers' expressions and NLP parameters take it: (k1, k2, θ2) for 2 phalanges, else
        k_1..k_n, θ_1..θ_n."""
        return (self.k1, self.k2, self.theta2) if self.n == 2 else self.k + self.theta


@dataclass(frozen=True)
class Cylinder:
    """A cylinder of diameter [m] with centre (x, y) [m] in the base frame (origin O, θ1 = 0): an object the finger
    wraps, every phalanx tangent to it.

    Examples:
        >>> synth.Cylinder(0.04, 0.03, 0.03).diameter        # ⌀ 40 mm at (30 mm, 30 mm)
        0.04
    """

    diameter: float
    x: float
    y: float

    def data(self):
        """The cylinder's data (x, y, ρ) [m], ρ = diameter/2, as the solvers' expressions and NLP parameters take it."""
        return (self.x, self.y, self.diameter / 2)
