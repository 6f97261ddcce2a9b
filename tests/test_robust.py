"""`synth robust`: Monte Carlo, worst case and sensitivities against closed forms and brute force."""
import json
import math
import re

import numpy as np
import pytest

from synth.files.finger_file import load_analysis
from synth.files.requirements_file import load_requirements
from synth.synthesis.robust import robust
from synth.synthesis.tolerance import Toleranced
from tests.test_cli import ROOT, run

LINKAGE = ROOT / "problems/robust_linkage.toml"

TENDON = """
[finger]
proximal_length = "60 mm"
distal_length = "40 mm"
theta2_min = "0 deg"
theta2_max = "90 deg"

[transmission]
type = "tendon"
proximal_pulley_radius = "10 mm"
distal_pulley_radius = "{r2} mm"

[actuation]
torque = "0.5 N*m"

[[contacts]]
k1 = "30 mm"
k2 = "20 mm"
theta2 = "45 deg"

[tolerances]
distal_pulley_radius = "{band} mm"
"""


def tendon(tmp_path, r2=3.0, band=0.2):
    p = tmp_path / "t.toml"
    p.write_text(TENDON.format(r2=r2, band=band))
    return load_analysis(p)


def test_one_parameter_worst_case_is_the_closed_form(tmp_path):
    """Tendon, no spring, r2 = 3 ± 0.2 mm: f2 = α Ta/k2 rises with r2 and f1 = (Ta − (k2 + l1 cos θ2) f2)/k1
    falls; the fingertip margin (l2(1 − α) − α l1 cos θ2)/l1 is least at θ2 = 0 and largest α."""
    q = robust(tendon(tmp_path), samples=256).quantities
    Ta, r1, l1, l2, k1, k2, th = 0.5, 0.01, 0.06, 0.04, 0.03, 0.02, math.radians(45)
    for r2, side in ((0.0032, "hi"), (0.0028, "lo")):
        a = r2 / r1
        f2 = a * Ta / k2
        f1 = (Ta - (k2 + l1 * math.cos(th)) * f2) / k1
        assert getattr(q["f2[0]"].worst_case, side) == pytest.approx(f2, rel=1e-9)
        assert getattr(q["f1[0]"].worst_case, "lo" if side == "hi" else "hi") == pytest.approx(f1, rel=1e-9)
    a = 0.0032 / r1
    assert q["closing_ejection_margin"].worst_case.lo == pytest.approx((l2 * (1 - a) - a * l1) / l1, rel=1e-9)
    # scaled sensitivity = df2/dr2 x band = Ta/(r1 k2) x 0.2 mm
    assert q["f2[0]"].sensitivity["distal_pulley_radius"] == pytest.approx(Ta / (r1 * k2) * 2e-4, rel=1e-9)
    assert q["f2[0]"].worst_case.monotone is True


def test_probability_of_closing_ejection_matches_the_two_step_rule(tmp_path):
    """Free of closing-ejection iff α < l2/(l1 + l2) = 0.4 (eq. 19), i.e. r2 < 4 mm: with r2 = 3.9 ± 0.2 mm
    uniform, the probability is (4 − 3.7)/0.4 = 0.75, inside the reported 95 % interval."""
    rep = robust(tendon(tmp_path, r2=3.9), samples=2000)
    p = rep.probability["closing_ejection_free"]
    assert p.ci95[0] <= 0.75 <= p.ci95[1]
    assert p.probability == pytest.approx(0.75, abs=0.01)  # a Sobol sequence does better than chance
    assert rep.survives_worst_case["closing_ejection_free"] is False


@pytest.mark.slow  # > 3 s; .ci/run runs it with -m slow
def test_sample_extremes_lie_inside_the_worst_case_and_it_matches_brute_force():
    """4-parameter linkage: the worst case (corners, then IPOPT) holds every Sobol sample, and a 5^4 grid
    plus 20,000 random points of the box find nothing beyond it."""
    inp = load_analysis(LINKAGE)
    rep = robust(inp, samples=1000)
    tol = Toleranced.of_file(inp)
    axes = [np.linspace(lo, hi, 5) for lo, hi in zip(tol.lo, tol.hi)]
    grid = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T
    rand = tol.lo + np.random.default_rng(1).random((20000, len(axes))) * (tol.hi - tol.lo)
    brute = tol.evaluate(np.vstack([grid, rand]))
    for name, q in rep.quantities.items():
        if name == "mu_star":
            continue
        w = q.worst_case
        span = abs(w.hi - w.lo) + 1e-12
        assert w.lo - 1e-9 * span <= q.samples_min and q.samples_max <= w.hi + 1e-9 * span, name
        assert w.lo <= np.nanmin(brute[name]) + 1e-9 * span and np.nanmax(brute[name]) <= w.hi + 1e-9 * span
        assert np.nanmin(brute[name]) == pytest.approx(w.lo, abs=1e-6 * span)  # the grid has the corners
        assert np.nanmax(brute[name]) == pytest.approx(w.hi, abs=1e-6 * span)


def test_normal_tolerances_stay_in_the_box_with_sigma_a_third_of_the_band(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(TENDON.format(r2=3.0, band=0.3).replace('distal_pulley_radius = "0.3 mm"',
                                                          'distal_pulley_radius = { band = "0.3 mm", distribution = "normal" }'))
    tol = Toleranced.of_file(load_analysis(p))
    x = tol.samples(4096)[:, 0]
    assert np.all(np.abs(x - 3e-3) <= 3e-4 + 1e-15)
    assert np.std(x) == pytest.approx(1e-4, rel=0.03)  # truncation at 3 sigma removes 0.3 %
    assert np.mean(x) == pytest.approx(3e-3, abs=5e-6)


@pytest.mark.slow
def test_robust_cli_json_text_and_plots(tmp_path, capsys):
    rc, out, err = run(capsys, "robust", LINKAGE, "--samples", "256", "--json", "--plot", tmp_path, "--format", "svg")
    assert rc == 0, err
    res = json.loads(out)
    assert set(res["probability"]) == {"closing_ejection_free", "forces_positive", "assembles_over_the_range",
                                       "closes_onto_every_target"}  # each contact reached from open
    assert all(0 <= p["ci95"][0] <= p["probability"] <= p["ci95"][1] <= 1 for p in res["probability"].values())
    assert res["quantities"]["f1[0]"]["unit"] == "N" and res["seed"] == 12345
    hist = (tmp_path / "histograms.svg").read_text()
    for k in ("mu_star", "closing_ejection_margin", "f1[0]"):
        assert f'id="hist_{k}"' in hist and f'id="worst_{k}"' in hist and f'id="nominal_{k}"' in hist
    assert 'id="tornado_f1[0]"' in (tmp_path / "tornado.svg").read_text()
    rc, text, _ = run(capsys, "robust", LINKAGE, "--samples", "256")
    assert rc == 0 and "over the whole tolerance box" in text and "most sensitive" in text


BAD_TOLERANCES = [
    ('crank_lenght = "0.1 mm"', "tolerances.crank_lenght"),
    ('crank_length = "120 %"', "tolerances.crank_length"),
    ('crank_length = { band = "0.1 mm", distribution = "gauss" }', "tolerances.crank_length.distribution"),
    ('crank_length = "-0.1 mm"', "tolerances.crank_length"),  # one-sided? refused, not read as ±0.1 mm
    ('crank_length = "0 mm"', "tolerances.crank_length"),
    ('output_angle = "200 deg"', "tolerances.output_angle"),
]


@pytest.mark.parametrize("line,field,command", [(*b, c) for b in BAD_TOLERANCES for c in ("robust", "design")]
                         + [('crank_length = "40 mm"', "tolerances.crank_length", "robust")])  # the crank is 30 mm
def test_bad_tolerances_are_input_errors(line, field, command, tmp_path, capsys):
    """In a finger file (synth robust) and in a requirements file (robust synthesis) alike; a band
    that reaches zero only in a finger file, whose values are known before any solve."""
    if command == "robust":
        head, tols = LINKAGE.read_text().split("[tolerances]")
        key = line.split("=")[0].strip()
        old = key if f"\n{key} = " in tols else "crank_length"
        text = head + "[tolerances]" + re.sub(rf"^{old} = .*$", line, tols, count=1, flags=re.M)
    else:
        text = (ROOT / "problems/design_linkage_iop.toml").read_text() + "\n[tolerances]\n" + line + "\n"
    p = tmp_path / "r.toml"
    p.write_text(text)
    rc, _, err = run(capsys, command, p)
    assert rc == 2 and field in err and err.count("\n") == 1


def test_robust_needs_tolerances(capsys):
    rc, _, err = run(capsys, "robust", ROOT / "problems/soft_gripper.toml")
    assert rc == 2 and "[tolerances]" in err


ROBUST_IOP = (ROOT / "problems/design_tendon_iop.toml").read_text().replace('type = "isotropy"', 'type = "best_isotropy"') \
    + '\n[forces]\nmin = "5 N"\n\n[tolerances]\ndistal_pulley_radius = "{band} mm"\n'


def closed_forms(alpha):
    """(f1, f2) [N] of the tendon IOP target (k1 = 30 mm, k2 = 20 mm, 45 deg, l1 = 60 mm, Ta = 0.5 N·m)."""
    f2 = alpha * 0.5 / 0.02
    return (0.5 - (0.02 + 0.06 * math.cos(math.pi / 4)) * f2) / 0.03, f2


def test_robust_synthesis_pays_isotropy_for_the_force_bound(tmp_path, capsys):
    """r2 = r1 α ± 0.15 mm with r1 = 15 mm moves α by ±0.01. f1 ≥ 5 N at α + 0.01 needs α ≤ 0.35/(25 (k2 +
    l1 cos θ2)) − 0.01 = 0.21426, below the isotropic 0.21639: the robust design sits there and pays
    |f1 − f2| at that α; the nominal one is isotropic."""
    p = tmp_path / "r.toml"
    p.write_text(ROBUST_IOP.replace("{band}", "0.15"))
    rc, out, err = run(capsys, "design", p, "--json")
    res = json.loads(out)
    assert rc == 0, err
    c = 0.02 + 0.06 * math.cos(math.pi / 4)
    a_max = 0.35 / (25 * c) - 0.01
    assert res["design"]["pulley_ratio"] == pytest.approx(a_max, rel=1e-5)
    f1, f2 = closed_forms(a_max)
    rb = res["robust"]
    assert rb["robust_isotropy_error"] == pytest.approx(abs(f1 - f2), rel=1e-4)
    assert rb["nominal_isotropy_error"] == pytest.approx(0.0, abs=1e-6)
    assert rb["cost_isotropy_error"] == pytest.approx(abs(f1 - f2), rel=1e-4)
    for s in (-1, 1):  # both edges of the band keep the bound, by the closed forms
        assert min(closed_forms(res["design"]["pulley_ratio"] + s * 0.01)) >= 5 - 1e-5
    assert res["requirements"]["robust.forces.min"]["met"]
    assert res["requirements"]["robust.forces.min"]["value"] == pytest.approx(5.0, abs=1e-4)


def test_robust_synthesis_whose_bound_does_not_bind_costs_nothing(tmp_path, capsys):
    """±0.01 mm moves α by ±0.00067: f1 ≥ 5 N needs α ≤ 0.2236, f2 ≥ 5 N needs α ≥ 0.2007 at the band's
    edges, and the isotropic α = 0.21639 lies between: both designs are exactly isotropic."""
    p = tmp_path / "r.toml"
    p.write_text(ROBUST_IOP.replace("{band}", "0.01"))
    rc, out, err = run(capsys, "design", p, "--json")
    rb = json.loads(out)["robust"]
    assert rc == 0, err
    assert rb["both_isotropy_exact"] and abs(rb["cost_isotropy_error"]) < 1e-6
    rc, text, _ = run(capsys, "design", p)
    assert "robustness costs no isotropy" in text and "N of isotropy" not in text


def test_robust_synthesis_that_cannot_hold_names_the_requirement_and_the_tolerance(tmp_path, capsys):
    """±0.5 mm moves α by ±0.033: f2 ≥ 5 N at α − 0.033 and f1 ≥ 5 N at α + 0.033 cannot both hold."""
    p = tmp_path / "r.toml"
    p.write_text(ROBUST_IOP.replace("{band}", "0.5"))
    rc, _, err = run(capsys, "design", p)
    assert rc == 1
    assert "robust.forces.min" in err and "distal_pulley_radius" in err and "tolerance box" in err
    # the best worst-corner force: f2(α − δ) = f1(α + δ), δ = 0.5/15, solved by hand
    c, d = 0.02 + 0.06 * math.cos(math.pi / 4), 0.5 / 15
    a = (0.5 - 25 * c * d + 0.75 * d) / (0.75 + 25 * c)
    best = float(re.search(r"best achievable smallest force is ([0-9.]+) N", err).group(1))
    assert best == pytest.approx(25 * (a - d), abs=1e-3)


@pytest.mark.parametrize("extra,field", [
    ("\n".join(f'{n} = "0.1 mm"' for n in ("proximal_length", "distal_length", "proximal_pulley_radius",
                                            "distal_pulley_radius")) + '\nspring_stiffness = "1 %"\n'
     'spring_neutral_angle = "1 deg"\nactuation_torque = "1 %"\n', "tolerances"),
    ('crank_length = "0.1 mm"\n', "tolerances.crank_length"),
])
def test_robust_requirements_refuse_what_they_cannot_do(extra, field, tmp_path, capsys):
    """More than six bands (2^7 corners), or a parameter the finger does not have."""
    p = tmp_path / "r.toml"
    p.write_text((ROOT / "problems/design_tendon_iop.toml").read_text() + "\n[tolerances]\n" + extra)
    rc, _, err = run(capsys, "design", p)
    assert rc == 2 and (f"{field} " in err or f"{field} =" in err)


@pytest.mark.slow  # > 3 s; .ci/run runs it with -m slow
def test_robust_catalogue_choice_against_brute_force(tmp_path, capsys):
    """Stock pulleys (16, 18, 20, 60, 72 and 80 teeth) and the shipped springs, r2 ± 0.3 mm: the chosen
    parts are the best of those that meet every hard requirement by the analysis core at the nominal
    and at both edges of the band, found here by trying every choice with Design objects."""
    from synth.synthesis.verify import verify

    teeth = (16, 18, 20, 60, 72, 80)
    rows = "".join(f"T{t},{t / math.pi:.6f}\n" for t in teeth)
    (tmp_path / "p.csv").write_text("part,pitch_radius [mm]\n" + rows)
    text = (ROOT / "problems/design_catalogue_tendon.toml").read_text().replace(
        '{ catalogue = "gt2_pulleys" }', '{ catalogue = "p.csv" }')
    p = tmp_path / "r.toml"
    p.write_text(text + '\n[tolerances]\ndistal_pulley_radius = "0.3 mm"\n')
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 0, err
    res = json.loads(out)
    assert res["catalogue"]["method"] == "enumeration" and res["robust"]["scenarios"] == 2
    req = load_requirements(p)
    (n1, r1s), (n2, r2s), (ns, kss) = ((req.params[n].parts, req.params[n].values) for n in
                                       ("proximal_pulley_radius", "distal_pulley_radius", "spring_stiffness"))
    best = (math.inf, None)
    for a, r1 in zip(n1, r1s):
        for b, r2 in zip(n2, r2s):
            for s, ks in zip(ns, kss):
                ok, err0 = True, None
                for d in (0.0, -3e-4, 3e-4):
                    ver = verify(req.choose({"proximal_pulley_radius": r1, "distal_pulley_radius": r2 + d,
                                             "spring_stiffness": ks}), np.zeros(0), with_mu_star=False)
                    ok &= ver.ok
                    err0 = ver.isotropy_error if d == 0.0 else err0
                if ok and err0 < best[0]:
                    best = (err0, (a, b, s))
    parts = res["catalogue"]["parts"]
    assert (parts["proximal_pulley_radius"], parts["distal_pulley_radius"], parts["spring_stiffness"]) == best[1]
    assert res["catalogue"]["isotropy_error"] == pytest.approx(best[0], rel=1e-9)
    assert res["robust"]["cost_isotropy_error"] > 0  # the nominal choice fails at an edge of the band


MU_ROBUST = """
[transmission]
type = "tendon"

[parameters]
proximal_length = "60 mm"
distal_length = "20 mm"
proximal_pulley_radius = "15 mm"
pulley_ratio = { min = 0.2, max = 0.95 }
actuation_torque = "0.5 N*m"

[finger]
theta2_min = "0 deg"
theta2_max = "90 deg"

[[targets]]
k1 = "16.6 mm"
k2 = "18 mm"
theta2 = "80 deg"

[stability]
min_mu_star = 0.9

[objective]
type = "best_isotropy"
"""


def test_robust_synthesis_keeps_min_mu_star_at_the_corners(tmp_path, capsys):
    """The target is isotropic at α = k2/(k1 + k2 + l1 cos θ2) = 0.40, where μ* = 0.81 (closing-ejection
    on a 20 mm distal phalanx), so μ* ≥ 0.9 binds. μ* falls as α grows, and r2 ± 0.15 mm moves α by
    ±0.01: the robust design must keep μ*(α + 0.01) ≥ 0.9, which the nominal one, at μ*(α) = 0.9,
    cannot. Checked with the grid method (the loop uses the circle quadrature)."""
    from synth.analysis.stability import mu_star
    from synth.files.requirements_file import load_requirements

    p = tmp_path / "mu.toml"
    p.write_text(MU_ROBUST + '\n[tolerances]\ndistal_pulley_radius = "0.15 mm"\n')
    rc, out, err = run(capsys, "design", p, "--json")
    assert rc == 0, err
    res = json.loads(out)
    a = res["design"]["pulley_ratio"]
    req = load_requirements(p)
    mu = lambda alpha: mu_star(req.design(np.array([alpha]))).mu_star  # noqa: E731
    assert mu(a + 0.01) >= 0.9 - 2e-4 and mu(a - 0.01) >= 0.9 - 2e-4
    assert res["requirements"]["robust.stability.min_mu_star"]["met"] and "mu_star" in res["robust"]
    p.write_text(MU_ROBUST)  # without tolerances: μ* = 0.9 at the design, below it at α + 0.01
    rc, out, _ = run(capsys, "design", p, "--json")
    a0 = json.loads(out)["design"]["pulley_ratio"]
    assert rc == 0 and a0 > a + 0.005 and mu(a0 + 0.01) < 0.9 - 1e-3


@pytest.mark.parametrize("workers", [pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)])
def test_monte_carlo_on_dask_gives_the_local_result(workers):
    """μ* of the samples on a dask.distributed cluster, batches at most IN_FLIGHT ahead: the same numbers as here,
    whatever the number of workers."""
    distributed = pytest.importorskip("dask.distributed")
    inp = load_analysis(LINKAGE)
    local = robust(inp, samples=600)
    seen = []
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = robust(inp, samples=600, executor=client.get_executor(), progress=lambda d, n: seen.append(d))
    assert np.array_equal(local.values["mu_star"], remote.values["mu_star"], equal_nan=True)
    assert local.to_dict()["quantities"] == remote.to_dict()["quantities"]
    assert seen == sorted(seen) and seen[-1] == 600  # progress as the batches come back, in order


def test_tendon_mu_star_from_arrays_equals_the_designs():
    """A tendon finger without spring: `Toleranced.mu_star` computes μ* from the sampled parameter arrays (no Design
    objects). Each value equals μ* of the Design built from the same sample, and a sample that cannot be built
    (a length pushed below zero) is NaN, as on the Design path."""
    from synth.analysis.stability import mu_star_circles_batch
    from synth.synthesis.requirements import Tolerance

    inp = load_analysis(ROOT / "problems/fig5_tendon.toml")
    inp = type(inp)(**{**inp.__dict__, "tolerances": [Tolerance("distal_length", 0.002),
                                                      Tolerance("distal_pulley_radius", 5e-4)]})
    tol = Toleranced.of_file(inp)
    P = tol.samples(300)
    P[7, 0] = -0.01  # distal length < 0
    fast = tol.mu_star(P, chunk=64)
    assert np.isnan(fast[7]) and np.isfinite(np.delete(fast, 7)).all()
    slow = mu_star_circles_batch([tol.req.design(x) for x in np.delete(P, 7, axis=0)])
    assert np.delete(fast, 7) == pytest.approx(slow, abs=1e-14)
    assert np.ptp(slow) > 1e-3  # the samples differ: a mix-up would show


@pytest.mark.parametrize("kind", ["linkage", "tendon"])
def test_tabulated_mu_star_from_arrays_equals_the_per_design_path(kind):
    """`mu_star_tabulated` (every design's curve tabulated at once from parameter arrays) against the one-design path
    (`_shares`: each Design's curve by `_circles`, its arcs by `_flat_shares`): every share within 1e-6 on 120 random
    designs, four-bars
    of both assembly modes and any ψ (many close on part of the range only: an allowed arc inside the limits, or
    arcs of the full circle), or tendons (springs, and α = 1: the tabulated path of a round curve)."""
    from synth import Design, Finger, Linkage, Spring, Tendon
    from synth.analysis.stability import NODES, _shares, design_arrays, mu_star_tabulated
    from synth.model.errors import SynthError
    from synth.synthesis.tolerance import mu_star_arrays

    rng = np.random.default_rng(7 if kind == "linkage" else 8)
    designs = []
    while len(designs) < 120:
        lim = rng.random() < 0.6
        lo = rng.uniform(-1.0, 0.8)
        try:
            f = Finger(1.0, rng.uniform(0.4, 1.5), *((lo, lo + rng.uniform(0.5, 2.5)) if lim else ()))
            tr = (Linkage(rng.uniform(0.2, 0.9), rng.uniform(0.4, 1.2), rng.uniform(0.1, 0.5), rng.uniform(-np.pi, np.pi),
                          rng.choice(["left", "right"])) if kind == "linkage"
                  else Tendon(1.0, 1.0 if rng.random() < 0.2 else rng.uniform(0.05, 1.6)))
            sp = Spring(rng.uniform(0, 0.3), rng.uniform(-0.5, 0.5)) if lim and rng.random() < 0.7 else Spring()
            designs.append(Design(f, tr, sp, rng.uniform(0.5, 2.0)))
        except SynthError:  # a four-bar that closes nowhere in the range cannot be built
            pass
    if kind == "linkage":
        assert sum(d.allowed_arcs() != d.finger.limit_arcs() for d in designs) > 30
    args = design_arrays(designs)
    ref = np.array([_shares(d, NODES) for d in designs])
    if kind == "tendon":  # the round ones through mu_star_round (the one-design path: `_round_one`)
        assert mu_star_arrays(*args) == pytest.approx(ref[:, 0], abs=1e-6)
        keep = [i for i, d in enumerate(designs) if d.spring.ks > 0 or d.transmission.alpha == 1]
        designs, ref = [designs[i] for i in keep], ref[keep]
        args = design_arrays(designs)
    assert np.abs(mu_star_tabulated(*args, parts=True) - ref).max() < 1e-6
    assert np.ptp(ref[:, 0]) > 0.3  # the designs differ: a mix-up would show


def test_fourbar_mu_star_from_arrays_equals_the_designs():
    """The linkage file with wide bands (coupler ±40 mm, ψ ±1 rad, spring ±0.02 N·m/rad): `Toleranced.mu_star`
    computes μ* from the sampled parameter arrays. A sample whose Design cannot be built (a four-bar that closes
    nowhere in the range, a length below zero) is NaN as on the Design path; every other is within 1e-6 of μ* of its
    Design by the one-design path (`mu_star_circles`), many of which close on part of the range only."""
    from synth.analysis.stability import mu_star_circles
    from synth.model.errors import SynthError
    from synth.synthesis.requirements import Tolerance

    inp = load_analysis(LINKAGE)
    inp = type(inp)(**{**inp.__dict__, "tolerances": [Tolerance("coupler_length", 0.04), Tolerance("output_angle", 1.0),
                                                      Tolerance("spring_stiffness", 0.02)]})
    tol = Toleranced.of_file(inp)
    P = tol.samples(200)
    P[5, 0] = -0.01  # coupler length < 0
    fast = tol.mu_star(P, chunk=64)
    slow, partial = np.full(len(P), np.nan), 0
    for j, x in enumerate(P):
        try:
            d = tol.req.design(x)
        except SynthError:
            continue
        slow[j] = mu_star_circles(d)
        partial += d.allowed_arcs() != d.finger.limit_arcs()
    assert np.isnan(slow).sum() >= 10 and partial >= 30
    assert np.array_equal(np.isnan(fast), np.isnan(slow))
    assert np.nanmax(np.abs(fast - slow)) < 1e-6
    assert np.nanmax(slow) - np.nanmin(slow) > 0.05


def test_a_box_whose_corners_cannot_be_built_gets_worst_cases_that_hold_every_sample(tmp_path, capsys):
    """robust_linkage.toml with the coupler ±40 mm and ψ ±50 deg: at some corners no design can be built, and for
    one quantity at none of them (synth robust stopped with an internal error there). Exit 0, and each quantity's
    worst case holds all of its samples: the box contains them."""
    text = (ROOT / "problems/robust_linkage.toml").read_text()
    text = text.replace('coupler_length = "0.1 mm"', 'coupler_length = "40 mm"').replace(
        'output_angle = "0.5 deg"', 'output_angle = "50 deg"')
    p = tmp_path / "wide.toml"
    p.write_text(text)
    tol = Toleranced.of_file(load_analysis(p))
    cv = tol.evaluate(tol.corners())
    assert any(not np.isfinite(v).any() for v in cv.values())  # the case of the internal error
    rc, out, err = run(capsys, "robust", p, "--samples", "128", "--json")
    assert rc == 0, err
    for name, q in json.loads(out)["quantities"].items():
        w = q["worst_case"]
        if q["samples_min"] is not None:
            assert w["min"] <= q["samples_min"] and w["max"] >= q["samples_max"], name



SAMPLED_CORNERS = {"robust.clearance.palm", "robust.clearance.objects", "robust.closing.targets",
                   "robust.linkage.assembly", "robust.stability.closing_ejection_free"}  # the corners' sampled blocks


def _robust_multi_object(tolerances: str):
    """The README's main design (three cylinders, a four-bar) with [tolerances]."""
    from synth.app.api import loads

    return loads((ROOT / "problems/design_multi_object.toml").read_text() + "\n[tolerances]\n" + tolerances)


def test_corner_copies_of_the_sampled_blocks_wait_outside_the_working_set():
    """Robust synthesis on a four-bar: every corner's copy of a sampled block (robust.clearance.palm, ...) enters IPOPT
    only when a solution needs it, as the design's own copies do. With all of them in IPOPT from the start, four
    tolerances on the README's four-bar ran over 25 min at up to 1.8 GB."""
    from synth.synthesis.solvers.nlp import LAZY_BLOCKS, NLPSpec, ipopt, robust_extra

    req = _robust_multi_object('crank_length = "0.1 mm"\noutput_angle = "0.5 deg"\n')
    s = ipopt(req, NLPSpec("isotropy_max", extra=robust_extra(req)), lazy=LAZY_BLOCKS)
    names = np.array(s.problem.block_names, dtype=object)
    assert SAMPLED_CORNERS <= set(names)  # the file has each of them, at 4 corners
    first = set(names[s.rows])
    assert not SAMPLED_CORNERS & first and {"robust.forces.min", "robust.forces.max", "robust.contact"} <= first
    assert len(s.rows) < 0.3 * len(names)


@pytest.mark.slow
def test_robust_four_bar_design_meets_every_corner_row():
    """The README's four-bar with three tolerances (8 corners; it ran over 7 min before the corners' sampled blocks
    waited outside the working set): designed, verified over the box, and the design meets every row of the whole
    NLP, every corner's copy of every sampled block included."""
    from synth.synthesis.solvers.nlp import NLPSpec, ipopt, robust_extra
    from synth.synthesis.synthesize import synthesize

    req = _robust_multi_object('crank_length = "0.1 mm"\ncoupler_length = "0.1 mm"\noutput_angle = "0.5 deg"\n')
    out = synthesize(req)
    assert out.success, out.message
    assert all(c.met for k, c in out.verification.requirements.items() if k.startswith("robust."))
    pb = ipopt(req, NLPSpec("feasible", exact_isotropy=False, extra=robust_extra(req))).problem
    worst = pb.violations(out.result.x)  # scaled units; the design is tidied of the solver's last digits
    assert SAMPLED_CORNERS <= set(worst) and max(worst.values()) < 1e-6, worst
