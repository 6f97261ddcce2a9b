"""Check a design of any number of phalanges in MuJoCo: static contact forces against the model's
f = J⁻ᵀ τ (eq. 2 for two phalanges), grasp-state fates against μ* (the distal pair's for n ≥ 3), and the
closing sequence on the finger file's cylinders.

The model is the one `synth export --format mjcf` writes (`synth.exports.mjcf`), loaded as it
is; this module only adds what each check needs and reads the results. MuJoCo is imported here
alone, inside the functions (``pip install -e '.[sim]'``).

Force checks touch the phalanges with probes, one per phalanx: capsules along z (mocap bodies, fixed in space),
frictionless (``condim = 1``), with a higher ``priority`` than the phalanges so that their contact
parameters apply, radius ρ = 0.01 l1. Fate runs hold the distal contact with a constraint instead
(see "fates" below).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..analysis import stability
from ..analysis.analysis import stability_design
from ..analysis.stability import (
    CLOSING,
    DEFAULT_RESOLUTION,
    NEVER,
    OPENING,
    STABLE,
    classify,
    grasp_state_plane,
    grid_span,
)
from ..exports.mjcf import (
    DENSITY,
    OBJECT_PREFIX,
    SOLIMP,
    SOLREF,
    Names,
    joint_qpos,
    joint_range,
    mjcf_string,
    settling,
)
from ..model.design import Design
from ..model.errors import InputError
from ..model.finger import cylinder_situation, in_arcs
from .results import (
    FORCE_TOL,
    GRASP_ANGLE_TOL,
    GRASP_FORCE_TOL,
    GRASP_LENGTH_TOL,
    LEFT_REASONS,
    PULLS_AT_EQUILIBRIUM,
    RIGID_AT_LIMIT,
    ContactSim,
    Disagreement,
    FateMap,
    GraspSim,
    LeftReason,
    Simulation,
    relative_difference,
)

RAMP_S, HOLD_S = 0.02, 0.03  # ctrl ramps 0 → Ta, then holds; 5 + 30 settling time constants
LEFT = 5  # a simulated start that comes to rest where the contact would have to pull: the object leaves
FATE_NAMES = stability.FATE_NAMES | {LEFT: "left_the_object"}
CHECK_S = 0.002  # state checked every 2 ms of simulated time
REST_TRAVEL = 2e-4  # rad: a decaying motion whose extrapolated remaining travel is below this has settled
REST_WINDOW = 0.02  # s over which the decay is measured
FATE_TIMESTEP = 2.5e-4  # s at most; fates need no 1e-9 forces, and MuJoCo keeps solref ≥ 2 timesteps


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise InputError("synth simulate", "mujoco", "is not installed",
                         "install the simulation extra: pip install -e '.[sim]'") from None
    return mujoco


def _set_pose(m, d, design: Design, theta) -> None:
    """qpos of the finger's joints at joint angles θ (n,) [rad], every loop closed; a joint the model does not
    have (a held one) and other joints untouched."""
    mj = _mujoco()
    for name, q in joint_qpos(design, theta).items():
        j = mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name)
        if j >= 0:
            d.qpos[m.jnt_qposadr[j]] = q


def _frames(m, d, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Each phalanx body's origin (n, 3) [m] and x axis (n, 3), the phalanx line, in the world."""
    nm = Names(design.n)
    ids = [m.body(nm.body(i)).id for i in range(1, design.n + 1)]
    return d.xpos[ids], d.xmat[ids].reshape(-1, 3, 3)[:, :, 0]


@dataclass
class Sim:
    """A compiled model with a probe (mocap) per phalanx added: ``ids`` holds the phalanx and probe geoms."""

    design: Design
    model: object
    data: object
    rho: float
    ids: dict = field(default_factory=dict)


def build(design: Design, contacts=(), rho: float | None = None, meshes=None) -> Sim:
    """The exported model (without objects; with the solids' ``meshes`` when given) plus a probe per phalanx with
    that phalanx's collision bits, with the exported settings."""
    mj = _mujoco()
    spec = mj.MjSpec.from_string(mjcf_string(design, contacts, meshes=meshes))
    rho = 0.01 * design.l1 if rho is None else rho
    half = 0.15 * design.l1  # longer than the phalanx width (0.2 l1)
    nm = Names(design.n)
    for i in range(1, design.n + 1):
        ct, ca = nm.bits(i)
        body = spec.worldbody.add_body(name=f"probe_{nm.phalanx(i)}", mocap=True, pos=[0, 0, 1.0])
        g = body.add_geom(name=f"probe_{nm.phalanx(i)}", type=mj.mjtGeom.mjGEOM_CAPSULE, size=[rho, half, 0],
                          priority=1, condim=1, contype=int(ct), conaffinity=int(ca), rgba=[0.9, 0.2, 0.2, 1])
        g.solref = [float(x) for x in SOLREF.split()]
        g.solimp = [float(x) for x in SOLIMP.split()] + [0.5, 2.0]
    model = spec.compile()
    phalanges = [nm.phalanx(i) for i in range(1, design.n + 1)]
    ids = {"phalanges": [model.geom(p).id for p in phalanges], "probes": [model.geom(f"probe_{p}").id for p in phalanges]}
    return Sim(design, model, mj.MjData(model), rho, ids)


def _place(sim: Sim, contact) -> None:
    """Pose at the contact's joint angles (loops closed), each probe touching its phalanx at k_i, velocities 0."""
    d, m, L = sim.data, sim.model, sim.design.finger.lengths
    _mujoco().mj_resetData(m, d)  # also clears the solver's warm start left by the previous run
    _set_pose(m, d, sim.design, contact.theta)
    phi = np.cumsum(np.asarray(contact.theta, float))
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    O = np.vstack([[0.0, 0.0], np.cumsum(np.asarray(L)[:, None] * u, axis=0)[:-1]])  # joint i
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=1)
    for i, probe in enumerate(sim.ids["probes"]):
        P = O[i] + contact.k[i] * u[i] + sim.rho * nrm[i]
        d.mocap_pos[m.body_mocapid[m.geom_bodyid[probe]]] = [P[0], P[1], 0.0]
    _mujoco().mj_forward(m, d)


def normal_forces(sim: Sim) -> np.ndarray:
    """Sum of the normal contact forces [N] between each probe and its phalanx (mj_contactForce): (n,)."""
    mj = _mujoco()
    m, d = sim.model, sim.data
    f6 = np.zeros(6)
    out = np.zeros(sim.design.n)
    pairs = [{g, p} for g, p in zip(sim.ids["phalanges"], sim.ids["probes"])]
    for c in range(d.ncon):
        con = d.contact[c]
        for i, pair in enumerate(pairs):
            if {con.geom1, con.geom2} == pair:
                mj.mj_contactForce(m, d, c, f6)
                out[i] += f6[0]
    return out


def contact_check(sim: Sim, contact) -> ContactSim:
    """Drive with Ta against the probes at a `synth.model.finger.Contact`; compare the settled forces with
    the model's f = J⁻ᵀ τ.

    Where a force of the model is ≤ 0 no equilibrium holds every contact: one of those phalanges must come away from
    its probe instead (force 0, gap > 0), and the rest of the finger moves on.
    """
    mj = _mujoco()
    d, m, Ta = sim.data, sim.model, sim.design.torque
    _place(sim, contact)
    n_ramp, n_hold = round(RAMP_S / m.opt.timestep), round(HOLD_S / m.opt.timestep)
    for k in range(n_ramp):
        d.ctrl[0] = Ta * (k + 1) / n_ramp
        mj.mj_step(m, d)
    mj.mj_step(m, d, nstep=n_hold)
    sim_f = normal_forces(sim)
    f = sim.design.contact_forces(contact.k, contact.theta)
    scale = float(np.abs(f).sum())
    gaps = tuple(float(mj.mj_geomDistance(m, d, g, p, sim.design.l1, None))
                 for g, p in zip(sim.ids["phalanges"], sim.ids["probes"]))
    head = (tuple(contact.k), tuple(contact.theta), tuple(float(x) for x in f), tuple(float(x) for x in sim_f),
            float(np.abs(d.qvel).max()))
    if np.all(f > 0):
        rel = tuple(relative_difference(a, b, scale) for a, b in zip(sim_f, f))
        return ContactSim(*head, True, bool(max(rel) <= FORCE_TOL), rel, (), gaps)
    opens = tuple(int(i) + 1 for i in np.flatnonzero(f <= 0))
    ok = any(gaps[i - 1] > 0 and sim_f[i - 1] <= 1e-9 * scale for i in opens)
    return ContactSim(*head, False, bool(ok), None, opens, gaps)


# -- fates -------------------------------------------------------------------------------------------
#
# The fates are those of the grasp-state plane of a 2-phalanx finger: the finger itself, or for n ≥ 3 the distal
# pair (synth.analysis.analysis.stability_design), run on the whole finger's model with phalanges 1..n−2 held
# fixed as the palm. The paper's rules follow the finger along the one-degree-of-freedom path on which the distal
# contact P stays where it is in space. The fate runs hold that contact with MuJoCo's constraint
# solver: a point on the phalanx line (slide joint `k2` along the distal body's x axis) joined to a
# world site at P by a `connect` equality. The path is then fixed by the kinematics alone; inertia and
# damping set only how fast the finger runs along it, so no damping ratio or mass has to be chosen
# to make a fate come out (benchmarks/simulation.py varies both tenfold either way). Where the finger
# comes to rest, the force the constraint carries is the contact force: a pull (≤ 0) is a contact the
# object cannot give, and the start counts as `left_the_object`, with the reason.


@dataclass(frozen=True)
class FateSettings:
    """The arbitrary settings of a fate run; fates must not depend on them.

    Every joint gets the exported model's armature and damping (docs: How-to, MuJoCo checks), divided by
    ``SPEEDUP``; ``damping_ratio`` multiplies the damping of every joint but θ1, ``mass_scale`` the
    armature and every body's mass. The timestep keeps 4 steps per damping time constant.
    """

    damping_ratio: float = 1.0
    mass_scale: float = 1.0


SPEEDUP = 10.0  # armature and damping ÷ 10: the same 1 ms time constant, ten times the speed Ta/damping
T_MAX = 30.0  # s of simulated time (× damping_ratio when > 1) before a start is called never-settling
SETTLE_TAUS = 30  # damping time constants run on after a rest is seen, before its force is read
PULL = 1e-6  # × Ta/l1: a resting contact force below this is a pull the object cannot give


@dataclass
class FateSim:
    """A compiled fate model (see `fate_model`): the 2-phalanx design whose plane it runs (``design``; the
    distal pair for n ≥ 3) and the whole ``finger``, its settings, the time limit [s] and the damping time constant
    [s]."""

    design: Design
    finger: Design
    model: object
    data: object
    settings: FateSettings
    t_max: float
    tau: float  # s: the slowest joint's damping time constant, armature / damping
    joints: tuple[str, str]  # the pair's hinges (θ1, θ2): joints n − 1 and n
    distal_body: str


def distal_pair(design: Design, fates=None) -> Design:
    """The 2-phalanx design whose grasp-state plane gives the fates (the finger, or its distal pair for n ≥ 3);
    an InputError naming ``fates`` (the count asked for) where there is none."""
    pair, why = stability_design(design)
    if pair is None:
        raise InputError("fates", fates, f"needs the distal pair's grasp-state plane, not defined here ({why})",
                         'drop --fates, or see the docs: How-to, n phalanges')
    return pair


def fate_model(design: Design, settings: FateSettings = FateSettings(), at=None) -> FateSim:
    """The exported model with the distal contact held: slide joint `k2`, site `C` on the phalanx line,
    world site `P` (moved to each start's contact point), `connect` equality `hold` between them. For n ≥ 3
    joints 1..n−2 have no hinge, so phalanges 1..n−2 are a palm fixed at the angles ``at`` (n,) [rad] (default:
    the reference pose); the tendon runs over all n pulleys, pulled with Ta; joint n − 1 is free of limits (the
    pair's θ1, as for 2 phalanges)."""
    mj = _mujoco()
    pair, n = distal_pair(design), design.n
    spec = mj.MjSpec.from_string(mjcf_string(design, held=n - 2, at=at))
    joints = (f"theta{n - 1}", f"theta{n}")
    spec.joint(joints[0]).limited = mj.mjtLimited.mjLIMITED_FALSE
    distal_body = Names(n).body(n)
    arm, damp = (x / SPEEDUP for x in settling(pair))
    cb = spec.body(distal_body).add_body(name="contact_body", pos=[0.5 * pair.l2, 0, 0])
    cb.add_joint(name="k2", type=mj.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    cb.add_geom(name="contact_mark", type=mj.mjtGeom.mjGEOM_SPHERE, size=[0.01 * pair.l1, 0, 0], contype=0,
                conaffinity=0, rgba=[0.9, 0.2, 0.2, 1])
    cb.add_site(name="C")
    spec.worldbody.add_site(name="P", pos=[0, 0, 1])  # off the body frame, so that site_pos is used
    tau0 = arm / damp * settings.mass_scale
    step = min(FATE_TIMESTEP, tau0 * min(1.0, 1 / settings.damping_ratio) / 4)
    spec.option.timestep = step
    hold = spec.add_equality(name="hold", type=mj.mjtEq.mjEQ_CONNECT, objtype=mj.mjtObj.mjOBJ_SITE,
                             name1="C", name2="P")
    hold.solref = [2 * step, 1]
    hold.solimp = [float(x) for x in SOLIMP.split()] + [0.5, 2.0]
    for j in spec.joints:
        per = 1 / pair.l2 ** 2 if j.name == "k2" else 1.0  # a slide: kg and N·s/m on the phalanx's scale
        j.armature = arm * settings.mass_scale * per
        j.damping = [damp * (1.0 if j.name == joints[0] else settings.damping_ratio) * per, 0, 0]
    for g in spec.geoms:
        g.density = g.density * settings.mass_scale
    spec.geom("contact_mark").mass = 1e-3 * DENSITY * pair.l1 ** 3 * settings.mass_scale
    model = spec.compile()
    model.site_sameframe[model.site("P").id] = 0
    t_max = T_MAX * max(1.0, settings.damping_ratio)
    return FateSim(pair, design, model, mj.MjData(model), settings, t_max,
                   tau0 * max(1.0, 1 / settings.damping_ratio), joints, distal_body)


def _hold_force(sim: FateSim) -> float:
    """The force [N] the held contact presses on the object, along the distal phalanx's normal."""
    m, d = sim.model, sim.data
    eq = m.equality("hold").id
    rows = np.flatnonzero((d.efc_type == _mujoco().mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == eq))
    f = d.efc_force[rows]  # on C (the phalanx) in world axes
    R = d.xmat[m.body(sim.distal_body).id].reshape(3, 3)
    return float(-R[:, 1] @ f)  # the phalanx line's normal +y points at the object


class _Rest:
    """Has the motion settled? Over the last REST_WINDOW the joint speed s fell from s0 to s, and the
    exponential through both, s·τ with τ = REST_WINDOW / ln(s0/s), leaves less than REST_TRAVEL to go."""

    def __init__(self):
        self.history: list[tuple[float, float]] = []  # (time, speed) at each check over the last REST_WINDOW

    def seen(self, t: float, speed: float) -> bool:
        h = self.history
        h.append((t, speed))
        while len(h) > 1 and h[1][0] <= t - REST_WINDOW:
            h.pop(0)
        t0, s0 = h[0]
        return t - t0 >= REST_WINDOW and (speed == 0 or (speed < s0 and
                                                         speed * REST_WINDOW / math.log(s0 / speed) < REST_TRAVEL))


def fate_run(sim: FateSim, k2: float, theta2: float) -> tuple[int, float, float, float, float, LeftReason | None]:
    """Simulated fate of one start: (fate, time [s], θ2 [rad], k2 [m], contact force [N], reason).

    Settled (`_Rest`: an equilibrium or a joint limit), and still so after SETTLE_TAUS more damping
    time constants; there the
    held contact must press (> PULL), or the object leaves
    (LEFT, with the reason). Ejected: the contact reaches the fingertip k2 = l2; closing if θ2 is rising
    there. Neither within t_max, or a full turn of θ2: never settles.
    """
    mj = _mujoco()
    m, d, des = sim.model, sim.data, sim.design
    mj.mj_resetData(m, d)
    theta = np.zeros(sim.finger.n)
    theta[-1] = theta2  # the pair's θ1 = 0; held joints are not in the model
    _set_pose(m, d, sim.finger, theta)
    jk, j2 = m.joint("k2").qposadr[0], m.joint(sim.joints[1]).qposadr[0]
    d.qpos[jk] = k2 - 0.5 * des.l2
    mj.mj_kinematics(m, d)
    m.site_pos[m.site("P").id] = d.site_xpos[m.site("C").id]
    d.ctrl[0] = sim.finger.torque
    mj.mj_forward(m, d)
    n = max(1, round(CHECK_S / m.opt.timestep))
    rest = _Rest()
    rest.seen(0.0, 0.0)
    th2, k2_now = theta2, k2
    while d.time < sim.t_max:
        mj.mj_step(m, d, nstep=n)
        th2, k2_now = float(d.qpos[j2]), float(d.qpos[jk]) + 0.5 * des.l2
        if k2_now >= des.l2:
            fate = CLOSING if d.qvel[m.joint(sim.joints[1]).dofadr[0]] > 0 else OPENING
            return fate, d.time, th2, k2_now, _hold_force(sim), None
        if rest.seen(d.time, float(np.abs(d.qvel).max())):
            mj.mj_step(m, d, nstep=max(1, round(SETTLE_TAUS * sim.tau / m.opt.timestep)))  # let a bounce die out
            if abs(float(d.qpos[j2]) - th2) > REST_TRAVEL:
                rest = _Rest()
                rest.seen(d.time, float(np.abs(d.qvel).max()))
                continue
            th2, k2_now = float(d.qpos[j2]), float(d.qpos[jk]) + 0.5 * des.l2
            f2 = _hold_force(sim)
            if f2 > PULL * des.torque / des.l1:
                return STABLE, d.time, th2, k2_now, f2, None
            why = RIGID_AT_LIMIT if at_limit(des, th2) else PULLS_AT_EQUILIBRIUM
            return LEFT, d.time, th2, k2_now, f2, why
        if abs(th2 - theta2) > 2 * math.pi:
            break
    return NEVER, d.time, th2, k2_now, _hold_force(sim), None


def at_limit(design: Design, angle: float, j: int | None = None) -> bool:
    """Joint j's angle [rad] (default: the last joint, θ2 of two phalanges) within 2e-3 rad of an end of its range
    in the model (a joint limit or a linkage stop)."""
    rng = joint_range(design, design.n if j is None else j)
    return rng is not None and min(abs(angle - rng[0]), abs(angle - rng[1])) < 2e-3


def fate_starts(design: Design, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n starts (k2, θ2) drawn uniformly over W (seeded)."""
    rng = np.random.default_rng(seed)
    lo, hi = grid_span(design)
    k2, th = [], []
    while len(k2) < n:
        kk = rng.uniform(0, design.l2, 4 * n)
        tt = rng.uniform(lo, hi, 4 * n)
        keep = design.allowed(tt) & (kk > 0)
        k2 += list(kk[keep])
        th += list(tt[keep])
    return np.array(k2[:n]), np.array(th[:n])


def near_boundary(design: Design, k2, theta2, resolution: int) -> np.ndarray:
    """True where a start's cell of the fate map, or one of its 8 neighbours, has another fate."""
    p = grasp_state_plane(design, resolution)
    f = p.fate
    dth = p.theta2[1] - p.theta2[0]
    i = np.clip(np.floor((theta2 - (p.theta2[0] - dth / 2)) / dth).astype(int), 0, len(p.theta2) - 1)
    j = np.clip(np.floor(k2 / (design.l2 / len(p.k2))).astype(int), 0, len(p.k2) - 1)
    own = classify(design, k2, theta2)
    out = np.zeros(len(k2), bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            ii, jj = i + di, j + dj
            if design.allowed_arcs() is not None:
                inside = (ii >= 0) & (ii < f.shape[0])
            else:  # periodic in θ2
                ii, inside = ii % f.shape[0], np.ones(len(ii), bool)
            inside &= (jj >= 0) & (jj < f.shape[1])
            nb = f[np.clip(ii, 0, f.shape[0] - 1), np.clip(jj, 0, f.shape[1] - 1)]
            out |= inside & (nb != 0) & (nb != own)
    return out


def fates_check(design: Design, n: int, seed: int = 0, resolution: int | None = None,
                settings: FateSettings = FateSettings(), progress=None, at=None) -> FateMap:
    """Simulate n seeded starts of the grasp-state plane (the distal pair's for n ≥ 3, on the whole finger's model
    with the held phalanges at ``at``, see `fate_model`) and compare with the analysis's fate map
    (`classify`)."""
    res = resolution or DEFAULT_RESOLUTION
    pair = distal_pair(design, n)
    sim = fate_model(design, settings, at)
    k2, th = fate_starts(pair, n, seed)
    ana = classify(pair, k2, th)
    edge = near_boundary(pair, k2, th, res)
    simf = np.empty(n, dtype=np.int8)
    why = [None] * n
    for i in range(n):
        simf[i], *_, why[i] = fate_run(sim, float(k2[i]), float(th[i]))
        if progress:
            progress(i + 1, n)
    rest = ~edge
    names = [FATE_NAMES[k] for k in (STABLE, CLOSING, OPENING, NEVER, LEFT)]
    conf = {FATE_NAMES[a]: {FATE_NAMES[b]: int(((ana == a) & (simf == b) & rest).sum()) for b in FATE_NAMES}
            for a in (STABLE, CLOSING, OPENING, NEVER)}
    agree = int((ana[rest] == simf[rest]).sum())
    # the paper's rules count a rest as stable; where the contact would pull there, physics differs
    left = [why[i] for i in np.flatnonzero(rest & (ana == STABLE) & (simf == LEFT))]
    differs = {r: left.count(r) for r in LEFT_REASONS if left.count(r)}
    return FateMap(n, seed, res, int(edge.sum()), int(rest.sum()), agree, differs,
                   float((ana[edge] == simf[edge]).mean()) if edge.any() else None, conf, tuple(names),
                   {"damping_ratio": settings.damping_ratio, "mass_scale": settings.mass_scale,
                    "timestep": float(sim.model.opt.timestep), "t_max_s": sim.t_max},
                   tuple(Disagreement(float(k2[i]), float(th[i]), FATE_NAMES[int(ana[i])], FATE_NAMES[int(simf[i])],
                                      why[i]) for i in np.flatnonzero(rest & (ana != simf))))


def simulate(design: Design, contacts=(), fates: int = 0, seed: int = 0, progress=None, objects=(),
             palm: float | None = None, grasp: bool = False, meshes=None) -> tuple[Simulation, list[Grasp]]:
    """The `synth simulate` checks of a finger of any n: forces at each contact (`synth.model.finger.Contact`),
    ``fates`` starts of the grasp-state plane (the distal pair's for n ≥ 3; refused where there is none), and with
    ``grasp`` the closing sequence on each of ``objects``; and the grasp runs themselves (for a video). ``meshes``
    (:class:`synth.exports.parts.Meshes`): the model carries the solids' masses and inertias (contact forces and
    grasps; the fate runs keep the boxes)."""
    mj = _mujoco()
    t0 = time.perf_counter()
    if fates:
        distal_pair(design, fates)
    sim = build(design, contacts, meshes=meshes)
    rows = tuple(contact_check(sim, c) for c in contacts)
    fate_map = None
    if fates:
        t1 = time.perf_counter()
        fate_map = fates_check(design, fates, seed, progress=progress)
        fate_map = replace(fate_map, wall_time_s=time.perf_counter() - t1)
    checked = [grasp_check(design, o, palm, meshes=meshes) for o in objects] if grasp else []
    return (Simulation(mj.__version__, float(sim.model.opt.timestep), "implicitfast", RAMP_S + HOLD_S, sim.rho, rows,
                       fate_map, tuple(g for g, _ in checked) if grasp else None, time.perf_counter() - t0,
                       phalanges=design.n), [run for _, run in checked])


# -- grasp: the closing sequence on a cylinder (the paper's Fig. 1) ----------------------------------

GRASP_RAMP_S = 0.05  # s: ctrl rises 0 → Ta
GRASP_T_MAX = 30.0  # s of simulated time a closing run may take to come to rest
GRASP_REST_SPEED = 1e-6  # rad/s (m/s): a closing run is at rest once every joint is slower than this for REST_WINDOW
FRAMES = 90  # states kept for a video, evenly over the run


@dataclass
class Grasp:
    """One closing run: events, the state at rest, and the states kept for a video."""

    events: list  # (time [s], phalanx (1-based), "touch" | "release")
    touching: tuple  # (forces (n,) [N], k (n,) [m] or None) on each phalanx at rest, from _touching
    theta: np.ndarray  # joint angles (n,) at rest [rad]
    time_s: float
    residual_speed: float  # largest joint speed at rest
    frames: list  # (time [s], qpos)
    model: object
    settled: bool = True  # at rest (GRASP_REST_SPEED) before GRASP_T_MAX


def _open_pose(m, d, design: Design, geoms) -> None:
    """The open finger in ``d``: joints 2..n at 0 (or the nearest end of their range), turned away at joint 1 (5°
    steps, within its limits) until no phalanx is within 1e-3 l1 of the object ``geoms``."""
    mj = _mujoco()
    nm, th = Names(design.n), np.zeros(design.n)
    for j in range(2, design.n + 1):
        rng = joint_range(design, j)
        th[j - 1] = 0.0 if rng is None else min(max(0.0, rng[0]), rng[1])
    lim1 = design.finger.joint_limits(1)
    phalanges = [m.geom(nm.phalanx(i)).id for i in range(1, design.n + 1)]
    for t1 in np.radians(np.arange(0.0, -181.0, -5.0)):
        th[0] = t1 if lim1 is None else max(t1, lim1[0])
        mj.mj_resetData(m, d)
        _set_pose(m, d, design, th)
        mj.mj_forward(m, d)
        if all(mj.mj_geomDistance(m, d, p, g, design.l1, None) > 1e-3 * design.l1 for p in phalanges for g in geoms):
            return
    raise InputError("objects", "the object", "touches the finger however far it opens", "move the object away from O")


def _touching(m, d, design: Design, geoms) -> tuple[np.ndarray, list]:
    """Per phalanx: the normal force [N] of its contacts with the object ``geoms``, and where along it they act,
    k_i [m] from joint i (force-weighted; None where it does not touch)."""
    mj = _mujoco()
    nm, n = Names(design.n), design.n
    phalanges = [m.geom(nm.phalanx(i)).id for i in range(1, n + 1)]
    f6 = np.zeros(6)
    force, point = np.zeros(n), np.zeros((n, 3))
    for c in range(d.ncon):
        con = d.contact[c]
        for i, g in enumerate(phalanges):
            if (con.geom1 == g and con.geom2 in geoms) or (con.geom2 == g and con.geom1 in geoms):
                mj.mj_contactForce(m, d, c, f6)
                force[i] += f6[0]
                point[i] += f6[0] * con.pos
    origin, axis = _frames(m, d, design)
    k = [float((point[i] / force[i] - origin[i]) @ axis[i]) if force[i] > 0 else None for i in range(n)]
    return force, k


def grasp_run(design: Design, obj, palm: float | None = None, damping_ratio: float = 1.0,
              mass_scale: float = 1.0, meshes=None) -> Grasp:
    """Close the open finger on a fixed cylinder ``obj`` (`synth.model.finger.Cylinder`): ctrl ramps 0 → Ta
    over GRASP_RAMP_S, then holds until every joint is slower than GRASP_REST_SPEED for REST_WINDOW (``settled``)
    or GRASP_T_MAX passes (not settled: the run says so). Every joint has the
    exported armature and damping ÷ SPEEDUP; ``damping_ratio`` multiplies the damping, ``mass_scale`` the armature
    and masses (the rest must not depend on them)."""
    mj = _mujoco()
    spec = mj.MjSpec.from_string(mjcf_string(design, objects=[obj], palm=palm, meshes=meshes))
    arm, damp = (x / SPEEDUP for x in settling(design))  # the exported time constant, ten times the speed
    for j in spec.joints:
        j.armature, j.damping = arm * mass_scale, [damp * damping_ratio, 0, 0]
    for g in spec.geoms:
        g.density = g.density * mass_scale
    spec.add_texture(name="sky", type=mj.mjtTexture.mjTEXTURE_SKYBOX, builtin=mj.mjtBuiltin.mjBUILTIN_FLAT,
                     rgb1=[0.97, 0.97, 0.95], rgb2=[0.97, 0.97, 0.95], width=8, height=8)  # a light background
    m = spec.compile()
    d = mj.MjData(m)
    geoms = {m.geom(OBJECT_PREFIX + "0").id}
    _open_pose(m, d, design, geoms)
    n = max(1, round(CHECK_S / m.opt.timestep))
    ramp = round(GRASP_RAMP_S / m.opt.timestep)
    events, frames, touching, slow_since = [], [(0.0, d.qpos.copy())], set(), None
    settled = False
    while d.time < GRASP_T_MAX:
        for _ in range(n):
            d.ctrl[0] = design.torque * min(1.0, (round(d.time / m.opt.timestep) + 1) / ramp)
            mj.mj_step(m, d)
        now = {i + 1 for i, f in enumerate(_touching(m, d, design, geoms)[0]) if f > 0}
        events += [(d.time, ph, "touch") for ph in sorted(now - touching)]
        events += [(d.time, ph, "release") for ph in sorted(touching - now)]
        touching = now
        frames.append((d.time, d.qpos.copy()))
        slow = d.time > GRASP_RAMP_S and float(np.abs(d.qvel).max()) < GRASP_REST_SPEED
        slow_since = (slow_since if slow_since is not None else d.time) if slow else None
        if slow_since is not None and d.time - slow_since >= REST_WINDOW:
            settled = True
            break
    keep = np.unique(np.linspace(0, len(frames) - 1, FRAMES).round().astype(int))
    theta = np.array([d.qpos[m.joint(f"theta{i}").qposadr[0]] for i in range(1, design.n + 1)], float)
    return Grasp(events, _touching(m, d, design, geoms), theta, float(d.time), float(np.abs(d.qvel).max()),
                 [frames[i] for i in keep], m, settled)


def grasp_check(design: Design, obj, palm: float | None = None, damping_ratio: float = 1.0,
                mass_scale: float = 1.0, meshes=None) -> tuple[GraspSim, Grasp]:
    """One cylinder closed on (`grasp_run`): the simulated rest beside the closed-form wrap (every phalanx
    tangent, `synth.model.finger.cylinder_situation`) and the model's forces there and at MuJoCo's own rest."""
    g = grasp_run(design, obj, palm, damping_ratio, mass_scale, meshes)
    n = design.n
    k_c, th_c = cylinder_situation(design.finger, obj.x, obj.y, obj.diameter / 2)
    f_c = design.contact_forces(k_c, th_c)
    beyond = [j for j in range(1, n + 1) if (lim := design.finger.joint_limits(j)) is not None
              and not in_arcs(th_c[j - 1], [lim])]
    holds = bool(np.all(f_c > 0)) and not beyond
    force, k_sim = g.touching
    touching = tuple(i + 1 for i in range(n) if force[i] > 0)
    at_rest = ()
    if len(touching) == n:
        at_rest = tuple(float(x) for x in design.contact_forces(np.array(k_sim), g.theta))
    out = GraspSim(obj.diameter, (obj.x, obj.y), tuple(g.events), tuple(float(x) for x in k_c),
                   tuple(float(x) for x in th_c), tuple(float(x) for x in f_c), holds, touching, tuple(k_sim),
                   tuple(float(x) for x in g.theta), tuple(float(x) for x in force), at_rest, g.time_s,
                   g.residual_speed, False)
    if not g.settled:  # no rest: expected where the model holds no wrap, else say so (no forces off a moving finger)
        moving = f"the finger is still moving ({g.residual_speed:.2g} rad/s) after {GRASP_T_MAX:g} s of simulated time"
        if not holds:
            return replace(out, agrees=True, reason=f"{_why_no_wrap(design, f_c, th_c, beyond)}; {moving}"), g
        return replace(out, agrees=False, reason=f"{moving}: no rest to compare"), g
    if len(touching) == n:
        ok = holds and max(out.rel_diff) <= GRASP_FORCE_TOL and all(
            v <= (GRASP_LENGTH_TOL if name.startswith("k") else GRASP_ANGLE_TOL) for name, v in out.config_error.items())
        return replace(out, agrees=bool(ok), reason=None if holds else _why_no_wrap(design, f_c, th_c, beyond)), g
    why = _why_no_wrap(design, f_c, th_c, beyond) if not holds else _why_stalled(design, touching, g.theta)
    return replace(out, agrees=why is not None, reason=why), g


def _why_no_wrap(design: Design, f_c, th_c, beyond) -> str:
    """Why the model holds no wrapped grasp: a joint beyond its limits, or a force ≤ 0 with every phalanx on the
    cylinder."""
    if beyond:
        j = beyond[0]
        return f"the wrap needs theta{j} = {math.degrees(th_c[j - 1]):.4g} deg, outside joint {j}'s limits"
    if Names(design.n).paper:
        return (f"eq. (2) gives f1 = {f_c[0]:.4g} N, f2 = {f_c[1]:.4g} N where both phalanges touch: the two-contact "
                "grasp cannot hold")
    j = int(np.flatnonzero(f_c <= 0)[0]) + 1
    return (f"the model gives f{j} = {f_c[j - 1]:.4g} N <= 0 with every phalanx on the cylinder: the wrapped grasp "
            "cannot hold")


def _why_stalled(design: Design, touching, theta) -> str | None:
    """The analysis's reason for a run that ends with phalanges 1..n−1 on the object and the distal one off it, at
    an end of its range where the transmission and spring give it τ_n ≤ 0; else None (unexplained)."""
    n = design.n
    if touching != tuple(range(1, n)) or not at_limit(design, theta[-1]):
        return None
    tau = float(design.joint_torques(theta)[-1])
    if tau > 0:
        return None
    sym = "-R Ta + T2" if Names(n).paper else f"tau{n}"  # not c{n}: the output link of stage n is c{n}
    return (f"the distal phalanx stays at its limit theta{n} = {math.degrees(theta[-1]):.3g} deg: the transmission "
            f"and spring give it {sym} = {1e3 * tau:.4g} N·mm <= 0 there, so it never closes on the object")


def _renderer(model, name: str, height: int = 480, width: int = 640):
    """MuJoCo's offscreen renderer, or an InputError naming the fix (``name``: the --video path)."""
    import os

    mj = _mujoco()
    if not os.environ.get("MUJOCO_GL"):
        raise InputError("--video", name, "needs an offscreen OpenGL renderer, and MUJOCO_GL is not set",
                         "run with MUJOCO_GL=egl (or MUJOCO_GL=osmesa)")
    try:
        return mj.Renderer(model, height, width)
    except Exception as e:  # no OpenGL context of the requested kind: MuJoCo raises several types
        raise InputError("--video", name, f"the offscreen renderer did not start ({type(e).__name__}: "
                         f"{str(e)[:120]})", "check MUJOCO_GL=egl (libEGL) or MUJOCO_GL=osmesa (libOSMesa)") from None


def check_renderer(name: str) -> None:
    """Raise the renderer's InputError now, before any simulation runs."""
    mj = _mujoco()
    _renderer(mj.MjModel.from_xml_string("<mujoco/>"), name, 8, 8).close()


def video(design: Design, grasp: Grasp, path, fps: int = 30) -> str:
    """The frames of a grasp run as a GIF (or MP4 by the extension: imageio-ffmpeg), seen from +z, with the
    simulated time on each frame. Raises InputError when no offscreen renderer starts."""
    mj = _mujoco()
    path = str(path)
    m = grasp.model
    m.vis.headlight.ambient[:] = [0.55, 0.55, 0.55]
    m.vis.headlight.diffuse[:] = [0.5, 0.5, 0.5]
    r = _renderer(m, path)
    from PIL import Image, ImageDraw

    d = mj.MjData(m)
    cam = mj.MjvCamera()
    reach = sum(design.finger.lengths)
    cam.lookat[:] = [0.4 * reach, 0.3 * reach, 0]
    cam.distance, cam.elevation, cam.azimuth = 1.7 * reach, -90, 90
    frames = []
    for k, (t, q) in enumerate(grasp.frames):
        d.qpos[:] = q
        mj.mj_forward(m, d)
        r.update_scene(d, cam)
        img = Image.fromarray(r.render())
        ImageDraw.Draw(img).text((12, 10), f"t = {1e3 * t:6.1f} ms   frame {k + 1}/{len(grasp.frames)}",
                                 fill=(20, 20, 20))
        frames.append(img)
    r.close()
    if path.lower().endswith(".mp4"):
        try:
            import imageio_ffmpeg
        except ImportError:
            raise InputError("--video", path, "MP4 needs imageio-ffmpeg, which is not installed",
                             "pip install -e '.[sim]', or write a .gif") from None
        w = imageio_ffmpeg.write_frames(path, frames[0].size, fps=fps, macro_block_size=1)
        w.send(None)
        for f in frames:
            w.send(np.asarray(f.convert("RGB")).tobytes())
        w.close()
    else:
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    return path
