"""Synthesis of n-phalanx fingers from requirements, each design verified by the analysis.

Tendons: with the lengths, springs and contact situations fixed, every force is affine in the transmission
coefficients c_i = r_i/r_1 (i = 2..n): f = J⁻ᵀ (Ta e_1 + Σ_i c_i Ta e_i + T). So the best isotropy under force
bounds, min_c max_targets (max_i f_i − min_i f_i), is a linear program (cvxpy + HiGHS); catalogue radii are
enumerated. r_1 is fixed: the forces depend on the ratios only.

Four-bar cascades: the same objective as an NLP (CasADi/IPOPT), every stage closing at every target and over the
joint range; catalogue lengths by best-first branch and bound on that NLP, built once, its box a parameter.
"""
from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..analysis.isotropy import isotropy_error
from ..model.chain import Chain, ChainDesign, ChainSprings, ChainTendon, contact_jacobian, range_grid, solve_upper
from ..model.design import Design
from ..model.errors import InputError
from ..model.parameters import design_dict
from .problem import Fixed, Free, FromCatalogue
from .solvers.catalogue import _quiet_stdout

ENUMERATE_MAX = 10_000_000  # catalogue choices tried exhaustively
FORCE_RTOL = 1e-9  # a verified force may miss its bound by this × the bound


def _check_targets_and_bounds(req) -> None:
    """A requirements set of n phalanges has targets, and force bounds that leave room."""
    if not req.targets:
        raise InputError("targets", None, "there is no [[targets]] table", "add k = [...] and theta = [...]")
    if req.force_min is not None and req.force_max is not None and req.force_min >= req.force_max:
        raise InputError("forces.min", req.force_min, f"must be < forces.max = {req.force_max:g} N",
                         "swap or widen the bounds")


@dataclass(frozen=True)
class ChainRequirements:
    """An n-phalanx tendon requirements file: the chain, r_1 and each r_i (Fixed, Free or FromCatalogue) [m], the
    springs, Ta [N·m], the target contact situations (k (n,) [m], θ (n,) [rad]) and the force bounds [N]."""

    chain: Chain
    radii: tuple
    springs: ChainSprings | None
    torque: float
    targets: tuple[tuple[np.ndarray, np.ndarray], ...]
    force_min: float | None = None
    force_max: float | None = None

    def __post_init__(self):
        _check_targets_and_bounds(self)
        n = self.chain.n
        if len(self.radii) != n:
            raise InputError("parameters.pulley_radii", len(self.radii), f"has {len(self.radii)} entries for {n} joints",
                             "give one per joint, r1 first")
        if not isinstance(self.radii[0], Fixed):
            raise InputError("parameters.pulley_radii[0]", "not fixed", "must be fixed: the forces depend only on "
                             "r_i/r_1", 'give r1 a value, e.g. "12 mm", and bound the others')
        kinds = {type(s) for s in self.radii[1:]} - {Fixed}
        if kinds == {Free, FromCatalogue}:
            raise InputError("parameters.pulley_radii", "free and catalogue", "mixes free and catalogue radii",
                             "make every radius from 2 to n a catalogue part (or fixed), or every one free (or fixed)")

    @property
    def r1(self) -> float:
        return self.radii[0].value

    def affine(self):
        """(A, b) with f_t = A[t] @ c + b[t] [N] at each target t, c = (c_2..c_n): shapes (T, n, n−1), (T, n)."""
        A, b = [], []
        n, Ta = self.chain.n, self.torque
        for k, th in self.targets:
            J = contact_jacobian(k, th, self.chain.lengths)
            t = np.zeros(n) if self.springs is None else self.springs.torques(th)
            t[0] += Ta
            b.append(solve_upper(J, t))
            A.append(np.column_stack([solve_upper(J, Ta * e) for e in np.eye(n)[1:]]))
        return np.array(A), np.array(b)


@dataclass(frozen=True)
class ChainCheck:
    """One requirement checked on the final design: met, value, comparison and bound (SI)."""

    met: bool
    value: float
    comparison: str
    bound: float


@dataclass(frozen=True)
class ChainOutcome:
    """What `synth design` found for an n-phalanx finger: the verified design or why there is none."""

    success: bool
    message: str
    solver: str
    status: str
    wall_time_s: float
    design: ChainDesign | None
    forces: tuple[tuple[float, ...], ...]  # per target, verified by the analysis
    isotropy_error: float | None  # max over targets [N]
    checks: dict[str, ChainCheck]
    parts: dict[str, str]
    active_bounds: tuple = ()  # (field, "min" | "max", value [SI], kind) of each free parameter at its bound

    def to_dict(self) -> dict:
        d = self.design
        return {"success": self.success, "message": self.message, "solver": self.solver, "status": self.status,
                "wall_time_s": self.wall_time_s, "phalanges": None if d is None else d.n,
                "design": None if d is None else design_dict(d),
                "verification": {"forces": [list(f) for f in self.forces], "isotropy_error": self.isotropy_error,
                                 "requirements": {k: {"met": c.met, "value": c.value, "comparison": c.comparison,
                                                      "bound": c.bound} for k, c in self.checks.items()}},
                "parts": self.parts,
                "active_bounds": [{"parameter": f, "bound": b, "value": v, "kind": kind}
                                  for f, b, v, kind in self.active_bounds]}


def verify_chain(req, design) -> tuple[ChainDesign, list, float, dict[str, ChainCheck]]:
    """The design (or a tendon's radii), its forces at every target by the analysis model, and each requirement
    checked; CannotAssemble (an InputError) where a stage does not close at a target."""
    d = design if isinstance(design, Design) else \
        ChainDesign(req.chain, ChainTendon(tuple(float(r) for r in design)), req.springs, req.torque)
    forces = [d.contact_forces(k, th) for k, th in req.targets]
    F = np.array(forces)
    checks = {}
    if req.force_min is not None:
        checks["forces.min"] = ChainCheck(bool(F.min() >= req.force_min * (1 - FORCE_RTOL)), float(F.min()), ">=",
                                          req.force_min)
    if req.force_max is not None:
        checks["forces.max"] = ChainCheck(bool(F.max() <= req.force_max * (1 + FORCE_RTOL)), float(F.max()), "<=",
                                          req.force_max)
    checks["forces.positive"] = ChainCheck(bool(F.min() > 0), float(F.min()), ">", 0.0)
    if d.transmission.kind == "linkage":
        grid = range_grid(d.finger, _per_joint(RANGE_CHECK, d.n - 1))
        low = float(d.transmission.closure_margin(d.finger, grid).min())
        checks["closure.range"] = ChainCheck(low > 0, low, ">", 0.0)
    return d, forces, float(isotropy_error(F).max()), checks


def _at_bounds(specs, values, rel: float = 1e-6) -> tuple:
    """(field, "min" | "max", value, kind) for each (field, kind, spec) whose Free spec has its value at a bound."""
    out = []
    for (field, kind, sp), v in zip(specs, values):
        if isinstance(sp, Free):
            tol = rel * max(abs(sp.hi - sp.lo), 1e-12)
            for name, b in (("min", sp.lo), ("max", sp.hi)):
                if abs(v - b) <= tol:
                    out.append((field, name, float(v), kind))
    return tuple(out)


def _per_joint(total: int, joints: int) -> int:
    """Grid values per joint for about ``total`` points on ``joints`` axes."""
    return max(2, int(round(total ** (1 / joints))))


def _bounds(req: ChainRequirements):
    lo, hi = [], []
    for s in req.radii[1:]:
        a, b = (s.value, s.value) if isinstance(s, Fixed) else (s.lo, s.hi)
        lo.append(a / req.r1)
        hi.append(b / req.r1)
    return np.array(lo), np.array(hi)


def synthesize_chain(req: ChainRequirements) -> ChainOutcome:
    """The radii of best isotropy under the force bounds: an LP (free radii) or exhaustive enumeration (catalogue
    radii); the result is verified with the analysis model before it is called a success."""
    t0 = time.perf_counter()
    A, b = req.affine()
    if any(isinstance(s, FromCatalogue) for s in req.radii[1:]):
        radii, solver, status, parts, why = _enumerate(req, A, b)
    else:
        radii, solver, status, why = _lp(req, A, b)
        parts = {}
    wall = time.perf_counter() - t0
    if radii is None:
        return ChainOutcome(False, why, solver, status, wall, None, (), None, {}, {})
    d, forces, iso, checks = verify_chain(req, radii)
    failed = [k for k, c in checks.items() if not c.met]
    msg = "" if not failed else "the design found fails verification: " + ", ".join(
        f"{k} ({checks[k].value:.6g} {checks[k].comparison} {checks[k].bound:g})" for k in failed)
    specs = [(f"parameters.pulley_radii[{i}]", "length", sp) for i, sp in enumerate(req.radii)]
    return ChainOutcome(not failed, msg, solver, status, wall, d, tuple(tuple(float(x) for x in f) for f in forces),
                        iso, checks, parts, _at_bounds(specs, radii))


def _lp(req: ChainRequirements, A, b):
    import cvxpy as cp

    n1 = A.shape[2]
    lo, hi = _bounds(req)
    c, t = cp.Variable(n1), cp.Variable()
    cons = [c >= lo, c <= hi]
    for At, bt in zip(A, b):
        f = At @ c + bt
        u, w = cp.Variable(), cp.Variable()
        cons += [f <= u, f >= w, u - w <= t]
        if req.force_min is not None:
            cons.append(f >= req.force_min)
        if req.force_max is not None:
            cons.append(f <= req.force_max)
        cons.append(f >= 0)
    prob = cp.Problem(cp.Minimize(t), cons)
    with _quiet_stdout():
        prob.solve(solver="HIGHS")
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return None, "cvxpy-HIGHS LP", prob.status, _why_infeasible(req, A, b, lo, hi)
    return np.r_[1.0, np.clip(c.value, lo, hi)] * req.r1, "cvxpy-HIGHS LP", prob.status, ""


def _why_infeasible(req: ChainRequirements, A, b, lo, hi) -> str:
    """Which force bound cannot be met, and by how much: the LP that lowers the min bound / raises the max bound."""
    import cvxpy as cp

    out = []
    for name, sense in (("forces.min", 1), ("forces.max", -1)):
        bound = req.force_min if sense > 0 else req.force_max
        if bound is None:
            continue
        c, s = cp.Variable(A.shape[2]), cp.Variable()
        cons = [c >= lo, c <= hi]
        other = req.force_max if sense > 0 else req.force_min
        for At, bt in zip(A, b):
            f = At @ c + bt
            cons.append(sense * (f - bound) >= -s)
            if other is not None:
                cons.append(f <= other if sense > 0 else f >= other)
        prob = cp.Problem(cp.Minimize(s), cons)
        with _quiet_stdout():
            prob.solve(solver="HIGHS")
        if prob.status == cp.OPTIMAL and s.value > 1e-9:
            best = bound - s.value if sense > 0 else bound + s.value
            out.append(f"{name}: needs every force {'>=' if sense > 0 else '<='} {bound:g} N; the best the radii's "
                       f"bounds allow is {best:.4g} N (short by {s.value:.3g} N)")
    return "; ".join(out) or ("no radii within their bounds give every phalanx a positive force at every target: "
                              "widen parameters.pulley_radii")


def _enumerate(req: ChainRequirements, A, b):
    specs = req.radii[1:]
    values = [np.array([s.value]) if isinstance(s, Fixed) else np.asarray(s.values, float) for s in specs]
    total = math.prod(len(v) for v in values)
    if total > ENUMERATE_MAX:
        raise InputError("parameters.pulley_radii", f"{total:.3g} choices", f"is more than {ENUMERATE_MAX:.0e} choices",
                         "narrow the catalogues with min and max")
    C = np.array(list(itertools.product(*values))) / req.r1  # (m, n−1)
    F = np.einsum("tij,mj->mti", A, C) + b[None]  # (m, T, n)
    ok = (F > 0).all(axis=(1, 2))
    if req.force_min is not None:
        ok &= (F >= req.force_min).all(axis=(1, 2))
    if req.force_max is not None:
        ok &= (F <= req.force_max).all(axis=(1, 2))
    err = np.where(ok, isotropy_error(F).max(axis=1), np.inf)
    solver = f"enumeration of {total} catalogue choices"
    if not ok.any():
        return None, solver, "infeasible", {}, ("no choice of catalogue radii meets every force bound "
                                                f"(of {total} tried): widen the catalogues' min and max or the bounds")
    i = int(np.argmin(err))  # ties: the first in catalogue order
    pick = np.unravel_index(i, [len(v) for v in values])
    radii = np.r_[req.r1, [v[p] for v, p in zip(values, pick)]]
    parts = {f"pulley_radii[{j + 1}]": s.parts[p] for j, (s, p) in enumerate(zip(specs, pick))
             if isinstance(s, FromCatalogue)}
    return radii, solver, "optimal", parts, ""


# -- four-bar cascades: an NLP -------------------------------------------------------------------------
DISC_MIN = 1e-3  # every stage closes with sin²δ ≥ this at every target (as the 2-phalanx NLP's margin)
RANGE_NLP = 36  # points of the joint range (limits, or 0..π/2) where the NLP keeps sin²δ ≥ DISC_MIN
RANGE_CHECK = 100_000  # points of the joint range where the verified design must close (sin²δ > 0)
BOX_STARTS = 2  # random IPOPT starts per branch-and-bound box, besides its middle and the given starts
STARTS = 8  # IPOPT starts: the file's starts (or mid-bounds), then seeded random points in the bounds


@dataclass(frozen=True)
class CascadeRequirements:
    """An n-phalanx four-bar cascade to design: per stage (a, b, c, ψ) specs (Fixed or Free) and its assembly mode;
    the chain, springs, Ta, targets and force bounds as :class:`ChainRequirements`."""

    chain: Chain
    stages: tuple  # ((a, b, c, psi) specs, mode) per stage
    springs: ChainSprings | None
    torque: float
    targets: tuple[tuple[np.ndarray, np.ndarray], ...]
    force_min: float | None = None
    force_max: float | None = None

    def __post_init__(self):
        _check_targets_and_bounds(self)
        if len(self.stages) != self.chain.n - 1:
            raise InputError("transmission.stages", len(self.stages), f"has {len(self.stages)} stages for "
                             f"{self.chain.n} phalanges", "give one [[transmission.stages]] per joint 2..n")

    def free(self) -> list[tuple[int, int]]:
        """(stage, parameter) of every parameter the NLP chooses (free or from a catalogue), in the order of its x."""
        return [(i, j) for i, (specs, _) in enumerate(self.stages) for j, s in enumerate(specs)
                if isinstance(s, (Free, FromCatalogue))]

    def spec(self, i: int, j: int):
        return self.stages[i][0][j]

    def linkage(self, x):
        """The numeric cascade for the vector x of :meth:`free`."""
        from ..model.chain import ChainLinkage
        from ..model.transmissions import Linkage

        vals = [[s.value if isinstance(s, Fixed) else None for s in specs] for specs, _ in self.stages]
        for (i, j), v in zip(self.free(), x):
            vals[i][j] = float(v)
        return ChainLinkage(tuple(Linkage(*v, mode) for v, (_, mode) in zip(vals, self.stages)))


class _CascadeNLP:
    """The cascade NLP, built once: min t with max_i f_i − min_i f_i ≤ t at every target, the force bounds, every
    stage closing (sin²δ ≥ DISC_MIN) at every target and on a grid of the joint range; x's box is a parameter, so
    a branch and bound solves the same problem over narrower boxes."""

    def __init__(self, req: CascadeRequirements):
        import casadi as ca

        from ..model.chain import cascade_symbolic
        from ..model.ops import CASADI
        from ..model.transmissions.linkage import MODES

        self.req, free = req, req.free()
        opti = ca.Opti()
        nx = len(free)
        x = opti.variable(nx) if nx else None
        lb, ub = (opti.parameter(nx), opti.parameter(nx)) if nx else (None, None)
        if nx:
            opti.subject_to(opti.bounded(lb, x, ub))
        t = opti.variable()
        at = {f: x[m] for m, f in enumerate(free)}
        params = [tuple(at.get((i, j), s.value if isinstance(s, Fixed) else None) for j, s in enumerate(specs))
                  + (MODES[mode],) for i, (specs, mode) in enumerate(req.stages)]
        n, Ta = req.chain.n, req.torque
        for kk, th in req.targets:
            coef, disc = cascade_symbolic(params, req.chain.lengths, th, CASADI)
            for dsc in disc:
                opti.subject_to(dsc >= DISC_MIN)
            B = np.linalg.inv(contact_jacobian(kk, th, req.chain.lengths).T)
            T = np.zeros(n) if req.springs is None else req.springs.torques(th)
            f = ca.mtimes(ca.DM(B), ca.vertcat(*[coef[i] * Ta + T[i] for i in range(n)]))
            u, w = opti.variable(), opti.variable()
            opti.subject_to(f <= u)
            opti.subject_to(f >= w)
            opti.subject_to(u - w <= t)
            opti.subject_to(f >= (req.force_min if req.force_min is not None else 0.0))
            if req.force_max is not None:
                opti.subject_to(f <= req.force_max)
        for th in range_grid(req.chain, _per_joint(RANGE_NLP, n - 1)):
            for dsc in cascade_symbolic(params, req.chain.lengths, th, CASADI)[1]:
                opti.subject_to(dsc >= DISC_MIN)
        opti.minimize(t)
        opti.solver("ipopt", {"print_time": False, "expand": True}, {"print_level": 0, "max_iter": 500, "tol": 1e-10,
                                                                     "sb": "yes"})
        self.opti, self.x, self.t, self.lb, self.ub = opti, x, t, lb, ub
        self.lo = np.array([req.spec(i, j).lo for i, j in free])
        self.hi = np.array([req.spec(i, j).hi for i, j in free])
        self.solves = self.iterations = 0

    def catalogued(self) -> list[int]:
        """Indices into x of the catalogue parameters."""
        return [m for m, f in enumerate(self.req.free()) if isinstance(self.req.spec(*f), FromCatalogue)]

    def solve(self, x0, lo=None, hi=None):
        """One IPOPT solve from x0 in the box [lo, hi] (default: the specs' bounds): (t, x) or (inf, None)."""
        lo, hi = (self.lo, self.hi) if lo is None else (lo, hi)
        if self.x is not None:
            self.opti.set_value(self.lb, lo)
            self.opti.set_value(self.ub, hi)
            self.opti.set_initial(self.x, np.clip(x0, lo, hi))
        self.opti.set_initial(self.t, 1.0)
        self.solves += 1
        try:
            sol = self.opti.solve()
            return float(sol.value(self.t)), (np.atleast_1d(sol.value(self.x)) if self.x is not None else np.zeros(0))
        except RuntimeError:
            return math.inf, None
        finally:
            self.iterations += int(self.opti.stats().get("iter_count", 0))

    def solve_box(self, lo, hi, starts):
        """The lowest (t, x) of solves in the box [lo, hi] from each start (clipped into it), its middle and BOX_STARTS
        random points in it (seeded by the box)."""
        rng = np.random.default_rng(abs(hash((tuple(lo), tuple(hi)))) % 2**32)
        best = (math.inf, None)
        for x0 in list(starts) + [(lo + hi) / 2] + list(rng.uniform(lo, hi, (BOX_STARTS, len(lo)))):
            v, x = self.solve(x0, lo, hi)
            if v < best[0]:
                best = (v, x)
        return best

    def verified(self, x):
        """verify_chain's result for x, or None where a stage does not close or a requirement fails."""
        if x is None:
            return None
        try:
            res = verify_chain(self.req, ChainDesign(self.req.chain, self.req.linkage(x), self.req.springs,
                                                     self.req.torque))
        except InputError:
            return None
        return res if all(c.met for c in res[3].values()) else None


def synthesize_cascade(req: CascadeRequirements) -> ChainOutcome:
    """The stage parameters of best isotropy under the force bounds, every stage closing at every target and over
    the joint range (CasADi/IPOPT from STARTS starts). Catalogue lengths: best-first branch and bound on the NLP
    relaxed over each box of parts, from the continuous optimum. Only a design the analysis model verifies is
    reported."""
    t0 = time.perf_counter()
    nlp = _CascadeNLP(req)
    cats = nlp.catalogued()
    best, relaxed = _starts(nlp, verify=not cats)  # with catalogue parts, x is only the relaxation's
    parts, how = {}, f"CasADi/IPOPT, {nlp.solves} start(s)"
    if cats:
        best, parts, how = _branch_and_bound(nlp, cats, relaxed[1])
    wall = time.perf_counter() - t0
    solver = f"{how}, {nlp.iterations} iterations"
    if best is None:
        what = "choice of catalogue parts" if cats else "start"
        return ChainOutcome(False, f"no {what} reached a design that meets every force bound with every stage closing "
                            "at every target and over the joint range ([finger] limits, or 0..90 deg): widen the "
                            "stages' bounds or catalogues, the force bounds, or narrow the limits", solver, "infeasible",
                            wall, None, (), None, {}, {})
    d, forces, iso, checks = best[1]
    specs = [(f"transmission.stages[{i}].{STAGE_NAMES[j]}", "angle" if j == 3 else "length", req.spec(i, j))
             for i, j in req.free()]
    return ChainOutcome(True, "", solver, "optimal", wall, d, tuple(tuple(float(v) for v in f) for f in forces), iso,
                        checks, parts, _at_bounds(specs, best[0]))


def _starts(nlp: _CascadeNLP, verify: bool):
    """STARTS solves over the specs' bounds, from the file's starts (or mid-bounds) then seeded random points: the
    best verified (x, verify_chain result) or None, and the best relaxed (t, x)."""
    req, free = nlp.req, nlp.req.free()
    rng = np.random.default_rng(0)
    first = np.array([req.spec(i, j).start if getattr(req.spec(i, j), "start", None) is not None
                      else (req.spec(i, j).lo + req.spec(i, j).hi) / 2 for i, j in free])
    best, relaxed = None, (math.inf, None)
    for s in range(STARTS if free else 1):
        v, xs = nlp.solve(first if s == 0 else rng.uniform(nlp.lo, nlp.hi))
        if v < relaxed[0]:
            relaxed = (v, xs)
        res = nlp.verified(xs) if verify else None
        if res is not None and (best is None or res[2] < best[1][2]):
            best = (xs, res)
    return best, relaxed


def _branch_and_bound(nlp: _CascadeNLP, cats: list[int], x_cont):
    """Best-first branch and bound over the catalogue parameters ``cats`` (indices into x): a node narrows each to a
    run of its parts, its bound is the NLP over that box (the parts made continuous, the lowest of starts from the
    continuous optimum, the parent's solution and the box's middle); a leaf fixes one part each and its design must pass
    verification. Relaxations are local solves, so
    the proof assumes each is solved globally (tests check it against enumerating every choice)."""
    req, free = nlp.req, nlp.req.free()
    values = [np.asarray(req.spec(*free[m]).values) for m in cats]
    x_cont = (nlp.lo + nlp.hi) / 2 if x_cont is None else x_cont

    def box(node):
        lo, hi = nlp.lo.copy(), nlp.hi.copy()
        for m, v, (a, b) in zip(cats, values, node):
            lo[m], hi[m] = v[a], v[b]
        return lo, hi

    def solve(node, parent=None):
        lo, hi = box(node)
        v, x = nlp.solve_box(lo, hi, [x_cont] + ([] if parent is None else [parent]))
        if all(a == b for a, b in node) and x is not None:
            res = nlp.verified(x)
            return (math.inf, None) if res is None else (res[2], (x, res))
        return v, x

    root = tuple((0, len(v) - 1) for v in values)
    tick = itertools.count()
    v, x = solve(root)
    heap, best, nodes = [(v, next(tick), root, x)], None, 1
    while heap:
        bound, _, node, x = heapq.heappop(heap)
        if best is not None and bound >= best[1][2] - 1e-12 or not math.isfinite(bound):
            break
        if all(a == b for a, b in node):
            best = x
            continue
        j = max(range(len(node)), key=lambda q: node[q][1] - node[q][0])  # the widest run, split at the relaxed value
        a, b = node[j]
        split = min(max(int(np.searchsorted(values[j], x[cats[j]])), a + 1), b)
        for run in ((a, split - 1), (split, b)):
            child = node[:j] + (run,) + node[j + 1:]
            cv, cx = solve(child, x)
            nodes += 1
            if math.isfinite(cv) and (best is None or cv < best[1][2] - 1e-12):
                heapq.heappush(heap, (cv, next(tick), child, cx))
    parts = {}
    if best is not None:
        for m in cats:
            i, j = free[m]
            sp = req.spec(i, j)
            parts[f"transmission.stages[{i}].{STAGE_NAMES[j]}"] = sp.parts[int(np.argmin(np.abs(np.asarray(sp.values)
                                                                                           - best[0][m])))]
    return best, parts, f"branch and bound over catalogue parts: {nodes} nodes, {nlp.solves} IPOPT solves"


STAGE_NAMES = ("crank_length", "coupler_length", "output_length", "output_angle")
