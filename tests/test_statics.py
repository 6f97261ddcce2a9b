import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.model.ops import CASADI
from synth.model.statics import pair_forces, spring_torque

pos = st.floats(0.05, 1.0)
ang = st.floats(-3.0, 3.0)


@given(k1=pos, k2=pos, th=ang, l1=st.floats(0.2, 2.0), R=st.floats(-2, 1), T2=st.floats(-1, 1))
def test_eq2_is_jacobian_transpose_solve(k1, k2, th, l1, R, T2):
    """τ = Jᵀ f with Jᵀ = [[k1, k2 + l1 cos θ2], [0, k2]], τ = (Ta, −R Ta + T2), solved by linalg."""
    Ta = 0.7
    JT = np.array([[k1, k2 + l1 * np.cos(th)], [0.0, k2]])
    f = np.linalg.solve(JT, [Ta, -R * Ta + T2])
    assert np.allclose(pair_forces(k1, k2, th, l1, R, T2, Ta), f, rtol=1e-9, atol=1e-9)


def test_spring_sign_matches_paper_K():
    """Paper: T2 = K θ2 Ta with zero neutral; ours T2 = −ks(θ2 − θ2₀), so K = −ks/Ta."""
    ks, th, th0 = 0.03, 0.7, 0.1
    energy = lambda t: 0.5 * ks * (t - th0) ** 2  # noqa: E731  a torsion spring's stored energy
    h = 1e-6
    assert spring_torque(th, ks, th0) == pytest.approx(-(energy(th + h) - energy(th - h)) / (2 * h), rel=1e-8)
    assert spring_torque(th, ks, 0.0) < 0  # resists flexion: the paper's K = T2/(θ2 Ta) is −ks/Ta < 0


def _crank_angle(lk, th, l1):
    return np.unwrap(lk.state(th, l1).crank_angle)


@settings(max_examples=60, deadline=None)
@given(th=st.floats(0.0, 1.7), w1=st.floats(-2, 2), w2=st.floats(-2, 2),
       k1=st.floats(0.005, 0.05), k2=st.floats(0.005, 0.035))
def test_virtual_work_linkage(th, w1, w2, k1, k2):
    """Input power Ta·θ̇a + spring power = f·(J θ̇), with dθa/dθ2 by finite differences of the loop."""
    d = Design(Finger(0.05, 0.035), Linkage(0.03, 0.05, 0.01, 2.0944, "right"), Spring(0.02, -0.1), 0.2)
    eps = 1e-6
    phi = _crank_angle(d.transmission, np.array([th - eps, th + eps]), d.l1)
    dphi = (phi[1] - phi[0]) / (2 * eps)
    th_a_dot = w1 + dphi * w2  # crank is driven relative to the base; θa = θ1 + φ(θ2)
    f1, f2 = d.forces(k1, k2, th)
    J = np.array([[k1, 0.0], [k2 + d.l1 * np.cos(th), k2]])
    contact_power = np.dot([f1, f2], J @ [w1, w2])
    assert np.isclose(d.torque * th_a_dot + float(d.T2(th)) * w2, contact_power, rtol=1e-5, atol=1e-7)


@given(s=st.floats(0.01, 100), k1=st.floats(0.1, 1), k2=st.floats(0.1, 0.66), th=st.floats(-1.5, 1.5))
def test_forces_scale_inversely_with_lengths(s, k1, k2, th):
    for d in (Design(Finger(1.0, 2 / 3), Tendon(0.3, 0.1), Spring(0.1, 0.2)),
              Design(Finger(1.0, 0.7), Linkage(0.6, 1.0, 0.2, 2.0944, "right"))):
        f = np.array(d.forces(k1, k2, th))
        fs = np.array(d.scaled(s).forces(s * k1, s * k2, th))
        assert np.allclose(fs, f / s, rtol=1e-9)


@given(k1=pos, k2=pos, th=ang, l1=st.floats(0.2, 2.0), R=st.floats(-2, 1), T2=st.floats(-1, 1))
def test_numpy_and_casadi_agree(k1, k2, th, l1, R, T2):
    x = ca.SX.sym("x", 6)
    f = ca.Function("f", [x], [ca.vertcat(*pair_forces(x[0], x[1], x[2], x[3], x[4], x[5], 0.7, CASADI))])
    got = np.array(f([k1, k2, th, l1, R, T2])).ravel()
    assert np.allclose(got, pair_forces(k1, k2, th, l1, R, T2, 0.7), rtol=1e-12, atol=1e-12)
