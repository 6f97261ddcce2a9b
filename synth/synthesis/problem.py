"""Requirements → a design problem: parameters (fixed, bounded, tied), targets, constraints.

This module states the problem and evaluates its expressions with an ``ops`` namespace; it calls
no solver. Constraints are written as margins m(x) ≥ 0, grouped in named blocks so that an
infeasible set can be traced to the requirement that fails.
"""
from __future__ import annotations

import difflib
import itertools
import math
from dataclasses import dataclass, field, replace
from typing import Literal, get_args

import numpy as np

from ..analysis.ejection import tip_margin
from ..analysis.isotropy import isotropic_ratio
from ..model import units
from ..model.design import Design, Spring
from ..model.errors import InputError
from ..model.finger import Contact, Cylinder, Finger, cylinder_contact
from ..model.ops import NUMPY
from ..model.parameters import PARAMETERS
from ..model.statics import pair_forces, spring_torque
from ..model.transmissions import AssemblyMode, Linkage, Tendon, TransmissionKind
from ..model.transmissions import linkage as lk
from ..model.transmissions.linkage import MODES

DISC_MARGIN = 1e-3  # linkages must keep sin²δ ≥ this over the range (away from the toggles)
FORCE_FLOOR = 1e-6  # with no force bound, f1 and f2 ≥ this × Ta/l1: both strictly positive
TIP_MARGIN = 1e-4  # closing-ejection freedom: fingertip k1·k2·f1 ≥ this × Ta·l1 on the θ2 grid
GRID_AT_ONCE = 256  # numpy batches of up to this many designs take the θ2 grid in one array

# file name -> (symbol, unit kind), and the parameters of each transmission, from the one table
PARAMS = {p.name: (p.symbol, p.kind) for p in PARAMETERS}
SYMBOL = {name: sym for name, (sym, _) in PARAMS.items()}
TENDON = tuple(p.name for p in PARAMETERS if p.applies_to("tendon"))
LINKAGE = tuple(p.name for p in PARAMETERS if p.applies_to("linkage"))


@dataclass(frozen=True)
class Fixed:
    """A design parameter held at ``value`` (SI: m, rad, N·m, N·m/rad, or a plain ratio)."""

    value: float


@dataclass(frozen=True)
class Free:
    """A design parameter the solver chooses within [``lo``, ``hi``] (SI), optionally starting at ``start``.

    Checked where it is used (:class:`Requirements`): lo < hi, start within them, lengths > 0.
    """

    lo: float
    hi: float
    start: float | None = None


@dataclass(frozen=True)
class Tie:
    """value = times × (the named parameter)."""

    other: str
    times: float = 1.0


@dataclass(frozen=True)
class FromCatalogue:
    """One of a catalogue's values (SI), sorted. ``limit`` is the spring catalogue's max deflection [rad]."""

    name: str
    parts: tuple[str, ...]
    values: tuple[float, ...]
    limit: tuple[float, ...] | None = None

    @property
    def lo(self) -> float:
        """The smallest catalogue value (SI)."""
        return self.values[0]

    @property
    def hi(self) -> float:
        """The largest catalogue value (SI)."""
        return self.values[-1]


Spec = Fixed | Free | Tie | FromCatalogue


ContactTarget = Contact  # a contact situation a requirement set targets
CylinderTarget = Cylinder  # a cylinder it wraps
Target = ContactTarget | CylinderTarget


@dataclass(frozen=True)
class Tolerance:
    """A manufacturing band ±``band`` on one design parameter: SI, or a fraction of the value when
    ``relative``; uniform, or normal with σ = band/3 truncated at ±band (`synth robust`)."""

    name: str
    band: float
    distribution: str = "uniform"
    relative: bool = False

    def delta(self, value, sign):
        """The change of `value` at the band's edge on the side `sign` (±1)."""
        return sign * self.band * (value if self.relative else 1.0)


EXAMPLE = {"length": '"50 mm"', "ratio": "0.3", "angle": '"90 deg"', "stiffness": '"10 N*mm/rad"',
           "torque": '"0.2 N*m"'}
REQUIRED = {"tendon": ("proximal_length", "distal_length"),
            "linkage": ("proximal_length", "distal_length", "crank_length", "coupler_length", "output_length",
                        "output_angle")}


Objective = Literal["isotropy", "best_isotropy", "max_mu_star"]  # [objective] type
Norm = Literal["max", "sum_squares"]  # [objective] norm of best_isotropy


def parameter_kind(name: str, transmission: TransmissionKind, value=None) -> str:
    """The unit kind of design parameter `name` of a `transmission` finger; InputError for an unknown or
    inapplicable name (with the nearest known one)."""
    if name not in PARAMS:
        near = difflib.get_close_matches(name, list(PARAMS), n=1)
        raise InputError(f"parameters.{name}", value, "is not a known parameter",
                         f"did you mean {near[0]!r}?" if near else "see the README for the parameter names")
    if name not in (TENDON if transmission == "tendon" else LINKAGE):
        raise InputError(f"parameters.{name}", value, f"is not a parameter of a {transmission} finger",
                         f"remove it, or use type = \"{'linkage' if transmission == 'tendon' else 'tendon'}\"")
    return PARAMS[name][1]


def check_sign(kind: str, x: float, where: str, value) -> None:
    """Lengths, ratios and torques > 0; stiffness >= 0; each within the magnitudes files accept
    (units.RANGE: 1 µm to 100 m, angles up to 720 deg, ...). SI value x; `value` as the user wrote it."""
    if not (isinstance(x, (int, float, np.floating)) and math.isfinite(x)):
        raise InputError(where, value, "must be a finite number", f"give a value like {EXAMPLE[kind]}")
    if kind in ("length", "ratio", "torque") and x <= 0:
        raise InputError(where, value, "must be > 0", f"give a positive value like {EXAMPLE[kind]}")
    if kind == "stiffness" and x < 0:
        raise InputError(where, value, "must be >= 0", "a spring stiffness cannot be negative")
    lo, hi = units.RANGE.get(kind, (0.0, math.inf))
    if abs(x) > hi or (x != 0 and abs(x) < lo):
        shown = f"up to {hi:g} rad (720 deg)" if kind == "angle" else f"{lo:g} to {hi:g} {units.SI.get(kind, '')}".rstrip()
        raise InputError(where, value, f"is outside the range synth accepts for {'an' if kind == 'angle' else 'a'} {kind} ({shown}; SI units)",
                         "lengths in m, angles in rad (math.radians), torques in N*m" if kind in ("length", "angle")
                         else "check the number and its unit")


def check_bounds(where: str, lo: float, hi: float, start=None, shown=None, strict: bool = True) -> None:
    """A free parameter's bounds: min < max (min <= max unless ``strict``: a one-part catalogue relaxed) and
    start within them (`shown`: (min, max) as written)."""
    lo_s, hi_s = shown or (lo, hi)
    if not (lo < hi if strict else lo <= hi):
        raise InputError(f"{where}.min", lo_s, f"is not below {where}.max = {hi_s}",
                         "give min < max (or a single value to fix it)")
    if start is not None and not lo <= start <= hi:
        raise InputError(f"{where}.start", start, "is outside [min, max]", "start within the bounds")


def complete_params(transmission: TransmissionKind, params: dict[str, Spec]) -> dict[str, Spec]:
    """The parameters of a `transmission` finger checked, with the defaults filled in: r1 = 10 mm and a free
    pulley ratio in [0.01, 0.99] (tendon), no spring, Ta = 1 N·m. InputError names parameters.NAME."""
    if transmission not in ("tendon", "linkage"):
        raise InputError("transmission.type", transmission, "must be \"tendon\" or \"linkage\"")
    out = dict(params)
    for name, s in out.items():
        kind = parameter_kind(name, transmission, s)
        if isinstance(s, Fixed):
            check_sign(kind, s.value, f"parameters.{name}", s.value)
        elif isinstance(s, Free):
            for v, side in ((s.lo, "min"), (s.hi, "max")):
                check_sign(kind, v, f"parameters.{name}.{side}", v)
            check_bounds(f"parameters.{name}", s.lo, s.hi, s.start, strict=False)
        elif not isinstance(s, (Tie, FromCatalogue)):
            raise InputError(f"parameters.{name}", s, "is not a parameter spec",
                             "use Fixed(value), Free(min, max) or Tie(other, times)")
    for name in REQUIRED[transmission]:
        if name not in out:
            kind = PARAMS[name][1]
            raise InputError(f"parameters.{name}", None, "is missing",
                             f"give a value like {EXAMPLE[kind]} or {{min = ..., max = ...}}")
    if transmission == "tendon":
        if "pulley_ratio" in out and "distal_pulley_radius" in out:
            raise InputError("parameters.distal_pulley_radius", out["distal_pulley_radius"],
                             "contradicts parameters.pulley_ratio (r2 = ratio × r1)", "give one of the two")
        out.setdefault("proximal_pulley_radius", Fixed(0.01))
        if "pulley_ratio" in out and isinstance(out["proximal_pulley_radius"], FromCatalogue):
            raise InputError("parameters.pulley_ratio", out["pulley_ratio"],
                             "cannot be combined with pulleys from a catalogue",
                             "give distal_pulley_radius = { catalogue = ... } instead")
        if "distal_pulley_radius" not in out:
            out.setdefault("pulley_ratio", Free(0.01, 0.99))
    out.setdefault("spring_stiffness", Fixed(0.0))
    out.setdefault("spring_neutral_angle", Fixed(0.0))
    out.setdefault("actuation_torque", Fixed(1.0))
    for name, s in out.items():
        if isinstance(s, Tie):
            o = out.get(s.other)
            if s.other not in out or s.other == name or isinstance(o, Tie):
                raise InputError(f"parameters.{name}.same_as", s.other, "must name another parameter that is not tied",
                                 f"use one of {', '.join(n for n in out if n != name)}")
            if PARAMS[s.other][1] != PARAMS[name][1]:
                raise InputError(f"parameters.{name}.same_as", s.other, "is a different kind of quantity",
                                 "tie lengths to lengths, angles to angles")
    return out


@dataclass(frozen=True)
class Build:
    """What the workshop can make ([build]): the grid free lengths [m] and free angles [rad] are rounded to
    (None: not rounded), the least clearance [m] of every link to the palm and the objects, and the least
    transmission angle [rad] of a four-bar (None: not required)."""

    precision: float | None = None
    angle_precision: float | None = None
    clearance: float | None = None
    min_transmission_angle: float | None = None

    def __post_init__(self):
        for name, v in (("build.precision", self.precision), ("build.angle_precision", self.angle_precision),
                        ("build.clearance", self.clearance),
                        ("build.min_transmission_angle", self.min_transmission_angle)):
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(name, v, "must be a finite value >= 0", 'e.g. precision = "0.5 mm"')
        for name, v in (("build.precision", self.precision), ("build.angle_precision", self.angle_precision)):
            if v == 0:
                raise InputError(name, v, "must be > 0 (a grid step)", "leave it out to keep the continuous design")
        if self.min_transmission_angle is not None and self.min_transmission_angle >= math.pi / 2:
            raise InputError("build.min_transmission_angle", f"{math.degrees(self.min_transmission_angle):g} deg",
                             "must be below 90 deg (the best a transmission angle can be)", 'e.g. "40 deg"')


@dataclass(frozen=True)
class Requirements:
    """What a finger must do: the design parameters (fixed, free within bounds, tied, or from a catalogue)
    and the hard requirements and objective of `synth design` (README "Requirement files"), SI units.

    Validated on construction with the messages a requirements file gets: unknown or missing parameters,
    min >= max, non-positive lengths, bad ties; the defaults (r1, the pulley ratio, the spring, Ta = 1 N·m)
    are filled in.
    """

    transmission: TransmissionKind
    params: dict[str, Spec]
    targets: tuple[Target, ...]
    assembly_mode: AssemblyMode = "left"
    theta2_limits: tuple[float, float] | None = None
    force_min: float | None = None
    force_max: float | None = None
    closing_ejection_free: bool = False
    min_mu_star: float | None = None
    objective: Objective = "isotropy"
    norm: Norm = "max"  # for best_isotropy
    starts: int = 8
    grid: int = 61  # θ2 grid for the semi-infinite constraints
    palm: float | None = None  # height of the palm line y = palm [m], if the file has one
    notes: tuple[str, ...] = ()  # what the file's reading changed, e.g. a bound raised for buildability
    tolerances: tuple[Tolerance, ...] = ()  # robust synthesis: every hard requirement over the whole box
    build: Build = field(default_factory=lambda: Build())  # what the workshop makes: grid, clearance, linkage quality

    def __post_init__(self):
        object.__setattr__(self, "params", complete_params(self.transmission, self.params))
        object.__setattr__(self, "targets", tuple(self.targets))
        if self.assembly_mode not in MODES:
            raise InputError("transmission.assembly_mode", self.assembly_mode, "must be \"left\" or \"right\"")
        if self.objective not in get_args(Objective):
            raise InputError("objective.type", self.objective, "is not an objective",
                             'use "isotropy", "best_isotropy" or "max_mu_star"')
        if not self.targets and self.objective != "max_mu_star":
            raise InputError("targets", None, f"objective {self.objective!r} needs at least one target",
                             "add a [[targets]] table")
        if self.build.min_transmission_angle is not None and self.transmission != "linkage":
            raise InputError("build.min_transmission_angle", f"{math.degrees(self.build.min_transmission_angle):g} deg",
                             "is a four-bar's requirement; this finger has a tendon", "leave it out")
        if self.build.clearance is not None and self.palm is None and \
                not any(isinstance(t, CylinderTarget) for t in self.targets):
            raise InputError("build.clearance", f"{self.build.clearance * 1e3:g} mm", "has nothing to clear",
                             "add a [palm] or cylinder targets, or leave it out")
        fmin, fmax = self.force_min, self.force_max
        if fmin is not None and not (math.isfinite(fmin) and fmin >= 0):
            raise InputError("forces.min", fmin, "must be >= 0", "a contact force pushes; give >= 0 N")
        if fmin is not None and fmax is not None and fmin >= fmax:
            raise InputError("forces.min", fmin, f"is not below forces.max = {fmax}", "give min < max")
        if self.theta2_limits is not None:
            Finger(1.0, 1.0, *self.theta2_limits)  # both given, in order, a span below a full turn
        self._check_targets()

    def _check_targets(self) -> None:
        """Targets in SI with sane magnitudes, and no length a unit slip off the others (as files are checked)."""
        seen = [(f"parameters.{n}", s.value, s.value, s.value) for n, s in self.params.items()
                if isinstance(s, Fixed) and PARAMS[n][1] == "length"]
        for i, t in enumerate(self.targets):
            where = f"targets[{i}]"
            if isinstance(t, ContactTarget):
                for name, kind in (("k1", "length"), ("k2", "length"), ("theta2", "angle")):
                    check_sign(kind, getattr(t, name), f"{where}.{name}", getattr(t, name))
                seen += [(f"{where}.{n}", getattr(t, n), getattr(t, n), getattr(t, n)) for n in ("k1", "k2")]
            elif isinstance(t, CylinderTarget):
                check_sign("length", t.diameter, f"{where}.diameter", t.diameter)
                for name in ("x", "y"):
                    v = getattr(t, name)
                    if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and abs(v) <= 100.0):
                        raise InputError(f"{where}.center", (t.x, t.y), "must be finite and within 100 m (SI units)",
                                         "give the centre in metres")
                seen.append((f"{where}.diameter", t.diameter, t.diameter, t.diameter))
            else:
                raise InputError(where, t, "is not a target", "use ContactTarget(k1, k2, theta2) or "
                                 "CylinderTarget(diameter, x, y)")
        units.check_scale(seen, si=True)

    # -- parameters -------------------------------------------------------------------------------
    def catalogue_names(self) -> list[str]:
        """Names of the parameters chosen from a catalogue (FromCatalogue), in ``params`` order."""
        return [n for n, s in self.params.items() if isinstance(s, FromCatalogue)]

    def relaxed(self) -> "Requirements":
        """Catalogue parameters made continuous over [smallest, largest] part (a point for a one-part catalogue)."""
        p = {n: Free(s.lo, s.hi) if isinstance(s, FromCatalogue) else s for n, s in self.params.items()}
        return replace(self, params=p)

    def choose(self, values: dict[str, float]) -> "Requirements":
        """Catalogue parameters fixed at the given values."""
        return replace(self, params={n: Fixed(values[n]) if n in values else s for n, s in self.params.items()})

    def free_names(self) -> list[str]:
        """Names of the free parameters (Free), in the order of the free vector x."""
        return [n for n, s in self.params.items() if isinstance(s, Free)]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi): the free parameters' bounds as arrays (SI), in ``free_names()`` order."""
        free = [self.params[n] for n in self.free_names()]
        return np.array([s.lo for s in free]), np.array([s.hi for s in free])

    def at_bounds(self, x, rel: float = 1e-6) -> list[dict]:
        """The free parameters of x (SI) that sit on a bound: name, "min" or "max", the value and its kind."""
        out = []
        for name, xi in zip(self.free_names(), np.asarray(x, float)):
            s = self.params[name]
            tol = rel * max(s.hi - s.lo, 1e-12)
            side = "min" if xi <= s.lo + tol else "max" if xi >= s.hi - tol else None
            if side:
                out.append({"parameter": name, "bound": side, "value": float(s.lo if side == "min" else s.hi),
                            "kind": PARAMS[name][1]})
        return out

    def values(self, x) -> dict:
        """Symbol → value (float or CasADi expression) for the free vector x (in SI)."""
        names = self.free_names()
        out: dict = {}

        def get(name):
            if SYMBOL[name] in out:
                return out[SYMBOL[name]]
            s = self.params[name]
            if isinstance(s, FromCatalogue):
                raise TypeError(f"{name} comes from a catalogue: choose() the part first")
            v = s.value if isinstance(s, Fixed) else x[names.index(name)] if isinstance(s, Free) else \
                s.times * get(s.other)
            out[SYMBOL[name]] = v
            return v

        for n in self.params:
            get(n)
        if self.transmission == "tendon":
            if "pulley_ratio" in self.params:
                out["r2"] = out["alpha"] * out["r1"]
            else:
                out["alpha"] = out["r2"] / out["r1"]
        return out

    @property
    def sigma(self) -> float:
        """The assembly mode as a sign σ: +1.0 for "left", −1.0 for "right"."""
        return MODES[self.assembly_mode]

    def design(self, x) -> Design:
        """The numpy Design for a free vector x (raises InputError if it cannot be built)."""
        v = self.values(np.asarray(x, dtype=float))
        lim = self.theta2_limits or (None, None)
        finger = Finger(float(v["l1"]), float(v["l2"]), *lim)
        if self.transmission == "tendon":
            t = Tendon(float(v["r1"]), float(v["r2"]))
        else:
            t = Linkage(float(v["a"]), float(v["b"]), float(v["c"]), float(v["psi"]), self.assembly_mode)
        return Design(finger, t, Spring(float(v["ks"]), float(v["theta2_0"])), float(v["Ta"]))

    def theta2_grid(self, n: int | None = None) -> np.ndarray:
        """n values of θ2 [rad] (default ``grid``) evenly spaced over the joint limits, or over [−π, π] (both ends)
        without limits."""
        lo, hi = self.theta2_limits or (-math.pi, math.pi)
        return np.linspace(lo, hi, n or self.grid)


# -- expressions shared by every solver ----------------------------------------------------------
def perturbed(req: Requirements, v: dict, signs) -> dict:
    """The values v with each tolerance of `req` at the edge of its band on the side signs[j] (±1)."""
    out = dict(v)
    for t, s in zip(req.tolerances, signs):
        sym = SYMBOL[t.name]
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
    """(k1, k2, θ2) of target i, whose data are (k1, k2, θ2) or (x, y, ρ) for a cylinder."""
    if isinstance(req.targets[i], ContactTarget):
        return data[0], data[1], data[2]
    k1, k2, th, _ = cylinder_contact(data[0], data[1], data[2], v["l1"], ops)
    return k1, k2, th


def target_forces(req: Requirements, v: dict, i: int, data, ops=NUMPY):
    """f1, f2 [N] at target i, plus the contact situation, and the disc and closure there."""
    k1, k2, th = target_contact(req, v, i, data, ops)
    R, disc, cl = ratio_and_disc(req, v, th, ops)
    T2 = spring_torque(th, v["ks"], v["theta2_0"])
    f1, f2 = pair_forces(k1, k2, th, v["l1"], R, T2, v["Ta"], ops)
    return f1, f2, (k1, k2, th), disc, cl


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
    l1, l2, Ta = v["l1"], v["l2"], v["Ta"]
    fs = Ta / l1
    out: dict[str, list] = {"contact": [], "forces.min": [], "forces.max": [], "linkage.assembly": [],
                            "stability.closing_ejection_free": []}
    iso, exact = [], []
    lo, hi = req.theta2_limits or (-math.pi, math.pi)
    for i in range(len(req.targets)):
        f1, f2, (k1, k2, th), disc, cl = target_forces(req, v, i, data[i], ops)
        out["contact"] += [(l1 - k1) / l1, (l2 - k2) / l1, k1 / l1, k2 / l1]
        if req.theta2_limits is not None:
            out["contact"] += [th - lo, hi - th]
        fmin = req.force_min if req.force_min is not None else FORCE_FLOOR * fs  # no bound: f1, f2 > 0
        out["forces.min"] += [(f1 - fmin) / fs, (f2 - fmin) / fs]
        if req.force_max is not None:
            out["forces.max"] += [(req.force_max - f1) / fs, (req.force_max - f2) / fs]
        if req.transmission == "linkage":
            out["linkage.assembly"].append(disc - DISC_MARGIN)
        iso.append((f1 - f2) / fs)
        C = isotropic_ratio(k1, k2, th, l1, spring_torque(th, v["ks"], v["theta2_0"]), Ta, ops)
        exact.append(isotropy_residual(req, v, C, cl))
    t = np.asarray(req.theta2_grid() if grid is None else grid, float)
    if ops is not NUMPY:  # CasADi: the whole grid as one column
        ts = [t]
    elif all(isinstance(val, (int, float, np.ndarray, np.generic)) for val in v.values()) and \
            math.prod(shape := np.broadcast_shapes(*(np.shape(val) for val in v.values()))) <= GRID_AT_ONCE:
        ts = [t.reshape((-1,) + (1,) * len(shape))]  # numpy, few designs: one row per θ2, broadcast against v
    else:  # a large batch (one θ2 at a time keeps the arrays in cache), or cvxpy expressions
        ts = list(t)
    for t in ts:
        R, disc, _ = ratio_and_disc(req, v, t, ops)
        if req.transmission == "linkage":
            out["linkage.assembly"] += _rows(disc - DISC_MARGIN, t, ops)
        if req.closing_ejection_free:
            T2 = spring_torque(t, v["ks"], v["theta2_0"])
            m = tip_margin(t, l1, l2, R, T2, Ta, ops) / (Ta * l1) - TIP_MARGIN
            out["stability.closing_ejection_free"] += _rows(m, t, ops)
    out |= _build_blocks(req, v, data, ts, ops)
    return Blocks({k: g for k, g in out.items() if g}, iso, exact)


CLEARANCE_SAMPLES = 9  # points along each four-bar link checked against each object


def _build_blocks(req: Requirements, v: dict, data: list, ts, ops) -> dict[str, list]:
    """[build] min_transmission_angle (|cos γ| ≤ cos γ_min on the θ2 grid) and clearance (every link above the
    palm line by ``clearance`` with θ1 = 0 over the grid and at each cylinder's wrap, and away from each
    cylinder by it at its wrap), in units of l1 (criteria.interference computes the same for the analysis)."""
    b, l1, l2 = req.build, v["l1"], v["l2"]
    out: dict[str, list] = {"build.min_transmission_angle": [], "build.clearance": []}
    link = req.transmission == "linkage"
    if b.min_transmission_angle is not None and link:
        for t in ts:
            cg = lk.transmission_cos(t, l1, v["a"], v["b"], v["c"], v["psi"], req.sigma, ops)
            out["build.min_transmission_angle"] += _rows(math.cos(b.min_transmission_angle) ** 2 - cg * cg, t, ops)
    if b.clearance is None:
        return out
    c = b.clearance

    def points(t, th1=0.0):
        """(x, y) of the link points that can reach down or out: A, B and the tip (linkage), or the tip and the
        distal pulley's lowest point (tendon); rotated by θ1."""
        pts = [(l1 + l2 * ops.cos(t), l2 * ops.sin(t))]
        if link:
            cl = lk.closure(t, l1, v["a"], v["b"], v["c"], v["psi"], req.sigma, ops, eps=1e-9)
            pts += [(cl.Ax, cl.Ay), (cl.Bx, cl.By)]
        rot = [(ops.cos(th1) * x - ops.sin(th1) * y, ops.sin(th1) * x + ops.cos(th1) * y) for x, y in pts]
        if not link:
            rot.append((l1 * ops.cos(th1), l1 * ops.sin(th1) - v["r2"]))
        return rot

    if req.palm is not None:
        for t in ts:
            for _, y in points(t):
                out["build.clearance"] += _rows((y - req.palm - c) / l1, t, ops)
    for i, tgt in enumerate(req.targets):
        if not isinstance(tgt, CylinderTarget):
            continue
        cx, cy, rho = data[i][0], data[i][1], data[i][2]
        k1, k2, th, th1 = cylinder_contact(cx, cy, rho, l1, ops)
        if req.palm is not None:
            out["build.clearance"] += [(y - req.palm - c) / l1 for _, y in points(th, th1)]
        if link:
            cl = lk.closure(th, l1, v["a"], v["b"], v["c"], v["psi"], req.sigma, ops, eps=1e-9)
            ends = [((0.0, 0.0), (cl.Ax, cl.Ay)), ((cl.Ax, cl.Ay), (cl.Bx, cl.By)), ((cl.Bx, cl.By), (l1, 0.0))]
            for (x0, y0), (x1, y1) in ends:
                for s in np.linspace(0.0, 1.0, CLEARANCE_SAMPLES):
                    px, py = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
                    qx = ops.cos(th1) * px - ops.sin(th1) * py - cx
                    qy = ops.sin(th1) * px + ops.cos(th1) * py - cy
                    out["build.clearance"].append((ops.sqrt(qx * qx + qy * qy) - rho - c) / l1)
        else:
            qx, qy = l1 * ops.cos(th1) - cx, l1 * ops.sin(th1) - cy
            out["build.clearance"].append((ops.sqrt(qx * qx + qy * qy) - v["r2"] - rho - c) / l1)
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

