"""A finger of n phalanges as a planar MuJoCo model (MJCF), with the conventions of synth/export/mjcf.py.

Bodies ``phalanx_1`` … ``phalanx_n`` nest along the chain, each with its hinge ``theta_i`` (θ_1 at O, θ_i relative
to phalanx i−1) and its contact face on +y. Geom ``phalanx_i`` collides with bit i only, so a probe with that bit
touches that phalanx alone. A tendon is one fixed tendon Σ r_i θ_i pulled by ``drive`` with gear 1/r_1. A cascade
of four-bars has the actuated ``crank`` at O (stage 2); each later stage's crank is a ``rocker_i`` body hinged at
joint i−1, which also carries the previous stage's output link; every loop is closed by a ``connect`` equality.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..model.chain import ChainDesign
from ..model.transmissions.linkage import closure
from .mjcf import (
    DENSITY,
    LINK_RADIUS,
    OPTION,
    SETTLE_ACCEL,
    SETTLE_TIME,
    SOLIMP,
    SOLREF,
    THICKNESS,
    WIDTH,
    _f,
    _sub,
    _v,
)


def _bits(i: int) -> tuple[str, str]:
    b = str(1 << (i + 1))
    return b, b


def chain_pose(design: ChainDesign, theta) -> dict[str, float]:
    """Joint name → qpos [rad] at joint angles θ (n,) [rad], loops closed."""
    theta = np.asarray(theta, float)
    q = {f"theta{i + 1}": float(theta[i]) for i in range(design.n)}
    tr = design.transmission
    if tr.kind == "linkage":
        L = design.finger.lengths
        sts = tr.states(design.finger, theta[None, :])
        for i in range(2, design.n + 1):
            s, kap = tr.stages[i - 2], float(sts[i - 2].crank_angle[0])
            ahead = float(sts[i - 1].crank_angle[0]) if i < design.n else 0.0
            cl = closure(theta[i - 1] + ahead, L[i - 2], s.a, s.b, s.c, s.psi, s.sigma)
            gamma = math.atan2(float(cl.By - cl.Ay), float(cl.Bx - cl.Ax)) - kap
            q["crank" if i == 2 else f"rocker{i}"] = float(theta[0] + kap) if i == 2 else float(theta[i - 2] + kap)
            q[f"coupler{i}"] = math.remainder(gamma, 2 * math.pi)
    return q


def chain_mjcf(design: ChainDesign, contacts=(), name: str = "synth_finger", held: int = 0, at=None) -> ET.ElementTree:
    """The MJCF tree; a keyframe ``contact_i`` (θ as given, ctrl = Ta) per contact situation (k, θ). With ``held`` =
    h > 0 (a tendon finger, no contacts), joints 1..h have no hinge: phalanges 1..h are fixed at the angles ``at``
    (n,) [rad] (default 0), as a palm."""
    L, Ta, n = design.finger.lengths, design.torque, design.n
    if held and (contacts or design.transmission.kind != "tendon"):
        raise ValueError("held joints are for a tendon finger's model without contacts")
    th_ref = np.asarray(contacts[0][1], float) if contacts else np.zeros(n) if at is None else np.asarray(at, float)
    ref = chain_pose(design, th_ref)
    t, w, r = THICKNESS * L[0], WIDTH * L[0], LINK_RADIUS * L[0]
    root = ET.Element("mujoco", model=name)
    _sub(root, "compiler", angle="radian", autolimits="true")
    _sub(root, "option", **OPTION)
    default = _sub(root, "default")
    _sub(default, "geom", solref=SOLREF, solimp=SOLIMP, condim="1", margin="0", density=_f(DENSITY))
    arm = max(Ta / SETTLE_ACCEL, 10 * DENSITY * THICKNESS * WIDTH * L[0] ** 5 / 3)
    _sub(default, "joint", armature=_f(arm), damping=_f(arm / SETTLE_TIME))
    world = _sub(root, "worldbody")
    bodies, parent = [], world
    for i in range(n):
        b = _sub(parent, "body", name=f"phalanx{i + 1}_body", pos=_v(0 if i == 0 else L[i - 1], 0, 0),
                 euler=_v(0, 0, th_ref[i]))
        j = {"name": f"theta{i + 1}", "type": "hinge", "axis": "0 0 1", "pos": "0 0 0", "ref": _f(th_ref[i])}
        sp = design.spring
        ks, t0 = (sp.base_stiffness, sp.base_neutral_angle) if i == 0 else (sp.stiffness[i - 1], sp.neutral_angle[i - 1])
        if ks > 0:
            j |= {"stiffness": _f(ks), "springref": _f(t0)}
        lim = design.finger.joint_limits(i + 1)
        if lim is not None:
            j |= {"limited": "true", "range": _v(*lim), "solreflimit": SOLREF, "solimplimit": SOLIMP}
        if i >= held:
            _sub(b, "joint", **j)
        bits = _bits(i)
        _sub(b, "geom", name=f"phalanx{i + 1}", type="box", pos=_v(L[i] / 2, -t / 2, 0),
             size=_v(L[i] / 2, t / 2, w / 2), contype=bits[0], conaffinity=bits[1], rgba="0.55 0.55 0.6 1")
        bodies.append(b)
        parent = b
    act = _sub(root, "actuator")
    tr = design.transmission
    if tr.kind == "tendon":
        ten = _sub(_sub(root, "tendon"), "fixed", name="transmission")
        for i, radius in enumerate(tr.radii[held:], held):
            _sub(ten, "joint", joint=f"theta{i + 1}", coef=_f(radius))
        _sub(act, "motor", name="drive", tendon="transmission", gear=_f(1 / tr.radii[0]), ctrlrange=_v(0, 2 * Ta))
    else:
        eq = _sub(root, "equality")
        cranks = {}
        for i in range(2, n + 1):  # stage i drives joint i; its crank pivots at joint i − 1
            s = tr.stages[i - 2]
            jn = "crank" if i == 2 else f"rocker{i}"
            holder = world if i == 2 else bodies[i - 3]
            crank = _sub(holder, "body", name=f"{jn}_body", pos=_v(0 if i == 2 else L[i - 3], 0, 0),
                         euler=_v(0, 0, ref[jn]))
            _sub(crank, "joint", name=jn, type="hinge", axis="0 0 1", pos="0 0 0", ref=_f(ref[jn]))
            _link(crank, f"crank{i}", s.a, 0.0, r)
            cranks[i] = crank
            coup = _sub(crank, "body", name=f"coupler{i}_body", pos=_v(s.a, 0, 0), euler=_v(0, 0, ref[f"coupler{i}"]))
            _sub(coup, "joint", name=f"coupler{i}", type="hinge", axis="0 0 1", pos="0 0 0",
                 ref=_f(ref[f"coupler{i}"]))
            _link(coup, f"coupler{i}", s.b, 0.0, r)
            _sub(coup, "site", name=f"B{i}_coupler", pos=_v(s.b, 0, 0), size=_f(r))
        for i in range(2, n + 1):  # each output link: on the next stage's rocker, or on the last phalanx
            s = tr.stages[i - 2]
            holder = cranks[i + 1] if i < n else bodies[n - 1]
            B = (s.c * math.cos(s.psi), -s.c * math.sin(s.psi))
            _sub(holder, "geom", name=f"output{i}", type="capsule", fromto=_v(0, 0, 0, *B, 0), size=_f(r),
                 contype="0", conaffinity="0", rgba="0.5 0.3 0.7 1")
            _sub(holder, "site", name=f"B{i}_output", pos=_v(*B, 0), size=_f(r))
            _sub(eq, "connect", name=f"loop{i}", site1=f"B{i}_coupler", site2=f"B{i}_output", solref=SOLREF,
                 solimp=SOLIMP)
        _sub(act, "motor", name="drive", joint="crank", gear="1", ctrlrange=_v(-2 * Ta, 2 * Ta))
    if contacts:
        order = [j.get("name") for j in world.iter("joint")]
        kf = _sub(root, "keyframe")
        for i, (_, th) in enumerate(contacts):
            q = chain_pose(design, th)
            _sub(kf, "key", name=f"contact_{i}", qpos=_v(*(q[o] for o in order)), ctrl=_f(Ta))
    ET.indent(root)
    return ET.ElementTree(root)


def _link(body, name, length, angle, r):
    _sub(body, "geom", name=name, type="capsule", fromto=_v(0, 0, 0, length * math.cos(angle),
                                                            length * math.sin(angle), 0), size=_f(r),
         contype="0", conaffinity="0", rgba="0.5 0.3 0.7 1")


def chain_mjcf_string(design: ChainDesign, contacts=(), held: int = 0, at=None) -> str:
    """The MJCF text of :func:`chain_mjcf`."""
    return ET.tostring(chain_mjcf(design, contacts, held=held, at=at).getroot(), encoding="unicode") + "\n"
