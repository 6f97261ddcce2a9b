"""A finger's tolerance box: its toleranced parameters free in their bands, the rest fixed; any number of phalanges.

Every quantity comes from the same expressions as the solvers (`synth.synthesis.blocks.target_forces`, the
fingertip margin, the linkage's closure), evaluated with numpy on all samples at once or with CasADi for
derivatives and the worst-case NLPs. Quantities (SI):
  - 2 phalanges: ``f1[i]``, ``f2[i]``, ``f1-f2[i]`` at each contact [N]; ``closing_ejection_margin``, min over the
    range of k1·k2·f1 at the fingertip / (Ta·l1) (≥ 0 iff free of closing-ejection);
  - n phalanges: ``f1[i]`` … ``fn[i]`` and ``isotropy_error[i]`` (max f − min f) at each contact [N];
  - a four-bar: ``assembly_margin``, min over the range (θ2, or the joint range of n phalanges) of sin²δ of every
    loop (≥ 0 iff it closes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..analysis.ejection import tip_margin
from ..analysis.sobol import sobol
from ..analysis.stability import grid_span, mu_star_circles_batch, mu_star_round, mu_star_tabulated
from ..model.errors import InputError, SynthError
from ..model.finger import Contact, intersect_arcs
from ..model.ops import CASADI, NUMPY
from ..model.parameters import parameters
from ..model.statics import spring_torque
from ..model.transmissions.linkage import MODES, assemblable_arcs, cascade
from .blocks import closing_torques, ratio_and_disc, target_forces
from .requirements import Fixed, Free, Requirements
from .solvers import ipopt_stats
from .solvers.nlp import IPOPT

SEED = 12345  # of the scrambled Sobol sequence: the same samples on every run
GRID = 241  # θ2 samples of the margins over the range (the NLPs use GRID_NLP)
GRID_NLP = 61
IN_FLIGHT = 16  # μ* batches submitted to an executor and not yet collected
CORNERS_MAX = 12  # every corner of the box up to 2^12; beyond, the gradient-sign corners only
RANGE_POINTS = 400  # joint configurations of an n-phalanx range where a sample's cascade must close
CLOSING_POINTS = 61  # points of each joint's closing path where a sample's closing torque is checked


@dataclass(frozen=True)
class Worst:
    """min and max of one quantity over the tolerance box (its unit; None if nowhere finite), and which
    method found each."""

    lo: float | None
    hi: float | None
    lo_method: str
    hi_method: str
    monotone: bool | None  # ∂q/∂p kept its sign in every parameter over the samples (None: not smooth, or not checked)

    def to_dict(self) -> dict:
        """The JSON of one worst case (the quantity's unit): min, max, the method behind each, and
        ``monotone_over_samples``."""
        return {"min": self.lo, "max": self.hi, "min_method": self.lo_method, "max_method": self.hi_method,
                "monotone_over_samples": self.monotone}


class Toleranced:
    """A finger file's design with its [tolerances]: the box, the samples and the quantities."""

    def __init__(self, design, targets, tolerances):
        """The design with each toleranced parameter free in ±band and the rest fixed; targets are
        `Contact` and `Cylinder` as in a requirements file."""
        if not tolerances:
            key = ("lengths" if design.n > 2 else "proximal_length" if design.transmission.kind == "tendon"
                   else "crank_length")
            raise InputError("tolerances", None, "the file has no [tolerances] table",
                             f'add one, e.g. [tolerances] {key} = "0.1 mm" (see the docs: How-to, Tolerances)')
        d = design
        kind, n = d.transmission.kind, d.n
        params = {p.name: Fixed(p.get(d)) for p in parameters(n, kind) if p.slot[0] != "ratio"}
        self.tolerances = tolerances
        for t in tolerances:
            x = params[t.name].value
            half = abs(t.delta(x, 1))
            params[t.name] = Free(x - half, x + half)
        modes = getattr(d.transmission, "stages", None)
        modes = "left" if modes is None else tuple(st.mode for st in modes)
        if n == 2:
            lim = None if not d.finger.limited else (d.finger.theta2_min, d.finger.theta2_max)
            self.req = Requirements(kind, params, tuple(targets), modes, lim, closing_ejection_free=True)
        else:
            self.req = Requirements(kind, params, tuple(targets), modes, limits=d.finger.limits,
                                    base_limits=d.finger.base_limits, objective="best_isotropy")
        self.design, self.n = d, n
        self.names = self.req.free_names()
        self.lo, self.hi = self.req.bounds()
        self.nominal = (self.lo + self.hi) / 2
        self.dist = {t.name: t.distribution for t in tolerances}
        if n == 2:
            self.range = grid_span(d)  # the nominal's range of motion, where the margins are required
            self.grid = np.linspace(*self.range, GRID)
        else:  # joint configurations where a cascade must close
            self.grid = self.req.range_grid(RANGE_POINTS)
        self.data = [np.asarray(t.data(), float) for t in targets]
        self._solvers: dict = {}  # IPOPT solvers of the worst-case refinements, built once each

    @classmethod
    def of_file(cls, inp) -> "Toleranced":
        """A finger file's design and [tolerances]; its contacts held, its objects wrapped."""
        explicit = inp.explicit_contacts()
        targets = tuple(Contact(k=c.k, theta=c.theta) for c in explicit) + tuple(inp.objects)
        return cls(inp.design, targets, inp.tolerances)

    # -- the quantities ------------------------------------------------------------------------
    def names_q(self) -> list[str]:
        """Names of the quantities, in order (module docstring)."""
        out = []
        for i in range(len(self.req.targets)):
            if self.n == 2:
                out += [f"f1[{i}]", f"f2[{i}]", f"f1-f2[{i}]"]
            else:
                out += [f"f{j + 1}[{i}]" for j in range(self.n)] + [f"isotropy_error[{i}]"]
            out.append(f"closing_margin[{i}]")
        if self.n == 2:
            out.append("closing_ejection_margin")
        if self.req.transmission == "linkage":
            out.append("assembly_margin")
        return out

    def smooth(self, X, ops=NUMPY, grid=None) -> dict:
        """Each quantity at the points X (free parameters × points, SI); grid quantities are (grid × points) arrays,
        not yet reduced over the grid. ``isotropy_error`` (n phalanges) only with numpy: a max − min."""
        v = self.req.values(X)
        out = {}
        for i in range(len(self.req.targets)):
            f = target_forces(self.req, v, i, self.data[i], ops).forces
            if self.n == 2:
                out[f"f1[{i}]"], out[f"f2[{i}]"], out[f"f1-f2[{i}]"] = f[0], f[1], f[0] - f[1]
            else:
                for j, fj in enumerate(f):
                    out[f"f{j + 1}[{i}]"] = fj
                if ops is NUMPY:
                    F = np.broadcast_arrays(*f)
                    out[f"isotropy_error[{i}]"] = np.max(F, axis=0) - np.min(F, axis=0)
            if ops is NUMPY:  # the least torque closing onto it [N·m] (a min over the path: no derivative)
                tau = np.broadcast_arrays(*closing_torques(self.req, v, i, self.data[i], ops, CLOSING_POINTS))
                out[f"closing_margin[{i}]"] = np.min(tau, axis=0) * v["Ta"]
        if self.n > 2:
            if self.req.transmission == "linkage" and ops is NUMPY:
                sy = self.req.symbols()
                stages = [tuple(v[s] for s in st) + (MODES[m],) for st, m in zip(sy["stages"], self.req.modes)]
                g = np.asarray(self.grid if grid is None else grid)
                disc = cascade(stages, [v[s] for s in sy["lengths"]], [g[:, j][:, None] for j in range(self.n)])[1]
                out["assembly_margin"] = np.min(np.broadcast_arrays(*disc), axis=0)  # (grid, points)
            return out
        th = self.grid[:, None] if grid is None else grid
        R, disc, _ = ratio_and_disc(self.req, v, th, ops)
        T2 = spring_torque(th, v["ks"], v["theta2_0"])
        out["closing_ejection_margin"] = tip_margin(th, v["l1"], v["l2"], R, T2, v["Ta"], ops) / (v["Ta"] * v["l1"])
        if self.req.transmission == "linkage":
            out["assembly_margin"] = disc
        return out

    def smooth_names(self) -> list[str]:
        """The quantities with CasADi derivatives and worst-case refinements: every one of 2 phalanges but the closing
        margins, the forces of n (an isotropy error is a max − min, a margin a min over a path or a range: corners and
        samples only)."""
        return [k for k in self.names_q() if not k.startswith("closing_margin")] if self.n == 2 else \
            [k for k in self.names_q() if k.startswith("f")]

    def evaluate(self, P: np.ndarray) -> dict[str, np.ndarray]:
        """Every quantity at the points P (points × free parameters), vectorised; grid ones reduced by their min over
        the grid. A force where the linkage does not close is NaN."""
        with np.errstate(all="ignore"):
            q = self.smooth(P.T)
        n = len(P)
        m = len(self.grid)
        out = {k: np.broadcast_to(np.asarray(v, float), (m, n)).min(axis=0) if k.endswith("margin")
               else np.broadcast_to(np.asarray(v, float), (n,)).copy() for k, v in q.items()}
        if "assembly_margin" in out:
            bad = out["assembly_margin"] < 0
            if self.n > 2:  # a sample whose cascade does not close at a contact has no forces there
                bad = bad | ~self._closes_at_targets(P)
            for k in out:
                if k.startswith(("f", "isotropy_error")):
                    out[k][bad] = np.nan
        return out

    def _closes_at_targets(self, P: np.ndarray) -> np.ndarray:
        """Whether every stage closes at every target, per point of P (n-phalanx cascade)."""
        v = self.req.values(P.T)
        ok = np.ones(len(P), bool)
        with np.errstate(all="ignore"):
            for i in range(len(self.req.targets)):
                ts = target_forces(self.req, v, i, self.data[i])
                for d in ts.disc:
                    ok &= np.broadcast_to(np.asarray(d) > 1e-14, ok.shape)
        return ok

    def mu_star(self, P: np.ndarray, progress=None, chunk: int = 250, executor=None) -> np.ndarray:
        """μ* of each point (2 phalanges; `_mu_star`)."""
        if self.n > 2:
            raise InputError("mu_star", None, f"is defined for 2 phalanges; this finger has {self.n}",
                             "synth robust reports the forces and the closure for n phalanges")
        return self._mu_star(P, progress, chunk, executor)

    def _mu_star(self, P: np.ndarray, progress=None, chunk: int = 250, executor=None) -> np.ndarray:
        """μ* of each point (circle quadrature), NaN where the design cannot be built; in batches of ``chunk``
        designs, each reported to ``progress(done, total)``. ``executor`` (e.g. a dask.distributed
        ``Client.get_executor()``) computes the batches, at most IN_FLIGHT at a time: memory stays bounded, and
        the batches, and so the results, are the same whatever the number of workers."""
        out = np.full(len(P), np.nan)
        pending = []  # (indices, end of the batch, future), in submission order

        def collect(idx, end, values):
            out[idx] = values
            if progress:
                progress(end, len(P))

        fast = self._arrays(P)
        for start in range(0, len(P), chunk):
            end = min(start + chunk, len(P))
            if fast is not None:  # from the parameter arrays, no Design objects
                ok = fast[0][start:end]
                idx = list(start + np.flatnonzero(ok))
                job = (mu_star_arrays, *(v[start:end][ok] for v in fast[1:7]),
                       [a for a, o in zip(fast[7][start:end], ok) if o],
                       *(None if v is None else v[start:end][ok] for v in fast[8:]))
            else:
                designs, idx = [], []
                for j in range(start, end):
                    try:
                        designs.append(self.req.design(P[j]))
                        idx.append(j)
                    except SynthError:
                        pass
                job = (mu_star_circles_batch, designs)
            if executor is None:
                collect(idx, end, job[0](*job[1:]))
                continue
            pending.append((idx, end, executor.submit(*job)))
            while len(pending) >= IN_FLIGHT:
                i, e, fu = pending.pop(0)
                collect(i, e, fu.result())
        for i, e, fu in pending:
            collect(i, e, fu.result())
        return out

    def _arrays(self, P: np.ndarray):
        """(buildable, then `mu_star_arrays`' arguments l1, l2, Ta, ks, θ2₀, limits (n, 2), arcs, linkage, R) of the
        points P from their parameter arrays, no Design objects: a point is buildable where its Design would be (lengths
        > 0, Ta > 0, ks ≥ 0, a four-bar that closes somewhere in the range). None for a spring without joint limits
        (its Design's error, `_check_periodic`)."""
        with np.errstate(all="ignore"):
            v = self.req.values(np.asarray(P, float).T)

        def get(k):
            return np.broadcast_to(np.asarray(v[k], float), (len(P),)).copy()

        l1, l2, Ta, ks, th0 = (get(k) for k in ("l1", "l2", "Ta", "ks", "theta2_0"))
        lim = self.req.theta2_limits
        if lim is None and np.any(ks > 0):
            return None
        ok = np.isfinite(l1 + l2 + Ta + ks + th0) & (l1 > 0) & (l2 > 0) & (Ta > 0) & (ks >= 0)
        lim_arcs = None if lim is None else [tuple(lim)]
        if self.req.transmission == "linkage":
            a, b, c, psi = (get(k) for k in ("a", "b", "c", "psi"))
            ok &= np.isfinite(a + b + c + psi) & (a > 0) & (b > 0) & (c > 0)
            arcs = [intersect_arcs(assemblable_arcs(*map(float, (l1[i], a[i], b[i], c[i], psi[i]))), lim_arcs)
                    if ok[i] else [] for i in range(len(P))]  # `Design.allowed_arcs`
            ok &= np.array([q is None or len(q) > 0 for q in arcs], bool)
            linkage, R = np.column_stack([a, b, c, psi, np.full(len(P), self.req.sigma)]), None
        else:
            r1, r2 = get("r1"), get("r2")
            ok &= np.isfinite(r1 + r2) & (r1 > 0) & (r2 > 0)
            arcs, linkage, R = [lim_arcs] * len(P), None, -r2 / r1
        limits = np.broadcast_to(np.array(lim or (np.nan, np.nan), float), (len(P), 2))
        return ok, l1, l2, Ta, ks, th0, limits, arcs, linkage, R

    # -- sampling --------------------------------------------------------------------------------
    def samples(self, n: int, seed: int = SEED) -> np.ndarray:
        """`box_samples` of this box."""
        return box_samples(self.nominal, self.lo, self.hi, [self.dist[k] for k in self.names], n, seed)

    def corners(self) -> np.ndarray:
        """`box_corners` of this box."""
        return box_corners(self.lo, self.hi)

    # -- derivatives and the worst case -------------------------------------------------------------
    def _casadi(self, name: str):
        """CasADi Functions of one quantity, built once: q(x, θ2) and its gradient in x, and for a grid
        quantity q at the GRID_NLP samples, q_grid(x)."""
        import casadi as ca

        if not hasattr(self, "_fun"):
            x, th = ca.SX.sym("x", len(self.names)), ca.SX.sym("th")
            if self.n == 2:
                at = self.smooth(x, CASADI, grid=th)
                grid = self.smooth(x, CASADI, grid=ca.DM(np.linspace(*self.range, GRID_NLP)))
            else:  # the forces: no grid (θ stands unused)
                at = grid = self.smooth(x, CASADI)
            self._fun = {k: (ca.Function("q", [x, th], [q]), ca.Function("dq", [x, th], [ca.gradient(q, x)]),
                             ca.Function("qg", [x], [grid[k]]) if k.endswith("margin") else None)
                         for k, q in at.items()}
        return self._fun[name]

    def worst_theta(self, name: str, P: np.ndarray) -> np.ndarray:
        """The θ2 of the grid where a grid quantity is least, at each point of P (0 for the others)."""
        if not name.endswith("margin") or self.n > 2:
            return np.zeros(len(P))
        with np.errstate(all="ignore"):
            vals = np.broadcast_to(np.asarray(self.smooth(P.T)[name], float), (GRID, len(P)))
        return self.grid[np.argmin(np.where(np.isnan(vals), np.inf, vals), axis=0)]

    def gradients(self, name: str, P: np.ndarray) -> np.ndarray:
        """∂q/∂p at the points P (points × parameters) by CasADi, a grid quantity at its argmin θ2; by central
        differences over half a band for the others (`smooth_names`)."""
        if name not in self.smooth_names():
            half = (self.hi - self.lo) / 2
            out = np.empty((len(P), len(self.names)))
            for j in range(len(self.names)):
                e = np.zeros(len(self.names))
                e[j] = half[j] / 2
                up, down = self.evaluate(P + e)[name], self.evaluate(P - e)[name]
                out[:, j] = (up - down) / half[j]  # (q(+band/2) − q(−band/2)) / band
            return out
        ths = self.worst_theta(name, P)
        return np.array(self._casadi(name)[1].map(len(P))(P.T, ths.reshape(1, -1))).T

    def refine(self, name: str, x0: np.ndarray, sense: int) -> tuple[float, np.ndarray] | None:
        """A local IPOPT solve of min (sense = 1) or max (sense = −1) of q over the box from x0.

        Grid quantities: the min over θ2 is taken jointly, min over (x, θ2) of q; its max is an
        epigraph, max t with t ≤ q(x, θ2_j) on GRID_NLP samples."""
        import casadi as ca


        REFINE = IPOPT | {"ipopt.hessian_approximation": "limited-memory"}  # no Hessian to generate
        n = len(self.names)
        span = self.hi - self.lo
        z0 = (x0 - self.lo) / span
        _, _, q_grid = self._casadi(name)
        if q_grid is not None and sense == -1:  # the max of a min over θ2: an epigraph, per quantity
            z, t = ca.SX.sym("z", n), ca.SX.sym("t")
            q0 = float(np.nanmin(np.array(q_grid(x0))))
            solver = ca.nlpsol("worst", "ipopt", {"x": ca.vertcat(z, t), "f": -t,
                                                  "g": q_grid(self.lo + span * z) - t}, REFINE)
            sol = solver(x0=np.r_[z0, q0], lbx=np.r_[np.zeros(n), -np.inf], ubx=np.r_[np.ones(n), np.inf],
                         lbg=np.zeros(GRID_NLP), ubg=np.full(GRID_NLP, np.inf))
            return self._checked(name, solver, sol, span)
        # everything else: one NLP for every quantity and both senses, built once, over (x, θ2):
        # min s·Σ w_k q_k(x, θ2) with w one-hot and s = ±1 as parameters (θ2 moves only grid quantities)
        names = self.smooth_names()
        if "all" not in self._solvers:
            z, th = ca.SX.sym("z", n), ca.SX.sym("th")
            w, sgn = ca.SX.sym("w", len(names)), ca.SX.sym("s")
            x = self.lo + span * z
            f = sgn * sum(w[k] * self._casadi(q)[0](x, th) for k, q in enumerate(names))
            self._solvers["all"] = ca.nlpsol("worst", "ipopt", {"x": ca.vertcat(z, th), "p": ca.vertcat(w, sgn),
                                                                "f": f}, REFINE)
        t0 = float(self.worst_theta(name, x0[None, :])[0])  # start at the start's worst θ2
        solver = self._solvers["all"]
        t_lo, t_hi = self.range if self.n == 2 else (0.0, 0.0)
        sol = solver(x0=np.r_[z0, t0], p=np.r_[np.eye(len(names))[names.index(name)], sense],
                     lbx=np.r_[np.zeros(n), t_lo], ubx=np.r_[np.ones(n), t_hi])
        return self._checked(name, solver, sol, span)

    def _checked(self, name: str, solver, sol, span) -> tuple[float, np.ndarray] | None:
        """A refinement's point, its value checked on the full θ2 grid (not the NLP's)."""
        if not ipopt_stats(solver)["success"]:
            return None
        xs = self.lo + span * np.clip(np.array(sol["x"]).ravel()[:len(self.names)], 0, 1)
        val = float(self.evaluate(xs[None, :])[name][0])
        return (val, xs) if math.isfinite(val) else None


def box_samples(nominal, lo, hi, dists, n: int, seed: int = SEED) -> np.ndarray:
    """n points of a scrambled Sobol sequence mapped onto the box [lo, hi] about ``nominal``: per parameter uniform
    on ±band, or "normal" with σ = band/3 truncated at ±band."""
    from scipy.special import ndtri

    u = sobol(len(dists), n, seed)
    z = np.empty_like(u)
    for j, dist in enumerate(dists):
        z[:, j] = np.clip(ndtri(u[:, j]) / 3, -1, 1) if dist == "normal" else 2 * u[:, j] - 1
    return nominal + z * (hi - lo) / 2


def box_corners(lo, hi) -> np.ndarray:
    """Every corner of the box [lo, hi]: 2ⁿ points × n parameters (SI); corner i takes ``hi`` for parameter j where
    bit j of i is set, else ``lo``."""
    n = len(lo)
    bits = ((np.arange(2 ** n)[:, None] >> np.arange(n)) & 1).astype(float)
    return lo + bits * (hi - lo)


def worst_of(tol: Toleranced, name: str, P: np.ndarray | None, C: np.ndarray | None, Cv: dict | None,
             Pv: dict | None = None) -> Worst:
    """min and max over the box: every corner (exact where q is monotone in each parameter), the samples, then IPOPT
    from the best corner (the best sample where no corner's design can be built); None where nothing is finite.
    ``P``: samples, also those on which to check monotonicity (None: neither); ``Pv``: their `Toleranced.evaluate`,
    if already known."""
    cand = {1: [], -1: []}  # sense → (value, method, point); finite values only
    smooth = name in tol.smooth_names()
    if C is not None:
        _extremes(cand, Cv[name], C, "corners")  # none where no corner's design can be built
    elif smooth:  # too many corners: the gradient-sign corners of the nominal
        g = tol.gradients(name, tol.nominal[None, :])[0]
        for sense in (1, -1):
            x = np.where(sense * g > 0, tol.lo, tol.hi)
            v = float(tol.evaluate(x[None, :])[name][0])
            if math.isfinite(v):
                cand[sense].append((v, "gradient-sign corner", x))
    if P is not None:  # the box holds every sample: none may pass its worst case
        _extremes(cand, (tol.evaluate(P) if Pv is None else Pv)[name], P, "samples")
    for sense in (1, -1):
        start = cand[sense][0] if cand[sense] else None  # the best corner, else the best sample
        r = tol.refine(name, start[2], sense) if smooth and start is not None else None
        if r is not None:
            cand[sense].append((r[0], f"IPOPT from the best {'corner' if start[1] != 'samples' else 'sample'}", r[1]))
    if not cand[1]:  # no corner, sample or solve reached a design that can be built
        how = "none: no corner or sample of the box can be built"
        return Worst(None, None, how, how, None)
    lo = min(cand[1], key=lambda c: c[0])
    hi = max(cand[-1], key=lambda c: c[0])
    mono = None
    if P is not None and smooth:
        signs = np.sign(tol.gradients(name, P[: min(len(P), 256)]))
        mono = bool(np.all((signs >= 0).all(axis=0) | (signs <= 0).all(axis=0)))
    return Worst(float(lo[0]), float(hi[0]), lo[1], hi[1], mono)


def _extremes(cand: dict, values: np.ndarray, points: np.ndarray, how: str) -> None:
    """Add the least (sense 1) and the largest (sense −1) finite value of ``values`` at ``points`` to ``cand``."""
    if np.isfinite(values).any():
        for sense in (1, -1):
            j = int(np.nanargmin(sense * values))
            cand[sense].append((values[j], how, points[j]))


def corner_mu_star(tol: Toleranced, C: np.ndarray) -> float:
    """The least μ* at the nominal design and the corners C (−inf if none can be built)."""
    mu = tol.mu_star(np.vstack([tol.nominal[None, :], C]))
    return float(np.nanmin(mu)) if np.isfinite(mu).any() else -math.inf


def mu_star_arrays(l1, l2, Ta, ks, theta2_0, limits, arcs, linkage=None, R=None) -> np.ndarray:
    """μ* of 2-phalanx designs from their parameter arrays (`Toleranced._arrays`), as `mu_star_circles_batch` of
    their Designs: tendons without spring (R ≠ −1) in closed form (`mu_star_round`), the rest tabulated
    (`mu_star_tabulated`)."""
    rnd = np.zeros(len(l1), bool) if R is None else (ks == 0) & (R != -1)
    out = np.empty(len(l1))
    if rnd.any():
        out[rnd] = mu_star_round(l1[rnd], l2[rnd], -R[rnd], limits[rnd])
    if (~rnd).any():
        rest = ~rnd
        out[rest] = mu_star_tabulated(l1[rest], l2[rest], Ta[rest], ks[rest], theta2_0[rest], limits[rest],
                                      [q for q, r in zip(arcs, rest) if r], None if linkage is None else linkage[rest],
                                      None if R is None else R[rest])
    return out
