"""Solids of the parts (:mod:`synth.exports.parts`) with build123d (OpenCascade, ``pip install -e '.[cad]'``):
a STEP assembly posed at a contact (or open), one STL per printed part in its own frame, and ``parts.json``, the
bill of materials. build123d is imported here alone, inside the functions; solids are built in mm (STEP and STL
are in mm, as CAD tools and slicers expect) and reported in SI.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model.errors import InputError
from ..version import __version__
from .parts import (
    STEEL,
    ArcSlot,
    Capsule,
    Circle,
    Layout,
    Part,
    Rect,
    Sector,
    bom_hardware,
    describe,
    tendon_length,
    transmission_dict,
)

MM = 1e3
STL_TOLERANCE = 0.005  # mm: chord deviation of the STL facets
STL_ANGLE = 0.1  # rad


def _bd():
    try:
        import build123d
    except ImportError:
        raise InputError("--format", "step/stl", "needs build123d, which is not installed",
                         "install the extra: pip install -e '.[cad]'") from None
    return build123d


def load():
    """Import build123d (a few seconds, OpenCascade's libraries); InputError naming the extra when it is missing."""
    return _bd()


def _sketch(shape):
    """One planar profile (m) as a build123d sketch (mm)."""
    bd = _bd()
    if isinstance(shape, Circle):
        return bd.Pos(shape.c[0] * MM, shape.c[1] * MM) * bd.Circle(shape.r * MM)
    if isinstance(shape, Rect):
        return bd.Pos((shape.x0 + shape.x1) / 2 * MM, (shape.y0 + shape.y1) / 2 * MM) * bd.Rectangle(
            (shape.x1 - shape.x0) * MM, (shape.y1 - shape.y0) * MM)
    if isinstance(shape, Capsule):
        (px, py), (qx, qy) = shape.p, shape.q
        length = math.hypot(qx - px, qy - py)
        if length < 1e-9:
            return bd.Pos(px * MM, py * MM) * bd.Circle(shape.r * MM)
        ang = math.degrees(math.atan2(qy - py, qx - px))
        return bd.Pos((px + qx) / 2 * MM, (py + qy) / 2 * MM) * bd.Rot(0, 0, ang) * bd.SlotCenterToCenter(
            length * MM, 2 * shape.r * MM)
    if isinstance(shape, Sector):
        return _sector(shape.c, shape.r0, shape.r1, shape.a0, shape.a1)
    if isinstance(shape, ArcSlot):
        out = _sector(shape.c, shape.rho - shape.w / 2, shape.rho + shape.w / 2, shape.a0, shape.a1)
        for a in (shape.a0, shape.a1):
            out = out + bd.Pos((shape.c[0] + shape.rho * math.cos(a)) * MM,
                               (shape.c[1] + shape.rho * math.sin(a)) * MM) * bd.Circle(shape.w / 2 * MM)
        return out
    raise TypeError(shape)


def _sector(c, r0, r1, a0, a1):
    """The annulus r0..r1 [m] about c between the angles a0 < a1 [rad], as a sketch (mm)."""
    bd = _bd()
    ring = bd.Pos(c[0] * MM, c[1] * MM) * bd.Circle(r1 * MM)
    if r0 > 0:
        ring = ring - bd.Pos(c[0] * MM, c[1] * MM) * bd.Circle(r0 * MM)
    k = max(2, math.ceil((a1 - a0) / (math.pi / 8)))
    far = 2 * r1 / math.cos(math.pi / 16)
    pts = [(c[0] * MM, c[1] * MM)] + [((c[0] + far * math.cos(a)) * MM, (c[1] + far * math.sin(a)) * MM)
                                      for a in np.linspace(a0, a1, k + 1)]
    return ring & bd.Polygon(*pts, align=None)


def solid(part: Part):
    """The solid of one part in its frame (mm): each slab's profile extruded over its z range, fused, less its rods."""
    bd = _bd()
    out = None
    for sl in part.slabs:
        sk = None
        for s in sl.add:
            sk = _sketch(s) if sk is None else sk + _sketch(s)
        for s in sl.cut:
            sk = sk - _sketch(s)
        body = bd.Pos(0, 0, sl.z0 * MM) * bd.extrude(sk, (sl.z1 - sl.z0) * MM)
        out = body if out is None else out + body
    for r in part.rods:
        if math.dist(r.p, r.q) > 1e-9:  # a channel run of no length cuts nothing
            out = out - _rod(r.p, r.q, r.d)
    out = _one_solid(out, part.name)
    out.label = part.name
    return out


def _rod(p, q, d, d_in: float = 0.0):
    """A round rod (or a tube with bore d_in) of diameter d [m] from p to q [m] (mm)."""
    bd = _bd()
    p, q = np.asarray(p, float) * MM, np.asarray(q, float) * MM
    axis = q - p
    length = float(np.linalg.norm(axis))
    plane = bd.Plane(origin=tuple(p), z_dir=tuple(axis / length))
    out = bd.Solid.make_cylinder(d / 2 * MM, length, plane)
    if d_in > 0:
        out = out - bd.Solid.make_cylinder(d_in / 2 * MM, length, plane)
    return out


def _one_solid(shape, name: str):
    """The single solid of a fused shape (a part in several pieces is a bug of the layout)."""
    bd = _bd()
    solids = shape.solids()
    if len(solids) != 1:
        vols = sorted((s.volume for s in solids), reverse=True)
        raise RuntimeError(f"the {name} came out in {len(solids)} pieces ({', '.join(f'{v:.3g}' for v in vols)} mm^3)")
    return bd.Solid(solids[0].wrapped) if not isinstance(solids[0], bd.Solid) else solids[0]


def hardware_solid(h):
    """A pin, spacer or spring coil in its host's frame (mm)."""
    s = _rod((h.at[0], h.at[1], h.z0), (h.at[0], h.at[1], h.z1), h.d, h.d_in)
    s.label = h.name
    return s


@dataclass(frozen=True)
class MassProperties:
    """Of a solid at a density: volume [m³], mass [kg], centre of mass [m] and inertia about it [kg·m²], in the
    part's frame."""

    volume: float
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]


def mass_properties(s, density: float) -> MassProperties:
    """Volume, mass, centre of mass and the inertia tensor about it of a solid (mm) at ``density`` [kg/m³]."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(s.wrapped, g)
    v = g.Mass() * 1e-9
    c = g.CentreOfMass()
    m = g.MatrixOfInertia()
    inertia = tuple(tuple(m.Value(i, j) * 1e-15 * density for j in (1, 2, 3)) for i in (1, 2, 3))
    return MassProperties(v, v * density, (c.X() / MM, c.Y() / MM, c.Z() / MM), inertia)


@dataclass(frozen=True)
class Built:
    """The solids of a layout (mm, part frames) and their mass properties, with the time each took [s]."""

    layout: Layout
    solids: dict
    hardware: dict
    props: dict  # name → MassProperties
    seconds: dict


def build(lay: Layout, say=None) -> Built:
    """Every part's solid and mass properties; ``say(text)`` hears what is being built."""
    solids, props, secs, hw = {}, {}, {}, {}
    for k, p in enumerate(lay.parts, 1):
        if say:
            say(f"building {p.name} ({k}/{len(lay.parts)})")
        t0 = time.perf_counter()
        solids[p.name] = solid(p)
        props[p.name] = mass_properties(solids[p.name], lay.workshop.density)
        secs[p.name] = time.perf_counter() - t0
    for h in lay.hardware:
        hw[h.name] = hardware_solid(h)
        props[h.name] = mass_properties(hw[h.name], STEEL)
    return Built(lay, solids, hw, props, secs)


def placed(b: Built, theta):
    """Every solid (parts and hardware) at joint angles θ (n,) [rad], in the base frame (mm): name → solid."""
    bd = _bd()
    fr = b.layout.frames(theta)
    out = {}
    for name, s in b.solids.items():
        x, y, a = fr[name]
        out[name] = bd.Pos(x * MM, y * MM, 0) * bd.Rot(0, 0, math.degrees(a)) * s
        out[name].label = name
    for h in b.layout.hardware:
        x, y, a = fr[h.host]
        out[h.name] = bd.Pos(x * MM, y * MM, 0) * bd.Rot(0, 0, math.degrees(a)) * b.hardware[h.name]
        out[h.name].label = h.name
    return out


def step(b: Built, theta, path: str | Path) -> Path:
    """The assembly at joint angles θ [rad] as a STEP file (mm), one named solid per part, pin, spacer and spring."""
    bd = _bd()
    children = list(placed(b, theta).values())
    asm = bd.Compound(children=children)
    asm.label = "synth_finger"
    bd.export_step(asm, str(path))
    return Path(path)


def stl(s, path: str | Path) -> Path:
    """One solid as a binary STL (mm)."""
    _bd().export_stl(s, str(path), tolerance=STL_TOLERANCE, angular_tolerance=STL_ANGLE)
    return Path(path)


def parts_json(b: Built, files: dict, pose: dict) -> dict:
    """The bill of materials and the files: ``parts`` (name, file, volume_m3, mass_kg, pins in the part frame [m],
    com_m, inertia_kg_m2 about the centre of mass, body), ``hardware`` (pins d × L, spacers, springs), ``springs``,
    ``pulleys``, ``tendon``, ``workshop`` and ``pose``; SI."""
    lay = b.layout
    d = lay.design
    parts = []
    for p in lay.parts:
        mp = b.props[p.name]
        parts.append({"name": p.name, "kind": p.kind, "what": p.what, "file": files.get(p.name), "body": p.body,
                      "material": "printed", "density_kg_m3": lay.workshop.density, "volume_m3": mp.volume,
                      "mass_kg": mp.mass, "com_m": list(mp.com), "inertia_kg_m2": [list(r) for r in mp.inertia],
                      "pins": [{"name": q.name, "center_m": list(q.at), "diameter_m": q.diameter, "bore_m": q.bore}
                               for q in p.pins],
                      "z_m": [min(s.z0 for s in p.slabs), max(s.z1 for s in p.slabs)]})
    hw = bom_hardware(lay)
    for row in hw:
        mp = b.props[row["name"]]
        row |= {"com_m": list(mp.com), "inertia_kg_m2": [list(r) for r in mp.inertia], "mass_kg": mp.mass}
    tendon = None
    if lay.tendon is not None:
        tendon = dict(lay.tendon) | {"length_at_pose_m": tendon_length(d, pose["theta"], lay.tendon)}
    pulleys = []
    if d.transmission.kind == "tendon":
        for j, r in enumerate(d.transmission.radii, 1):
            name = f"pulley{j}"
            pulleys.append({"joint": j, "radius_m": r, "part": name if any(p.name == name for p in lay.parts) else None,
                            "kind": "idler" if any(p.name == name for p in lay.parts) else "the joint pin"})
    return {"synth": __version__, "units": "SI (m, kg, kg*m^2); STL and STEP files in mm",
            "frames": "each part in the frame of its MuJoCo body (docs/parts.md)",
            "workshop": lay.workshop.to_dict(), "depth_m": lay.depth, "width_m": lay.width,
            "design": {"lengths_m": list(d.finger.lengths), "kind": d.transmission.kind,
                       "transmission": transmission_dict(d)},
            "pose": {"name": pose["name"], "theta_rad": [float(x) for x in pose["theta"]]},
            "reference_theta_rad": list(lay.reference),
            "link_layers": lay.link_layers, "parts": parts, "hardware": hw,
            "springs": [s.to_dict() for s in lay.springs], "pulleys": pulleys, "tendon": tendon,
            "notes": describe(lay), "files": sorted(v for v in files.values() if v)}


def write_stl_dir(b: Built, out_dir: Path, pose: dict, say=None) -> Path:
    """One STL per printed part in ``out_dir`` (its own frame, mm) and ``parts.json``; written to temporary names
    and renamed."""
    from ..files.output import atomic

    files = {}
    for p in b.layout.parts:
        if say:
            say(f"writing {p.name}.stl")
        name = f"{p.name}.stl"
        atomic(out_dir / name, lambda tmp, s=b.solids[p.name]: stl(s, tmp))
        files[p.name] = name
    js = parts_json(b, files, pose)
    js["files"] = sorted(files.values()) + ["parts.json"]
    atomic(out_dir / "parts.json", lambda tmp: Path(tmp).write_text(json.dumps(js, indent=1) + "\n"))
    return out_dir / "parts.json"


def intersections(solids: dict, tol: float = 1e-3) -> dict:
    """Volume [m³] common to each pair of solids (name → solid, mm) whose boxes overlap, where it exceeds ``tol``
    [mm³]: an empty dict means that no two meet."""
    names = list(solids)
    boxes = {k: solids[k].bounding_box() for k in names}
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            A, B = boxes[a], boxes[b]
            if (A.min.X > B.max.X or B.min.X > A.max.X or A.min.Y > B.max.Y or B.min.Y > A.max.Y
                    or A.min.Z > B.max.Z or B.min.Z > A.max.Z):
                continue
            common = solids[a] & solids[b]
            v = sum(s.volume for s in common.solids()) if common is not None else 0.0
            if v > tol:
                out[(a, b)] = v * 1e-9
    return out
