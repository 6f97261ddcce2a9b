"""`synth pareto`: the ε-constraint front against a dense grid of closed forms, and its parts."""
import json
import math

import numpy as np
import pytest

from synth.files.requirements_file import load_requirements
from synth.synthesis.blocks import TIP_MARGIN
from synth.synthesis.pareto import front, hypervolume, non_dominated
from tests.test_cli import ROOT, run

PARETO = ROOT / "problems/pareto_tendon.toml"


def grid_objectives(n=600, min_force=False):
    """Isotropy error and l1 + l2 (and, if asked, minus the smallest force) of
    problems/pareto_tendon.toml on a dense (r2/r1, l2) grid, by hand: tendon, no spring: f2 = α Ta/k2,
    f1 = (Ta − (k2 + l1 cos θ2) f2)/k1; feasible iff f1, f2 > 0 at both targets and free of
    closing-ejection on 0..90 deg, l2 (1 − α) ≥ α l1 cos θ2, i.e. at θ2 = 0."""
    l1, Ta = 0.06, 0.5
    A, L2 = np.meshgrid(np.linspace(0.3, 0.9, n), np.linspace(0.025, 0.1, n))
    iso, low = np.zeros_like(A), np.full_like(A, np.inf)
    ok = L2 * (1 - A) >= A * l1
    for k1, k2, th in ((0.01, 0.025, math.radians(80)), (0.02, 0.02, math.radians(60))):
        f2 = A * Ta / k2
        f1 = (Ta - (k2 + l1 * math.cos(th)) * f2) / k1
        ok &= (f1 > 0) & (f2 > 0)
        iso, low = np.maximum(iso, np.abs(f1 - f2)), np.minimum(low, np.minimum(f1, f2))
    cols = [iso[ok], (l1 + L2)[ok]] + ([-low[ok]] if min_force else [])
    return np.stack(cols, axis=1)


def front2d(G):
    """The non-dominated rows of a 2-column array (both minimised): sort, then a running minimum."""
    G = G[np.lexsort((G[:, 1], G[:, 0]))]
    run = np.minimum.accumulate(G[:, 1])
    keep = np.r_[True, G[1:, 1] < run[:-1]]
    return G[keep]


def dominated(F) -> np.ndarray:
    """Brute force: row i is dominated if another row is no worse everywhere and better somewhere."""
    le = np.all(F[None, :, :] <= F[:, None, :], axis=2) & np.any(F[None, :, :] < F[:, None, :], axis=2)
    return le.any(axis=1)


def hv2d(F, ref) -> float:
    """Area dominated by a 2-D set below ref: the staircase of its front, rectangle by rectangle."""
    G = front2d(F)
    xs = np.r_[G[:, 0], ref[0]]
    return float(sum((xs[i + 1] - xs[i]) * (ref[1] - G[i, 1]) for i in range(len(G))))


def test_non_dominated_against_brute_force():
    rng = np.random.default_rng(5)
    for n, m in ((30, 2), (40, 3), (25, 2)):
        F = np.round(rng.uniform(0, 1, (n, m)), 1)  # coarse values: ties and duplicates occur
        keep = non_dominated(F)
        assert not dominated(F[keep]).any()
        assert all(dominated(np.vstack([F[keep], F[i]]))[-1] or (F[keep] == F[i]).all(axis=1).any()
                   for i in np.flatnonzero(~keep))


def test_tendon_front_against_a_dense_grid():
    res = front(load_requirements(PARETO), ["isotropy_error", "length"], 11)
    ours = np.array([[p.objectives["isotropy_error"], p.objectives["length"]] for p in res.points])
    assert len(ours) >= 9 and not dominated(ours).any()
    G = grid_objectives()
    Gf = front2d(G)
    span = np.ptp(Gf, axis=0)
    for q in ours:  # no grid design beats one of ours by more than the grid's own step
        better = np.all(G <= q - 1e-3 * span, axis=1)
        assert not better.any(), q
    ref = np.array([res.reference["isotropy_error"], res.reference["length"]])
    assert res.hypervolume == pytest.approx(hv2d(ours, ref), rel=1e-12)
    # each of our points lies on the grid's front (within its step), and 11 points of a near-straight
    # front give up about 1/(2 x 11) of the grid front's hypervolume between them, no more
    for q in ours:
        assert np.min(np.linalg.norm((Gf - q) / span, axis=1)) < 0.02, q  # two grid steps
    hv_grid = hypervolume(Gf, ref)
    assert hv_grid * (1 - 1 / 11) <= res.hypervolume <= hv_grid * 1.0001
    # the shortest finger: the smallest ratio 0.3 and l2 = 0.3 l1/(1 - 0.3) (eq. 19 at its limit)
    assert ours[:, 1].min() == pytest.approx(0.06 + 0.3 * 0.06 / 0.7, rel=2e-4)  # + the NLP's TIP_MARGIN
    # the best isotropy: min over r2/r1 of the worse target's |f1 - f2| with both forces > 0 (here
    # f1 > 0 at the second target needs r2/r1 < 0.4) and l2 long enough for eq. (19)
    a = np.linspace(0.3, 0.9, 1_000_001)
    worst, feasible = np.zeros_like(a), 0.1 * (1 - a) >= a * 0.06  # l2 at its 100 mm bound
    for k1, k2, th in ((0.01, 0.025, math.radians(80)), (0.02, 0.02, math.radians(60))):
        f2 = a * 0.5 / k2
        f1 = (0.5 - (k2 + 0.06 * math.cos(th)) * f2) / k1
        worst, feasible = np.maximum(worst, np.abs(f1 - f2)), feasible & (f1 > 0)
    assert ours[:, 0].min() == pytest.approx(worst[feasible].min(), rel=1e-5)  # the scan steps 6e-7 in r2/r1


def test_three_objective_points_are_pareto_optimal():
    """isotropy_error, length, min_force. The forces depend on r2/r1 = α alone, so a point is
    Pareto-optimal only if its l2 is the shortest that α allows: max(α l1/(1 − α) (eq. 19), 25 mm).
    Without the augmented ε-constraint, points whose length bound did not bind kept l1 + l2 ≈ 100 mm,
    up to 14 mm longer. And no design of a dense grid beats one of ours in all three objectives."""
    names = ["isotropy_error", "length", "min_force"]
    res = front(load_requirements(PARETO), names, 6)
    ours = np.array([[p.objectives["isotropy_error"], p.objectives["length"], -p.objectives["min_force"]]
                     for p in res.points])
    assert len(ours) >= 10 and not dominated(ours).any()
    for p in res.points:
        a = p.parameters["pulley_ratio"]
        shortest = max((a + TIP_MARGIN) * 0.06 / (1 - a), 0.025)  # eq. (19) with the NLP's fingertip margin
        # within 4 µm: IPOPT's barrier keeps the slack of a reward as small as RHO ~tol/RHO off its bound
        assert p.parameters["distal_length"] == pytest.approx(shortest, rel=1e-4), a
    G = grid_objectives(400, min_force=True)
    span = np.ptp(G, axis=0)
    for q in ours:
        assert not np.all(G <= q - 3e-3 * span, axis=1).any(), q


def test_hypervolume_of_known_sets():
    assert hypervolume(np.array([[1.0, 1.0]]), np.array([3.0, 2.0])) == pytest.approx(2.0)
    F = np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 1.0]])  # a staircase: 1x1 + 2x1 + 3x1 below ref (4, 4)
    assert hypervolume(F, np.array([4.0, 4.0])) == pytest.approx(3 + 2 + 1)
    assert hypervolume(np.array([[1.0, 1.0, 1.0], [0.5, 2.0, 2.0]]), np.array([3.0, 3.0, 3.0])) == pytest.approx(
        8 + 2.5 * 1 * 1 - 2 * 1 * 1)


def test_mu_star_objective_is_verified_with_the_exact_mu_star():
    from synth.analysis.stability import mu_star

    req = load_requirements(PARETO)
    res = front(req, ["isotropy_error", "mu_star"], 5)
    for p in res.points:
        d = req.design([p.parameters["distal_length"], p.parameters["pulley_ratio"]])
        assert p.objectives["mu_star"] == pytest.approx(mu_star(d).mu_star, abs=1e-12)
    F = np.array([[p.objectives["isotropy_error"], -p.objectives["mu_star"]] for p in res.points])
    assert not dominated(F).any()


def test_pareto_cli(tmp_path, capsys):
    rc, out, err = run(capsys, "pareto", PARETO, "--objectives", "isotropy_error,length", "--points", "5", "--json",
                       "--plot", tmp_path, "--format", "svg")
    assert rc == 0, err
    res = json.loads(out)
    assert [o["name"] for o in res["objectives"]] == ["isotropy_error", "length"]
    assert 0 <= res["knee"] < len(res["points"])
    svg = (tmp_path / "pareto.svg").read_text()
    assert 'id="front"' in svg and 'id="knee"' in svg and 'id="designs"' in svg
    rc, text, _ = run(capsys, "pareto", PARETO, "--objectives", "isotropy_error,length", "--points", "5")
    assert rc == 0 and "hypervolume" in text and "* " in text


@pytest.mark.parametrize("objectives", ["isotropy_error", "isotropy_error,stiffness", "length,length",
                                        "isotropy_error,length,min_force,max_force"])
def test_bad_objectives(objectives, capsys):
    rc, _, err = run(capsys, "pareto", PARETO, "--objectives", objectives)
    assert rc == 2 and "--objectives" in err


def test_warm_start_reaches_the_cold_optimum_in_fewer_iterations():
    """IpoptSolver.solve(warm=): from the previous ε point with its multipliers, the same optimum as a
    multi-start cold solve (its value to 1e-9; the design is not unique where ε does not bind), in
    fewer iterations, at every ε."""
    from dataclasses import replace

    from synth.synthesis.pareto import _Epsilon, _Terms

    req = replace(load_requirements(PARETO), objective="best_isotropy")
    eps = _Epsilon(req, ["isotropy_error", "length"], _Terms(req))
    nlp = eps.nlps["isotropy_error"]
    prev, warm_iters, cold_iters = nlp.solve(params=[1.0]), 0, 0
    for e in np.linspace(0.95, 0.55, 8):  # l1 + l2 ≤ e × 160 mm, down to nearly the shortest finger
        cold = nlp.solve(params=[e])
        warm = nlp.solve(params=[e], warm=prev)
        assert cold.success and warm.success and warm.starts == 1
        assert warm.objective == pytest.approx(cold.objective, abs=1e-9) and warm.max_violation < 1e-9, e
        warm_iters, cold_iters, prev = warm_iters + warm.n_iter, cold_iters + cold.n_iter / cold.starts, warm
    assert warm_iters < 0.6 * cold_iters


@pytest.mark.slow  # > 3 s; .ci/run runs it with -m slow
def test_a_front_with_tolerances_holds_over_the_box(tmp_path, capsys):
    """[tolerances] r2 ± 0.1 mm (α ± 0.01 with r1 = 10 mm) and l2 ± 0.2 mm: every point keeps f1 > 0
    at the second target at α + 0.01 (α ≤ 0.39) and is free of closing-ejection at the worst corner,
    l2 − 0.2 mm ≥ (α + 0.01) l1/(1 − α − 0.01) (eq. 19, plus the NLP's fingertip margin); the shortest
    finger sits exactly there at the smallest ratio, 0.3."""
    p = tmp_path / "robust_front.toml"
    p.write_text(PARETO.read_text() + '\n[tolerances]\ndistal_pulley_radius = "0.1 mm"\ndistal_length = "0.2 mm"\n')
    res = front(load_requirements(p), ["isotropy_error", "length"], 5)
    assert res.scenarios == 4
    for q in res.points:
        a, l2 = q.parameters["pulley_ratio"], q.parameters["distal_length"]
        assert a <= 0.39 + 1e-9
        assert l2 - 0.0002 >= (a + 0.01 + TIP_MARGIN) * 0.06 / (1 - a - 0.01) - 1e-9, (a, l2)
    shortest = min(res.points, key=lambda q: q.objectives["length"])
    assert shortest.parameters["pulley_ratio"] == pytest.approx(0.3, abs=1e-6)
    assert shortest.parameters["distal_length"] == pytest.approx((0.31 + TIP_MARGIN) * 0.06 / 0.69 + 0.0002, rel=1e-5)
    rc, text, _ = run(capsys, "pareto", p, "--objectives", "isotropy_error,length", "--points", "3")
    assert rc == 0 and "robust over the tolerance box (distal_pulley_radius ±0.1 mm, distal_length ±0.2 mm)" in text


def test_infeasible_requirements_exit_1_naming_the_requirement(capsys):
    """problems/design_infeasible.toml asks for forces ≥ 5 N that no design reaches."""
    rc, out, err = run(capsys, "pareto", ROOT / "problems/design_infeasible.toml", "--objectives",
                       "isotropy_error,length", "--json")
    assert rc == 1 and "forces.min" in err and "best achievable" in err
    res = json.loads(out)
    assert res["success"] is False and res["points"] == [] and "forces.min" in res["message"]


def test_catalogue_parts_are_refused(capsys):
    rc, _, err = run(capsys, "pareto", ROOT / "problems/design_catalogue_tendon.toml", "--objectives",
                     "isotropy_error,length")
    assert rc == 2 and "parameters.proximal_pulley_radius" in err and "range" in err


def test_a_front_whose_points_all_fail_verification_is_an_answer_not_a_crash(monkeypatch, capsys):
    """If verification rejects every point (here forced by a stricter check), exit 1 names the
    requirement, as for infeasible requirements."""
    import importlib

    from synth.synthesis.verify import Check, verify

    pareto = importlib.import_module("synth.synthesis.pareto")  # the module: the attribute synth.synthesis.pareto is the API function

    def strict(req, x, **kw):
        ver = verify(req, x, **kw)
        ver.requirements["forces.min"] = Check(False, 0.0, ">=", 1e9, "N")
        ver.ok = False
        return ver

    monkeypatch.setattr(pareto, "verify", strict)
    rc, _, err = run(capsys, "pareto", PARETO, "--objectives", "isotropy_error,length", "--points", "3")
    assert rc == 1 and "forces.min: not met by the verified designs of the front" in err
