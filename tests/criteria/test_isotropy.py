import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from synth import Design, Finger, Spring, Tendon
from synth.analysis.isotropy import Box, isotropic_ratio, isotropic_surface, kappa_stats, sensitivity
from tests.conftest import linkage_design


@given(k1=st.floats(0.05, 1), k2=st.floats(0.05, 0.66), th=st.floats(-1.5, 1.5), ks=st.floats(0, 0.5),
       th0=st.floats(-0.5, 0.5))
def test_eq6_gives_equal_forces(k1, k2, th, ks, th0):
    """α = k2/G + ks(θ2 − θ2₀)/Ta (eq. 6, our spring sign) makes f1 = f2."""
    Ta = 1.3
    G = k1 + math.cos(th) + k2
    alpha = k2 / G + ks * (th - th0) / Ta
    assert math.isclose(isotropic_ratio(k1, k2, th, 1.0, -ks * (th - th0), Ta), alpha, rel_tol=1e-12, abs_tol=1e-15)
    if alpha <= 0:
        return
    d = Design(Finger(1.0, 0.66), Tendon(1.0, alpha), Spring(ks, th0), Ta)
    f1, f2 = d.forces(k1, k2, th)
    assert math.isclose(f1, f2, rel_tol=1e-9, abs_tol=1e-9)


def test_isotropic_surface_has_equal_forces(fig5):
    surf = isotropic_surface(fig5, Box.paper(1.0, 2 / 3, 41))
    assert surf.on_phalanx.sum() > 100
    K2, TH = np.meshgrid(surf.k2, surf.theta2)
    f1, f2 = fig5.forces(surf.k1[surf.on_phalanx], K2[surf.on_phalanx], TH[surf.on_phalanx])
    assert np.allclose(f1, f2, rtol=1e-9)


@given(k1=st.floats(0.05, 1), k2=st.floats(0.05, 0.66), th=st.floats(0, 1.5), alpha=st.floats(0.05, 0.9),
       ks=st.floats(0, 0.2))
def test_sensitivity_matches_finite_difference(k1, k2, th, alpha, ks):
    """eq. (13): ∂(f1/f2)/∂α = −k2/(k1 (α + Kθ2)²), our K θ2 = T2/Ta."""
    Ta, eps = 1.0, 1e-6

    def ratio(a):
        f1, f2 = Design(Finger(1.0, 0.66), Tendon(1.0, a), Spring(ks), Ta).forces(k1, k2, th)
        return f1 / f2

    if alpha - ks * th / Ta < 0.05:
        return  # f2 ≈ 0 there
    fd = (ratio(alpha + eps) - ratio(alpha - eps)) / (2 * eps)
    assert math.isclose(sensitivity(k1, k2, -alpha, -ks * th, Ta), fd, rel_tol=1e-5)


def test_kappa_box15_max_is_the_corner(fig5):
    """docs/conventions.md: excluding negative forces, max κ is the corner k1 = l1/4, k2 = 3l2/4, θ2 = π/2,
    where f1/f2 = (2k2 − l1 cos θ2)/k1 = 4 (α = 1/3), so κ = 3 (paper: ≈ 2.99)."""
    s = kappa_stats(fig5, Box.paper(1.0, 2 / 3, 41))
    assert math.isclose(s.max, 3.0, rel_tol=1e-12)
    assert s.min < 0.01
    # independent count of the negative-force fraction: f1 < 0 iff 2 k2 < l1 cos θ2 (α = 1/3)
    k1, k2, th = Box.paper(1.0, 2 / 3, 41).axes()
    m = 2 * k2[None, :] - np.cos(th)[:, None]
    assert (m < -1e-12).mean() <= s.negative_force_fraction <= (m <= 1e-12).mean()  # ties: f1 = 0 to rounding


def test_tolerance_band_by_hand(fig5):
    """f1/f2 = (2 k2 − l1 cos θ2)/k1 for α = 1/3: count the band directly."""
    box = Box.paper(1.0, 2 / 3, 31)
    k1, k2, th = box.axes()
    r = (2 * k2[None, :, None] - np.cos(th)[:, None, None]) / k1[None, None, :]
    tol = 0.0973  # not a grid tie
    assert math.isclose(kappa_stats(fig5, box, tol).tolerance_band_fraction, (np.abs(r - 1) <= tol).mean())


def test_linkage_kappa_against_a_loop_over_the_box():
    """κ statistics of a spring-loaded four-bar over box (15) at 11 points a side, against a plain loop
    that solves Jᵀf = τ at every point with R from h of eq. (4) (tests.test_cli.forces_by_jacobian)."""
    from tests.test_cli import forces_by_jacobian

    d = linkage_design(spring=True)
    box = Box.paper(0.05, 0.035, 11)
    s = kappa_stats(d, box, 0.1)
    ks, neg, band = [], 0, 0
    for k1 in np.linspace(*box.k1, 11):
        for k2 in np.linspace(*box.k2, 11):
            for th in np.linspace(*box.theta2, 11):
                f1, f2 = forces_by_jacobian(d, k1, k2, th)
                if f1 > 0 and f2 > 0:
                    ks.append(abs(f2 - f1) / f2)
                else:
                    neg += 1
                band += f2 > 0 and abs(f1 / f2 - 1) <= 0.1
    assert 0 < neg < 11 ** 3  # the box has both kinds of point, so each statistic is exercised
    assert s.negative_force_fraction == pytest.approx(neg / 11 ** 3, abs=1e-12)
    assert s.tolerance_band_fraction == pytest.approx(band / 11 ** 3, abs=1e-12)
    assert (s.max, s.min, s.mean) == pytest.approx((max(ks), min(ks), np.mean(ks)), rel=1e-9)
