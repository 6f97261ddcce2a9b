"""problem.blocks: the θ2-grid margins from one numpy design, from a batch of designs, from CasADi,
and from the Design objects the analysis uses (a second computation of R and T2)."""
import math

import casadi as ca
import numpy as np

from synth.model.ops import CASADI
from synth.synthesis.blocks import DISC_MARGIN, GRID_AT_ONCE, TIP_MARGIN, blocks
from synth.synthesis.requirements import Contact, Fixed, Free, Requirements

PARAMS = {"proximal_length": Fixed(0.05), "distal_length": Fixed(0.035), "crank_length": Free(0.02, 0.04),
          "coupler_length": Fixed(0.05), "output_length": Fixed(0.01), "output_angle": Free(1.8, 2.4),
          "spring_stiffness": Fixed(0.02), "spring_neutral_angle": Fixed(-0.1), "actuation_torque": Fixed(0.2)}
REQ = Requirements("linkage", PARAMS, (Contact(0.025, 0.0175, 0.5),), assembly_mode="right",
                   theta2_limits=(0.0, math.radians(100)), closing_ejection_free=True, grid=41)
DATA = [np.asarray(t.data(), float) for t in REQ.targets]
GRID_BLOCKS = ("linkage.assembly", "stability.closing_ejection_free")


def test_grid_margins_agree_across_numpy_batch_casadi_and_the_design():
    X = np.array([[0.025, 0.03, 0.035], [1.9, 2.1, 2.3]])  # three designs (a, ψ)
    batch = blocks(REQ, REQ.values(X), DATA).hard
    x = ca.SX.sym("x", 2)
    sym = blocks(REQ, REQ.values(x), DATA, CASADI).hard
    f = ca.Function("g", [x], [ca.vertcat(*[m for k in GRID_BLOCKS for m in sym[k]])])
    th = REQ.theta2_grid()
    for j, xj in enumerate(X.T):
        one = blocks(REQ, REQ.values(xj), DATA).hard
        flat = np.array([m for k in GRID_BLOCKS for m in one[k]], float)
        assert np.array_equal(flat, [m[j] for k in GRID_BLOCKS for m in batch[k]])
        np.testing.assert_allclose(np.array(f(xj)).ravel(), flat, rtol=1e-12, atol=1e-15)
        d = REQ.design(xj)  # the analysis core's own R(θ2) (Linkage.state) and spring
        st = d.transmission.state(th, d.l1)
        assert st.assembles.all()
        f1, _ = d.forces(1.0, d.l2, th)  # k1 = 1: f1 is then k1·k2·f1 / k2
        np.testing.assert_allclose(one["stability.closing_ejection_free"], f1 * d.l2 / (d.torque * d.l1) - TIP_MARGIN,
                                   rtol=1e-10, atol=1e-12)
        # sin²δ, δ the angle at O between OB and the crank OA, from the crank angle Linkage.state solved
        B = d.l1 + d.transmission.c * np.exp(1j * (th - d.transmission.psi))
        delta = np.angle(B) - st.crank_angle
        disc = np.array(one["linkage.assembly"][len(REQ.targets):]) + DISC_MARGIN  # the targets' come first
        np.testing.assert_allclose(disc, np.sin(delta) ** 2, rtol=1e-9, atol=1e-12)


def test_a_large_batch_takes_the_grid_one_angle_at_a_time_with_the_same_margins():
    """Above GRID_AT_ONCE designs the grid is walked one θ2 at a time (the arrays stay in cache)."""
    rng = np.random.default_rng(0)
    X = np.c_[[0.025, 1.9], rng.uniform([0.02, 1.8], [0.04, 2.4], (GRID_AT_ONCE + 50, 2)).T]
    big = blocks(REQ, REQ.values(X), DATA).hard
    small = blocks(REQ, REQ.values(X[:, :3]), DATA).hard
    for k in GRID_BLOCKS:
        np.testing.assert_allclose(np.array(big[k])[:, :3], np.array(small[k]), rtol=1e-14, atol=1e-15)
