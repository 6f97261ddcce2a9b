"""What the paper can say about one design, as a typed result: contact forces (eq. 2), κ (eq. 14),
the equilibrium curve and ejection (eqs. 19-20), μ* (eqs. 17-18). SI units throughout.

:func:`analyze_design` computes it; :meth:`Analysis.to_dict` is the JSON of `synth analyze --json`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.design import Design
from ..model.finger import in_arcs
from ..model.parameters import design_dict
from .ejection import ejection_report
from .interference import LINK_NAMES, RULE, Clearance, clearance, transmission_range
from .isotropy import Box, kappa, kappa_stats, sensitivity
from .stability import DEFAULT_RESOLUTION, GraspStatePlane, grasp_state_plane, mu_star_shares


@dataclass(frozen=True)
class ContactResult:
    """One contact situation and its forces."""

    k1: float  #: proximal contact distance from O [m]
    k2: float  #: distal contact distance from O1 [m]
    theta2: float  #: distal joint angle [rad]
    f1: float  #: proximal contact force, eq. (2) [N] (> 0 pushes on the object)
    f2: float  #: distal contact force, eq. (2) [N]
    kappa: float | None  #: |f2 − f1| / f2, eq. (14) (None where f2 ≤ 0)
    sensitivity: float  #: ∂(f1/f2)/∂(−R), eq. (13)

    @property
    def f1_minus_f2(self) -> float:
        """Isotropy error f1 − f2 [N]."""
        return self.f1 - self.f2

    def to_dict(self) -> dict:
        """The JSON of one contact situation (SI): k1, k2 [m], θ2 [rad], f1, f2 and f1 − f2 [N], κ and the
        sensitivity."""
        return {"k1": self.k1, "k2": self.k2, "theta2": self.theta2, "f1": self.f1, "f2": self.f2,
                "f1_minus_f2": self.f1_minus_f2, "kappa": self.kappa, "sensitivity": self.sensitivity}


@dataclass(frozen=True)
class KappaResult:
    """κ statistics (eq. 14) over a box of contact situations, as the paper reports them in eq. (16)."""

    max: float | None  #: largest κ where both forces are positive (None: nowhere in the box)
    min: float | None  #: smallest κ
    mean: float | None  #: mean κ
    negative_force_fraction: float  #: fraction of the box with f1 ≤ 0 or f2 ≤ 0
    tolerance: float  #: the band |f1/f2 − 1| ≤ tolerance
    tolerance_band_fraction: float  #: fraction of the box within that band
    box: Box  #: the box (k1, k2 [m], θ2 [rad] ranges, points per axis)

    def to_dict(self) -> dict:
        """The JSON 'kappa' block of `synth analyze --json`: the κ statistics and the box (k1, k2 [m] and θ2 [rad]
        ranges, points per axis)."""
        return {"max": self.max, "min": self.min, "mean": self.mean,
                "negative_force_fraction": self.negative_force_fraction, "tolerance": self.tolerance,
                "tolerance_band_fraction": self.tolerance_band_fraction,
                "box": {"k1": list(self.box.k1), "k2": list(self.box.k2), "theta2": list(self.box.theta2),
                        "points": self.box.n}}


def _arcs(arcs):
    return None if arcs is None else tuple((float(a), float(b)) for a, b in arcs)


@dataclass(frozen=True)
class Analysis:
    """Everything `synth analyze` reports about one design (SI)."""

    design: Design
    allowed_theta2: tuple | None  #: θ2 arcs [rad] the finger reaches (None: the full circle)
    assemblable_theta2: tuple | None  #: linkage: arcs [rad] where the four-bar closes (None: everywhere)
    mu_star: float  #: stable fraction of the grasp-state plane W (eq. 17)
    mu_star_closing_ejection: float  #: fraction of W ejected while closing
    mu_star_opening_ejection: float  #: fraction of W ejected while opening
    mu_star_never_settles: float  #: fraction of W that never settles
    mu_star_resolution: int  #: k2 cells of the grasp-state picture (μ* and its parts come from the circles)
    closing_ejection_free: bool  #: f1 ≥ 0 at the fingertip over the whole range (max e(θ2) < l2)
    equilibrium_curve_max: float | None  #: max e(θ2) [m] (None: f1 never vanishes on the phalanx)
    equilibrium_curve_max_theta2: float | None  #: θ2 [rad] of that maximum
    opening_ejection_prevented_by_limit: bool  #: θ2_min ≥ 0 (the paper's rule)
    kappa: KappaResult | None  #: κ over the box, if one was given
    contacts: tuple[ContactResult, ...]  #: each contact situation asked for
    transmission_angle: tuple[float, float] | None = None  #: four-bar: (min, max) γ at B over the range [rad]
    actuator_force: float | None = None  #: tendon tension Ta/r1, or the force at a four-bar's crank pin Ta/a [N]
    clearance: Clearance | None = None  #: links to the palm and objects [m] (None: neither in the file)
    plane: GraspStatePlane | None = field(default=None, repr=False, compare=False)  #: the grasp-state picture (Fig. 6), on the grid

    @property
    def warnings(self) -> tuple[str, ...]:
        """What a designer should not miss, one sentence each: ejection, forces ≤ 0 at a contact, the κ box."""
        out = []
        if not self.closing_ejection_free:
            out.append(f"not free of closing-ejection: f1 < 0 at the fingertip where the equilibrium curve reaches "
                       f"{1e3 * self.equilibrium_curve_max:.4g} mm > l2 = {1e3 * self.design.l2:.4g} mm")
        elif self.mu_star_closing_ejection > 0:
            out.append(f"the fingertip test (eq. 19, max e(theta2) < l2) passes, but mu*'s trajectories end "
                       f"{100 * self.mu_star_closing_ejection:.1f} % of the grasp-state plane in closing-ejection "
                       "(see the grasp-state plane)")
        if not self.opening_ejection_prevented_by_limit and self.mu_star_opening_ejection > 0:
            out.append(f"{100 * self.mu_star_opening_ejection:.1f} % of the grasp-state plane ends in opening-ejection; "
                       "a lower joint limit theta2_min >= 0 prevents it")
        zero = 1e-9 * self.design.torque / self.design.l1  # [N]: round-off of eq. (2)
        for i, c in enumerate(self.contacts):
            low = [(n, f) for n, f in (("f1", c.f1), ("f2", c.f2)) if f <= zero]
            if any(f < -zero for _, f in low):
                out.append(f"contact {i}: {' and '.join(n for n, f in low if f < -zero)} < 0 (f1 = {c.f1:.4g} N, "
                           f"f2 = {c.f2:.4g} N): that phalanx leaves the object, so the grasp cannot hold there")
            elif low:
                out.append(f"contact {i}: {' and '.join(n for n, _ in low)} = 0 within round-off: that phalanx "
                           "carries no load there (f1 = 0 is the equilibrium curve)")
            elif min(c.f1, c.f2) < 0.01 * max(c.f1, c.f2):
                n = "f1" if c.f1 < c.f2 else "f2"
                out.append(f"contact {i}: {n} = {min(c.f1, c.f2):.3g} N is under 1 % of the other force: that "
                           "phalanx barely presses on the object")
        c = self.clearance
        if c is not None and c.palm is not None and c.palm < 0:
            out.append(f"the {LINK_NAMES[c.palm_link]} goes {-1e3 * c.palm:.3g} mm below the palm line (into the "
                       "palm) over the closing range")
        for i, (d, link) in enumerate(zip(c.objects if c else (), c.object_links if c else ())):
            if d is not None and d < 0:
                out.append(f"object {i}: the {LINK_NAMES[link]} crosses it by {-1e3 * d:.3g} mm when the finger wraps it")
        g = self.transmission_angle
        if g is not None and (g[0] < RULE or g[1] > math.pi - RULE):
            out.append(f"transmission angle {math.degrees(g[0]):.3g}..{math.degrees(g[1]):.3g} deg leaves the usual "
                       f"{math.degrees(RULE):.0f}..{180 - math.degrees(RULE):.0f} deg: near a dead point the "
                       "coupler pushes the output link along itself")
        if self.kappa is None:
            out.append("no kappa statistics: the default box (15) lies where the linkage cannot close; "
                       "give a [kappa_box] within its arcs")
        elif self.kappa.negative_force_fraction > 0:
            out.append(f"some contact force is <= 0 in {100 * self.kappa.negative_force_fraction:.1f} % of the kappa box")
        return tuple(out)

    @property
    def mu_star_parts(self) -> dict[str, float]:
        """μ* and the other fates' fractions of W (they sum to 1)."""
        return {"stable": self.mu_star, "closing_ejection": self.mu_star_closing_ejection,
                "opening_ejection": self.mu_star_opening_ejection, "never_settles": self.mu_star_never_settles}

    def to_dict(self) -> dict:
        """The JSON of `synth analyze --json` (SI)."""
        arc = lambda a: None if a is None else [list(x) for x in a]  # noqa: E731
        return {
            "design": design_dict(self.design),
            "allowed_theta2": arc(self.allowed_theta2),
            **({"assemblable_theta2": arc(self.assemblable_theta2)} if self.design.transmission.kind == "linkage"
               else {}),
            "mu_star": self.mu_star, "mu_star_parts": self.mu_star_parts, "mu_star_resolution": self.mu_star_resolution,
            "closing_ejection_free": self.closing_ejection_free,
            "equilibrium_curve_max": self.equilibrium_curve_max,
            "equilibrium_curve_max_theta2": self.equilibrium_curve_max_theta2,
            "opening_ejection_prevented_by_limit": self.opening_ejection_prevented_by_limit,
            "kappa": None if self.kappa is None else self.kappa.to_dict(),
            "contacts": [c.to_dict() for c in self.contacts],
            "transmission_angle": None if self.transmission_angle is None else
            {"min": self.transmission_angle[0], "max": self.transmission_angle[1]},
            **({"tendon_tension": self.actuator_force} if self.design.transmission.kind == "tendon" else {}),
            "actuator_force": self.actuator_force,
            "clearance": None if self.clearance is None else self.clearance.to_dict(),
            "warnings": list(self.warnings),
        }

    def _repr_markdown_(self) -> str:
        d = self.design
        rows = [f"**{d.transmission.kind} finger**, l1 = {1e3 * d.l1:.4g} mm, l2 = {1e3 * d.l2:.4g} mm, "
                f"Ta = {d.torque:.4g} N·m", "",
                f"- μ* = {self.mu_star:.4f} (closing-ejection {self.mu_star_closing_ejection:.4f}, opening-ejection "
                f"{self.mu_star_opening_ejection:.4f}, never settles {self.mu_star_never_settles:.4f})",
                f"- closing-ejection free: {'yes' if self.closing_ejection_free else 'no'}"]
        if self.contacts:
            rows += ["", "| k1 [mm] | k2 [mm] | θ2 [deg] | f1 [N] | f2 [N] |", "|---|---|---|---|---|"]
            rows += [f"| {1e3 * c.k1:.2f} | {1e3 * c.k2:.2f} | {math.degrees(c.theta2):.2f} | {c.f1:.4g} | {c.f2:.4g} |"
                     for c in self.contacts]
        return "\n".join(rows)


def default_box(d: Design) -> Box | None:
    """Box (15) of the κ statistics, or None where the linkage cannot close on all of it."""
    box = Box.paper(d.l1, d.l2)
    return box if in_arcs(box.axes()[2], d.transmission.arcs(d.l1)).all() else None


def contact_results(d: Design, contacts) -> tuple[ContactResult, ...]:
    """Eq. (2), κ and the sensitivity at each contact situation (objects with k1, k2, theta2)."""
    if not contacts:
        return ()
    k1 = np.array([c.k1 for c in contacts], float)
    k2 = np.array([c.k2 for c in contacts], float)
    th = np.array([c.theta2 for c in contacts], float)
    f1, f2 = d.forces(k1, k2, th)
    sens = sensitivity(k1, k2, d.R(th), d.T2(th), d.torque)
    return tuple(ContactResult(float(k1[i]), float(k2[i]), float(th[i]), float(f1[i]), float(f2[i]),
                               float(kappa(f1[i], f2[i])) if f2[i] > 0 else None, float(sens[i]))
                 for i in range(len(contacts)))


def actuator_force(d: Design) -> float:
    """The force the actuator gives [N]: the tendon's tension Ta/r1, or a four-bar crank's Ta/a at its pin."""
    t = d.transmission
    return d.torque / (t.r1 if t.kind == "tendon" else t.a)


def analyze_design(d: Design, contacts=(), box: Box | None = None, tolerance: float = 0.1,
                   resolution: int = DEFAULT_RESOLUTION, objects=(), palm: float | None = None) -> Analysis:
    """The analysis of design `d` at `contacts`, κ over `box` (None: no κ statistics), and the clearance of its
    links to the cylinders ``objects`` and the palm line y = ``palm`` [m]."""
    mu = mu_star_shares(d)
    ej = ejection_report(d)
    ks = None if box is None else kappa_stats(d, box, tolerance)
    kap = None if ks is None else KappaResult(ks.max, ks.min, ks.mean, ks.negative_force_fraction, ks.tolerance,
                                              ks.tolerance_band_fraction, box)
    return Analysis(d, _arcs(d.allowed_arcs()),
                    _arcs(d.transmission.arcs(d.l1)) if d.transmission.kind == "linkage" else None,
                    mu.mu_star, mu.closing_ejection, mu.opening_ejection, mu.never_settles, resolution,
                    ej.closing_ejection_free, ej.equilibrium_curve_max, ej.equilibrium_curve_max_theta2,
                    ej.opening_ejection_prevented_by_limit, kap, contact_results(d, contacts),
                    transmission_range(d), actuator_force(d), clearance(d, objects, palm),
                    grasp_state_plane(d, resolution))
