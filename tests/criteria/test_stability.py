import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth import Design, Finger, Spring, Tendon
from synth.criteria.ejection import tendon_closing_ejection_free
from synth.criteria.stability import (
    CLOSING,
    OPENING,
    OUTSIDE,
    STABLE,
    grasp_state_plane,
    integrate_fate,
    mu_star,
)
from synth.errors import InputError
from tests.conftest import linkage_design, soft_gripper


def test_paper_soft_gripper_values():
    """Paper §4.2: 0.28 for the 2-phalanx Soft Gripper (l1 = l2, r2/r1 = 1/3), 0.45 for r2/r1 = 0.55."""
    assert mu_star(soft_gripper(1 / 3)).mu_star == pytest.approx(0.28, abs=0.01)
    assert mu_star(soft_gripper(0.55)).mu_star == pytest.approx(0.45, abs=0.01)


def test_paper_limits_zero_to_ninety():
    """0 ≤ θ2 ≤ π/2: r2/r1 = 1/3 reaches 1; 0.55 keeps a closing-ejection sliver since e(0) > l2."""
    lim = (0.0, math.pi / 2)
    assert mu_star(soft_gripper(1 / 3, lim)).mu_star == 1.0
    m = mu_star(soft_gripper(0.55, lim))
    assert 0.9 < m.mu_star < 1 and m.closing_ejection == pytest.approx(1 - m.mu_star)
    assert not tendon_closing_ejection_free(1.0, 1.0, 0.55)  # e(0) = 0.55/0.45 l1 > l2


CASES = {
    "soft": soft_gripper(),
    "fig6": Design(Finger(1.0, 2 / 3), Tendon(1.0, 1 / 3)),
    "tendon_spring_limits": Design(Finger(0.05, 0.035, -0.3, 1.9), Tendon(0.01, 0.004), Spring(0.02, 0.2), 0.1),
    "linkage_full": Design(Finger(0.05, 0.035), linkage_design().transmission),
    "linkage_spring": linkage_design(spring=True, limits=(-0.5, 2.5)),
}


@pytest.mark.parametrize("name", CASES)
def test_converges(name):
    """The grid's μ* at the default resolution is within 0.002 of the circle quadrature (another method:
    elliptic integrals over the circles |OP| = d, within 1e-4 of its own converged value), and its
    error shrinks with the resolution."""
    from synth.criteria.stability import mu_star_circles

    d = CASES[name]
    ref = mu_star_circles(d, nodes=32)
    errs = [abs(mu_star(d, n).mu_star - ref) for n in (25, 100, 400)]
    assert errs[1] < 0.002 and errs[2] < 0.001
    assert errs[2] <= errs[0] + 1e-4


@pytest.mark.parametrize("name", CASES)
def test_fates_match_step_by_step_integration(name):
    """Independent check: RK4 integration of every start of a coarse grid reaches the same fate."""
    d = CASES[name]
    p = grasp_state_plane(d, 30)
    starts = [(i, j) for i in range(len(p.theta2)) for j in range(len(p.k2)) if p.fate[i, j] != OUTSIDE]
    rng = np.random.default_rng(0)
    pick = rng.choice(len(starts), size=min(60, len(starts)), replace=False)
    agree = sum(integrate_fate(d, p.k2[starts[s][1]], p.theta2[starts[s][0]]) == p.fate[starts[s]] for s in pick)
    assert agree >= len(pick) - 1


@settings(max_examples=30, deadline=None)
@given(alpha=st.floats(0.05, 0.95), l2=st.floats(0.3, 2.0), s=st.floats(0.01, 10))
def test_mu_star_is_scale_free(alpha, l2, s):
    d = Design(Finger(1.0, l2), Tendon(1.0, alpha))
    assert mu_star(d, 40).mu_star == pytest.approx(mu_star(d.scaled(s), 40).mu_star, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(alpha=st.floats(0.05, 0.95), l2=st.floats(0.3, 2.0), hi=st.floats(0.3, math.pi))
def test_lower_limit_at_zero_prevents_opening_ejection(alpha, l2, hi):
    """Paper §4.2: a limit 0 ≤ θ2 prevents opening-ejection (tendon, no spring, θ2_max ≤ π)."""
    d = Design(Finger(1.0, l2, 0.0, hi), Tendon(1.0, alpha))
    assert mu_star(d, 40).opening_ejection == 0.0


@settings(max_examples=30, deadline=None)
@given(alpha=st.floats(0.05, 0.95), l2=st.floats(0.3, 2.0), hi=st.floats(0.3, math.pi / 2))
def test_closing_ejection_free_design_has_no_closing_part(alpha, l2, hi):
    """l2 > α l1/(1 − α) with 0 ≤ θ2 ≤ θ2_max ≤ π/2: no start ends in closing-ejection, and conversely."""
    d = Design(Finger(1.0, l2, 0.0, hi), Tendon(1.0, alpha))
    free = tendon_closing_ejection_free(1.0, l2, alpha)
    m = mu_star(d, 60)
    if free:
        assert m.closing_ejection == 0.0
    elif alpha * math.cos(0) / (1 - alpha) > l2 * 1.05:
        assert m.closing_ejection > 0.0


def test_plane_marks_outside_and_fates():
    """The grid's fates at its cell centres against RK4 integration of the same starts (integrate_fates,
    which steps the rule instead of finding events); cells next to another fate are left out."""
    from synth.criteria.stability import integrate_fates

    p = grasp_state_plane(soft_gripper(0.55), 40)
    assert set(np.unique(p.fate)) <= {OUTSIDE, STABLE, CLOSING, OPENING}
    assert (p.fate == CLOSING).any() and (p.fate == OPENING).any() and (p.fate == STABLE).any()
    assert p.equilibrium_k2.size > 10
    f = p.fate
    same = np.ones_like(f, bool)  # a cell whose 8 neighbours share its fate
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            same &= np.roll(np.roll(f, di, 0), dj, 1) == f
    same[:, [0, -1]] = False
    i, j = np.nonzero(same & (f != OUTSIDE))
    pick = np.random.default_rng(0).choice(len(i), 60, replace=False)
    K2, TH = np.meshgrid(p.k2, p.theta2)
    ref = integrate_fates(soft_gripper(0.55), K2[i[pick], j[pick]], TH[i[pick], j[pick]])
    assert (ref == f[i[pick], j[pick]]).mean() >= 0.98


def test_spring_without_limits_is_refused():
    d = Design(Finger(1.0, 1.0), Tendon(1.0, 0.3), Spring(0.1))
    with pytest.raises(InputError, match="spring needs joint limits"):
        mu_star(d)


@pytest.mark.parametrize("name", CASES)
def test_circle_quadrature_equals_the_grid(name):
    """μ* by quadrature over the circles |OP| = d against the grid method at 800 cells (error < 1e-3),
    and converged in its own nodes to 1e-4 at the default 8."""
    from synth.criteria.stability import mu_star_circles

    d = CASES[name]
    c8, c64 = mu_star_circles(d, 8), mu_star_circles(d, 64)
    assert abs(c8 - c64) < 1e-4
    assert c64 == pytest.approx(mu_star(d, 800).mu_star, abs=1e-3)


def test_circle_quadrature_batch_keeps_designs_apart():
    """Designs of different kinds, sizes and event counts in one batch: each gets its own μ*, which the grid
    at 400 cells (another method) confirms within 1e-3, and a batch in reverse order gives the same values."""
    from synth.criteria.stability import mu_star_circles_batch

    designs = list(CASES.values())
    designs = designs + [d.scaled(0.3) for d in designs[::-1]]
    batch = np.asarray(mu_star_circles_batch(designs))
    grid = np.array([mu_star(d, 400).mu_star for d in designs])
    assert np.abs(batch - grid).max() < 1e-3
    assert len(set(np.round(batch, 3))) >= 4  # the cases differ: a mix-up would show
    assert np.asarray(mu_star_circles_batch(designs[::-1]))[::-1] == pytest.approx(batch, abs=1e-12)


def test_circle_quadrature_reproduces_the_paper():
    from synth.criteria.stability import mu_star_circles

    assert mu_star_circles(Design(Finger(1.0, 1.0), Tendon(1.0, 1 / 3))) == pytest.approx(0.28, abs=0.01)
    assert mu_star_circles(Design(Finger(1.0, 1.0), Tendon(1.0, 0.55))) == pytest.approx(0.45, abs=0.01)


@settings(max_examples=20, deadline=None)
@given(alpha=st.floats(0.05, 0.95), l2=st.floats(0.3, 2.0))
def test_circle_quadrature_on_random_tendons(alpha, l2):
    from synth.criteria.stability import mu_star_circles

    d = Design(Finger(1.0, l2), Tendon(1.0, alpha))
    assert mu_star_circles(d) == pytest.approx(mu_star(d, 400).mu_star, abs=3e-3)
    assert mu_star_circles(d) == pytest.approx(mu_star_circles(d.scaled(0.05)), abs=1e-9)


def test_circles_split_closing_and_opening_as_the_converged_grid():
    """Fig. 6's finger: the circles' closing- and opening-ejection shares against the grid at 1600 cells.
    They disagreed by 0.003 while d² = l1² − l2², where an exit turns from closing to opening, was not a
    breakpoint of the d quadrature (Gauss-Legendre straddled the jump)."""
    from synth.criteria.stability import mu_star, mu_star_circles_batch
    from synth.files.finger_file import load_analysis
    from tests.test_cli import ROOT

    d = load_analysis(ROOT / "problems/fig5_tendon.toml").design
    c = mu_star_circles_batch([d], parts=True)[0]
    g = mu_star(d, 1600)
    assert c == pytest.approx([g.mu_star, g.closing_ejection, g.opening_ejection, g.never_settles], abs=5e-5)
    assert c.sum() == pytest.approx(1.0, abs=1e-4)


def test_a_curve_that_leaves_through_o1_is_followed_to_it():
    """A full-circle four-bar whose equilibrium curve leaves the phalanx at O1 (k2 = 0): its runs must end at O1
    (d = l1, λ = 0), else the circles just off d = l1, where the quadrature puts most nodes, miss their crossing.
    Circles against the grid at 1600 cells were 5.4e-4 apart before; they now agree to 1.5e-4 in every share."""
    from synth.criteria.stability import _equilibrium_runs, mu_star, mu_star_circles_batch
    from synth.design import Design, Spring
    from synth.finger import Finger
    from synth.transmissions import Linkage

    d = Design(Finger(0.05, 0.06908725825825462), Linkage(0.03108213233275043, 0.05210446042085149,
                                                          0.01512709041935802, 2.5277450112086743, "right"),
               Spring(0, 0), 0.3)
    _, _, runs = _equilibrium_runs(d, 4097)
    assert any(np.isclose(r[0][0], d.l1, rtol=0, atol=1e-15) or np.isclose(r[0][-1], d.l1, rtol=0, atol=1e-15)
               for r in runs)
    c = mu_star_circles_batch([d], parts=True)[0]
    g = mu_star(d, 1600)
    assert c == pytest.approx([g.mu_star, g.closing_ejection, g.opening_ejection, g.never_settles], abs=1.5e-4)
