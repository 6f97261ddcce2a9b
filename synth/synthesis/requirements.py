"""Requirements: what a finger of n phalanges must do, and the design parameters a solver may choose.

A parameter is Fixed, Free within bounds, Tied to another, or chosen From a Catalogue; targets are contact
situations or cylinders; the hard requirements are the force bounds, stability (2 phalanges), what the workshop can
build, and the objective (exact or best isotropy, or μ* for 2 phalanges). Parameters are named as in
`synth.model.parameters`: the paper's names for 2 phalanges, indexed names (``lengths[0]``,
``pulley_radii[1]``, ``stages[0].crank_length``) for n. This module states the problem; it calls no solver
(`synth.synthesis.blocks` turns it into margins).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, replace
from typing import Literal, get_args

import numpy as np

from ..analysis.closing import MIN_TRANSMISSION_ANGLE
from ..model import units
from ..model.design import Design, Spring
from ..model.errors import InputError
from ..model.finger import Contact, Cylinder, Finger, check_limit, range_grid
from ..model.parameters import Parameter, lookup, parameters, symbols
from ..model.transmissions import AssemblyMode, FourBar, Linkage, Tendon, TransmissionKind
from ..model.transmissions.linkage import MODES


@dataclass(frozen=True)
class Fixed:
    """A design parameter held at ``value`` (SI: m, rad, N·m, N·m/rad, or a plain ratio).

    Examples:
        >>> synth.Fixed(0.05).value                          # SI: 50 mm
        0.05
    """

    value: float


@dataclass(frozen=True)
class Free:
    """A design parameter the solver chooses within [``lo``, ``hi``] (SI), optionally starting at ``start``.

    Checked where it is used (`Requirements`): lo < hi, start within them, lengths > 0.

    Examples:
        >>> b = synth.Free(0.02, 0.05)                       # free within [20 mm, 50 mm]
        >>> b.lo, b.hi
        (0.02, 0.05)
    """

    lo: float
    hi: float
    start: float | None = None


@dataclass(frozen=True)
class Tie:
    """value = times × (the named parameter).

    Examples:
        >>> synth.Tie("crank_length", times=1.0)            # e.g. coupler_length = crank_length (a = b)
        Tie(other='crank_length', times=1.0)
    """

    other: str
    times: float = 1.0


@dataclass(frozen=True)
class AtBound:
    """A free parameter of a solution that sits on one of its bounds: ``value`` is the bound (SI)."""

    parameter: str
    bound: str  #: "min" or "max"
    value: float
    kind: str  #: "length", "angle", "ratio", ...

    def text(self) -> str:
        """The bound in display units, e.g. "20 mm"."""
        return f"{self.value:.4g}" if self.kind == "ratio" else units.fmt(self.value, self.kind)

    def to_dict(self) -> dict:
        """``active_bounds`` in the design JSON (SI)."""
        return {"parameter": self.parameter, "bound": self.bound, "value": self.value,
                "unit": "" if self.kind == "ratio" else units.SI[self.kind]}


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
Target = Contact | Cylinder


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


def phalanges(params: dict) -> int:
    """n: the number of ``lengths[i]`` keys, or 2 for the paper's names."""
    idx = [int(k[8:-1]) for k in params if k.startswith("lengths[") and k.endswith("]") and k[8:-1].isdigit()]
    return max(idx) + 1 if idx else 2


def flatten(params: dict) -> dict:
    """A Python user's list-valued specs (``{"lengths": [Fixed(...), ...]}``) as indexed names; stage dicts too."""
    out = {}
    for k, v in params.items():
        if isinstance(v, (list, tuple)) and k in ("lengths", "pulley_radii", "spring_stiffness",
                                                  "spring_neutral_angle"):
            out |= {f"{k}[{i}]": s for i, s in enumerate(v)}
        elif isinstance(v, (list, tuple)) and k == "stages":
            for i, st in enumerate(v):
                out |= {f"stages[{i}].{key}": s for key, s in dict(st).items()}
        else:
            out[k] = v
    return out


def parameter_kind(name: str, transmission: TransmissionKind, value=None, n: int = 2) -> str:
    """The unit kind of design parameter `name` of an n-phalanx `transmission` finger; InputError for an unknown or
    inapplicable name (with the nearest known one)."""
    p = lookup(name, n, transmission)
    if p is not None:
        return p.kind
    other = "linkage" if transmission == "tendon" else "tendon"
    if lookup(name, n, other) is not None:
        raise InputError(f"parameters.{name}", value, f"is not a parameter of a {transmission} finger",
                         f"remove it, or use type = \"{other}\"")
    own = [q.name for q in parameters(n, transmission)]
    own += sorted({q.split("[")[0] for q in own if "[" in q} - set(own))  # lengths, pulley_radii, ... as written
    near = (difflib.get_close_matches(name, own, n=1)  # this finger's own names first
            or difflib.get_close_matches(name, [q.name for q in parameters(n, other)] if n == 2 else [], n=1))
    raise InputError(f"parameters.{name}", value, "is not a known parameter",
                     f"did you mean {near[0]!r}?" if near else
                     "use one of " + ", ".join(q.name for q in parameters(n, transmission)))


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


def _check_spec(name: str, s, kind: str) -> None:
    if isinstance(s, Fixed):
        check_sign(kind, s.value, f"parameters.{name}", s.value)
    elif isinstance(s, Free):
        for v, side in ((s.lo, "min"), (s.hi, "max")):
            check_sign(kind, v, f"parameters.{name}.{side}", v)
        check_bounds(f"parameters.{name}", s.lo, s.hi, s.start, strict=False)
    elif not isinstance(s, (Tie, FromCatalogue)):
        raise InputError(f"parameters.{name}", s, "is not a parameter spec",
                         "use Fixed(value), Free(min, max) or Tie(other, times)")


def complete_params(transmission: TransmissionKind, params: dict[str, Spec], n: int = 2) -> dict[str, Spec]:
    """The parameters of an n-phalanx `transmission` finger checked, with the defaults filled in: for 2 phalanges
    r1 = 10 mm and a free pulley ratio in [0.01, 0.99] (tendon); no spring, Ta = 1 N·m. For n, every length and
    radius (r_1 fixed: the forces depend on r_i/r_1 only) or stage parameter must be given. InputError names
    parameters.NAME."""
    if transmission not in ("tendon", "linkage"):
        raise InputError("transmission.type", transmission, "must be \"tendon\" or \"linkage\"")
    out = {}
    for name, s in params.items():
        p = lookup(name, n, transmission)
        kind = parameter_kind(name, transmission, s, n)
        _check_spec(name, s, kind)
        out[p.name] = s
    if n == 2:
        _complete_pair(transmission, out)
    else:
        required = [p.name for p in parameters(n, transmission) if p.slot[0] in ("lengths", "radii", "stage")]
        for name in required:
            if name not in out:
                kind = lookup(name, n, transmission).kind
                raise InputError(f"parameters.{name}", None, "is missing",
                                 f"give a value like {EXAMPLE[kind]} or {{min = ..., max = ...}}")
        if transmission == "tendon" and not isinstance(out["pulley_radii[0]"], Fixed):
            raise InputError("parameters.pulley_radii[0]", "not fixed", "must be fixed: the forces depend only on "
                             "r_i/r_1", 'give r1 a value, e.g. "12 mm", and bound the others')
        for p in parameters(n, transmission):
            if p.slot[0] in ("stiffness", "neutral", "base_stiffness", "base_neutral"):
                out.setdefault(p.name, Fixed(0.0))
        out.setdefault("actuation_torque", Fixed(1.0))
    for name, s in out.items():
        if isinstance(s, Tie):
            o = out.get(s.other)
            if s.other not in out or s.other == name or isinstance(o, Tie):
                raise InputError(f"parameters.{name}.same_as", s.other, "must name another parameter that is not tied",
                                 f"use one of {', '.join(m for m in out if m != name)}")
            if lookup(s.other, n, transmission).kind != lookup(name, n, transmission).kind:
                raise InputError(f"parameters.{name}.same_as", s.other, "is a different kind of quantity",
                                 "tie lengths to lengths, angles to angles")
    return out


def _complete_pair(transmission: TransmissionKind, out: dict) -> None:
    for name in REQUIRED[transmission]:
        if name not in out:
            kind = lookup(name, 2, transmission).kind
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


@dataclass(frozen=True)
class Build:
    """What the workshop can make ([build]): the grid free lengths [m] and free angles [rad] are rounded to
    (None: not rounded), the least clearance [m] of every link to the palm and the objects, and the least
    transmission angle [rad] of a four-bar (None: not required)."""

    precision: float | None = None
    angle_precision: float | None = None
    clearance: float | None = None
    min_transmission_angle: float | None = None
    workshop: object = None  # the parts' sizes (:class:`synth.files.workshop.Workshop`), written to design.toml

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


RANGE_NLP = 36  # points of an n-phalanx finger's joint range (joints 2..n) where the NLP keeps its four-bars closed
RANGE_CHECK = 100_000  # points of that range where a verified design must close


@dataclass(frozen=True)
class Requirements:
    """What a finger must do: the design parameters (fixed, free within bounds, tied, or from a catalogue)
    and the hard requirements and objective of `synth design` (docs: File formats, requirements files), SI units.

    Validated on construction with the messages a requirements file gets: unknown or missing parameters,
    min >= max, non-positive lengths, bad ties; the defaults (r1, the pulley ratio, the spring, Ta = 1 N·m)
    are filled in. n phalanges: give the parameters by index (``lengths[0]``, or ``{"lengths": [...]}``), the
    joint limits as ``limits`` (one (lo, hi) or None per joint 2..n), a four-bar's modes as ``assembly_mode``
    (one per stage, or one for all), and targets ``Contact(k=[...], theta=[...])`` or cylinders.

    Examples:
        >>> import math
        >>> req = synth.Requirements("tendon", {"proximal_length": synth.Fixed(0.05), "distal_length": synth.Free(0.02, 0.05)},
        ...                          targets=(synth.Contact(0.03, 0.02, math.radians(45)),))
        >>> req.free_names()                                  # the defaults fill in r1 = 10 mm and a free pulley ratio
        ['distal_length', 'pulley_ratio']
    """

    transmission: TransmissionKind
    params: dict[str, Spec]
    targets: tuple[Target, ...]
    assembly_mode: AssemblyMode | tuple[AssemblyMode, ...] = "left"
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
    limits: tuple | None = None  # n phalanges: (lo, hi) or None per joint 2..n [rad]
    base_limits: tuple[float, float] | None = None  # n phalanges: joint 1
    drive: bool | None = None  # the transmission turns every joint in flexion over the range (None: with targets)
    close_on_targets: bool | None = None  # each phalanx closes onto each cylinder target (None: with cylinders)
    name: str | None = None  # the design's title in reports: the file's ``name``, else its file name's stem

    def __post_init__(self):
        flat = flatten(self.params)
        n = phalanges(flat)
        object.__setattr__(self, "params", complete_params(self.transmission, flat, n))
        object.__setattr__(self, "targets", tuple(self.targets))
        modes = (self.assembly_mode,) * (n - 1) if isinstance(self.assembly_mode, str) else tuple(self.assembly_mode)
        if len(modes) != n - 1 or any(m not in MODES for m in modes):
            raise InputError("transmission.assembly_mode", self.assembly_mode,
                             "must be \"left\" or \"right\"" + ("" if n == 2 else f", or one per stage ({n - 1})"))
        if n == 2:  # theta2_limits holds joint 2's limits; limits=[...] is accepted as for n
            if self.limits is not None:
                object.__setattr__(self, "theta2_limits", None if self.limits[0] is None else tuple(self.limits[0]))
                object.__setattr__(self, "limits", None)
        else:
            lim = tuple(None if x is None else tuple(x) for x in (self.limits or (None,) * (n - 1)))
            if len(lim) != n - 1:
                raise InputError("finger.limits", list(lim), f"has {len(lim)} values for {n - 1} joints 2..n",
                                 "give one [min, max] (or []) per joint")
            for i, x in enumerate(lim):
                if x is not None:
                    check_limit(f"finger.limits[{i}]", x)
            object.__setattr__(self, "limits", lim)
            object.__setattr__(self, "theta2_limits", lim[0])
            self._check_n(n)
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
                not any(isinstance(t, Cylinder) for t in self.targets):
            raise InputError("build.clearance", f"{self.build.clearance * 1e3:g} mm", "has nothing to clear",
                             "add a [palm] or cylinder targets, or leave it out")
        fmin, fmax = self.force_min, self.force_max
        if fmin is not None and not (math.isfinite(fmin) and fmin >= 0):
            raise InputError("forces.min", fmin, "must be >= 0", "a contact force pushes; give >= 0 N")
        if fmax is not None and not (math.isfinite(fmax) and fmax > 0):
            raise InputError("forces.max", fmax, "must be > 0", "a contact force pushes; give > 0 N")
        if fmin is not None and fmax is not None and fmin >= fmax:
            raise InputError("forces.min", f"{fmin:g} N", f"is not below forces.max = {fmax:g} N", "give min < max")
        if self.theta2_limits is not None and n == 2:
            Finger(1.0, 1.0, *self.theta2_limits)  # both given, in order, a span below a full turn
        self._check_targets()
        for name, default in (("drive", bool(self.targets)),
                              ("close_on_targets", any(isinstance(t, Cylinder) for t in self.targets))):
            v = getattr(self, name)
            if v is None:
                object.__setattr__(self, name, default)
            elif not isinstance(v, bool):
                raise InputError(f"closing.{'targets' if name == 'close_on_targets' else name}", v,
                                 "must be true or false")

    def closing_start(self, j: int) -> float:
        """Where joint j (2..n) starts closing [rad]: its lower limit, or 0 (straight) without limits
        (`synth.analysis.closing.closing_start`)."""
        lim = self.theta2_limits if self.n == 2 else self.joint_limits[j - 2]
        return lim[0] if lim is not None else 0.0

    @property
    def transmission_band(self) -> float | None:
        """γ_min [rad] of a four-bar's transmission angle, which must stay in [γ_min, π − γ_min]: [build]'s, else
        the drive's default (analysis/closing.py); None for a tendon or without the drive."""
        if self.transmission != "linkage":
            return None
        if self.build.min_transmission_angle is not None:
            return self.build.min_transmission_angle
        return MIN_TRANSMISSION_ANGLE if self.drive else None

    def _check_n(self, n: int) -> None:
        """What n ≥ 3 phalanges do not have: μ* and ejection of the whole finger, and robust synthesis."""
        why = ("is defined for 2 phalanges: with the object on the distal phalanx only, n - 1 joints of a finger of "
               f"{n} are free (no one-degree-of-freedom path)")
        for name, asked in (("stability.closing_ejection_free", self.closing_ejection_free),
                            ("stability.min_mu_star", self.min_mu_star is not None),
                            ("objective.type", self.objective == "max_mu_star")):
            if asked:
                raise InputError(name, "max_mu_star" if name == "objective.type" else True, why,
                                 'use [objective] type = "best_isotropy" and [forces] bounds')
        if self.tolerances:
            raise InputError("tolerances", f"{len(self.tolerances)} bands", f"robust synthesis is not covered for {n} "
                             "phalanges", "design without [tolerances], then run synth robust on design.toml")

    def _check_targets(self) -> None:
        """Targets in SI with sane magnitudes, and no length a unit slip off the others (as files are checked)."""
        seen = [(f"parameters.{n}", s.value, s.value, s.value) for n, s in self.params.items()
                if isinstance(s, Fixed) and self.parameter(n).kind == "length"]
        for i, t in enumerate(self.targets):
            where = f"targets[{i}]"
            if isinstance(t, Contact):
                if t.n != self.n:
                    raise InputError(f"{where}.k", list(t.k), f"has {t.n} contacts for {self.n} phalanges",
                                     "give one contact position per phalanx")
                names = (("k1", t.k1), ("k2", t.k2), ("theta2", t.theta2)) if self.n == 2 else \
                    [(f"k[{j}]", x) for j, x in enumerate(t.k)]
                for name, v in names:
                    check_sign("angle" if name == "theta2" else "length", v, f"{where}.{name}", v)
                seen += [(f"{where}.{name}", v, v, v) for name, v in names if name != "theta2"]
            elif isinstance(t, Cylinder):
                check_sign("length", t.diameter, f"{where}.diameter", t.diameter)
                for name in ("x", "y"):
                    v = getattr(t, name)
                    if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and abs(v) <= 100.0):
                        raise InputError(f"{where}.center", (t.x, t.y), "must be finite and within 100 m (SI units)",
                                         "give the centre in metres")
                seen.append((f"{where}.diameter", t.diameter, t.diameter, t.diameter))
            else:
                raise InputError(where, t, "is not a target", "use Contact(k1, k2, theta2) or "
                                 "Cylinder(diameter, x, y)")
        units.check_scale(seen, si=True)

    # -- the finger ---------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of phalanges."""
        return phalanges(self.params)

    @property
    def joint_limits(self) -> tuple:
        """(lo, hi) [rad] or None for each joint 2..n."""
        return (self.theta2_limits,) if self.n == 2 else self.limits

    @property
    def modes(self) -> tuple[str, ...]:
        """The assembly mode of each four-bar stage."""
        n = self.n
        return (self.assembly_mode,) * (n - 1) if isinstance(self.assembly_mode, str) else tuple(self.assembly_mode)

    @property
    def sigma(self) -> float:
        """The first stage's assembly mode as a sign σ: +1.0 for "left", −1.0 for "right"."""
        return MODES[self.modes[0]]

    def parameter(self, name: str) -> Parameter:
        """The design parameter called `name` (module docstring)."""
        return lookup(name, self.n, self.transmission)

    def parameters(self) -> tuple[Parameter, ...]:
        """Every design parameter of this finger (`synth.model.parameters.parameters`)."""
        return parameters(self.n, self.transmission)

    def symbols(self) -> dict:
        """The symbols of each list of this finger's values (`synth.model.parameters.symbols`)."""
        return symbols(self.n)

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

    def at_bounds(self, x, rel: float = 1e-6) -> list[AtBound]:
        """The free parameters of x (SI) that sit on a bound."""
        out = []
        for name, xi in zip(self.free_names(), np.asarray(x, float)):
            s = self.params[name]
            tol = rel * max(s.hi - s.lo, 1e-12)
            side = "min" if xi <= s.lo + tol else "max" if xi >= s.hi - tol else None
            if side:
                out.append(AtBound(name, side, float(s.lo if side == "min" else s.hi), self.parameter(name).kind))
        return out

    def values(self, x, parts: dict | None = None) -> dict:
        """Symbol → value (float, array or CasADi / cvxpy expression) for the free vector x (in SI); ``parts``: the
        values (e.g. arrays of choices) of the catalogue parameters, by name."""
        names = self.free_names()
        out: dict = {}
        parts = parts or {}

        def get(name):
            sym = self.parameter(name).symbol
            if sym in out:
                return out[sym]
            s = self.params[name]
            if name in parts:
                v = parts[name]
            elif isinstance(s, FromCatalogue):
                raise TypeError(f"{name} comes from a catalogue: choose() the part first")
            else:
                v = s.value if isinstance(s, Fixed) else x[names.index(name)] if isinstance(s, Free) else \
                    s.times * get(s.other)
            out[sym] = v
            return v

        for n in self.params:
            get(n)
        if self.transmission == "tendon" and self.n == 2:
            if "pulley_ratio" in self.params:
                out["r2"] = out["alpha"] * out["r1"]
            else:
                out["alpha"] = out["r2"] / out["r1"]
        return out

    def design(self, x) -> Design:
        """The numpy Design for a free vector x (raises InputError if it cannot be built)."""
        v = self.values(np.asarray(x, dtype=float))
        sy = self.symbols()
        n = self.n
        if n == 2:
            lim = self.theta2_limits or (None, None)
            finger = Finger(float(v["l1"]), float(v["l2"]), *lim)
            if self.transmission == "tendon":
                t = Tendon(float(v["r1"]), float(v["r2"]))
            else:
                t = Linkage(float(v["a"]), float(v["b"]), float(v["c"]), float(v["psi"]), self.modes[0])
            return Design(finger, t, Spring(float(v["ks"]), float(v["theta2_0"])), float(v["Ta"]))
        finger = Finger(lengths=[float(v[s]) for s in sy["lengths"]], limits=self.limits, base_limits=self.base_limits)
        if self.transmission == "tendon":
            t = Tendon(radii=[float(v[s]) for s in sy["radii"]])
        else:
            t = Linkage(stages=[FourBar(*(float(v[s]) for s in st), m) for st, m in zip(sy["stages"], self.modes)])
        spring = Spring(stiffness=[float(v[s]) for s in sy["stiffness"]],
                        neutral_angle=[float(v[s]) for s in sy["neutral"]],
                        base_stiffness=float(v[sy["base"][0]]), base_neutral_angle=float(v[sy["base"][1]]))
        return Design(finger, t, spring, float(v["Ta"]))

    def theta2_grid(self, n: int | None = None) -> np.ndarray:
        """n values of θ2 [rad] (default ``grid``) evenly spaced over the joint limits, or over [−π, π] (both ends)
        without limits (2 phalanges)."""
        lo, hi = self.theta2_limits or (-math.pi, math.pi)
        return np.linspace(lo, hi, n or self.grid)

    def range_grid(self, points: int = RANGE_NLP) -> np.ndarray:
        """About ``points`` joint configurations θ (m, n) [rad] of an n-phalanx finger's range: a grid over each
        joint 2..n's limits (or FREE_RANGE), θ1 = 0 (no four-bar stage depends on it)."""
        return range_grid(self.joint_limits, points)

