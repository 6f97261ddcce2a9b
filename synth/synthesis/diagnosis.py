"""Why a requirement set is infeasible, in a few solves: one NLP for every question the diagnosis asks.

The answer is the deletion filter's (:func:`synth.synthesis.synthesize._deletion_filter`, kept as the oracle): drop
each hard requirement in turn and keep it out if the rest stays infeasible, then each remaining requirement's best
achievable margin with the others met. That filter built a new NLP for every test and proved each "still
infeasible" by a multi-start that failed slowly, in IPOPT's restoration phase. Here:

- One NLP, built once, asks every question. Each row m_i(x) ≥ 0 of a requirement's block b becomes
  m_i − w_b t + s_i ≥ 0, with its slack s_i and the block's weight w_b; a block is dropped by a parameter that
  makes its rows 0 (so that no NaN of a dropped row reaches IPOPT, which would change its path) with free bounds,
  made elastic by letting its slacks ≥ 0 cost 1, made the objective by w_b = 1 and maximising t. Only bounds and
  NLP parameters change between questions.
- A feasibility test is an elastic (phase-one) solve, min Σ s_i over the kept rows, from the filter's own starts:
  the ℓ1 violation IPOPT's restoration phase minimises, without the failed solve around it. It converges instead
  of failing slowly. "Infeasible" means that every one of the filter's starts ends at a positive violation (as
  the filter's verdict rests on all its starts failing). "Feasible" needs one point: a start that meets every kept
  row within FEAS_TOL answers without a solve, and a solve ends (IPOPT's iteration callback) at its first iterate
  that meets them, since the proximal term of the objective would only move it on. (One slack per block, the
  largest violation of its rows, was tried first: from the same starts it stopped at positive local minima where
  the plain solve finds a design, and 2 of 12 answers of the corpus changed.)
- Every point evaluated (the 1000 seeded candidates the starts are drawn from, each start, each solve's end) is
  kept with the blocks it meets: it proves feasible every set of those blocks, whatever question it was found for.
  Once a set is proven infeasible, every set that holds it is too.
- A guess first (:meth:`Filter.conflict`): the filter run on what is known, any set no point meets taken as
  infeasible. The guess is then tested: if infeasible, it lies inside every set the filter drops a block for and
  the filter's answers follow without another solve (one proof for the whole conflict); if a point meets it, the
  guess is made again with that point known.
- The filter's tests are asked in another order (:func:`deletion_filter`): from the shortest tail of the block
  list, where the answers are "feasible" and cheap, so that each block of the conflict costs at most one infeasible
  solve.

The margin solves are the filter's, on the same NLP: the same starts (the user's start, then the least violating of
the same seeded pool, scored on the rows the question keeps) and the same objective.
"""
from __future__ import annotations

import time

import numpy as np

from ..model.ops import CASADI
from .blocks import blocks
from .requirements import Requirements
from .solvers import SolveResult, ipopt_stats
from .solvers.nlp import IPOPT

FEAS_TOL = 1e-7  # as IpoptSolver: a point is feasible when no kept row is violated by more than this


class DiagnosisNLP:
    """The requirement set's rows, by block, with a slack and a weight per block (module docstring); no solve yet."""

    def __init__(self, req: Requirements, extra: dict, present: list[str]):
        import casadi as ca

        self.req, self.present = req, list(present)
        lo, hi = req.bounds()
        self.lo, self.span = lo, np.where(hi > lo, hi - lo, 1.0)
        n = self.n = len(lo)
        xs = ca.SX.sym("x", n)
        t = ca.SX.sym("t")
        sizes = [len(tg.data()) for tg in req.targets]
        p = ca.SX.sym("p", sum(sizes))
        x_si = self.lo + self.span * xs
        v = req.values(x_si)
        ends = np.cumsum([0] + sizes)
        data = [p[int(a):int(b)] for a, b in zip(ends[:-1], ends[1:])]
        blk = blocks(req, v, data, CASADI)
        b = dict(blk.hard)
        for name, fn in (extra or {}).items():
            b[name] = fn(x_si, v, blk.isotropy)
        self.names = [k for k, rows in b.items() if len(rows)]
        nb = len(self.names)
        nrows = sum(len(b[k]) for k in self.names)
        s = ca.SX.sym("s", nrows)  # one slack per row, as IPOPT's own restoration phase (ℓ1 of the violation)
        w = ca.SX.sym("w", nb)  # 1: this block is the objective (its rows ≥ t)
        c = ca.SX.sym("c", nb)  # the cost of each block's slack (elastic tests)
        rho, tau = ca.SX.sym("rho"), ca.SX.sym("tau")
        on = ca.SX.sym("on", nb)  # 0: the block is dropped, its rows are 0 (no NaN of theirs reaches IPOPT)
        x0 = ca.SX.sym("x0", n)
        raw, rows, self.row_block, cost = [], [], [], []
        for j, name in enumerate(self.names):
            for e in b[name]:
                i = len(rows)
                raw.append(e)
                rows.append(ca.if_else(on[j], e - w[j] * t + s[i], 0.0))
                cost.append(c[j] * s[i])
                self.row_block.append(j)
        self.row_block = np.array(self.row_block, int)
        f = -tau * t + ca.sum1(ca.vertcat(*cost)) + rho * 1e-3 * ca.sumsqr(xs - x0)
        z = ca.vertcat(xs, t, s)
        self.p_all = ca.vertcat(p, x0, w, c, rho, tau, on)
        self.nlp = {"x": z, "p": self.p_all, "f": f, "g": ca.vertcat(*rows)}
        self._stop = _stop_callback(z.shape[0], nrows, self.p_all.shape[0])
        self.solver = ca.nlpsol("synth_diagnosis", "ipopt", self.nlp, IPOPT | {"iteration_callback": self._stop})
        self.raw_fun = ca.Function("raw", [xs, p], [ca.vertcat(*raw)])
        self.data = np.array([x for tg in req.targets for x in tg.data()], float)
        self.nb = nb
        self._pool = None
        self.met = np.zeros((0, nb), bool)  # per point evaluated so far: which blocks it meets (certificates)
        self.solves = 0
        self.iterations = 0

    # -- rows and starts ----------------------------------------------------------------------------
    def kept_rows(self, keep) -> np.ndarray:
        """Rows of the blocks in ``keep`` and of every block outside ``present`` (the filter never drops those)."""
        on = np.array([nm in keep or nm not in self.present for nm in self.names])
        return on[self.row_block]

    def raw(self, xs) -> np.ndarray:
        return np.array(self.raw_fun(xs, self.data)).ravel()

    def _note(self, g: np.ndarray) -> None:
        """Record which blocks the points of rows ``g`` (rows × points, or one point's rows) meet within FEAS_TOL."""
        ok = np.nan_to_num(np.asarray(g, float).reshape(len(self.row_block), -1), nan=-np.inf) >= -FEAS_TOL
        met = np.ones((ok.shape[1], self.nb), bool)
        for j in range(self.nb):
            met[:, j] = ok[self.row_block == j].all(axis=0)
        self.met = np.vstack([self.met, met])

    def certified(self, keep) -> bool:
        """Whether a point evaluated so far (seeded pool, start, or any solve's end) meets every row ``keep``
        keeps: a design that proves the set feasible, whatever question it was found for."""
        on = np.array([nm in keep or nm not in self.present for nm in self.names])
        return bool(self.met[:, on].all(axis=1).any())

    def pool(self, pool: int = 1000, seed: int = 0):
        """The seeded candidates of NLPProblem.starts and every row at each (computed once)."""
        if self._pool is None:
            rng = np.random.default_rng(seed)
            cand = rng.uniform(0.02, 0.98, (pool, self.n))
            g = np.array(self.raw_fun.map(pool)(cand.T, np.tile(self.data, (pool, 1)).T))
            self._pool = cand, g
            self._note(g)
        return self._pool

    def starts(self, rows: np.ndarray, k: int) -> list[np.ndarray]:
        """NLPProblem.starts on the rows ``rows`` (a mask): the user's starts first, then the k − 1 least violating."""
        first = []
        for name in self.req.free_names():
            sp = self.req.params[name]
            first.append(0.5 if sp.start is None else (sp.start - sp.lo) / max(sp.hi - sp.lo, 1e-300))
        if k <= 1:
            return [np.array(first)]
        cand, g = self.pool()
        g = g[rows]
        score = np.where(np.isfinite(g), np.maximum(-g, 0.0), 1e6).sum(axis=0)
        order = np.argsort(score, kind="stable")[: k - 1]
        return [np.array(first)] + [cand[i] for i in order]

    # -- solves ---------------------------------------------------------------------------------------
    def _run(self, rows, x0, w, c, rho, tau, t_free, elastic, stop=None):
        """One IPOPT solve of the question (rows kept, weights, costs); ``stop``: rows (a mask) whose first iterate
        that meets them all within FEAS_TOL ends the solve (a feasibility test needs no more)."""
        nb, n = self.nb, self.n
        lbg = np.where(rows, 0.0, -np.inf)
        ubg = np.full(rows.shape, np.inf)
        nr = len(self.row_block)
        lbx = np.r_[np.zeros(n), -np.inf if t_free else 0.0, np.zeros(nr)]
        ubx = np.r_[np.ones(n), np.inf if t_free else 0.0, np.where(elastic[self.row_block] & rows, np.inf, 0.0)]
        on = np.zeros(nb)
        np.maximum.at(on, self.row_block, rows.astype(float))
        p = np.r_[self.data, x0, w, c, rho, tau, on]
        z0 = np.r_[x0, 0.0, np.zeros(nr)]
        if elastic.any():  # start each elastic slack at its row's violation there
            viol = np.nan_to_num(np.maximum(-self.raw(x0), 0.0), nan=1.0, posinf=1.0)
            z0[n + 1:] = np.where(elastic[self.row_block] & rows, viol, 0.0)
        kept = np.flatnonzero(stop) if stop is not None else None

        def met(z, g):  # g − s is each row's own value m_i (w = 0 in a feasibility test); then exactly, as after
            m = g[kept] - z[n + 1 + kept]
            return bool(np.all(np.isfinite(m)) and (m.size == 0 or m.min() >= -FEAS_TOL)
                        and self.violation(np.clip(z[:n], 0.0, 1.0), stop) <= FEAS_TOL)
        self._stop.check = None if stop is None else met
        self._stop.fired = False
        sol = self.solver(x0=z0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        self._stop.check = None
        st = self.solver.stats() if self._stop.fired else ipopt_stats(self.solver)
        self.solves += 1
        self.iterations += st.get("iter_count", 0)
        z = self._stop.z if self._stop.fired else np.array(sol["x"]).ravel()  # the iterate found to meet the rows
        self._note(self.raw(np.clip(z[:n], 0.0, 1.0)))
        return z, st

    def violation(self, xs, rows, t=0.0, target=None) -> float:
        """The worst violation of the kept rows at xs (the target block's rows against t), inf if not finite."""
        g = self.raw(xs)
        if target is not None:
            g = g - t * (self.row_block == self.names.index(target))
        gv = g[rows]
        v = float(np.max(np.r_[0.0, -gv]))
        return v if np.isfinite(v) and np.all(np.isfinite(gv)) else np.inf

    def elastic(self, keep, k: int):
        """Phase one over the blocks ``keep``, min Σ s_i over their rows from the k starts scored on them: a point in
        SI that meets every kept row within FEAS_TOL, or None. Stops at the first start that meets them, or the first
        iterate of a start's solve that does."""
        rows = self.kept_rows(keep)
        elastic = np.array([nm in keep or nm not in self.present for nm in self.names])
        for x0 in self.starts(rows, k):
            self._note(self.raw(x0))
            if self.violation(x0, rows) <= FEAS_TOL:  # the start meets them: no solve
                return self.lo + self.span * x0
            z, _ = self._run(rows, x0, np.zeros(self.nb), elastic.astype(float), 1.0, 0.0, False, elastic, stop=rows)
            xs = np.clip(z[: self.n], 0.0, 1.0)
            if self.violation(xs, rows) <= FEAS_TOL:
                return self.lo + self.span * xs
        return None

    def margin(self, keep, target: str, k: int) -> SolveResult:
        """max t s.t. the target's rows ≥ t and every kept row ≥ 0 (the filter's "margin:<target>" NLP), from the
        same starts; the best start wins as in IpoptSolver.solve."""
        t0 = time.perf_counter()
        keep = [b for b in keep if b != target]
        rows = self.kept_rows(keep)
        score_rows = rows.copy()
        jt = self.names.index(target)
        rows = rows | (self.row_block == jt)
        w = np.zeros(self.nb)
        w[jt] = 1.0
        x0s = self.starts(score_rows, k)
        best, iters = None, 0
        for x0 in x0s:
            before = self.iterations
            z, st = self._run(rows, x0, w, np.zeros(self.nb), 0.0, 1.0, True, np.zeros(self.nb, bool))
            iters += self.iterations - before
            xs = np.clip(z[: self.n], 0.0, 1.0)
            tv = float(z[self.n])
            viol = self.violation(z[: self.n], rows, tv, target)
            f = -tv
            if not np.isfinite(f):
                viol = np.inf
            key = (viol > FEAS_TOL, f if viol <= FEAS_TOL else viol)
            if best is None or key < best[0]:
                best = (key, xs, st["return_status"], viol, f, tv)
        (infeasible, _), xs, status, viol, f, tv = best
        return SolveResult("casadi-ipopt", not infeasible, status, self.lo + self.span * xs, objective=f,
                           n_iter=iters, wall_time_s=time.perf_counter() - t0, max_violation=viol,
                           starts=len(x0s), epigraph=tv)


def _stop_callback(nx: int, ng: int, np_: int):
    """IPOPT's iteration callback for :meth:`DiagnosisNLP._run`: ends the solve (User_Requested_Stop) when its
    ``check(z, g)`` says so, and sets ``fired`` and ``z`` (the iterate it checked); nothing while ``check`` is
    None."""
    import casadi as ca

    class Stop(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.check, self.fired, self.z = None, False, None
            self.construct("synth_diagnosis_stop", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "stop"

        def get_sparsity_in(self, i):
            size = {"x": nx, "lam_x": nx, "g": ng, "lam_g": ng, "f": 1, "lam_p": np_}.get(ca.nlpsol_out(i))
            return ca.Sparsity.dense(size) if size else ca.Sparsity(0, 0)

        def eval(self, arg):
            if self.check is None:
                return [0]
            z = np.array(arg[0]).ravel()
            if self.check(z, np.array(arg[2]).ravel()):
                self.fired, self.z = True, z
                return [1]
            return [0]

    return Stop()


class Filter:
    """The deletion filter's feasibility tests, answered by implication where a known set decides them, and its
    conflict set once found."""

    def __init__(self, nlp: DiagnosisNLP, k: int):
        self.nlp, self.k = nlp, k
        self.infeasible_sets: list[frozenset] = []
        self.tests = 0
        self._conflict = None

    def conflict(self) -> list[str]:
        """The deletion filter's conflict set over every present block (computed once).

        First a guess: the filter run on what is known, every set no point so far meets taken as infeasible (the
        seeded pool alone meets most of the sets the filter keeps a block for). One phase one over the guess: if it
        is infeasible, it is inside every set the filter drops a block for, and the filter's own tests below are all
        answered without another solve; if a point meets it, that point is known too and the guess is made again."""
        if self._conflict is None:
            present = self.nlp.present
            self.nlp.pool()
            for _ in present:  # each round that finds a point meets a new set; the filter decides in the end
                guess = deletion_filter(present, lambda keep: self.known(keep) is not False)
                got = self.known(guess)
                if got is not None or self.infeasible(guess):
                    break
            self._conflict = deletion_filter(present, self.infeasible)
        return self._conflict

    def none_feasible(self) -> bool:
        """Whether no design meets every present block: the filter's own tests usually prove it (a set it finds
        infeasible is inside them all); else one phase one over them all."""
        self.conflict()
        return self.infeasible(self.nlp.present)

    def known(self, keep) -> bool | None:
        """True: infeasible (it holds a set proven infeasible); False: feasible (a point evaluated so far meets it,
        :meth:`DiagnosisNLP.certified`); None: not known."""
        s = frozenset(keep)
        if any(i <= s for i in self.infeasible_sets):
            return True
        if self.nlp.certified(s):
            return False
        return None

    def infeasible(self, keep) -> bool:
        got = self.known(keep)
        if got is not None:
            return got
        self.tests += 1
        # infeasible: phase one ends at a positive violation from every one of the filter's k starts
        if self.nlp.elastic(list(keep), self.k) is None:
            self.infeasible_sets.append(frozenset(keep))
            return True
        return False


def deletion_filter(present: list[str], infeasible) -> list[str]:
    """The deletion filter's conflict set, with its tests in another order.

    The filter drops b_i iff K ∪ {b_i+1, …, b_n} is infeasible, K the blocks it kept before b_i. Before that test it
    asks, from the end, for the longest tail {b_j, …, b_n} that K with it is still feasible: each such question is
    a feasible phase one that stops at its first start. The first j where K ∪ tail is infeasible answers every test
    from b_i to b_j−1 at once (each holds that set, so each is infeasible: those blocks are dropped), and b_j−1's…
    (the tail one longer) is feasible, so b_j is kept. Each block of the conflict costs one infeasible solve; the
    answers are the filter's, provided the tests are monotone (a set that holds an infeasible set is infeasible),
    which they are for any method that reports a design only when it meets the set."""
    n = len(present)
    kept: list[str] = []
    i = 0
    while i < n:
        # the filter's test at b_i is kept ∪ present[i+1:]; find the first j > i whose kept ∪ present[j:] is
        # infeasible, scanning from the shortest tail (each feasible answer is cheap)
        j_star = None
        for j in range(n, i, -1):
            rest = kept + present[j:]
            if rest and infeasible(rest):
                j_star = j
                break
        if j_star is None:  # even kept ∪ present[i+1:] is feasible: b_i stays, and so on
            kept.append(present[i])
            i += 1
            continue
        # b_i .. b_{j*-1} are dropped (each test holds kept ∪ present[j*:]); b_{j*} stays if the tail after it with
        # kept is feasible, which the scan found, unless j* = n (then kept alone is infeasible: all the rest go)
        if j_star == n:
            break
        kept.append(present[j_star])
        i = j_star + 1
    return kept or list(present)


def conflict_and_best(req: Requirements, extra: dict, present: list[str], flt: Filter | None = None):
    """The deletion filter's conflict set and, for each of its blocks, the result of its best-margin solve, with the
    diagnosis NLP's statistics. ``flt``: a :class:`Filter` already started on these blocks (its NLP and verdicts
    are reused)."""
    k = req.starts
    if flt is None or flt.nlp.present != list(present):
        flt = Filter(DiagnosisNLP(req, extra, present), k)
    nlp = flt.nlp
    conflict = flt.conflict()
    best = {}
    for blk in conflict:
        others = [b for b in present if b != blk]
        r = None
        if not flt.infeasible(others):  # a margin solve on an infeasible set fails slowly: ask phase one first
            r = nlp.margin(others, blk, k)
        if r is None or not r.success:  # some other requirement cannot be met either: the rest of the set met
            r = nlp.margin([b for b in conflict if b != blk], blk, k)
        best[blk] = r
    stats = {"solves": nlp.solves, "iterations": nlp.iterations, "tests": flt.tests}
    return conflict, best, stats
