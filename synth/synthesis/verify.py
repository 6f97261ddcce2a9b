"""Re-check a solver's design with the analysis core, independently of how it was found, for any n."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np

from ..analysis.closing import MIN_TRANSMISSION_ANGLE, closing, drive
from ..analysis.ejection import ejection_report
from ..analysis.interference import clearance, transmission_range
from ..analysis.stability import mu_star_shares
from ..model.errors import SynthError
from ..model.finger import TWO_PI, Cylinder, cylinder_wrap, range_grid
from .blocks import blocks, pulley_flange
from .requirements import RANGE_CHECK, Requirements
from .tolerance import CORNERS_MAX, Toleranced, corner_mu_star, worst_of

ISO_TOL = 1e-6  # |f1 − f2| ≤ ISO_TOL · Ta/l1 counts as exact isotropy
FORCE_TOL = 1e-9  # a force bound counts as met within FORCE_TOL · Ta/l1 (solver round-off)
MARGIN_TOL = 1e-6  # a solver margin (scaled) short by at most this is held: writing values at 1e-7 moves them so much
# the SI of a hard block's margins (synthesis.blocks scales forces by Ta/l1, lengths by l1, torques by Ta), and what
# the others, plain numbers, measure
_SI = {"forces.min": "N", "forces.max": "N", "clearance.objects": "m", "clearance.palm": "m", "closing.targets": "N*m"}
_PLAIN = {"contact": "a share of l1 (a k within its phalanx) or rad (theta2 within its limits)",
          "linkage.assembly": "sin^2 delta", "closing.drive": "a joint torque per unit Ta or cos^2 gamma",
          "build.min_transmission_angle": "cos^2 gamma",
          "stability.closing_ejection_free": "k1 k2 f1 / (Ta l1) at the fingertip"}


def _uncovered(design, req: Requirements) -> float:
    """Length [rad] of the range of motion where the finger cannot be (0 = assembles everywhere)."""
    need = TWO_PI if req.theta2_limits is None else req.theta2_limits[1] - req.theta2_limits[0]
    arcs = design.allowed_arcs()
    have = TWO_PI if arcs is None else sum(b - a for a, b in arcs)
    return max(need - have, 0.0)


# What verify() checks, by name (the keys of Verification.requirements and of the JSON "requirements");
# robust synthesis adds "robust." + each hard one, checked over the tolerance box (worst_case_checks).
RequirementName = Literal["buildable", "contact", "forces.min", "forces.max", "linkage.assembly",
                          "stability.closing_ejection_free", "stability.min_mu_star", "objective.isotropy",
                          "clearance.objects", "clearance.palm", "build.min_transmission_angle", "closing.drive",
                          "closing.targets"]


@dataclass
class Check:
    """One requirement: met or not, and ``value comparison required`` in ``unit`` (SI; "" for a pure
    number), e.g. 0.8 N ">=" 1 N. Soft ones (``hard`` False) are reported, never enforced."""

    met: bool
    value: float | None = None
    comparison: str | None = None  # ">=", ">", "<=", "<", "=="
    required: float | None = None
    unit: str = ""
    hard: bool = True
    message: str | None = None
    detail: dict = field(default_factory=dict)  # anything else worth showing, e.g. each target's state

    def to_dict(self) -> dict:
        """The JSON of one requirement (SI): met, value, comparison, required and unit (those not None), ``hard`` only
        when False, the detail, and the message if there is one."""
        out = {"met": self.met, "value": self.value, "comparison": self.comparison, "required": self.required,
               "unit": self.unit}
        out = {k: v for k, v in out.items() if v is not None}
        out |= {"hard": False} if not self.hard else {}
        out |= self.detail
        return out | ({"message": self.message} if self.message else {})


@dataclass
class TargetCheck:
    """A target's contact situation on the design (k [m], θ [rad], θ1 first; θ1 of a cylinder's wrap, else 0),
    whether it lies on the finger, and the model's forces f [N] there (eq. 2 for 2 phalanges)."""

    k: tuple
    theta: tuple
    on_finger: bool
    forces: tuple
    cylinder: bool = False

    @property
    def n(self) -> int:
        return len(self.k)

    k1 = property(lambda self: self.k[0])
    k2 = property(lambda self: self.k[1])
    theta2 = property(lambda self: self.theta[1])
    f1 = property(lambda self: self.forces[0])
    f2 = property(lambda self: self.forces[1])

    @property
    def f1_minus_f2(self) -> float:
        return self.f1 - self.f2

    @property
    def isotropy_error(self) -> float:
        """max f − min f [N] (NaN off the finger)."""
        return max(self.forces) - min(self.forces) if self.on_finger else math.nan

    @property
    def kappa(self) -> float | None:
        """(max f − min f) / f_n, eq. (14) for 2 phalanges (None off the finger or where f_n ≤ 0)."""
        return abs(self.isotropy_error) / self.forces[-1] if self.on_finger and self.forces[-1] > 0 else None

    def to_dict(self) -> dict:
        """The JSON of one target (SI): k1, k2, θ2, θ1 (a cylinder's, else null), f1, f2 for 2 phalanges; the lists k,
        theta, forces for n."""
        if self.n == 2:
            return {"k1": self.k1, "k2": self.k2, "theta2": self.theta2,
                    "theta1": self.theta[0] if self.cylinder else None, "on_finger": self.on_finger, "f1": self.f1,
                    "f2": self.f2, "f1_minus_f2": self.f1_minus_f2, "kappa": self.kappa}
        return {"k": list(self.k), "theta": list(self.theta), "on_finger": self.on_finger, "forces": list(self.forces),
                "isotropy_error": self.isotropy_error, "kappa": self.kappa}


@dataclass
class Violation:
    """The solver's worst hard margin at a design (synthesis.blocks): how far it falls short of >= 0 (0: every margin
    held), in SI ``unit`` ("" for a plain number, which ``value_is`` names), and the requirement it enforces."""

    requirement: str | None
    value: float
    unit: str
    scaled: float  # as the solver states it: one Ta/l1 of force, one l1 of length, one Ta of torque
    value_is: str = ""

    def text(self) -> str:
        """The violation as a person reads it: 0 within MARGIN_TOL, else its value in mm, N, N·mm or as what it is."""
        from ..model.units import clean, quantity

        if clean(self.scaled, 1.0, MARGIN_TOL) == 0:
            return "0"
        return f"{quantity(self.value, self.unit)} ({self.requirement}" + (f": {self.value_is})" if self.value_is else ")")

    def to_dict(self) -> dict:
        """The JSON ``worst_violation`` (SI)."""
        return {"requirement": self.requirement, "value": self.value, "unit": self.unit} | (
            {"value_is": self.value_is} if self.value_is else {})


@dataclass
class Verification:
    """Everything the analysis core says about a solver's design, computed afresh."""

    ok: bool  # every hard requirement met
    requirements: dict[str, Check]  # RequirementName (or robust.<name>) → Check
    targets: list[TargetCheck] = field(default_factory=list)
    isotropy_error: float = math.inf  # max |f1 − f2| over the targets [N]
    isotropy_exact: bool = False
    mu_star: float | None = None
    mu_star_parts: dict | None = None
    closing_ejection_free: bool | None = None
    equilibrium_curve_max: float | None = None
    opening_ejection_prevented_by_limit: bool | None = None
    violation: Violation | None = None  # the worst margin of any hard block, in SI, with its block
    mu_star_pending: bool = False  # verify(with_mu_star=False) skipped μ*: `complete` computes it

    @property
    def max_violation(self) -> float:
        """The worst margin of any hard block, scaled (see problem.blocks); inf if not computed."""
        return math.inf if self.violation is None else self.violation.scaled

    def failed(self) -> list[str]:
        """Names of the hard requirements not met."""
        return [k for k, c in self.requirements.items() if not c.met and c.hard]

    def to_dict(self) -> dict:
        """The JSON 'verification' block (SI); the requirements go in their own block."""
        skip = ("ok", "requirements", "violation", "mu_star_pending")
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in skip}
        return out | {"targets": [t.to_dict() for t in self.targets],
                      "worst_violation": None if self.violation is None else self.violation.to_dict()}


def _target_check(req: Requirements, d, t) -> TargetCheck:
    n = d.n
    if isinstance(t, Cylinder):
        k, th = cylinder_wrap(t.x, t.y, t.diameter / 2, d.finger.lengths)
        k, th = tuple(float(x) for x in k), tuple(float(x) for x in th)
    else:
        k, th = tuple(float(x) for x in t.k), tuple(float(x) for x in t.theta)
    L = d.finger.lengths
    on = all(0 < ki <= li * (1 + 1e-9) for ki, li in zip(k, L))
    if on and n == 2:
        on = bool(d.allowed(th[1]))
    elif on:
        on = all(lim is None or lim[0] - 1e-9 <= th[j + 1] <= lim[1] + 1e-9 for j, lim in enumerate(d.finger.limits))
        if on and d.transmission.kind == "linkage":
            on = bool(np.all(d.transmission.closure_margin(d.finger, np.array([th]))[:, 0] > 0))
    if on:
        f = tuple(float(x) for x in (d.forces(k[0], k[1], th[1]) if n == 2 else d.contact_forces(k, th)))
    else:
        f = (math.nan,) * n
    return TargetCheck(k, th, on, f, isinstance(t, Cylinder))


def _force_checks(req: Requirements, rows: list[TargetCheck], fs: float) -> dict[str, Check]:
    on = [r.on_finger for r in rows]
    out = {"contact": Check(all(on), float(sum(on)), "==", float(len(on)),
                            detail={"value_is": "targets on the finger", "on_finger": on})}
    if not rows:  # no targets (a pure μ* objective): no force requirement to check
        return out
    on_all = out["contact"].met
    low = min(min(r.forces) for r in rows) if on_all else -math.inf
    high = max(max(r.forces) for r in rows) if on_all else math.inf
    return out | force_checks(req, low, high, fs)


def force_checks(req: Requirements, low: float, high: float, fs: float, prefix: str = "",
                 detail: dict | None = None) -> dict[str, Check]:
    """forces.min and forces.max for the least and greatest contact force [N] (nominal, or the worst over a
    tolerance box with ``prefix`` "robust."); ``fs`` = Ta/l1 [N] scales the tolerance FORCE_TOL."""
    out = {}
    if req.force_min is None:  # no bound: both forces strictly positive
        out[prefix + "forces.min"] = Check(bool(low > 0), low, ">", 0.0, "N", detail=dict(detail or {}))
    else:
        out[prefix + "forces.min"] = Check(bool(low >= req.force_min - FORCE_TOL * fs), low, ">=", req.force_min,
                                           "N", detail=dict(detail or {}))
    if req.force_max is not None:
        out[prefix + "forces.max"] = Check(bool(high <= req.force_max + FORCE_TOL * fs), high, "<=", req.force_max,
                                           "N", detail=dict(detail or {}))
    return out


def _build_checks(req: Requirements, d) -> dict[str, Check]:
    """The clearances ([build] clearance, default 0) and [build] min_transmission_angle, by the analysis
    (analysis/interference.py)."""
    out = {}
    b, margin = req.build, req.build.clearance or 0.0
    cyl = [t for t in req.targets if isinstance(t, Cylinder)]
    c = clearance(d, cyl, req.palm, pulley_flange(req))
    if c is not None and cyl:
        least = min((x for x in c.objects if x is not None), default=None)
        closest = [f"object {i}: {n}" for i, n in enumerate(c.object_links)]
        out["clearance.objects"] = Check(least is not None and least >= margin - 1e-9 * d.l1, least, ">=", margin, "m",
                                         detail={"value_is": "the least distance of a transmission part to a cylinder "
                                                 "target at its wrap", "closest": closest,
                                                 "failures": [f for f in c.failures(margin) if f.startswith("object")]})
    if c is not None and req.palm is not None:
        out["clearance.palm"] = Check(c.palm is not None and c.palm >= margin - 1e-9 * d.l1, c.palm, ">=", margin, "m",
                                      detail={"value_is": "the least height of a part above the palm, outside the "
                                              "base, at each target's wrap and on the way to it", "closest": c.palm_link,
                                              "failures": [f for f in c.failures(margin) if not f.startswith("object")]})
    if b.min_transmission_angle is not None:
        g = transmission_range(d)
        worst = None if g is None else min(g[0], math.pi - g[1])
        out["build.min_transmission_angle"] = Check(worst is not None and worst >= b.min_transmission_angle - 1e-9,
                                                    worst, ">=", b.min_transmission_angle, "rad",
                                                    detail={"value_is": "min(gamma_min, 180 deg - gamma_max) over the "
                                                            "range, gamma the transmission angle at B"})
    return out


def _closing_checks(req: Requirements, d, rows: list[TargetCheck]) -> dict[str, Check]:
    """closing.drive and closing.targets, by the analysis (analysis/closing.py)."""
    out = {}
    if req.drive:
        dr = drive(d, req.transmission_band or MIN_TRANSMISSION_ANGLE)
        least = min((j.least for j in dr.joints), default=None)
        out["closing.drive"] = Check(dr.ok and least is not None, least, ">", 0.0, detail={
            "value_is": "the least joint torque per unit Ta (each joint, the phalanges before it held) over the range",
            "min_transmission_angle": dr.min_transmission_angle if d.transmission.kind == "linkage" else None,
            "failures": dr.failures()})
    if req.close_on_targets:
        cs = [(i, closing(d, r.theta)) for i, r in enumerate(rows) if r.cylinder and r.on_finger]
        least = min((c.least for _, c in cs), default=None)
        fails = [f"target {i}: {w}" for i, c in cs for w in c.failures()]
        fails += [f"target {i}: off the finger" for i, r in enumerate(rows) if r.cylinder and not r.on_finger]
        out["closing.targets"] = Check(not fails, least, ">", 0.0, "N*m", detail={
            "value_is": "the least torque on a joint closing onto a cylinder target, from its start to the wrap",
            "per_target": [{"target": i, **c.to_dict()} for i, c in cs], "failures": fails})
    return out


def verify(req: Requirements, x, with_mu_star: bool = True) -> Verification:
    """Every requirement, met or not, computed afresh. ``ok`` is True iff all hard ones are met.
    ``with_mu_star`` False skips μ* (``mu_star`` None) unless a requirement bounds it (2 phalanges)."""
    try:
        d = req.design(x)
    except SynthError as e:
        return Verification(False, {"buildable": Check(False, message=str(e))})
    rows = [_target_check(req, d, t) for t in req.targets]
    reqs = _force_checks(req, rows, d.torque / d.l1)
    if req.transmission == "linkage":
        reqs["linkage.assembly"] = _assembly_check(req, d)
    reqs |= _closing_checks(req, d, rows)
    iso = max((r.isotropy_error for r in rows), default=0.0) if reqs["contact"].met else math.inf
    exact = iso <= ISO_TOL * d.torque / d.l1
    data = [np.asarray(t.data(), float) for t in req.targets]
    if d.n > 2:
        reqs |= _build_checks(req, d) | _isotropy_check(req, d, iso, exact)
        with np.errstate(all="ignore"):
            b = blocks(req, req.values(np.asarray(x, float)), data, grid=_range(req))
        w = _worst(b, d)
        return Verification(all(c.met for c in reqs.values() if c.hard), reqs, rows, iso, exact,
                            violation=w)
    ej = ejection_report(d, 4001)
    if req.closing_ejection_free:
        reqs["stability.closing_ejection_free"] = Check(ej.closing_ejection_free, ej.equilibrium_curve_max, "<",
                                                        d.l2, "m", detail={"value_is": "max e(theta2) on the phalanx",
                                                                           "required_is": "l2"})
    mu_val, parts = _mu_star(d) if with_mu_star or req.min_mu_star is not None else (None, None)
    if req.min_mu_star is not None:
        reqs["stability.min_mu_star"] = Check(mu_val is not None and mu_val >= req.min_mu_star, mu_val, ">=",
                                              req.min_mu_star)
    reqs |= _build_checks(req, d) | _isotropy_check(req, d, iso, exact)
    with np.errstate(all="ignore"):
        b = blocks(req, req.values(np.asarray(x, float)), data, grid=req.theta2_grid(4001))
    w = _worst(b, d)
    return Verification(all(c.met for c in reqs.values() if c.hard), reqs, rows, iso, exact, mu_val, parts,
                        ej.closing_ejection_free, ej.equilibrium_curve_max, ej.opening_ejection_prevented_by_limit,
                        w, not (with_mu_star or req.min_mu_star is not None))


def _mu_star(d) -> tuple[float | None, dict | None]:
    """(μ*, its parts) of a 2-phalanx design by the default method; (None, None) where it cannot be computed."""
    try:
        mu = mu_star_shares(d)
    except SynthError:
        return None, None
    return mu.mu_star, mu.parts


def complete(req: Requirements, ver: Verification, x) -> Verification:
    """``ver`` with μ* computed, if `verify` skipped it (``with_mu_star`` False), else ``ver`` as it is."""
    if ver.mu_star_pending:
        ver.mu_star, ver.mu_star_parts = _mu_star(req.design(x))
        ver.mu_star_pending = False
    return ver


def _isotropy_check(req: Requirements, d, iso: float, exact: bool) -> dict[str, Check]:
    """objective.isotropy (soft): every force equal at every target, within ISO_TOL · Ta/l1."""
    if req.objective != "isotropy":
        return {}
    what = "max |f1 - f2| over the targets" if d.n == 2 else "max over the targets of max f - min f"
    return {"objective.isotropy": Check(exact, iso, "<=", ISO_TOL * d.torque / d.l1, "N", hard=False,
                                        detail={"value_is": what})}


def _worst(b, d) -> Violation:
    """The worst violation of any hard margin of the design d (NaN margins, where there is no design, ignored)."""
    short = {k: float(np.fmax(0.0, -_flat(ms)).max(initial=0.0)) for k, ms in b.hard.items()}
    name = max(short, key=short.get, default=None)
    if name is None or short[name] == 0:
        return Violation(None, 0.0, "", 0.0)
    unit = _SI.get(name, "")
    what = "" if unit else _PLAIN.get(name, "a plain number")
    return Violation(name, short[name] * _scale(unit, d), unit, short[name], what)


def _scale(unit: str, d) -> float:
    """One solver unit of a margin in ``unit`` (synthesis.blocks): Ta/l1 of force, l1 of length, Ta of torque."""
    return {"N": d.torque / d.l1, "m": d.l1, "N*m": d.torque}.get(unit, 1.0)


def box_violation(checks: dict, d) -> Violation | None:
    """The worst shortfall among the failed robust.* checks of `worst_case_checks` for the design d, scaled as
    `_worst`'s margins (None: every one is met)."""
    worst = None
    for name, c in checks.items():
        if c.met or c.value is None or c.required is None or c.comparison not in (">=", ">", "<=", "<"):
            continue
        short = c.required - c.value if c.comparison in (">=", ">") else c.value - c.required
        what = "" if c.unit else c.detail.get("value_is", "a plain number")
        v = Violation(name, short, c.unit, short / _scale(c.unit, d), what)
        if worst is None or v.scaled > worst.scaled:
            worst = v
    return worst


def _flat(ms) -> np.ndarray:
    """A block's margins as one array: numbers, or numbers and arrays (a cascade's margins over its range grid)."""
    try:
        return np.asarray(ms, float).ravel()
    except ValueError:  # ragged
        return np.concatenate([np.ravel(np.asarray(m, float)) for m in ms])


def _range(req: Requirements) -> np.ndarray:
    """The joint configurations where an n-phalanx design's four-bars must close: about RANGE_CHECK of its range."""
    return range_grid(req.joint_limits, RANGE_CHECK) if req.transmission == "linkage" else np.zeros((0, req.n))


def _assembly_check(req: Requirements, d) -> Check:
    """linkage.assembly: a 2-phalanx four-bar closes over the whole θ2 range (the length it cannot reach, rad); an
    n-phalanx cascade closes at about RANGE_CHECK configurations of its joint range (the least sin²δ there)."""
    if d.n == 2:
        gap = _uncovered(d, req)
        return Check(gap <= 1e-9, gap, "<=", 0.0, "rad", message=None if gap <= 1e-9 else "part of the range cannot be "
                     "reached")
    low = float(d.transmission.closure_margin(d.finger, _range(req)).min())
    return Check(low > 0, low, ">", 0.0, "", detail={"value_is": "the least sin^2(delta) of every stage over the "
                                                     f"joint range ({len(_range(req))} configurations)"})


def worst_case_checks(req: Requirements, x) -> dict:
    """Every hard requirement of `req` over its tolerance box at the design x: name "robust.<req>" →
    Check with the worst value (corners, then IPOPT, as `robust`)."""
    tol = Toleranced(req.design(x), req.targets, req.tolerances)
    C = tol.corners() if len(tol.names) <= CORNERS_MAX else None
    Cv = tol.evaluate(C) if C is not None else None
    worst = {k: worst_of(tol, k, None, C, Cv) for k in tol.names_q() if not k.startswith("f1-f2")}
    forces = [w for k, w in worst.items() if k.startswith(("f1[", "f2["))]
    how = lambda ws: sorted({w.lo_method for w in ws} | {w.hi_method for w in ws})  # noqa: E731
    out = {}
    if forces:
        out |= force_checks(req, min(w.lo for w in forces), max(w.hi for w in forces),
                            tol.design.torque / tol.design.l1, "robust.", {"method": how(forces)})
    if req.closing_ejection_free:
        w = worst["closing_ejection_margin"]
        out["robust.stability.closing_ejection_free"] = Check(bool(w.lo >= 0), w.lo, ">=", 0.0, "",
                                                              detail={"value_is": "closing_ejection_margin",
                                                                      "method": [w.lo_method]})
    if req.min_mu_star is not None and C is not None:
        low = corner_mu_star(tol, C)
        out["robust.stability.min_mu_star"] = Check(
            bool(low >= req.min_mu_star), low, ">=", req.min_mu_star, "",
            detail={"method": ["corners (circle quadrature)"], "certified": False,
                    "value_is": "the least mu* at the nominal design and the corners of the box (mu* is only "
                                "piecewise smooth: its minimum may lie inside the box)"})
    if "assembly_margin" in worst:
        w = worst["assembly_margin"]
        out["robust.linkage.assembly"] = Check(bool(w.lo >= 0), w.lo, ">=", 0.0, "",
                                               detail={"value_is": "assembly_margin (sin^2 of the loop angle)",
                                                       "method": [w.lo_method]})
    return out
