"""Convex programs (cvxpy): a tendon finger's best isotropy over several targets.

Convex because, at fixed contact situations, every force f = J⁻ᵀ τ is affine in the transmission coefficients
c_i = r_i/r_1 (r_1 fixed) and in the spring stiffnesses when the lengths, Ta and the neutral angles are fixed:
τ_i = c_i Ta − ks_i (θ_i − θ_i0) (for 2 phalanges c_2 = α, eq. 2). So are the force bounds and the fingertip
margin of closing-ejection freedom. The minimax isotropy error (max_i f_i − min_i f_i, |f1 − f2| for 2) is then an
LP and the least-squares error a QP; either is solved to a certified global optimum. The expressions are the same
:func:`synth.synthesis.blocks.blocks` every other solver uses, applied to cvxpy variables.
"""
from __future__ import annotations

import time

import numpy as np

from ..blocks import blocks
from ..requirements import Fixed, Requirements
from . import SolveResult, quiet_stdout


def affine_free(req: Requirements) -> set[str]:
    """The parameters every force is affine in, the others fixed: α (or r2) and ks for 2 phalanges; r_2..r_n and the
    spring stiffnesses of joints 2..n for n."""
    if req.n == 2:
        return {"pulley_ratio", "distal_pulley_radius", "spring_stiffness"}
    return {p.name for p in req.parameters() if p.slot[0] in ("radii", "stiffness") and p.slot[1:] != (0,)
            or p.slot[0] == "stiffness"}


def applicable(req: Requirements) -> bool:
    """Tendon, best isotropy, no μ* requirement, and only the affine parameters free (the rest fixed)."""
    if req.transmission != "tendon" or req.objective != "best_isotropy" or req.min_mu_star is not None \
            or req.tolerances:
        return False
    free = set(req.free_names())
    affine = affine_free(req)
    if not free or not free <= affine:
        return False
    return all(isinstance(s, Fixed) for n, s in req.params.items() if n not in affine)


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
    solver = "HIGHS" if lp else "CLARABEL"  # the LP at a vertex (exact), the QP by interior point
    t0 = time.perf_counter()
    try:
        with quiet_stdout():
            prob.solve(solver=solver)
    except cp.error.SolverError as e:  # numerically hopeless data: a failed solve, the NLP path takes over
        return SolveResult(f"cvxpy-{solver}", False, "SOLVER_ERROR", lo + 0.5 * span, message=str(e)[:200],
                           wall_time_s=time.perf_counter() - t0)
    wall = time.perf_counter() - t0
    ok = prob.status == cp.OPTIMAL
    zv = np.asarray(z.value if z.value is not None else np.full(len(lo), 0.5)).ravel()
    xs = lo + span * np.clip(zv, 0.0, 1.0)  # round-off can leave the box by ~1e-12
    stats = prob.solver_stats
    return SolveResult(f"cvxpy-{solver} ({'LP' if lp else 'QP'})", ok, prob.status.upper(), xs,
                       objective=float(prob.value) if ok else None,
                       n_iter=int(stats.num_iters or 0) if stats else 0, wall_time_s=wall,
                       message="certified global optimum (convex)" if ok else f"cvxpy status {prob.status}")
