"""Check a design in MuJoCo: static contact forces against eq. (2), and grasp-state fates against μ*.

The model is the one `synth export --format mjcf` writes (:mod:`synth.export.mjcf`), loaded as it
is; this module only adds probe objects (mocap bodies, fixed in space) and reads the results. MuJoCo
is imported here alone, inside the functions (``pip install -e '.[sim]'``).

Probes are capsules along z, frictionless (``condim = 1``), with a higher ``priority`` than the
phalanges so that their contact parameters apply. A probe of radius ρ touching a face keeps its
centre C, not its contact point, fixed in space, and C lies ρ off the phalanx line: left alone, that
rolling term would move the contact on circles |OC| = const instead of the paper's |OP| = d. Force
checks do not move, so they use the model as exported (ρ = 0.01 l1). Fate runs lower the distal
geom's face by ρ (ρ = 0.02 l2), which puts C on the phalanx line: C is then the paper's P exactly,
and the normal force acts through it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..criteria import stability
from ..criteria.stability import CLOSING, NEVER, OPENING, STABLE, classify, grasp_state_plane, grid_span
from ..design import Design
from ..errors import InputError
from ..export.mjcf import SOLIMP, SOLREF, mjcf_string, pose, theta2_range

FORCE_TOL = 1e-4  # relative force difference that counts as agreement
RAMP_S, HOLD_S = 0.02, 0.03  # ctrl ramps 0 → Ta, then holds; 5 + 30 settling time constants
LEFT = 5  # a simulated start whose object came away from the distal phalanx before its tip
FATE_NAMES = stability.FATE_NAMES | {LEFT: "left_the_object"}
CHECK_S = 0.002  # state checked every 2 ms of simulated time
REST_TRAVEL = 2e-3  # rad: a decaying motion whose extrapolated remaining travel is below this has settled
REST_WINDOW = 0.02  # s over which the decay is measured
FATE_TIMESTEP = 2.5e-4  # s; fates need no 1e-9 forces, and MuJoCo keeps solref ≥ 2 timesteps
FATE_DAMPING_RATIO = 1000.0  # θ1 damped this much more than the other joints (their armature removed),
# so that the distal contact holds wherever eq. (2) gives f2 > 0 (the setting of the paper's rules)
LOST_GAP = 0.01  # × l2: the probe has left the phalanx (a bounce at a limit stays far below)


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
    distal_only: bool
    ids: dict = field(default_factory=dict)


def build(design: Design, contacts=(), rho: float | None = None, distal_only: bool = False) -> Sim:
    """The exported model plus two probes.

    ``distal_only``: the probes touch the distal phalanx only, whose face is lowered by ρ, and the
    model runs at FATE_TIMESTEP with θ1 damped FATE_DAMPING_RATIO times more than the other joints
    (the fate runs); otherwise the exported settings are kept as they are.
    """
    mj = _mujoco()
    spec = mj.MjSpec.from_string(mjcf_string(design, contacts))
    rho = (0.02 * design.l2 if distal_only else 0.01 * design.l1) if rho is None else rho
    half = 0.15 * design.l1  # longer than the phalanx width (0.2 l1)
    bits = 2 if distal_only else 1
    for name in ("probe_proximal", "probe_distal"):
        body = spec.worldbody.add_body(name=name, mocap=True, pos=[0, 0, 1.0])
        g = body.add_geom(name=name, type=mj.mjtGeom.mjGEOM_CAPSULE, size=[rho, half, 0], priority=1, condim=1,
                          contype=bits, conaffinity=bits, rgba=[0.9, 0.2, 0.2, 1])
        g.solref = [float(x) for x in SOLREF.split()]
        g.solimp = [float(x) for x in SOLIMP.split()] + [0.5, 2.0]
    if distal_only:
        g = spec.geom("distal")
        g.pos = [g.pos[0], g.pos[1] - rho, g.pos[2]]
        for j in spec.joints:
            if j.name != "theta1":
                j.armature = 0.0
    model = spec.compile()
    if distal_only:
        model.opt.timestep = FATE_TIMESTEP
        j1 = model.joint("theta1").dofadr[0]
        model.dof_damping[np.arange(model.nv) != j1] = model.dof_damping[j1] / FATE_DAMPING_RATIO
    data = mj.MjData(model)
    ids = {n: model.geom(n).id for n in ("proximal", "distal", "probe_proximal", "probe_distal")}
    ids["theta2"] = model.joint("theta2").qposadr[0]
    return Sim(design, model, data, rho, distal_only, ids)


def _place(sim: Sim, theta2: float, k1: float | None, k2: float) -> None:
    """Pose θ1 = 0, θ2 (loop closed), probes touching at k1 (None: far away) and k2, velocities 0."""
    d, m, l1 = sim.data, sim.model, sim.design.l1
    _mujoco().mj_resetData(m, d)  # also clears the solver's warm start left by the previous run
    d.qpos[:] = pose(sim.design, theta2).qpos()
    e2 = np.array([math.cos(theta2), math.sin(theta2)])
    n2 = np.array([-e2[1], e2[0]])
    P2 = np.array([l1, 0.0]) + k2 * e2 + (0.0 if sim.distal_only else sim.rho) * n2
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


def _rel(sim: float, ref: float, scale: float) -> float:
    return abs(sim - ref) / max(abs(ref), 0.01 * scale)


def contact_check(sim: Sim, contact) -> dict:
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
    row = {"k1": contact.k1, "k2": contact.k2, "theta2": contact.theta2, "f1": f1, "f2": f2,
           "f1_sim": f1s, "f2_sim": f2s, "residual_speed": float(np.abs(d.qvel).max())}
    if f1 > 0 and f2 > 0:
        row |= {"holds": True, "rel_diff_f1": _rel(f1s, f1, scale), "rel_diff_f2": _rel(f2s, f2, scale)}
        row["agrees"] = bool(max(row["rel_diff_f1"], row["rel_diff_f2"]) <= FORCE_TOL)
    else:
        opening = [p for p, f in (("proximal", f1), ("distal", f2)) if f <= 0]
        gaps = {p: _gap(sim, p) for p in opening}
        sims = {"proximal": f1s, "distal": f2s}
        row |= {"holds": False, "opens": opening, "gap": gaps,
                "agrees": bool(all(gaps[p] > 0 and sims[p] <= 1e-9 * scale for p in opening))}
    return row


# -- fates -------------------------------------------------------------------------------------------


def fate_run(sim: Sim, k2: float, theta2: float, t_max: float) -> tuple[int, float, float, float]:
    """Simulated fate of one start (distal contact only, object fixed): (fate, time [s], θ2, k2 at the end).

    Settled: over the last REST_WINDOW the joint speed s fell from s0 to s, and the exponential
    through both, s·τ with τ = REST_WINDOW / ln(s0/s), leaves less than REST_TRAVEL to go (an
    equilibrium or a joint limit). Ejected: the probe's centre reaches the fingertip; closing if θ2
    rose over the REST_WINDOW before. Left: the object came away inside the phalanx. Neither within
    t_max, or a full turn of θ2: never settles.
    """
    mj = _mujoco()
    m, d, des = sim.model, sim.data, sim.design
    _place(sim, theta2, None, k2)
    d.ctrl[0] = des.torque
    n = max(1, round(CHECK_S / m.opt.timestep))
    j2 = sim.ids["theta2"]
    probe = d.mocap_pos[m.body("probe_distal").mocapid[0]]
    dist_body = m.body("distal_body").id
    start = float(d.qpos[j2])
    history = [(0.0, 0.0, start)]  # (time, speed, θ2) at each check over the last REST_WINDOW
    k2_now = k2
    while d.time < t_max:
        mj.mj_step(m, d, nstep=1 if k2_now > 0.9 * des.l2 else n)  # step by step near the tip
        th2 = float(d.qpos[j2])
        R = d.xmat[dist_body].reshape(3, 3)
        k2_now = float(R[:, 0] @ (probe - d.xpos[dist_body]))
        if k2_now >= des.l2:  # C, the paper's P, has reached the fingertip; θ2's direction from before
            return (CLOSING if history[-1][2] > history[0][2] else OPENING), d.time, th2, k2_now  # the corner
        if normal_forces(sim)[1] <= 0 and _gap(sim, "distal") > LOST_GAP * des.l2:
            return LEFT, d.time, th2, k2_now  # came away from the object inside the phalanx
        s = float(np.abs(d.qvel).max())
        history.append((d.time, s, th2))
        while len(history) > 1 and history[1][0] <= d.time - REST_WINDOW:
            history.pop(0)
        t0, s0, _ = history[0]
        if d.time - t0 >= REST_WINDOW and (s == 0 or (s < s0 and s * REST_WINDOW / math.log(s0 / s) < REST_TRAVEL)):
            return STABLE, d.time, th2, k2_now
        if abs(th2 - start) > 2 * math.pi:
            return NEVER, d.time, th2, k2_now
    return NEVER, d.time, th2, k2_now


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


def fates_check(design: Design, n: int, seed: int = 0, resolution: int | None = None, t_max: float = 10.0,
                progress=None) -> dict:
    """Simulate n seeded starts of W and compare with the analysis's fate map (:func:`classify`)."""
    from ..criteria.stability import DEFAULT_RESOLUTION

    res = resolution or DEFAULT_RESOLUTION
    sim = build(design, distal_only=True)
    k2, th = fate_starts(design, n, seed)
    ana = classify(design, k2, th)
    edge = near_boundary(design, k2, th, res)
    simf = np.empty(n, dtype=np.int8)
    end = np.empty((n, 2))
    for i in range(n):
        simf[i], _, *end[i] = fate_run(sim, float(k2[i]), float(th[i]), t_max)
        if progress:
            progress(i + 1, n)
    rigid = rigid_leaves(design, end[:, 0], end[:, 1]) & (simf == LEFT) & (ana == STABLE)
    names = [FATE_NAMES[k] for k in (STABLE, CLOSING, OPENING, NEVER, LEFT)]
    conf = {FATE_NAMES[a]: {FATE_NAMES[b]: int(((ana == a) & (simf == b) & ~edge).sum()) for b in FATE_NAMES}
            for a in (STABLE, CLOSING, OPENING, NEVER)}
    rest = ~edge
    agree = int((ana[rest] == simf[rest]).sum())
    explained = int((rigid & rest).sum())
    return {"starts": n, "seed": seed, "fate_map_resolution": res, "boundary_starts": int(edge.sum()),
            "compared": int(rest.sum()), "agreeing": agree,
            "agreement": agree / int(rest.sum()) if rest.any() else None,
            "rigid_at_limit_leaves": explained,
            "agreement_rules_hold": (agree + explained) / int(rest.sum()) if rest.any() else None,
            "boundary_agreement": float((ana[edge] == simf[edge]).mean()) if edge.any() else None,
            "confusion": conf, "fates": names,
            "disagreements": [{"k2": float(k2[i]), "theta2": float(th[i]), "analysis": FATE_NAMES[int(ana[i])],
                               "simulation": FATE_NAMES[int(simf[i])]} for i in np.flatnonzero(rest & (ana != simf))]}


def rigid_leaves(design: Design, theta2, k2) -> np.ndarray:
    """At a joint limit the finger is one rigid body, and Ta = (k2 + l1 cos θ2) f2 about O: where
    k2 + l1 cos θ2 ≤ 0 no f2 ≥ 0 holds it, so the object comes away; the analysis counts a limit as
    stable there (the paper's rule)."""
    rng = theta2_range(design)
    if rng is None:
        return np.zeros(np.shape(theta2), bool)
    at = (np.abs(theta2 - rng[0]) < 2e-3) | (np.abs(theta2 - rng[1]) < 2e-3)
    return at & (k2 + design.l1 * np.cos(theta2) <= 0)


def simulate(design: Design, contacts=(), fates: int = 0, seed: int = 0, progress=None) -> dict:
    """The `synth simulate` report (SI): forces at each contact, and fates if ``fates`` > 0."""
    mj = _mujoco()
    t0 = time.perf_counter()
    sim = build(design, contacts)
    rows = [contact_check(sim, c) for c in contacts]
    out = {"engine": "mujoco", "version": mj.__version__, "timestep": float(sim.model.opt.timestep),
           "integrator": "implicitfast", "settle_time_s": RAMP_S + HOLD_S, "force_tolerance": FORCE_TOL,
           "probe_radius": sim.rho, "contacts": rows}
    held = [r for r in rows if r["holds"]]
    out["worst_rel_diff"] = max((max(r["rel_diff_f1"], r["rel_diff_f2"]) for r in held), default=None)
    if fates:
        t1 = time.perf_counter()
        out["fates"] = fates_check(design, fates, seed, progress=progress) | {
            "timestep": FATE_TIMESTEP, "wall_time_s": time.perf_counter() - t1}
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def failures(report: dict, fate_aim: float = 0.98) -> list[str]:
    """Messages naming each contact (or the fate map) where the simulation disagrees beyond tolerance."""
    msgs = []
    for i, r in enumerate(report["contacts"]):
        if r["agrees"]:
            continue
        if r["holds"]:
            msgs.append(f"contacts[{i}]: simulated f1 = {r['f1_sim']:.6g} N, f2 = {r['f2_sim']:.6g} N against eq. (2)'s "
                        f"{r['f1']:.6g} N, {r['f2']:.6g} N (relative difference "
                        f"{max(r['rel_diff_f1'], r['rel_diff_f2']):.2g} > {FORCE_TOL:g})")
        else:
            msgs.append(f"contacts[{i}]: eq. (2) gives a force <= 0 on the {' and '.join(r['opens'])} phalanx, but "
                        f"the simulated contact did not open (gap {r['gap']})")
    f = report.get("fates")
    if f and f["agreement_rules_hold"] is not None and f["agreement_rules_hold"] < fate_aim:
        msgs.append(f"fates: {100 * f['agreement_rules_hold']:.1f} % of {f['compared']} starts agree with the fate "
                    f"map, counting {f['rigid_at_limit_leaves']} that leave a rigid finger at a limit "
                    f"(aim {100 * fate_aim:g} %)")
    return msgs


def video(design: Design, contacts, path, seconds: float = 0.5, fps: int = 30) -> str:
    """A GIF of the grasp at the first contact (ctrl ramped 0 → Ta), or a sentence saying why not."""
    import os

    mj = _mujoco()
    if not os.environ.get("MUJOCO_GL"):
        return "no video: set MUJOCO_GL=egl or MUJOCO_GL=osmesa for an offscreen renderer"
    if not contacts:
        return "no video: the finger file has no [[contacts]] to grasp"
    sim = build(design, contacts)
    m, d = sim.model, sim.data
    try:
        r = mj.Renderer(m, 480, 640)
    except Exception as e:  # no OpenGL context of the requested kind: MuJoCo raises several types
        return f"no video: the offscreen renderer could not start ({e})"
    from PIL import Image

    c = contacts[0]
    _place(sim, c.theta2, c.k1, c.k2)
    cam = mj.MjvCamera()
    cam.lookat[:] = [0.5 * (design.l1 + design.l2), 0.3 * design.l2, 0]
    cam.distance, cam.elevation, cam.azimuth = 2.5 * (design.l1 + design.l2), -90, 90
    frames, per = [], max(1, round(1 / (fps * m.opt.timestep)))
    for k in range(round(seconds * fps)):
        d.ctrl[0] = design.torque * min(1.0, (k + 1) / (0.4 * seconds * fps))
        mj.mj_step(m, d, nstep=per)
        r.update_scene(d, cam)
        frames.append(Image.fromarray(r.render()))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    return str(path)
