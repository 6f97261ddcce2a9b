"""Convex programs (cvxpy): the tendon finger's best isotropy over several targets.

Convex because, at fixed contact situations, f1, f2 and f1 − f2 (eq. 2) are affine in (α, ks) when
l1, l2, Ta and θ2₀ are fixed: R = −α and T2 = −ks(θ2 − θ2₀) enter linearly. So are the force
bounds and the fingertip margin of closing-ejection freedom. The minimax isotropy error is then an
LP and the least-squares error a QP; either is solved to a certified global optimum. The
expressions are the same :func:`synth.synthesis.problem.blocks` every other solver uses, applied to cvxpy
variables.
"""
from __future__ import annotations

import time

import numpy as np

from ..problem import Fixed, Requirements, blocks
from . import SolveResult

AFFINE_FREE = {"pulley_ratio", "distal_pulley_radius", "spring_stiffness"}


def applicable(req: Requirements) -> bool:
    """Tendon, best isotropy, no μ* requirement, and only α (or r2 with r1 fixed) and ks free."""
    if req.transmission != "tendon" or req.objective != "best_isotropy" or req.min_mu_star is not None \
            or req.tolerances:
        return False
    free = set(req.free_names())
    if not free or not free <= AFFINE_FREE:
        return False
    fixed = ("proximal_length", "distal_length", "proximal_pulley_radius", "actuation_torque", "spring_neutral_angle")
    return all(isinstance(req.params.get(n, Fixed(0.0)), Fixed) for n in fixed)


def solve(req: Requirements) -> SolveResult:
    """A tendon finger's best isotropy over its targets as an LP (max norm) or a QP (sum of squares) in (α, ks),
    certified."""
    import cvxpy as cp  # ~1.7 s to import: only where a convex program is solved

    lo, hi = req.bounds()
    span = np.where(hi > lo, hi - lo, 1.0)
    z = cp.Variable(len(lo))
    x = lo + cp.multiply(span, z)
    v = req.values(x)
    data = [np.asarray(t.data(), float) for t in req.targets]
    blk = blocks(req, v, data)
    b, iso = blk.hard, blk.isotropy
    cons = [z >= 0, z <= 1]
    for name, exprs in b.items():
        cons += [e >= 0 for e in exprs if isinstance(e, cp.Expression)]
        if any(float(e) < -1e-12 for e in exprs if not isinstance(e, cp.Expression)):
            return SolveResult("cvxpy", False, "INFEASIBLE", lo + 0.5 * span, message=f"{name} fails whatever α, ks")
    err = cp.hstack(iso)
    lp = req.norm == "max"
    obj = cp.Minimize(cp.max(cp.abs(err)) if lp else cp.sum_squares(err))
    prob = cp.Problem(obj, cons)
    solver = "CLARABEL"  # interior point, LP and QP alike; HiGHS prints a banner on stdout
    t0 = time.perf_counter()
    try:
        prob.solve(solver=solver)
    except cp.error.SolverError as e:  # numerically hopeless data: a failed solve, the NLP path takes over
        return SolveResult(f"cvxpy-{solver}", False, "SOLVER_ERROR", lo + 0.5 * span, message=str(e)[:200],
                           wall_time_s=time.perf_counter() - t0)
    wall = time.perf_counter() - t0
    ok = prob.status == cp.OPTIMAL
    zv = np.asarray(z.value if z.value is not None else np.full(len(lo), 0.5)).ravel()
    xs = lo + span * np.clip(zv, 0.0, 1.0)  # interior-point round-off can leave the box by ~1e-12
    stats = prob.solver_stats
    return SolveResult(f"cvxpy-{solver} ({'LP' if lp else 'QP'})", ok, prob.status.upper(), xs,
                       objective=float(prob.value) if ok else None,
                       n_iter=int(stats.num_iters or 0) if stats else 0, wall_time_s=wall,
                       message="certified global optimum (convex)" if ok else f"cvxpy status {prob.status}")
