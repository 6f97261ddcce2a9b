"""Requirement files (`synth design`): one parser per [section], assembled into `Requirements`."""
from __future__ import annotations

import difflib
import math
from pathlib import Path

from ..model import units
from ..model.design import Design
from ..model.errors import CatalogueError, InputError
from ..model.finger import Finger, cylinder_contact
from ..model.limits import check_contacts, check_phalanges
from ..model.parameters import STAGE_KEYS
from ..model.transmissions import Tendon
from ..synthesis.requirements import (
    Build,
    Contact,
    Fixed,
    Free,
    FromCatalogue,
    Requirements,
    Tie,
    complete_params,
    parameter_kind,
)
from . import indexed
from .catalogue_spec import parse_spec
from .finger_file import parse_tolerances, wrong_kind
from .objects import parse_cylinder, parse_palm
from .toml import Section, read_toml, take_name
from .workshop import take_workshop

# tables of a 2-phalanx requirements file that an n-phalanx one cannot have, and what they ask for
TWO_PHALANX_ONLY = {"tolerances": "robust synthesis", "palm": "the palm's clearance", "build": "build rules",
                    "stability": "stability requirements"}


def load_requirements(path: str | Path) -> Requirements:
    """Read a requirements file (`synth design`, `pareto`) into Requirements; InputError names any bad field."""
    return requirements_from(read_toml(path), Path(path).parent)


def requirements_from(root: Section, base: Path | None) -> Requirements:
    """A requirements file's tables as Requirements; catalogue files are read relative to ``base``, and with
    ``base`` None only the shipped catalogues are allowed (text from a client must not name a server path)."""
    wrong_kind(root, "requirements")
    if isinstance(root.data.get("targets"), list):  # counted before any is read: each costs a solve and checks
        check_contacts(len(root.data["targets"]), "targets")
    if is_indexed_requirements(root):
        return indexed_requirements_from(root, base)
    with units.lengths_read() as lengths:
        try:
            req = _requirements(root, base)
        except InputError:  # a unit slip explains most later errors: report it first
            units.check_scale(lengths)
            raise
    units.check_scale(lengths)
    return req


def _requirements(root: Section, base: Path | None) -> Requirements:
    kind, mode = _transmission(root.section("transmission"))
    ps = root.section("parameters")
    min_length, build = _build(root.section("build", None))
    params = _parameters(ps, kind, base, min_length)
    ta, l1 = params.get("actuation_torque"), params.get("proximal_length")
    if isinstance(ta, Fixed) and isinstance(l1, (Fixed, Free)):
        units.check_torque(ta.value, l1.value if isinstance(l1, Fixed) else l1.hi, "parameters.actuation_torque",
                           ps.data.get("actuation_torque"))
    notes = _buildable_ratio(params, min_length)
    limits = _limits(root.section("finger", None))
    _spring_parts(params, ps, limits)
    palm_h = parse_palm(root.section("palm", None))
    targets = _targets(root.raw("targets", []), params, limits, palm_h)
    fmin, fmax = _forces(root.section("forces", None))
    cef, mmu = _stability(root.section("stability", None))
    drive, close = parse_closing(root.section("closing", None))
    obj, norm = _objective(root.section("objective", None))
    starts, grid = _solver(root.section("solver", None))
    tolerances = parse_tolerances(root.section("tolerances", None), kind)
    if len(tolerances) > ROBUST_MAX:
        raise InputError("tolerances", f"{len(tolerances)} bands", f"is more than robust synthesis takes ({ROBUST_MAX}: "
                         f"2^{ROBUST_MAX} corner scenarios)", "keep the tolerances that matter most (synth robust ranks them)")
    name = take_name(root)
    root.done()
    return Requirements(kind, params, tuple(targets), assembly_mode=mode, theta2_limits=limits, force_min=fmin,
                        force_max=fmax, closing_ejection_free=cef, min_mu_star=mmu, objective=obj, norm=norm,
                        starts=starts, grid=grid, palm=palm_h, notes=notes, tolerances=tuple(tolerances), build=build,
                        drive=drive, close_on_targets=close, name=name)


def _transmission(tr: Section) -> tuple[str, str]:
    kind = tr.choice("type", ("tendon", "linkage"))
    mode = tr.choice("assembly_mode", ("left", "right"), "left") if kind == "linkage" else "left"
    tr.done()
    return kind, mode


ROBUST_MAX = 6  # tolerances in robust synthesis (each doubles the corner scenarios)
MIN_LENGTH = 3e-3  # [m] the smallest pulley radius or link a workshop makes, unless [build] says otherwise


def _build(bs: Section | None) -> tuple[float, Build]:
    """[build]: min_length, the default lower bound of every free length (and of r2 = ratio × r1); the grid
    (precision, angle_precision), the clearance to the palm and objects, a four-bar's min_transmission_angle; the
    workshop's sizes of the parts (thickness, pin_diameter, wall, fit_clearance, tendon_diameter, density)."""
    if bs is None:
        return MIN_LENGTH, Build()
    v = bs.quantity("min_length", "length", MIN_LENGTH)
    if v < 0:
        raise InputError("build.min_length", bs.data["min_length"], "must be >= 0", 'e.g. min_length = "3 mm"')
    b = Build(bs.quantity("precision", "length", None), bs.quantity("angle_precision", "angle", None),
              bs.quantity("clearance", "length", None), bs.quantity("min_transmission_angle", "angle", None),
              take_workshop(bs))  # thickness, pin_diameter, ...: the parts' sizes, passed on to design.toml
    bs.done()
    return v, b


def _buildable_ratio(params: dict, min_length: float) -> tuple[str, ...]:
    """A free pulley ratio with r1 fixed keeps r2 = ratio × r1 >= min_length: its lower bound is raised."""
    s, r1 = params.get("pulley_ratio"), params.get("proximal_pulley_radius")
    if not (isinstance(s, Free) and isinstance(r1, Fixed)) or s.lo * r1.value >= min_length:
        return ()
    lo = min_length / r1.value
    if lo >= s.hi:
        raise InputError("parameters.pulley_ratio", f"max {s.hi:g}",
                         f"makes r2 = ratio x r1 smaller than {min_length * 1e3:g} mm, the smallest part "
                         f"([build] min_length), everywhere", "raise the ratio's max or the proximal pulley "
                         "radius, or lower [build] min_length")
    params["pulley_ratio"] = Free(lo, s.hi, None if s.start is None else max(s.start, lo))
    return (f"pulley_ratio >= {lo:.4g} (was {s.lo:g}) so that r2 >= {min_length * 1e3:g} mm, the smallest part; "
            "[build] min_length changes it",)


def _parameters(ps: Section, kind: str, base: Path, min_length: float) -> dict:
    """[parameters]: every spec parsed, then checked and completed as Requirements does."""
    params: dict = {}
    for name in list(ps.data):
        kind_of = parameter_kind(name, kind, ps.data[name])
        params[name] = parse_spec(ps.raw(name), kind_of, f"parameters.{name}", base, min_length)
    ps.done()
    return complete_params(kind, params)


def _limits(fs: Section | None):
    """[finger]: the joint limits (both or neither)."""
    limits = None
    if fs is not None:
        lo, hi = fs.quantity("theta2_min", "angle", None), fs.quantity("theta2_max", "angle", None)
        fs.done()
        Finger(1.0, 1.0, lo, hi)  # checks both-or-neither, order, span
        limits = None if lo is None else (lo, hi)

    return limits


def _bound(params: dict, name: str, side: str) -> float:
    """The smallest ("lo") or largest ("hi") value a parameter can take."""
    s = params[name]
    if isinstance(s, Fixed):
        return s.value
    if isinstance(s, Tie):
        return _bound(params, s.other, side) * s.times
    return s.lo if side == "lo" else s.hi


def _spring_parts(params: dict, ps: Section, limits) -> None:
    """A catalogue spring must deflect over the whole range from its fixed neutral angle."""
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
            raise CatalogueError("parameters.spring_stiffness", sp.name,
                                 f"has no spring that deflects {math.degrees(need):.4g} deg (the range of motion)",
                                 "narrow the joint limits or add springs")
        params["spring_stiffness"] = FromCatalogue(sp.name, tuple(sp.parts[i] for i in ok),
                                                   tuple(sp.values[i] for i in ok), tuple(sp.limit[i] for i in ok))


def _targets(items, params: dict, limits, palm_h) -> list:
    """[[targets]]: contact situations, or cylinders turned into the situation that wraps them."""
    bound = lambda name, side: _bound(params, name, side)  # noqa: E731
    targets = []
    if not isinstance(items, list):
        raise InputError("targets", items, "must be a list of tables", "write each as [[targets]]")
    for i, item in enumerate(items):
        s = Section(item, f"targets[{i}]")
        where = f"targets[{i}]"
        if s.has("diameter"):
            cyl = parse_cylinder(s, where, palm_h)
            dia, cx, cy, rho = cyl.diameter, cyl.x, cyl.y, cyl.diameter / 2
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
            targets.append(cyl)
        else:
            t = Contact(s.quantity("k1", "length"), s.quantity("k2", "length"), s.quantity("theta2", "angle"))
            s.done()
            for nm, k, l in (("k1", t.k1, bound("proximal_length", "hi")), ("k2", t.k2, bound("distal_length", "hi"))):
                if not 0 < k <= l:
                    raise InputError(f"{where}.{nm}", f"{k * 1e3:g} mm", f"is off its phalanx (0 < {nm} <= {l * 1e3:g} mm)",
                                     "move the contact onto the phalanx")
            if limits is not None and not limits[0] <= t.theta2 <= limits[1]:
                raise InputError(f"{where}.theta2", f"{math.degrees(t.theta2):g} deg", "is outside the joint limits",
                                 "widen finger.theta2_min/theta2_max")
            targets.append(t)

    return targets


def _forces(fo: Section | None):
    fmin = fmax = None
    if fo is not None:
        fmin, fmax = fo.quantity("min", "force", None), fo.quantity("max", "force", None)
        fo.done()
    return fmin, fmax


def _stability(st: Section | None):
    cef, mmu = False, None
    if st is not None:
        cef = st.raw("closing_ejection_free", False)
        if not isinstance(cef, bool):
            raise InputError("stability.closing_ejection_free", cef, "must be true or false")
        mmu = st.raw("min_mu_star", None)
        if mmu is not None:
            mmu = st.number("min_mu_star", 0.5, 1e-6, 1.0)
        st.done()
    return cef, mmu


def parse_closing(cs: Section | None) -> tuple[bool | None, bool | None]:
    """[closing]: ``drive`` (the transmission turns every joint in flexion over the range; default on with targets)
    and ``targets`` (each phalanx closes onto each cylinder target; default on with cylinders); None: the default."""
    if cs is None:
        return None, None
    out = []
    for key in ("drive", "targets"):
        v = cs.raw(key, None)
        if v is not None and not isinstance(v, bool):
            raise InputError(f"closing.{key}", v, "must be true or false", f"e.g. {key} = false to turn it off")
        out.append(v)
    cs.done()
    return out[0], out[1]


def _objective(ob: Section | None):
    obj, norm = "isotropy", "max"
    if ob is not None:
        obj = ob.choice("type", ("isotropy", "best_isotropy", "max_mu_star"), "isotropy")
        norm = ob.choice("norm", ("max", "sum_squares"), "max")
        ob.done()
    return obj, norm


def _solver(so: Section | None):
    starts, grid = 8, 61
    if so is not None:
        starts = so.integer("starts", 8, 1, 100)
        grid = so.integer("grid", 61, 5, 2001)
        so.done()
    return starts, grid


# -- n phalanges: [parameters] lengths = [...] ---------------------------------------------------------
def is_indexed_requirements(root: Section) -> bool:
    """Whether a requirements file describes n phalanges ([parameters] lengths)."""
    p = root.data.get("parameters")
    if not isinstance(p, dict):
        return False
    if "lengths" in p:
        return True
    pair = ("proximal_length", "distal_length")  # the paper's names, or a typo of one: 2 phalanges
    if any(difflib.get_close_matches(k, pair, n=1, cutoff=0.8) for k in p):
        return False
    return bool(difflib.get_close_matches("lengths", list(p), n=1))  # a typo of lengths: the n-phalanx reader names it


def indexed_requirements_from(root: Section, base=None) -> Requirements:
    """An n-phalanx requirements file's tables ([parameters] lengths = [...], pulley_radii = [...] or
    [[transmission.stages]], springs, actuation_torque; [finger] limits; [[targets]] k and theta, or cylinders;
    [forces]; [objective]) as the one Requirements; InputError names any bad field."""
    with units.lengths_read() as lengths:
        try:
            req = _indexed_requirements(root, base)
        except InputError:
            units.check_scale(lengths)
            raise
    units.check_scale(lengths)
    return req


def _indexed_requirements(root: Section, base) -> Requirements:
    t = root.section("transmission")
    kind = t.choice("type", ("tendon", "linkage"))
    raw_stages = t.raw("stages", None) if kind == "linkage" else None
    t.done()
    p = root.section("parameters")
    raw_L = p.raw("lengths")
    if not isinstance(raw_L, list):
        raise InputError("parameters.lengths", raw_L, "must be a list", 'write it as ["45 mm", "30 mm", ...]')
    n = len(raw_L)
    if n < 2:
        raise InputError("parameters.lengths", raw_L, f"gives {n} phalanx", "give at least 2 lengths")
    check_phalanges(n, "parameters.lengths")
    params = {f"lengths[{i}]": parse_spec(x, "length", f"parameters.lengths[{i}]", base) for i, x in enumerate(raw_L)}
    f = root.section("finger", None)
    limits = None
    if f is not None:
        limits = indexed.ranges(f, "limits", "angle", indexed.joints(n), per=indexed.JOINTS)
        f.done()
    base_limits = limits[0] if limits is not None and len(limits) == n else None
    joint_limits = None if limits is None else tuple(limits[-(n - 1):])
    modes = "left"
    if kind == "tendon":
        raw = p.raw("pulley_radii")
        if not isinstance(raw, list) or len(raw) != n:
            raise InputError("parameters.pulley_radii", raw, f"must be a list of {n} radius specs",
                             'one per joint, r1 fixed: ["12 mm", { min = "1 mm", max = "12 mm" }, ...]')
        params |= {f"pulley_radii[{i}]": parse_spec(x, "length", f"parameters.pulley_radii[{i}]", base)
                   for i, x in enumerate(raw)}
    else:
        stages, modes = _stage_specs(raw_stages, n, base)
        params |= stages
    spring = indexed.spring_of(indexed.quantities(p, "spring_stiffness", "stiffness", indexed.joints(n), None,
                                                  indexed.JOINTS),
                               indexed.quantities(p, "spring_neutral_angle", "angle", indexed.joints(n), None,
                                                  indexed.JOINTS), n, "parameters.spring_")
    params |= {f"spring_stiffness[{j}]": Fixed(k) for j, k in enumerate(spring.stiffness)}
    params |= {f"spring_neutral_angle[{j}]": Fixed(x) for j, x in enumerate(spring.neutral_angle)}
    params |= {"joint1.spring_stiffness": Fixed(spring.base_stiffness),
               "joint1.spring_neutral_angle": Fixed(spring.base_neutral_angle)}
    torque = p.quantity("actuation_torque", "torque", 1.0)
    params["actuation_torque"] = Fixed(torque)
    first = params["lengths[0]"]
    units.check_torque(torque, first.value if isinstance(first, Fixed) else first.hi, "parameters.actuation_torque",
                       p.data.get("actuation_torque"))
    p.done()
    targets = _indexed_targets(root, params, kind, n, joint_limits, base_limits, spring, torque)
    fmin, fmax = _forces(root.section("forces", None))
    drive, close = parse_closing(root.section("closing", None))
    ob = root.section("objective", None)
    obj = "best_isotropy"
    if ob is not None:
        obj = ob.choice("type", ("best_isotropy", "isotropy"), "best_isotropy")
        ob.done()
    name = take_name(root)
    for key, what in TWO_PHALANX_ONLY.items():
        if root.has(key):
            raise InputError(key, root.data[key], f"is for 2-phalanx requirements files ({what})",
                             f"leave it out of a {n}-phalanx file (docs: Fingers of n phalanges, not covered)")
    root.done()
    return Requirements(kind, params, tuple(targets), assembly_mode=modes, force_min=fmin, force_max=fmax,
                        objective=obj, limits=joint_limits, base_limits=base_limits, drive=drive, close_on_targets=close,
                        name=name)


def _indexed_targets(root: Section, params: dict, kind: str, n: int, limits, base_limits, spring, torque) -> list:
    """[[targets]] of an n-phalanx file: contact situations (k, theta) checked on a finger of the fixed (or largest)
    lengths, or cylinders (diameter, center), kept as cylinders (their wrap follows the lengths)."""
    L = [_largest(params, f"lengths[{i}]") for i in range(n)]
    finger = indexed.finger_of(L, None if limits is None else ([base_limits] if base_limits else []) + list(limits))
    probe = Design(finger, Tendon(radii=(1.0,) * n), spring, torque)  # where the situations must lie
    items = root.raw("targets", [])
    if not isinstance(items, list):
        raise InputError("targets", items, "must be a list of tables", "write each as [[targets]]")
    out = []
    for i, item in enumerate(items):
        s = Section(item, f"targets[{i}]")
        if s.has("diameter"):
            out.append(parse_cylinder(s, f"targets[{i}]", None))
            continue
        out += indexed.situations(Section({"targets": [item]}, ""), "targets", probe, start=i)
    return out


def _largest(params: dict, name: str, seen: tuple = ()) -> float:
    """The largest value a parameter spec allows [SI]: a tie's through the parameter it follows."""
    s = params.get(name)
    if isinstance(s, Tie) and s.other not in seen + (name,) and s.other in params:
        return abs(s.times) * _largest(params, s.other, seen + (name,))
    if isinstance(s, Tie):
        raise InputError(f"parameters.{name}", f"same_as {s.other!r}", "does not name another parameter of the file "
                         "(or the ties form a loop)", "tie it to a parameter given a value or bounds")
    return s.value if isinstance(s, Fixed) else max(s.values) if isinstance(s, FromCatalogue) else s.hi


def _stage_specs(raw, n: int, base) -> tuple[dict, tuple[str, ...]]:
    """[[transmission.stages]] of a requirements file: each stage's specs (a value, { min, max, start } or, for a
    length, { catalogue = ... }) by parameter name, and the assembly modes."""
    out, modes = {}, []
    for i, s in enumerate(indexed.stage_sections(raw, n)):
        for key in STAGE_KEYS:
            kind = "angle" if key == "output_angle" else "length"
            sp = parse_spec(s.raw(key), kind, f"transmission.stages[{i}].{key}", base)
            if type(sp) not in (Fixed, Free, FromCatalogue) or (kind == "angle" and isinstance(sp, FromCatalogue)):
                raise InputError(f"transmission.stages[{i}].{key}", s.data[key], "must be a value, { min, max } or, "
                                 "for a length, { catalogue = ... }", "steps and ties are for 2-phalanx fingers")
            out[f"stages[{i}].{key}"] = sp
        modes.append(s.choice("assembly_mode", ("left", "right")))
        s.done()
    return out, tuple(modes)
