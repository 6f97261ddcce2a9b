import json

import numpy as np
import pytest

from synth.atlas import Axis, apply, evaluate, sweep
from synth.io import load_analysis
from tests.test_cli import ROOT, run

SOFT = ROOT / "problems/soft_gripper.toml"


def small_axes():
    return [Axis("r2/r1", np.linspace(0.2, 0.6, 4)), Axis("l2/l1", np.linspace(0.6, 1.4, 3))]


def test_sweep_matches_direct_evaluation():
    inp = load_analysis(SOFT)
    axes = small_axes()
    Z = sweep(inp, axes, "mu_star", resolution=40)
    for i, y in enumerate(axes[1].values):
        for j, x in enumerate(axes[0].values):
            d = apply(apply(inp.design, "r2/r1", x), "l2/l1", y)
            assert d.transmission.alpha == pytest.approx(x) and d.l2 / d.l1 == pytest.approx(y)
            assert Z[i, j] == evaluate(d, "mu_star", None, inp.box, 40)


def test_local_and_dask_give_identical_grids():
    distributed = pytest.importorskip("dask.distributed")
    inp = load_analysis(SOFT)
    local = sweep(inp, small_axes(), "mu_star", resolution=40)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        remote = sweep(inp, small_axes(), "mu_star", executor=client.get_executor(), resolution=40)
    assert np.array_equal(local, remote)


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
