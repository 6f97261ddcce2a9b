"""The analysis of n phalanges: n = 2 against eq. (2) and the paper's closed forms, a 2-phalanx finger written with
lists against the same finger written with the paper's names, the isotropic radii, the distal pair, a sampled box."""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth import Design, Finger, Spring, Tendon
from synth.analysis import isotropy
from synth.analysis.analysis import analyze, stability, stability_design
from synth.analysis.isotropy import Box, box_stats, isotropic_coefficients, isotropic_radii, kappa_stats
from synth.model.errors import InputError
from synth.model.finger import Contact
from synth.model.transmissions import FourBar, Linkage
from synth.synthesis.solvers.closed_form import tendon_alpha
from tests.test_cli import ROOT, run


def tendon(lengths, radii, stiffness=None, neutral=None, torque=0.3, **kw):
    n = len(lengths)
    sp = Spring(stiffness=stiffness or (0.0,) * (n - 1), neutral_angle=neutral or (0.0,) * (n - 1), **kw)
    return Design(Finger(lengths=lengths), Tendon(radii=radii), sp, torque)


def test_two_phalanx_box_statistics_equal_the_two_phalanx_analysis():
    """Box (15) at 21 points per axis: κ max/min/mean and the share with a force ≤ 0 of a 2-phalanx finger built
    from lists equal those of the paper's constructors (eq. 14–16)."""
    two = Design(Finger(0.06, 0.04), Tendon(0.009, 0.003), Spring(0.004, -0.2), 0.5)
    listed = tendon((0.06, 0.04), (0.009, 0.003), (0.004,), (-0.2,), 0.5)
    ref = kappa_stats(two, Box.paper(0.06, 0.04, 21))
    got = box_stats(listed, Box.paper(listed.finger, None, 21))
    assert (got.kappa_max, got.kappa_min, got.kappa_mean) == pytest.approx((ref.max, ref.min, ref.mean), rel=1e-12)
    assert got.negative_force_fraction == pytest.approx(ref.negative_force_fraction, abs=1e-15)


@settings(max_examples=60, deadline=None)
@given(k1=st.floats(0.002, 0.06), k2=st.floats(0.002, 0.04), th=st.floats(-2.5, 2.5), R=st.floats(-2, 1),
       ks=st.floats(0, 0.05), t0=st.floats(-0.5, 0.5), Ta=st.floats(0.05, 2))
def test_eq2_as_printed_is_the_oracle_of_the_statics(k1, k2, th, R, ks, t0, Ta):
    """The paper's eq. (2), written out here as printed (with T2 the spring torque): the model's back-substitution
    f = J⁻ᵀ τ gives the same forces at n = 2."""
    from synth.model.statics import pair_forces

    l1 = 0.06
    T2 = -ks * (th - t0)
    c = math.cos(th)
    f1 = (k2 * (1 + R) + R * l1 * c) / (k1 * k2) * Ta - (k2 + l1 * c) / (k1 * k2) * T2
    f2 = -R / k2 * Ta + T2 / k2
    scale = (abs(Ta) + abs(T2)) * (1 / k1 + 1 / k2) * (1 + l1 / k1)
    assert pair_forces(k1, k2, th, l1, R, T2, Ta) == pytest.approx((f1, f2), abs=1e-12 * scale)


def test_a_pair_written_with_lists_gets_the_same_json(tmp_path, capsys):
    """n = 2 written either way gives the same analysis JSON: μ*, the ejection rules and eq. (2)'s forces."""
    paper = ROOT / "problems/fig5_tendon.toml"
    listed = tmp_path / "fig5_lists.toml"
    listed.write_text('''[finger]
lengths = ["60 mm", "40 mm"]

[transmission]
type = "tendon"
pulley_radii = ["9 mm", "3 mm"]

[actuation]
torque = "0.5 N*m"

[[contacts]]
k = ["30 mm", "20 mm"]
theta = ["45 deg"]

[[contacts]]
k = ["15 mm", "30 mm"]
theta = ["90 deg"]
''')
    rc1, a, _ = run(capsys, "analyze", paper, "--json")
    rc2, b, err = run(capsys, "analyze", listed, "--json")
    assert rc1 == rc2 == 0, err
    ja, jb = json.loads(a), json.loads(b)
    assert ja == jb and "mu_star" in jb and jb["contacts"][1]["f1"] > 0


def test_two_phalanx_isotropic_ratio_is_eq6():
    rng = np.random.default_rng(2)
    for _ in range(50):
        l1, l2 = rng.uniform(0.03, 0.08, 2)
        k = np.array([rng.uniform(0.1, 1) * l1, rng.uniform(0.1, 1) * l2])
        th = rng.uniform(0, 1.5)
        ks, t0, Ta = rng.uniform(0, 0.02), rng.uniform(-0.3, 0.3), rng.uniform(0.1, 1)
        c, _ = isotropic_coefficients(Finger(lengths=(l1, l2)), k, [0.0, th],
                                      Spring(stiffness=(ks,), neutral_angle=(t0,)), Ta)
        assert c[1] == pytest.approx(tendon_alpha(k[0], k[1], th, l1, ks, t0, Ta), rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 7), seed=st.integers(0, 10_000))
def test_isotropic_radii_give_equal_forces(n, seed):
    """The closed-form radii, solved joint by joint, make every phalanx force equal at their contact (the model's
    forces, by back-substitution), or are refused when some radius would be ≤ 0."""
    rng = np.random.default_rng(seed)
    L = tuple(rng.uniform(0.02, 0.05, n))
    finger = Finger(lengths=L)
    k = np.array(L) * rng.uniform(0.2, 0.8, n)
    theta = np.r_[rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.2, n - 1)]
    base = (rng.uniform(0, 0.05), rng.uniform(-0.3, 0.0)) if seed % 2 else (0.0, 0.0)  # a spring at joint 1
    spring = Spring(stiffness=tuple(rng.uniform(0, 0.01, n - 1)), neutral_angle=tuple(rng.uniform(-0.3, 0.0, n - 1)),
                    base_stiffness=base[0], base_neutral_angle=base[1])
    try:
        radii = isotropic_radii(finger, k, theta, 0.01, spring, 0.3)
    except InputError as e:
        assert "<= 0" in str(e)
        return
    f = Design(finger, Tendon(radii=radii), spring, 0.3).contact_forces(k, theta)
    assert f == pytest.approx(np.full(n, f[0]), rel=1e-10)


def test_soft_gripper_isotropic_radii_are_quadratic():
    """At eq. (1)'s configuration the closed-form radii are r_i = r_1 (n − i + 1)²/n²: the quadratic law."""
    for n in (2, 3, 5, 10):
        radii = isotropic_radii(Finger(lengths=(0.02,) * n), np.full(n, 0.01), np.zeros(n), 1.0)
        N = np.arange(n, 0, -1)
        assert radii == pytest.approx(N ** 2 / n ** 2, rel=1e-12)


def test_analysis_reports_each_phalanx_and_what_is_not_covered():
    d = tendon((0.045, 0.03, 0.022), (0.01, 0.006, 0.003))
    a = analyze(d, [Contact(k=(0.02, 0.015, 0.01), theta=(0.0, 0.5, 0.4)),
                    Contact(k=(0.01, 0.015, 0.01), theta=(0.0, 1.4, 1.4))], Box.paper(d.finger))
    js = a.to_dict()
    assert len(js["contacts"][0]["forces"]) == 3 and js["design"]["phalanges"] == 3
    assert any("mu*" in s for s in js["not_covered"])
    c0 = a.contacts[0]
    assert c0.isotropy_error == pytest.approx(max(c0.forces) - min(c0.forces))
    assert sum(js["box"]["first_to_lose"]) == pytest.approx(1 - js["box"]["all_positive"])
    r = js["contacts"][0]["isotropic_pulley_radii"]
    f = Design(d.finger, Tendon(radii=r), d.spring, 0.3).contact_forces(c0.k, c0.theta)
    assert np.ptp(f) < 1e-9 * f[0]
    # sensitivity: ∂f/∂c_j by finite differences of the radii (c_j = r_j / r_1)
    h = 1e-7
    for j in (1, 2):
        rr = list(d.transmission.radii)
        rr[j] += h * rr[0]
        fd = (Design(d.finger, Tendon(radii=rr), d.spring, 0.3).contact_forces(c0.k, c0.theta) - np.array(c0.forces)) / h
        assert fd == pytest.approx([row[j - 1] for row in c0.force_sensitivity], rel=1e-5, abs=1e-6)
    assert math.isfinite(js["box"]["kappa_mean"])


def test_distal_pair_statics_are_eq2_of_the_pair():
    """With phalanges 1..n−2 anywhere, the chain's forces on the last two phalanges equal eq. (2) of the pair's
    2-phalanx design (l_{n−1}, l_n, r_{n−1}, r_n, Ta' = Ta r_{n−1}/r_1) at every (k, θ): the reduction is exact."""
    rng = np.random.default_rng(5)
    for n in (3, 4, 5):
        L = tuple(rng.uniform(0.02, 0.05, n))
        radii = tuple(rng.uniform(0.002, 0.015, n))
        ks = (0.0,) * (n - 2) + (0.003,)
        d = tendon(L, radii, ks[: n - 1], tuple(rng.uniform(-0.2, 0.2, n - 1)), 0.4)
        pair, why = stability_design(d)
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

    for r, lim, free in (((0.012, 0.006, 0.002), ((0.0, 1.5), (0.0, 1.5)), True),
                         ((0.012, 0.008, 0.006), ((0.0, 1.5), (-0.3, 1.5)), False)):
        d = Design(Finger(lengths=(0.045, 0.03, 0.022), limits=lim), Tendon(radii=r), Spring(), 0.3)
        pair, why = stability(d, plane=False)
        assert pair is not None, why
        peak = 0.0
        for t in np.linspace(lim[1][0], lim[1][1], 301):
            def f_prox(kn, t=t, d=d):
                return d.contact_forces(np.array([0.02, 0.015, kn]), np.array([0.0, 0.4, t]))[1]
            if f_prox(1e-6) * f_prox(1.0) < 0:
                peak = max(peak, brentq(f_prox, 1e-6, 1.0, xtol=1e-12))
        out = pair.pair_dict()
        assert out["equilibrium_curve_max"] == pytest.approx(peak, rel=1e-4)
        assert out["closing_ejection_free"] is free is (peak < 0.022)
        assert out["opening_ejection_prevented_by_limit"] is (lim[1][0] >= 0)


def test_distal_pair_is_refused_where_it_is_not_defined():
    spring2 = tendon((0.04, 0.03, 0.02), (0.01, 0.005, 0.002), (0.001, 0.0), (0.0, 0.0))
    assert stability_design(spring2)[0] is None and "joint 2" in stability_design(spring2)[1]
    cascade = Design(Finger(lengths=(0.05, 0.035, 0.025)),
                     Linkage(stages=(FourBar(0.03, 0.05, 0.012, math.radians(120), "right"),
                                     FourBar(0.02, 0.035, 0.008, math.radians(120), "right"))), Spring(), 0.3)
    assert stability_design(cascade)[0] is None and "cascade" in stability_design(cascade)[1]
    two = tendon((0.04, 0.03), (0.01, 0.005))
    assert stability_design(two)[0] is two  # the finger itself


def test_plots_draw_each_contact_and_the_box(capsys, tmp_path):
    rc, out, err = run(capsys, "analyze", ROOT / "problems/three_phalanx_linkage.toml", "--plot", tmp_path, "--json")
    assert rc == 0, err
    paths = json.loads(out)["plots"]
    assert [p.rsplit("/", 1)[1] for p in paths] == ["phalanges_contacts.png", "phalanges_box.png"]
    for p in paths:
        with open(p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_cascade_box_keeps_the_points_where_every_stage_closes(monkeypatch):
    """A stage that closes on part of box (15) only: the statistics cover those points, and say what share they are
    (counted here by checking each point's loops one by one)."""
    import itertools

    d = Design(Finger(lengths=(0.05, 0.035, 0.025)),
               Linkage(stages=(FourBar(0.031, 0.09, 0.013, math.radians(98), "right"),
                               FourBar(0.034, 0.024, 0.007, math.radians(101), "right"))), Spring(), 0.3)
    box = Box.paper(d.finger, None, 5)
    b = box_stats(d, box)
    th_axes = [np.linspace(lo, hi, 5) for lo, hi in box.theta]
    n_ok = total = 0
    for th in itertools.product(*th_axes):
        total += 1
        try:
            d.transmission.coefficients(d.finger, np.r_[0.0, th])
            n_ok += 1
        except InputError:
            pass
    assert 0 < n_ok < total and b.closes == pytest.approx(n_ok / total)
    assert b.situations == n_ok * 5 ** 3  # every k point at each θ that closes


@pytest.mark.slow  # 5 s
def test_a_large_box_is_sampled_and_its_shares_hold_an_independent_estimate():
    """Box (15) of a 10-phalanx tendon finger has 7^19 grid points: it is sampled (scrambled Sobol, fixed seed), and
    each share's 95 % interval holds the share estimated from 10^6 independent uniform points."""
    n = 10
    d = tendon((0.03,) * n, tuple(0.012 * (1 - 0.08 * i) for i in range(n)), torque=0.5)
    box = Box.paper(d.finger)
    assert box.situations == 7 ** 19
    b = box_stats(d, box)
    assert b.method == "sobol" and b.situations == isotropy.SOBOL_SAMPLES and b.ci95 is not None
    rng = np.random.default_rng(7)
    m = 1_000_000
    k = [rng.uniform(lo, hi, m) for lo, hi in box.k]
    th = [np.zeros(m)] + [rng.uniform(lo, hi, m) for lo, hi in box.theta]
    f = np.stack(d.contact_forces(np.stack(k, -1), np.stack(th, -1)).T)
    pos = (f > 0).all(axis=0).mean()
    lo, hi = b.ci95["all_positive"]
    assert lo <= pos <= hi and hi - lo < 0.01
    for i in range(n):
        lo, hi = b.ci95[f"loses_contact[{i}]"]
        assert lo - 1e-3 <= (f[i] <= 0).mean() <= hi + 1e-3
