"""Reading finger files (TOML, quantities as unit strings) into SI objects, and writing them back.

Every error names the field as the user wrote it, the value, and the fix (exit code 2).
"""
from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import units
from .criteria.isotropy import Box
from .criteria.stability import DEFAULT_RESOLUTION
from .design import Design, Spring
from .errors import CannotAssemble, InputError
from .files import read_text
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
    text = read_text(path)
    try:
        return Section(tomllib.loads(text), "")
    except tomllib.TOMLDecodeError as e:
        raise InputError("FILE", str(path), f"is not valid TOML ({e})", "fix the syntax") from None
    except RecursionError:
        raise InputError("FILE", str(path), "nests arrays or tables too deeply to read", "flatten it") from None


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
    if bs is None and not in_arcs(box.axes()[2], design.transmission.arcs(design.l1)).all():
        box = None  # the default box (15) lies where this linkage cannot close: no κ statistics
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


# -- requirement files (synth design) -------------------------------------------------------------
_FREE_DEFAULTS = {"length": (1e-3, 0.5), "ratio": (0.01, 5.0), "angle": (-math.pi, math.pi),
                  "stiffness": (0.0, 10.0), "torque": (1e-3, 100.0)}
_EXAMPLE = {"length": '"50 mm"', "ratio": "0.3", "angle": '"90 deg"', "stiffness": '"10 N*mm/rad"',
            "torque": '"0.2 N*m"'}


def _value(v, kind: str, field: str) -> float:
    if kind == "ratio":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(field, v, "must be a plain finite number (a ratio has no unit)", "write it like 0.3")
        return float(v)
    return units.parse(v, kind, field)


def _check_sign(kind: str, x: float, field: str, raw) -> None:
    if kind in ("length", "ratio", "torque") and x <= 0:
        raise InputError(field, raw, "must be > 0", f"give a positive value like {_EXAMPLE[kind]}")
    if kind == "stiffness" and x < 0:
        raise InputError(field, raw, "must be >= 0", "a spring stiffness cannot be negative")


def parse_catalogue_spec(s: "Section", kind: str, field: str, base: Path | None):
    """{catalogue = "name or path", min = ..., max = ...}: the catalogue's parts within the bounds."""
    from . import catalogues
    from .problem import FromCatalogue

    ref = s.raw("catalogue")
    lo, hi = s.raw("min", None), s.raw("max", None)
    s.done()
    cat = catalogues.load(ref, base)
    col = cat.column("stiffness" if kind == "stiffness" else kind)
    vals = cat.columns[col]
    keep = np.ones(len(vals), bool)
    if lo is not None:
        keep &= vals >= _value(lo, kind, f"{field}.min") * (1 - 1e-12)
    if hi is not None:
        keep &= vals <= _value(hi, kind, f"{field}.max") * (1 + 1e-12)
    if not keep.any():
        from .errors import CatalogueError

        raise CatalogueError(f"{field}", ref, f"has no part within [{lo}, {hi}] (its parts span "
                             f"{vals.min():.4g} .. {vals.max():.4g} SI)", "widen the bounds or use another catalogue")
    sub = cat.subset(keep)
    limit = tuple(sub.columns["max_deflection"]) if "max_deflection" in sub.columns else None
    return FromCatalogue(cat.name, sub.parts, tuple(float(v) for v in sub.columns[col]), limit)


def parse_step_spec(s: "Section", kind: str, field: str):
    """{min = ..., max = ..., step = ...}: a discrete parameter, e.g. psi in whole degrees."""
    from .problem import FromCatalogue

    lo = _value(s.raw("min"), kind, f"{field}.min")
    hi = _value(s.raw("max"), kind, f"{field}.max")
    step = _value(s.raw("step"), kind, f"{field}.step")
    s.done()
    _check_sign(kind, lo, f"{field}.min", s.data["min"])
    if step <= 0 or lo >= hi:
        raise InputError(f"{field}.step", s.data["step"], "needs step > 0 and min < max", "e.g. step = \"1 deg\"")
    n = int(math.floor((hi - lo) / step + 1e-9)) + 1
    if n > 100000:
        raise InputError(f"{field}.step", s.data["step"], f"gives {n} values", "use a coarser step")
    vals = tuple(float(lo + i * step) for i in range(n))
    label = (lambda v: f"{math.degrees(v):.6g} deg") if kind == "angle" else (lambda v: f"{v:.6g}")
    return FromCatalogue(f"step {s.data['step']}", tuple(label(v) for v in vals), vals)


def parse_spec(raw, kind: str, field: str, base: Path | None = None):
    from .problem import Fixed, Free, Tie

    if isinstance(raw, str) and raw.strip() == "free":
        lo, hi = _FREE_DEFAULTS[kind]
        return Free(lo, hi)
    if not isinstance(raw, dict):
        x = _value(raw, kind, field)
        _check_sign(kind, x, field, raw)
        return Fixed(x)
    s = Section(raw, field)
    if s.has("catalogue"):
        return parse_catalogue_spec(s, kind, field, base)
    if s.has("step"):
        return parse_step_spec(s, kind, field)
    if s.has("same_as"):
        other = s.raw("same_as")
        if not isinstance(other, str):
            raise InputError(f"{field}.same_as", other, "must name another parameter", 'write it like same_as = "crank_length"')
        times = s.number("times", 1.0, 1e-9, 1e9)
        s.done()
        return Tie(other, times)
    lo_d, hi_d = _FREE_DEFAULTS[kind]
    lo = s.raw("min", None)
    hi = s.raw("max", None)
    st = s.raw("start", None)
    s.done()
    lo = lo_d if lo is None else _value(lo, kind, f"{field}.min")
    hi = hi_d if hi is None else _value(hi, kind, f"{field}.max")
    _check_sign(kind, lo, f"{field}.min", raw.get("min", lo))
    if lo >= hi:
        raise InputError(f"{field}.min", raw.get("min", lo), f"is not below {field}.max = {raw.get('max', hi)}",
                         "give min < max (or a single value to fix it)")
    start = None if st is None else _value(st, kind, f"{field}.start")
    if start is not None and not lo <= start <= hi:
        raise InputError(f"{field}.start", st, "is outside [min, max]", "start within the bounds")
    return Free(lo, hi, start)


def load_requirements(path: str | Path):
    from .finger import cylinder_contact
    from .problem import (LINKAGE, PARAMS, TENDON, ContactTarget, CylinderTarget, Fixed, Free, FromCatalogue,
                          Requirements, Tie)

    root = read_toml(path)
    tr = root.section("transmission")
    kind = tr.choice("type", ("tendon", "linkage"))
    mode = tr.choice("assembly_mode", ("left", "right"), "left") if kind == "linkage" else "left"
    tr.done()
    allowed = TENDON if kind == "tendon" else LINKAGE
    ps = root.section("parameters")
    params: dict = {}
    for name in list(ps.data):
        if name not in PARAMS:
            near = difflib.get_close_matches(name, list(PARAMS), n=1)
            raise InputError(f"parameters.{name}", ps.data[name], "is not a known parameter",
                             f"did you mean {near[0]!r}?" if near else "see the README for the parameter names")
        if name not in allowed:
            raise InputError(f"parameters.{name}", ps.data[name], f"is not a parameter of a {kind} finger",
                             f"remove it, or use type = \"{'linkage' if kind == 'tendon' else 'tendon'}\"")
        params[name] = parse_spec(ps.raw(name), PARAMS[name][1], f"parameters.{name}", Path(path).parent)
    ps.done()
    for name in ("proximal_length", "distal_length") + (() if kind == "tendon" else
                                                        ("crank_length", "coupler_length", "output_length",
                                                         "output_angle")):
        if name not in params:
            raise InputError(f"parameters.{name}", None, "is missing", f"give a value like {_EXAMPLE[PARAMS[name][1]]}"
                             " or {min = ..., max = ...}")
    if kind == "tendon":
        if "pulley_ratio" in params and "distal_pulley_radius" in params:
            raise InputError("parameters.distal_pulley_radius", ps.data["distal_pulley_radius"],
                             "contradicts parameters.pulley_ratio (r2 = ratio × r1)", "give one of the two")
        params.setdefault("proximal_pulley_radius", Fixed(0.01))
        if "pulley_ratio" in params and isinstance(params.get("proximal_pulley_radius"), FromCatalogue):
            raise InputError("parameters.pulley_ratio", ps.data["pulley_ratio"],
                             "cannot be combined with pulleys from a catalogue",
                             "give distal_pulley_radius = { catalogue = ... } instead")
        if "distal_pulley_radius" not in params:
            params.setdefault("pulley_ratio", Free(0.01, 0.99))
    params.setdefault("spring_stiffness", Fixed(0.0))
    params.setdefault("spring_neutral_angle", Fixed(0.0))
    params.setdefault("actuation_torque", Fixed(1.0))
    for name, s in params.items():
        if isinstance(s, Tie):
            o = params.get(s.other)
            if s.other not in params or s.other == name or isinstance(o, Tie):
                raise InputError(f"parameters.{name}.same_as", s.other, "must name another parameter that is not tied",
                                 f"use one of {', '.join(n for n in params if n != name)}")
            if PARAMS[s.other][1] != PARAMS[name][1]:
                raise InputError(f"parameters.{name}.same_as", s.other, "is a different kind of quantity",
                                 "tie lengths to lengths, angles to angles")

    fs = root.section("finger", None)
    limits = None
    if fs is not None:
        lo, hi = fs.quantity("theta2_min", "angle", None), fs.quantity("theta2_max", "angle", None)
        fs.done()
        Finger(1.0, 1.0, lo, hi)  # checks both-or-neither, order, span
        limits = None if lo is None else (lo, hi)

    def bound(name, side):
        s = params[name]
        if isinstance(s, Fixed):
            return s.value
        if isinstance(s, Tie):
            return bound(s.other, side) * s.times
        return s.lo if side == "lo" else s.hi

    sp = params.get("spring_stiffness")
    if isinstance(sp, FromCatalogue) and sp.limit is not None:
        th0 = params["spring_neutral_angle"]
        if not isinstance(th0, Fixed):
            raise InputError("parameters.spring_neutral_angle", ps.data.get("spring_neutral_angle"),
                             "must be fixed when the spring comes from a catalogue",
                             "give one value (the catalogue's max deflection is checked against it)")
        lo_, hi_ = limits or (-math.pi, math.pi)
        need = max(abs(lo_ - th0.value), abs(hi_ - th0.value))
        ok = [i for i, lim in enumerate(sp.limit) if lim >= need]
        if not ok:
            from .errors import CatalogueError

            raise CatalogueError("parameters.spring_stiffness", sp.name,
                                 f"has no spring that deflects {math.degrees(need):.4g} deg (the range of motion)",
                                 "narrow the joint limits or add springs")
        params["spring_stiffness"] = FromCatalogue(sp.name, tuple(sp.parts[i] for i in ok),
                                                   tuple(sp.values[i] for i in ok), tuple(sp.limit[i] for i in ok))

    palm = root.section("palm", None)
    palm_h = None
    if palm is not None:
        palm_h = palm.quantity("height", "length", 0.0) if palm.has("height") else 0.0
        palm.done()

    targets = []
    items = root.raw("targets", [])
    if not isinstance(items, list):
        raise InputError("targets", items, "must be a list of tables", "write each as [[targets]]")
    for i, item in enumerate(items):
        s = Section(item, f"targets[{i}]")
        where = f"targets[{i}]"
        if s.has("diameter"):
            dia = s.quantity("diameter", "length")
            c = s.raw("center")
            if not (isinstance(c, list) and len(c) == 2):
                raise InputError(f"{where}.center", c, "must be a pair [x, y]", 'write it like ["30 mm", "40 mm"]')
            cx, cy = (units.parse(v, "length", f"{where}.center") for v in c)
            s.done()
            if dia <= 0:
                raise InputError(f"{where}.diameter", item["diameter"], "must be > 0")
            rho = dia / 2
            if math.hypot(cx, cy) <= rho:
                raise InputError(f"{where}.center", c, "puts the finger's base O inside the object",
                                 "move the object away from the base")
            if palm_h is not None and cy - rho < palm_h - 1e-12:
                raise InputError(f"{where}.center", c, f"puts the object {1e3 * (palm_h - cy + rho):.3g} mm into the palm",
                                 "raise the object above the palm line")
            k1 = math.sqrt(cx * cx + cy * cy - rho * rho)
            l1_hi, l2_hi = bound("proximal_length", "hi"), bound("distal_length", "hi")
            if k1 >= l1_hi:
                raise InputError(f"{where}", f"diameter {dia * 1e3:g} mm at ({cx * 1e3:g}, {cy * 1e3:g}) mm",
                                 f"cannot be touched by both phalanges: the proximal phalanx would touch it at "
                                 f"{k1 * 1e3:.4g} mm from O, beyond l1 = {l1_hi * 1e3:g} mm",
                                 "move it closer to the base or allow a longer proximal phalanx")
            l1_lo = bound("proximal_length", "lo")
            k2_min = l1_lo - k1
            if k2_min > l2_hi:
                raise InputError(f"{where}", f"diameter {dia * 1e3:g} mm at ({cx * 1e3:g}, {cy * 1e3:g}) mm",
                                 f"cannot be touched by both phalanges: the distal phalanx would touch it at "
                                 f"{k2_min * 1e3:.4g} mm from O1, beyond l2 = {l2_hi * 1e3:g} mm",
                                 "use a larger object, or allow a longer distal phalanx")
            if isinstance(params["proximal_length"], Fixed) and limits is not None:
                th = cylinder_contact(cx, cy, rho, l1_lo)[2]
                if not limits[0] <= th <= limits[1]:
                    raise InputError(f"{where}", f"diameter {dia * 1e3:g} mm",
                                     f"needs theta2 = {math.degrees(th):.4g} deg, outside the joint limits",
                                     "widen finger.theta2_min/theta2_max or change the object")
            targets.append(CylinderTarget(dia, cx, cy))
        else:
            t = ContactTarget(s.quantity("k1", "length"), s.quantity("k2", "length"), s.quantity("theta2", "angle"))
            s.done()
            for nm, k, l in (("k1", t.k1, bound("proximal_length", "hi")), ("k2", t.k2, bound("distal_length", "hi"))):
                if not 0 < k <= l:
                    raise InputError(f"{where}.{nm}", f"{k * 1e3:g} mm", f"is off its phalanx (0 < {nm} <= {l * 1e3:g} mm)",
                                     "move the contact onto the phalanx")
            if limits is not None and not limits[0] <= t.theta2 <= limits[1]:
                raise InputError(f"{where}.theta2", f"{math.degrees(t.theta2):g} deg", "is outside the joint limits",
                                 "widen finger.theta2_min/theta2_max")
            targets.append(t)

    fo = root.section("forces", None)
    fmin = fmax = None
    if fo is not None:
        fmin, fmax = fo.quantity("min", "force", None), fo.quantity("max", "force", None)
        fo.done()
        if fmin is not None and fmin < 0:
            raise InputError("forces.min", fo.data["min"], "must be >= 0", "a contact force pushes; give >= 0 N")
        if fmin is not None and fmax is not None and fmin >= fmax:
            raise InputError("forces.min", fo.data["min"], f"is not below forces.max = {fo.data['max']}",
                             "give min < max")
    st = root.section("stability", None)
    cef, mmu = False, None
    if st is not None:
        cef = st.raw("closing_ejection_free", False)
        if not isinstance(cef, bool):
            raise InputError("stability.closing_ejection_free", cef, "must be true or false")
        mmu = st.raw("min_mu_star", None)
        if mmu is not None:
            mmu = st.number("min_mu_star", 0.5, 1e-6, 1.0)
        st.done()
    ob = root.section("objective", None)
    obj, norm = "isotropy", "max"
    if ob is not None:
        obj = ob.choice("type", ("isotropy", "best_isotropy", "max_mu_star"), "isotropy")
        norm = ob.choice("norm", ("max", "sum_squares"), "max")
        ob.done()
    if not targets and obj != "max_mu_star":
        raise InputError("targets", None, f"objective {obj!r} needs at least one target", "add a [[targets]] table")
    so = root.section("solver", None)
    starts, grid = 8, 61
    if so is not None:
        starts = so.integer("starts", 8, 1, 100)
        grid = so.integer("grid", 61, 5, 2001)
        so.done()
    root.done()
    return Requirements(kind, params, tuple(targets), assembly_mode=mode, theta2_limits=limits, force_min=fmin,
                        force_max=fmax, closing_ejection_free=cef, min_mu_star=mmu, objective=obj, norm=norm,
                        starts=starts, grid=grid)
