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
    verifies a point (default :func:`synth.synthesis.verify.verify`; robust synthesis adds the tolerance box)."""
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
