"""Catalogue-constrained design: pick standard parts and prove the pick is the catalogue's best.

Objective: the isotropy error max_i |f1 − f2| at the targets (scaled by Ta/l1), subject to every
hard requirement; ties are broken towards the continuous optimum x_c by PULL·Σ((x − x_c)/span)².

- Tendon fingers (pulley pairs, springs, everything else fixed): f1, f2 and the margins are affine
  in (α, ks), so with one binary per pulley pair and per spring the problem is a MILP, solved with
  cvxpy + HiGHS to a certified optimum. Runner-ups come from re-solving with the optimum cut off.
- Anything else (linkages: a, b, c from series, ψ continuous): best-first branch and bound. A node is
  a box of catalogue indices; its bound is the IPOPT relaxation over that box (the parts made
  continuous), a leaf is one choice of parts with the continuous parameters re-optimised. The
  relaxations are local solves, so the bound is exact only if each is globally solved: the result
  says so, and `enumerate_all` (every choice, the same leaf solve) checks it.
"""
from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass

import numpy as np

from ...model.limits import check_cost
from ..blocks import blocks, robust_blocks
from ..requirements import Fixed, FromCatalogue, Requirements
from . import SolveResult, quiet_stdout
from .nlp import NLPSpec, ipopt, robust_extra

TOL = 1e-9


@dataclass
class Choice:
    """One choice of parts: parameter → value (SI) and part name; ``x`` = the relaxed free vector."""

    value: float
    parts: dict[str, str]
    values: dict[str, float]
    x: np.ndarray


@dataclass
class CatalogueSolve:
    """What a catalogue search found: the best choice of parts, the runners-up, the proof of optimality and its cost."""

    best: Choice | None
    runners_up: list[Choice]
    proof: str
    method: str
    wall_time_s: float
    nodes: int = 0
    leaves: int = 0
    bound: float | None = None


# -- tendon: MILP ---------------------------------------------------------------------------------
def tendon_parts(req: Requirements) -> bool:
    """A tendon finger whose catalogue parts are pulley pairs and springs, and nothing else free but
    the spring: the MILP's and the enumeration's case (the free vector is at most ks)."""
    cats = set(req.catalogue_names())
    if req.transmission != "tendon" or not cats or req.min_mu_star is not None:
        return False
    if req.n != 2 or not cats <= {"proximal_pulley_radius", "distal_pulley_radius", "spring_stiffness"}:
        return False
    if ("proximal_pulley_radius" in cats) != ("distal_pulley_radius" in cats):
        return False
    return set(req.free_names()) <= {"spring_stiffness"}


def milp_applicable(req: Requirements) -> bool:
    """The MILP: tendon parts and no tolerances (their corner margins are not affine in the binaries)."""
    return tendon_parts(req) and not req.tolerances


def _tendon_choices(req: Requirements):
    """Pulley pairs (r1, r2) as arrays (pair i = proximal part i // n2, distal part i % n2), a function giving pair i's
    part names (None without pulley catalogues), and the springs' ks array (None if not a catalogue) and names."""
    p = req.params
    if "proximal_pulley_radius" in req.catalogue_names():
        c1, c2 = p["proximal_pulley_radius"], p["distal_pulley_radius"]
        n2 = len(c2.values)
        r1 = np.repeat(np.asarray(c1.values, float), n2)
        r2 = np.tile(np.asarray(c2.values, float), len(c1.values))

        def names(i):
            return c1.parts[i // n2], c2.parts[i % n2]
    else:
        v = _placeholders(req).values(np.zeros(len(req.free_names())))
        r1, r2 = np.array([float(v["r1"])]), np.array([float(v["r2"])])

        def names(i):
            return None
    sp = p["spring_stiffness"]
    if isinstance(sp, FromCatalogue):
        ks, snames = np.array(sp.values), list(sp.parts)
    else:
        ks, snames = None, [None]
    return r1, r2, names, ks, snames


def _tendon_choice(value, choices, i, j, x=None) -> Choice:
    """Choice of pulley pair i and spring j from `_tendon_choices`."""
    r1, r2, names, ks_vals, snames = choices
    parts, values = {}, {}
    if (pair := names(i)) is not None:
        parts |= {"proximal_pulley_radius": pair[0], "distal_pulley_radius": pair[1]}
        values |= {"proximal_pulley_radius": float(r1[i]), "distal_pulley_radius": float(r2[i])}
    if ks_vals is not None:
        parts["spring_stiffness"], values["spring_stiffness"] = snames[j], float(ks_vals[j])
    return Choice(float(value), parts, values, np.zeros(0) if x is None else x)


def _placeholders(req: Requirements) -> Requirements:
    """The requirements with every catalogue part fixed (at its smallest), for Requirements.values."""
    return req.choose({n: req.params[n].lo for n in req.catalogue_names()})


def _tendon_values(req: Requirements, alpha, ks, ks_free=None, r=None):
    """Symbol → value with α and ks given (arrays or cvxpy expressions); every other parameter,
    ties included, from Requirements.values. ``ks_free``: the variable of a free (not catalogue) ks.
    ``r``: the pulley radii (r1, r2) behind α, which tolerances on them perturb."""
    base = _placeholders(req)
    free = base.free_names()
    v = base.values([ks_free] if ks_free is not None and free == ["spring_stiffness"] else np.zeros(len(free)))
    v["alpha"] = alpha
    if r is not None:
        v["r1"], v["r2"] = r
    if ks is not None:
        v["ks"] = ks
    return v


def _scaled_blocks(req, v):
    """The isotropy terms and the hard margins, and with tolerances the margins at every corner of the box."""
    data = [np.asarray(t.data(), float) for t in req.targets]
    b = blocks(req, v, data)
    return b.isotropy, b.hard | (robust_blocks(req, v, data) if req.tolerances else {})


def solve_milp(req: Requirements, k: int = 4) -> CatalogueSolve:
    """A tendon finger's parts by MILP (cvxpy + HiGHS): one binary per pulley pair and per spring; the k best choices."""
    import cvxpy as cp

    t0 = time.perf_counter()
    choices = _tendon_choices(req)
    r1, r2, names, ks_vals, snames = choices
    alpha_vals = r2 / r1
    z = cp.Variable(len(alpha_vals), boolean=True)
    alpha = cp.Variable()  # scalar stand-ins keep cvxpy's model build small
    cons = [cp.sum(z) == 1, alpha == alpha_vals @ z]
    y = None
    ks_free = None
    if ks_vals is not None:
        y = cp.Variable(len(ks_vals), boolean=True)
        ks = cp.Variable()
        cons += [cp.sum(y) == 1, ks == ks_vals @ y]
    else:
        ks = None
        if "spring_stiffness" in req.free_names():
            s = req.params["spring_stiffness"]
            ks_free = cp.Variable()
            cons += [ks_free >= s.lo, ks_free <= s.hi]
    iso, b = _scaled_blocks(req, _tendon_values(req, alpha, ks, ks_free))
    for exprs in b.values():
        cons += [e >= 0 for e in exprs if isinstance(e, cp.Expression)]
    t = cp.Variable()
    cons += [t >= e for e in iso] + [t >= -e for e in iso]
    prob = cp.Problem(cp.Minimize(t), cons)
    found: list[Choice] = []
    first_time = None
    for _ in range(k):
        with quiet_stdout():
            prob.solve(solver="HIGHS", mip_rel_gap=0.0, mip_abs_gap=0.0)
        if first_time is None:
            first_time = time.perf_counter() - t0
        if prob.status != cp.OPTIMAL:
            break
        i = int(np.argmax(z.value))
        j = int(np.argmax(y.value)) if y is not None else 0
        x = np.array([float(ks_free.value)]) if ks_free is not None else np.zeros(0)
        found.append(_tendon_choice(prob.value, choices, i, j, x))
        # cut this choice off: the next solve gives the runner-up
        cut = z[i] + (y[j] if y is not None else 0)
        prob = cp.Problem(prob.objective, prob.constraints + [cut <= (1 if y is not None else 0)])
    return CatalogueSolve(found[0] if found else None, found[1:],
                          f"MILP over {len(alpha_vals)} pulley pair(s) x {len(snames)} spring(s), HiGHS to zero gap:"
                          " certified optimum", "cvxpy-HIGHS MILP", first_time or 0.0, leaves=len(found))


ENUMERATE_MAX = 10_000_000  # catalogue choices enumerated exactly on one machine
CHUNK = 200_000  # choices evaluated at once (memory: a few arrays of this size per margin)
TASK = 20_000_000  # choices in one task sent to an executor (a few seconds of one core)
IN_FLIGHT = 8  # tasks submitted to an executor and not yet collected: bounded memory on the client


def axes(req: Requirements) -> list[tuple[str, np.ndarray]]:
    """The catalogue parameters and their values (SI), in the parameter table's order: the choices are their product,
    the first varying slowest (for 2 phalanges: pulley r1 × r2 × spring)."""
    order = [p.name for p in req.parameters()]
    return [(n, np.asarray(req.params[n].values, float)) for n in sorted(req.catalogue_names(), key=order.index)]


def n_choices(req: Requirements) -> int:
    """Choices of parts: the product of the catalogues' sizes."""
    return int(np.prod([len(v) for _, v in axes(req)]))


def enumerable(req: Requirements, limit: int | None = ENUMERATE_MAX) -> bool:
    """Parts from catalogues and nothing continuous: few enough choices (≤ ``limit``; None: any number) to try them
    all."""
    if not req.catalogue_names() or req.free_names() or req.min_mu_star is not None:
        return False
    return limit is None or n_choices(req) <= limit


def _coefficients_of(req: Requirements, v: dict) -> list:
    """What a choice's isotropy depends on, for the tie-break: a tendon's ratios r_i/r_1 (α for 2 phalanges) and its
    springs; else the parts themselves."""
    sy = req.symbols()
    if req.transmission == "tendon":
        ratio = [v["alpha"]] if req.n == 2 else [v[r] / v[sy["radii"][0]] for r in sy["radii"][1:]]
        return ratio + [v[s] for s in sy["stiffness"]]
    return [v[req.parameter(n).symbol] for n, _ in axes(req)]


def enumerate_parts(req: Requirements, k: int = 4, ref: dict | None = None, executor=None,
                    progress=None) -> CatalogueSolve:
    """Every choice of catalogue parts on the same margins, vectorised in chunks: the exact best k.

    Ties (isotropy errors equal to 1e-12) go to the choice nearest ``ref`` (the values of the continuous optimum),
    measured by what the isotropy depends on (:func:`_coefficients_of`) in units of its span over the choices, then to
    the lower index. ``executor`` (e.g. a dask.distributed ``Client.get_executor()``) runs the tasks of TASK choices,
    at most IN_FLIGHT at a time; the tasks, and so the result, are the same whatever the number of workers.
    ``progress(done, total)``: choices."""
    t0 = time.perf_counter()
    ax = axes(req)
    total = n_choices(req)
    spans = _spans(req, ax)
    tasks = [(lo, min(lo + TASK, total)) for lo in range(0, total, TASK)]
    best, pending = [], []

    def collect(hi, found):
        best.extend(found)
        if progress:
            progress(hi, total)

    for lo, hi in tasks:
        if executor is None:
            collect(hi, _enumerate_range(req, lo, hi, k, ref, spans))
            continue
        pending.append((hi, executor.submit(_enumerate_range, req, lo, hi, k, ref, spans)))
        while len(pending) >= IN_FLIGHT:
            h, fu = pending.pop(0)
            collect(h, fu.result())
    for h, fu in pending:
        collect(h, fu.result())
    best.sort()
    out = [_choice(req, ax, flat, e) for _, _, flat, e in best[:k]]
    sizes = " x ".join(f"{len(v)} {n}" for n, v in ax)
    where = "on a dask cluster" if executor is not None else "vectorised"
    return CatalogueSolve(out[0] if out else None, out[1:],
                          f"exhaustive enumeration of {total} choices ({sizes}), {where}: exact optimum and runners-up",
                          "enumeration", time.perf_counter() - t0, leaves=total)


def _spans(req: Requirements, ax) -> list[float]:
    """The span of each tie-break coordinate (:func:`_coefficients_of`) over the choices (1 where it does not vary):
    a ratio r_i/r_1 over the pairs of r_1's and r_i's parts, anything else over its own parts."""
    cat = dict(ax)
    v0 = req.values(np.zeros(0), {n: vals[0] for n, vals in ax})

    def parts(name):
        return cat[name] if name in cat else np.array([float(v0[req.parameter(name).symbol])])

    out = []
    if req.transmission == "tendon":
        radii = [p.name for p in req.parameters() if p.slot[0] == "radii"]
        r1 = parts(radii[0])
        for r in radii[1:]:
            out.append(float(np.ptp(parts(r)[None, :] / r1[:, None])))
        out += [float(np.ptp(parts(p.name))) for p in req.parameters() if p.slot[0] == "stiffness"]
    else:
        out = [float(np.ptp(vals)) for _, vals in ax]
    return [x or 1.0 for x in out]


def _choice_values(req: Requirements, ax, flat: np.ndarray) -> dict:
    """The values of the choices at flat indices ``flat`` (arrays), every other parameter (ties included) as the
    requirements give it."""
    idx = np.unravel_index(flat, [len(v) for _, v in ax])
    return req.values(np.zeros(0), {n: vals[i] for (n, vals), i in zip(ax, idx)})


def _choice(req: Requirements, ax, flat: int, value: float) -> Choice:
    idx = np.unravel_index(flat, [len(v) for _, v in ax])
    parts = {n: req.params[n].parts[int(i)] for (n, _), i in zip(ax, idx)}
    values = {n: float(vals[int(i)]) for (n, vals), i in zip(ax, idx)}
    return Choice(float(value), parts, values, np.zeros(0))


def _enumerate_range(req: Requirements, lo: int, hi: int, k: int, ref, spans):
    """The best k choices among flat indices lo..hi−1: [(rounded error, distance, flat index, error)]."""
    ax = axes(req)
    best = []
    ref_c = None if ref is None else [float(x) for x in _coefficients_of(req, ref)]
    for a in range(lo, hi, CHUNK):
        flat = np.arange(a, min(a + CHUNK, hi))
        v = _choice_values(req, ax, flat)
        with np.errstate(all="ignore"):
            iso, b = _scaled_blocks(req, v)
        shape = flat.shape
        ok = np.ones(shape, bool)
        for exprs in b.values():
            for e in exprs:
                ok &= np.broadcast_to(np.asarray(e) >= -1e-9, shape)
        err = np.max([np.broadcast_to(np.abs(e), shape) for e in iso], axis=0) if iso else np.zeros(shape)
        err = np.where(ok, err, np.inf)
        dist = np.zeros(shape)
        if ref_c is not None:
            for c, r, sp in zip(_coefficients_of(req, v), ref_c, spans):
                dist = dist + np.abs(np.asarray(c, float) - r) / sp
        key = np.round(err / 1e-12)
        for i in np.lexsort((np.broadcast_to(dist, shape), key))[:k]:
            if np.isfinite(err[i]):
                best.append((key[i], float(np.broadcast_to(dist, shape)[i]), int(flat[i]), float(err[i])))
    best.sort()
    return best[:k]


# -- general: branch and bound on IPOPT relaxations ------------------------------------------------
class Relaxation:
    """The relaxed NLP (catalogue parameters continuous), built once; nodes narrow its box."""

    def __init__(self, req: Requirements, x_cont):
        self.req = req
        self.cats = req.catalogue_names()
        self.relaxed = req.relaxed()
        names = self.relaxed.free_names()
        self.idx = [names.index(c) for c in self.cats]
        self.values = [np.array(req.params[c].values) for c in self.cats]
        self.parts = [req.params[c].parts for c in self.cats]
        lo, hi = self.relaxed.bounds()
        pull = {c: (float(x_cont[i]), float(max(hi[i] - lo[i], 1e-12))) for c, i in zip(self.cats, self.idx)}
        self.solver = ipopt(self.relaxed, NLPSpec("isotropy_max", exact_isotropy=False, pull=pull,
                                                  extra=robust_extra(self.relaxed)), max_iter=150)
        self.nlp = self.solver.problem
        self.x_cont = np.asarray(x_cont, float)
        self.solves = 0

    def box(self, node):
        """A node's box in the scaled coordinates [0, 1]: (lb, ub) of the free vector, each catalogue parameter
        narrowed to its parts a..b (indices into its sorted values)."""
        lb, ub = np.zeros(self.nlp.n), np.ones(self.nlp.n)
        for (a, b), i, vals in zip(node, self.idx, self.values):
            lb[i] = (vals[a] - self.nlp.lo[i]) / self.nlp.span[i]
            ub[i] = (vals[b] - self.nlp.lo[i]) / self.nlp.span[i]
        return lb, ub

    def can_close(self, node) -> bool:
        """Necessary for any ψ: some |OB| ∈ [l1 − c, l1 + c] lies in [|a − b|, a + b].

        Applied when a, b, c all come from catalogues and l1 is fixed; otherwise always True.
        """
        names = ("crank_length", "coupler_length", "output_length")
        if self.req.n != 2 or not all(n in self.cats for n in names) or \
                not isinstance(self.req.params["proximal_length"], Fixed):
            return True
        (a0, a1), (b0, b1), (_, c1) = ((self.values[self.cats.index(n)][node[self.cats.index(n)][0]],
                                         self.values[self.cats.index(n)][node[self.cats.index(n)][1]]) for n in names)
        l1 = float(self.relaxed.values(self.nlp.lo)["l1"])
        ob_lo, ob_hi = max(l1 - c1, 0.0), l1 + c1
        reach_hi = a1 + b1
        gap_lo = max(a0 - b1, b0 - a1, 0.0)  # smallest |a − b| in the box
        return reach_hi >= ob_lo and gap_lo <= ob_hi

    def solve(self, node, parent=None):
        """The relaxation over a node's box from one start, its parent's solution (the root's: the continuous
        optimum) clipped into the box: (objective, x [SI]); the objective is inf if the solve fails, and (inf, None)
        is returned where ``can_close`` rules the box out."""
        if not self.can_close(node):
            return np.inf, None
        lb, ub = self.box(node)
        start = self.x_cont if parent is None else np.asarray(parent, float)
        x0s = [np.clip((start - self.nlp.lo) / self.nlp.span, lb, ub)]
        self.solves += 1
        r = self.solver.solve(x0s=x0s, lbx=lb, ubx=ub)
        return (r.objective if r.success else np.inf), r.x

    def choice(self, node, value, x) -> Choice:
        """The Choice of a leaf ``node`` (one part per catalogue parameter): its parts and values (SI), with
        ``value`` and the free vector ``x`` (SI) of its solve."""
        parts = {c: self.parts[k][node[k][0]] for k, c in enumerate(self.cats)}
        values = {c: float(self.values[k][node[k][0]]) for k, c in enumerate(self.cats)}
        return Choice(value, parts, values, x)


def branch_and_bound(req: Requirements, x_cont, k: int = 4) -> CatalogueSolve:
    """Parts by best-first branch and bound on the IPOPT relaxation over each node's box, starting from the continuous
    optimum x_cont (SI); the k best."""
    t0 = time.perf_counter()
    rel = Relaxation(req, x_cont)
    root = tuple((0, len(v) - 1) for v in rel.values)
    best: list[Choice] = []
    counter = itertools.count()
    value, x = rel.solve(root)
    heap = [(value, next(counter), root, x)]
    nodes = 1
    leaves = 0

    def cutoff():
        return best[k - 1].value if len(best) >= k else np.inf

    while heap:
        bound, _, node, x = heapq.heappop(heap)
        if bound >= cutoff() - TOL:
            heapq.heappush(heap, (bound, 0, node, x))
            break
        if all(a == b for a, b in node):
            leaves += 1
            best.append(rel.choice(node, bound, x))
            best.sort(key=lambda c: c.value)
            del best[k:]
            continue
        # branch the widest index range at the relaxed value
        j = max(range(len(node)), key=lambda q: node[q][1] - node[q][0])
        a, b = node[j]
        split = int(np.searchsorted(rel.values[j], x[rel.idx[j]]))
        split = min(max(split, a + 1), b)
        for lo_, hi_ in ((a, split - 1), (split, b)):
            child = node[:j] + ((lo_, hi_),) + node[j + 1:]
            v, xc = rel.solve(child, x)
            nodes += 1
            check_cost("CATALOGUE_NODES", nodes, "the catalogue search's branch-and-bound nodes (IPOPT solves)",
                       "fix some parts, narrow the catalogues' ranges (min/max), or add targets that bound the search")
            if v < cutoff() - TOL:
                heapq.heappush(heap, (v, next(counter), child, xc))
    final_bound = heap[0][0] if heap else np.inf
    proof = (f"best-first branch and bound: {nodes} nodes, {leaves} leaves, {rel.solves} IPOPT solves; every "
             f"unexplored box has a relaxation bound >= the optimum (relaxations are local IPOPT solves, so the "
             f"proof assumes each is solved globally; `enumerate_all` checks it)")
    return CatalogueSolve(best[0] if best else None, best[1:], proof, "branch-and-bound (IPOPT relaxations)",
                          time.perf_counter() - t0, nodes, leaves, final_bound)


def enumerate_all(req: Requirements, x_cont, k: int = 4, progress=None) -> CatalogueSolve:
    """Every choice of parts, each with the same leaf solve as the branch and bound."""
    t0 = time.perf_counter()
    rel = Relaxation(req, x_cont)
    best: list[Choice] = []
    total = int(np.prod([len(v) for v in rel.values]))
    for n, combo in enumerate(itertools.product(*[range(len(v)) for v in rel.values])):
        node = tuple((i, i) for i in combo)
        v, x = rel.solve(node)
        if np.isfinite(v):
            best.append(rel.choice(node, v, x))
            best.sort(key=lambda c: c.value)
            del best[k:]
        if progress:
            progress(n + 1, total)
    return CatalogueSolve(best[0] if best else None, best[1:], f"enumeration of {total} choices", "enumeration",
                          time.perf_counter() - t0, leaves=total)


def as_result(cs: CatalogueSolve, x_full) -> SolveResult:
    """The SolveResult of a catalogue search, with the full free vector x_full (SI)."""
    ok = cs.best is not None
    return SolveResult(cs.method, ok, "OPTIMAL" if ok else "INFEASIBLE", np.asarray(x_full, float),
                       objective=cs.best.value if ok else None, n_iter=cs.nodes or cs.leaves,
                       wall_time_s=cs.wall_time_s, message=cs.proof)
