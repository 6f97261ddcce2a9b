"""``[build] precision``: a design rounded to what the workshop makes, and verified again.

Every free length lands on the ``precision`` grid (r2 = ratio × r1 included when the pulley ratio is free)
and every free angle on the ``angle_precision`` grid. The nearest grid point and its neighbours (each
rounded value one step down or up) are verified like any design; the best one that meets every hard
requirement is the answer, beside the continuous design.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..model.design import Design
from ..model.errors import SynthError
from ..model.parameters import BY_NAME, design_dict
from .requirements import Requirements
from .verify import Verification, verify

MAX_COMBINATIONS = 256  # neighbouring grid points verified at most (2^8: eight rounded parameters)


@dataclass
class Rounding:
    """The continuous design and the rounded one, side by side; ``met``: the rounded one meets every hard
    requirement. ``moved``: each rounded parameter's (continuous, rounded) value (SI)."""

    precision: float | None  #: [m]
    angle_precision: float | None  #: [rad]
    continuous: Design
    continuous_isotropy_error: float  #: [N]
    rounded: Design | None = None
    rounded_isotropy_error: float | None = None  #: [N]
    searched: int = 0  #: grid points verified
    met: bool = False
    moved: dict[str, tuple[float, float]] = field(default_factory=dict)
    why: str = ""  #: when not met: the requirement the grid points fail

    def to_dict(self) -> dict:
        """The JSON ``rounding`` block of `synth design` (SI)."""
        return {"precision": self.precision, "angle_precision": self.angle_precision, "met": self.met,
                "searched": self.searched, "continuous": design_dict(self.continuous),
                "continuous_isotropy_error": self.continuous_isotropy_error,
                "rounded": None if self.rounded is None else design_dict(self.rounded),
                "rounded_isotropy_error": self.rounded_isotropy_error,
                "moved": {k: {"continuous": a, "rounded": b} for k, (a, b) in self.moved.items()},
                **({"why": self.why} if self.why else {})}


def _step(req: Requirements, name: str) -> float | None:
    kind = BY_NAME[name].kind
    return req.build.precision if kind == "length" else req.build.angle_precision if kind == "angle" else None


def _grid(value: float, step: float, lo: float, hi: float) -> list[float]:
    """The grid points below and above ``value`` within [lo, hi], the nearest first."""
    down, up = math.floor(value / step + 1e-9) * step, math.ceil(value / step - 1e-9) * step
    pts = sorted({round(p / step) * step for p in (down, up)}, key=lambda p: abs(p - value))
    return [p for p in pts if lo - 1e-12 <= p <= hi + 1e-12]


def _candidates(req: Requirements, x: np.ndarray) -> tuple[list[np.ndarray], list[str], str]:
    """Free vectors on the grid around x, the nearest first; the names rounded; why there are none ("")."""
    names = req.free_names()
    lo, hi = req.bounds()
    axes, rounded = [], []
    for i, n in enumerate(names):
        step = _step(req, n)
        if n == "pulley_ratio" and req.build.precision is not None:
            axes.append([0, 1])  # the nearer or the other grid point of r2 = ratio × r1, once r1 is known
            rounded.append(n)
        elif step is None:
            axes.append([x[i]])
        else:
            pts = _grid(x[i], step, lo[i], hi[i])
            if not pts:
                return [], [], f"parameters.{n}: no grid point of {step:g} within its bounds"
            axes.append(pts)
            rounded.append(n)
    out = []
    ratio = names.index("pulley_ratio") if "pulley_ratio" in rounded else None
    for combo in itertools.islice(itertools.product(*axes), MAX_COMBINATIONS):
        z = np.array([x[i] if i == ratio else c for i, c in enumerate(combo)], float)
        if ratio is not None:
            r1 = float(req.values(z)["r1"])
            r2s = _grid(x[ratio] * float(req.values(x)["r1"]), req.build.precision, lo[ratio] * r1, hi[ratio] * r1)
            if combo[ratio] >= len(r2s):
                continue
            z[ratio] = r2s[combo[ratio]] / r1
        out.append(z)
    # the nearest first, then by distance on the grid (in steps)
    scale = np.array([_step(req, n) or (req.build.precision or 1.0) for n in names])
    out.sort(key=lambda z: float(np.abs((z - x) / scale).sum()))
    unique = []
    for z in out:
        if not any(np.allclose(z, u, rtol=0, atol=1e-15) for u in unique):
            unique.append(z)
    return unique, rounded, ""


def round_design(req: Requirements, x, ver: Verification, check=verify) -> tuple[np.ndarray | None, Verification | None,
                                                                               Rounding]:
    """The best grid point near the verified design x: (its free vector, its verification, the Rounding); the
    vector and verification are None when no grid point near x meets every hard requirement. ``check(req, z)``
    verifies a point (default `synth.synthesis.verify.verify`; robust synthesis adds the tolerance box)."""
    x = np.asarray(x, float)
    r = Rounding(req.build.precision, req.build.angle_precision, req.design(x), ver.isotropy_error)
    cands, names, why = _candidates(req, x)
    if not cands:
        r.why = why or "no grid point near the design"
        return None, None, r
    best = None
    for z in cands:
        r.searched += 1
        try:
            v = check(req, z)
        except SynthError:
            continue
        if not v.ok:
            r.why = r.why or f"{v.failed()[0]} at the nearest grid point"
            continue
        score = -(v.mu_star or 0.0) if req.objective == "max_mu_star" else v.isotropy_error
        if best is None or score < best[0] - 1e-12:
            best = (score, z, v)
    if best is None:
        return None, None, r
    _, z, v = best
    r.rounded, r.rounded_isotropy_error, r.met, r.why = req.design(z), v.isotropy_error, True, ""
    fixed = req.values(x)
    r.moved = {n: (float(fixed[BY_NAME[n].symbol]), float(req.values(z)[BY_NAME[n].symbol])) for n in names}
    if "pulley_ratio" in names:  # shown as the part the workshop makes
        r.moved["distal_pulley_radius"] = (float(fixed["r2"]), float(req.values(z)["r2"]))
    return z, v, r


# -- without [build] precision: solver noise off the design ----------------------------------------------------------
NOISE = 1e-7  # relative: a free value this close to a short decimal or to its bound is that value plus solver noise


def _round_sig(v: float, digits: int) -> float:
    return float(f"{v:.{digits}g}") if v and math.isfinite(v) else v


def _snap(v: float, lo: float, hi: float) -> float:
    """v (display units) without the solver's noise: its bound, or the shortest decimal of at most 6 significant
    digits, when within NOISE of it (44.9999998736 → 45, 149.99999997 → 150); else v as it is."""
    span = max(abs(hi - lo), 1e-300)
    for b in (lo, hi):
        if abs(v - b) <= NOISE * span:
            return b
    for digits in range(1, 7):
        r = _round_sig(v, digits)
        if abs(r - v) <= NOISE * max(abs(v), 1e-300):
            return r
    return v


def _snapped(req: Requirements, x: np.ndarray) -> np.ndarray:
    """x with each free value snapped in the unit a person reads (mm, deg, N·mm, ...; a free pulley ratio through
    r2 = ratio × r1 in mm), within its bounds (see `_snap`)."""
    from ..model.units import DISPLAY

    names, (lo, hi) = req.free_names(), req.bounds()
    z = np.array(x, float)
    for i, n in enumerate(names):
        if n == "pulley_ratio":
            continue
        k = DISPLAY.get(req.parameter(n).kind, (None, 1.0))[1]
        z[i] = min(max(_snap(x[i] * k, lo[i] * k, hi[i] * k) / k, lo[i]), hi[i])
    if "pulley_ratio" in names:
        i = names.index("pulley_ratio")
        r1 = float(req.values(z)["r1"])
        r2 = float(req.values(x)["r2"])
        snapped = _snap(r2 * 1e3, lo[i] * r1 * 1e3, hi[i] * r1 * 1e3) / 1e3
        z[i] = min(max(snapped / r1, lo[i]), hi[i]) if snapped != r2 else x[i]
    return z


def tidy(req: Requirements, x, ver: Verification, check=verify) -> tuple[np.ndarray, Verification]:
    """The verified design x without the solver's noise: each free value that lies within 1e-7 (relative) of its
    bound or of a decimal of at most 6 significant digits takes that value (44.9999998736 mm → 45 mm, 60.0000003507
    deg → 60 deg); every other digit is the optimum's and stays. A snapped value is kept only if the design still
    meets every requirement it met (soft ones too), the solver's own margins hold within 1e-6 (scaled), and its
    objective is no worse than round-off (1e-7 of itself plus 1e-10 of the largest target force, or 1e-6 of μ*):
    all values at once, else one by one. ``check(req, z)`` verifies a point as for :func:`round_design`."""
    x = np.asarray(x, float)
    if not ver.ok or not req.free_names():
        return x, ver
    target = _snapped(req, x)
    if np.array_equal(target, x):
        return x, ver
    scale = max((max(abs(f) for f in t.forces) for t in ver.targets if t.on_finger), default=1.0)
    met = [k for k, c in ver.requirements.items() if c.met]

    def kept(z):
        try:
            v = check(req, z)
        except SynthError:
            return None
        ok = v.ok and all(k in v.requirements and v.requirements[k].met for k in met)
        ok = ok and v.max_violation <= max(ver.max_violation, 1e-6)
        if req.objective == "max_mu_star":
            ok = ok and (v.mu_star or 0.0) >= (ver.mu_star or 0.0) - 1e-6
        else:
            ok = ok and v.isotropy_error <= ver.isotropy_error * (1 + 1e-7) + 1e-10 * scale
        return v if ok else None

    v = kept(target)
    if v is not None:
        return target, v
    z, best = x.copy(), ver
    for i in np.flatnonzero(target != x):  # one by one: a value on an active bound may have to keep its digits
        trial = z.copy()
        trial[i] = target[i]
        v = kept(trial)
        if v is not None:
            z, best = trial, v
    return z, best
