"""The kinetostatic model f = J⁻ᵀ Tᵀ t of n phalanges against eq. (2) as printed, a direct moment balance and virtual
work."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.model.errors import InputError, SynthError
from synth.model.finger import cylinder_contact, cylinder_situation
from synth.model.statics import contact_jacobian
from synth.model.transmissions import FourBar


def finger(lengths, limits=None, base=None):
    return Finger(lengths=tuple(lengths), limits=limits, base_limits=base)


def springs(ks, t0, base_ks=0.0, base_t0=0.0):
    return Spring(stiffness=tuple(ks), neutral_angle=tuple(t0), base_stiffness=base_ks, base_neutral_angle=base_t0)


def cascade(stages):
    return Linkage(stages=tuple(FourBar(s.a, s.b, s.c, s.psi, s.mode) for s in stages))


def frames(theta, lengths):
    """Joint positions O_0..O_{n−1} and phalanx directions u_i, normals v_i (flexion side) by forward kinematics."""
    phi = np.cumsum(theta)
    u = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    v = np.stack([-np.sin(phi), np.cos(phi)], axis=1)
    O = np.vstack([[0.0, 0.0], np.cumsum(np.asarray(lengths)[:, None] * u, axis=0)[:-1]])
    return O, u, v


def moment_matrix(k, theta, lengths):
    """M[i, j]: moment about joint i of a unit normal force on phalanx j (j ≥ i), by cross products: the statics
    of the sub-chain i..n, written without the Jacobian."""
    O, u, v = frames(theta, lengths)
    n = len(k)
    P = O + np.asarray(k)[:, None] * u
    M = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            r = P[j] - O[i]
            M[i, j] = r[0] * v[j][1] - r[1] * v[j][0]
    return M


def crank_angle(stages, theta, lengths):
    """Absolute angle of the actuated crank of a four-bar cascade, by solving each loop with brentq (independent of
    closure()): from the tip down, the output link's direction is known, the crank's is the root of |A − B| = b on
    the stage's assembly side."""
    from scipy.optimize import brentq

    n = len(lengths)
    ahead = 0.0
    for i in range(n, 1, -1):
        s = stages[i - 2]
        lg = lengths[i - 2]
        phi_out = theta[i - 1] + ahead - s.psi
        B = np.array([lg + s.c * math.cos(phi_out), s.c * math.sin(phi_out)])
        beta = math.atan2(B[1], B[0])

        def g(kap, s=s, B=B):
            A = np.array([s.a * math.cos(kap), s.a * math.sin(kap)])
            return (A - B) @ (A - B) - s.b ** 2

        side = s.sigma  # A on the left (+) or right (−) of O→B
        lo, hi = (beta, beta + math.pi) if side > 0 else (beta - math.pi, beta)
        ahead = brentq(g, lo + 1e-12, hi - 1e-12, xtol=1e-15)
    return theta[0] + ahead


def torques_by_virtual_work(design: Design, theta, h=1e-6):
    """τ_i = ∂(Ta θa − V)/∂θ_i by central differences of the actuator's angle θa (the pulley law for a tendon,
    θa = Σ r_i θ_i / r_1; the brentq cascade for a linkage) and of the springs' energy V = Σ ks_i (θ_i − θ_i0)² / 2,
    joint 1's spring included."""
    tr = design.transmission
    theta = np.asarray(theta, float)

    def theta_a(t):
        if tr.kind == "tendon":
            return float(np.dot(tr.radii, t) / tr.radii[0])
        return crank_angle(tr.stages, t, design.finger.lengths)

    sp = design.spring
    ks = np.r_[sp.base_stiffness, sp.stiffness]
    t0 = np.r_[sp.base_neutral_angle, sp.neutral_angle]

    def work(t):
        return design.torque * theta_a(t) - 0.5 * float(np.sum(ks * (t - t0) ** 2))

    tau = np.zeros(design.n)
    for i in range(design.n):
        e = np.zeros(design.n)
        e[i] = h
        tau[i] = (work(theta + e) - work(theta - e)) / (2 * h)
    return tau


def test_two_phalanges_reduce_to_eq2():
    """n = 2: tendons, four-bars and springs give eq. (2)'s forces (synth.model.statics) to 1e-12."""
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(200):
        l1, l2 = rng.uniform(0.02, 0.08, 2)
        ks, t0, Ta = rng.uniform(0, 0.05), rng.uniform(-0.5, 0.5), rng.uniform(0.1, 1.0)
        k = np.array([rng.uniform(0.1, 1) * l1, rng.uniform(0.1, 1) * l2])
        th2 = rng.uniform(-0.5, 2.0)
        if rng.random() < 0.5:
            r1, r2 = rng.uniform(0.005, 0.02, 2)
            two = Design(Finger(l1, l2), Tendon(r1, r2), Spring(ks, t0), Ta)
            chain = Design(finger((l1, l2)), Tendon(radii=(r1, r2)), springs((ks,), (t0,)), Ta)
        else:
            lk = Linkage(rng.uniform(0.3, 0.9) * l1, rng.uniform(0.5, 1.2) * l1, rng.uniform(0.1, 0.3) * l1,
                         math.radians(rng.uniform(90, 170)), "right")
            try:
                two = Design(Finger(l1, l2), lk, Spring(ks, t0), Ta)
                if not two.transmission.state(np.array([th2]), l1).assembles[0]:
                    continue
            except SynthError:
                continue
            chain = Design(finger((l1, l2)), cascade((lk,)), springs((ks,), (t0,)), Ta)
        f1, f2 = two.forces(k[0], k[1], th2)
        f = chain.contact_forces(k, np.array([0.3, th2]))
        assert f == pytest.approx([float(f1), float(f2)], rel=1e-12, abs=1e-12)
        # eq. (2) as printed, with R from the design and our spring sign
        R, T2, c = float(two.R(th2)), float(two.T2(th2)), math.cos(th2)
        e1 = ((k[1] * (1 + R) + R * l1 * c) * Ta - (k[1] + l1 * c) * T2) / (k[0] * k[1])
        e2 = (-R * Ta + T2) / k[1]
        assert f == pytest.approx([e1, e2], rel=1e-9, abs=1e-9 * Ta / k.min())
        checked += 1
    assert checked > 150


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 6), seed=st.integers(0, 10_000))
def test_tendon_forces_balance_every_subchain(n, seed):
    """f from J⁻ᵀ Tᵀ t solves the moment balance of every sub-chain i..n about joint i (cross products, no Jacobian)
    with the joint torques of virtual work on the pulley law."""
    rng = np.random.default_rng(seed)
    L = tuple(rng.uniform(0.02, 0.06, n))
    base = (rng.uniform(0, 0.05), rng.uniform(-0.3, 0.3)) if seed % 2 else (0.0, 0.0)  # a spring at joint 1
    d = Design(finger(L), Tendon(radii=tuple(rng.uniform(0.003, 0.02, n))),
               springs(tuple(rng.uniform(0, 0.05, n - 1)), tuple(rng.uniform(-0.3, 0.3, n - 1)), *base),
               rng.uniform(0.1, 1.0))
    k = np.array(L) * rng.uniform(0.1, 1.0, n)
    theta = np.r_[rng.uniform(-1, 1), rng.uniform(-0.5, 1.8, n - 1)]
    tau = d.joint_torques(theta)
    assert tau == pytest.approx(torques_by_virtual_work(d, theta), rel=1e-8, abs=1e-9)  # FD round-off ~1e-10 Ta
    assert d.contact_forces(k, theta) == pytest.approx(np.linalg.solve(moment_matrix(k, theta, L), tau), rel=1e-9, abs=1e-9)


def test_linkage_cascade_by_virtual_work():
    """Three- and four-phalanx four-bar cascades: Tᵀ t equals virtual work on the actuator's angle from loops
    solved with brentq, and the forces balance every sub-chain."""
    rng = np.random.default_rng(3)
    checked = 0
    while checked < 40:
        n = int(rng.integers(3, 5))
        L = tuple(rng.uniform(0.03, 0.06, n))
        stages = tuple(Linkage(rng.uniform(0.3, 0.9) * L[i], rng.uniform(0.5, 1.2) * L[i], rng.uniform(0.15, 0.3) * L[i],
                               math.radians(rng.uniform(100, 160)), "right") for i in range(n - 1))
        sp = springs((0.01,) * (n - 1), (0.0,) * (n - 1), 0.02, -0.1) if checked % 2 else Spring()
        d = Design(finger(L), cascade(stages), sp, 0.4)
        theta = np.r_[0.2, rng.uniform(0.0, 1.2, n - 1)]
        try:
            tau = d.joint_torques(theta)
            ref = torques_by_virtual_work(d, theta)
        except (SynthError, ValueError):
            continue  # a stage that does not close there
        assert tau == pytest.approx(ref, rel=1e-6, abs=1e-9)
        k = np.array(L) * rng.uniform(0.2, 0.9, n)
        f = d.contact_forces(k, theta)
        assert f == pytest.approx(np.linalg.solve(moment_matrix(k, theta, L), tau), rel=1e-9, abs=1e-9)
        checked += 1


def test_jacobian_against_finite_differences_of_the_contact_points():
    """J_ij = ∂(contact i's velocity along its normal)/∂θ̇_j, from forward kinematics by central differences."""
    rng = np.random.default_rng(1)
    L = (0.05, 0.04, 0.03, 0.02)
    k = np.array(L) * rng.uniform(0.2, 0.9, 4)
    theta = rng.uniform(-0.3, 1.2, 4)
    rows = contact_jacobian(list(k), list(theta), L)
    J = np.array([[rows[i][j] if j <= i else 0.0 for j in range(4)] for i in range(4)])
    O, u, v = frames(theta, L)
    h = 1e-7
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        Op, up, _ = frames(theta + e, L)
        Om, um, _ = frames(theta - e, L)
        dP = ((Op + k[:, None] * up) - (Om + k[:, None] * um)) / (2 * h)
        assert np.einsum("ij,ij->i", dP, v) == pytest.approx(J[:, j], abs=1e-8)


@pytest.mark.parametrize("make,field", [
    (lambda: finger((0.05,)), "finger.lengths"),
    (lambda: finger((0.05, -0.02)), "finger.lengths[1]"),
    (lambda: finger((0.05, 0.03, 0.02), ((0.0, 1.0),)), "finger.limits"),
    (lambda: finger((0.05, 0.03), ((1.0, 0.5),)), "finger.limits[0]"),
    (lambda: Design(finger((0.05, 0.03, 0.02)), Tendon(radii=(0.01, 0.005))), "transmission.pulley_radii"),
    (lambda: Design(finger((0.05, 0.03, 0.02)), cascade((Linkage(0.03, 0.05, 0.01, 2.0, "right"),))),
     "transmission.stages"),
    (lambda: Design(finger((0.05, 0.03, 0.02)), Tendon(radii=(0.01, 0.005, 0.003)), springs((0.01,), (0.0,))),
     "springs.stiffness"),
    (lambda: springs((0.01, 0.02), (0.0,)), "springs.neutral_angle"),
    (lambda: Tendon(radii=(0.01, 0.0)), "transmission.pulley_radii[1]"),
])
def test_bad_input_names_the_field(make, field):
    with pytest.raises(InputError) as e:
        make()
    assert e.value.field == field


def test_soft_gripper_radii():
    """Eq. (1)'s configuration (θ_i = 0, k_i = l_i/2, equal lengths): the quadratic radii r_i ∝ (n − i + 1)² give equal
    forces; the integer law N² − N + 1 (3:1 at n = 2) gives no force on every second phalanx below the tip and
    twice the tip's on the others."""
    n, l = 6, 0.03
    N = np.arange(n, 0, -1)
    straight = np.zeros(n)
    mid = np.full(n, l / 2)
    exact = Design(finger((l,) * n), Tendon(radii=tuple(1e-3 * N ** 2)))
    f = exact.contact_forces(mid, straight)
    assert f == pytest.approx(np.full(n, f[0]), rel=1e-12)
    approx = Design(finger((l,) * n), Tendon(radii=tuple(1e-3 * (N ** 2 - N + 1))))
    g = approx.contact_forces(mid, straight)
    g = g / g[-1]  # in units of its tip force
    assert g == pytest.approx([0, 2, 0, 2, 0, 1] if n % 2 == 0 else [2, 0, 2, 0, 1], abs=1e-12)


def test_cylinder_situation_is_tangent_to_every_phalanx():
    """The wrapped situation puts every phalanx line at distance ρ from the centre, the contact point at the foot of
    that distance; for n = 2 it is the 2-phalanx cylinder_contact."""
    chain = finger((0.04, 0.045, 0.04, 0.05))
    C, rho = np.array([0.025, 0.034]), 0.03
    k, th = cylinder_situation(chain, *C, rho)
    O, u, v = frames(th, chain.lengths)
    for i in range(4):
        P = O[i] + k[i] * u[i]
        assert np.dot(C - O[i], v[i]) == pytest.approx(rho, rel=1e-12)  # tangent, object on the flexion side
        assert np.linalg.norm(C - P) == pytest.approx(rho, rel=1e-12)
    two = cylinder_situation(finger((0.04, 0.045)), *C, rho)
    k1, k2, th2, th1 = cylinder_contact(C[0], C[1], rho, 0.04)
    assert np.r_[two[0], two[1]] == pytest.approx([k1, k2, th1, th2], rel=1e-12)
    with pytest.raises(InputError, match="phalanx 1"):
        cylinder_situation(chain, 0.1, 0.01, 0.005)  # tangent point 100 mm out on a 40 mm phalanx
