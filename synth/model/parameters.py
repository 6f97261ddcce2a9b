"""Every design parameter once: its name (files, JSON, `--vary`), the paper's symbol, its unit kind, which
transmission has it, and where it lives in a `Design` (its *slot*) and in a 2-phalanx finger file.

A finger of 2 phalanges names its parameters as the paper's finger: ``proximal_length``, ``distal_pulley_radius``,
``crank_length``, ``spring_stiffness`` (`PARAMETERS`). A finger of n phalanges names them by index, as its
file lists them: ``lengths[i]`` (phalanx i + 1), ``pulley_radii[i]`` (joint i + 1), ``stages[i].crank_length``
(the four-bar driving joint i + 2), ``spring_stiffness[i]`` and ``spring_neutral_angle[i]`` (joint i + 2),
``joint1.spring_stiffness``, ``actuation_torque`` (`parameters`). The indexed names are also accepted for
2 phalanges (``lengths[1]`` is ``distal_length``).

Symbols (the keys of a requirement set's values): l1..ln, r1..rn, per stage a, b, c, psi (2 phalanges) or a2, b2,
c2, psi2, … (the stage driving joint j), ks (2 phalanges) or ks2..ksn, theta2_0..thetan_0, ks1, theta1_0, Ta, and
alpha = r2/r1 (2 phalanges).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, replace

from .design import Design, Spring
from .finger import Finger
from .transmissions import Linkage, Tendon

STAGE_KEYS = ("crank_length", "coupler_length", "output_length", "output_angle")
STAGE_ATTRS = {"crank_length": "a", "coupler_length": "b", "output_length": "c", "output_angle": "psi"}


@dataclass(frozen=True)
class Parameter:
    """One design parameter: name, paper symbol, unit kind, transmission, its slot in a Design and (2 phalanges) its
    table and key in a finger file."""

    name: str  # as in requirement files, JSON and --vary
    symbol: str  # the paper's symbol, the key of a requirement set's values
    kind: str  # unit kind ("ratio": a plain number)
    transmission: str | None  # "tendon", "linkage", or None for every finger
    part: str | None  # 2-phalanx finger file table: "finger", "transmission", "spring", or None (actuation / derived)
    file_key: str | None  # its key in that table; None: not written (a derived ratio, or an n-phalanx name)
    slot: tuple = ()  # where it lives: ("lengths", i), ("radii", i), ("ratio",), ("stage", i, attr), ("stiffness", j),
    #                   ("neutral", j), ("base_stiffness",), ("base_neutral",), ("torque",)

    def get(self, d: Design) -> float:
        """This parameter's value in `d` (SI)."""
        kind, *at = self.slot
        if kind == "lengths":
            return d.finger.lengths[at[0]]
        if kind == "radii":
            return d.transmission.radii[at[0]]
        if kind == "ratio":
            return d.transmission.alpha
        if kind == "stage":
            return getattr(d.transmission.stages[at[0]], at[1])
        if kind == "stiffness":
            return d.spring.stiffness[at[0]]
        if kind == "neutral":
            return d.spring.neutral_angle[at[0]]
        if kind == "base_stiffness":
            return d.spring.base_stiffness
        if kind == "base_neutral":
            return d.spring.base_neutral_angle
        return d.torque

    def set(self, d: Design, value: float) -> Design:
        """The design with this parameter at `value` (SI); the result is checked like any Design."""
        kind, *at = self.slot
        f, t, sp = d.finger, d.transmission, d.spring
        if kind == "lengths":
            L = list(f.lengths)
            L[at[0]] = value
            f = Finger(lengths=L, limits=f.limits, base_limits=f.base_limits) if d.n > 2 else \
                Finger(L[0], L[1], f.theta2_min, f.theta2_max)
            return replace(d, finger=f)
        if kind in ("radii", "ratio"):
            r = list(t.radii)
            i, v = (at[0], value) if kind == "radii" else (1, value * t.r1)
            r[i] = v
            return replace(d, transmission=Tendon(radii=r) if d.n > 2 else Tendon(r[0], r[1]))
        if kind == "stage":
            st = list(t.stages)
            st[at[0]] = replace(st[at[0]], **{at[1]: value})
            return replace(d, transmission=Linkage(stages=st))
        if kind == "torque":
            return replace(d, torque=value)
        ks, t0, bk, bt = list(sp.stiffness), list(sp.neutral_angle), sp.base_stiffness, sp.base_neutral_angle
        if kind == "stiffness":
            ks[at[0]] = value
        elif kind == "neutral":
            t0[at[0]] = value
        elif kind == "base_stiffness":
            bk = value
        else:
            bt = value
        spring = Spring(ks[0], t0[0]) if d.n == 2 and bk == 0 and bt == 0 else \
            Spring(stiffness=ks, neutral_angle=t0, base_stiffness=bk, base_neutral_angle=bt)
        return replace(d, spring=spring)

    def applies_to(self, transmission: str) -> bool:
        """Whether a `transmission` ("tendon" or "linkage") finger has this parameter (True for those every finger
        has)."""
        return self.transmission in (None, transmission)


PARAMETERS = (
    Parameter("proximal_length", "l1", "length", None, "finger", "proximal_length", ("lengths", 0)),
    Parameter("distal_length", "l2", "length", None, "finger", "distal_length", ("lengths", 1)),
    Parameter("proximal_pulley_radius", "r1", "length", "tendon", "transmission", "proximal_pulley_radius",
              ("radii", 0)),
    Parameter("distal_pulley_radius", "r2", "length", "tendon", "transmission", "distal_pulley_radius", ("radii", 1)),
    Parameter("pulley_ratio", "alpha", "ratio", "tendon", None, None, ("ratio",)),
    Parameter("crank_length", "a", "length", "linkage", "transmission", "crank_length", ("stage", 0, "a")),
    Parameter("coupler_length", "b", "length", "linkage", "transmission", "coupler_length", ("stage", 0, "b")),
    Parameter("output_length", "c", "length", "linkage", "transmission", "output_length", ("stage", 0, "c")),
    Parameter("output_angle", "psi", "angle", "linkage", "transmission", "output_angle", ("stage", 0, "psi")),
    Parameter("spring_stiffness", "ks", "stiffness", None, "spring", "stiffness", ("stiffness", 0)),
    Parameter("spring_neutral_angle", "theta2_0", "angle", None, "spring", "neutral_angle", ("neutral", 0)),
    Parameter("actuation_torque", "Ta", "torque", None, None, "torque", ("torque",)),
)
BY_NAME = {p.name: p for p in PARAMETERS}
# sweep axes relative to another parameter: name -> (parameter, reference), value = parameter / reference
RELATIVE = {"l2/l1": ("distal_length", "proximal_length"), "r2/r1": ("pulley_ratio", None),
            "a/l1": ("crank_length", "proximal_length"), "b/l1": ("coupler_length", "proximal_length"),
            "c/l1": ("output_length", "proximal_length")}


@functools.cache
def parameters(n: int, kind: str) -> tuple[Parameter, ...]:
    """The design parameters of an n-phalanx `kind` ("tendon" or "linkage") finger: `PARAMETERS` for n = 2,
    the indexed names for n ≥ 3 (module docstring)."""
    if n == 2:
        return tuple(p for p in PARAMETERS if p.applies_to(kind))
    out = [Parameter(f"lengths[{i}]", f"l{i + 1}", "length", None, None, None, ("lengths", i)) for i in range(n)]
    if kind == "tendon":
        out += [Parameter(f"pulley_radii[{i}]", f"r{i + 1}", "length", "tendon", None, None, ("radii", i))
                for i in range(n)]
    else:
        for i in range(n - 1):
            for key in STAGE_KEYS:
                attr = STAGE_ATTRS[key]
                out.append(Parameter(f"stages[{i}].{key}", f"{attr}{i + 2}", "angle" if attr == "psi" else "length",
                                     "linkage", None, None, ("stage", i, attr)))
    out += [Parameter(f"spring_stiffness[{j}]", f"ks{j + 2}", "stiffness", None, None, None, ("stiffness", j))
            for j in range(n - 1)]
    out += [Parameter(f"spring_neutral_angle[{j}]", f"theta{j + 2}_0", "angle", None, None, None, ("neutral", j))
            for j in range(n - 1)]
    out += [Parameter("joint1.spring_stiffness", "ks1", "stiffness", None, None, None, ("base_stiffness",)),
            Parameter("joint1.spring_neutral_angle", "theta1_0", "angle", None, None, None, ("base_neutral",)),
            Parameter("actuation_torque", "Ta", "torque", None, None, None, ("torque",))]
    return tuple(out)


@functools.cache
def _aliases(kind: str) -> dict[str, str]:
    """The indexed names of a 2-phalanx finger's parameters: indexed name → 2-phalanx name."""
    three = {p.slot: p.name for p in parameters(3, kind)}
    return {three[p.slot]: p.name for p in parameters(2, kind) if p.slot in three}


def lookup(name: str, n: int, kind: str) -> Parameter | None:
    """The parameter called `name` of an n-phalanx `kind` finger (a 2-phalanx finger also by its indexed name), or
    None."""
    if n == 2:
        name = _aliases(kind).get(name, name)
    return next((p for p in parameters(n, kind) if p.name == name), None)


def symbols(n: int) -> dict:
    """The symbols of each list of an n-phalanx finger's values: ``lengths``, ``radii`` (n each), ``stages`` ((a, b,
    c, ψ) per stage), ``stiffness`` and ``neutral`` (joints 2..n), ``base`` ((ks1, θ1₀))."""
    stages = [("a", "b", "c", "psi")] if n == 2 else [(f"a{j}", f"b{j}", f"c{j}", f"psi{j}") for j in range(2, n + 1)]
    return {"lengths": [f"l{i}" for i in range(1, n + 1)], "radii": [f"r{i}" for i in range(1, n + 1)],
            "stages": stages, "stiffness": ["ks"] if n == 2 else [f"ks{j}" for j in range(2, n + 1)],
            "neutral": [f"theta{j}_0" for j in range(2, n + 1)], "base": ("ks1", "theta1_0")}


def design_dict(d: Design) -> dict:
    """Every parameter of `d` in SI (m, rad, N·m, N·m/rad), with its limits, kind and assembly mode: by the
    2-phalanx names for n = 2, by lists (lengths, pulley_radii or stages, springs of joints 2..n, joint 1) for
    n ≥ 3."""
    if d.n > 2:
        return _indexed_dict(d)
    kind = d.transmission.kind
    out = {"proximal_length": d.l1, "distal_length": d.l2, "theta2_min": d.finger.theta2_min,
           "theta2_max": d.finger.theta2_max, "transmission": kind}
    out |= {p.name: p.get(d) for p in PARAMETERS[2:] if p.transmission == kind}
    if kind == "linkage":
        out["assembly_mode"] = d.transmission.mode
    out |= {p.name: p.get(d) for p in PARAMETERS if p.transmission is None and p.part != "finger"}
    return out


def _indexed_dict(d: Design) -> dict:
    f, sp, tr = d.finger, d.spring, d.transmission
    out = {"phalanges": d.n, "lengths": list(f.lengths), "transmission": tr.kind,
           "limits": None if all(x is None for x in f.limits) else [list(x) if x else None for x in f.limits],
           "spring_stiffness": list(sp.stiffness), "spring_neutral_angle": list(sp.neutral_angle),
           "joint1": {"limits": None if f.base_limits is None else list(f.base_limits),
                      "spring_stiffness": sp.base_stiffness, "spring_neutral_angle": sp.base_neutral_angle},
           "actuation_torque": d.torque}
    if tr.kind == "tendon":
        return out | {"pulley_radii": list(tr.radii)}
    return out | {"stages": [{"crank_length": s.a, "coupler_length": s.b, "output_length": s.c,
                              "output_angle": s.psi, "assembly_mode": s.mode} for s in tr.stages]}
