"""MuJoCo against the n-phalanx model (`synth simulate` on an n-phalanx file): the finger of
synth/export/chain_mjcf.py driven with Ta against one probe per phalanx, its settled contact forces beside
f = J⁻ᵀ Tᵀ t; closed from open on fixed cylinders; and the distal pair's fates on the whole chain."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exports.chain_mjcf import chain_mjcf_string, chain_pose
from ..exports.mjcf import SOLIMP, SOLREF
from ..model.chain import ChainDesign, cylinder_situation
from ..model.errors import CannotAssemble, InputError
from ..model.finger import in_arcs
from .mujoco import CHECK_S, GRASP_RAMP_S, GRASP_T_MAX, HOLD_S, RAMP_S, SETTLE_TAUS, SPEEDUP, _mujoco, _Rest
from .results import FORCE_TOL, GRASP_ANGLE_TOL, GRASP_FORCE_TOL, GRASP_LENGTH_TOL, relative_difference


@dataclass(frozen=True)
class ChainContactSim:
    """One contact situation driven against probes: the model's forces f [N], MuJoCo's, and the verdict. Where every
    force of the model is > 0 the contact holds and each relative difference must be ≤ FORCE_TOL; elsewhere no
    equilibrium holds every contact, and a phalanx with f_i ≤ 0 must come away from its probe (gap [m] > 0, no
    force)."""

    k: tuple[float, ...]
    theta: tuple[float, ...]
    forces: tuple[float, ...]
    forces_sim: tuple[float, ...]
    holds: bool
    agrees: bool
    rel_diff: float | None
    opens: tuple[int, ...]  # phalanges (1-based) that must come away
    gaps: tuple[float, ...]
    residual_speed: float

    def to_dict(self) -> dict:
        return {"k": list(self.k), "theta": list(self.theta), "forces": list(self.forces),
                "forces_sim": list(self.forces_sim), "holds": self.holds, "agrees": self.agrees,
                "rel_diff": self.rel_diff, "opens": list(self.opens), "gaps": list(self.gaps),
                "residual_speed": self.residual_speed}


def chain_contact_check(design: ChainDesign, k, theta, rho: float | None = None) -> ChainContactSim:
    """Drive with Ta against probes touching phalanx i at k_i (θ as given, θ_1 included); compare with the model."""
    mj = _mujoco()
    k, theta = np.asarray(k, float), np.asarray(theta, float)
    n, L = design.n, design.finger.lengths
    spec = mj.MjSpec.from_string(chain_mjcf_string(design, [(k, theta)]))
    rho = 0.01 * L[0] if rho is None else rho
    half = 0.15 * L[0]
    for i in range(n):
        body = spec.worldbody.add_body(name=f"probe{i + 1}", mocap=True, pos=[0, 0, 1.0])
        bit = 1 << (i + 1)
        g = body.add_geom(name=f"probe{i + 1}", type=mj.mjtGeom.mjGEOM_CAPSULE, size=[rho, half, 0], priority=1,
                          condim=1, contype=bit, conaffinity=bit, rgba=[0.9, 0.2, 0.2, 1])
        g.solref = [float(x) for x in SOLREF.split()]
        g.solimp = [float(x) for x in SOLIMP.split()] + [0.5, 2.0]
    m = spec.compile()
    d = mj.MjData(m)
    q = chain_pose(design, theta)
    for name, v in q.items():
        d.qpos[m.joint(name).qposadr[0]] = v
    phi = np.cumsum(theta)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    O = np.vstack([[0.0, 0.0], np.cumsum(np.asarray(L)[:, None] * u, axis=0)[:-1]])
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    for i in range(n):
        P = O[i] + k[i] * u[i] + rho * nrm[i]
        d.mocap_pos[m.body(f"probe{i + 1}").mocapid[0]] = [P[0], P[1], 0.0]
    mj.mj_forward(m, d)
    n_ramp, n_hold = round(RAMP_S / m.opt.timestep), round(HOLD_S / m.opt.timestep)
    for s in range(n_ramp):
        d.ctrl[0] = design.torque * (s + 1) / n_ramp
        mj.mj_step(m, d)
    mj.mj_step(m, d, nstep=n_hold)
    ph = [m.geom(f"phalanx{i + 1}").id for i in range(n)]
    pr = [m.geom(f"probe{i + 1}").id for i in range(n)]
    sim = np.zeros(n)
    f6 = np.zeros(6)
    for c in range(d.ncon):
        con = d.contact[c]
        for i in range(n):
            if {con.geom1, con.geom2} == {ph[i], pr[i]}:
                mj.mj_contactForce(m, d, c, f6)
                sim[i] += f6[0]
    f = design.contact_forces(k, theta)
    scale = float(np.abs(f).sum())
    speed = float(np.abs(d.qvel).max())
    gaps = tuple(float(mj.mj_geomDistance(m, d, ph[i], pr[i], L[0], None)) for i in range(n))
    if np.all(f > 0):
        rel = max(relative_difference(sim[i], f[i], scale) for i in range(n))
        return ChainContactSim(tuple(k), tuple(theta), tuple(f), tuple(sim), True, bool(rel <= FORCE_TOL), rel, (), gaps,
                               speed)
    opens = tuple(int(i) + 1 for i in np.flatnonzero(f <= 0))
    # no equilibrium holds every contact: one of these phalanges leaves first, and the rest of the finger
    # moves on (with several, which one depends on the motion, not on the statics)
    ok = any(gaps[i - 1] > 0 and sim[i - 1] <= 1e-9 * scale for i in opens)
    return ChainContactSim(tuple(k), tuple(theta), tuple(f), tuple(sim), False, bool(ok), None, opens, gaps, speed)


def chain_simulate(design: ChainDesign, contacts) -> list[ChainContactSim]:
    """:func:`chain_contact_check` at each contact situation (k, θ)."""
    return [chain_contact_check(design, k, th) for k, th in contacts]


def max_rel_diff(results) -> float:
    """The largest relative force difference where contacts hold (NaN if none)."""
    v = [r.rel_diff for r in results if r.rel_diff is not None]
    return max(v) if v else math.nan


def chain_fate_model(design: ChainDesign, settings=None, at=None):
    """The fate model (synth.sim.mujoco.fate_model) of the distal pair on the whole chain's MuJoCo model: joints
    1..n−2 without hinges, so phalanges 1..n−2 are a palm fixed at the angles ``at`` (n,) [rad] (default 0); the
    tendon over all n pulleys, pulled with Ta; joint n−1 free of limits (the pair's θ1, as for 2 phalanges)."""
    from ..analysis.analysis import stability_design
    from .mujoco import FateSettings, fate_model

    pair, why = stability_design(design)
    if pair is None:
        raise ValueError(f"no distal pair: {why}")
    mj = _mujoco()
    n = design.n
    spec = mj.MjSpec.from_string(chain_mjcf_string(design, held=n - 2, at=at))
    prox, dist = f"theta{n - 1}", f"theta{n}"
    spec.joint(prox).limited = mj.mjtLimited.mjLIMITED_FALSE

    def pose(m, d, theta2):
        d.qpos[m.joint(prox).qposadr[0]] = 0.0
        d.qpos[m.joint(dist).qposadr[0]] = theta2

    return fate_model(pair, settings or FateSettings(), spec, (prox, dist), f"phalanx{n}_body", design.torque, pose)


@dataclass(frozen=True)
class ChainGraspSim:
    """The finger closed on a fixed cylinder in MuJoCo from open, against the model. The wrapped situation (every
    phalanx tangent: k (n,) [m], θ (n,) [rad]) and the model's forces there come from the closed form
    (synth.model.chain.cylinder_situation). Where every one of those forces is > 0 the run must rest there, every
    phalanx touching, within GRASP_LENGTH_TOL [m] and GRASP_ANGLE_TOL [rad], and MuJoCo's forces must equal the
    model's at MuJoCo's own rest within GRASP_FORCE_TOL; elsewhere (or where the wrap lies beyond a joint limit) no
    wrapped grasp holds and some phalanx must end off the object."""

    diameter: float
    center: tuple[float, float]
    k: tuple[float, ...]
    theta: tuple[float, ...]
    forces: tuple[float, ...]
    holds: bool
    touching: tuple[int, ...]  # phalanges (1-based) touching the object at rest
    k_sim: tuple[float | None, ...]
    theta_sim: tuple[float, ...]
    forces_sim: tuple[float, ...]
    forces_at_rest: tuple[float, ...]  # the model's forces at MuJoCo's rest (k_sim, θ_sim), where all touch
    time_s: float
    residual_speed: float
    agrees: bool
    reason: str | None = None

    def to_dict(self) -> dict:
        return {"diameter": self.diameter, "center": list(self.center), "k": list(self.k), "theta": list(self.theta),
                "forces": list(self.forces), "holds": self.holds, "touching": list(self.touching),
                "k_sim": list(self.k_sim), "theta_sim": list(self.theta_sim), "forces_sim": list(self.forces_sim),
                "forces_at_rest": list(self.forces_at_rest), "time_s": self.time_s,
                "residual_speed": self.residual_speed, "agrees": self.agrees, "reason": self.reason}


def chain_grasp_check(design: ChainDesign, obj, damping_ratio: float = 1.0, mass_scale: float = 1.0) -> ChainGraspSim:
    """Close the open finger on the fixed cylinder ``obj`` (diameter, x, y [m]): ctrl ramps 0 → Ta over GRASP_RAMP_S,
    then holds until the finger rests (as for fates) or GRASP_T_MAX; compare with the model. ``damping_ratio`` and
    ``mass_scale`` multiply every joint's damping, and the armature and masses: the rest must not depend on them."""
    mj = _mujoco()
    n, L = design.n, design.finger.lengths
    k_c, th_c = cylinder_situation(design.finger, obj.x, obj.y, obj.diameter / 2)
    f_c = design.contact_forces(k_c, th_c)
    spec = mj.MjSpec.from_string(chain_mjcf_string(design))
    bits = sum(1 << (i + 1) for i in range(n))
    g = spec.worldbody.add_geom(name="object", type=mj.mjtGeom.mjGEOM_CAPSULE, size=[obj.diameter / 2, 0.1 * L[0], 0],
                                pos=[obj.x, obj.y, 0], priority=1, condim=1, contype=bits, conaffinity=bits,
                                rgba=[0.85, 0.55, 0.25, 1])
    g.solref = [float(x) for x in SOLREF.split()]
    g.solimp = [float(x) for x in SOLIMP.split()] + [0.5, 2.0]
    for j in spec.joints:
        j.armature = j.armature / SPEEDUP * mass_scale
        j.damping = [j.damping[0] / SPEEDUP * damping_ratio, 0, 0]
    for geom in spec.geoms:
        geom.density = geom.density * mass_scale
    m = spec.compile()
    d = mj.MjData(m)
    obj_id = m.geom("object").id
    ph = [m.geom(f"phalanx{i + 1}").id for i in range(n)]
    _open_pose(m, d, design, ph, obj_id, obj)
    steps, ramp = max(1, round(CHECK_S / m.opt.timestep)), round(GRASP_RAMP_S / m.opt.timestep)
    rest = _Rest()
    tau = float(max(m.dof_armature / np.maximum(m.dof_damping, 1e-300)))
    while d.time < GRASP_T_MAX:
        for _ in range(steps):
            d.ctrl[0] = design.torque * min(1.0, (round(d.time / m.opt.timestep) + 1) / ramp)
            mj.mj_step(m, d)
        if rest.seen(d.time, float(np.abs(d.qvel).max())) and d.time > GRASP_RAMP_S:
            mj.mj_step(m, d, nstep=max(1, round(SETTLE_TAUS * tau / m.opt.timestep)))
            break
    force, k_sim = _touching(m, d, ph, obj_id)
    th_sim = np.array([float(d.qpos[m.joint(f"theta{i + 1}").qposadr[0]]) for i in range(n)])
    touching = tuple(i + 1 for i in range(n) if force[i] > 0)
    beyond = [j for j in range(1, n + 1) if (lim := design.finger.joint_limits(j)) is not None
              and not in_arcs(th_c[j - 1], [lim])]
    holds = bool(np.all(f_c > 0)) and not beyond
    at_rest, reason = (), None
    if len(touching) == n:
        at_rest = tuple(float(x) for x in design.contact_forces(np.array(k_sim), th_sim))
    if holds:
        ok = len(touching) == n
        if ok:
            scale = float(np.abs(at_rest).sum())
            ok = (max(abs(a - b) for a, b in zip(force, at_rest)) <= GRASP_FORCE_TOL * scale
                  and max(abs(a - b) for a, b in zip(k_sim, k_c)) <= GRASP_LENGTH_TOL
                  and float(np.max(np.abs(th_sim - th_c))) <= GRASP_ANGLE_TOL)
    else:
        ok = len(touching) < n
        lost = [i + 1 for i in range(n) if f_c[i] <= 0]
        reason = (f"the wrap needs theta{beyond[0]} = {math.degrees(th_c[beyond[0] - 1]):.4g} deg, outside joint "
                  f"{beyond[0]}'s limits" if beyond else
                  f"the model gives f{lost[0]} = {f_c[lost[0] - 1]:.4g} N <= 0 with every phalanx on the cylinder: "
                  "the wrapped grasp cannot hold")
    return ChainGraspSim(obj.diameter, (obj.x, obj.y), tuple(k_c), tuple(th_c), tuple(float(x) for x in f_c), holds,
                         touching, tuple(k_sim), tuple(float(x) for x in th_sim), tuple(float(x) for x in force),
                         at_rest, float(d.time), float(np.abs(d.qvel).max()), bool(ok), reason)


def _open_pose(m, d, design: ChainDesign, ph, obj_id: int, obj) -> None:
    """qpos of the open finger: joints 2..n straight (or at their nearest limit), turned away at joint 1 (5° steps,
    within its limits) until no phalanx geom ``ph`` is within 1e-3 l_1 of the object ``obj_id``."""
    mj = _mujoco()
    n, L = design.n, design.finger.lengths
    th = np.zeros(n)
    for j in range(2, n + 1):
        lim = design.finger.joint_limits(j)
        th[j - 1] = 0.0 if lim is None else min(max(0.0, lim[0]), lim[1])
    lim1 = design.finger.joint_limits(1)
    for t1 in np.radians(np.arange(0.0, -181.0, -5.0)):
        th[0] = t1 if lim1 is None else max(t1, lim1[0])
        mj.mj_resetData(m, d)
        try:
            q = chain_pose(design, th)
        except CannotAssemble:
            raise InputError("objects", obj.diameter, "the cascade does not close with the finger open (joints 2..n "
                             "at 0 or their limits)", "check the stages or the limits") from None
        for name, v in q.items():
            d.qpos[m.joint(name).qposadr[0]] = v
        mj.mj_forward(m, d)
        if all(mj.mj_geomDistance(m, d, p, obj_id, L[0], None) > 1e-3 * L[0] for p in ph):
            return
    raise InputError("contacts", [obj.x, obj.y], "the cylinder touches the finger however far it opens",
                     "move the object away from the base")


def _touching(m, d, ph, obj_id: int):
    """Per phalanx: the normal force [N] of its contacts with the object, and where along it they act, k_i [m] from
    joint i (force-weighted; None where it does not touch)."""
    mj = _mujoco()
    f6 = np.zeros(6)
    force, point = np.zeros(len(ph)), np.zeros((len(ph), 3))
    for c in range(d.ncon):
        con = d.contact[c]
        for i, g in enumerate(ph):
            if {con.geom1, con.geom2} == {g, obj_id}:
                mj.mj_contactForce(m, d, c, f6)
                force[i] += f6[0]
                point[i] += f6[0] * con.pos
    k = []
    for i in range(len(ph)):
        b = m.body(f"phalanx{i + 1}_body").id
        k.append(float((point[i] / force[i] - d.xpos[b]) @ d.xmat[b].reshape(3, 3)[:, 0]) if force[i] > 0 else None)
    return force, k
