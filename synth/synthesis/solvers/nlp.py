"""CasADi + IPOPT NLPs built once per requirement set, re-solved for new targets without rebuilding.

:class:`NLPProblem` is the problem (variables, blocks, objective; no solver), :class:`IpoptSolver` the
solver on it (options, multi-start, warm starts), as pymoo separates Problem and Algorithm.

Variables are the free parameters scaled to [0, 1] by their bounds; the target data ((k1, k2, θ2), k and θ of n
phalanges, or (x, y, ρ)) per target are NLP parameters. Constraints are the margin blocks of
:func:`synth.synthesis.blocks.blocks`; the semi-infinite ones are enforced on the requirement's θ2 grid. A synthesis's
main NLP hands IPOPT the sampled blocks (LAZY_BLOCKS) only where a solution needs them (:class:`IpoptSolver`'s
``lazy``): most of those rows are far from binding, and their kinks (the palm rows' max of two branches) cost IPOPT
more iterations than the rows that decide the design.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...model.ops import CASADI
from ..blocks import blocks, robust_blocks
from ..requirements import Requirements
from . import SolveResult, ipopt_stats

# mu_init and no MUMPS scaling cut the median linkage IOP solve from ~11 to ~5 ms (benchmarks/synthesis.py); MUMPS
# ordered by AMD (pivot order 0) instead of its automatic choice: the diagnosis's phase-one iterations ~35 % faster
IPOPT = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "record_time": False,
         "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 500, "ipopt.mu_init": 1e-3,
         "ipopt.mumps_permuting_scaling": 0, "ipopt.mumps_scaling": 0, "ipopt.mumps_pivot_order": 0,
         "show_eval_warnings": False}
# re-solving from a nearby optimum with its multipliers: 3 instead of 10 iterations per ε-front point
WARM = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-8, "ipopt.warm_start_bound_push": 1e-9,
        "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.warm_start_slack_bound_push": 1e-9}


_SAMPLED = ("linkage.assembly", "stability.closing_ejection_free", "closing.targets", "clearance.objects",
            "clearance.palm")
# the sampled blocks `main_nlp` leaves to the working set (IpoptSolver's lazy), at the design and at each corner of a
# tolerance box (robust synthesis: 2^k copies of them, most far from binding)
LAZY_BLOCKS = _SAMPLED + tuple(f"robust.{b}" for b in _SAMPLED)
LAZY_NEAR = 0.05  # when a solution violates a lazy row, every lazy row within this margin (scaled) of it joins too
LAZY_TOL = 1e-10  # a row outside the working set counts as met down to −this (IPOPT's constr_viol_tol)
LAZY_ROUNDS = 4  # working sets tried per start before the full NLP
SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class NLPSpec:
    """What an :class:`NLPProblem` builds beyond the requirement set's own blocks.

    ``objective``:
      - "feasible": stay near the start (a regulariser) — used with exact isotropy as a constraint
      - "isotropy_max" / "isotropy_sum_squares": best isotropy over the targets
      - "margin:<block>": maximise the smallest margin of one block (best achievable value)
      - a callable(x_si, v) → CasADi expression to minimise (the μ* surrogate)
    ``exact_isotropy``: impose f1 = f2 at every target. ``drop``: blocks left out.
    ``extra``: more blocks, name → callable(x_si, v, isotropy_errors) → list of margins ≥ 0.
    ``pull``: names → (reference value, scale) (SI); adds PULL·Σ((value − ref)/scale)² to the objective, a
    tie-break towards a reference design (the catalogue search uses the continuous optimum).
    ``params``: a CasADi SX column of further NLP parameters that ``objective`` and ``extra`` may use
    (e.g. the ε of an ε-constraint front); their values go to :meth:`IpoptSolver.solve` (default 0).
    ``aux``: an SX column of further free variables (unbounded, started at 0) that ``extra`` may use,
    and ``augment`` an expression of them and ``params`` added to the objective (e.g. the slack
    reward of an augmented ε-constraint).
    ``alt``: a second objective, callable(x_si, v) → CasADi expression, on the same constraints: the NLP gets one more
    parameter w (last, after ``params``) and minimises f + w (alt − f), f the objective above; w = 0 (the default)
    leaves f exactly as without ``alt`` (alt must be finite), w = 1 minimises alt (the most compact design beside the
    best isotropy, without a second NLP).
    """

    objective: object = "feasible"
    exact_isotropy: bool = True
    drop: tuple = ()
    extra: dict | None = None
    pull: dict | None = None
    params: object = None
    aux: object = None
    augment: object = 0
    alt: object = None


class NLPProblem:
    """min f(x) s.t. margins ≥ 0, isotropy (optionally) = 0, lo ≤ x ≤ hi, built once in CasADi; no solver.

    Variables z = (x scaled to [0, 1], [t], aux); parameters (target data, x0, ``spec.params``).
    """

    PULL = 1e-6

    def __init__(self, req: Requirements, spec: NLPSpec = NLPSpec()):
        import casadi as ca  # here, not at import: commands that solve no NLP start faster

        self.req, self.spec = req, spec
        lo, hi = req.bounds()
        self.lo, self.span = lo, np.where(hi > lo, hi - lo, 1.0)  # lo = hi: a one-part catalogue relaxed
        n = len(lo)
        xs = ca.SX.sym("x", n)
        t = ca.SX.sym("t")  # epigraph variable for max-type objectives
        sizes = [len(t.data()) for t in req.targets]  # (k1, k2, θ2), k and θ of n phalanges, or (x, y, ρ)
        p = ca.SX.sym("p", sum(sizes))
        x_si = self.lo + self.span * xs
        v = req.values(x_si)
        ends = np.cumsum([0] + sizes)
        data = [p[int(a):int(b)] for a, b in zip(ends[:-1], ends[1:])]
        blk = blocks(req, v, data, CASADI)
        iso, iso_exact, b = blk.isotropy, blk.isotropy_exact, dict(blk.hard)
        for name, fn in (spec.extra or {}).items():
            b[name] = fn(x_si, v, iso)
        self.block_names = []
        g, lbg, ubg = [], [], []

        def add(name, exprs, lower, upper):
            for e in exprs:
                g.append(e)
                lbg.append(lower)
                ubg.append(upper)
                self.block_names.append(name)

        for name, exprs in b.items():
            if name not in spec.drop:
                add(name, exprs, 0.0, ca.inf)
        if spec.exact_isotropy:
            add("isotropy", iso_exact, 0.0, 0.0)
        use_t = False
        x0_ref = ca.SX.sym("x0", n)
        objective = spec.objective
        if objective == "feasible":
            f = 1e-3 * ca.sumsqr(xs - x0_ref)
        elif objective == "isotropy_max":
            add("objective", [t - e for e in iso] + [t + e for e in iso], 0.0, ca.inf)
            f, use_t = t, True
        elif objective == "isotropy_sum_squares":
            f = ca.sumsqr(ca.vertcat(*iso))
        elif isinstance(objective, str) and objective.startswith("margin:"):
            add("objective", [e - t for e in b[objective[7:]]], 0.0, ca.inf)
            f, use_t = -t, True
        else:
            f = objective(x_si, v)
        for name, (ref, scale) in (spec.pull or {}).items():
            f = f + self.PULL * ((v[req.parameter(name).symbol] - ref) / scale) ** 2
        f = f + spec.augment
        extra_p = ca.SX(0, 1) if spec.params is None else spec.params
        if spec.alt is not None:
            w = ca.SX.sym("w")
            f = f + w * (spec.alt(x_si, v) - f)
            extra_p = ca.vertcat(extra_p, w)
        self.use_t = use_t
        aux = ca.SX(0, 1) if spec.aux is None else spec.aux
        z = ca.vertcat(xs, t, aux) if use_t else ca.vertcat(xs, aux)
        self.n, self.n_tail = n, int(use_t) + aux.shape[0]  # z = (x scaled, [t], aux)
        self.param_values = np.zeros(extra_p.shape[0])
        self.nlp = {"x": z, "p": ca.vertcat(p, x0_ref, extra_p), "f": f, "g": ca.vertcat(*g) if g else ca.SX(0, 1)}
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.lbx = np.r_[np.zeros(n), np.full(self.n_tail, -np.inf)]
        self.ubx = np.r_[np.ones(n), np.full(self.n_tail, np.inf)]
        self.g_fun = ca.Function("g", [z, self.nlp["p"]], [self.nlp["g"]])
        self.f_fun = ca.Function("f", [z, self.nlp["p"]], [self.nlp["f"]])
        self._g_jac = None

    @property
    def g_jac(self):
        """∂g/∂z as a CasADi Function of (z, p), for other solvers (benchmarks/synthesis.py's SLSQP); built when first
        asked for (it took 15 % of building the README's main NLP)."""
        if self._g_jac is None:
            import casadi as ca

            z, p = self.nlp["x"], self.nlp["p"]
            self._g_jac = ca.Function("g_jac", [z, p], [ca.jacobian(self.nlp["g"], z)])
        return self._g_jac

    def starts(self, k: int, seed: int = 0, pool: int = 1000) -> list[np.ndarray]:
        """The user's starts (or mid-bounds) first, then the k − 1 least-violating of `pool` seeded
        random points in the box (a linkage that does not close at a start stalls IPOPT)."""
        first = []
        for name in self.req.free_names():
            s = self.req.params[name]
            first.append(0.5 if s.start is None else (s.start - s.lo) / max(s.hi - s.lo, 1e-300))
        if k <= 1:
            return [np.array(first)]
        rng = np.random.default_rng(seed)
        cand = rng.uniform(0.02, 0.98, (pool, self.n))
        data = self.data()
        names = np.array(self.block_names, dtype=object)
        keep = ~np.isin(names, ["objective", "isotropy"])
        zz = np.c_[cand, np.zeros((pool, self.n_tail))]
        ps = np.c_[np.tile(data, (pool, 1)), cand, np.tile(self.param_values, (pool, 1))]

        def violation(rows, idx):  # Σ over the rows of each candidate's violation (NaN: 1e6), every candidate in one call
            import casadi as ca

            z, p = self.nlp["x"], self.nlp["p"]
            f = ca.Function("g_rows", [z, p], [self.nlp["g"][np.flatnonzero(rows).tolist()]])
            g = f.map(len(idx))(zz[idx].T, ps[idx].T).full()
            return np.where(np.isfinite(g), np.maximum(self.lbg[rows][:, None] - g, 0.0), 1e6).sum(axis=0)

        # the score on the rows outside LAZY_BLOCKS is a lower bound of the whole one: only candidates whose bound is
        # within the (k − 1)-th best whole score so far need the whole rows, and the order found is the same
        cheap = keep & ~np.isin(names, LAZY_BLOCKS)
        everything = np.arange(pool)
        score = np.full(pool, np.inf)
        if cheap.sum() == keep.sum():
            score = violation(keep, everything)
        else:
            bound = violation(cheap, everything)
            by_bound = np.argsort(bound, kind="stable")
            first_few = by_bound[: 16 * k]
            score[first_few] = violation(keep, first_few)
            rest = by_bound[16 * k:][bound[by_bound[16 * k:]] <= np.sort(score)[k - 2]]
            if rest.size:
                score[rest] = violation(keep, rest)
        order = np.argsort(score, kind="stable")[: k - 1]
        return [np.array(first)] + [cand[i] for i in order]

    def data(self) -> np.ndarray:
        """The targets' data, flattened: (k1, k2, θ2) or (x, y, ρ) per target (SI), the default values of the NLP's
        target parameters."""
        return np.array([x for t in self.req.targets for x in t.data()], float)

    def g_at(self, x_si, data=None) -> np.ndarray:
        """The constraint values at the design x (SI), with t and aux at 0."""
        xs = (np.asarray(x_si) - self.lo) / self.span
        data = self.data() if data is None else data
        return np.array(self.g_fun(np.r_[xs, np.zeros(self.n_tail)], np.r_[data, xs, self.param_values])).ravel()

    def violations(self, x_si, data=None) -> dict[str, float]:
        """Worst violation of each block at x (positive = violated)."""
        gv = self.g_at(x_si, data)
        out: dict[str, float] = {}
        for name, val, lo_, hi_ in zip(self.block_names, gv, self.lbg, self.ubg):
            if name == "objective":
                continue
            out[name] = max(out.get(name, 0.0), float(max(lo_ - val, val - hi_, 0.0)))
        return out


class IpoptSolver:
    """IPOPT on an :class:`NLPProblem`: its options, multi-start, and warm starts from an earlier result.

    ``lazy``: blocks whose rows IPOPT sees only once needed (a working set, as an exchange method for semi-infinite
    constraints): each start is solved without them, every row is checked at the solution, and the rows it violates
    (with the lazy rows within LAZY_NEAR of it) join the set for a re-solve from there. A solution meeting every row
    is a KKT point of the whole NLP (the rows left out have zero multipliers). A start whose working-set solve fails,
    or that needs more than LAZY_ROUNDS sets, is solved on the whole NLP from its own start, as without ``lazy``.
    """

    def __init__(self, problem: NLPProblem, max_iter: int | None = None, lazy: tuple = ()):
        self.problem = problem
        self._opts = IPOPT | ({"ipopt.max_iter": max_iter} if max_iter else {})
        self._warm_opts = self._opts | WARM
        self._solver = self._warm_solver = self._working = None
        self._left = np.isin(np.array(problem.block_names, dtype=object), list(lazy))
        self.rows = np.flatnonzero(~self._left) if self._left.any() else None  # the working set (None: every row)
        if self.rows is None:
            self._solver = self.solver

    @property
    def solver(self):
        """IPOPT on the whole NLP (built when first needed)."""
        if self._solver is None:
            import casadi as ca

            self._solver = ca.nlpsol("synth", "ipopt", self.problem.nlp, self._opts)
        return self._solver

    def _on_rows(self):
        """IPOPT on the working set's rows (rebuilt when the set grows)."""
        if self._working is None or self._working[0] is not self.rows:
            import casadi as ca

            pb = self.problem
            nlp = pb.nlp | {"g": pb.nlp["g"][self.rows.tolist()]}
            self._working = (self.rows, ca.nlpsol("synth_rows", "ipopt", nlp, self._opts))
        return self._working[1]

    def _lazy(self, z0, p, lbz, ubz, give_up=None):
        """One start on working sets (class docstring): (solution with lam_g over every row, stats, iterations).
        ``give_up``: asked when a working set finds no feasible point (its rows are some of the NLP's): True ends
        the start there, with that solve's result, instead of solving the whole NLP."""
        pb, iters, z = self.problem, 0, z0
        for _ in range(LAZY_ROUNDS):
            rows, solver = self.rows, self._on_rows()
            sol = solver(x0=z, p=p, lbx=lbz, ubx=ubz, lbg=pb.lbg[rows], ubg=pb.ubg[rows])
            st = ipopt_stats(solver)
            iters += st.get("iter_count", 0)
            if st["return_status"] not in SOLVED:
                if give_up is not None and give_up():
                    return _every_row(sol, rows, len(pb.lbg)), st, iters
                break
            z = np.array(sol["x"]).ravel()
            gv = np.array(pb.g_fun(z, p)).ravel()
            bad = ~(np.fmax(pb.lbg - gv, gv - pb.ubg) <= LAZY_TOL)  # NaN counts as violated
            bad[rows] = False
            if not bad.any():
                return _every_row(sol, rows, len(pb.lbg)), st, iters
            near = self._left & (gv - pb.lbg < LAZY_NEAR)
            self.rows = np.union1d(rows, np.flatnonzero(bad | near))
        sol = self.solver(x0=z0, p=p, lbx=lbz, ubx=ubz, lbg=pb.lbg, ubg=pb.ubg)
        st = ipopt_stats(self.solver)
        return sol, st, iters + st.get("iter_count", 0)

    def solve(self, data=None, starts: int | None = None, x0s=None, lbx=None, ubx=None, params=None,
              warm: SolveResult | None = None, give_up=None, t_max: float | None = None) -> SolveResult:
        """Multi-start solve; the best feasible point wins (else the least violating).

        ``lbx``/``ubx`` narrow the box of the free parameters, in the scaled coordinates [0, 1];
        ``params`` are the values of the constructor's ``params``. ``warm``: one start from that
        earlier result of this NLP, with its multipliers (for a sequence of nearby problems).
        ``give_up``: called after each start while none has found a feasible point (and after a working set of one
        that finds none, `_lazy`); True ends the multi-start there (``starts`` of the result says how many ran).
        ``t_max``: an upper bound on the epigraph variable t of a max-type objective.
        """
        pb = self.problem
        if params is not None:
            pb.param_values = np.asarray(params, float).ravel()
        data = pb.data() if data is None else np.asarray(data, float)
        lbz, ubz = pb.lbx.copy(), pb.ubx.copy()
        if lbx is not None:
            lbz[: pb.n], ubz[: pb.n] = lbx, ubx
        if t_max is not None:
            ubz[pb.n] = t_max
        kw = {}
        if warm is not None and warm.duals is not None:
            if self._warm_solver is None:
                import casadi as ca

                self._warm_solver = ca.nlpsol("synth_warm", "ipopt", pb.nlp, self._warm_opts)
            z0, kw["lam_x0"], kw["lam_g0"] = warm.duals
            x0s = [z0[: pb.n]]
        x0s = pb.starts(starts or pb.req.starts) if x0s is None else x0s
        best = None
        t0 = time.perf_counter()
        iters = 0
        ran = 0
        for x0 in x0s:
            if best is not None and best[0][0] and give_up is not None and give_up():
                break
            ran += 1
            z0 = warm.duals[0] if kw else np.r_[x0, np.zeros(pb.n_tail)]
            p = np.r_[data, x0, pb.param_values]
            if kw:
                sol = self._warm_solver(x0=z0, p=p, lbx=lbz, ubx=ubz, lbg=pb.lbg, ubg=pb.ubg, **kw)
                st = ipopt_stats(self._warm_solver)
                iters += st.get("iter_count", 0)
            elif self.rows is None:
                sol = self.solver(x0=z0, p=p, lbx=lbz, ubx=ubz, lbg=pb.lbg, ubg=pb.ubg)
                st = ipopt_stats(self.solver)
                iters += st.get("iter_count", 0)
            else:
                sol, st, n = self._lazy(z0, p, lbz, ubz, give_up if best is None or best[0][0] else None)
                iters += n
            # g and f afresh at the point returned: after an error (Invalid_Number_Detected) IPOPT hands back zeros
            zr = np.array(sol["x"]).ravel()
            gv = np.array(pb.g_fun(zr, p)).ravel()
            viol = float(np.max(np.r_[0.0, pb.lbg - gv, gv - pb.ubg]))
            f = float(pb.f_fun(zr, p))
            if not (np.isfinite(viol) and np.isfinite(f)):  # NaN compares False: never count it as feasible
                viol = np.inf
            key = (viol > 1e-7, f if viol <= 1e-7 else viol)
            if best is None or key < best[0]:
                z = np.array(sol["x"]).ravel()
                best = (key, z, st["return_status"], viol, f, (z, np.array(sol["lam_x"]).ravel(),
                                                               np.array(sol["lam_g"]).ravel()))
        (infeasible, _), z, status, viol, f, duals = best
        x = pb.lo + pb.span * np.clip(z[: pb.n], 0.0, 1.0)  # IPOPT relaxes bounds by ~1e-8
        return SolveResult("casadi-ipopt", not infeasible, status, x, objective=f,
                           n_iter=iters, wall_time_s=time.perf_counter() - t0, max_violation=viol,
                           starts=ran, epigraph=float(z[pb.n]) if pb.use_t else None, duals=duals)


def _every_row(sol, rows, m: int) -> dict:
    """A working set's solution with lam_g over all m rows of the NLP (0 on the rows left out)."""
    lam = np.zeros(m)
    lam[rows] = np.array(sol["lam_g"]).ravel()
    return {"x": sol["x"], "lam_x": sol["lam_x"], "lam_g": lam}


def ipopt(req: Requirements, spec: NLPSpec = NLPSpec(), max_iter: int | None = None, lazy: tuple = ()) -> IpoptSolver:
    """The NLP of `req` under `spec`, ready to solve with IPOPT (``lazy``: as IpoptSolver's)."""
    return IpoptSolver(NLPProblem(req, spec), max_iter, lazy)


def robust_extra(req: Requirements) -> dict:
    """The corner-scenario blocks of robust synthesis (problem.robust_blocks) as NLP extras, built once
    per NLP and shared by its blocks."""
    if not req.tolerances:
        return {}
    data = [np.asarray(t.data(), float) for t in req.targets]
    lo, hi = req.bounds()
    names = list(robust_blocks(req, req.values(0.5 * (lo + hi)), data))
    cache: dict = {}

    def block(k):
        def f(x, v, iso):
            if cache.get("v") is not v:
                cache.update(v=v, b=robust_blocks(req, v, data, CASADI))
            return cache["b"][k]
        return f

    return {k: block(k) for k in names}
