"""What `synth simulate` finds, as typed results (SI); no MuJoCo needed to read them.

:class:`Simulation` holds a :class:`ContactSim` per contact (probes against eq. 2), a :class:`FateMap` of seeded
starts of the grasp-state plane against μ*'s fate map, and a :class:`GraspSim` per cylinder (the closing run
against the closed form). ``to_dict()`` gives the JSON of `synth simulate --json`; ``failures()`` the messages
for each contradiction of the analysis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

FORCE_TOL = 1e-4  # relative force difference that counts as agreement
GRASP_LENGTH_TOL, GRASP_ANGLE_TOL, GRASP_FORCE_TOL = 5e-4, math.radians(0.5), 1e-3  # m, rad, relative
FATE_AIM = 0.98  # share of fate starts that must agree where the paper's rules hold

LeftReason = Literal["rigid_at_limit", "pulls_at_equilibrium"]  # why a rest would need a pulling contact
RIGID_AT_LIMIT, PULLS_AT_EQUILIBRIUM = get_args(LeftReason)
LEFT_REASONS = {
    RIGID_AT_LIMIT: "at a joint limit the finger is one rigid body, and Ta = (k2 + l1 cos theta2) f2 about O "
                    "needs f2 <= 0 where k2 + l1 cos theta2 <= 0: the finger turns away from the object",
    PULLS_AT_EQUILIBRIUM: "on the equilibrium curve f1 = 0, eq. (2) gives f2 = (-R Ta + T2)/k2 <= 0: the "
                          "transmission and spring open the distal joint, so only a pulling contact holds it",
}
GraspOutcome = Literal["two_contacts", "distal_only", "proximal_only", "ejected", "missed"]
TWO_CONTACTS, DISTAL_ONLY, PROXIMAL_ONLY, EJECTED, MISSED = get_args(GraspOutcome)
GRASP_OUTCOMES = {
    TWO_CONTACTS: "both phalanges hold the object",
    DISTAL_ONLY: "only the distal phalanx touches the object at rest (the proximal contact was lost or never made)",
    PROXIMAL_ONLY: "only the proximal phalanx touches the object at rest",
    EJECTED: "the finger touched the object, lost it and closed past it",
    MISSED: "the finger closed without touching the object",
}


def relative_difference(sim: float, ref: float, scale: float) -> float:
    """|sim − ref| / max(|ref|, 0.01 scale): relative, but not blown up by a reference near 0 [N/N]."""
    return abs(sim - ref) / max(abs(ref), 0.01 * scale)


@dataclass(frozen=True)
class ContactSim:
    """One contact situation (k1, k2 [m], θ2 [rad]) driven with Ta against probes: the settled forces [N]
    beside eq. (2)'s. Where eq. (2) gives both forces > 0 the contact ``holds`` and the relative differences
    are compared with FORCE_TOL; elsewhere the phalanges in ``opens`` must come away (``gap`` [m] > 0)."""

    k1: float
    k2: float
    theta2: float
    f1: float
    f2: float
    f1_sim: float
    f2_sim: float
    residual_speed: float  #: largest joint speed at the end [rad/s or m/s]
    holds: bool
    agrees: bool
    rel_diff_f1: float | None = None
    rel_diff_f2: float | None = None
    opens: tuple[str, ...] = ()  #: "proximal", "distal"
    gap: dict[str, float] = field(default_factory=dict)  #: phalanx → gap to its probe [m]

    @property
    def rel_diff(self) -> float | None:
        """The larger relative force difference against eq. (2) where the contact holds, else None."""
        return None if not self.holds else max(self.rel_diff_f1, self.rel_diff_f2)

    def to_dict(self) -> dict:
        """The JSON of one contact check (SI): eq. (2)'s and the settled forces, then the relative differences if it
        holds, else the phalanges that open and their gaps."""
        out = {k: getattr(self, k) for k in ("k1", "k2", "theta2", "f1", "f2", "f1_sim", "f2_sim", "residual_speed")}
        if self.holds:
            return out | {"holds": True, "rel_diff_f1": self.rel_diff_f1, "rel_diff_f2": self.rel_diff_f2,
                          "agrees": self.agrees}
        return out | {"holds": False, "opens": list(self.opens), "gap": dict(self.gap), "agrees": self.agrees}


@dataclass(frozen=True)
class Disagreement:
    """A fate start (k2 [m], θ2 [rad]) where the simulation's fate is not the analysis's."""

    k2: float
    theta2: float
    analysis: str
    simulation: str
    reason: str | None  #: a LeftReason when the object left a rest the rules count stable


@dataclass(frozen=True)
class FateMap:
    """Seeded starts of the grasp-state plane, each simulated with the distal contact held, against the fate
    map of the analysis. Starts within one cell of a fate boundary are set apart (``boundary_starts``)."""

    starts: int
    seed: int
    fate_map_resolution: int  #: k2 cells of the analysis's grid
    boundary_starts: int
    compared: int  #: starts away from a boundary
    agreeing: int
    physics_differs: dict[str, int]  #: LeftReason → starts stable by the paper's rule that the object leaves
    boundary_agreement: float | None
    confusion: dict[str, dict[str, int]]  #: analysis fate → simulated fate → starts (boundary ones excluded)
    fates: tuple[str, ...]  #: the fate names, in the confusion table's order
    settings: dict[str, float]  #: damping_ratio, mass_scale, timestep [s], t_max_s [s]
    disagreements: tuple[Disagreement, ...]
    wall_time_s: float = 0.0

    @property
    def agreement(self) -> float | None:
        """Share of the compared starts (away from a boundary) whose simulated fate is the analysis's; None if none
        was compared."""
        return self.agreeing / self.compared if self.compared else None

    @property
    def agreement_rules_hold(self) -> float | None:
        """Agreement counting the starts where a named physical assumption of the rules fails."""
        return (self.agreeing + sum(self.physics_differs.values())) / self.compared if self.compared else None

    def to_dict(self) -> dict:
        """The JSON 'fates' block of `synth simulate --json` (SI)."""
        return {"starts": self.starts, "seed": self.seed, "fate_map_resolution": self.fate_map_resolution,
                "boundary_starts": self.boundary_starts, "compared": self.compared, "agreeing": self.agreeing,
                "agreement": self.agreement,
                "physics_differs": {r: {"starts": c, "reason": LEFT_REASONS[r]} for r, c in self.physics_differs.items()},
                "rigid_at_limit_leaves": self.physics_differs.get(RIGID_AT_LIMIT, 0),
                "agreement_rules_hold": self.agreement_rules_hold, "boundary_agreement": self.boundary_agreement,
                "confusion": {a: dict(row) for a, row in self.confusion.items()}, "fates": list(self.fates),
                "settings": dict(self.settings), "disagreements": [vars(d).copy() for d in self.disagreements],
                "wall_time_s": self.wall_time_s}


@dataclass(frozen=True)
class Config:
    """A two-contact configuration: k1, k2 [m], θ2 [rad] and the forces f1, f2 [N] there."""

    k1: float
    k2: float
    theta2: float
    f1: float
    f2: float


@dataclass(frozen=True)
class GraspSim:
    """The open finger closed on one cylinder (diameter [m], center [m]) until it rests: where and how it
    rests, beside the closed form (both phalanges tangent) and eq. (2)."""

    diameter: float
    center: tuple[float, float]
    events: tuple[tuple[float, str, str], ...]  #: (time [s], phalanx, "touch" | "release")
    rest: Config  #: the simulated rest (forces simulated)
    outcome: GraspOutcome
    time_s: float  #: simulated time to rest [s]
    closed_form: Config
    expected_outcome: GraspOutcome | None  #: two_contacts where eq. (2) holds the grasp, else None
    agrees: bool
    f1_analysis: float | None = None  #: eq. (2) at the simulated rest [N] (two_contacts only)
    f2_analysis: float | None = None
    reason: str | None = None  #: the analysis's reason for a run that ends otherwise

    @property
    def contact_order(self) -> tuple[str, ...]:
        """The phalanges in the order they first touched the object."""
        return tuple(dict.fromkeys(ph for _, ph, kind in self.events if kind == "touch"))

    @property
    def rel_diff(self) -> tuple[float, float] | None:
        """Relative differences (f1, f2) of the simulated rest forces from eq. (2) at the rest
        (``relative_difference`` with scale |f1| + |f2| of eq. 2); None without eq. (2)'s forces (not
        two_contacts)."""
        if self.f1_analysis is None:
            return None
        scale = abs(self.f1_analysis) + abs(self.f2_analysis)
        return (relative_difference(self.rest.f1, self.f1_analysis, scale),
                relative_difference(self.rest.f2, self.f2_analysis, scale))

    @property
    def config_error(self) -> dict[str, float]:
        """|rest − closed form| of k1, k2 [m] and θ2 [rad]."""
        return {k: abs(getattr(self.rest, k) - getattr(self.closed_form, k)) for k in ("k1", "k2", "theta2")}

    def to_dict(self) -> dict:
        """The JSON of one grasp run in `synth simulate --json` (SI)."""
        out = {"object": {"diameter": self.diameter, "center": list(self.center)},
               "contact_order": list(self.contact_order),
               "events": [{"time_s": t, "phalanx": ph, "event": kind} for t, ph, kind in self.events],
               "k1": self.rest.k1, "k2": self.rest.k2, "theta2": self.rest.theta2, "f1": self.rest.f1,
               "f2": self.rest.f2, "outcome": self.outcome, "time_s": self.time_s,
               "outcome_meaning": GRASP_OUTCOMES[self.outcome], "closed_form": vars(self.closed_form).copy(),
               "expected_outcome": self.expected_outcome}
        if self.outcome == TWO_CONTACTS:
            d1, d2 = self.rel_diff
            out |= {"f1_analysis": self.f1_analysis, "f2_analysis": self.f2_analysis, "rel_diff_f1": d1,
                    "rel_diff_f2": d2, "config_error": self.config_error}
        else:
            out |= {"f1_analysis": None, "f2_analysis": None, "reason": self.reason}
        return out | {"agrees": self.agrees}


@dataclass(frozen=True)
class Simulation:
    """`synth simulate`: MuJoCo against the analysis (the ``sim`` extra runs it; reading needs nothing)."""

    version: str  #: MuJoCo's
    timestep: float  #: of the force checks [s]
    integrator: str
    settle_time_s: float  #: ramp and hold of each force check [s]
    probe_radius: float  #: [m]
    contacts: tuple[ContactSim, ...]
    fates: FateMap | None = None
    grasps: tuple[GraspSim, ...] | None = None  #: None unless the grasp runs were asked for
    wall_time_s: float = 0.0
    video: str | None = None  #: the path of the video written, if any

    @property
    def worst_rel_diff(self) -> float | None:
        """Worst relative contact-force difference against eq. (2), over the contacts that hold."""
        return max((c.rel_diff for c in self.contacts if c.holds), default=None)

    @property
    def fate_agreement(self) -> float | None:
        """The fate map's ``agreement_rules_hold`` (the starts where a named physical assumption fails counted as
        agreeing); None without a fate map."""
        return None if self.fates is None else self.fates.agreement_rules_hold

    @property
    def grasp_outcomes(self) -> tuple[str, ...]:
        """Each grasp run's outcome, in order (empty without grasp runs)."""
        return tuple(g.outcome for g in self.grasps or ())

    def failures(self, fate_aim: float = FATE_AIM) -> tuple[str, ...]:
        """One message per contact, fate map or grasp where the simulation contradicts the analysis."""
        msgs = []
        for i, r in enumerate(self.contacts):
            if r.agrees:
                continue
            if r.holds:
                msgs.append(f"contacts[{i}]: simulated f1 = {r.f1_sim:.6g} N, f2 = {r.f2_sim:.6g} N against eq. (2)'s "
                            f"{r.f1:.6g} N, {r.f2:.6g} N (relative difference {r.rel_diff:.2g} > {FORCE_TOL:g})")
            else:
                msgs.append(f"contacts[{i}]: eq. (2) gives a force <= 0 on the {' and '.join(r.opens)} phalanx, but "
                            f"the simulated contact did not open (gap {r.gap})")
        f = self.fates
        if f and f.agreement_rules_hold is not None and f.agreement_rules_hold < fate_aim:
            msgs.append(f"fates: {100 * f.agreement_rules_hold:.1f} % of {f.compared} starts agree with the fate map "
                        f"(mu*), counting {sum(f.physics_differs.values())} where a named physical assumption fails "
                        f"(aim {100 * fate_aim:g} %)")
        for i, g in enumerate(self.grasps or ()):
            if g.agrees:
                continue
            r, c = g.rest, g.closed_form
            if g.outcome == TWO_CONTACTS:
                e = g.config_error
                msgs.append(f"grasps[{i}]: the finger rests with k1 = {1e3 * r.k1:.4g} mm, k2 = {1e3 * r.k2:.4g} mm, "
                            f"theta2 = {math.degrees(r.theta2):.4g} deg and f1 = {r.f1:.5g} N, f2 = {r.f2:.5g} N; "
                            f"the closed form is off by {1e3 * max(e['k1'], e['k2']):.3g} mm, "
                            f"{math.degrees(e['theta2']):.3g} deg and eq. (2) by {max(g.rel_diff):.2g} "
                            "(tolerances 0.5 mm, 0.5 deg, 1e-3)")
            else:
                msgs.append(f"grasps[{i}]: the closing run ends '{g.outcome}' ({GRASP_OUTCOMES[g.outcome]}), but eq. "
                            f"(2) gives f1 = {c.f1:.4g} N, f2 = {c.f2:.4g} N > 0 where both phalanges touch, and "
                            "nothing in the analysis explains it")
        return tuple(msgs)

    @property
    def agrees(self) -> bool:
        """Nothing the simulation found contradicts the analysis."""
        return not self.failures()

    def to_dict(self) -> dict:
        """The JSON of `synth simulate --json` (SI)."""
        out = {"engine": "mujoco", "version": self.version, "timestep": self.timestep, "integrator": self.integrator,
               "settle_time_s": self.settle_time_s, "force_tolerance": FORCE_TOL, "probe_radius": self.probe_radius,
               "contacts": [c.to_dict() for c in self.contacts], "worst_rel_diff": self.worst_rel_diff}
        if self.fates is not None:
            out["fates"] = self.fates.to_dict()
        if self.grasps is not None:
            out["grasps"] = [g.to_dict() for g in self.grasps]
            out["grasp_tolerances"] = {"length": GRASP_LENGTH_TOL, "angle": GRASP_ANGLE_TOL, "force": GRASP_FORCE_TOL}
        out["wall_time_s"] = self.wall_time_s
        if self.video:
            out["video"] = self.video
        return out | {"agrees": self.agrees}
