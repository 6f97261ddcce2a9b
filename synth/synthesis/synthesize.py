"""Requirements → a checked design: pick the cheapest exact solver, fall back, verify, explain.

Order: closed form (eq. 6, eq. 9) → cvxpy (convex tendon cases) → CasADi/IPOPT NLP. When exact
isotropy is infeasible, the best achievable isotropy is found, the bounds and constraints that
block it are named, and the μ* surrogate picks the most stable design near that isotropy.
Every answer is re-checked by `synth.synthesis.verify.verify`; only a verified design is a success.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..analysis.closing import MIN_TRANSMISSION_ANGLE, closing, drive
from ..analysis.ejection import ejection_report
from ..analysis.interference import clearance
from ..model.design import Design
from ..model.errors import InputError, SynthError
from ..model.finger import Contact, Cylinder, cylinder_wrap
from ..model.parameters import design_dict
from ..model.units import ISOTROPY_ROUND_OFF, SI, clean, fmt, quantity
from .blocks import CLOSE_MARGIN, DISC_MARGIN, FORCE_FLOOR, blocks, pulley_flange
from .precision import Rounding, round_design, tidy
from .requirements import Fixed, Requirements, Tie
from .solvers import SolveResult, closed_form, convex
from .solvers import catalogue as cat
from .solvers.nlp import LAZY_BLOCKS, IpoptSolver, NLPProblem, NLPSpec, ipopt, robust_extra
from .solvers.surrogate import MAX_DIMS, MuStarSurrogate
from .tolerance import Toleranced, corner_mu_star
from .verify import Verification, box_violation, complete, verify, worst_case_checks

DIAGNOSIS = "elastic"  # or "deletion": the straightforward diagnosis, the fast one's oracle (benchmarks/diagnosis.py)
HARD_BLOCKS = ("contact", "forces.min", "forces.max", "linkage.assembly", "stability.closing_ejection_free",
               "stability.min_mu_star", "clearance.objects", "clearance.palm", "build.min_transmission_angle",
               "closing.drive",
               "closing.targets")


@dataclass
class Outcome:
    """The result of `synthesize`: success, the solver's result, the verification, the message and what the
    search tried."""

    success: bool
    result: SolveResult
    verification: Verification
    message: str
    notes: list[str] = field(default_factory=list)
    isotropy: Isotropy | None = None  # how f1 = f2 was met, or why not (isotropy objective)
    attempts: list[SolveResult] = field(default_factory=list)  # every solve, in order
    req: Requirements | None = None  # the requirement set the design is built from (parts chosen)
    catalogue: CatalogueReport | None = None  # design from catalogue parts: the choice beside the continuous optimum
    robust: RobustCost | None = None  # robust synthesis: its isotropy beside the nominal design's
    rounding: Rounding | None = None  # [build] precision: the continuous design beside the rounded one

    def to_dict(self, req: Requirements | None = None) -> dict:
        """The JSON of `synth design` (SI); ``req``: the requirement set asked, when the outcome does not hold one."""
        return outcome_dict(req, self)


@dataclass
class Isotropy:
    """f1 = f2 met exactly, or the best achievable max |f1 − f2| [N], why, and which design was chosen
    (``outcome``: "best_isotropy" or the μ* "fallback", described in ``fallback``)."""

    exact: bool
    best_error: float | None = None
    reason: str = ""
    outcome: str = ""
    fallback: str = ""

    def to_dict(self) -> dict:
        """The JSON 'isotropy' block of `synth design` (SI): ``exact`` alone when f1 = f2 is met, else also the best
        error [N], reason, outcome and fallback."""
        if self.exact:
            return {"exact": True}
        return {"exact": False, "best_error": self.best_error, "unit": "N", "reason": self.reason,
                "outcome": self.outcome, "fallback": self.fallback}


@dataclass
class RobustCost:
    """Robust synthesis against the same requirements without tolerances: max |f1 − f2| [N] of each (None
    when that one failed) and the difference (what robustness costs)."""

    tolerances: str  # e.g. "distal_pulley_radius ±0.15 mm"
    scenarios: int  # corners of the tolerance box
    nominal_success: bool
    nominal_isotropy_error: float | None
    robust_isotropy_error: float | None
    both_isotropy_exact: bool | None = None
    mu_star: str = ""  # how min_mu_star is held over the box, when it is asked for

    @property
    def cost_isotropy_error(self) -> float | None:
        """What robustness costs: robust minus nominal max |f1 − f2| [N]; None when either synthesis failed."""
        if self.nominal_isotropy_error is None or self.robust_isotropy_error is None:
            return None
        return self.robust_isotropy_error - self.nominal_isotropy_error

    def to_dict(self) -> dict:
        """The JSON 'robust' block of `synth design` (SI); the cost and ``both_isotropy_exact`` only when both isotropy
        errors are known."""
        out = {"tolerances": self.tolerances, "scenarios": self.scenarios,
               **({"mu_star": self.mu_star} if self.mu_star else {}), "nominal_success": self.nominal_success,
               "nominal_isotropy_error": self.nominal_isotropy_error, "robust_isotropy_error": self.robust_isotropy_error}
        if self.cost_isotropy_error is not None:
            out |= {"cost_isotropy_error": self.cost_isotropy_error, "both_isotropy_exact": self.both_isotropy_exact}
        return out


@dataclass
class PartChoice:
    """A choice of catalogue parts: part names and values (SI) by parameter, its verified max |f1 − f2| [N],
    whether it meets every hard requirement, and (for the parts nearest the continuous optimum) what it fails."""

    parts: dict[str, str]
    values: dict[str, float]
    isotropy_error: float
    meets_requirements: bool
    closing_ejection_free: bool | None = None
    failed: tuple[str, ...] = ()


@dataclass
class CatalogueReport:
    """How the parts were chosen (``method``, ``proof``, search ``nodes``/``leaves``, the final ``bound``), the
    choice and its runners-up, and the continuous optimum with the parts nearest to it, for comparison."""

    method: str
    proof: str
    nodes: int
    leaves: int
    bound: float | None
    wall_time_s: float
    nearest: PartChoice
    continuous: Design
    continuous_isotropy_error: float  # [N]
    chosen: PartChoice | None = None  # None: no choice meets every hard requirement
    runners_up: tuple[PartChoice, ...] = ()

    def to_dict(self) -> dict:
        """The JSON 'catalogue' block of `synth design` (SI): the search, the parts nearest the continuous optimum and
        that optimum; then, if a choice meets every hard requirement, the choice, its gap [N] to the optimum and the
        runners-up."""
        n = self.nearest
        out = {"method": self.method, "proof": self.proof, "nodes": self.nodes, "leaves": self.leaves,
               "bound": self.bound, "wall_time_s": self.wall_time_s,
               "nearest_parts": {"parts": n.parts, "values": n.values, "meets_requirements": n.meets_requirements,
                                 "closing_ejection_free": n.closing_ejection_free, "failed": list(n.failed)},
               "continuous": {"design": design_dict(self.continuous), "isotropy_error": self.continuous_isotropy_error}}
        c = self.chosen
        if c is None:
            return out
        return out | {"parts": c.parts, "values": c.values, "isotropy_error": c.isotropy_error,
                      "gap_isotropy_error": c.isotropy_error - self.continuous_isotropy_error,
                      "runners_up": [{"parts": r.parts, "values": r.values, "isotropy_error": r.isotropy_error,
                                      "meets_requirements": r.meets_requirements} for r in self.runners_up],
                      "differs_from_nearest": c.values != n.values}


def _record(out: list, r: SolveResult) -> SolveResult:
    out.append(r)
    return r


# -- closed forms --------------------------------------------------------------------------------
def _fixed(req: Requirements, name: str) -> float | None:
    """The value of a fixed parameter, through Requirements.values; None if it is free or tied."""
    if not isinstance(req.params.get(name), Fixed):
        return None
    return float(req.values(req.bounds()[0])[req.parameter(name).symbol])


def _closed_form(req: Requirements) -> SolveResult | None:
    """The paper's closed forms, when the requirement set is exactly their case."""
    if req.n != 2 or req.objective != "isotropy" or len(req.targets) != 1 or \
            not isinstance(req.targets[0], Contact) \
            or req.tolerances:
        return None
    if req.min_mu_star is not None:
        return None
    t = req.targets[0]
    free = req.free_names()
    l1, ks, th0, Ta = (_fixed(req, n) for n in ("proximal_length", "spring_stiffness", "spring_neutral_angle",
                                               "actuation_torque"))
    if None in (l1, ks, th0, Ta):
        return None
    t0 = time.perf_counter()
    lo, hi = req.bounds()
    x = np.empty(len(free))
    if req.transmission == "tendon":
        if "pulley_ratio" not in free or not set(free) <= {"pulley_ratio", "distal_length"}:
            return None
        alpha = closed_form.tendon_alpha(t.k1, t.k2, t.theta2, l1, ks, th0, Ta)
        x[free.index("pulley_ratio")] = alpha
        note = "eq. (6)"
        if "distal_length" in free:  # the two-step rule (closing-ejection free, no spring)
            i = free.index("distal_length")
            need = closed_form.two_step_distal_length(alpha, l1) * 1.001 if req.closing_ejection_free and alpha < 1 \
                else lo[i]
            x[i] = max(need, lo[i], t.k2)
            note = "eq. (6), then the two-step rule l2 > α l1/(1 − α)"
    else:
        b = req.params.get("coupler_length")
        if free != ["crank_length"] or not (isinstance(b, Tie) and b.other == "crank_length" and b.times == 1):
            return None
        psi, c = _fixed(req, "output_angle"), _fixed(req, "output_length")
        if psi is None or c is None or abs(psi - math.pi / 2) > 1e-12:
            return None
        a, mode = closed_form.linkage_a_equals_b(t.k1, t.k2, t.theta2, l1, c, ks, th0, Ta)
        if mode != req.assembly_mode:
            return None
        x[0] = a
        note = "eq. (9), corrected"
    inside = bool(np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12))
    return SolveResult("closed-form " + note, inside, "OPTIMAL" if inside else "OUT_OF_BOUNDS", x,
                       objective=0.0, wall_time_s=time.perf_counter() - t0,
                       message="" if inside else "the closed-form solution lies outside the bounds")


# -- diagnosis -----------------------------------------------------------------------------------
def _describe_best(req: Requirements, block: str, t: float, x, torque: bool = True, corner: bool = False) -> str:
    """What ``block`` needs and its best achievable value t (scaled) at the design x, with what would meet it there:
    the actuation torque for a force bound (``torque`` False: not, when both bounds conflict, since the torque
    scales every force), a lower palm (not at a ``corner`` of the tolerance box, robust.*: the design x is not it)."""
    if block.startswith("robust."):
        return _describe_best(req, block[7:], t, x, torque, True).replace(
            "the best achievable", "at the worst corner of the tolerance box the best achievable")
    d = req.design(x)
    fs = d.torque / d.l1
    fixed_torque = torque and isinstance(req.params.get("actuation_torque"), Fixed)
    if block == "forces.min":
        fmin = req.force_min if req.force_min is not None else FORCE_FLOOR * fs
        need = f">= {fmin:g} N" if req.force_min is not None else "> 0"
        lever = ""
        if req.force_min is not None and fixed_torque and fmin + t * fs > 0:
            lever = (f"; every force scales with the actuation torque: about {fmt(d.torque * fmin / (fmin + t * fs), 'torque')}"
                     f" instead of {fmt(d.torque, 'torque')} would reach it (actuation_torque)")
        return f"needs every target force {need}; the best achievable smallest force is {fmin + t * fs:.4g} N" + lever
    if block == "forces.max":
        high = req.force_max - t * fs
        lever = (f"; every force scales with the actuation torque: about {fmt(d.torque * req.force_max / high, 'torque')}"
                 f" instead of {fmt(d.torque, 'torque')} would meet it (actuation_torque)"
                 if fixed_torque and high > 0 else "")
        return f"needs every target force <= {req.force_max:g} N; the best achievable largest force is {high:.4g} N" + lever
    if block == "stability.closing_ejection_free":

        ej = ejection_report(d)
        reach = "" if ej.equilibrium_curve_max is None else (
            f"; at best the equilibrium curve still reaches e = {fmt(ej.equilibrium_curve_max, 'length')} "
            f"at theta2 = {fmt(ej.equilibrium_curve_max_theta2, 'angle')}")
        return f"needs the equilibrium curve e(theta2) below l2 = {fmt(d.l2, 'length')} (f1 >= 0 at the fingertip)" + reach
    if block == "linkage.assembly":
        return f"needs the linkage to close over the whole range; the best achievable closure margin sin²δ is {t + DISC_MARGIN:.3g}"
    if block == "contact":
        return f"needs every target on the phalanges and within the limits; the best achievable margin is {t:.3g} l1"
    if block == "stability.min_mu_star":
        return f"needs mu* >= {req.min_mu_star:g}; the best achievable (surrogate) mu* is {req.min_mu_star + t:.3f}"
    if block in ("clearance.objects", "clearance.palm"):
        margin = req.build.clearance or 0.0
        what = "the cylinder targets at their wraps" if block == "clearance.objects" else \
            "the palm (outside the base) at each grasp and on the way to it"
        cyl = [tg for tg in req.targets if isinstance(tg, Cylinder)]
        cl = clearance(d, cyl, req.palm, pulley_flange(req))
        fails = [f for f in cl.failures(margin) if f.startswith("object") == (block == "clearance.objects")]
        short = margin - cl.palm if block == "clearance.palm" and cl.palm is not None else 0.0  # the analysis's own
        short = math.ceil(short / 1e-5) * 1e-5  # up to 0.01 mm: enough, as printed
        lower = (f"; the palm {fmt(short, 'length')} lower ([palm] height = {fmt(req.palm - short, 'length')}) would "
                 "clear it at the design closest on it" if short > 0 and not corner else "")
        got = [] if corner else [cl.palm] if block == "clearance.palm" else list(cl.objects)  # x is not the corner
        got = min((g for g in got if g is not None), default=margin + t * d.l1)  # the analysis's, not the NLP's rows'
        return (f"needs every part {fmt(margin, 'length')} clear of {what}; the best achievable is "
                f"{fmt(got, 'length')}" + (f" ({fails[0]})" if fails else "") + lower)
    if block == "build.min_transmission_angle":
        g = req.build.min_transmission_angle
        best = math.degrees(math.acos(min(1.0, math.sqrt(max(0.0, math.cos(g) ** 2 - t)))))
        return (f"needs the transmission angle within {fmt(g, 'angle')} .. {180 - math.degrees(g):.4g} deg over the "
                f"range; the best achievable least angle is {best:.3g} deg")
    if block == "closing.drive":
        dr = drive(d, req.transmission_band or MIN_TRANSMISSION_ANGLE)
        why = "; ".join(dr.failures()) or f"the best achievable margin is {t:.3g}"
        return ("needs the transmission to turn every joint in flexion over the whole range, away from its dead "
                f"points; at the design closest on it {why}")
    if block == "closing.targets":
        fails = [w for tg in req.targets if isinstance(tg, Cylinder)
                 for w in closing(d, cylinder_wrap(tg.x, tg.y, tg.diameter / 2, d.finger.lengths)[1]).failures()]
        return (f"needs each phalanx to close onto every cylinder target; the best achievable least closing torque is "
                f"{fmt((t + CLOSE_MARGIN) * d.torque, 'torque')}" + (f" ({fails[0]})" if fails else ""))
    return f"best achievable margin {t:.3g}"


def _present(req: Requirements, extra: dict) -> list[str]:
    """The hard blocks of ``req`` (HARD_BLOCKS order), then the extras (e.g. robust.*, every corner of the box)."""
    lo, hi = req.bounds()
    data = [np.asarray(t.data(), float) for t in req.targets]
    have = set(blocks(req, req.values(0.5 * (lo + hi)), data).hard) | set(extra)
    present = [b for b in HARD_BLOCKS if b in have]
    return present + [b for b in extra if b not in HARD_BLOCKS]


def _deletion_filter(req: Requirements, extra: dict, present: list[str]):
    """The straightforward diagnosis (kept as the fast one's oracle): drop each requirement in turn and keep it out
    if the rest stays infeasible, each test a new multi-start NLP; then each remaining block's best margin with
    every other requirement met (else with the rest of the set met). (conflict, {block: SolveResult})."""

    def solve(keep, target=None):
        """Feasibility of the blocks `keep`, or the best margin of `target` (dropped as a constraint)."""
        drop = [b for b in present if b not in keep]
        more = {k: v for k, v in extra.items() if k in keep or k == target}
        return ipopt(req, NLPSpec(f"margin:{target}" if target else "feasible", exact_isotropy=False, drop=tuple(drop),
                                  extra=more)).solve()

    conflict = list(present)
    for blk in list(present):
        rest = [b for b in conflict if b != blk]
        if rest and not solve(rest).success:
            conflict = rest
    best = {}
    for blk in conflict:
        r = solve([b for b in present if b != blk], blk)  # the best of blk, all else met
        if not r.success:  # some other requirement cannot be met either: the best with the rest of the set met
            r = solve([b for b in conflict if b != blk], blk)
        best[blk] = r
    return conflict, best


def _diagnose(req: Requirements, extra: dict, method: str = "elastic", flt=None) -> tuple[str, str, SolveResult | None]:
    """Name the smallest set of hard requirements found that cannot hold together, each one's best
    achievable value with every other requirement met, and the design closest on the first.

    The set is a deletion filter's: drop each requirement in turn and keep it out if the rest stays infeasible
    ("cannot" means no design was found). ``method`` "elastic" (:mod:`synth.synthesis.diagnosis`) asks it of one NLP
    in a few phase-one solves (``flt``: its :class:`synth.synthesis.diagnosis.Filter` so far, if one was started);
    "deletion" builds and solves a new NLP for every test (:func:`_deletion_filter`)."""
    present = _present(req, extra)
    if method == "deletion":
        conflict, results = _deletion_filter(req, extra, present)
    else:
        from .diagnosis import conflict_and_best

        conflict, results, _ = conflict_and_best(req, extra, present, flt)
    best = []
    both = {"forces.min", "forces.max"} <= set(conflict)  # a torque that raises one force bound's margin lowers the other's
    for blk in conflict:
        r = results[blk]
        if r.success and r.epigraph is not None and r.epigraph < -1e-7:
            best.append((blk, _describe_best(req, blk, r.epigraph, r.x, torque=not both), r))
    if not best:
        return "requirements", "no design was found that meets all the requirements together (each alone can be met)", None
    blk, why, r = best[0]
    if len(conflict) > 1:
        why = (f"cannot hold together with {', '.join(b for b in conflict if b != blk)} (dropping any one of "
               f"these makes the rest feasible): " + "; ".join(f"{b}: {w}" for b, w, _ in best))
    if both and isinstance(req.params.get("actuation_torque"), Fixed):
        why += ("; a change of the actuation torque scales every force alike, so it cannot meet forces.min and "
                "forces.max together: widen the band between them")
    at = [f"{b.parameter} at its {b.bound} {b.text()}" for b in req.at_bounds(r.x)]
    if at:
        why += f"; the design shown (closest on {blk}) has " + ", ".join(at) + " (widen these bounds if the parts allow)"
    return blk, why, r


def _active(req: Requirements, x, nlp: NLPProblem) -> list[str]:
    """Bounds at their limit and constraint blocks that are tight at x."""
    out = [f"parameters.{b.parameter} at its {'lower' if b.bound == 'min' else 'upper'} bound {b.text()}"
           for b in req.at_bounds(x)]
    g = nlp.g_at(x)
    tight = {n for n, gv, lb in zip(nlp.block_names, g, nlp.lbg) if n not in ("objective", "isotropy")
             and abs(gv - lb) < 1e-6}
    return out + sorted(tight)


# -- the main job --------------------------------------------------------------------------------
def _iso_cap(cap: float):
    """Block: max |f1 − f2| ≤ cap (scaled by Ta/l1)."""
    return lambda x, v, iso: [cap - e for e in iso] + [cap + e for e in iso]


COMPACT_TOL = 1e-6  # designs whose isotropy error is within this (relative) of the optimum count as equally good
PART_WEIGHT = 1e-3  # after l1 + l2, the other free lengths: a lexicographic tie-break by weight


def _compact_objective(req: Requirements):
    """(l1 + l2 + PART_WEIGHT × the other free lengths) / L, L = l1 + l2 at the upper bounds; None if no
    length is free (nothing to make smaller)."""
    free = [n for n in req.free_names() if req.parameter(n).kind == "length"]
    if not free:
        return None
    lengths = req.symbols()["lengths"]
    parts = [req.parameter(n).symbol for n in free if req.parameter(n).slot[0] != "lengths"]
    v_hi = req.values(req.bounds()[1])
    L = float(sum(v_hi[s] for s in lengths))
    return lambda x, v: (sum(v[s] for s in lengths) + PART_WEIGHT * sum(v[s] for s in parts)) / L


def _fs_fixed(req: Requirements) -> bool:
    """Whether Ta/l1 is the same for every design of ``req`` (neither free nor tied to a free parameter)."""
    lo, hi = req.bounds()
    a, b = req.values(lo), req.values(hi)
    return all(float(a[s]) == float(b[s]) for s in ("Ta", "l1"))


def _hold_isotropy(cap_n: float, fs0: float):
    """Block: max |f1 − f2| ≤ cap_n [N] at every target, scaled by fs0 = Ta/l1 of the design found [N]."""
    return lambda x, v, iso: [(cap_n - s * e * v["Ta"] / v["l1"]) / fs0 for e in iso for s in (1, -1)]


MU_RETRIES = 3  # re-solves with a raised surrogate bound when the exact μ* misses min_mu_star


def _mu_shortfall(req: Requirements, ver: Verification, x) -> float | None:
    """How far the exact μ* of a verified design falls below min_mu_star, at the design or (with
    tolerances) at the corners of its tolerance box (None: met, or not the issue)."""
    q = ver.requirements.get("stability.min_mu_star")
    if q is None or q.value is None:
        return None
    short = req.min_mu_star - q.value
    if req.tolerances and short <= 0 and ver.ok:

        tol = Toleranced(req.design(x), req.targets, req.tolerances)
        short = req.min_mu_star - corner_mu_star(tol, tol.corners())
    return short if short > 0 else None


def over_box(req: Requirements, ver: Verification, x) -> Verification:
    """With tolerances: ``ver`` with the robust.* checks over the whole tolerance box added."""
    if req.tolerances and "buildable" not in ver.requirements:

        checks = worst_case_checks(req, x)
        ver.requirements.update(checks)
        ver.ok = ver.ok and all(c.met for c in checks.values())
        w = box_violation(checks, req.design(x))  # the worst violation over the box, not only at the design
        if w is not None and (ver.violation is None or w.scaled > ver.violation.scaled):
            ver.violation = w
    return ver


def synthesize(req: Requirements, progress=None, executor=None) -> Outcome:
    """Requirements → a design verified by the analysis core (docs: File formats, requirements files): closed forms, then convex
    programs, then IPOPT, with catalogues, tolerances and the μ* surrogate as asked; rounded to ``[build]
    precision`` when the file gives one. ``executor`` (e.g. a dask.distributed ``Client.get_executor()``): where a
    tendon catalogue is enumerated, at any number of choices (without one, up to ENUMERATE_MAX)."""
    out = _rounded(req, progress, executor)
    out.verification = complete(out.req or req, out.verification, out.result.x)  # μ* of the design returned
    return out


def _rounded(req: Requirements, progress=None, executor=None) -> Outcome:
    """`_synthesize`, its design rounded to [build] precision or tidied of the solver's noise (re-verified)."""
    out = _synthesize(req, progress, executor)
    b = req.build
    if out.success and b.precision is None and b.angle_precision is None:  # no grid: round off the solver's noise
        z, out.verification = tidy(out.req or req, out.result.x, out.verification,
                                   lambda q, x: over_box(q, verify(q, x), x))
        out.result = replace(out.result, x=z)
        if out.catalogue is not None and out.catalogue.chosen is not None:  # the parts' own error, as written
            out.catalogue.chosen.isotropy_error = out.verification.isotropy_error
    if not out.success or (b.precision is None and b.angle_precision is None):
        return out
    final = out.req or req
    z, ver, rounding = round_design(final, out.result.x, out.verification,
                                    lambda q, x: over_box(q, verify(q, x), x))
    out.rounding = rounding
    if z is None:
        out.success = False
        out.message = (f"build.precision: no design on the grid near the optimum meets every hard requirement "
                       f"({rounding.searched} grid points verified; {rounding.why}); the continuous design meets "
                       "them all: a finer precision or wider bounds may help")
        return out
    out.result = replace(out.result, x=z, solver=out.result.solver + " (rounded to the grid)")
    out.verification = ver
    return out


def _synthesize(req: Requirements, progress=None, executor=None) -> Outcome:
    if req.tolerances:
        return _robust_synthesis(req, progress)
    if req.catalogue_names():
        return synthesize_catalogue(req, progress, executor)
    return _solve(req, progress)


def _solve(req: Requirements, progress=None) -> Outcome:
    run = _Run(req, progress)
    if req.objective == "isotropy":
        return run.isotropy()
    return run.best_isotropy() if req.objective == "best_isotropy" else run.max_mu_star()


def _robust_synthesis(req: Requirements, progress=None) -> Outcome:
    """Every hard requirement at every corner of the tolerance box (problem.robust_blocks), checked
    afterwards by the worst-case search; the nominal design alongside, for the cost of robustness."""

    nominal = synthesize(replace(req, tolerances=()), progress)
    out = synthesize_catalogue(req, progress) if req.catalogue_names() else _solve(req, progress)
    tol = describe_tolerances(req)
    out.robust = RobustCost(
        tol, 2 ** len(req.tolerances), nominal.success,
        nominal.verification.isotropy_error if nominal.success else None,
        out.verification.isotropy_error if out.success else None,
        nominal.verification.isotropy_exact and out.verification.isotropy_exact,
        "min_mu_star is met at the nominal design and at every corner of the box, its bound raised until they do "
        "(mu* is piecewise smooth: not certified inside the box)" if req.min_mu_star is not None else "")
    if not out.success and nominal.success:
        # which tolerance breaks it: the ones without which the robust problem can be solved (continuous)
        culprits = []
        for t in req.tolerances if not req.catalogue_names() else ():
            rest = replace(req, tolerances=tuple(u for u in req.tolerances if u is not t))
            r = ipopt(rest, NLPSpec("feasible", exact_isotropy=False, extra=robust_extra(rest))).solve()
            if r.success:
                culprits.append(t.name)
        if culprits:
            out.message += f"; it can be met without the tolerance on {' or '.join(culprits)}"
        if "over the tolerance box" not in out.message:  # a catalogue's continuous optimum may have said it
            out.message = f"over the tolerance box ({tol}): " + out.message
    return out


def describe_tolerances(req: Requirements) -> str:
    """The tolerance bands, e.g. "distal_pulley_radius ±0.15 mm, spring_stiffness ±10 %"."""
    return ", ".join(f"{t.name} ±{f'{100 * t.band:g} %' if t.relative else quantity(t.band, SI.get(req.parameter(t.name).kind, ''))}"
                     for t in req.tolerances)


class _Run:
    """One synthesis: the attempts so far, the notes, the μ* surrogate (when a requirement needs it)."""

    def __init__(self, req: Requirements, progress=None):
        self.req, self.progress = req, progress
        self.attempts: list[SolveResult] = []
        self.notes: list[str] = list(req.notes)
        self.surrogate = None
        self.extra: dict = robust_extra(req)
        self.margin = 0.0  # raised when the exact μ* of a surrogate-feasible design falls short
        self._diagnosis = None  # the diagnosis's NLP and what it has found (built when a main solve fails)
        self._main = None  # a main multi-start cut short by its phase one: (solver, keywords)
        if req.min_mu_star is not None or req.objective == "max_mu_star":
            self.surrogate = self._surrogate()
            if req.min_mu_star is not None:
                self.extra["stability.min_mu_star"] = lambda x, v, iso: [
                    self.surrogate(x) - req.min_mu_star - self.margin]

    def _surrogate(self) -> MuStarSurrogate:
        sur = MuStarSurrogate(self.req, progress=self.progress)
        self.notes.append(f"mu* surrogate: B-spline over {len(self.req.free_names())} free parameter(s) through "
                          f"{sur.values.size} exact mu* values")
        return sur

    def nlp(self, objective, exact=False, more=None, alt=None, lazy=()) -> IpoptSolver:
        return ipopt(self.req, NLPSpec(objective, exact_isotropy=exact, extra=self.extra | (more or {}), alt=alt),
                     lazy=lazy)

    def main_nlp(self, objective, exact=False) -> IpoptSolver:
        """`nlp` with the most compact design's objective built in (NLPSpec.alt), when `compact` can solve on the same
        NLP: with exact isotropy, or on the max-norm epigraph t when Ta/l1 is fixed (there max |f1 − f2| ≤ cap is
        t ≤ cap·l1/Ta); the sampled blocks left to IPOPT's working set (IpoptSolver's ``lazy``, LAZY_BLOCKS)."""
        alt = _compact_objective(self.req)
        if not exact and not (objective == "isotropy_max" and _fs_fixed(self.req)):
            alt = None
        return self.nlp(objective, exact=exact, alt=alt, lazy=LAZY_BLOCKS)

    def record(self, r: SolveResult) -> SolveResult:
        return _record(self.attempts, r)

    def done(self, r: SolveResult, iso: Isotropy | None = None, msg: str = "", ver: Verification | None = None) -> Outcome:
        ver = over_box(self.req, ver or verify(self.req, r.x), r.x)
        ok = bool(r.success and ver.ok)
        if not ok and not msg:
            failed = ver.failed()
            if failed:
                q = ver.requirements[failed[0]]
                val = "" if q.value is None else f" (value {quantity(q.value, q.unit)}, required {q.comparison} " \
                                                 f"{quantity(q.required, q.unit)})"
                if q.detail.get("failures"):  # the analysis says what fails better than one number
                    val = f" ({q.detail['failures'][0]})"
                msg = f"{failed[0]}: not met by the verified design{val}"
            else:
                msg = f"the solver did not converge ({r.status})"
        return Outcome(ok, r, ver, msg, self.notes, iso, self.attempts, self.req)

    def diagnosis(self):
        """The one NLP of the infeasibility diagnosis (synth.synthesis.diagnosis), built when first needed."""
        if self._diagnosis is None:
            from .diagnosis import DiagnosisNLP, Filter

            nlp = DiagnosisNLP(self.req, self.extra, _present(self.req, self.extra))
            self._diagnosis = Filter(nlp, self.req.starts)
        return self._diagnosis

    def main(self, solver: IpoptSolver, **kw) -> SolveResult:
        """``solver.solve(**kw)``, the multi-start of the requirement set's own NLP. After a start (or a working set
        of one, IpoptSolver's ``lazy``) that finds no feasible point, the diagnosis's deletion filter runs
        (phase-one solves, synth.synthesis.diagnosis): if the set of every hard requirement holds a set it proves
        infeasible, the rest of the multi-start is not run, since it could only fail too, and the diagnosis's answer
        follows."""
        def give_up():
            return self.diagnosis().none_feasible()

        r = solver.solve(give_up=give_up if DIAGNOSIS == "elastic" else None, **kw)
        planned = len(kw["x0s"]) if kw.get("x0s") is not None else max(1, self.req.starts)
        self._main = (solver, kw) if r.starts < planned else None
        return r

    def refuse(self, r: SolveResult) -> Outcome:
        """Infeasible: report the design that comes closest on the failing requirement."""
        blk, why, closest = _diagnose(self.req, self.extra, DIAGNOSIS, flt=self._diagnosis)
        if closest is not None:
            r = self.record(closest)
            r.solver += f" (closest on {blk})"
        elif self._main is not None:  # the main multi-start was cut short: its own best point, as before
            solver, kw = self._main
            r = self.record(solver.solve(**kw))
        out = self.done(r, msg=f"{blk}: {why}")
        out.success = False
        return out

    def compact(self, r: SolveResult, ver: Verification, exact: bool,
                main: IpoptSolver | None = None) -> tuple[SolveResult, Verification]:
        """The most compact design as good as ``r`` on isotropy (exact, or its max |f1 − f2| within COMPACT_TOL):
        least l1 + l2, then the smallest other free lengths; ``r`` itself if none is smaller. Solved on ``main`` (the
        NLP that found ``r``) when it was built with that objective (`main_nlp`), else on an NLP of its own."""
        objective = _compact_objective(self.req)
        if objective is None or not ver.ok:
            return r, ver
        d = self.req.design(r.x)
        fs0 = d.torque / d.l1
        cap = ver.isotropy_error * (1 + COMPACT_TOL) + 1e-9 * fs0
        if main is not None and main.problem.spec.alt is not None:
            pb = main.problem
            try:
                c = self.record(main.solve(x0s=[(r.x - pb.lo) / pb.span], params=[1.0],
                                           t_max=None if exact else cap / fs0))
            finally:
                pb.param_values = np.zeros_like(pb.param_values)  # w = 0: the main objective again
        else:
            more = {} if exact else {"objective.hold": _hold_isotropy(cap, fs0)}
            solver = self.nlp(objective, exact=exact, more=more)
            pb = solver.problem
            c = self.record(solver.solve(x0s=[(r.x - pb.lo) / pb.span]))
        if not c.success:
            return r, ver
        cv = over_box(self.req, verify(self.req, c.x, with_mu_star=False), c.x)  # μ* only for the design kept (done)
        cd = self.req.design(c.x)
        as_good = cv.isotropy_exact if exact else cv.isotropy_error <= cap
        if not (cv.ok and as_good) or objective(None, self.req.values(c.x)) >= objective(None, self.req.values(r.x)) - 1e-6:
            return r, ver
        par = self.req.parameter
        moved = [f"{n} {fmt(par(n).get(d), 'length')} -> {fmt(par(n).get(cd), 'length')}"
                 for n in self.req.free_names() if par(n).kind == "length" and abs(par(n).get(cd) - par(n).get(d)) > 1e-6]
        fs = cd.torque / cd.finger.lengths[0]  # round-off prints as 0 (units.clean)
        self.notes.append(f"the most compact of the equally good designs: {', '.join(moved)}; max |f1 - f2| "
                          f"{clean(cv.isotropy_error, fs, ISOTROPY_ROUND_OFF):.4g} N (was "
                          f"{clean(ver.isotropy_error, fs, ISOTROPY_ROUND_OFF):.4g} N)")
        c.solver += " (most compact)"
        return c, cv

    def finish(self, r: SolveResult, ver: Verification, exact: bool, iso: Isotropy | None = None,
               main: IpoptSolver | None = None) -> Outcome:
        """The outcome of the most compact design as good as ``r`` (see `compact`)."""
        c, cv = self.compact(r, ver, exact, main)
        return self.done(c, iso, ver=cv)

    def verified(self, r: SolveResult) -> Verification | None:
        """The verification of a successful solve that meets every hard requirement, else None."""
        if not r.success:
            return None
        ver = verify(self.req, r.x)
        return ver if ver.ok else None

    def isotropy(self) -> Outcome:
        """Exact f1 = f2: closed form, else the NLP; if impossible, the best isotropy and the μ* fallback."""
        req = self.req
        cf = _closed_form(req)
        if cf is not None and (ver := self.verified(self.record(cf))):
            return self.finish(cf, ver, True, Isotropy(True))
        feas = self.main_nlp("feasible", exact=True)
        r = self.record(feas.solve())
        if ver := self.verified(r):
            return self.finish(r, ver, True, Isotropy(True), feas)
        best_nlp = self.main_nlp("isotropy_max")
        best = self.record(self.main(best_nlp))
        if not best.success:
            return self.refuse(best)
        why = _active(req, best.x, best_nlp.problem)
        best_ver = verify(req, best.x)
        err = best_ver.isotropy_error
        iso = Isotropy(False, err, (f"f1 = f2 cannot be met within the bounds and constraints (best achievable "
                                    f"max |f1 - f2| = {err:.4g} N); there these are active: " + "; ".join(why)) if why
                       else (f"the {len(req.targets)} targets cannot all be isotropic at once with these free "
                             f"parameters (best achievable max |f1 - f2| = {err:.4g} N; no bound or constraint is "
                             "active there)"))
        if req.n == 2 and len(req.free_names()) <= MAX_DIMS:  # μ* exists for 2 phalanges
            self.surrogate = self.surrogate or self._surrogate()
            cap = best.objective * 1.05 + 1e-3
            fall = self.nlp(lambda x, v: -self.surrogate(x), more={"isotropy.near_best": _iso_cap(cap)})
            pb = fall.problem
            x0s = [(best.x - pb.lo) / pb.span, (self.surrogate.best_x - pb.lo) / pb.span] + pb.starts(4)[1:]
            r = self.record(fall.solve(x0s=x0s))
            if (ver := self.verified(r)) and ver.mu_star is not None and best_ver.ok and \
                    best_ver.mu_star is not None and ver.mu_star <= best_ver.mu_star + 1e-3:
                iso.outcome = "best_isotropy"
                iso.fallback = (f"the design with the best achievable isotropy (the mu* fallback would not raise "
                                   f"mu* above its {best_ver.mu_star:.4f})")
                return self.done(best, iso, ver=best_ver)
            if ver:
                iso.outcome = "fallback"
                d = req.design(r.x)
                iso.fallback = (f"the most stable design (mu* surrogate) with max |f1 - f2| <= "
                                   f"{cap * d.torque / d.l1:.4g} N (5 % above the best): it has "
                                   f"{ver.isotropy_error:.4g} N and mu* = {ver.mu_star:.4f}")
                return self.done(r, iso, ver=ver)
        iso.outcome, iso.fallback = "best_isotropy", "the design with the best achievable isotropy"
        return self.finish(best, best_ver, False, iso, best_nlp)

    def best_isotropy(self) -> Outcome:
        req = self.req
        if convex.applicable(req):
            r = self.record(convex.solve(req))
            return self.finish(r, verify(req, r.x), False) if r.success else self.refuse(r)
        objective = "isotropy_max" if req.norm == "max" else "isotropy_sum_squares"
        solver = self.main_nlp(objective) if req.min_mu_star is None else self.nlp(objective)
        r = self.record(self.main(solver))
        ver = verify(req, r.x, with_mu_star=False) if r.success else None  # μ* only for the design kept (done)
        for _ in range(MU_RETRIES if req.min_mu_star is not None else 0):
            short = None if ver is None else _mu_shortfall(req, ver, r.x)
            if short is None:
                break
            self.margin += short + 0.002
            where = "at a corner of the tolerance box" if req.tolerances else "of the surrogate's"
            self.notes.append(f"exact mu* fell {short:.4f} short {where}: bound raised by {self.margin:.4f}")
            self._diagnosis = None  # the surrogate's bound moved: a new diagnosis NLP
            r = self.record(self.main(self.nlp(objective)))
            ver = verify(req, r.x) if r.success else None
        if not r.success:
            return self.refuse(r)
        return self.finish(r, ver, False, main=solver) if req.min_mu_star is None else self.done(r, ver=ver)

    def max_mu_star(self) -> Outcome:
        m = self.nlp(lambda x, v: -self.surrogate(x))
        pb = m.problem
        r = self.record(self.main(m, x0s=[(self.surrogate.best_x - pb.lo) / pb.span] + pb.starts(self.req.starts)[1:]))
        return self.done(r) if r.success else self.refuse(r)


# -- standard parts ------------------------------------------------------------------------------
def _nearest_parts(req: Requirements, x_cont) -> dict[str, float]:
    """The parts nearest the continuous optimum: per parameter, or the pulley pair nearest its ratio."""
    relaxed = req.relaxed()
    names = relaxed.free_names()
    v = relaxed.values(np.asarray(x_cont, float))
    out = {}
    cats = req.catalogue_names()
    if "proximal_pulley_radius" in cats and "distal_pulley_radius" in cats:
        c1, c2 = req.params["proximal_pulley_radius"], req.params["distal_pulley_radius"]
        a = np.array(c2.values)[None, :] / np.array(c1.values)[:, None]
        i, j = np.unravel_index(np.argmin(np.abs(a - float(v["alpha"]))), a.shape)
        out |= {"proximal_pulley_radius": c1.values[i], "distal_pulley_radius": c2.values[j]}
    for c in cats:
        if c not in out:
            vals = np.array(req.params[c].values)
            out[c] = float(vals[np.argmin(np.abs(vals - x_cont[names.index(c)]))])
    return out


def _restrict(x_relaxed, relaxed: Requirements, chosen: Requirements) -> np.ndarray:
    names = relaxed.free_names()
    return np.array([x_relaxed[names.index(n)] for n in chosen.free_names()])


def _part_names(req: Requirements, values: dict[str, float]) -> dict[str, str]:
    return {c: req.params[c].parts[req.params[c].values.index(values[c])] for c in values}


def synthesize_catalogue(req: Requirements, progress=None, executor=None) -> Outcome:
    """Parts from catalogues: enumeration or MILP (tendon) or branch and bound, against the continuous optimum;
    the enumeration on ``executor`` when one is given."""


    if req.objective == "max_mu_star" or req.min_mu_star is not None:
        raise InputError("objective.type", req.objective, "catalogue design optimises isotropy (no mu* objective or bound)",
                         "use type = \"isotropy\" or \"best_isotropy\" with catalogue parameters")
    relaxed = replace(req.relaxed(), objective="best_isotropy", norm="max")
    cont = synthesize(relaxed, progress)
    cont.notes.append("continuous optimum: every catalogue parameter relaxed to [smallest, largest] part")
    if not cont.success:
        cont.message = "even with continuous parts: " + cont.message
        return cont
    x_cont = cont.result.x
    limit = None if executor is not None else cat.ENUMERATE_MAX
    tendon = cat.enumerable(req, limit) or cat.milp_applicable(req)  # their choices carry the free vector (ks) only
    if cat.enumerable(req, limit):
        cs = cat.enumerate_parts(req, ref=relaxed.values(np.asarray(x_cont, float)), executor=executor)
    elif cat.milp_applicable(req):
        cs = cat.solve_milp(req)
    else:
        cs = cat.branch_and_bound(req, x_cont)
    nearest = _nearest_parts(req, x_cont)
    near_req = req.choose(nearest)
    x_near = _restrict(x_cont, relaxed, near_req)
    near_ver = over_box(near_req, verify(near_req, x_near), x_near)
    near = PartChoice(_part_names(req, nearest), nearest, near_ver.isotropy_error, near_ver.ok,
                      near_ver.closing_ejection_free, tuple(near_ver.failed()))
    report = CatalogueReport(cs.method, cs.proof, cs.nodes, cs.leaves, cs.bound, cs.wall_time_s, near,
                             relaxed.design(x_cont), cont.verification.isotropy_error)
    if cs.best is None:
        r = cat.as_result(cs, x_cont)
        return Outcome(False, r, near_ver, "no choice of parts meets every hard requirement"
                       + (f" (the nearest parts fail {', '.join(near.failed)})" if near.failed else ""),
                       cont.notes, None, cont.attempts, near_req, report)
    chosen = req.choose(cs.best.values)
    x = cs.best.x if tendon else _restrict(cs.best.x, relaxed, chosen)
    ver = over_box(chosen, verify(chosen, x), x)
    runners = []
    for c in cs.runners_up:  # each verified like the winner; isotropy in N, not the solver's scaled units
        rq = req.choose(c.values)
        xc = c.x if tendon else _restrict(c.x, relaxed, rq)
        v = over_box(rq, verify(rq, xc), xc)
        runners.append(PartChoice(c.parts, c.values, v.isotropy_error, v.ok))
    report.chosen = PartChoice(cs.best.parts, cs.best.values, ver.isotropy_error, ver.ok)
    report.runners_up = tuple(runners)
    r = cat.as_result(cs, x)
    ok = ver.ok
    msg = "" if ok else "the chosen parts fail verification: " + ", ".join(ver.failed())
    return Outcome(ok, r, ver, msg, cont.notes, None, cont.attempts, chosen, report)


# -- the JSON of an outcome -------------------------------------------------------------------------
def _objective(req, ver) -> dict | None:
    """The objective as verified, in SI: its name, value and unit (the solver's scaled value is in ``attempts``)."""
    if req.objective == "max_mu_star":
        return None if ver.mu_star is None else {"name": "mu*", "value": ver.mu_star, "unit": ""}
    if not math.isfinite(ver.isotropy_error):
        return None
    name = "max |f1 - f2| over the targets" if req.n == 2 else "max over the targets of max f - min f"
    return {"name": name, "value": ver.isotropy_error, "unit": "N"}


def outcome_dict(req: Requirements, out: Outcome) -> dict:
    """The JSON of `synth design` (SI) of the outcome ``out`` of ``req``."""
    r = out.result
    ver = out.verification
    req = out.req or req
    try:
        design = design_dict(req.design(r.x))
    except SynthError:  # an unbuildable point is reported by verification
        design = None
    return {
        "success": out.success,
        "message": out.message or ("every hard requirement is met" if out.success else ""),
        "design": design,
        "solver": r.solver,
        "status": r.status,
        "iterations": r.n_iter,
        "wall_time_s": r.wall_time_s,
        "objective": _objective(req, ver),
        "attempts": [{"solver": a.solver, "status": a.status, "success": a.success, "iterations": a.n_iter,
                      "wall_time_s": a.wall_time_s, "objective_scaled": a.objective,
                      "max_violation_scaled": a.max_violation}
                     for a in out.attempts],
        **({"isotropy": out.isotropy.to_dict()} if out.isotropy else {}),
        "active_bounds": [b.to_dict() for b in req.at_bounds(r.x)] if design is not None else [],
        "verification": ver.to_dict(),
        "requirements": {k: c.to_dict() for k, c in ver.requirements.items()},
        "notes": out.notes,
        **({"catalogue": out.catalogue.to_dict()} if out.catalogue else {}),
        **({"robust": out.robust.to_dict()} if out.robust else {}),
        **({"rounding": out.rounding.to_dict()} if out.rounding else {}),
    }
