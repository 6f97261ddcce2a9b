"""Unit strings at the boundary: ``"50 mm"`` → 0.05 (SI). Everything inside `synth` is SI.

A quantity is ``<number> <unit>``: a decimal number (no expression, no digit separators) and one
unit from the table below, nothing else. Nothing is evaluated. Kinds and the magnitudes accepted
(0 is always accepted; signs are checked where the value is used):

  length     m, cm, mm, um (µm)                       1 µm to 100 m
  angle      rad, deg (°)                             up to 720 deg
  torque     N*m, N*mm, mN*m (also N·m, Nm, Nmm)      1e-6 to 1e4 N·m
  stiffness  a torque unit per rad or per deg          1e-9 to 1e4 N·m/rad
  force      N, mN, kN                                1e-6 to 1e6 N
  density    kg/m^3, g/cm^3                           1 to 1e5 kg/m³
"""
from __future__ import annotations

import math
import re
import statistics
from contextlib import contextmanager
from contextvars import ContextVar

from .errors import InputError

_TORQUE = {"N*m": 1.0, "Nm": 1.0, "N*mm": 1e-3, "Nmm": 1e-3, "mN*m": 1e-3, "mNm": 1e-3}
UNITS = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6},
    "angle": {"rad": 1.0, "deg": math.pi / 180, "°": math.pi / 180},
    "torque": _TORQUE,
    "stiffness": {f"{u}/{a}": f / s for u, f in _TORQUE.items() for a, s in (("rad", 1.0), ("deg", math.pi / 180))},
    "force": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "density": {"kg/m^3": 1.0, "kg/m3": 1.0, "g/cm^3": 1e3, "g/cm3": 1e3},
}
RANGE = {"length": (1e-6, 100.0), "angle": (0.0, 4 * math.pi), "torque": (1e-6, 1e4), "stiffness": (1e-9, 1e4),
         "force": (1e-6, 1e6), "ratio": (1e-6, 1e3), "density": (1.0, 1e5)}  # a pulley ratio r2/r1 beyond 1000 is no finger's
SI = {"length": "m", "angle": "rad", "torque": "N*m", "stiffness": "N*m/rad", "force": "N", "density": "kg/m^3"}
EXAMPLE = {"length": '"50 mm"', "angle": '"30 deg"', "torque": '"0.1 N*m"', "stiffness": '"10 N*mm/rad"',
           "force": '"5 N"', "density": '"1240 kg/m^3"'}
MAX_CHARS = 64
_NUMBER = r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,4})?"
_QUANTITY = re.compile(rf"\s*({_NUMBER})\s*(.*?)\s*")
_PLAIN = re.compile(rf"\s*({_NUMBER})\s*")


_LENGTHS: ContextVar[list | None] = ContextVar("synth_lengths_read", default=None)
SLIP = 200  # a length this many times off the median of the file's others is taken for a unit slip


@contextmanager
def lengths_read():
    """Collect every nonzero length `parse` reads inside the block: (field, text, |SI value|, number)."""
    seen: list = []
    token = _LENGTHS.set(seen)
    try:
        yield seen
    finally:
        _LENGTHS.reset(token)


def check_scale(seen: list, si: bool = False) -> None:
    """Refuse a length ``SLIP`` times larger or smaller than the median of the other lengths, with the unit
    that makes it fit ("did you mean 45 mm?"; ``si``: values given in metres, as from Python)."""
    if len(seen) < 3:
        return
    for i, (field, text, x, num) in enumerate(seen):
        med = statistics.median(v for j, (_, _, v, _) in enumerate(seen) if j != i)
        if med > 0 and not med / SLIP <= x <= SLIP * med:
            unit = min(("m", "mm"), key=lambda u: abs(math.log(abs(num) * UNITS["length"][u] / med)))
            fix = (f"lengths are in metres: did you mean {num * UNITS['length'][unit]:g}?" if si
                   else f"did you mean {num:g} {unit}?")
            raise InputError(field, text, f"is {x / med:.3g} times the median of the other lengths "
                             f"({fmt(med, 'length')}): a unit slip?", fix)


TORQUE_FORCE = (1e-2, 2e3)  # [N]: Ta/l1 outside this for a robot finger is a unit slip, not a design


def check_torque(ta: float, l1: float, field: str, text) -> None:
    """Refuse an actuation torque whose force scale Ta/l1 [N] no finger has ("500 N*m" on a 60 mm finger gives
    8 kN), with the unit that makes it plausible."""
    f = ta / l1
    if TORQUE_FORCE[0] <= f <= TORQUE_FORCE[1]:
        return
    num = ta  # in N*m; a slip of N*mm for N*m (or the reverse) is a factor 1000
    fix = f"did you mean {num:g} N*mm?" if f > TORQUE_FORCE[1] else f"did you mean {num * 1e3:g} N*m?"
    raise InputError(field, text, f"gives contact forces of order Ta/l1 = {f:.3g} N on a {l1 * 1e3:.3g} mm phalanx "
                     f"(a finger gives {TORQUE_FORCE[0]:g} to {TORQUE_FORCE[1]:g} N): a unit slip?", fix)


def number(text: str) -> float | None:
    """A plain decimal number written as text (as in a CSV field), or None: no '5_0', 'nan', '0x10'."""
    m = _PLAIN.fullmatch(text) if isinstance(text, str) and len(text) <= MAX_CHARS else None
    return None if m is None else float(m.group(1))


def _unit_key(text: str) -> str:
    """'N · mm / rad' → 'N*mm/rad'."""
    return re.sub(r"\s*([*/])\s*", r"\1", text.replace("·", "*").replace("⋅", "*"))


def _kind_of(unit: str) -> str | None:
    return next((k for k, table in UNITS.items() if unit in table), None)


def parse(value, kind: str, field: str) -> float:
    """A quantity string of the given kind, in SI. Raises `InputError` naming ``field``."""
    example = EXAMPLE[kind]
    a = "an" if kind[0] in "aeiou" else "a"
    if not isinstance(value, str):
        raise InputError(field, value, f"needs {a} {kind} with a unit", f"write it as a string like {example}")
    if len(value) > MAX_CHARS:
        raise InputError(field, value, f"is {len(value)} characters long, not {a} {kind}", f"write it like {example}")
    m = _QUANTITY.fullmatch(value)
    if m is None:
        raise InputError(field, value, f"is not {a} {kind}", f"write it as <number> <unit>, like {example}")
    number, unit = m.group(1), _unit_key(m.group(2))
    if not unit:
        raise InputError(field, value, "has no unit", f"write it like {example}")
    if unit not in UNITS[kind]:
        other = _kind_of(unit)
        problem = (f"is not {a} {kind} (its unit {unit} is {'an' if other[0] in 'aeiou' else 'a'} {other})" if other
                   else f"has an unknown unit {unit!r}")
        raise InputError(field, value, problem, f"use one of {', '.join(UNITS[kind])}, like {example}")
    x = float(number) * UNITS[kind][unit]
    lo, hi = RANGE[kind]
    if not math.isfinite(x) or abs(x) > hi or (x != 0 and abs(x) < lo):
        shown = (f"up to {math.degrees(hi):g} deg" if kind == "angle" else
                 f"{lo:g} to {hi:g} {SI[kind]}, or 0")
        raise InputError(field, value, f"is outside the range synth accepts for {a} {kind} ({shown})",
                         "check the number and the unit")
    if kind == "length" and x != 0 and (seen := _LENGTHS.get()) is not None:
        seen.append((field, value, abs(x), float(number)))
    return x


# the units `synth` shows to people: kind → (unit, factor from SI)
DISPLAY = {"length": ("mm", 1e3), "angle": ("deg", 180 / math.pi), "torque": ("N·mm", 1e3),
           "stiffness": ("N·mm/rad", 1e3), "force": ("N", 1.0), "density": ("kg/m³", 1.0)}


def fmt(x: float, kind: str) -> str:
    """Human-readable form of an SI value in the display units (mm, deg, N·m, N·mm/rad, N)."""
    unit, k = DISPLAY[kind]
    return f"{x * k:.4g} {unit}"


def quantity(x: float, unit: str) -> str:
    """A value in the SI unit of the JSON ("m", "rad", "N", ...; "" for a pure number) as display text."""
    kind = next((k for k, u in SI.items() if u == unit), None)
    return fmt(x, kind) if kind else f"{x:.4g}"


ROUND_OFF = 1e-8  # relative to a quantity's scale: below it a value is the solvers' and floating point's noise
ISOTROPY_ROUND_OFF = 1e-6  # an isotropy error within 1e-6 Ta/l1 is exact isotropy (synthesis.verify.ISO_TOL)


def clean(x: float, scale: float = 1.0, rel: float = ROUND_OFF) -> float:
    """``x`` as a person should read it: 0 where |x| is within ``rel`` of ``scale`` (e.g. κ = 1.3e-16, or with
    ``rel`` ISOTROPY_ROUND_OFF an isotropy error of 2.96e-12 N beside Ta/l1 = 4 N), else x. For printing only; the
    JSON keeps the computed value."""
    try:
        return 0.0 if abs(x) <= rel * abs(scale) else x
    except TypeError:
        return x
