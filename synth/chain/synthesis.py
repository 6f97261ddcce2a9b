"""Synthesis of n-phalanx tendon fingers: pulley radii from requirements, each design verified by the analysis.

With the lengths, springs and contact situations fixed, every force is affine in the transmission coefficients
c_i = r_i/r_1 (i = 2..n): f = J⁻ᵀ (Ta e_1 + Σ_i c_i Ta e_i + T). So the best isotropy under force bounds,
min_c max_targets (max_i f_i − min_i f_i), is a linear program (cvxpy + HiGHS); catalogue radii are enumerated.
r_1 is fixed: the forces depend on the ratios only.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..problem import Fixed, Free, FromCatalogue
from ..solvers.catalogue import _quiet_stdout
from .analysis import isotropy_error
from .model import Chain, ChainDesign, ChainSprings, ChainTendon, contact_jacobian, range_grid, solve_upper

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

    def to_dict(self) -> dict:
        d = self.design
        return {"success": self.success, "message": self.message, "solver": self.solver, "status": self.status,
                "wall_time_s": self.wall_time_s, "phalanges": None if d is None else d.n,
                "design": None if d is None else d.to_dict(),
                "verification": {"forces": [list(f) for f in self.forces], "isotropy_error": self.isotropy_error,
                                 "requirements": {k: {"met": c.met, "value": c.value, "comparison": c.comparison,
                                                      "bound": c.bound} for k, c in self.checks.items()}},
                "parts": self.parts}


def verify_chain(req, design) -> tuple[ChainDesign, list, float, dict[str, ChainCheck]]:
    """The design (or a tendon's radii), its forces at every target by the analysis model, and each requirement
    checked; CannotAssemble (an InputError) where a stage does not close at a target."""
    d = design if isinstance(design, ChainDesign) else \
        ChainDesign(req.chain, ChainTendon(tuple(float(r) for r in design)), req.springs, req.torque)
    forces = [d.forces(k, th) for k, th in req.targets]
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
        grid = range_grid(d.chain, _per_joint(RANGE_CHECK, d.n - 1))
        low = float(d.transmission.closure_margin(d.chain, grid).min())
        checks["closure.range"] = ChainCheck(low > 0, low, ">", 0.0)
    return d, forces, float(isotropy_error(F).max()), checks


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
    return ChainOutcome(not failed, msg, solver, status, wall, d, tuple(tuple(float(x) for x in f) for f in forces),
                        iso, checks, parts)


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
        """(stage, parameter) of every free parameter, in the order of the NLP's x."""
        return [(i, j) for i, (specs, _) in enumerate(self.stages) for j, s in enumerate(specs) if isinstance(s, Free)]

    def linkage(self, x):
        """The numeric cascade for the free vector x."""
        from ..transmissions import Linkage
        from .model import ChainLinkage

        vals = [[s.value if isinstance(s, Fixed) else None for s in specs] for specs, _ in self.stages]
        for (i, j), v in zip(self.free(), x):
            vals[i][j] = float(v)
        return ChainLinkage(tuple(Linkage(*v, mode) for v, (_, mode) in zip(vals, self.stages)))


def synthesize_cascade(req: CascadeRequirements) -> ChainOutcome:
    """The stage lengths and angles of best isotropy under the force bounds, every stage closing at every target
    (CasADi/IPOPT from STARTS starts); the best result that the analysis model verifies is reported."""
    import casadi as ca

    from ..ops import CASADI
    from ..transmissions.linkage import MODES
    from .model import cascade_symbolic

    t0 = time.perf_counter()
    free = req.free()
    opti = ca.Opti()
    x = opti.variable(len(free)) if free else None
    t = opti.variable()
    params, k = [], 0
    for specs, mode in req.stages:
        row = []
        for s in specs:
            if isinstance(s, Free):
                row.append(x[k])
                opti.subject_to(opti.bounded(s.lo, x[k], s.hi))
                k += 1
            else:
                row.append(s.value)
        params.append((*row, MODES[mode]))
    n, Ta = req.chain.n, req.torque
    for kk, th in req.targets:
        coef, disc = cascade_symbolic(params, req.chain.lengths, th, CASADI)
        for dsc in disc:
            opti.subject_to(dsc >= DISC_MIN)
        B = np.linalg.inv(contact_jacobian(kk, th, req.chain.lengths).T)
        T = np.zeros(n) if req.springs is None else req.springs.torques(th)
        tau = ca.vertcat(*[coef[i] * Ta + T[i] for i in range(n)])
        f = ca.mtimes(ca.DM(B), tau)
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
    rng = np.random.default_rng(0)
    lo = np.array([req.stages[i][0][j].lo for i, j in free])
    hi = np.array([req.stages[i][0][j].hi for i, j in free])
    first = np.array([req.stages[i][0][j].start if req.stages[i][0][j].start is not None
                      else (req.stages[i][0][j].lo + req.stages[i][0][j].hi) / 2 for i, j in free])
    best, tried, iters = None, 0, 0
    for s in range(STARTS if free else 1):
        if free:
            opti.set_initial(x, first if s == 0 else rng.uniform(lo, hi))
        opti.set_initial(t, 1.0)
        tried += 1
        try:
            sol = opti.solve()
            xs = np.atleast_1d(sol.value(x)) if free else np.zeros(0)
        except RuntimeError:
            continue
        finally:
            iters += int(opti.stats().get("iter_count", 0))
        try:
            d = ChainDesign(req.chain, req.linkage(xs), req.springs, req.torque)
            res = verify_chain(req, d)
        except InputError:
            continue
        if all(c.met for c in res[3].values()) and (best is None or res[2] < best[1][2]):
            best = (xs, res)
    wall = time.perf_counter() - t0
    solver = f"CasADi/IPOPT, {tried} start(s), {iters} iterations"
    if best is None:
        return ChainOutcome(False, "no start reached a design that meets every force bound with every stage closing "
                            "at every target and over the joint range ([finger] limits, or 0..90 deg): widen the "
                            "stages' bounds, the force bounds or narrow the limits", solver, "infeasible",
                            wall, None, (), None, {}, {})
    d, forces, iso, checks = best[1]
    return ChainOutcome(True, "", solver, "optimal", wall, d, tuple(tuple(float(v) for v in f) for f in forces), iso,
                        checks, {})
