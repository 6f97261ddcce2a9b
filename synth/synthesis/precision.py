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
from .verify import MARGIN_TOL, Verification, verify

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


# -- without [build] precision: every free value written at the solver's tolerance ---------------------------------
NOISE = 1e-7  # relative: the tolerance a free value is written to (a bound within NOISE of its span is the bound)
OBJECTIVE_SLACK = 1e-6  # relative: how much worse the objective may get when every value moves by up to NOISE
MAX_FLIPS = 2  # values rounded to their other side at once, at most (1 + k + k(k - 1)/2 points for k free values)


def _round_sig(v: float, digits: int) -> float:
    return float(f"{v:.{digits}g}") if v and math.isfinite(v) else v


def _shortest(v: float, tol: float) -> float:
    """The decimal of fewest significant digits within tol of v."""
    return next(r for r in (_round_sig(v, d) for d in range(1, 18)) if abs(r - v) <= tol)


def _choices(v: float, lo: float, hi: float) -> list[float]:
    """How v (display units) may be written, the first preferred: its bound when within NOISE of the span (the only
    choice); else the shortest decimal within NOISE·|v| of v, then the shortest on v's other side within that
    tolerance, when it lies within the bounds and is itself the shortest decimal near it."""
    span = max(abs(hi - lo), 1e-300)
    for b in (lo, hi):
        if abs(v - b) <= NOISE * span:
            return [b]
    if not v or not math.isfinite(v):
        return [v]
    first = _shortest(v, NOISE * abs(v))
    if first == v:
        return [v]
    side = math.floor if first > v else math.ceil
    for digits in range(1, 18):
        step = 10.0 ** (math.floor(math.log10(abs(v))) - digits + 1)
        other = _round_sig(side(v / step) * step, digits + 1)
        if (other - v) * (first - v) < 0 and abs(other - v) <= NOISE * abs(v):
            ok = lo <= other <= hi and _shortest(other, NOISE * abs(other)) == other
            return [first, other] if ok else [first]
    return [first]


def _written(req: Requirements, x: np.ndarray) -> list[list[float]]:
    """Each free value's `_choices`, in SI (a free pulley ratio through r2 = ratio × r1 in mm: its entries are r2)."""
    from ..model.units import DISPLAY

    names, (lo, hi) = req.free_names(), req.bounds()
    out = []
    for i, n in enumerate(names):
        if n == "pulley_ratio":
            r1, r2 = float(req.values(x)["r1"]), float(req.values(x)["r2"])
            out.append([c / 1e3 for c in _choices(r2 * 1e3, lo[i] * r1 * 1e3, hi[i] * r1 * 1e3)])
            continue
        k = DISPLAY.get(req.parameter(n).kind, (None, 1.0))[1]
        out.append([min(max(c / k, lo[i]), hi[i]) for c in _choices(x[i] * k, lo[i] * k, hi[i] * k)])
    return out


def _as_written(req: Requirements, x: np.ndarray) -> list[float]:
    """x in the terms of `_written` (SI; r2 in place of a free pulley ratio)."""
    names = req.free_names()
    return [float(req.values(x)["r2"]) if n == "pulley_ratio" else float(x[i]) for i, n in enumerate(names)]


def _point(req: Requirements, x: np.ndarray, values) -> np.ndarray:
    """The free vector with these written values (r2 for a free pulley ratio, divided by the point's own r1)."""
    names = req.free_names()
    z = np.array(values, float)
    if "pulley_ratio" in names:
        i = names.index("pulley_ratio")
        z[i] = x[i]
        z[i] = min(max(values[i] / float(req.values(z)["r1"]), req.bounds()[0][i]), req.bounds()[1][i])
    return z


def tidy(req: Requirements, x, ver: Verification, check=verify) -> tuple[np.ndarray, Verification]:
    """The verified design x written at the solver's tolerance: each free value becomes its bound when within 1e-7
    of its span, else the shortest decimal within 1e-7 of itself (44.9999998736 mm → 45 mm, 28.889794497 mm →
    28.889794 mm). A rounded design is kept only if it still meets every requirement x met (soft ones too), the
    solver's own margins hold within MARGIN_TOL (scaled), and its objective is no worse than OBJECTIVE_SLACK of
    itself plus 1e-10 of the largest target force (f1 = f2 found to round-off stays so), or 1e-6 of μ*.

    Where a value sits on an active requirement, rounding it may break one: then up to MAX_FLIPS other values are
    rounded to their other side (`_choices`), the fewest first, so that a bound stays the bound. If none of those
    holds, the values are rounded one at a time, and a value whose rounding breaks a requirement or the objective
    (one that sets f1 = f2 exactly) keeps the solver's digits. ``check(req, z)`` verifies a point as for
    :func:`round_design`."""
    x = np.asarray(x, float)
    if not ver.ok or not req.free_names():
        return x, ver
    choices = _written(req, x)
    scale = max((max(abs(f) for f in t.forces) for t in ver.targets if t.on_finger), default=1.0)
    met = [k for k, c in ver.requirements.items() if c.met]

    def kept(z):
        try:
            v = check(req, z)
        except SynthError:
            return None
        ok = v.ok and all(k in v.requirements and v.requirements[k].met for k in met)
        ok = ok and v.max_violation <= max(ver.max_violation, MARGIN_TOL)
        if req.objective == "max_mu_star":
            ok = ok and (v.mu_star or 0.0) >= (ver.mu_star or 0.0) - 1e-6
        else:
            ok = ok and v.isotropy_error <= ver.isotropy_error * (1 + OBJECTIVE_SLACK) + 1e-10 * scale
        return v if ok else None

    first = [c[0] for c in choices]
    if np.array_equal(_point(req, x, first), x):
        return x, ver
    two = [i for i, c in enumerate(choices) if len(c) == 2]
    for flips in range(min(len(two), MAX_FLIPS) + 1):  # the fewest values on their other side first
        for idx in itertools.combinations(two, flips):
            z = _point(req, x, [c[1] if i in idx else c[0] for i, c in enumerate(choices)])
            v = kept(z)
            if v is not None:
                return z, v
    w, best = _as_written(req, x), ver
    for i, c in enumerate(choices):  # one by one: a value whose rounding breaks a requirement keeps its digits
        if c[0] == w[i]:
            continue
        trial = list(w)
        trial[i] = c[0]
        v = kept(_point(req, x, trial))
        if v is not None:
            w, best = trial, v
    return _point(req, x, w), best
