"""A design as a planar MuJoCo model (MJCF), written with ``xml.etree``; MuJoCo is not imported.

Frame: the xy plane of the world is the base frame of the finger file; every hinge turns about +z.
Joint ``theta1`` sits at O (world origin), ``theta<i>`` at the end of phalanx i−1 and relative to it, flexion
positive; all zero is a straight finger along +x. Each phalanx's line lies on the +y face of its geom (the face
that touches the object), so a contact at x = k_i on that face is the paper's k_i. A tendon is one fixed tendon
Σ r_i θ_i pulled by ``drive`` with gear 1/r_1. A four-bar per joint i = 2..n: its crank pivots at joint i−1 (the
actuated ``crank`` at O, a later one on the ``rocker<i>`` body), its output link is on phalanx i (for a cascade
also on the next stage's crank), and a ``connect`` equality closes its loop. `Names` names the parts.
Names, units and what the model assumes: docs: How-to, MuJoCo checks.

Each joint's ``ref`` is the angle its body is drawn at, so qpos is the true angle and the default pose qpos0
already closes every loop.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..analysis.interference import base_radius
from ..model.design import Design
from ..model.errors import CannotAssemble, InputError
from ..model.finger import TWO_PI, cylinder_wrap, in_arcs, intersect_arcs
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
OBJECT_PREFIX = "object_"  # geoms object_0, object_1, …: the cylinders, fixed in the world, touching every phalanx
PALM_DEPTH = 0.05  # × l1: the palm plate below its line (visual)


def _f(x: float) -> str:
    return f"{float(x):.17g}"


def _v(*xs) -> str:
    return " ".join(_f(x) for x in xs)


@dataclass(frozen=True)
class Names:
    """The names of an n-phalanx model's parts. Two phalanges keep the paper's: geoms ``proximal`` and ``distal``
    (bodies ``proximal_body``, ``distal_body``), sites O, O1 and tip, the pitch circles, one four-bar ``crank``,
    ``coupler``, ``output`` (in ``output_body``) with sites ``B_coupler``, ``B_output`` and the ``loop``. n ≥ 3
    number them: ``phalanx<i>``, and stage i's ``crank<i>`` geom, ``coupler<i>``, ``output<i>`` (on its holder),
    ``B<i>_coupler``, ``B<i>_output``, ``loop<i>``.

    Collision bits: for two phalanges proximal (1, 1) and distal (1, 3), so that contype 2, conaffinity 2 touches
    the distal phalanx alone; for n, phalanx i has (2^i, 2^i), so that a probe with those bits touches it alone.
    """

    n: int

    @property
    def paper(self) -> bool:
        """The paper's finger of two phalanges, with its names and its drawn sites and pitch circles."""
        return self.n == 2

    def phalanx(self, i: int) -> str:
        """Geom of phalanx i (1..n); its body is this name + ``_body``."""
        return ("proximal", "distal")[i - 1] if self.paper else f"phalanx{i}"

    def joint(self, i: int) -> str:
        """The point of joint i (1..n): the paper's O, O1 (its sites and drawing pins), else J<i> (drawing pins)."""
        return ("O", "O1")[i - 1] if self.paper else f"J{i}"

    def body(self, i: int) -> str:
        """Body of phalanx i (1..n)."""
        return f"{self.phalanx(i)}_body"

    def stage(self, i: int) -> str:
        """The suffix of four-bar stage i's (2..n) parts: none for two phalanges, else i."""
        return "" if self.paper else str(i)

    @staticmethod
    def crank(i: int) -> str:
        """Joint of stage i's crank (2..n): ``crank`` at O, ``rocker<i>`` at joint i − 1; its body is + ``_body``."""
        return "crank" if i == 2 else f"rocker{i}"

    def bits(self, i: int) -> tuple[str, str]:
        """(contype, conaffinity) of phalanx i's geom (1..n)."""
        if self.paper:
            return ("1", "1") if i == 1 else ("1", "3")
        b = str(1 << i)
        return b, b

    def object_bits(self) -> str:
        """contype = conaffinity of an object that touches every phalanx: the phalanges' contypes or-ed."""
        out = 0
        for i in range(1, self.n + 1):
            out |= int(self.bits(i)[0])
        return str(out)


def joint_range(design: Design, j: int) -> tuple[float, float] | None:
    """The range [rad] of joint j (1..n) in the model: its limits, and for joint n of a four-bar finger also where
    the last four-bar closes (it depends on θ_n alone), kept TOGGLE_MARGIN inside a toggle that bounds it. None: no
    limit (the full circle). Several arcs cannot be one joint range: an input error."""
    f, t = design.finger, design.transmission
    lim = f.joint_limits(j)
    if j < design.n or t.kind != "linkage":
        return lim
    arcs = intersect_arcs(t.stages[-1].arcs(f.lengths[-2]), None if lim is None else [lim])
    if arcs is None:
        return None
    if not arcs:
        raise CannotAssemble(f"transmission.stages[{j - 2}]", "four-bar", f"closes nowhere within joint {j}'s limits",
                             "change its a, b, c or psi, or the limits")
    if len(arcs) > 1:
        raise InputError("transmission", t.kind, f"reaches theta{j} on several separate arcs {describe_arcs(arcs)}; "
                         "one model holds one", "change the joint limits so that one arc remains")
    lo, hi = arcs[0]
    if not (lim is not None and abs(lo - lim[0]) < 1e-12):
        lo += TOGGLE_MARGIN
    if not (lim is not None and abs(hi - lim[1]) < 1e-12):
        hi -= TOGGLE_MARGIN
    return lo, hi


def reference_pose(design: Design, contacts=()) -> np.ndarray:
    """Joint angles θ (n,) [rad] the bodies are drawn at: the first contact's; else each joint at 0 where its
    range allows, else mid-range."""
    if contacts:
        return np.asarray(contacts[0].theta, float)
    out = []
    for j in range(1, design.n + 1):
        rng = joint_range(design, j)
        out.append(0.0 if rng is None or rng[0] <= 0 <= rng[1] else 0.5 * (rng[0] + rng[1]))
    return np.array(out)


def loop_angles(design: Design, theta) -> dict[int, tuple[float, float]]:
    """Each four-bar stage i = 2..n at joint angles θ (n,) [rad]: (κ_i, γ_i) [rad], the angle of its crank in the
    frame of phalanx i − 1 and of its coupler relative to the crank, the loop closed in its assembly mode
    (`synth.model.transmissions.Linkage.states`); CannotAssemble where a stage does not close."""
    theta = np.asarray(theta, float)
    n, L, tr = design.n, design.finger.lengths, design.transmission
    states = tr.states(design.finger, theta[None, :])
    out = {}
    for i in range(2, n + 1):
        s, st = tr.stages[i - 2], states[i - 2]
        if not st.assembles[0]:
            fix = (f"stay within {describe_arcs(s.arcs(L[i - 2]))}" if i == n else
                   "move the joints to where every stage closes")
            raise CannotAssemble(f"theta{i}", f"{math.degrees(theta[i - 1]):.6g} deg",
                                 "is where the linkage cannot close", fix)
        kappa = float(st.crank_angle[0])
        ahead = float(states[i - 1].crank_angle[0]) if i < n else 0.0
        cl = closure(theta[i - 1] + ahead, L[i - 2], s.a, s.b, s.c, s.psi, s.sigma)
        out[i] = kappa, math.remainder(math.atan2(float(cl.By - cl.Ay), float(cl.Bx - cl.Ax)) - kappa, TWO_PI)
    return out


def joint_qpos(design: Design, theta) -> dict[str, float]:
    """Joint name → qpos [rad] at joint angles θ (n,) [rad], every loop closed: θ_i, and per stage the crank's
    angle relative to its body's parent and the coupler's relative to the crank."""
    theta = [float(x) for x in theta]
    nm = Names(design.n)
    q = {f"theta{i + 1}": theta[i] for i in range(design.n)}
    if design.transmission.kind == "linkage":
        for i, (kappa, gamma) in loop_angles(design, theta).items():
            q[nm.crank(i)] = theta[0 if i == 2 else i - 2] + kappa
            q[f"coupler{nm.stage(i)}"] = gamma
    return q


def settling(design: Design) -> tuple[float, float]:
    """(armature [kg·m²], damping [N·m·s/rad]) of every joint."""
    own = DENSITY * THICKNESS * WIDTH * design.l1 ** 5 / 3  # proximal box about O
    arm = max(design.torque / SETTLE_ACCEL, 10 * own)
    return arm, arm / SETTLE_TIME


def _sub(parent, tag, **attrs):
    return ET.SubElement(parent, tag, {k: v for k, v in attrs.items() if v is not None})


def _capsule(body, name, end, r):
    """A visual link from the body's origin to ``end`` (x, y) [m]."""
    _sub(body, "geom", name=name, type="capsule", fromto=_v(0, 0, 0, *end, 0), size=_f(r), contype="0",
         conaffinity="0", rgba="0.5 0.3 0.7 1")


def mjcf(design: Design, contacts=(), name: str = "synth_finger", objects=(), palm: float | None = None,
         held: int = 0, at=None, meshes=None, mesh_base: str | None = None) -> ET.ElementTree:
    """The MJCF tree of ``design``; a keyframe ``contact_i`` (the contact's joint angles, ctrl = Ta) per
    `synth.model.finger.Contact`.

    ``objects``: cylinders (`synth.model.finger.Cylinder`), each a geom ``object_i`` fixed in the world that
    every phalanx touches (a capsule along z: its side is the cylinder's, and capsule–box contact is analytic), and
    a keyframe ``object_i`` of the finger wrapped round it. ``palm``: the palm line y = palm [m], a visual plate
    ``palm`` below it, open where the finger's base (a disc about joint 1, analysis/interference.py) meets it. ``held`` = h > 0 (a tendon finger, no contacts): joints 1..h have no hinge, so phalanges
    1..h are fixed at the angles ``at`` (n,) [rad] (default: the reference pose), as a palm.

    ``meshes`` (:class:`synth.exports.parts.Meshes`, from an STL export's parts.json): each body also carries the
    printed parts fixed to it as mesh geoms (visual: group 1, no collision; the contacts stay on the boxes, whose
    +y face is the solids' contact face) and its ``inertial`` is the mass, centre of mass and inertia of those
    parts and their pins, from the solids. The STL paths are written relative to ``mesh_base`` (the model's
    directory), else absolute.
    """
    L, Ta, n, tr = design.finger.lengths, design.torque, design.n, design.transmission
    nm = Names(n)
    if held and (contacts or tr.kind != "tendon"):
        raise ValueError("held joints are for a tendon finger's model without contacts")
    ranges = [joint_range(design, j) for j in range(1, n + 1)]
    for i, c in enumerate(contacts):
        for j in range(2, n + 1):
            if not in_arcs(c.theta[j - 1], None if ranges[j - 1] is None else [ranges[j - 1]]):
                raise InputError(f"contacts[{i}].theta{j}", f"{math.degrees(c.theta[j - 1]):.6g} deg",
                                 f"is outside the model's range of theta{j}", "keep contacts where the finger can be")
    th_ref = reference_pose(design, contacts) if at is None else np.asarray(at, float)
    ref = joint_qpos(design, th_ref)
    th, w, r = THICKNESS * L[0], WIDTH * L[0], LINK_RADIUS * L[0]

    root = ET.Element("mujoco", model=name)
    _sub(root, "compiler", angle="radian", autolimits="true")
    _sub(root, "option", **OPTION)
    default = _sub(root, "default")
    _sub(default, "geom", solref=SOLREF, solimp=SOLIMP, condim="1", margin="0", density=_f(DENSITY))
    arm, damp = settling(design)
    _sub(default, "joint", armature=_f(arm), damping=_f(damp))
    world = _sub(root, "worldbody")
    if nm.paper:
        _sub(world, "site", name=nm.joint(1), pos="0 0 0", size=_f(r))
    if palm is not None:  # the plate, open where the base (the disc the first crank or pulley turns in) meets it
        span, rb = 2 * sum(L), base_radius(design)
        gap = math.sqrt(max(rb * rb - palm * palm, 0.0))
        y, hy = palm - PALM_DEPTH * L[0] / 2, PALM_DEPTH * L[0] / 2
        for name, x0, x1 in (("palm", gap, 1.0 * span), ("palm_back", -0.5 * span, -gap)):
            _sub(world, "geom", name=name, type="box", pos=_v((x0 + x1) / 2, y, 0), size=_v((x1 - x0) / 2, hy, w),
                 contype="0", conaffinity="0", rgba="0.75 0.7 0.6 1")

    bits = nm.object_bits()
    for i, o in enumerate(objects):
        _sub(world, "geom", name=f"{OBJECT_PREFIX}{i}", type="capsule", pos=_v(o.x, o.y, 0),
             size=_v(o.diameter / 2, 0.75 * w), contype=bits, conaffinity=bits, priority="1",
             rgba="0.85 0.55 0.25 1")

    sp, bodies, parent = design.spring, [], world
    for i in range(1, n + 1):
        first = nm.paper and i == 1  # the paper's proximal phalanx is drawn at θ1 = 0
        b = _sub(parent, "body", name=nm.body(i), pos=_v(0 if i == 1 else L[i - 2], 0, 0),
                 euler=None if first else _v(0, 0, th_ref[i - 1]))
        j = {"name": f"theta{i}", "type": "hinge", "axis": "0 0 1", "pos": "0 0 0",
             "ref": None if first else _f(th_ref[i - 1])}
        ks, t0 = (sp.base_stiffness, sp.base_neutral_angle) if i == 1 else (sp.stiffness[i - 2], sp.neutral_angle[i - 2])
        if ks > 0:
            j |= {"stiffness": _f(ks), "springref": _f(t0)}
        if ranges[i - 1] is not None:  # a stop as stiff as the contacts: MuJoCo's default limit gives way under Ta
            j |= {"limited": "true", "range": _v(*ranges[i - 1]), "solreflimit": SOLREF, "solimplimit": SOLIMP}
        if i > held:
            _sub(b, "joint", **j)
        ct, ca = nm.bits(i)
        _sub(b, "geom", name=nm.phalanx(i), type="box", pos=_v(L[i - 1] / 2, -th / 2, 0),
             size=_v(L[i - 1] / 2, th / 2, w / 2), contype=ct, conaffinity=ca, rgba="0.55 0.55 0.6 1")
        if nm.paper:
            _sub(b, "site", name=nm.joint(2) if i == 1 else "tip", pos=_v(L[i - 1], 0, 0), size=_f(r))
        bodies.append(b)
        parent = b

    act = _sub(root, "actuator")
    if tr.kind == "tendon":
        if nm.paper:  # pitch circles (visual)
            for b, radius, i in zip(bodies, tr.radii, (1, 2)):
                _sub(b, "geom", name=f"{nm.phalanx(i)}_pulley", type="cylinder", size=_v(radius, w / 2),
                     contype="0", conaffinity="0", group="2", rgba="0.2 0.4 0.8 0.4", mass="0")
        ten = _sub(_sub(root, "tendon"), "fixed", name="transmission")
        for i, radius in enumerate(tr.radii[held:], held + 1):
            _sub(ten, "joint", joint=f"theta{i}", coef=_f(radius))
        # tension Ta/r1 along the tendon: τ_i = r_i Ta/r1
        _sub(act, "motor", name="drive", tendon="transmission", gear=_f(1 / tr.radii[0]), ctrlrange=_v(0, 2 * Ta))
    else:
        _cascade(root, act, world, bodies, design, ref, nm, r)

    if meshes is not None:
        _meshes(root, world, meshes, mesh_base)
    if contacts or objects:
        order = [j.get("name") for j in world.iter("joint")]
        kf = _sub(root, "keyframe")
        poses = [(f"contact_{i}", c.theta) for i, c in enumerate(contacts)]
        # the finger wrapped round each object: θ1 from the tangent at O
        poses += [(f"{OBJECT_PREFIX}{i}", cylinder_wrap(o.x, o.y, o.diameter / 2, L)[1]) for i, o in enumerate(objects)]
        for key, theta in poses:
            q = joint_qpos(design, theta)
            _sub(kf, "key", name=key, qpos=_v(*(q[jn] for jn in order)), ctrl=_f(Ta))
    ET.indent(root)
    return ET.ElementTree(root)


def _meshes(root, world, meshes, base: str | None) -> None:
    """Mesh geoms of the printed parts on their bodies, and each body's inertial from the solids."""
    import os

    asset = ET.Element("asset")
    root.insert(list(root).index(world), asset)
    by_name = {b.get("name"): b for b in world.iter("body")}
    for m in meshes.items:
        if m.file is None:
            continue
        f = os.path.relpath(m.file, base) if base is not None else m.file
        _sub(asset, "mesh", name=f"mesh_{m.name}", file=f, scale="0.001 0.001 0.001")
        host = world if m.body == "world" else by_name[m.body]
        _sub(host, "geom", name=f"mesh_{m.name}", type="mesh", mesh=f"mesh_{m.name}", contype="0", conaffinity="0",
             group="1", mass="0", rgba="0.9 0.9 0.85 1" if m.body == "world" else "0.35 0.55 0.8 1")
    for body, (mass, com, inertia) in meshes.bodies().items():
        if body == "world":
            continue
        el = ET.Element("inertial", pos=_v(*com), mass=_f(mass),
                        fullinertia=_v(inertia[0][0], inertia[1][1], inertia[2][2], inertia[0][1], inertia[0][2],
                                       inertia[1][2]))
        by_name[body].insert(0, el)


def _cascade(root, act, world, bodies, design: Design, ref: dict, nm: Names, r) -> None:
    """Per stage i = 2..n: the crank (at O, else a rocker on phalanx i − 2's body at joint i − 1) and the coupler,
    the output link (on phalanx i, or on the next stage's crank), the loop closed by a connect at B_i; the crank
    at O driven."""
    L, eq, cranks = design.finger.lengths, _sub(root, "equality"), {}
    for i, s in enumerate(design.transmission.stages, start=2):
        jn, sfx = nm.crank(i), nm.stage(i)
        crank = _sub(world if i == 2 else bodies[i - 3], "body", name=f"{jn}_body",
                     pos=_v(0 if i == 2 else L[i - 3], 0, 0), euler=_v(0, 0, ref[jn]))
        _sub(crank, "joint", name=jn, type="hinge", axis="0 0 1", pos="0 0 0", ref=_f(ref[jn]))
        _capsule(crank, f"crank{sfx}", (s.a, 0.0), r)
        cranks[i] = crank
        coup = _sub(crank, "body", name=f"coupler{sfx}_body", pos=_v(s.a, 0, 0), euler=_v(0, 0, ref[f"coupler{sfx}"]))
        _sub(coup, "joint", name=f"coupler{sfx}", type="hinge", axis="0 0 1", pos="0 0 0", ref=_f(ref[f"coupler{sfx}"]))
        _capsule(coup, f"coupler{sfx}", (s.b, 0.0), r)
        _sub(coup, "site", name=f"B{sfx}_coupler", pos=_v(s.b, 0, 0), size=_f(r))
    for i, s in enumerate(design.transmission.stages, start=2):
        sfx = nm.stage(i)
        holder = cranks[i + 1] if i < design.n else bodies[-1]
        if nm.paper:
            holder = _sub(holder, "body", name="output_body")
        B = (s.c * math.cos(s.psi), -s.c * math.sin(s.psi))  # O_iB at θ_i − ψ: at −ψ in the output link's frame
        _capsule(holder, f"output{sfx}", B, r)
        _sub(holder, "site", name=f"B{sfx}_output", pos=_v(*B, 0), size=_f(r))
        _sub(eq, "connect", name=f"loop{sfx}", site1=f"B{sfx}_coupler", site2=f"B{sfx}_output", solref=SOLREF,
             solimp=SOLIMP)
    _sub(act, "motor", name="drive", joint="crank", gear="1", ctrlrange=_v(-2 * design.torque, 2 * design.torque))


def mjcf_string(design: Design, contacts=(), objects=(), palm: float | None = None, held: int = 0, at=None,
                meshes=None, mesh_base: str | None = None) -> str:
    """The MJCF text of `mjcf` (contacts, cylinders, palm, held joints and meshes as there)."""
    return ET.tostring(mjcf(design, contacts, objects=objects, palm=palm, held=held, at=at, meshes=meshes,
                            mesh_base=mesh_base).getroot(), encoding="unicode") + "\n"
