"""Check a design in MuJoCo: static contact forces against eq. (2), grasp-state fates against μ*,
and the closing sequence on the finger file's cylinders.

The model is the one `synth export --format mjcf` writes (:mod:`synth.exports.mjcf`), loaded as it
is; this module only adds what each check needs and reads the results. MuJoCo is imported here
alone, inside the functions (``pip install -e '.[sim]'``).

Force checks touch the phalanges with probes: capsules along z (mocap bodies, fixed in space),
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
from ..exports.mjcf import DENSITY, OBJECT_PREFIX, SOLIMP, SOLREF, mjcf_string, pose, settling, theta2_range
from ..model.design import Design
from ..model.errors import InputError
from ..model.finger import cylinder_contact
from ..model.statics import distal_torque
from .results import (
    DISTAL_ONLY,
    EJECTED,
    FORCE_TOL,
    GRASP_ANGLE_TOL,
    GRASP_FORCE_TOL,
    GRASP_LENGTH_TOL,
    LEFT_REASONS,
    MISSED,
    PROXIMAL_ONLY,
    PULLS_AT_EQUILIBRIUM,
    RIGID_AT_LIMIT,
    TWO_CONTACTS,
    Config,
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


@dataclass
class Sim:
    """A compiled model with probes ``probe_proximal`` and ``probe_distal`` (mocap) added."""

    design: Design
    model: object
    data: object
    rho: float
    ids: dict = field(default_factory=dict)


def build(design: Design, contacts=(), rho: float | None = None) -> Sim:
    """The exported model (without objects) plus two probes, with the exported settings."""
    mj = _mujoco()
    spec = mj.MjSpec.from_string(mjcf_string(design, contacts))
    rho = 0.01 * design.l1 if rho is None else rho
    half = 0.15 * design.l1  # longer than the phalanx width (0.2 l1)
    for name in ("probe_proximal", "probe_distal"):
        body = spec.worldbody.add_body(name=name, mocap=True, pos=[0, 0, 1.0])
        g = body.add_geom(name=name, type=mj.mjtGeom.mjGEOM_CAPSULE, size=[rho, half, 0], priority=1, condim=1,
                          contype=1, conaffinity=1, rgba=[0.9, 0.2, 0.2, 1])
        g.solref = [float(x) for x in SOLREF.split()]
        g.solimp = [float(x) for x in SOLIMP.split()] + [0.5, 2.0]
    model = spec.compile()
    data = mj.MjData(model)
    ids = {n: model.geom(n).id for n in ("proximal", "distal", "probe_proximal", "probe_distal")}
    ids["theta2"] = model.joint("theta2").qposadr[0]
    return Sim(design, model, data, rho, ids)


def _place(sim: Sim, theta2: float, k1: float | None, k2: float) -> None:
    """Pose θ1 = 0, θ2 (loop closed), probes touching at k1 (None: far away) and k2, velocities 0."""
    d, m, l1 = sim.data, sim.model, sim.design.l1
    _mujoco().mj_resetData(m, d)  # also clears the solver's warm start left by the previous run
    d.qpos[:] = pose(sim.design, theta2).qpos()
    e2 = np.array([math.cos(theta2), math.sin(theta2)])
    n2 = np.array([-e2[1], e2[0]])
    P2 = np.array([l1, 0.0]) + k2 * e2 + sim.rho * n2
    d.mocap_pos[m.body("probe_distal").mocapid[0]] = [P2[0], P2[1], 0.0]
    d.mocap_pos[m.body("probe_proximal").mocapid[0]] = [k1, sim.rho, 0.0] if k1 is not None else [0, 0, 10 * l1]
    _mujoco().mj_forward(m, d)


def normal_forces(sim: Sim) -> tuple[float, float]:
    """Sum of the normal contact forces [N] between each probe and its phalanx (mj_contactForce)."""
    mj = _mujoco()
    m, d, ids = sim.model, sim.data, sim.ids
    f6 = np.zeros(6)
    out = {"proximal": 0.0, "distal": 0.0}
    for i in range(d.ncon):
        c = d.contact[i]
        pair = {c.geom1, c.geom2}
        for ph in out:
            if pair == {ids[ph], ids["probe_" + ph]}:
                mj.mj_contactForce(m, d, i, f6)
                out[ph] += f6[0]
    return out["proximal"], out["distal"]


def _gap(sim: Sim, phalanx: str) -> float:
    """Distance [m] between a probe's surface and its phalanx (> 0: apart)."""
    mj = _mujoco()
    return float(mj.mj_geomDistance(sim.model, sim.data, sim.ids[phalanx], sim.ids["probe_" + phalanx],
                                    sim.design.l1, None))


def contact_check(sim: Sim, contact) -> ContactSim:
    """Drive with Ta against probes at (k1, k2, θ2); compare the settled forces with eq. (2).

    A phalanx whose eq. (2) force is ≤ 0 must come away from its probe instead: force 0, gap > 0.
    """
    mj = _mujoco()
    d, m, Ta = sim.data, sim.model, sim.design.torque
    _place(sim, contact.theta2, contact.k1, contact.k2)
    n_ramp, n_hold = round(RAMP_S / m.opt.timestep), round(HOLD_S / m.opt.timestep)
    for k in range(n_ramp):
        d.ctrl[0] = Ta * (k + 1) / n_ramp
        mj.mj_step(m, d)
    mj.mj_step(m, d, nstep=n_hold)
    f1s, f2s = normal_forces(sim)
    f1, f2 = (float(f) for f in sim.design.forces(contact.k1, contact.k2, contact.theta2))
    scale = abs(f1) + abs(f2)
    row = (contact.k1, contact.k2, contact.theta2, f1, f2, f1s, f2s, float(np.abs(d.qvel).max()))
    if f1 > 0 and f2 > 0:
        d1, d2 = relative_difference(f1s, f1, scale), relative_difference(f2s, f2, scale)
        return ContactSim(*row, True, bool(max(d1, d2) <= FORCE_TOL), d1, d2)
    opening = tuple(p for p, f in (("proximal", f1), ("distal", f2)) if f <= 0)
    gaps = {p: _gap(sim, p) for p in opening}
    sims = {"proximal": f1s, "distal": f2s}
    return ContactSim(*row, False, bool(all(gaps[p] > 0 and sims[p] <= 1e-9 * scale for p in opening)),
                      opens=opening, gap=gaps)


# -- fates -------------------------------------------------------------------------------------------
#
# The paper's rules follow the finger along the one-degree-of-freedom path on which the distal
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

    Every joint gets the exported model's armature and damping (README "MuJoCo model"), divided by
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
    """A compiled fate model (see :func:`fate_model`), its settings, the time limit [s] and the damping time constant
    [s]."""

    design: Design
    model: object
    data: object
    settings: FateSettings
    t_max: float
    tau: float  # s: the slowest joint's damping time constant, armature / damping
    theta2_joint: str = "theta2"  # the distal joint's hinge
    distal_body: str = "distal_body"
    ctrl: float | None = None  # the actuator's control (default: the design's Ta)
    pose: object = None  # pose(m, d, θ2): the start's qpos (default: the 2-phalanx finger at θ1 = 0)


def fate_model(design: Design, settings: FateSettings = FateSettings(), spec=None, joints=("theta1", "theta2"),
               distal_body: str = "distal_body", ctrl: float | None = None, pose=None) -> FateSim:
    """The exported model with the distal contact held: slide joint `k2`, site `C` on the phalanx line,
    world site `P` (moved to each start's contact point), `connect` equality `hold` between them. ``spec`` (an
    MjSpec with hinges ``joints`` = (proximal, distal) and body ``distal_body``) replaces the 2-phalanx export,
    e.g. the distal pair of an n-phalanx chain; ``ctrl`` and ``pose`` as :class:`FateSim`."""
    mj = _mujoco()
    spec = mj.MjSpec.from_string(mjcf_string(design)) if spec is None else spec
    arm, damp = (x / SPEEDUP for x in settling(design))
    cb = spec.body(distal_body).add_body(name="contact_body", pos=[0.5 * design.l2, 0, 0])
    cb.add_joint(name="k2", type=mj.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    cb.add_geom(name="contact_mark", type=mj.mjtGeom.mjGEOM_SPHERE, size=[0.01 * design.l1, 0, 0], contype=0,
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
        per = 1 / design.l2 ** 2 if j.name == "k2" else 1.0  # a slide: kg and N·s/m on the phalanx's scale
        j.armature = arm * settings.mass_scale * per
        j.damping = [damp * (1.0 if j.name == joints[0] else settings.damping_ratio) * per, 0, 0]
    for g in spec.geoms:
        g.density = g.density * settings.mass_scale
    spec.geom("contact_mark").mass = 1e-3 * DENSITY * design.l1 ** 3 * settings.mass_scale
    model = spec.compile()
    model.site_sameframe[model.site("P").id] = 0
    t_max = T_MAX * max(1.0, settings.damping_ratio)
    return FateSim(design, model, mj.MjData(model), settings, t_max, tau0 * max(1.0, 1 / settings.damping_ratio),
                   joints[1], distal_body, ctrl, pose)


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


def _set_pose(m, d, design: Design, theta2: float, theta1: float = 0.0) -> None:
    """qpos of the named finger joints at (θ1, θ2), a four-bar's loop closed; other joints untouched."""
    for name, q in zip(("theta1", "theta2", "crank", "coupler"), pose(design, theta2).qpos(theta1)):
        d.qpos[m.joint(name).qposadr[0]] = q


def fate_run(sim: FateSim, k2: float, theta2: float) -> tuple[int, float, float, float, float, LeftReason | None]:
    """Simulated fate of one start: (fate, time [s], θ2 [rad], k2 [m], contact force [N], reason).

    Settled (:class:`_Rest`: an equilibrium or a joint limit), and still so after SETTLE_TAUS more damping
    time constants; there the
    held contact must press (> PULL), or the object leaves
    (LEFT, with the reason). Ejected: the contact reaches the fingertip k2 = l2; closing if θ2 is rising
    there. Neither within t_max, or a full turn of θ2: never settles.
    """
    mj = _mujoco()
    m, d, des = sim.model, sim.data, sim.design
    mj.mj_resetData(m, d)
    (sim.pose or (lambda m_, d_, t: _set_pose(m_, d_, des, t)))(m, d, theta2)
    jk, j2 = m.joint("k2").qposadr[0], m.joint(sim.theta2_joint).qposadr[0]
    d.qpos[jk] = k2 - 0.5 * des.l2
    mj.mj_kinematics(m, d)
    m.site_pos[m.site("P").id] = d.site_xpos[m.site("C").id]
    d.ctrl[0] = des.torque if sim.ctrl is None else sim.ctrl
    mj.mj_forward(m, d)
    n = max(1, round(CHECK_S / m.opt.timestep))
    rest = _Rest()
    rest.seen(0.0, 0.0)
    th2, k2_now = theta2, k2
    while d.time < sim.t_max:
        mj.mj_step(m, d, nstep=n)
        th2, k2_now = float(d.qpos[j2]), float(d.qpos[jk]) + 0.5 * des.l2
        if k2_now >= des.l2:
            fate = CLOSING if d.qvel[m.joint(sim.theta2_joint).dofadr[0]] > 0 else OPENING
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


def at_limit(design: Design, theta2: float) -> bool:
    """θ2 [rad] within 2e-3 rad of an end of the model's range (a joint limit or a linkage stop)."""
    rng = theta2_range(design)
    return rng is not None and min(abs(theta2 - rng[0]), abs(theta2 - rng[1])) < 2e-3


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
                settings: FateSettings = FateSettings(), progress=None, model=None) -> FateMap:
    """Simulate n seeded starts of W and compare with the analysis's fate map (:func:`classify`); ``model``
    (settings → FateSim) replaces :func:`fate_model`."""

    res = resolution or DEFAULT_RESOLUTION
    sim = fate_model(design, settings) if model is None else model(settings)
    k2, th = fate_starts(design, n, seed)
    ana = classify(design, k2, th)
    edge = near_boundary(design, k2, th, res)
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
             palm: float | None = None, grasp: bool = False) -> tuple[Simulation, list[Grasp]]:
    """The `synth simulate` checks: forces at each contact, fates if ``fates`` > 0, and with ``grasp`` the
    closing sequence on each of ``objects``; and the grasp runs themselves (for a video)."""
    mj = _mujoco()
    t0 = time.perf_counter()
    sim = build(design, contacts)
    rows = tuple(contact_check(sim, c) for c in contacts)
    fate_map = None
    if fates:
        t1 = time.perf_counter()
        fate_map = fates_check(design, fates, seed, progress=progress)
        fate_map = replace(fate_map, wall_time_s=time.perf_counter() - t1)
    checked = [grasp_check(design, o, palm) for o in objects] if grasp else []
    return (Simulation(mj.__version__, float(sim.model.opt.timestep), "implicitfast", RAMP_S + HOLD_S, sim.rho, rows,
                       fate_map, tuple(g for g, _ in checked) if grasp else None, time.perf_counter() - t0),
            [run for _, run in checked])


# -- grasp: the closing sequence on a cylinder (the paper's Fig. 1) ----------------------------------

GRASP_RAMP_S = 0.05  # s: ctrl rises 0 → Ta
GRASP_T_MAX = 5.0  # s of simulated time before the run stops, settled or not
FRAMES = 90  # states kept for a video, evenly over the run


@dataclass
class Grasp:
    """One closing run: events, the state at rest, and the states kept for a video."""

    events: list  # (time [s], phalanx, "touch" | "release")
    rest: dict
    frames: list  # (time [s], qpos)
    model: object


def _open_pose(sim_model, sim_data, design: Design, geoms) -> np.ndarray:
    """qpos of the open finger (θ1 = 0, θ2 = 0 or the range's nearest end), turned away (θ1 < 0) until no
    phalanx touches the object."""
    mj = _mujoco()
    rng = theta2_range(design)
    th2 = 0.0 if rng is None else min(max(0.0, rng[0]), rng[1])
    for th1 in np.radians(np.arange(0.0, -181.0, -5.0)):
        mj.mj_resetData(sim_model, sim_data)
        _set_pose(sim_model, sim_data, design, th2, float(th1))
        mj.mj_forward(sim_model, sim_data)
        if all(mj.mj_geomDistance(sim_model, sim_data, sim_model.geom(ph).id, g, design.l1, None) > 1e-3 * design.l1
               for ph in ("proximal", "distal") for g in geoms):
            return sim_data.qpos.copy()
    raise InputError("objects", "the object", "touches the finger however far it opens", "move the object away from O")


def _touching(model, data, geoms) -> dict:
    """Per phalanx: (normal force [N], force-weighted contact point [m, world]) against the object geoms."""
    mj = _mujoco()
    out = {}
    f6 = np.zeros(6)
    for ph in ("proximal", "distal"):
        gid, total, point = model.geom(ph).id, 0.0, np.zeros(3)
        for i in range(data.ncon):
            c = data.contact[i]
            if (c.geom1 == gid and c.geom2 in geoms) or (c.geom2 == gid and c.geom1 in geoms):
                mj.mj_contactForce(model, data, i, f6)
                total += f6[0]
                point += f6[0] * c.pos
        out[ph] = (total, point / total if total > 0 else None)
    return out


def grasp_run(design: Design, obj, palm: float | None = None) -> Grasp:
    """Close the open finger on a fixed cylinder ``obj`` (diameter, x, y [m]): ctrl ramps 0 → Ta over
    GRASP_RAMP_S, then holds until the finger rests (as for fates) or GRASP_T_MAX."""
    mj = _mujoco()
    spec = mj.MjSpec.from_string(mjcf_string(design, objects=[obj], palm=palm))
    arm, damp = (x / SPEEDUP for x in settling(design))  # the exported time constant, ten times the speed
    for j in spec.joints:
        j.armature, j.damping = arm, [damp, 0, 0]
    spec.add_texture(name="sky", type=mj.mjtTexture.mjTEXTURE_SKYBOX, builtin=mj.mjtBuiltin.mjBUILTIN_FLAT,
                     rgb1=[0.97, 0.97, 0.95], rgb2=[0.97, 0.97, 0.95], width=8, height=8)  # a light background
    m = spec.compile()
    d = mj.MjData(m)
    geoms = {m.geom(OBJECT_PREFIX + "0").id}
    q0 = _open_pose(m, d, design, geoms)
    mj.mj_resetData(m, d)
    d.qpos[:] = q0
    mj.mj_forward(m, d)
    n = max(1, round(CHECK_S / m.opt.timestep))
    ramp = round(GRASP_RAMP_S / m.opt.timestep)
    events, frames, touching, rest = [], [(0.0, d.qpos.copy())], set(), _Rest()
    tau = arm / damp
    while d.time < GRASP_T_MAX:
        for _ in range(n):
            d.ctrl[0] = design.torque * min(1.0, (round(d.time / m.opt.timestep) + 1) / ramp)
            mj.mj_step(m, d)
        now = {ph for ph, (f, _) in _touching(m, d, geoms).items() if f > 0}
        events += [(d.time, ph, "touch") for ph in sorted(now - touching)]
        events += [(d.time, ph, "release") for ph in sorted(touching - now)]
        touching = now
        frames.append((d.time, d.qpos.copy()))
        if rest.seen(d.time, float(np.abs(d.qvel).max())) and d.time > GRASP_RAMP_S:
            mj.mj_step(m, d, nstep=max(1, round(SETTLE_TAUS * tau / m.opt.timestep)))
            frames.append((d.time, d.qpos.copy()))
            break
    keep = np.unique(np.linspace(0, len(frames) - 1, FRAMES).round().astype(int))
    return Grasp(events, _end_state(m, d, design, geoms, events), [frames[i] for i in keep], m)


def _end_state(m, d, design: Design, geoms, events) -> dict:
    """The state at the end of a grasp run: contact distances, θ2, forces, and the outcome."""
    tch = _touching(m, d, geoms)
    th2 = float(d.qpos[m.joint("theta2").qposadr[0]])
    o, o1 = d.xpos[m.body("proximal_body").id], d.xpos[m.body("distal_body").id]
    e1 = d.xmat[m.body("proximal_body").id].reshape(3, 3)[:, 0]
    e2 = d.xmat[m.body("distal_body").id].reshape(3, 3)[:, 0]
    k1 = float((tch["proximal"][1] - o) @ e1) if tch["proximal"][1] is not None else None
    k2 = float((tch["distal"][1] - o1) @ e2) if tch["distal"][1] is not None else None
    f1, f2 = tch["proximal"][0], tch["distal"][0]
    if f1 > 0 and f2 > 0:
        outcome = TWO_CONTACTS
    elif f2 > 0:
        outcome = DISTAL_ONLY
    elif f1 > 0:
        outcome = PROXIMAL_ONLY
    else:
        outcome = EJECTED if events else MISSED
    return {"k1": k1, "k2": k2, "theta2": th2, "theta1": float(d.qpos[m.joint("theta1").qposadr[0]]),
            "f1": f1, "f2": f2, "outcome": outcome, "time_s": float(d.time),
            "residual_speed": float(np.abs(d.qvel).max())}




def grasp_check(design: Design, obj, palm: float | None = None) -> tuple[GraspSim, Grasp]:
    """One cylinder closed on: the simulated rest beside the closed form (both phalanges tangent,
    docs/conventions.md) and eq. (2) there, and the outcome the analysis predicts."""
    g = grasp_run(design, obj, palm)
    r = g.rest
    k1c, k2c, th2c, _ = (float(x) for x in cylinder_contact(obj.x, obj.y, obj.diameter / 2, design.l1))
    f1c, f2c = (float(x) for x in design.forces(k1c, k2c, th2c))
    expected = TWO_CONTACTS if f1c > 0 and f2c > 0 else None  # without both forces > 0 eq. (2) holds no grasp
    head = (obj.diameter, (obj.x, obj.y), tuple(g.events), Config(*(r[k] for k in ("k1", "k2", "theta2", "f1", "f2"))),
            r["outcome"], r["time_s"], Config(k1c, k2c, th2c, f1c, f2c), expected)
    if r["outcome"] != TWO_CONTACTS:
        why = _why_no_grasp(design, r, f1c, f2c)
        return GraspSim(*head, agrees=why is not None, reason=why), g
    f1a, f2a = (float(x) for x in design.forces(r["k1"], r["k2"], r["theta2"]))
    out = GraspSim(*head, agrees=False, f1_analysis=f1a, f2_analysis=f2a)
    e = out.config_error
    ok = (expected == TWO_CONTACTS and max(out.rel_diff) <= GRASP_FORCE_TOL and e["k1"] <= GRASP_LENGTH_TOL
          and e["k2"] <= GRASP_LENGTH_TOL and e["theta2"] <= GRASP_ANGLE_TOL)
    return replace(out, agrees=bool(ok)), g


def _why_no_grasp(design: Design, rest: dict, f1c: float, f2c: float) -> str | None:
    """The analysis's reason for a run that ends without the two-contact grasp, or None (unexplained)."""
    if not (f1c > 0 and f2c > 0):
        return (f"eq. (2) gives f1 = {f1c:.4g} N, f2 = {f2c:.4g} N where both phalanges touch: the two-contact grasp "
                "cannot hold")
    th2 = rest["theta2"]
    tau2 = float(distal_torque(design.R(th2), design.T2(th2), design.torque))
    if rest["outcome"] == PROXIMAL_ONLY and at_limit(design, th2) and tau2 <= 0:
        return (f"the distal phalanx stays at its limit theta2 = {math.degrees(th2):.3g} deg: the transmission and "
                f"spring give it -R Ta + T2 = {1e3 * tau2:.4g} N*mm <= 0 there, so it never closes on the object")
    return None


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
    reach = design.l1 + design.l2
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
