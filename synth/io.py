"""Reading finger files (TOML, quantities as unit strings) into SI objects, and writing them back.

Every error names the field as the user wrote it, the value, and the fix (exit code 2).
"""
from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from . import units
from .criteria.isotropy import Box
from .criteria.stability import DEFAULT_RESOLUTION
from .design import Design, Spring
from .errors import CannotAssemble, InputError
from .finger import Finger, in_arcs
from .transmissions import Linkage, Tendon
from .transmissions.linkage import describe_arcs

_MISSING = object()


class Section:
    """One TOML table; `take` each key, then `done` rejects whatever is left (typos)."""

    def __init__(self, data, path: str):
        if not isinstance(data, dict):
            raise InputError(path, data, "must be a table", f"write it as [{path}]")
        self.data, self.path, self.seen = data, path, set()

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=_MISSING):
        self.seen.add(key)
        if key not in self.data:
            if default is _MISSING:
                typo = difflib.get_close_matches(key, [k for k in self.data if k not in self.seen], n=1)
                if typo:
                    raise InputError(self._where(typo[0]), self.data[typo[0]], "is not a known key",
                                     f"did you mean {key!r}?")
                raise InputError(self._where(key), None, "is missing", "add it to the file")
            return default
        return self.data[key]

    def _where(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def quantity(self, key: str, kind: str, default=_MISSING):
        v = self.raw(key, default)
        return v if v is default else units.parse(v, kind, f"{self.path}.{key}")

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        v = self.raw(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
            raise InputError(f"{self.path}.{key}", v, f"must be a whole number from {lo} to {hi}")
        return v

    def number(self, key: str, default: float, lo: float, hi: float) -> float:
        v = self.raw(key, default)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or not lo <= v <= hi:
            raise InputError(f"{self.path}.{key}", v, f"must be a number from {lo:g} to {hi:g}")
        return float(v)

    def choice(self, key: str, options: tuple[str, ...], default=_MISSING) -> str:
        v = self.raw(key, default)
        if v not in options:
            raise InputError(f"{self.path}.{key}", v, "is not one of " + ", ".join(map(repr, options)),
                             f"use one of {', '.join(options)}")
        return v

    def section(self, key: str, default=_MISSING) -> "Section | None":
        v = self.raw(key, default)
        return None if v is None else Section(v, self._where(key))

    def done(self) -> None:
        for key in self.data:
            if key not in self.seen:
                near = difflib.get_close_matches(key, sorted(self.seen), n=1)
                fix = f"did you mean {near[0]!r}?" if near else "known keys: " + ", ".join(sorted(self.seen))
                raise InputError(self._where(key), self.data[key], "is not a known key", fix)


def read_toml(path: str | Path) -> Section:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise InputError("FILE", str(p), f"cannot be read ({e.strerror})", "check the path") from None
    try:
        return Section(tomllib.loads(text), "")
    except tomllib.TOMLDecodeError as e:
        raise InputError("FILE", str(p), f"is not valid TOML ({e})", "fix the syntax") from None


def parse_finger(s: Section) -> Finger:
    l1 = s.quantity("proximal_length", "length")
    l2 = s.quantity("distal_length", "length")
    lo = s.quantity("theta2_min", "angle", None)
    hi = s.quantity("theta2_max", "angle", None)
    s.done()
    return Finger(l1, l2, lo, hi)


def parse_transmission(s: Section) -> Tendon | Linkage:
    kind = s.choice("type", ("tendon", "linkage"))
    if kind == "tendon":
        t = Tendon(s.quantity("proximal_pulley_radius", "length"), s.quantity("distal_pulley_radius", "length"))
    else:
        t = Linkage(s.quantity("crank_length", "length"), s.quantity("coupler_length", "length"),
                    s.quantity("output_length", "length"), s.quantity("output_angle", "angle"),
                    s.choice("assembly_mode", ("left", "right")))
    s.done()
    return t


def parse_design(root: Section) -> Design:
    finger = parse_finger(root.section("finger"))
    trans = parse_transmission(root.section("transmission"))
    sp = root.section("spring", None)
    spring = Spring()
    if sp is not None:
        spring = Spring(sp.quantity("stiffness", "stiffness", 0.0), sp.quantity("neutral_angle", "angle", 0.0))
        sp.done()
    act = root.section("actuation", None)
    torque = 1.0
    if act is not None:
        torque = act.quantity("torque", "torque", 1.0)
        act.done()
    return Design(finger, trans, spring, torque)


@dataclass(frozen=True)
class Contact:
    k1: float
    k2: float
    theta2: float


@dataclass(frozen=True)
class AnalysisInput:
    design: Design
    contacts: list[Contact] = field(default_factory=list)
    box: Box | None = None
    tolerance: float = 0.1
    resolution: int = DEFAULT_RESOLUTION


def parse_contacts(root: Section, design: Design) -> list[Contact]:
    items = root.raw("contacts", [])
    if not isinstance(items, list):
        raise InputError("contacts", items, "must be a list of tables", "write each as [[contacts]]")
    out = []
    for i, item in enumerate(items):
        s = Section(item, f"contacts[{i}]")
        c = Contact(s.quantity("k1", "length"), s.quantity("k2", "length"), s.quantity("theta2", "angle"))
        s.done()
        design.finger.check_contact(c.k1, c.k2, f"contacts[{i}]")
        if not in_arcs(c.theta2, design.allowed_arcs()):
            raise CannotAssemble(f"contacts[{i}].theta2", f"{math.degrees(c.theta2):g} deg",
                                 "is outside where the finger can be",
                                 f"keep theta2 within {describe_arcs(design.allowed_arcs())}")
        out.append(c)
    return out


def parse_box(s: Section, design: Design) -> Box:
    def rng(key: str, kind: str, default):
        v = s.raw(key, None)
        if v is None:
            return default
        if not (isinstance(v, list) and len(v) == 2):
            raise InputError(f"kappa_box.{key}", v, "must be a pair [low, high]", 'write it like ["10 mm", "30 mm"]')
        lo, hi = (units.parse(x, kind, f"kappa_box.{key}") for x in v)
        if lo >= hi:
            raise InputError(f"kappa_box.{key}", v, "has low >= high", "give [low, high] with low < high")
        return lo, hi

    paper = Box.paper(design.l1, design.l2)
    box = Box(rng("k1", "length", paper.k1), rng("k2", "length", paper.k2), rng("theta2", "angle", paper.theta2),
              s.integer("points", paper.n, 2, 401))
    design.finger.check_contact(box.k1[0], box.k2[0], "kappa_box")
    design.finger.check_contact(box.k1[1], box.k2[1], "kappa_box")
    return box


def load_analysis(path: str | Path) -> AnalysisInput:
    root = read_toml(path)
    design = parse_design(root)
    contacts = parse_contacts(root, design)
    bs = root.section("kappa_box", None)
    box, tol = Box.paper(design.l1, design.l2), 0.1
    if bs is not None:
        box = parse_box(bs, design)
        tol = bs.number("tolerance", 0.1, 1e-6, 10.0)
        bs.done()
    ms = root.section("mu_star", None)
    res = DEFAULT_RESOLUTION
    if ms is not None:
        res = ms.integer("resolution", DEFAULT_RESOLUTION, 8, 2000)
        ms.done()
    root.done()
    return AnalysisInput(design, contacts, box, tol, res)


def design_toml(design: Design) -> str:
    """A finger file for `design` that `load_analysis` reads back to the same design."""
    f, t = design.finger, design.transmission

    def mm(x):
        return f'"{x * 1e3:.12g} mm"'

    def deg(x):
        return f'"{math.degrees(x):.12g} deg"'

    lines = ["[finger]", f"proximal_length = {mm(f.l1)}", f"distal_length = {mm(f.l2)}"]
    if f.limited:
        lines += [f"theta2_min = {deg(f.theta2_min)}", f"theta2_max = {deg(f.theta2_max)}"]
    lines += ["", "[transmission]", f'type = "{t.kind}"']
    if t.kind == "tendon":
        lines += [f"proximal_pulley_radius = {mm(t.r1)}", f"distal_pulley_radius = {mm(t.r2)}"]
    else:
        lines += [f"crank_length = {mm(t.a)}", f"coupler_length = {mm(t.b)}", f"output_length = {mm(t.c)}",
                  f"output_angle = {deg(t.psi)}", f'assembly_mode = "{t.mode}"']
    lines += ["", "[spring]", f'stiffness = "{design.spring.ks * 1e3:.12g} N*mm/rad"',
              f"neutral_angle = {deg(design.spring.theta2_0)}",
              "", "[actuation]", f'torque = "{design.torque:.12g} N*m"', ""]
    return "\n".join(lines)
