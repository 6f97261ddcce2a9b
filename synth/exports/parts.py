"""The finger's parts as a workshop makes them: every printed part as planar profiles extruded over layers along the
pins (z), with its bores, slots, channels and seats; the pins, spacers and springs; the bill of materials. Numbers
only: :mod:`synth.exports.cad` turns this layout into solids (build123d), and the drawings draw its outlines.

How a solid maps to the model (docs/parts.md):

- **Frames.** Each part is laid out in its own frame, the frame of the MuJoCo body it belongs to
  (:mod:`synth.exports.mjcf`): phalanx i and its pulley in phalanx i's (origin joint i, x along the phalanx line to
  joint i + 1, y towards the object, z along the pins, z = 0 the finger's mid-plane); the base in the base frame; a
  crank at its pivot with x to its pin A; a coupler at A with x to B; a cascade's rocker at its joint with x to the
  next stage's A; the last output link in phalanx n's frame, its pin B at (c cos ψ, −c sin ψ). Pin positions come
  from :func:`synth.analysis.interference.design_parts` at the reference pose, so they are the design's.
- **The contact face** is the phalanx line y = 0; each phalanx lies behind it (y < 0), D deep. The joint pins lie on
  that line, so a knuckle stands proud of the face by its boss radius, and a tendon's pulleys by their flange
  radius (the model's pulley discs).
- **Layers along z** (t the plate thickness, g the fit clearance): the middle layer P (|z| ≤ t/2: pulleys, the tendon
  at z = 0), inner cheeks S1 and outer cheeks S2 on both sides. At joint i, phalanx i − 1 (or the base) holds the pin
  in its outer cheeks, phalanx i in its inner cheeks, the pulley sits between them: the finger is 5 t + 4 g wide. A
  four-bar's links lie outside on +z, one layer each (t, a gap g apart), chosen so that no two links of one layer meet
  over the range.
- **Stops.** A joint with limits has a steel stop pin in the inner cheeks of the distal part running in an arc slot of
  the proximal part's outer cheeks: the pin touches the slot's ends exactly at θ_min and θ_max.
- **Springs.** A torsion spring at a joint sits in a counterbore of the proximal part's −z outer cheek round the pin;
  its legs hook into a hole in each part, placed so that the spring is free at the design's neutral angle.
- **Tendon.** Over each pulley's top (an idler on the pin, or the pin itself where the radius leaves no room), down
  into a channel inside the phalanx at depth D/2, anchored in a knot pocket of the distal phalanx; into the base
  through a channel at x = −r1.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from ..analysis.interference import design_parts
from ..files.catalogues import load as load_catalogue
from ..files.workshop import RANGES, Workshop
from ..model.design import Design
from ..model.errors import InputError
from ..model.finger import cylinder_situation, range_grid
from ..model.units import fmt
from .mjcf import Names, joint_range, reference_pose

STEEL = 7850.0  # kg/m³: pins, spacers and springs
E_WIRE, S_WIRE = 207e9, 1600e6  # music wire: Young's modulus [Pa], allowable bending stress [Pa] (the catalogue's)
WIRES = (0.2e-3, 0.25e-3, 0.3e-3, 0.35e-3, 0.4e-3, 0.45e-3, 0.5e-3, 0.55e-3, 0.6e-3, 0.7e-3, 0.8e-3, 0.9e-3, 1e-3,
         1.2e-3, 1.5e-3, 2e-3)  # music-wire diameters [m] a spring is designed from
BASE_LENGTH = 20e-3  # [m] the base block behind the first joint's cheeks
MOUNT_HOLE = 3.4e-3  # [m] M3 clearance holes through the base
MIN_BLIND = 0.5e-3  # [m] the least depth of a blind hole or a spring's seat
PIN_TOL = 1e-5  # [m] a tendon runs on its pin where the pulley radius is pin/2 + tendon/2 to this


def mm(x: float) -> str:
    return f"{x * 1e3:.4g} mm"


# -- planar profiles -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Circle:
    c: tuple[float, float]
    r: float


@dataclass(frozen=True)
class Rect:
    x0: float
    x1: float
    y0: float
    y1: float


@dataclass(frozen=True)
class Capsule:
    """A plate round the segment p→q with half-width (and end radius) r."""

    p: tuple[float, float]
    q: tuple[float, float]
    r: float


@dataclass(frozen=True)
class Sector:
    """The annulus r0..r1 about c between the angles a0 < a1 [rad]."""

    c: tuple[float, float]
    r0: float
    r1: float
    a0: float
    a1: float


@dataclass(frozen=True)
class ArcSlot:
    """A slot of width w along the arc of radius rho about c from a0 to a1 [rad], round ends."""

    c: tuple[float, float]
    rho: float
    a0: float
    a1: float
    w: float


@dataclass(frozen=True)
class Slab:
    """Material between z0 and z1 [m]: the union of ``add`` minus ``cut``."""

    z0: float
    z1: float
    add: tuple
    cut: tuple = ()


@dataclass(frozen=True)
class Rod:
    """A round cut (or solid) of diameter d from p to q, 3-D points [m] in the part frame."""

    p: tuple[float, float, float]
    q: tuple[float, float, float]
    d: float


@dataclass(frozen=True)
class Pin:
    """A pin's centre in its part's frame [m] (x, y, and z at the middle of the bore in that part), its diameter and
    the bore's."""

    name: str
    at: tuple[float, float, float]
    diameter: float
    bore: float


@dataclass(frozen=True)
class Part:
    """One printed part: ``body`` the MuJoCo body it is fixed to; ``slabs`` its material; ``rods`` round cuts (the
    tendon's channel and pocket, blind holes); ``pins`` its bores."""

    name: str
    kind: str  # phalanx, base, pulley, crank, coupler, rocker, output
    body: str
    slabs: tuple[Slab, ...]
    rods: tuple[Rod, ...] = ()
    pins: tuple[Pin, ...] = ()
    what: str = ""


@dataclass(frozen=True)
class Hardware:
    """A bought part in a printed part's frame (``host``): a tube of outer diameter ``d`` (inner ``d_in``, 0 for a
    pin) on the axis at ``at`` from z0 to z1 [m], steel."""

    name: str
    kind: str  # pin, spacer, spring
    host: str
    at: tuple[float, float]
    z0: float
    z1: float
    d: float
    d_in: float = 0.0
    what: str = ""

    @property
    def length(self) -> float:
        return self.z1 - self.z0

    @property
    def volume(self) -> float:
        return math.pi / 4 * (self.d ** 2 - self.d_in ** 2) * self.length


@dataclass(frozen=True)
class Spring:
    """A torsion spring at joint ``joint``: wire d, mean coil diameter D, n active coils [m], its rate k [N·m/rad], the
    free angle between its legs [rad] that makes it free at the neutral angle, and the catalogue part if one."""

    joint: int
    wire: float
    coil: float
    coils: float
    rate: float
    free_leg_angle: float
    max_deflection: float
    deflection: float  # the most the range asks of it [rad]
    part: str | None
    seat_depth: float

    @property
    def length(self) -> float:
        """Axial length of the coil [m]: (n + 1) d."""
        return (self.coils + 1) * self.wire

    @property
    def outer(self) -> float:
        return self.coil + self.wire

    @property
    def inner(self) -> float:
        return self.coil - self.wire

    def to_dict(self) -> dict:
        return {"joint": self.joint, "catalogue_part": self.part, "wire_diameter_m": self.wire,
                "mean_coil_diameter_m": self.coil, "active_coils": self.coils, "rate_N_m_per_rad": self.rate,
                "free_leg_angle_rad": self.free_leg_angle, "max_deflection_rad": self.max_deflection,
                "deflection_over_range_rad": self.deflection, "coil_length_m": self.length,
                "overstressed": self.deflection > self.max_deflection}


@dataclass(frozen=True)
class Layout:
    """Every part of a design at the workshop's sizes, in part frames, and what places them at a pose."""

    design: Design
    workshop: Workshop
    parts: tuple[Part, ...]
    hardware: tuple[Hardware, ...]
    springs: tuple[Spring, ...]
    depth: float  #: D [m], how far each phalanx lies behind its contact face
    width: float  #: the phalanges' width along z [m]
    link_layers: dict = field(default_factory=dict)  #: link part → layer (1 = next to the phalanges)
    tendon: dict | None = None  #: routing and lengths of a tendon finger
    notes: tuple[str, ...] = ()
    reference: tuple[float, ...] = ()  #: the joint angles [rad] the part frames were taken at

    def part(self, name: str) -> Part:
        return next(p for p in self.parts if p.name == name)

    def frames(self, theta) -> dict[str, tuple[float, float, float]]:
        """Each part's frame in the base frame at joint angles θ (n,) [rad]: name → (x [m], y [m], angle [rad]);
        CannotAssemble where a four-bar does not close."""
        return part_frames(self.design, theta)


# -- frames ---------------------------------------------------------------------------------------------------------
def part_frames(design: Design, theta) -> dict[str, tuple[float, float, float]]:
    """Frames (x, y, angle) in the base frame at θ (n,) of: the base, each phalanx (and pulley), and each four-bar
    body (crank, couplers, rockers), from :func:`synth.analysis.interference.design_parts`."""
    theta = np.asarray(theta, float)
    n, nm = design.n, Names(design.n)
    ps = design_parts(design, theta)
    phi = np.cumsum(theta)
    out = {"base": (0.0, 0.0, 0.0)}
    for i in range(1, n + 1):
        p = ps[("phalanx", i)][1]
        out[nm.phalanx(i)] = (float(p[0]), float(p[1]), float(phi[i - 1]))
        out[f"pulley{i}"] = out[nm.phalanx(i)]
    if design.transmission.kind == "linkage":
        for i in range(2, n + 1):
            _, P, A = ps[("crank", i)]
            _, A2, B = ps[("coupler", i)]
            ang = math.atan2(float(A[1] - P[1]), float(A[0] - P[0]))
            out["crank" if i == 2 else f"rocker{i}"] = (float(P[0]), float(P[1]), ang)
            out[f"coupler{nm.stage(i)}"] = (float(A2[0]), float(A2[1]),
                                            math.atan2(float(B[1] - A2[1]), float(B[0] - A2[0])))
        out[f"output{nm.stage(n)}"] = out[nm.phalanx(n)]
    return out


def _local(frame, p) -> tuple[float, float]:
    """Point p of the base frame in a part frame (x, y, angle)."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    dx, dy = float(p[0]) - frame[0], float(p[1]) - frame[1]
    return (c * dx + s * dy, -s * dx + c * dy)


def to_base(frame, p) -> tuple[float, float]:
    """Point p of a part frame in the base frame."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    return (frame[0] + c * p[0] - s * p[1], frame[1] + s * p[0] + c * p[1])


# -- poses ------------------------------------------------------------------------------------------------------------
def range_poses(design: Design, contacts=(), objects=(), per_joint: int | None = None) -> np.ndarray:
    """Joint angles (m, n) [rad] sampled over the range the parts must move through: a grid over each joint's range
    in the model (its limits, where the four-bars close; 0..90° without limits) with θ1 = 0, each joint's ends
    included; each contact's pose, and each cylinder's wrap."""
    n = design.n
    per = per_joint or {2: 25, 3: 7}.get(n, 4)
    lims = []
    for j in range(2, n + 1):
        rng = joint_range(design, j)
        lims.append(rng if rng is not None else design.finger.joint_range(j))
    grid = range_grid(lims, per)
    extra = [np.asarray(c.theta, float) for c in contacts]
    for o in objects:
        extra.append(cylinder_situation(design.finger, o.x, o.y, o.diameter / 2)[1])
    out = np.vstack([grid] + [e[None, :] for e in extra]) if extra else grid
    if design.transmission.kind == "linkage":
        ok = np.all(design.transmission.closure_margin(design.finger, out) > 1e-12, axis=0)
        out = out[ok]
    return out


# -- springs --------------------------------------------------------------------------------------------------------
def _springs_catalogue():
    try:
        return load_catalogue("torsion_springs")
    except InputError:  # pragma: no cover - shipped with the package
        return None


def choose_spring(design: Design, j: int, rate: float, neutral: float, pin_bore: float, lo: float, hi: float,
                  free_leg: float, seat_depth: float) -> Spring:
    """The torsion spring at joint j of rate k [N·m/rad] over the range lo..hi [rad]: the shipped catalogue's part of
    that rate if there is one, else the thinnest music wire whose coil fits round the pin bore and takes the range's
    deflection with 3 to 40 coils."""
    need = max(abs(hi - neutral), abs(lo - neutral))
    cat = _springs_catalogue()
    if cat is not None:
        col = cat.column("stiffness")
        hits = np.flatnonzero(np.abs(cat.columns[col] - rate) <= 1e-9 * rate)
        if len(hits):
            name = cat.parts[int(hits[0])]
            d, D, nc = (float(x) * 1e-3 for x in name.split("-", 1)[1].split("x"))
            nc *= 1e3
            if D - d < pin_bore:
                raise InputError("build.pin_diameter", mm(pin_bore), f"does not pass through the catalogue spring "
                                 f"{name} at joint {j} (its coil is {mm(D - d)} inside)",
                                 "give a thinner pin at that joint, or another spring")
            maxd = float(cat.columns[cat.column("angle")][int(hits[0])])
            return Spring(j, d, D, nc, rate, free_leg, maxd, need, name, seat_depth)
    for d in WIRES:
        D = pin_bore + d
        nc = E_WIRE * d ** 4 / (64 * D * rate)
        maxd = S_WIRE * math.pi * d ** 3 / (32 * rate)
        if 3 <= nc <= 40 and maxd >= need:
            return Spring(j, d, D, round(nc, 2), E_WIRE * d ** 4 / (64 * D * round(nc, 2)), free_leg, maxd, need,
                          None, seat_depth)
    raise InputError(f"spring at joint {j}", f"{rate * 1e3:.4g} N*mm/rad",
                     f"cannot be made as a music-wire torsion spring round a {mm(pin_bore)} bore with 3 to 40 coils "
                     f"over the joint's {math.degrees(need):.0f} deg", "change the stiffness or the pin diameter")


# -- the layout -------------------------------------------------------------------------------------------------------
def _fail(key: str, value, problem: str, fix: str):
    raise InputError(f"build.{key}", value, problem, fix)


def _no_room(short: list[int], radii, pins, bore, wall: float, dt: float):
    """InputError for every joint in ``short`` (0-based) whose pulley of radius r fits neither round its pin (r ≥
    bore/2 + wall + tendon/2) nor as the pin itself (tendon on a pin of 2 (r − tendon/2)): the pins on which the
    tendons would run, and the joints whose radius is too small even for the least pin build.pin_diameter allows."""
    least = RANGES["pin_diameter"][0]
    on_pin = {j: 2 * (radii[j] - dt / 2) for j in short}
    too_small = [j for j in short if on_pin[j] < least]
    joints = ", ".join(str(j + 1) for j in short)
    what = ", ".join(f"{mm(radii[j])} (pulley_radii[{j}], needs r >= {mm(bore[j] / 2 + wall + dt / 2)})" for j in short)
    fix = []
    if len(too_small) < len(short):
        pin = [mm(on_pin[j]) if j in on_pin and j not in too_small else mm(d) for j, d in enumerate(pins)]
        fix.append(f"let the tendon run on the pin at joint{'s' * (len(short) - len(too_small) > 1)} "
                   f"{', '.join(str(j + 1) for j in short if j not in too_small)}: "
                   f"pin_diameter = [{', '.join(chr(34) + x + chr(34) for x in pin)}]")
    if too_small:
        fix.append(f"give joint{'s' * (len(too_small) > 1)} {', '.join(str(j + 1) for j in too_small)} a pulley "
                   f"radius of at least {mm(least / 2 + dt / 2)} (the tendon on a {mm(least)} pin)")
    many = len(short) > 1
    _fail("pin_diameter", mm(pins[short[0]]), f"leaves no room at joint{'s' * many} {joints} for "
          f"{'pulleys' if many else 'a pulley'} of radius {what}: a grooved pulley round a pin needs "
          f"r >= pin/2 + fit_clearance/2 + wall + tendon/2", "; ".join(fix))


def layout(design: Design, workshop: Workshop | None = None, contacts=(), objects=(), palm: float | None = None) -> Layout:
    """The parts of ``design`` made at the sizes of ``workshop`` (default :class:`Workshop`), frames taken at the
    reference pose (:func:`synth.exports.mjcf.reference_pose`); InputError naming the ``[build]`` key where a pin,
    a wall, a part or a pulley cannot be made at those sizes."""
    w = workshop or Workshop()
    n, L, nm, tr = design.n, design.finger.lengths, Names(design.n), design.transmission
    t, g, wall = w.thickness, w.fit_clearance, w.wall
    pins = w.pins(n)
    blind = t - wall  # a blind hole or counterbore in a plate keeps a wall below it: the dowel's, a spring's seat
    sp0 = design.spring
    if (tr.kind == "linkage" or sp0.base_stiffness > 0 or any(k > 0 for k in np.atleast_1d(sp0.stiffness))) \
            and blind < MIN_BLIND:
        what = "the dowel's blind hole in the distal phalanx" if tr.kind == "linkage" else "each spring's seat"
        _fail("thickness", mm(t), f"leaves {what} {mm(max(blind, 0.0))} deep under the {mm(wall)} wall",
              f"give thickness >= {mm(wall + MIN_BLIND)}, or a thinner wall")
    if g >= min(pins):
        _fail("fit_clearance", mm(g), f"is as large as the pin ({mm(min(pins))})", 'e.g. fit_clearance = "0.2 mm"')
    bore = [d + g for d in pins]
    boss = [b / 2 + wall for b in bore]
    dl = w.link_pin
    bl = dl + g
    Rl = bl / 2 + wall
    lim = [design.finger.joint_limits(j) for j in range(1, n + 1)]
    rho_s = [bore[j] + wall for j in range(n)]  # stop pin radius from joint j + 1
    need_d = [max(boss[j], 1.5 * bore[j] + 2 * wall) if lim[j] is not None else boss[j] for j in range(n)]
    D = max(need_d + [bl + 2 * wall])
    tendon = tr.kind == "tendon"
    dt = w.tendon_diameter
    dch = dt + 2 * g  # tendon channel
    if tendon:
        D = max(D, dch + 2 * wall)
    s = D + 2 * g  # the cheek zone at each end of a phalanx
    W2 = 2.5 * t + 2 * g  # half the width
    Z = {"P": (-t / 2, t / 2), "S1+": (t / 2 + g, 1.5 * t + g), "S2+": (1.5 * t + 2 * g, W2),
         "S1-": (-1.5 * t - g, -t / 2 - g), "S2-": (-W2, -1.5 * t - 2 * g)}
    notes = []
    ref = reference_pose(design, contacts[:1])
    frames = part_frames(design, ref)
    springs, hardware = [], []

    # the pulleys: an idler round the pin, or the pin itself
    pulley_kind, flange = [], []
    if tendon:
        if 2 * wall > t - (dt + g):
            _fail("thickness", mm(t), f"leaves the pulleys' flanges {mm((t - dt - g) / 2)} thick beside a "
                  f"{mm(dt + g)} groove, less than the wall ({mm(wall)})",
                  f"give thickness >= {mm(dt + g + 2 * wall)}, or a thinner wall or tendon")
        short = []  # joints whose pulley fits neither round its pin nor as the pin itself
        for j, r in enumerate(tr.radii):
            if r - dt / 2 >= bore[j] / 2 + wall:
                pulley_kind.append("idler")
                flange.append(r + dt / 2 + wall)
            elif abs(pins[j] / 2 + dt / 2 - r) <= PIN_TOL:
                pulley_kind.append("pin")
                flange.append(r + dt / 2)
                notes.append(f"joint {j + 1}: the tendon runs on its {mm(pins[j])} pin (pulley_radii[{j}] = {mm(r)})")
            else:
                short.append(j)
        if short:
            _no_room(short, tr.radii, pins, bore, wall, dt)
    # every phalanx must hold its joints' cheek zones
    for i in range(n):
        need = 2 * s + 2 * wall if i < n - 1 else s + 2 * wall + (dch + 2e-3 if tendon else 0)
        if L[i] < need:
            _fail("pin_diameter", mm(max(pins)), f"with wall {mm(wall)} makes each joint's cheeks {mm(s)} long, and "
                  f"phalanx {i + 1} ({mm(L[i])}) has no room left between its joints (it needs {mm(need)})",
                  "give a thinner pin or wall")

    def cheek_slabs(side_layers, profile, cuts):
        return [Slab(*Z[k], tuple(profile), tuple(cuts)) for k in side_layers]

    def stop_cuts_and_sector(j, c):
        """The slot and the sector holding it, in the proximal member's frame, joint j (1-based) at c."""
        lo, hi = lim[j - 1]
        if hi - lo > math.radians(300):
            raise InputError(f"finger.limits (joint {j})", f"{math.degrees(hi - lo):.0f} deg",
                             "is too wide for a stop slot (at most 300 deg)", "narrow the joint's limits")
        rho = rho_s[j - 1]
        dlt = 2 * math.asin(g / 4 / rho)  # the slot's end centres g/2 short of the pin's at the limits: it touches
        wrap = (bore[j - 1] / 2 + wall) / rho
        a0, a1 = -math.pi / 2 + lo + dlt, -math.pi / 2 + hi - dlt
        slot = ArcSlot(c, rho, a0, a1, bore[j - 1])
        sector = Sector(c, max(rho - bore[j - 1] / 2 - wall, 0.0), rho + bore[j - 1] / 2 + wall, a0 - wrap, a1 + wrap)
        return slot, sector

    # spring seats, per joint j (2..n, and 1 with a spring at the base)
    seat = {}
    sp = design.spring
    for j in range(1, n + 1):
        k, t0 = (sp.base_stiffness, sp.base_neutral_angle) if j == 1 else (sp.stiffness[j - 2], sp.neutral_angle[j - 2])
        if k <= 0:
            continue
        rng = joint_range(design, j) if j > 1 else design.finger.base_limits
        lo, hi = rng if rng is not None else (design.finger.joint_range(j) if j > 1 else (0.0, math.pi / 2))
        depth = t - wall
        rho_leg = s + (0.5e-3 + g) / 2 + wall
        a1 = math.atan2(-D / 2, -rho_leg)  # leg 1 on the proximal member, from the joint
        a2 = math.atan2(-D / 2, rho_leg)  # leg 2 on the distal member
        free = (a2 + t0 - a1) % (2 * math.pi)
        spr = choose_spring(design, j, k, t0, bore[j - 1], lo, hi, free, depth)
        springs.append(spr)
        seat[j] = (spr, rho_leg)
        if spr.deflection > spr.max_deflection:
            notes.append(f"joint {j}: the spring ({spr.part or 'designed'}) is asked {math.degrees(spr.deflection):.0f}"
                         f" deg, more than its {math.degrees(spr.max_deflection):.0f} deg")

    def outer_cheek(j, c):
        """The outer cheeks (S2±) of the member before joint j, at c in its frame: knuckle, stop sector and slot, the
        spring's seat on −z. Returns slabs (without the strip to the body) and cuts."""
        R = boss[j - 1]
        if j in seat:
            R = max(R, seat[j][0].outer / 2 + g + wall)
        add, cut = [Circle(c, R)], [Circle(c, bore[j - 1] / 2)]
        if lim[j - 1] is not None:
            slot, sector = stop_cuts_and_sector(j, c)
            add.append(sector)
            cut.append(slot)
        return add, cut

    def spring_seat(j, c, host, side):
        """Rods: the counterbore round joint j at c, or the leg hole; hardware: the spring's coil."""
        spr, rho_leg = seat[j]
        z_face = -W2
        rods = []
        if side == "proximal":
            rods.append(Rod((c[0], c[1], z_face - 1e-3), (c[0], c[1], z_face + spr.seat_depth), spr.outer + 2 * g))
            leg = (c[0] - rho_leg, c[1] - D / 2)
            z_top = z_face + spr.seat_depth
            hardware.append(Hardware(f"spring_j{j}", "spring", host, c, z_top - spr.length, z_top, spr.outer,
                                     spr.inner, f"torsion spring at joint {j}"))
        else:
            leg = (c[0] + rho_leg, c[1] - D / 2)
        rods.append(Rod((leg[0], leg[1], z_face - 1e-3), (leg[0], leg[1], z_face + t - wall), spr.wire + g))
        return rods

    def pin_z_ext(j):
        """How far the pin of joint j reaches below the finger (a spring's coil)."""
        if j in seat:
            spr = seat[j][0]
            return min(-W2, -W2 + spr.seat_depth - spr.length)
        return -W2

    parts, link_parts = [], []
    # the tendon's slots in the middle layer, per joint
    slot_r = [flange[j] + g for j in range(n)] if tendon else [0.0] * n
    h = D / 2
    tendon_info = None
    channel_m = 0.0
    zP = (-t / 2 - g, t / 2 + g)

    # -- phalanges
    for i in range(1, n + 1):
        li = L[i - 1]
        x1 = li - s if i < n else li
        body = Rect(s - 1e-4, x1 + (1e-4 if i < n else 0.0), -D, 0.0)
        slabs, rods, pin_list = [], [], []
        P_cut = [Circle((0.0, 0.0), slot_r[i - 1])] + ([Circle((li, 0.0), slot_r[i])] if tendon and i < n else [])
        cuts_through = []
        # bodies are split at the middle layer where the pulleys turn
        if tendon:
            slabs += [Slab(-W2, zP[0], (body,)), Slab(zP[0], zP[1], (body,), tuple(P_cut)), Slab(zP[1], W2, (body,))]
        else:
            slabs.append(Slab(-W2, W2, (body,)))
        # inner cheeks at joint i
        inner = [Circle((0.0, 0.0), boss[i - 1]), Rect(0.0, s + 1e-3, -D, 0.0)]
        icut = [Circle((0.0, 0.0), bore[i - 1] / 2)]
        if lim[i - 1] is not None:
            icut.append(Circle((0.0, -rho_s[i - 1]), bore[i - 1] / 2))
            hw_stop = (0.0, -rho_s[i - 1])
            for side in "+-":
                z0, z1 = (Z["S1+"][0], Z["S2+"][1]) if side == "+" else (Z["S2-"][0], Z["S1-"][1])
                hardware.append(Hardware(f"stop_pin_j{i}{'ab'[side == '-']}", "pin", nm.phalanx(i), hw_stop, z0, z1,
                                         pins[i - 1], 0.0, f"stop pin of joint {i}"))
            pin_list.append(Pin(f"stop{i}", (0.0, -rho_s[i - 1], 0.0), pins[i - 1], bore[i - 1]))
        slabs += cheek_slabs(("S1+", "S1-"), inner, icut)
        pin_list.insert(0, Pin(nm.joint(i), (0.0, 0.0, 0.0), pins[i - 1], bore[i - 1]))
        if i < n:
            add, cut = outer_cheek(i + 1, (li, 0.0))
            add.append(Rect(li - s - 1e-3, li, -D, 0.0))
            slabs += cheek_slabs(("S2+", "S2-"), add, cut)
            cuts_through.append(Circle((li, 0.0), bore[i] / 2))
            pin_list.append(Pin(nm.joint(i + 1), (li, 0.0, 0.0), pins[i], bore[i]))
            if i + 1 in seat:
                rods += spring_seat(i + 1, (li, 0.0), nm.phalanx(i), "proximal")
        if i in seat:
            rods += spring_seat(i, (0.0, 0.0), nm.phalanx(i), "distal")
        slabs = [Slab(sl.z0, sl.z1, sl.add, sl.cut + tuple(cuts_through)) for sl in slabs]
        if not tendon and i == n:  # the dowel's blind hole that fixes the output link at psi
            fx, fy = s + Rl, -D / 2
            rods.append(Rod((fx, fy, W2 - t + wall - g), (fx, fy, W2 + 1e-3), bl))
            pin_list.append(Pin("dowel", (fx, fy, W2 - (t - wall) / 2), dl, bl))
        if tendon:
            x_a = x_end = li - tr.radii[i] if i < n else li - max(3 * dt, 2e-3) / 2 - wall
            if x_end - tr.radii[i - 1] < dch + 2 * wall:
                _fail("tendon_diameter", mm(dt), f"leaves no room in phalanx {i} for the tendon's channel between its "
                      f"pulleys (r{i} = {mm(tr.radii[i - 1])}, {mm(li)} long)", "a thinner tendon or smaller radii")
            r0 = tr.radii[i - 1]
            pts = [(r0, dch, 0.0), (r0, -h, 0.0), (x_end, -h, 0.0)]
            pts.append((x_end, dch, 0.0) if i < n else (x_a, -D - 1e-3, 0.0))
            rods += [Rod(p, q, dch) for p, q in zip(pts, pts[1:])]
            channel_m += h + (x_end - r0) + (h if i < n else 0.0)
            if i == n:
                rods.append(Rod((x_a, -h, 0.0), (x_a, -D - 1e-3, 0.0), max(3 * dt, 2e-3)))
        parts.append(Part(nm.phalanx(i), "phalanx", nm.body(i), tuple(slabs), tuple(rods), tuple(pin_list),
                          f"phalanx {i}, {mm(li)} between its joint pins"))

    # -- tendon pulleys
    if tendon:
        for j in range(1, n + 1):
            r = tr.radii[j - 1]
            if pulley_kind[j - 1] != "idler":
                continue
            wg = dt + g
            core = r - dt / 2
            bc = Circle((0.0, 0.0), bore[j - 1] / 2)
            slabs = (Slab(-t / 2, -wg / 2, (Circle((0.0, 0.0), flange[j - 1]),), (bc,)),
                     Slab(-wg / 2, wg / 2, (Circle((0.0, 0.0), core),), (bc,)),
                     Slab(wg / 2, t / 2, (Circle((0.0, 0.0), flange[j - 1]),), (bc,)))
            parts.append(Part(f"pulley{j}", "pulley", nm.body(j), slabs, (),
                              (Pin(nm.joint(j), (0.0, 0.0, 0.0), pins[j - 1], bore[j - 1]),),
                              f"idler pulley at joint {j}: the tendon's centre at r = {mm(r)}"))
        wraps = [f"pulley {j + 1} ({'on its pin' if pulley_kind[j] == 'pin' else 'idler'}, r = {mm(r)})"
                 for j, r in enumerate(tr.radii)]
        tendon_info = {"diameter_m": dt, "channel_diameter_m": dch, "channel_depth_m": h,
                       "routing": "from the actuator up through the base at x = -r1, over the top of each pulley "
                       "(clockwise seen from +z), down into each phalanx's channel at depth D/2, up to the next "
                       "pulley; anchored by a knot in the distal phalanx's pocket",
                       "pulleys": wraps}

    # -- the base (phalanx 0): outer cheeks round O, a block behind them, the palm
    r1 = tr.radii[0] if tendon else 0.0
    Lb = max(BASE_LENGTH, r1 + 8e-3 - s)
    xb = -s - Lb
    yb = min(-D, -(MOUNT_HOLE + 2 * wall))  # deep enough for the mounting holes and their walls
    yb = yb if palm is None else min(yb, palm - t)
    add, cut = outer_cheek(1, (0.0, 0.0))
    add.append(Rect(-s - 1e-3, 0.0, -D, 0.0))
    block = Rect(xb, -s + 1e-4, yb, 0.0)
    holes = []
    for x in (xb + 5e-3, -s - 5e-3, xb + Lb / 2):
        if len(holes) < 2 and (not tendon or abs(x + r1) > MOUNT_HOLE / 2 + dch / 2 + wall) and \
                all(abs(x - hx) > MOUNT_HOLE + wall for hx, _ in holes):
            holes.append((x, (yb + 0.0) / 2))
    hole_cuts = tuple(Circle(c, MOUNT_HOLE / 2) for c in holes) + (Circle((0.0, 0.0), bore[0] / 2),)
    base_slabs = []
    if tendon:
        base_slabs += [Slab(-W2, zP[0], (block,), hole_cuts), Slab(zP[0], zP[1], (block,),
                                                                    hole_cuts + (Circle((0.0, 0.0), slot_r[0]),)),
                       Slab(zP[1], W2, (block,), hole_cuts)]
    else:
        base_slabs.append(Slab(-W2, W2, (block,), hole_cuts))
    base_slabs += [Slab(*Z[k], tuple(add), tuple(cut)) for k in ("S2+", "S2-")]
    base_rods = []
    if 1 in seat:
        base_rods += spring_seat(1, (0.0, 0.0), "base", "proximal")
    if tendon:
        base_rods.append(Rod((-r1, dch, 0.0), (-r1, yb - 1e-3, 0.0), dch))
    base_pins = [Pin(nm.joint(1), (0.0, 0.0, 0.0), pins[0], bore[0])] + \
        [Pin(f"mount{k + 1}", (x, y, 0.0), MOUNT_HOLE - g, MOUNT_HOLE) for k, (x, y) in enumerate(holes)]

    # -- four-bar links
    layers = {}
    if not tendon:
        link_parts, layers, link_hw = _links(design, frames, ref, pins, bore, Rl, bl, dl, boss, D, s, t, g, wall, W2,
                                             contacts, objects)
        parts += link_parts
        hardware += link_hw
    z_top = max([W2] + [p.slabs[0].z1 for p in link_parts])
    # joint pins (the base's at O; each through its joint, into the links that turn on it)
    reach = {}
    for hw in hardware:
        if hw.kind == "spacer":
            reach[hw.name] = hw.z1
    for j in range(1, n + 1):
        top = W2
        for p in link_parts:
            pv = p.pins[0].name
            if pv == nm.joint(j):
                top = max(top, p.slabs[0].z1)
        host = "base" if j == 1 else nm.phalanx(j)
        hardware.append(Hardware(f"pin_j{j}", "pin", host, (0.0, 0.0), pin_z_ext(j), top, pins[j - 1], 0.0,
                                 f"joint {j} pin" + (" (the tendon runs on it)" if tendon and pulley_kind[j - 1] == "pin"
                                                     else "")))
    # -- the palm: a plate under the finger whose top face is the palm line, cut where the finger passes
    if palm is not None:
        reach_x = max([L[0]] + [o.x + o.diameter / 2 for o in objects]) + 5e-3
        plate = Rect(xb, reach_x, palm - t, palm)
        # one plate under the finger and beside it on −z; a four-bar's links turn on +z, where the palm is left
        # open (they reach below the palm line inside the base disc, and a plate is as wide as its bosses)
        zall = (-z_top - g - t, W2 + g + t if tendon else W2 + g)
        cuts = []
        if palm > -D - g:  # phalanx 1 at θ1 = 0 lies below the palm line: it runs in a slot of the palm
            cuts.append(("slot", Rect(-s, reach_x + 1e-3, -D - g, palm + 1e-3)))
        base_turn = slot_r[0] if tendon else 0.0
        slabs = []
        zs = sorted({zall[0], zall[1], -W2 - g, W2 + g, *zP})
        for z0, z1 in zip(zs, zs[1:]):
            mid = (z0 + z1) / 2
            cut = [c for k, c in cuts if abs(mid) < W2 + g]
            if tendon and zP[0] <= mid <= zP[1]:
                cut.append(Circle((0.0, 0.0), base_turn))
            slabs.append(Slab(z0, z1, (plate,), tuple(cut)))
        base_slabs += slabs
    parts.insert(0, Part("base", "base", "world", tuple(base_slabs), tuple(base_rods), tuple(base_pins),
                         "the base: joint 1's cheeks, a block with mounting holes" +
                         (f", the palm (its top face at y = {mm(palm)})" if palm is not None else "")))
    if objects:
        parts = _clear_objects(design, parts, objects, wall, g, notes)
    if tendon:
        tendon_info |= {"straight_m": channel_m - yb, "base_bottom_m": yb}
        tendon_info["length_open_m"] = tendon_length(design, np.zeros(n), tendon_info)
    return Layout(design, w, tuple(parts), tuple(hardware), tuple(springs), D, 2 * W2, layers, tendon_info,
                  tuple(notes), tuple(float(x) for x in ref))


def _reach(shape, c) -> float:
    """The least distance [m] from the point c to a profile's material (its boundary sampled every 3°, or ~0.1 mm
    along straight edges; 0 inside)."""
    if isinstance(shape, Circle):
        return max(math.dist(shape.c, c) - shape.r, 0.0)
    if isinstance(shape, Capsule):
        return max(_seg_dist(shape.p, shape.q, c, c) - shape.r, 0.0)
    if isinstance(shape, Rect):
        return math.hypot(max(shape.x0 - c[0], 0.0, c[0] - shape.x1), max(shape.y0 - c[1], 0.0, c[1] - shape.y1))
    # Sector: inside when c is between its radii and angles; else its arcs and radial edges
    r = math.dist(shape.c, c)
    a = math.atan2(c[1] - shape.c[1], c[0] - shape.c[0])
    a = shape.a0 + (a - shape.a0) % (2 * math.pi)
    if shape.r0 <= r <= shape.r1 and a <= shape.a1:
        return 0.0
    angles = np.linspace(shape.a0, shape.a1, max(2, math.ceil((shape.a1 - shape.a0) / math.radians(3)) + 1))
    radii = np.linspace(shape.r0, shape.r1, 30)
    pts = [(shape.c[0] + rr * math.cos(t), shape.c[1] + rr * math.sin(t)) for rr in (shape.r0, shape.r1)
           for t in angles] + [(shape.c[0] + rr * math.cos(t), shape.c[1] + rr * math.sin(t)) for t in
                               (shape.a0, shape.a1) for rr in radii]
    return min(math.dist(q, c) for q in pts)


def _clear_objects(design: Design, parts: list, objects, wall: float, g: float, notes: list) -> list:
    """The parts clear of each cylinder at its wrap (every phalanx tangent to it): where a fixed part (a phalanx's
    knuckle, a stop sector, the base's cheeks) would reach into it, that part is trimmed to the cylinder, keeping
    the wall round each of its bores and stop slots; a part that turns (a pulley, a link) must clear it as it is.
    InputError naming the part and the cylinder where neither holds."""
    out = list(parts)
    for k, o in enumerate(objects):
        R = o.diameter / 2
        th = cylinder_situation(design.finger, o.x, o.y, R)[1]
        fr = part_frames(design, th)
        what = f"the {1e3 * o.diameter:.4g} mm cylinder (objects[{k}]) at its wrap"
        for idx, p in enumerate(out):
            c = _local(fr.get(p.name, (0.0, 0.0, 0.0)), (o.x, o.y))
            shapes = [a for sl in p.slabs for a in sl.add]
            depth = R - min(_reach(a, c) for a in shapes)  # how far the part reaches into the cylinder
            if depth <= 1e-7:
                continue
            if p.kind not in ("phalanx", "base"):
                raise InputError("build.wall", mm(wall), f"leaves the {p.name} ({p.what}) reaching {mm(depth)} into "
                                 f"{what}; it turns, so it cannot be trimmed", "give a thinner wall, pin or tendon, "
                                 "or design with more clearance ([build] clearance in the requirements)")
            for q in p.pins:
                room = math.dist(q.at[:2], c) - R
                if room < q.bore / 2 + wall - 1e-9:
                    raise InputError("build.wall", mm(wall), f"cannot be kept round the {q.name} bore of the "
                                     f"{p.name}: {what} comes within {mm(room)} of its centre (the bore and its wall "
                                     f"need {mm(q.bore / 2 + wall)})", "give a thinner pin or wall, or design with "
                                     "more clearance ([build] clearance in the requirements)")
            for sl in p.slabs:
                for cut in sl.cut:
                    if isinstance(cut, ArcSlot):
                        for a in (cut.a0, cut.a1):
                            end = (cut.c[0] + cut.rho * math.cos(a), cut.c[1] + cut.rho * math.sin(a))
                            if math.dist(end, c) - R < cut.w / 2 + wall - 1e-9:
                                raise InputError("build.wall", mm(wall), f"cannot be kept round the stop slot of the "
                                                 f"{p.name}: {what} comes within {mm(math.dist(end, c) - R)} of its "
                                                 "end", "give a thinner pin or wall, or design with more clearance")
            # the trim: the cylinder grown by the fit clearance g and moved g − 1 µm off the contact face it is
            # tangent to, so it leaves that face whole and keeps up to g from the cylinder beside it
            u = np.array(c) - np.array(_nearest_on(p, c))
            u = u / (np.linalg.norm(u) or 1.0)
            trim = Circle((c[0] + (g - 1e-6) * u[0], c[1] + (g - 1e-6) * u[1]), R + g)
            out[idx] = Part(p.name, p.kind, p.body, tuple(Slab(sl.z0, sl.z1, sl.add, sl.cut + (trim,))
                                                          for sl in p.slabs), p.rods, p.pins, p.what)
            notes.append(f"the {p.name} is trimmed {mm(depth)} deep where {what} would meet it")
    return out


def _nearest_on(p: Part, c) -> tuple[float, float]:
    """A point of the part's phalanx line nearest to c (its contact face, y = 0), for the direction to move a trim."""
    return (c[0], 0.0) if p.kind == "phalanx" else (0.0, 0.0)


def tendon_length(design: Design, theta, info: dict) -> float:
    """The tendon's length [m] from the base's bottom face to the knot at joint angles θ (n,) [rad]: the straight runs
    (up through the base at x = −r1, down, along and up each phalanx's channel) and π − θ_i of each pulley's circle.
    It shortens by Σ r_i θ_i as the finger flexes, as the model's tendon does."""
    r = np.asarray(design.transmission.radii, float)
    return float(info["straight_m"] + np.sum(r * (math.pi - np.asarray(theta, float))))


def _links(design, frames, ref, pins, bore, Rl, bl, dl, boss, D, s, t, g, wall, W2, contacts, objects):
    """The four-bar bodies (crank, couplers, rockers, the output link) as plates, each on a layer outside the
    phalanges on +z: pinned plates on neighbouring layers, plates that meet somewhere over the range on different
    ones, and a plate that turns on a joint pin above the first layer with a spacer below it on that pin, which every
    plate between must clear."""
    n, nm = design.n, Names(design.n)
    ps = design_parts(design, ref)
    R = max(Rl, max(boss))
    bodies = {}  # name → (kind, frame key, pins {name: base-frame point at ref}, pivot joint or None, MJCF body)
    bodies["crank"] = ("crank", "crank", {nm.joint(1): ps[("crank", 2)][1], f"A{nm.stage(2)}": ps[("crank", 2)][2]},
                       1, "crank_body")
    for i in range(2, n + 1):
        sfx = nm.stage(i)
        bodies[f"coupler{sfx}"] = ("coupler", f"coupler{sfx}", {f"A{sfx}": ps[("coupler", i)][1],
                                                                 f"B{sfx}": ps[("coupler", i)][2]}, None,
                                   f"coupler{sfx}_body")
        if i > 2:
            bodies[f"rocker{i}"] = ("rocker", f"rocker{i}", {nm.joint(i - 1): ps[("crank", i)][1],
                                                              f"A{sfx}": ps[("crank", i)][2],
                                                              f"B{nm.stage(i - 1)}": ps[("output", i - 1)][1]},
                                    i - 1, f"rocker{i}_body")
    out_name = f"output{nm.stage(n)}"
    fr_n = frames[nm.phalanx(n)]
    fix = to_base(fr_n, (s + Rl, -D / 2))
    bodies[out_name] = ("output", out_name, {nm.joint(n): ps[("output", n)][2], f"B{nm.stage(n)}": ps[("output", n)][1],
                                             "dowel": fix}, n, "output_body" if nm.paper else nm.body(n))
    # plate lengths: room for two bores and a wall
    for name, (_, _, pp, _, _) in bodies.items():
        pts = list(pp.values())
        for p, q in itertools.combinations(pts, 2):
            if math.dist(p, q) < bl + wall:
                _fail("pin_diameter", mm(dl), f"leaves no wall between the bores of the {name} "
                      f"({mm(math.dist(p, q))} apart)", "give a thinner pin or wall")
    names = list(bodies)
    # each body's pin points in its own frame (taken at the reference pose)
    local = {nme: {k: _local(frames[b[1]], p) for k, p in b[2].items()} for nme, b in bodies.items()}
    pinned = {frozenset(p) for p in _pinned(names, local)}
    poses = range_poses(design, contacts, objects)
    # footprints over the poses: per body, capsules from its pivot/first pin to each other pin
    foot = {nme: [] for nme in names}
    frs = [part_frames(design, th) for th in poses]
    for fr in frs:
        for nme, b in bodies.items():
            pts = [to_base(fr[b[1]], p) for p in local[nme].values()]
            foot[nme].append(pts)
    conflict = set()
    for a, b in itertools.combinations(names, 2):
        if frozenset((a, b)) in pinned:
            continue
        dmin = min(_hull_distance(pa, pb) for pa, pb in zip(foot[a], foot[b]))
        if dmin < 2 * R + g:
            conflict.add(frozenset((a, b)))
    pivot_pt = {nme: local[nme][nm.joint(b[3])] if b[3] is not None else None for nme, b in bodies.items()}
    cache = {}

    def clear_of_pivot(body, other):
        """``body`` keeps clear of the spacer on ``other``'s pivot pin over the poses."""
        if (body, other) not in cache:
            cache[body, other] = min(_point_hull(to_base(fr[bodies[other][1]], pivot_pt[other]), foot[body][k])
                                     for k, fr in enumerate(frs)) >= 2 * R + g
        return cache[body, other]

    best = None
    for K in range(2, len(names) + 2):
        for combo in itertools.product(range(1, K + 1), repeat=len(names)):
            lay = dict(zip(names, combo))
            if lay[out_name] != 1 or max(combo) != K:
                continue
            if any(abs(lay[a] - lay[b]) != 1 for a, b in (tuple(p) for p in pinned)):
                continue
            if any(lay[a] == lay[b] for a, b in (tuple(p) for p in conflict)):
                continue
            ok = True
            for nme in names:
                if bodies[nme][3] is None or lay[nme] == 1:
                    continue
                for other in names:
                    if other != nme and lay[other] < lay[nme] and not clear_of_pivot(other, nme):
                        ok = False
                        break
                if not ok:
                    break
            if ok:
                score = (K, sum(combo))
                if best is None or score < best[0]:
                    best = (score, lay)
        if best is not None:
            break
    if best is None:
        raise InputError("transmission", "four-bar", "has no arrangement of its links on layers in which none meets "
                         "another over the range", "change the link lengths")
    lay = best[1]

    def zl(k):
        z0 = W2 + k * g + (k - 1) * t
        return z0, z0 + t

    parts, hw = [], []
    for nme in names:
        kind, fkey, _, pivot, body = bodies[nme]
        pts = local[nme]
        keys = list(pts)
        z0, z1 = zl(lay[nme])
        first = pts[keys[0]]
        caps = tuple(Capsule(first, pts[k], R) for k in keys[1:])
        cuts = []
        pin_list = []
        for k in keys:
            if k == nm.joint(1) or (pivot is not None and k == nm.joint(pivot)):
                jb, jd = bore[(1 if k == nm.joint(1) else pivot) - 1], pins[(1 if k == nm.joint(1) else pivot) - 1]
            else:
                jb, jd = bl, dl
            cuts.append(Circle(pts[k], jb / 2))
            pin_list.append(Pin(k, (*pts[k], (z0 + z1) / 2), jd, jb))
        parts.append(Part(nme, kind, body, (Slab(z0, z1, caps, tuple(cuts)),), (), tuple(pin_list),
                          {"crank": "the crank, driven at O (fix it to the actuator's shaft)",
                           "coupler": "coupler", "rocker": "rocker: one stage's output link and the next stage's crank",
                           "output": "output link, fixed to the distal phalanx at psi by the dowel"}[kind]))
        if pivot is not None and lay[nme] > 1:
            hw.append(Hardware(f"spacer_{nme}", "spacer", nme, first, W2 + g / 2, z0 - g / 2, 2 * boss[pivot - 1],
                               bore[pivot - 1], f"spacer under the {nme} on its pin"))
    # pins between plates (A, B) and the dowel
    for a, b in (tuple(p) for p in pinned):
        common = set(local[a]) & set(local[b])
        for k in common:
            if k.startswith("J") or k in ("O", "O1"):
                continue
            za, zb = zl(lay[a]), zl(lay[b])
            hw.append(Hardware(f"pin_{k}", "pin", a, local[a][k], min(za[0], zb[0]), max(za[1], zb[1]), dl, 0.0,
                               f"link pin at {k}"))
    oz = zl(1)
    hw.append(Hardware("dowel", "pin", out_name, local[out_name]["dowel"], W2 - t + wall, oz[1], dl, 0.0,
                       "dowel fixing the output link to the distal phalanx at psi"))
    # the dowel's blind hole in the distal phalanx
    return parts, {k: v for k, v in lay.items()}, hw


def _pinned(names, local):
    """Pairs of bodies that share a pin (A_i or B_i)."""
    out = []
    for a, b in itertools.combinations(names, 2):
        common = {k for k in set(local[a]) & set(local[b]) if k not in ("O", "O1") and not k.startswith("J")}
        if common:
            out.append((a, b))
    return out


def _seg_dist(p, q, a, b) -> float:
    """Least distance [m] between the segments p→q and a→b."""
    p, q, a, b = (np.asarray(x, float) for x in (p, q, a, b))

    def pt_seg(x, u, v):
        d = v - u
        L2 = float(d @ d)
        s = 0.0 if L2 == 0 else min(max(float((x - u) @ d) / L2, 0.0), 1.0)
        return float(np.hypot(*(u + s * d - x)))

    d1, d2 = q - p, b - a
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if den != 0:
        s = ((a[0] - p[0]) * d2[1] - (a[1] - p[1]) * d2[0]) / den
        u = ((a[0] - p[0]) * d1[1] - (a[1] - p[1]) * d1[0]) / den
        if 0 <= s <= 1 and 0 <= u <= 1:
            return 0.0
    return min(pt_seg(p, a, b), pt_seg(q, a, b), pt_seg(a, p, q), pt_seg(b, p, q))


def _hull_distance(pa, pb) -> float:
    """Least distance between two plates' centre lines (segments from each one's first pin to its others)."""
    sa = [(pa[0], x) for x in pa[1:]]
    sb = [(pb[0], x) for x in pb[1:]]
    return min(_seg_dist(p, q, a, b) for p, q in sa for a, b in sb)


def _point_hull(c, pts) -> float:
    return min(_seg_dist(c, c, pts[0], x) for x in pts[1:])


# -- bill of materials ------------------------------------------------------------------------------------------------
def bom_hardware(lay: Layout) -> list[dict]:
    """The bought parts: pins (diameter × length), spacers, springs; steel masses."""
    out = []
    for h in lay.hardware:
        row = {"name": h.name, "kind": h.kind, "what": h.what, "diameter_m": h.d, "length_m": h.length,
               "mass_kg": h.volume * STEEL, "material": "steel", "host": h.host, "at_m": list(h.at) + [0.0]}
        if h.kind == "spacer":
            row["inner_diameter_m"] = h.d_in
        if h.kind == "spring":
            row |= {"inner_diameter_m": h.d_in}
        out.append(row)
    return out


def describe(lay: Layout) -> list[str]:
    """Lines for a person: the sizes and what was chosen."""
    w = lay.workshop
    rows = [f"plates {mm(w.thickness)} thick, the phalanges {mm(lay.width)} wide and {mm(lay.depth)} deep behind "
            f"their contact faces; bores = pin + {mm(w.fit_clearance)}; wall {mm(w.wall)}"]
    for s in lay.springs:
        rows.append(f"joint {s.joint}: torsion spring {s.part or 'to make'}: wire {mm(s.wire)}, coil {mm(s.coil)}, "
                    f"{s.coils:g} coils, {fmt(s.rate, 'stiffness')}, legs {math.degrees(s.free_leg_angle):.1f} deg "
                    f"apart when free")
    return rows + list(lay.notes)


# -- parts.json read back (the MuJoCo model's meshes) ------------------------------------------------------------
@dataclass(frozen=True)
class Mesh:
    """One solid of ``parts.json`` for the MuJoCo model: its STL (None for hardware, which has mass alone), the
    body it is fixed to, mass [kg], centre of mass [m] and inertia about it [kg·m²] in the body's frame."""

    name: str
    file: str | None
    body: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class Meshes:
    """The meshes of an STL export directory (``synth export --format stl --out DIR``)."""

    directory: str
    items: tuple[Mesh, ...]

    def bodies(self) -> dict[str, tuple[float, tuple, tuple]]:
        """Body → (mass [kg], centre of mass [m], inertia about it [kg·m²]) of everything fixed to it."""
        out = {}
        for body in {m.body for m in self.items}:
            ms = [m for m in self.items if m.body == body]
            M = sum(m.mass for m in ms)
            c = sum(m.mass * np.asarray(m.com) for m in ms) / M
            inertia = np.zeros((3, 3))
            for m in ms:
                d = np.asarray(m.com) - c
                inertia += np.asarray(m.inertia) + m.mass * (d @ d * np.eye(3) - np.outer(d, d))
            out[body] = (M, tuple(float(x) for x in c), tuple(tuple(float(x) for x in r) for r in inertia))
        return out


def read_meshes(directory, design: Design) -> Meshes:
    """``DIR/parts.json`` and its STLs for the MuJoCo model of ``design``; InputError (naming ``--meshes``) when it is
    missing, unreadable, or was made for another design (its phalanges' pins are not the design's lengths to
    0.01 mm)."""
    import json
    from pathlib import Path

    from ..files import read_text

    d = Path(directory)
    js_path = d / "parts.json"
    fix = f"write it first: synth export FILE --format stl --out {d}"
    if not js_path.is_file():
        raise InputError("--meshes", str(d), "has no parts.json", fix)
    try:
        js = json.loads(read_text(js_path))
        parts, hardware = js["parts"], js["hardware"]
    except (ValueError, KeyError, TypeError, OSError) as e:
        raise InputError("--meshes", str(js_path), f"is not a parts.json synth wrote ({type(e).__name__})", fix) from None
    made = js.get("design", {})
    want = {"kind": design.transmission.kind, "transmission": transmission_dict(design)}
    same = made.get("kind") == want["kind"] and len(made.get("lengths_m", [])) == design.n and np.allclose(
        made.get("lengths_m", []), design.finger.lengths, rtol=0, atol=1e-8) and _close(made.get("transmission"),
                                                                                      want["transmission"])
    if not same:
        raise InputError("--meshes", str(js_path), "was made for another design (its lengths or transmission differ "
                         "from this file's)", fix)
    nm = Names(design.n)
    by = {p.get("name"): p for p in parts}
    for i, li in enumerate(design.finger.lengths, 1):
        p = by.get(nm.phalanx(i))
        pins = {q["name"]: q["center_m"] for q in (p or {}).get("pins", [])}
        a, b = pins.get(nm.joint(i)), pins.get(nm.joint(i + 1)) if i < design.n else None
        ok = p is not None and a is not None and (i == design.n or (b is not None and abs(math.dist(a[:2], b[:2]) - li)
                                                                   <= 1e-5))
        if not ok:
            raise InputError("--meshes", str(js_path), f"was made for another design (phalanx {i} is not "
                             f"{mm(li)} between its pins)", fix)
    items = []
    for p in parts:
        f = d / p["file"]
        if not f.is_file():
            raise InputError("--meshes", str(f), "is missing", fix)
        items.append(Mesh(p["name"], str(f.resolve()), p["body"], float(p["mass_kg"]), tuple(p["com_m"]),
                          tuple(tuple(r) for r in p["inertia_kg_m2"])))
    host = {p["name"]: p["body"] for p in parts}
    for h in hardware:
        items.append(Mesh(h["name"], None, host[h["host"]], float(h["mass_kg"]), tuple(h["com_m"]),
                          tuple(tuple(r) for r in h["inertia_kg_m2"])))
    return Meshes(str(d.resolve()), tuple(items))


def transmission_dict(design: Design) -> dict:
    """The transmission's lengths [m] and angles [rad], as parts.json's ``design`` gives them."""
    t = design.transmission
    if t.kind == "tendon":
        return {"pulley_radii_m": list(t.radii)}
    return {"stages": [{"crank_length_m": s.a, "coupler_length_m": s.b, "output_length_m": s.c,
                        "output_angle_rad": s.psi, "assembly_mode": s.mode} for s in t.stages]}


def _close(a, b) -> bool:
    """JSON values equal, numbers to 1e-8 (m or rad)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return abs(a - b) <= 1e-8
    return a == b
