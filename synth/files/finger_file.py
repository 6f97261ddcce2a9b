"""Finger files (`synth analyze`, `atlas`, `export`, `simulate`, `robust`): TOML with unit strings → SI objects.

A 2-phalanx finger names its parameters as the paper does ([finger] proximal_length, distal_length, theta2_min,
theta2_max; [transmission] the radii or the four-bar; [spring]; [[contacts]] k1, k2, theta2; [[objects]]); a finger
of n phalanges lists them ([finger] lengths = [...], limits; [transmission] pulley_radii or [[transmission.stages]];
[springs]; [[contacts]] k, theta or a cylinder). A finger of 2 phalanges written with lists is the same finger.
Every error names the field as the user wrote it, the value, and the fix (exit code 2). The one writer of the
format is `finger_toml`.
"""
from __future__ import annotations

import difflib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..analysis.analysis import default_box
from ..analysis.isotropy import Box
from ..analysis.stability import DEFAULT_RESOLUTION
from ..model import units
from ..model.design import Design, Spring
from ..model.errors import CannotAssemble, InputError
from ..model.finger import Contact, Cylinder, Finger, cylinder_contact, cylinder_situation, in_arcs
from ..model.limits import check_contacts, check_phalanges
from ..model.parameters import BY_NAME, PARAMETERS, STAGE_KEYS, lookup
from ..model.transmissions import FourBar, Linkage, Tendon
from ..model.transmissions.linkage import describe_arcs
from ..synthesis.requirements import Tolerance
from . import indexed
from .objects import cylinder_toml, parse_cylinder, parse_palm
from .toml import Section, read_toml, take_name
from .workshop import Workshop, take_workshop, workshop_toml


def parse_finger(s: Section) -> Finger:
    """[finger]: l1, l2 [m] and the joint limits [rad]."""
    l1 = s.quantity("proximal_length", "length")
    l2 = s.quantity("distal_length", "length")
    lo = s.quantity("theta2_min", "angle", None)
    hi = s.quantity("theta2_max", "angle", None)
    s.done()
    return Finger(l1, l2, lo, hi)


def parse_transmission(s: Section) -> Tendon | Linkage:
    """[transmission]: a Tendon (r1, r2 [m]) or a Linkage (a, b, c [m], ψ [rad], assembly mode)."""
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
    """[finger], [transmission], [spring] and [actuation] into a Design (SI)."""
    finger = parse_finger(root.section("finger"))
    trans = parse_transmission(root.section("transmission"))
    sp = root.section("spring", None)
    spring = Spring()
    if sp is not None:
        spring = Spring(sp.quantity("stiffness", "stiffness", 0.0), sp.quantity("neutral_angle", "angle", 0.0))
        sp.done()
    return Design(finger, trans, spring, parse_actuation(root, finger.l1))


def parse_actuation(root: Section, l1: float) -> float:
    """[actuation] torque = ... (default 1 N·m) [N·m], checked against the proximal length l1 [m] for a unit slip."""
    act = root.section("actuation", None)
    if act is None:
        return 1.0
    torque = act.quantity("torque", "torque", 1.0)
    act.done()
    units.check_torque(torque, l1, "actuation.torque", act.data.get("torque"))
    return torque


@dataclass(frozen=True)
class FingerFile:
    """A finger file read: the design, its contact situations (with those its objects add), the κ box and band, the
    grasp-state resolution, objects, palm [m] and tolerances."""

    design: Design
    contacts: list[Contact] = field(default_factory=list)
    box: Box | None = None
    tolerance: float = 0.1
    resolution: int = DEFAULT_RESOLUTION
    objects: list[Cylinder] = field(default_factory=list)  # cylinders the finger wraps; see files/objects.py
    palm: float | None = None  # palm line y = palm [m]
    tolerances: list[Tolerance] = field(default_factory=list)  # [tolerances]: for `synth robust`
    workshop: Workshop = field(default_factory=Workshop)  # [build]: how the parts are made (synth export step|stl)
    name: str | None = None  # the design's title in reports: the file's ``name``, else its file name's stem

    def object_at(self, c: Contact) -> tuple[Cylinder, float] | None:
        """The object this contact situation wraps, and θ1 [rad], if the file has it."""
        for o in self.objects:
            k, th = cylinder_situation(self.design.finger, o.x, o.y, o.diameter / 2) if self.design.n > 2 else \
                _pair_wrap(o, self.design.l1)
            if max(abs(a - b) for a, b in zip(k, c.k)) <= 1e-9 * self.design.l1 and \
                    max(abs(a - b) for a, b in zip(th[1:], c.theta[1:])) <= 1e-9:
                return o, float(th[0])
        return None

    def explicit_contacts(self) -> list[Contact]:
        """The contact situations the file gives itself (not those its objects add)."""
        return [c for c in self.contacts if self.object_at(c) is None]


def _pair_wrap(o: Cylinder, l1: float):
    k1, k2, th2, th1 = cylinder_contact(o.x, o.y, o.diameter / 2, l1)
    return (k1, k2), (th1, th2)


def parse_band(raw, name: str, kind: str, where: str, nominal: float | None = None) -> Tolerance:
    """One band "0.1 mm" | "10 %" | { band = ..., distribution = "normal" } on parameter ``name`` of unit kind
    ``kind``, refused where it reaches zero from the ``nominal`` value (SI) when that is known."""
    dist = "uniform"
    if isinstance(raw, dict):
        t = Section(raw, where)
        raw, dist = t.raw("band"), t.choice("distribution", ("uniform", "normal"), "uniform")
        t.done()
    relative = isinstance(raw, str) and raw.strip().endswith("%")
    if relative:
        pct = units.number(raw.strip()[:-1])
        if pct is None or not 0 < pct < 100:
            raise InputError(where, raw, "is not a percentage from 0 to 100", 'write it like "10 %"')
        band = pct / 100
    else:
        with units.lengths_read():  # a band is small beside the parts by design: not a unit slip
            band = units.parse(raw, kind, where)
    if band < 0:  # "-0.1 mm" may mean a one-sided tolerance: say what a band is rather than guess
        raise InputError(where, raw, "is negative: a band is the half-width of a symmetric ± tolerance",
                         "write it without a sign; for a one-sided tolerance shift the nominal value by half of it "
                         "and give that half as the band")
    if band == 0:
        raise InputError(where, raw, "must be a band > 0", f"e.g. {units.EXAMPLE[kind]}, or remove the line")
    if kind == "angle" and not relative and band >= math.pi:
        raise InputError(where, raw, "covers every angle (a band of 180 deg or more)",
                         'give the manufacturing error, like "0.5 deg"')
    tol = Tolerance(name, band, dist, relative)
    if nominal is not None and kind in ("length", "stiffness") and abs(tol.delta(nominal, 1)) >= nominal > 0:
        raise InputError(where, raw, f"reaches zero ({name} is {units.fmt(nominal, kind)})",
                         "give a band smaller than the value")
    return tol


def parse_tolerances(s: Section | None, kind: str, nominal=None) -> list[Tolerance]:
    """[tolerances] NAME = "0.1 mm" | "10 %" | { band = ..., distribution = "normal" } for a `kind`
    ("tendon"/"linkage") finger. ``nominal(name)``: the parameter's value where it is known (a finger
    file), to refuse a band that reaches zero; a percentage is kept relative."""
    if s is None:
        return []
    names = [p.name for p in BY_NAME.values() if p.file_key and p.applies_to(kind)]
    out = []
    for name in list(s.data):
        where = f"tolerances.{name}"
        if name not in names:
            near = difflib.get_close_matches(name, names, n=1)
            raise InputError(where, s.data[name], f"is not a parameter of a {kind} finger",
                             f"did you mean {near[0]!r}?" if near else "use one of " + ", ".join(names))
        out.append(parse_band(s.raw(name), name, BY_NAME[name].kind, where,
                              None if nominal is None else nominal(name)))
    s.done()
    return out


def parse_objects(root: Section, design: Design, palm_h: float | None) -> list[Cylinder]:
    """[[objects]]: cylinders the finger wraps (both phalanges tangent), each checked to be graspable."""
    items = root.raw("objects", [])
    if not isinstance(items, list):
        raise InputError("objects", items, "must be a list of tables", "write each as [[objects]]")
    out = []
    for i, item in enumerate(items):
        o = parse_cylinder(Section(item, f"objects[{i}]"), f"objects[{i}]", palm_h)
        k1, k2, th, _ = cylinder_contact(o.x, o.y, o.diameter / 2, design.l1)
        if not (0 < k1 < design.l1 and 0 < k2 <= design.l2) or not in_arcs(th, design.allowed_arcs()):
            raise InputError(f"objects[{i}]", f"diameter {o.diameter * 1e3:g} mm at ({o.x * 1e3:g}, {o.y * 1e3:g}) mm",
                             f"cannot be wrapped by this finger (k1 = {k1 * 1e3:.4g} mm, k2 = {k2 * 1e3:.4g} mm, "
                             f"theta2 = {math.degrees(th):.4g} deg)", "move the object or remove it")
        out.append(o)
    return out


def parse_contacts(root: Section, design: Design) -> list[Contact]:
    """[[contacts]]: contact situations, each checked to lie on the phalanges."""
    items = root.raw("contacts", [])
    if not isinstance(items, list):
        raise InputError("contacts", items, "must be a list of tables", "write each as [[contacts]]")
    out = []
    for i, item in enumerate(items):
        s = Section(item, f"contacts[{i}]")
        c = Contact(s.quantity("k1", "length"), s.quantity("k2", "length"), s.quantity("theta2", "angle"))
        s.done()
        design.finger.check_contact(c.k1, c.k2, f"contacts[{i}]")
        f = design.finger
        if f.limited and not f.theta2_min - 1e-12 <= c.theta2 <= f.theta2_max + 1e-12:
            # as written, not modulo 360 deg: the spring's torque follows the angle itself
            turn = f"; write {math.degrees(c.theta2 - 2 * math.pi * math.floor((c.theta2 - f.theta2_min) / (2 * math.pi))):g}" \
                   " deg (an angle is not taken modulo 360 deg)" if in_arcs(c.theta2, [(f.theta2_min, f.theta2_max)]) else ""
            raise InputError(f"contacts[{i}].theta2", f"{math.degrees(c.theta2):g} deg",
                             f"is outside the joint limits [{math.degrees(f.theta2_min):g}, "
                             f"{math.degrees(f.theta2_max):g}] deg", "move the contact or widen the limits" + turn)
        if not in_arcs(c.theta2, design.allowed_arcs()):
            raise CannotAssemble(f"contacts[{i}].theta2", f"{math.degrees(c.theta2):g} deg",
                                 "is outside where the finger can be",
                                 f"keep theta2 within {describe_arcs(design.allowed_arcs())}")
        out.append(c)
    return out


def parse_box(s: Section, design: Design) -> Box:
    """[kappa_box]: the box of contact situations for κ statistics (default: box (15))."""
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


def load_analysis(path: str | Path) -> FingerFile:
    """Read a finger file (`synth analyze`, `atlas`, `export`, `simulate`, `robust`); InputError names any bad field."""
    return finger_from(read_toml(path))


def finger_from(root: Section) -> FingerFile:
    """A finger file's tables (`synth.files.toml.parse_toml`), 2-phalanx or indexed, as a FingerFile;
    InputError names any bad field."""
    wrong_kind(root, "finger")
    # counted before any is read: each costs a closing sequence, a clearance check and a drawing
    check_contacts(sum(len(v) for k in ("contacts", "objects") if isinstance(v := root.data.get(k), list)),
                   "contacts" if not isinstance(root.data.get("objects"), list) else "contacts and objects")
    with units.lengths_read() as lengths:
        try:
            inp = _indexed(root) if is_indexed(root) else _analysis(root)
        except InputError:  # a unit slip explains most later errors: report it first
            units.check_scale(lengths)
            raise
    units.check_scale(lengths)
    return inp


def wrong_kind(root: Section, expected: str) -> None:
    """One line for a file of the other kind: a requirements file given to analyze, or the reverse."""
    req = root.has("parameters") or root.has("targets")
    fin = root.has("contacts") or root.has("objects") or (isinstance(root.data.get("finger"), dict) and
                                                          ("proximal_length" in root.data["finger"] or
                                                           "lengths" in root.data["finger"]))
    if expected == "finger" and req and not fin:
        raise InputError("FILE", root.source, "is a requirements file ([parameters], [[targets]])",
                         "use synth design on it; analyze, atlas, export, robust and simulate take a finger file")
    if expected == "requirements" and fin and not req:
        raise InputError("FILE", root.source, "is a finger file (a finished design)",
                         "use synth analyze (or atlas, export, simulate, robust) on it; synth design and synth pareto "
                         "take a requirements file")


def _analysis(root: Section) -> FingerFile:
    design = parse_design(root)
    contacts = parse_contacts(root, design)
    bs = root.section("kappa_box", None)
    box, tol = default_box(design), 0.1  # None where box (15) lies where this linkage cannot close
    if bs is not None:
        box = parse_box(bs, design)
        tol = bs.number("tolerance", 0.1, 1e-6, 10.0)
        bs.done()
    res = _resolution(root.section("mu_star", None))
    palm = parse_palm(root.section("palm", None))
    objects = parse_objects(root, design, palm)
    for o in objects:  # each object adds the contact situation that wraps it
        k1, k2, th, _ = cylinder_contact(o.x, o.y, o.diameter / 2, design.l1)
        contacts.append(Contact(float(k1), float(k2), float(th)))
    tolerances = parse_tolerances(root.section("tolerances", None), design.transmission.kind,
                                  lambda n: BY_NAME[n].get(design))
    workshop = parse_build(root.section("build", None))
    name = take_name(root)
    root.done()
    return FingerFile(design, contacts, box, tol, res, objects, palm, tolerances, workshop, name)


def parse_build(s: Section | None) -> Workshop:
    """A finger file's [build]: the workshop data of its parts."""
    w = take_workshop(s)
    if s is not None:
        s.done()
    return w


def _resolution(ms: Section | None) -> int:
    """[mu_star] resolution: k2 cells of the grasp-state picture."""
    if ms is None:
        return DEFAULT_RESOLUTION
    res = ms.integer("resolution", DEFAULT_RESOLUTION, 8, 2000)
    ms.done()
    return res


_FORMAT = {"length": lambda x: f'"{x * 1e3:.12g} mm"', "angle": lambda x: f'"{math.degrees(x):.12g} deg"',
           "stiffness": lambda x: f'"{x * 1e3:.12g} N*mm/rad"', "torque": lambda x: f'"{x:.12g} N*m"'}


def finger_toml(d: Design, contacts=(), objects=(), palm: float | None = None, box: Box | None = None,
                tolerance: float = 0.1, resolution: int = DEFAULT_RESOLUTION, tolerances=(),
                workshop: Workshop | None = None, name: str | None = None) -> str:
    """A finger file of `d`, its ``name`` first when given, with its ``[[contacts]]`` (objects with k1, k2, theta2), ``[[objects]]``
    cylinders and ``[palm]``, which `load_analysis` reads back into the same design; a ``[kappa_box]``
    when ``box`` is given, ``[mu_star]`` when ``resolution`` is not the default, the ``[tolerances]`` and the
    ``[build]`` workshop data when it is not the default."""
    if d.n > 2:
        return _named(name) + indexed_toml(d, contacts, objects, palm, box, tolerance, resolution, tolerances,
                                           workshop)
    f = d.finger
    written = [p for p in PARAMETERS if p.file_key and p.applies_to(d.transmission.kind)]

    def table(part):
        return [f"{p.file_key} = {_FORMAT[p.kind](p.get(d))}" for p in written if p.part == part]

    lines = ["[finger]", *table("finger")]
    if f.limited:
        lines += [f"theta2_min = {_FORMAT['angle'](f.theta2_min)}", f"theta2_max = {_FORMAT['angle'](f.theta2_max)}"]
    lines += ["", "[transmission]", f'type = "{d.transmission.kind}"', *table("transmission")]
    if d.transmission.kind == "linkage":
        lines.append(f'assembly_mode = "{d.transmission.mode}"')
    lines += ["", "[spring]", *table("spring"), "", "[actuation]", *table(None), ""]
    for c in contacts:
        lines += ["[[contacts]]", f"k1 = {_FORMAT['length'](c.k1)}", f"k2 = {_FORMAT['length'](c.k2)}",
                  f"theta2 = {_FORMAT['angle'](c.theta2)}", ""]
    if box is not None:
        pair = lambda r, kind: f"[{_FORMAT[kind](r[0])}, {_FORMAT[kind](r[1])}]"  # noqa: E731
        lines += ["[kappa_box]", f"k1 = {pair(box.k1, 'length')}", f"k2 = {pair(box.k2, 'length')}",
                  f"theta2 = {pair(box.theta2, 'angle')}", f"points = {box.n}", f"tolerance = {tolerance!r}", ""]
    if resolution != DEFAULT_RESOLUTION:
        lines += ["[mu_star]", f"resolution = {resolution}", ""]
    if tolerances:
        lines.append("[tolerances]")
        for t in tolerances:
            band = f'"{100 * t.band:.12g} %"' if t.relative else _FORMAT[BY_NAME[t.name].kind](t.band)
            lines.append(f"{t.name} = " + (band if t.distribution == "uniform"
                                          else f'{{ band = {band}, distribution = "{t.distribution}" }}'))
        lines.append("")
    lines += workshop_toml(workshop or Workshop())
    return _named(name) + "\n".join(lines) + cylinder_toml(objects, palm)


def _named(name: str | None) -> str:
    return f"name = {json.dumps(name, ensure_ascii=False)}\n\n" if name else ""


# -- n phalanges: the indexed format ------------------------------------------------------------------
def is_indexed(root: Section) -> bool:
    """Whether a finger file lists its phalanges ([finger] lengths), or has a key like it (a typo the indexed reader
    then names) and no proximal_length."""
    f = root.data.get("finger")
    if not isinstance(f, dict):
        return False
    if "lengths" in f:
        return True
    pair = ("proximal_length", "distal_length", "theta2_min", "theta2_max")
    if any(difflib.get_close_matches(k, pair, n=1, cutoff=0.8) for k in f):  # the paper's names, or a typo of one
        return False
    return bool(difflib.get_close_matches("lengths", list(f), n=1))


def parse_indexed_design(root: Section) -> Design:
    """[finger] lengths, limits; [transmission] pulley_radii or [[transmission.stages]]; [springs]; [actuation]."""
    f = root.section("finger")
    L = indexed.quantities(f, "lengths", "length")
    n = len(L)
    if n < 2:
        raise InputError("finger.lengths", f.data["lengths"], f"gives {n} phalanx", "give at least 2 lengths")
    check_phalanges(n, "finger.lengths")
    finger = indexed.finger_of(L, indexed.ranges(f, "limits", "angle", indexed.joints(n), per=indexed.JOINTS))
    f.done()
    t = root.section("transmission")
    kind = t.choice("type", ("tendon", "linkage"))
    if kind == "tendon":
        trans = Tendon(radii=tuple(indexed.quantities(t, "pulley_radii", "length", n, per="joint (1..n)")))
    else:
        stages = []
        for s in indexed.stage_sections(t.raw("stages"), n):
            stages.append(FourBar(s.quantity("crank_length", "length"), s.quantity("coupler_length", "length"),
                                  s.quantity("output_length", "length"), s.quantity("output_angle", "angle"),
                                  s.choice("assembly_mode", ("left", "right"))))
            s.done()
        trans = Linkage(stages=stages)
    t.done()
    sp = root.section("springs", None)
    spring = Spring()
    if sp is not None:
        spring = indexed.spring_of(indexed.quantities(sp, "stiffness", "stiffness", indexed.joints(n), None,
                                                      indexed.JOINTS),
                                   indexed.quantities(sp, "neutral_angle", "angle", indexed.joints(n), None,
                                                      indexed.JOINTS), n, "springs.")
        sp.done()
    return Design(finger, trans, spring, parse_actuation(root, L[0]))


def _indexed(root: Section) -> FingerFile:
    design = parse_indexed_design(root)
    cylinders: list = []
    contacts = indexed.situations(root, "contacts", design, cylinders)
    b = root.section("kappa_box", None)
    box, tol = default_box(design), 0.1
    if b is not None:
        box = _indexed_box(b, design, box)
        tol = b.number("tolerance", 0.1, 1e-6, 10.0)
        b.done()
    res = _resolution(root.section("mu_star", None))
    palm = parse_palm(root.section("palm", None))
    tols = _indexed_tolerances(root.section("tolerances", None), design)
    workshop = parse_build(root.section("build", None))
    name = take_name(root)
    root.done()
    return FingerFile(design, contacts, box, tol, res, cylinders, palm, tols, workshop, name)


def _indexed_box(b: Section, design: Design, paper: Box) -> Box:
    """[kappa_box] of an n-phalanx file: k (a range per phalanx), theta (per joint 2..n, or n with joint 1 first),
    points per axis."""
    n = design.n
    th = indexed.ranges(b, "theta", "angle", indexed.joints(n), per=indexed.JOINTS)
    t1 = paper.theta1
    if th is not None and len(th) == n:
        t1, th = th[0], th[1:]
    box = Box(k=tuple(indexed.ranges(b, "k", "length", n, per="phalanx") or paper.k), theta=tuple(th or paper.theta),
              points=b.integer("points", paper.points, 2, 401), theta1=t1 if design.spring.at_base else None)
    if any(r is None for r in box.k + box.theta) or (design.spring.at_base and box.theta1 is None):
        raise InputError("kappa_box", b.data, "has an empty range", "give a [min, max] pair for every axis")
    for i, (lo, hi) in enumerate(box.k):
        if lo <= 0 or hi > design.finger.lengths[i] * (1 + 1e-12):
            raise InputError(f"kappa_box.k[{i}]", [lo, hi], f"must lie on phalanx {i + 1}: 0 < k <= "
                             f"{units.fmt(design.finger.lengths[i], 'length')}", "narrow the range")
    return box


# [tolerances] keys of an n-phalanx file: a band for every entry, or a list of bands, one per entry
TOLERANCE_KEYS = {"lengths": "length", "pulley_radii": "length", "spring_stiffness": "stiffness",
                  **{k: "angle" if k == "output_angle" else "length" for k in STAGE_KEYS}}


def _entry_names(design: Design, key: str) -> list[str]:
    """The parameter names of a [tolerances] key's entries (``lengths[0]``, ``stages[1].crank_length``, …); [] where
    the design has none (a tendon's stages)."""
    n, kind = design.n, design.transmission.kind
    if key in STAGE_KEYS:
        names = [f"stages[{i}].{key}" for i in range(n - 1)]
    else:
        count = {"lengths": n, "pulley_radii": n, "spring_stiffness": n - 1}[key]
        names = [f"{key}[{i}]" for i in range(count)]
    return [m for m in names if lookup(m, n, kind) is not None]


def _indexed_tolerances(s: Section | None, design: Design) -> list[Tolerance]:
    """[tolerances] KEY = a band for every entry, or a list of bands, one per entry (KEY: lengths, pulley_radii,
    spring_stiffness (joints 2..n), crank_length, coupler_length, output_length, output_angle (per stage)); a band
    as for 2 phalanges ("0.1 mm", "10 %", { band, distribution }); "0" for none."""
    if s is None:
        return []
    out = []
    for key in list(s.data):
        where = f"tolerances.{key}"
        names = _entry_names(design, key) if key in TOLERANCE_KEYS else []
        if not names:
            known = [k for k in TOLERANCE_KEYS if _entry_names(design, k)]
            near = difflib.get_close_matches(key, known, n=1)
            raise InputError(where, s.data[key], f"is not a toleranced value of this {design.transmission.kind} "
                             "finger", f"did you mean {near[0]!r}?" if near else "use one of " + ", ".join(known))
        raw = s.raw(key)
        bands = raw if isinstance(raw, list) else [raw] * len(names)
        if len(bands) != len(names):
            raise InputError(where, raw, f"has {len(bands)} bands for {len(names)} values",
                             f"give one band for all, or {len(names)}, one per entry")
        for i, (b, name) in enumerate(zip(bands, names)):
            if b is None or b == "0" or (isinstance(b, str) and not b.strip()):
                continue  # no tolerance on this entry
            x = lookup(name, design.n, design.transmission.kind).get(design)
            out.append(parse_band(b, name, TOLERANCE_KEYS[key], f"{where}[{i}]" if isinstance(raw, list) else where,
                                  x if x > 0 else None))
    s.done()
    return out


def indexed_toml(design: Design, contacts=(), objects=(), palm: float | None = None, box: Box | None = None,
                 tolerance: float = 0.1, resolution: int = DEFAULT_RESOLUTION, tolerances=(),
                 workshop: Workshop | None = None) -> str:
    """An n-phalanx finger file of ``design`` with its ``[[contacts]]`` in order (a `Contact`, or a
    `Cylinder` it wraps), then a ``[[contacts]]`` cylinder for each of ``objects``, which
    `load_analysis` reads back into the same design (θ1 written only where a spring at joint 1 needs it); the
    ``[palm]``, a ``[kappa_box]`` when ``box`` is given, ``[mu_star]`` when ``resolution`` is not the default, and
    the ``[tolerances]`` (one list of bands per key, "0" for an entry without)."""
    def q(kind, xs):
        return "[" + ", ".join(_FORMAT[kind](x) for x in xs) + "]"

    f, sp, tr = design.finger, design.spring, design.transmission
    lines = ["[finger]", f"lengths = {q('length', f.lengths)}"]
    lims = ([f.base_limits] if f.base_limits is not None else []) + list(f.limits)
    if any(x is not None for x in lims):
        lines.append("limits = [" + ", ".join("[]" if x is None else q("angle", x) for x in lims) + "]")
    lines += ["", "[transmission]", f'type = "{tr.kind}"']
    if tr.kind == "tendon":
        lines.append(f"pulley_radii = {q('length', tr.radii)}")
    else:
        for s in tr.stages:
            lines += ["", "[[transmission.stages]]", f"crank_length = {_FORMAT['length'](s.a)}",
                      f"coupler_length = {_FORMAT['length'](s.b)}", f"output_length = {_FORMAT['length'](s.c)}",
                      f"output_angle = {_FORMAT['angle'](s.psi)}", f'assembly_mode = "{s.mode}"']
    base = sp.at_base or f.base_limits is not None
    if any(sp.stiffness) or sp.at_base:
        ks = ([sp.base_stiffness] if base else []) + list(sp.stiffness)
        t0 = ([sp.base_neutral_angle] if base else []) + list(sp.neutral_angle)
        lines += ["", "[springs]", f"stiffness = {q('stiffness', ks)}", f"neutral_angle = {q('angle', t0)}"]
    lines += ["", "[actuation]", f"torque = {_FORMAT['torque'](design.torque)}"]
    if palm is not None:
        lines += ["", "[palm]", f"height = {_FORMAT['length'](palm)}"]
    for c in [*contacts, *objects]:
        if isinstance(c, Cylinder):
            lines += ["", "[[contacts]]", f"diameter = {_FORMAT['length'](c.diameter)}",
                      f"center = [{_FORMAT['length'](c.x)}, {_FORMAT['length'](c.y)}]"]
        else:
            lines += ["", "[[contacts]]", f"k = {q('length', c.k)}",
                      f"theta = {q('angle', c.theta if sp.at_base else c.theta[1:])}"]
    if box is not None:
        pairs = lambda kind, rs: "[" + ", ".join(q(kind, r) for r in rs) + "]"  # noqa: E731
        th = ((box.theta1,) if box.theta1 is not None else ()) + tuple(box.theta)
        lines += ["", "[kappa_box]", f"k = {pairs('length', box.k)}", f"theta = {pairs('angle', th)}",
                  f"points = {box.points}", f"tolerance = {tolerance!r}"]
    if resolution != DEFAULT_RESOLUTION:
        lines += ["", "[mu_star]", f"resolution = {resolution}"]
    bands = {t.name: t for t in tolerances}
    keys = [(key, _entry_names(design, key)) for key in TOLERANCE_KEYS]
    rows = [(key, [_band(bands[m], TOLERANCE_KEYS[key]) if m in bands else '"0"' for m in names]) for key, names in keys
            if any(m in bands for m in names)]
    if rows:
        lines += ["", "[tolerances]", *(f"{key} = [{', '.join(b)}]" for key, b in rows)]
    if workshop is not None and not workshop.is_default():
        lines += ["", *workshop_toml(workshop)[:-1]]
    return "\n".join(lines) + "\n"


def _band(t: Tolerance, kind: str) -> str:
    """One [tolerances] band of a ``kind`` quantity as an n-phalanx file writes it: "0.1 mm", "2 %" or
    { band = ..., distribution = "normal" }."""
    band = f'"{100 * t.band:.12g} %"' if t.relative else _FORMAT[kind](t.band)
    return band if t.distribution == "uniform" else f'{{ band = {band}, distribution = "{t.distribution}" }}'
