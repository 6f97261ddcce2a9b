"""A design as a planar MuJoCo model (MJCF), written with ``xml.etree``; MuJoCo is not imported.

Frame: the xy plane of the world is the base frame of the finger file; every hinge turns about +z.
``theta1`` sits at O (world origin) and ``theta2`` at O1 = (l1, 0, 0) of the proximal body, flexion
positive, θ1 = θ2 = 0 a straight finger along +x. The phalanx line lies on the +y face of the geoms
``proximal`` and ``distal`` (the face that touches the object), so a contact at x = k1 on that face
is the paper's k1, and likewise k2 from O1. Names, units and what the model assumes: README
"MuJoCo model".

Each joint's ``ref`` is the angle its body is drawn at, so qpos is the true angle (θ2 relative to the
proximal phalanx) and the default pose qpos0 already closes a four-bar's loop.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from ..model.design import Design
from ..model.errors import InputError
from ..model.finger import TWO_PI, cylinder_contact, in_arcs
from ..model.transmissions.linkage import closure, describe_arcs

THICKNESS = 0.05  # phalanx geom thickness (−y of the contact face), × l1
WIDTH = 0.2  # phalanx geom width along z, × l1
LINK_RADIUS = 0.01  # crank, coupler and output capsules, × l1 (visual; they never collide)
DENSITY = 2700.0  # kg/m³ (aluminium) for every body
TOGGLE_MARGIN = 1e-3  # rad kept off a four-bar toggle when it bounds the range
# Settling: every joint gets armature I = max(Ta / SETTLE_ACCEL, 10 × a phalanx's own inertia) and
# damping I / SETTLE_TIME, so motion is overdamped with time constant ≤ SETTLE_TIME. Neither acts at
# rest, so neither changes a static force.
SETTLE_ACCEL = 2000.0  # rad/s²
SETTLE_TIME = 1e-3  # s
# Settings under which the static contact forces agree with eq. (2) to ~1e-9 (benchmarks/simulation.py)
OPTION = {"timestep": "1e-4", "integrator": "implicitfast", "solver": "Newton", "tolerance": "1e-12",
          "ccd_tolerance": "1e-12", "ccd_iterations": "200",  # cylinders: MuJoCo's default leaves ~1e-3
          "iterations": "200", "ls_iterations": "50", "gravity": "0 0 0"}
SOLREF, SOLIMP = "2e-4 1", "0.9999 0.9999 1e-3"
# collision bits: proximal (1, 1), distal (1, 3); a default probe (1, 1) touches both, a probe with
# contype = 2, conaffinity = 2 touches the distal phalanx only (the grasp-state plane's setting)
PROXIMAL_BITS, DISTAL_BITS = ("1", "1"), ("1", "3")
OBJECT_PREFIX = "object_"  # geoms object_0, object_1, …: the cylinders, fixed in the world, touching both phalanges
PALM_DEPTH = 0.05  # × l1: the palm plate below its line (visual)


def _f(x: float) -> str:
    return f"{float(x):.17g}"


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


@dataclass(frozen=True)
class Pose:
    """Joint angles [rad] of one configuration with θ1 = 0: qpos in the model's joint order."""

    theta2: float
    crank: float | None = None  # angle of OA from +x (world = proximal frame at θ1 = 0)
    coupler: float | None = None  # angle of AB relative to OA

    def qpos(self, theta1: float = 0.0) -> list[float]:
        """qpos [rad] in the model's joint order: θ1, θ2 and, for a linkage, the crank at θ1 + crank and the coupler
        (relative to the crank)."""
        q = [theta1, self.theta2]
        if self.crank is not None:
            q += [theta1 + self.crank, self.coupler]
        return q


def pose(design: Design, theta2: float) -> Pose:
    """The configuration at θ2 (θ1 = 0); a linkage's loop closed in its assembly mode."""
    t = design.transmission
    if t.kind == "tendon":
        return Pose(float(theta2))
    cl = closure(float(theta2), design.l1, t.a, t.b, t.c, t.psi, t.sigma)
    if cl.disc < 0:
        raise InputError("theta2", f"{math.degrees(theta2):.6g} deg", "is where the linkage cannot close",
                         f"stay within {describe_arcs(t.arcs(design.l1))}")
    phi = math.atan2(cl.Ay, cl.Ax)
    gamma = math.atan2(cl.By - cl.Ay, cl.Bx - cl.Ax) - phi
    return Pose(float(theta2), phi, math.remainder(gamma, TWO_PI))


def theta2_range(design: Design) -> tuple[float, float] | None:
    """The range of joint theta2: the one arc the finger can be in (limits ∩ where the loop closes).

    A four-bar's toggle that bounds the arc is kept TOGGLE_MARGIN inside, where the loop still closes.
    None: no limit (the full circle). Several arcs cannot be one joint range: an input error.
    """
    arcs = design.allowed_arcs()
    if arcs is None:
        return None
    if len(arcs) > 1:
        raise InputError("transmission", design.transmission.kind,
                         f"reaches theta2 on several separate arcs {describe_arcs(arcs)}; one model holds one",
                         "change the joint limits so that one arc remains")
    lo, hi = arcs[0]
    f = design.finger
    if design.transmission.kind == "linkage":
        if not (f.limited and abs(lo - f.theta2_min) < 1e-12):
            lo += TOGGLE_MARGIN
        if not (f.limited and abs(hi - f.theta2_max) < 1e-12):
            hi -= TOGGLE_MARGIN
    return lo, hi


def reference_theta2(design: Design, contacts=()) -> float:
    """θ2 the bodies are drawn at: the first contact's, else 0 if reachable, else mid-range."""
    if contacts:
        return float(contacts[0].theta2)
    rng = theta2_range(design)
    if rng is None or (rng[0] <= 0 <= rng[1]):
        return 0.0
    return 0.5 * (rng[0] + rng[1])


def settling(design: Design) -> tuple[float, float]:
    """(armature [kg·m²], damping [N·m·s/rad]) of every joint."""
    own = DENSITY * THICKNESS * WIDTH * design.l1 ** 5 / 3  # proximal box about O
    arm = max(design.torque / SETTLE_ACCEL, 10 * own)
    return arm, arm / SETTLE_TIME


def _sub(parent, tag, **attrs):
    return ET.SubElement(parent, tag, {k: v for k, v in attrs.items() if v is not None})


def _box(body, name, length, t, w, bits):
    """A phalanx of `length` along +x with its contact face (+y) on the phalanx line y = 0."""
    return _sub(body, "geom", name=name, type="box", pos=_v(length / 2, -t / 2, 0), size=_v(length / 2, t / 2, w / 2),
                contype=bits[0], conaffinity=bits[1], rgba="0.55 0.55 0.6 1")


def mjcf(design: Design, contacts=(), name: str = "synth_finger", objects=(), palm: float | None = None) -> ET.ElementTree:
    """The MJCF tree of `design`; a keyframe ``contact_i`` (θ1 = 0, ctrl = Ta) per contact situation.

    ``objects``: cylinders (diameter, centre x, y [m] in the base frame), each a geom ``object_i`` fixed in
    the world that both phalanges touch (a capsule along z: its side is the cylinder's, and capsule–box
    contact is analytic). ``palm``: the palm line y = palm [m], a visual plate ``palm`` below it.
    """
    l1, l2, Ta = design.l1, design.l2, design.torque
    t = design.transmission
    rng = theta2_range(design)
    for i, c in enumerate(contacts):
        if not in_arcs(c.theta2, None if rng is None else [rng]):
            raise InputError(f"contacts[{i}].theta2", f"{math.degrees(c.theta2):.6g} deg",
                             "is outside the model's range of theta2", "keep contacts where the finger can be")
    th_ref = reference_theta2(design, contacts)
    ref = pose(design, th_ref)
    th, w, r = THICKNESS * l1, WIDTH * l1, LINK_RADIUS * l1

    root = ET.Element("mujoco", model=name)
    _sub(root, "compiler", angle="radian", autolimits="true")
    _sub(root, "option", **OPTION)
    default = _sub(root, "default")
    _sub(default, "geom", solref=SOLREF, solimp=SOLIMP, condim="1", margin="0", density=_f(DENSITY))
    arm, damp = settling(design)
    _sub(default, "joint", armature=_f(arm), damping=_f(damp))
    world = _sub(root, "worldbody")
    _sub(world, "site", name="O", pos="0 0 0", size=_f(r))
    if palm is not None:
        span = 2 * (l1 + l2)
        _sub(world, "geom", name="palm", type="box", pos=_v(0.25 * span, palm - PALM_DEPTH * l1 / 2, 0),
             size=_v(0.75 * span, PALM_DEPTH * l1 / 2, w), contype="0", conaffinity="0", rgba="0.75 0.7 0.6 1")
    for i, o in enumerate(objects):
        _sub(world, "geom", name=f"{OBJECT_PREFIX}{i}", type="capsule", pos=_v(o.x, o.y, 0),
             size=_v(o.diameter / 2, 0.75 * w), contype="1", conaffinity="1", priority="1", rgba="0.85 0.55 0.25 1")

    prox = _sub(world, "body", name="proximal_body", pos="0 0 0")
    _sub(prox, "joint", name="theta1", type="hinge", axis="0 0 1", pos="0 0 0")
    _box(prox, "proximal", l1, th, w, PROXIMAL_BITS)
    _sub(prox, "site", name="O1", pos=_v(l1, 0, 0), size=_f(r))
    dist = _sub(prox, "body", name="distal_body", pos=_v(l1, 0, 0), euler=_v(0, 0, th_ref))
    j2 = {"name": "theta2", "type": "hinge", "axis": "0 0 1", "pos": "0 0 0", "ref": _f(th_ref)}
    if design.spring.ks > 0:
        j2 |= {"stiffness": _f(design.spring.ks), "springref": _f(design.spring.theta2_0)}
    if rng is not None:  # a stop as stiff as the contacts: MuJoCo's default limit gives way under Ta
        j2 |= {"limited": "true", "range": _v(*rng), "solreflimit": SOLREF, "solimplimit": SOLIMP}
    _sub(dist, "joint", **j2)
    _box(dist, "distal", l2, th, w, DISTAL_BITS)
    _sub(dist, "site", name="tip", pos=_v(l2, 0, 0), size=_f(r))

    act = _sub(root, "actuator")
    if t.kind == "tendon":
        _tendon(root, act, prox, dist, t, Ta, w)
    else:
        _linkage(root, act, world, dist, t, ref, Ta, r)

    if contacts or objects:
        kf = _sub(root, "keyframe")
        for i, c in enumerate(contacts):
            _sub(kf, "key", name=f"contact_{i}", qpos=_v(*pose(design, c.theta2).qpos()), ctrl=_f(Ta))
        for i, o in enumerate(objects):  # the finger wrapped around the object: θ1 from the tangent at O
            _, _, th2, th1 = cylinder_contact(o.x, o.y, o.diameter / 2, l1)
            _sub(kf, "key", name=f"{OBJECT_PREFIX}{i}", qpos=_v(*pose(design, float(th2)).qpos(float(th1))), ctrl=_f(Ta))
    ET.indent(root)
    return ET.ElementTree(root)


def _tendon(root, act, prox, dist, t, Ta, w) -> None:
    """Pitch circles (visual), the fixed tendon r1·θ1 + r2·θ2, and `drive` pulling it with gear 1/r1."""
    for body, radius, nm in ((prox, t.r1, "proximal_pulley"), (dist, t.r2, "distal_pulley")):
        _sub(body, "geom", name=nm, type="cylinder", size=_v(radius, w / 2), contype="0", conaffinity="0",
             group="2", rgba="0.2 0.4 0.8 0.4", mass="0")
    ten = _sub(_sub(root, "tendon"), "fixed", name="transmission")
    _sub(ten, "joint", joint="theta1", coef=_f(t.r1))
    _sub(ten, "joint", joint="theta2", coef=_f(t.r2))
    # tension Ta/r1 along the tendon: τ = (r1, r2)·Ta/r1 = (Ta, α Ta)
    _sub(act, "motor", name="drive", tendon="transmission", gear=_f(1 / t.r1), ctrlrange=_v(0, 2 * Ta))


def _linkage(root, act, world, dist, t, ref: Pose, Ta, r) -> None:
    """Output link on the distal body, crank and coupler from O, the loop closed by a connect at B."""
    B = (t.c * math.cos(t.psi), -t.c * math.sin(t.psi))  # O1B at θ2 − ψ: at −ψ in the distal frame
    out = _sub(dist, "body", name="output_body")
    _sub(out, "geom", name="output", type="capsule", fromto=_v(0, 0, 0, *B, 0), size=_f(r),
         contype="0", conaffinity="0", rgba="0.5 0.3 0.7 1")
    _sub(out, "site", name="B_output", pos=_v(*B, 0), size=_f(r))
    crank = _sub(world, "body", name="crank_body", pos="0 0 0", euler=_v(0, 0, ref.crank))
    _sub(crank, "joint", name="crank", type="hinge", axis="0 0 1", pos="0 0 0", ref=_f(ref.crank))
    _sub(crank, "geom", name="crank", type="capsule", fromto=_v(0, 0, 0, t.a, 0, 0), size=_f(r),
         contype="0", conaffinity="0", rgba="0.5 0.3 0.7 1")
    coup = _sub(crank, "body", name="coupler_body", pos=_v(t.a, 0, 0), euler=_v(0, 0, ref.coupler))
    _sub(coup, "joint", name="coupler", type="hinge", axis="0 0 1", pos="0 0 0", ref=_f(ref.coupler))
    _sub(coup, "geom", name="coupler", type="capsule", fromto=_v(0, 0, 0, t.b, 0, 0), size=_f(r),
         contype="0", conaffinity="0", rgba="0.5 0.3 0.7 1")
    _sub(coup, "site", name="B_coupler", pos=_v(t.b, 0, 0), size=_f(r))
    _sub(_sub(root, "equality"), "connect", name="loop", site1="B_coupler", site2="B_output",
         solref=SOLREF, solimp=SOLIMP)
    _sub(act, "motor", name="drive", joint="crank", gear="1", ctrlrange=_v(-2 * Ta, 2 * Ta))


def mjcf_string(design: Design, contacts=(), objects=(), palm: float | None = None) -> str:
    """The MJCF text of :func:`mjcf` (contacts, cylinders and palm as there)."""
    return ET.tostring(mjcf(design, contacts, objects=objects, palm=palm).getroot(), encoding="unicode") + "\n"
