"""`synth robust`: what a finger's claims become once its parts are made to tolerance: Monte Carlo over the
tolerance box (`synth.synthesis.tolerance.Toleranced`), its worst case and the ranked sensitivities."""
from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field

import numpy as np

from .tolerance import CORNERS_MAX, SEED, Toleranced, Worst, worst_of

DEFAULT_SAMPLES = 2000
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Band:
    """One toleranced parameter: its nominal value and half-band (SI, as the parameter) and its distribution."""

    parameter: str
    nominal: float
    band: float
    distribution: str  #: "uniform" on ±band, or "normal" with σ = band/3 truncated at ±band
    kind: str | None = None  #: the unit kind ("length", ...); None: the 2-phalanx parameter's own

    def to_dict(self) -> dict:
        """The JSON of one toleranced parameter (SI): parameter, nominal, band, distribution."""
        return {"parameter": self.parameter, "nominal": self.nominal, "band": self.band,
                "distribution": self.distribution}


@dataclass(frozen=True)
class Quantity:
    """One quantity over the box (unit N for forces, "" for margins and μ*): nominal, sample quantiles
    (p01, p50, p99; None if no sample is finite), sample extremes, worst case, and ∂q/∂p × band at the nominal."""

    unit: str
    nominal: float
    quantiles: tuple[float, float, float] | None
    samples_min: float | None
    samples_max: float | None
    worst_case: Worst
    sensitivity: dict[str, float]

    def to_dict(self) -> dict:
        """The JSON of one quantity (in its ``unit``): nominal, quantiles p01/p50/p99, sample extremes, worst case
        and sensitivities."""
        qs = None if self.quantiles is None else dict(zip(("p01", "p50", "p99"), self.quantiles))
        return {"unit": self.unit, "nominal": self.nominal, "quantiles": qs, "samples_min": self.samples_min,
                "samples_max": self.samples_max, "worst_case": self.worst_case.to_dict(),
                "sensitivity": dict(self.sensitivity)}


@dataclass(frozen=True)
class Probability:
    """A property's share of the samples, with its 95 % Wilson interval (low, high)."""

    probability: float
    ci95: tuple[float, float]
    samples: int

    def to_dict(self) -> dict:
        """The JSON of one property: probability, ci95 as (low, high), samples."""
        return {"probability": self.probability, "ci95": list(self.ci95), "samples": self.samples}


@dataclass(frozen=True)
class Sensitivity:
    """∂q/∂p × band at the nominal: the change of ``quantity`` over one band of ``parameter`` (q's unit)."""

    quantity: str
    parameter: str
    scaled_sensitivity: float


@dataclass(frozen=True)
class RobustResult:
    """`synth robust`: a finger over its manufacturing tolerances (the file's ``[tolerances]``).

    Examples:
        >>> r = synth.robust("problems/robust_linkage.toml", samples=64)
        >>> sorted(r.to_dict())[:3]
        ['most_sensitive', 'probability', 'quantities']
    """

    tolerances: tuple[Band, ...]  #: the toleranced parameters
    samples: int  #: Monte Carlo samples
    seed: int  #: of the scrambled Sobol sequence
    sampler: str
    probability: dict[str, Probability]  #: closing_ejection_free, forces_positive, assembles_over_the_range,
    #: closes_onto_every_target
    survives_worst_case: dict[str, bool]  #: each property, over the whole box by the worst case
    quantities: dict[str, Quantity]  #: f1[i], f2[i], f1-f2[i] [N], closing_ejection_margin, assembly_margin, mu_star
    most_sensitive: tuple[Sensitivity, ...]  #: the eight largest |∂q/∂p × band|, largest first
    timing_s: dict[str, float]  #: monte_carlo_smooth, monte_carlo_mu_star [s]
    values: dict[str, np.ndarray] = field(repr=False, default_factory=dict)  #: each quantity at the samples

    def to_dict(self) -> dict:
        """The JSON of `synth robust --json` (SI)."""
        return {"tolerances": [t.to_dict() for t in self.tolerances], "samples": self.samples, "seed": self.seed,
                "sampler": self.sampler, "probability": {k: p.to_dict() for k, p in self.probability.items()},
                "survives_worst_case": dict(self.survives_worst_case),
                "quantities": {k: q.to_dict() for k, q in self.quantities.items()},
                "most_sensitive": [vars(s).copy() for s in self.most_sensitive], "timing_s": dict(self.timing_s)}

    def _repr_markdown_(self) -> str:
        rows = [f"**{self.samples} samples** over {', '.join(t.parameter for t in self.tolerances)}", "",
                "| property | probability | 95 % interval | whole box |", "|---|---|---|---|"]
        rows += [f"| {k} | {100 * p.probability:.2f} % | {100 * p.ci95[0]:.2f} – {100 * p.ci95[1]:.2f} % | "
                 f"{'yes' if self.survives_worst_case.get(k) else 'no'} |" for k, p in self.probability.items()]
        return "\n".join(rows)


def _wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    c = Z95 * Z95 / n
    mid = (p + c / 2) / (1 + c)
    half = Z95 * math.sqrt(p * (1 - p) / n + c / (4 * n)) / (1 + c)
    return (0.0 if k == 0 else max(0.0, mid - half), 1.0 if k == n else min(1.0, mid + half))


def _spread(v: np.ndarray) -> tuple[tuple[float, float, float] | None, float | None, float | None]:
    """Quantiles (1, 50, 99 %) and extremes of the finite samples of one quantity."""
    v = v[np.isfinite(v)]
    if not v.size:
        return None, None, None
    q = np.quantile(v, [0.01, 0.5, 0.99])
    return (float(q[0]), float(q[1]), float(q[2])), float(v.min()), float(v.max())


def _mu_quantity(tol: Toleranced, mu: np.ndarray, C) -> Quantity:
    """μ*: its spread, a range from the corners and samples (piecewise smooth: not certified), and
    sensitivities by central differences over half the band (the nominal, the ± points and the corners in one
    `Toleranced.mu_star`)."""
    k = len(tol.names)
    steps = np.diag((tol.hi - tol.lo) / 4)  # half the band, each way: ±band/2 of each parameter
    corners = C is not None and len(C) <= 256
    pts = np.vstack([tol.nominal[None, :], tol.nominal + steps, tol.nominal - steps] + ([C] if corners else []))
    at = tol.mu_star(pts)
    up, down, muc = at[1:1 + k], at[1 + k:1 + 2 * k], at[1 + 2 * k:] if corners else None
    sens = {n: float(a - b) for n, a, b in zip(tol.names, up, down)}  # (μ*(+band/2) − μ*(−band/2)) ≈ ∂μ*/∂p × band
    pool = np.r_[mu, muc] if muc is not None else mu
    pool = pool[np.isfinite(pool)]
    how = ("corners and samples" if muc is not None else "samples") + ", not certified (mu* is piecewise smooth)"
    lo, hi = (float(pool.min()), float(pool.max())) if pool.size else (None, None)
    return Quantity("", float(at[0]), *_spread(mu), Worst(lo, hi, how, how, None), sens)


def _verdicts(vals: dict, quantities: dict[str, Quantity], n: int) -> tuple[dict, dict]:
    """(probability of each property over the samples with its 95 % interval, whether it holds over
    the whole box by the worst case)."""
    forces = [k for k in quantities if re.match(r"f\d+\[", k)]
    props = {}
    if "closing_ejection_margin" in vals:
        props["closing_ejection_free"] = ("closing_ejection_margin", vals["closing_ejection_margin"] >= 0)
    if forces:
        props["forces_positive"] = (None, np.all([np.nan_to_num(vals[k], nan=-1.0) > 0 for k in forces], axis=0))
    if "assembly_margin" in vals:
        props["assembles_over_the_range"] = ("assembly_margin", vals["assembly_margin"] >= 0)
    closes = [k for k in quantities if k.startswith("closing_margin[")]
    if closes:  # every phalanx closes onto every target, each from its start to the target's angle
        props["closes_onto_every_target"] = (closes, np.all([np.nan_to_num(vals[k], nan=-1.0) > 0 for k in closes], axis=0))
    probability, worst = {}, {}
    for k, (q, ok) in props.items():
        m = int(np.sum(ok))
        probability[k] = Probability(m / n, _wilson(m, n), n)
        if q is None or isinstance(q, list):
            worst[k] = all(quantities[f].worst_case.lo is not None and quantities[f].worst_case.lo > 0
                           for f in (forces if q is None else q))
        else:
            worst[k] = quantities[q].worst_case.lo is not None and quantities[q].worst_case.lo >= 0
    return probability, worst


def robust(inp, samples: int = DEFAULT_SAMPLES, seed: int = SEED, progress=None, executor=None) -> RobustResult:
    """Monte Carlo, worst case and sensitivities of a toleranced finger file (a
    `synth.files.finger_file.FingerFile`). ``progress(done, total)``: the samples whose μ* is computed;
    ``executor``: where their μ* batches run (e.g. a dask.distributed cluster; default here)."""
    tol = Toleranced.of_file(inp)
    t0 = time.perf_counter()
    P = tol.samples(samples, seed)
    vals = tol.evaluate(P)
    t_mc = time.perf_counter() - t0
    timing = {"monte_carlo_smooth": t_mc}
    if tol.n == 2:
        t0 = time.perf_counter()
        mu = tol.mu_star(P, progress, executor=executor)  # the slow part: 0.1 ms a sample (tendon), ~0.3 ms (four-bar)
        timing["monte_carlo_mu_star"] = time.perf_counter() - t0
    elif progress:
        progress(len(P), len(P))
    nom = tol.evaluate(tol.nominal[None, :])
    C = tol.corners() if len(tol.names) <= CORNERS_MAX else None
    Cv = tol.evaluate(C) if C is not None else None
    quantities = {}
    for name in tol.names_q():
        g = tol.gradients(name, tol.nominal[None, :])[0] * (tol.hi - tol.lo) / 2  # ∂q/∂p × band at the nominal
        unit = "N" if name.startswith(("f", "isotropy")) else "N*m" if name.startswith("closing_margin") else ""
        quantities[name] = Quantity(unit, float(nom[name][0]),
                                    *_spread(vals[name]), worst_of(tol, name, P, C, Cv, vals),
                                    {n: float(x) for n, x in zip(tol.names, g)})
    if tol.n == 2:
        quantities["mu_star"] = _mu_quantity(tol, mu, C)
        vals = vals | {"mu_star": mu}
    probability, worst_ok = _verdicts(vals, quantities, len(P))
    ranking = sorted((Sensitivity(q, p, s) for q, d in quantities.items() for p, s in d.sensitivity.items()
                      if math.isfinite(s)), key=lambda r: -abs(r.scaled_sensitivity))
    bands = tuple(Band(t.name, float(tol.nominal[tol.names.index(t.name)]),
                       float((tol.hi - tol.lo)[tol.names.index(t.name)] / 2), t.distribution,
                       tol.req.parameter(t.name).kind) for t in tol.tolerances)
    return RobustResult(bands, len(P), seed, "scrambled Sobol (Joe-Kuo directions, as scipy.stats.qmc.Sobol)",
                        probability, worst_ok, quantities, tuple(ranking[:8]), timing, vals)
