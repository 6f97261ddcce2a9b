"""The public API: the commands of the `synth` CLI as Python functions with typed results.

    import synth
    req = synth.load("problems/design_tendon_iop.toml")     # a Requirements (or a FingerFile)
    res = synth.design(req)                                 # a verified DesignResult
    a = synth.analyze(res.design, contacts=[(0.03, 0.02, 0.79)])
    a.contacts[0].f1                                        # N, eq. (2)

Every result is a frozen dataclass in SI units whose ``to_dict()`` is the JSON the CLI prints. Bad
input raises `synth.InputError` (a ValueError) with the message the CLI prints.
"""
from __future__ import annotations

import dataclasses
import datetime
import difflib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..analysis import analysis as analysis_of
from ..analysis.analysis import Analysis, default_box
from ..analysis.ejection import theta2_samples
from ..analysis.interference import flange_of
from ..analysis.isotropy import Box
from ..exports.drawing import drawn_pose, write, write_part_drawings
from ..exports.mjcf import mjcf_string, reference_pose
from ..exports.parts import layout, read_meshes
from ..exports.report import analysis_checks, design_checks, key_numbers, report_title
from ..exports.sketch import Sketch, finger_sketch
from ..files import MAX_BYTES
from ..files.finger_file import FingerFile, finger_from, finger_toml
from ..files.output import atomic, out_dir, out_file, write_text
from ..files.requirements_file import requirements_from
from ..files.toml import parse_toml, read_toml
from ..files.workshop import Workshop
from ..model.design import Design
from ..model.errors import InputError
from ..model.finger import Contact, Cylinder, Finger
from ..model.limits import MAX_SAMPLES, MIN_SAMPLES, check_cost, grid_rows
from ..model.parameters import lookup, parameters
from ..sim.mujoco import simulate as run_simulation
from ..sim.results import Simulation
from ..synthesis.atlas import Atlas, atlas_axes
from ..synthesis.atlas import atlas as run_atlas
from ..synthesis.pareto import ParetoFront, front, parse_objectives
from ..synthesis.requirements import Requirements, check_sign
from ..synthesis.robust import RobustResult
from ..synthesis.robust import robust as robust_report
from ..synthesis.synthesize import Outcome, synthesize
from ..synthesis.verify import Verification
from ..version import __version__


def load(path: str | Path) -> FingerFile | Requirements:
    """A finger file (→ `FingerFile`) or a requirements file (→ `Requirements`), by its tables.

    Examples:
        >>> f = synth.load("problems/fig5_tendon.toml")     # a finger file
        >>> f.design.l1, f.design.l2                          # m
        (0.06, 0.04)
        >>> type(synth.load("problems/design_tendon_iop.toml")).__name__
        'Requirements'
    """
    root = read_toml(path)
    if root.has("parameters") or root.has("targets"):
        return requirements_from(root, Path(path).parent)
    return finger_from(root)


def load_finger(path: str | Path) -> FingerFile:
    """A finger file, of 2 or n phalanges (a requirements file is refused with the fix)."""
    return finger_from(read_toml(path))


def load_requirements(path: str | Path) -> Requirements:
    """A requirements file, of 2 or n phalanges (a finger file is refused with the fix)."""
    return requirements_from(read_toml(path), Path(path).parent)


def loads(text: str, source: str = "<text>") -> FingerFile | Requirements:
    """`load` for TOML text (e.g. from a web client): the same checks and messages, naming ``source``.
    Text has no directory, so a requirements file may use only the shipped catalogues.

    Examples:
        >>> text = open("problems/fig5_tendon.toml").read()
        >>> synth.loads(text).design.transmission.r2         # m: "3 mm" in the file
        0.003
    """
    if not isinstance(text, str):
        raise InputError("toml", type(text).__name__, "must be the text of a finger or requirements file",
                         "give the file's contents as a string")
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise InputError("toml", f"{len(text)} characters", f"is larger than {MAX_BYTES // 1024} KiB",
                         "no finger or requirements file needs that much")
    root = parse_toml(text, source)
    if root.has("parameters") or root.has("targets"):
        return requirements_from(root, None)
    return finger_from(root)


def _finger(x) -> FingerFile:
    if isinstance(x, (str, Path)):
        return finger_from(read_toml(x))  # a requirements file is refused with the file's message
    if isinstance(x, Requirements):
        raise InputError("design", "a requirements file", "is not a finger design", "call synth.design() on it first")
    if isinstance(x, DesignResult):
        if x.design is None:
            raise InputError("design", "an infeasible result", "has no design", "relax the requirements")
        return x.finger_file()
    if isinstance(x, Design):
        return FingerFile(x, box=default_box(x))
    if isinstance(x, FingerFile):
        return x
    raise InputError("design", type(x).__name__, "is not a design", "give a Design, a finger file or its path")


def _contacts(d: Design, contacts) -> list[Contact]:
    """Contact situations from (k1 [m], k2 [m], θ2 [rad]) triples or objects with k1, k2, theta2."""
    if not isinstance(contacts, (list, tuple)) or any(isinstance(c, (int, float)) for c in contacts):
        raise InputError("contacts", contacts, "must be a list of (k1, k2, theta2) triples",
                         "e.g. contacts=[(0.03, 0.02, math.radians(45))]")
    out = []
    for i, c in enumerate(contacts):
        try:
            k1, k2, th = (c.k1, c.k2, c.theta2) if hasattr(c, "k1") else (float(v) for v in c)
        except (TypeError, ValueError):
            raise InputError(f"contacts[{i}]", c, "is not a (k1, k2, theta2) triple of numbers",
                             "give k1 and k2 in m and theta2 in rad") from None
        for name, v, kind in (("k1", k1, "length"), ("k2", k2, "length"), ("theta2", th, "angle")):
            check_sign(kind, float(v), f"contacts[{i}].{name}", v)
        d.finger.check_contact(float(k1), float(k2), f"contacts[{i}]")
        out.append(Contact(float(k1), float(k2), float(th)))
    return out


def analyze(design, contacts=None, box: Box | None = None, tolerance: float | None = None,
            resolution: int | None = None) -> Analysis:
    """What the paper says about one finger: a `Design`, a finger file or its path, or a DesignResult.

    ``contacts``: (k1 [m], k2 [m], θ2 [rad]) triples, or None for the file's own. ``box``, ``tolerance``:
    the κ box and band (default: the file's, or box (15) and 0.1). ``resolution``: k2 cells of the
    grasp-state grid (default: the file's, or 100).

    Examples:
        >>> a = synth.analyze("problems/fig5_tendon.toml")
        >>> c = a.contacts[0]                                 # the file's first contact: k1 30 mm, k2 20 mm, 45 deg
        >>> c.f1 < 0 < c.f2                                   # N: the proximal phalanx would leave the object
        True
        >>> 0 <= a.mu_star <= 1
        True
    """
    f = _finger(design)
    cs = f.contacts if contacts is None else _contacts(f.design, contacts)
    res = f.resolution if resolution is None else resolution
    if not (isinstance(res, int) and 8 <= res <= 2000):
        raise InputError("resolution", res, "must be a whole number from 8 to 2000", "e.g. 100")
    return analysis_of.analyze(f.design, cs, f.box if box is None else box, f.tolerance if tolerance is None else tolerance,
                          res, f.objects, f.palm, flange=flange_of(f.workshop))


def to_toml(finger) -> str:
    """The finger-file text of a finger (a `Design`, a finger file or its path, a DesignResult): its design,
    its own contacts, objects and palm, its κ box when it is not box (15), its μ* resolution when not the default,
    and its ``[tolerances]``.

    Examples:
        >>> text = synth.to_toml("problems/fig5_tendon.toml")
        >>> 'proximal_length = "60 mm"' in text
        True
    """
    f = _finger(finger)
    return _toml(f, f.design)


def _toml(f: FingerFile, d: Design) -> str:
    """The finger file of ``f`` with design ``d``; box (15) is left to follow d's lengths. For n phalanges the
    contacts stay in the file's order, each cylinder where the file lists it."""
    box = f.box if f.box is not None and f.box != default_box(f.design) else None
    if d.n > 2:
        in_order = [o[0] if (o := f.object_at(c)) else c for c in f.contacts]
        return finger_toml(d, in_order, (), f.palm, box, f.tolerance, f.resolution, f.tolerances, f.workshop, f.name)
    explicit = f.contacts[:len(f.contacts) - len(f.objects)]  # the objects' contacts follow from the objects
    return finger_toml(d, explicit, f.objects, f.palm, box, f.tolerance, f.resolution, f.tolerances, f.workshop,
                       f.name)


_KEEP = object()


def with_parameters(finger, values: dict | None = None, theta2_limits=_KEEP) -> FingerFile:
    """The finger with some parameters changed: ``values`` maps parameter names (e.g. ``distal_pulley_radius``
    [m], ``output_angle`` [rad], ``actuation_torque`` [N·m]; for n phalanges ``lengths[1]``,
    ``stages[0].crank_length``, …) to SI values; ``theta2_limits`` (2 phalanges) is (θ2_min, θ2_max) [rad] or None
    for the full circle. The result is checked as its finger file would be (written and read back), so a bad value
    gets the file's message.

    Examples:
        >>> g = synth.with_parameters("problems/fig5_tendon.toml", {"distal_pulley_radius": 0.004})   # SI: 4 mm
        >>> g.design.transmission.r2
        0.004
    """
    f = _finger(finger)
    d = f.design
    kind = d.transmission.kind
    for name, v in (values or {}).items():
        p = lookup(str(name), d.n, kind)
        if p is None or p.slot == ("ratio",):
            known = [q.name for q in parameters(d.n, kind) if q.slot != ("ratio",)]
            near = difflib.get_close_matches(str(name), known, n=1)
            raise InputError(str(name), v, f"is not a parameter of a {kind} finger",
                             f"did you mean {near[0]!r}?" if near else "use one of " + ", ".join(known))
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(name, v, "must be a finite number in SI units", f"e.g. {p.get(d):.6g}")
        if p.kind != "angle" and not (p.kind == "stiffness" and v == 0):
            check_sign(p.kind, float(v), name, v)
        d = p.set(d, float(v))
    if theta2_limits is not _KEEP:
        if d.n > 2:
            raise InputError("theta2_limits", theta2_limits, f"sets joint 2 of a 2-phalanx finger; this one has {d.n}",
                             "give the limits of every joint in the file's [finger] limits")
        lo, hi = (None, None) if theta2_limits is None else (float(x) for x in theta2_limits)
        d = dataclasses.replace(d, finger=Finger(d.l1, d.l2, lo, hi))
    return loads(_toml(f, d), "the changed finger")


def forces_along(finger, contact: int = 0, n: int = 361) -> tuple[np.ndarray, np.ndarray]:
    """(θ [rad], F [N]): every phalanx force (F (n, phalanges)) at one contact situation's k (``contact``: its index
    in the finger file) as the distal joint turns: θ2 over the range a 2-phalanx finger reaches, θ_n over joint n's
    limits (or 0..90°) for n phalanges, the other joints held at the contact's angles; NaN where a four-bar does
    not close.

    Examples:
        >>> theta, F = synth.forces_along("problems/fig5_tendon.toml")   # rad, N
        >>> F.shape == (theta.size, 2)                        # f1, f2 at each angle
        True
    """
    f = _finger(finger)
    c = _contact(f, contact)
    d = f.design
    if d.n == 2:
        th = theta2_samples(d, n)
        f1, f2 = d.forces(c.k1, c.k2, th)
        return th, np.column_stack([np.asarray(f1, float), np.broadcast_to(np.asarray(f2, float), th.shape)])
    th = np.linspace(*d.finger.joint_range(d.n), n)
    angles = np.tile(np.asarray(c.theta, float), (n, 1))
    angles[:, -1] = th
    if d.transmission.kind == "linkage":
        ok = np.all(d.transmission.closure_margin(d.finger, angles) > 1e-14, axis=0)
    else:
        ok = np.ones(n, bool)
    F = np.full((n, d.n), np.nan)
    if ok.any():
        F[ok] = d.contact_forces(np.tile(c.k, (int(ok.sum()), 1)), angles[ok])
    return th, F


def forces_vs_theta2(finger, contact: int = 0, n: int = 361) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θ2 [rad], f1 [N], f2 [N]) of a 2-phalanx finger: `forces_along`, as ``synth analyze --plot`` draws
    them.

    Examples:
        >>> th2, f1, f2 = synth.forces_vs_theta2("problems/fig5_tendon.toml")   # rad, N, N
        >>> th2.shape == f1.shape == f2.shape
        True
    """
    th, F = forces_along(finger, contact, n)
    if F.shape[1] != 2:
        raise InputError("finger", f"{F.shape[1]} phalanges", "has more forces than f1 and f2",
                         "use synth.forces_along (every phalanx force against the distal joint)")
    return th, F[:, 0].copy(), F[:, 1].copy()


def sketch(finger, contact: int | None = 0) -> Sketch:
    """Where each part of a finger of any n is [mm] at one of its contact situations (with the cylinder it wraps and
    the palm), for 2 phalanges the geometry ``synth analyze --plot`` draws; ``.svg()`` gives it as SVG. None: every
    joint at 0, no forces.

    Examples:
        >>> s = synth.sketch("problems/tendon_objects.toml")   # mm, at contact 0
        >>> s.svg().lstrip().startswith("<svg")
        True
    """
    f = _finger(finger)
    if contact is None or not f.contacts:
        return finger_sketch(f.design, None, None, None, f.palm)
    c = _contact(f, contact)
    obj = f.object_at(c)
    return finger_sketch(f.design, c, obj[1] if obj else None, obj[0] if obj else None, f.palm)


def _contact(f: FingerFile, i) -> Contact:
    if not f.contacts:  # as analyze --plot, for a file with none: mid-phalanx, straight
        d = f.design
        return Contact(d.l1 / 2, d.l2 / 2, 0.0) if d.n == 2 else \
            Contact(k=tuple(x / 2 for x in d.finger.lengths), theta=(0.0,) * d.n)
    if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(f.contacts):
        raise InputError("contact", i, f"is not the index of a contact situation (the file has {len(f.contacts)})",
                         f"give 0 to {len(f.contacts) - 1}")
    return f.contacts[i]


@dataclass(frozen=True)
class RequirementResult:
    """One requirement of a design: met or not, and ``value comparison required`` in ``unit`` (SI)."""

    name: str  #: e.g. "forces.min"
    met: bool
    value: float | None  #: the verified value [unit]
    comparison: str | None  #: ">=", ">", "<=", "<", "=="
    required: float | None  #: the bound [unit]
    unit: str  #: "N", "m", "rad" or "" (a pure number)
    hard: bool = True  #: soft requirements are reported, never enforced


@dataclass(frozen=True)
class DesignResult:
    """The outcome of `synth design`: a design verified by the analysis core, or why there is none.

    Examples:
        >>> res = synth.design("problems/design_infeasible.toml")
        >>> res.success, res.message.split(":")[0]           # the requirement that fails
        (False, 'forces.min')
    """

    success: bool  #: a verified design meets every hard requirement
    message: str  #: what was met, or the requirement that cannot be met and by how much
    status: str  #: the solver's own status (e.g. Solve_Succeeded, closed_form)
    solver: str  #: which solver gave the design
    iterations: int  #: solver iterations
    wall_time_s: float  #: solve time [s]
    isotropy_error: float | None  #: max |f1 − f2| over the targets [N], verified
    mu_star: float | None  #: verified μ*
    design: Design | None  #: the design (None when none was found)
    requirements: tuple[RequirementResult, ...]  #: each requirement as verified
    requirements_in: Requirements = field(repr=False, default=None)  #: what was asked
    verification: Verification | None = field(repr=False, default=None)  #: everything the analysis says of it
    outcome: Outcome | None = field(repr=False, default=None)  #: the synthesis: every solve, notes, parts, rounding
    warnings: tuple[str, ...] = ()  #: what the analysis of the design at its targets says a designer should not miss

    def to_dict(self) -> dict:
        """The JSON of `synth design --json` (SI), with the analysis's ``warnings``."""
        return self.outcome.to_dict(self.requirements_in) | {"warnings": list(self.warnings)}

    def finger_file(self) -> FingerFile:
        """The design with the targets it was verified at (contacts) and its cylinders and palm."""
        req = self.requirements_in
        cyl = [t for t in req.targets if isinstance(t, Cylinder)]
        cs = [Contact(k=t.k, theta=t.theta) for t in self.verification.targets if t.on_finger]
        return FingerFile(self.design, cs, default_box(self.design), objects=cyl, palm=req.palm,
                          workshop=req.build.workshop or Workshop(), name=req.name)

    def toml(self) -> str:
        """The finger file `synth design --out` writes as design.toml (its targets as contacts, its cylinders)."""
        req = self.requirements_in
        cs = [Contact(k=v.k, theta=v.theta) for t, v in zip(req.targets, self.verification.targets)
              if v.on_finger and not isinstance(t, Cylinder)]  # cylinders bring their own contacts
        return finger_toml(self.design, cs, [t for t in req.targets if isinstance(t, Cylinder)], req.palm,
                           workshop=req.build.workshop, name=req.name)

    def _repr_markdown_(self) -> str:
        head = "**design meets every hard requirement**" if self.success else f"**no design**: {self.message}"
        rows = [head, ""]
        if self.design is not None:
            rows.append("lengths " + ", ".join(f"{1e3 * x:.4g}" for x in self.design.finger.lengths) + " mm, "
                        f"{self.design.transmission.kind}; isotropy error {self.isotropy_error:.4g} N")
        rows += ["", "| requirement | met | value | bound |", "|---|---|---|---|"]
        rows += [f"| {r.name} | {'yes' if r.met else 'no'} | {'' if r.value is None else f'{r.value:.4g}'} {r.unit} | "
                 f"{r.comparison or ''} {'' if r.required is None else f'{r.required:.4g}'} {r.unit} |"
                 for r in self.requirements]
        return "\n".join(rows)


def not_requirements(given, req, command: str) -> InputError:
    """The error for something that is not a requirements set, in the user's words (a finger file, a Design), never
    an internal type's name."""
    if isinstance(req, FingerFile):
        return InputError("FILE" if isinstance(given, (str, Path)) else "requirements",
                          str(given) if isinstance(given, (str, Path)) else "a finger file",
                          "is a finger file (a finished design)",
                          f"use synth analyze (or robust, atlas, export, simulate) on it; synth {command} takes a "
                          "requirements file ([parameters], [[targets]]) or synth.Requirements(...)")
    what = "a Design (a finished design)" if isinstance(req, Design) else f"a {type(req).__name__} value"
    return InputError("requirements", what, "is not a requirements set",
                      "give synth.Requirements(...) or a requirements file's path; synth.analyze takes designs")


def design(requirements, progress=None, executor=None) -> DesignResult:
    """Requirements (or a requirements file's path) → a design verified by the analysis core.
    ``progress(done, total)``: exact μ* values computed for the μ* surrogate, when a requirement needs it.
    ``executor``: a concurrent.futures executor (e.g. a dask.distributed ``Client.get_executor()``) that enumerates
    a tendon catalogue of any size; the result does not depend on it.

    Examples:
        >>> res = synth.design("problems/design_tendon_iop.toml")   # the paper's tendon IOP, eq. (6)
        >>> res.success, res.isotropy_error < 1e-9           # N: f1 = f2 at the target
        (True, True)
        >>> [r.name for r in res.requirements if not r.met]
        []
    """
    req = load(requirements) if isinstance(requirements, (str, Path)) else requirements
    if not isinstance(req, Requirements):
        raise not_requirements(requirements, req, "design")
    nlp_rows(req)  # a cascade NLP too large to build stops here, before any work
    out = synthesize(req, progress, executor)
    final, r, ver = out.req or req, out.result, out.verification
    d = None if "buildable" in ver.requirements else final.design(r.x)  # "buildable": no design at x
    reqs = tuple(RequirementResult(k, c.met, c.value, c.comparison, c.required, c.unit, c.hard)
                 for k, c in ver.requirements.items())
    iso = ver.isotropy_error if math.isfinite(ver.isotropy_error) else None
    message = out.message or ("every hard requirement is met" if out.success else "")
    res = DesignResult(out.success, message, r.status, r.solver, r.n_iter, r.wall_time_s, iso, ver.mu_star, d,
                       reqs, final, ver, out)
    if d is None:
        return res
    f = res.finger_file()  # the closing sequence, clearance, ejection and the transmission angle at the targets
    a = analysis_of.analyze(d, f.contacts, None, objects=f.objects, palm=f.palm, plane=False,
                            flange=flange_of(f.workshop))
    return replace(res, warnings=a.design_warnings())


def nlp_rows(req: Requirements) -> int:
    """About the constraint rows of the NLP of an n-phalanx requirements set, counted without building it: the
    targets' forces, contacts and closing paths, the cascade's closure (and drive) over the range grid, and with a
    palm and no cylinder target the palm over a 6^(n−1) grid; :class:`synth.model.errors.CapReached` over
    :data:`synth.model.limits.NLP_ROWS`. A 2-phalanx NLP is small (its θ2 grid)."""
    n = req.n
    if n == 2:
        return 0
    from ..synthesis.blocks import CLEARANCE_SAMPLES, CLOSE_POINTS, PALM_PATH
    from ..synthesis.requirements import RANGE_NLP

    t = len(req.targets)
    rows = t * (4 * n + n * n + (n - 1) * CLOSE_POINTS)
    if req.transmission == "linkage":
        rows += grid_rows(n - 1, RANGE_NLP) * (n - 1) * (3 if req.drive else 1)
    if req.palm is not None:
        rows += t * (n - 1) * PALM_PATH * n * CLEARANCE_SAMPLES
        if not any(isinstance(x, Cylinder) for x in req.targets):
            rows += grid_rows(n - 1, PALM_PATH ** (n - 1)) * n * CLEARANCE_SAMPLES
    check_cost("NLP_ROWS", rows, f"the NLP of {n} phalanges ({t} targets"
               + (", a palm over the whole range" if req.palm is not None else "") + ") would have about this many "
               "constraint rows", "design fewer phalanges, or with cylinder targets instead of the palm's whole "
               "range" if req.palm is not None else "design fewer phalanges or fewer targets")
    return rows


def simulate(design, contacts=None, fates: int = 0, seed: int = 0, grasp: bool = False,
             meshes: str | Path | None = None) -> Simulation:
    """Check a finger in MuJoCo: forces at its contacts, ``fates`` starts of the grasp-state plane, and with
    ``grasp`` the closing sequence on each of its cylinders; ``meshes``: an STL export's directory, whose solids'
    masses and inertias the model carries.

    Examples:
        >>> sim = synth.simulate("problems/fig5_tendon.toml")   # MuJoCo (the sim extra): its contacts
        >>> sim.agrees                                        # within 1e-4 of eq. (2)
        True
    """
    f = _finger(design)
    cs = f.contacts if contacts is None else _contacts(f.design, contacts)
    if not (isinstance(fates, int) and 0 <= fates <= 100_000):
        raise InputError("fates", fates, "must be a whole number from 0 to 100000", "e.g. 200")
    if grasp and not f.objects:
        raise InputError("grasp", True, "needs a cylinder to close on", "give a finger file with [[objects]]")
    ms = read_meshes(meshes, f.design) if meshes is not None else None
    return run_simulation(f.design, cs, fates, seed, objects=f.objects, palm=f.palm, grasp=grasp, meshes=ms)[0]


EXPORT_FORMATS = {".xml": "mjcf", ".svg": "svg", ".dxf": "dxf", ".pdf": "pdf", ".step": "step", ".stp": "step",
                  ".stl": "stl"}
DIRECTORY_FORMATS = ("stl",)  # --out is a directory


def export(design, path: str | Path, theta2: float | None = None, fmt: str | None = None,
           source: str | None = None, pose: str | None = None, meshes: str | Path | None = None,
           parts: bool = False, progress=None) -> Path:
    """Write a finger as a MuJoCo model (``.xml``), a dimensioned drawing (``.svg``, ``.dxf``, ``.pdf``; DXF needs the
    ``dxf`` extra) at its first contact's pose or at θ2 [rad] (2 phalanges; one the finger reaches), a STEP assembly
    (``.step``) or one STL per printed part and ``parts.json`` into the directory ``path`` (``fmt="stl"``); STEP and
    STL need the ``cad`` extra. The format follows the extension, or ``fmt`` ("mjcf", "svg", "dxf", "pdf", "step",
    "stl"), which must not contradict it. ``source`` names the file in the drawing's title block (default: the path
    given as ``design``). ``pose``: the STEP assembly's, "open" (every joint at the reference pose without contacts)
    or "contact" / "contact N" (default: the first contact, else open). ``meshes``: an STL export's directory,
    whose solids the MuJoCo model carries (mesh geoms, masses and inertias). ``parts``: drawings of every printed
    part, one file each, into the directory ``path``. ``progress(text)`` hears what a STEP or STL export is
    doing. Returns the file written (``parts.json`` for STL, the directory for part drawings).

    Examples:
        >>> import pathlib, tempfile
        >>> out = pathlib.Path(tempfile.mkdtemp())
        >>> synth.export("problems/linkage_spring.toml", out / "finger.svg").suffix    # a drawing in mm
        '.svg'
        >>> synth.export("problems/linkage_spring.toml", out / "finger.xml").suffix    # a MuJoCo model
        '.xml'
    """
    f = _finger(design)
    path = Path(path)
    if theta2 is not None and f.design.n > 2:
        drawn_pose(f.design, theta2=theta2)  # refused whatever the format: θ2 is no pose of n phalanges
    by_ext = EXPORT_FORMATS.get(path.suffix.lower())
    if fmt in DIRECTORY_FORMATS or parts:
        if path.suffix and by_ext is not None:
            raise InputError("--out", str(path), f"is a {path.suffix} file; "
                             f"{'part drawings' if parts else 'the ' + fmt + ' parts (one file each and parts.json)'} "
                             "go into a directory", f"give a directory, e.g. --out {path.stem}")
        by_ext = None
    if fmt is not None and by_ext is not None and fmt != by_ext:
        ext = next(e for e, k in EXPORT_FORMATS.items() if k == fmt)
        raise InputError("--out", str(path), f"is a {path.suffix} file but the format is {fmt}",
                         f"use --format {by_ext}, or --out {path.with_suffix(ext).name}")
    fmt = fmt or by_ext
    if fmt in DIRECTORY_FORMATS and path.suffix.lower() in EXPORT_FORMATS:
        raise InputError("--out", str(path), f"is a {path.suffix} file; the {fmt} parts (one file each and parts.json) "
                         "go into a directory", f"give a directory, e.g. --out {path.stem}")
    if fmt is None:
        raise InputError("path", str(path), "has no export format",
                         "end it in .xml (MJCF), .svg, .dxf, .pdf or .step, or give fmt='stl' and a directory")
    if meshes is not None and fmt != "mjcf":
        raise InputError("--meshes", str(meshes), "belongs to the MuJoCo model", "use it with --format mjcf")
    if pose is not None and fmt not in ("step", "stl"):
        raise InputError("--pose", pose, "poses the STEP assembly", "use it with --format step")
    if parts and fmt not in ("svg", "dxf", "pdf"):
        raise InputError("--parts", True, "draws the printed parts", "use it with --format svg, dxf or pdf")
    if fmt in DIRECTORY_FORMATS or parts:
        target = out_dir(str(path), "--out")
    else:
        target = out_file(str(path), "path")
    if fmt == "mjcf":
        ms = read_meshes(meshes, f.design) if meshes is not None else None
        return write_text(path, mjcf_string(f.design, f.contacts, f.objects, f.palm, meshes=ms,
                                            mesh_base=str(path.resolve().parent)))
    title = {"file": _printable(source or (Path(design).name if isinstance(design, (str, Path)) else "-")),
             "date": datetime.date.today().isoformat(), "version": __version__}
    if fmt in ("step", "stl"):
        return _solids(f, target, fmt, pose, progress)
    lay = layout(f.design, f.workshop, f.contacts, f.objects, f.palm)
    if parts:
        return write_part_drawings(lay, fmt, target, title)
    theta = drawn_pose(f.design, f.contacts, theta2)
    return atomic(path, lambda tmp: write(f.design, theta, fmt, tmp, title, lay))


def solid_pose(f: FingerFile, pose: str | None) -> dict:
    """The joint angles a STEP assembly is posed at: ``{"name", "theta"}`` for "open", "contact" or "contact N"
    (default: the first contact, else open)."""
    if pose is None:
        pose = "contact" if f.contacts else "open"
    words = str(pose).split()
    if words == ["open"]:
        return {"name": "open", "theta": reference_pose(f.design)}
    if words and words[0] == "contact" and len(words) <= 2:
        if not f.contacts:
            raise InputError("--pose", pose, "needs a contact, and the file has none", 'use --pose open')
        try:
            i = int(words[1]) if len(words) == 2 else 0
        except ValueError:
            i = -1
        if not 0 <= i < len(f.contacts):
            raise InputError("--pose", pose, f"is not a contact of the file (it has {len(f.contacts)})",
                             f'give "contact 0" to "contact {len(f.contacts) - 1}", or "open"')
        return {"name": f"contact {i}", "theta": np.asarray(f.contacts[i].theta, float)}
    raise InputError("--pose", pose, "is not a pose", 'give "open", "contact" or "contact N"')


def _solids(f: FingerFile, target: Path, fmt: str, pose: str | None, progress) -> Path:
    """STEP or STL export: the layout (workshop data checked first), then the solids (build123d)."""
    p = solid_pose(f, pose)
    lay = layout(f.design, f.workshop, f.contacts, f.objects, f.palm)
    say = progress or (lambda text: None)
    say("loading build123d (OpenCascade)")
    from ..exports import cad

    cad.load()
    b = cad.build(lay, say)
    if fmt == "step":
        say(f"writing the assembly at {p['name']}")
        return atomic(target, lambda tmp: cad.step(b, p["theta"], tmp))
    return cad.write_stl_dir(b, target, p, say)


def parts_layout(finger):
    """The printed parts of a finger (a finger file, its path, a Design or a DesignResult) at its ``[build]``
    workshop data: `synth.exports.parts.Layout` (part profiles, pins, springs, the tendon), without build123d.

    Examples:
        >>> lay = synth.parts_layout("problems/linkage_spring.toml")   # default [build]: 3 mm plates and pins
        >>> [p.name for p in lay.parts]
        ['base', 'proximal', 'distal', 'crank', 'coupler', 'output']
    """
    f = _finger(finger)
    return layout(f.design, f.workshop, f.contacts, f.objects, f.palm)


def _printable(text: str) -> str:
    """Text for a title block: control characters and lone surrogates (which XML cannot hold) as U+FFFD."""
    import unicodedata

    return "".join("\ufffd" if unicodedata.category(c) in ("Cc", "Cs") else c for c in str(text))


def robust(finger, samples: int = 2000, seed: int = 12345, progress=None, executor=None) -> RobustResult:
    """Monte Carlo, worst case and ranked sensitivities of a finger file with a ``[tolerances]`` table.
    ``progress(done, total)``: the samples whose μ* is computed; ``executor``: a concurrent.futures executor for
    their μ* (e.g. a dask.distributed ``Client.get_executor()``); the results do not depend on it.

    Examples:
        >>> r = synth.robust("problems/robust_linkage.toml", samples=64)   # its [tolerances]: ±0.1 mm, ±0.5 deg
        >>> p = r.probability["forces_positive"]
        >>> 0 <= p.ci95[0] <= p.probability <= p.ci95[1] <= 1
        True
    """
    if isinstance(samples, bool) or not (isinstance(samples, int) and MIN_SAMPLES <= samples <= MAX_SAMPLES):
        raise InputError("samples", samples, f"must be a whole number from {MIN_SAMPLES} to {MAX_SAMPLES}", "e.g. 2000")
    f = _finger(finger)
    if not f.contacts:
        raise InputError("contacts", None, "the file has none: robust samples the forces at each contact situation",
                         "add a [[contacts]] table (or an [[objects]] cylinder)")
    robust_cost(f, samples)
    return robust_report(f, samples, seed, progress, executor)


def robust_cost(f: FingerFile, samples: int) -> int:
    """The cells `robust` of a cascade would fill: (samples + corners + 1) × range-grid configurations ×
    stages; `synth.model.errors.CapReached` over `synth.model.limits.ROBUST_CELLS` (before any
    work). Tendon fingers and 2-phalanx four-bars have no range grid: their cost is the samples."""
    d = f.design
    if d.n == 2 or d.transmission.kind != "linkage":
        return samples
    from ..synthesis.tolerance import CORNERS_MAX, Toleranced

    tol = Toleranced.of_file(f)
    q = len(tol.names)
    cells = (samples + (2 ** q if q <= CORNERS_MAX else 2 * q) + 1) * len(tol.grid) * (d.n - 1)
    check_cost("ROBUST_CELLS", cells, f"synth robust of {d.n} phalanges: (samples + {q} values' corners) x "
               f"{len(tol.grid)} range configurations x {d.n - 1} stages",
               "give fewer --samples or fewer toleranced values, or fewer phalanges")
    return cells


def pareto(requirements, objectives, points: int = 11, progress=None) -> ParetoFront:
    """The front of ``objectives`` (e.g. ``("isotropy_error", "length")`` or ``"isotropy_error,length"``)
    under a requirements set's hard requirements, every point verified.

    Examples:
        >>> front = synth.pareto("problems/pareto_tendon.toml", "isotropy_error,length", points=3)
        >>> len(front.points) >= 2 and front.success
        True
    """
    req = load(requirements) if isinstance(requirements, (str, Path)) else requirements
    if not isinstance(req, Requirements):
        raise not_requirements(requirements, req, "pareto")
    names = parse_objectives(objectives if isinstance(objectives, str) else ",".join(objectives))
    if not (isinstance(points, int) and 2 <= points <= 101):
        raise InputError("points", points, "must be a whole number from 2 to 101", "e.g. 11")
    return front(req, names, points, progress)


def atlas(finger, vary, metric: str = "mu_star", resolution: int | None = None, executor=None,
          progress=None) -> Atlas:
    """Sweep one or two parameters of a finger, e.g. ``vary=["r2/r1=0.05:0.95:91", "l2/l1=0.3:2:86"]`` or
    ``"lengths[1]=25mm:35mm:3"`` (the syntax of ``--vary``), and map ``metric``. μ* (2 phalanges) comes from the
    circle quadrature unless ``resolution`` (k2 cells of the grid) is given. ``executor``: a concurrent.futures
    executor (default: a process pool).

    Examples:
        >>> at = synth.atlas("problems/fig5_tendon.toml", ["l2/l1=0.5:1:3"], metric="closing_ejection_free")
        >>> at.x.tolist(), at.values.shape
        ([0.5, 0.75, 1.0], (1, 3))
    """
    f = _finger(finger)
    return run_atlas(f, atlas_axes(vary, resolution, f.design), metric, resolution, executor, progress)


def report_pdf(finger, path: str | Path, title: str | None = None) -> Path:
    """`synth analyze --report` / `synth design --report`: a design-review PDF of a finger (a finger file, its path,
    or a `DesignResult`) written to ``path``: key numbers with what each means, the checks met or not (a
    design's requirements, or the analysis's own checks), the warnings, the finger at every contact and object,
    the forces against θ2 with the force bounds, the grasp-state plane; the title (default: the file's name or
    the design), the version and the date.

    Examples:
        >>> import pathlib, tempfile
        >>> p = synth.report_pdf("problems/fig5_tendon.toml", pathlib.Path(tempfile.mkdtemp()) / "review.pdf")
        >>> p.read_bytes()[:4]
        b'%PDF'
    """
    f = _finger(finger)
    path = Path(path)
    if path.suffix.lower() != ".pdf":
        raise InputError("--report", str(path), "must be a .pdf file", "e.g. --report report.pdf")
    out_file(str(path), "--report")
    a = analyze(f)
    d = f.design
    if d.n > 2:
        kind = f"{d.n}-phalanx {d.transmission.kind} finger"
    else:
        kind = f"{d.transmission.kind} finger, l1 = {1e3 * d.l1:.4g} mm, l2 = {1e3 * d.l2:.4g} mm"
    if isinstance(finger, DesignResult):
        req = finger.requirements_in
        checks, bounds = design_checks(finger), (req.force_min, req.force_max)
        name = title or ((f"{req.name}: " if req.name else "") +
                         (f"design: {kind}" if finger.success else f"no design; the closest: {kind}"))
        verdict = (f"A design that meets every hard requirement: {kind}." if finger.success else
                   f"NO DESIGN: {finger.message}. Below: the closest design found, {kind}.")
    else:
        checks, bounds = analysis_checks(a), (None, None)
        name = title or (report_title(finger, f.name) if isinstance(finger, (str, Path)) else f.name or kind)
        verdict = kind[0].upper() + kind[1:] + "."
    meta = f"synth {__version__}, {datetime.date.today().isoformat()}; SI values shown in mm, deg, N"
    from ..analysis.analysis import NOT_COVERED
    from ..plots import figures  # matplotlib: 0.3 s to import, only for figures

    notes = a.warnings if d.n == 2 else NOT_COVERED
    return figures.report_pdf(f, a, key_numbers(a), name, path, checks, notes, meta, bounds, verdict)


def analysis_plots(finger, out_dir, fmt: str = "png", bounds=(None, None)) -> list[Path]:
    """`synth analyze --plot DIR`: the figures of a finger (a finger file, its path, a Design or a DesignResult) into
    ``out_dir`` in ``fmt`` (png, svg, pdf); the paths written."""
    from ..plots import figures

    f = _finger(finger)
    return figures.analysis_plots(f, analyze(f), out_dir, fmt, bounds)
