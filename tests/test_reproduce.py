import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def load():
    spec = importlib.util.spec_from_file_location("reproduce", ROOT / "benchmarks/paper/reproduce.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run(tmp_path, quick):
    mod = load()
    rows = mod.reproduce(quick, tmp_path)
    mod.write(rows, tmp_path / "RESULTS.md", quick, 0.0)
    failed = [r["quantity"] for r in rows if not r["ok"]]
    assert not failed, failed
    text = (tmp_path / "RESULTS.md").read_text()
    assert text.count("\n| ") == len(rows) + 2  # header, rule, one line per row
    for name in ("fig5_isotropic_surface", "fig6_grasp_state_plane", "fig7_mu_star_tendon", "fig8_mu_star_linkage"):
        assert (tmp_path / f"{name}.png").stat().st_size > 5000
    return rows


def test_reproduction_at_low_resolution(tmp_path):
    rows = run(tmp_path, quick=True)
    assert {r["quantity"][:12] for r in rows} >= {"Soft Gripper", "Eq. (16): ma", "Two-step rul"}


@pytest.mark.slow
def test_reproduction_at_full_resolution(tmp_path):
    run(tmp_path, quick=False)
