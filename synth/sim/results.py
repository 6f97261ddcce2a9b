"""What `synth simulate` finds, as typed results (SI); no MuJoCo needed to read them.

`Simulation` holds a `ContactSim` per contact (a probe per phalanx against the model's forces
f = J⁻ᵀ τ, eq. (2) for two phalanges), a `FateMap` of seeded starts of the grasp-state plane (the distal
pair's for n ≥ 3) against μ*'s fate map, and a `GraspSim` per cylinder (the closing run against the
closed-form wrap). ``to_dict()`` gives the JSON of `synth simulate --json`: the paper's names (k1, f1, …) for two
phalanges, lists (k, forces, …) for n; ``failures()`` the messages for each contradiction of the analysis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

from ..exports.mjcf import Names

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


def _named(symbol: str, values, fmt: str, unit: str, first: int = 1) -> str:
    """``f1 = 1.2 N, f2 = 3.4 N``: each value with its symbol and index (from ``first``)."""
    return ", ".join(f"{symbol}{i} = {format(v, fmt)}{unit}" for i, v in enumerate(values, first))


def _model(n: int) -> str:
    """What the simulation is compared with, as the messages name it."""
    return "eq. (2)" if Names(n).paper else "the model"


@dataclass(frozen=True)
class ContactSim:
    """One contact situation (k (n,) [m], θ (n,) [rad]) driven with Ta against a probe per phalanx: the settled forces
    [N] beside the model's f = J⁻ᵀ τ. Where every force of the model is > 0 the contact ``holds`` and each relative
    difference is compared with FORCE_TOL; elsewhere no equilibrium holds every contact, and a phalanx of ``opens``
    must come away from its probe (gap > 0, no force)."""

    k: tuple[float, ...]
    theta: tuple[float, ...]
    forces: tuple[float, ...]  #: the model's [N]
    forces_sim: tuple[float, ...]  #: MuJoCo's, summed per phalanx [N]
    residual_speed: float  #: largest joint speed at the end [rad/s or m/s]
    holds: bool
    agrees: bool
    rel_diffs: tuple[float, ...] | None = None  #: per phalanx, where the contact holds
    opens: tuple[int, ...] = ()  #: phalanges (1-based) whose force of the model is ≤ 0
    gaps: tuple[float, ...] = ()  #: each phalanx's gap to its probe [m]

    @property
    def rel_diff(self) -> float | None:
        """The largest relative force difference against the model where the contact holds, else None."""
        return max(self.rel_diffs) if self.holds else None

    k1 = property(lambda self: self.k[0], doc="k1 [m]")
    k2 = property(lambda self: self.k[1], doc="k2 [m]")
    theta2 = property(lambda self: self.theta[1], doc="θ2 [rad]")
    f1 = property(lambda self: self.forces[0], doc="The model's f1 [N] (eq. 2 for two phalanges).")
    f2 = property(lambda self: self.forces[1], doc="The model's f2 [N].")
    f1_sim = property(lambda self: self.forces_sim[0], doc="MuJoCo's f1 [N].")
    f2_sim = property(lambda self: self.forces_sim[1], doc="MuJoCo's f2 [N].")

    @property
    def gap(self) -> dict[str, float]:
        """Phalanx name → gap to its probe [m], of the phalanges in ``opens``."""
        nm = Names(len(self.k))
        return {nm.phalanx(i): self.gaps[i - 1] for i in self.opens}

    def to_dict(self) -> dict:
        """The JSON of one contact check (SI). Two phalanges: eq. (2)'s and the settled forces, then the relative
        differences if it holds, else the phalanges that open and their gaps. n: k, theta, both forces, the verdict,
        the largest relative difference, the phalanges that must open and every gap."""
        if len(self.k) > 2:
            return {"k": list(self.k), "theta": list(self.theta), "forces": list(self.forces),
                    "forces_sim": list(self.forces_sim), "holds": self.holds, "agrees": self.agrees,
                    "rel_diff": self.rel_diff, "opens": list(self.opens), "gaps": list(self.gaps),
                    "residual_speed": self.residual_speed}
        out = {k: getattr(self, k) for k in ("k1", "k2", "theta2", "f1", "f2", "f1_sim", "f2_sim", "residual_speed")}
        if self.holds:
            return out | {"holds": True, "rel_diff_f1": self.rel_diffs[0], "rel_diff_f2": self.rel_diffs[1],
                          "agrees": self.agrees}
        return out | {"holds": False, "opens": list(self.gap), "gap": self.gap, "agrees": self.agrees}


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
    """The open finger closed on one cylinder (diameter [m], center [m]) until it rests, beside the closed-form wrap
    (every phalanx tangent: k (n,) [m], θ (n,) [rad]) and the model's forces there. The wrap ``holds`` where every
    one of those forces is > 0 and it lies within the joint limits; there the run must rest touching every phalanx
    within GRASP_LENGTH_TOL and GRASP_ANGLE_TOL (of k and θ_2..θ_n), with MuJoCo's forces within GRASP_FORCE_TOL
    (`relative_difference`) of the model's at MuJoCo's own rest. Elsewhere some phalanx must end off the
    object; any other end needs the analysis's ``reason``."""

    diameter: float
    center: tuple[float, float]
    events: tuple[tuple[float, int, str], ...]  #: (time [s], phalanx (1-based), "touch" | "release")
    k: tuple[float, ...]  #: the wrap's [m]
    theta: tuple[float, ...]  #: the wrap's [rad]
    forces: tuple[float, ...]  #: the model's at the wrap [N]
    holds: bool
    touching: tuple[int, ...]  #: phalanges (1-based) touching the object at rest
    k_sim: tuple[float | None, ...]  #: where each touches, from its joint [m] (None: not touching)
    theta_sim: tuple[float, ...]  #: [rad]
    forces_sim: tuple[float, ...]  #: [N]
    forces_at_rest: tuple[float, ...]  #: the model's at MuJoCo's rest (k_sim, θ_sim), where every phalanx touches
    time_s: float  #: simulated time to rest [s]
    residual_speed: float
    agrees: bool
    reason: str | None = None  #: the analysis's reason for a run that ends off the wrap

    @property
    def n(self) -> int:
        """Number of phalanges."""
        return len(self.k)

    @property
    def rel_diff(self) -> tuple[float, ...] | None:
        """Relative differences of MuJoCo's forces from the model's at MuJoCo's rest (``relative_difference`` with
        scale Σ|f|); None unless every phalanx touches."""
        if not self.forces_at_rest:
            return None
        scale = sum(abs(f) for f in self.forces_at_rest)
        return tuple(relative_difference(a, b, scale) for a, b in zip(self.forces_sim, self.forces_at_rest))

    @property
    def config_error(self) -> dict[str, float]:
        """|rest − wrap| of each k_i [m] and θ_2..θ_n [rad] (θ1 follows from k1); the rest must touch everywhere."""
        return ({f"k{i}": abs(a - b) for i, (a, b) in enumerate(zip(self.k_sim, self.k), 1)}
                | {f"theta{i}": abs(a - b) for i, (a, b) in enumerate(zip(self.theta_sim, self.theta), 1) if i > 1})

    # -- two phalanges: the paper's vocabulary ------------------------------------------------------
    @property
    def outcome(self) -> GraspOutcome | None:
        """How a 2-phalanx run ends (GRASP_OUTCOMES); None for n ≥ 3."""
        if self.n > 2:
            return None
        return {(1, 2): TWO_CONTACTS, (2,): DISTAL_ONLY, (1,): PROXIMAL_ONLY}.get(
            self.touching, EJECTED if self.events else MISSED)

    @property
    def contact_order(self) -> tuple[str, ...]:
        """The phalanges' names in the order they first touched the object."""
        nm = Names(self.n)
        return tuple(dict.fromkeys(nm.phalanx(ph) for _, ph, kind in self.events if kind == "touch"))

    @property
    def rest(self) -> Config:
        """The simulated rest of a 2-phalanx run (forces simulated)."""
        return Config(self.k_sim[0], self.k_sim[1], self.theta_sim[1], self.forces_sim[0], self.forces_sim[1])

    @property
    def closed_form(self) -> Config:
        """The wrap of a 2-phalanx finger and eq. (2) there."""
        return Config(self.k[0], self.k[1], self.theta[1], self.forces[0], self.forces[1])

    f1_analysis = property(lambda self: self.forces_at_rest[0] if self.forces_at_rest else None,
                           doc="eq. (2)'s f1 at the simulated rest [N] (two_contacts only).")
    f2_analysis = property(lambda self: self.forces_at_rest[1] if self.forces_at_rest else None,
                           doc="eq. (2)'s f2 at the simulated rest [N] (two_contacts only).")

    def to_dict(self) -> dict:
        """The JSON of one grasp run in `synth simulate --json` (SI)."""
        if self.n > 2:
            return {"diameter": self.diameter, "center": list(self.center), "k": list(self.k),
                    "theta": list(self.theta), "forces": list(self.forces), "holds": self.holds,
                    "touching": list(self.touching), "k_sim": list(self.k_sim), "theta_sim": list(self.theta_sim),
                    "forces_sim": list(self.forces_sim), "forces_at_rest": list(self.forces_at_rest),
                    "time_s": self.time_s, "residual_speed": self.residual_speed, "agrees": self.agrees,
                    "reason": self.reason}
        nm, r = Names(2), self.rest
        out = {"object": {"diameter": self.diameter, "center": list(self.center)},
               "contact_order": list(self.contact_order),
               "events": [{"time_s": t, "phalanx": nm.phalanx(ph), "event": kind} for t, ph, kind in self.events],
               "k1": r.k1, "k2": r.k2, "theta2": r.theta2, "f1": r.f1, "f2": r.f2, "outcome": self.outcome,
               "time_s": self.time_s, "outcome_meaning": GRASP_OUTCOMES[self.outcome],
               "closed_form": vars(self.closed_form).copy(),
               "expected_outcome": TWO_CONTACTS if self.holds else None}
        if self.outcome == TWO_CONTACTS:
            d1, d2 = self.rel_diff
            out |= {"f1_analysis": self.f1_analysis, "f2_analysis": self.f2_analysis, "rel_diff_f1": d1,
                    "rel_diff_f2": d2, "config_error": self.config_error}
        else:
            out |= {"f1_analysis": None, "f2_analysis": None, "reason": self.reason}
        return out | {"agrees": self.agrees}


@dataclass(frozen=True)
class Simulation:
    """`synth simulate`: MuJoCo against the analysis (the ``sim`` extra runs it; reading needs nothing).

    Examples:
        >>> sim = synth.simulate("problems/tendon_objects.toml")
        >>> all(c.agrees for c in sim.contacts)
        True
    """

    version: str  #: MuJoCo's
    timestep: float  #: of the force checks [s]
    integrator: str
    settle_time_s: float  #: ramp and hold of each force check [s]
    probe_radius: float  #: [m]
    contacts: tuple[ContactSim, ...]
    fates: FateMap | None = None  #: the grasp-state plane's (the distal pair's for n ≥ 3)
    grasps: tuple[GraspSim, ...] | None = None  #: None unless the grasp runs were asked for
    wall_time_s: float = 0.0
    video: str | None = None  #: the path of the video written, if any
    phalanges: int = 2  #: n

    @property
    def worst_rel_diff(self) -> float | None:
        """Worst relative contact-force difference against the model, over the contacts that hold."""
        return max((c.rel_diff for c in self.contacts if c.holds), default=None)

    @property
    def fate_agreement(self) -> float | None:
        """The fate map's ``agreement_rules_hold`` (the starts where a named physical assumption fails counted as
        agreeing); None without a fate map."""
        return None if self.fates is None else self.fates.agreement_rules_hold

    @property
    def grasp_outcomes(self) -> tuple[str | None, ...]:
        """Each grasp run's outcome (two phalanges; None for n), in order (empty without grasp runs)."""
        return tuple(g.outcome for g in self.grasps or ())

    def unheld(self, names=None) -> tuple[str, ...]:
        """One message per grasp run that does not end with every phalanx on the object, whatever the analysis
        says of it: the judge of a design that must hold its cylinders. ``names[i]`` names grasp i (default
        "grasps[i]")."""
        out = []
        for i, g in enumerate(self.grasps or ()):
            if len(g.touching) == g.n:
                continue
            ends = f"touching phalanges {', '.join(map(str, g.touching))}" if g.touching else "touching nothing"
            why = f": {g.reason}" if g.reason else ""
            out.append(f"{names[i] if names else f'grasps[{i}]'}: not held in MuJoCo: the closing run ends {ends} "
                       f"after {g.time_s:.3g} s{why}")
        return tuple(out)

    def failures(self, fate_aim: float = FATE_AIM) -> tuple[str, ...]:
        """One message per contact, fate map or grasp where the simulation contradicts the analysis."""
        n, msgs = self.phalanges, []
        model, paper = _model(n), Names(n).paper
        for i, r in enumerate(self.contacts):
            if r.agrees:
                continue
            if r.holds:
                msgs.append(f"contacts[{i}]: simulated {_named('f', r.forces_sim, '.6g', ' N')} against {model}'s "
                            + ", ".join(f"{f:.6g} N" for f in r.forces)
                            + f" (relative difference {r.rel_diff:.2g} > {FORCE_TOL:g})")
            else:
                which = (f"the {' and '.join(r.gap)} phalanx" if paper else
                         f"phalanges {', '.join(map(str, r.opens))}")
                msgs.append(f"contacts[{i}]: {model} gives a force <= 0 on {which}, but the simulated contact did not "
                            f"open (gap {r.gap})")
        f = self.fates
        if f and f.agreement_rules_hold is not None and f.agreement_rules_hold < fate_aim:
            msgs.append(f"fates: {100 * f.agreement_rules_hold:.1f} % of {f.compared} starts agree with the fate map "
                        f"(mu*), counting {sum(f.physics_differs.values())} where a named physical assumption fails "
                        f"(aim {100 * fate_aim:g} %)")
        for i, g in enumerate(self.grasps or ()):
            if g.agrees:
                continue
            if g.reason and "still moving" in g.reason:
                msgs.append(f"grasps[{i}]: {g.reason}")
                continue
            if g.forces_at_rest:  # every phalanx touches at rest
                e = g.config_error
                k_off = max(v for name, v in e.items() if name.startswith("k"))
                th_off = max(v for name, v in e.items() if name.startswith("theta"))
                msgs.append(f"grasps[{i}]: the finger rests with {_named('k', [1e3 * k for k in g.k_sim], '.4g', ' mm')}, "
                            f"{_named('theta', [math.degrees(t) for t in g.theta_sim[1:]], '.4g', ' deg', 2)} and "
                            f"{_named('f', g.forces_sim, '.5g', ' N')}; the closed form is off by {1e3 * k_off:.3g} mm, "
                            f"{math.degrees(th_off):.3g} deg and {model} by {max(g.rel_diff):.2g} "
                            "(tolerances 0.5 mm, 0.5 deg, 1e-3)")
            else:
                ends = (f"'{g.outcome}' ({GRASP_OUTCOMES[g.outcome]})" if paper else
                        f"touching phalanges {', '.join(map(str, g.touching)) or 'none'}")
                msgs.append(f"grasps[{i}]: the closing run ends {ends}, but {model} gives "
                            f"{_named('f', g.forces, '.4g', ' N')} > 0 where "
                            f"{'both phalanges touch' if paper else 'every phalanx touches'}, and nothing in the "
                            "analysis explains it")
        return tuple(msgs)

    @property
    def agrees(self) -> bool:
        """Nothing the simulation found contradicts the analysis."""
        return not self.failures()

    def to_dict(self) -> dict:
        """The JSON of `synth simulate --json` (SI), one schema for any n; the fates of n ≥ 3 phalanges are the
        distal pair's, under ``distal_pair_fates``."""
        out = {"engine": "mujoco", "version": self.version, "timestep": self.timestep, "integrator": self.integrator,
               "settle_time_s": self.settle_time_s, "force_tolerance": FORCE_TOL, "probe_radius": self.probe_radius,
               "contacts": [c.to_dict() for c in self.contacts], "worst_rel_diff": self.worst_rel_diff}
        if self.fates is not None:
            out["fates" if self.phalanges == 2 else "distal_pair_fates"] = self.fates.to_dict()
        if self.grasps is not None:
            out["grasps"] = [g.to_dict() for g in self.grasps]
            out["grasp_tolerances"] = {"length": GRASP_LENGTH_TOL, "angle": GRASP_ANGLE_TOL, "force": GRASP_FORCE_TOL}
        out["wall_time_s"] = self.wall_time_s
        if self.video:
            out["video"] = self.video
        return out | {"agrees": self.agrees}
