import pytest

from tests.test_cli import ANALYSIS, run


@pytest.mark.parametrize("path", ANALYSIS, ids=lambda p: p.name)
def test_analyze_plots_render(path, tmp_path, capsys):
    rc, out, err = run(capsys, "analyze", path, "--plot", tmp_path)
    assert rc == 0, err
    names = {p.name for p in tmp_path.iterdir()}
    assert {"grasp_state_plane.png", "forces_vs_theta2.png"} <= names
    assert any(n.startswith("finger_contact_") for n in names)
    for p in tmp_path.iterdir():
        assert p.stat().st_size > 5000 and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
