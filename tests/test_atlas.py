import json

import numpy as np
import pytest

from synth.files.finger_file import load_analysis
from synth.synthesis.atlas import Axis, apply, evaluate, sweep
from tests.test_cli import ROOT, run

SOFT = ROOT / "problems/soft_gripper.toml"


def small_axes():
    return [Axis("r2/r1", np.linspace(0.2, 0.6, 4)), Axis("l2/l1", np.linspace(0.6, 1.4, 3))]


def test_sweep_plumbing_matches_direct_evaluation():
    inp = load_analysis(SOFT)
    axes = small_axes()
    Z = sweep(inp, axes, "mu_star", resolution=40)
    for i, y in enumerate(axes[1].values):
        for j, x in enumerate(axes[0].values):
            d = apply(apply(inp.design, "r2/r1", x), "l2/l1", y)
            assert d.transmission.alpha == pytest.approx(x) and d.l2 / d.l1 == pytest.approx(y)
            assert Z[i, j] == evaluate(d, "mu_star", None, inp.box, 40)


def test_default_mu_star_is_the_circle_quadrature_of_each_design():
    """The batched chunks give each design its own μ*, and it agrees with a fine grid (a second method)."""
    from synth.analysis.stability import mu_star, mu_star_circles

    inp = load_analysis(SOFT)
    axes = small_axes()
    Z = sweep(inp, axes, "mu_star")
    for i, y in enumerate(axes[1].values):
        for j, x in enumerate(axes[0].values):
            d = apply(apply(inp.design, "r2/r1", x), "l2/l1", y)
            assert Z[i, j] == pytest.approx(mu_star_circles(d), abs=1e-12)
            assert Z[i, j] == pytest.approx(mu_star(d, 400).mu_star, abs=3e-3)


@pytest.mark.parametrize("resolution", [None, 40])
def test_dask_plumbing_gives_the_local_grid(resolution):
    distributed = pytest.importorskip("dask.distributed")
    inp = load_analysis(SOFT)
    local = sweep(inp, small_axes(), "mu_star", resolution=resolution)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep(inp, small_axes(), "mu_star", executor=client.get_executor(), resolution=resolution)
    assert np.array_equal(local, remote)


def test_closing_ejection_sweep_is_the_two_step_rule():
    """Tendon, no spring, full range: free of closing-ejection iff l2 > α l1/(1 − α) (eq. 19)."""
    inp = load_analysis(SOFT)
    axes = [Axis("r2/r1", np.linspace(0.05, 0.9, 18)), Axis("l2/l1", np.linspace(0.2, 2.0, 13))]
    Z = sweep(inp, axes, "closing_ejection_free")
    a, r = np.meshgrid(axes[0].values, axes[1].values)
    assert np.array_equal(Z.astype(bool), r > a / (1 - a))


def test_soft_gripper_point_of_the_sweep_is_the_paper_value():
    inp = load_analysis(SOFT)
    Z = sweep(inp, [Axis("r2/r1", np.array([1 / 3, 0.55]))], "mu_star")
    assert Z[0] == pytest.approx([0.28, 0.45], abs=0.01)


@pytest.mark.parametrize("name,values,check", [
    ("proximal_length", [0.04, 0.06], lambda d, v: d.l1 == v),
    ("spring_stiffness", [0.0, 0.01], lambda d, v: d.spring.ks == v),
    ("actuation_torque", [0.1, 0.7], lambda d, v: d.torque == v),
    ("crank_length", [0.025, 0.035], lambda d, v: d.transmission.a == v),
    ("coupler_length", [0.045, 0.055], lambda d, v: d.transmission.b == v),
    ("output_length", [0.008, 0.012], lambda d, v: d.transmission.c == v),
])
def test_sweeps_over_named_parameters(name, values, check):
    """f2 at the first contact over the sweep against an independent Jᵀ f = τ solve of each design."""
    from tests.test_cli import forces_by_jacobian

    path = SOFT if name in ("proximal_length",) else ROOT / "problems/linkage_spring.toml"
    inp = load_analysis(path)
    Z = sweep(inp, [Axis(name, np.array(values))], "f2")
    c = inp.contacts[0]
    for v, z in zip(values, Z[0]):
        d = apply(inp.design, name, v)
        assert check(d, v)
        assert z == pytest.approx(forces_by_jacobian(d, c.k1, c.k2, c.theta2)[1], rel=1e-9)


def test_atlas_cli_writes_grid_plot_and_json(tmp_path, capsys):
    rc, out, err = run(capsys, "atlas", ROOT / "problems/fig5_tendon.toml", "--vary", "r2/r1=0.1:0.9:5",
                       "--vary", "l2/l1=0.5:1.5:4", "--metric", "mu_star", "--resolution", "30", "--out", tmp_path,
                       "--json")
    assert rc == 0 and err == ""  # no progress bar off a terminal
    res = json.loads(out)
    assert res["shape"] == [4, 5]
    g = np.load(tmp_path / "atlas.npz")
    assert g["values"].shape == (4, 5) and np.all(g["valid"])
    assert (tmp_path / "atlas.png").stat().st_size > 1000
    assert len((tmp_path / "atlas.csv").read_text().splitlines()) == 1 + 20


@pytest.mark.parametrize("metric", ["closing_ejection_free", "kappa_mean", "isotropy_error", "f1", "f2"])
def test_other_metrics_one_axis(tmp_path, capsys, metric):
    rc, out, _ = run(capsys, "atlas", ROOT / "problems/fig5_tendon.toml", "--vary", "r2/r1=0.1:0.9:4",
                     "--metric", metric, "--out", tmp_path, "--json")
    assert rc == 0
    Z = np.load(tmp_path / "atlas.npz")["values"]
    assert Z.shape == (1, 4) and np.all(np.isfinite(Z))
    if metric == "closing_ejection_free":  # l2 > α l1/(1 − α) with l2/l1 = 2/3: free iff α < 0.4
        assert list(Z[0]) == [float(a < 0.4) for a in np.linspace(0.1, 0.9, 4)]
    if metric == "f2":  # α Ta / k2 at the file's first contact (Ta = 0.5 N·m, k2 = 20 mm)
        assert np.allclose(Z[0], np.linspace(0.1, 0.9, 4) * 0.5 / 0.02)


@pytest.mark.parametrize("vary", ["r2/r1", "r2/r1=0.5:0.1:5", "bogus=0:1:3", "r2/r1=0:1:x", "crank_length=1mm:2mm:3"])
def test_bad_vary_exit_2(tmp_path, capsys, vary):
    rc, out, err = run(capsys, "atlas", SOFT, "--vary", vary, "--out", tmp_path)
    assert rc == 2 and "--vary" in err and err.count("\n") == 1


def test_unbuildable_points_are_marked(tmp_path, capsys):
    rc, out, _ = run(capsys, "atlas", ROOT / "problems/linkage_spring.toml", "--vary", "b/l1=0.05:1.2:6",
                     "--metric", "mu_star", "--resolution", "30", "--out", tmp_path, "--json")
    g = np.load(tmp_path / "atlas.npz")
    assert rc == 0 and not g["valid"].all() and g["valid"].any()
    assert json.loads(out)["invalid_points"] == int((~g["valid"]).sum())
