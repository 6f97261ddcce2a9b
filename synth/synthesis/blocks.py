"""A requirement set's expressions: the hard margins, the isotropy terms and the exact-isotropy residuals, as
named blocks, at given values of its parameters (numbers, numpy arrays, CasADi or cvxpy expressions).

Every solver (closed forms aside) states its problem with `blocks`; the verification computes the same margins
again. Margins are m(x) ≥ 0, dimensionless: one Ta/l1 of force, one l1 of length. A block is named after the
requirement it enforces ("forces.min", "linkage.assembly", …), so an infeasible set can be traced to it. The forces
are the model's (`synth.model.statics.contact_forces`) for any n.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..analysis.ejection import tip_margin
from ..analysis.interference import flange_of, palm_margins, parts
from ..analysis.isotropy import isotropic_ratio
from ..model.finger import Cylinder, cylinder_wrap
from ..model.ops import NUMPY
from ..model.statics import contact_forces, joint_torques, spring_torque
from ..model.transmissions import linkage as lk
from ..model.transmissions.linkage import MODES
from ..model.transmissions.tendon import coefficients as tendon_coefficients
from .requirements import Requirements

DISC_MARGIN = 1e-3  # linkages must keep sin²δ ≥ this over the range (away from the toggles)
FORCE_FLOOR = 1e-6  # with no force bound, every force ≥ this × Ta/l1: strictly positive
TIP_MARGIN = 1e-4  # closing-ejection freedom: fingertip k1·k2·f1 ≥ this × Ta·l1 on the θ2 grid
GRID_AT_ONCE = 256  # numpy batches of up to this many designs take the θ2 grid in one array
DRIVE_MARGIN = 0.01  # the drive: every c_j (joint j's torque per unit Ta) ≥ this over the range
CLOSE_MARGIN = 0.01  # closing: every joint's torque ≥ this × Ta along its path onto each cylinder target
CLOSE_POINTS = 16  # points of each joint's closing path in the NLP (the verification takes 181)
BAND_MARGIN = 1e-4  # the NLP keeps cos²γ this far inside the transmission-angle band (about 0.01°)


def perturbed(req: Requirements, v: dict, signs) -> dict:
    """The values v with each tolerance of `req` at the edge of its band on the side signs[j] (±1)."""
    out = dict(v)
    for t, s in zip(req.tolerances, signs):
        sym = req.parameter(t.name).symbol
        out[sym] = v[sym] + t.delta(v[sym], s)
    if req.transmission == "tendon":  # the pulleys are what is made: the ratio follows them
        out["alpha"] = out["r2"] / out["r1"]
    return out


def robust_blocks(req: Requirements, v: dict, data: list, ops=NUMPY) -> dict[str, list]:
    """The hard margins at every corner of the tolerance box, as blocks "robust.<name>" (exact where
    each margin is monotone in each toleranced parameter; `synth.synthesis.robust` checks the result)."""
    out: dict[str, list] = {}
    for signs in itertools.product((-1.0, 1.0), repeat=len(req.tolerances)):
        for k, ms in blocks(req, perturbed(req, v, signs), data, ops).hard.items():
            out.setdefault(f"robust.{k}", []).extend(ms)
    return out


def ratio_and_disc(req: Requirements, v: dict, theta2, ops=NUMPY):
    """R(θ2), the linkage's closure discriminant (≥ 0 iff it assembles; 1 for a tendon), the closure."""
    if req.transmission == "tendon":
        return -v["alpha"] + 0 * theta2, 1.0 + 0 * theta2, None
    cl = lk.closure(theta2, v["l1"], v["a"], v["b"], v["c"], v["psi"], req.sigma, ops, eps=1e-9)
    return lk.transmission_ratio(cl, v["l1"]), cl.disc, cl


def isotropy_residual(req: Requirements, v: dict, C, cl=None):
    """Zero iff −R(θ2) = C (eq. 6 for a tendon, eq. 8 for a linkage), without R's pole.

    Tendon: C − α. Linkage: (num + den (C − 1))/l1², from R = −1 + num/den (den ≠ 0 off the toggles),
    with ``cl`` the linkage's closure at the target. Used as the exact-isotropy equality; the
    solvers' objectives use f1 − f2 itself.
    """
    if req.transmission == "tendon":
        return C - v["alpha"]
    num, den = lk.ratio_parts(cl, v["l1"])
    return (num + den * (C - 1)) / (v["l1"] * v["l1"])


def target_contact(req: Requirements, v: dict, i: int, data, ops=NUMPY):
    """(k, θ) of target i, lists of n [m] and [rad] (θ1 first): its data are (k1, k2, θ2) (2 phalanges), k_1..k_n and
    θ_1..θ_n, or (x, y, ρ) for a cylinder, wrapped with the lengths of ``v``."""
    if isinstance(req.targets[i], Cylinder):
        lengths = [v[s] for s in req.symbols()["lengths"]]
        return cylinder_wrap(data[0], data[1], data[2], lengths, ops)
    if req.n == 2:
        return [data[0], data[1]], [0.0, data[2]]
    n = req.n
    return [data[j] for j in range(n)], [data[n + j] for j in range(n)]


class TargetState(NamedTuple):
    """The forces [N] at one target, its contact situation, each four-bar stage's closure discriminant there (None
    for a tendon), and (2-phalanx four-bar) its loop closure."""

    forces: list
    k: list
    theta: list
    disc: list | None
    closure: object


def coefficients(req: Requirements, v: dict, theta, ops=NUMPY):
    """(c, disc, closure): T's first row c = (1, c_2, …, c_n) at joint angles θ (a list of n), each stage's sin²δ,
    and for a 2-phalanx four-bar its loop closure (the pole-free isotropy residual needs it)."""
    sy = req.symbols()
    if req.n == 2:
        R, disc, cl = ratio_and_disc(req, v, theta[1], ops)
        return [1.0, -R], (None if cl is None else [disc]), cl
    if req.transmission == "tendon":
        return tendon_coefficients([v[s] for s in sy["radii"]]), None, None
    stages = [tuple(v[s] for s in st) + (MODES[m],) for st, m in zip(sy["stages"], req.modes)]
    c, disc = lk.cascade(stages, [v[s] for s in sy["lengths"]], theta, ops)
    return c, disc, None


def spring_torques(req: Requirements, v: dict, theta) -> list:
    """T_i = −ks_i (θ_i − θ_i0) [N·m] for joints 1..n (a list), from the values ``v``."""
    sy = req.symbols()
    if req.n == 2:
        return [0.0, spring_torque(theta[1], v["ks"], v["theta2_0"])]
    ks1, t01 = sy["base"]
    return [spring_torque(theta[0], v[ks1], v[t01])] + [spring_torque(theta[j + 1], v[k], v[t])
                                                          for j, (k, t) in enumerate(zip(sy["stiffness"], sy["neutral"]))]


def target_forces(req: Requirements, v: dict, i: int, data, ops=NUMPY) -> TargetState:
    """The model's forces f = J⁻ᵀ τ at target i, with its contact situation and the closure there."""
    k, th = target_contact(req, v, i, data, ops)
    c, disc, cl = coefficients(req, v, th, ops)
    lengths = [v[s] for s in req.symbols()["lengths"]]
    f = contact_forces(k, th, lengths, joint_torques(c, v["Ta"], spring_torques(req, v, th)), ops)
    return TargetState(f, k, th, disc, cl)


@dataclass
class Blocks:
    """The problem's expressions at one point, dimensionless (1 = one Ta/l1 of force or one l1 of length).

    ``hard``: margins, each required ≥ 0, named after the requirement they enforce ("forces.min", …).
    ``isotropy``: (f1 − f2) per target. ``isotropy_exact``: the pole-free residual of f1 = f2 per target.
    """

    hard: dict[str, list]
    isotropy: list
    isotropy_exact: list


def blocks(req: Requirements, v: dict, data: list, ops=NUMPY, grid=None) -> Blocks:
    """The hard margins and isotropy expressions of `req` at the values `v`, with ``ops`` numpy or CasADi."""
    if req.n > 2:
        return _blocks_n(req, v, data, ops, grid)
    l1, l2, Ta = v["l1"], v["l2"], v["Ta"]
    fs = Ta / l1
    out: dict[str, list] = {"contact": [], "forces.min": [], "forces.max": [], "linkage.assembly": [],
                            "stability.closing_ejection_free": []}
    iso, exact = [], []
    lo, hi = req.theta2_limits or (-math.pi, math.pi)
    for i in range(len(req.targets)):
        ts = target_forces(req, v, i, data[i], ops)
        (f1, f2), (k1, k2), th = ts.forces, ts.k, ts.theta[1]
        out["contact"] += [(l1 - k1) / l1, (l2 - k2) / l1, k1 / l1, k2 / l1]
        if req.theta2_limits is not None:
            out["contact"] += [th - lo, hi - th]
        fmin = req.force_min if req.force_min is not None else FORCE_FLOOR * fs  # no bound: f1, f2 > 0
        out["forces.min"] += [(f1 - fmin) / fs, (f2 - fmin) / fs]
        if req.force_max is not None:
            out["forces.max"] += [(req.force_max - f1) / fs, (req.force_max - f2) / fs]
        if req.transmission == "linkage":
            out["linkage.assembly"].append(ts.disc[0] - DISC_MARGIN)
        iso.append((f1 - f2) / fs)
        C = isotropic_ratio(k1, k2, th, l1, spring_torque(th, v["ks"], v["theta2_0"]), Ta, ops)
        exact.append(isotropy_residual(req, v, C, ts.closure))
    t = np.asarray(req.theta2_grid() if grid is None else grid, float)
    if ops is not NUMPY:  # CasADi: the whole grid as one column
        ts = [t]
    elif all(isinstance(val, (int, float, np.ndarray, np.generic)) for val in v.values()) and \
            math.prod(shape := np.broadcast_shapes(*(np.shape(val) for val in v.values()))) <= GRID_AT_ONCE:
        ts = [t.reshape((-1,) + (1,) * len(shape))]  # numpy, few designs: one row per θ2, broadcast against v
    else:  # a large batch (one θ2 at a time keeps the arrays in cache), or cvxpy expressions
        ts = list(t)
    band = req.transmission_band if req.drive else None
    for t in ts:
        R, disc, _ = ratio_and_disc(req, v, t, ops)
        if req.transmission == "linkage":
            out["linkage.assembly"] += _rows(disc - DISC_MARGIN, t, ops)
            if req.drive:
                out["closing.drive"] = out.get("closing.drive", []) + _rows(-R - DRIVE_MARGIN, t, ops)
            if band is not None:
                cg = lk.transmission_cos(t, l1, v["a"], v["b"], v["c"], v["psi"], req.sigma, ops)
                out["closing.drive"] += _rows(math.cos(band) ** 2 - BAND_MARGIN - cg * cg, t, ops)
        if req.closing_ejection_free:
            T2 = spring_torque(t, v["ks"], v["theta2_0"])
            m = tip_margin(t, l1, l2, R, T2, Ta, ops) / (Ta * l1) - TIP_MARGIN
            out["stability.closing_ejection_free"] += _rows(m, t, ops)
    out |= _build_blocks(req, v, data, ts, ops)
    out |= closing_blocks(req, v, data, ops)
    return Blocks({k: g for k, g in out.items() if g}, iso, exact)


def _blocks_n(req: Requirements, v: dict, data: list, ops, grid) -> Blocks:
    """`blocks` of n ≥ 3 phalanges: every contact on its phalanx and within the limits, every force within the
    bounds, every four-bar stage closed at each target and over the joint range (``grid``: joint configurations,
    default `Requirements.range_grid`); isotropy as every pairwise difference f_i − f_j, exact isotropy as
    f_i − f_n = 0."""
    sy = req.symbols()
    L = [v[s] for s in sy["lengths"]]
    fs = v["Ta"] / L[0]
    out: dict[str, list] = {"contact": [], "forces.min": [], "forces.max": [], "linkage.assembly": []}
    iso, exact = [], []
    fmin = req.force_min if req.force_min is not None else FORCE_FLOOR * fs
    for i in range(len(req.targets)):
        ts = target_forces(req, v, i, data[i], ops)
        f = ts.forces
        for kj, lj in zip(ts.k, L):
            out["contact"] += [(lj - kj) / L[0], kj / L[0]]
        for j, lim in enumerate(req.joint_limits):
            if lim is not None:
                out["contact"] += [ts.theta[j + 1] - lim[0], lim[1] - ts.theta[j + 1]]
        out["forces.min"] += [(fi - fmin) / fs for fi in f]
        if req.force_max is not None:
            out["forces.max"] += [(req.force_max - fi) / fs for fi in f]
        if ts.disc is not None:
            out["linkage.assembly"] += [d - DISC_MARGIN for d in ts.disc]
        iso += [(f[a] - f[b]) / fs for a in range(len(f)) for b in range(a + 1, len(f))]
        exact += [(fi - f[-1]) / fs for fi in f[:-1]]
    if req.transmission == "linkage":
        stages = [tuple(v[s] for s in st) + (MODES[m],) for st, m in zip(sy["stages"], req.modes)]
        grid = req.range_grid() if grid is None else np.asarray(grid, float)
        one = ops is NUMPY and all(np.ndim(x) == 0 for x in v.values())  # one design: the whole grid at once
        for th in [list(grid.T)] if one else list(grid):
            for name, ms in _cascade_range(req, stages, L, th, ops).items():
                # one design: each margin an array over the grid (verify's _worst takes the least)
                out[name] = out.get(name, []) + ([np.ravel(np.asarray(x, float)) for x in ms] if one else ms)
    out |= closing_blocks(req, v, data, ops) | clearance_blocks(req, v, data, None, ops)
    return Blocks({k: g for k, g in out.items() if g}, iso, exact)


def _cascade_range(req: Requirements, stages, L, th, ops) -> dict[str, list]:
    """A cascade's margins at one joint configuration θ (or a grid of them as arrays): every stage closed
    (sin²δ ≥ DISC_MARGIN) and, with the drive, every c_j ≥ DRIVE_MARGIN and every γ in the band."""
    cls = lk.stage_closures(stages, L, th, ops)
    out = {"linkage.assembly": [cl.disc - DISC_MARGIN for cl in cls]}
    if req.drive:
        c = [1.0]
        for cl, l in zip(cls, L):
            c.append(-c[-1] * lk.transmission_ratio(cl, l))
        out["closing.drive"] = [cj - DRIVE_MARGIN for cj in c[1:]]
        band = req.transmission_band
        if band is not None:
            cgs = [lk.closure_cos(cl, l, st[1], st[2]) for cl, l, st in zip(cls, L, stages)]
            out["closing.drive"] += [math.cos(band) ** 2 - BAND_MARGIN - cg * cg for cg in cgs]
    return out


def closing_torques(req: Requirements, v: dict, i: int, data, ops=NUMPY, points: int = CLOSE_POINTS) -> list:
    """τ_j / Ta along each joint's closing path onto target i: with phalanges 1..j−1 at the target's joint angles θʷ,
    joint j turning from its start (`Requirements.closing_start`) to θʷ_j at ``points`` points, the joints
    beyond at their starts (analysis/closing.py for one design)."""
    n, out = req.n, []
    rest = [0.0] + [req.closing_start(j) for j in range(2, n + 1)]
    _, th = target_contact(req, v, i, data, ops)
    for j in range(2, n + 1):
        cfgs = [list(th[: j - 1]) + [rest[j - 1] + u * (th[j - 1] - rest[j - 1])] + rest[j:]
                for u in np.linspace(0.0, 1.0, points)]
        out += _at_configs(lambda cfg, j=j: [coefficients(req, v, cfg, ops)[0][j - 1]
                                             + spring_torques(req, v, cfg)[j - 1] / v["Ta"]], cfgs, ops, v)
    return out


def _at_configs(rows_of, cfgs: list, ops, v: dict) -> list:
    """``rows_of(θ)`` (a list of margins) at each joint configuration of ``cfgs`` (lists of n angles), in the order
    configuration by configuration. All configurations go in at once, each angle a column (CasADi) or an array with
    the configurations on a leading axis (numpy, beside the values ``v``, which may be arrays of samples): the same
    rows, built with far fewer Python calls."""
    if len(cfgs) == 1:
        return list(rows_of(cfgs[0]))
    m = len(cfgs)
    if ops is NUMPY:
        shape = np.broadcast_shapes(*(np.shape(x) for x in v.values()), *(np.shape(a) for cfg in cfgs for a in cfg))
        cols = [np.stack([np.broadcast_to(cfg[k], shape) for cfg in cfgs]) for k in range(len(cfgs[0]))]
        split = [np.broadcast_to(r, (m,) + shape) for r in rows_of(cols)]
        return [rows[c] for c in range(m) for rows in split]
    import casadi as ca

    cols = [ca.vertcat(*[cfg[k] for cfg in cfgs]) for k in range(len(cfgs[0]))]
    split = [ca.vertsplit(r) if r.numel() == m else [r] * m for r in map(ca.SX, rows_of(cols))]
    return [rows[c] for c in range(m) for rows in split]


def closing_blocks(req: Requirements, v: dict, data: list, ops=NUMPY) -> dict[str, list]:
    """"closing.targets": every cylinder target's `closing_torques` ≥ CLOSE_MARGIN (a share of Ta)."""
    out: dict[str, list] = {"closing.targets": []}
    if req.close_on_targets:
        for i, tgt in enumerate(req.targets):
            if isinstance(tgt, Cylinder):
                out["closing.targets"] += [x - CLOSE_MARGIN for x in closing_torques(req, v, i, data[i], ops)]
    return out


CLEARANCE_SAMPLES = 9  # points along each link checked against each object and the palm
PALM_PATH = 6  # points of each joint's closing path where the NLP keeps the parts above the palm


def _build_blocks(req: Requirements, v: dict, data: list, ts, ops) -> dict[str, list]:
    """[build] min_transmission_angle of a 2-phalanx four-bar (|cos γ| ≤ cos γ_min on the θ2 grid), and the
    clearances (`clearance_blocks`)."""
    b, l1 = req.build, v["l1"]
    out: dict[str, list] = {"build.min_transmission_angle": []}
    if b.min_transmission_angle is not None and req.transmission == "linkage" and req.n == 2:
        for t in ts:
            cg = lk.transmission_cos(t, l1, v["a"], v["b"], v["c"], v["psi"], req.sigma, ops)
            out["build.min_transmission_angle"] += _rows(math.cos(b.min_transmission_angle) ** 2 - cg * cg, t, ops)
    return out | clearance_blocks(req, v, data, ts, ops)


def pulley_flange(req: Requirements) -> float:
    """`synth.analysis.interference.flange_of` the requirements' [build] sizes."""
    return flange_of(req.build.workshop)


def _parts_at(req: Requirements, v: dict, theta, ops) -> dict:
    """`synth.analysis.interference.parts` at joint angles θ from the values ``v``."""
    sy = req.symbols()
    lengths = [v[s] for s in sy["lengths"]]
    if req.transmission == "tendon":
        radii = [v["r1"], v["r2"]] if req.n == 2 else [v[s] for s in sy["radii"]]
        return parts(lengths, theta, "tendon", radii=radii, ops=ops, flange=pulley_flange(req))
    if req.n == 2:
        stages = [(v["a"], v["b"], v["c"], v["psi"], req.sigma)]
    else:
        stages = [tuple(v[s] for s in st) + (MODES[m],) for st, m in zip(sy["stages"], req.modes)]
    return parts(lengths, theta, "linkage", stages=stages, ops=ops)


def _points(shape, p, q):
    """Points of a part: CLEARANCE_SAMPLES along a segment, the lowest point of a disc."""
    if shape == "disc":
        return [(p[0], p[1] - q)]
    return [(p[0] + u * (q[0] - p[0]), p[1] + u * (q[1] - p[1])) for u in np.linspace(0.0, 1.0, CLEARANCE_SAMPLES)]


def clearance_blocks(req: Requirements, v: dict, data: list, ts, ops) -> dict[str, list]:
    """"clearance.objects": every transmission part ([build] clearance, default 0) away from each cylinder target at
    its wrap; "clearance.palm" (with a [palm]): every part outside the base disc above the palm at each cylinder's
    wrap and along each joint's closing path, or over the θ2 grid ``ts`` with θ1 = 0 without cylinders (the model of
    synth.analysis.interference, in units of l1)."""
    c = req.build.clearance or 0.0
    L = [v[s] for s in req.symbols()["lengths"]]
    out: dict[str, list] = {"clearance.objects": [], "clearance.palm": []}
    sy = req.symbols()
    rb = (v["r1"] if req.n == 2 else v[sy["radii"][0]]) if req.transmission == "tendon" else \
        (v["a"] if req.n == 2 else v[sy["stages"][0][0]])
    base = {("phalanx", 1), ("pulley", 1), ("crank", 2)}

    def palm_rows(theta):
        return [m / L[0] for key, (shape, p, q) in _parts_at(req, v, theta, ops).items() if key not in base
                for m in palm_margins(shape, p, q, rb, req.palm + c, ops)]

    cyl = [i for i, t in enumerate(req.targets) if isinstance(t, Cylinder)]
    for i in cyl:
        cx, cy, rho = data[i][0], data[i][1], data[i][2]
        _, th = target_contact(req, v, i, data[i], ops)
        for key, (shape, p, q) in _parts_at(req, v, th, ops).items():
            if key[0] == "phalanx":
                continue
            if shape == "disc":
                dx, dy = p[0] - cx, p[1] - cy
                out["clearance.objects"].append((ops.sqrt(dx * dx + dy * dy) - q - rho - c) / L[0])
            else:
                for x, y in _points(shape, p, q):
                    dx, dy = x - cx, y - cy
                    out["clearance.objects"].append((ops.sqrt(dx * dx + dy * dy) - rho - c) / L[0])
        if req.palm is not None:
            cfgs = [list(th)]
            for j in range(2, req.n + 1):
                s0 = req.closing_start(j)
                cfgs += [list(th[: j - 1]) + [s0 + u * (th[j - 1] - s0)] +
                         [req.closing_start(m) for m in range(j + 1, req.n + 1)] for u in np.linspace(0.0, 1.0, PALM_PATH)]
            out["clearance.palm"] += _at_configs(palm_rows, cfgs, ops, v)
    if req.palm is not None and not cyl:
        for t in ts if req.n == 2 else list(req.range_grid(PALM_PATH ** (req.n - 1))):
            cfg = [0.0 * t, t] if req.n == 2 else list(t)
            out["clearance.palm"] += [r for m in palm_rows(cfg) for r in _rows(m, t if req.n == 2 else 0.0, ops)]
    return out


def _rows(m, t, ops) -> list:
    """A margin computed on θ2 values t (one, or the whole grid at once) as one entry per θ2."""
    if np.ndim(t) == 0:
        return [m]
    if ops is NUMPY:  # floats for one design (tolist is 7x faster than list), rows for a batch
        m = np.broadcast_to(m, np.broadcast_shapes(np.shape(m), t.shape))
        return m.tolist() if m.ndim == 1 else list(m)
    import casadi as ca

    m = ca.SX(m)
    return ca.vertsplit(m) if m.numel() == len(t) else [m] * len(t)

