"""MuJoCo against the n-phalanx model: the finger of synth/export/chain_mjcf.py driven with Ta against one probe
per phalanx, its settled contact forces beside f = J⁻ᵀ Tᵀ t (`synth simulate` on an n-phalanx file)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..chain.model import ChainDesign
from ..export.chain_mjcf import chain_mjcf_string, chain_pose
from ..export.mjcf import SOLIMP, SOLREF
from .mujoco import HOLD_S, RAMP_S, _mujoco
from .results import FORCE_TOL, relative_difference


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
    n, L = design.n, design.chain.lengths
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
    f = design.forces(k, theta)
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
    from ..chain.analysis import distal_pair_design
    from .mujoco import FateSettings, fate_model

    pair, why = distal_pair_design(design)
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
