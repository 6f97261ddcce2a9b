"""n-phalanx analysis: n = 2 against the 2-phalanx analysis and the paper's closed forms; the isotropic radii."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth import Design, Finger, Spring, Tendon
from synth.analysis.chain import ChainBox, analyze_chain, box_stats, isotropic_coefficients, isotropic_radii
from synth.analysis.isotropy import Box, kappa_stats
from synth.model.chain import Chain, ChainDesign, ChainSprings, ChainTendon
from synth.model.errors import InputError
from synth.synthesis.solvers.closed_form import tendon_alpha


def test_two_phalanx_box_statistics_equal_the_two_phalanx_analysis():
    """Box (15) at 21 points per axis: κ max/min/mean and the share with a force ≤ 0 equal synth.analysis.isotropy's
    (eq. 14–16) for the same finger."""
    two = Design(Finger(0.06, 0.04), Tendon(0.009, 0.003), Spring(0.004, -0.2), 0.5)
    chain = ChainDesign(Chain((0.06, 0.04)), ChainTendon((0.009, 0.003)), ChainSprings((0.004,), (-0.2,)), 0.5)
    ref = kappa_stats(two, Box.paper(0.06, 0.04, 21))
    got = box_stats(chain, ChainBox.paper(chain.finger, 21))
    assert (got.kappa_max, got.kappa_min, got.kappa_mean) == pytest.approx((ref.max, ref.min, ref.mean), rel=1e-12)
    assert 1 - got.all_positive == pytest.approx(ref.negative_force_fraction, abs=1e-15)


def test_two_phalanx_isotropic_ratio_is_eq6():
    rng = np.random.default_rng(2)
    for _ in range(50):
        l1, l2 = rng.uniform(0.03, 0.08, 2)
        k = np.array([rng.uniform(0.1, 1) * l1, rng.uniform(0.1, 1) * l2])
        th = rng.uniform(0, 1.5)
        ks, t0, Ta = rng.uniform(0, 0.02), rng.uniform(-0.3, 0.3), rng.uniform(0.1, 1)
        c, _ = isotropic_coefficients(Chain((l1, l2)), k, [0.0, th], ChainSprings((ks,), (t0,)), Ta)
        assert c[1] == pytest.approx(tendon_alpha(k[0], k[1], th, l1, ks, t0, Ta), rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 7), seed=st.integers(0, 10_000))
def test_isotropic_radii_give_equal_forces(n, seed):
    """The closed-form radii, solved joint by joint, make every phalanx force equal at their contact (the model's
    forces, by back-substitution), or are refused when some radius would be ≤ 0."""
    rng = np.random.default_rng(seed)
    L = tuple(rng.uniform(0.02, 0.05, n))
    chain = Chain(L)
    k = np.array(L) * rng.uniform(0.2, 0.8, n)
    theta = np.r_[rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.2, n - 1)]
    base = (rng.uniform(0, 0.05), rng.uniform(-0.3, 0.0)) if seed % 2 else (0.0, 0.0)  # a spring at joint 1
    springs = ChainSprings(tuple(rng.uniform(0, 0.01, n - 1)), tuple(rng.uniform(-0.3, 0.0, n - 1)), *base)
    try:
        radii = isotropic_radii(chain, k, theta, 0.01, springs, 0.3)
    except InputError as e:
        assert "<= 0" in str(e)
        return
    f = ChainDesign(chain, ChainTendon(radii), springs, 0.3).contact_forces(k, theta)
    assert f == pytest.approx(np.full(n, f[0]), rel=1e-10)


def test_soft_gripper_isotropic_radii_are_quadratic():
    """At eq. (1)'s configuration the closed-form radii are r_i = r_1 (n − i + 1)²/n²: the quadratic law."""
    for n in (2, 3, 5, 10):
        chain = Chain((0.02,) * n)
        radii = isotropic_radii(chain, np.full(n, 0.01), np.zeros(n), 1.0)
        N = np.arange(n, 0, -1)
        assert radii == pytest.approx(N ** 2 / n ** 2, rel=1e-12)


def test_analysis_reports_each_phalanx_and_what_is_not_covered():
    d = ChainDesign(Chain((0.045, 0.03, 0.022)), ChainTendon((0.01, 0.006, 0.003)), None, 0.3)
    a = analyze_chain(d, [([0.02, 0.015, 0.01], [0.0, 0.5, 0.4]), ([0.01, 0.015, 0.01], [0.0, 1.4, 1.4])])
    js = a.to_dict()
    assert len(js["contacts"][0]["forces"]) == 3 and js["design"]["phalanges"] == 3
    assert any("mu*" in s for s in js["not_covered"])
    c0 = a.contacts[0]
    assert c0.isotropy_error == pytest.approx(max(c0.forces) - min(c0.forces))
    assert sum(js["box"]["first_to_lose"]) == pytest.approx(1 - js["box"]["all_positive"])
    r = js["contacts"][0]["isotropic_pulley_radii"]
    f = ChainDesign(d.finger, ChainTendon(tuple(r)), None, 0.3).contact_forces(c0.k, c0.theta)
    assert np.ptp(f) < 1e-9 * f[0]
    # sensitivity: ∂f/∂c_j by finite differences of the radii (c_j = r_j / r_1)
    h = 1e-7
    for j in (1, 2):
        rr = list(d.transmission.radii)
        rr[j] += h * rr[0]
        fd = (ChainDesign(d.finger, ChainTendon(tuple(rr)), None, 0.3).contact_forces(c0.k, c0.theta) - np.array(c0.forces)) / h
        assert fd == pytest.approx([row[j - 1] for row in c0.sensitivity], rel=1e-5, abs=1e-6)
    assert math.isfinite(js["box"]["kappa_mean"])


def test_distal_pair_statics_are_eq2_of_the_pair():
    """With phalanges 1..n−2 anywhere, the chain's forces on the last two phalanges equal eq. (2) of the pair's
    2-phalanx design (l_{n−1}, l_n, r_{n−1}, r_n, Ta' = Ta r_{n−1}/r_1) at every (k, θ): the reduction is exact."""
    from synth.analysis.chain import distal_pair_design

    rng = np.random.default_rng(5)
    for n in (3, 4, 5):
        L = tuple(rng.uniform(0.02, 0.05, n))
        radii = tuple(rng.uniform(0.002, 0.015, n))
        ks = (0.0,) * (n - 2) + (0.003,)
        d = ChainDesign(Chain(L), ChainTendon(radii), ChainSprings(ks[: n - 1], tuple(rng.uniform(-0.2, 0.2, n - 1))),
                        0.4)
        pair, why = distal_pair_design(d)
        assert pair is not None, why
        for _ in range(20):
            k = np.array(L) * rng.uniform(0.1, 1.0, n)
            th = np.r_[0.0, rng.uniform(-0.5, 1.5, n - 1)]
            f = d.contact_forces(k, th)
            f1, f2 = pair.forces(k[-2], k[-1], th[-1])
            assert f[-2:] == pytest.approx([float(f1), float(f2)], rel=1e-12, abs=1e-12)


def test_distal_pair_ejection_rules_from_the_chains_own_forces():
    """The distal pair's equilibrium curve: at each θ_n, the k_n where the chain's f_{n−1} = 0, found with brentq on
    the chain's forces (no 2-phalanx code), peaks at the reported max e; closing-ejection is free iff that peak is
    below l_n, and opening-ejection is prevented iff joint n's limit starts at ≥ 0."""
    from scipy.optimize import brentq

    from synth.analysis.chain import distal_pair

    for r, lim, free in (((0.012, 0.006, 0.002), ((0.0, 1.5), (0.0, 1.5)), True),
                         ((0.012, 0.008, 0.006), ((0.0, 1.5), (-0.3, 1.5)), False)):
        d = ChainDesign(Chain((0.045, 0.03, 0.022), lim), ChainTendon(r), None, 0.3)
        pair, why = distal_pair(d)
        assert pair is not None, why
        peak = 0.0
        for t in np.linspace(lim[1][0], lim[1][1], 301):
            def f_prox(kn, t=t, d=d):
                return d.contact_forces(np.array([0.02, 0.015, kn]), np.array([0.0, 0.4, t]))[1]
            if f_prox(1e-6) * f_prox(1.0) < 0:
                peak = max(peak, brentq(f_prox, 1e-6, 1.0, xtol=1e-12))
        out = pair.to_dict()
        assert out["equilibrium_curve_max"] == pytest.approx(peak, rel=1e-4)
        assert out["closing_ejection_free"] is free is (peak < 0.022)
        assert out["opening_ejection_prevented_by_limit"] is (lim[1][0] >= 0)


def test_distal_pair_is_refused_where_it_is_not_defined():
    from synth.analysis.chain import distal_pair_design

    spring2 = ChainDesign(Chain((0.04, 0.03, 0.02)), ChainTendon((0.01, 0.005, 0.002)),
                          ChainSprings((0.001, 0.0), (0.0, 0.0)), 0.3)
    assert distal_pair_design(spring2)[0] is None and "joint 2" in distal_pair_design(spring2)[1]
    two = ChainDesign(Chain((0.04, 0.03)), ChainTendon((0.01, 0.005)), None, 0.3)
    assert distal_pair_design(two)[0] is None


def test_plots_draw_each_contact_and_the_box(capsys, tmp_path):
    from tests.test_cli import ROOT, run

    rc, out, err = run(capsys, "analyze", ROOT / "problems/three_phalanx_linkage.toml", "--plot", tmp_path, "--json")
    assert rc == 0, err
    import json

    paths = json.loads(out)["plots"]
    assert [p.rsplit("/", 1)[1] for p in paths] == ["chain_contacts.png", "chain_box.png"]
    for p in paths:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_cascade_box_keeps_the_points_where_every_stage_closes():
    """A stage that closes on part of box (15) only: the statistics cover those points, and say what share they are
    (counted here by checking each point's loops one by one)."""
    from synth.model.chain import ChainLinkage
    from synth.model.transmissions import Linkage

    d = ChainDesign(Chain((0.05, 0.035, 0.025)), ChainLinkage((Linkage(0.031, 0.09, 0.013, math.radians(98), "right"),
                                                               Linkage(0.034, 0.024, 0.007, math.radians(101), "right"))),
                    None, 0.3)
    box = ChainBox.paper(d.finger, 5)
    b = box_stats(d, box)
    k, th = box.grid()
    n_ok = 0
    for t in th:
        try:
            d.transmission.coefficients(d.finger, t)
            n_ok += 1
        except InputError:
            pass
    assert 0 < n_ok < len(th) and b.closes == pytest.approx(n_ok / len(th)) and b.points == n_ok
