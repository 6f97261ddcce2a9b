"""Grasp-state plane and the stability index μ* (paper eqs. 17–18, rules in docs/conventions.md).

Once the proximal contact is lost, the object touches the distal phalanx at one point P, fixed in
space. In the proximal frame P = O1 + k2 (cos θ2, sin θ2), and the motion keeps |OP| = d constant,
d² = l1² + k2² + 2 l1 k2 cos θ2. So every contact trajectory is an arc of the circle |OP| = d, run
through at angular rate  λ̇ ∝ −k2 f1  (λ = angle of OP). That is the rule θ̇2 ∝ −(k2 + l1 cos θ2) f1,
k̇2 ∝ −l1 k2 sin θ2 f1 rewritten in polar coordinates about O, and the area element is
dk2 dθ2 = (d/k2) dd dλ.

A start's fate is the first event on its circle in its direction of motion:
  - crossing the equilibrium curve (f1 = 0)             → stable
  - reaching a joint limit or an end of the linkage's assemblable arc → stable
  - reaching k2 = l2                                       → closing-ejection if θ2 increases there,
                                                            opening-ejection if it decreases
  - none, all the way round                                → never settles (not stable)
Each event's position on the circle is known in closed form (exit, limits) or by interpolating the
tabulated equilibrium curve, so no trajectory is integrated. `benchmarks/mu_star.py` compares with
step-by-step integration.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..model.errors import InputError
from ..model.finger import TWO_PI, contact_point, in_arcs
from ..model.statics import proximal_moment, spring_torque
from ..model.transmissions.linkage import closure, linkage_state, transmission_ratio
from .ejection import equilibrium_k2

OUTSIDE, STABLE, CLOSING, OPENING, NEVER = 0, 1, 2, 3, 4
FATE_NAMES = {STABLE: "stable", CLOSING: "closing_ejection", OPENING: "opening_ejection", NEVER: "never_settles"}
DEFAULT_RESOLUTION = 100  # k2 cells; see tests/criteria/test_stability.py::test_converges


@dataclass(frozen=True)
class GraspStatePlane:
    """Fate of every start of a midpoint grid over W (paper Fig. 6).

    ``fate[i, j]`` is the fate of (k2[j], theta2[i]): OUTSIDE, STABLE, CLOSING, OPENING or NEVER.
    ``equilibrium_theta2`` / ``equilibrium_k2`` trace e(θ2) where it lies on the phalanx.
    """

    k2: np.ndarray
    theta2: np.ndarray
    fate: np.ndarray
    equilibrium_theta2: np.ndarray
    equilibrium_k2: np.ndarray


@dataclass(frozen=True)
class MuStar:
    """μ* (eq. 17) and the area fractions of W by fate; the four fractions sum to 1."""

    mu_star: float
    closing_ejection: float
    opening_ejection: float
    never_settles: float
    plane: GraspStatePlane

    @property
    def parts(self) -> dict[str, float]:
        """μ* and the other fates' fractions of W by name (stable, closing_ejection, opening_ejection, never_settles;
        they sum to 1)."""
        return {"stable": self.mu_star, "closing_ejection": self.closing_ejection,
                "opening_ejection": self.opening_ejection, "never_settles": self.never_settles}


def _check_periodic(design) -> None:
    if not design.finger.limited and design.spring.ks > 0:
        raise InputError("finger.theta2_min", None,
                         "a spring needs joint limits: T2 = -ks (theta2 - theta2_0) is not periodic",
                         "give theta2_min and theta2_max")


def _equilibrium_runs(design, m: int):
    """The equilibrium curve on the phalanx as pieces on which d = |OP| is monotone.

    Returns (theta2, e, runs) with runs a list of (d increasing, λ) arrays for np.interp.
    """
    l1, l2 = design.l1, design.l2
    lo, hi = design.finger.span()
    th = np.arange(m) * ((hi - lo) / (m - 1)) + lo  # np.linspace(lo, hi, m), bit for bit
    th[-1] = hi
    ops = _GridTrig()
    cth, sth = ops.cos_sin(th)
    arcs = design.allowed_arcs()
    ok = None if arcs is None or arcs == [(lo, hi)] else in_arcs(th, arcs)  # None: the grid spans one arc
    th_ok = th if ok is None or ok.all() else th[ok]
    with np.errstate(divide="ignore", invalid="ignore"):
        et = equilibrium_k2(th_ok, l1, _grid_ratio(design, th_ok, ops), design.T2(th_ok), design.torque, ops)
    if th_ok is th:
        e = et
    else:
        e = np.full(m, np.nan)
        e[ok] = et
    valid = (e > 0) & (e <= l2)  # on the phalanx (NaN where not allowed, ±inf where f1 has one sign: neither)
    ev = np.where(valid, e, 0.0)
    px, py = l1 + ev * cth, ev * sth  # contact_point(ev, th, l1), cos and sin of the grid taken once
    D = np.sqrt(px * px + py * py)
    lam = np.arctan2(py, px)
    if l2 >= l1:  # P can pass x < 0 (x >= l1 - e else), where λ jumps by 2π: unwrap once for every run
        lam = _unwrap(lam)
    # runs: maximal stretches of segments between valid samples along which d keeps one direction
    key = np.sign(np.diff(D)) * (valid[:-1] & valid[1:])
    edge = [0] + (np.flatnonzero(np.diff(key)) + 1).tolist() + [m - 1]  # where the direction (or validity) changes
    runs = [(a, b) for a, b in zip(edge[:-1], edge[1:]) if key[a] != 0]  # segments a..b-1 = samples a..b

    def tip(i_in, i_out):
        """Where the curve crosses k2 = l2 between two samples (e linear between them): (d, λ)."""
        t = (l2 - e[i_in]) / (e[i_out] - e[i_in])
        x, y = contact_point(l2, th[i_in] + t * (th[i_out] - th[i_in]), l1)
        return math.hypot(x, y), math.atan2(y, x)

    def end(i_in, i_out):
        """Where the curve leaves the phalanx between two samples: at the tip, or at O1 (k2 = 0: d = l1, λ = 0;
        without this end, the circles just off d = l1, which the quadrature weights most, miss their crossing)."""
        if not 0 <= i_out < m:
            return None
        if l2 < e[i_out] < math.inf:  # the curve has left the phalanx at its tip
            return tip(i_in, i_out)
        if -math.inf < e[i_out] <= 0:  # ... or at O1, through k2 = 0
            return l1, 0.0
        return None

    out = []
    for i, j in runs:
        d_run, l_run = D[i:j + 1], lam[i:j + 1]
        s = d_run[-1] - d_run[0]
        # end the run where the curve leaves the phalanx, not at the last sample on it; an end that does not carry
        # on the run's direction (a tangency, or a sample already at O1) is left off, the other end kept
        head, tail = end(i, i - 1), end(j, j + 1)
        head = () if head is None or s * (d_run[0] - head[0]) <= 0 else (head,)
        tail = () if tail is None or s * (tail[0] - d_run[-1]) <= 0 else (tail,)
        if head or tail:  # their λ, in (−π, π], moved by 2π to the run's branch
            head = [(p, q + TWO_PI * round((l_run[0] - q) / TWO_PI)) for p, q in head]
            tail = [(p, q + TWO_PI * round((l_run[-1] - q) / TWO_PI)) for p, q in tail]
            d_run = np.concatenate([[p[0] for p in head], d_run, [p[0] for p in tail]])
            l_run = np.concatenate([[p[1] for p in head], l_run, [p[1] for p in tail]])
        if s < 0:
            d_run, l_run = d_run[::-1], l_run[::-1]
        out.append((d_run, l_run))
    return th[valid], e[valid], out


class _GridTrig:
    """An ``ops`` namespace (synth.model.ops) for the tabulation: cos and sin of an arithmetic progression (the grid
    θ2, or θ2 − ψ in a four-bar's loop) from `_cos_sin_linspace`, both at once and kept for the next call on the same
    array; anything else by numpy."""

    name = "numpy"
    sqrt, atan2, fmax = staticmethod(np.sqrt), staticmethod(np.arctan2), staticmethod(np.maximum)

    def __init__(self):
        self._last = (None, None, None)

    def cos_sin(self, x):
        if self._last[0] is x:
            return self._last[1:]
        cs = None
        if isinstance(x, np.ndarray) and x.ndim == 1 and x.size > 64:
            k = np.arange(x.size)
            h = (x[-1] - x[0]) / (x.size - 1)
            if np.abs(k * h + x[0] - x).max() <= 1e-15 * (1 + abs(x[0]) + abs(x[-1])):  # a progression: tables
                cs = _cos_sin_linspace(float(x[0]), float(x[-1]), x.size)
        cs = cs or (np.cos(x), np.sin(x))
        self._last = (x, *cs)
        return cs

    def cos(self, x):
        return self.cos_sin(x)[0]

    def sin(self, x):
        return self.cos_sin(x)[1]


def _grid_ratio(design, t, ops):
    """R at the tabulation's θ2 ``t``, all where the design can be: a four-bar's loop solved with ``ops``
    (`_GridTrig`) and R = transmission_ratio (eq. 3), as `FourBar.state` where the loop closes; else design.R."""
    tr = design.transmission
    if tr.kind != "linkage" or len(tr.stages) != 1:
        return design.R(t)
    st = tr.stages[0]
    return transmission_ratio(closure(t, design.l1, st.a, st.b, st.c, st.psi, st.sigma, ops), design.l1)


def _cos_sin_linspace(lo, hi, m: int):
    """cos and sin of np.linspace(lo, hi, m) as exp(iθ) = exp(i(lo + q n h)) exp(i r h), k = q n + r: two tables of
    ~√m entries and one product, within a few ulp and ~10× cheaper than np.cos and np.sin of the grid."""
    h = (hi - lo) / (m - 1)
    n = math.isqrt(m - 1) + 1
    k = np.arange(n)
    z = (np.exp(1j * (lo + (n * h) * k))[:, None] * np.exp(1j * (h * k))).ravel()[:m]
    return z.real, z.imag


def _unwrap(x):
    """np.unwrap for angles (jumps > π removed), at a fifth of its cost on a few thousand samples."""
    dx = np.diff(x)
    dx -= TWO_PI * np.rint(dx * (1 / TWO_PI))
    return np.concatenate((x[:1], x[0] + np.cumsum(dx)))


def _rays(arcs) -> set[float]:
    """θ2 of the joint limits and linkage stops, each once, in (−π, π]: the rays from O1 that stop a start."""
    return set() if arcs is None else {round(math.remainder(a, TWO_PI), 12) for arc in arcs for a in arc}


def _ahead(lam_event, lam0, sigma):
    """Angle to travel from λ0 to an event in direction σ, in [0, 2π] (floor is ~3× np.mod)."""
    x = lam_event - lam0
    x *= sigma
    x -= TWO_PI * np.floor(x * (1 / TWO_PI))
    return x


def grid_span(design) -> tuple[float, float]:
    """The θ2 interval the grid covers: the hull of the allowed arcs (a four-bar may close on a
    sliver only), or the finger's span when it can be anywhere."""
    arcs = design.allowed_arcs()
    return design.finger.span() if arcs is None else (min(a for a, _ in arcs), max(b for _, b in arcs))


def grasp_state_plane(design, resolution: int = DEFAULT_RESOLUTION) -> GraspStatePlane:
    """Classify a midpoint grid of `resolution` k2 cells × proportionally many θ2 cells (at least 8)."""
    _check_periodic(design)
    lo, hi = grid_span(design)
    n_k = int(resolution)
    n_t = max(8, int(round(n_k * (hi - lo) / (math.pi / 2))))
    k2 = (np.arange(n_k) + 0.5) * (design.l2 / n_k)
    th = lo + (np.arange(n_t) + 0.5) * ((hi - lo) / n_t)
    row_ok = in_arcs(th, design.allowed_arcs())
    K2, TH = np.meshgrid(k2, th[row_ok])
    fate = np.zeros((n_t, n_k), dtype=np.int8)
    fate[row_ok], (e_th, e_k2) = _classify(design, K2, TH)
    return GraspStatePlane(k2, th, fate, e_th, e_k2)


def classify(design, k2, theta2) -> np.ndarray:
    """Fate (STABLE, CLOSING, OPENING or NEVER) of starts (k2, θ2) in W; OUTSIDE where θ2 is not allowed."""
    _check_periodic(design)
    k2, theta2 = np.broadcast_arrays(np.asarray(k2, float), np.asarray(theta2, float))
    ok = in_arcs(theta2, design.allowed_arcs()) & (k2 > 0) & (k2 <= design.l2)
    out = np.zeros(k2.shape, dtype=np.int8)
    out[ok] = _classify(design, k2[ok], theta2[ok])[0]
    return out


def _classify(design, K2, TH):
    """Fates of starts (K2, TH), all in W, and the equilibrium curve samples (θ2, e) used."""
    l1, l2, Ta = design.l1, design.l2, design.torque
    arcs = design.allowed_arcs()
    R, T2 = design.R(TH), design.T2(TH)
    sigma = -np.sign(proximal_moment(K2, TH, l1, R, T2, Ta))  # sign of λ̇
    sigma[sigma == 0] = 1.0
    px, py = contact_point(K2, TH, l1)
    d2 = px * px + py * py
    d = np.sqrt(d2)
    lam0 = np.arctan2(py, px)

    INF = np.inf
    best = np.full(K2.shape, INF)
    kind = np.full(K2.shape, NEVER, dtype=np.int8)

    def offer(lam_event, valid, k):
        dist = np.where(valid, _ahead(lam_event, lam0, sigma), INF)
        better = dist < best
        best[better] = dist[better]
        kind[better] = k if np.ndim(k) == 0 else k[better]

    # exit circle k2 = l2: cos λ = (d² + l1² − l2²)/(2 d l1); θ2 rises there iff σ(d² − l1² + l2²) > 0
    cx = (d2 + l1 * l1 - l2 * l2) / (2 * d * l1)
    ok = np.abs(cx) <= 1
    lx = np.arccos(np.clip(cx, -1, 1))
    exit_kind = np.where(sigma * (d2 - l1 * l1 + l2 * l2) > 0, CLOSING, OPENING).astype(np.int8)
    for lam_e in (lx, -lx):
        offer(lam_e, ok, exit_kind)

    # joint limits and ends of assemblable arcs: rays from O1 at θL
    if arcs is not None:
        for tl in _rays(arcs):
            cl, sl = math.cos(tl), math.sin(tl)
            disc = d2 - (l1 * sl) ** 2
            root = np.sqrt(np.maximum(disc, 0))
            for k in (-l1 * cl + root, -l1 * cl - root):
                offer(np.arctan2(k * sl, l1 + k * cl), (disc >= 0) & (k > 0), STABLE)

    # equilibrium curve crossings
    e_th, e_k2, runs = _equilibrium_runs(design, 4097 if arcs is None else 2049)
    for d_run, l_run in runs:
        offer(np.interp(d, d_run, l_run), (d >= d_run[0]) & (d <= d_run[-1]), STABLE)
    return kind, (e_th, e_k2)


def mu_star(design, resolution: int = DEFAULT_RESOLUTION) -> MuStar:
    """μ* = stable area / area of W (eq. 17) on a midpoint grid; within 0.002 of converged at the default."""
    plane = grasp_state_plane(design, resolution)
    inside = plane.fate != OUTSIDE
    n = inside.sum()
    frac = {k: float((plane.fate == k).sum() / n) for k in (STABLE, CLOSING, OPENING, NEVER)}
    return MuStar(frac[STABLE], frac[CLOSING], frac[OPENING], frac[NEVER], plane)


def integrate_fates(design, k2, theta2, step: float = 2e-3) -> np.ndarray:
    """Reference fates of starts (k2, θ2) by RK4 integration of their contact trajectories, all together.

    Slow and independent of the closed-form events above: it integrates the rule of
    docs/conventions.md, (θ̇2, k̇2) ∝ −f1 (k2 + l1 cos θ2, l1 k2 sin θ2), scaled to unit speed of P,
    with ``step`` × l1 per step, and stops each start at its first event: f1 changes sign, θ2 leaves
    the allowed range, k2 reaches l2, or P has gone once round its circle. Used by the tests, the
    reproduction and as the baseline in `benchmarks/mu_star.py`.
    """
    _check_periodic(design)
    l1, l2, Ta = design.l1, design.l2, design.torque
    arcs = design.allowed_arcs()

    def sign_f1(k, t):
        return np.sign(proximal_moment(k, t, l1, ratio_where_closed(design, t), design.T2(t), Ta))

    def rate(k, t, s):
        dd = np.sqrt(l1 * l1 + k * k + 2 * l1 * k * np.cos(t))
        return -s * (k + l1 * np.cos(t)) / (k * dd), -s * l1 * np.sin(t) / dd

    k, t = (np.atleast_1d(np.asarray(v, float)).copy() for v in (k2, theta2))
    fate = np.full(k.shape, NEVER, dtype=np.int8)
    idx = np.arange(k.size)
    s0 = sign_f1(k, t)
    s0[s0 == 0] = 1.0
    budget = TWO_PI * np.sqrt(l1 * l1 + k * k + 2 * l1 * k * np.cos(t))  # one full turn of the circle
    h, travelled = step * l1, 0.0
    while idx.size and travelled < budget.max():
        a1 = rate(k, t, s0)
        a2 = rate(k + h / 2 * a1[1], t + h / 2 * a1[0], s0)
        a3 = rate(k + h / 2 * a2[1], t + h / 2 * a2[0], s0)
        a4 = rate(k + h * a3[1], t + h * a3[0], s0)
        t_new = t + h / 6 * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
        k_new = k + h / 6 * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
        travelled += h
        out = k_new >= l2
        ended = np.where(out, np.where(t_new > t, CLOSING, OPENING), 0).astype(np.int8)
        if arcs is None:
            t_new = np.remainder(t_new + math.pi, TWO_PI) - math.pi
        else:
            ended[~out & ~in_arcs(t_new, arcs)] = STABLE
        live = ended == 0
        flip = np.zeros(live.shape, bool)
        flip[live] = sign_f1(k_new[live], t_new[live]) != s0[live]
        ended[flip] = STABLE
        ended[(ended == 0) & (travelled >= budget)] = NEVER
        done = ended != 0
        fate[idx[done]] = ended[done]
        idx, k, t, s0, budget = idx[~done], k_new[~done], t_new[~done], s0[~done], budget[~done]
    return fate


def integrate_fate(design, k2: float, theta2: float, step: float = 2e-3) -> int:
    """The reference fate of one start (`integrate_fates`)."""
    return int(integrate_fates(design, k2, theta2, step)[0])


# -- μ* by quadrature over the circles |OP| = d ------------------------------------------------------
EXIT, STOP, EQUILIBRIUM = 1, 2, 3  # kinds of event on a circle
GRADING = 4  # intervals graded towards d = l1 (4^-1 .. 4^-4 of l1 away)
_GRADED = 1 + np.array([s * 4.0 ** -k for k in range(1, GRADING + 1) for s in (-1, 1)])  # × l1
NODES = 6  # Gauss nodes per interval: within 5e-5 of converged, 1e-4 on a tabulated curve (tests/criteria)


def _circle_measure(E, A, B, pairs: int):
    """G(λ) = ∫₀^λ dλ'/√(A − B cos λ') at each event λ in [−π, π] of E (0 where NaN), and G(π), per row.

    An incomplete elliptic integral of the 1st kind: A − B cos λ = (A + B)(1 − m cos²(λ/2)),
    m = 2B/(A + B), and ψ = π/2 − |λ|/2 gives F(ψ|m). G is odd: the first ``pairs`` column pairs of E
    are events ±λ, and only their first column is integrated."""
    from scipy.special import ellipk, ellipkinc

    m = np.minimum(2 * B / (A + B), 1 - 1e-16)
    c = 2 / np.sqrt(A + B)
    K = ellipk(m)
    X = E[:, _own_columns(pairs, E.shape[1])]
    g = np.sign(X) * c * (K - ellipkinc(np.pi / 2 - np.abs(X) / 2, m))  # NaN where X is: F(NaN|m) costs nothing
    g[np.isnan(g)] = 0.0
    G = np.empty(E.shape)
    G[:, _own_columns(pairs, E.shape[1])] = g
    G[:, 1:2 * pairs:2] = -g[:, :pairs]
    return G, c * K


@functools.lru_cache(maxsize=32)
def _own_columns(pairs: int, m: int) -> np.ndarray:
    """The columns of E that `_circle_measure` integrates: the first of each ± pair, and every column after them."""
    return np.r_[np.arange(0, 2 * pairs, 2), np.arange(2 * pairs, m)]


@functools.lru_cache(maxsize=8)
def _gauss(n: int):
    """Gauss–Legendre on [−1, 1] through t ↦ sin(πt/2): nodes crowd both ends, where events appear or vanish as
    √(d − d0) (a circle meets an end of the curve, the exit circle, a ray tangentially), so that the integrand is
    smooth in t."""
    x, w = np.polynomial.legendre.leggauss(n)
    return np.sin(np.pi / 2 * x), w * (np.pi / 2) * np.cos(np.pi / 2 * x)


def _breakpoints(design, runs) -> np.ndarray:
    """Radii d where the events on the circle change their structure (exits, rays, curve ends)."""
    l1, l2 = design.l1, design.l2
    rays = sorted(_rays(design.allowed_arcs()))
    out = [x for d_run, _ in runs for x in (float(d_run[0]), float(d_run[-1]))]
    if rays:  # the curve meets a ray
        th = np.array(rays)
        with np.errstate(all="ignore"):
            e = equilibrium_k2(th, l1, ratio_where_closed(design, th), design.T2(th), design.torque).tolist()
        out += [math.sqrt(l1 * l1 + k * k + 2 * l1 * k * math.cos(tl)) for tl, k in zip(rays, e) if 0 < k <= l2]
    return _sorted_breakpoints(l1, l2, rays, out)


def _sorted_breakpoints(l1: float, l2: float, rays, curve) -> np.ndarray:
    """One design's breakpoints: those of the exits and the rays at θ2 = ``rays``, the radii ``curve`` where the
    equilibrium curve's events begin or end, and the grading towards d = l1; in [lo, hi], sorted, each once."""
    # d² = l1² − l2²: where an exit turns from closing- to opening-ejection (θ2 rises at the exit iff
    # σ (d² − l1² + l2²) > 0); not a break of μ*, but of the split, which Gauss-Legendre must not straddle
    out = [abs(l1 - l2), l1, l1 + l2, math.sqrt(max(l1 * l1 - l2 * l2, 0.0))] + list(curve)
    for tl in rays:
        out += [abs(l1 * math.sin(tl)), math.sqrt(max(l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(tl), 0.0))]
    # d/k2 is singular at O1 (d = l1): grade the intervals geometrically towards it
    out += (l1 * _GRADED).tolist()
    lo, hi = max(l1 - l2, 0.0), l1 + l2  # the radii W spans
    return np.array(sorted({min(max(x, lo), hi) for x in out + [lo, hi]}))


def _nodes(br, nodes: int, area: float):
    """Gauss nodes d between the breakpoints br and their weights / |W| (``area``)."""
    x, w = _gauss(nodes)
    a, b = br[:-1, None], br[1:, None]
    return ((b - a) / 2 * x + (a + b) / 2).ravel(), ((b - a) / 2 * w).ravel() / area


def mu_star_shares(design, nodes: int = NODES) -> MuStar:
    """μ* and the other fates' shares of W by the circle quadrature (the one μ* every command reports), with the
    grid's plane left out (``plane`` None: draw it with `grasp_state_plane`)."""
    s, c, o, _ = (max(float(x), 0.0) for x in _shares(design, nodes))
    total = s + c + o
    if total > 1.0:  # the quadrature's error (< 5e-5): the shares of W are shares, summing to 1
        s, c, o = s / total, c / total, o / total
    return MuStar(s, c, o, max(0.0, 1.0 - (s + c + o)), None)


def mu_star_circles(design, nodes: int = NODES) -> float:
    """μ* (eq. 17) as ∫ over d of the stable measure of each circle |OP| = d, divided by |W|.

    On a circle the fate is piecewise constant between events (the exits k2 = l2, the limit rays
    and linkage stops, the crossings of the equilibrium curve), and the area element is
    dk2 dθ2 = (d/k2) dd dλ, so each circle's stable measure is a sum of closed-form elliptic
    integrals. The d integral is Gauss–Legendre with `nodes` points (through sin(πt/2), `_gauss`) between
    structural breakpoints, graded towards d = l1, where d/k2 is singular. At the default 6 nodes it is within
    5e-5 of its converged value (1e-4 where the curve is tabulated: four-bars and springs)
    (tests/criteria/test_stability.py); `mu_star_shares` gives the split of the rest too.
    """
    return float(_shares(design, nodes)[0])


def _shares(design, nodes: int) -> np.ndarray:
    """One design's (stable, closing-ejection, opening-ejection, never settles): `mu_star_circles_batch` of
    [design], by the same circles and events, its arcs taken as one flat array (`_flat_shares`)."""
    l1, l2 = design.l1, design.l2
    if _curve_is_round(design):
        R = -design.transmission.alpha
        d, wd, E, K = _round_one(design, nodes)
        arcs, pairs = design.finger.limit_arcs(), 2

        def f1_sign(px, k2sq, th):
            return _round_f1_sign(R, l1, px, k2sq)
    else:
        d, wd, E, K = _circles(design, nodes)
        arcs, pairs = design.allowed_arcs(), 1

        def f1_sign(px, k2sq, th):
            return np.sign(proximal_moment(np.sqrt(k2sq), th, l1, ratio_where_closed(design, th), design.T2(th),
                                           design.torque))

    def sigma(px, py, k2sq):  # σ = −sign f1 at arcs' midpoints in W; 0 where θ2 is not allowed
        if arcs is None:
            return -f1_sign(px, k2sq, np.arctan2(py, px - l1))
        th = np.arctan2(py, px - l1)
        out = np.zeros(len(th))
        ok = in_arcs(th, arcs)
        out[ok] = -f1_sign(px[ok], k2sq[ok], th[ok])
        return out

    return _flat_shares(d, wd, E, K, l1, l2, pairs, sigma)


def _flat_shares(d, wd, E, K, l1: float, l2: float, pairs: int, sigma_of) -> np.ndarray:
    """`_fates` of one design's circles on its arcs alone: every event of every circle in one flat array (no NaN
    padding), sorted by circle and λ; each arc runs from an event to the next on its circle, the last wrapping
    round to the first (+2π). ``sigma_of(x, y, k2²)``: σ at the midpoints of the arcs inside W."""
    dd = d[:, None]
    G, G_pi = _circle_measure(E, dd * dd + l1 * l1, 2 * dd * l1, pairs)
    ok = ~np.isnan(E)
    r = np.nonzero(ok)[0]  # each event's circle, ascending
    lam, kind, g = E[ok], K[ok], G[ok]
    order = np.lexsort((lam, r))
    lam, kind, g = lam[order], kind[order], g[order]
    wraps = np.append(r[1:] != r[:-1], True)  # the last event of its circle
    nxt = np.arange(1, len(r) + 1)
    nxt[wraps] = np.searchsorted(r, r[wraps])  # ... whose arc ends at the circle's first event
    lam_n, g_n = lam[nxt], g[nxt]
    lam_n[wraps] += TWO_PI
    g_n[wraps] += 2 * G_pi[r[wraps], 0]
    mid = (lam + lam_n) / 2
    dr = d[r]
    px, py = dr * np.cos(mid), dr * np.sin(mid)
    k2sq = dr * dr + l1 * l1 - 2 * l1 * px  # k2² at the midpoint
    inside = (k2sq < l2 * l2) & (k2sq > 0)
    sigma = np.zeros(len(r))
    sigma[inside] = sigma_of(px[inside], py[inside], k2sq[inside])
    dest = np.where(sigma > 0, kind[nxt], kind)
    meas = wd[r] * dr * (g_n - g)
    # ejected: θ2 rises at the exit (closing) iff σ (d² − l1² + l2²) > 0, as the grid's rule
    ejected = (sigma != 0) & (dest == EXIT)
    closing = ejected & (sigma * (dr * dr - l1 * l1 + l2 * l2) > 0)
    s = min(max(meas[(sigma != 0) & ~ejected].sum(), 0.0), 1.0)  # a fraction; can pass 1 by the error (< 5e-5)
    c, o = meas[closing].sum(), meas[ejected & ~closing].sum()
    return np.array([s, c, o, min(max(1.0 - (s + c + o), 0.0), 1.0)])


def mu_star_circles_batch(designs, nodes: int = NODES, parts: bool = False) -> np.ndarray:
    """`mu_star_circles` of many designs, their circles evaluated together (one array pass); with ``parts``
    an (n, 4) array of the fractions stable, closing-ejection, opening-ejection, never settles.

    Tendons without a spring take the closed-form path (`mu_star_round`), all at once; the others tabulate their
    curves together from their parameters (`mu_star_tabulated`)."""
    out = np.zeros((len(designs), 4))
    round_ = [i for i, q in enumerate(designs) if _curve_is_round(q)]
    other = [i for i, q in enumerate(designs) if not _curve_is_round(q)]
    if round_:
        qs = [designs[i] for i in round_]
        lim = np.array([(q.finger.theta2_min, q.finger.theta2_max) if q.finger.limited else (np.nan, np.nan)
                        for q in qs])
        out[round_] = mu_star_round(np.array([q.l1 for q in qs]), np.array([q.l2 for q in qs]),
                                    np.array([q.transmission.alpha for q in qs]), lim, nodes, parts=True)
    if other:
        out[other] = _tabulated_shares([designs[i] for i in other], nodes)
    return out if parts else out[:, 0]


def mu_star_round(l1, l2, alpha, limits=None, nodes: int = NODES, parts: bool = False) -> np.ndarray:
    """μ* of tendon fingers without spring from arrays: l1, l2 [m], α = r2/r1 ≠ 1, and ``limits`` (n, 2) θ2 limits
    [rad] (NaN rows: the full circle; None: all full). As `mu_star_circles_batch`, without Design objects
    (`synth robust` samples them by the thousand)."""
    l1, l2, alpha = (np.asarray(v, float) for v in (l1, l2, alpha))
    lim = np.full((len(l1), 2), np.nan) if limits is None else np.asarray(limits, float)
    R = -alpha
    d, wd, E, K, sizes = _round_circles(l1[:, None], l2[:, None], R[:, None], lim, nodes)
    rows = np.repeat(np.arange(len(l1)), sizes)
    limited = ~np.isnan(lim[:, 0])

    def sigma(px, k2sq, th_of, inside):
        r, L1 = R[rows][:, None], l1[rows][:, None]
        if limited.any():  # joint limits: one arc each
            lo = np.where(limited, lim[:, 0], 0.0)[rows][:, None]
            span = np.where(limited, lim[:, 1] - lim[:, 0], 2 * TWO_PI)[rows][:, None]
            inside = inside & (np.mod(th_of() - lo, TWO_PI) <= span + 1e-12)
        return np.where(inside, -_round_f1_sign(r, L1, px, k2sq), 0.0)

    out = _fates(d, wd, E, K, l1[rows][:, None], l2[rows][:, None], rows, len(l1), 2, sigma)
    return out if parts else out[:, 0]


def _round_f1_sign(R, l1, px, k2sq):
    """sign f1 of a tendon without spring at P = (x, ·), k2² from O1: T2 = 0 and Ta > 0, so f1 has the sign of
    k2 (k2 (1 + R) + R l1 cos θ2) = (1 + R) k2² + R l1 (x − l1)."""
    return np.sign((1 + R) * k2sq + R * l1 * (px - l1))


def _tabulated_shares(designs, nodes: int) -> np.ndarray:
    """(n, 4) shares of designs whose equilibrium curve is tabulated: `mu_star_tabulated` of their parameters,
    four-bars and sprung tendons apart."""
    for q in designs:
        _check_periodic(q)
    out = np.zeros((len(designs), 4))
    four = np.array([q.transmission.kind == "linkage" for q in designs], bool)
    for linkage in (True, False):
        idx = np.flatnonzero(four == linkage)
        if len(idx):
            out[idx] = mu_star_tabulated(*design_arrays([designs[i] for i in idx]), nodes=nodes, parts=True)
    return out


def design_arrays(designs) -> tuple:
    """`mu_star_tabulated`'s arguments (l1, l2, Ta, ks, θ2₀, limits, arcs, linkage, R) read off 2-phalanx Designs,
    all four-bars or all tendons."""
    four = designs[0].transmission.kind == "linkage"
    lim = [(q.finger.theta2_min, q.finger.theta2_max) if q.finger.limited else (np.nan, np.nan) for q in designs]
    return (np.array([q.l1 for q in designs]), np.array([q.l2 for q in designs]),
            np.array([q.torque for q in designs]), np.array([q.spring.ks for q in designs]),
            np.array([q.spring.theta2_0 for q in designs]), np.array(lim), [q.allowed_arcs() for q in designs],
            np.array([(s.a, s.b, s.c, s.psi, s.sigma) for s in (q.transmission.stages[0] for q in designs)])
            if four else None, None if four else np.array([-q.transmission.alpha for q in designs]))


TABULATED_BLOCK = 24  # designs tabulated together: (24 × 2049) arrays stay in cache (250 at once ran 2.7× slower)


def mu_star_tabulated(l1, l2, Ta, ks, theta2_0, limits, arcs, linkage=None, R=None, nodes: int = NODES,
                      parts: bool = False) -> np.ndarray:
    """μ* of 2-phalanx designs whose equilibrium curve is tabulated, from arrays, many at once: the same samples of the
    curve, runs, breakpoints and circles as `_circles` of each design (the one-design path), without Design objects
    (`synth robust` samples four-bars by the thousand; `mu_star_circles_batch` reads Designs' arrays,
    `design_arrays`).

    l1, l2 [m], Ta [N·m], ks [N·m/rad], θ2₀ [rad]: (n,); ``limits`` (n, 2) θ2 limits [rad] (NaN rows: none);
    ``arcs`` each design's allowed θ2 arcs (`Design.allowed_arcs`: None or a non-empty list of (lo, hi) [rad]);
    the transmission either ``linkage`` (n, 5) four-bars (a, b, c [m], ψ [rad], σ = ±1) or ``R`` (n,) the constant
    ratios −α of tendons. A spring needs limits (`_check_periodic`)."""
    l1, l2, Ta, ks, th0 = (np.asarray(v, float) for v in (l1, l2, Ta, ks, theta2_0))
    lim = np.asarray(limits, float).reshape(len(l1), 2)
    fb = None if linkage is None else np.asarray(linkage, float).reshape(len(l1), 5)
    out = np.zeros((len(l1), 4))
    full = np.array([a is None for a in arcs], bool)
    for group, m in ((full, 4097), (~full, 2049)):  # the samples of `_circles`
        idx = np.flatnonzero(group)
        for i in (idx[k:k + TABULATED_BLOCK] for k in range(0, len(idx), TABULATED_BLOCK)):
            out[i] = _tabulated_batch(l1[i], l2[i], Ta[i], ks[i], th0[i], lim[i], [arcs[j] for j in i],
                                      None if fb is None else fb[i], None if R is None else np.asarray(R, float)[i],
                                      m, nodes)
    return out if parts else out[:, 0]


def _tabulated_batch(l1, l2, Ta, ks, th0, lim, arcs, fb, R, m: int, nodes: int) -> np.ndarray:
    """(n, 4) shares of `mu_star_tabulated` for designs tabulated on m samples each: `_equilibrium_runs`,
    `_breakpoints` and `_circles` on (designs × samples) arrays, the runs of every design in one flat array."""
    n = len(l1)
    col = lambda v, rows: v[rows][:, None]  # noqa: E731  (per-design values beside arrays of rows)

    def ratio(th, rows, trig=None):  # R(θ2), 0 where a four-bar does not close (`ratio_where_closed`)
        if fb is None:
            return np.broadcast_to(col(R, rows), np.broadcast_shapes(th.shape, (len(rows), 1)))
        return linkage_state(th, col(l1, rows), *(col(fb[:, k], rows) for k in range(5)), trig, crank=False).R

    n_arcs = max((len(a) for a in arcs if a is not None), default=0)
    arc = np.full((n, max(n_arcs, 1), 2), np.nan)
    for i, a in enumerate(arcs):
        if a:
            arc[i, :len(a)] = a

    def allowed(th, rows):  # `in_arcs` per row; np.mod(x, 2π) as x − 2π⌊x/2π⌋ (3× faster)
        shape = np.broadcast_shapes(th.shape, (len(rows), 1))
        ok = np.zeros(shape, bool) if n_arcs else np.ones(shape, bool)
        for k in range(n_arcs):
            lo_k, hi_k = col(arc[:, k, 0], rows), col(arc[:, k, 1], rows)
            x = th - lo_k
            x -= TWO_PI * np.floor(x * (1 / TWO_PI))
            ok |= x <= (hi_k - lo_k) + 1e-12
        return ok

    ray_sets = [sorted(_rays(a)) for a in arcs]
    rays = np.full((n, max(max(map(len, ray_sets)), 1)), np.nan)
    for i, r in enumerate(ray_sets):
        rays[i, :len(r)] = r
    every = np.arange(n)
    L1, L2 = l1[:, None], l2[:, None]
    lo, hi = np.maximum(l1 - l2, 0.0), l1 + l2

    # -- the curve on m samples of the span, split into runs on which d is monotone (`_equilibrium_runs`)
    limited = ~np.isnan(lim[:, 0])
    span = np.column_stack([np.where(limited, lim[:, 0], -math.pi), np.where(limited, lim[:, 1], math.pi)])
    if (span == span[0]).all():  # one grid for every design (θ2 rows (1, m)): its trig once
        span = span[:1]
    th = np.linspace(span[:, 0], span[:, 1], m, axis=1)
    whole = n_arcs == 0 or (len(span) == 1 and all(a == [tuple(span[0])] for a in arcs))  # every sample allowed
    with np.errstate(divide="ignore", invalid="ignore"):
        e = equilibrium_k2(th, L1, ratio(th, every, (np.cos(th), np.sin(th))),
                           spring_torque(th, ks[:, None], th0[:, None]), Ta[:, None])
        if not whole:
            e[~allowed(th, every)] = np.nan
        valid = (e > 0) & (e <= L2)
        px, py = contact_point(e, th, L1)  # not on the phalanx where not valid: left out below
        D, lam = np.sqrt(px * px + py * py), np.arctan2(py, px)
        dD = np.diff(D, axis=1)
    both = valid[:, :-1] & valid[:, 1:]
    key = np.zeros((n, m + 1), np.int8)  # sign of each segment's d step between valid samples, 0 at both ends
    key[:, 1:m] = (both & (dD > 0)).view(np.int8) - (both & (dD < 0)).view(np.int8)
    edge = np.flatnonzero(key[:, 1:] != key[:, :-1])  # where the direction (or validity) changes
    er, ec = edge // m, edge % m
    first = np.flatnonzero((ec < m - 1) & (key[er, ec + 1] != 0))
    rr, ra, rb = er[first], ec[first], ec[first + 1]  # run: design rr, samples ra..rb
    nr = len(rr)
    e, D, lam = e.ravel(), D.ravel(), lam.ravel()
    th_flat, th_row = th.ravel(), th.shape[0] == 1 and n > 1

    def thf(f):  # θ2 at flat indices f
        return th_flat[f % m] if th_row else th_flat[f]

    f0, f1 = rr * m + ra, rr * m + rb  # flat indices of each run's first and last samples
    s = np.sign(D[f1] - D[f0])

    def end(f_in, i_out):
        """Where each run's curve leaves the phalanx beyond sample f_in (flat) towards sample i_out of its row: at the
        tip, k2 = l2 (d, λ by e linear between the samples), or at O1 (l1, 0); and whether it does."""
        there = (i_out >= 0) & (i_out < m)
        f_out = rr * m + np.clip(i_out, 0, m - 1)
        eo = e[f_out]
        tip, at_o1 = there & np.isfinite(eo) & (eo > l2[rr]), there & np.isfinite(eo) & (eo <= 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (l2[rr] - e[f_in]) / (eo - e[f_in])
            x, y = contact_point(l2[rr], thf(f_in) + t * (thf(f_out) - thf(f_in)), l1[rr])
        return np.where(tip, np.sqrt(x * x + y * y), l1[rr]), np.where(tip, np.arctan2(y, x), 0.0), tip | at_o1

    hd, hl, hm = end(f0, ra - 1)
    td, tl, tm = end(f1, rb + 1)
    hm &= s * (D[f0] - hd) > 0  # an end that does not carry on the run's direction is left off
    tm &= s * (td - D[f1]) > 0
    a_d, b_d = np.where(hm, hd, D[f0]), np.where(tm, td, D[f1])  # the run's d at its first and last ends
    d_lo, d_hi = np.minimum(a_d, b_d), np.maximum(a_d, b_d)
    size = rb - ra + 1
    start = np.r_[0, np.cumsum(size)[:-1]].astype(int)
    run = np.repeat(np.arange(nr), size)
    samp = f0[run] + np.arange(size.sum()) - start[run]  # every run's samples (flat), run after run
    per = np.bincount(rr, minlength=n)
    local = np.arange(nr) - np.r_[0, np.cumsum(per)[:-1]][rr]  # run number within its design

    # -- breakpoints (`_breakpoints`), padded with lo, and the circles between them
    ends = np.full((n, 2 * max(per.max(initial=0), 1)), np.nan)
    ends[rr, 2 * local], ends[rr, 2 * local + 1] = d_lo, d_hi
    with np.errstate(divide="ignore", invalid="ignore"):
        T = np.where(np.isnan(rays), 0.0, rays)
        e_ray = equilibrium_k2(T, L1, ratio(T, every), spring_torque(T, ks[:, None], th0[:, None]), Ta[:, None])
        e_ray = np.where(np.isnan(rays) | ~((e_ray > 0) & (e_ray <= L2)), np.nan, e_ray)
        br = np.hstack([np.abs(l1 - l2)[:, None], L1, hi[:, None], np.sqrt(np.maximum(l1 * l1 - l2 * l2, 0.0))[:, None],
                        np.abs(L1 * np.sin(rays)), np.sqrt(np.maximum(L1 * L1 + L2 * L2 + 2 * L1 * L2 * np.cos(rays), 0)),
                        ends, np.sqrt(L1 * L1 + e_ray * e_ray + 2 * L1 * e_ray * np.cos(rays)), L1 * _GRADED,
                        lo[:, None], hi[:, None]])
    br = np.sort(np.clip(np.where(np.isnan(br), lo[:, None], br), lo[:, None], hi[:, None]), axis=1)
    ir, ik = np.nonzero(br[:, 1:] > br[:, :-1])  # np.unique's intervals
    a, b = br[ir, ik][:, None], br[ir, ik + 1][:, None]
    x, w = _gauss(nodes)
    d = ((b - a) / 2 * x + (a + b) / 2).ravel()
    area = l2 * np.array([TWO_PI if q is None else sum(hi_ - lo_ for lo_, hi_ in q) for q in arcs])
    wd = ((b - a) / 2 * w / area[ir][:, None]).ravel()
    owner = np.repeat(ir, nodes)

    # -- the events on each circle (`_circles`): exits, rays, and each run of its design by interpolation
    Lc1, Lc2 = l1[owner], l2[owner]
    lx = _exit_events(d, Lc1, Lc2)
    ev, kind = [lx, -lx], [EXIT, EXIT]
    for k in range(rays.shape[1]):
        ev += _ray_events(d * d, Lc1, rays[owner, k])
        kind += [STOP, STOP]
    eq = np.full((len(d), ends.shape[1] // 2), np.nan)
    if nr:
        circ = np.bincount(owner, minlength=n)
        c0 = np.r_[0, np.cumsum(circ)[:-1]]
        pr = np.repeat(np.arange(nr), circ[rr])  # (run, circle of its design) pairs
        pc = c0[rr][pr] + np.arange(len(pr)) - np.r_[0, np.cumsum(circ[rr])[:-1]][pr]
        dq = d[pc]
        # np.interp(d, d_run, l_run) of `_equilibrium_runs`' runs: the bracketing pair of samples (or the head or tail
        # segment), found by one search over every run's samples ordered by s·d, each run in its own unit of the key
        sc = s / hi[rr]
        q = np.searchsorted(4.0 * run + sc[run] * D[samp], 4.0 * pr + sc[pr] * dq, side="right") - 1
        q = np.clip(q, start[pr] - 1, start[pr] + size[pr] - 1)
        in_head, in_tail = q < start[pr], q == start[pr] + size[pr] - 1
        q0 = samp[np.clip(q, start[pr], start[pr] + size[pr] - 2)]  # the pair q0, q0 + 1 inside the run
        x0 = np.where(in_head, hd[pr], np.where(in_tail, D[q0 + 1], D[q0]))
        x1 = np.where(in_head, D[q0], np.where(in_tail, td[pr], D[q0 + 1]))
        y0 = np.where(in_head, hl[pr], np.where(in_tail, lam[q0 + 1], lam[q0]))
        y1 = np.where(in_head, lam[q0], np.where(in_tail, tl[pr], lam[q0 + 1]))
        dy = y1 - y0
        dy -= TWO_PI * np.rint(dy * (1 / TWO_PI))  # `_unwrap`
        with np.errstate(divide="ignore", invalid="ignore"):
            lam_q = dy / (x1 - x0) * (dq - x0) + y0
            eq[pc, local[pr]] = np.where((dq >= d_lo[pr]) & (dq <= d_hi[pr]),
                                         np.remainder(lam_q + np.pi, TWO_PI) - np.pi, np.nan)
    E = np.column_stack(ev + [eq])
    keep = ~np.isnan(E).all(axis=0)
    keep[:2] = True  # the exit pair (`_circle_measure`'s pairs = 1); a column no circle meets is left out
    E = E[:, keep]
    K = np.broadcast_to(np.array(kind + [EQUILIBRIUM] * eq.shape[1], dtype=np.int8)[keep], E.shape)

    def sigma(px, k2sq, th_of, inside):
        out = np.zeros(px.shape)
        i = np.flatnonzero(inside)
        th = th_of(i)
        rows = owner[i // px.shape[1]]
        ok = allowed(th[:, None], rows)[:, 0]
        i, th, rows = i[ok], th[ok], rows[ok]
        k2 = np.sqrt(np.maximum(k2sq.ravel()[i], 0.0))
        f = proximal_moment(k2, th, l1[rows], ratio(th[:, None], rows)[:, 0],
                            spring_torque(th, ks[rows], th0[rows]), Ta[rows])
        out.flat[i] = -np.sign(f)
        return out

    return _fates(d, wd, E, K, Lc1[:, None], Lc2[:, None], owner, n, 1, sigma)


def _fates(d, wd, E, K, l1, l2, owner, n_designs: int, pairs: int, sigma_of) -> np.ndarray:
    """(n, 4) fractions of W (stable, closing-ejection, opening-ejection, never settles) from the circles.

    Circle r has radius d[r], weight wd[r] and its events E[r] (λ, NaN where absent) of kinds K[r]; its design is
    owner[r], with l1, l2 per circle (column arrays). On each circle the events split it into arcs; an arc's fate is
    that of the event its motion runs into (σ, the sign of λ̇, at its midpoint: ``sigma_of(x, k2², θ2(), inside)``),
    and its measure is d (G(end) − G(start)) (`_circle_measure`; ``pairs``: E's leading ± column pairs)."""
    m = E.shape[1]
    dd = d[:, None]
    G, G_pi = _circle_measure(E, dd * dd + l1 * l1, 2 * dd * l1, pairs)
    order = np.argsort(np.where(np.isnan(E), np.inf, E), axis=1)
    rows = np.arange(E.shape[0])[:, None]
    E, K, G = E[rows, order], K[rows, order], G[rows, order]
    n = (~np.isnan(E)).sum(axis=1)[:, None]
    # arcs between consecutive events, the last one wrapping round to the first (+2π)
    j = np.arange(m)[None, :]
    wraps = j + 1 >= n
    nxt = np.where(wraps, 0, j + 1)
    mid = (E + E[rows, nxt] + np.where(wraps, TWO_PI, 0.0)) / 2
    px = dd * np.cos(mid)
    k2sq = dd * dd + l1 * l1 - 2 * l1 * px  # k2² at the midpoint
    inside = (j < n) & (k2sq < l2 * l2) & (k2sq > 0)

    def th_of(i=None):  # θ2 at the midpoints; at the flat indices i of the arcs only if given
        if i is None:
            return np.arctan2(dd * np.sin(mid), px - l1)
        r = i // m
        return np.arctan2(d[r] * np.sin(mid.ravel()[i]), px.ravel()[i] - l1[r, 0])

    sigma = sigma_of(px, k2sq, th_of, inside)
    dest = np.where(sigma > 0, K[rows, nxt], K)
    meas = dd * (G[rows, nxt] - G + np.where(wraps, 2 * G_pi, 0.0))

    def total(mask):
        return np.bincount(owner, wd * np.where(mask, meas, 0.0).sum(axis=1), minlength=n_designs)

    # ejected: θ2 rises at the exit (closing) iff σ (d² − l1² + l2²) > 0, as the grid's rule
    ejected = (sigma != 0) & (dest == EXIT)
    closing = ejected & (sigma * (dd * dd - l1 * l1 + l2 * l2) > 0)
    out = np.stack([total((sigma != 0) & (dest != EXIT)), total(closing), total(ejected & ~closing)], axis=1)
    out[:, 0] = np.clip(out[:, 0], 0.0, 1.0)  # a fraction; the quadrature can pass 1 by its error (< 5e-5)
    return np.column_stack([out, np.clip(1.0 - out.sum(axis=1), 0.0, 1.0)])  # the rest never settles


def _curve_is_round(design) -> bool:
    """True for a tendon without spring (R constant, T2 ≡ 0, R ≠ −1): e(θ2) = c cos θ2 is then a circle."""
    tr = design.transmission
    return tr.kind == "tendon" and design.spring.ks == 0 and tr.r1 != tr.r2


def _round_circles(l1, l2, R, lim, nodes: int):
    """`_circles` of tendons without spring, all designs at once, with every event in closed form: l1, l2, R
    (n, 1) arrays, lim (n, 2) θ2 limits (NaN: the full circle).

    Their equilibrium curve e(θ2) = c cos θ2, c = −R l1/(1 + R) (eq. 2 with T2 = 0), is in the proximal
    frame the circle through O1 with centre C = (l1 + c/2, 0) and radius |c|/2; every point of it but O1 is a
    point of the curve with e > 0. It meets |OP| = d at x = (d² + l1² + l1 c)/(2 l1 + c), λ = ±arccos(x/d).
    Returns (d, weights, events, kinds, circles per design); every design has the same number of circles
    (breakpoints that do not apply repeat an end of [lo, hi] and weigh nothing)."""
    c = -R * l1 / (1 + R)
    cx, rho = l1 + c / 2, np.abs(c) / 2
    lo, hi = np.maximum(l1 - l2, 0.0), l1 + l2
    with np.errstate(invalid="ignore", divide="ignore"):
        qx = l1 + l2 * l2 / c  # the curve at the tip, k2 = l2 (when l2 <= |c|)
        qy2 = l2 * l2 - (qx - l1) ** 2
        tip = np.where(qy2 >= 0, np.sqrt(qx * qx + qy2), np.nan)
        cols = [np.abs(l1 - l2), l1, hi, np.sqrt(np.maximum(l1 * l1 - l2 * l2, 0.0)), np.abs(np.abs(cx) - rho),
                np.abs(cx) + rho, tip, lo]
        cols.append(l1 * _GRADED)
        if not np.isnan(lim).all():
            for tl in lim.T:
                tl = tl[:, None]
                e = c * np.cos(tl)
                cols += [np.abs(l1 * np.sin(tl)), np.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * np.cos(tl)),
                         np.where((e > 0) & (e <= l2), np.sqrt(l1 * l1 + e * e + 2 * l1 * e * np.cos(tl)), np.nan)]
    br = np.hstack(cols)
    br = np.sort(np.clip(np.where(np.isfinite(br), br, lo), lo, hi), axis=1)
    x, w = _gauss(nodes)
    a, b = br[:, :-1, None], br[:, 1:, None]
    n_c = (br.shape[1] - 1) * nodes
    d = ((b - a) / 2 * x + (a + b) / 2).reshape(len(l1), n_c)
    area = l2 * np.where(np.isnan(lim[:, :1]), TWO_PI, lim[:, 1:] - lim[:, :1])
    wd = ((b - a) / 2 * w).reshape(len(l1), n_c) / area
    d2 = d * d
    with np.errstate(invalid="ignore", divide="ignore"):  # d = 0 where l1 = l2: no exit, no crossing
        lx = _exit_events(d, l1, l2)
        lq = _round_crossings(d, d2, l1, l2, c)
    ev, kind = [lx, -lx, lq, -lq], [EXIT, EXIT, EQUILIBRIUM, EQUILIBRIUM]  # ± pairs first (_circle_measure)
    if not np.isnan(lim).all():
        for tl in lim.T:
            ev += _ray_events(d2, l1, tl[:, None])
            kind += [STOP, STOP]
    E = np.stack(ev, axis=2).reshape(-1, len(ev))
    K = np.broadcast_to(np.array(kind, dtype=np.int8), E.shape)
    return d.ravel(), wd.ravel(), E, K, [n_c] * len(l1)


def _round_crossings(d, d2, l1, l2, c):
    """λ ≥ 0 where the round curve (`_round_circles`) meets |OP| = d (−λ is the other), NaN where it does not:
    x = (d² + l1² + l1 c)/(2 l1 + c), λ = arccos(x/d), with 0 < k2² ≤ l2² there."""
    xq = (d2 + l1 * l1 + l1 * c) / (2 * l1 + c)
    k2q = d2 + l1 * l1 - 2 * l1 * xq  # k2² there
    return np.where((np.abs(xq) <= d) & (k2q > 0) & (k2q <= l2 * l2), np.arccos(np.clip(xq / d, -1, 1)), np.nan)


def _round_one(design, nodes: int):
    """`_round_circles` of one design, its breakpoints in floats: (d, weights, events, kinds), the events' leading
    two ± pairs as there."""
    f, l1, l2 = design.finger, design.l1, design.l2
    R = -design.transmission.alpha
    c = -R * l1 / (1 + R)
    cx, rho = l1 + c / 2, abs(c) / 2
    qx = l1 + l2 * l2 / c  # the curve at the tip, k2 = l2 (when l2 <= |c|)
    qy2 = l2 * l2 - (qx - l1) ** 2
    curve = [abs(abs(cx) - rho), abs(cx) + rho] + ([math.sqrt(qx * qx + qy2)] if qy2 >= 0 else [])
    rays = list(f.limits[0]) if f.limited else []
    for tl in rays:
        e = c * math.cos(tl)
        if 0 < e <= l2:
            curve.append(math.sqrt(l1 * l1 + e * e + 2 * l1 * e * math.cos(tl)))
    d, wd = _nodes(_sorted_breakpoints(l1, l2, rays, curve), nodes, l2 * (rays[1] - rays[0] if rays else TWO_PI))
    d2 = d * d
    with np.errstate(invalid="ignore", divide="ignore"):  # d = 0 where l1 = l2: no exit, no crossing
        lx, lq = _exit_events(d, l1, l2), _round_crossings(d, d2, l1, l2, c)
    ev, kind = [lx, -lx, lq, -lq], [EXIT, EXIT, EQUILIBRIUM, EQUILIBRIUM]
    if rays:
        ev += _ray_events(d2[:, None], l1, np.array(rays))
        kind += [STOP] * 4
    E = np.column_stack(ev)
    return d, wd, E, np.broadcast_to(np.array(kind, dtype=np.int8), E.shape)


def _exit_events(d, l1, l2):
    """λ ≥ 0 where the circle |OP| = d meets the exit circle k2 = l2 (−λ is the other): cos λ = (d² + l1² − l2²)/(2 d l1);
    NaN where they do not meet."""
    with np.errstate(invalid="ignore"):
        return np.arccos((d * d + l1 * l1 - l2 * l2) / (2 * d * l1))  # NaN where |cos λ| > 1


def _ray_events(d2, l1, tl):
    """The two λ where the ray θ2 = tl from O1 (a joint limit or a linkage stop) meets |OP|² = d2 (NaN where it does
    not): P = O1 + k (cos tl, sin tl) with k > 0 the roots of k² + 2 l1 k cos tl + l1² = d²."""
    cl, sl = np.cos(tl), np.sin(tl)
    disc = d2 - (l1 * sl) ** 2
    root = np.sqrt(np.maximum(disc, 0))
    return [np.where((disc >= 0) & (k > 0), np.arctan2(k * sl, l1 + k * cl), np.nan)
            for k in (-l1 * cl + root, -l1 * cl - root)]


def _circles(design, nodes: int):
    """One design's quadrature circles: radii d, weights (Gauss weight / |W|), and the events on
    each circle, λ in (−π, π] (NaN where absent) with their kinds (EXIT, STOP, EQUILIBRIUM)."""
    _check_periodic(design)
    l1, l2 = design.l1, design.l2
    arcs = design.allowed_arcs()
    # as the grid: 4097 samples over the full circle, 2049 within limits (2049 over the full circle missed a
    # sliver of a four-bar's curve by 7e-4 of μ*; 1025 within limits miss ~3e-4; benchmarks/RESULTS.md)
    _, _, runs = _equilibrium_runs(design, 4097 if arcs is None else 2049)
    d, wd = _nodes(_breakpoints(design, runs), nodes, l2 * (TWO_PI if arcs is None else sum(q - p for p, q in arcs)))
    lx = _exit_events(d, l1, l2)
    ev = [lx, -lx]
    rays = sorted(_rays(arcs))
    if rays:
        ev += _ray_events((d * d)[:, None], l1, np.array(rays))
    # crossings of the curve: NaN off a run's radii; λ brought into [−π, π)
    ev += [np.interp(d, d_run, l_run, left=np.nan, right=np.nan) for d_run, l_run in runs]
    E = np.column_stack(ev)
    n_stop = E.shape[1] - 2 - len(runs)
    if l2 >= l1:  # an unwrapped run (`_equilibrium_runs`)
        E[:, 2 + n_stop:] = np.remainder(E[:, 2 + n_stop:] + np.pi, TWO_PI) - np.pi
    kind = np.array([EXIT, EXIT] + [STOP] * n_stop + [EQUILIBRIUM] * len(runs), dtype=np.int8)
    return d, wd, E, np.broadcast_to(kind, E.shape)



def ratio_where_closed(design, th):
    """R(θ2), and 0 where a four-bar does not close (an integrator may step just past a stop)."""
    st = design.transmission.state(th, design.l1) if design.transmission.kind == "linkage" else None
    return design.R(th) if st is None else st.R
