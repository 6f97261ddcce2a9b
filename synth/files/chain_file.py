"""Finger files of n ≥ 2 phalanges (README "Fingers of n phalanges"): [finger] lengths = [...] instead of
proximal_length / distal_length. Every error names the field, the value and the fix (exit code 2)."""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from ..analysis.chain import ChainBox
from ..model import units
from ..model.chain import Chain, ChainDesign, ChainLinkage, ChainSprings, ChainTendon, cylinder_situation
from ..model.errors import CannotAssemble, InputError
from ..model.finger import in_arcs
from ..model.transmissions import Linkage
from .finger_file import parse_actuation
from .objects import parse_cylinder
from .toml import _MISSING, Section, read_toml


def is_chain(root: Section) -> bool:
    """Whether a finger file describes n phalanges: [finger] lengths, or a key like it (a typo the n-phalanx reader
    then names) and no proximal_length."""
    f = root.data.get("finger")
    return isinstance(f, dict) and ("lengths" in f or ("proximal_length" not in f and
                                                       bool(difflib.get_close_matches("lengths", list(f), n=1))))


JOINTS = "joint 2..n (or n values: joint 1 first)"


def _counts(n) -> tuple[int, ...]:
    """The allowed list lengths: n, or (n − 1, n) for a per-joint list that may include joint 1."""
    return n if isinstance(n, tuple) else (n,)


def _joints(n: int) -> tuple[int, int]:
    return (n - 1, n)


def _list(s: Section, key: str, kind: str, n=None, default=_MISSING, per: str = "joint 2..n") -> list:
    """`key` as a list of quantities of `kind` (n of them, or any count in the tuple n, one ``per`` item), in SI;
    InputError if it is missing and there is no default."""
    v = s.raw(key, default)
    if v is default:
        return v
    where = f"{s.path}.{key}"
    if not isinstance(v, list):
        raise InputError(where, v, "must be a list", f'write it as [{", ".join([units.EXAMPLE[kind]] * 2)}, ...]')
    if n is not None and len(v) not in _counts(n):
        want = " or ".join(str(x) for x in _counts(n))
        raise InputError(where, v, f"has {len(v)} values, not {want}", f"give {want}, one per {per}")
    return [units.parse(x, kind, f"{where}[{i}]") for i, x in enumerate(v)]


def _ranges(s: Section, key: str, kind: str, n, default=None, per: str = "joint 2..n"):
    v = s.raw(key, default)
    if v is default:
        return v
    where = f"{s.path}.{key}"
    if not isinstance(v, list) or len(v) not in _counts(n):
        want = " or ".join(str(x) for x in _counts(n))
        raise InputError(where, v, f"must be a list of {want} [min, max] pairs", f"one pair per {per}")
    out = []
    for i, pair in enumerate(v):
        if pair is None or (isinstance(pair, list) and not pair):
            out.append(None)
            continue
        if not isinstance(pair, list) or len(pair) != 2:
            raise InputError(f"{where}[{i}]", pair, "must be a [min, max] pair", f"like [{units.EXAMPLE[kind]}, ...]")
        lo, hi = (units.parse(x, kind, f"{where}[{i}]") for x in pair)
        if lo >= hi:
            raise InputError(f"{where}[{i}]", pair, "has min >= max", "swap or widen the range")
        out.append((lo, hi))
    return out


@dataclass(frozen=True)
class ChainInput:
    """An n-phalanx finger file read: the design, its contact situations (k (n,) [m], θ (n,) [rad], θ_1 = 0 unless given) and
    the κ box."""

    design: ChainDesign
    contacts: list[tuple[np.ndarray, np.ndarray]]
    box: ChainBox
    cylinders: tuple = ()  # the CylinderTarget of each contact given as a cylinder, in file order
    tolerances: tuple = ()  # synth.synthesis.chain_robust.ChainTolerance of each toleranced value ([tolerances])


def load_chain(path) -> ChainInput:
    """Read an n-phalanx finger file; InputError names any bad field."""
    return chain_from(read_toml(path))


def chain_from(root: Section) -> ChainInput:
    with units.lengths_read() as lengths:
        try:
            inp = _chain(root)
        except InputError:
            units.check_scale(lengths)
            raise
    units.check_scale(lengths)
    return inp


def _chain(root: Section) -> ChainInput:
    f = root.section("finger")
    L = _list(f, "lengths", "length")
    n = len(L)
    if n < 2:
        raise InputError("finger.lengths", f.data["lengths"], f"gives {n} phalanx", "give at least 2 lengths")
    chain = _chain_of(L, _ranges(f, "limits", "angle", _joints(n), per=JOINTS))
    f.done()
    t = root.section("transmission")
    kind = t.choice("type", ("tendon", "linkage"))
    if kind == "tendon":
        trans = ChainTendon(tuple(_list(t, "pulley_radii", "length", n, per="joint (1..n)")))
    else:
        stages = []
        for s in _stage_sections(t.raw("stages"), n):
            stages.append(Linkage(s.quantity("crank_length", "length"), s.quantity("coupler_length", "length"),
                                  s.quantity("output_length", "length"), s.quantity("output_angle", "angle"),
                                  s.choice("assembly_mode", ("left", "right"))))
            s.done()
        trans = ChainLinkage(tuple(stages))
    t.done()
    sp = root.section("springs", None)
    springs = None
    if sp is not None:
        springs = _springs_of(_list(sp, "stiffness", "stiffness", _joints(n), None, JOINTS),
                              _list(sp, "neutral_angle", "angle", _joints(n), None, JOINTS), n, "springs.")
        sp.done()
    design = ChainDesign(chain, trans, springs, parse_actuation(root, L[0]))
    cylinders = []
    contacts = _situations(root, "contacts", design, cylinders)
    b = root.section("kappa_box", None)
    box = ChainBox.paper(chain, springs=design.spring)
    if b is not None:
        th = _ranges(b, "theta", "angle", _joints(n), per=JOINTS)
        t1 = box.theta1
        if th is not None and len(th) == n:
            t1, th = th[0], th[1:]
        box = ChainBox(tuple(_ranges(b, "k", "length", n, per="phalanx") or box.k), tuple(th or box.theta),
                       b.integer("points", box.points, 2, 15), t1 if design.spring.at_base else None)
        b.done()
        if any(r is None for r in box.k + box.theta) or (design.spring.at_base and box.theta1 is None):
            raise InputError("kappa_box", b.data, "has an empty range", "give a [min, max] pair for every axis")
        if box.points ** box.axes > 5_000_000:
            raise InputError("kappa_box.points", box.points, f"makes {box.points ** box.axes:.3g} situations on "
                             f"{box.axes} axes", "use fewer points (at most 5e6 situations)")
        for i, (lo, hi) in enumerate(box.k):
            if lo <= 0 or hi > chain.lengths[i] * (1 + 1e-12):
                raise InputError(f"kappa_box.k[{i}]", [lo, hi], f"must lie on phalanx {i + 1}: 0 < k <= "
                                 f"{units.fmt(chain.lengths[i], 'length')}", "narrow the range")
    tols = _tolerances(root.section("tolerances", None), design)
    root.done()
    return ChainInput(design, contacts, box, tuple(cylinders), tols)


def _tolerances(s: Section | None, design: ChainDesign) -> tuple:
    """[tolerances] KEY = a band for every entry, or a list of bands, one per entry (KEY: lengths, pulley_radii,
    spring_stiffness (joints 2..n), crank_length, coupler_length, output_length, output_angle (per stage)); a band
    as for 2 phalanges ("0.1 mm", "10 %", { band, distribution })."""
    from ..synthesis.chain_robust import KINDS, ChainTolerance, nominal
    from .finger_file import parse_band

    if s is None:
        return ()
    out = []
    for key in list(s.data):
        where = f"tolerances.{key}"
        vals = nominal(design, key) if key in KINDS else None
        if not vals:
            known = [k for k in KINDS if nominal(design, k)]
            near = difflib.get_close_matches(key, known, n=1)
            raise InputError(where, s.data[key], f"is not a toleranced value of this {design.transmission.kind} "
                             "finger", f"did you mean {near[0]!r}?" if near else "use one of " + ", ".join(known))
        raw = s.raw(key)
        bands = raw if isinstance(raw, list) else [raw] * len(vals)
        if len(bands) != len(vals):
            raise InputError(where, raw, f"has {len(bands)} bands for {len(vals)} values",
                             f"give one band for all, or {len(vals)}, one per entry")
        for i, (b, x) in enumerate(zip(bands, vals)):
            if b is None or b == "0" or (isinstance(b, str) and not b.strip()):
                continue  # no tolerance on this entry
            t = parse_band(b, f"{key}[{i}]", KINDS[key], f"{where}[{i}]" if isinstance(raw, list) else where,
                           x if x > 0 else None)
            out.append(ChainTolerance(key, i, t.band, t.distribution, t.relative))
    s.done()
    return tuple(out)


def _chain_of(L, limits) -> Chain:
    """The Chain from lengths and the limits of joints 2..n (or 1..n)."""
    if limits is None:
        return Chain(tuple(L))
    base = limits[0] if len(limits) == len(L) else None
    return Chain(tuple(L), tuple(limits[-(len(L) - 1):]), base)


def _springs_of(ks, t0, n: int, prefix: str) -> ChainSprings:
    """Springs from stiffness and neutral-angle lists of n − 1 (joints 2..n) or n (joint 1 first) values."""
    m = len(ks if ks is not None else t0 if t0 is not None else [0] * (n - 1))
    ks = [0.0] * m if ks is None else ks
    t0 = [0.0] * m if t0 is None else t0
    if len(ks) != len(t0):
        raise InputError(f"{prefix}neutral_angle", len(t0), f"has {len(t0)} values for {len(ks)} stiffnesses",
                         "give one neutral angle per spring")
    if len(ks) == n:
        return ChainSprings(tuple(ks[1:]), tuple(t0[1:]), ks[0], t0[0])
    return ChainSprings(tuple(ks), tuple(t0))


def _situations(root: Section, key: str, design: ChainDesign, cylinders: list | None = None) -> list:
    """[[contacts]] or [[targets]]: k (one per phalanx) and theta (one per joint 2..n, θ_1 = 0; or n values, θ_1
    first, which a spring at joint 1 needs), or a
    cylinder every phalanx touches (diameter, center = [x, y] in the base frame), as its wrapped situation; each on
    its phalanges, within the joint limits and where every stage closes; each cylinder also goes to ``cylinders``."""
    n, out = design.n, []
    for i, c in enumerate(root.raw(key, [])):
        s = Section(c, f"{key}[{i}]")
        if s.has("diameter"):  # a cylinder every phalanx touches
            o = parse_cylinder(s, f"{key}[{i}]", None)
            k, th = cylinder_situation(design.finger, o.x, o.y, o.diameter / 2, f"{key}[{i}]")
            _check_angles(design, th, f"{key}[{i}].center")
            out.append((k, th))
            if cylinders is not None:
                cylinders.append(o)
            continue
        k = np.array(_list(s, "k", "length", n, per="phalanx"))
        th = _list(s, "theta", "angle", _joints(n), per=JOINTS)
        first = int(len(th) == n - 1)
        if first:
            if design.spring.at_base:
                raise InputError(f"{key}[{i}].theta", s.data["theta"], f"has {n - 1} angles, but the spring at "
                                 "joint 1 makes the forces depend on theta1", f"give {n}, theta1 (phalanx 1 in the "
                                 "palm frame) first")
            th = [0.0] + th
        th = np.array(th)
        s.done()
        design.finger.check_contacts(k, f"{key}[{i}]")
        _check_angles(design, th, f"{key}[{i}].theta", first)
        out.append((k, th))
    return out


def _stage_sections(raw, n: int) -> list[Section]:
    """The n − 1 [[transmission.stages]] tables, one per joint 2..n."""
    if not isinstance(raw, list) or len(raw) != n - 1:
        raise InputError("transmission.stages", raw, f"must be {n - 1} [[transmission.stages]] tables",
                         "one four-bar per joint 2..n, from the palm out")
    return [Section(st, f"transmission.stages[{i}]") for i, st in enumerate(raw)]


def _check_angles(design: ChainDesign, theta, field: str, first: int = 0) -> None:
    """Joint angles θ (n,) within their limits from joint ``first`` + 1 on (θ_1 = 0 stands for any θ_1 when a file
    gives joints 2..n only) and, for a cascade, where every stage closes. A list field's index counts from joint
    ``first`` + 1."""
    for j in range(first, design.n):
        lim = design.finger.joint_limits(j + 1)
        if lim is not None and not in_arcs(theta[j], [lim]):
            lo, hi = lim
            raise InputError(f"{field}[{j - first}]" if field.endswith("theta") else field,
                             f"{math.degrees(theta[j]):g} deg",
                             f"is outside joint {j + 1}'s limits [{math.degrees(lo):g}, {math.degrees(hi):g}] deg",
                             "move the contact or widen finger.limits")
    try:
        design.joint_torques(theta)
    except CannotAssemble as e:
        raise InputError(field, [f"{math.degrees(x):g} deg" for x in theta[1:]], e.problem, e.fix) from None


def is_chain_requirements(root: Section) -> bool:
    """Whether a requirements file describes n phalanges ([parameters] lengths)."""
    p = root.data.get("parameters")
    return isinstance(p, dict) and "lengths" in p


def load_chain_requirements(path):
    """Read an n-phalanx requirements file (tendon); InputError names any bad field."""
    from pathlib import Path

    return chain_requirements_from(read_toml(path), Path(path).parent)


def chain_requirements_from(root: Section, base=None):
    from ..synthesis.chain import ChainRequirements
    from .catalogue_spec import parse_spec

    with units.lengths_read() as lengths:
        try:
            t = root.section("transmission")
            kind = t.choice("type", ("tendon", "linkage"))
            raw_stages = t.raw("stages", None) if kind == "linkage" else None
            t.done()
            p = root.section("parameters")
            L = _list(p, "lengths", "length", per="phalanx")
            n = len(L)
            f = root.section("finger", None)
            limits = None
            if f is not None:
                limits = _ranges(f, "limits", "angle", _joints(n), per=JOINTS)
                f.done()
            chain = _chain_of(L, limits)
            if kind == "tendon":
                raw = p.raw("pulley_radii")
                if not isinstance(raw, list) or len(raw) != n:
                    raise InputError("parameters.pulley_radii", raw, f"must be a list of {n} radius specs",
                                     'one per joint, r1 fixed: ["12 mm", { min = "1 mm", max = "12 mm" }, ...]')
                radii = tuple(parse_spec(x, "length", f"parameters.pulley_radii[{i}]", base)
                              for i, x in enumerate(raw))
            else:
                stages = _stage_specs(raw_stages, n, base)
            springs = _springs_of(_list(p, "spring_stiffness", "stiffness", _joints(n), None, JOINTS),
                                  _list(p, "spring_neutral_angle", "angle", _joints(n), None, JOINTS), n,
                                  "parameters.spring_")
            torque = p.quantity("actuation_torque", "torque", 1.0)
            units.check_torque(torque, L[0], "parameters.actuation_torque", p.data.get("actuation_torque"))
            p.done()
            if not (any(springs.stiffness) or springs.at_base):
                springs = None
            targets = _situations(root, "targets", ChainDesign(chain, ChainTendon((1.0,) * n), springs, torque))
            fo = root.section("forces", None)
            fmin = fmax = None
            if fo is not None:
                fmin = fo.quantity("min", "force", None)
                fmax = fo.quantity("max", "force", None)
                fo.done()
            ob = root.section("objective", None)
            if ob is not None:
                ob.choice("type", ("best_isotropy",), "best_isotropy")
                ob.done()
            root.done()
        except InputError:
            units.check_scale(lengths)
            raise
    units.check_scale(lengths)
    if kind == "linkage":
        from ..synthesis.chain import CascadeRequirements

        return CascadeRequirements(chain, stages, springs, torque, tuple(targets), fmin, fmax)
    return ChainRequirements(chain, radii, springs, torque, tuple(targets), fmin, fmax)


STAGE_KEYS = (("crank_length", "length"), ("coupler_length", "length"), ("output_length", "length"),
              ("output_angle", "angle"))


def _stage_specs(raw, n: int, base):
    """[[transmission.stages]] of a requirements file: per stage the (a, b, c, ψ) specs (a value or { min, max,
    start }) and the assembly mode."""
    from ..synthesis.problem import Fixed, Free, FromCatalogue
    from .catalogue_spec import parse_spec

    out = []
    for i, s in enumerate(_stage_sections(raw, n)):
        specs = tuple(parse_spec(s.raw(key), kind, f"transmission.stages[{i}].{key}", base) for key, kind in STAGE_KEYS)
        for (key, kind), sp in zip(STAGE_KEYS, specs):
            if type(sp) not in (Fixed, Free, FromCatalogue) or (kind == "angle" and isinstance(sp, FromCatalogue)):
                raise InputError(f"transmission.stages[{i}].{key}", s.data[key], "must be a value, { min, max } or, "
                                 "for a length, { catalogue = ... }", "steps and ties are for 2-phalanx fingers")
        out.append((specs, s.choice("assembly_mode", ("left", "right"))))
        s.done()
    return tuple(out)


def chain_toml(design: ChainDesign, contacts=()) -> str:
    """An n-phalanx finger file of ``design`` with its ``[[contacts]]`` (k (n,) [m], θ (n,) [rad]), which
    :func:`load_chain` reads back into the same design (θ_1 written only where a spring at joint 1 needs it)."""
    from .finger_file import _FORMAT

    def q(kind, xs):
        return "[" + ", ".join(_FORMAT[kind](x) for x in xs) + "]"

    c, sp, tr = design.finger, design.spring, design.transmission
    lines = ["[finger]", f"lengths = {q('length', c.lengths)}"]
    lims = ([c.base_limits] if c.base_limits is not None else []) + list(c.limits or ())
    if lims:
        if any(x is None for x in lims):
            lines.append("limits = [" + ", ".join("[]" if x is None else q("angle", x) for x in lims) + "]")
        else:
            lines.append("limits = [" + ", ".join(q("angle", x) for x in lims) + "]")
    lines += ["", "[transmission]", f'type = "{tr.kind}"']
    if tr.kind == "tendon":
        lines.append(f"pulley_radii = {q('length', tr.radii)}")
    else:
        for s in tr.stages:
            lines += ["", "[[transmission.stages]]", f"crank_length = {_FORMAT['length'](s.a)}",
                      f"coupler_length = {_FORMAT['length'](s.b)}", f"output_length = {_FORMAT['length'](s.c)}",
                      f"output_angle = {_FORMAT['angle'](s.psi)}", f'assembly_mode = "{s.mode}"']
    base = sp.at_base or c.base_limits is not None
    if any(sp.stiffness) or sp.at_base:
        ks = ([sp.base_stiffness] if base else []) + list(sp.stiffness)
        t0 = ([sp.base_neutral_angle] if base else []) + list(sp.neutral_angle)
        lines += ["", "[springs]", f"stiffness = {q('stiffness', ks)}", f"neutral_angle = {q('angle', t0)}"]
    lines += ["", "[actuation]", f"torque = {_FORMAT['torque'](design.torque)}"]
    for k, th in contacts:
        lines += ["", "[[contacts]]", f"k = {q('length', k)}", f"theta = {q('angle', th if sp.at_base else th[1:])}"]
    return "\n".join(lines) + "\n"
