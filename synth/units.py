"""Unit strings at the boundary: ``"50 mm"`` → 0.05 (SI). Everything inside `synth` is SI.

Kinds: length [m], angle [rad], torque [N·m], stiffness [N·m/rad], force [N].
"""
from __future__ import annotations

import math

import pint

from .errors import InputError

UREG = pint.UnitRegistry()

# kind -> (SI unit, pint dimensionality, example for messages)
KINDS = {
    "length": ("m", UREG.m.dimensionality, '"50 mm"'),
    "angle": ("rad", UREG.rad.dimensionality, '"30 deg"'),
    "torque": ("N*m", UREG("N*m").dimensionality, '"0.1 N*m"'),
    "stiffness": ("N*m/rad", UREG("N*m/rad").dimensionality, '"10 N*mm/rad"'),
    "force": ("N", UREG.N.dimensionality, "\"5 N\""),
}


def parse(value, kind: str, field: str) -> float:
    """A quantity string of the given kind, in SI. Raises :class:`InputError` naming ``field``."""
    si, dim, example = KINDS[kind]
    a = "an" if kind[0] in "aeiou" else "a"
    if not isinstance(value, str):
        raise InputError(field, value, f"needs {a} {kind} with a unit", f"write it as a string like {example}")
    try:
        q = UREG.Quantity(value)
    except Exception:  # pint raises several unrelated types for garbage
        raise InputError(field, value, f"is not {a} {kind}", f"write it like {example}") from None
    if q.unitless:
        raise InputError(field, value, "has no unit", f"write it like {example}")
    if q.dimensionality != dim:
        raise InputError(field, value, f"is not {a} {kind} (its unit is {q.units:~})", f"use {a} {kind} unit, like {example}")
    x = float(q.to(si).magnitude)
    if not math.isfinite(x):
        raise InputError(field, value, "is not a finite number", f"give a finite {kind}, like {example}")
    return x


def fmt(x: float, kind: str) -> str:
    """Human-readable form of an SI value (mm for lengths, deg for angles)."""
    if kind == "length":
        return f"{x * 1e3:.4g} mm"
    if kind == "angle":
        return f"{math.degrees(x):.4g} deg"
    if kind == "torque":
        return f"{x:.4g} N·m"
    if kind == "stiffness":
        return f"{x * 1e3:.4g} N·mm/rad"
    return f"{x:.4g} N"
