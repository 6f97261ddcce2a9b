"""`synth pareto`: the trade-off between design objectives, traced by the ε-constraint method.

One CasADi NLP per primary objective is built once (`synth.synthesis.solvers.nlp.ipopt` with
the ε values as NLP parameters; augmented with three objectives, see `_Epsilon`) and
re-solved with warm starts along a grid of ε; every point is
verified by the analysis core like any design, and the front is the non-dominated set of the
verified points, by their exact values.

Objectives (``SENSE`` +1 minimise, −1 maximise): ``isotropy_error`` max |f1 − f2| over the
targets (max f − min f for n phalanges) [N]; ``mu_star`` (2 phalanges: through the μ* surrogate, verified with the
exact μ*); ``min_force`` the smallest contact force over the targets [N]; ``max_force`` the largest [N]; ``length``
the sum of the phalanx lengths, l1 + l2 [m]; ``closing_margin`` the least torque on a joint closing onto a target,
over every target (analysis/closing.py) [N·m].
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from ..analysis.closing import closing
from ..model.design import Design
from ..model.errors import InputError
from ..model.ops import CASADI
from ..model.parameters import design_dict, lookup
from .blocks import closing_torques, target_forces
from .requirements import FromCatalogue, Requirements
from .solvers.nlp import NLPSpec, ipopt, robust_extra
from .solvers.surrogate import MAX_DIMS, MuStarSurrogate
from .synthesize import describe_tolerances, over_box, synthesize
from .verify import verify

SENSE = {"isotropy_error": 1, "mu_star": -1, "min_force": -1, "max_force": 1, "length": 1, "closing_margin": -1}
UNIT = {"isotropy_error": "N", "mu_star": "", "min_force": "N", "max_force": "N", "length": "m", "closing_margin": "N*m"}
LOOSE = 1e3  # an ε that constrains nothing (scaled units)


@dataclass(frozen=True)
class Objective:
    """An objective of the front: its name (a key of SENSE), whether it is minimised, and its unit."""

    name: str
    sense: Literal["min", "max"]
    unit: str  #: N, m, or "" (μ*)


@dataclass(frozen=True)
class ParetoPoint:
    """A verified point: its exact objective values (each in its objective's unit) and its design."""

    objectives: dict[str, float]
    design: Design

    @property
    def parameters(self) -> dict:
        """The design's parameters by finger-file name (SI), as in the JSON."""
        return design_dict(self.design)

    def value(self, name: str) -> float:
        """One design parameter's value (SI), by its name (``distal_length``, ``pulley_radii[1]``, …)."""
        return lookup(name, self.design.n, self.design.transmission.kind).get(self.design)

    def to_dict(self) -> dict:
        """The JSON of one point of `synth pareto --json`: its objective values and its design's parameters (SI)."""
        return {"objectives": dict(self.objectives), "design": self.parameters}


@dataclass(frozen=True)
class ParetoFront:
    """`synth pareto`: the verified trade-off front between two or three objectives, ordered by the first.

    Examples:
        >>> front = synth.pareto("problems/pareto_tendon.toml", ["isotropy_error", "length"], points=3)
        >>> [o.name for o in front.objectives]
        ['isotropy_error', 'length']
    """

    success: bool  #: at least one verified point
    message: str  #: why there is no front, when there is none ("" otherwise)
    objectives: tuple[Objective, ...]  #: the first optimised, the others bounded by ε
    points: tuple[ParetoPoint, ...]  #: the verified non-dominated points
    solves: int  #: NLP solves (every start counted)
    iterations: int  #: IPOPT iterations, all solves
    wall_time_s: float  #: [s]
    method: str = ""
    knee: int | None = None  #: index of the knee point
    hypervolume: float | None = None  #: dominated volume up to ``reference`` (objectives' units, maxima negated)
    reference: dict[str, float] = field(default_factory=dict)  #: the hypervolume's reference point
    tolerances: str = ""  #: the tolerance bands every point holds over ("" without [tolerances])
    scenarios: int = 0  #: corners of the tolerance box
    epsilon_points: int = 0  #: ε grid points solved
    epsilon_failed: int = 0  #: ε grid points with no solution

    @property
    def values(self) -> tuple[dict[str, float], ...]:
        """Each point's exact objective values."""
        return tuple(p.objectives for p in self.points)

    @property
    def trade_off(self) -> bool:
        """The points differ on the first two objectives by more than round-off (else: one design is best on both)."""
        def spread(v):
            return max(v) - min(v) > 1e-7 * max(1.0, max(map(abs, v)))
        xs, ys = ([p.objectives[o.name] for p in self.points] for o in self.objectives[:2])
        return len(self.points) > 1 and (spread(xs) or spread(ys))

    @property
    def designs(self) -> tuple[Design, ...]:
        """Each point's design."""
        return tuple(p.design for p in self.points)

    def to_dict(self) -> dict:
        """The JSON of `synth pareto --json` (SI)."""
        objs = [{"name": o.name, "sense": o.sense, "unit": o.unit} for o in self.objectives]
        head = {"success": self.success, **({"message": self.message} if not self.success else {}),
                "objectives": objs}
        count = {"solves": self.solves, "iterations": self.iterations}
        if not self.success:
            return head | {"points": []} | count | {"wall_time_s": self.wall_time_s}
        robust = {"robust": {"tolerances": self.tolerances, "scenarios": self.scenarios,
                             "note": "every hard requirement holds at every corner of the tolerance box, and every "
                                     "point passed the worst-case search over the box; the objectives are nominal "
                                     "values"}} if self.tolerances else {}
        return head | {"method": self.method, "points": [p.to_dict() for p in self.points], "knee": self.knee,
                       "hypervolume": {"value": self.hypervolume, "reference": dict(self.reference),
                                       "note": "in the objectives' own units (N, N*m, m, or none), maximised ones negated"},
                       **robust} | count | {"epsilon_points": self.epsilon_points,
                                            "epsilon_failed": self.epsilon_failed, "wall_time_s": self.wall_time_s}

    def _repr_markdown_(self) -> str:
        if not self.success:
            return f"**no front**: {self.message}"
        names = [o.name for o in self.objectives]
        rows = [f"**{len(self.points)} verified points**, knee: point {self.knee}, hypervolume {self.hypervolume:.4g}", "",
                "| # | " + " | ".join(f"{o.name} [{o.unit}]" if o.unit else o.name for o in self.objectives) + " |",
                "|---" * (len(names) + 1) + "|"]
        rows += [f"| {i} | " + " | ".join(f"{p.objectives[n]:.4g}" for n in names) + " |"
                 for i, p in enumerate(self.points)]
        return "\n".join(rows)


def parse_objectives(text: str) -> list[str]:
    """The objectives of ``--objectives A,B[,C]``: two or three different names of SENSE."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    for n in names:
        if n not in SENSE:
            raise InputError("--objectives", n, "is not an objective", "use two or three of " + ", ".join(SENSE))
    if not 2 <= len(names) <= 3 or len(set(names)) != len(names):
        raise InputError("--objectives", text, "must name two or three different objectives",
                         "e.g. --objectives isotropy_error,length")
    return names


class _Terms:
    """The objectives as lists of smooth scaled terms whose worst one is the objective:
    minimise max(terms) (SENSE +1) or maximise min(terms) (SENSE −1)."""

    def __init__(self, req: Requirements, surrogate=None):
        self.req, self.surrogate = req, surrogate
        self.data = [np.asarray(t.data(), float) for t in req.targets]
        lo, hi = req.bounds()
        v = req.values(hi)
        self.lengths = req.symbols()["lengths"]
        self.L = float(sum(v[s] for s in self.lengths))  # the longest finger the bounds allow: the length scale

    def __call__(self, name: str, x_si, v) -> list:
        fs = v["Ta"] / v["l1"]
        if name == "length":
            return [sum(v[s] for s in self.lengths) / self.L]
        if name == "mu_star":
            return [self.surrogate(x_si)]
        if name == "closing_margin":  # τ_j / Ta along every joint's path onto every target
            return [t for i in range(len(self.req.targets))
                    for t in closing_torques(self.req, v, i, self.data[i], CASADI)]
        out = []
        for i in range(len(self.req.targets)):
            f = target_forces(self.req, v, i, self.data[i], CASADI).forces
            if name == "isotropy_error":  # every f_i − f_j, both signs: the worst is max f − min f
                out += [(f[a] - f[b]) / fs for a in range(len(f)) for b in range(len(f)) if a != b]
            else:
                out += [fi / fs for fi in f]
        return out


def exact_values(req: Requirements, x, ver=None) -> dict[str, float]:
    """Every objective of the design x by the analysis core (SI); μ* only if ``ver`` has it."""
    ver = ver or verify(req, x)
    d = req.design(x)
    fs = [f for t in ver.targets for f in t.forces]
    close = [closing(d, t.theta).least for t in ver.targets if t.on_finger]
    out = {"isotropy_error": ver.isotropy_error, "min_force": min(fs) if fs else math.nan,
           "max_force": max(fs) if fs else math.nan, "length": sum(d.finger.lengths),
           "closing_margin": min(close) if close else math.nan}
    return out | ({"mu_star": ver.mu_star} if ver.mu_star is not None else {})


def non_dominated(F: np.ndarray, rel: float = 1e-7) -> np.ndarray:
    """Mask of the rows of F (to minimise) that no other row dominates; differences below ``rel`` of
    each objective's range count as ties (solver round-off)."""
    tol = rel * np.maximum(np.ptp(F, axis=0), 1e-300) if len(F) else 0.0
    keep = np.ones(len(F), bool)
    for i in range(len(F)):
        dom = np.all(F <= F[i] + tol, axis=1) & np.any(F < F[i] - tol, axis=1)
        keep[i] = not dom.any()
    return keep


def hypervolume(F: np.ndarray, ref: np.ndarray) -> float:
    """The volume dominated by the rows of F (to minimise) and bounded by ref; exact, by slicing."""
    F = F[np.all(F < ref, axis=1)]
    if len(F) == 0:
        return 0.0
    if F.shape[1] == 1:
        return float(ref[0] - F[:, 0].min())
    F = F[np.argsort(F[:, -1])]
    vol = 0.0
    for k in range(len(F)):  # slabs along the last objective
        lo = F[k, -1]
        hi = F[k + 1, -1] if k + 1 < len(F) else ref[-1]
        if hi > lo:
            vol += (hi - lo) * hypervolume(F[: k + 1, :-1], ref[:-1])
    return vol


def knee(F: np.ndarray) -> int:
    """The point farthest from the line (2 objectives) through the extremes, in normalised
    objectives; for 3 objectives the point nearest the ideal point."""
    lo, hi = F.min(axis=0), F.max(axis=0)
    G = (F - lo) / np.where(hi > lo, hi - lo, 1.0)
    if F.shape[1] == 2 and len(F) > 2:
        a, b = G[np.argmin(G[:, 0])], G[np.argmin(G[:, 1])]
        d = b - a
        n = np.array([-d[1], d[0]]) / (np.hypot(*d) or 1.0)
        return int(np.argmax(np.abs((G - a) @ n)))
    return int(np.argmin(np.linalg.norm(G, axis=1)))


class _Epsilon:
    """One NLP per objective as the primary one, the others bounded by ε (NLP parameters), each
    built once; counts the solves and iterations.

    Three objectives are augmented (AUGMECON): each other objective n has a variable s_n between its
    terms and ε_n (max(terms) ≤ s_n ≤ ε_n when minimised), and RHO·Σ ±s_n rewards improving it. Where
    the primary objective is indifferent, the others are then at their best, so every point is
    Pareto-optimal, not only weakly: a point whose ε bound does not bind would otherwise keep an
    arbitrary value there. With two objectives such a point ties the lexicographic anchor and is
    dominated by it, so the non-dominated filter already removes it."""

    RHO = 1e-6  # scaled units: the primary gives up at most RHO per unit gained by the others

    def __init__(self, req: Requirements, names: list[str], terms: _Terms):
        import casadi as ca


        self.req, self.names, self.terms = req, names, terms
        robust = robust_extra(req)  # with [tolerances]: every hard requirement at every corner of the box
        self.solves = self.iters = 0
        self.nlps = {}
        for o in names:
            others = [n for n in names if n != o]
            eps = ca.SX.sym("eps", len(others))
            s = ca.SX.sym("s", len(others)) if len(names) > 2 else None
            bound = eps if s is None else s
            # each margin function binds its own objective and symbols (factories: no late binding)
            extra = robust | {"pareto.primary": (lambda q: lambda x, v, iso: [-SENSE[q] * e
                                                                          for e in terms(q, x, v)])(o)}
            for j, n in enumerate(others):  # terms ≤ s_n ≤ ε_n (min), ≥ when maximised; two objectives: s = ε
                extra[f"pareto.eps.{n}"] = (lambda q, b: lambda x, v, iso: [SENSE[q] * (b - e)
                                                                             for e in terms(q, x, v)])(n, bound[j])
                if s is not None:
                    extra[f"pareto.slack.{n}"] = (lambda q, gap: lambda x, v, iso: [SENSE[q] * gap])(n, eps[j] - s[j])
            reward = 0 if s is None else self.RHO * sum(SENSE[n] * s[j] for j, n in enumerate(others))
            self.nlps[o] = ipopt(req, NLPSpec("margin:pareto.primary", exact_isotropy=False, extra=extra,
                                              drop=("pareto.primary",), params=eps, aux=s, augment=reward))

    def loose(self, o) -> np.ndarray:
        """ε values that constrain nothing, for the NLP whose primary objective is o."""
        return np.array([LOOSE * SENSE[n] for n in self.names if n != o])

    def run(self, o, params, x0s=None, warm=None):
        r = self.nlps[o].solve(params=params, warm=warm, x0s=None if x0s is None else
                               [(x - self.nlps[o].problem.lo) / self.nlps[o].problem.span for x in x0s])
        self.solves, self.iters = self.solves + r.starts, self.iters + r.n_iter
        return r

    def anchors(self) -> dict | None:
        """Each objective alone, then (lexicographically) the next one at that optimum: each anchor is
        a non-dominated end of the front, so the ε grid spans only the trade-off. None if no design
        meets the hard requirements."""
        out = {}
        for i, o in enumerate(self.names):
            r = self.run(o, self.loose(o))
            if not r.success:
                return None
            best = _scaled(self.terms, o, self.req, r.x)
            nxt = self.names[(i + 1) % len(self.names)]
            p = self.loose(nxt)
            p[[n for n in self.names if n != nxt].index(o)] = best + SENSE[o] * (1e-7 * abs(best) + 1e-9)
            r2 = self.run(nxt, p, [r.x])
            out[o] = r2.x if r2.success else r.x
        return out


    def sweep(self, anchors: dict, points: int, progress=None) -> tuple[list, int, int]:
        """The first objective optimised on the grid of ε between the anchors, each solve warm-started
        from the last success: (the designs found, the ε points, the failed solves)."""
        primary, others = self.names[0], self.names[1:]
        grids = []
        for o in others:  # from the worst anchor's value to the objective's own best
            vals = [_scaled(self.terms, o, self.req, x) for x in anchors.values()]
            grids.append(np.linspace(max(vals) if SENSE[o] > 0 else min(vals),
                                     _scaled(self.terms, o, self.req, anchors[o]), points))
        results, prev, failed = [], None, 0
        combos = list(itertools.product(*grids))
        for k, e in enumerate(combos):
            r = self.run(primary, np.array(e), [anchors[primary]] if prev is None else None, warm=prev)
            if not r.success:  # then from the anchors, cold
                r = self.run(primary, np.array(e), [anchors[o] for o in others])
            if r.success:
                prev = r  # the next ε starts from here, multipliers too
                results.append(r.x)
            failed += not r.success
            if progress:
                progress(k + 1, len(combos))
        return results, len(combos), failed


def _verified_front(req: Requirements, names: list[str], candidates) -> tuple[np.ndarray, list, str]:
    """The verified, distinct, non-dominated candidates: (objectives to minimise, [(x, exact values)])
    ordered by the first objective, and the first requirement a rejected candidate failed ("" if none)."""

    pts, failed = [], ""
    for x in candidates:
        ver = over_box(req, verify(req, x, with_mu_star="mu_star" in names), x)
        bad = ver.failed()
        if bad:
            failed = failed or bad[0]
        else:
            pts.append((x, exact_values(req, x, ver)))
    F = np.array([[SENSE[o] * p[1].get(o, math.nan) for o in names] for p in pts]).reshape(-1, len(names))
    keep = np.all(np.isfinite(F), axis=1)
    F, pts = F[keep], [p for p, k in zip(pts, keep) if k]
    if not pts:
        return F, pts, failed
    tol = 1e-7 * np.maximum(np.ptp(F, axis=0), 1e-300)
    first = [i for i in range(len(F)) if not np.all(np.abs(F[:i] - F[i]) <= tol, axis=1).any()]
    F, pts = F[first], [pts[i] for i in first]  # one of each set of coincident points
    nd = non_dominated(F)
    F, pts = F[nd], [p for p, k in zip(pts, nd) if k]
    order = np.argsort(F[:, 0])
    return F[order], [pts[i] for i in order], failed


def front(req: Requirements, names: list[str], points: int = 11, progress=None) -> ParetoFront:
    """The ε-constraint front of the objectives ``names`` (the first is minimised or maximised, the
    others bounded by ε on a grid of ``points`` values each), every point verified."""

    req = replace(req, objective="best_isotropy")
    for name, spec in req.params.items():
        if isinstance(spec, FromCatalogue):
            raise InputError(f"parameters.{name}", "catalogue", "synth pareto traces continuous parameters",
                             "give it a range (min and max) for the front, then pick the part with synth design")
    sur = None
    if "mu_star" in names:
        if req.n > 2:
            raise InputError("--objectives", "mu_star", f"is defined for 2 phalanges: with the object on the distal "
                             f"phalanx only, n - 1 joints of a finger of {req.n} are free (no one-degree-of-freedom "
                             "path)", "use isotropy_error, min_force, max_force or length")
        if not 1 <= len(req.free_names()) <= MAX_DIMS:
            raise InputError("--objectives", "mu_star", f"needs 1 to {MAX_DIMS} free parameters for the mu* surrogate",
                             "fix some parameters or drop mu_star")
        sur = MuStarSurrogate(req)
    terms = _Terms(req, sur)
    t0 = time.perf_counter()
    eps = _Epsilon(req, names, terms)
    anchors = eps.anchors()
    objectives = tuple(Objective(o, "min" if SENSE[o] > 0 else "max", UNIT[o]) for o in names)

    def failure(why: str) -> ParetoFront:
        return ParetoFront(False, why, objectives, (), eps.solves, eps.iters, time.perf_counter() - t0)

    if anchors is None:  # infeasible: say which requirement, by how much, as synth design does
        out = synthesize(req)
        return failure(out.message if not out.success else
                       "the solver found no design that meets the hard requirements")
    primary, others = names[0], names[1:]
    results, n_eps, failed = eps.sweep(anchors, points, progress)
    F, pts, rejected = _verified_front(req, names, results + list(anchors.values()))
    if not pts:
        return failure(f"{rejected}: not met by the verified designs of the front (no point passes verification)")
    lo, hi = F.min(axis=0), F.max(axis=0)
    ref = hi + 0.1 * np.where(hi > lo, hi - lo, np.abs(hi) + 1e-12)
    method = (f"{'augmented ' if others[1:] else ''}epsilon-constraint: {primary} optimised with "
              f"{', '.join(others)} bounded on a grid of {points} value(s) each; one CasADi/IPOPT NLP re-solved "
              "with warm starts; every point verified")
    return ParetoFront(True, "", objectives, tuple(ParetoPoint(v, req.design(x)) for x, v in pts), eps.solves,
                       eps.iters, time.perf_counter() - t0, method, knee(F), float(hypervolume(F, ref)),
                       {o: float(SENSE[o] * r) for o, r in zip(names, ref)},
                       describe_tolerances(req) if req.tolerances else "", 2 ** len(req.tolerances) if req.tolerances
                       else 0, n_eps, failed)


def _scaled(terms: _Terms, name: str, req: Requirements, x) -> float:
    """An objective in the NLP's scaled terms at a numeric design x (the ε grid is in these units)."""
    import casadi as ca

    z = ca.DM(np.asarray(x, float))
    vals = [float(ca.evalf(e)) for e in terms(name, z, req.values(z))]
    return max(vals) if SENSE[name] > 0 else min(vals)
