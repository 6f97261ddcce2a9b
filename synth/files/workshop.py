"""Workshop data of a finger file's (or a requirements file's) ``[build]`` table: how the parts are made.

    [build]
    thickness = "3 mm"          # plate thickness t: every layer of the parts (the finger is 5 t + 4 gaps wide)
    pin_diameter = "3 mm"       # every pin; or one per joint 1..n, e.g. ["3 mm", "3 mm", "1.54 mm"]
    wall = "1 mm"               # the least material round a bore, a slot or a channel
    fit_clearance = "0.2 mm"    # a bore is pin + this across; parts that move on each other keep this apart
    tendon_diameter = "0.5 mm"  # tendon fingers: the cable (its centre runs at the pulley radius)
    density = "1240 kg/m^3"     # of the printed parts (PLA); pins and springs are steel

Only the plausibility of each value is checked here; whether the parts fit at these sizes is checked where they
are laid out (:mod:`synth.exports.parts`), naming the key and the fix.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..model import units
from ..model.errors import InputError
from .toml import Section

KEYS = ("thickness", "pin_diameter", "wall", "fit_clearance", "tendon_diameter", "density")
DEFAULTS = {"thickness": 3e-3, "pin_diameter": 3e-3, "wall": 1e-3, "fit_clearance": 0.2e-3, "tendon_diameter": 0.5e-3,
            "density": 1240.0}
RANGES = {"thickness": (0.5e-3, 50e-3), "pin_diameter": (0.5e-3, 30e-3), "wall": (0.2e-3, 20e-3),
          "fit_clearance": (0.0, 2e-3), "tendon_diameter": (0.1e-3, 5e-3), "density": (100.0, 25000.0)}  # [SI]


@dataclass(frozen=True)
class Workshop:
    """How the parts are made, SI: plate ``thickness`` t [m], ``pin_diameter`` [m] per joint 1..n (or one value for
    all, ``pins(n)``), ``wall`` [m], ``fit_clearance`` [m] (diametral, and the gap between moving parts),
    ``tendon_diameter`` [m], ``density`` [kg/m³] of the printed material."""

    thickness: float = DEFAULTS["thickness"]
    pin_diameter: float | tuple[float, ...] = DEFAULTS["pin_diameter"]
    wall: float = DEFAULTS["wall"]
    fit_clearance: float = DEFAULTS["fit_clearance"]
    tendon_diameter: float = DEFAULTS["tendon_diameter"]
    density: float = DEFAULTS["density"]

    def pins(self, n: int) -> tuple[float, ...]:
        """The pin diameter [m] at each joint 1..n."""
        if isinstance(self.pin_diameter, tuple):
            if len(self.pin_diameter) != n:
                raise InputError("build.pin_diameter", [f"{1e3 * d:g} mm" for d in self.pin_diameter],
                                 f"gives {len(self.pin_diameter)} pins for {n} joints",
                                 f"give one diameter for every pin, or {n}, one per joint 1..{n}")
            return self.pin_diameter
        return (self.pin_diameter,) * n

    @property
    def link_pin(self) -> float:
        """The diameter [m] of the pins that are not joint pins (a four-bar's A and B, dowels, stops): the first
        joint's."""
        return self.pin_diameter[0] if isinstance(self.pin_diameter, tuple) else self.pin_diameter

    def is_default(self) -> bool:
        return self == Workshop()

    def to_dict(self) -> dict:
        """JSON (SI)."""
        d = self.pin_diameter
        return {"thickness": self.thickness, "pin_diameter": list(d) if isinstance(d, tuple) else d,
                "wall": self.wall, "fit_clearance": self.fit_clearance, "tendon_diameter": self.tendon_diameter,
                "density": self.density}


def _checked(key: str, raw, x: float) -> float:
    lo, hi = RANGES[key]
    if not lo <= x <= hi:
        show = (lambda v: f"{v:g} kg/m^3") if key == "density" else (lambda v: f"{v * 1e3:g} mm")
        raise InputError(f"build.{key}", raw, f"is outside {show(lo)} .. {show(hi)}, the range a workshop makes",
                         f"e.g. {key} = \"{show(DEFAULTS[key])}\"")
    return x


def take_workshop(s: Section | None) -> Workshop:
    """Take the workshop keys of a ``[build]`` Section (the caller takes its other keys and calls ``done``)."""
    if s is None:
        return Workshop()
    vals = {}
    for key in KEYS:
        if not s.has(key):
            continue
        raw = s.raw(key)
        kind = "density" if key == "density" else "length"
        if key == "pin_diameter" and isinstance(raw, list):
            if not raw:
                raise InputError("build.pin_diameter", raw, "is an empty list", 'give "3 mm", or one per joint')
            vals[key] = tuple(_checked(key, raw, units.parse(v, kind, f"build.pin_diameter[{i}]"))
                              for i, v in enumerate(raw))
            continue
        with units.lengths_read():  # a clearance is small beside the parts by design: not a unit slip
            vals[key] = _checked(key, raw, units.parse(raw, kind, f"build.{key}"))
    return Workshop(**vals)


def workshop_toml(w: Workshop) -> list[str]:
    """The ``[build]`` lines of a finger file for ``w`` (none when it is the default)."""
    if w.is_default():
        return []
    mm = lambda x: f'"{x * 1e3:.12g} mm"'  # noqa: E731
    d = w.pin_diameter
    pins = "[" + ", ".join(mm(x) for x in d) + "]" if isinstance(d, tuple) else mm(d)
    return ["[build]", f"thickness = {mm(w.thickness)}", f"pin_diameter = {pins}", f"wall = {mm(w.wall)}",
            f"fit_clearance = {mm(w.fit_clearance)}", f"tendon_diameter = {mm(w.tendon_diameter)}",
            f'density = "{w.density:.12g} kg/m^3"', ""]
