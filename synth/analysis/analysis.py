"""What the paper can say about one design of n phalanges, as a typed result: the contact forces (f = J⁻ᵀ τ, eq. 2
for n = 2), isotropy and κ (eq. 14) at each contact and over a box (eqs. 15–16), and the stability of the grasp
(μ*, eqs. 17–18, and the ejection rules, eq. 19) where the paper defines it. SI units throughout.

Stability needs a one-degree-of-freedom path once the proximal contact is lost. A 2-phalanx finger has it; a
finger of n ≥ 3 phalanges has it for its distal pair, the last two phalanges, with phalanges 1..n−2 held in place
by their contacts and the object on phalanx n only (a tendon finger without a spring at joint n−1: then the pair is
a 2-phalanx finger driven by the tendon's tension). Elsewhere ``Analysis.stability`` is None and
``stability_why_not`` says why.

`analyze` computes it; `Analysis.to_dict` is the JSON of `synth analyze --json`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.design import Design, Spring
from ..model.errors import InputError
from ..model.finger import Finger, in_arcs
from ..model.parameters import design_dict
from ..model.transmissions import Tendon
from .closing import Closing, Drive, closing, drive
from .ejection import EjectionReport, ejection_report
from .interference import PULLEY_FLANGE, RULE, Clearance, clearance, transmission_range
from .isotropy import Box, BoxStats, box_stats, force_ratio, force_sensitivity, isotropic_radii, sensitivity
from .stability import DEFAULT_RESOLUTION, GraspStatePlane, grasp_state_plane, mu_star_shares

NOT_COVERED = (
    "mu* and the grasp-state plane of the whole finger (with the object on the distal phalanx only, n - 1 joints "
    "are free: no one-degree-of-freedom path); given instead for the distal pair with phalanges 1..n-2 held "
    "(distal_pair), for tendon fingers without a spring at joint n-1",
    "closing- and opening-ejection rules (paper section 4.2) of the whole finger; given for the distal pair "
    "(e(theta_n) where f_(n-1) = 0)",
    "robust synthesis (synth design with [tolerances]); synth robust gives no mu* of the distal pair",
    "fates (synth simulate --fates) for the distal pair only (on the whole chain, phalanges 1..n-2 fixed); "
    "no --video",
)


@dataclass(frozen=True)
class ContactResult:
    """One contact situation and its forces: contacts k [m], joint angles θ [rad] (θ1 first), forces f [N] (> 0
    pushes on the object; eq. 2 for n = 2)."""

    k: tuple[float, ...]
    theta: tuple[float, ...]
    forces: tuple[float, ...]
    force_sensitivity: tuple[tuple[float, ...], ...]  #: ∂f_i/∂c_j [N], j = 2..n
    sensitivity: float | None = None  #: 2 phalanges: ∂(f1/f2)/∂(−R), eq. (13)
    isotropic_radii: tuple[float, ...] | None = None  #: n ≥ 3 tendon: the radii making this contact isotropic [m]

    @property
    def n(self) -> int:
        return len(self.k)

    @property
    def k1(self) -> float:
        """Proximal contact distance from O [m]."""
        return self.k[0]

    @property
    def k2(self) -> float:
        """Contact distance on phalanx 2 from O1 [m]."""
        return self.k[1]

    @property
    def theta2(self) -> float:
        """Joint 2's angle [rad]."""
        return self.theta[1]

    @property
    def f1(self) -> float:
        """Force on phalanx 1 [N]."""
        return self.forces[0]

    @property
    def f2(self) -> float:
        """Force on phalanx 2 [N]."""
        return self.forces[1]

    @property
    def f1_minus_f2(self) -> float:
        """Isotropy error f1 − f2 [N] (2 phalanges)."""
        return self.f1 - self.f2

    @property
    def isotropy_error(self) -> float:
        """max f − min f [N]."""
        return max(self.forces) - min(self.forces)

    @property
    def kappa(self) -> float | None:
        """κ = (max f − min f)/f_n, eq. (14) for n = 2; None where f_n ≤ 0."""
        return self.isotropy_error / self.forces[-1] if self.forces[-1] > 0 else None

    @property
    def force_ratio(self) -> float:
        """max f / min f (∞ where some force is ≤ 0)."""
        return float(force_ratio(np.array(self.forces)))

    @property
    def loses_contact(self) -> tuple[int, ...]:
        """The phalanges (1-based) whose force is ≤ 0."""
        return tuple(i + 1 for i, f in enumerate(self.forces) if f <= 0)

    def to_dict(self) -> dict:
        """The JSON of one contact situation (SI): for 2 phalanges k1, k2 [m], θ2 [rad], f1, f2 and f1 − f2 [N], κ and
        the sensitivity (eq. 13); for n, the lists k, theta, forces, the isotropy error, κ, the force ratio, the
        phalanges that lose contact, ∂f_i/∂c_j and the isotropic pulley radii."""
        if self.n == 2:
            return {"k1": self.k1, "k2": self.k2, "theta2": self.theta2, "f1": self.f1, "f2": self.f2,
                    "f1_minus_f2": self.f1_minus_f2, "kappa": self.kappa, "sensitivity": self.sensitivity}
        return {"k": list(self.k), "theta": list(self.theta), "forces": list(self.forces),
                "isotropy_error": self.isotropy_error, "kappa": self.kappa, "force_ratio": _num(self.force_ratio),
                "loses_contact": list(self.loses_contact), "sensitivity": [list(r) for r in self.force_sensitivity],
                "isotropic_pulley_radii": None if self.isotropic_radii is None else list(self.isotropic_radii)}


def _num(x: float):
    return float(x) if math.isfinite(x) else None


def box_dict(b: BoxStats, n: int) -> dict:
    """The JSON of the κ statistics: 2 phalanges as eq. (16) (max, min, mean, negative_force_fraction, tolerance,
    tolerance_band_fraction, box), n phalanges with the force ratio and the loss of contact per phalanx; a
    sampled box adds its method, sample size, seed and the 95 % interval of each share."""
    if n == 2:
        out = {"max": b.kappa_max, "min": b.kappa_min, "mean": b.kappa_mean,
               "negative_force_fraction": b.negative_force_fraction, "tolerance": b.tolerance,
               "tolerance_band_fraction": b.tolerance_band_fraction,
               "box": {"k1": list(b.box.k1), "k2": list(b.box.k2), "theta2": list(b.box.theta2), "points": b.box.points}}
    else:
        out = {"points": b.situations, "kappa_max": _num(b.kappa_max) if b.kappa_max is not None else None,
               "kappa_min": b.kappa_min, "kappa_mean": b.kappa_mean, "force_ratio_median": _num(b.ratio_median),
               "all_positive": b.all_positive, "loses_contact": list(b.loses_contact),
               "first_to_lose": list(b.first_to_lose), "closes": b.closes}
    if b.method == "sobol":
        out |= {"method": "scrambled Sobol sample (Joe-Kuo directions, as scipy.stats.qmc.Sobol)", "samples": b.situations, "seed": b.seed,
                "grid_points": b.box.situations, "ci95": {k: list(v) for k, v in b.ci95.items()}}
    return out


@dataclass(frozen=True)
class Stability:
    """μ* (eq. 17) with the shares of the other fates (they sum to 1), the ejection rules of §4.2 and the
    grasp-state plane of a 2-phalanx finger: the finger itself, or (``of`` "distal pair") the last two phalanges of
    an n-phalanx finger held as described in the module docstring."""

    of: str  #: "finger" or "distal pair"
    design: Design  #: the 2-phalanx design they are computed on
    mu_star: float
    closing_ejection: float
    opening_ejection: float
    never_settles: float
    ejection: EjectionReport
    resolution: int = DEFAULT_RESOLUTION  #: k2 cells of the grasp-state picture
    plane: GraspStatePlane | None = field(default=None, repr=False, compare=False)

    @property
    def parts(self) -> dict[str, float]:
        """μ* and the other fates' fractions of W (they sum to 1)."""
        return {"stable": self.mu_star, "closing_ejection": self.closing_ejection,
                "opening_ejection": self.opening_ejection, "never_settles": self.never_settles}

    def pair_dict(self) -> dict:
        """The JSON of the distal pair's stability (SI)."""
        d = self.design
        return {"assumes": "phalanges 1..n-2 held in place (their contacts keep pushing); the object on phalanx n only",
                "proximal_length": d.l1, "distal_length": d.l2, "proximal_pulley_radius": d.transmission.r1,
                "distal_pulley_radius": d.transmission.r2, "actuation_torque": d.torque,
                "theta_limits": None if not d.finger.limited else [d.finger.theta2_min, d.finger.theta2_max],
                "mu_star": self.mu_star, "mu_star_parts": self.parts,
                "closing_ejection_free": self.ejection.closing_ejection_free,
                "equilibrium_curve_max": self.ejection.equilibrium_curve_max,
                "equilibrium_curve_max_theta": self.ejection.equilibrium_curve_max_theta2,
                "opening_ejection_prevented_by_limit": self.ejection.opening_ejection_prevented_by_limit}


def held_phalanges(n: int) -> str:
    """Phalanges 1..n−2, which the distal pair holds, in words."""
    return "phalanx 1" if n == 3 else f"phalanges 1..{n - 2}"


def stability_design(design: Design) -> tuple[Design | None, str]:
    """The 2-phalanx design whose grasp-state plane is this finger's stability (module docstring), or None and why
    there is none."""
    n = design.n
    if n == 2:
        if design.spring.at_base:
            return None, "a spring at joint 1: the proximal phalanx then moves against it when the contact slides"
        return design, ""
    if design.transmission.kind != "tendon":
        return None, "a four-bar cascade: stage n-1's ratio depends on joint n as well"
    if design.spring.stiffness[n - 3] > 0:
        return None, f"a spring at joint {n - 1}: its torque changes along the path"
    r = design.transmission.radii
    lim = design.finger.limits[n - 2]
    finger = Finger(design.finger.lengths[n - 2], design.finger.lengths[n - 1], *(lim or (None, None)))
    spring = Spring(design.spring.stiffness[n - 2], design.spring.neutral_angle[n - 2])
    return Design(finger, Tendon(r[n - 2], r[n - 1]), spring, design.torque * r[n - 2] / r[0]), ""


def stability(design: Design, resolution: int = DEFAULT_RESOLUTION, plane: bool = True) -> tuple[Stability | None, str]:
    """The `Stability` of the finger (its distal pair for n ≥ 3), or None and why it is not defined. μ* by
    the circle quadrature; the grid plane (for pictures) at ``resolution`` k2 cells when ``plane``."""
    d, why = stability_design(design)
    if d is None:
        return None, why
    if not d.finger.limited and d.spring.ks > 0:
        if design.n == 2:  # a 2-phalanx file with a spring and no limits is refused as input
            raise InputError("finger.theta2_min", None,
                             "a spring needs joint limits: T2 = -ks (theta2 - theta2_0) is not periodic",
                             "give theta2_min and theta2_max")
        return None, f"a spring at joint {design.n} needs that joint's limits"
    m = mu_star_shares(d)
    return Stability("finger" if design.n == 2 else "distal pair", d, m.mu_star, m.closing_ejection,
                     m.opening_ejection, m.never_settles, ejection_report(d), resolution,
                     grasp_state_plane(d, resolution) if plane else None), ""


def _arcs(arcs):
    return None if arcs is None else tuple((float(a), float(b)) for a, b in arcs)


@dataclass(frozen=True)
class Analysis:
    """Everything `synth analyze` reports about one design (SI), for any number of phalanges.

    Examples:
        >>> a = synth.analyze("problems/soft_gripper.toml")
        >>> a.to_dict()["mu_star"] == a.mu_star               # the JSON of synth analyze --json
        True
    """

    design: Design
    contacts: tuple[ContactResult, ...]  #: each contact situation asked for
    box: BoxStats | None  #: κ over the box, if one was given
    stability: Stability | None  #: μ* and ejection (the distal pair's for n ≥ 3), None where not defined
    stability_why_not: str = ""  #: why ``stability`` is None
    allowed_theta2: tuple | None = None  #: 2 phalanges: θ2 arcs [rad] the finger reaches (None: the full circle)
    assemblable_theta2: tuple | None = None  #: 2-phalanx linkage: arcs [rad] where the four-bar closes (None: everywhere)
    transmission_angle: tuple[float, float] | None = None  #: 2-phalanx four-bar: (min, max) γ at B over the range [rad]
    actuator_force: float | None = None  #: tendon tension Ta/r1, or the force at a four-bar's crank pin Ta/a [N]
    clearance: Clearance | None = None  #: links to the palm and objects [m] (None: neither in the file)
    drive: Drive | None = None  #: the transmission turns every joint in flexion over the range
    closing: tuple[Closing, ...] = ()  #: per contact: each phalanx closes onto the object in turn

    # -- the 2-phalanx names -----------------------------------------------------------------------
    @property
    def kappa(self) -> BoxStats | None:
        """The κ statistics (eq. 16) over the box."""
        return self.box

    def _st(self, name: str):
        return None if self.stability is None else getattr(self.stability, name)

    mu_star = property(lambda self: self._st("mu_star"), doc="μ* (eq. 17): stable fraction of the grasp-state plane W.")
    mu_star_closing_ejection = property(lambda self: self._st("closing_ejection"), doc="Share of W ejected closing.")
    mu_star_opening_ejection = property(lambda self: self._st("opening_ejection"), doc="Share of W ejected opening.")
    mu_star_never_settles = property(lambda self: self._st("never_settles"), doc="Share of W that never settles.")
    mu_star_resolution = property(lambda self: self._st("resolution"), doc="k2 cells of the grasp-state picture.")
    plane = property(lambda self: self._st("plane"), doc="The grasp-state picture (Fig. 6), on the grid.")

    @property
    def mu_star_parts(self) -> dict[str, float] | None:
        """μ* and the other fates' fractions of W (they sum to 1)."""
        return None if self.stability is None else self.stability.parts

    def _ej(self, name: str):
        return None if self.stability is None else getattr(self.stability.ejection, name)

    closing_ejection_free = property(lambda self: self._ej("closing_ejection_free"),
                                     doc="f1 ≥ 0 at the fingertip over the whole range (max e(θ2) < l2).")
    equilibrium_curve_max = property(lambda self: self._ej("equilibrium_curve_max"),
                                     doc="max e(θ2) [m] (None: f1 never vanishes on the phalanx).")
    equilibrium_curve_max_theta2 = property(lambda self: self._ej("equilibrium_curve_max_theta2"),
                                            doc="θ2 [rad] of that maximum.")
    opening_ejection_prevented_by_limit = property(lambda self: self._ej("opening_ejection_prevented_by_limit"),
                                                   doc="θ2_min ≥ 0 (the paper's rule).")

    def closing_warnings(self) -> list[str]:
        """The drive's and each contact's closing failures, and each part crossing the palm or an object, one
        sentence each (any n)."""
        out = [f"the transmission does not drive its range: {w}" for w in (self.drive.failures() if self.drive else [])]
        for i, c in enumerate(self.closing):
            out += [f"contact {i}: the finger does not close onto it: {w}" for w in c.failures()]
        return out + (self.clearance.failures() if self.clearance is not None else [])

    @property
    def warnings(self) -> tuple[str, ...]:
        """What a designer should not miss, one sentence each: the closing sequence, ejection, forces ≤ 0 at a
        contact, clearance, the transmission angle, the κ box."""
        return self.design_warnings(box=True)

    def design_warnings(self, box: bool = False) -> tuple[str, ...]:
        """`warnings`, with the κ box's only when ``box`` (a design's targets have no box)."""
        if self.design.n > 2:
            g = self.transmission_angle
            rule = [] if g is None or (g[0] >= RULE and g[1] <= math.pi - RULE) else [
                f"transmission angle {math.degrees(g[0]):.3g}..{math.degrees(g[1]):.3g} deg leaves the usual "
                f"{math.degrees(RULE):.0f}..{180 - math.degrees(RULE):.0f} deg in some stage"]
            return tuple(self.closing_warnings() + rule)
        out = self.closing_warnings()
        if not self.closing_ejection_free and self.equilibrium_curve_max is None:  # e.g. r2 = r1: f1 one sign
            out.append("not free of closing-ejection: f1 < 0 at the fingertip, and the equilibrium curve does not "
                       "cross the distal phalanx ((1 + R) Ta = T2 there, e.g. a pulley ratio of 1)")
        elif not self.closing_ejection_free:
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
        g = self.transmission_angle
        if g is not None and (g[0] < RULE or g[1] > math.pi - RULE):
            out.append(f"transmission angle {math.degrees(g[0]):.3g}..{math.degrees(g[1]):.3g} deg leaves the usual "
                       f"{math.degrees(RULE):.0f}..{180 - math.degrees(RULE):.0f} deg: near a dead point the "
                       "coupler pushes the output link along itself")
        if not box or self.stability is None:
            return tuple(out)
        if self.box is None:
            out.append("no kappa statistics: the default box (15) lies where the linkage cannot close; "
                       "give a [kappa_box] within its arcs")
        elif self.box.negative_force_fraction > 0:
            out.append(f"some contact force is <= 0 in {100 * self.box.negative_force_fraction:.1f} % of the kappa box")
        return tuple(out)

    def to_dict(self) -> dict:
        """The JSON of `synth analyze --json` (SI): a 2-phalanx finger's (μ* and ejection of the finger), or an
        n-phalanx finger's (every phalanx force, the box by phalanx, the distal pair, what is not covered)."""
        if self.design.n > 2:
            st = self.stability
            out = {"design": design_dict(self.design), "contacts": [c.to_dict() for c in self.contacts],
                   "transmission_angle": None if self.transmission_angle is None else
                   {"min": self.transmission_angle[0], "max": self.transmission_angle[1]},
                   "actuator_force": self.actuator_force,
                   "clearance": None if self.clearance is None else self.clearance.to_dict(),
                   "drive": None if self.drive is None else self.drive.to_dict(),
                   "closing": [c.to_dict() for c in self.closing], "warnings": list(self.warnings),
                   "not_covered": list(NOT_COVERED),
                   "distal_pair": st.pair_dict() if st is not None else {"not_defined": self.stability_why_not}}
            if self.box is not None:
                out["box"] = box_dict(self.box, self.design.n)
            return out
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
            "kappa": None if self.box is None else box_dict(self.box, 2),
            "contacts": [c.to_dict() for c in self.contacts],
            "transmission_angle": None if self.transmission_angle is None else
            {"min": self.transmission_angle[0], "max": self.transmission_angle[1]},
            **({"tendon_tension": self.actuator_force} if self.design.transmission.kind == "tendon" else {}),
            "actuator_force": self.actuator_force,
            "clearance": None if self.clearance is None else self.clearance.to_dict(),
            "drive": None if self.drive is None else self.drive.to_dict(),
            "closing": [c.to_dict() for c in self.closing],
            "warnings": list(self.warnings),
        }

    def _repr_markdown_(self) -> str:
        d = self.design
        head = f"**{d.n}-phalanx {d.transmission.kind} finger**, lengths " + \
            ", ".join(f"{1e3 * x:.4g}" for x in d.finger.lengths) + f" mm, Ta = {d.torque:.4g} N·m"
        rows = [head, ""]
        if self.stability is not None:
            s = self.stability
            rows.append(f"- μ*{' of the distal pair' if s.of != 'finger' else ''} = {s.mu_star:.4f} (closing-ejection "
                        f"{s.closing_ejection:.4f}, opening-ejection {s.opening_ejection:.4f}, never settles "
                        f"{s.never_settles:.4f})")
            rows.append(f"- closing-ejection free: {'yes' if s.ejection.closing_ejection_free else 'no'}")
        if self.contacts:
            n = d.n
            rows += ["", "| " + " | ".join(f"k{i + 1} [mm]" for i in range(n)) + " | " +
                     " | ".join(f"θ{i + 2} [deg]" for i in range(n - 1)) + " | " +
                     " | ".join(f"f{i + 1} [N]" for i in range(n)) + " |", "|" + "---|" * (3 * n - 1)]
            rows += ["| " + " | ".join(f"{1e3 * x:.2f}" for x in c.k) + " | " +
                     " | ".join(f"{math.degrees(x):.2f}" for x in c.theta[1:]) + " | " +
                     " | ".join(f"{x:.4g}" for x in c.forces) + " |" for c in self.contacts]
        return "\n".join(rows)


def default_box(d: Design) -> Box | None:
    """Box (15) of the κ statistics (with θ1 when a spring at joint 1 needs it), or None where a 2-phalanx linkage
    cannot close on all of it."""
    box = Box.paper(d.finger, None, None, d.spring)
    if d.n == 2 and not in_arcs(box.axes()[2], d.transmission.arcs(d.l1)).all():
        return None
    return box


def contact_results(d: Design, contacts) -> tuple[ContactResult, ...]:
    """The forces and the criteria at each contact situation (`synth.model.finger.Contact`)."""
    if not contacts:
        return ()
    K = np.array([c.k for c in contacts], float)
    TH = np.array([c.theta for c in contacts], float)
    F = d.contact_forces(K, TH)
    sens = [None] * len(contacts)
    if d.n == 2:
        th2 = TH[:, 1]
        sens = sensitivity(K[:, 0], K[:, 1], d.R(th2), d.T2(th2), d.torque)
    out = []
    for i in range(len(contacts)):
        radii = None
        if d.n > 2 and d.transmission.kind == "tendon":
            try:
                radii = isotropic_radii(d.finger, K[i], TH[i], d.transmission.radii[0], d.spring, d.torque)
            except InputError:
                radii = None
        S = force_sensitivity(d, K[i], TH[i])
        out.append(ContactResult(tuple(float(x) for x in K[i]), tuple(float(x) for x in TH[i]),
                                 tuple(float(x) for x in F[i]), tuple(tuple(float(x) for x in r) for r in S),
                                 None if sens[i] is None else float(sens[i]), radii))
    return tuple(out)


def actuator_force(d: Design) -> float:
    """The force the actuator gives [N]: the tendon's tension Ta/r1, or the first four-bar crank's Ta/a at its pin."""
    t = d.transmission
    return d.torque / (t.r1 if t.kind == "tendon" else t.a)


def analyze(d: Design, contacts=(), box: Box | None = None, tolerance: float = 0.1,
            resolution: int = DEFAULT_RESOLUTION, objects=(), palm: float | None = None, plane: bool = True,
            flange: float = PULLEY_FLANGE) -> Analysis:
    """The analysis of design `d` (any n) at `contacts`, κ over `box` (None: no κ statistics), its stability and,
    for 2 phalanges, the range, transmission angle and the clearance of its links to the cylinders ``objects`` and
    the palm line y = ``palm`` [m] (pulleys ``flange`` [m] beyond their radii, as printed); the grasp-state picture
    unless ``plane`` is False."""
    st, why = stability(d, resolution, plane)
    stats = None if box is None else box_stats(d, box, tolerance)
    seq = dict(drive=drive(d), closing=tuple(closing(d, c.theta) for c in contacts),
               clearance=clearance(d, objects, palm, flange))
    if d.n > 2:
        return Analysis(d, contact_results(d, contacts), stats, st, why, transmission_angle=transmission_range(d),
                        actuator_force=actuator_force(d), **seq)
    return Analysis(d, contact_results(d, contacts), stats, st, why, _arcs(d.allowed_arcs()),
                    _arcs(d.transmission.arcs(d.l1)) if d.transmission.kind == "linkage" else None,
                    transmission_range(d), actuator_force(d), **seq)


