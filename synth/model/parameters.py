"""Every design parameter once: its name (files, JSON, `--vary`), the paper's symbol, its unit kind,
which transmission has it, and where it lives in a :class:`Design` and in a finger file.

`problem` (requirement files), `atlas` (sweeps), the JSON of a design and the finger-file writer all
derive from :data:`PARAMETERS`.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from .design import Design


@dataclass(frozen=True)
class Parameter:
    """One design parameter: file name, paper symbol, unit kind, and where it lives in a Design."""

    name: str  # as in requirement files, JSON and --vary
    symbol: str  # the paper's symbol; the attribute of the Design part that holds it
    kind: str  # unit kind ("ratio": a plain number)
    transmission: str | None  # "tendon", "linkage", or None for every finger
    part: str | None  # "finger", "transmission", "spring", or None (Design itself / derived)
    file_key: str | None  # (table, key) in a finger file is (part or "actuation", file_key); None: not written

    def get(self, d: Design) -> float:
        """This parameter's value in `d` (SI): α = r2/r1 for ``pulley_ratio``, Ta for ``actuation_torque``, else the
        attribute ``symbol`` of its ``part``."""
        if self.symbol == "alpha":
            return d.transmission.alpha
        if self.symbol == "Ta":
            return d.torque
        return getattr(getattr(d, self.part), self.symbol)

    def set(self, d: Design, value: float) -> Design:
        """The design with this parameter at `value` (SI); the result is checked like any Design."""
        if self.symbol == "Ta":
            return replace(d, torque=value)
        if self.symbol == "alpha":
            return replace(d, transmission=replace(d.transmission, r2=value * d.transmission.r1))
        return replace(d, **{self.part: replace(getattr(d, self.part), **{self.symbol: value})})

    def applies_to(self, transmission: str) -> bool:
        """Whether a `transmission` ("tendon" or "linkage") finger has this parameter (True for those every finger
        has)."""
        return self.transmission in (None, transmission)


PARAMETERS = (
    Parameter("proximal_length", "l1", "length", None, "finger", "proximal_length"),
    Parameter("distal_length", "l2", "length", None, "finger", "distal_length"),
    Parameter("proximal_pulley_radius", "r1", "length", "tendon", "transmission", "proximal_pulley_radius"),
    Parameter("distal_pulley_radius", "r2", "length", "tendon", "transmission", "distal_pulley_radius"),
    Parameter("pulley_ratio", "alpha", "ratio", "tendon", None, None),
    Parameter("crank_length", "a", "length", "linkage", "transmission", "crank_length"),
    Parameter("coupler_length", "b", "length", "linkage", "transmission", "coupler_length"),
    Parameter("output_length", "c", "length", "linkage", "transmission", "output_length"),
    Parameter("output_angle", "psi", "angle", "linkage", "transmission", "output_angle"),
    Parameter("spring_stiffness", "ks", "stiffness", None, "spring", "stiffness"),
    Parameter("spring_neutral_angle", "theta2_0", "angle", None, "spring", "neutral_angle"),
    Parameter("actuation_torque", "Ta", "torque", None, None, "torque"),
)
BY_NAME = {p.name: p for p in PARAMETERS}
# sweep axes relative to another parameter: name -> (parameter, reference), value = parameter / reference
RELATIVE = {"l2/l1": ("distal_length", "proximal_length"), "r2/r1": ("pulley_ratio", None),
            "a/l1": ("crank_length", "proximal_length"), "b/l1": ("coupler_length", "proximal_length"),
            "c/l1": ("output_length", "proximal_length")}


def design_dict(d: Design) -> dict:
    """Every parameter of `d` in SI (m, rad, N·m, N·m/rad), with its limits, kind and assembly mode."""
    kind = d.transmission.kind
    out = {"proximal_length": d.l1, "distal_length": d.l2, "theta2_min": d.finger.theta2_min,
           "theta2_max": d.finger.theta2_max, "transmission": kind}
    out |= {p.name: p.get(d) for p in PARAMETERS[2:] if p.transmission == kind}
    if kind == "linkage":
        out["assembly_mode"] = d.transmission.mode
    out |= {p.name: p.get(d) for p in PARAMETERS if p.transmission is None and p.part != "finger"}
    return out

