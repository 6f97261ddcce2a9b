"""The lists of an n-phalanx file (`[finger] lengths = [...]`): one value per phalanx, per joint 2..n (or n values,
joint 1 first), per stage; and its contact situations. Shared by finger and requirement files; every error names
the field, the value and the fix (exit code 2)."""
from __future__ import annotations

import math

import numpy as np

from ..model import units
from ..model.design import Design, Spring
from ..model.errors import CannotAssemble, InputError
from ..model.finger import Contact, Finger, cylinder_situation, in_arcs
from .objects import parse_cylinder
from .toml import MISSING, Section

JOINTS = "joint 2..n (or n values: joint 1 first)"


def joints(n: int) -> tuple[int, int]:
    """The allowed lengths of a per-joint list: n − 1 (joints 2..n) or n (joint 1 first)."""
    return (n - 1, n)


def _counts(n) -> tuple[int, ...]:
    return n if isinstance(n, tuple) else (n,)


def quantities(s: Section, key: str, kind: str, n=None, default=MISSING, per: str = "joint 2..n") -> list:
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


def ranges(s: Section, key: str, kind: str, n, default=None, per: str = "joint 2..n"):
    """`key` as a list of [min, max] pairs of `kind` (an empty pair: none), n of them or a count in the tuple n."""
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


def finger_of(L, limits) -> Finger:
    """The Finger from lengths and the limits of joints 2..n (or 1..n)."""
    if limits is None:
        return Finger(lengths=tuple(L))
    base = limits[0] if len(limits) == len(L) else None
    return Finger(lengths=tuple(L), limits=tuple(limits[-(len(L) - 1):]), base_limits=base)


def spring_of(ks, t0, n: int, prefix: str) -> Spring:
    """Springs from stiffness and neutral-angle lists of n − 1 (joints 2..n) or n (joint 1 first) values."""
    m = len(ks if ks is not None else t0 if t0 is not None else [0] * (n - 1))
    ks = [0.0] * m if ks is None else ks
    t0 = [0.0] * m if t0 is None else t0
    if len(ks) != len(t0):
        raise InputError(f"{prefix}neutral_angle", len(t0), f"has {len(t0)} values for {len(ks)} stiffnesses",
                         "give one neutral angle per spring")
    if len(ks) == n:
        return Spring(stiffness=tuple(ks[1:]), neutral_angle=tuple(t0[1:]), base_stiffness=ks[0],
                      base_neutral_angle=t0[0])
    return Spring(stiffness=tuple(ks), neutral_angle=tuple(t0))


def stage_sections(raw, n: int) -> list[Section]:
    """The n − 1 [[transmission.stages]] tables, one per joint 2..n."""
    if not isinstance(raw, list) or len(raw) != n - 1:
        raise InputError("transmission.stages", raw, f"must be {n - 1} [[transmission.stages]] tables",
                         "one four-bar per joint 2..n, from the palm out")
    return [Section(st, f"transmission.stages[{i}]") for i, st in enumerate(raw)]


def check_angles(design: Design, theta, field: str, first: int = 0, literal: bool = True) -> None:
    """Joint angles θ (n,) within their limits from joint ``first`` + 1 on (θ1 = 0 stands for any θ1 when a file
    gives joints 2..n only) and, for a cascade, where every stage closes. A list field's index counts from joint
    ``first`` + 1. An angle written in the file (``literal``) must lie within the limits as written, not a turn
    away: a spring's torque follows the angle itself, so 720 deg is not 0 deg; a cylinder's wrap angle (not
    ``literal``) may be a turn away."""
    for j in range(first, design.n):
        lim = design.finger.joint_limits(j + 1)
        if lim is None:
            continue
        lo, hi = lim
        inside = lo - 1e-12 <= theta[j] <= hi + 1e-12 if literal else in_arcs(theta[j], [lim])
        if not inside:
            turns = math.floor((theta[j] - lo) / (2 * math.pi))
            fix = "move the contact or widen finger.limits"
            if literal and in_arcs(theta[j], [lim]):  # within the limits a whole number of turns away
                fix = f"write {math.degrees(theta[j] - 2 * math.pi * turns):g} deg: an angle is not taken modulo 360 deg"
            raise InputError(f"{field}[{j - first}]" if field.endswith("theta") else field,
                             f"{math.degrees(theta[j]):g} deg",
                             f"is outside joint {j + 1}'s limits [{math.degrees(lo):g}, {math.degrees(hi):g}] deg", fix)
    try:
        design.joint_torques(theta)
    except CannotAssemble as e:
        raise InputError(field, [f"{math.degrees(x):g} deg" for x in theta[1:]], e.problem, e.fix) from None


def situations(root: Section, key: str, design: Design, cylinders: list | None = None, start: int = 0) -> list[Contact]:
    """[[contacts]] or [[targets]]: k (one per phalanx) and theta (one per joint 2..n, θ1 = 0; or n values, θ1
    first, which a spring at joint 1 needs), or a cylinder every phalanx touches (diameter, center = [x, y] in the
    base frame), as its wrapped situation; each on its phalanges, within the joint limits and where every stage
    closes; each cylinder also goes to ``cylinders``. ``start``: the index in the file of the first item (errors name
    ``key[start]``, …)."""
    n, out = design.n, []
    items = root.raw(key, [])
    if not isinstance(items, list):
        raise InputError(key, items, "must be a list of tables", f"write each as [[{key}]]")
    for i, c in enumerate(items, start):
        s = Section(c, f"{key}[{i}]")
        if s.has("diameter"):  # a cylinder every phalanx touches
            o = parse_cylinder(s, f"{key}[{i}]", None)
            k, th = cylinder_situation(design.finger, o.x, o.y, o.diameter / 2, f"{key}[{i}]")
            check_angles(design, th, f"{key}[{i}].center", literal=False)
            out.append(Contact(k=tuple(k), theta=tuple(th)))
            if cylinders is not None:
                cylinders.append(o)
            continue
        k = np.array(quantities(s, "k", "length", n, per="phalanx"))
        th = quantities(s, "theta", "angle", joints(n), per=JOINTS)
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
        check_angles(design, th, f"{key}[{i}].theta", first)
        out.append(Contact(k=tuple(k), theta=tuple(th)))
    return out
