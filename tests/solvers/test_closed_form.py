import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from synth.analysis.isotropy import isotropic_ratio
from synth.model.transmissions import Linkage
from synth.model.transmissions.linkage import MODES, closure, transmission_ratio
from synth.synthesis.requirements import Contact, Fixed, Free, Requirements, Tie
from synth.synthesis.solvers.closed_form import eq9_corrected, linkage_a_equals_b, tendon_alpha
from synth.synthesis.solvers.nlp import ipopt

L1, C = 0.05, 0.01
targets = st.tuples(st.floats(0.005, 0.05), st.floats(0.005, 0.035), st.floats(0.0, 1.5))


def linkage_req(mode="right", ks=0.0):
    params = {"proximal_length": Fixed(L1), "distal_length": Fixed(0.035), "crank_length": Free(0.002, 0.5),
              "coupler_length": Tie("crank_length"), "output_length": Fixed(C), "output_angle": Fixed(math.pi / 2),
              "spring_stiffness": Fixed(ks), "spring_neutral_angle": Fixed(0.0), "actuation_torque": Fixed(0.1)}
    return Requirements("linkage", params, (Contact(0.025, 0.017, 0.5),), assembly_mode=mode, grid=5,
                        drive=False)  # eq. (9) is the paper's IOP: f1 = f2 at one contact, nothing of the drive


@settings(max_examples=200)
@given(t=targets, ks=st.floats(0, 0.01))
def test_eq9_corrected_equals_construction_and_makes_forces_equal(t, ks):
    k1, k2, th = t
    a, mode = linkage_a_equals_b(k1, k2, th, L1, C, ks, 0.0, 0.1)
    assume(0.001 < a < 10)
    assert eq9_corrected(k1, k2, th, L1, C, ks, 0.0, 0.1) == pytest.approx(a, rel=1e-9)
    lk = Linkage(a, a, C, math.pi / 2, mode)
    st_ = lk.state(np.array([th]), L1)
    assume(st_.assembles[0])
    T2 = -ks * th
    assert -st_.R[0] == pytest.approx(isotropic_ratio(k1, k2, th, L1, T2, 0.1), rel=1e-8, abs=1e-10)


@settings(max_examples=60, deadline=None)
@given(t=targets)
def test_eq9_against_numerical_solve_of_eq8(t):
    """Solve h/(h+l1) = C (eq. 8) for a = b by bracketing, independently of the construction."""
    k1, k2, th = t
    a, mode = linkage_a_equals_b(k1, k2, th, L1, C)
    assume(0.002 < a < 1)
    assume(closure(th, L1, a, a, C, math.pi / 2, MODES[mode]).disc > 0.01)  # away from a toggle
    target = isotropic_ratio(k1, k2, th, L1, 0.0, 1.0)

    sigma = MODES[mode]

    def resid(x):
        cl = closure(th, L1, x, x, C, math.pi / 2, sigma)
        return np.where(cl.disc > 0, -transmission_ratio(cl, L1) - target, np.nan)

    grid = np.geomspace(0.002, 1.0, 20001)
    with np.errstate(all="ignore"):
        vals = resid(grid)
    roots = []
    for i in np.flatnonzero(np.isfinite(vals[:-1]) & np.isfinite(vals[1:]) & (vals[:-1] * vals[1:] < 0)):
        r = brentq(lambda x: float(resid(x)), grid[i], grid[i + 1], xtol=1e-15)
        if abs(resid(r)) < 1e-9:
            roots.append(r)
    assert any(abs(r - a) < 1e-8 * a for r in roots)


def test_nlp_matches_eq9_for_many_targets_without_rebuilding():
    nlp = ipopt(linkage_req("right"))
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(40):
        k1, k2, th = rng.uniform(0.01, 0.045), rng.uniform(0.008, 0.033), rng.uniform(0.1, 1.4)
        a, mode = linkage_a_equals_b(k1, k2, th, L1, C, 0.0, 0.0, 0.1)
        if mode != "right" or not 0.003 < a < 0.45:
            continue
        r = nlp.solve(data=[k1, k2, th], starts=1)
        assert r.success, (k1, k2, th, r.status)
        assert r.x[0] == pytest.approx(a, rel=1e-8)
        checked += 1
    assert checked >= 15


@given(t=st.tuples(st.floats(0.005, 0.06), st.floats(0.005, 0.04), st.floats(0, 1.5)), ks=st.floats(0, 0.05))
def test_tendon_alpha_makes_forces_equal(t, ks):
    """The α of eq. (6) gives f1 = f2 by an independent solve of Jᵀ f = τ (R = −α, T2 = −ks(θ2 − θ2₀))."""
    k1, k2, th = t
    a = tendon_alpha(k1, k2, th, 0.06, ks, 0.1, 0.5)
    T2 = -ks * (th - 0.1)
    f = np.linalg.solve([[k1, k2 + 0.06 * math.cos(th)], [0.0, k2]], [0.5, a * 0.5 + T2])
    assert f[0] == pytest.approx(f[1], rel=1e-9, abs=1e-9)


def test_tendon_nlp_matches_eq6():
    params = {"proximal_length": Fixed(0.06), "distal_length": Fixed(0.04), "proximal_pulley_radius": Fixed(0.009),
              "pulley_ratio": Free(0.01, 0.99), "spring_stiffness": Fixed(0.01), "spring_neutral_angle": Fixed(0.1),
              "actuation_torque": Fixed(0.5)}
    req = Requirements("tendon", params, (Contact(0.03, 0.02, 0.8),), theta2_limits=(0.0, 1.6), grid=11)
    nlp = ipopt(req)
    for t in [(0.03, 0.02, 0.8), (0.015, 0.035, 1.2), (0.05, 0.01, 0.3)]:
        r = nlp.solve(data=t, starts=1)
        assert r.success
        assert r.x[0] == pytest.approx(tendon_alpha(*t, 0.06, 0.01, 0.1, 0.5), rel=1e-8)
