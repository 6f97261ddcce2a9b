import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth import Design, Finger, Linkage, Spring, Tendon
from synth.analysis.ejection import tendon_closing_ejection_free
from synth.analysis.stability import CLOSING, OPENING, OUTSIDE, STABLE, grasp_state_plane, integrate_fate, mu_star
from synth.model.errors import InputError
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
    from synth.analysis.stability import mu_star_circles

    d = CASES[name]
    ref = mu_star_circles(d, nodes=32)
    errs = [abs(mu_star(d, n).mu_star - ref) for n in (25, 100, 400)]
    assert errs[1] < 0.002 and errs[2] < 0.001
    assert errs[2] <= errs[0] + 1e-4


@pytest.mark.parametrize("name", [pytest.param(c, marks=pytest.mark.slow) if c in ("soft", "linkage_full") else c
                                  for c in CASES])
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
    from synth.analysis.stability import integrate_fates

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
    and converged in its own nodes to 5e-5 at the default."""
    from synth.analysis.stability import mu_star_circles

    d = CASES[name]
    c8, c64 = mu_star_circles(d), mu_star_circles(d, 64)
    assert abs(c8 - c64) < 5e-5
    assert c64 == pytest.approx(mu_star(d, 800).mu_star, abs=1e-3)


def test_circle_quadrature_batch_keeps_designs_apart():
    """Designs of different kinds, sizes and event counts in one batch: each gets its own μ*, which the grid
    at 400 cells (another method) confirms within 1e-3, and a batch in reverse order gives the same values."""
    from synth.analysis.stability import mu_star_circles_batch

    designs = list(CASES.values())
    designs = designs + [d.scaled(0.3) for d in designs[::-1]]
    batch = np.asarray(mu_star_circles_batch(designs))
    grid = np.array([mu_star(d, 400).mu_star for d in designs])
    assert np.abs(batch - grid).max() < 1e-3
    assert len(set(np.round(batch, 3))) >= 4  # the cases differ: a mix-up would show
    assert np.asarray(mu_star_circles_batch(designs[::-1]))[::-1] == pytest.approx(batch, abs=1e-12)


def test_circle_quadrature_reproduces_the_paper():
    from synth.analysis.stability import mu_star_circles

    assert mu_star_circles(Design(Finger(1.0, 1.0), Tendon(1.0, 1 / 3))) == pytest.approx(0.28, abs=0.01)
    assert mu_star_circles(Design(Finger(1.0, 1.0), Tendon(1.0, 0.55))) == pytest.approx(0.45, abs=0.01)


@settings(max_examples=20, deadline=None)
@given(alpha=st.floats(0.05, 0.95), l2=st.floats(0.3, 2.0))
def test_circle_quadrature_on_random_tendons(alpha, l2):
    from synth.analysis.stability import mu_star_circles

    d = Design(Finger(1.0, l2), Tendon(1.0, alpha))
    assert mu_star_circles(d) == pytest.approx(mu_star(d, 400).mu_star, abs=3e-3)
    assert mu_star_circles(d) == pytest.approx(mu_star_circles(d.scaled(0.05)), abs=1e-9)


@pytest.mark.slow  # > 3 s; .ci/run runs it with -m slow
def test_circles_split_closing_and_opening_as_the_converged_grid():
    """Fig. 6's finger: the circles' closing- and opening-ejection shares against the grid at 1600 cells.
    They disagreed by 0.003 while d² = l1² − l2², where an exit turns from closing to opening, was not a
    breakpoint of the d quadrature (Gauss-Legendre straddled the jump)."""
    from synth.analysis.stability import mu_star, mu_star_circles_batch
    from synth.files.finger_file import load_analysis
    from tests.test_cli import ROOT

    d = load_analysis(ROOT / "problems/fig5_tendon.toml").design
    c = mu_star_circles_batch([d], parts=True)[0]
    g = mu_star(d, 1600)
    assert c == pytest.approx([g.mu_star, g.closing_ejection, g.opening_ejection, g.never_settles], abs=5e-5)
    assert c.sum() == pytest.approx(1.0, abs=1e-4)


@pytest.mark.slow  # > 3 s; .ci/run runs it with -m slow
def test_a_curve_that_leaves_through_o1_is_followed_to_it():
    """A full-circle four-bar whose equilibrium curve leaves the phalanx at O1 (k2 = 0): its runs must end at O1
    (d = l1, λ = 0), else the circles just off d = l1, where the quadrature puts most nodes, miss their crossing.
    Circles against the grid at 1600 cells were 5.4e-4 apart before; they now agree to 1.5e-4 in every share."""
    from synth.analysis.stability import _equilibrium_runs, mu_star, mu_star_circles_batch
    from synth.model.design import Design, Spring
    from synth.model.finger import Finger
    from synth.model.transmissions import Linkage

    d = Design(Finger(0.05, 0.06908725825825462), Linkage(0.03108213233275043, 0.05210446042085149,
                                                          0.01512709041935802, 2.5277450112086743, "right"),
               Spring(0, 0), 0.3)
    _, _, runs = _equilibrium_runs(d, 4097)
    assert any(np.isclose(r[0][0], d.l1, rtol=0, atol=1e-15) or np.isclose(r[0][-1], d.l1, rtol=0, atol=1e-15)
               for r in runs)
    c = mu_star_circles_batch([d], parts=True)[0]
    g = mu_star(d, 1600)
    assert c == pytest.approx([g.mu_star, g.closing_ejection, g.opening_ejection, g.never_settles], abs=1.5e-4)


def _shares(designs, nodes, round_):
    """The shares by the closed-form path (round_: tendons without spring only) or the tabulated one (any design)."""
    from synth.analysis.stability import _tabulated_shares, mu_star_circles_batch

    return mu_star_circles_batch(designs, nodes, parts=True) if round_ else _tabulated_shares(designs, nodes)


def _converged_shares(designs, round_):
    """The circles' shares with 24 nodes and 12 grading levels: converged to ~1e-6."""
    from synth.analysis import stability as S

    saved = S.GRADING, S._GRADED
    S.GRADING = 12
    S._GRADED = 1 + np.array([s * 4.0 ** -k for k in range(1, 13) for s in (-1, 1)])
    try:
        return _shares(designs, 24, round_)
    finally:
        S.GRADING, S._GRADED = saved


def _random_designs(seed, n, tendon_only=False):
    from synth.model.errors import SynthError

    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        lim = rng.random() < 0.5
        lo = rng.uniform(-1.0, 0.8)
        f = Finger(1.0, rng.uniform(0.4, 1.5), *((lo, lo + rng.uniform(0.5, 2.5)) if lim else ()))
        try:
            tr = Tendon(1.0, rng.uniform(0.05, 1.6)) if tendon_only or rng.random() < 0.5 else Linkage(
                rng.uniform(0.3, 0.9), rng.uniform(0.5, 1.2), rng.uniform(0.1, 0.3), np.radians(rng.uniform(90, 170)),
                "right")
            sp = Spring(rng.uniform(0, 0.3), rng.uniform(-0.5, 0.5)) if lim and not tendon_only and rng.random() < 0.7 \
                else Spring()
            out.append(Design(f, tr, sp, 1.0))
        except SynthError:
            pass
    return out


@pytest.mark.parametrize("round_", [True, False])
def test_default_quadrature_is_converged(round_):
    """Every share at the default nodes and grading is within 5e-5 (closed-form path: tendons without spring) or
    1e-4 (tabulated path: four-bars, springs, limits; 7.4e-5 seen) of the quadrature at 24 nodes and 12 levels,
    on 40 random designs each. The tabulated curve is piecewise linear in d, so it converges more slowly."""
    from synth.analysis.stability import _curve_is_round

    designs = [d for d in _random_designs(3, 80, tendon_only=round_) if _curve_is_round(d) == round_][:40]
    assert len(designs) == 40
    assert np.abs(_shares(designs, 6, round_) - _converged_shares(designs, round_)).max() < (5e-5 if round_ else 1e-4)


def test_closed_form_curve_equals_the_tabulated_curve():
    """A tendon without spring has a round equilibrium curve, whose crossings are closed-form; the same designs
    through the tabulated curve (np.interp of 4097 samples, the path of four-bars and springs) agree to 2e-4 in
    every share where the curve is not a sliver (α ≤ 0.95)."""
    from synth.analysis.stability import _curve_is_round, mu_star_circles_batch, mu_star_round

    designs = [d for d in _random_designs(5, 60, tendon_only=True) if d.transmission.alpha <= 0.95]
    assert all(_curve_is_round(d) for d in designs)
    fast = mu_star_circles_batch(designs, parts=True)
    lim = [(d.finger.theta2_min, d.finger.theta2_max) if d.finger.limited else (np.nan, np.nan) for d in designs]
    assert mu_star_round([d.l1 for d in designs], [d.l2 for d in designs], [d.transmission.alpha for d in designs],
                         lim, parts=True) == pytest.approx(fast, abs=1e-15)
    assert np.abs(fast - _shares(designs, 6, False)).max() < 2e-4


def test_a_sliver_of_a_curve_is_followed_to_the_tip():
    """α = 0.9955: e(θ2) = 221 l1 cos θ2 lies on the phalanx only within 0.0035 rad of ±π/2, 4 samples of 4097.
    Each run starts at O1 on a sample and must still end on the exit circle (d = √(l1² + l2²)); before, the
    duplicated O1 end made the run 'non-monotone' and both ends were dropped (μ* 0.2375 against 0.290). Checked
    against RK4 on 3000 random starts (an independent integrator, ±0.008 at 1σ)."""
    from synth.analysis.stability import _equilibrium_runs, classify, integrate_fates, mu_star_circles_batch

    d = Design(Finger(0.06475585435021888, 0.05035107000913171), Tendon(0.01974082388501596, 0.019652978553974684))
    _, _, runs = _equilibrium_runs(d, 4097)
    assert len(runs) == 2
    for d_run, _ in runs:
        assert d_run[0] == pytest.approx(d.l1) and d_run[-1] == pytest.approx(np.hypot(d.l1, d.l2), rel=3e-3)
    rng = np.random.default_rng(0)
    k2, th = rng.uniform(0, d.l2, 3000), rng.uniform(-np.pi, np.pi, 3000)
    rk4 = np.mean(integrate_fates(d, k2, th, 1e-3) == STABLE)
    closed = mu_star_circles_batch([d])[0]
    assert closed == pytest.approx(rk4, abs=0.025)
    assert np.mean(classify(d, k2, th) == STABLE) == pytest.approx(rk4, abs=0.01)


def _stored_designs():
    """tests/data/mu_star_463bf33.json: 160 random designs of every kind (`_random_designs` seeds 21 and 22) and their
    shares by `mu_star_shares` of commit 463bf33, before one design got a path of its own (issue 33 item 4)."""
    import json
    import pathlib

    data = json.loads((pathlib.Path(__file__).parents[1] / "data/mu_star_463bf33.json").read_text())
    for row in data["designs"]:
        f = Finger(row["l1"], row["l2"], *(row["limits"] or ()))
        tr = Tendon(*row["tendon"]) if "tendon" in row else Linkage(*row["linkage"])
        yield Design(f, tr, Spring(*row["spring"]), row["torque"]), row["shares"]


def test_one_design_keeps_the_shares_of_463bf33():
    """Every share of one design within 1e-4 of the code before (issue 33: μ* unchanged to 1e-4) on 160 designs:
    tendons on the full circle and within limits, with a spring and without, four-bars on the full circle, on their
    assemblable arcs, within limits and with a spring."""
    from synth.analysis.stability import mu_star_shares

    rows = list(_stored_designs())
    kinds = {(d.transmission.kind, d.finger.limited, d.spring.ks > 0) for d, _ in rows}
    assert len(rows) == 160 and len(kinds) == 6
    diff = np.array([np.abs(np.array(list(mu_star_shares(d).parts.values())) - old) for d, old in rows])
    assert diff.max() < 1e-4


def test_one_design_path_equals_the_batch():
    """One design's flat arcs (`_flat_shares`, what `mu_star_circles` and `mu_star_shares` use) on its own circles
    (`_circles`) against the batch (the curves tabulated together from the designs' parameters, `mu_star_tabulated`,
    and padded circles, `_fates`): two bookkeepings of the same events, which a wrong arc, fate or measure would set
    apart; on 80 random designs of every kind."""
    from synth.analysis.stability import _shares, mu_star_circles_batch

    designs = _random_designs(7, 60) + _random_designs(8, 20, tendon_only=True)
    one = np.array([_shares(d, 6) for d in designs])
    assert np.abs(one - mu_star_circles_batch(designs, parts=True)).max() < 1e-12
    assert len(set(np.round(one[:, 0], 3))) > 40  # the designs differ


def test_grid_cos_sin_are_those_of_linspace():
    """The tabulated curve's cos θ2 and sin θ2 from two short tables (`_cos_sin_linspace`) against numpy's, to a few ulp."""
    from synth.analysis.stability import _cos_sin_linspace

    for lo, hi, m in ((-math.pi, math.pi, 4097), (-0.3, 1.9, 2049), (0.1, 0.2, 7)):
        c, s = _cos_sin_linspace(lo, hi, m)
        th = np.linspace(lo, hi, m)
        assert np.abs(c - np.cos(th)).max() < 2e-15 and np.abs(s - np.sin(th)).max() < 2e-15  # 1.1e-15 seen
