"""`synth robust` on an n-phalanx finger file: what its forces become once its parts are made to tolerance.

Monte Carlo over the file's ``[tolerances]`` box (the scrambled Sobol samples of synth.synthesis.tolerance), the worst case
over the box's corners and the samples, and ∂q/∂p × band by central differences, for each phalanx force f_i at
each contact, each contact's isotropy error max f − min f, and (a cascade) the least sin²δ of every stage over the
joint range. The result is a :class:`synth.synthesis.robust.RobustResult`, so its text, JSON and plots are those of 2
phalanges.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..analysis.isotropy import isotropy_error
from ..model.chain import ChainDesign, range_grid
from .robust import DEFAULT_SAMPLES, Band, Probability, Quantity, RobustResult, Sensitivity, _spread, _wilson
from .tolerance import SEED, Worst, box_corners, box_samples

KINDS = {"lengths": "length", "pulley_radii": "length", "spring_stiffness": "stiffness", "crank_length": "length",
         "coupler_length": "length", "output_length": "length", "output_angle": "angle"}
STAGE = ("crank_length", "coupler_length", "output_length", "output_angle")
CORNERS_MAX = 10  # toleranced values up to which every corner of the box is evaluated (2¹⁰ = 1024)
RANGE_POINTS = 400  # points of the joint range where a sample's cascade must close


@dataclass(frozen=True)
class ChainTolerance:
    """A band on one value of the design: ``key`` (a KINDS key) entry ``index`` (phalanx, joint 2..n or stage, from
    0), as synth.synthesis.problem.Tolerance."""

    key: str
    index: int
    band: float
    distribution: str = "uniform"
    relative: bool = False

    @property
    def name(self) -> str:
        return f"{self.key}[{self.index}]"

    @property
    def kind(self) -> str:
        return KINDS[self.key]


def nominal(design: ChainDesign, key: str) -> list[float]:
    """The design's values under ``key`` (SI), one per entry; [] where the design has none (a tendon's stages)."""
    tr = design.transmission
    if key == "lengths":
        return list(design.finger.lengths)
    if key == "pulley_radii":
        return list(tr.radii) if tr.kind == "tendon" else []
    if key == "spring_stiffness":
        return list(design.spring.stiffness)
    if tr.kind != "linkage":
        return []
    return [getattr(s, {"crank_length": "a", "coupler_length": "b", "output_length": "c",
                        "output_angle": "psi"}[key]) for s in tr.stages]


class ChainToleranced:
    """An n-phalanx finger, its contacts (k, θ) and its bands: the box, its samples and corners, and each quantity
    at any points of it."""

    def __init__(self, design: ChainDesign, contacts, tols):
        self.design, self.contacts, self.tols = design, list(contacts), tuple(tols)
        x0 = np.array([nominal(design, t.key)[t.index] for t in self.tols])
        half = np.array([t.band * (abs(x) if t.relative else 1.0) for t, x in zip(self.tols, x0)])
        self.nominal, self.lo, self.hi = x0, x0 - half, x0 + half
        self.names = [t.name for t in self.tols]
        self.linkage = design.transmission.kind == "linkage"
        if self.linkage:
            m = max(2, round(RANGE_POINTS ** (1 / (design.n - 1))))
            self.grid = range_grid(design.finger, m)

    def quantity_names(self) -> list[str]:
        out = [f"f{i + 1}[{c}]" for c in range(len(self.contacts)) for i in range(self.design.n)]
        out += [f"isotropy_error[{c}]" for c in range(len(self.contacts))]
        return out + (["assembly_margin"] if self.linkage else [])

    def values(self, P: np.ndarray) -> dict[str, np.ndarray]:
        """Each KINDS key's values at the rows of P (m, bands) [SI]: (m, entries), the nominal where not toleranced."""
        out = {key: np.tile(np.asarray(nominal(self.design, key), float), (len(P), 1)) for key in KINDS}
        for j, t in enumerate(self.tols):
            out[t.key][:, t.index] = P[:, j]
        return out

    def evaluate(self, P: np.ndarray) -> dict[str, np.ndarray]:
        """Every quantity at each row of P (m, bands) [SI], all rows at once (the model's J, τ and back-substitution
        on arrays); NaN where a stage does not close at a contact."""
        from ..model.chain import cascade_symbolic, contact_jacobian, solve_upper
        from ..model.ops import NUMPY

        d, n, m = self.design, self.design.n, len(P)
        v = self.values(P)
        L = list(v["lengths"].T)  # per phalanx, (m,)
        sp = d.spring
        out = {}
        if self.linkage:
            params = [tuple(v[k][:, i] for k in STAGE) + (s.sigma,) for i, s in enumerate(d.transmission.stages)]
        for c, (k, th) in enumerate(self.contacts):
            T = np.column_stack([-sp.base_stiffness * (th[0] - sp.base_neutral_angle) * np.ones(m)]
                                + [-v["spring_stiffness"][:, j] * (th[j + 1] - sp.neutral_angle[j]) for j in range(n - 1)])
            if self.linkage:
                with np.errstate(divide="ignore", invalid="ignore"):
                    coef, disc = cascade_symbolic(params, L, list(th), NUMPY, eps=0.0)
                C = np.column_stack([np.broadcast_to(x, (m,)) for x in coef])
                closes = np.all([x > 1e-14 for x in disc], axis=0)
            else:
                C, closes = v["pulley_radii"] / v["pulley_radii"][:, :1], np.ones(m, bool)
            J = contact_jacobian(np.broadcast_to(k, (m, n)), np.broadcast_to(th, (m, n)), L)
            f = solve_upper(J, C * d.torque + T)
            f[~closes] = np.nan
            for i in range(n):
                out[f"f{i + 1}[{c}]"] = f[:, i]
            out[f"isotropy_error[{c}]"] = isotropy_error(f)
        if self.linkage:
            grid = [self.grid[:, j][None, :] for j in range(n)]
            wide = [tuple(x[:, None] if isinstance(x, np.ndarray) else x for x in p) for p in params]
            disc = cascade_symbolic(wide, [x[:, None] for x in L], grid, NUMPY)[1]
            out["assembly_margin"] = np.min([np.broadcast_to(x, (m, len(self.grid))).min(axis=1) for x in disc], axis=0)
        return {k: out[k] for k in self.quantity_names()}

    def samples(self, n: int, seed: int = SEED) -> np.ndarray:
        """n scrambled Sobol points on the box (synth.synthesis.tolerance.box_samples)."""
        return box_samples(self.nominal, self.lo, self.hi, [t.distribution for t in self.tols], n, seed)


def chain_robust(design: ChainDesign, contacts, tols, samples: int = DEFAULT_SAMPLES, seed: int = SEED,
                 progress=None) -> RobustResult:
    """Monte Carlo, worst case and sensitivities of an n-phalanx finger over its bands ``tols``
    (:class:`ChainTolerance`); ``progress(done, total)`` after each batch of samples."""
    tol = ChainToleranced(design, contacts, tols)
    t0 = time.perf_counter()
    P = tol.samples(samples, seed)
    vals = {k: np.empty(0) for k in tol.quantity_names()}
    for start in range(0, len(P), 250):
        part = tol.evaluate(P[start:start + 250])
        vals = {k: np.r_[vals[k], part[k]] for k in vals}
        if progress:
            progress(min(start + 250, len(P)), len(P))
    t_mc = time.perf_counter() - t0
    nom = tol.evaluate(tol.nominal[None, :])
    C = box_corners(tol.lo, tol.hi) if len(tol.names) <= CORNERS_MAX else None
    Cv = tol.evaluate(C) if C is not None else None
    half = (tol.hi - tol.lo) / 2
    steps = []
    for j in range(len(tol.names)):
        e = np.zeros(len(tol.names))
        e[j] = half[j] / 2
        steps += [tol.nominal + e, tol.nominal - e]
    S = tol.evaluate(np.array(steps))  # (q(+band/2) − q(−band/2)) ≈ ∂q/∂p × band
    how = ("corners and samples" if C is not None else f"samples (more than {CORNERS_MAX} bands: no corners)") + \
        ", not certified (exact at a corner only where q is monotone in each band)"
    quantities = {}
    for name in tol.quantity_names():
        pool = np.r_[vals[name], Cv[name]] if Cv is not None else vals[name]
        pool = pool[np.isfinite(pool)]
        lo, hi = (float(pool.min()), float(pool.max())) if pool.size else (None, None)
        sens = {p: float(S[name][2 * j] - S[name][2 * j + 1]) for j, p in enumerate(tol.names)}
        quantities[name] = Quantity("" if name == "assembly_margin" else "N", float(nom[name][0]),
                                    *_spread(vals[name]), Worst(lo, hi, how, how, None), sens)
    forces = [k for k in quantities if k.startswith("f")]
    probability, worst = {}, {}
    ok = np.all([np.nan_to_num(vals[k], nan=-1.0) > 0 for k in forces], axis=0) if forces else None
    if ok is not None:
        probability["forces_positive"] = Probability(float(ok.mean()), _wilson(int(ok.sum()), len(P)), len(P))
        worst["forces_positive"] = all(quantities[k].worst_case.lo is not None and quantities[k].worst_case.lo > 0
                                       for k in forces)
    if tol.linkage:
        a = vals["assembly_margin"] > 0
        probability["assembles_over_the_range"] = Probability(float(a.mean()), _wilson(int(a.sum()), len(P)), len(P))
        w = quantities["assembly_margin"].worst_case.lo
        worst["assembles_over_the_range"] = w is not None and w > 0
    ranking = sorted((Sensitivity(q, p, s) for q, d in quantities.items() for p, s in d.sensitivity.items()
                      if math.isfinite(s)), key=lambda r: -abs(r.scaled_sensitivity))
    bands = tuple(Band(t.name, float(x), float(h), t.distribution, t.kind)
                  for t, x, h in zip(tol.tols, tol.nominal, half))
    return RobustResult(bands, len(P), seed, "scrambled Sobol (scipy.stats.qmc)", probability, worst, quantities,
                        tuple(ranking[:8]), {"monte_carlo": t_mc}, vals)
