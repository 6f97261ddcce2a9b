"""Grasped objects and the palm, as both file kinds write them: ``[[targets]]`` of a requirements
file and ``[[objects]]`` of a finger file.

A cylinder is ``diameter`` and ``center = [x, y]`` in the base frame at θ1 = 0 (origin O, x along
the straight proximal phalanx, y towards the object). ``[palm] height`` is the palm line y = height;
objects must lie on or above it.
"""
from __future__ import annotations

import math

from ..model import units
from ..model.errors import InputError
from ..model.finger import Cylinder
from .toml import Section


def parse_palm(palm: Section | None) -> float | None:
    """[palm]: the palm line's height [m] (0 when the table is empty), or None without a palm."""
    if palm is None:
        return None
    h = palm.quantity("height", "length", 0.0) if palm.has("height") else 0.0
    palm.done()
    return h


def parse_cylinder(s: Section, where: str, palm_h: float | None) -> Cylinder:
    """One cylinder table (diameter, center), checked against the base O and the palm."""
    dia = s.quantity("diameter", "length")
    c = s.raw("center")
    if not (isinstance(c, list) and len(c) == 2):
        raise InputError(f"{where}.center", c, "must be a pair [x, y] in the base frame (origin O, x along the "
                         "straight proximal phalanx)", 'write it like ["30 mm", "40 mm"]')
    cx, cy = (units.parse(v, "length", f"{where}.center") for v in c)
    s.done()
    if dia <= 0:
        raise InputError(f"{where}.diameter", s.data["diameter"], "must be > 0", "give the object's diameter")
    rho = dia / 2
    if math.hypot(cx, cy) <= rho:
        raise InputError(f"{where}.center", c, "puts the finger's base O inside the object",
                         "move the object away from the base")
    if palm_h is not None and cy - rho < palm_h - 1e-12:
        raise InputError(f"{where}.center", c, f"puts the object {1e3 * (palm_h - cy + rho):.3g} mm into the palm",
                         "raise the object above the palm line")
    return Cylinder(dia, cx, cy)


def cylinder_toml(objects, palm_h: float | None) -> str:
    """The finger-file tables of the objects and the palm."""
    text = "" if palm_h is None else f'\n[palm]\nheight = "{palm_h * 1e3:.12g} mm"\n'
    for o in objects:
        text += (f'\n[[objects]]\ndiameter = "{o.diameter * 1e3:.12g} mm"\n'
                 f'center = ["{o.x * 1e3:.12g} mm", "{o.y * 1e3:.12g} mm"]\n')
    return text
