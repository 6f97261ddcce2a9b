"""`synth pareto`: the trade-off between design objectives, traced by the ε-constraint method.

One CasADi NLP per primary objective is built once (:class:`synth.solvers.nlp.SynthesisNLP` with
the ε values as NLP parameters) and re-solved with warm starts along a grid of ε; every point is
verified by the analysis core like any design, and the front is the non-dominated set of the
verified points, by their exact values.

Objectives (``SENSE`` +1 minimise, −1 maximise): ``isotropy_error`` max |f1 − f2| over the
targets [N]; ``mu_star`` (through the μ* surrogate, verified with the exact μ*); ``min_force`` the
smallest contact force over the targets [N]; ``max_force`` the largest [N]; ``length`` l1 + l2 [m].
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import replace

import numpy as np

from .errors import InputError
from .ops import CASADI
from .problem import Requirements, target_forces
from .verify import verify

SENSE = {"isotropy_error": 1, "mu_star": -1, "min_force": -1, "max_force": 1, "length": 1}
UNIT = {"isotropy_error": "N", "mu_star": "", "min_force": "N", "max_force": "N", "length": "m"}
LOOSE = 1e3  # an ε that constrains nothing (scaled units)


def parse_objectives(text: str) -> list[str]:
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
        self.L = float(v["l1"] + v["l2"])  # the longest finger the bounds allow: the length scale

    def __call__(self, name: str, x_si, v) -> list:
        fs = v["Ta"] / v["l1"]
        if name == "length":
            return [(v["l1"] + v["l2"]) / self.L]
        if name == "mu_star":
            return [self.surrogate(x_si)]
        out = []
        for i in range(len(self.req.targets)):
            f1, f2, *_ = target_forces(self.req, v, i, self.data[i], CASADI)
            out += [(f1 - f2) / fs, (f2 - f1) / fs] if name == "isotropy_error" else [f1 / fs, f2 / fs]
        return out


def exact_values(req: Requirements, x, ver=None) -> dict[str, float]:
    """Every objective of the design x by the analysis core (SI)."""
    ver = ver or verify(req, x)
    d = req.design(x)
    fs = [f for t in ver.targets for f in (t.f1, t.f2)]
    return {"isotropy_error": ver.isotropy_error, "mu_star": ver.mu_star if ver.mu_star is not None else math.nan,
            "min_force": min(fs) if fs else math.nan, "max_force": max(fs) if fs else math.nan,
            "length": d.l1 + d.l2}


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
    vol, prev = 0.0, None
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


def front(req: Requirements, names: list[str], points: int = 11, progress=None) -> dict:
    """The ε-constraint front of the objectives ``names`` (the first is minimised or maximised, the
    others bounded by ε on a grid of ``points`` values each), verified; a JSON-ready dict (SI)."""
    import casadi as ca

    from .solvers.nlp import SynthesisNLP
    from .solvers.surrogate import MAX_DIMS, MuStarSurrogate

    req = replace(req, objective="best_isotropy")
    sur = None
    if "mu_star" in names:
        if not 1 <= len(req.free_names()) <= MAX_DIMS:
            raise InputError("--objectives", "mu_star", f"needs 1 to {MAX_DIMS} free parameters for the mu* surrogate",
                             "fix some parameters or drop mu_star")
        sur = MuStarSurrogate(req)
    terms = _Terms(req, sur)
    t0 = time.perf_counter()
    m = len(names)

    def build(primary: str, others: list[str]) -> tuple[SynthesisNLP, object]:
        eps = ca.SX.sym("eps", len(others))
        s = SENSE[primary]
        extra = {"pareto.primary": lambda x, v, iso: [-s * e for e in terms(primary, x, v)]}
        for j, o in enumerate(others):  # better than ε: max(terms) ≤ ε (min), min(terms) ≥ ε (max)
            extra[f"pareto.eps.{o}"] = (lambda o, j: lambda x, v, iso: [SENSE[o] * (eps[j] - e) for e in terms(o, x, v)])(o, j)
        return SynthesisNLP(req, objective="margin:pareto.primary", exact_isotropy=False, extra=extra,
                            drop=("pareto.primary",), params=eps), eps

    solves, iters = 0, 0
    nlps = {o: build(o, [n for n in names if n != o])[0] for o in names}

    def loose(o):  # ε values that constrain nothing, for the NLP whose primary is o
        return np.array([LOOSE * SENSE[n] for n in names if n != o])

    def run(o, params, x0s=None):
        nonlocal solves, iters
        r = nlps[o].solve(params=params, x0s=x0s)
        solves, iters = solves + r.starts, iters + r.n_iter
        return r

    # anchors: each objective alone, then (lexicographically) the next one at that optimum, so that
    # each anchor is a non-dominated end of the front and the ε grid spans only the trade-off
    anchors = {}
    for i, o in enumerate(names):
        r = run(o, loose(o))
        if not r.success:
            raise InputError("requirements", None, f"no design meets the hard requirements (optimising {o} alone)",
                             "run synth design on the file for the failing requirement")
        best = _scaled(terms, o, req, r.x)
        nxt = names[(i + 1) % m]
        p = loose(nxt)
        p[[n for n in names if n != nxt].index(o)] = best + SENSE[o] * (1e-7 * abs(best) + 1e-9)
        r2 = run(nxt, p, x0s=[(r.x - nlps[nxt].lo) / nlps[nxt].span])
        anchors[o] = r2.x if r2.success else r.x
    primary, others = names[0], names[1:]
    nlp = nlps[primary]
    scaled = {o: {a: float(_scaled(terms, o, req, x)) for a, x in anchors.items()} for o in others}
    grids = []
    for o in others:
        best = scaled[o][o]
        worst = max(scaled[o].values()) if SENSE[o] > 0 else min(scaled[o].values())
        grids.append(np.linspace(worst, best, points))
    results, x_prev, failed = [], anchors[primary], 0
    combos = list(itertools.product(*grids))
    for k, eps in enumerate(combos):
        r = run(primary, np.array(eps), [(x_prev - nlp.lo) / nlp.span])  # warm start from the last point
        if not r.success:  # then from the anchors
            r = run(primary, np.array(eps), [(anchors[o] - nlp.lo) / nlp.span for o in others])
        if r.success:
            x_prev = r.x
            results.append(r.x)
        failed += not r.success
        if progress:
            progress(k + 1, len(combos))
    candidates = results + list(anchors.values())
    pts = []
    for x in candidates:
        ver = verify(req, x)
        if ver.ok:
            pts.append((x, exact_values(req, x, ver)))
    if not pts:
        raise InputError("requirements", None, "no point of the front passes verification", "check the requirements")
    F = np.array([[SENSE[o] * p[1][o] for o in names] for p in pts])
    ok = np.all(np.isfinite(F), axis=1)
    F, pts = F[ok], [p for p, q in zip(pts, ok) if q]
    tol = 1e-7 * np.maximum(np.ptp(F, axis=0), 1e-300)
    first = [i for i in range(len(F)) if not any(np.all(np.abs(F[j] - F[i]) <= tol) for j in range(i))]
    F, pts = F[first], [pts[i] for i in first]  # one of each set of coincident points
    nd = non_dominated(F)
    F, pts = F[nd], [p for p, q in zip(pts, nd) if q]
    order = np.argsort(F[:, 0])
    F, pts = F[order], [pts[i] for i in order]
    lo, hi = F.min(axis=0), F.max(axis=0)
    ref = hi + 0.1 * np.where(hi > lo, hi - lo, np.abs(hi) + 1e-12)
    kn = knee(F)
    from .parameters import design_dict

    return {
        "objectives": [{"name": o, "sense": "min" if SENSE[o] > 0 else "max", "unit": UNIT[o]} for o in names],
        "method": f"epsilon-constraint: {primary} optimised with {', '.join(others)} bounded on a grid of "
                  f"{points} value(s) each; one CasADi/IPOPT NLP re-solved with warm starts; every point verified",
        "points": [{"objectives": p[1] | {}, "design": design_dict(req.design(p[0]))} for p in pts],
        "knee": kn,
        "hypervolume": {"value": float(hypervolume(F, ref)), "reference": {o: float(SENSE[o] * r) for o, r in zip(names, ref)},
                        "note": "in the objectives' own units (N, m, or none), maximised ones negated"},
        "solves": solves, "iterations": iters, "epsilon_points": len(combos), "epsilon_failed": failed, "wall_time_s": time.perf_counter() - t0,
    }


def _scaled(terms: _Terms, name: str, req: Requirements, x) -> float:
    """An objective in the NLP's scaled terms at a numeric design x (the ε grid is in these units)."""
    import casadi as ca

    z = ca.DM(np.asarray(x, float))
    vals = [float(ca.evalf(e)) for e in terms(name, z, req.values(z))]
    return max(vals) if SENSE[name] > 0 else min(vals)
